"""Calibrating the finger-exo model from logged sensor data, with identifiability.

The model-based controllers are only as good as their model: a millimetre on the PIP
four-bar's 11 mm output link is ≈ 5° at the finger PIP (the seed's §VI asks for a calibration
phase). The candidate parameters are the hand length (the phalanges), the exo dimensions — MCP
pivot, crank, rail offset, the PIP four-bar's links — and the zero offsets of the exo and finger
joint sensors. Logged (exo sensor, finger sensor) pairs do not determine all of them: some
combinations trade off exactly (a common offset of the exo and finger MCP sensors is one) and
others only weakly. :func:`identifiability` says which: the singular value decomposition of
the calibration Jacobian, its columns scaled by each parameter's prior uncertainty, gives the
parameter combinations (right singular vectors) and how well the data fix each — its standard
error is σ_r / s_i in units of the prior, σ_r the RMS residual. :func:`calibrate` fits only the
combinations whose standard error is below ``max_standard_error`` (Levenberg–Marquardt in that
subspace) and leaves the rest at their nominal values.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import NamedTuple

import numpy as np

from .._validate import as_batch, as_float, bounded_int, instance, nonnegative, positive
from ..errors import AssemblyError, InvalidInputError
from ..hand.hand import Hand
from .nominal import ModelSet, pen_finger_and_exo

__all__ = ["FINGERTIP_PARAMETERS", "PARAMETERS", "Calibration", "FingertipCalibration",
           "Identifiability", "calibrate", "calibrate_fingertip", "fingertip_models",
           "identifiability"]

PARAMETERS = ("hand_length", "mcp_pivot_x", "mcp_pivot_y", "crank", "rail_offset", "pip_input",
              "pip_coupler", "pip_output", "exo_offset_mcp", "exo_offset_pip",
              "finger_offset_mcp", "finger_offset_pip")
# Prior uncertainty of each parameter (the Jacobian's column scale): hand length 4 mm (≈ 1 mm
# on a phalanx), exo dimensions 1 mm, sensor zeros 0.5° [E].
SCALES = np.array([4e-3] + [1e-3] * 7 + [math.radians(0.5)] * 4)


class Identifiability(NamedTuple):
    """What logged angles determine: the scaled calibration Jacobian's SVD.

    Attributes
    ----------
    singular_values : ndarray, shape (12,)
        Of J·diag(SCALES) [rad per prior unit], descending.
    directions : ndarray, shape (12, 12)
        Rows: the parameter combinations (right singular vectors, in prior units).
    standard_errors : tuple of float or None, length 12
        σ_r / s_i: how well the data fix each combination, in prior units; ``None`` for a
        combination the data do not determine at all (s_i numerically zero: unidentifiable,
        not an infinite number).
    rank : int
        Combinations with standard error below the threshold: the ones fitted.
    condition : float or None
        s_max / s_min of the full Jacobian (huge: some combinations are barely determined;
        ``None``: some are not determined at all, s_min numerically zero).
    noise : float
        σ_r used [rad] (fingertip calibration: [m]).
    names : tuple of str
        The parameters, in column order.
    """

    singular_values: np.ndarray
    directions: np.ndarray
    standard_errors: np.ndarray
    rank: int
    condition: float
    noise: float
    names: tuple[str, ...] = PARAMETERS

    @property
    def identifiable(self) -> tuple[bool, ...]:
        """Per combination, whether the data determine it at all (its standard error is set)."""
        return tuple(se is not None for se in self.standard_errors)

    def describe(self, i: int, top: int = 4) -> str:
        """Combination ``i`` as its largest parameter weights."""
        from .._validate import as_int

        i = as_int(i, "i", lo=-len(self.names), hi=len(self.names) - 1)
        top = as_int(top, "top", lo=1)
        v = self.directions[i]
        names = (f"{v[k]:+.2f} {self.names[k]}" for k in np.argsort(-np.abs(v))[:top])
        se = self.standard_errors[i]
        shown = "unidentifiable" if se is None else f"se {se:.2g}"
        return f"s={self.singular_values[i]:.3g} ({shown}): " + ", ".join(names)


class Calibration(NamedTuple):
    """Result of :func:`calibrate`.

    Attributes
    ----------
    models : ModelSet
        The calibrated models (finger, exo, sensor offsets), with the nominal SEAs and backlash.
    exo_offset, finger_offset : ndarray, shape (2,)
        Fitted zero offsets of the exo and finger joint sensors [rad] (reading − truth). Only
        their identifiable combinations mean anything (see ``identifiability``).
    parameters : dict of str to float
        Every parameter's value (SI): fitted combinations moved, the rest nominal.
    rms_before, rms_after : float
        RMS of finger-angle residuals with the nominal and the calibrated model [rad].
    iterations : int
        Levenberg–Marquardt iterations.
    identifiability : Identifiability
        The analysis the fit was restricted by (at the nominal parameters, σ_r the fit's RMS).
    """

    models: ModelSet
    exo_offset: np.ndarray
    finger_offset: np.ndarray
    parameters: dict[str, float]
    rms_before: float
    rms_after: float
    iterations: int
    identifiability: Identifiability


def _nominal_vector(models: ModelSet, hand_length: float) -> np.ndarray:
    g0 = models.exo.full.geometry
    return np.array([hand_length, *g0.mcp_pivot, g0.crank, g0.rail_offset, *g0.pip_links,
                     *models.exo_offset, *models.finger_offset], dtype=float)


# Logged samples a fit takes (checked before any work): each residual is vectorised over them,
# ≈ 1 µs a sample, and the fits evaluate a few hundred residuals.
MAX_SAMPLES = 100_000
MAX_NOISE = 1.0  # [rad or m] a residual RMS past a radian (or a metre) is no model at all


def _check(exo_angles, finger_angles) -> tuple[np.ndarray, np.ndarray]:
    return _paired(exo_angles, "exo_angles", "rad", finger_angles, "finger_angles", "rad")


def _models_arg(models) -> ModelSet:
    return instance(models, ModelSet, "models", "a ModelSet (exohand.control.nominal_models)")


def _max_se(value) -> float:
    v = positive(value, "max_standard_error")
    if v > 1e6:
        raise InvalidInputError(f"max_standard_error must be in (0, 1e6] (prior units), got {v!r}")
    return v


def _hand_length(value) -> float:
    return as_float(value, "hand_length", "m", lo=0.12, hi=0.26)  # Hand.from_dimensions' range


def _paired(a, a_name: str, a_unit: str, b, b_name: str,
            b_unit: str) -> tuple[np.ndarray, np.ndarray]:
    """Two logged series of (N, 2) samples, N >= 20, checked together."""
    qa, _ = as_batch(a, 2, a_name, a_unit, bound=1e3)
    qb, _ = as_batch(b, 2, b_name, b_unit, bound=1e3)
    if qa.shape[0] > MAX_SAMPLES:
        raise InvalidInputError(
            f"{a_name} holds {qa.shape[0]} samples; at most {MAX_SAMPLES} (≈ 30 s of fitting at "
            "the bound): decimate the log")
    if qa.shape != qb.shape or qa.shape[0] < 20:
        raise InvalidInputError(
            f"{a_name} and {b_name} must both be (N, 2) with N >= 20, got {qa.shape} and "
            f"{qb.shape}")
    return qa, qb


def _residual(models, x, qe, qf, lengths=None):
    try:
        return (_predict(models, x, qe, lengths) - qf).ravel()
    except (AssemblyError, InvalidInputError):
        return None  # the loops do not close with these dimensions


def _scaled_jacobian(models, x, qe, qf, lengths=None, scales=SCALES) -> np.ndarray:
    """∂r/∂(x / scales) by central differences (steps 1e-3 of each prior scale)."""
    cols = []
    for j in range(x.size):
        if scales[j] == 0.0:  # a parameter held fixed: no column
            cols.append(np.zeros(qe.size))
            continue
        h = 1e-3 * scales[j]
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        rp = _residual(models, xp, qe, qf, lengths)
        rm = _residual(models, xm, qe, qf, lengths)
        if rp is None or rm is None:
            raise InvalidInputError("the model cannot assemble near the nominal parameters at "
                                    "the logged exo angles")
        cols.append((rp - rm) / (2.0 * h) * scales[j])
    return np.stack(cols, axis=1)


def identifiability(models: ModelSet, exo_angles: np.ndarray, finger_angles: np.ndarray, *,
                    hand_length: float = 0.19, noise: float | None = None,
                    max_standard_error: float = 0.1) -> Identifiability:
    """Which parameter combinations the logged data determine (see the module docstring).

    Parameters
    ----------
    models : ModelSet
        The nominal models (the point of the analysis).
    exo_angles, finger_angles : array_like, shape (N, 2)
        Logged sensor readings [rad].
    hand_length : float
        Hand length of the nominal model [m].
    noise : float, optional
        σ_r, the residual RMS to expect [rad] (default: the nominal model's RMS residual, an
        upper bound).
    max_standard_error : float
        A combination counts as identifiable when σ_r / s_i is below this (prior units).
    """
    models = _models_arg(models)
    qe, qf = _check(exo_angles, finger_angles)
    hand_length = _hand_length(hand_length)
    if noise is not None:
        noise = nonnegative(noise, "noise", "rad")
        if noise > MAX_NOISE:
            raise InvalidInputError(f"noise must be in [0, {MAX_NOISE:g}] [rad], got {noise!r}")
    max_standard_error = _max_se(max_standard_error)
    x0 = _nominal_vector(models, hand_length)
    r0 = _residual(models, x0, qe, qf)
    if r0 is None:
        raise InvalidInputError("the nominal model cannot assemble at the logged exo angles")
    return _analyse(_scaled_jacobian(models, x0, qe, qf),
                    float(np.sqrt(np.mean(r0 * r0))) if noise is None else float(noise),
                    max_standard_error)


def _analyse(J: np.ndarray, noise: float, max_se: float,
             names: tuple[str, ...] = PARAMETERS) -> Identifiability:
    _, s, Vt = np.linalg.svd(J, full_matrices=False)
    # Numerically zero singular values (an exact trade-off): no standard error at all.
    tiny = s[0] * 1e-10 if s.size and s[0] > 0.0 else 0.0
    with np.errstate(divide="ignore"):
        se = np.where(s > tiny, noise / np.where(s > tiny, s, 1.0), np.inf)
    rank = int(np.sum(se < max_se))
    condition = float(s[0] / s[-1]) if s[-1] > tiny else None
    known = (s > tiny) & np.isfinite(se)  # (σ_r / s can overflow for s near the smallest float)
    errors = tuple(float(v) if good else None for v, good in zip(se, known, strict=True))
    return Identifiability(s, Vt, errors, rank, condition, noise, names)


def calibrate(models: ModelSet, exo_angles: np.ndarray, finger_angles: np.ndarray, *,
              hand_length: float = 0.19, max_iterations: int = 30,
              max_standard_error: float = 0.1,
              lengths: tuple[float, float] | None = None) -> Calibration:
    """Fit the identifiable combinations of the finger-exo model to logged angle pairs.

    Parameters
    ----------
    models : ModelSet
        The nominal models (their geometry is the starting point).
    exo_angles, finger_angles : array_like, shape (N, 2)
        Logged exo (MCP, PIP) and finger (MCP, PIP) sensor readings [rad], N ≥ 20, covering
        the range the model will be used in.
    hand_length : float
        Hand length of the nominal model [m].
    max_iterations : int
        Iteration cap.
    max_standard_error : float
        Fit a combination only if the data fix it to better than this (prior units). The
        residual RMS σ_r is the nominal model's at first, then the fit's; if the fit's smaller
        σ_r admits more combinations, they are added and the fit repeated once.
    lengths : tuple of float, optional
        Proximal and middle phalanx lengths [m] known from :func:`calibrate_fingertip`: the
        finger keeps them and ``hand_length`` is not fitted.

    Returns
    -------
    Calibration
    """
    models = _models_arg(models)
    qe, qf = _check(exo_angles, finger_angles)
    hand_length = _hand_length(hand_length)
    max_iterations = bounded_int(max_iterations, "max_iterations", lo=1, hi=1000,
                                 cost="each one ≈ 13 residuals of the whole log")
    max_standard_error = _max_se(max_standard_error)
    if lengths is not None:
        from .._validate import as_vector

        lv = as_vector(lengths, 2, "lengths", "m")
        if not np.all((lv > 0.005) & (lv < 0.2)):
            raise InvalidInputError(f"lengths must be two phalanx lengths in (0.005, 0.2) [m], "
                                    f"got {lv.tolist()}")
    x0 = _nominal_vector(models, hand_length)
    scales = SCALES.copy()
    if lengths is not None:
        lengths = (float(lengths[0]), float(lengths[1]))
        scales[0] = 0.0  # the phalanges are known: hand_length held
    r0 = _residual(models, x0, qe, qf, lengths)
    if r0 is None:
        raise InvalidInputError("the nominal model cannot assemble at the logged exo angles")
    rms_before = float(np.sqrt(np.mean(r0 * r0)))
    J0 = _scaled_jacobian(models, x0, qe, qf, lengths, scales)
    ident = _analyse(J0, rms_before, max_standard_error)
    x, r, iterations = x0, r0, 0
    for _ in range(2):
        basis = scales[:, None] * ident.directions[:ident.rank].T  # (12, rank)
        x, r, iterations = _fit(models, x0, basis, qe, qf, max_iterations, lengths)
        rms = float(np.sqrt(np.mean(r * r)))
        again = _analyse(J0, rms, max_standard_error)
        if again.rank == ident.rank:
            ident = again
            break
        ident = again
    calibrated = _models(models, x, lengths)
    names = dict(zip(PARAMETERS, (float(v) for v in x), strict=True))
    return Calibration(calibrated, x[8:10].copy(), x[10:12].copy(), names, rms_before,
                       float(np.sqrt(np.mean(r * r))), iterations, ident)


def _fit(models, x0, basis, qe, qf, max_iterations, lengths=None):
    """Levenberg–Marquardt over x = x0 + basis z (numerical Jacobian in z)."""
    z = np.zeros(basis.shape[1])

    def res(z):
        return _residual(models, x0 + basis @ z, qe, qf, lengths)

    r = res(z)
    lam, iterations = 1e-3, 0
    if z.size == 0:
        return x0, r, 0
    for iterations in range(1, max_iterations + 1):  # noqa: B007 - reported after the loop
        J = np.zeros((r.size, z.size))
        for j in range(z.size):
            h = 1e-3
            zp = z.copy()
            zp[j] += h
            rp = res(zp)
            if rp is None:
                zp[j] -= 2 * h
                rp = res(zp)
                J[:, j] = (r - rp) / h if rp is not None else 0.0
            else:
                J[:, j] = (rp - r) / h
        A, g = J.T @ J, J.T @ r
        improved = False
        for _ in range(12):
            step = np.linalg.solve(A + lam * np.diag(np.diag(A) + 1e-12), -g)
            r_new = res(z + step)
            if r_new is not None and r_new @ r_new < r @ r:
                z, r, lam, improved = z + step, r_new, max(lam / 3.0, 1e-9), True
                break
            lam *= 4.0
        if not improved or np.max(np.abs(step)) < 1e-7:
            break
    return x0 + basis @ z, r, iterations


def _models(models: ModelSet, x: np.ndarray, lengths: tuple[float, float] | None = None
            ) -> ModelSet:
    g0 = models.exo.full.geometry
    geometry = replace(g0, mcp_pivot=(float(x[1]), float(x[2])), crank=float(x[3]),
                       rail_offset=float(x[4]), pip_links=(float(x[5]), float(x[6]),
                                                           float(x[7])))
    # the index alone: the pen finger and its module need no other finger (≈ 190 builds a fit)
    hand = Hand.from_dimensions(hand_length=float(x[0]), fingers=("index",))
    finger, exo = pen_finger_and_exo(hand, geometry, lengths=lengths)
    return models._replace(finger=finger, exo=exo, exo_offset=(float(x[8]), float(x[9])),
                           finger_offset=(float(x[10]), float(x[11])))


def _predict(models: ModelSet, x: np.ndarray, qe_meas: np.ndarray,
             lengths: tuple[float, float] | None = None) -> np.ndarray:
    m = _models(models, x, lengths)
    return m.exo.finger_angles(qe_meas - x[8:10]) + x[10:12]


# ---------------------------------------------------------------------- the fingertip
FINGERTIP_PARAMETERS = ("proximal", "middle", "mcp_x", "mcp_y", "mocap_rotation",
                        "finger_offset_mcp", "finger_offset_pip")
# Prior uncertainty: a phalanx length 1 mm, the MCP centre in the motion-capture frame 2 mm, the
# frame's rotation and the sensor zeros 0.5° [E].
FINGERTIP_SCALES = np.array([1e-3, 1e-3, 2e-3, 2e-3] + [math.radians(0.5)] * 3)


class FingertipCalibration(NamedTuple):
    """Result of :func:`calibrate_fingertip`.

    Attributes
    ----------
    lengths : ndarray, shape (2,)
        Proximal phalanx (MCP → PIP) and middle phalanx (PIP → pen tip) lengths [m].
    mocap_frame : ndarray, shape (3,)
        MCP centre (x, y) [m] and rotation [rad] of the finger base frame in the motion-capture
        frame.
    finger_offset : ndarray, shape (2,)
        Finger joint sensor zeros (reading − truth) [rad].
    parameters : dict of str to float
        Every parameter (SI): fitted combinations moved, the rest nominal.
    standard_errors : dict of str to float
        Each parameter's standard error from the fit's covariance in the fitted subspace (SI;
        zero for a parameter the data do not move).
    rms_before, rms_after : float
        RMS fingertip residual with the nominal and the calibrated finger [m].
    identifiability : Identifiability
        The analysis the fit was restricted by.
    """

    lengths: np.ndarray
    mocap_frame: np.ndarray
    finger_offset: np.ndarray
    parameters: dict[str, float]
    standard_errors: dict[str, float]
    rms_before: float
    rms_after: float
    identifiability: Identifiability


def _tip_model(x: np.ndarray, qf: np.ndarray) -> np.ndarray:
    """Pen tip in the motion-capture frame for finger sensor readings ``qf`` (N, 2) [m]."""
    q1 = qf[:, 0] - x[5]
    q12 = q1 + qf[:, 1] - x[6]
    a1, a12 = q1 + x[4], q12 + x[4]
    return np.stack([x[2] + x[0] * np.cos(a1) + x[1] * np.cos(a12),
                     x[3] + x[0] * np.sin(a1) + x[1] * np.sin(a12)], axis=1)


def _tip_jacobian(x: np.ndarray, qf: np.ndarray) -> np.ndarray:
    """∂(tip residual)/∂x, analytic, rows (x0, y0, x1, y1, ...) (2N, 7)."""
    q1 = qf[:, 0] - x[5] + x[4]
    q12 = q1 + qf[:, 1] - x[6]
    c1, s1, c12, s12 = np.cos(q1), np.sin(q1), np.cos(q12), np.sin(q12)
    n = qf.shape[0]
    J = np.zeros((n, 2, 7))
    J[:, 0, 0], J[:, 1, 0] = c1, s1
    J[:, 0, 1], J[:, 1, 1] = c12, s12
    J[:, 0, 2], J[:, 1, 3] = 1.0, 1.0
    dx_dq1 = -x[0] * s1 - x[1] * s12  # ∂x/∂(absolute MCP angle)
    dy_dq1 = x[0] * c1 + x[1] * c12
    J[:, 0, 4], J[:, 1, 4] = dx_dq1, dy_dq1
    J[:, 0, 5], J[:, 1, 5] = -dx_dq1, -dy_dq1
    J[:, 0, 6], J[:, 1, 6] = x[1] * s12, -x[1] * c12
    return J.reshape(2 * n, 7)


def calibrate_fingertip(models: ModelSet, finger_angles: np.ndarray, tips: np.ndarray, *,
                        max_standard_error: float = 0.05) -> FingertipCalibration:
    """Phalanx lengths and MCP placement from motion-capture pen tips (the seed's §VI remedy).

    The pen finger is planar: tip = p_MCP + R(φ) (L₁ u(q₁) + L₂ u(q₁ + q₂)), q = reading −
    sensor zero, u(a) = (cos a, sin a). Its seven parameters (:data:`FINGERTIP_PARAMETERS`)
    are not all determined: the frame rotation φ and the MCP sensor zero enter only as their
    difference (an exact trade-off, standard error ∞). As for :func:`calibrate`, the SVD of the
    Jacobian scaled by the priors (:data:`FINGERTIP_SCALES`) says which combinations the data
    fix, and Gauss–Newton moves only those (the model is smooth and starts within a few
    millimetres: three to five iterations).

    Parameters
    ----------
    models : ModelSet
        The nominal models: the finger's lengths and the sensor zeros are the starting point.
    finger_angles : array_like, shape (N, 2)
        Finger (MCP, PIP) sensor readings [rad], N ≥ 20.
    tips : array_like, shape (N, 2)
        Motion-capture pen tip (x, y) at the same instants [m].
    max_standard_error : float
        Fit a combination only if its standard error is below this (prior units), σ_r being the
        nominal model's RMS residual, then the fit's.

    Returns
    -------
    FingertipCalibration
    """
    models = _models_arg(models)
    qf, p = _paired(finger_angles, "finger_angles", "rad", tips, "tips", "m")
    max_standard_error = _max_se(max_standard_error)
    lengths = models.finger.segment_lengths
    x0 = np.array([lengths[0], lengths[1], *models.mocap_frame, *models.finger_offset],
                  dtype=float)
    r0 = (_tip_model(x0, qf) - p).ravel()
    rms_before = float(np.sqrt(np.mean(r0 * r0)))
    noise = rms_before
    x = x0
    for _ in range(3):  # σ_r from the nominal fit, then from the fit's own residual
        Js = _tip_jacobian(x0, qf) * FINGERTIP_SCALES
        ident = _analyse(Js, noise, max_standard_error, FINGERTIP_PARAMETERS)
        basis = FINGERTIP_SCALES[:, None] * ident.directions[:ident.rank].T
        z = np.zeros(ident.rank)
        for _ in range(20):  # Gauss–Newton in the identifiable subspace
            x = x0 + basis @ z
            r = (_tip_model(x, qf) - p).ravel()
            A = _tip_jacobian(x, qf) @ basis
            step = np.linalg.lstsq(A, -r, rcond=None)[0]
            z = z + step
            if np.max(np.abs(step), initial=0.0) < 1e-10:
                break
        x = x0 + basis @ z
        r = (_tip_model(x, qf) - p).ravel()
        rms = float(np.sqrt(np.mean(r * r)))
        if abs(rms - noise) <= 0.01 * noise:
            noise = rms
            break
        noise = rms
    ident = _analyse(_tip_jacobian(x0, qf) * FINGERTIP_SCALES, noise, max_standard_error,
                     FINGERTIP_PARAMETERS)
    # Covariance of x in the fitted subspace: σ_r² B (AᵀA)⁻¹ Bᵀ.
    A = _tip_jacobian(x, qf) @ basis
    cov = noise ** 2 * basis @ np.linalg.pinv(A.T @ A) @ basis.T if basis.size else np.zeros(
        (7, 7))
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    names = dict(zip(FINGERTIP_PARAMETERS, (float(v) for v in x), strict=True))
    return FingertipCalibration(x[:2].copy(), x[2:5].copy(), x[5:7].copy(), names,
                                dict(zip(FINGERTIP_PARAMETERS, (float(v) for v in se),
                                         strict=True)),
                                rms_before, rms, ident)


def fingertip_models(models: ModelSet, fit: FingertipCalibration) -> ModelSet:
    """``models`` with the calibrated finger (lengths, motion-capture frame, sensor zeros).

    The exo model is rebuilt on the calibrated finger (its PIP four-bar grounds at the PIP).
    """
    models = _models_arg(models)
    instance(fit, FingertipCalibration, "fit", "a FingertipCalibration (calibrate_fingertip)")
    finger, exo = pen_finger_and_exo(Hand.default(), models.exo.full.geometry,
                                     lengths=(float(fit.lengths[0]), float(fit.lengths[1])))
    return models._replace(
        finger=finger, exo=exo, mocap_frame=tuple(float(v) for v in fit.mocap_frame),
        finger_offset=tuple(float(v) for v in fit.finger_offset))
