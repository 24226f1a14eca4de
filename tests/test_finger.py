import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import exohand as eh
from exohand.hand.anthropometry import finger_geometry

from . import mdh

FINGER_NAMES = ("index", "middle", "thumb")


@pytest.mark.parametrize("name", FINGER_NAMES)
def test_urdf_kinematics_equal_independent_modified_dh(hand, name, rng):
    finger = hand.finger(name)
    geometry = finger_geometry(name)
    q = finger.random_configurations(1000, rng=rng)
    expected = np.array([mdh.fingertip(geometry, qi) for qi in q])
    single = np.array([finger.fingertip(qi) for qi in q])  # Pinocchio
    batch = finger.fingertip(q)  # vectorised closed form
    assert np.max(np.abs(single - expected)) < 1e-12
    assert np.max(np.abs(batch - expected)) < 1e-12


@pytest.mark.parametrize("side", ["right", "left"])
def test_left_hand_dh_matches(side, rng):
    hand = eh.Hand.from_dimensions(side=side)
    for name in FINGER_NAMES:
        finger = hand.finger(name)
        g = finger_geometry(name, side=side)
        q = finger.random_configurations(200, rng=rng)
        expected = np.array([mdh.fingertip(g, qi) for qi in q])
        assert np.max(np.abs(finger.fingertip(q) - expected)) < 1e-12


def test_zero_pose_lies_along_base_x(index):
    L = finger_geometry("index").segment_lengths
    np.testing.assert_allclose(index.fingertip(np.zeros(4)), [sum(L), 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(index.segment_lengths, L, rtol=0, atol=1e-15)


@pytest.mark.parametrize("joint", [1, 2, 3])
def test_positive_flexion_moves_tip_palmar(index, joint):
    for base in (np.zeros(4), np.radians([10.0, 20.0, 30.0, 10.0])):
        dq = np.zeros(4)
        dq[joint] = 1e-3
        delta = index.fingertip(base + dq) - index.fingertip(base)
        assert delta[1] > 0.0


def test_positive_abad_moves_tip_radial(index):
    delta = index.fingertip([1e-3, 0, 0, 0]) - index.fingertip(np.zeros(4))
    assert delta[2] > 0.0
    assert abs(delta[1]) < 1e-15


def test_left_hand_mirrors_right(rng):
    right = eh.Hand.from_dimensions(side="right")
    left = eh.Hand.from_dimensions(side="left")
    mirror = np.diag([1.0, 1.0, -1.0])
    for name in FINGER_NAMES:
        q = right.finger(name).random_configurations(100, rng=rng)
        pr = right.finger(name).fingertip(q)
        pl = left.finger(name).fingertip(q)
        np.testing.assert_allclose(pl, pr @ mirror, rtol=0, atol=1e-15)
        hr = right.fingertip_in_hand(name, q)
        hl = left.fingertip_in_hand(name, q)
        np.testing.assert_allclose(hl, hr @ mirror, rtol=0, atol=1e-15)
        Jr, Jl = right.finger(name).jacobian(q[0]), left.finger(name).jacobian(q[0])
        np.testing.assert_allclose(Jl, mirror @ Jr, rtol=0, atol=1e-15)


def _fd_jacobian(finger, q, h=1e-6):
    cols = []
    for i in range(finger.nq):
        dq = np.zeros(finger.nq)
        dq[i] = h
        cols.append((finger.fingertip(q + dq) - finger.fingertip(q - dq)) / (2 * h))
    return np.stack(cols, axis=1)


@pytest.mark.parametrize("name", FINGER_NAMES)
def test_jacobian_matches_central_differences(hand, name, rng):
    finger = hand.finger(name)
    for q in finger.random_configurations(200, rng=rng):
        J = finger.jacobian(q)
        J_fd = _fd_jacobian(finger, q)
        assert np.max(np.abs(J - J_fd)) <= 1e-6 * np.max(np.abs(J))


@pytest.mark.parametrize("name", FINGER_NAMES)
def test_batched_jacobian_equals_pinocchio(hand, name, rng):
    finger = hand.finger(name)
    q = finger.random_configurations(300, rng=rng)
    single = np.array([finger.jacobian(qi) for qi in q])
    np.testing.assert_allclose(finger.jacobian(q), single, rtol=0, atol=1e-15)
    p, J = finger.fingertip_and_jacobian(q[0])
    np.testing.assert_array_equal(p, finger.fingertip(q[0]))
    np.testing.assert_array_equal(J, single[0])


@pytest.mark.parametrize("name", FINGER_NAMES)
def test_force_torque_force_round_trip(hand, name, rng):
    finger = hand.finger(name)
    q = finger.random_configurations(500, rng=rng)
    f = rng.normal(size=(500, 3))
    J = finger.jacobian(q)
    cond = np.linalg.cond(J)
    keep = cond < 1e3  # away from singular postures
    assert keep.mean() > 0.9
    tau = finger.joint_torques(q[keep], f[keep])
    np.testing.assert_allclose(tau, np.einsum("nij,ni->nj", J[keep], f[keep]), atol=1e-15)
    f_back = finger.fingertip_force(q[keep], tau)
    np.testing.assert_allclose(f_back, f[keep], rtol=0, atol=1e-11)
    # Single configurations take the same route.
    np.testing.assert_allclose(finger.fingertip_force(q[keep][0], tau[0]), f[keep][0], atol=1e-11)


def test_fingertip_force_is_least_squares(index, rng):
    """(Jᵀ)† τ minimises |Jᵀ f − τ|: the residual is orthogonal to the range of Jᵀ."""
    q = np.radians([5.0, 30.0, 40.0, 20.0])
    tau = rng.normal(size=4) * 0.1
    f = index.fingertip_force(q, tau)
    J = index.jacobian(q)
    residual = tau - J.T @ f
    np.testing.assert_allclose(J @ residual, 0.0, atol=1e-15)
    f_ref = np.linalg.lstsq(J.T, tau, rcond=None)[0]
    np.testing.assert_allclose(f, f_ref, rtol=1e-12, atol=1e-15)


def test_straight_finger_is_singular_for_force(index):
    with pytest.raises(eh.SingularityError, match=r"fingertip_force: the Jacobian of 'index'"):
        index.fingertip_force(np.zeros(4), [0.0, 0.1, 0.05, 0.02])
    # its smallest singular value is exactly 0 there: singular whatever max_condition allows
    # (it was 0/0 = NaN with max_condition above 1/tiny ≈ 4.5e307 × σ_max; the fuzz test's case)
    assert np.linalg.svd(index.jacobian(np.zeros(4)).T, compute_uv=False)[-1] == 0.0
    for q in (np.zeros(4), np.zeros((2, 4))):
        with pytest.raises(eh.SingularityError, match="condition number inf"):
            index.fingertip_force(q, np.zeros(q.shape), max_condition=4.694407964986996e306)


def test_distal_flexion_is_angle_sum(index, rng):
    q = index.random_configurations(50, rng=rng)
    np.testing.assert_allclose(index.distal_flexion(q), q[:, 1:].sum(axis=1), atol=0)
    assert index.distal_flexion(q[0]) == pytest.approx(q[0, 1:].sum(), abs=0)
    # It equals the angle of the distal phalanx in the flexion plane.
    d = index.distal_direction(q)
    lateral = np.stack([np.cos(q[:, 0]), np.zeros(50), np.sin(q[:, 0])], axis=1)
    angle = np.arctan2(d[:, 1], np.sum(d * lateral, axis=1))
    wrapped = np.angle(np.exp(1j * (angle - q[:, 1:].sum(axis=1))))  # sums reach 270°
    np.testing.assert_allclose(wrapped, 0.0, atol=1e-12)


def test_thumb_has_no_angle_sum_orientation(thumb, rng):
    assert not thumb.has_planar_flexion
    with pytest.raises(eh.ModelError, match="distal_flexion is undefined for 'thumb'"):
        thumb.distal_flexion(np.zeros(5))
    d = thumb.distal_direction(thumb.random_configurations(20, rng=rng))
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-15)


def test_limits_are_table_one(index):
    deg = np.degrees
    np.testing.assert_allclose(deg(index.lower), [-35, -30, 0, 0], atol=1e-12)
    np.testing.assert_allclose(deg(index.upper), [35, 90, 110, 70], atol=1e-12)
    assert index.within_limits(np.radians([0, 90, 110, 70]))
    assert not index.within_limits(np.radians([0, 91, 0, 0]))


def test_strict_limits_raise_and_name_the_joint(index):
    q = np.radians([0.0, 20.0, 120.0, 10.0])
    index.fingertip(q)  # not strict: fine
    with pytest.raises(eh.JointLimitError) as info:
        index.fingertip(q, strict=True)
    assert str(info.value) == (
        "joint 'index_pip' = 2.0944 rad (120.00°) is outside its range "
        "[0, 1.91986] rad ([0.00°, 110.00°])"
    )
    assert info.value.joint == "index_pip"
    with pytest.raises(eh.JointLimitError, match="index_mcp_abad"):
        index.check_limits(np.radians([[0, 0, 0, 0], [-40, 0, 0, 0]]))


def test_outputs_are_copies(index):
    q = np.radians([5.0, 30.0, 40.0, 20.0])
    p = index.fingertip(q)
    p[:] = 0.0
    assert np.linalg.norm(index.fingertip(q)) > 0.05
    lo = index.lower
    lo[:] = 1.0
    assert index.lower[0] < 0.0


# ---------------------------------------------------------------- properties (hypothesis)
def _q_strategy(finger):
    return arrays(np.float64, finger.nq, elements=st.floats(0.0, 1.0)).map(
        lambda u: finger.lower + u * (finger.upper - finger.lower))


INDEX = eh.Hand.default().finger("index")
THUMB = eh.Hand.default().finger("thumb")


@settings(max_examples=200, deadline=None, derandomize=True)
@given(_q_strategy(INDEX), arrays(np.float64, 3, elements=st.floats(-20.0, 20.0)))
def test_property_index_force_round_trip(q, f):
    J = INDEX.jacobian(q)
    if np.linalg.cond(J) > 1e4:
        return  # the straight finger: the map loses a direction by design
    f_back = INDEX.fingertip_force(q, INDEX.joint_torques(q, f))
    assert np.allclose(f_back, f, rtol=0, atol=1e-9)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(_q_strategy(THUMB))
def test_property_thumb_reach_and_batch(q):
    p = THUMB.fingertip(q)
    assert np.linalg.norm(p) <= sum(THUMB.segment_lengths) + 1e-15
    assert np.allclose(THUMB.fingertip(np.vstack([q, q]))[1], p, rtol=0, atol=1e-15)
    assert math.isfinite(float(np.linalg.norm(THUMB.jacobian(q))))
