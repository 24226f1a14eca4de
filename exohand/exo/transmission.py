"""Series-elastic actuation through Bowden cables: the SEA spring law, backlash, its inverse.

Written by hand — these are the seed's own models (Eqs. 7–9), after Zhou, Zhang & Wen (IEEE
TAC 52(3), 2007) for the backlash and its smooth inverse:

* SEA (Eq. 7): two compression springs of stiffness k between the cable and the joint pulley,
  τ_j = 2k·r_j·(r_m·θ_m − r_j·(θ_j − θ_j0)).
* Backlash (Eq. 8): the cable's slack lets the motor turn through a dead band before the joint
  side follows: output α(θ_m − c_r) while the motor moves up and the right side is engaged,
  α(θ_m − c_l) while it moves down engaged, held in between (c_r > 0 > c_l, α = r_m/r_j).
* Smooth backlash inverse (Eq. 9): θ_m = θ_d/α + c_r·γ + c_l·(1 − γ), with the sigmoid
  γ = 1/(1 + exp(−ρ·θ̇_d)) of the desired output velocity. ρ is a tuning parameter only.

Angles [rad], radii [m], stiffness [N/m], torques [N·m].
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .._validate import as_array, as_float, as_real, as_vector, nonnegative
from .._validate import positive as _check_positive
from ..errors import InvalidInputError

__all__ = ["SEA", "Backlash", "BacklashParameters", "SmoothBacklashInverse",
           "identify_backlash"]


def _positive(name: str, value: float, hi: float = 1e6, unit: str = "",
              lo: float = 0.0) -> float:
    """A parameter > 0, in [``lo``, ``hi``] (bounds that keep every product finite)."""
    v = _check_positive(value, name, unit)
    if v > hi or v < lo:
        raise InvalidInputError(
            f"{name} must be in [{lo:g}, {hi:g}]{f' [{unit}]' if unit else ''}, got {v!r}")
    return v


def _offset(name: str, value: float) -> float:
    return as_float(value, name, "rad", lo=-1e3, hi=1e3)


# Largest magnitude accepted for an angle [rad], rate [rad/s] or torque [N·m]: far beyond any
# mechanism (10⁶ rad is 160 000 turns), and small enough that no product below overflows.
MAX_MAGNITUDE = 1e6
MAX_RATE = 1e12  # [rad/s] a desired velocity only sets the sigmoid's branch: a wider bound




def _angle(x, name: str, unit: str = "rad", bound: float = MAX_MAGNITUDE):
    """A finite float (scalar input) or finite float array: the transmission's public inputs."""
    return as_real(x, name, unit, bound=bound)


def _broadcast(a, b, names: str):
    """Check that two inputs broadcast together (scalars or arrays)."""
    if type(a) is float or type(b) is float:
        return  # a scalar broadcasts with anything
    try:
        np.broadcast_shapes(np.shape(a), np.shape(b))
    except ValueError:
        raise InvalidInputError(
            f"{names} must have compatible shapes, got {np.shape(a)} and {np.shape(b)}") from None


@dataclass(frozen=True)
class SEA:
    """The series-elastic actuator of one exo joint (seed Eq. 7).

    Parameters
    ----------
    k : float
        Stiffness of each of the two springs [N/m].
    r_j, r_m : float
        Joint and motor pulley radii [m].
    theta_j0 : float
        Joint angle at which the springs are relaxed with the motor at zero [rad].
    """

    k: float
    r_j: float
    r_m: float
    theta_j0: float = 0.0

    def __post_init__(self):
        _positive("SEA.k", self.k, 1e9, "N/m")
        # Pulleys from a micron: a subnormal radius would overflow τ/(2k·r_j).
        _positive("SEA.r_j", self.r_j, 10.0, "m", lo=1e-6)
        _positive("SEA.r_m", self.r_m, 10.0, "m", lo=1e-6)
        _offset("SEA.theta_j0", self.theta_j0)

    @classmethod
    def maestro_mcp(cls) -> SEA:
        """The Maestro's index MCP SEA (REFERENCE §3): k 1689 N/m, r_j 12.5 mm, r_m 13.83 mm."""
        return cls(k=1689.0, r_j=0.0125, r_m=0.01383)

    @classmethod
    def maestro_pip(cls) -> SEA:
        """The Maestro's index PIP SEA (REFERENCE §3): k 1407.5 N/m, r_j 11.7 mm, r_m 13.83 mm."""
        return cls(k=1407.5, r_j=0.0117, r_m=0.01383)

    @property
    def alpha(self) -> float:
        """Transmission ratio α = r_m / r_j [-]."""
        return self.r_m / self.r_j

    @property
    def stiffness(self) -> float:
        """Joint-side torsional stiffness 2k·r_j² [N·m/rad]."""
        return 2.0 * self.k * self.r_j * self.r_j

    def torque(self, theta_m, theta_j):
        """Joint torque for motor angle and joint angle (Eq. 7) [N·m]."""
        theta_m, theta_j = _angle(theta_m, "theta_m"), _angle(theta_j, "theta_j")
        _broadcast(theta_m, theta_j, "theta_m and theta_j")
        return 2.0 * self.k * self.r_j * (self.r_m * np.asarray(theta_m)
                                          - self.r_j * (np.asarray(theta_j) - self.theta_j0))

    def motor_angle(self, tau, theta_j):
        """Motor angle that produces torque ``tau`` at joint angle ``theta_j`` (Eq. 7 inverted)."""
        tau, theta_j = _angle(tau, "tau", "N·m"), _angle(theta_j, "theta_j")
        _broadcast(tau, theta_j, "tau and theta_j")
        return (np.asarray(tau) / (2.0 * self.k * self.r_j)
                + self.r_j * (np.asarray(theta_j) - self.theta_j0)) / self.r_m

    def ideal_motor_angle(self, theta_jd):
        """The lossless map θ_m = (r_j/r_m)(θ_j,d − θ_j0): no slack, no load [rad]."""
        theta_jd = _angle(theta_jd, "theta_jd")
        return (np.asarray(theta_jd) - self.theta_j0) / self.alpha


class BacklashParameters(NamedTuple):
    """α [-], c_r [rad] (> 0) and c_l [rad] (< 0) of Eq. 8, motor-side offsets."""

    alpha: float
    c_r: float
    c_l: float


class Backlash:
    """Bowden-cable backlash (seed Eq. 8), a play operator with memory.

    Parameters
    ----------
    alpha : float
        Slope of the engaged branches, r_m/r_j [-].
    c_r, c_l : float
        Right (> 0) and left (< 0) offsets of the branches, on the motor side [rad].
    output0 : float, optional
        Initial output [rad] (default: the middle of the dead band at motor angle 0).
    """

    def __init__(self, alpha: float, c_r: float, c_l: float, *, output0: float | None = None):
        self.alpha = _positive("alpha", alpha)
        c_r, c_l = _offset("c_r", c_r), _offset("c_l", c_l)
        if not c_l <= 0.0 <= c_r:
            raise InvalidInputError(
                f"backlash offsets need c_l <= 0 <= c_r [rad], got c_r={c_r!r}, c_l={c_l!r}")
        self.c_r, self.c_l = c_r, c_l
        self.output = (-0.5 * self.alpha * (self.c_r + self.c_l) if output0 is None
                       else _offset("output0", output0))

    @property
    def parameters(self) -> BacklashParameters:
        """(α, c_r, c_l)."""
        return BacklashParameters(self.alpha, self.c_r, self.c_l)

    def __repr__(self) -> str:
        return (f"Backlash(alpha={self.alpha:.6g}, c_r={self.c_r:.6g}, c_l={self.c_l:.6g}, "
                f"output={self.output:.6g})")

    def step(self, theta_m: float) -> float:
        """Advance to motor angle ``theta_m`` [rad]; return the output angle [rad].

        Raises
        ------
        InvalidInputError
            For a non-finite or non-numeric ``theta_m`` (the state is left unchanged).
        """
        if not (type(theta_m) is float and -MAX_MAGNITUDE <= theta_m <= MAX_MAGNITUDE):
            theta_m = _angle(theta_m, "theta_m")
            if type(theta_m) is not float:
                raise InvalidInputError(
                    f"theta_m must be one motor angle [rad] (use run() for a series), got shape "
                    f"{np.shape(theta_m)}")
        a = self.alpha
        lo, hi = a * (theta_m - self.c_r), a * (theta_m - self.c_l)
        out = self.output
        if out < lo:  # pushed up on the right branch
            out = lo
        elif out > hi:  # pushed down on the left branch
            out = hi
        self.output = out  # otherwise held: inside the dead band
        return out

    def run(self, theta_m: np.ndarray) -> np.ndarray:
        """Outputs for a whole motor-angle time series, continuing from the current state.

        The play operator is a recursion (each output depends on the previous one), so it
        runs as one tight loop over plain floats — about 0.1 µs a sample.
        """
        values = np.asarray(_angle(theta_m, "theta_m"), dtype=float).ravel().tolist()
        a, cr, cl = self.alpha, self.c_r, self.c_l
        out = self.output
        result = []
        append = result.append
        for v in values:
            lo = a * (v - cr)
            if out < lo:
                out = lo
            else:
                hi = a * (v - cl)
                if out > hi:
                    out = hi
            append(out)
        self.output = out
        return np.asarray(result).reshape(np.shape(theta_m))


class SmoothBacklashInverse:
    """The smooth backlash inverse (seed Eq. 9): motor command for a desired output.

    Parameters
    ----------
    alpha, c_r, c_l : float
        The backlash the inverse assumes (its *model*; the plant's may differ).
    rho : float
        Sharpness of the switch between the branches [s/rad]: larger is sharper.
    theta_0 : float
        Output offset θ_j0 [rad] kept from Eq. 11 (Eq. 12 drops it).
    """

    def __init__(self, alpha: float, c_r: float, c_l: float, *, rho: float = 50.0,
                 theta_0: float = 0.0):
        self.alpha = _positive("alpha", alpha)
        self.c_r, self.c_l = _offset("c_r", c_r), _offset("c_l", c_l)
        self.rho = _positive("rho", rho, 1e9, "s/rad")
        self.theta_0 = _offset("theta_0", theta_0)

    def __repr__(self) -> str:
        return (f"SmoothBacklashInverse(alpha={self.alpha:.6g}, c_r={self.c_r:.6g}, "
                f"c_l={self.c_l:.6g}, rho={self.rho:.6g})")

    def gamma(self, velocity):
        """The branch weight γ(θ̇_d) ∈ (0, 1) [-]."""
        v = np.asarray(_angle(velocity, "velocity", "rad/s", MAX_RATE))
        x = np.clip(self.rho * v, -700.0, 700.0)
        return 1.0 / (1.0 + np.exp(-x))

    def __call__(self, theta_d, velocity):
        """Motor angle [rad] for desired output ``theta_d`` [rad] moving at ``velocity`` [rad/s]."""
        theta_d = _angle(theta_d, "theta_d")
        velocity = _angle(velocity, "velocity", "rad/s", MAX_RATE)
        _broadcast(theta_d, velocity, "theta_d and velocity")
        g = self.gamma(velocity)
        return (np.asarray(theta_d) - self.theta_0) / self.alpha + self.c_r * g + self.c_l * (1 - g)

    def command(self, theta_d: float, velocity: float) -> float:
        """Scalar fast path of :meth:`__call__` (the control loop)."""
        if not (type(theta_d) is float and type(velocity) is float
                and -MAX_MAGNITUDE <= theta_d <= MAX_MAGNITUDE
                and -MAX_RATE <= velocity <= MAX_RATE):  # one test on the 1 kHz path
            theta_d = _angle(theta_d, "theta_d")
            velocity = _angle(velocity, "velocity", "rad/s", MAX_RATE)
            if type(theta_d) is not float or type(velocity) is not float:
                raise InvalidInputError("command takes one theta_d [rad] and one velocity "
                                        "[rad/s] (use the call for arrays)")
        # max(-700, min(700, ρ θ̇)) spelt out (the builtin calls cost more at 1 kHz).
        x = self.rho * velocity
        x = x if x < 700.0 else 700.0
        x = x if x > -700.0 else -700.0
        g = 1.0 / (1.0 + math.exp(-x))
        return (theta_d - self.theta_0) / self.alpha + self.c_r * g + self.c_l * (1.0 - g)


def identify_backlash(theta_m: np.ndarray, theta_j: np.ndarray, *,
                      min_step: float = 1e-6) -> BacklashParameters:
    """Fit (α, c_r, c_l) of Eq. 8 to a log of motor and output angles.

    While engaged, the output moves with the motor: θ_j = α·θ_m − α·c_r on the way up and
    θ_j = α·θ_m − α·c_l on the way down. Samples where the output moves (by more than
    ``min_step``) are sorted by direction and one least-squares fit with a shared slope gives
    α and both intercepts.

    Parameters
    ----------
    theta_m, theta_j : array_like, shape (N,)
        Motor-side and output angles [rad], sampled in time order.
    min_step : float
        Output change between samples below which the transmission is taken as disengaged.

    Returns
    -------
    BacklashParameters
    """
    m = as_array(theta_m, "theta_m", "rad")
    j = as_array(theta_j, "theta_j", "rad")
    min_step = nonnegative(min_step, "min_step", "rad")
    if m.ndim != 1 or m.shape != j.shape or m.size < 10:
        raise InvalidInputError(
            f"theta_m and theta_j must be 1-D of equal length >= 10, got {m.shape}, {j.shape}")
    as_vector(m, m.size, "theta_m")
    as_vector(j, j.size, "theta_j")
    dj = np.diff(j)
    up, down = dj > min_step, dj < -min_step
    if up.sum() < 3 or down.sum() < 3:
        raise InvalidInputError(
            "the log must move the output both ways while engaged (at least 3 samples each)")
    rows = np.flatnonzero(up | down) + 1
    A = np.column_stack([m[rows], up[rows - 1].astype(float), down[rows - 1].astype(float)])
    alpha, a_r, a_l = np.linalg.lstsq(A, j[rows], rcond=None)[0]
    return BacklashParameters(float(alpha), float(-a_r / alpha), float(-a_l / alpha))
