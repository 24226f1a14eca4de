"""The free-space holding deflection: the motors' zeros and the finger's passive torque.

The Maestro's motors are not homed (seed §VI) and its SEA has no torque sensor: the spring
torque is K (y − y_c), y = α θ_m − (θ_e − θ_j0) the cable's deflection from the motor encoder
and the exo sensor [rad at the joint], y_c the unknown zero. Off contact the fingertip force is
zero, so the deflection that holds a posture θ_e still is

    y_h(θ_e) = y_c + τ_p(θ_e) / K  (+ the cable's dead band on the loaded side),

τ_p the load the exo carries there: the finger's passive joint torques and the links' weight.
With the sensors the Maestro has, y_c and τ_p cannot be told apart (a constant torque and a
constant zero offset give the same logs); the force chain needs only their sum: to exert a
fingertip force f at θ_e it commands y = y_h(θ_e) + J_fexoᵀ Jᵀ f / K. :func:`fit_holding`
fits y_h per joint as a quadratic in the two exo angles from postures held still in free
space, each visited from both sides so that the sheath's friction averages out.
The fit and its standard errors are exohand's own (a linear least squares; numpy).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .._validate import as_array, as_float, instance
from ..errors import InvalidInputError
from .nominal import ModelSet

__all__ = ["HoldingMap", "fit_holding", "holding_deflections"]

N_TERMS = 6  # 1, e1, e2, e1², e1 e2, e2²
MAX_ANGLE = 4.0 * np.pi  # [rad] readings past two turns are not joint angles


def _features(e1: float, e2: float) -> tuple[float, ...]:
    return 1.0, e1, e2, e1 * e1, e1 * e2, e2 * e2


class HoldingMap(NamedTuple):
    """y_h(θ_e) per exo joint, fitted off contact [rad at the joint].

    Attributes
    ----------
    coef : ndarray, shape (2, 6)
        Per joint (MCP, PIP): coefficients of 1, e1, e2, e1², e1·e2, e2² (exo angles [rad],
        as the exo sensors read them).
    se : ndarray, shape (2, 6)
        Their standard errors [rad per unit feature], from the residual.
    residual_rms : ndarray, shape (2,)
        RMS of the fit's residual per joint [rad].
    torque_rms : ndarray, shape (2,)
        The same as joint torque, × K [N·m].
    lo, hi : tuple of float
        The box of exo readings the postures spanned [rad]; :meth:`deflection` holds its input
        inside it (no extrapolation).
    n : int
        Number of held postures fitted.
    """

    coef: np.ndarray
    se: np.ndarray
    residual_rms: np.ndarray
    torque_rms: np.ndarray
    lo: tuple[float, float]
    hi: tuple[float, float]
    n: int

    def deflection(self, e1: float, e2: float) -> tuple[float, float]:
        """Holding deflection (MCP, PIP) at exo readings (e1, e2) [rad].

        Raises
        ------
        InvalidInputError
            A reading that is not a finite real number.
        """
        return self._deflection(as_float(e1, "e1", "rad"), as_float(e2, "e2", "rad"))

    def _deflection(self, e1: float, e2: float) -> tuple[float, float]:
        """:meth:`deflection` unchecked, for the 1 kHz loop (its inputs are validated)."""
        e1 = min(max(e1, self.lo[0]), self.hi[0])
        e2 = min(max(e2, self.lo[1]), self.hi[1])
        f = _features(e1, e2)
        a, b = self.coef.tolist()
        return (sum(x * y for x, y in zip(a, f, strict=True)),
                sum(x * y for x, y in zip(b, f, strict=True)))

    def describe(self) -> str:
        """One line: fit quality as deflection and torque."""
        r, t = self.residual_rms, self.torque_rms
        return (f"holding map from {self.n} postures: residual {np.degrees(r[0]):.3f}° / "
                f"{np.degrees(r[1]):.3f}° (MCP / PIP), i.e. {t[0] * 1e3:.2f} / "
                f"{t[1] * 1e3:.2f} mN·m")


def holding_deflections(models: ModelSet, exo: np.ndarray, motor: np.ndarray) -> np.ndarray:
    """Cable deflections y = α θ_m − (θ_e − θ_j0) per joint from readings (N, 2) [rad]."""
    instance(models, ModelSet, "models", "a ModelSet (exohand.control.nominal_models)")
    exo, motor = as_array(exo, "exo", "rad"), as_array(motor, "motor", "rad")
    if exo.ndim != 2 or exo.shape[1] != 2 or motor.shape != exo.shape:
        raise InvalidInputError(f"exo and motor readings must both be (N, 2), got {exo.shape} "
                                f"and {motor.shape}")
    for a, name in ((exo, "exo"), (motor, "motor")):
        if a.size and np.max(np.abs(a)) > MAX_ANGLE:
            raise InvalidInputError(f"{name} readings must be angles within ±{MAX_ANGLE:g} rad, "
                                    f"got {np.max(np.abs(a)):.3g}")
    alpha = np.array([s.alpha for s in models.sea])
    theta0 = np.array([s.theta_j0 for s in models.sea])
    return alpha * motor - (exo - theta0)


def fit_holding(models: ModelSet, exo: np.ndarray, motor: np.ndarray) -> HoldingMap:
    """Fit y_h(θ_e) to postures held still off contact.

    Parameters
    ----------
    models : ModelSet
        For the SEA's α, θ_j0 and stiffness.
    exo, motor : array_like, shape (N, 2)
        Exo sensor and motor encoder readings [rad], one row per held posture (each averaged
        over its hold), N >= 12 postures that span both exo angles.

    Raises
    ------
    InvalidInputError
        Wrong shapes, non-finite readings, too few postures, or postures that leave the
        quadratic unidentifiable (e.g. one exo angle never moves).
    """
    y = holding_deflections(models, exo, motor)
    e = np.asarray(exo, dtype=float)
    n = e.shape[0]
    if n < 2 * N_TERMS:
        raise InvalidInputError(f"fit_holding needs at least {2 * N_TERMS} held postures, got {n}")
    A = np.array([_features(a, b) for a, b in e])
    # Columns scaled to unit norm so that the rank test does not depend on the units.
    scale = np.linalg.norm(A, axis=0)
    if np.min(scale) <= 0.0:
        raise InvalidInputError("fit_holding: the postures leave a term identically zero")
    As = A / scale
    s = np.linalg.svd(As, compute_uv=False)
    if s[-1] / s[0] < 1e-6:
        raise InvalidInputError(
            f"fit_holding: the held postures do not span both exo angles (condition "
            f"{s[0] / s[-1]:.2e}); hold a grid of postures")
    coef_s, *_ = np.linalg.lstsq(As, y, rcond=None)  # (6, 2)
    resid = y - As @ coef_s
    dof = n - N_TERMS
    sigma2 = np.sum(resid ** 2, axis=0) / dof
    cov = np.linalg.inv(As.T @ As)
    coef = (coef_s / scale[:, None]).T
    se = (np.sqrt(np.outer(sigma2, np.diag(cov))) / scale[None, :])
    rms = np.sqrt(np.mean(resid ** 2, axis=0))
    K = np.array([s_.stiffness for s_ in models.sea])
    return HoldingMap(coef=coef, se=se, residual_rms=rms, torque_rms=K * rms,
                      lo=(float(e[:, 0].min()), float(e[:, 1].min())),
                      hi=(float(e[:, 0].max()), float(e[:, 1].max())), n=int(n))
