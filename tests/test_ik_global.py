"""Issue 12: for unreachable targets the IK returns the *global* best in-limit Eq. 10 cost.

The reference is independent of exohand's IK: a brute-force grid over the joint limits, its
best points polished by scipy's SLSQP inside the bounds. On 50 seeded unreachable targets the
returned cost must be within 0.1 % of that reference, and ``UnreachableTargetError`` must
report the true distance to the workspace.
"""

import itertools

import numpy as np
import pytest
from scipy.optimize import minimize

import exohand as eh
from exohand.hand.ik import DEFAULT_WEIGHTS

W = np.array(DEFAULT_WEIGHTS)


def _cost_fn(finger, p, flexion, w):
    def cost(Q):
        Q = np.atleast_2d(Q)
        Qb = Q if Q.shape[0] > 1 else np.vstack([Q, Q])
        e = finger.fingertip(Qb) - p
        c = (e * e) @ w[:3]
        if flexion is not None:
            c = c + w[3] * (finger.distal_flexion(Qb) - flexion) ** 2
        return c[: Q.shape[0]]
    return cost


def _reference(finger, p, flexion, w, points=9, polish=4):
    cost = _cost_fn(finger, p, flexion, w)
    axes = [np.linspace(a, b, points) for a, b in zip(finger.lower, finger.upper, strict=True)]
    grid = np.array(list(itertools.product(*axes)))
    c = cost(grid)
    best = float(c.min())
    bounds = list(zip(finger.lower, finger.upper, strict=True))
    flex = np.array([0.0, 1.0, 1.0, 1.0])  # ∂θ_total/∂q of the index

    def value_and_gradient(q):
        e = finger.fingertip(q) - p
        grad = 2.0 * finger.jacobian(q).T @ (w[:3] * e)
        value = float(e @ (w[:3] * e))
        if flexion is not None:
            r = finger.distal_flexion(q) - flexion
            value += w[3] * r * r
            grad = grad + 2.0 * w[3] * r * flex
        return value, grad

    for i in np.argsort(c)[:polish]:
        res = minimize(value_and_gradient, grid[i], jac=True, method="SLSQP", bounds=bounds,
                       options={"ftol": 1e-14, "maxiter": 300})
        best = min(best, float(res.fun))
    return best


def _targets(n, seed, reach):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        d = rng.normal(size=3)
        d[0] = abs(d[0]) + 0.2  # in front of the hand, any side
        d /= np.linalg.norm(d)
        out.append(d * reach * rng.uniform(1.05, 2.5))
    return out


@pytest.fixture(scope="module")
def index():
    return eh.Hand.default().finger("index")


def test_unreachable_targets_get_the_global_best(index):
    reach = float(np.linalg.norm(index.fingertip(np.zeros(4))))
    targets = _targets(50, 20261215, reach)
    rng = np.random.default_rng(7)
    worst = 0.0
    for k, p in enumerate(targets):
        flexion = None if k % 2 == 0 else float(rng.uniform(-0.5, 3.0))
        res = index.ik(p, distal_flexion=flexion)
        assert not res.converged
        ours = float(_cost_fn(index, p, flexion, W)(res.q)[0])
        ref = _reference(index, p, flexion, W)
        assert index.within_limits(res.q)
        worst = max(worst, ours / ref - 1.0)
        assert ours <= ref * (1.0 + 1e-3), (k, p, flexion, ours, ref)
    assert worst < 1e-3


def test_unreachable_error_reports_the_true_distance(index):
    reach = float(np.linalg.norm(index.fingertip(np.zeros(4))))
    for p in _targets(6, 3, reach):
        with pytest.raises(eh.UnreachableTargetError) as info:
            index.ik(p, distal_flexion=1.0, strict=True)
        true = np.sqrt(_reference(index, p, None, np.array([1.0, 1.0, 1.0, 0.0])))
        assert info.value.distance == pytest.approx(true, rel=1e-3)
        assert f"{info.value.distance:.6g} m from the workspace" in str(info.value)
