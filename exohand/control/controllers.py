"""The seed's controllers (§IV.B), each a small object with one ``step()``.

Every controller sees only sensor readings and its :class:`~exohand.control.ModelSet` (the
nominal models), and returns motor position commands [rad] for the exo MCP and PIP.

* :class:`ExoFeedback` — PI on the exo joint angle with the lossless feed-forward (Eq. 11).
  The seed writes the error as θ_j − θ_j,d, which with positive gains is positive feedback;
  here e = θ_j,d − θ_j.
* :class:`ExoFeedbackBacklash` — the same PI with the smooth backlash inverse as feed-forward
  (Eq. 12, keeping Eq. 11's θ_j0).
* :class:`LinearFingerFeedback` — the naive linear map δθ_exo ≈ δθ_f (Eq. 13) as feed-forward
  and PI on the *finger* angle sensors (which a human finger would not offer).
* :class:`ModelBased` — finger angles → exo inverse kinematics → backlash inverse → PI on the
  exo sensors (Fig. 11); no finger sensors needed.
* :class:`FingertipPosition` — fingertip target → finger IK → :class:`ModelBased`.
* :class:`FingertipForce` — desired fingertip force → finger and exo Jacobians → desired exo
  torques → SEA torque control (spring-law feed-forward through the backlash inverse + P on the
  spring torque estimated from motor and joint encoders). No force sensor feedback.

Bad inputs: raise, never command NaN
------------------------------------
Every ``step()`` checks its inputs first — the target and velocity (2,) and the sensor
readings it uses, real and finite — and a constructor checks ``dt`` (finite, > 0) and the
gains (finite, >= 0). A NaN target, a NaN sensor reading (a dropped sample, a broken encoder)
or a wrong shape raises :class:`~exohand.errors.InvalidInputError` naming the argument,
*before* the controller's state (integrators, differencing history, IK warm start) is
touched. The policy for the caller is therefore: on an exception, hold the last safe command
it sent (or stop the motors) and keep stepping with valid readings; the controller resumes as
if the bad sample had never arrived. A controller never returns a non-finite command.
"""

from __future__ import annotations

import math

import numpy as np

from .._validate import as_bool, as_vector, instance, nonnegative, ordered_pair, positive
from ..errors import AssemblyError, InvalidInputError
from ..exo.transmission import SmoothBacklashInverse
from ..types import Measurement
from .holding import HoldingMap
from .nominal import ModelSet

__all__ = ["MOTOR_LIMITS", "ExoFeedback", "ExoFeedbackBacklash", "ExoMaps", "FingertipForce",
           "FingertipImpedance", "FingertipPosition", "LinearFingerFeedback", "ModelBased",
           "MotorLimits", "planar_projection", "project_planar_ik"]

# PI gains on joint angle [rad motor / rad joint, 1/s] and the backlash inverse's smoothness ρ
# [s/rad], chosen on the testbed finger on held-out plant seeds 101-104, never reported, each by
# one stated criterion: `python -m exohand.testbed.tuning pi_gains` (then `rho`); the tables are
# docs/tuning/pi_gains.json and rho.json (tests/test_tuning.py checks these against them). On the
# rigid testbed finger the exo loops lose stability from KP ≈ 0.45 on some seeds, so the choice
# with a 1.5× gain margin is lower than the human-finger era's 0.8, 10.
KP, KI = 0.3, 5.0
# The linear map's finger-sensor loop (Eq. 13) has gains of its own: through the linkage a
# finger joint moves 1.8–2.7× its exo joint, so the exo loops' KP, KI make it unstable on the
# rigid testbed finger. Chosen the same way: `python -m exohand.testbed.tuning linear_gains`
# (docs/tuning/linear_gains.json; the lowest finger %RMSE whose gains × 1.5 stay stable).
KP_LINEAR, KI_LINEAR = 0.025, 2.0
_F64 = np.dtype(np.float64)
# Input magnitudes a step accepts: targets and readings [rad, m, N] within ±MAX_INPUT, velocities
# [rad/s] within ±MAX_RATE — orders of magnitude past any finger, so that no command overflows.
MAX_INPUT, MAX_RATE = 1e3, 1e6
RHO = 10.0  # [s/rad] smoothness of the backlash inverse (see KP, KI above)
# Lag of the motors' position loop the velocity feed-forward leads by [s]: 1/(2π · 15 Hz), the
# middle of the drives' 10–20 Hz bandwidth [E] (a first-order servo lags a ramp by 1/ω).
MOTOR_LAG = 1.0 / (2.0 * math.pi * 15.0)
# The Maestro's motor-angle limits at the gearbox output [rad] (REFERENCE §3): every command a
# controller returns lies within them.
MOTOR_LIMITS = (-math.pi / 6, math.pi / 5)
_NOT_REAL = (str, bytes, complex, np.complexfloating)  # float() would take or warn on these


class MotorLimits:
    """Clip motor commands to :data:`MOTOR_LIMITS` and report saturation.

    ``apply(cmd, pi)`` returns the clipped command; when it clips, the PI's last integration
    step is taken back (conditional integration: no wind-up while saturated). ``saturated``
    says whether the last command was clipped, ``count`` how many commands were.
    """

    def __init__(self, limits: tuple[float, float] = MOTOR_LIMITS):
        lo, hi = ordered_pair(limits, "limits", "rad")  # (0.6, −0.5) would clip everything
        if max(abs(lo), abs(hi)) > MAX_INPUT:
            raise InvalidInputError(f"limits must lie within ±{MAX_INPUT:g} [rad], got "
                                    f"({lo!r}, {hi!r})")
        self.lower, self.upper = lo, hi
        self.saturated, self.count = False, 0

    def __repr__(self) -> str:
        return f"MotorLimits({self.lower:.4f}…{self.upper:.4f} rad, clipped {self.count})"

    def apply(self, cmd, pi: _JointPI | None = None) -> np.ndarray:
        """The command clipped to the limits [rad] (raises if it is not finite)."""
        try:
            a, b = cmd  # unpacked directly: a generator over ``cmd`` costs ≈ 1 µs at 1 kHz
            if isinstance(a, _NOT_REAL) or isinstance(b, _NOT_REAL):
                raise TypeError
            a, b = float(a), float(b)
        except (TypeError, ValueError):
            raise InvalidInputError(f"cmd must be two motor angles [rad], got {cmd!r}") from None
        if pi is not None and not isinstance(pi, _JointPI):
            raise InvalidInputError(f"pi must be a controller's PI or None, got {pi!r}")
        if not (a - a == 0.0 and b - b == 0.0):
            raise InvalidInputError(
                f"the motor command overflowed to {[a, b]} rad: the target or a reading is far "
                "outside the range this controller can track")
        lo, hi = self.lower, self.upper
        # min(max(a, lo), hi) spelt out: the four builtin calls cost more at 1 kHz.
        ca = lo if lo > a else a
        ca = hi if hi < ca else ca
        cb = lo if lo > b else b
        cb = hi if hi < cb else cb
        saturated = self.saturated = ca != a or cb != b
        if saturated:
            self.count += 1
            if pi is not None:
                pi.undo()
        return np.array([ca, cb])


class _JointPI:
    """PI on two joint angles: command = feed-forward + K_P e + K_I ∫e, e = θ_d − θ."""

    def __init__(self, dt: float, kp: float = KP, ki: float = KI):
        self.dt = _dt(dt)
        self.kp, self.ki = _gain(kp, "kp"), _gain(ki, "ki")
        self._integral = np.zeros(2)
        self._last = (0.0, 0.0)

    def reset(self) -> None:
        self._integral[:] = 0.0

    def undo(self) -> None:
        """Take back the last integration step (anti-windup when the command saturates)."""
        self._integral[0] -= self._last[0]
        self._integral[1] -= self._last[1]
        self._last = (0.0, 0.0)

    def correction(self, target: np.ndarray, measured: np.ndarray) -> np.ndarray:
        error = target - measured
        inc = error * self.dt
        self._integral += inc
        self._last = (float(inc[0]), float(inc[1]))
        return self.kp * error + self.ki * self._integral

    def fast(self, t0: float, t1: float, m0: float, m1: float) -> tuple[float, float]:
        """:meth:`correction` on plain floats (the 1 kHz path)."""
        e0, e1 = t0 - m0, t1 - m1
        dt, acc = self.dt, self._integral
        d0, d1 = e0 * dt, e1 * dt
        self._last = (d0, d1)
        a0, a1 = acc.tolist()  # one conversion, not two indexings of the array
        i0, i1 = a0 + d0, a1 + d1
        acc[0], acc[1] = i0, i1
        kp, ki = self.kp, self.ki
        return kp * e0 + ki * i0, kp * e1 + ki * i1


class ExoFeedback:
    """Eq. 11: lossless feed-forward (r_j/r_m)(θ_j,d − θ_j0) + PI on the exo joint sensors."""

    def __init__(self, models: ModelSet, dt: float, *, kp: float = KP, ki: float = KI):
        self.models, self.pi = _models(models), _JointPI(dt, kp, ki)
        self.limiter = MotorLimits()

    def feedforward(self, theta_d: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        """Motor angles of the lossless map for desired joint angles [rad]."""
        return self._feedforward(_vec2(theta_d, "theta_d", "rad"),
                                 _vec2(velocity, "velocity", "rad/s", MAX_RATE))

    def _feedforward(self, theta_d: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        """:meth:`feedforward` on checked inputs (the steps' path)."""
        # SEA.ideal_motor_angle's (θ_j,d − θ_j0) / α without its input checks (done above)
        (s1, s2), (t1, t2) = self.models.sea, theta_d.tolist()
        return np.array([(t1 - s1.theta_j0) / s1.alpha, (t2 - s2.theta_j0) / s2.alpha])

    def step(self, theta_d: np.ndarray, velocity: np.ndarray, meas: Measurement) -> np.ndarray:
        """Motor commands for desired exo angles ``theta_d`` [rad] moving at ``velocity``.

        Raises
        ------
        InvalidInputError
            A target, velocity or exo reading that is not a finite (2,) array; the
            controller's state is unchanged (see the module notes).
        """
        theta_d = _vec2(theta_d, "theta_d", "rad")
        velocity = _vec2(velocity, "velocity", "rad/s", MAX_RATE)
        exo = getattr(meas, "exo", None)
        exo = _vec2(exo, "meas.exo", "rad") if exo is not None else _reading(meas, "exo")
        return self.limiter.apply(self._step(theta_d, velocity, exo), self.pi)

    def _step(self, theta_d: np.ndarray, velocity: np.ndarray, exo: np.ndarray) -> np.ndarray:
        return self._feedforward(theta_d, velocity) + self.pi.correction(theta_d, exo)


class ExoFeedbackBacklash(ExoFeedback):
    """Eq. 12: the smooth backlash inverse (Eq. 9) as feed-forward + PI on the exo sensors."""

    def __init__(self, models: ModelSet, dt: float, *, kp: float = KP, ki: float = KI,
                 rho: float = RHO):
        super().__init__(models, dt, kp=kp, ki=ki)
        rho = positive(rho, "rho", "s/rad")
        self.inverse = [SmoothBacklashInverse(s.alpha, c[0], c[1], rho=rho, theta_0=s.theta_j0)
                        for s, c in zip(models.sea, models.backlash, strict=True)]

    def feedforward(self, theta_d: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        """Motor angles of the smooth backlash inverse for desired joint angles [rad]."""
        return self._feedforward(_vec2(theta_d, "theta_d", "rad"),
                                 _vec2(velocity, "velocity", "rad/s", MAX_RATE))

    def _feedforward(self, theta_d: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        return np.array([inv.command(float(t), float(v))
                         for inv, t, v in zip(self.inverse, theta_d, velocity, strict=True)])

    def fast_step(self, theta_d: tuple[float, float], velocity: tuple[float, float],
                  exo: np.ndarray) -> tuple[float, float]:
        """:meth:`step` on validated plain floats, unchecked (the fingertip loop's path)."""
        (t0, t1), (v0, v1) = theta_d, velocity
        m0, m1 = exo.tolist()
        p0, p1 = self.pi.fast(t0, t1, m0, m1)
        i0, i1 = self.inverse
        return i0.command(t0, v0) + p0, i1.command(t1, v1) + p1


class LinearFingerFeedback:
    """Eq. 13: δθ_exo ≈ δθ_f as feed-forward, PI on the finger angle sensors.

    Its gains default to :data:`KP_LINEAR`, :data:`KI_LINEAR` (this loop's own, not the exo
    loops').
    """

    def __init__(self, models: ModelSet, dt: float, *, kp: float = KP_LINEAR,
                 ki: float = KI_LINEAR):
        self.exo = ExoFeedback(_models(models), dt)
        self.pi = _JointPI(dt, kp, ki)
        self.limiter = MotorLimits()

    def step(self, qf_d: np.ndarray, velocity: np.ndarray, meas: Measurement) -> np.ndarray:
        """Motor commands for desired finger (MCP, PIP) angles [rad].

        Raises
        ------
        InvalidInputError
            A target, velocity or finger reading that is not a finite (2,) array.
        """
        qf_d = _vec2(qf_d, "qf_d", "rad")
        velocity = _vec2(velocity, "velocity", "rad/s", MAX_RATE)
        finger = _reading(meas, "finger")
        return self.limiter.apply(self.exo._feedforward(qf_d, velocity)
                                  + self.pi.correction(qf_d, finger), self.pi)


class ModelBased:
    """Fig. 11: exo inverse kinematics of the desired finger angles, then Eq. 12 on the exo.

    With ``sensor_target`` (the default) the desired angles are finger *sensor* readings (as
    scored in the seed's finger tracking) and the model's finger-sensor offset is removed
    first; without, they are the finger's true angles (the fingertip controller's IK).
    """

    def __init__(self, models: ModelSet, dt: float, *, kp: float = KP, ki: float = KI,
                 rho: float = RHO, sensor_target: bool = True):
        self.models, self.dt = _models(models), _dt(dt)
        self.exo = ExoFeedbackBacklash(models, dt, kp=kp, ki=ki, rho=rho)
        self.sensor_target = as_bool(sensor_target, "sensor_target")
        self.limiter = MotorLimits()
        self._last = None

    def exo_target(self, qf_d: np.ndarray) -> np.ndarray:
        """Exo sensor readings that mean the desired finger angles, by the model [rad]."""
        return self._exo_target(_vec2(qf_d, "qf_d", "rad"))

    def _exo_target(self, qf: np.ndarray) -> np.ndarray:
        """:meth:`exo_target` on a checked input (the step's path)."""
        if self.sensor_target:
            qf = qf - np.asarray(self.models.finger_offset)
        return self.models.exo.exo_angles(qf) + np.asarray(self.models.exo_offset)

    def step(self, qf_d: np.ndarray, velocity: np.ndarray | None, meas: Measurement) -> np.ndarray:
        """Motor commands for desired finger (MCP, PIP) angles [rad].

        ``velocity`` is unused: the exo target's velocity is differenced from its history.

        Raises
        ------
        InvalidInputError
            A target or exo reading that is not a finite (2,) array.
        AssemblyError
            Finger angles the exo cannot hold (the state is unchanged).
        """
        return self.limiter.apply(self._step(_vec2(qf_d, "qf_d", "rad"), _reading(meas, "exo")),
                                  self.exo.pi)

    def _step(self, qf_d: np.ndarray, exo: np.ndarray) -> np.ndarray:
        qe_d = self._exo_target(qf_d)
        qe_dot = np.zeros(2) if self._last is None else (qe_d - self._last) / self.dt
        self._last = qe_d
        return self.exo._step(qe_d, qe_dot, exo)


class FingertipPosition:
    """Fingertip (pen) target → analytic finger IK (Eq. 10) → exo inverse → Eq. 12 → PI.

    The target is in the motion-capture frame; the models' ``mocap_frame`` (zero for the
    nominal models, fitted by :func:`exohand.control.calibration.calibrate_fingertip`) maps it into
    the finger base frame. The planar 2-link IK is closed form (the PIP flexes, q₂ ≥ 0: one
    branch); a target out of reach or past a joint limit goes to :func:`project_planar_ik`,
    the Eq. 10 projection. The exo inverse is the models' closed form tabulated on a 0.5°
    grid over the finger's range and interpolated bilinearly (:class:`ExoMaps`; its error
    against the closed form is below 1e-4 rad, ``tests/test_control.py``).

    With ``linear=True`` the finger angles go to :class:`LinearFingerFeedback` instead.
    With ``feedforward`` the target's ``velocity`` [m/s] is mapped through the IK's and the
    exo's Jacobians to exo rates θ̇_e,d, which pick the backlash branch (instead of the
    differenced exo target) and lead the motors by their servo lag: + :data:`MOTOR_LAG` ·
    θ̇_e,d / α on each command.
    """

    def __init__(self, models: ModelSet, dt: float, *, linear: bool = False,
                 feedforward: bool = False, kp: float | None = None, ki: float | None = None,
                 rho: float = RHO):
        self.models, self.dt = _models(models), _dt(dt)
        self.linear = as_bool(linear, "linear")
        self.feedforward = as_bool(feedforward, "feedforward")
        # the inner loop's own gains unless given: the linear map's or the exo loops'
        if linear:
            self.inner = LinearFingerFeedback(models, dt, kp=KP_LINEAR if kp is None else kp,
                                              ki=KI_LINEAR if ki is None else ki)
        else:
            self.inner = ModelBased(models, dt, kp=KP if kp is None else kp,
                                    ki=KI if ki is None else ki, rho=rho, sensor_target=False)
        self.limiter = MotorLimits()
        self._q = None
        L = models.finger.segment_lengths
        self._l1, self._l2 = float(L[0]), float(L[1])
        self._lo = tuple(float(v) for v in models.finger.lower)
        self._hi = tuple(float(v) for v in models.finger.upper)
        x0, y0, phi = (float(v) for v in models.mocap_frame)
        self._frame = (x0, y0, math.cos(phi), math.sin(phi))
        self.maps = None if linear else ExoMaps.of(models)
        self._last_qe = None

    def __repr__(self) -> str:
        kind = "linear map" if self.linear else "model-based"
        return (f"FingertipPosition({kind}, L=({self._l1 * 1e3:.2f}, {self._l2 * 1e3:.2f}) mm, "
                f"dt={self.dt:g} s, feedforward={self.feedforward})")

    def finger_target(self, tip_d: np.ndarray) -> np.ndarray:
        """Finger angles for a pen tip target [rad]: Eq. 10 projected onto the joint limits.

        An unreachable target gives the reachable posture nearest to it (warm-started from
        the last step), not a frozen one.
        """
        tip_d = _vec2(tip_d, "tip_d", "m")
        x0, y0, c, s_ = self._frame
        dx, dy = float(tip_d[0]) - x0, float(tip_d[1]) - y0
        q = self._ik(c * dx + s_ * dy, -s_ * dx + c * dy)
        self._q = np.array(q)
        return self._q

    def _ik(self, x: float, y: float) -> tuple[float, float]:
        """Closed-form planar IK; off the joint-limited workspace, the Eq. 10 projection [rad]."""
        l1, l2 = self._l1, self._l2
        c2 = (x * x + y * y - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
        if -1.0 <= c2 <= 1.0:
            q2 = math.acos(c2)  # PIP flexion ≥ 0: the one branch within the limits
            q1 = math.atan2(y, x) - math.atan2(l2 * math.sin(q2), l1 + l2 * c2)
            lo, hi = self._lo, self._hi
            if lo[0] <= q1 <= hi[0] and lo[1] <= q2 <= hi[1]:
                return q1, q2
        return _planar_projection(l1, l2, self._lo, self._hi, x, y)

    def step(self, tip_d: np.ndarray, velocity: np.ndarray | None, meas: Measurement) -> np.ndarray:
        """Motor commands for a desired pen tip (x, y) in the motion-capture frame [m].

        Raises
        ------
        InvalidInputError
            A target, velocity or sensor reading that is not a finite (2,) array; the state
            is unchanged.
        """
        tip_d = _vec2(tip_d, "tip_d", "m")
        ff = self.feedforward
        if ff:
            velocity = _vec2(velocity, "velocity", "m/s", MAX_RATE)
        if self.linear:
            _reading(meas, "finger")
            q = self.finger_target(tip_d)
            return self.limiter.apply(self.inner.step(q, np.zeros(2), meas), self.inner.pi)
        exo = _reading(meas, "exo")
        # Validated: plain floats and local names from here on (the 1 kHz path).
        x0, y0, c, s_ = self._frame
        tx, ty = tip_d.tolist()
        dx, dy = tx - x0, ty - y0
        q1, q2 = self._ik(c * dx + s_ * dy, -s_ * dx + c * dy)
        qe1, qe2, j11, j12, j21, j22 = self.maps.inverse(q1, q2)  # may raise: state untouched
        self._q = (q1, q2)
        off = self.models.exo_offset
        qe_d = (qe1 + off[0], qe2 + off[1])
        last = self._last_qe
        if ff:
            # q̇_e = (∂q_f/∂q_e)⁻¹ q̇_f, q̇_f = J_ik ṗ (the 2-link Jacobian inverted).
            vx, vy = velocity.tolist()
            vx, vy = c * vx + s_ * vy, -s_ * vx + c * vy
            l1, l2 = self._l1, self._l2
            s1, c1 = math.sin(q1), math.cos(q1)
            s12, c12 = math.sin(q1 + q2), math.cos(q1 + q2)
            a, b, cc, d = -l1 * s1 - l2 * s12, -l2 * s12, l1 * c1 + l2 * c12, l2 * c12
            det = a * d - b * cc
            if abs(det) > 1e-9:
                w1, w2 = (d * vx - b * vy) / det, (-cc * vx + a * vy) / det
                det_e = j11 * j22 - j12 * j21
                rate = ((j22 * w1 - j12 * w2) / det_e, (-j21 * w1 + j11 * w2) / det_e)
            else:
                rate = (0.0, 0.0)
        elif last is None:
            rate = (0.0, 0.0)
        else:
            dt = self.dt
            rate = ((qe_d[0] - last[0]) / dt, (qe_d[1] - last[1]) / dt)
        self._last_qe = qe_d
        fb = self.inner.exo
        c0, c1 = fb.fast_step(qe_d, rate, exo)
        if ff:
            a0, a1 = fb.inverse[0].alpha, fb.inverse[1].alpha
            c0, c1 = c0 + MOTOR_LAG * rate[0] / a0, c1 + MOTOR_LAG * rate[1] / a1
        return self.limiter.apply((c0, c1), fb.pi)


class ExoMaps:
    """The exo model's maps tabulated for the 1 kHz loop (bilinear on a fine grid).

    ``inverse(q_mcp, q_pip)`` → exo (MCP, PIP) and ∂θ_f/∂θ_exo (row-major 2×2) for finger
    angles, from a table of the closed forms over the finger's range; ``forward(qe_mcp,
    qe_pip, guess)`` → finger angles and the same Jacobian for exo angles, by Newton on that
    table (the Jacobian is the Newton matrix; warm-started from the caller's ``guess``, its last
    answer: three or four table evaluations when the readings change every step, one when they
    repeat). The tables hold no state: results depend on the inputs only.
    The table is built once per model (vectorised closed forms, ≈ 0.1 s) and shared; a point
    off the table falls back to the closed form. ``forward`` remembers its last answer: the
    impedance step asks it twice per step for the same readings (pen-tip estimate, torques).
    """

    STEP = math.radians(0.5)  # [rad] grid spacing
    # The table reaches this far past the finger's joint limits, where the loops still
    # assemble (10° does not, at the PIP): readings a little outside the limits (sensor
    # offsets, the force task pressing the PIP to 0°) stay on the table, not the slow closed form.
    MARGIN = math.radians(5.0)  # [rad]
    _cache: dict[int, ExoMaps] = {}

    def __init__(self, models: ModelSet):
        self.models = models
        lower, upper = np.asarray(models.finger.lower), np.asarray(models.finger.upper)
        try:
            self._inv = _Table(lambda q: _inverse_batch(models, q), lower - self.MARGIN,
                               upper + self.MARGIN, self.STEP)
        except AssemblyError:  # a calibrated linkage may not assemble that far: the limits only
            self._inv = _Table(lambda q: _inverse_batch(models, q), lower, upper, self.STEP)
        self.middle = (0.5 * float(lower[0] + upper[0]), 0.5 * float(lower[1] + upper[1]))
        self._last_forward = ((), ())  # (inputs, answer) of the last forward call

    @classmethod
    def of(cls, models: ModelSet) -> ExoMaps:
        """The (cached) tables of one model set."""
        key = id(models.exo)
        maps = cls._cache.get(key)
        if maps is None or maps.models.exo is not models.exo:
            if len(cls._cache) > 16:
                cls._cache.clear()
            maps = cls._cache[key] = cls(models)
        return maps

    def inverse(self, q1: float, q2: float) -> tuple[float, ...]:
        """(qe_mcp, qe_pip, J11, J12, J21, J22) for finger angles [rad]."""
        out = self._inv(q1, q2)
        if out is None:
            qe, J = self.models.exo.exo_angles_and_jacobian(np.array([q1, q2]))
            out = (float(qe[0]), float(qe[1]), *J.ravel().tolist())
        return out

    def forward(self, e1: float, e2: float, guess: tuple[float, float] | None = None
                ) -> tuple[float, ...]:
        """(q_mcp, q_pip, J11, J12, J21, J22) for exo angles [rad], from finger ``guess``."""
        q1, q2 = self.middle if guess is None else guess
        # The same inputs as the last call give its answer (a pure function of them). Zeros are
        # never matched: 0.0 == -0.0, yet the two could round differently.
        key = (e1, e2, q1, q2)
        last_key, last = self._last_forward
        if key == last_key and 0.0 not in key:
            return last
        out = self._forward(e1, e2, q1, q2)
        self._last_forward = (key, out)
        return out

    def _forward(self, e1: float, e2: float, q1: float, q2: float) -> tuple[float, ...]:
        """:meth:`forward` computed: Newton on the table from (q1, q2), else the closed form."""
        table = self._inv
        for _ in range(8):
            out = table(q1, q2)
            if out is None:
                break
            qe1, qe2, j11, j12, j21, j22 = out
            r1, r2 = qe1 - e1, qe2 - e2
            if -1e-10 < r1 < 1e-10 and -1e-10 < r2 < 1e-10:  # |r| < 1e-10, without abs()
                return (q1, q2, j11, j12, j21, j22)
            q1, q2 = q1 - j11 * r1 - j12 * r2, q2 - j21 * r1 - j22 * r2
        qf, J = self.models.exo.finger_angles_and_jacobian(np.array([e1, e2]))
        return (float(qf[0]), float(qf[1]), *J.ravel().tolist())


def _inverse_batch(models: ModelSet, q: np.ndarray) -> np.ndarray:
    qe = models.exo.exo_angles(q)
    J = models.exo.jacobian(qe)
    return np.concatenate([qe, J.reshape(-1, 4)], axis=1)


class _Table:
    """A function of two angles tabulated on a grid, bilinear interpolation in plain floats."""

    def __init__(self, fn, lo, hi, step):
        self.lo = (float(lo[0]), float(lo[1]))
        self.n = (int(math.ceil((hi[0] - lo[0]) / step)) + 1,
                  int(math.ceil((hi[1] - lo[1]) / step)) + 1)
        self.step, self.inv_step = step, 1.0 / step
        a = self.lo[0] + step * np.arange(self.n[0])
        b = self.lo[1] + step * np.arange(self.n[1])
        A, B = np.meshgrid(a, b, indexing="ij")
        values = fn(np.stack([A.ravel(), B.ravel()], axis=1))
        self.k = values.shape[1]
        ok = np.all(np.isfinite(values), axis=1)
        values[~ok] = np.nan
        self.rows = [tuple(row) if good else None for row, good in
                     zip(values.tolist(), ok.tolist(), strict=True)]
        # What a call reads, in one tuple (one attribute lookup on the 1 kHz path).
        self._grid = (*self.lo, self.inv_step, self.n[0] - 1, self.n[1] - 1, self.n[1],
                      self.rows)

    def __call__(self, x: float, y: float) -> tuple[float, ...] | None:
        lo0, lo1, inv_step, last_i, last_j, n1, rows = self._grid
        u = (x - lo0) * inv_step
        v = (y - lo1) * inv_step
        i, j = int(u), int(v)
        if not (0 <= i < last_i and 0 <= j < last_j and u >= 0.0 and v >= 0.0):
            return None
        fu, fv = u - i, v - j
        k = i * n1 + j
        r00, r01, r10, r11 = rows[k], rows[k + 1], rows[k + n1], rows[k + n1 + 1]
        if r00 is None or r01 is None or r10 is None or r11 is None:
            return None
        gu, gv = 1.0 - fu, 1.0 - fv  # (1.0, not 1: float-only arithmetic is faster)
        w00, w01, w10, w11 = gu * gv, gu * fv, fu * gv, fu * fv
        if self.k == 6:
            # The exo table's six columns (angles, Jacobian) written out: the same sums in the
            # same order as the general case below, in half its time (the 1 kHz loop's path).
            a0, a1, a2, a3, a4, a5 = r00
            b0, b1, b2, b3, b4, b5 = r01
            c0, c1, c2, c3, c4, c5 = r10
            d0, d1, d2, d3, d4, d5 = r11
            return (w00 * a0 + w01 * b0 + w10 * c0 + w11 * d0,
                    w00 * a1 + w01 * b1 + w10 * c1 + w11 * d1,
                    w00 * a2 + w01 * b2 + w10 * c2 + w11 * d2,
                    w00 * a3 + w01 * b3 + w10 * c3 + w11 * d3,
                    w00 * a4 + w01 * b4 + w10 * c4 + w11 * d4,
                    w00 * a5 + w01 * b5 + w10 * c5 + w11 * d5)
        return tuple([w00 * a + w01 * b + w10 * c + w11 * d
                      for a, b, c, d in zip(r00, r01, r10, r11, strict=True)])


class FingertipForce:
    """Desired pen force (x, y) → Jᵀ, J_fexoᵀ → exo torques → SEA torque feed-forward.

    The torque chain (seed Fig. 12, no force sensor in the loop):

    * exo torques τ_e = J_fexoᵀ Jᵀ f_d at the finger posture the exo sensors give (the
      tabulated model, :class:`ExoMaps`); ``interaction_model=False`` sets τ_e = Jᵀ f_d, the
      comparison case;
    * the SEA torque zero is taken at the first step, when the force sensor reads zero (the
      task tares it there): each joint's cable deflection y₀ = α θ_m − (θ_j − θ_j0) from the
      motor encoder and exo sensor. This zeroes the unhomed motors (seed §VI) against the
      contact's rest load, which the sensor's tare also removes;
    * the motor command that deflects the springs by τ_e / K from that zero, across the cable's
      dead band (Eq. 8's c_r, c_l of the models) on the side the desired torque's sign selects
      (a sigmoid over ``branch_width`` [N·m]): the plant's slack sits in the spring, so the
      side is the torque's sign, not the motion's.

    ``force_feedback`` [1/s] > 0 adds an outer integral loop on the force sensor's error (the
    reported ``feedback`` variant: the force sensor is then in the loop).

    ``holding`` (a :class:`~exohand.control.holding.HoldingMap` fitted off contact) replaces the
    first-step zero: the springs are deflected by y_h(θ_e) + τ_e / K at every step, y_h the
    deflection that held the posture θ_e still in free space — the motors' zeros and the
    finger's passive torque and weight there, compensated wherever the finger moves. The map's
    deflections already sit on the loaded side of the dead band, so no dead-band shift is
    added with it.
    """

    def __init__(self, models: ModelSet, dt: float, *, interaction_model: bool = True,
                 force_feedback: float = 0.0, branch_width: float = 2e-3,
                 dead_band: bool = True, holding: HoldingMap | None = None):
        self.models, self.dt = _models(models), _dt(dt)
        self.use_model = as_bool(interaction_model, "interaction_model")
        self.ki = _gain(force_feedback, "force_feedback")
        self.width = positive(branch_width, "branch_width", "N·m")
        if holding is not None and not isinstance(holding, HoldingMap):
            raise InvalidInputError("holding must be a HoldingMap (exohand.control.holding."
                                    f"fit_holding) or None, got {type(holding).__name__}")
        self.holding = holding
        self.dead_band = as_bool(dead_band, "dead_band") and holding is None
        self.maps = ExoMaps.of(models)
        L = models.finger.segment_lengths
        self._l1, self._l2 = float(L[0]), float(L[1])
        self._sea = tuple((s.alpha, s.stiffness, s.theta_j0, c[0], c[1])
                          for s, c in zip(models.sea, models.backlash, strict=True))
        self.limiter = MotorLimits()
        self._zero: tuple[float, float] | None = None
        self._guess: tuple[float, float] | None = None  # finger angles: the forward map's start
        self._integral = [0.0, 0.0]
        self._last_integral: tuple[float, float] | None = None  # before this step's integration
        self.tau_d = (0.0, 0.0)

    def __repr__(self) -> str:
        return (f"FingertipForce(interaction_model={self.use_model}, force_feedback="
                f"{self.ki:g} 1/s, dt={self.dt:g} s)")

    def torques(self, f: tuple[float, float], exo: tuple[float, float]) -> tuple[float, float]:
        """Exo torques [N·m] for a pen force ``f`` [N] at exo sensor readings ``exo`` [rad]."""
        f, exo = _pair(f, "f", "N"), _pair(exo, "exo", "rad")
        return self._apply(self._chain(exo), f)

    def _chain(self, exo: tuple[float, float]) -> tuple[float, ...]:
        """Jᵀ's entries and J_fexo at the posture the exo readings give (once per step)."""
        chain, self._guess = self._chain_at(exo)
        return chain

    def _chain_at(self, exo: tuple[float, float]) -> tuple[tuple[float, ...], tuple[float, float]]:
        """:meth:`_chain` and the finger angles found, without changing any state.

        Raises
        ------
        AssemblyError
            Exo readings the exo model cannot assemble at (the forward map's closed form).
        """
        off = self.models.exo_offset
        q1, q2, j11, j12, j21, j22 = self.maps.forward(exo[0] - off[0], exo[1] - off[1],
                                                       self._guess)
        l1, l2 = self._l1, self._l2
        s1, c1 = math.sin(q1), math.cos(q1)
        s12, c12 = math.sin(q1 + q2), math.cos(q1 + q2)
        return ((-l1 * s1 - l2 * s12, l1 * c1 + l2 * c12, -l2 * s12, l2 * c12,
                 j11, j12, j21, j22), (q1, q2))

    def _apply(self, chain: tuple[float, ...], f: tuple[float, float]) -> tuple[float, float]:
        a, b, c, d, j11, j12, j21, j22 = chain
        # τ_f = Jᵀ f, J the planar pen-tip Jacobian.
        t1 = a * f[0] + b * f[1]
        t2 = c * f[0] + d * f[1]
        if not self.use_model:
            return t1, t2
        return j11 * t1 + j21 * t2, j12 * t1 + j22 * t2  # τ_e = J_fexoᵀ τ_f

    def step(self, f_d: np.ndarray, velocity: np.ndarray | None, meas: Measurement) -> np.ndarray:
        """Motor commands for a desired pen force (x, y) [N] on the environment.

        Raises
        ------
        InvalidInputError
            A force, exo, motor (or, with force feedback, force) reading that is not a finite
            (2,) array; the state is unchanged.
        """
        f_d = _vec2(f_d, "f_d", "N")
        exo, motor = _reading(meas, "exo"), _reading(meas, "motor")
        force = _vec2(_field(meas, "force"), "meas.force", "N") if self.ki > 0.0 else None
        return self._step(tuple(f_d.tolist()), tuple(exo.tolist()), tuple(motor.tolist()),
                          None if force is None else tuple(force.tolist()))

    def _step(self, f_d, exo, motor, force):
        # Everything that can fail (the forward map at these readings, an overflowed command)
        # runs before any state changes: a rejected step leaves the controller as it was.
        chain, guess = self._chain_at(exo)
        if self.holding is not None:
            zero = self.holding._deflection(exo[0], exo[1])
        elif self._zero is None:
            zero = tuple(a * m - (e - t0) for (a, _, t0, _, _), m, e
                         in zip(self._sea, motor, exo, strict=True))
        else:
            zero = self._zero
        tau = self._apply(chain, f_d)
        integral = self._integral
        if force is not None:
            # Integral of the force error, mapped to exo torques like the force itself; it
            # integrates the springs' deflection, so it also walks through the dead band.
            e_tau = self._apply(chain, (f_d[0] - force[0], f_d[1] - force[1]))
            integral = [i + self.ki * e * self.dt
                        for i, e in zip(self._integral, e_tau, strict=True)]
        out = []
        w = self.width
        for (a, K, t0, c_r, c_l), e, y0, t, i in zip(self._sea, exo, zero, tau,
                                                    integral, strict=True):
            shift = 0.0
            if self.dead_band:
                x = max(-50.0, min(50.0, 4.0 * t / w))
                g = 1.0 / (1.0 + math.exp(-x))
                # Dead band measured from its centre (the zero): c_r or c_l past it, by sign.
                shift = c_r * g + c_l * (1.0 - g) - 0.5 * (c_r + c_l)
            out.append(((e - t0) + y0 + (t + i) / K) / a + shift)
        cmd = self.limiter.apply(out)  # raises on a non-finite command, before the commit
        self._zero, self._guess, self.tau_d = zero, guess, tau
        if force is not None and not self.limiter.saturated:  # no wind-up against the limits
            self._integral = integral
        self._last_integral = None
        return cmd


class FingertipImpedance:
    """Cartesian stiffness and damping at the pen tip through J, J_fexo and the SEA torques.

    The virtual force F = K (p_d − p̂) + D (ṗ_d − ṗ̂) + f_ff acts at the pen tip, p̂ being the
    pen tip the exo sensors give through the models (the exo-to-finger map and the finger's
    FK; no motion capture in the loop) and ṗ̂ its rate, differenced and low-passed at
    ``velocity_cutoff``. F goes through :class:`FingertipForce` (the same torque chain): in
    contact F is the force on the environment, in free space the tip settles where
    K (p_d − p) balances the load.

    Parameters
    ----------
    stiffness, damping : tuple of float
        K [N/m] and D [N·s/m] along x and y of the motion-capture frame (the finger base
        frame for the nominal models).
    force : tuple of float
        Feed-forward force f_ff [N] (e.g. the normal force to hold on a surface).
    holding : HoldingMap, optional
        The free-space holding map (:mod:`exohand.control.holding`): the torque chain compensates
        the motors' zeros and the finger's passive torque at every posture instead of taking
        its zero at the first step.
    force_feedback : float
        [1/s] > 0: the torque chain's integral loop on the force sensor (``meas.force``), which
        makes the force on the environment follow F (see :class:`FingertipForce`).
    """

    def __init__(self, models: ModelSet, dt: float, *, stiffness=(200.0, 200.0),
                 damping=(2.0, 2.0), force=(0.0, 0.0), velocity_cutoff: float = 20.0,
                 interaction_model: bool = True, holding: HoldingMap | None = None,
                 force_feedback: float = 0.0):
        self.models, self.dt = _models(models), _dt(dt)
        self.K = tuple(float(v) for v in as_vector(stiffness, 2, "stiffness", "N/m"))
        self.D = tuple(float(v) for v in as_vector(damping, 2, "damping", "N·s/m"))
        for name, v in (("stiffness", self.K), ("damping", self.D)):
            if min(v) < 0.0 or max(v) > 1e5:
                raise InvalidInputError(f"{name} must be within [0, 1e5], got {v}")
        self.f_ff = tuple(float(v) for v in _vec2(as_vector(force, 2, "force", "N"), "force",
                                                   "N"))
        fc = positive(velocity_cutoff, "velocity_cutoff", "Hz")
        self._a = 1.0 - math.exp(-2.0 * math.pi * fc * self.dt)
        # Around a loaded start (free space: the springs hold the finger's weight and passive
        # torque) the spring torque keeps its sign: the torque chain works from that zero
        # without crossing the dead band.
        self.force = FingertipForce(models, dt, interaction_model=interaction_model,
                                    dead_band=False, holding=holding,
                                    force_feedback=force_feedback)
        self.limiter = self.force.limiter
        x0, y0, phi = (float(v) for v in models.mocap_frame)
        self._frame = None if (x0, y0, phi) == (0.0, 0.0, 0.0) else (
            x0, y0, math.cos(phi), math.sin(phi))
        self._p = None
        self._v = (0.0, 0.0)
        self.F = (0.0, 0.0)

    def __repr__(self) -> str:
        return (f"FingertipImpedance(K={self.K} N/m, D={self.D} N·s/m, f_ff={self.f_ff} N, "
                f"dt={self.dt:g} s)")

    def tip_estimate(self, exo: tuple[float, float]) -> tuple[float, float]:
        """Pen tip (x, y) from exo sensor readings [m], in the motion-capture frame.

        That is the finger base frame for the nominal models; calibrated models
        (:func:`exohand.control.calibration.fingertip_models`) carry the fitted ``mocap_frame``, the
        MCP's place and the frame's turn, and targets and forces are in that frame too.
        """
        exo = _pair(exo, "exo", "rad")  # (a tuple of two floats, as step passes, in ≈ 0.1 µs)
        off, force = self.models.exo_offset, self.force
        q1, q2, *_ = force.maps.forward(exo[0] - off[0], exo[1] - off[1], force._guess)
        l1, l2 = force._l1, force._l2
        q12 = q1 + q2
        x, y = l1 * math.cos(q1) + l2 * math.cos(q12), l1 * math.sin(q1) + l2 * math.sin(q12)
        if self._frame is None:
            return x, y
        x0, y0, c, s = self._frame
        return x0 + c * x - s * y, y0 + s * x + c * y

    def _to_model(self, f: tuple[float, float]) -> tuple[float, float]:
        """A force in the motion-capture frame, in the model's finger base frame [N]."""
        if self._frame is None:
            return f
        _, _, c, s = self._frame
        return c * f[0] + s * f[1], -s * f[0] + c * f[1]

    def step(self, tip_d: np.ndarray, velocity: np.ndarray | None, meas: Measurement
             ) -> np.ndarray:
        """Motor commands for a desired pen tip (x, y) [m] moving at ``velocity`` [m/s].

        Raises
        ------
        InvalidInputError
            A target, velocity or sensor reading that is not a finite (2,) array.
        """
        tip_d = _vec2(tip_d, "tip_d", "m")
        v_d = (0.0, 0.0) if velocity is None else tuple(
            _vec2(velocity, "velocity", "m/s", MAX_RATE).tolist())
        exo = tuple(_reading(meas, "exo").tolist())
        motor = tuple(_reading(meas, "motor").tolist())
        # Every reading checked before any state changes (the force too, when it is used).
        force = (self._to_model(tuple(_vec2(_field(meas, "force"), "meas.force", "N").tolist()))
                 if self.force.ki > 0.0 else None)
        p0, p1 = p = self.tip_estimate(exo)  # may raise (AssemblyError): nothing changed yet
        last, v = self._p, self._v
        if last is not None:  # the low-passed difference, per axis, on plain floats
            a, dt = self._a, self.dt
            w0, w1 = v
            v = (w0 + a * ((p0 - last[0]) / dt - w0), w1 + a * ((p1 - last[1]) / dt - w1))
        (px, py), (vx, vy), (w0, w1) = tip_d.tolist(), v_d, v
        (k0, k1), (d0, d1), (f0, f1) = self.K, self.D, self.f_ff
        F = (k0 * (px - p0) + d0 * (vx - w0) + f0, k1 * (py - p1) + d1 * (vy - w1) + f1)
        cmd = self.force._step(self._to_model(F), exo, motor, force)
        self._p, self._v = p, v  # committed once the torque chain has answered
        self.F = F  # the virtual force this step, motion-capture frame [N] (logs)
        return cmd


def _field(meas, name):
    value = getattr(meas, name, None)
    if value is None:
        raise InvalidInputError(
            f"meas must be a sensor Measurement with a '{name}' reading, got "
            f"{type(meas).__name__}")
    return value


def planar_projection(l1: float, l2: float, lo, hi, x: float, y: float) -> tuple[float, float]:
    """Eq. 10 for a planar 2-link finger, exactly: argmin |p(q) − (x, y)| over the limit box.

    Link lengths ``l1``, ``l2`` [m] in (0, 1], joint limits ``lo``, ``hi`` (MCP, PIP) [rad]
    with lo <= hi, target (``x``, ``y``) [m].

    The minimum lies where the target is reached, at a stationary point inside the box (the
    finger straight, q₂ = 0, or folded, q₂ = π, aiming along the target) or on the box's
    edges, where the tip moves on a circle and the nearest point is the circle's closest to the
    target, clipped to the edge. Every candidate is evaluated and the nearest returned [rad].
    """
    from .._validate import as_float

    lengths = [as_float(v, name, "m", lo=0.0, hi=1.0) for v, name in ((l1, "l1"), (l2, "l2"))]
    if min(lengths) <= 0.0:
        raise InvalidInputError(f"l1 and l2 must be lengths > 0 [m], got {lengths}")
    lo2, hi2 = _vec2(lo, "lo", "rad"), _vec2(hi, "hi", "rad")
    if np.any(lo2 > hi2):
        raise InvalidInputError(f"lo must be <= hi [rad], got {lo2.tolist()} and {hi2.tolist()}")
    x, y = _pair((x, y), "(x, y)", "m")
    return _planar_projection(lengths[0], lengths[1], tuple(lo2.tolist()), tuple(hi2.tolist()),
                              x, y)


def _planar_projection(l1: float, l2: float, lo, hi, x: float, y: float) -> tuple[float, float]:
    """:func:`planar_projection` on checked plain floats (the 1 kHz IK's path)."""
    def wrap(a):
        return (a + math.pi) % (2.0 * math.pi) - math.pi

    def tip(q1, q2):
        return (l1 * math.cos(q1) + l2 * math.cos(q1 + q2),
                l1 * math.sin(q1) + l2 * math.sin(q1 + q2))

    aim = math.atan2(y, x)
    cand = []
    for q2 in (0.0, math.pi):  # stationary inside: straight or folded, aiming at the target
        q1 = aim if q2 == 0.0 else wrap(aim + math.pi)
        if lo[0] <= q1 <= hi[0] and lo[1] <= q2 <= hi[1]:
            cand.append((q1, q2))
    for q2 in (lo[1], hi[1]):  # PIP at a limit: the tip circles the MCP
        vx, vy = l1 + l2 * math.cos(q2), l2 * math.sin(q2)
        best = wrap(aim - math.atan2(vy, vx))
        cand += [(min(max(best, lo[0]), hi[0]), q2), (lo[0], q2), (hi[0], q2)]
    for q1 in (lo[0], hi[0]):  # MCP at a limit: the tip circles the PIP
        px, py = l1 * math.cos(q1), l1 * math.sin(q1)
        best = wrap(math.atan2(y - py, x - px) - q1)
        cand += [(q1, min(max(best, lo[1]), hi[1])), (q1, lo[1]), (q1, hi[1])]

    def dist2(q):
        tx, ty = tip(*q)
        return (tx - x) ** 2 + (ty - y) ** 2

    return min(cand, key=dist2)


def project_planar_ik(finger, target: np.ndarray, *, q0: np.ndarray | None = None,
                      iterations: int = 30, tol: float = 1e-10) -> np.ndarray:
    """Eq. 10 for the 2-DOF pen finger: argmin |p(q) − p_d|² over the joint-limit box.

    Projected Gauss–Newton with a Levenberg damping: each step solves the damped normal
    equations, then clips to the limits; a step that does not lower the error is halved. For a
    reachable target it converges to the exact IK; for an unreachable one, to the nearest
    reachable posture (the projection). The Jacobian is a forward difference of the model's
    fingertip (two FK calls, ≈ 10× cheaper than the analytic Jacobian here; the answer's
    accuracy rests on the FK alone). ``target`` is the pen tip (x, y) in the finger base frame
    [m]; returns (MCP, PIP) [rad].
    """
    from .._validate import as_array, bounded_int
    from ..hand.finger import Finger

    instance(finger, Finger, "finger", "an exohand.Finger (the 2-DOF pen finger)")
    if finger.nq != 2:
        raise InvalidInputError(f"finger must have 2 joints (the pen finger), got {finger.nq}")
    target = as_array(target, "target", "m", ndim=1)
    if target.size not in (2, 3) or float(np.max(np.abs(target))) > MAX_INPUT:
        raise InvalidInputError(f"target must be a pen tip (x, y) or (x, y, z) within "
                                f"±{MAX_INPUT:g} m, got {target.tolist()}")
    iterations = bounded_int(iterations, "iterations", lo=1, hi=10_000,
                             cost="each one 3 FK calls, ≈ 20 µs")
    tol = positive(tol, "tol", "m")
    lo, hi = finger.lower, finger.upper
    q = (0.5 * (lo + hi) if q0 is None else np.clip(_vec2(q0, "q0", "rad"), lo, hi))
    p_d = np.asarray(target, dtype=float)[:2]

    def error(q):
        return finger.fingertip(q)[:2] - p_d

    e = error(q)
    cost = float(e @ e)
    for _ in range(iterations):
        if cost < tol * tol:
            break
        h = 1e-7  # [rad]
        J = np.stack([(error(q + h * np.eye(2)[i]) - e) / h for i in range(2)], axis=1)
        step = -np.linalg.solve(J.T @ J + 1e-9 * np.eye(2), J.T @ e)
        for _ in range(20):
            q_new = np.clip(q + step, lo, hi)
            e_new = error(q_new)
            if float(e_new @ e_new) < cost:
                break
            step = 0.5 * step
        else:
            break  # no descent left: a (projected) minimum
        if np.max(np.abs(q_new - q)) < 1e-12:
            q = q_new
            break
        q, e, cost = q_new, e_new, float(e_new @ e_new)
    return q



def _vec2(x: np.ndarray, name: str, unit: str, bound: float = MAX_INPUT) -> np.ndarray:
    """A finite (2,) float array within ±``bound`` (targets, velocities, readings)."""
    if type(x) is np.ndarray and x.dtype is _F64:  # the 1 kHz loop's fast path, ≈ 0.15 µs
        values = x.tolist()
        if len(values) == 2:
            a, b = values
            if type(a) is float and -bound <= a <= bound and -bound <= b <= bound:
                return x  # (the comparisons are also false for NaN)
    a = as_vector(x, 2, name, unit)
    if float(np.max(np.abs(a))) > bound:
        raise InvalidInputError(
            f"{name} must lie within ±{bound:g} [{unit}], got {a.tolist()}")
    return a


def _pair(x, name: str, unit: str, bound: float = MAX_INPUT) -> tuple[float, float]:
    """Two finite floats within ±``bound`` as a tuple (the plain-float paths' inputs)."""
    if type(x) is tuple and len(x) == 2:
        a, b = x
        if type(a) is float and type(b) is float and -bound <= a <= bound and -bound <= b <= bound:
            return x
    return tuple(_vec2(x, name, unit, bound).tolist())


def _reading(meas: Measurement, field: str) -> np.ndarray:
    """A finite (2,) sensor reading ``meas.<field>`` [rad]."""
    value = getattr(meas, field, None)
    if value is None:
        raise InvalidInputError(
            f"meas must be a sensor Measurement with a '{field}' reading, got "
            f"{type(meas).__name__}")
    return _vec2(value, f"meas.{field}", "rad")


def _models(models) -> ModelSet:
    """The controller's models: a ModelSet, nothing else (its fields are read at once)."""
    return instance(models, ModelSet, "models", "a ModelSet (exohand.control.nominal_models)")


def _dt(dt: float) -> float:
    """The control period: finite, in [1 µs, 1 s] [s]."""
    value = positive(dt, "dt", "s")
    if not 1e-6 <= value <= 1.0:
        raise InvalidInputError(
            f"dt must be in [1e-06, 1] [s] (a control period), got {value!r}")
    return value


def _gain(value: float, name: str) -> float:
    v = nonnegative(value, name)
    if v > 1e6:
        raise InvalidInputError(f"{name} must be <= 1e+06, got {v!r}")
    return v
