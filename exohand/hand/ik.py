"""Fingertip inverse kinematics: position plus fingertip orientation (seed §II.A.3, Eq. 10).

Targets are a fingertip position [m] in the finger base frame and, for the fingers, the
absolute flexion of the distal phalanx θ_total = θ_mcp + θ_pip + θ_dip [rad] (for the thumb,
whose axes are not parallel, the distal phalanx's direction, a unit vector). When no exact
solution exists the weights of Eq. 10 decide the trade-off::

    cost = w_x Δx² + w_y Δy² + w_z Δz² + w_φ Δφ²

Two routes:

* ``"analytic"`` — for 4-DOF fingers with planar flexion and for reduced planar fingers, when
  the target is exactly reachable inside the limits: ab/ad from the target's lateral direction,
  then a planar 2R/3R with known end orientation. Written by hand (a closed form no library
  provides); microseconds.
* ``"placo"`` — placo's QP task-space solver: soft position tasks per axis and a soft
  orientation task masked to the flexion axis (or, for the thumb, to the two axes that turn the
  distal phalanx), weighted by Eq. 10, joint limits on, warm-started, iterated to convergence.
  Position tasks are soft, never hard: a hard position task with limits on makes the QP
  infeasible for many targets (REFERENCE §2).

``method="auto"`` (default) tries the analytic route first and falls back to placo.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from .._validate import as_float, as_int, as_vector, check_name
from ..errors import InvalidInputError, UnreachableTargetError
from .hand_ik import chain_urdf

if TYPE_CHECKING:  # Finger.ik calls solve(); the finger is checked by what solve uses of it
    from .finger import Finger

__all__ = ["DEFAULT_WEIGHTS", "IKResult", "solve"]

_MAX_POSITION = 1e100  # [m] largest target coordinate: beyond, squares overflow (huge targets
# within it give the straight finger, tests/test_validation.py)
# Eq. 10 weights (w_x, w_y, w_z [1/m²], w_φ [1/rad²]): 1 mm of position error costs as much as
# 1° of distal flexion error.
DEFAULT_WEIGHTS = (1.0, 1.0, 1.0, (1e-3 / math.radians(1.0)) ** 2)
POSITION_TOL = 1e-12  # [m] convergence (the tests ask 1e-9; the routes then agree to ~1e-10 rad)
FLEXION_TOL = 1e-12  # [rad]
_AXIS_DEADBAND = 1e-3  # [m]: closer than this to the ab/ad axis, ab/ad is undetermined
METHODS = ("auto", "analytic", "placo")


class IKResult(NamedTuple):
    """Result of a fingertip IK solve.

    Attributes
    ----------
    q : ndarray
        Joint angles [rad], inside the joint limits.
    position_error : float
        |p(q) − p_target| [m].
    flexion_error : float
        |θ_total(q) − θ_target| [rad] (for a direction target: the angle between the distal
        phalanx and the target direction; 0 when no orientation was asked for).
    converged : bool
        Both errors below tolerance (1e-12 m, 1e-12 rad) and q inside the limits.
    iterations : int
        placo solver steps (0 for the analytic route).
    method : str
        ``"analytic"`` or ``"placo"``.
    """

    q: np.ndarray
    position_error: float
    flexion_error: float
    converged: bool
    iterations: int
    method: str


def solve(finger: Finger, position: np.ndarray, *, distal_flexion: float | None = None,
          distal_direction: np.ndarray | None = None,
          weights: tuple[float, float, float, float] = DEFAULT_WEIGHTS,
          q0: np.ndarray | None = None, method: str = "auto", strict: bool = False,
          max_iterations: int = 200) -> IKResult:
    """Joint angles that put the fingertip at ``position`` with the given orientation.

    Parameters
    ----------
    finger : Finger
        Any finger (4-DOF, reduced, or the 5-DOF thumb).
    position : array_like, shape (3,)
        Fingertip target in the finger base frame [m].
    distal_flexion : float, optional
        Target θ_total [rad] (fingers with planar flexion; not the reduced 2-DOF finger,
        whose orientation follows from its position).
    distal_direction : array_like, shape (3,), optional
        Target direction of the distal phalanx (the thumb), normalised here.
    weights : tuple of 4 floats
        (w_x, w_y, w_z [1/m²], w_φ [1/rad²]) of Eq. 10, non-negative.
    q0 : array_like, optional
        Warm start [rad] (default: mid-range). A position-only target's spare DOF stay close
        to it, and its ab/ad is kept when the target lies on the ab/ad axis.
    method : str
        ``"auto"``, ``"analytic"`` or ``"placo"``.
    strict : bool
        Raise :class:`UnreachableTargetError` instead of returning ``converged=False``.
    max_iterations : int
        Cap on placo steps.

    Returns
    -------
    IKResult
        Never NaN: an unreachable target gives the best weighted solution, ``converged=False``.
    """
    if not callable(getattr(finger, "fingertip", None)) or not hasattr(finger, "_ik_cache"):
        raise InvalidInputError(f"finger must be an exohand.Finger, got {type(finger).__name__}")
    p = as_vector(position, 3, "position", "m")
    if float(np.max(np.abs(p))) > _MAX_POSITION:  # no finger reaches there; and no overflow
        raise InvalidInputError(f"position must lie within ±{_MAX_POSITION:g} m of the finger "
                                f"base, got {p.tolist()}")
    if weights is DEFAULT_WEIGHTS:
        w = _DEFAULT_W
    else:
        w = _normalised_weights(weights)
    check_name(method, METHODS, "method")
    max_iterations = as_int(max_iterations, "max_iterations", lo=1)
    if not isinstance(strict, (bool, np.bool_)):
        raise InvalidInputError(f"strict must be True or False, got {strict!r}")
    limits = _limits(finger)
    q0 = (limits.mid if q0 is None
          else np.clip(as_vector(q0, finger.nq, "q0", "rad"), limits.lower, limits.upper))
    target = _Target(p, *_orientation(finger, distal_flexion, distal_direction))
    result = None
    if method in ("auto", "analytic"):
        q = _analytic(finger, target, q0)
        if q is not None:
            result = _result(finger, target, q, 0, "analytic")
        elif method == "analytic":
            result = _result(finger, target, q0, 0, "analytic")  # no exact solution here
    if result is None:
        result = _placo(finger, target, w, q0, max_iterations)
    if strict and not result.converged:
        distance = _workspace_distance(finger, p, q0, result)
        raise UnreachableTargetError(
            f"fingertip target {np.round(p, 6).tolist()} m of '{finger.name}' is not reachable "
            f"with its orientation inside the joint limits: {distance:.6g} m from the workspace; "
            f"best weighted solution has position error {result.position_error:.3g} m, "
            f"orientation error {result.flexion_error:.3g} rad",
            distance=distance, result=result)
    return result


def _normalised_weights(weights) -> np.ndarray:
    """Eq. 10 weights checked and scaled so that the largest position weight is 1.

    Scaling every weight by one constant leaves the weighted optimum unchanged; normalising
    keeps the numbers handed to placo's QP in the range it solves well, whatever the caller's
    scale (1e6 m⁻² or 1e-6 m⁻²).
    """
    w = as_vector(weights, 4, "weights", "1/m², 1/rad²")
    if np.any(w < 0.0) or not np.any(w[:3] > 0.0):
        raise InvalidInputError(
            f"weights must be >= 0 with a positive position weight, got {w.tolist()}")
    top = float(np.max(w[:3]))
    if w[3] / top > _MAX_WEIGHT_RATIO or np.min(w[:3][w[:3] > 0.0]) / top < 1.0 / _MAX_WEIGHT_RATIO:
        raise InvalidInputError(
            f"weights span more than {_MAX_WEIGHT_RATIO:.0e} from the largest position weight "
            f"(got {w.tolist()}); such a problem is numerically meaningless")
    return w / top


# ---------------------------------------------------------------------- targets and errors
_DEFAULT_W = np.array(DEFAULT_WEIGHTS)
_MAX_WEIGHT_RATIO = 1e12  # weights beyond this ratio to the position weight are rejected
_FLEXION_RANGE = 2.0 * math.pi  # |distal_flexion| beyond a full turn is not an orientation


class _Limits(NamedTuple):
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    mid: np.ndarray


def _limits(finger: Finger) -> _Limits:
    cache = finger._ik_cache
    if "limits" not in cache:
        lo, hi = finger.lower, finger.upper
        cache["limits"] = _Limits(tuple(lo.tolist()), tuple(hi.tolist()), 0.5 * (lo + hi))
    return cache["limits"]


class _Target(NamedTuple):
    position: np.ndarray
    flexion: float | None
    direction: np.ndarray | None


def _orientation(finger, flexion, direction):
    if flexion is not None and direction is not None:
        raise InvalidInputError("give distal_flexion or distal_direction, not both")
    if flexion is not None:
        if not finger.has_planar_flexion:
            raise InvalidInputError(
                f"'{finger.name}' has no planar flexion (its axes are not parallel): give "
                "distal_direction instead of distal_flexion")
        if finger.nq < 3:
            raise InvalidInputError(
                f"the reduced '{finger.name}' finger has {finger.nq} joints: its distal flexion "
                "follows from the fingertip position, so give no distal_flexion")
        value = as_float(flexion, "distal_flexion", "rad", lo=-_FLEXION_RANGE,
                         hi=_FLEXION_RANGE)
        return value, None
    if direction is not None:
        d = as_vector(direction, 3, "distal_direction")
        scale = float(np.max(np.abs(d)))
        d = d / scale if scale > 0.0 else d  # a direction: scaled first, so no norm overflows
        norm = float(np.linalg.norm(d))
        if norm < 1e-12:
            raise InvalidInputError("distal_direction must be a non-zero vector")
        return None, d / norm
    return None, None


def _errors(finger: Finger, target: _Target, q: np.ndarray) -> tuple[float, float]:
    d = finger.fingertip(q) - target.position
    pos = math.sqrt(float(d @ d))
    if target.flexion is not None:
        ori = abs(_flexion(finger, q) - target.flexion)
    elif target.direction is not None:
        ori = _angle(finger.distal_direction(q), target.direction)
    else:
        ori = 0.0
    return pos, ori


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    """Angle between two unit vectors [rad], accurate near 0 (acos is not: √ε ≈ 1.5e-8)."""
    return math.atan2(float(np.linalg.norm(np.cross(a, b))), float(np.dot(a, b)))


def _flexion(finger: Finger, q: np.ndarray) -> float:
    """θ_total of one configuration without the public method's checks (the hot path)."""
    cache = finger._ik_cache
    if "flexion" not in cache:
        held = sum(v for k, v in finger.held.items() if not k.endswith("_abad"))
        cache["flexion"] = (finger._flexion.tolist(), held)
    idx, held = cache["flexion"]
    qs = q.tolist()
    return sum(qs[i] for i in idx) + held


def _result(finger, target, q, iterations, method) -> IKResult:
    pos, ori = _errors(finger, target, q)
    lim = _limits(finger)
    inside = all(lo <= v <= hi
                 for v, lo, hi in zip(q.tolist(), lim.lower, lim.upper, strict=True))
    converged = pos <= POSITION_TOL and ori <= FLEXION_TOL and inside
    return IKResult(np.asarray(q, dtype=float).copy(), pos, ori, converged, iterations, method)


# ---------------------------------------------------------------------- analytic route
def _analytic(finger: Finger, target: _Target, q0: np.ndarray) -> np.ndarray | None:
    """Exact solution inside the limits, or None (not exactly reachable / not applicable)."""
    cache = finger._ik_cache
    if "planar" not in cache:
        cache["planar"] = _planar_geometry(finger)
    planar = cache["planar"]
    if planar is None or target.direction is not None:
        return None
    kind, data = planar
    p = target.position
    if kind == "reduced":  # 2 DOF in a fixed plane
        if target.flexion is not None:
            return None
        origin, x_axis, normal, lengths = data
        rel = p - origin
        if abs(float(np.dot(rel, normal))) > POSITION_TOL:
            return None  # off the finger's plane of motion
        y_axis = np.cross(normal, x_axis)
        sol = _two_link(float(np.dot(rel, x_axis)), float(np.dot(rel, y_axis)), *lengths)
        return _first_inside(finger, sol)
    # 4 DOF: ab/ad from the lateral direction, then a planar 3R with known end orientation.
    if target.flexion is None:
        return None
    side, lengths = data
    px, py, pz = p
    radial = math.hypot(px, pz)
    abads = []
    if radial < _AXIS_DEADBAND:
        abads.append(float(q0[0]))  # near the ab/ad axis ab/ad is ill-determined: warm start's
    if radial > 1e-12:
        a = math.atan2(side * pz, px)
        abads += [a, math.remainder(a + math.pi, 2 * math.pi)]  # tip distal/proximal of axis
    candidates = []
    for a in abads:
        P = px * math.cos(a) + side * pz * math.sin(a)  # distance along the flexion plane
        lateral = -px * side * math.sin(a) + pz * math.cos(a)
        if abs(lateral) > POSITION_TOL:
            continue
        L1, L2, L3 = lengths
        wx = P - L3 * math.cos(target.flexion)
        wy = py - L3 * math.sin(target.flexion)
        for mcp, pip in _two_link(wx, wy, L1, L2):
            candidates.append([a, mcp, pip, target.flexion - mcp - pip])
    return _first_inside(finger, candidates)


def _two_link(x: float, y: float, l1: float, l2: float) -> list[tuple[float, float]]:
    """Both elbow solutions of a planar 2R reaching (x, y) (empty if out of reach)."""
    c = (x * x + y * y - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    if abs(c) > 1.0 + 1e-12:
        return []
    c = max(-1.0, min(1.0, c))
    out = []
    for elbow in (math.acos(c), -math.acos(c)):  # flexed (palmar) elbow first
        first = math.atan2(y, x) - math.atan2(l2 * math.sin(elbow), l1 + l2 * math.cos(elbow))
        out.append((first, elbow))
    return out


def _first_inside(finger: Finger, candidates) -> np.ndarray | None:
    lim = _limits(finger)
    for cand in candidates:
        q = [_wrap_into(v, lo, hi) for v, lo, hi in zip(cand, lim.lower, lim.upper, strict=True)]
        if all(lo <= v <= hi for v, lo, hi in zip(q, lim.lower, lim.upper, strict=True)):
            return np.array(q)
    return None


def _wrap_into(v: float, lo: float, hi: float) -> float:
    """Shift v by 2πk into [lo, hi] when some k does it (else wrap it into (−π, π])."""
    v = math.remainder(v, 2.0 * math.pi)
    for shifted in (v, v + 2.0 * math.pi, v - 2.0 * math.pi):
        if lo - 1e-12 <= shifted <= hi + 1e-12:
            return min(max(shifted, lo), hi)
    return v


def _planar_geometry(finger: Finger):
    """Structure for the analytic route, read from the finger's chain (or None)."""
    chain = finger._chain
    if finger.nq == 4 and finger.has_planar_flexion:
        axes, t = chain.axes_at_zero, chain.t
        side = -axes[0][1]
        if (abs(abs(side) - 1.0) > 1e-12 or not np.allclose(axes[1:], [0, 0, 1], atol=1e-12)
                or np.any(np.abs(t[:2]) > 1e-15) or not np.allclose(chain.R, np.eye(3))):
            return None
        lengths = (float(t[2][0]), float(t[3][0]), float(chain.t_tip[0]))
        if not np.allclose([t[2][1:], t[3][1:], chain.t_tip[1:]], 0.0, atol=1e-15):
            return None
        return "4dof", (float(side), lengths)
    if finger.nq == 2 and finger.has_planar_flexion:
        R0 = chain.R[0]
        normal = chain.axes_at_zero[0]
        if not np.allclose(chain.R[1], np.eye(3)) or abs(chain.t[1][2]) > 1e-15:
            return None
        x_axis = R0 @ np.array([1.0, 0.0, 0.0])
        lengths = (float(np.linalg.norm(chain.t[1])), float(np.linalg.norm(chain.t_tip)))
        if abs(chain.t[1][1]) > 1e-15 or np.any(np.abs(chain.t_tip[1:]) > 1e-15):
            return None
        return "reduced", (chain.t[0].copy(), x_axis, normal, lengths)
    return None


# ---------------------------------------------------------------------- placo route
# placo's QP damps each step a little; scaling every Eq. 10 weight by one constant leaves the
# weighted optimum unchanged and makes that damping negligible (faster, tighter convergence).
_WEIGHT_SCALE = 1e4
_RESTARTS = 4  # extra warm starts tried (mid-range, then seeded) when the first one stalls


def _placo(finger: Finger, target: _Target, w: np.ndarray, q0: np.ndarray,
           max_iterations: int) -> IKResult:
    """Solve with placo from ``q0``; for an unreachable target, find the global weighted best.

    placo first, warm-started (the nearest solution for a reachable target). When it stalls
    short of the target — against a joint limit on the way to another solution branch, or
    because no exact solution exists — a global step follows: restarts from mid-range and a
    few seeded postures, then the Eq. 10 cost on a grid over the joint limits (limit corners
    and the straight finger included), the best grid points and the best placo result polished
    by a bounded Gauss–Newton (:func:`_refine`). The lowest cost wins, so the "best weighted
    solution" is the best inside the limits, not the local optimum nearest ``q0``.
    """
    solver = _PlacoIK.of(finger)
    q, iterations = solver.solve_safe(target, w * _WEIGHT_SCALE, q0, max_iterations)
    best = _result(finger, target, q, iterations, "placo")
    if best.converged:
        return best
    rng = np.random.default_rng(0)  # deterministic restarts
    starts = [_limits(finger).mid, *finger.random_configurations(_RESTARTS - 1, rng=rng)]
    candidates = [best.q]
    for start in starts:
        q, it = solver.solve_safe(target, w * _WEIGHT_SCALE, start, max_iterations)
        iterations += it
        result = _result(finger, target, q, iterations, "placo")
        if result.converged:
            return result
        candidates.append(result.q)
    return _global_best(finger, target, w, candidates)._replace(iterations=iterations)


_GRID_POINTS = {1: 25, 2: 25, 3: 13, 4: 9, 5: 6}  # grid points per joint of the global step
_POLISHED = 4  # grid points polished by _refine


def _global_best(finger: Finger, target: _Target, w: np.ndarray,
                 candidates: list[np.ndarray]) -> IKResult:
    """The lowest Eq. 10 cost from ``candidates`` and a grid over the limits, each polished."""
    lim = _limits(finger)
    lo, hi = np.array(lim.lower), np.array(lim.upper)
    n = finger.nq
    axes = [np.linspace(a, b, _GRID_POINTS.get(n, 5)) for a, b in zip(lo, hi, strict=True)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, n)
    costs = _costs(finger, target, w, grid)
    order = np.argsort(costs, kind="stable")[:_POLISHED]
    starts = [*candidates, *grid[order]]
    sw = np.sqrt(w)
    best_q, best_cost = None, math.inf
    for start in starts:
        q = _refine(finger, target, sw, np.clip(start, lo, hi), lo, hi)
        cost = _costs(finger, target, w, q[None])[0]
        if cost < best_cost:
            best_q, best_cost = q, cost
    return _result(finger, target, best_q, 0, "placo")


def _costs(finger: Finger, target: _Target, w: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """Eq. 10 at each row of ``Q`` (vectorised)."""
    Qb = Q if Q.shape[0] > 1 else np.vstack([Q, Q])  # the batch route of the finger's FK
    e = finger.fingertip(Qb) - target.position
    cost = (e * e) @ w[:3]
    if target.flexion is not None:
        cost = cost + w[3] * (finger.distal_flexion(Qb) - target.flexion) ** 2
    elif target.direction is not None:
        cost = cost + w[3] * _angles(finger.distal_direction(Qb), target.direction) ** 2
    return cost[: Q.shape[0]]


def _angles(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), a @ b)


def _residual(finger: Finger, target: _Target, sw: np.ndarray,
              q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Weighted residual r (cost = r·r) and its Jacobian ∂r/∂q at one configuration."""
    p, Jp = finger.fingertip_and_jacobian(q)
    r = [sw[:3] * (p - target.position)]
    J = [sw[:3, None] * Jp]
    if target.flexion is not None:
        row = np.zeros(finger.nq)
        row[finger._flexion] = 1.0
        r.append([sw[3] * (_flexion(finger, q) - target.flexion)])
        J.append(sw[3] * row[None])
    elif target.direction is not None:
        h = 1e-7  # the angle is bounded (≤ π): central differences are accurate here
        Q = np.vstack([q + h * np.eye(finger.nq), q - h * np.eye(finger.nq), q[None]])
        ang = _angles(finger.distal_direction(Q), target.direction)
        n = finger.nq
        r.append([sw[3] * ang[-1]])
        J.append(sw[3] * ((ang[:n] - ang[n:2 * n]) / (2.0 * h))[None])
    return np.concatenate(r), np.vstack(J)


def _refine(finger: Finger, target: _Target, sw: np.ndarray, q: np.ndarray, lo: np.ndarray,
            hi: np.ndarray, iterations: int = 100) -> np.ndarray:
    """Bounded Levenberg–Marquardt on the weighted residual from ``q`` (a local KKT point).

    Joints at a limit whose gradient pushes them outwards are held (an active set); the
    others take a damped Gauss–Newton step, clipped into the limits and accepted only if the
    cost drops. Analytic position Jacobian, so far-away targets (1e9 m) stay accurate.
    """
    r, J = _residual(finger, target, sw, q)
    cost, lam = float(r @ r), 1e-6
    for _ in range(iterations):
        g = J.T @ r
        free = ~(((q <= lo) & (g > 0.0)) | ((q >= hi) & (g < 0.0)))
        if not free.any():
            break
        Jf = J[:, free]
        A = Jf.T @ Jf
        d = np.diag(A) + 1e-12 * max(float(np.max(np.diag(A))), 1e-300)
        improved = False
        for _ in range(12):
            step = np.zeros_like(q)
            step[free] = -np.linalg.solve(A + lam * np.diag(d), g[free])
            trial = np.clip(q + step, lo, hi)
            r_t, J_t = _residual(finger, target, sw, trial)
            cost_t = float(r_t @ r_t)
            if cost_t < cost:
                improved = True
                break
            lam *= 10.0
        if not improved:
            break
        gain = cost - cost_t
        q, r, J, cost, lam = trial, r_t, J_t, cost_t, max(lam * 0.1, 1e-12)
        if gain <= 1e-15 * cost or float(np.max(np.abs(step))) < 1e-14:
            break
    return q


class _PlacoIK:
    """A placo KinematicsSolver for one finger, built once and reused (warm starts)."""

    def __init__(self, finger: Finger):
        import placo  # lazy: the analytic route does not need it

        text = finger.urdf_text
        if text is None:  # a Finger.from_model chain: written out for placo, rooted at its base
            text = chain_urdf(finger)
        self._finger = finger
        self._robot = placo.RobotWrapper("", placo.Flags.ignore_collisions, text)
        for joint, value in finger.held.items():
            self._robot.set_joint(joint, value)
        s = self._solver = placo.KinematicsSolver(self._robot)
        s.mask_fbase(True)  # placo always adds a floating base (REFERENCE §2)
        s.enable_joint_limits(True)
        for joint in finger.held:
            s.mask_dof(joint)
        tip = finger.tip_frame
        self._position = []
        for axis in "xyz":
            task = s.add_position_task(tip, np.zeros(3))
            task.configure(f"position_{axis}", "soft", 1.0)
            task.mask.set_axises(axis)
            self._position.append(task)
        distal = f"{finger.name}_distal"
        self._orientation = s.add_orientation_task(distal, np.eye(3))
        self._orientation.configure("orientation", "soft", 0.0)
        self._distal, self._tip = distal, tip
        self._offsets = [self._robot.get_joint_offset(n) for n in finger.joint_names]
        # The tip frame usually turns with the distal phalanx: then one frame query per step
        # serves both the position error and the orientation.
        q_mid = 0.5 * (finger.lower + finger.upper)
        self._tip_is_distal = bool(np.allclose(
            finger.pose(q_mid, tip)[:3, :3], finger.pose(q_mid, distal)[:3, :3], atol=1e-15))
        self._limits = (finger.lower, finger.upper)
        if finger.has_planar_flexion:
            self._flexion = finger._flexion.tolist()
            self._held_flexion = sum(v for k, v in finger.held.items() if not k.endswith("_abad"))

    @classmethod
    def of(cls, finger: Finger) -> _PlacoIK:
        cache = finger._ik_cache
        if "placo" not in cache:
            cache["placo"] = cls(finger)
        return cache["placo"]

    def solve_safe(self, target: _Target, w: np.ndarray, q0: np.ndarray,
                   max_iterations: int) -> tuple[np.ndarray, int]:
        """:meth:`solve`, with a placo failure (e.g. "QPError: Infeasible QP") read as a stall.

        placo's QP can fail on numerically extreme problems (targets 1e9 m away); the warm
        start is then returned with 0 iterations and the global step takes over.
        """
        try:
            return self.solve(target, w, q0, max_iterations)
        except RuntimeError:
            return np.clip(np.asarray(q0, dtype=float), *self._limits), 0

    def solve(self, target: _Target, w: np.ndarray, q0: np.ndarray,
              max_iterations: int) -> tuple[np.ndarray, int]:
        f, robot = self._finger, self._robot
        for name, value in zip(f.joint_names, q0, strict=True):
            robot.set_joint(name, float(value))
        robot.update_kinematics()
        for task, weight in zip(self._position, w[:3], strict=True):
            task.target_world = target.position
            task.configure(task.name, "soft", float(weight))
        orient = target.flexion is not None or target.direction is not None
        self._orientation.configure("orientation", "soft", float(w[3]) if orient else 0.0)
        if target.flexion is not None:
            self._orientation.mask.set_axises("z", "local")
        elif target.direction is not None:
            self._orientation.mask.set_axises("yz", "local")
        # A position-only target leaves spare DOF (one for a finger, two for the thumb): placo's
        # damped steps resolve them by moving as little as possible from the warm start. (A
        # posture task would keep pulling along the solution manifold and slow convergence to a
        # crawl.) With an orientation target the problem is square: 4 = 3 + 1, thumb 5 = 3 + 2.
        q = [float(v) for v in q0]
        best, best_cost, it = q, math.inf, 0
        px, py, pz = (float(v) for v in target.position)
        wx, wy, wz, wphi = (float(v) / _WEIGHT_SCALE for v in w)
        offsets = self._offsets
        R = robot.get_T_world_frame(self._distal)[:3, :3]
        for it in range(1, max_iterations + 1):
            self._update_orientation_target(target, q, R)
            self._solver.solve(True)
            robot.update_kinematics()
            state = robot.state.q
            q_new = [float(state[i]) for i in offsets]  # the finger's joints in placo's state
            step = max(abs(a - b) for a, b in zip(q_new, q, strict=True))
            q = q_new
            # Errors from placo's own kinematics (already updated): no second FK per step.
            tip = robot.get_T_world_frame(self._tip)
            ex, ey, ez = tip[0, 3] - px, tip[1, 3] - py, tip[2, 3] - pz
            R = tip[:3, :3] if self._tip_is_distal else (
                robot.get_T_world_frame(self._distal)[:3, :3])
            ori = self._orientation_error(target, q, R)
            if math.sqrt(ex * ex + ey * ey + ez * ez) <= POSITION_TOL and ori <= FLEXION_TOL:
                return np.clip(q, *self._limits), it
            cost = wx * ex * ex + wy * ey * ey + wz * ez * ez + wphi * ori * ori
            if cost < best_cost:
                best, best_cost = q, cost
            if step < 1e-13:
                break  # stationary: the weighted optimum of an unreachable target
        return np.clip(best, *self._limits), it

    def _orientation_error(self, target: _Target, q: list[float], R: np.ndarray) -> float:
        if target.flexion is not None:
            return abs(sum(q[i] for i in self._flexion) + self._held_flexion - target.flexion)
        if target.direction is not None:
            return _angle(R[:, 0], target.direction)
        return 0.0

    def _update_orientation_target(self, target: _Target, q: list[float],
                                   R: np.ndarray) -> None:
        """Orientation error limited to what the target constrains, in the distal frame.

        Fingers: the target is the current distal rotation turned about its own z (the
        flexion axis) to θ_total, masked to local z — so the error is exactly Δθ_total and
        ab/ad is free. Thumb: the current rotation turned the shortest way so that its x meets
        the target direction, masked to local y and z (turning about x does not move it).
        """
        if target.flexion is None and target.direction is None:
            return
        if target.flexion is not None:
            delta = target.flexion - sum(q[i] for i in self._flexion) - self._held_flexion
            self._orientation.R_world_frame = R @ _rot_z(delta)
        else:
            self._orientation.R_world_frame = _align(R[:, 0], target.direction) @ R


def _cost(finger, target, q, w) -> float:
    """Eq. 10 at q."""
    e = finger.fingertip(q) - target.position
    cost = float(np.dot(w[:3], e * e))
    if target.flexion is not None:
        cost += float(w[3]) * (finger.distal_flexion(q) - target.flexion) ** 2
    elif target.direction is not None:
        cost += float(w[3]) * _angle(finger.distal_direction(q), target.direction) ** 2
    return cost


def _workspace_distance(finger, p, q0, result) -> float:
    """Distance from ``p`` to the reachable fingertip positions (a position-only solve)."""
    only = _placo(finger, _Target(p, None, None), np.array([1.0, 1.0, 1.0, 0.0]), q0, 200)
    return min(only.position_error, result.position_error)


def _rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _align(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The rotation taking unit vector a to unit vector b about a × b (Rodrigues)."""
    v = np.cross(a, b)
    s, c = float(np.linalg.norm(v)), float(np.dot(a, b))
    if s < 1e-15:
        if c > 0.0:
            return np.eye(3)
        perp = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        perp /= np.linalg.norm(perp)
        return 2.0 * np.outer(perp, perp) - np.eye(3)  # half turn about a perpendicular
    k = v / s
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + s * K + (1.0 - c) * K @ K
