"""A pinch's pads aimed across the object (search.OPPOSE), the chord, and the trust region.

The chord is checked against closed forms on primitives; the pinch on a pen (a thin cylinder)
against the plan's own geometry: each pad's contact normal within its friction cone of the
line between the two contacts, and the same search without the switch, which finds none.
"""

import math

import numpy as np
import pytest

import exohand as eh
from exohand import grasp
from exohand.grasp import search
from exohand.grasp.objects import load

TOL = 1e-8  # [m] the tracing stops within 1e-9 m of the surface; closest() projects onto it


def test_the_chord_of_a_sphere_is_its_closed_form():
    r, b = 0.02, 0.012
    ball = grasp.Sphere(r, mass=0.05)
    n = np.array([1.0, 0.0, 0.0])
    (entry, n_in), (exit_, n_out) = search._chord(ball, np.array([0.003, b, 0.0]), n, 0.1)
    half = math.sqrt(r * r - b * b)
    np.testing.assert_allclose(entry, [-half, b, 0.0], rtol=0, atol=TOL)
    np.testing.assert_allclose(exit_, [half, b, 0.0], rtol=0, atol=TOL)
    np.testing.assert_allclose(n_in, -entry / r, rtol=0, atol=1e-6)  # inward at either end
    np.testing.assert_allclose(n_out, -exit_ / r, rtol=0, atol=1e-6)


def test_the_chord_of_a_box_and_a_cylinder_and_a_miss():
    box = grasp.Box((0.04, 0.02, 0.01), mass=0.05)
    d = np.array([0.0, 0.6, 0.8])  # a slanted line through (0.001, 0, 0.002)
    c = np.array([0.001, 0.0, 0.002])
    (entry, n_in), (exit_, n_out) = search._chord(box, c, d, 0.2)
    s = (0.005 - c[2]) / d[2]  # it leaves through the top face z = +5 mm
    np.testing.assert_allclose(exit_, c + s * d, rtol=0, atol=TOL)
    np.testing.assert_allclose(n_out, [0.0, 0.0, -1.0], rtol=0, atol=1e-12)
    s = (-0.005 - c[2]) / d[2]
    np.testing.assert_allclose(entry, c + s * d, rtol=0, atol=TOL)
    np.testing.assert_allclose(n_in, [0.0, 0.0, 1.0], rtol=0, atol=1e-12)
    pen = load("pen")  # across its axis, 2 mm off it
    (entry, _), (exit_, _) = search._chord(pen, np.array([0.0, 0.002, 0.03]),
                                          np.array([1.0, 0.0, 0.0]), 0.3)
    half = math.sqrt(pen.radius ** 2 - 0.002 ** 2)
    np.testing.assert_allclose([entry, exit_], [[-half, 0.002, 0.03], [half, 0.002, 0.03]],
                               rtol=0, atol=TOL)
    assert search._chord(pen, np.array([0.0, 0.005, 0.0]), np.array([1.0, 0.0, 0.0]),
                        0.3) is None  # 5 mm off the axis of a 4 mm pen: no chord


@pytest.fixture(scope="module")
def pen_lateral():
    hand = eh.Hand.default()
    pen = load("pen")
    return hand, pen, grasp.plan_grasps(hand, pen, grasp="lateral", mass=0.03, mu=0.8,
                                        samples=8, seed=0)


def test_a_pen_pinched_from_either_side(pen_lateral):
    """Each kept plan's contacts: on the surface, and each normal within atan(μ) of the chord."""
    hand, pen, plans = pen_lateral
    assert len(plans) >= 1, plans.why()
    for plan in plans:
        p = {c.finger: c for c in plan.contacts}
        thumb, index = p["thumb"], p["index"]
        line = index.point - thumb.point
        line /= np.linalg.norm(line)
        for c, along in ((thumb, line), (index, -line)):
            assert math.acos(float(np.clip(c.normal @ along, -1, 1))) < math.atan(0.8)
            pad = hand.fingertip_in_hand(c.finger, plan.q[c.finger],
                                         point=plan.sites[c.finger])
            T = plan.T_hand_object
            assert abs(pen.signed_distance(T[:3, :3].T @ (pad - T[:3, 3]))) < 5e-4
        assert plan.capacity.mass >= 0.03


def _before_the_closing_stage(monkeypatch):
    """The search the tenth pass measured: before phase one's closing stage and the object's
    trust region (twelfth pass), which leave the pen one lateral pinch without the chord, and
    the marker 2 pinches with the aim's trust region against 3 without it."""
    monkeypatch.setattr(search, "_CLOSE_WEIGHT", None)
    monkeypatch.setattr(search, "_OBJECT_STEP", None)


def test_without_the_switch_the_pen_gets_no_lateral_pinch(pen_lateral, monkeypatch):
    hand, pen, _ = pen_lateral
    _before_the_closing_stage(monkeypatch)
    monkeypatch.setattr(search, "OPPOSE", False)
    plans = grasp.plan_grasps(hand, pen, grasp="lateral", mass=0.03, mu=0.8, samples=8,
                              seed=0)
    assert len(plans) == 0
    assert plans.rejected.get("not in force closure", 0) >= 1


def test_the_trust_region_keeps_more_marker_pinches(pen_lateral, monkeypatch):
    """Phase one aims each contact at most search._AIM_STEP away: without it a first step from
    the opened preshape carries a thin object through the pads (measured on the pen: 38 mm)."""
    hand = pen_lateral[0]
    _before_the_closing_stage(monkeypatch)
    marker = load("marker")
    kept, shipped = {}, search._AIM_STEP
    for step in (shipped, None):
        monkeypatch.setattr(search, "_AIM_STEP", step)
        kept[step] = len(grasp.plan_grasps(hand, marker, grasp="palmar_pinch", mass=0.03,
                                           mu=0.8, samples=8, seed=0))
    assert kept[shipped] > kept[None], kept
