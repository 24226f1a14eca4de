"""Calibrating the exo's SEA drives from a logged grasp: each spring's rate and dead-band edge.

The grasp controller (:class:`~exohand.control.grasp.HandGraspController`) reads each SEA's
torque from the cable stretch it measures (Eq. 7 across the dead band, Eq. 8's c_r, c_l):

    τ̂ = 2 k r_j (x − r_m c_r)  for x > r_m c_r,   τ̂ = 2 k r_j (x − r_m c_l)  for x < r_m c_l,

x = r_m (θ_m − z) − r_j (θ_e − θ_j0) from the motor and exo encoders, z the motor zeros read
where the springs are taken to be unloaded (:meth:`HandGraspController.sea_stretch`). A
drive's spring rate and the slack of its cable vary from unit to unit and with how the cable
is clamped — the seed identifies c_r, c_l from data (§IV.B); on the hand plant the dead bands
the controller does not know are the largest error of the force chain
(``benchmarks/README.md``, "A first look at the hand-hold task").

With the object instrumented (load cells), the torque each exo joint carries in a slow, near
static grasp follows from the measured contact force through the model's chain (J_feᵀ J_cᵀ f
plus the links' weight: :meth:`HandGraspController.load_torques`). :func:`fit_drives` fits
τ = K (x − e) by least squares on the logged samples where a drive is engaged (|τ| above
``min_torque``, on the side most of them are), giving the two numbers the torque estimate
uses: K = 2 k r_j and the band's edge e = r_m c on that side. The fit takes up whatever the
model's chain gets wrong at that grasp as well (a task-space calibration: it holds for the
set-up it was logged on). A drive whose engaged torques span less than ``min_span``, whose fit
gives a rate outside [1/4, 4]× the nominal one or an edge on the wrong side of zero, keeps its
nominal values; :class:`DriveFit` says which and why. The other side of a fitted band keeps
its nominal edge (a grasp loads one side). Written here by hand: a straight-line fit per drive,
no library does this model.

What a fitted edge is relative to: x is measured from the motor zeros the controller reads at
its first step (``z = θ_m − r_j (θ_e − θ_j0) / r_m``, which no fitted number changes: k enters
only through the torque). So the edge holds for a run that starts as the logged one did — the
same device and set-up, its springs unloaded at the first reading (the pinch's calibration and
task runs: the same seed and start). The unfitted side keeps its nominal edge relative to that
same zero, as wrong as it was. A fitted rate also changes the torque loop's gain and the
spring-law feed-forward, which use k.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .._validate import as_array, as_float, check_name, instance
from ..errors import InvalidInputError
from ..exo.drive_specs import MOTOR_LIMITS
from ..exo.drives import JointDrive
from ..exo.hand_exo import HandExo
from ..exo.transmission import SEA

__all__ = ["MIN_SAMPLES", "MIN_SPAN", "MIN_TORQUE", "DriveFit", "fit_drives"]

MIN_TORQUE = 5e-3  # [N·m] a sample this loaded counts as engaged (≈ 10 × a testbed joint's
# bearing friction at its lowest, well above the encoders' torque resolution ~4e-5 N·m)
MIN_SPAN = 0.02  # [N·m] the engaged torques must span this much for a rate to be fitted
MIN_SAMPLES = 50  # engaged samples needed (a 1 kHz log: 50 ms of them)
RATE_BOUNDS = (0.25, 4.0)  # a fitted rate this far from the nominal one is refused [×]
# A fitted dead-band edge beyond this share of the motor's travel (MOTOR_LIMITS, at the
# cable: r_m × 0.58 rad) is refused: a band that wide leaves the drive no torque range.
# Narrower ones are kept: on the human hand the fit's edges reach 3.3-5.1× nominal (the thumb
# CMC's: the straps' give is read as slack), which is what that calibration measures.
EDGE_TRAVEL = 0.5
MAX_STRETCH = 0.1  # [m] a logged stretch beyond this is not a cable's (a broken reading)
MAX_TORQUE = 100.0  # [N·m] nor a torque beyond this an exo joint's


class DriveFit(NamedTuple):
    """What the log said about one drive.

    Attributes
    ----------
    joint : str
        Exo joint name.
    fitted : bool
        Whether the drive's rate and edge were replaced.
    reason : str
        Why not (empty when fitted).
    side : str or None
        ``"r"`` (positive torques: c_r fitted) or ``"l"``; None with too few engaged samples.
    rate, edge : float
        The fit's K = 2 k r_j [N·m/m] and edge e = r_m c [m] (NaN-free: the nominal values when
        not fitted).
    nominal_rate, nominal_edge : float
        The drive's own K and edge on that side (c_r, or c_l, times r_m) [N·m/m], [m].
    samples : int
        Engaged samples on that side.
    span : float
        Their torque range [N·m].
    rms : float
        The fit's RMS torque residual [N·m] (0 when not fitted).
    """

    joint: str
    fitted: bool
    reason: str
    side: str | None
    rate: float
    edge: float
    nominal_rate: float
    nominal_edge: float
    samples: int
    span: float
    rms: float


def fit_drives(hand_exo: HandExo, stretch: dict, torque: dict, *,
               min_torque: float = MIN_TORQUE, min_span: float = MIN_SPAN,
               min_samples: int = MIN_SAMPLES) -> tuple[HandExo, dict[str, tuple[DriveFit, ...]]]:
    """Fit each logged drive's spring rate and dead-band edge; the calibrated :class:`HandExo`.

    Parameters
    ----------
    hand_exo : HandExo
        The nominal models the log was taken with.
    stretch : dict of str to array_like, shape (N, n)
        Finger → the cable stretch x of each of its n drives per sample [m]
        (:meth:`HandGraspController.sea_stretch`).
    torque : dict of str to array_like, shape (N, n)
        Finger → the torque each drive carried then [N·m]
        (:meth:`HandGraspController.load_torques` of the measured contact force).
    min_torque, min_span : float
        Engaged threshold and the torque span a fit needs [N·m].
    min_samples : int
        Engaged samples a fit needs.

    Returns
    -------
    (HandExo, dict of str to tuple of DriveFit)
        The hand exo with the fitted drives (the fingers not logged, and the drives not
        fitted, keep their own), and per logged finger what each drive's fit gave.

    Raises
    ------
    InvalidInputError
        An unknown finger, mismatched keys or shapes, a non-finite value.
    """
    instance(hand_exo, HandExo, "hand_exo", "an exohand.HandExo")
    if not isinstance(stretch, dict) or not isinstance(torque, dict) or not stretch:
        raise InvalidInputError("stretch and torque must be non-empty dicts of finger name to "
                                "(samples, drives) arrays")
    if set(stretch) != set(torque):
        raise InvalidInputError(f"stretch and torque must name the same fingers, got "
                                f"{sorted(stretch)} and {sorted(torque)}")
    min_torque = as_float(min_torque, "min_torque", "N·m", lo=0.0, hi=10.0)
    min_span = as_float(min_span, "min_span", "N·m", lo=0.0, hi=10.0)
    if isinstance(min_samples, bool) or not isinstance(min_samples, int) or min_samples < 2:
        raise InvalidInputError(f"min_samples must be an integer >= 2, got {min_samples!r}")
    drives = dict(hand_exo.drives)
    report = {}
    for f in stretch:
        check_name(f, hand_exo.finger_names, "finger")
        own = hand_exo.drives[f]
        x = _table(stretch[f], len(own), f"stretch[{f!r}]", "m", MAX_STRETCH)
        tau = _table(torque[f], len(own), f"torque[{f!r}]", "N·m", MAX_TORQUE)
        if x.shape != tau.shape:
            raise InvalidInputError(f"stretch[{f!r}] and torque[{f!r}] must have the same "
                                    f"shape, got {x.shape} and {tau.shape}")
        fits = tuple(_fit(d, x[:, i], tau[:, i], min_torque, min_span, min_samples)
                     for i, d in enumerate(own))
        drives[f] = tuple(_calibrated(d, r) if r.fitted else d
                          for d, r in zip(own, fits, strict=True))
        report[f] = fits
    out = HandExo(hand_exo.hand, hand_exo.modules, mode=hand_exo.mode, drives=drives)
    return out, report


def _table(a, n: int, what: str, unit: str, bound: float) -> np.ndarray:
    """``a`` as a finite (samples, n) float array within ±bound (the library's checks)."""
    v = as_array(a, what, unit, ndim=2, min_size=1)
    if v.shape[1] != n:
        raise InvalidInputError(f"{what} must be a (samples, {n}) array [{unit}], got shape "
                                f"{v.shape}")
    if float(np.max(np.abs(v))) > bound:
        raise InvalidInputError(f"{what} must lie within ±{bound:g} {unit}, got values up to "
                                f"{float(np.max(np.abs(v))):.6g}")
    return v


def _fit(d: JointDrive, x: np.ndarray, tau: np.ndarray, min_torque: float, min_span: float,
         min_samples: int) -> DriveFit:
    s = d.sea
    rate0 = 2.0 * s.k * s.r_j
    pos, neg = tau > min_torque, tau < -min_torque
    side = None if not (pos.any() or neg.any()) else ("r" if pos.sum() >= neg.sum() else "l")
    c = d.backlash[0] if side != "l" else d.backlash[1]
    edge0 = s.r_m * c

    def kept(reason: str, n: int = 0, span: float = 0.0) -> DriveFit:
        return DriveFit(d.joint, False, reason, side, rate0, edge0, rate0, edge0, n, span, 0.0)

    if side is None:
        return kept(f"no sample loaded beyond ±{min_torque:g} N·m")
    use = pos if side == "r" else neg
    n = int(use.sum())
    span = float(np.ptp(tau[use])) if n else 0.0
    if n < min_samples:
        return kept(f"{n} engaged samples (needs {min_samples})", n, span)
    if span < min_span:
        return kept(f"engaged torques span {span:.3g} N·m (needs {min_span:g})", n, span)
    A = np.column_stack([x[use], np.ones(n)])
    (a, b), *_ = np.linalg.lstsq(A, tau[use], rcond=None)
    lo, hi = RATE_BOUNDS
    if not (lo * rate0 <= a <= hi * rate0):
        return kept(f"fitted rate {a:.4g} N·m/m outside [{lo:g}, {hi:g}]× the nominal "
                    f"{rate0:.4g}", n, span)
    edge = -b / a
    if (side == "r" and edge < 0.0) or (side == "l" and edge > 0.0):
        return kept(f"fitted edge {edge:.3g} m on the wrong side of zero for c_{side}", n, span)
    widest = EDGE_TRAVEL * s.r_m * (MOTOR_LIMITS[1] - MOTOR_LIMITS[0])
    if abs(edge) > widest:
        return kept(f"fitted edge {edge:.3g} m is beyond half the motor's travel ({widest:.3g} "
                    f"m at the cable): a dead band no drive could work across", n, span)
    rms = float(math.sqrt(np.mean((A @ np.array([a, b]) - tau[use]) ** 2)))
    return DriveFit(d.joint, True, "", side, float(a), float(edge), rate0, edge0, n, span, rms)


def _calibrated(d: JointDrive, r: DriveFit) -> JointDrive:
    """``d`` with the fitted rate (k = K / 2 r_j) and the fitted side's edge (c = e / r_m)."""
    s = d.sea
    sea = SEA(k=r.rate / (2.0 * s.r_j), r_j=s.r_j, r_m=s.r_m, theta_j0=s.theta_j0)
    c = r.edge / s.r_m
    backlash = (c, d.backlash[1]) if r.side == "r" else (d.backlash[0], c)
    return JointDrive(d.joint, sea, backlash, d.motor_limits,
                      source=f"fitted to a logged grasp ({r.samples} samples); {d.source}")
