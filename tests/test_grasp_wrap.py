"""A palm-opposed grasp (medium wrap) on a cylinder: the object on the palm, the phalanges' cores.

Before these two fixes no medium wrap was ever kept on any object of the sweep, bare hand or
exo (``docs/grasp_sweep.md``, issue 21): phase two of the grasp IK pins the object, so the
20-90 µm that phase one left between the palm's contact point and the surface stayed, and
every candidate was refused as "does not rest on the palm"; and nothing kept a touching
distal phalanx's far end out of a flat face (a cylinder's end), which it entered 2.2-3.6 mm,
past the planner's 2 mm soft-tissue allowance. Each test runs the search with the fix switched
off too, and shows the failure it fixes.
"""

import math

import numpy as np
import pytest

import exohand as eh
from exohand import grasp
from exohand.grasp import planner as P
from exohand.grasp import search as S
from exohand.grasp.collisions import HandCollisions
from exohand.grasp.types import GRASP_TYPES

WRAP = GRASP_TYPES["medium_wrap"]
SAMPLES = 8


@pytest.fixture(scope="module")
def hand():
    return eh.Hand.default()


@pytest.fixture(scope="module")
def cylinder():
    """A 50 mm cylinder, 100 mm long (the sweep's ``cylinder_50mm``)."""
    return grasp.Cylinder(radius=0.025, length=0.1, mass=0.1)


def _search(hand, obj, **flags):
    """plan_grasps(medium_wrap) with the search's switches set, and every GraspIK answer."""
    solved = []
    solve, saved = S.GraspIK.solve, {k: getattr(S, k) for k in flags}

    def recorded(self, *args, **kwargs):
        out = solve(self, *args, **kwargs)
        solved.append(out)
        return out

    S.GraspIK.solve = recorded
    try:
        for k, v in flags.items():
            setattr(S, k, v)
        plans = grasp.plan_grasps(hand, obj, grasp="medium_wrap", mass=0.03, mu=0.8,
                                  samples=SAMPLES, seed=0)
    finally:
        S.GraspIK.solve = solve
        for k, v in saved.items():
            setattr(S, k, v)
    return plans, solved


@pytest.fixture(scope="module")
def fixed(hand, cylinder):
    return _search(hand, cylinder)


def _distal_depths(hand, obj, answer) -> dict[str, float]:
    """How far each touching finger's distal phalanx is inside the object [m] (coal, its
    capsule's shapes: > 0 inside), at a GraspIK answer."""
    checker = HandCollisions(hand, obj, answer.T_hand_object, WRAP.fingers, None,
                             soft_tissue=P.SOFT_TISSUE, palm=True)
    checker.clearance(answer.q)
    depth = {}
    for k, (kind, label, _) in enumerate(checker._pairs):
        finger = label.split("_", 1)[0]
        if kind == "object" and label.startswith(f"{finger}_distal") and finger in answer.q:
            d = -float(checker._gdata.distanceResults[k].min_distance)
            depth[finger] = max(depth.get(finger, -math.inf), d)
    return depth


def test_a_wrap_on_a_cylinder_rests_it_on_the_palm_and_holds_it(hand, cylinder, fixed):
    plans, _ = fixed
    assert len(plans) >= 1, plans.rejected
    palm = S._Palm(hand)
    for plan in plans:
        T = plan.T_hand_object
        contact = {c.finger: c for c in plan.contacts}
        assert set(contact) == set(WRAP.contacts)
        # the palm's contact: on the surface, its normal the surface's, where the palm's face
        # touches the object (coal: the box and the object at distance 0 to 1e-9 m, the
        # contact within 1e-6 m of its witness point: coal's gjk_tolerance, 1e-6, bounds where
        # GJK puts the witness along a line contact; 1.3e-7 m measured on one plan)
        c = contact["palm"]
        gap, _, point = palm.nearest(cylinder, T[:3, 3], T[:3, :3])
        assert abs(gap) < 1e-9
        assert np.linalg.norm(T[:3, :3].T @ (point - T[:3, 3]) - c.point) < 1e-6
        # ... and the contact lies on the palm box's palmar (+y) face, inside its edges
        R_p = np.asarray(palm.placement.getRotation())
        local = R_p.T @ (T[:3, :3] @ c.point + T[:3, 3] - np.asarray(
            palm.placement.getTranslation()))
        half = np.asarray(palm.shape.halfSide)
        assert abs(local[1] - half[1]) < 1e-6  # (the same GJK tolerance)
        assert abs(local[0]) <= half[0] and abs(local[2]) <= half[2]
        # its inward normal (into the object) is the face's outward normal, +y of the palm
        assert float((R_p.T @ T[:3, :3] @ c.normal)[1]) > 0.999
        for f in WRAP.fingers:  # the pads (each at its pulp site) by forward kinematics,
            # on the surface
            pad = hand.fingertip_in_hand(f, plan.q[f], point=plan.sites[f])
            assert abs(cylinder.signed_distance(T[:3, :3].T @ (pad - T[:3, 3]))) < 1e-6
        assert plan.capacity.mass >= 0.03
        assert grasp.force_closure(plan.contacts, com=cylinder.com)


def test_without_the_palm_rest_no_wrap_rests_on_the_palm(hand, cylinder, fixed):
    plans, solved = _search(hand, cylinder, PALM_REST=False)
    assert len(plans) == 0
    assert plans.rejected.get("the object does not rest on the palm", 0) >= 3
    gaps = [a.position_errors["palm"] for a in solved if not a.failed]
    assert max(gaps) > 1e-5  # tens of µm: what phase two could not close
    # with it, on every answer whose pads reached the surface (where a pad cannot, its pull
    # moves the pinned object by up to 2 µm: refused for that pad)
    assert max(a.position_errors["palm"] for a in fixed[1] if not a.failed
               and max(v for f, v in a.position_errors.items() if f != "palm") < 1e-6
               ) <= S.POSITION_TOL


def test_a_touching_phalanx_presses_in_no_deeper_than_the_soft_tissue(hand, cylinder, fixed):
    _, solved = fixed
    deepest = max(max(_distal_depths(hand, cylinder, a).values()) for a in solved
                  if not a.failed and max(a.position_errors.values()) < 1e-6)
    # the core kept `margin` (1 mm) off the object: at most 2 - 0.1 mm in, and the
    # linearised constraint's overshoot (measured: 1.5 mm deepest, 0.4 mm inside the bound)
    assert deepest <= P.SOFT_TISSUE - S._CORE_SLACK + 1e-5
    _, before = _search(hand, cylinder, CORE=False)
    deepest = max(max(_distal_depths(hand, cylinder, a).values()) for a in before
                  if not a.failed and max(a.position_errors.values()) < 1e-6)
    assert deepest > P.SOFT_TISSUE  # without the core: past the allowance


def test_the_physics_check_takes_a_palm_grasp(hand, cylinder, fixed):
    """MuJoCo's check of a wrap: the palm's contact is the palm's own box (no pulp), its
    normal force measured like a finger's. (Before, check_grasp refused every palm plan:
    "hand has no finger of the plan's".)"""
    plan = fixed[0][0]
    check = grasp.check_grasp(plan, cylinder, hand=hand, mass=0.03)
    palm = [c.finger for c in plan.contacts].index("palm")
    assert len(check.closed_forces) == len(plan.contacts)
    assert check.closed_forces[palm] > 0.1  # [N] the object rests on the palm after closing
    # pressed into the palm (gravity and 10 m/s² more along it), the object stays put
    assert check.directions["-z"].success
    assert check.directions["-z"].contact_forces[palm] > check.closed_forces[palm]
