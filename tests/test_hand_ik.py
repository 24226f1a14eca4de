"""Multi-fingertip IK with placo: every finger of a grasp in one problem."""

import math

import numpy as np
import pytest

import exohand as eh
from exohand.hand.hand_ik import SLIDE_STEP_TOL, HandIK


@pytest.fixture(scope="module")
def ik(hand):
    return HandIK(hand)


def _postures(hand, rng, n):
    out = []
    for _ in range(n):
        q = {f: hand.finger(f).random_configurations(1, rng=rng)[0] for f in hand.finger_names}
        q["thumb"][2] = 0.0
        out.append(q)
    return out


def test_every_pad_on_its_reachable_target(hand, ik, rng):
    """Targets made by the hand's own FK are reachable: every pad lands within 1e-6 m."""
    worst = 0.0
    for q in _postures(hand, rng, 20):
        targets = hand.fingertips_in_hand(q, point="pad")
        sol = ik.solve(targets, held={"thumb_mcp_abad": 0.0})
        worst = max(worst, max(sol.position_errors.values()))
        assert sol.q["thumb"][2] == 0.0  # the brace held
        for f, qf in sol.q.items():
            assert hand.finger(f).within_limits(qf)
            np.testing.assert_allclose(hand.fingertip_in_hand(f, qf, point="pad"), targets[f],
                                       atol=1e-6)
    assert worst < 1e-6


def test_pad_directions_are_met_where_the_posture_allows(hand, ik, rng):
    """With the posture's own pad directions as targets the IK finds that posture's pads and
    directions (position + direction: 5 conditions on 4 or 5 joints)."""
    for q in _postures(hand, rng, 10):
        targets = hand.fingertips_in_hand(q, point="pad")
        normals = {}
        for f, qf in q.items():
            finger = hand.finger(f)
            normals[f] = (finger.T_hand_base[:3, :3]
                          @ finger.pose(qf, f"{f}_distal")[:3, :3])[:, 1]
        sol = ik.solve(targets, normals=normals, held={"thumb_mcp_abad": 0.0}, q0=q)
        assert max(sol.position_errors.values()) < 1e-9
        assert max(sol.normal_angles.values()) < math.radians(1.0)
        assert sol.converged


def test_deterministic_and_unreachable_reported(hand, ik):
    targets = {"index": [0.12, 0.05, 0.02], "thumb": [0.09, 0.04, 0.0]}
    a = ik.solve(targets)
    b = ik.solve(targets)
    for f in targets:
        np.testing.assert_array_equal(a.q[f], b.q[f])
    far = ik.solve({"index": [0.5, 0.0, 0.0]})
    assert not far.converged and far.position_errors["index"] > 0.3
    assert np.all(np.isfinite(far.q["index"]))
    assert hand.finger("index").within_limits(far.q["index"])


def test_bad_input(ik):
    with pytest.raises(eh.InvalidInputError, match="unknown finger 'ring'"):
        ik.solve({"ring": [0.1, 0.0, 0.0]})
    with pytest.raises(eh.InvalidInputError, match="targets must be a dict naming at least one"):
        ik.solve({})
    with pytest.raises(eh.InvalidInputError, match="normals names 'thumb', which has no target"):
        ik.solve({"index": [0.1, 0.05, 0.0]}, normals={"thumb": [0, 1, 0]})
    with pytest.raises(eh.InvalidInputError, match="unknown joint 'index_nail'"):
        ik.solve({"index": [0.1, 0.05, 0.0]}, held={"index_nail": 0.0})


def test_touch_stops_at_its_fixed_point_not_at_its_cap(hand):
    """touch's first phase ends on its own criterion (no joint moving 1e-5 rad a step), far
    below the 400-step cap it used to run to; started again from its answer it stays put."""
    from exohand.grasp import Sphere

    T = np.eye(4)
    T[:3, 3] = [0.1143, 0.0328, 0.0249]
    surface = Sphere(radius=0.021, mass=0.01).in_hand(T)
    ik = HandIK(hand)
    rng = np.random.default_rng(1)
    fingers = ("thumb", "index", "middle")
    for _ in range(4):
        q0 = {}
        for f in fingers:
            finger = hand.finger(f)
            mid, half = 0.5 * (finger.lower + finger.upper), 0.5 * (finger.upper - finger.lower)
            q0[f] = mid + 0.6 * half * rng.uniform(-1, 1, finger.nq)
        sol, _, _ = ik.touch(surface, fingers, q0=q0, facing=math.radians(10.0),
                             held={"thumb_mcp_abad": 0.0})
        assert sol.converged and sol.iterations < 100
        again, _, _ = ik.touch(surface, fingers, q0=sol.q, facing=math.radians(10.0),
                               held={"thumb_mcp_abad": 0.0})
        assert again.iterations < 20
        # a fixed point: the restart moves less than two of the slide's stopping steps
        # (measured: ≤ 5e-6 rad)
        for f in fingers:
            np.testing.assert_allclose(again.q[f], sol.q[f], atol=2 * SLIDE_STEP_TOL)
