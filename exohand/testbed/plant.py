"""The testbed plant: the Maestro index module on the pen finger, simulated in MuJoCo.

This module stands in for the seed's hardware (§IV.A) and is the only one that imports
:mod:`mujoco`. It reads the shipped ``urdf/index_exo.urdf`` (through
:func:`exohand.assets.urdf_path`) and its own parameter table :data:`PARAMETERS` — nothing of
exohand's model code (``finger``, ``hand``, ``exo``, ``linkage``, ``loops``, ``rom``, ``ik``,
``statics``, ``transmission``, ``control``, ``calibration``, ``urdf``; a test checks the import
graph). What it builds from the URDF:

* the **pen finger** of the seed's experiments: finger ab/ad and DIP held (their joints and the
  exo's ab/ad and DIP four-bar are removed), the pen at the end of the middle phalanx (the
  ``index_distal`` frame), gravity on (palm down by default: +y of the finger base frame);
* the **loops** closed by MuJoCo ``connect`` equalities at the ``closing_index_mcp_*`` and
  ``closing_index_pip_*`` frames, softened to the measured stiffness of a strap on a limb
  (the proximal rail strap and the middle-phalanx cuff);
* link masses and inertias from the URDF; the finger's passive joint stiffness and damping and
  its joint-range stops (MuJoCo limits);
* per actuated exo joint (MCP, PIP — the Maestro as built): a **motor** hinge with its
  reflected inertia (armature) and a position servo of finite bandwidth whose ``ctrlrange`` is
  the motor-angle limits; the **SEA** as a fixed tendon ``r_m θ_m − r_j θ_j`` whose stiffness is
  the two springs and whose two-value ``springlength`` is the Bowden cable's slack (backlash: a
  dead band); the **sheath friction** as a second tendon ``r_j θ_j`` (the cable sliding in its
  sheath) with a constant ``frictionloss`` sized by the capstan law at the cable's pretension;
* **sensors** as MuJoCo sensors: ``jointpos`` of the motors, the exo joints and the finger
  joints (quantised, with noise and zero offsets applied here), ``framepos`` of the pen tip
  ("motion capture", with marker noise), and a ``force`` sensor on the force-sensor body whose
  socket the pen tip really contacts (force tasks only), or on the rigid plate of a touch
  surface (surface tasks only).

The force sensor's socket and the touch surface are the *environment* of a task, not plant
numbers: each is an option of :class:`Plant` (``force_sensor=``, ``surface=``), and neither
changes :data:`PARAMETERS` or what the plant is made of.

Every number is sampled per seed within the range in :data:`PARAMETERS`, each marked [R]
(sourced; the source named) or [E] (our estimate). The table is fixed by issue 10: later work
changes controllers, never this plant, and nothing here is tuned to reproduce the seed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import mujoco
import numpy as np

from .. import assets
from ..errors import AssemblyError, InvalidInputError
from ..types import Measurement

__all__ = ["PARAMETERS", "Parameter", "Plant", "sample_parameters"]

FINGER_JOINTS = ("index_mcp", "index_pip")
EXO_JOINTS = ("index_exo_mcp", "index_exo_pip")
MOTOR_JOINTS = ("motor_mcp", "motor_pip")
PASSIVE_JOINTS = ("index_exo_mcp_slide", "index_exo_pip_coupler")
LOOPS = ("mcp", "pip")
HELD_JOINTS = ("index_mcp_abad", "index_dip", "index_exo_mcp_abad")  # the pen finger holds these
REMOVED_BODIES = ("index_exo_dip_link",)  # the exo DIP four-bar: the DIP is held

CONTROL_DT = 1e-3  # [s] the seed's 1 kHz loop
PEN_RADIUS = 1.5e-3  # [m] the pen tip's contact sphere
PLATE_THICKNESS = 4e-3  # [m] the touch surface's plate
PALM_DOWN = (0.0, 9.81, 0.0)  # [m/s²] gravity in the finger base frame (y palmar points down)

_PMC = "PMC7775510 Table 2 (healthy index MCP passive stiffness)"
_SCHIEBL = ("Schiebl et al. 2025, Sensors 25(15):4605: human-exoskeleton interface, "
            "median translational stiffness 2.1-4.5 N/mm")
_MAESTRO = "REFERENCE §3 (Maestro group's code)"


class Parameter(NamedTuple):
    """One plant number: sampled uniformly in [low, high] per seed (low == high: fixed)."""

    low: float
    high: float
    unit: str
    source: str


# fmt: off
PARAMETERS: dict[str, Parameter] = {
    # Simulation
    "timestep": Parameter(2.5e-4, 2.5e-4, "s", "[E] 4 physics steps per 1 kHz control step"),
    "gravity": Parameter(9.81, 9.81, "m/s^2", "[R] standard gravity"),
    # Motors (gearbox output)
    "motor_bandwidth_hz": Parameter(10.0, 20.0, "Hz",
                                    "[E] position loop of a small geared DC motor"),
    "motor_inertia": Parameter(2.2e-4, 4.8e-4, "kg m^2",
                               "[E] rotor 0.5-1.1 g cm^2 reflected through the 66:1 gearbox"),
    "motor_drive_integral": Parameter(0.2, 0.2, "1",
                                      "[E] the drive's integral rate as a share of its "
                                      "bandwidth (a PID position loop: no static error)"),
    "motor_torque_limit": Parameter(0.5, 0.5, "N m", "[E] gearbox output, continuous"),
    "motor_lower": Parameter(-math.pi / 6, -math.pi / 6, "rad", f"[R] {_MAESTRO}"),
    "motor_upper": Parameter(math.pi / 5, math.pi / 5, "rad", f"[R] {_MAESTRO}"),
    "motor_offset_mcp": Parameter(-0.06, 0.06, "rad",
                                  "[E] motor zero without homing (seed §VI), ±3.5°"),
    "motor_offset_pip": Parameter(-0.06, 0.06, "rad", "[E] as motor_offset_mcp"),
    # SEA and Bowden cable
    "pulley_motor": Parameter(13.83e-3, 13.83e-3, "m", f"[R] r_m, {_MAESTRO}"),
    "pulley_mcp": Parameter(12.5e-3, 12.5e-3, "m", f"[R] r_j MCP, {_MAESTRO}"),
    "pulley_pip": Parameter(11.7e-3, 11.7e-3, "m", f"[R] r_j PIP, {_MAESTRO}"),
    "spring_mcp": Parameter(0.9 * 1689.0, 1.1 * 1689.0, "N/m",
                            f"[R] 1689 N/m per spring, {_MAESTRO}; ±10 % rate tolerance [E]"),
    "spring_pip": Parameter(0.9 * 1407.5, 1.1 * 1407.5, "N/m",
                            f"[R] 1407.5 N/m per spring, {_MAESTRO}; ±10 % [E]"),
    "sea_rest_mcp": Parameter(math.radians(15.0), math.radians(15.0), "rad",
                              "[E] exo angle at which the springs relax, motors at zero"),
    "sea_rest_pip": Parameter(math.radians(25.0), math.radians(25.0), "rad", "[E] as MCP"),
    "backlash_mcp": Parameter(0.0025, 0.0075, "rad",
                              f"[R] half dead band at the motor, lab-measured 0.005, {_MAESTRO}; "
                              "±50 % [E]"),
    "backlash_pip": Parameter(0.0175, 0.0525, "rad",
                              f"[R] lab-measured 0.035, {_MAESTRO}; ±50 % [E]"),
    "backlash_asymmetry": Parameter(-0.2, 0.2, "1", "[E] c_r = c(1 + a), c_l = -c(1 - a)"),
    "sheath_mu": Parameter(0.1, 0.2, "1",
                           "[E] steel cable on a polymer liner (REFERENCE §8), capstan law "
                           "T_out = T_in exp(-mu phi)"),
    "sheath_wrap": Parameter(math.pi / 2, math.pi, "rad",
                             "[E] total bend of the sheath from forearm to hand dorsum"),
    "cable_pretension": Parameter(1.0, 3.0, "N", "[E] cable tension at rest"),
    # Finger (the pen finger's joints)
    "finger_stiffness_mcp": Parameter(0.03, 0.05, "N m/rad", f"[R] {_PMC}"),
    "finger_stiffness_pip": Parameter(0.03, 0.05, "N m/rad", "[E] taken as the MCP's"),
    "finger_damping": Parameter(1e-3, 5e-3, "N m s/rad", "[E] passive joint damping"),
    "finger_armature": Parameter(1e-6, 1e-6, "kg m^2",
                                 "[E] small reflected inertia: keeps the stiff chain stable"),
    "exo_armature": Parameter(1e-6, 1e-6, "kg m^2", "[E] as finger_armature, exo joints"),
    "length_sigma": Parameter(0.5e-3, 0.5e-3, "m",
                              "[E] sigma of a phalanx length (joint centres located to 0.5 mm)"),
    "proximal_error": Parameter(-math.sqrt(3) * 0.5e-3, math.sqrt(3) * 0.5e-3, "m",
                                "[E] uniform with sigma length_sigma"),
    "middle_error": Parameter(-math.sqrt(3) * 0.5e-3, math.sqrt(3) * 0.5e-3, "m",
                              "[E] uniform with sigma length_sigma (pen position)"),
    # Wearing the exo: where it sits on the hand and finger
    "mount_dx": Parameter(-1.5e-3, 1.5e-3, "m", "[E] exo base placement on the hand, distal"),
    "mount_dy": Parameter(-1.5e-3, 1.5e-3, "m", "[E] exo base placement, palmar"),
    "rail_dy": Parameter(-0.75e-3, 0.75e-3, "m", "[E] rail seating on the proximal strap"),
    "cuff_dx": Parameter(-1.0e-3, 1.0e-3, "m", "[E] middle-phalanx cuff placement, distal"),
    "cuff_dy": Parameter(-0.75e-3, 0.75e-3, "m", "[E] cuff placement, palmar"),
    "strap_stiffness": Parameter(2.1e3, 4.5e3, "N/m", f"[R] {_SCHIEBL} (upper arm: the nearest "
                                 "published measurement)"),
    "strap_damping_ratio": Parameter(0.5, 1.0, "1", "[E]"),
    # Sensors
    "joint_sensor_step": Parameter(2 * math.pi / 4096, 2 * math.pi / 4096, "rad",
                                   "[E] 12-bit magneto-resistive joint sensors"),
    "joint_sensor_noise": Parameter(math.radians(0.05), math.radians(0.05), "rad", "[E] sigma"),
    "exo_sensor_offset_mcp": Parameter(-0.0076, 0.0076, "rad", "[E] zero offset, ±0.43°"),
    "exo_sensor_offset_pip": Parameter(-0.0076, 0.0076, "rad", "[E] zero offset, ±0.43°"),
    "finger_sensor_offset_mcp": Parameter(-0.0076, 0.0076, "rad", "[E] zero offset, ±0.43°"),
    "finger_sensor_offset_pip": Parameter(-0.0076, 0.0076, "rad", "[E] zero offset, ±0.43°"),
    "motor_encoder_step": Parameter(2 * math.pi / (4 * 256 * 66), 2 * math.pi / (4 * 256 * 66),
                                    "rad", f"[R] 256 counts x4, 66:1 gearbox, {_MAESTRO}"),
    "mocap_noise": Parameter(0.2e-3, 0.2e-3, "m", "[E] sigma of an OptiTrack marker position"),
    "force_noise": Parameter(0.01, 0.01, "N", "[E] sigma, an RFT40-class F/T sensor"),
    "force_springs": Parameter(400.0, 400.0, "N/m",
                               "[E] springs of the sensor attachment (seed §IV.A.3)"),
    "contact_timeconst": Parameter(2e-3, 2e-3, "s", "[E] pen tip on the socket (MuJoCo solref)"),
    "stop_timeconst": Parameter(4e-3, 4e-3, "s",
                                "[E] joint-range stops (MuJoCo limit solref): firm, not rigid"),
}
# fmt: on


def sample_parameters(seed: int, parameters: dict[str, Parameter] | None = None
                      ) -> dict[str, float]:
    """The plant's numbers for one seed: each drawn uniformly within its range [SI]."""
    table = PARAMETERS if parameters is None else parameters
    rng = np.random.default_rng([int(seed), 10])
    draws = rng.uniform(size=len(table))
    return {name: float(p.low + u * (p.high - p.low))
            for (name, p), u in zip(table.items(), draws, strict=True)}


@dataclass(frozen=True)
class _Ids:
    qpos: dict[str, int]
    dof: dict[str, int]
    sensor: dict[str, int]


class Plant:
    """The Maestro index module on the pen finger, in MuJoCo.

    Parameters
    ----------
    seed : int
        Selects the plant's numbers (:func:`sample_parameters`) and seeds its sensor noise.
    finger : array_like, shape (2,), optional
        Start posture: finger (MCP, PIP) angles [rad]; the loops are closed around it.
    exo : array_like, shape (2,), optional
        Start posture given as exo (MCP, PIP) angles [rad] instead (default: the SEA rest
        angles).
    force_sensor : bool
        Mount the force sensor so that the pen tip sits in its socket at the start posture.
    surface : tuple, optional
        ``(point, normal)``: a rigid flat plate (a touchscreen on a table) whose face passes
        through ``point`` (x, y) [m] with unit ``normal`` (x, y) pointing out of it, both in the
        finger base frame, on a rigid force sensor (the ``force`` reading: the pen's force on
        the plate, tared at the start). The pen tip must start off the plate. Not with
        ``force_sensor``.
    gravity : array_like, shape (3,)
        Gravity direction in the finger base frame (scaled to the table's magnitude).
    settle : float
        Seconds simulated at the start posture, motors holding, before the first step.
    values : dict, optional
        Override sampled values by name (tests; the seed's draw for the rest).
    """

    def __init__(self, *, seed: int = 0, finger: np.ndarray | None = None,
                 exo: np.ndarray | None = None, force_sensor: bool = False,
                 gravity: tuple[float, float, float] = PALM_DOWN, settle: float = 0.3,
                 values: dict[str, float] | None = None,
                 surface: tuple[tuple[float, float], tuple[float, float]] | None = None):
        if surface is not None and force_sensor:
            raise InvalidInputError("a plant has the force sensor's socket or a touch surface, "
                                    "not both")
        plate = None if surface is None else _plate(surface)
        v = sample_parameters(seed)
        for name, value in (values or {}).items():
            if name not in v:
                raise InvalidInputError(f"unknown plant parameter {name!r}")
            v[name] = float(value)
        self.seed, self.values = int(seed), v
        self.dt = CONTROL_DT
        self.substeps = int(round(CONTROL_DT / v["timestep"]))
        self._noise = np.random.default_rng([int(seed), 11])
        self.model = _build(v, gravity=np.asarray(gravity, dtype=float), force_sensor=force_sensor,
                            plate=plate)
        self.data = mujoco.MjData(self.model)
        self._ids = _ids(self.model)
        self._distal = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, "index_distal")
        self._tip_force: np.ndarray | None = None
        self._exo_offset = np.array([v["exo_sensor_offset_mcp"], v["exo_sensor_offset_pip"]])
        self._finger_offset = np.array([v["finger_sensor_offset_mcp"],
                                        v["finger_sensor_offset_pip"]])
        self._force_tare = np.zeros(3)
        self._lower = np.array([v["motor_lower"]] * 2)
        self._upper = np.array([v["motor_upper"]] * 2)
        self._ki = v["motor_drive_integral"] * 2.0 * math.pi * v["motor_bandwidth_hz"]  # [1/s]
        self._integral = np.zeros(2)
        self._command = np.zeros(2)
        if finger is not None:
            hold = dict(zip(FINGER_JOINTS, np.asarray(finger, dtype=float), strict=True))
        else:
            start = (np.array([v["sea_rest_mcp"], v["sea_rest_pip"]]) if exo is None
                     else np.asarray(exo, dtype=float))
            hold = dict(zip(EXO_JOINTS, start, strict=True))
        self._assemble(hold)
        self._center_cables()
        if force_sensor:
            self._mount_force_sensor()
        if plate is not None:
            self._check_off_plate(plate)
        self.settle(settle)
        if plate is not None:
            self._check_off_plate(plate)  # also after settling: the tare is taken off contact
        if force_sensor or plate is not None:
            self._force_tare = self._raw_force()
        if force_sensor:
            self._spring_rest = self.joint_positions(("force_x", "force_y"))
        self._reading = self._read()

    def __repr__(self) -> str:
        v = self.values
        return (f"Plant(seed={self.seed}, nv={self.model.nv}, "
                f"backlash=({v['backlash_mcp']:.4f}, {v['backlash_pip']:.4f}) rad, "
                f"strap={v['strap_stiffness']:.0f} N/m, timestep={v['timestep']:g} s)")

    # ------------------------------------------------------------------ public
    def step(self, motor_command: np.ndarray) -> Measurement:
        """Advance one control period (1 ms) with motor position commands [rad]."""
        cmd = np.asarray(motor_command, dtype=float)
        if cmd.shape != (2,) or not np.all(np.isfinite(cmd)):
            raise InvalidInputError(
                f"motor_command must be 2 finite numbers, got {motor_command!r}")
        self._command = np.clip(cmd, self._lower, self._upper)
        self._drive()
        self._advance()
        self._reading = self._read()
        return self._reading

    def measure(self) -> Measurement:
        """The last sensor readings, without stepping."""
        return self._reading

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return float(self.data.time)

    def closure_residuals(self) -> dict[str, float]:
        """Distance between each loop's two closing frames [m]."""
        return {loop: float(np.linalg.norm(self._closing_gap(loop))) for loop in LOOPS}

    def joint_positions(self, names: tuple[str, ...]) -> np.ndarray:
        """Simulated positions of joints by name [rad or m]."""
        return np.array([self.data.qpos[self._ids.qpos[n]] for n in names])

    def tendon_lengths(self) -> dict[str, float]:
        """SEA tendon lengths r_m θ_m − r_j θ_j and their dead band [m] (for logs and tests)."""
        out = {}
        for name in ("sea_mcp", "sea_pip"):
            t = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_TENDON, name)
            lo, hi = self.model.tendon_lengthspring[t]
            out[name] = float(self.data.ten_length[t])
            out[name + "_deadband"] = (float(lo), float(hi))
        return out

    def apply_tip_force(self, force: np.ndarray | None) -> None:
        """Push at the pen tip with a constant force (finger base frame) [N], or stop (None).

        The force follows the tip as it moves: its moment about the body's centre of mass is
        refreshed every physics step.
        """
        self._tip_force = None if force is None else np.asarray(force, dtype=float).copy()
        self._push()

    def _push(self) -> None:
        body = self._distal
        self.data.xfrc_applied[body] = 0.0
        if self._tip_force is not None:
            f = self._tip_force
            self.data.xfrc_applied[body, :3] = f
            self.data.xfrc_applied[body, 3:] = np.cross(
                self.data.xpos[body] - self.data.xipos[body], f)

    def settle(self, seconds: float) -> Measurement:
        """Simulate ``seconds`` with the motors holding the last command."""
        for _ in range(int(round(seconds / self.dt))):
            self._drive()
            self._advance()
        self._reading = self._read()
        return self._reading

    # ------------------------------------------------------------------ internals
    def _drive(self) -> None:
        """The motor drives' outer loop: set-point = command + integral of the encoder error.

        Anti-windup: the set-point stays within the motor limits.
        """
        motor = self.joint_positions(MOTOR_JOINTS)
        self._integral += self._ki * (self._command - motor) * self.dt
        setpoint = np.clip(self._command + self._integral, self._lower, self._upper)
        self._integral = setpoint - self._command
        self.data.ctrl[:] = setpoint

    def _advance(self) -> None:
        for _ in range(self.substeps):
            if self._tip_force is not None:
                self._push()
            mujoco.mj_step(self.model, self.data)
        if not np.all(np.isfinite(self.data.qpos)):
            raise AssemblyError(f"plant (seed {self.seed}): the simulation diverged")

    def _closing_gap(self, loop: str) -> np.ndarray:
        b1 = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, f"closing_index_{loop}_1")
        b2 = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, f"closing_index_{loop}_2")
        return self.data.xpos[b1] - self.data.xpos[b2]

    def _assemble(self, hold: dict[str, float]) -> None:
        """Close both loops with the joints in ``hold`` at the given values.

        By continuation from the zero configuration (assembled in the URDF): the held joints
        walk to their targets in steps of at most 0.05 rad, each closed by Gauss–Newton (the
        plant's own), so the linkage stays on its branch.
        """
        start = {n: float(self.data.qpos[self._ids.qpos[n]]) for n in hold}
        self._close(start)
        n = max(1, math.ceil(max(abs(v - start[k]) for k, v in hold.items()) / 0.05))
        for i in range(1, n + 1):
            self._close({k: start[k] + i / n * (v - start[k]) for k, v in hold.items()})

    def _close(self, hold: dict[str, float]) -> None:
        """Gauss–Newton on the closing-frame gaps with the joints in ``hold`` fixed."""
        m, d = self.model, self.data
        for name, value in hold.items():
            d.qpos[self._ids.qpos[name]] = value
        free = [n for n in (*FINGER_JOINTS, *EXO_JOINTS, *PASSIVE_JOINTS) if n not in hold]
        cols = [self._ids.dof[n] for n in free]
        adrs = [self._ids.qpos[n] for n in free]
        bodies = [(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"closing_index_{lp}_1"),
                   mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"closing_index_{lp}_2"))
                  for lp in LOOPS]
        jp1, jp2 = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        for _ in range(50):
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            r = np.concatenate([d.xpos[b1] - d.xpos[b2] for b1, b2 in bodies])
            if np.max(np.abs(r)) < 1e-13:
                break
            rows = []
            for b1, b2 in bodies:
                mujoco.mj_jacBody(m, d, jp1, None, b1)
                mujoco.mj_jacBody(m, d, jp2, None, b2)
                rows.append((jp1 - jp2)[:, cols])
            J = np.vstack(rows)
            dx = np.linalg.lstsq(J, -r, rcond=None)[0]
            for a, step in zip(adrs, dx, strict=True):
                d.qpos[a] += step
        else:
            raise AssemblyError(f"plant (seed {self.seed}): the loops do not close at {hold}")
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)

    def _center_cables(self) -> None:
        """Motors where the SEA tendons sit mid dead band; servos commanded to hold there."""
        v = self.values
        for i, (motor, joint, rj) in enumerate(zip(MOTOR_JOINTS, EXO_JOINTS,
                                                   (v["pulley_mcp"], v["pulley_pip"]),
                                                   strict=True)):
            t = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_TENDON, f"sea_{LOOPS[i]}")
            lo, hi = self.model.tendon_lengthspring[t]
            theta_m = (0.5 * (lo + hi) + rj * self.data.qpos[self._ids.qpos[joint]]) / v[
                "pulley_motor"]
            self.data.qpos[self._ids.qpos[motor]] = theta_m
            self.data.ctrl[i] = theta_m
            self._command[i] = theta_m
        mujoco.mj_forward(self.model, self.data)

    def _mount_force_sensor(self) -> None:
        """Put the sensor's socket around the pen tip where it is now."""
        m, d = self.model, self.data
        body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "force_sensor")
        tip = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "pen_tip")
        base = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "index_base")
        m.body_pos[body] = d.site_xpos[tip] - d.xpos[base]
        mujoco.mj_forward(m, d)

    def _check_off_plate(self, plate: tuple[np.ndarray, np.ndarray]) -> None:
        point, normal = plate
        tip = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, "pen_tip")
        base = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, "index_base")
        p = self.data.site_xpos[tip] - self.data.xpos[base]
        clearance = float((p[:2] - point) @ normal) - PEN_RADIUS
        if clearance <= 0.0:
            raise InvalidInputError(
                f"surface: the pen tip starts {-clearance * 1e3:.2f} mm inside the plate (at "
                f"t = {self.time:g} s); place the surface so that the start posture clears it")

    def _raw_force(self) -> np.ndarray:
        a = self._ids.sensor["force"]
        return -self.data.sensordata[a:a + 3].copy()

    def _read(self) -> Measurement:
        v, d, s, rng = self.values, self.data, self._ids.sensor, self._noise

        def sense(name):
            return d.sensordata[s[name]]

        motor = np.array([sense("motor_mcp"), sense("motor_pip")])
        exo = np.array([sense("exo_mcp"), sense("exo_pip")])
        finger = np.array([sense("finger_mcp"), sense("finger_pip")])
        a = s["pen_tip"]
        tip = d.sensordata[a:a + 2].copy()
        force = (self._raw_force() - self._force_tare)[:2] if "force" in s else np.zeros(2)
        q, sigma = v["joint_sensor_step"], v["joint_sensor_noise"]

        def joint_sensor(value, offset):
            return np.round((value + offset + sigma * rng.normal(size=2)) / q) * q

        enc = v["motor_encoder_step"]
        return Measurement(
            motor=np.round(motor / enc) * enc,
            exo=joint_sensor(exo, self._exo_offset),
            finger=joint_sensor(finger, self._finger_offset),
            force=(force + v["force_noise"] * rng.normal(size=2)) if "force" in s else force,
            tip=tip + v["mocap_noise"] * rng.normal(size=2),
            true_motor=motor, true_exo=exo, true_finger=finger, true_tip=tip,
            true_force=force)


# ---------------------------------------------------------------------- model building
def _urdf_spec() -> mujoco.MjSpec:
    text = assets.urdf_path("index_exo").read_text(encoding="utf-8")
    head = '<robot name="index_exo">'
    if head not in text:
        raise InvalidInputError("index_exo.urdf: unexpected <robot> element")
    text = text.replace(head, head + '<mujoco><compiler fusestatic="false" '
                        'discardvisual="true" angle="radian"/></mujoco>', 1)
    return mujoco.MjSpec.from_string(text)


def _plate(surface) -> tuple[np.ndarray, np.ndarray]:
    """A touch surface's (point, unit normal) in the finger base plane, checked."""
    try:
        point, normal = surface
        point = np.asarray(point, dtype=float)
        normal = np.asarray(normal, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"surface must be (point (x, y) [m], normal (x, y)), got "
                                f"{surface!r}") from exc
    if point.shape != (2,) or normal.shape != (2,) or not (
            np.all(np.isfinite(point)) and np.all(np.isfinite(normal))):
        raise InvalidInputError(f"surface point and normal must be finite (x, y) pairs, got "
                                f"{surface!r}")
    if np.max(np.abs(point)) > 1.0:
        raise InvalidInputError(f"surface point must lie within 1 m of the finger base, got "
                                f"{point.tolist()} m")
    norm = float(np.linalg.norm(normal))
    if not norm > 1e-9:
        raise InvalidInputError(f"surface normal must be non-zero, got {normal.tolist()}")
    return point, normal / norm


def _build(v: dict[str, float], *, gravity: np.ndarray, force_sensor: bool,
           plate: tuple[np.ndarray, np.ndarray] | None = None) -> mujoco.MjModel:
    spec = _urdf_spec()
    spec.option.timestep = v["timestep"]
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    g = np.linalg.norm(gravity)
    spec.option.gravity = (v["gravity"] * gravity / g) if g > 0 else np.zeros(3)
    for name in REMOVED_BODIES:
        spec.delete(spec.body(name))
    for name in HELD_JOINTS:
        spec.delete(spec.joint(name))
    for geom in spec.geoms:  # the URDF's collision shapes: no self contact in the linkage
        geom.contype, geom.conaffinity = 0, 0

    # Geometry as worn: phalanx lengths, exo placement, rail and cuff seating.
    inter = spec.body("index_intermediate")
    inter.pos = inter.pos + np.array([v["proximal_error"], 0.0, 0.0])
    distal = spec.body("index_distal")
    distal.pos = distal.pos + np.array([v["middle_error"], 0.0, 0.0])
    crank = spec.body("index_exo_crank_base")
    crank.pos = crank.pos + np.array([v["mount_dx"], v["mount_dy"], 0.0])
    slider = spec.body("index_exo_slider")
    slider.pos = slider.pos + np.array([0.0, v["rail_dy"], 0.0])
    cuff = spec.body("closing_index_pip_2")
    cuff.pos = cuff.pos + np.array([v["cuff_dx"], v["cuff_dy"], 0.0])

    for name in (*FINGER_JOINTS,):
        j = spec.joint(name)
        key = name.removeprefix("index_")
        j.stiffness = [v[f"finger_stiffness_{key}"], 0.0, 0.0]
        j.springref = 0.0
        j.damping = [v["finger_damping"], 0.0, 0.0]
        j.armature = v["finger_armature"]
    for name in (*EXO_JOINTS, *PASSIVE_JOINTS):
        spec.joint(name).armature = v["exo_armature"]
    for name in (*FINGER_JOINTS, *EXO_JOINTS, *PASSIVE_JOINTS):
        spec.joint(name).solref_limit = [v["stop_timeconst"], 1.0]

    # Pen tip (end of the middle phalanx): a site for motion capture, a sphere for contact.
    distal.add_site(name="pen_tip", pos=[0.0, 0.0, 0.0], size=[1e-3, 0, 0])
    distal.add_geom(name="pen", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[PEN_RADIUS, 0, 0],
                    contype=1, conaffinity=2, condim=3, friction=[0.3, 0.005, 0.0001],
                    mass=0.0, solref=[v["contact_timeconst"], 1.0])

    # Motors: hinges at the actuation pack (fixed to the world), position servos.
    w = 2.0 * math.pi * v["motor_bandwidth_hz"]
    inertia = v["motor_inertia"]
    for name in MOTOR_JOINTS:
        body = spec.worldbody.add_body(name=name + "_rotor", pos=[0.0, 0.0, -0.2])
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.005, 0, 0], contype=0,
                      conaffinity=0, mass=1e-3)
        body.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1],
                       armature=inertia)
        act = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=inertia * w * w, kv=2.0 * inertia * w)
        act.ctrllimited = True
        act.ctrlrange = [v["motor_lower"], v["motor_upper"]]
        act.forcelimited = True
        act.forcerange = [-v["motor_torque_limit"], v["motor_torque_limit"]]

    # SEA tendons with the cable's dead band, and the sheath friction.
    rm = v["pulley_motor"]
    for loop, joint, motor in zip(LOOPS, EXO_JOINTS, MOTOR_JOINTS, strict=True):
        rj, c = v[f"pulley_{loop}"], v[f"backlash_{loop}"]
        a = v["backlash_asymmetry"]
        c_r, c_l = c * (1.0 + a), -c * (1.0 - a)
        # Rest: springs relaxed at the exo angle sea_rest with the motor at its (unhomed) zero.
        center = rm * v[f"motor_offset_{loop}"] - rj * v[f"sea_rest_{loop}"]
        sea = spec.add_tendon(name=f"sea_{loop}")
        sea.wrap_joint(motor, rm)
        sea.wrap_joint(joint, -rj)
        sea.stiffness = [2.0 * v[f"spring_{loop}"], 0.0, 0.0]  # two springs on the cable
        sea.springlength = [center + rm * c_l, center + rm * c_r]
        sea.limited = False
        sheath = spec.add_tendon(name=f"sheath_{loop}")
        sheath.wrap_joint(joint, rj)
        sheath.frictionloss = v["cable_pretension"] * (1.0 - math.exp(-v["sheath_mu"]
                                                                      * v["sheath_wrap"]))

    # The force sensor: springs in x and y under a socket around the pen tip.
    if force_sensor:
        base = spec.body("index_base")
        fs = base.add_body(name="force_sensor", pos=[0.0, 0.0, 0.0], gravcomp=1.0)
        fs.add_site(name="force_site", pos=[0, 0, 0])
        fs.mass, fs.inertia, fs.explicitinertial = 0.02, [1e-6, 1e-6, 1e-6], True
        for axis, name in (([1, 0, 0], "force_x"), ([0, 1, 0], "force_y")):
            fs.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=axis,
                         stiffness=[v["force_springs"], 0.0, 0.0],
                         damping=[2.0 * math.sqrt(v["force_springs"] * 0.02), 0.0, 0.0])
        gap = PEN_RADIUS + 3.0e-3  # pen radius + half a wall
        for pos, size in (([gap, 0, 0], [3e-3, 6e-3, 5e-3]), ([-gap, 0, 0], [3e-3, 6e-3, 5e-3]),
                          ([0, gap, 0], [6e-3, 3e-3, 5e-3]), ([0, -gap, 0], [6e-3, 3e-3, 5e-3])):
            fs.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, pos=pos, size=size, contype=2,
                        conaffinity=1, condim=3, mass=0.0, friction=[0.3, 0.005, 0.0001],
                        solref=[v["contact_timeconst"], 1.0])
        spec.add_sensor(name="force", type=mujoco.mjtSensor.mjSENS_FORCE,
                        objtype=mujoco.mjtObj.mjOBJ_SITE, objname="force_site")

    # The touch surface: a plate fixed to the hand's base through a rigid force sensor.
    if plate is not None:
        point, normal = plate
        angle = math.atan2(normal[1], normal[0])
        half = (PLATE_THICKNESS / 2, 0.05, 0.01)  # [m] 10 cm long, 2 cm wide, 4 mm thick
        center = point - half[0] * normal
        # The body keeps the base frame's axes (the sensor reads x, y of the finger base frame);
        # the plate geom is turned to face the normal.
        body = spec.body("index_base").add_body(name="force_sensor",
                                                pos=[center[0], center[1], 0.0])
        body.add_site(name="force_site", pos=[0, 0, 0])
        body.add_geom(name="surface", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(half),
                      quat=[math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2)],
                      contype=2, conaffinity=1, condim=3, mass=0.01,
                      friction=[0.3, 0.005, 0.0001], solref=[v["contact_timeconst"], 1.0])
        spec.add_sensor(name="force", type=mujoco.mjtSensor.mjSENS_FORCE,
                        objtype=mujoco.mjtObj.mjOBJ_SITE, objname="force_site")

    for name in FINGER_JOINTS:
        spec.add_sensor(name="finger_" + name.removeprefix("index_"),
                        type=mujoco.mjtSensor.mjSENS_JOINTPOS, objtype=mujoco.mjtObj.mjOBJ_JOINT,
                        objname=name)
    for name in EXO_JOINTS:
        spec.add_sensor(name="exo_" + name.removeprefix("index_exo_"),
                        type=mujoco.mjtSensor.mjSENS_JOINTPOS, objtype=mujoco.mjtObj.mjOBJ_JOINT,
                        objname=name)
    for name in MOTOR_JOINTS:
        spec.add_sensor(name=name, type=mujoco.mjtSensor.mjSENS_JOINTPOS,
                        objtype=mujoco.mjtObj.mjOBJ_JOINT, objname=name)
    spec.add_sensor(name="pen_tip", type=mujoco.mjtSensor.mjSENS_FRAMEPOS,
                    objtype=mujoco.mjtObj.mjOBJ_SITE, objname="pen_tip",
                    reftype=mujoco.mjtObj.mjOBJ_BODY, refname="index_base")

    # Loops: connect equalities at the closing frames, softened to the strap stiffness.
    for loop in LOOPS:
        eq = spec.add_equality(name=f"loop_{loop}", type=mujoco.mjtEq.mjEQ_CONNECT,
                               objtype=mujoco.mjtObj.mjOBJ_BODY,
                               name1=f"closing_index_{loop}_1", name2=f"closing_index_{loop}_2")
        eq.solimp = [0.9, 0.9, 0.001, 0.5, 2.0]
    model = spec.compile()
    # Both anchors at the closing bodies' origins (not what qpos0 happens to give).
    model.eq_data[:, :6] = 0.0
    _soften_loops(model, v)
    return model


def _soften_loops(model: mujoco.MjModel, v: dict[str, float]) -> None:
    """Size each loop's soft constraint so its static stiffness is the strap's [N/m].

    With ``solref = (−k, −b)`` a soft equality row settles at a deflection r = d R f / k under
    a constraint force f, R being the row's regulariser and d its impedance (``solimp``, held
    constant) — measured here to 1e-9 (tests/test_plant.py) — so k = d R K_strap; b gives the
    damping ratio on the row's inertia 1/A_diag (A_diag = R d / (1 − d)).
    """
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    for i in range(model.neq):
        rows = np.flatnonzero((data.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY)
                              & (data.efc_id == i))
        if rows.size == 0:
            raise AssemblyError(f"plant: loop equality {i} has no constraint rows")
        R = float(np.mean(data.efc_R[rows]))
        d = float(np.mean(data.efc_KBIP[rows, 2]))  # impedance
        inv_mass = R * d / (1.0 - d)  # MuJoCo's A_diag [1/kg]
        K = v["strap_stiffness"]
        k = d * R * K
        b = d * R * 2.0 * v["strap_damping_ratio"] * math.sqrt(K / inv_mass)
        model.eq_solref[i] = [-k, -b]


def _ids(model: mujoco.MjModel) -> _Ids:
    qpos, dof = {}, {}
    for j in range(model.njnt):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j)
        qpos[name], dof[name] = int(model.jnt_qposadr[j]), int(model.jnt_dofadr[j])
    sensor = {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SENSOR, i): int(model.sensor_adr[i])
              for i in range(model.nsensor)}
    return _Ids(qpos, dof, sensor)
