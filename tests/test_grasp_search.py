"""The grasp types and the pose search (plan_grasps with T_hand_object=None).

Every plan is checked here by routes of its own: the pads' positions from the fingers' forward
kinematics at the plan's posture, put in the object frame by the plan's pose, must lie on the
object's surface and face its normal there; force closure and the capacity are recomputed.
"""

import math

import numpy as np
import pytest

import exohand as eh
from exohand import grasp
from exohand.grasp.objects import load
from exohand.grasp.types import GRASP_TYPES, GraspType


@pytest.fixture(scope="module")
def hand():
    return eh.Hand.default()


@pytest.fixture(scope="module")
def golf():
    return load("golf_ball")


@pytest.fixture(scope="module")
def bare_pinches(hand, golf):
    """Palmar pinches of the golf ball, the pose searched, no exo (μ = 0.8), holding 30 g."""
    return grasp.plan_grasps(hand, golf, grasp="palmar_pinch", mass=0.03, mu=0.8, samples=24,
                             seed=0)


def _angle(a, b) -> float:
    return math.atan2(float(np.linalg.norm(np.cross(a, b))), float(a @ b))


def _check_on_surface(hand, obj, plan, fingers):
    T = plan.T_hand_object
    for c in plan.contacts:
        if c.finger == "palm":
            continue
        # the site the plan says the finger touches with (a pad: one of its pulp's sites)
        pad = hand.fingertip_in_hand(c.finger, plan.q[c.finger], point=plan.sites[c.finger])
        local = T[:3, :3].T @ (pad - T[:3, 3])
        assert abs(obj.signed_distance(local)) < 5e-4  # within 0.5 mm of the surface
        _, normal = obj.closest(local)
        assert _angle(normal, c.normal) < math.radians(1.0)  # the surface normal to 1°
    assert {c.finger for c in plan.contacts} >= set(fingers)


def test_grasp_types_follow_the_taxonomy():
    assert {"tip_pinch", "palmar_pinch", "tripod", "medium_wrap"} <= set(GRASP_TYPES)
    assert GRASP_TYPES["palmar_pinch"].model == "soft" and GRASP_TYPES["palmar_pinch"].torsion > 0
    assert GRASP_TYPES["tripod"].fingers == ("thumb", "index", "middle")
    wrap = GRASP_TYPES["medium_wrap"]
    assert wrap.palm and wrap.opposition == "palm" and wrap.contacts[-1] == "palm"
    for name, t in GRASP_TYPES.items():
        assert t.name == name and t.feix > 0 and t.description
        if len(t.contacts) == 2:  # two point contacts never resist a moment about their line
            assert t.model == "soft" and t.torsion > 0.0, name
    with pytest.raises(eh.InvalidInputError, match="two or more with the palm"):
        GraspType("one", ("index",))
    with pytest.raises(eh.InvalidInputError, match="contact model"):
        GraspType("two", ("thumb", "index"), model="sticky")


def test_the_search_finds_the_pose_and_every_pad_is_on_the_surface(hand, golf, bare_pinches):
    plans = bare_pinches
    assert len(plans) >= 1, plans.why
    caps = [p.capacity.mass for p in plans]
    assert caps == sorted(caps, reverse=True)  # ranked by capacity
    for plan in plans:
        assert plan.grasp == "palmar_pinch" and plan.preshape is not None
        lo, hi = plan.capacity.range
        assert lo <= 0.03 <= hi and plan.forces.feasible
        assert all(c.model == "soft" and c.torsion > 0.0 for c in plan.contacts)
        _check_on_surface(hand, golf, plan, ("thumb", "index"))
        assert grasp.force_closure(plan.contacts, com=golf.com)
        again = grasp.capacity(plan.contacts, com=golf.com, gravity=plan.gravity, hand_exo=hand,
                               q=plan.q, T_hand_object=plan.T_hand_object, point=plan.sites)
        assert again.mass == pytest.approx(plan.capacity.mass, rel=1e-6)
    # where the object sits was found, not given: the poses differ between plans
    if len(plans) > 1:
        assert not np.allclose(plans[0].T_hand_object, plans[1].T_hand_object)


def test_the_search_is_seeded(hand, golf, bare_pinches):
    again = grasp.plan_grasps(hand, golf, grasp="palmar_pinch", mass=0.03, mu=0.8, samples=24,
                              seed=0)
    assert again.rejected == bare_pinches.rejected
    for a, b in zip(again, bare_pinches, strict=True):
        np.testing.assert_array_equal(a.T_hand_object, b.T_hand_object)
        for f in a.q:
            np.testing.assert_array_equal(a.q[f], b.q[f])


def test_the_search_through_the_exo_keeps_every_module_in_its_rom(hand, golf):
    hx = eh.HandExo.maestro(hand)
    plans = grasp.plan_grasps(hand, golf, grasp="palmar_pinch", hand_exo=hx, mass=0.03, mu=0.8,
                              samples=48, seed=0)
    assert len(plans) >= 1, plans.why
    for plan in plans:
        assert plan.transmission is not None and plan.transmission >= 0.0
        assert plan.capacity.mass >= 0.03
        _check_on_surface(hand, golf, plan, ("thumb", "index"))
    # the same candidates at a mass above every kept capacity: each is refused for it
    kept = len(plans) + plans.rejected.get("ranked below the best kept", 0)
    heavy = grasp.plan_grasps(hand, golf, grasp="palmar_pinch", hand_exo=hx, mu=0.8,
                              mass=1.01 * plans[0].capacity.mass, samples=48, seed=0)
    assert len(heavy) == 0 and heavy.rejected["holds less than the mass"] >= kept


def test_a_palm_contact_takes_no_joint_torque(hand):
    """The palm is the hand's structure: its contact has no torque row, with or without exo."""
    hx = eh.HandExo.maestro(hand)
    q = {"thumb": np.array([0.5, 0.25, 0.0, 0.4, 0.35]), "index": np.array([0.0, 0.7, 0.8,
                                                                          0.5])}
    cs = [grasp.Contact([0.0, 0.02, 0.0], [0.0, -1.0, 0.0], mu=0.8, finger="thumb"),
          grasp.Contact([0.0, -0.02, 0.0], [0.0, 1.0, 0.0], mu=0.8, finger="palm")]
    forces = grasp.distribute_forces(cs, mass=0.01, gravity=[0.0, 0.0, -9.81], hand_exo=hx, q=q,
                                     T_hand_object=np.eye(4), disturbances=False)
    assert set(forces["gravity"].tau_finger) == {"thumb"}
    assert not any("palm" in name for name in forces["gravity"].binding)


def test_bad_search_inputs_are_refused(hand, golf):
    T = np.eye(4)
    T[:3, 3] = [0.09, 0.06, 0.01]
    with pytest.raises(eh.InvalidInputError, match="needs the searched pose"):
        grasp.plan_grasps(hand, golf, grasp="medium_wrap", T_hand_object=T)
    with pytest.raises(eh.InvalidInputError, match="grasp type"):
        grasp.plan_grasps(hand, golf, grasp="power_sphere_of_doom")
    with pytest.raises(eh.InvalidInputError, match="seed"):
        grasp.plan_grasps(hand, golf, seed=None)
    with pytest.raises(eh.InvalidInputError, match="mass"):
        grasp.plan_grasps(hand, golf, mass=-1.0)


def test_a_shipped_cylinder_gets_plans_of_two_types_through_the_exo(hand):
    """The issue's minimum, for its cylinder: through the exo, force-closure plans of two grasp
    types, each pad within 0.5 mm of the surface and facing its normal to 1°, each plan's
    capacity recomputed by the exo's limits. (Its box — the 20 mm cube — gets lateral pinches
    only, ``test_grasp_search_fit.py``; its mesh, the mug, the same: not met.)"""
    obj = load("mug_body")  # an 82 mm cylinder, 95 mm tall
    hx = eh.HandExo.maestro(hand, mode="full")
    for kind in ("palmar_pinch", "lateral"):
        plans = grasp.plan_grasps(hand, obj, grasp=kind, hand_exo=hx, mass=0.03, mu=0.8,
                                  samples=8, seed=0)
        assert len(plans) >= 1, (kind, plans.why)
        for plan in plans:
            _check_on_surface(hand, obj, plan, GRASP_TYPES[kind].fingers)
            assert grasp.force_closure(plan.contacts, com=obj.com)
            again = grasp.capacity(plan.contacts, com=obj.com, gravity=plan.gravity,
                                   hand_exo=hx, q=plan.q, T_hand_object=plan.T_hand_object,
                                   point=plan.sites)
            assert again.mass == pytest.approx(plan.capacity.mass, rel=1e-6)
            assert again.mass >= 0.03
