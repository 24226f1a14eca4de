"""The pulp's contact sites: a pad that touches where its skin faces the surface."""

from __future__ import annotations

import math

import numpy as np
import pytest

import exohand as eh
from exohand import grasp
from exohand.grasp import search as S
from exohand.grasp.types import GRASP_TYPES
from exohand.hand import anthropometry as A
from exohand.hand.sites import POINTS, PULP, sites


@pytest.fixture(scope="module")
def hand():
    return eh.Hand.default()


@pytest.mark.parametrize("side", ["right", "left"])
def test_each_pulp_site_sits_on_the_distal_skin_facing_out(side):
    h = eh.Hand.from_dimensions(side=side)
    geo = A.hand_geometry(hand_length=A.DEFAULT_HAND_LENGTH,
                          hand_breadth=A.DEFAULT_HAND_BREADTH, side=side)
    radial = 1.0 if side == "right" else -1.0
    pitch, roll = math.radians(A.PAD_PITCH_DEG), math.radians(A.PAD_ROLL_DEG)
    for name in h.finger_names:
        f, distal = h.finger(name), geo[name].links[-1]
        r, length = distal.radius, distal.length
        model = f.model
        for site in A.PULP_SITES:
            frame = model.frames[model.getFrameId(f"{name}_{site}")]
            assert model.names[frame.parentJoint] == f.joint_names[-1]
            p = np.array(frame.placement.translation)
            u = f.facing_axis(site)
            # on the skin: one radius from the axis segment (the end sphere's centre for the
            # distal site), and facing straight out of it
            centre = np.array([min(p[0], length), 0.0, 0.0])
            assert np.linalg.norm(p - centre) == pytest.approx(r, abs=1e-15)
            np.testing.assert_allclose(u, (p - centre) / r, atol=1e-15)
        # the angles named: the distal site tilted towards the tip, the others rolled
        np.testing.assert_allclose(f.facing_axis("pad_distal"),
                                   [math.sin(pitch), math.cos(pitch), 0.0], atol=1e-15)
        np.testing.assert_allclose(f.facing_axis("pad_radial"),
                                   [0.0, math.cos(roll), radial * math.sin(roll)], atol=1e-15)
        np.testing.assert_allclose(f.facing_axis("pad_ulnar"),
                                   [0.0, math.cos(roll), -radial * math.sin(roll)], atol=1e-15)
        q = np.zeros(f.nq)
        assert f.fingertip(q, point="pad_distal")[0] > f.fingertip(q, point="tip")[0]


def test_a_pulp_site_is_a_site_everywhere(hand):
    assert set(PULP) <= set(POINTS) and PULP[0] == "pad"
    assert sites(hand, "pad_distal") == "pad_distal"
    assert sites(hand, {"thumb": "pad_radial", "index": "side"})["thumb"] == "pad_radial"
    q = {f: np.full(hand.finger(f).nq, 0.3) for f in ("thumb", "index")}
    f = hand.finger("index")
    # its Jacobian is the derivative of its point (finite differences, not Pinocchio's)
    h = 1e-6
    J = np.column_stack([(f.fingertip(q["index"] + h * e, point="pad_distal")
                          - f.fingertip(q["index"] - h * e, point="pad_distal")) / (2 * h)
                         for e in np.eye(4)])
    np.testing.assert_allclose(f.jacobian(q["index"], point="pad_distal"), J, atol=1e-8)
    # and the force chain takes the force there: the torques differ from the pad's by the
    # two Jacobians' difference
    force = np.array([0.0, -1.0, 0.2])
    np.testing.assert_allclose(
        f.joint_torques(q["index"], force, point="pad_distal")
        - f.joint_torques(q["index"], force, point="pad"),
        (J - f.jacobian(q["index"], point="pad")).T @ force, atol=1e-8)
    with pytest.raises(eh.InvalidInputError, match="pad_distal"):
        f.fingertip(q["index"], point="pad_middle")


def test_the_grasp_ik_touches_with_the_site_it_is_given(hand, monkeypatch):
    # This start has the pads 12 mm inside the sphere. With phase one's trust region the
    # collision constraint then pushes the object out faster than the capped pull brings it
    # back, and pad_distal's solve stops at the drift limit (measured); the planner's starts are
    # opened and lifted clear of the links first (search._opened, _clear_start). The site
    # choice is what is tested here: full-length aims.
    monkeypatch.setattr(S, "_AIM_STEP", None)
    obj = grasp.Sphere(radius=0.025, mass=0.03)
    gtype = GRASP_TYPES["palmar_pinch"]
    ik = S.GraspIK(hand, obj, point=gtype.points, pulp=True)
    q0 = {"thumb": np.array([0.4, 0.3, 0.0, 0.3, 0.4]), "index": np.array([0.0, 0.6, 0.6, 0.3])}
    pads = [hand.fingertip_in_hand(f, q0[f], point="pad_distal") for f in ("thumb", "index")]
    T0 = np.eye(4)
    T0[:3, 3] = 0.5 * (pads[0] + pads[1])
    held = {}
    # (from this start the pad's solve leaves the thumb 7 mm off: each of the others reaches)
    for site in ("pad_distal", "pad_radial", "pad_ulnar"):
        sol = ik.solve(T0, q0, held, ("thumb", "index"), cone=math.radians(35.0),
                       facing=math.radians(10.0), sites={"thumb": site, "index": site})
        assert sol.sites == {"thumb": site, "index": site} and not sol.failed
        for f in ("thumb", "index"):
            # the contact is that site's point, on the surface (the planner's 1e-6 m)
            p = sol.T_hand_object[:3, :3] @ sol.points[f] + sol.T_hand_object[:3, 3]
            here = hand.fingertip_in_hand(f, sol.q[f], point=site)
            assert sol.position_errors[f] <= 1e-6
            assert np.linalg.norm(p - here) <= 1e-6
            # its facing is the site's own
            u = S._palmar(hand, f, sol.q[f], site)
            n = sol.T_hand_object[:3, :3] @ sol.normals[f]
            assert math.acos(np.clip(u @ n, -1, 1)) == pytest.approx(sol.normal_angles[f],
                                                                      abs=1e-9)
    with pytest.raises(eh.InvalidInputError, match="sites"):
        ik.solve(T0, q0, held, ("thumb", "index"), cone=0.6, facing=0.1,
                 sites={"thumb": "side"})
    without = S.GraspIK(hand, obj, point=gtype.points)
    with pytest.raises(eh.InvalidInputError, match="sites"):
        without.solve(T0, q0, held, ("thumb", "index"), cone=0.6, facing=0.1,
                      sites={"thumb": "pad_distal"})


def test_after_phase_one_a_pad_goes_on_with_its_best_facing_site(hand, monkeypatch):
    obj = grasp.Sphere(radius=0.025, mass=0.03)
    ik = S.GraspIK(hand, obj, point="pad", pulp=True)
    q0 = {"thumb": np.array([0.4, 0.3, 0.0, 0.3, 0.4]), "index": np.array([0.0, 0.6, 0.6, 0.3])}
    pads = [hand.fingertip_in_hand(f, q0[f], point="pad_distal") for f in ("thumb", "index")]
    T0 = np.eye(4)
    T0[:3, 3] = 0.5 * (pads[0] + pads[1])
    used = {"thumb": "pad", "index": "pad"}
    # one free step: the state the choice is made in (recorded without the closing stage,
    # which takes a step of its own first, and the object's trust region)
    monkeypatch.setattr(S, "_CLOSE_WEIGHT", None)
    monkeypatch.setattr(S, "_OBJECT_STEP", None)
    ik.solve(T0, q0, {}, ("thumb", "index"), cone=0.6, facing=0.17, max_iterations=1,
             sites=dict(used))
    q = {f: np.array([ik._robot.get_joint(j) for j in hand.finger(f).joint_names])
         for f in ("thumb", "index")}
    T = np.array(ik._robot.get_T_world_frame(ik._obstacle))
    changed = ik._face_with_pulp(used, ("thumb", "index"))
    # the angles, independently: each site's facing (Finger's) against the inward normal at
    # the surface point nearest it (the object's own query)
    for f in ("thumb", "index"):
        angles = {}
        for site in PULP:
            p = hand.fingertip_in_hand(f, q[f], point=site)
            n = T[:3, :3] @ obj.closest(T[:3, :3].T @ (p - T[:3, 3]))[1]
            u = S._palmar(hand, f, q[f], site)
            angles[site] = math.acos(np.clip(u @ n, -1.0, 1.0))
        assert used[f] == min(angles, key=angles.get), angles
    # (from this start both fingertips are tilted onto the ball: the distal sites win)
    assert changed and used == {"thumb": "pad_distal", "index": "pad_distal"}


# (The 50 mm cylinder's tip pinch was the first case; since phase one's closing stage
# (twelfth pass) it finds no plan at 8 candidates, and the 20 mm cube's tip pinch, which had
# none before, finds two, both with a pulp site, and none with the pad alone.)
@pytest.mark.parametrize("name, kind", [("box_20mm", "tip_pinch"),
                                        ("cylinder_50mm", "palmar_pinch")])
def test_the_pose_search_pinches_with_the_pulp(hand, name, kind, monkeypatch):
    obj = grasp.sweep.sweep_objects()[name]
    options = {"grasp": kind, "mu": 0.8, "samples": 8, "seed": 0, "mass": 0.03}
    plans = grasp.plan_grasps(hand, obj, **options)
    assert plans, plans.why
    # a pad touched with another of its pulp's sites
    assert any(set(plan.sites.values()) - {"pad"} for plan in plans)
    for plan in plans:
        T = plan.T_hand_object
        for c in plan.contacts:
            site = plan.sites[c.finger]
            # the contact is that site's point at the plan's posture, on the surface, with
            # the surface's normal
            here = hand.fingertip_in_hand(c.finger, plan.q[c.finger], point=site)
            assert np.linalg.norm(T[:3, :3] @ c.point + T[:3, 3] - here) <= 1e-6
            assert abs(obj.signed_distance(c.point)) <= 5e-4
            n = obj.closest(c.point)[1]
            assert math.degrees(math.acos(np.clip(n @ c.normal, -1.0, 1.0))) <= 1.0
        # the plan's capacity is the one taken at its sites
        again = grasp.capacity(plan.contacts, com=obj.com, gravity=plan.gravity, hand_exo=hand,
                               q=plan.q, T_hand_object=T, point=plan.sites)
        assert again.mass == plan.capacity.mass
    monkeypatch.setattr(S, "PULP_SEARCH", False)  # the pad alone: fewer (the tip pinch none)
    assert len(grasp.plan_grasps(hand, obj, **options)) < len(plans)
