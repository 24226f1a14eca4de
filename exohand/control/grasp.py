"""A grasp controller through the exo: close on the object, then hold the planned forces.

:class:`HandGraspController` drives several fingers of a :class:`~exohand.exo.HandExo` at once,
in two phases (seed §IV.B.6 carried to the hand):

1. **close** — a joint-space impedance on every exo joint towards the contact posture
   (``posture``: the finger angles at which each contact point touches the object), its
   set-point moving from the start at most ``speed`` per joint:
   τ_e = K_j (θ̄_e(t) − θ_e) − D_j θ̇_e, θ_e the *exo* encoders (no finger sensors, no mocap).
   Every exo joint is held, so no null-space direction is left free (a pad impedance holds
   three pad coordinates with four joints);
2. **force** — after ``close_time`` the contact force f_d blends in (over ``blend_time``)
   down :meth:`HandExo.forces_to_motors`'s chain: f → finger torques J_cᵀ f (J_c the
   Jacobian of the contact point, fixed on the distal segment; the pad's without ``posture``)
   → exo torques J_feᵀ τ_f → per SEA the spring deflection and motor angle; the joint
   stiffness falls to ``hold_stiffness`` over the blend, a weak posture term that keeps the
   finger's null space (and the model's length errors) from drifting.
   With ``tangential_stiffness`` K_t > 0 the force also holds each contact point where it was
   planned across the normal: f += K_t (I − n nᵀ)(p_c* − p̂_c), p̂_c the contact point at the
   estimated posture (the models' forward kinematics from the exo encoders), blended in with
   the force — the seed's surface task's hybrid (normal force, tangential stiffness) carried
   to the hand. Without it a finger pressing at a rolled contact creeps sideways (the pinch's
   index: its MCP ab/ad 1.2° → 3.8° in 2.5 s, then off its plate).

Both phases end in the seed's per-joint **SEA torque loop**: the torque each spring carries is
measured from the motor and exo encoders (Eq. 7 across the cable's dead band, Eq. 8's c_r, c_l),
and a PI on τ_d − τ̂ corrects the motor set-point on top of the spring-law feed-forward. The
motors are not homed: at the first step each SEA is taken to be mid dead band (unloaded) and
the motor zeros are read from there — the fingers must start off the object.

Variants
--------
``interaction=False``
    The comparison case of the seed (``FingertipForce(interaction_model=False)``): exo torques
    are the finger torques of the joints each exo joint drives, τ_e = Cᵀ τ_f (C the module's
    coupling: joint *i* of the exo carries the torque of the finger joint it drives, the thumb's
    braced joint left to the brace) — the exo→finger interaction Jacobian J_fe replaced by the
    identity on the driven joints. The posture estimate still uses the exo model.
``force_sensor=True``
    An outer integral loop on the measured normal force at each contact (the object's load
    cell, ``meas.object_force``): f = f_d + n ∫ k_f n·(f_d − f̂) dt, in the force phase only.
``anti_windup=True``
    With ``force_sensor``: conditional integration — an increment of that integral whose exo
    torques would push a motor that sat at its limit at the last step further is not
    integrated (the SEA torque PI's own integral always stops at a clipped command). Off by
    default: on the thumb–index pinch it stops the integral's growth (on the human hand it
    reached 18-26 N, the motors at a limit in every step) but tracks worse on the testbed hand
    (``python benchmarks/pinch_variants.py --variant chain_sensor --option anti_windup``), where
    the wound-up integral keeps pushing the joints whose motors are not at a limit.
``model``
    ``"nominal"`` only: the controller's models are the :class:`HandExo` it is given (its
    drives' springs, pulleys, dead bands). The calibrated variant is the same controller on a
    :class:`HandExo` whose drives were fitted to a logged grasp
    (:func:`exohand.control.drive_calibration.fit_drives`: each SEA's spring rate and the
    dead-band edge it works on); ``"calibrated"`` as a ``model`` raises.

Inputs are plain data (any object with the attributes named), never a plant: ``meas.motor``
and ``meas.exo`` (finger name → readings [rad], in the module's :attr:`joint_names` order) and,
with ``force_sensor``, ``meas.object_force`` (finger name → force the finger exerts on the
object, hand frame [N]). Every input is checked before any state changes; a bad one raises
:class:`~exohand.errors.InvalidInputError`.
"""

from __future__ import annotations

import math
import warnings
import weakref
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from .._validate import as_bool, as_float, as_vector, check_name, instance, nonnegative
from ..errors import InvalidInputError
from ..exo.hand_exo import HandExo
from .controllers import MOTOR_LIMITS

__all__ = ["MODELS", "ExoLinksWeight", "GraspContact", "HandGraspController"]

MODELS = ("nominal",)
# SEA torque PI [-], [1/s]: a correction of τ_d − τ̂ in torque, turned into motor angle by the
# spring law. [E] chosen as the seed's joint PI (0.3, 5/s), not tuned on the reported seeds.
KP, KI = 0.3, 5.0
# Close-phase joint impedance [N·m/rad]: a quarter of one SEA's own stiffness 2 k r_j² (about
# 0.4–0.5 N·m/rad), so the virtual spring stays well inside what the series spring can render;
# 1° of error then asks ~2 mN·m, above a testbed joint's bearing friction.
JOINT_STIFFNESS = 0.12
# Force-phase posture term [N·m/rad]: 2° of posture error (a seed's link-length errors) costs
# ≤ 1 mN·m, ~2 % of the 0.5 N pinch's ~50 mN·m joint torques.
HOLD_STIFFNESS = 0.03
JOINT_DAMPING = 3e-3  # [N·m·s/rad] a ~0.03 s time constant with JOINT_STIFFNESS
SPEED = 0.5  # [rad/s] fastest set-point motion per exo joint in the close phase
FORCE_KI = 10.0  # [1/s] the outer force loop (as exohand.testbed.experiments.FORCE_FEEDBACK)
MAX_FORCE = 50.0  # [N] largest force a step may ask at a pad
MAX_READING = 1e3  # [rad, N] readings beyond this are refused (a broken sensor)
MAX_GRAVITY = 30.0  # [m/s²] largest gravity_hand accepted


class GraspContact(NamedTuple):
    """Where a finger touches the object, in the hand frame.

    Attributes
    ----------
    point : ndarray, shape (3,)
        Contact point [m].
    normal : ndarray, shape (3,)
        Unit normal into the object [-].
    force : ndarray, shape (3,)
        Force the finger should exert on the object [N].
    """

    point: np.ndarray
    normal: np.ndarray
    force: np.ndarray


class HandGraspController:
    """Close fingers on an object by exo-joint impedance, then hold contact forces through the exo.

    Parameters
    ----------
    hand_exo : HandExo
        The controller's models (its modules and drives; ``mode="full"``: every exo joint
        actuated).
    contacts : dict of str to GraspContact
        Finger name → its contact (hand frame); the fingers controlled.
    dt : float
        Control period [s].
    interaction : bool
        Use the interaction Jacobian J_fe (True) or τ_e = Cᵀ τ_f (False, the comparison).
    force_sensor : bool
        Close an integral loop on the measured normal force (``meas.object_force``).
    model : str
        ``"nominal"`` (the only one): the controller's models are the :class:`HandExo` it is
        given. A calibrated one is a :class:`HandExo` with fitted drives
        (:func:`exohand.control.drive_calibration.fit_drives`).
    posture : dict, optional
        Finger name → finger angles [rad] at which its contact point touches the object: the
        close phase's target, and where the contact point sits on the distal segment (its
        Jacobian carries the force). Default: the posture read at the first step (hold), the
        force at the pad — give it for a plan whose contact is elsewhere on the segment (a
        lateral pinch's side, :attr:`exohand.grasp.GraspPlan.sites`).
    close_time, blend_time : float
        Length of the close phase, and of the blend into the planned forces [s].
    joint_stiffness, hold_stiffness, joint_damping : float
        Exo-joint impedance: close-phase K_j [N·m/rad], the force phase's posture term
        [N·m/rad], damping D_j [N·m·s/rad].
    speed : float
        Fastest close-phase set-point motion per exo joint [rad/s].
    kp, ki : float
        SEA torque PI gains [-], [1/s].
    force_ki : float
        Outer force loop gain [1/s] (``force_sensor`` only).
    tangential_stiffness : float
        K_t [N/m]: the force phase holds each contact point across its normal (0: not); needs
        ``posture`` for every contact (it places the contact points).
    branch_width : float
        Torque over which the dead-band side blends from c_l to c_r [N·m].
    gravity_hand : array_like, shape (3,), optional
        Gravity in the hand frame [m/s²] (the hand's orientation, known as the single-finger
        tasks know theirs): each finger's links' weight at its estimated posture, from the
        models' own masses, is held by a feed-forward down the same chain as the contact
        force (finger torques → exo torques); with the interaction model the exo links'
        own weight too (:class:`ExoLinksWeight`, the worn URDF's masses). None: no
        compensation (the weight then loads the joint impedance and the torque loop).
    anti_windup : bool
        Stop the load cells' integral where it would push a motor at its limit (module
        docstring).
    """

    def __init__(self, hand_exo: HandExo, contacts: dict, *, dt: float = 1e-3,
                 interaction: bool = True, force_sensor: bool = False, model: str = "nominal",
                 posture: dict | None = None, close_time: float = 0.5, blend_time: float = 0.2,
                 joint_stiffness: float = JOINT_STIFFNESS,
                 hold_stiffness: float = HOLD_STIFFNESS, joint_damping: float = JOINT_DAMPING,
                 speed: float = SPEED, kp: float = KP, ki: float = KI,
                 force_ki: float = FORCE_KI, tangential_stiffness: float = 0.0,
                 branch_width: float = 2e-3,
                 gravity_hand: np.ndarray | None = None, anti_windup: bool = False):
        self.hand_exo = instance(hand_exo, HandExo, "hand_exo", "an exohand.HandExo")
        if hand_exo.mode != "full":
            raise InvalidInputError("HandGraspController needs a HandExo in mode 'full' (every "
                                    f"exo joint actuated), got mode {hand_exo.mode!r}")
        check_name(model, MODELS, "model (a calibrated model is a HandExo with fitted drives, "
                                  "control.drive_calibration.fit_drives)")
        self.model = model
        if not isinstance(contacts, dict) or not contacts:
            raise InvalidInputError(f"contacts must be a dict of finger name to GraspContact, "
                                    f"got {contacts!r}")
        self.contacts = {}
        for f, c in contacts.items():
            check_name(f, hand_exo.finger_names, "finger in contacts")
            self.contacts[f] = _contact(c, f)
        self.dt = as_float(dt, "dt", "s", lo=1e-6, hi=1.0)
        if not self.dt > 0.0:
            raise InvalidInputError(f"dt must be > 0 [s], got {dt!r}")
        self.interaction = as_bool(interaction, "interaction")
        self.force_sensor = as_bool(force_sensor, "force_sensor")
        self.anti_windup = as_bool(anti_windup, "anti_windup")
        if self.anti_windup and not self.force_sensor:
            raise InvalidInputError("anti_windup guards the load cells' integral: it needs "
                                    "force_sensor=True")
        self.close_time = nonnegative(close_time, "close_time", "s")
        self.blend_time = nonnegative(blend_time, "blend_time", "s")
        self.K = as_float(joint_stiffness, "joint_stiffness", "N·m/rad", lo=0.0, hi=100.0)
        self.K_hold = as_float(hold_stiffness, "hold_stiffness", "N·m/rad", lo=0.0, hi=100.0)
        self.D = as_float(joint_damping, "joint_damping", "N·m·s/rad", lo=0.0, hi=10.0)
        self.speed = as_float(speed, "speed", "rad/s", lo=1e-6, hi=100.0)
        self.kp = as_float(kp, "kp", lo=0.0, hi=100.0)
        self.ki = as_float(ki, "ki", "1/s", lo=0.0, hi=1e4)
        self.force_ki = as_float(force_ki, "force_ki", "1/s", lo=0.0, hi=1e4)
        self.K_t = as_float(tangential_stiffness, "tangential_stiffness", "N/m", lo=0.0,
                            hi=1e4)
        self.width = as_float(branch_width, "branch_width", "N·m", lo=1e-9, hi=1.0)
        self._modules = hand_exo.modules
        self._drives = hand_exo.drives
        self._n = {f: len(self._modules[f].joint_names) for f in self.contacts}
        # [rad/(N·m)] motor angle per torque of each drive: the torque loop's gain
        self._gain = {f: np.array([1.0 / (2.0 * d.sea.k * d.sea.r_j * d.sea.r_m)
                                   for d in self._drives[f]]) for f in self.contacts}
        self.gravity_hand = None
        self._weight: dict[str, tuple] = {}  # finger → (model copy with gravity, its data)
        if gravity_hand is not None:
            g = as_vector(gravity_hand, 3, "gravity_hand", "m/s²")
            # (the largest component first: |g| of 1e308-sized input would overflow)
            big = float(np.max(np.abs(g)))
            if big > MAX_GRAVITY or float(np.linalg.norm(g)) > MAX_GRAVITY:
                size = f"{float(np.linalg.norm(g)):.6g}" if big <= MAX_GRAVITY else f"≥ {big:.6g}"
                raise InvalidInputError(f"gravity_hand must be at most {MAX_GRAVITY:g} m/s², "
                                        f"got |g| = {size}")
            self.gravity_hand = g.copy()
            for f in self.contacts:
                fi = self._modules[f].finger
                model = pin.Model(fi.model)  # a copy: the finger's own model keeps its gravity
                model.gravity = pin.Motion(fi.T_hand_base[:3, :3].T @ g, np.zeros(3))
                self._weight[f] = (model, model.createData())
            # The exo links' weight: 1.7-4.8° of posture error in free space without it
            # (the finger links' fed forward; 0.3° with gravity off), enough for a finger to
            # stop 6 mm short of a ball or land on a plate's rim (issue 22).
            self._exo_weight = None
            if self.interaction and hand_exo.hand.urdf_text is None:
                warnings.warn("HandGraspController: the hand has no URDF of its own "
                              "(Hand.from_model), so the exo links' weight is not fed forward",
                              stacklevel=2)
            elif self.interaction:
                self._exo_weight = ExoLinksWeight(hand_exo, g, tuple(self.contacts))
        else:
            self._exo_weight = None
        self._posture_qe: dict[str, np.ndarray] = {}
        self._offset: dict[str, np.ndarray] = {}  # contact point in the distal frame [m]
        self._pin: dict[str, tuple] = {}
        if posture is not None:
            if not isinstance(posture, dict):
                raise InvalidInputError(f"posture must be a dict of finger name to finger "
                                        f"angles [rad], got {posture!r}")
            for f, q in posture.items():
                check_name(f, self.contacts, "finger in posture")
                fi = self._modules[f].finger
                qv = fi.clip(as_vector(q, fi.nq, f"posture[{f!r}]", "rad"))
                self._posture_qe[f] = self._modules[f].exo_angles(qv)
                T = fi.T_hand_base @ fi.pose(qv, f"{f}_distal")
                self._offset[f] = T[:3, :3].T @ (self.contacts[f].point - T[:3, 3])
                model = fi.model  # (a copy: the property copies; kept, not taken each step)
                self._pin[f] = (model, model.createData(), model.getFrameId(f"{f}_distal"))
        if self.K_t > 0.0 and set(self.contacts) - set(self._offset):
            missing = sorted(set(self.contacts) - set(self._offset))
            raise InvalidInputError(f"tangential_stiffness > 0 needs a posture for every "
                                    f"contact (it places the contact points); none for "
                                    f"{', '.join(missing)}")
        self.reset()

    def __repr__(self) -> str:
        return (f"HandGraspController(fingers={tuple(self.contacts)}, interaction="
                f"{self.interaction}, force_sensor={self.force_sensor}, model={self.model!r}, "
                f"K_j={self.K:g} N·m/rad, K_t={self.K_t:g} N/m, close={self.close_time:g} s, "
                f"dt={self.dt:g} s)")

    def reset(self) -> None:
        """Forget the motor zeros, integrators and time (the next step starts afresh)."""
        self._zero: dict[str, np.ndarray] | None = None
        self._integral = {f: np.zeros(len(self._modules[f].joint_names)) for f in self.contacts}
        self._force_integral = {f: 0.0 for f in self.contacts}
        self._at_limit = {f: np.zeros(len(self._modules[f].joint_names)) for f in self.contacts}
        self._last: dict[str, np.ndarray] = {}
        self._vel = {f: np.zeros(len(self._modules[f].joint_names)) for f in self.contacts}
        self._target: dict[str, np.ndarray] = {}
        if getattr(self, "_exo_weight", None) is not None:  # its reuse cache: afresh too
            self._exo_weight.clear()
        self.time = 0.0
        self.tau_d: dict[str, np.ndarray] = {}
        self.tau_measured: dict[str, np.ndarray] = {}
        self.F: dict[str, np.ndarray] = {}

    # ------------------------------------------------------------------ pieces
    def phase(self, t: float | None = None) -> str:
        """``"close"`` or ``"force"`` at controller time ``t`` [s] (default: now)."""
        t = self.time if t is None else t
        return "close" if t < self.close_time else "force"

    def exo_torques(self, finger: str, qf: np.ndarray, force: np.ndarray) -> np.ndarray:
        """Exo torques [N·m] for a pad force on the object (hand frame) [N] at finger angles."""
        return self._exo_torques(check_name(finger, self.contacts, "finger"), qf, force)

    def _exo_torques(self, finger: str, qf: np.ndarray, force: np.ndarray,
                     J: np.ndarray | None = None, Jc: np.ndarray | None = None) -> np.ndarray:
        """:meth:`exo_torques` on a checked finger, with what the caller has at ``qf``.

        ``J``: J_fe there, ``Jc``: the contact Jacobian there (a step needs J_fe twice: the
        contact force and the links' weight).
        """
        module = self._modules[finger]
        fi = module.finger
        if finger not in self._offset:  # the force at the pad: forces_to_motors' own chain
            if self.interaction:
                c = self.hand_exo.forces_to_motors({finger: qf}, {finger: force}, point="pad")
                return c[finger].tau_exo
            tau_f = fi.jacobian(qf, point="pad").T @ (fi.T_hand_base[:3, :3].T @ force)
            return module.coupling.T @ tau_f
        if Jc is None:
            Jc = self.contact_jacobian(finger, qf)
        tau_f = Jc.T @ (fi.T_hand_base[:3, :3].T @ force)
        if self.interaction:
            if J is None:
                _, J = module.exo_angles_and_jacobian(qf)
            return J.T @ tau_f  # τ_exo = J_feᵀ τ_f, as forces_to_motors
        return module.coupling.T @ tau_f

    def _to_exo(self, finger: str, qf: np.ndarray, tau_f: np.ndarray,
                J: np.ndarray | None = None) -> np.ndarray:
        """Exo torques [N·m] that carry finger joint torques ``tau_f`` (J_feᵀ, or Cᵀ)."""
        module = self._modules[finger]
        if self.interaction:
            if J is None:
                _, J = module.exo_angles_and_jacobian(qf)
            return J.T @ tau_f
        return module.coupling.T @ tau_f

    def contact_jacobian(self, finger: str, qf: np.ndarray) -> np.ndarray:
        """∂p_c/∂q [m/rad], finger base frame: the contact point, fixed on the distal segment.

        J_c = J_o − [p_c − o]ₓ J_ω from the distal frame's Jacobian (origin o); needs
        ``posture`` (which places the contact on the segment).
        """
        check_name(finger, self._offset, "finger with a posture")
        return self._contact_state(finger, np.asarray(qf, dtype=float))[0]

    def _contact_state(self, finger: str, qf: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(J_c, T_base_distal) at ``qf``, from one Pinocchio pass.

        The Jacobian's forward kinematics places the distal frame as ``Finger.pose`` does, bit
        for bit (a test checks it).
        """
        model, data, fid = self._pin[finger]
        J = pin.computeFrameJacobian(model, data, qf, fid, pin.LOCAL_WORLD_ALIGNED)
        placement = data.oMf[fid]
        r = placement.rotation @ self._offset[finger]
        skew = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
        return J[:3] - skew @ J[3:], placement.homogeneous

    def motor_feedforward(self, finger: str, tau: np.ndarray, qe: np.ndarray) -> np.ndarray:
        """Spring-law motor angles [rad] (model zero) carrying ``tau`` at exo angles ``qe``.

        The dead-band side blends from c_l to c_r with the torque's sign (a sigmoid over
        ``branch_width``); for |τ| ≫ width it is :meth:`JointDrive.command`'s branch.
        """
        check_name(finger, self.contacts, "finger")
        n = len(self._drives[finger])
        return self._motor_feedforward(finger, as_vector(tau, n, "tau", "N·m"),
                                       as_vector(qe, n, "qe", "rad"))

    def _motor_feedforward(self, finger: str, tau: np.ndarray, qe: np.ndarray) -> np.ndarray:
        """:meth:`motor_feedforward` on checked inputs (the step's path)."""
        out = []
        for d, t, e in zip(self._drives[finger], tau.tolist(), qe.tolist(), strict=True):
            g = 1.0 / (1.0 + math.exp(-max(-50.0, min(50.0, 4.0 * t / self.width))))
            c_r, c_l = d.backlash
            s = d.sea  # SEA.motor_angle (Eq. 7 inverted) in plain floats: the same operations
            m = (t / (2.0 * s.k * s.r_j) + s.r_j * (e - s.theta_j0)) / s.r_m
            out.append(m + c_r * g + c_l * (1.0 - g))
        return np.array(out)

    def sea_torques(self, finger: str, motor: np.ndarray, qe: np.ndarray) -> np.ndarray:
        """Spring torques [N·m] from motor and exo readings, across the dead band (Eq. 7, 8)."""
        check_name(finger, self.contacts, "finger")
        n = self._n[finger]
        return self._sea_torques(finger,
                                 _reading(motor, n, "motor", finger, "rad", MAX_READING, _RANGE),
                                 _reading(qe, n, "qe", finger, "rad", MAX_READING, _RANGE))

    def _sea_torques(self, finger: str, motor: np.ndarray, qe: np.ndarray) -> np.ndarray:
        """:meth:`sea_torques` on checked readings (the step's path)."""
        zero = np.zeros(len(motor)) if self._zero is None else self._zero[finger]
        out = []
        for d, m, e, z in zip(self._drives[finger], motor, qe, zero, strict=True):
            s = d.sea
            x = s.r_m * (m - z) - s.r_j * (e - s.theta_j0)  # cable stretch [m]
            c_r, c_l = d.backlash
            x = x - s.r_m * c_r if x > s.r_m * c_r else (x - s.r_m * c_l if x < s.r_m * c_l
                                                          else 0.0)
            out.append(2.0 * s.k * s.r_j * x)
        return np.array(out)

    # ------------------------------------------------------------------ step
    def step(self, meas: Any, *, forces: dict | None = None) -> dict[str, np.ndarray]:
        """Motor set-points [rad] for each controlled finger.

        Parameters
        ----------
        meas : object
            ``meas.motor``, ``meas.exo`` (finger → readings [rad]); with ``force_sensor``,
            ``meas.object_force`` (finger → force on the object, hand frame [N]).
        forces : dict, optional
            Finger → the force to hold this step, hand frame [N] (default: the contacts');
            the tangential stiffness's term (``tangential_stiffness``) is added to it.

        Returns
        -------
        dict of str to ndarray
            Finger → motor set-points [rad], within :data:`MOTOR_LIMITS`.

        Raises
        ------
        InvalidInputError
            A missing or non-finite reading or force; the state is unchanged.
        AssemblyError
            An exo reading at which a module's loops do not close (outside its ROM); the
            state is unchanged.
        """
        readings = self._readings(meas)
        targets = self._forces(forces)
        # every finger's posture before any state moves: a reading outside a module's ROM
        # raises here (AssemblyError), not after the motor zeros or a finger's filters moved;
        # within the finger's range (sensor offsets and noise read past a stop)
        postures = {f: self._modules[f].finger.clip(self._modules[f].finger_angles(qe))
                    for f, (qe, _, _) in readings.items()}
        first = self._zero is None
        if first:  # unloaded SEAs (mid dead band): the motor zeros, read once
            self._zero = {f: np.array([m - float(d.sea.motor_angle(0.0, float(e)))
                                       for d, m, e in zip(self._drives[f], motor, qe,
                                                          strict=True)])
                          for f, (qe, motor, _) in readings.items()}
        t, out = self.time, {}
        blend = 1.0 if t >= self.close_time + self.blend_time else (
            0.0 if t < self.close_time else (t - self.close_time) / max(self.blend_time, 1e-12))
        lo, hi = MOTOR_LIMITS
        for f, (qe, motor, measured) in readings.items():
            module, c = self._modules[f], self.contacts[f]
            fi = module.finger
            qf = postures[f]
            if f in self._last:
                a = 1.0 - math.exp(-2.0 * math.pi * 20.0 * self.dt)  # 20 Hz low-pass
                self._vel[f] += a * ((qe - self._last[f]) / self.dt - self._vel[f])
            self._last[f] = qe.copy()  # (the caller may refill its reading in place)
            goal = self._posture_qe.get(f, qe if first else self._target[f])
            if first:
                self._target[f] = qe.copy()
            step = self.speed * self.dt
            self._target[f] = self._target[f] + np.clip(goal - self._target[f], -step, step)
            K = (1.0 - blend) * self.K + blend * self.K_hold
            tau_post = K * (self._target[f] - qe) - self.D * self._vel[f]
            f_d = targets[f]
            Jc, T_distal = (self._contact_state(f, qf) if f in self._offset
                            else (None, None))
            if self.force_sensor and blend >= 1.0:
                e = float(c.normal @ (f_d - measured))
                inc = self.force_ki * e * self.dt
                if self.anti_windup and inc != 0.0 and self._winds_up(f, qf, c.normal, inc, Jc):
                    inc = 0.0
                self._force_integral[f] += inc
                f_d = f_d + self._force_integral[f] * c.normal
            if self.K_t > 0.0 and blend > 0.0 and f in self._offset:
                f_d = f_d + self._tangential(f, fi, qf, c, T_distal)
            F = blend * f_d
            tau = self._load(f, module, qf, F, Jc, tau_post)
            tau_hat = self._sea_torques(f, motor, qe)
            err = tau - tau_hat
            inc = self.ki * err * self.dt
            integral = self._integral[f] + inc
            gain = self._gain[f]
            cmd = (self._motor_feedforward(f, tau, qe) + self._zero[f]
                   + gain * (self.kp * err + integral))
            clipped = np.clip(cmd, lo, hi)
            self._integral[f] = np.where(clipped != cmd, self._integral[f], integral)
            # each motor's side of its range it was held at (+1 upper, −1 lower, 0 inside)
            self._at_limit[f] = np.sign(cmd - clipped)
            self.tau_d[f], self.tau_measured[f], self.F[f] = tau, tau_hat, F
            out[f] = clipped
        self.time = t + self.dt
        return out

    def _winds_up(self, f: str, qf: np.ndarray, normal: np.ndarray, inc: float,
                  Jc: np.ndarray | None) -> bool:
        """Whether growing the force integral by ``inc`` [N] asks more of a motor at a limit.

        ``anti_windup``'s test: a motor clipped at its upper (lower) limit at the last step
        cannot add torque that way, so an increment whose exo torques (the chain's, for the
        force ``inc`` along the normal) push it further is not integrated; one that takes it
        back off the limit is.
        """
        at = self._at_limit[f]
        if not at.any():
            return False
        push = self._exo_torques(f, qf, inc * normal, None, Jc)
        return bool(np.any(at * push > 0.0))

    def _load(self, f: str, module, qf: np.ndarray, F: np.ndarray, Jc: np.ndarray | None,
              start: np.ndarray | float = 0.0) -> np.ndarray:
        """``start`` + the exo torques [N·m] carrying the contact force and the links' weight.

        The step's chain (forces → finger torques → exo torques) at ``qf`` for the force ``F``;
        ``start`` is the step's posture term, added first (the order the step always used).
        """
        # J_fe once: the contact force and the links' weight both go down it
        qe_model, J = (module.exo_angles_and_jacobian(qf)
                       if self.interaction and f in self._offset else (None, None))
        tau = start + self._exo_torques(f, qf, F, J, Jc)
        if f in self._weight:  # the links' weight, held down the same chain
            model, data = self._weight[f]
            tau = tau + self._to_exo(f, qf, pin.computeGeneralizedGravity(model, data, qf), J)
            if self._exo_weight is not None:
                tau = tau + self._exo_weight.torques(
                    f, module.exo_angles(qf) if qe_model is None else qe_model)
        return tau

    def load_torques(self, finger: str, qe: np.ndarray, force: np.ndarray) -> np.ndarray:
        """Exo torques [N·m] that statically carry a contact force and the links' weight.

        What each SEA carries when the finger, at exo readings ``qe`` [rad], presses the object
        with ``force`` (hand frame, on the object [N]; a load cell's reading) and holds its
        links' weight: the step's own chain without its posture term (bit for bit, a test
        checks it). A drive calibration
        (:func:`exohand.control.drive_calibration.fit_drives`) regresses the cable stretch on it.
        Like a step, it may move :class:`ExoLinksWeight`'s reuse anchor (its 0.01 rad cache):
        call it at the exo angles of the step it logs.
        """
        check_name(finger, self.contacts, "finger")
        module = self._modules[finger]
        qe = as_vector(qe, self._n[finger], "qe", "rad")
        force = as_vector(force, 3, "force", "N")
        qf = module.finger.clip(module.finger_angles(qe))
        Jc = self._contact_state(finger, qf)[0] if finger in self._offset else None
        return self._load(finger, module, qf, force, Jc)

    def sea_stretch(self, finger: str, motor: np.ndarray, qe: np.ndarray) -> np.ndarray:
        """Each SEA's cable stretch [m] as :meth:`sea_torques` reads it, before the dead band.

        x = r_m (θ_m − z) − r_j (θ_e − θ_j0), z the motor zeros read at the first step (zero
        before it): 0 at the first step, where the springs are taken to be unloaded.
        """
        check_name(finger, self.contacts, "finger")
        n = self._n[finger]
        motor = as_vector(motor, n, "motor", "rad")
        qe = as_vector(qe, n, "qe", "rad")
        zero = np.zeros(n) if self._zero is None else self._zero[finger]
        return np.array([d.sea.r_m * (m - z) - d.sea.r_j * (e - d.sea.theta_j0)
                         for d, m, e, z in zip(self._drives[finger], motor, qe, zero,
                                               strict=True)])

    def _tangential(self, f: str, fi, qf: np.ndarray, c: GraspContact,
                    T_distal: np.ndarray | None = None) -> np.ndarray:
        """K_t (I − n nᵀ)(p_c* − p̂_c) [N]: the contact point held across its normal.

        ``T_distal``: the distal frame in the base frame at ``qf``, if the caller has it.
        """
        T = fi.T_hand_base @ (fi.pose(qf, f"{f}_distal") if T_distal is None else T_distal)
        p = T[:3, :3] @ self._offset[f] + T[:3, 3]  # the contact point at the estimate
        d = c.point - p
        return self.K_t * (d - (c.normal @ d) * c.normal)

    def _readings(self, meas: Any) -> dict[str, tuple]:
        out = {}
        for field in ("motor", "exo") + (("object_force",) if self.force_sensor else ()):
            value = getattr(meas, field, None)
            if not isinstance(value, dict):
                raise InvalidInputError(f"meas must have a '{field}' reading: a dict of finger "
                                        f"name to values, got {type(value).__name__}")
        for f in self.contacts:
            n = self._n[f]
            if f not in meas.motor or f not in meas.exo:
                raise InvalidInputError(f"meas has no motor or exo reading for finger {f!r}")
            motor = _reading(meas.motor[f], n, "meas.motor", f, "rad", MAX_READING, _RANGE)
            qe = _reading(meas.exo[f], n, "meas.exo", f, "rad", MAX_READING, _RANGE)
            force = None
            if self.force_sensor:
                if f not in meas.object_force:
                    raise InvalidInputError(f"meas.object_force has no reading for finger {f!r}")
                force = _reading(meas.object_force[f], 3, "meas.object_force", f, "N",
                                 MAX_READING, _RANGE)
            out[f] = (qe, motor, force)
        return out

    def _forces(self, forces: dict | None) -> dict[str, np.ndarray]:
        if forces is None:
            return {f: c.force for f, c in self.contacts.items()}
        if not isinstance(forces, dict):
            raise InvalidInputError(f"forces must be a dict of finger name to force [N], got "
                                    f"{type(forces).__name__}")
        for f in forces:
            check_name(f, self.contacts, "finger in forces")
        out = {}
        for f, c in self.contacts.items():
            out[f] = c.force if f not in forces else _reading(forces[f], 3, "forces", f, "N",
                                                               MAX_FORCE, _FORCE_RANGE)
        return out


# The exo-links-only model of each HandExo in use (dropped with it). A HandExo does not change
# after it is built (its hand and modules are exposed as copies).
_EXO_LINKS_MODELS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


class ExoLinksWeight:
    """The exo links' weight on each module's actuated exo joints [N·m], by virtual work.

    τ_e = Sᵀ g_exo(q): g_exo the generalized gravity (Pinocchio) of the worn hand's tree
    (:func:`~exohand.exo.urdf.worn_hand_urdf`) with only the exo links' masses kept, at the
    tree configuration the module's closed forms give (:meth:`urdf_configuration
    <exohand.exo.modules.ExoModule.urdf_configuration>`: finger, exo and passive joints), and
    S = ∂q/∂θ_e by central differences of those closed forms (step :data:`STEP`; one
    closed-form pass per exo vector, :meth:`~exohand.exo.modules.ExoModule.urdf_values`). A
    finger's torques depend on its own chain only (a tree: the other fingers hang from the
    palm), so each finger is evaluated alone. One evaluation costs ≈ 0.25 ms (the closed
    forms on 2n + 1 exo vectors), so it is recomputed only when the exo
    angles moved more than :data:`REUSE` since the last time: the torque moved ≤ 0.06 mN·m
    over 0.01 rad (60 random steps about a grasp posture, of a 5-7 mN·m weight).

    Parameters
    ----------
    hand_exo : HandExo
        An exohand hand (with a URDF) and its modules.
    gravity : array_like, shape (3,)
        Gravity in the hand frame [m/s²].
    fingers : tuple of str
        The fingers evaluated.
    """

    STEP = 1e-6  # [rad] central-difference step of S
    REUSE = 0.01  # [rad] largest exo-angle change before the torque is recomputed

    def __init__(self, hand_exo: HandExo, gravity, fingers: tuple[str, ...]):
        import re

        from ..exo.urdf import worn_hand_urdf

        instance(hand_exo, HandExo, "hand_exo", "an exohand.HandExo")
        g = as_vector(gravity, 3, "gravity", "m/s²")
        if float(np.max(np.abs(g))) > MAX_GRAVITY or float(np.linalg.norm(g)) > MAX_GRAVITY:
            raise InvalidInputError(f"gravity must be at most {MAX_GRAVITY:g} m/s², got "
                                    f"{g.tolist()}")
        if isinstance(fingers, str) or not isinstance(fingers, (tuple, list)) or not fingers:
            raise InvalidInputError(f"fingers must be a tuple of finger names, got {fingers!r}")
        for f in fingers:
            check_name(f, hand_exo.finger_names, "finger")

        model = _EXO_LINKS_MODELS.get(hand_exo)
        if model is None:  # ≈ 0.3 s (the worn URDF written and parsed): once per HandExo
            def keep_exo(match) -> str:
                name, body = match.group(1), match.group(2)
                if "_exo_" not in name:  # a hand link: its mass and inertia zero
                    body = re.sub(r'<mass value="[^"]+"\s*/>', '<mass value="0.0"/>', body)
                    body = re.sub(r"<inertia [^>]*/>", '<inertia ixx="0" ixy="0" ixz="0" '
                                  'iyy="0" iyz="0" izz="0"/>', body)
                return f'<link name="{name}">{body}</link>'

            text = re.sub(r'<link name="([^"]+)">(.*?)</link>', keep_exo,
                          worn_hand_urdf(hand_exo), flags=re.S)
            model = _EXO_LINKS_MODELS[hand_exo] = pin.buildModelFromXML(text)
        self.model = pin.Model(model)  # a copy: its own gravity
        self.model.gravity = pin.Motion(g, np.zeros(3))
        self.data = self.model.createData()
        self._modules = {f: hand_exo.modules[f] for f in fingers}
        self._last: dict[str, tuple[list, np.ndarray]] = {}
        self._cols: dict[str, np.ndarray] = {}

    def clear(self) -> None:
        """Forget the kept torques (the next call of each finger computes afresh)."""
        self._last.clear()

    def torques(self, finger: str, qe: np.ndarray) -> np.ndarray:
        """The exo links' weight on ``finger``'s exo joints at exo angles ``qe`` [N·m]."""
        module = self._modules[check_name(finger, self._modules, "finger")]
        qe = as_vector(qe, len(module.joint_names), "qe", "rad")
        ql = qe.tolist()
        last = self._last.get(finger)
        if last is not None and max(abs(a - b) for a, b in zip(ql, last[0], strict=True)
                                    ) <= self.REUSE:
            return last[1].copy()
        model = self.model
        n, h = len(ql), self.STEP
        cols = self._cols.get(finger)
        if cols is None:  # where each of the module's URDF joints sits in the model's q
            cols = self._cols[finger] = np.array(
                [model.idx_qs[model.getJointId(name)] for name in module.urdf_joint_names])
        # the closed forms on 2n + 1 exo vectors, one at a time in plain floats (≈ 20 µs
        # each, ≈ 170 µs in all: numpy's batch path took 420-450 µs on these nine rows)
        rows = [module.urdf_values(qe)]
        for sign in (1.0, -1.0):
            for i in range(n):
                shifted = list(ql)
                shifted[i] += sign * h
                rows.append(module.urdf_values(shifted))
        V = np.array(rows)
        q0 = pin.neutral(model)
        q0[cols] = V[0]
        S = np.zeros((model.nq, n))
        S[cols] = (V[1:n + 1] - V[n + 1:]).T / (2.0 * h)
        tau = S.T @ pin.computeGeneralizedGravity(model, self.data, q0)
        self._last[finger] = (ql, tau)
        return tau.copy()


_RANGE = "{name} must lie within ±{bound:g}, got {values}"  # a reading past its range
_FORCE_RANGE = "{name} must be within ±{bound:g} N, got {values}"  # a force asked of a pad


def _reading(v, n: int, field: str, finger: str, unit: str, bound: float,
             message: str) -> np.ndarray:
    """``v`` as a float vector of shape (n,) within ±``bound``, or a typed error naming it.

    The usual case (a float64 array of in-range values) is one pass over plain floats and
    returns ``v`` itself, as ``as_vector`` does; anything else (NaN, a list, a wrong shape, a
    value out of range) takes ``as_vector``'s checks, then the range's (``message``).
    """
    if type(v) is np.ndarray and v.dtype == np.float64 and v.shape == (n,) and all(
            -bound <= x <= bound for x in v.tolist()):
        return v
    name = f"{field}[{finger!r}]"
    a = as_vector(v, n, name, unit)
    if float(np.max(np.abs(a))) > bound:
        raise InvalidInputError(message.format(name=name, bound=bound, values=a.tolist()))
    return np.asarray(a, dtype=float)


def _contact(c, finger: str) -> GraspContact:
    if not isinstance(c, GraspContact):
        raise InvalidInputError(f"contacts[{finger!r}] must be a GraspContact, got {c!r}")
    point = as_vector(c.point, 3, f"contacts[{finger!r}].point", "m")
    normal = as_vector(c.normal, 3, f"contacts[{finger!r}].normal")
    force = as_vector(c.force, 3, f"contacts[{finger!r}].force", "N")
    # a component past 2 is no unit vector (and |n| of 1e308-sized input would overflow)
    n = float(np.linalg.norm(normal)) if float(np.max(np.abs(normal))) <= 2.0 else math.inf
    if abs(n - 1.0) > 1e-6:
        raise InvalidInputError(f"contacts[{finger!r}].normal must be a unit vector, got "
                                f"|n| = {n:.6g}")
    if float(np.max(np.abs(point))) > 1.0 or float(np.max(np.abs(force))) > MAX_FORCE:
        raise InvalidInputError(f"contacts[{finger!r}]: point within 1 m and force within "
                                f"±{MAX_FORCE:g} N, got {point.tolist()} m, {force.tolist()} N")
    return GraspContact(point.copy(), normal.copy(), force.copy())
