"""The ideal plant: a quasi-static stand-in for wiring tests only (no README result).

:class:`IdealPlant` is the old testbed: each 1 kHz step solves the torque balance of springs,
linkage, the finger's small passive stiffness and the environment with the controllers' *own*
closed-form models (jittered) and the same Eq. 8 backlash operator the controllers invert. It
is therefore close to the model by construction, and is kept only to exercise the controllers'
wiring quickly. The testbed every reported result comes from is the MuJoCo plant
(:mod:`exohand.testbed.plant`), which shares no model code.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .._validate import as_seed, as_vector, check_dataclass
from ..control.nominal import nominal_models, pen_finger_and_exo
from ..errors import AssemblyError, InvalidInputError
from ..exo.transmission import Backlash
from ..hand.hand import Hand
from ..types import Measurement

__all__ = ["IdealPlant", "PlantParameters"]

# The finger's mechanical stops engage smoothly over STOP_WIDTH, about 3 widths past its joint
# limits (a smooth stop keeps the torque balance differentiable).
STOP_WIDTH = math.radians(1.0)  # [rad]


@dataclass(frozen=True)
class PlantParameters:
    """Every number of the virtual testbed, SI, with where it comes from.

    [R] REFERENCE.md (the Maestro group's code and papers), [E] our estimate for hardware of
    this kind; none is tuned to reproduce the seed's results.
    """

    dt: float = 1e-3  # [s] the 1 kHz control loop
    motor_bandwidth_hz: float = 15.0  # [E] position loop of a small geared DC motor
    motor_limits: tuple[float, float] = (-math.pi / 6, math.pi / 5)  # [R] gearbox output [rad]
    motor_encoder_step: float = 2 * math.pi / (4 * 256 * 66)  # [R] 256 counts ×4, 66:1: 0.0053°
    joint_sensor_step: float = 2 * math.pi / 4096  # [E] 12-bit magneto-resistive sensor [rad]
    joint_sensor_noise: float = math.radians(0.05)  # [E] σ [rad]
    force_sensor_noise: float = 0.01  # [E] σ [N], a 6-axis F/T sensor of the RFT40 class
    mocap_noise: float = 0.2e-3  # [E] σ of a marker position [m]
    mocap_angle_noise: float = math.radians(0.5)  # [E] σ of a marker-derived joint angle [rad]
    backlash_mcp: tuple[float, float] = (0.005, -0.005)  # [R] lab-measured offsets [rad]
    backlash_pip: tuple[float, float] = (0.035, -0.035)  # [R]
    backlash_error: float = 0.2  # [E] relative σ of the plant's backlash vs the model's
    finger_stiffness: float = 0.01  # [E] passive stiffness of each testbed finger joint [N·m/rad]
    stop_stiffness: float = 2.0  # [E] the finger's mechanical stops beyond its limits [N·m/rad]
    environment_stiffness: float = 400.0  # [E] springs under the force sensor, x and y [N/m]
    length_error: float = 1e-3  # [E] σ of exo link length and mounting errors [m]
    hand_length_error: float = 4e-3  # [E] σ of hand length: phalanges off by ≈ 1 mm [m]
    sensor_offset: float = math.radians(0.25)  # [E] σ of joint sensor calibration offsets [rad]
    motor_offset: float = math.radians(2.0)  # [E] σ of the motors' zero: no homing (seed §VI)
    # Multipliers for the sensitivity sweep (1 = the values above).
    backlash_scale: float = 1.0
    noise_scale: float = 1.0
    mismatch_scale: float = 1.0

    def __post_init__(self):
        check_dataclass(
            self,
            positive_fields=("dt", "motor_bandwidth_hz", "motor_encoder_step",
                             "joint_sensor_step"),
            nonnegative_fields=tuple(f for f in self.__dataclass_fields__ if f not in (
                "dt", "motor_bandwidth_hz", "motor_limits", "backlash_mcp", "backlash_pip")),
            ordered_fields=("motor_limits",),
            sizes={"motor_limits": 2, "backlash_mcp": 2, "backlash_pip": 2})
        for name in ("backlash_mcp", "backlash_pip"):
            c_r, c_l = getattr(self, name)
            if not c_l <= 0.0 <= c_r:
                raise InvalidInputError(
                    f"PlantParameters.{name} must be (c_r, c_l) with c_l <= 0 <= c_r [rad], got "
                    f"{(c_r, c_l)!r}")

    def scaled(self, *, backlash: float = 1.0, noise: float = 1.0,
               mismatch: float = 1.0) -> PlantParameters:
        """The same plant with its backlash, sensor noise and model mismatch scaled."""
        return replace(self, backlash_scale=backlash, noise_scale=noise, mismatch_scale=mismatch)


class IdealPlant:
    """The quasi-static ideal plant (wiring tests only; see the module docstring).

    Parameters
    ----------
    params : PlantParameters, optional
        Plant numbers (default: :class:`PlantParameters`).
    seed : int
        Seeds the plant's model errors and its sensor noise: a given seed gives the same run.
    contact : array_like, shape (2,), optional
        Finger (MCP, PIP) posture [rad] at which the pen tip touches the force sensor's rest
        position; None for free motion.
    start : array_like, shape (2,), optional
        Initial exo (MCP, PIP) angles [rad] (default zero).
    """

    __test__ = False  # not a pytest test class, despite the name

    def __init__(self, params: PlantParameters | None = None, *, seed: int = 0,
                 contact: np.ndarray | None = None, start: np.ndarray | None = None):
        if params is not None and not isinstance(params, PlantParameters):
            raise InvalidInputError(f"params must be PlantParameters, got {params!r}")
        seed = as_seed(seed)
        if contact is not None:
            contact = as_vector(contact, 2, "contact", "rad")
        if start is not None:
            start = as_vector(start, 2, "start", "rad")
        self.params = p = params or PlantParameters()
        self.model = nominal_models()
        rng = np.random.default_rng(seed)
        mis = p.mismatch_scale
        # The plant's own geometry: hand length and exo dimensions off by ~1 mm.
        hand = Hand.from_dimensions(hand_length=0.19 + mis * p.hand_length_error * rng.normal())
        g0 = self.model.exo.full.geometry

        def jitter(x):
            return float(x + mis * p.length_error * rng.normal())

        geometry = replace(
            g0, mcp_pivot=(jitter(g0.mcp_pivot[0]), jitter(g0.mcp_pivot[1])),
            crank=jitter(g0.crank), rail_offset=jitter(g0.rail_offset),
            pip_links=tuple(jitter(x) for x in g0.pip_links))
        self.plant_finger, self.plant_exo = pen_finger_and_exo(hand, geometry)
        self._offsets_exo = mis * p.sensor_offset * rng.normal(size=2)
        self._offsets_finger = mis * p.sensor_offset * rng.normal(size=2)
        # Without homing, a motor's zero is not where the model puts it: the cable sees the
        # encoder angle plus this offset.
        self._offsets_motor = mis * p.motor_offset * rng.normal(size=2)
        widths = [p.backlash_scale * (1.0 + mis * p.backlash_error * rng.normal())
                  for _ in range(2)]
        self.sea = self.model.sea
        self._backlash = [Backlash(s.alpha, max(w, 0.0) * c[0], max(w, 0.0) * c[1], output0=0.0)
                          for s, w, c in zip(self.sea, widths, (p.backlash_mcp, p.backlash_pip),
                                             strict=True)]
        self._noise = np.random.default_rng([seed, 1])
        self._k = np.array([s.stiffness for s in self.sea])
        self._motor = np.zeros(2)
        self._lag = 1.0 - math.exp(-2.0 * math.pi * p.motor_bandwidth_hz * p.dt)
        self._theta0 = np.array([sea.theta_j0 for sea in self.sea])
        self._exo = (self._theta0.copy() if start is None
                     else np.asarray(start, dtype=float).copy())
        self._contact = None
        if contact is not None:
            self._contact = self.plant_finger.fingertip(np.asarray(contact, dtype=float))[:2]
        self._finger, self._tip, self._force = np.zeros(2), np.zeros(2), np.zeros(2)
        self._lower, self._upper = self.plant_finger.lower, self.plant_finger.upper
        self._B, self._state = None, None
        # Start at rest: the cable where the joints are, the motors matching (θ_cable is the
        # cable's output in joint units, measured from the springs' rest angle θ_j0).
        for i, b in enumerate(self._backlash):
            b.output = self._exo[i] - self._theta0[i]
            self._motor[i] = (b.output / b.alpha + 0.5 * (b.c_r + b.c_l)
                              - self._offsets_motor[i])
        self._cable = np.array([b.output for b in self._backlash])
        self._equilibrium()

    @property
    def backlash(self) -> tuple[Backlash, Backlash]:
        """The plant's cables (true backlash; controllers must not read it)."""
        return tuple(self._backlash)

    def step(self, motor_command: np.ndarray) -> Measurement:
        """Advance one step ``params.dt`` with motor position commands [rad]."""
        p = self.params
        if (isinstance(motor_command, np.ndarray) and motor_command.dtype.kind == "f"
                and not np.isfinite(motor_command).all()):
            raise InvalidInputError(f"motor_command must be finite, got {motor_command!r}")
        cmd = np.clip(as_vector(motor_command, 2, "motor_command", "rad"), *p.motor_limits)
        self._motor = self._motor + self._lag * (cmd - self._motor)
        self._cable = np.array([b.step(m) for b, m in zip(self._backlash,
                                                           self._motor + self._offsets_motor,
                                                           strict=True)])
        self._equilibrium()
        return self._measure()

    def measure(self) -> Measurement:
        """Sensor readings now, without stepping."""
        return self._measure()

    # ------------------------------------------------------------------ plant internals
    def _equilibrium(self) -> None:
        """Solve the torque balance of springs, linkage, finger and environment for θ_exo.

        G(θ_exo) = k (θ_cable − (θ_exo − θ_j0)) − J_feᵀ τ_f = 0, with the finger's reaction
        τ_f = K_f θ_f + stops + J_fᵀ f_env. Quasi-Newton from the last step: the derivative of
        the dominant terms (springs, finger, environment) to start, Broyden updates after.
        """
        x = self._exo.copy()
        B = self._B if self._B is not None else self._derivative_estimate(x)
        G = self._residual(x)
        for _ in range(40):
            if np.max(np.abs(G)) < 1e-13:  # [N·m]
                break
            dx = np.linalg.solve(B, -G)
            x_new = x + dx
            G_new = self._residual(x_new)
            step = float(dx @ dx)
            if step > 1e-28:  # Broyden's rank-one update of the derivative
                B = B + np.outer(G_new - G - B @ dx, dx) / step
            x, G = x_new, G_new
            if step < 1e-24:
                break
        else:
            raise AssemblyError("testbed: the torque balance did not converge (a loop near "
                                "toggle, or motors driving the exo out of its range)")
        self._B = B
        self._exo = x
        self._finger = self._state[0]
        self._tip = self._state[1]
        self._force = self._state[2]

    def _residual(self, x: np.ndarray) -> np.ndarray:
        p = self.params
        qf, Jfe = self.plant_exo.finger_angles_and_jacobian(x)
        tip = self.plant_finger.fingertip(qf)[:2]
        f_env = (p.environment_stiffness * (tip - self._contact)
                 if self._contact is not None else np.zeros(2))
        # The finger's passive stiffness, and its mechanical stops past the joint limits
        # (smoothed over STOP_WIDTH so that the balance stays differentiable).
        w = STOP_WIDTH
        over = (w * np.logaddexp(0.0, (qf - self._upper) / w - 3.0)
                - w * np.logaddexp(0.0, (self._lower - qf) / w - 3.0))
        tau_f = p.finger_stiffness * qf + p.stop_stiffness * over
        if self._contact is not None:
            tau_f = tau_f + self.plant_finger.planar_jacobian(qf).T @ f_env
        self._state = (qf, tip, f_env)
        return self._k * (self._cable - (x - self._theta0)) - Jfe.T @ tau_f

    def _derivative_estimate(self, x: np.ndarray) -> np.ndarray:
        p = self.params
        qf, Jfe = self.plant_exo.finger_angles_and_jacobian(x)
        w = STOP_WIDTH
        engaged = (1.0 / (1.0 + np.exp(-((qf - self._upper) / w - 3.0)))
                   + 1.0 / (1.0 + np.exp(-((self._lower - qf) / w - 3.0))))
        Kf = np.diag(p.finger_stiffness + p.stop_stiffness * engaged)
        if self._contact is not None:
            Jf = self.plant_finger.planar_jacobian(qf)
            Kf = Kf + p.environment_stiffness * (Jf.T @ Jf)
        return -np.diag(self._k) - Jfe.T @ Kf @ Jfe

    def _measure(self) -> Measurement:
        p, rng = self.params, self._noise
        s = p.noise_scale

        def sensor(value, offset):
            noisy = value + offset + s * p.joint_sensor_noise * rng.normal(size=2)
            return np.round(noisy / p.joint_sensor_step) * p.joint_sensor_step

        motor = np.round(self._motor / p.motor_encoder_step) * p.motor_encoder_step
        force = self._force + s * p.force_sensor_noise * rng.normal(size=2)
        return Measurement(motor, sensor(self._exo, self._offsets_exo),
                           sensor(self._finger, self._offsets_finger), force,
                           self._tip + s * p.mocap_noise * rng.normal(size=2),
                           self._motor.copy(), self._exo.copy(), self._finger.copy(),
                           self._tip.copy(), self._force.copy())
