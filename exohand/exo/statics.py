"""The quasi-static chain from a fingertip target to exo joint angles and torques, and back.

Seed §II–III under its assumptions (slow motion, light links, rigid straps, frictionless
joints): inertia and gravity are neglected, so torques balance the fingertip force alone.

Forward (the controller's direction)::

    target (p, θ_total, f)  --finger IK-->        θ_f
                            --exo inverse-->      θ_exo
                            τ_f = J_fᵀ f           (finger torques that press with f)
                            τ_exo = J_feᵀ τ_f      (virtual power through the exo linkage)

Back (the check of seed §III): θ_exo → θ_f → p, and τ_exo → τ_f = J_fe⁻ᵀ τ_exo →
f = (J_fᵀ)† τ_f (Eq. 3). With four finger joints and three force components, the part of τ_f
outside the range of J_fᵀ balances no fingertip force; it is reported as ‖τ_f − J_fᵀ f‖.

Sign convention: ``force`` is the force the fingertip exerts on the environment [N], in the
finger base frame; torques are those the actuators (muscles or exo) apply, positive in the
joint's positive direction.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .._validate import as_vector, positive
from ..errors import InvalidInputError, SingularityError, UnreachableTargetError
from ..hand.finger import DEFAULT_MAX_CONDITION
from ..hand.ik import DEFAULT_WEIGHTS, IKResult, solve
from .modules import BuiltFingerExo

__all__ = ["ChainSample", "ForwardCheck", "driven_force", "exo_to_fingertip", "fingertip_to_exo"]


class ChainSample(NamedTuple):
    """One fingertip target carried down to the exo joints.

    Attributes
    ----------
    qf : ndarray, shape (4,)
        Finger joint angles [rad].
    qe : ndarray, shape (4,)
        Exo joint angles [rad].
    tau_f : ndarray, shape (4,)
        Finger joint torques J_fᵀ f [N·m].
    tau_exo : ndarray, shape (4,)
        Exo joint torques J_feᵀ τ_f [N·m].
    ik : IKResult
        The finger IK solve (errors, convergence, route).
    """

    qf: np.ndarray
    qe: np.ndarray
    tau_f: np.ndarray
    tau_exo: np.ndarray
    ik: IKResult


class ForwardCheck(NamedTuple):
    """Exo angles and torques carried back up to the fingertip.

    Attributes
    ----------
    qf : ndarray, shape (4,)
        Finger joint angles from the exo loop closure [rad].
    position : ndarray, shape (3,)
        Fingertip position [m].
    tau_f : ndarray, shape (4,)
        Finger joint torques J_fe⁻ᵀ τ_exo [N·m].
    force : ndarray, shape (3,)
        Fingertip force (J_fᵀ)† τ_f [N].
    unbalanced_torque : float
        ‖τ_f − J_fᵀ f‖ [N·m]: the finger torque no fingertip force balances.
    """

    qf: np.ndarray
    position: np.ndarray
    tau_f: np.ndarray
    force: np.ndarray
    unbalanced_torque: float


def fingertip_to_exo(exo, position: np.ndarray, *, force: np.ndarray,
                     distal_flexion: float | None = None,
                     distal_direction: np.ndarray | None = None,
                     weights: tuple[float, float, float, float] = DEFAULT_WEIGHTS,
                     q0: np.ndarray | None = None, strict: bool = True,
                     point: str = "tip") -> ChainSample:
    """Carry a fingertip target (position, orientation, force) down to the exo joints.

    Works on any module: a finger's (:class:`~exohand.exo.FingerExo`, distal flexion), the
    thumb's (:class:`~exohand.exo.ThumbExo`, distal direction; its braced MCP ab/ad is held in
    the IK) and the as-built one (:class:`~exohand.exo.BuiltFingerExo`: a position in the
    flexion plane, reached over its two driven coordinates).

    Parameters
    ----------
    exo : ExoModule or BuiltFingerExo
        The finger and its module.
    position : array_like, shape (3,)
        Fingertip target in the finger base frame [m].
    force : array_like, shape (3,)
        Force the fingertip should exert on the environment [N].
    distal_flexion : float, optional
        Target θ_total [rad] (fingers).
    distal_direction : array_like, shape (3,), optional
        Target direction of the distal phalanx (the thumb).
    weights : tuple of 4 floats
        Eq. 10 weights of the IK.
    q0 : array_like, optional
        IK warm start [rad] (e.g. the previous sample of a path).
    strict : bool
        Raise :class:`UnreachableTargetError` if the IK does not converge (default), or carry
        its best weighted solution on.
    point : str
        ``"tip"`` or ``"pad"``: where the force acts (the IK always places the tip).

    Returns
    -------
    ChainSample
    """
    f = as_vector(force, 3, "force", "N")
    finger = exo.finger
    if isinstance(exo, BuiltFingerExo):
        if distal_flexion is not None or distal_direction is not None:
            raise InvalidInputError(
                "the as-built module drives two finger coordinates: its fingertip orientation "
                "follows from the position, so give no distal_flexion or distal_direction")
        ik = _coupled_ik(exo, as_vector(position, 3, "position", "m"), q0, strict)
    else:
        ik_finger = finger.reduced(held=exo.held) if exo.held else finger
        ik = solve(ik_finger, position, distal_flexion=distal_flexion,
                   distal_direction=distal_direction, weights=weights,
                   q0=None if q0 is None else _drop_held(exo, q0), strict=strict)
        ik = ik._replace(q=_with_held(exo, ik.q))
    qf = ik.q
    qe, J_fe = exo.exo_angles_and_jacobian(qf)
    tau_f = finger.jacobian(qf, point=point).T @ f
    tau_exo = J_fe.T @ tau_f  # virtual power: τ_exo = J_feᵀ τ_f
    return ChainSample(qf, qe, tau_f, tau_exo, ik)


def exo_to_fingertip(exo, qe: np.ndarray, tau_exo: np.ndarray, *,
                     point: str = "tip") -> ForwardCheck:
    """Carry exo angles and torques back to the fingertip (the forward models, seed §III).

    The exo torques determine the torques of the joints the module drives (J_fe⁻ᵀ over its
    square block, seed Eq. 6); Eq. 3 then runs over those coordinates, (J_f C)ᵀ† τ, so a held
    joint (the thumb's brace, the as-built ab/ad) takes whatever torque balances the force.

    Raises
    ------
    SingularityError
        If the interaction Jacobian or the finger Jacobian is ill-conditioned here.
    """
    finger = exo.finger
    qe = as_vector(qe, len(exo.joint_names), "qe", "rad")  # one configuration
    qf = exo.finger_angles(qe)
    tau_f = exo.finger_torques(qe, tau_exo)
    force, unbalanced = driven_force(exo, qf, tau_f[list(exo.driven)], point=point)
    return ForwardCheck(qf, finger.fingertip(qf, point=point), tau_f, force, unbalanced)


def driven_force(exo, qf: np.ndarray, tau_driven: np.ndarray, *, point: str = "tip",
                 max_condition: float = DEFAULT_MAX_CONDITION) -> tuple[np.ndarray, float]:
    """Eq. 3 over the module's driven coordinates: f = ((J_f C)ᵀ)† τ_driven, in the base frame.

    Parameters
    ----------
    exo : ExoModule or BuiltFingerExo
        The module (its ``coupling`` C and ``driven`` coordinates).
    qf : ndarray
        Finger angles [rad].
    tau_driven : ndarray
        Torques of the driven coordinates [N·m].
    point : str
        ``"tip"`` or ``"pad"``.
    max_condition : float
        Largest allowed condition number of J_f C.

    Returns
    -------
    force : ndarray, shape (3,)
        [N], finger base frame.
    unbalanced : float
        ‖τ − (J_f C)ᵀ f‖ [N·m]: the torque no fingertip force balances.
    """
    finger = exo.finger
    max_condition = positive(max_condition, "max_condition")
    Jg = finger.jacobian(qf, point=point) @ exo.coupling
    U, s, Vt = np.linalg.svd(Jg.T, full_matrices=False)
    cond = s[0] / max(s[-1], np.finfo(float).tiny)
    if cond > max_condition:
        raise SingularityError(
            f"fingertip force of '{finger.name}': the fingertip Jacobian over the exo-driven "
            f"joints has condition number {cond:.3g} > max_condition = {max_condition:.3g}; "
            "near a singular posture the torques do not determine the force")
    force = Vt.T @ ((U.T @ tau_driven) / s)
    return force, float(np.linalg.norm(tau_driven - Jg.T @ force))


def _drop_held(exo, q: np.ndarray) -> np.ndarray:
    q = as_vector(q, exo.finger.nq, "q0", "rad")
    keep = [i for i, n in enumerate(exo.finger_joint_names) if n not in exo.held]
    return q[keep]


def _with_held(exo, q: np.ndarray) -> np.ndarray:
    if not exo.held:
        return q
    names = exo.finger_joint_names
    out, it = np.zeros(len(names)), iter(q.tolist())
    for i, n in enumerate(names):
        out[i] = exo.held[n] if n in exo.held else next(it)
    return out


def _coupled_ik(exo, p: np.ndarray, q0, strict: bool) -> IKResult:
    """Gauss–Newton over the as-built module's two coordinates (MCP, PIP; DIP on its law).

    Written here because the coupled DIP is not a joint placo or the analytic route know.
    """
    finger, C = exo.finger, exo.coupling
    names = finger.joint_names
    abad = exo.held[names[0]]
    dip0, k = exo.reduced.dip_law
    lo, hi = finger.lower[1:3], finger.upper[1:3]
    x = 0.5 * (lo + hi) if q0 is None else as_vector(q0, 4, "q0", "rad")[1:3].copy()

    def full(x):
        return np.array([abad, x[0], x[1], dip0 + k * x[1]])

    err, it = np.inf, 0
    for it in range(1, 60):  # noqa: B007 - reported in the result
        q = full(x)
        r = finger.fingertip(q) - p
        err = float(np.linalg.norm(r))
        if err < 1e-13:
            break
        step = np.linalg.lstsq(finger.jacobian(q) @ C, -r, rcond=None)[0]
        x = np.clip(x + step, lo, hi)
    q = full(x)
    err = float(np.linalg.norm(finger.fingertip(q) - p))
    converged = err <= 1e-12 and bool(finger.within_limits(q))
    if strict and not converged:
        raise UnreachableTargetError(
            f"fingertip target {np.round(p, 6).tolist()} m of '{finger.name}' is not reachable "
            f"by the as-built module (ab/ad held, DIP on its law): best position error "
            f"{err:.3g} m")
    return IKResult(q, err, 0.0, converged, it, "coupled")
