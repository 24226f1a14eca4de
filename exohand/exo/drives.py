"""The actuation of each exo joint: SEA constants, rest angle, torque range, motor commands.

Each actuated exo joint is driven by a remote motor through a Bowden cable and the two SEA
springs (seed Eq. 7, :class:`~exohand.exo.transmission.SEA`), with the cable's slack (Eq. 8)
between motor and springs. In the quasi-static chain the slack is a branch offset: with the
motor last moving up (tension rising) the springs see θ_m − c_r, moving down θ_m − c_l. So
for a desired joint torque τ at joint angle θ_j, with the branch given explicitly::

    spring deflection   x = τ / (2 k r_j)                       [m, each spring]
    motor command       θ_m = SEA.motor_angle(τ, θ_j) + c_branch [rad]

and back, from a motor reading and a joint reading: τ = SEA.torque(θ_m − c_branch, θ_j).

Actuator limits are stated as the torque range a joint can deliver: the spring law at the
motor's limits (−30°…+36° at the gearbox output, REFERENCE §3). The rest angle θ_j0 — the joint
angle at which the springs are relaxed with the motor at zero — is a mounting choice: it is put
where the zero-torque motor angle (θ_j − θ_j0)/α stays centred in the motor range over the
module's ROM (read absolutely, a zero rest angle would leave the PIP motor past its stop in
flexed postures). :func:`maestro_drives` does this for any module.

Sources: [R] REFERENCE §3 (the Maestro group's code: index MCP and PIP springs and pulleys,
motor range, backlash offsets), [E] our estimates for the joints it gives no numbers for.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .._validate import MAX_EFFORT, as_float, as_vector, check_name, instance, ordered_pair
from ..errors import InvalidInputError
from .drive_specs import MOTOR_LIMITS, R_M, SPECS
from .drive_specs import reach as _reach
from .modules import BuiltFingerExo, ExoModule, ReducedFingerExo
from .rom import exo_range, rom_coverage
from .transmission import SEA

_MODULES = (ExoModule, BuiltFingerExo, ReducedFingerExo)
_MODULE_TYPES = "an exo module (ExoModule, BuiltFingerExo or ReducedFingerExo)"
_MAX_ANGLE = 1e3  # [rad] a joint or motor angle: far past any turn, below any overflow

__all__ = ["BRANCHES", "MOTOR_LIMITS", "JointDrive", "MotorCommand", "maestro_drives", "reach",
           "reach_coverage"]

BRANCHES = ("up", "down")



class MotorCommand(NamedTuple):
    """One joint's torque carried down to its motor (or a reading carried up).

    Attributes
    ----------
    torque : float
        Joint torque [N·m].
    deflection : float
        Compression of each SEA spring [m] (signed: positive for positive torque).
    motor : float
        Motor angle at the gearbox output [rad].
    saturated : bool
        Whether ``motor`` lies outside the motor's limits (it is never clipped here).
    margin : float
        Distance of the torque from the nearer end of the deliverable range [N·m] (negative
        when saturated).
    """

    torque: float
    deflection: float
    motor: float
    saturated: bool
    margin: float


@dataclass(frozen=True)
class JointDrive:
    """The SEA drive of one exo joint.

    Parameters
    ----------
    joint : str
        Exo joint name.
    sea : SEA
        Springs, pulleys and rest angle θ_j0.
    backlash : tuple of float
        (c_r > 0, c_l < 0) motor-side offsets of the cable's slack [rad].
    motor_limits : tuple of float
        Motor range at the gearbox output [rad].
    source : str
        Where the numbers come from ([R] or [E]).
    """

    joint: str
    sea: SEA
    backlash: tuple[float, float]
    motor_limits: tuple[float, float] = MOTOR_LIMITS
    source: str = ""

    def __post_init__(self):
        if not isinstance(self.joint, str) or not self.joint:
            raise InvalidInputError(f"JointDrive.joint must be an exo joint name, got "
                                    f"{self.joint!r}")
        instance(self.sea, SEA, "JointDrive.sea", "an exohand.SEA")
        c_r, c_l = (float(v) for v in as_vector(self.backlash, 2, f"{self.joint}: backlash",
                                                 "rad"))
        lo, hi = ordered_pair(self.motor_limits, f"{self.joint}: motor_limits", "rad")
        if not (math.isfinite(c_r) and math.isfinite(c_l) and c_l <= 0.0 <= c_r):
            raise InvalidInputError(
                f"{self.joint}: backlash needs c_l <= 0 <= c_r [rad], got {self.backlash!r}")
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise InvalidInputError(
                f"{self.joint}: motor_limits must be ordered finite angles [rad], got "
                f"{self.motor_limits!r}")

    def _offset(self, branch: str) -> float:
        if not isinstance(branch, str) or branch not in BRANCHES:
            raise InvalidInputError(
                f"unknown backlash branch {branch!r}; expected one of: up, down")
        return self.backlash[0] if branch == "up" else self.backlash[1]

    def torque_range(self, theta_j, *, branch: str = "up") -> tuple:
        """Torques [N·m] the drive delivers at joint angle ``theta_j``, motor at its limits."""
        c = self._offset(branch)
        if not isinstance(theta_j, np.ndarray):  # arrays: the SEA's own checks
            theta_j = as_float(theta_j, "theta_j", "rad", lo=-_MAX_ANGLE, hi=_MAX_ANGLE)
        lo, hi = self.motor_limits
        return self.sea.torque(lo - c, theta_j), self.sea.torque(hi - c, theta_j)

    def command(self, tau: float, theta_j: float, *, branch: str = "up") -> MotorCommand:
        """Motor angle that makes the springs carry ``tau`` at ``theta_j`` (never clipped)."""
        tau = as_float(tau, "tau", "N·m", lo=-MAX_EFFORT, hi=MAX_EFFORT)
        theta_j = as_float(theta_j, "theta_j", "rad", lo=-_MAX_ANGLE, hi=_MAX_ANGLE)
        motor = float(self.sea.motor_angle(tau, theta_j)) + self._offset(branch)
        t_lo, t_hi = self.torque_range(theta_j, branch=branch)
        margin = float(min(tau - t_lo, t_hi - tau))
        lo, hi = self.motor_limits
        return MotorCommand(float(tau), self.deflection(tau), motor,
                            not lo <= motor <= hi, margin)

    def torque(self, motor: float, theta_j: float, *, branch: str = "up") -> float:
        """Spring torque [N·m] from a motor and a joint reading on a known backlash branch."""
        motor = as_float(motor, "motor", "rad", lo=-_MAX_ANGLE, hi=_MAX_ANGLE)
        theta_j = as_float(theta_j, "theta_j", "rad", lo=-_MAX_ANGLE, hi=_MAX_ANGLE)
        return float(self.sea.torque(motor - self._offset(branch), theta_j))

    def deflection(self, tau: float) -> float:
        """Compression of each spring [m] that carries joint torque ``tau``: τ / (2 k r_j)."""
        tau = as_float(tau, "tau", "N·m", lo=-MAX_EFFORT, hi=MAX_EFFORT)
        return tau / (2.0 * self.sea.k * self.sea.r_j)




def reach_coverage(module, drives: tuple[JointDrive, ...] | None = None) -> float:
    """Fraction of the module's covered ROM where every motor reaches at zero torque.

    At each covered posture of :func:`exohand.exo.rom.default_grid`, the zero-torque motor angle
    (θ_exo − θ_j0)/α of every drive must lie inside its limits.
    """
    instance(module, _MODULES, "module", _MODULE_TYPES)
    full = getattr(module, "reduced", None)
    full = module if full is None else full.full
    if drives is None:
        drives = maestro_drives(module)
    elif not isinstance(drives, (tuple, list)) or not all(isinstance(d, JointDrive)
                                                           for d in drives):
        raise InvalidInputError(f"drives must be a tuple of JointDrive, got {drives!r}")
    for d in drives:
        check_name(d.joint, full.joint_names, "exo joint")
    report = rom_coverage(full)
    qe = full.exo_angles(report.grid[report.covered])
    ok = np.ones(qe.shape[0], dtype=bool)
    for d in drives:
        m = (qe[:, full.joint_names.index(d.joint)] - d.sea.theta_j0) / d.sea.alpha
        ok &= (m >= d.motor_limits[0]) & (m <= d.motor_limits[1])
    return float(ok.mean())


def maestro_drives(module, *, rest: dict[str, float] | None = None) -> tuple[JointDrive, ...]:
    """The drives of a module's exo joints (in exo order), rest angles centred on its ROM.

    Parameters
    ----------
    module : ExoModule or BuiltFingerExo
        The module (its ``joint_names`` are the driven exo joints).
    rest : dict of str to float, optional
        Rest angles θ_j0 [rad] by exo joint, overriding the centred choice.

    Returns
    -------
    tuple of JointDrive
    """
    instance(module, _MODULES, "module", _MODULE_TYPES)
    finger = module.finger.name
    if rest is not None and not isinstance(rest, dict):
        raise InvalidInputError(f"rest must be a dict of exo joint name to angle, got {rest!r}")
    rest = {check_name(j, module.joint_names, "exo joint"):
            as_float(v, f"rest[{j!r}]", "rad", lo=-_MAX_ANGLE, hi=_MAX_ANGLE)
            for j, v in (rest or {}).items()}
    ranges = exo_range(module)
    lo_m, hi_m = MOTOR_LIMITS
    drives = []
    for joint in module.joint_names:
        kind = joint.removeprefix(f"{finger}_exo_")
        key = (finger, kind)
        if key not in SPECS:
            raise InvalidInputError(f"no drive data for exo joint {joint!r}")
        k, r_j, c, source = SPECS[key]
        alpha = R_M / r_j
        if joint in rest:
            theta0 = float(rest[joint])
        else:  # the zero-torque motor angle centred in the motor range over the ROM
            e_lo, e_hi = ranges[joint]
            theta0 = 0.5 * (e_lo + e_hi) - alpha * 0.5 * (lo_m + hi_m)
        drives.append(JointDrive(joint, SEA(k=k, r_j=r_j, r_m=R_M, theta_j0=theta0),
                                 (c, -c), MOTOR_LIMITS, source))
    return tuple(drives)


def reach(module) -> dict[str, float]:
    """Joint travel [rad] each exo joint's motor covers at zero torque: α·(motor range).

    See :func:`exohand.exo.drive_specs.reach`; the module is checked first.
    """
    return _reach(instance(module, _MODULES, "module", _MODULE_TYPES))
