"""The side contact site and the lateral (key) pinch: a finger touching with its radial side."""

from __future__ import annotations

import math

import numpy as np
import pytest

import exohand as eh
from exohand import grasp
from exohand.grasp import search as S
from exohand.grasp.types import GRASP_TYPES, GraspType
from exohand.hand import anthropometry as A
from exohand.hand.sites import point_of, sites

LATERAL = GRASP_TYPES["lateral"]
# A posture whose thumb pad and index side face each other within 9° at 15 mm (the best of
# the 10-20 mm band of ``python benchmarks/preshape_search.py --site side``).
Q_INDEX = np.array([-0.42, 0.93, 1.41, 0.91])
Q_THUMB = np.array([0.47, 0.31, 0.0, 0.14, 0.5])


@pytest.fixture(scope="module")
def hand():
    return eh.Hand.default()


def test_the_side_site_sits_on_the_distal_phalanx_radial_skin():
    for side, radial in (("right", 1.0), ("left", -1.0)):
        h = eh.Hand.from_dimensions(side=side)
        geo = A.hand_geometry(hand_length=A.DEFAULT_HAND_LENGTH,
                              hand_breadth=A.DEFAULT_HAND_BREADTH, side=side)
        for name in ("index", "middle"):
            f = h.finger(name)
            distal = geo[name].links[-1]
            model = f.model
            frame = model.frames[model.getFrameId(f"{name}_side")]
            # in the distal link's frame: as far along as the pad, one radius towards the thumb
            assert model.names[frame.parentJoint] == f"{name}_dip"
            np.testing.assert_array_equal(
                frame.placement.translation,
                [A.PAD_FRACTION * distal.length, 0.0, radial * distal.radius])
            np.testing.assert_array_equal(f.facing_axis("side"), [0.0, 0.0, radial])
            np.testing.assert_array_equal(f.facing_axis("pad"), [0.0, 1.0, 0.0])
        with pytest.raises(eh.ModelError, match="'thumb' has no side contact site"):
            h.finger("thumb").fingertip(np.zeros(5), point="side")


@pytest.mark.parametrize("side", ["right", "left"])
def test_the_radial_side_faces_the_thumb(side):
    hand = eh.Hand.from_dimensions(side=side)
    # radial: from the middle finger towards the index finger and the thumb (the hand's own
    # layout, not the side site's sign)
    radial = hand.finger("index").T_hand_base[:3, 3] - hand.finger("middle").T_hand_base[:3, 3]
    assert radial @ (hand.finger("thumb").T_hand_base[:3, 3]
                     - hand.finger("middle").T_hand_base[:3, 3]) > 0.0
    for name in ("index", "middle"):
        f = hand.finger(name)
        R = f.T_hand_base[:3, :3] @ f.pose(np.zeros(4), f"{name}_distal")[:3, :3]
        # (within the fingers' rest abduction, 15° or less, of the hand's radial direction)
        assert (R @ f.facing_axis("side")) @ radial > 0.9 * np.linalg.norm(radial)
    # the posture's side faces the thumb's pad (the left hand's joint angles are the right's)
    u = S._palmar(hand, "index", Q_INDEX, "side")
    d = (hand.fingertip_in_hand("thumb", Q_THUMB, point="pad")
         - hand.fingertip_in_hand("index", Q_INDEX, point="side"))
    assert math.degrees(math.acos(u @ d / np.linalg.norm(d))) < 10.0


def test_the_side_jacobian_is_the_derivative_of_the_side_point(hand):
    f = hand.finger("index")
    rng = np.random.default_rng(3)
    for _ in range(10):
        q = rng.uniform(f.lower, f.upper)
        J = f.jacobian(q, point="side")
        h = 1e-6  # central differences: error ~ h² |p'''| ≈ 1e-12 · 0.1 m
        Jn = np.column_stack([(f.fingertip(q + h * e, point="side")
                               - f.fingertip(q - h * e, point="side")) / (2 * h)
                              for e in np.eye(f.nq)])
        np.testing.assert_allclose(J, Jn, atol=1e-9)
        # the batched chain gives the single-posture answer
        Q = np.array([q, q])
        np.testing.assert_allclose(f.fingertip(Q, point="side")[0],
                                   f.fingertip(q, point="side"), atol=1e-15)
        np.testing.assert_allclose(f.jacobian(Q, point="side")[0], J, atol=1e-15)


def test_a_site_per_finger_is_checked(hand):
    assert point_of({"index": "side"}, "index") == "side"
    with pytest.raises(eh.InvalidInputError, match="none for 'thumb'"):
        point_of({"index": "side"}, "thumb")
    assert sites(hand, {"index": "side"}) == {"index": "side", "middle": "pad", "thumb": "pad"}
    with pytest.raises(eh.InvalidInputError, match="fingers the hand does not have"):
        sites(hand, {"ring": "side"})
    with pytest.raises(eh.InvalidInputError, match="point\\['index'\\]"):
        sites(hand, {"index": "knuckle"})
    with pytest.raises(eh.ModelError, match="'thumb' has no side contact site"):
        sites(hand, {"thumb": "side"})
    with pytest.raises(eh.InvalidInputError, match="sides must be a tuple of the grasp's"):
        GraspType("bad", ("thumb", "index"), sides=("middle",))


def test_the_force_chain_takes_the_force_at_the_side(hand):
    hx = eh.HandExo.maestro(hand)
    f = np.array([0.0, 0.0, -1.0])  # the index pressing towards the thumb... and back
    q = {"index": Q_INDEX}
    side = hx.forces_to_motors(q, {"index": f}, point={"index": "side"})["index"]
    pad = hx.forces_to_motors(q, {"index": f}, point="pad")["index"]
    finger = hand.finger("index")
    h = 1e-6
    Jn = np.column_stack([(finger.fingertip(Q_INDEX + h * e, point="side")
                           - finger.fingertip(Q_INDEX - h * e, point="side")) / (2 * h)
                          for e in np.eye(4)])
    np.testing.assert_allclose(side.tau_finger, Jn.T @ (finger.T_hand_base[:3, :3].T @ f),
                               atol=1e-9)
    assert np.max(np.abs(side.tau_finger - pad.tau_finger)) > 1e-3  # the site matters


def test_lateral_is_the_taxonomy_key_pinch():
    assert LATERAL.feix == 16 and LATERAL.opposition == "side"
    assert LATERAL.points == {"thumb": "pad", "index": "side"}
    assert LATERAL.model == "soft" and LATERAL.torsion > 0.0
    assert GRASP_TYPES["tripod"].points == "pad"  # no side: one site for every finger


@pytest.fixture(scope="module")
def lateral_plans(hand):
    # a 12 mm thick plate (a thick key), laid between the posture's thumb pad and index side
    obj = grasp.Box((0.03, 0.03, 0.012), mass=0.02)
    pi = hand.fingertip_in_hand("index", Q_INDEX, point="side")
    pt = hand.fingertip_in_hand("thumb", Q_THUMB, point="pad")
    T = np.eye(4)
    T[:3, :3] = S._rotation_between(np.array([0.0, 0.0, 1.0]), (pi - pt) / np.linalg.norm(pi - pt))
    T[:3, 3] = 0.5 * (pi + pt)
    plans = grasp.plan_grasps(hand, obj, T_hand_object=T, grasp="lateral", samples=12, seed=0,
                              preshape={"index": Q_INDEX, "thumb": Q_THUMB})
    return obj, T, plans


def test_a_lateral_pinch_holds_the_plate_with_the_index_side(hand, lateral_plans):
    obj, T, plans = lateral_plans
    assert len(plans) >= 1, plans.why
    for plan in plans:
        assert plan.sites == {"thumb": "pad", "index": "side"} and plan.grasp == "lateral"
        for c in plan.contacts:
            site = plan.sites[c.finger]
            here = hand.fingertip_in_hand(c.finger, plan.q[c.finger], point=site)
            np.testing.assert_allclose(here, T[:3, :3] @ c.point + T[:3, 3], atol=1e-9)
            # the site's skin faces into the object within the planner's cone
            u = S._palmar(hand, c.finger, plan.q[c.finger], site)
            assert math.acos(np.clip(u @ (T[:3, :3] @ c.normal), -1, 1)) <= math.radians(35.0)
    # the guide's numbers (docs/guides/grasp.md): two plans, the best 255 g
    assert len(plans) == 2 and plans[0].capacity.mass == pytest.approx(0.2547, rel=1e-3)


def test_a_lateral_plans_finger_torques_are_taken_at_the_side(hand, lateral_plans):
    obj, T, plans = lateral_plans
    plan = plans[0]
    # the plan's disturbance set (its forces' friction reserve is sized by the set's largest load)
    options = {"mass": obj.mass, "com": obj.com, "gravity": plan.gravity, "hand_exo": hand,
               "q": plan.q, "T_hand_object": T}
    at_side = grasp.distribute_forces(plan.contacts, point=plan.sites, **options)["gravity"]
    at_pad = grasp.distribute_forces(plan.contacts, point="pad", **options)["gravity"]
    np.testing.assert_allclose(at_side.tau_finger["thumb"], plan.forces["gravity"].tau_finger[
        "thumb"], atol=1e-9)
    # the budget does not bind here: the same contact forces, whose torques differ by the
    # two sites' Jacobians (finite differences, not the planner's)
    np.testing.assert_allclose(at_side.forces, at_pad.forces, atol=1e-9)
    finger, q = hand.finger("index"), plan.q["index"]
    h = 1e-6

    def jac(site):
        return np.column_stack([(finger.fingertip(q + h * e, point=site)
                                 - finger.fingertip(q - h * e, point=site)) / (2 * h)
                                for e in np.eye(4)])

    k = [c.finger for c in plan.contacts].index("index")
    f_hand = T[:3, :3] @ at_side.forces[k][:3]  # the index's force on the object, hand frame
    f_base = finger.T_hand_base[:3, :3].T @ f_hand
    np.testing.assert_allclose(at_side.tau_finger["index"] - at_pad.tau_finger["index"],
                               (jac("side") - jac("pad")).T @ f_base, atol=1e-8)
    assert np.max(np.abs(at_side.tau_finger["index"] - at_pad.tau_finger["index"])) > 1e-4


@pytest.fixture(scope="module")
def exo_lateral(hand):
    hx = eh.HandExo.maestro(hand)
    obj = grasp.Sphere(radius=0.025, mass=0.03)
    plans = grasp.plan_grasps(hand, obj, grasp="lateral", hand_exo=hx, mu=0.8, samples=8, seed=0)
    return hx, obj, plans


def test_through_the_exo_the_side_site_sets_the_capacity(hand, exo_lateral):
    hx, obj, plans = exo_lateral
    assert len(plans) == 3, plans.why  # benchmarks/lateral_agreement.py's 50 mm rows
    index_binds = 0
    for plan in plans:
        options = {"com": obj.com, "gravity": plan.gravity, "hand_exo": hx, "q": plan.q,
                   "T_hand_object": plan.T_hand_object}
        at_side = grasp.capacity(plan.contacts, point=plan.sites, **options)
        assert at_side.mass == plan.capacity.mass  # the plan's own, recomputed
        at_pad = grasp.capacity(plan.contacts, point="pad", **options)
        if any(b.startswith("torque limit of index_exo") for b in at_side.binding):
            # an index drive's limit binds: the index's Jacobian at its pad is another capacity
            index_binds += 1
            assert abs(at_pad.mass - at_side.mass) > 1e-3 * at_side.mass
        else:  # only the thumb's drives and the cones bind: the index's site does not matter
            assert abs(at_pad.mass - at_side.mass) < 1e-6 * at_side.mass
    assert index_binds >= 1  # (the third plan: the index's MCP ab/ad drive)


def test_mujoco_holds_a_lateral_plan_below_its_claim(hand, exo_lateral):
    hx, obj, plans = exo_lateral
    plan = plans[-1]  # 120.6 g claimed: it agrees (benchmarks/lateral_agreement.py)
    check = grasp.check_grasp(plan, obj, hand=hand, hand_exo=hx, mass=0.9 * plan.capacity.mass)
    assert check.held, check


def test_a_hold_run_opens_a_side_contact_off_the_object(hand, exo_lateral):
    from exohand.grasp.collisions import HandCollisions
    from exohand.testbed.hand_hold import opened

    hx, obj, plans = exo_lateral
    for plan in plans:
        q = opened(plan, hx)
        c = plan.T_hand_object[:3, 3]
        side = hand.fingertip_in_hand("index", q["index"], point="side")
        # (the flexion opening alone left it 1.1-5.4 mm off, a link 0.34 mm inside the ball)
        assert np.linalg.norm(side - c) - obj.radius > 4e-3
        checker = HandCollisions(hand, obj, plan.T_hand_object, LATERAL.fingers, hx,
                                 soft_tissue=0.0)
        assert checker.clearance(q, hx)[0] > 1e-3
