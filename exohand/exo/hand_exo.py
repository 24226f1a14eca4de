"""The hand wearing the exoskeleton: a module on each of index, middle and thumb (``HandExo``).

Hand-level maps over all fingers at once — exo angles ↔ finger angles, the block interaction
Jacobian, torques — and the force chain from fingertip forces in the hand frame down to what
the motors are told, and back from sensor readings::

    f (hand frame) --Rᵀ-->  f (finger base)  --J_fᵀ-->  τ_f  --J_feᵀ-->  τ_exo
                   --SEA (Eq. 7) + backlash branch-->  spring deflection, motor angle

    motor, exo readings --SEA-->  τ_exo  --J_fe⁻ᵀ-->  τ on the driven joints
                        --(J_f C)ᵀ† (Eq. 3)-->  f (finger base)  --R-->  f (hand frame)

C (``module.coupling``) maps the module's driven coordinates to the finger's joints: the
identity for a fully actuated finger; for the thumb it leaves out the braced MCP ab/ad, whose
torque the brace carries; in the Maestro-as-built mode it holds the finger ab/ad (the human
supplies its torque) and couples the DIP to the PIP, so only the force in the finger's
flexion plane is determined by the two exo torques. Exo joints the modules drive are all
actuated; their limits are the torque ranges of :mod:`exohand.exo.drives`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import NamedTuple

import numpy as np

from .._validate import as_bool, as_float, as_vector, check_name, instance
from ..errors import ActuatorLimitError, InvalidInputError
from ..hand.finger import DEFAULT_MAX_CONDITION
from ..hand.hand import Hand
from ..hand.sites import POINTS, point_of
from .drives import BRANCHES, JointDrive, MotorCommand, maestro_drives
from .modules import BuiltFingerExo, ExoModule, FingerExo, maestro_module
from .statics import driven_force

__all__ = ["MODES", "FingerCommand", "HandExo"]

MODES = ("full", "built")


class FingerCommand(NamedTuple):
    """One finger's fingertip force carried down to its motors.

    Attributes
    ----------
    qf : ndarray, shape (n,)
        Finger joint angles [rad].
    qe : ndarray, shape (m,)
        Exo joint angles [rad].
    force : ndarray, shape (3,)
        Fingertip (or pad) force on the environment, hand frame [N].
    tau_finger : ndarray, shape (n,)
        Finger joint torques J_fᵀ f [N·m].
    tau_held : dict of str to float
        Torques at finger joints the exo does not drive, supplied by the human or the brace
        [N·m].
    tau_exo : ndarray, shape (m,)
        Exo joint torques J_feᵀ τ_f [N·m].
    drives : tuple of MotorCommand
        Per exo joint: torque, spring deflection, motor angle, saturation and torque margin.
    saturated : tuple of str
        Exo joints whose motor command lies past the motor's limits (never clipped).
    """

    qf: np.ndarray
    qe: np.ndarray
    force: np.ndarray
    tau_finger: np.ndarray
    tau_held: dict[str, float]
    tau_exo: np.ndarray
    drives: tuple[MotorCommand, ...]
    saturated: tuple[str, ...]

    @property
    def motor(self) -> np.ndarray:
        """Motor angle commands [rad], one per exo joint."""
        return np.array([d.motor for d in self.drives])

    @property
    def deflection(self) -> np.ndarray:
        """SEA spring deflections [m], one per exo joint."""
        return np.array([d.deflection for d in self.drives])


class HandExo:
    """A hand with an exo module on each of its fingers, in the hand frame.

    Parameters
    ----------
    hand : Hand
        The hand.
    modules : dict of str to module
        Finger name → module (:class:`~exohand.exo.ExoModule`, or
        :class:`~exohand.exo.BuiltFingerExo` in the as-built mode).
    mode : str
        ``"full"`` or ``"built"``.
    drives : dict of str to tuple of JointDrive, optional
        The SEA drives of each module's exo joints (default
        :func:`exohand.exo.drives.maestro_drives`).
    """

    def __init__(self, hand: Hand, modules: dict, *, mode: str = "full",
                 drives: dict[str, tuple[JointDrive, ...]] | None = None):
        if not isinstance(hand, Hand):
            raise InvalidInputError(f"hand must be an exohand.Hand, got {hand!r}")
        self._hand = hand
        self._mode = check_name(mode, MODES, "mode")
        if not isinstance(modules, dict) or not modules:
            raise InvalidInputError("a HandExo needs a dict of finger name to module")
        for name, m in modules.items():
            check_name(name, hand.finger_names, "finger")
            kinds = (ExoModule,) if mode == "full" or hand.finger(name).nq == 5 else (
                BuiltFingerExo,)
            if not isinstance(m, kinds):
                raise InvalidInputError(
                    f"modules[{name!r}] must be a {' or '.join(k.__name__ for k in kinds)} in "
                    f"mode {mode!r}, got {m!r}")
            if m.finger.name != name:  # a module fitted to another finger drives nothing here
                raise InvalidInputError(
                    f"modules[{name!r}] is the module of finger '{m.finger.name}', not "
                    f"'{name}'")
            if m.finger.nq != hand.finger(name).nq or m.finger.joint_names != tuple(
                    j for j in hand.finger(name).joint_names if j not in m.finger.held):
                raise InvalidInputError(
                    f"modules[{name!r}] is built on a finger with joints "
                    f"{m.finger.joint_names}, not the hand's {hand.finger(name).joint_names}")
        self._modules = dict(modules)
        if drives is not None and not isinstance(drives, dict):
            raise InvalidInputError(
                f"drives must be a dict of finger name to drives, got {drives!r}")
        self._drives = {}
        for name, m in self._modules.items():
            given = None if drives is None else drives.get(name)
            if given is None:
                self._drives[name] = maestro_drives(m)
                continue
            if (not isinstance(given, (tuple, list))
                    or not all(isinstance(d, JointDrive) for d in given)
                    or tuple(d.joint for d in given) != tuple(m.joint_names)):
                raise InvalidInputError(
                    f"drives[{name!r}] must be JointDrives for {m.joint_names}, got {given!r}")
            self._drives[name] = tuple(given)

    @classmethod
    def maestro(cls, hand: Hand, *, mode: str = "full", brace: float = 0.0,
                abad: float = 0.0, dip_coupling: float = 0.67) -> HandExo:
        """The Maestro-style exoskeleton on ``hand``: index, middle and thumb modules.

        Parameters
        ----------
        hand : Hand
            The hand (its index, middle and thumb get the fitted default modules).
        mode : str
            ``"full"`` (default): every exo joint actuated — 4 per finger, 4 on the thumb.
            ``"built"``: the Maestro as built — index and middle ``actuated=("mcp", "pip")``
            with the finger ab/ad held at ``abad`` and θ_dip = dip_coupling·θ_pip; the thumb's
            four joints actuated.
        brace : float
            The thumb module's braced MCP ab/ad [rad].
        abad, dip_coupling : float
            As-built mode: held finger ab/ad [rad] and DIP coupling [-].
        """
        instance(hand, Hand, "hand", "an exohand.Hand")
        check_name(mode, MODES, "mode")
        brace = as_float(brace, "brace", "rad")
        abad = as_float(abad, "abad", "rad")
        dip_coupling = as_float(dip_coupling, "dip_coupling")
        modules = {}
        for name in hand.finger_names:
            finger = hand.finger(name)
            if finger.nq == 5:
                modules[name] = maestro_module(finger, brace=brace)
            elif mode == "full":
                modules[name] = maestro_module(finger)
            else:
                modules[name] = FingerExo.maestro(
                    finger, actuated=("mcp", "pip"), abad=abad,
                    dip_coupling=dip_coupling).hand_module()
        return cls(hand, modules, mode=mode)

    # ------------------------------------------------------------------ properties
    @property
    def hand(self) -> Hand:
        """The hand."""
        return self._hand

    @property
    def mode(self) -> str:
        """``"full"`` or ``"built"``."""
        return self._mode

    @property
    def modules(self) -> dict:
        """Finger name → module (a copy of the mapping)."""
        return dict(self._modules)

    @property
    def drives(self) -> dict[str, tuple[JointDrive, ...]]:
        """Finger name → the SEA drives of its exo joints, in exo order."""
        return dict(self._drives)

    @property
    def finger_names(self) -> tuple[str, ...]:
        """Fingers that wear a module."""
        return tuple(self._modules)

    @property
    def exo_joint_names(self) -> tuple[str, ...]:
        """Every actuated exo joint, finger by finger (the columns of :meth:`jacobian`)."""
        return tuple(j for m in self._modules.values() for j in m.joint_names)

    @property
    def finger_joint_names(self) -> tuple[str, ...]:
        """Every finger joint, finger by finger (the rows of :meth:`jacobian`)."""
        return tuple(j for m in self._modules.values() for j in m.finger_joint_names)

    def check_worn_by(self, hand: Hand) -> None:
        """Refuse a hand that does not wear this exo (another side, size or finger shape).

        The exo's hand and ``hand`` must have the same side and fingers, and each finger the
        same base pose in the hand frame and the same segment lengths (to 1e-9 m): an exo
        fitted to one hand's fingers says nothing about another's.

        Raises
        ------
        InvalidInputError
            Naming the first difference.
        """
        worn = self._hand
        instance(hand, Hand, "hand", "an exohand.Hand")
        if worn.side != hand.side or set(worn.finger_names) != set(hand.finger_names):
            raise InvalidInputError(
                f"hand_exo must be worn by the hand given (its hand is a {worn.side} hand of "
                f"{', '.join(worn.finger_names)}, hand a {hand.side} one of "
                f"{', '.join(hand.finger_names)})")
        for f in hand.finger_names:
            a, b = worn.finger(f), hand.finger(f)
            if not (np.allclose(a.T_hand_base, b.T_hand_base, rtol=0.0, atol=1e-9)
                    and np.allclose(a.segment_lengths, b.segment_lengths, rtol=0.0,
                                    atol=1e-9)):
                raise InvalidInputError(
                    f"hand_exo must be worn by the hand given: its {f} finger is not hand's "
                    f"(base pose or segment lengths differ; build it with "
                    f"HandExo.maestro(hand))")

    def __repr__(self) -> str:
        parts = ", ".join(f"{n}: {len(m.joint_names)} exo joints" for n, m in
                          self._modules.items())
        return f"HandExo(side={self._hand.side!r}, mode={self._mode!r}, {parts})"

    # ------------------------------------------------------------------ maps
    def exo_angles(self, qf: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Exo angles of every finger in ``qf`` (finger name → finger angles) [rad]."""
        _check_dict(qf, "qf")
        return {name: self._module(name).exo_angles(q) for name, q in qf.items()}

    def finger_angles(self, qe: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Finger angles of every finger in ``qe`` (finger name → exo angles) [rad]."""
        _check_dict(qe, "qe")
        return {name: self._module(name).finger_angles(q) for name, q in qe.items()}

    def jacobian(self, qe: dict[str, np.ndarray]) -> np.ndarray:
        """The block interaction Jacobian ∂θ_f/∂θ_exo of the fingers in ``qe``.

        Blocks on the diagonal in the order of ``qe`` (that of :attr:`exo_joint_names` when
        ``qe`` names every module in :attr:`modules` order); shape (Σ n_finger, Σ n_exo).
        """
        _check_dict(qe, "qe")
        blocks = [self._module(name).jacobian(as_vector(q, len(self._module(name).joint_names),
                                                        f"qe[{name!r}]", "rad"))
                  for name, q in qe.items()]
        J = np.zeros((sum(b.shape[0] for b in blocks), sum(b.shape[1] for b in blocks)))
        r = c = 0
        for b in blocks:
            J[r:r + b.shape[0], c:c + b.shape[1]] = b
            r, c = r + b.shape[0], c + b.shape[1]
        return J

    def finger_torques(self, qe: dict[str, np.ndarray],
                       tau_exo: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Finger joint torques from exo torques, Eq. 6 per finger [N·m]."""
        _same_keys(qe, tau_exo, "tau_exo")
        return {n: self._module(n).finger_torques(q, tau_exo[n]) for n, q in qe.items()}

    def exo_torques(self, qe: dict[str, np.ndarray],
                    tau_f: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Exo joint torques Jᵀ τ_f per finger [N·m]."""
        _same_keys(qe, tau_f, "tau_f")
        return {n: self._module(n).exo_torques(q, tau_f[n]) for n, q in qe.items()}

    # ------------------------------------------------------------------ force chain
    def forces_to_motors(self, qf: dict[str, np.ndarray], forces: dict[str, np.ndarray], *,
                         point: str | Mapping[str, str] = "tip", branch: str = "up",
                         strict: bool = False) -> dict[str, FingerCommand]:
        """Fingertip forces (hand frame) → finger torques → exo torques → SEA → motors.

        Parameters
        ----------
        qf : dict of str to array_like
            Finger angles of each finger [rad] (every joint, ``hand.urdf`` order).
        forces : dict of str to array_like, shape (3,)
            Force each fingertip (or pad) exerts on the environment, in the hand frame [N].
        point : str or dict of str to str
            A contact site (:data:`exohand.hand.sites.POINTS`): where the force acts;
            or one per finger.
        branch : str
            Backlash branch the motors approach from: ``"up"`` (tension rising) or ``"down"``.
        strict : bool
            Raise :class:`ActuatorLimitError` when a motor command lies past its limits;
            otherwise report it in :attr:`FingerCommand.saturated` (never clipped).

        Returns
        -------
        dict of str to FingerCommand
        """
        _same_keys(qf, forces, "forces")
        check_name(branch, BRANCHES, "backlash branch")
        strict = as_bool(strict, "strict")
        out = {}
        for name, q in qf.items():
            module, finger = self._module(name), self._hand.finger(name)
            site = check_name(point_of(point, name), POINTS, "point")
            qv = as_vector(q, finger.nq, f"qf[{name!r}]", "rad")
            finger.check_limits(qv)  # JointLimitError: no force chain off the finger's range
            f_hand = as_vector(forces[name], 3, f"forces[{name!r}]", "N")
            R = finger.T_hand_base[:3, :3]
            tau_f = finger.jacobian(qv, point=site).T @ (R.T @ f_hand)
            qe, J = module.exo_angles_and_jacobian(qv)
            tau_exo = J.T @ tau_f  # virtual power: τ_exo = J_feᵀ τ_f
            commands = tuple(d.command(float(t), float(e), branch=branch)
                             for d, t, e in zip(self._drives[name], tau_exo, qe, strict=True))
            saturated = tuple(d.joint for d, c in zip(self._drives[name], commands, strict=True)
                              if c.saturated)
            if strict and saturated:
                worst = min(zip(commands, self._drives[name], strict=True),
                            key=lambda cd: cd[0].margin)
                c, d = worst
                lo, hi = d.torque_range(qe[module.joint_names.index(d.joint)], branch=branch)
                raise ActuatorLimitError(
                    f"{d.joint}: the requested torque {c.torque:.6g} N·m needs motor angle "
                    f"{c.motor:.6g} rad, past the motor's limits [{d.motor_limits[0]:.6g}, "
                    f"{d.motor_limits[1]:.6g}] rad (deliverable here: [{lo:.6g}, {hi:.6g}] N·m)")
            held = _held_torques(module, tau_f, qe, tau_exo)
            out[name] = FingerCommand(qv.copy(), qe, f_hand.copy(), tau_f, held, tau_exo,
                                      commands, saturated)
        return out

    def motors_to_forces(self, qe: dict[str, np.ndarray], motors: dict[str, np.ndarray], *,
                         point: str | Mapping[str, str] = "tip", branch: str = "up",
                         max_condition: float = DEFAULT_MAX_CONDITION) -> dict[str, np.ndarray]:
        """Motor and exo joint readings → exo torques → finger torques → fingertip forces.

        The SEA's spring law on the given backlash branch gives each exo torque; the
        module's driven block of the interaction Jacobian maps them to finger torques; Eq. 3
        over the driven coordinates (``(J_f C)ᵀ`` pseudo-inverse) gives the force, in the hand
        frame. In the as-built mode this is the force in the finger's flexion plane (so a
        side contact's normal force, along the flexion axis, is not read).

        Raises
        ------
        SingularityError
            If the fingertip Jacobian over the driven coordinates has a condition number above
            ``max_condition`` (the message names the finger).
        """
        _same_keys(qe, motors, "motors")
        check_name(branch, BRANCHES, "backlash branch")
        tau_exo = {}
        for name, e in qe.items():
            module = self._module(name)
            ev = as_vector(e, len(module.joint_names), f"qe[{name!r}]", "rad")
            mv = as_vector(motors[name], len(module.joint_names), f"motors[{name!r}]", "rad")
            tau_exo[name] = np.array([d.torque(float(m), float(x), branch=branch)
                                      for d, m, x in zip(self._drives[name], mv, ev,
                                                         strict=True)])
        return self.exo_torques_to_forces(qe, tau_exo, point=point,
                                          max_condition=max_condition)

    def exo_torques_to_forces(self, qe: dict[str, np.ndarray],
                              tau_exo: dict[str, np.ndarray], *,
                              point: str | Mapping[str, str] = "tip",
                              max_condition: float = DEFAULT_MAX_CONDITION,
                              ) -> dict[str, np.ndarray]:
        """Exo torques → fingertip forces in the hand frame (the upper half of the chain)."""
        _same_keys(qe, tau_exo, "tau_exo")
        out = {}
        for name, e in qe.items():
            module, finger = self._module(name), self._hand.finger(name)
            ev = as_vector(e, len(module.joint_names), f"qe[{name!r}]", "rad")
            tv = as_vector(tau_exo[name], len(module.joint_names), f"tau_exo[{name!r}]", "N·m")
            out[name] = self._force_from_exo_torques(name, module, finger, ev, tv,
                                                     point_of(point, name), max_condition)
        return out

    def _force_from_exo_torques(self, name, module, finger, qe, tau_exo, point, max_condition):
        qf = module.finger_angles(qe)
        # Eq. 6 with the interaction Jacobian's condition check (SingularityError near toggle)
        tau_driven = module.finger_torques(qe, tau_exo)[list(module.driven)]
        f_base, _ = driven_force(module, qf, tau_driven, point=point,
                                 max_condition=max_condition)
        return finger.T_hand_base[:3, :3] @ f_base

    def _module(self, name: str):
        return self._modules[check_name(name, self._modules, "finger")]


def _held_torques(module, tau_f: np.ndarray, qe: np.ndarray,
                  tau_exo: np.ndarray) -> dict[str, float]:
    """Torques the held finger joints need beyond what the exo applies there [N·m].

    The thumb's brace carries its joint's whole torque; in the as-built mode the exo's MCP
    drive also pushes on a held ab/ad away from 0 (:meth:`BuiltFingerExo.applied_map`), and
    the rest is the human's.
    """
    names = module.finger_joint_names
    applied = (module.applied_map(qe) @ tau_exo if hasattr(module, "applied_map")
               else np.zeros(len(names)))
    return {j: float(tau_f[names.index(j)] - applied[names.index(j)]) for j in module.held}


def _check_dict(d, what: str) -> None:
    if not isinstance(d, dict):
        raise InvalidInputError(f"{what} must be a dict of finger name to angles, got {d!r}")
    _names(d, what)


def _names(d: dict, what: str) -> None:
    bad = [k for k in d if not isinstance(k, str)]
    if bad:
        raise InvalidInputError(f"{what} must be keyed by finger name (a string), got the key "
                                f"{bad[0]!r}")


def _same_keys(a: dict, b: dict, what: str) -> None:
    if not isinstance(a, dict) or not isinstance(b, dict):
        raise InvalidInputError(f"finger values and {what} must be dicts keyed by finger name")
    _names(a, "the finger values")
    _names(b, what)
    if set(a) != set(b):
        raise InvalidInputError(
            f"{what} must have the fingers of the angles ({', '.join(a)}), got {', '.join(b)}")
