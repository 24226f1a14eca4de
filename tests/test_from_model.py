"""Any Pinocchio hand: fingers and hands from a foreign model (the Allegro hand)."""

import numpy as np
import pinocchio as pin
import pytest

import exohand as eh
from exohand import assets, grasp

FINGERS = {"index": 0, "middle": 4, "ring": 8, "thumb": 12}  # the Allegro's joint blocks


@pytest.fixture(scope="module")
def allegro():
    path = (assets.example_robot_data_dir()
            / "example-robot-data/robots/allegro_hand_description/urdf/allegro_right_hand.urdf")
    model = pin.buildModelFromUrdf(str(path))
    spec = {name: {"joints": [f"joint_{k + i}.0" for i in range(4)], "base_frame": "palm_link",
                   "tip_frame": f"link_{k + 3}.0_tip"} for name, k in FINGERS.items()}
    return model, eh.Hand.from_model(model, fingers=spec)


def _split(model, hand, q_all):
    return {name: np.array([q_all[model.idx_qs[model.getJointId(j)]]
                            for j in hand.finger(name).joint_names]) for name in FINGERS}


def test_fingertips_and_jacobians_equal_pinocchio_on_the_allegro(allegro, rng):
    model, hand = allegro
    data = model.createData()
    for _ in range(20):
        q_all = rng.uniform(model.lowerPositionLimit, model.upperPositionLimit)
        q = _split(model, hand, q_all)
        pin.computeJointJacobians(model, data, q_all)
        pin.framesForwardKinematics(model, data, q_all)
        tips = hand.fingertips_in_hand(q)
        jac = hand.jacobians(q)
        forces = {n: rng.normal(size=3) for n in q}
        tau = hand.joint_torques(q, forces)
        for name, k in FINGERS.items():
            fid = model.getFrameId(f"link_{k + 3}.0_tip")
            np.testing.assert_allclose(tips[name], data.oMf[fid].translation, atol=1e-14)
            J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
            cols = [model.idx_vs[model.getJointId(j)] for j in hand.finger(name).joint_names]
            np.testing.assert_allclose(jac[name], J[:, cols], atol=1e-14)
            # τ = Jᵀ f with Pinocchio's own frame Jacobian, not ours.
            np.testing.assert_allclose(tau[name], J[:, cols].T @ forces[name], atol=1e-14)


def test_distal_direction_points_along_the_last_phalanx(allegro, rng):
    """Whatever the Allegro's own frames, distal_direction runs from the last joint to the tip."""
    model, hand = allegro
    data = model.createData()
    q_all = rng.uniform(model.lowerPositionLimit, model.upperPositionLimit)
    q = _split(model, hand, q_all)
    pin.framesForwardKinematics(model, data, q_all)
    for name, k in FINGERS.items():
        finger = hand.finger(name)
        joint = data.oMi[model.getJointId(f"joint_{k + 3}.0")].translation
        tip = data.oMf[model.getFrameId(f"link_{k + 3}.0_tip")].translation
        expected = (tip - joint) / np.linalg.norm(tip - joint)
        np.testing.assert_allclose(finger.T_hand_base[:3, :3] @ finger.distal_direction(q[name]),
                                   expected, atol=1e-12)
    # Flexion joints are found by their axes, not by exohand's joint names: the index's last
    # three joints flex in one plane, its first is the ab/ad.
    index = hand.finger("index")
    assert index.has_planar_flexion
    assert index.distal_flexion(np.array([0.3, 0.1, 0.2, 0.3])) == pytest.approx(0.6)


def test_grasp_analysis_on_the_allegro(allegro, rng):
    """The grasp code takes any such hand: a tripod at three fingertips of the Allegro."""
    model, hand = allegro
    q = {"index": np.array([0.0, 0.8, 0.6, 0.5]), "middle": np.array([0.0, 0.8, 0.6, 0.5]),
         "thumb": np.array([1.2, 0.4, 0.6, 0.6])}
    tips = hand.fingertips_in_hand(q)
    centre = np.mean(list(tips.values()), axis=0)
    contacts = [grasp.Contact(p - centre, centre - p, mu=0.8, finger=n) for n, p in tips.items()]
    assert grasp.hand_manipulability(hand, q, point="tip") > 0.0
    assert grasp.force_closure(contacts) and grasp.ferrari_canny(contacts) > 0.1
    w = grasp.gravity_wrench(0.1, [0, 0, -9.81])
    res = grasp.distribute_forces(contacts, mass=0.1, gravity=[0, 0, -9.81],
                                  disturbances=False)["gravity"]
    assert res.feasible
    assert np.max(np.abs(grasp.grasp_matrix(contacts) @ res.forces.ravel() + w)) < 1e-9
    assert all(grasp.in_cone(c, f) for c, f in zip(contacts, res.forces, strict=True))
    # its capacity with its own joints at the human's budget (a bare hand: no exo)
    cap = grasp.capacity(contacts, gravity=[0, 0, -9.81], hand_exo=hand, q=q, point="tip")
    assert 0.0 < cap.mass < float("inf") and cap.binding


def test_bad_chains_are_refused(allegro):
    model, _ = allegro
    with pytest.raises(eh.InvalidInputError, match="unknown joint 'joint_99.0'"):
        eh.Finger.from_model(model, joints=["joint_99.0"], base_frame="palm_link",
                             tip_frame="link_3.0_tip")
    with pytest.raises(eh.ModelError, match="are not a serial chain"):
        eh.Finger.from_model(model, joints=["joint_0.0", "joint_5.0"], base_frame="palm_link",
                             tip_frame="link_3.0_tip")
    with pytest.raises(eh.InvalidInputError, match="unknown frame 'nail'"):
        eh.Finger.from_model(model, joints=["joint_0.0"], base_frame="nail",
                             tip_frame="link_3.0_tip")
    with pytest.raises(eh.InvalidInputError, match="has unknown keys"):
        eh.Hand.from_model(model, fingers={"index": {"joints": [], "colour": "red"}})


def test_hand_ik_puts_the_allegro_tips_on_reachable_targets(allegro, rng):
    """HandIK on a hand it did not write: positions, and positions with distal directions."""
    from exohand.hand.hand_ik import HandIK

    model, hand = allegro
    ik = HandIK(hand, point="tip")
    worst = worst_angle = 0.0
    for _ in range(6):
        q_all = rng.uniform(model.lowerPositionLimit, model.upperPositionLimit)
        q = _split(model, hand, q_all)
        tips = hand.fingertips_in_hand(q)
        sol = ik.solve(tips)
        for f, qf in sol.q.items():
            assert hand.finger(f).within_limits(qf)
            np.testing.assert_allclose(hand.fingertip_in_hand(f, qf), tips[f], atol=1e-6)
        worst = max(worst, max(sol.position_errors.values()))
        # Position + distal direction (5 conditions on 4 joints: exact where the target
        # posture itself is reachable, as here), from a start near it.
        dirs = {f: hand.finger(f).T_hand_base[:3, :3] @ hand.finger(f).distal_direction(qf)
                for f, qf in q.items()}
        start = {f: np.clip(qf + 0.2, hand.finger(f).lower, hand.finger(f).upper)
                 for f, qf in q.items()}
        sol = ik.solve(tips, directions=dirs, q0=start)
        worst = max(worst, max(sol.position_errors.values()))
        worst_angle = max(worst_angle, max(sol.direction_angles.values()))
    assert worst < 1e-6
    assert worst_angle < 1e-9  # [rad]
    with pytest.raises(eh.ModelError, match="normals need exohand's palmar axis"):
        ik.solve(tips, normals={"index": [0.0, 0.0, 1.0]})


def test_finger_ik_on_a_from_model_finger_lands_on_pinocchios_own_tip(allegro):
    """Finger.ik (placo on a URDF written from the chain) puts the Allegro fingertip on
    reachable targets with the distal direction asked for; checked on the original model."""
    model, hand = allegro
    data = model.createData()
    finger = hand.finger("index")
    palm, tip = model.getFrameId("palm_link"), model.getFrameId("link_3.0_tip")
    rng = np.random.default_rng(3)
    mid = 0.5 * (finger.lower + finger.upper)
    for _ in range(10):
        q_true = finger.lower + rng.uniform(0.1, 0.9, 4) * (finger.upper - finger.lower)
        q_all = pin.neutral(model)
        for j, v in zip(finger.joint_names, q_true, strict=True):
            q_all[model.idx_qs[model.getJointId(j)]] = v
        pin.framesForwardKinematics(model, data, q_all)
        T = data.oMf[palm].inverse() * data.oMf[tip]  # the tip in the finger's base frame
        target = T.translation
        r = finger.ik(target, distal_direction=finger.distal_direction(q_true), q0=mid)
        assert r.converged and r.method == "placo"
        q_all2 = pin.neutral(model)
        for j, v in zip(finger.joint_names, r.q, strict=True):
            q_all2[model.idx_qs[model.getJointId(j)]] = v
        pin.framesForwardKinematics(model, data, q_all2)
        reached = (data.oMf[palm].inverse() * data.oMf[tip]).translation
        assert np.linalg.norm(reached - target) < 1e-10
        assert r.flexion_error < 1e-10


# ---------------------------------------------------------------- planning on the Allegro
R_TIP = 0.012  # [m] the Allegro's fingertip sphere (its URDF's <collision>)


@pytest.fixture(scope="module")
def allegro_padded():
    """The Allegro with its own collision shapes, a pad frame on each fingertip sphere's
    palmar side and that side given (+x of the tip frame: where the tip moves as the last
    joint flexes)."""
    root = assets.example_robot_data_dir()
    path = root / "example-robot-data/robots/allegro_hand_description/urdf/allegro_right_hand.urdf"
    model, geom = pin.buildModelsFromUrdf(str(path), package_dirs=[str(root)],
                                          geometry_types=pin.COLLISION)
    for k in FINGERS.values():
        tip = model.getFrameId(f"link_{k + 3}.0_tip")
        frame = model.frames[tip]
        model.addFrame(pin.Frame(f"link_{k + 3}.0_pad", frame.parentJoint, tip,
                                 frame.placement * pin.SE3(np.eye(3), np.array([R_TIP, 0, 0])),
                                 pin.FrameType.OP_FRAME))
    spec = {name: {"joints": [f"joint_{k + i}.0" for i in range(4)], "base_frame": "palm_link",
                   "tip_frame": f"link_{k + 3}.0_tip", "pad_frame": f"link_{k + 3}.0_pad",
                   "palmar_axis": [1.0, 0.0, 0.0]} for name, k in FINGERS.items()}
    return model, geom, spec, eh.Hand.from_model(model, fingers=spec, geometry=geom)


def test_the_allegro_plans_a_tripod_on_its_own_collision_shapes(allegro_padded):
    """Three fingers on a 90 mm sphere set where a tripod posture's palmar lines meet:
    force-closure plans, every pad on the surface (checked on the Allegro's own model) and
    facing it, and no link in the sphere or in another finger (its own boxes and spheres)."""
    from exohand.grasp import Sphere, plan_grasps

    model, geom, _, hand = allegro_padded
    shape = {"index": [-0.08, 0.48, 0.78, 0.63], "middle": [0.19, 0.71, 0.43, 0.94],
             "thumb": [1.38, 0.15, 0.31, 0.64]}
    T = np.eye(4)
    T[:3, 3] = [0.0665, 0.0247, 0.0109]  # [m]
    sphere = Sphere(radius=0.045, mass=0.05)
    plans = plan_grasps(hand, sphere, T_hand_object=T, fingers=("thumb", "index", "middle"),
                        mu=0.8, samples=2, seed=0, keep=1, gravity=(0.0, 0.0, -9.81),
                        preshape=shape, spread=0.2)
    assert len(plans) >= 1, plans.why
    data = model.createData()
    ball = geom.copy()
    obj = ball.addGeometryObject(pin.GeometryObject("sphere", 0, 0, pin.SE3(T),
                                                    sphere.collision_geometry()))
    for i in range(len(geom.geometryObjects)):
        ball.addCollisionPair(pin.CollisionPair(i, obj))
    gdata = pin.GeometryData(ball)
    for plan in plans:
        assert grasp.force_closure(plan.contacts)
        q_all = pin.neutral(model)
        for f, qf in plan.q.items():
            for j, v in zip(hand.finger(f).joint_names, qf, strict=True):
                q_all[model.idx_qs[model.getJointId(j)]] = v
        pin.framesForwardKinematics(model, data, q_all)
        for c in plan.contacts:
            k = FINGERS[c.finger]
            pad = data.oMf[model.getFrameId(f"link_{k + 3}.0_pad")]
            assert abs(np.linalg.norm(pad.translation - T[:3, 3]) - 0.045) < 5e-4
            inward = -c.point / np.linalg.norm(c.point)  # the sphere's own normal there
            assert np.degrees(np.arccos(min(1.0, float(c.normal @ inward)))) < 1.0
            palmar = pad.rotation @ np.array([1.0, 0.0, 0.0])
            assert float(palmar @ (T[:3, :3] @ inward)) > np.cos(np.radians(35.0))
        pin.computeDistances(model, data, ball, gdata, q_all)
        for n, pair in enumerate(ball.collisionPairs):
            g = ball.geometryObjects[pair.first]
            distal = model.names[g.parentJoint] in {f"joint_{k + 3}.0" for k in FINGERS.values()}
            assert gdata.distanceResults[n].min_distance >= (-1e-3 if distal else 0.0), g.name


def test_a_from_model_hand_without_collision_shapes_plans_and_says_so(allegro_padded):
    from exohand.grasp import Sphere, plan_grasps

    model, _, spec, _ = allegro_padded
    hand = eh.Hand.from_model(model, fingers=spec)
    T = np.eye(4)
    T[:3, 3] = [0.0665, 0.0247, 0.0109]
    with pytest.warns(UserWarning, match="no link was checked against the object"):
        plan_grasps(hand, Sphere(radius=0.045, mass=0.05), T_hand_object=T,
                    fingers=("thumb", "index"), samples=1, seed=0)
    with pytest.raises(eh.InvalidInputError, match="geometry must be a pinocchio.GeometryModel"):
        eh.Hand.from_model(model, fingers=spec, geometry="allegro.urdf")
    with pytest.raises(eh.InvalidInputError, match="palmar_axis must be"):
        eh.Finger.from_model(model, **{**spec["index"], "palmar_axis": [0.0, 0.0, 0.0]})


def test_a_sweep_with_mujocos_check_refuses_a_hand_without_a_urdf(allegro):
    """MuJoCo's check loads the hand's URDF: a Hand.from_model hand has none, so a sweep asking
    for the check is refused before it plans (not from a worker after planning)."""
    from exohand.errors import InvalidInputError
    from exohand.grasp import sweep as sw

    _, hand = allegro
    with pytest.raises(InvalidInputError, match="agreement=True needs a hand with a URDF"):
        sw.plan_sweep({"b": grasp.Sphere(0.02, mass=0.05)}, hand=hand, hands=("bare",),
                      agreement=True)
