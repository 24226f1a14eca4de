import math

import numpy as np
import pytest

import exohand as eh
from exohand.hand import ik


@pytest.fixture(scope="module", params=["index", "middle"])
def finger(request):
    return eh.Hand.default().finger(request.param)


def test_round_trip_over_reachable_targets(finger, rng):
    q_true = finger.random_configurations(500, rng=rng)
    methods = set()
    for q in q_true:
        p, phi = finger.fingertip(q), finger.distal_flexion(q)
        res = finger.ik(p, distal_flexion=phi)
        assert res.converged, res
        assert np.linalg.norm(finger.fingertip(res.q) - p) < 1e-9
        assert abs(finger.distal_flexion(res.q) - phi) < 1e-9
        assert finger.within_limits(res.q)
        assert res.position_error < 1e-9 and res.flexion_error < 1e-9
        methods.add(res.method)
    assert methods == {"analytic"}  # every exactly reachable target takes the fast path


def test_placo_round_trip_and_agreement_with_analytic(finger, rng):
    for q in finger.random_configurations(200, rng=rng):
        p, phi = finger.fingertip(q), finger.distal_flexion(q)
        exact = finger.ik(p, distal_flexion=phi, method="analytic")
        assert exact.converged and exact.method == "analytic" and exact.iterations == 0
        start = finger.clip(exact.q + rng.uniform(-0.05, 0.05, 4))
        qp = finger.ik(p, distal_flexion=phi, method="placo", q0=start)
        assert qp.converged and qp.method == "placo" and qp.iterations > 0
        assert qp.position_error < 1e-9 and qp.flexion_error < 1e-9
        np.testing.assert_allclose(qp.q, exact.q, rtol=0, atol=1e-9)


def test_tip_proximal_to_the_abad_axis(finger):
    """With MCP and PIP strongly flexed the tip lies behind the ab/ad axis: the lateral
    direction flips, and ab/ad must not."""
    q = np.array([math.radians(20.0), math.radians(85.0), math.radians(110.0), math.radians(60.0)])
    p = finger.fingertip(q)
    assert p[0] < 0.0  # behind the MCP along the finger's x
    res = finger.ik(p, distal_flexion=finger.distal_flexion(q))
    assert res.converged and res.method == "analytic"
    np.testing.assert_allclose(res.q, q, atol=1e-12)


def _on_axis_posture(finger):
    """A posture whose tip lies on the ab/ad axis (P = 0): MCP 48°, PIP 76°, DIP solved from
    L1 cos θ_mcp + L2 cos(θ_mcp + θ_pip) + L3 cos(θ_mcp + θ_pip + θ_dip) = 0."""
    L1, L2, L3 = finger.segment_lengths
    mcp, pip = math.radians(48.0), math.radians(76.0)
    c = -(L1 * math.cos(mcp) + L2 * math.cos(mcp + pip)) / L3
    return np.array([0.0, mcp, pip, math.acos(c) - mcp - pip])


def test_on_the_abad_axis_abad_is_undetermined_and_kept(finger):
    q = _on_axis_posture(finger)
    assert finger.within_limits(q)
    p = finger.fingertip(q)
    assert math.hypot(p[0], p[2]) < 1e-12
    for abad in (-0.2, 0.0, 0.3):
        q0 = np.array([abad, 1.0, 0.5, 0.5])
        res = finger.ik(p, distal_flexion=finger.distal_flexion(q), q0=q0)
        assert res.converged and res.q[0] == pytest.approx(abad, abs=1e-15)
    # The task Jacobian (position rows + the flexion row) loses rank there.
    task = np.vstack([finger.jacobian(q), [0.0, 1.0, 1.0, 1.0]])
    assert np.linalg.matrix_rank(task, tol=1e-9) == 3


def test_within_a_millimetre_of_the_axis_is_still_exact(finger, rng):
    q = _on_axis_posture(finger)
    for d_mcp in (1e-3, -5e-3, 1e-2):
        qq = q + np.array([0.25, d_mcp, 0.0, 0.0])
        p = finger.fingertip(qq)
        assert math.hypot(p[0], p[2]) < 1e-3
        res = finger.ik(p, distal_flexion=finger.distal_flexion(qq), q0=np.zeros(4))
        assert res.converged and res.position_error < 1e-9


def test_weights_decide_the_trade_off_for_an_unreachable_target(finger):
    reach = sum(finger.segment_lengths)
    p = np.array([0.97 * reach, 0.0, 0.0])  # nearly straight ...
    phi = math.radians(80.0)  # ... with a strongly flexed distal phalanx: impossible
    low = finger.ik(p, distal_flexion=phi, weights=(1.0, 1.0, 1.0, 1e-5))
    high = finger.ik(p, distal_flexion=phi, weights=(1.0, 1.0, 1.0, 1e-1))
    for res in (low, high):
        assert not res.converged and np.all(np.isfinite(res.q)) and finger.within_limits(res.q)
    assert high.flexion_error < low.flexion_error
    assert high.position_error > low.position_error
    pos_heavy = finger.ik(p, distal_flexion=phi, weights=(1e2, 1e2, 1e2, 1e-3))
    assert pos_heavy.position_error < high.position_error


def test_unreachable_target_best_effort_and_strict(finger):
    reach = sum(finger.segment_lengths)
    p = np.array([0.2, 0.0, 0.0])
    res = finger.ik(p, distal_flexion=0.0)
    assert not res.converged and np.all(np.isfinite(res.q)) and finger.within_limits(res.q)
    # The best is the straight finger: a singular optimum, approached slowly, so within 0.5 mm.
    assert 0.2 - reach - 1e-12 <= res.position_error < 0.2 - reach + 5e-4
    with pytest.raises(eh.UnreachableTargetError, match=r"m from the workspace") as info:
        finger.ik(p, distal_flexion=0.0, strict=True)
    distance = float(str(info.value).split("the joint limits: ")[1].split(" m from")[0])
    assert 0.2 - reach - 1e-9 <= distance < 0.2 - reach + 5e-4


def test_position_only_target(finger, rng):
    q = finger.random_configurations(1, rng=rng)[0]
    res = finger.ik(finger.fingertip(q), q0=finger.clip(q + 0.1))
    assert res.converged and res.method == "placo" and res.flexion_error == 0.0


def test_thumb_position_and_direction(rng):
    thumb = eh.Hand.default().finger("thumb")
    for q in thumb.random_configurations(200, rng=rng):
        p, d = thumb.fingertip(q), thumb.distal_direction(q)
        res = thumb.ik(p, distal_direction=d, q0=thumb.clip(q + rng.uniform(-0.2, 0.2, 5)))
        assert res.converged, res
        assert res.position_error < 1e-9 and res.flexion_error < 1e-9
    with pytest.raises(eh.InvalidInputError, match="give distal_direction instead"):
        thumb.ik(p, distal_flexion=0.3)
    res = thumb.ik(p)  # position only: the two spare DOF stay near the warm start
    assert res.converged


def test_reduced_testbed_finger_planar_ik_and_jacobian():
    index = eh.Hand.default().finger("index")
    pen = index.reduced(held={"index_mcp_abad": 0.0, "index_dip": 0.0}, tip="index_distal")
    assert pen.nq == 2 and pen.joint_names == ("index_mcp", "index_pip")
    mcp, pip = np.meshgrid(np.linspace(-0.5, 1.5, 9), np.linspace(0.05, 1.9, 9))
    for q in np.stack([mcp.ravel(), pip.ravel()], axis=1):
        res = pen.ik(pen.fingertip(q))
        assert res.converged and res.method == "analytic"
        np.testing.assert_allclose(res.q, q, atol=1e-12)
        J2 = pen.planar_jacobian(q)
        h = 1e-6
        fd = np.stack([(pen.fingertip(q + h * e) - pen.fingertip(q - h * e))[:2] / (2 * h)
                       for e in np.eye(2)], axis=1)
        np.testing.assert_allclose(J2, fd, atol=1e-8)
    off_plane = pen.fingertip([0.3, 0.6]) + np.array([0.0, 0.0, 0.004])
    res = pen.ik(off_plane)
    assert not res.converged and res.position_error == pytest.approx(0.004, abs=1e-9)
    with pytest.raises(eh.InvalidInputError, match="follows from the fingertip position"):
        pen.ik(off_plane, distal_flexion=0.5)


def test_reduced_finger_with_abduction_held():
    index = eh.Hand.default().finger("index")
    pen = index.reduced(held={"index_mcp_abad": 0.2, "index_dip": 0.3}, tip="index_distal")
    q = np.array([0.4, 0.8])
    np.testing.assert_allclose(pen.fingertip(q), index.pose([0.2, 0.4, 0.8, 0.3],
                                                           "index_distal")[:3, 3], atol=1e-15)
    assert pen.distal_flexion(q) == pytest.approx(0.4 + 0.8 + 0.3)
    res = pen.ik(pen.fingertip(q))
    assert res.converged and res.method == "analytic"
    np.testing.assert_allclose(res.q, q, atol=1e-12)


def test_bad_inputs(finger):
    p = finger.fingertip(np.radians([0, 30, 30, 10]))
    with pytest.raises(eh.InvalidInputError, match="position contains NaN"):
        finger.ik([np.nan, 0.0, 0.0])
    with pytest.raises(eh.InvalidInputError, match=r"position must have shape \(3,\)"):
        finger.ik([0.0, 0.0])
    with pytest.raises(eh.InvalidInputError, match="weights must be >= 0"):
        finger.ik(p, weights=(1.0, 1.0, -1.0, 0.0))
    with pytest.raises(eh.InvalidInputError, match="unknown method 'newton'"):
        finger.ik(p, method="newton")
    with pytest.raises(eh.InvalidInputError, match="not both"):
        finger.ik(p, distal_flexion=0.1, distal_direction=[1.0, 0.0, 0.0])
    with pytest.raises(eh.InvalidInputError, match="distal_flexion must be finite"):
        finger.ik(p, distal_flexion=float("inf"))
    with pytest.raises(eh.InvalidInputError, match=r"q0 must have shape \(4,\)"):
        finger.ik(p, distal_flexion=0.1, q0=np.zeros(3))


def test_result_fields_and_defaults():
    index = eh.Hand.default().finger("index")
    res = ik.solve(index, index.fingertip(np.radians([5, 30, 40, 20])),
                   distal_flexion=math.radians(90.0))
    assert isinstance(res, ik.IKResult)
    assert res._fields == ("q", "position_error", "flexion_error", "converged", "iterations",
                           "method")
    assert ik.DEFAULT_WEIGHTS[3] == pytest.approx((1e-3 / math.radians(1.0)) ** 2)


def test_extreme_inputs_are_refused_not_overflowed(hand):
    """Values the fuzz tests reach (hypothesis mines the package's constants): a typed error
    or a finite answer, never an overflow."""
    index, thumb = hand.finger("index"), hand.finger("thumb")
    with pytest.raises(eh.InvalidInputError, match="position must lie within ±1e\\+100 m"):
        index.ik([1.34e154, 1.0, 1.0], distal_flexion=0.0)
    with pytest.raises(eh.InvalidInputError, match="q must lie within ±1e\\+06"):
        index.distal_flexion(np.full(4, 6e307))
    sol = thumb.ik([0.05, 0.02, 0.06], distal_direction=[7.7e153] * 3)  # only its direction
    assert np.all(np.isfinite(sol.q))
