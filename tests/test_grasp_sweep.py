"""The planner over an object set (issue 21): one job per object × type × hand, on an executor."""

import json
import pickle

import numpy as np
import pytest

import exohand as eh
from exohand import grasp
from exohand.errors import InvalidInputError
from exohand.grasp import sweep as sw
from tests.fuzz_targets import _Serial  # an executor that runs each job at once, here


@pytest.fixture(scope="module")
def hand():
    return eh.Hand.default()


def test_a_sweep_cell_is_the_planners_own_answer(hand):
    """Each job is plan_grasps with the sweep's settings: the same plans and capacity as
    calling the planner directly, and the progress reports every job; with agreement=True
    its best plan's MuJoCo check is capacity_agreement's on that plan (the golf ball's own
    45.9 g is not the 30 g its plans hold: capacity_agreement refused such a plan as "not the
    object the plan grasps" before), and the docs block shows it."""
    objects = {"golf_ball": grasp.objects.load("golf_ball"),
               "box_20mm": grasp.Box((0.02, 0.02, 0.02), mass=0.05)}
    calls = []
    rows = sw.plan_sweep(objects, hand=hand, grasps=("palmar_pinch",), hands=("bare",),
                         samples=2, executor=_Serial(), progress=lambda d, n: calls.append(
                             (d, n)), agreement=True)
    assert list(rows) == [("golf_ball", "palmar_pinch", "bare"), ("box_20mm", "palmar_pinch",
                                                                   "bare")]
    assert calls == [(1, 2), (2, 2)]
    for (name, kind, _), cell in rows.items():
        plans = grasp.plan_grasps(hand, objects[name], grasp=kind, mass=0.03, mu=0.8,
                                  samples=2, seed=0)
        assert cell.kept == len(plans)
        assert cell.capacity == (plans[0].capacity.mass if plans else 0.0)
        assert cell.rejected == plans.rejected
        if not plans:
            assert cell.agreement is None
            continue
        assert objects[name].mass != 0.03
        direct = grasp.capacity_agreement(plans[0], objects[name], hand=hand)
        a = cell.agreement
        assert (a.holds_below, a.drops_above, a.holds_at_double, a.note) == (
            direct.holds_below, direct.drops_above, direct.holds_at_double, "")
        assert a.failed_below == direct.checks[0.9].failed
        assert a.holds_below == (not a.failed_below) and a.agrees == direct.agrees
        assert a.untouched == int((direct.checks[0.9].closed_forces <= 0.0).sum())
    assert rows["golf_ball", "palmar_pinch", "bare"].kept >= 1  # (the check can fail)
    settings = {"samples": 2, "mass": 0.03, "mu": 0.8, "seed": 0}
    data = json.loads(json.dumps(sw.to_json(rows, settings)))
    back, s = sw.from_json(data)
    assert s == settings and {k: (c.kept, c.capacity, c.agreement) for k, c in back.items()} == {
        k: (c.kept, c.capacity, c.agreement) for k, c in rows.items()}
    text = sw.markdown(back, s)
    golf = rows["golf_ball", "palmar_pinch", "bare"]
    # a cell with plans, and one without (the box: no palmar pinch in two candidates)
    assert f"| golf_ball | {golf.kept} ({1e3 * golf.capacity:.0f} g) |" in text
    assert rows["box_20mm", "palmar_pinch", "bare"].kept == 0
    assert "| box_20mm | 0 |" in text
    assert "two types or more: 0 of 2" in text
    # the agreement table: the golf ball's cell, the box's (no plan), and the count
    a = golf.agreement
    expect = ("agrees" if a.agrees else "holds at 1.5×" if a.holds_below
              else "drops at 0.9× (" + ", ".join(a.failed_below) + ")")
    assert f"| golf_ball | {expect}" in text and "| box_20mm | – |" in text
    assert f"Best plans MuJoCo agrees with: {int(a.agrees)} of 1 " in text
    # without agreement, no check and no table (an older file without the key reads as None)
    old = json.loads(json.dumps(sw.to_json(rows, settings)))
    for r in old["rows"]:
        del r["agreement"]
    assert all(c.agreement is None for c in sw.from_json(old)[0].values())
    assert "MuJoCo" not in sw.markdown(sw.from_json(old)[0], s)


def test_a_plan_the_check_cannot_simulate_is_reported_not_checked(hand, monkeypatch):
    """A claim of 0, inf or (×2) beyond the check's heaviest mass is not sent to MuJoCo: the
    cell says why, its flags are False, and the docs block counts it apart."""
    from exohand.grasp import physics

    ball = grasp.Sphere(0.025, mass=0.05)
    plans = grasp.plan_grasps(hand, ball, grasp="palmar_pinch", mass=0.03, mu=0.8, samples=2,
                              seed=0)
    assert plans, plans.why
    claim = plans[0].capacity.mass
    monkeypatch.setattr(physics, "MAX_CHECK_MASS", 0.5 * claim)  # 2 × the claim beyond it
    a = sw.check_plan(plans[0], ball, hand=hand)
    assert a.note == (f"not checked: 2 × the claim is beyond the check's {0.5 * claim:g} kg")
    assert (a.holds_below, a.drops_above, a.holds_at_double, a.failed_below) == (
        False, False, False, ())
    zero = plans[0]._replace(capacity=plans[0].capacity._replace(mass=0.0))
    assert sw.check_plan(zero, ball, hand=hand).note.startswith("not checked: the claim is 0")
    cell = sw.SweepCell(len(plans), claim, dict(plans.rejected), 1.0, a)
    text = sw.markdown({("ball", "palmar_pinch", "bare"): cell},
                       {"samples": 2, "mass": 0.03, "mu": 0.8, "seed": 0})
    assert "| ball | not checked |" in text
    assert "Best plans MuJoCo agrees with: 0 of 0; " in text
    assert "not checked (a claim of 0, inf or beyond the check's masses): 1." in text


def test_a_mesh_object_crosses_a_process_boundary():
    """A process pool pickles the objects it sends: a Mesh is rebuilt from its triangles."""
    egg = grasp.objects.load("egg")
    copy = pickle.loads(pickle.dumps(egg))
    p = np.array([0.01, 0.02, -0.01])
    assert copy.signed_distance(p) == egg.signed_distance(p)
    assert copy.mass == egg.mass and np.array_equal(copy.com, egg.com)
    assert np.array_equal(copy.vertices, egg.vertices) and np.array_equal(copy.faces, egg.faces)
    # its file travels too: the MuJoCo check builds the object from it
    assert copy.spec(friction=0.8) == egg.spec(friction=0.8)


def test_bad_sweep_inputs_are_refused(hand):
    with pytest.raises(InvalidInputError, match="grasp type"):
        sw.plan_sweep({"b": grasp.Sphere(0.02, mass=0.05)}, hand=hand, grasps=("fist",))
    with pytest.raises(InvalidInputError, match="hand"):
        sw.plan_sweep({"b": grasp.Sphere(0.02, mass=0.05)}, hand=hand, hands=("glove",))
    with pytest.raises(InvalidInputError, match="at least one"):
        sw.plan_sweep({}, hand=hand)
    with pytest.raises(InvalidInputError, match="objects"):
        sw.plan_sweep({"b": "a ball"}, hand=hand)
    with pytest.raises(InvalidInputError, match="dict of name"):
        sw.plan_sweep([grasp.Sphere(0.02, mass=0.05)], hand=hand)
    with pytest.raises(InvalidInputError, match="tuple of names"):
        sw.plan_sweep({"b": grasp.Sphere(0.02, mass=0.05)}, hand=hand, grasps="tripod")
    with pytest.raises(InvalidInputError, match="repeat"):
        sw.plan_sweep({"b": grasp.Sphere(0.02, mass=0.05)}, hand=hand, hands=("bare", "bare"))
    with pytest.raises(InvalidInputError, match="Executor"):
        sw.plan_sweep({"b": grasp.Sphere(0.02, mass=0.05)}, hand=hand, executor="pool")
    with pytest.raises(InvalidInputError, match="not a grasp sweep"):
        sw.from_json({"rows": [{"object": "b"}]})
    assert len(sw.sweep_objects()) == 17 + 3 * len(sw.SIZES)


def test_a_used_hand_and_exo_cross_a_process_boundary(hand):
    """pinocchio's Data pickles but does not unpickle ("input stream error"): a Finger
    rebuilds it, so a hand (and its exo) that has been used reaches a pool's workers intact,
    its read-only arrays still read-only."""
    hx = eh.HandExo.maestro(hand, mode="full")
    q = np.array([0.1, 0.5, 0.6, 0.3])
    hand.finger("index").jacobian(q)
    hx.modules["index"].exo_angles(q)
    h2, hx2 = pickle.loads(pickle.dumps(hand)), pickle.loads(pickle.dumps(hx))
    assert np.array_equal(h2.fingertip_in_hand("index", q, point="pad"),
                          hand.fingertip_in_hand("index", q, point="pad"))
    assert np.array_equal(h2.finger("index").jacobian(q), hand.finger("index").jacobian(q))
    assert np.array_equal(hx2.modules["index"].exo_angles(q), hx.modules["index"].exo_angles(q))
    assert not h2.finger("index").T_hand_base.flags.writeable
