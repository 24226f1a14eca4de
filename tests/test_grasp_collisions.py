"""The planner's collision model is the hand's own: other sizes, left hands, the hand+exo."""

import numpy as np
import pinocchio as pin
import pytest

import exohand as eh
from exohand import assets
from exohand.exo.urdf import worn_hand_urdf
from exohand.grasp import Sphere, plan_grasps
from exohand.grasp.collisions import HandCollisions
from tests._solids import l_prism

M = np.diag([1.0, 1.0, -1.0])  # the left hand is the right one mirrored through z = 0
FINGERS = ("thumb", "index", "middle")


def _mirrored(T):
    out = np.eye(4)
    out[:3, :3] = M @ T[:3, :3] @ M
    out[:3, 3] = M @ T[:3, 3]
    return out


@pytest.mark.parametrize("mode", ["full", "built"])
def test_the_default_hand_wearing_its_exo_is_the_shipped_hand_exo_urdf(hand, mode):
    """Written for the HandExo passed, the worn hand's model and collision shapes are those
    of the shipped hand_exo.urdf for the default hand (names, joints, placements, sizes)."""
    text = worn_hand_urdf(eh.HandExo.maestro(hand, mode=mode))
    model = pin.buildModelFromXML(text)
    geom = pin.buildGeomFromUrdfString(model, text, pin.COLLISION)
    shipped, shipped_geom, _ = pin.buildModelsFromUrdf(str(assets.urdf_path("hand_exo")))
    assert list(model.names) == list(shipped.names)
    for a, b in zip(model.jointPlacements, shipped.jointPlacements, strict=True):
        np.testing.assert_array_equal(a.homogeneous, b.homogeneous)
    assert [g.name for g in geom.geometryObjects] == [g.name for g in shipped_geom.geometryObjects]
    for a, b in zip(geom.geometryObjects, shipped_geom.geometryObjects, strict=True):
        np.testing.assert_array_equal(a.placement.homogeneous, b.placement.homogeneous)
        assert a.parentJoint == b.parentJoint


def test_a_left_hand_gets_the_mirrored_contacts_of_the_right_hand():
    """The same sphere mirrored, the same seed, with the exo: the left hand plans the same
    joint angles and the mirror image of the right hand's contacts (hand frame)."""
    right, left = eh.Hand.from_dimensions(), eh.Hand.from_dimensions(side="left")
    T = np.eye(4)
    T[:3, 3] = [0.09, 0.06, 0.01]
    sphere = Sphere(radius=0.025, mass=0.05)
    a = plan_grasps(right, sphere, T_hand_object=T, samples=3, seed=0, keep=1,
                    hand_exo=eh.HandExo.maestro(right))
    b = plan_grasps(left, sphere, T_hand_object=_mirrored(T), samples=3, seed=0, keep=1,
                    hand_exo=eh.HandExo.maestro(left))
    assert len(a) >= 2 and a.rejected == b.rejected
    assert len(a) == len(b)
    for pa in a:  # (ranked by ε, whose linearised cones are not mirror-symmetric: match by q)
        pb = min(b, key=lambda p: max(np.abs(p.q[f] - pa.q[f]).max() for f in FINGERS))
        for f in FINGERS:
            np.testing.assert_allclose(pb.q[f], pa.q[f], atol=1e-9)
        for ca, cb in zip(pa.contacts, pb.contacts, strict=True):
            hand_a = T[:3, :3] @ ca.point + T[:3, 3]
            hand_b = pb.T_hand_object[:3, :3] @ cb.point + pb.T_hand_object[:3, 3]
            np.testing.assert_allclose(hand_b, M @ hand_a, atol=1e-6)
            np.testing.assert_allclose(cb.normal, M @ ca.normal, atol=1e-9)


def test_a_smaller_hand_plans_on_its_own_collision_model():
    """A 0.17 m hand, no exo: the checker holds that hand's shapes (not the shipped 0.19 m
    ones), and every plan is clear on them, checked here with Pinocchio directly."""
    small = eh.Hand.from_dimensions(hand_length=0.17)
    T = np.eye(4)
    T[:3, 3] = [0.085, 0.065, 0.01]
    sphere = Sphere(radius=0.03, mass=0.04)
    checker = HandCollisions(small, sphere, T, FINGERS)
    model = pin.buildModelFromXML(small.urdf_text)
    own = pin.buildGeomFromUrdfString(model, small.urdf_text, pin.COLLISION)
    shipped = pin.buildModelsFromUrdf(str(assets.urdf_path("hand")))[1]

    def lengths(geometry):  # [m] the cylinders' half lengths, by shape
        return {g.name: getattr(g.geometry, "halfLength", None) for g in geometry.geometryObjects
                if g.name != "object"}

    assert lengths(checker._geom) == lengths(own) != lengths(shipped)
    plans = plan_grasps(small, sphere, T_hand_object=T, samples=4, seed=0, keep=1)
    assert len(plans) >= 1, plans.why
    obj = own.addGeometryObject(pin.GeometryObject("sphere", 0, 0, pin.SE3(T),
                                                   sphere.collision_geometry()))
    for i in range(obj):
        own.addCollisionPair(pin.CollisionPair(i, obj))
    data, gdata = model.createData(), pin.GeometryData(own)
    for plan in plans:
        qv = pin.neutral(model)
        for f, qf in plan.q.items():
            for j, v in zip(small.finger(f).joint_names, qf, strict=True):
                qv[model.idx_qs[model.getJointId(j)]] = v
        pin.computeDistances(model, data, own, gdata, qv)
        for k, pair in enumerate(own.collisionPairs):
            name = own.geometryObjects[pair.first].name
            allowed = -1e-3 if "_distal" in name else 0.0
            assert gdata.distanceResults[k].min_distance >= allowed, name
        for f, qf in plan.q.items():
            pad = small.fingertip_in_hand(f, qf, point="pad")
            assert abs(np.linalg.norm(pad - T[:3, 3]) - 0.03) < 1e-6


def test_the_as_built_exo_plans_with_each_dip_on_its_law(hand):
    """As built, each module couples DIP to PIP (θ_dip = offset + k θ_pip): the IK keeps the
    DIP on that law, so the planner's postures are inside the modules' ROM."""
    hx = eh.HandExo.maestro(hand, mode="built")
    T = np.eye(4)
    T[:3, 3] = [0.09, 0.06, 0.01]
    plans = plan_grasps(hand, Sphere(radius=0.025, mass=0.05), T_hand_object=T, hand_exo=hx,
                        mu=0.8, samples=2, seed=0, keep=1)
    assert len(plans) >= 1, plans.why
    for plan in plans:
        for f in ("index", "middle"):
            offset, k = hx.modules[f].reduced.dip_law
            assert abs(plan.q[f][3] - (offset + k * plan.q[f][2])) < 1e-9
            assert plan.q[f][0] == pytest.approx(hx.modules[f].reduced.abad, abs=1e-12)


def test_couplings_are_checked(hand):
    from exohand.hand.hand_ik import HandIK

    ik = HandIK(hand)
    surface = Sphere(radius=0.02, mass=0.01).in_hand(np.eye(4))
    with pytest.raises(eh.InvalidInputError, match="unknown joint 'index_nail'"):
        ik.touch(surface, ("index",), couplings={"index_nail": ("index_pip", 0.67, 0.0)})
    with pytest.raises(eh.InvalidInputError, match=r"must be \(leader joint, ratio, offset"):
        ik.touch(surface, ("index",), couplings={"index_dip": "index_pip"})
    with pytest.raises(eh.InvalidInputError, match="both held and coupled"):
        ik.touch(surface, ("index",), couplings={"index_dip": ("index_pip", 0.67, 0.0)},
                 held={"index_dip": 0.0})


def test_the_kept_configuration_is_the_postures_own(hand):
    """HandCollisions keeps the last posture's configuration: a posture changed in one angle,
    or in place in the same array, or the same posture on another exo object, gets its own."""
    from exohand.grasp.collisions import urdf_configuration

    hx = eh.HandExo.maestro(hand)
    checker = HandCollisions(hand, Sphere(radius=0.02, mass=0.01), np.eye(4),
                             ("index", "thumb"), hx)
    q = {"index": np.radians([0.0, 30.0, 40.0, 20.0]),
         "thumb": np.radians([30.0, 15.0, 0.0, 25.0, 20.0])}
    first = checker._configuration(q, hx)
    assert np.array_equal(first, urdf_configuration(checker._model, hand, q, hx))
    assert checker._configuration(q, hx) is first  # kept
    q["index"][2] += 1e-9  # in place: the same array, another value
    moved = checker._configuration(q, hx)
    assert moved is not first
    assert np.array_equal(moved, urdf_configuration(checker._model, hand, q, hx))
    other = eh.HandExo.maestro(hand)  # another exo object: not the kept one's
    again = checker._configuration(q, other)
    assert again is not moved and np.array_equal(again, moved)


def _l_block(a: float = 0.06) -> eh.grasp.Mesh:
    """A thick L-shaped prism (non-convex: a BVH of triangles): arms 2.5 a long, a wide and tall."""
    return eh.grasp.Mesh(*l_prism(a), mass=0.5)


def _centre_gap(block, T, centre, radius):
    """-(depth of ``centre`` in the block + radius), from the block's own point query."""
    p = T[:3, :3].T @ (centre - T[:3, 3])
    depth = -block.signed_distance(p)
    assert depth > 0.0
    return -(depth + radius)


def test_a_link_in_a_non_convex_mesh_penetrates_it(hand):
    """The BVH's distance has no inside; the checks take the side at the link's centre."""
    block = _l_block()
    assert not block.convex and not block.collision_signed
    checks = HandCollisions(hand, block, np.eye(4), ("index", "thumb"))
    q = {f: np.zeros(len(hand.finger(f).joint_names)) for f in hand.finger_names}
    checks.pose_links(q)
    labels = [checks._pairs[k][1] for k in checks._object_pairs]
    j = labels.index("index_intermediate_0")
    k = checks._object_pairs[j]
    g = checks._geom.geometryObjects[checks._spheres[k][0]]
    link = checks._gdata.oMg[checks._spheres[k][0]]
    g.geometry.computeLocalAABB()  # (a capsule: its box's centre is its own)
    centre = link.act(np.asarray(g.geometry.aabb_center))
    radius = float(g.geometry.aabb_radius)
    T = np.eye(4)
    T[:3, :3] = link.rotation  # the arm along the link, whatever its axis
    T[:3, 3] = link.translation - link.rotation @ [0.03, 0.1, 0.03]  # its centre in the arm
    gaps, normals = checks.object_gaps(T)
    raw = pin.computeDistance(checks._geom, checks._gdata, k)
    assert raw.min_distance > 0.005  # coal: apart from the triangles (no inside)
    assert gaps[j] == pytest.approx(_centre_gap(block, T, centre, radius), abs=1e-12)
    eps = 1e-5  # moving the object along the way out frees the link at unit rate
    T2 = T.copy()
    T2[:3, 3] += eps * normals[j]
    assert (checks.object_gaps(T2)[0][j] - gaps[j]) / eps == pytest.approx(1.0, abs=1e-4)
    # clearance, every pair let through by coal's distance alone (allowed −1 m: the links
    # crossing the block's faces pass): it refuses a link whose centre is in the solid, at
    # that link's gap; without the side from the mesh it would refuse nothing
    inside, pairs = gaps[gaps < 0.0], checks._pairs
    checks._pairs = [(kind, label, -1.0) for kind, label, _ in pairs]
    checks.move_object(T)
    d, reason = checks.clearance(q)
    assert reason == "a hand link penetrates the object"
    assert np.min(np.abs(inside - d)) < 1e-12
    kept, checks._obj = checks._obj, None
    assert checks.clearance(q)[1] == ""
    checks._obj, checks._pairs = kept, pairs
    # the same link in the L's notch: inside the block's box, outside the solid: coal's gap
    T3 = np.eye(4)
    T3[:3, :3] = link.rotation
    T3[:3, 3] = link.translation - link.rotation @ [0.1, 0.1, 0.03]
    gaps, _ = checks.object_gaps(T3)
    raw = pin.computeDistance(checks._geom, checks._gdata, k)
    assert raw.min_distance > 0.0 and gaps[j] == pytest.approx(raw.min_distance, abs=1e-12)
    # far off, every gap is coal's own distance, positive
    T[:3, 3] += [0.0, 0.0, 0.5]
    gaps, _ = checks.object_gaps(T)
    assert (gaps > 0.2).all()


def test_the_palm_in_a_non_convex_mesh_reads_a_negative_distance_and_gets_out(hand):
    """The pose search's palm (palm-opposed types): its side from the mesh at its centre,
    and the search's resting step (object moved by −d along the normal) leaves the solid."""
    import coal

    from exohand.grasp.search import _Palm

    palm, block = _Palm(hand), _l_block(0.1)  # the palm's box: 85 x 19 x 63 mm
    centre = np.asarray(palm.placement.getTranslation())
    R = np.eye(3)
    c = centre - np.array([0.125, 0.05, 0.05])  # the box centred in the arm along x
    d, normal = palm.distance(block, c, R)
    raw = coal.distance(palm.shape, palm.placement, block.collision_geometry(),
                        coal.Transform3s(R, c), coal.DistanceRequest(), coal.DistanceResult())
    T = np.eye(4)
    T[:3, 3] = c
    assert raw > 0.0 and d == pytest.approx(_centre_gap(block, T, centre, palm._radius),
                                            abs=1e-12)
    eps = 1e-5
    assert (palm.distance(block, c + eps * normal, R)[0] - d) / eps == pytest.approx(1.0,
                                                                                     abs=1e-4)
    for _ in range(3):  # the object moved out along the normal, as the search rests it
        c = c - d * normal
        d, normal = palm.distance(block, c, R)
    assert block.signed_distance(centre - c) > 0.0 and d >= 0.0  # out, not stalled inside
    d, _ = palm.distance(block, c + [0.0, 0.0, 0.5], R)
    assert d > 0.3


@pytest.mark.parametrize("exo", [False, True], ids=["bare", "exo"])
def test_a_left_hand_s_searched_grasps_mirror_the_right_hand_s(exo):
    """The pose searched (the planner's default): the same seed and candidates give a left hand
    the right hand's plans mirrored — the same joint angles (1e-9 rad), the mirrored contacts
    in the hand frame (1e-9 m), the same capacities (1e-7 relative). Before the left hand was
    solved as the mirrored right one, they were up to 15 mm apart
    (benchmarks/mirror_search.py)."""
    right, left = eh.Hand.from_dimensions(), eh.Hand.from_dimensions(side="left")
    ball = Sphere(radius=0.021, mass=0.03)
    plans = [plan_grasps(h, ball, grasp="palmar_pinch", samples=6 if exo else 4, seed=0, mu=0.8,
                         mass=0.0, keep=4, hand_exo=eh.HandExo.maestro(h) if exo else None)
             for h in (right, left)]
    a, b = plans
    assert len(a) >= 2 and len(a) == len(b) and a.rejected == b.rejected
    for pa, pb in zip(a, b, strict=True):  # ranked by capacity, which mirrors: pair by rank
        for f in pa.q:
            np.testing.assert_allclose(pb.q[f], pa.q[f], rtol=0, atol=1e-9)
        for ca, cb in zip(pa.contacts, pb.contacts, strict=True):
            hand_a = pa.T_hand_object[:3, :3] @ ca.point + pa.T_hand_object[:3, 3]
            hand_b = pb.T_hand_object[:3, :3] @ cb.point + pb.T_hand_object[:3, 3]
            np.testing.assert_allclose(hand_b, M @ hand_a, rtol=0, atol=1e-9)
            np.testing.assert_allclose(pb.T_hand_object[:3, :3] @ cb.normal,
                                       M @ pa.T_hand_object[:3, :3] @ ca.normal, atol=1e-9)
        # (the capacity's programs stop at Clarabel's 1e-8: the mirrored inputs' last bits
        # move their answers by 1.4e-9 relative, measured)
        assert pb.capacity.mass == pytest.approx(pa.capacity.mass, rel=1e-7)
