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

from ._validate import as_vector
from .exo import FingerExo
from .ik import DEFAULT_WEIGHTS, IKResult, solve

__all__ = ["ChainSample", "ForwardCheck", "exo_to_fingertip", "fingertip_to_exo"]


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


def fingertip_to_exo(exo: FingerExo, position: np.ndarray, *, distal_flexion: float,
                     force: np.ndarray,
                     weights: tuple[float, float, float, float] = DEFAULT_WEIGHTS,
                     q0: np.ndarray | None = None, strict: bool = True) -> ChainSample:
    """Carry a fingertip target (position, distal flexion, force) down to the exo joints.

    Parameters
    ----------
    exo : FingerExo
        The finger and its module.
    position : array_like, shape (3,)
        Fingertip target in the finger base frame [m].
    distal_flexion : float
        Target θ_total [rad].
    force : array_like, shape (3,)
        Force the fingertip should exert on the environment [N].
    weights : tuple of 4 floats
        Eq. 10 weights of the IK.
    q0 : array_like, optional
        IK warm start [rad] (e.g. the previous sample of a path).
    strict : bool
        Raise :class:`UnreachableTargetError` if the IK does not converge (default), or carry
        its best weighted solution on.

    Returns
    -------
    ChainSample
    """
    f = as_vector(force, 3, "force", "N")
    finger = exo.finger
    ik = solve(finger, position, distal_flexion=distal_flexion, weights=weights, q0=q0,
               strict=strict)
    qf = ik.q
    qe, J_fe = exo.exo_angles_and_jacobian(qf)
    tau_f = finger.jacobian(qf).T @ f
    tau_exo = J_fe.T @ tau_f  # virtual power: τ_exo = J_feᵀ τ_f
    return ChainSample(qf, qe, tau_f, tau_exo, ik)


def exo_to_fingertip(exo: FingerExo, qe: np.ndarray, tau_exo: np.ndarray) -> ForwardCheck:
    """Carry exo angles and torques back to the fingertip (the forward models, seed §III).

    Raises
    ------
    SingularityError
        If the interaction Jacobian or the finger Jacobian is ill-conditioned here.
    """
    finger = exo.finger
    qf = exo.finger_angles(qe)
    tau_f = exo.finger_torques(qe, tau_exo)
    force = finger.fingertip_force(qf, tau_f)
    unbalanced = float(np.linalg.norm(tau_f - finger.jacobian(qf).T @ force))
    return ForwardCheck(qf, finger.fingertip(qf), tau_f, force, unbalanced)
