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
from .._validate import as_float, as_seed, as_vector
from ..errors import AssemblyError, InvalidInputError
from ..types import Measurement

MAX_TIP_FORCE = 100.0  # [N] largest apply_tip_force component (a fingertip's push)


__all__ = ["PARAMETERS", "Parameter", "Plant", "sample_parameters"]

FINGER_JOINTS = ("index_mcp", "index_pip")
EXO_JOINTS = ("index_exo_mcp", "index_exo_pip")
MOTOR_JOINTS = ("motor_mcp", "motor_pip")
PASSIVE_JOINTS = ("index_exo_mcp_slide", "index_exo_pip_coupler")
LOOPS = ("mcp", "pip")
HELD_JOINTS = ("index_mcp_abad", "index_dip", "index_exo_mcp_abad")  # the pen finger holds these
REMOVED_BODIES = ("index_exo_dip_link",)  # the exo DIP four-bar: the DIP is held

CONTROL_DT = 1e-3  # [s] the seed's 1 kHz loop
MIN_TIMESTEP = 1e-5  # [s] physics steps per control step at most 100 (≈ 2 ms a step)
MAX_SETTLE = 60.0  # [s] of settling: about 10 s of computation at 1 kHz
PEN_RADIUS = 1.5e-3  # [m] the pen tip's contact sphere
PLATE_THICKNESS = 4e-3  # [m] the touch surface's plate
PALM_DOWN = (0.0, 9.81, 0.0)  # [m/s²] gravity in the finger base frame (y palmar points down)

_PMC = "PMC7775510 Table 2 (healthy index MCP passive stiffness)"
_SCHIEBL = ("Schiebl et al. 2025, Sensors 25(15):4605: human-exoskeleton interface, "
            "median translational stiffness 2.1-4.5 N/mm")
_MAESTRO = "REFERENCE §3 (Maestro group's code)"
_EXOSEA = ("cMaestroHand include/maestro3/exosea.cpp, ExoSEA::TorqueControl: the desired motor "
           "angle, feed-forward r_j(θ_j − θ_j,start)/r_m included, is clamped to "
           "[lower_motor_angle_limit, upper_motor_angle_limit] before SetMotorSetValueRad; "
           "finger.cpp sets them to −π/6, π/5 ('Full ROM Limits')")
_SEED_FINGER = ("seed §IV.A.2: 'a mechanical instrumented testbed finger … rigidly attached to "
                "the exoskeleton'")
_LEE_JUNG = ("Lee & Jung 2014, Int J Occup Saf Ergon 20(1):91-101, 'Flexion and extension "
             "angles of resting fingers and wrist' (PIP the most flexed joint at rest); the "
             "range is our reading [E]")

SUBJECTS = ("testbed", "human")
MOTOR_LIMIT_READINGS = ("position", "deflection")
# The force task's set-up (seed §IV.A.3, the sensor's attachment springs in two directions):
# the exo holds the posture this long in free space, so that the springs carry the finger's
# load, and only then is the socket closed round the pen tip and the sensor tared.
LOADED_HOLD = 1.5  # [s]


class Parameter(NamedTuple):
    """One plant number: sampled uniformly in [low, high] per seed (low == high: fixed)."""

    low: float
    high: float
    unit: str
    source: str


# Issue 18 (the testbed): this table was committed before any run on seeds 1-10. What changed
# against the issue-10 table and why is in docs/guides/testbed.md ("What changed in the
# testbed"): the seed's finger is a rigid mechanical one (the default subject), the human finger
# a second subject; rest angles and pulleys carry a spread and the plant carries what the
# controllers' planar model leaves out (the flexion plane's tilt to motion capture, a pen offset
# out of that plane, the joint sensors' nonlinearity); the motors' limits are read as the
# lab's code applies them.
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
    # Software limits of the lab's code: exact numbers, so no spread (the controllers know them).
    "motor_lower": Parameter(-math.pi / 6, -math.pi / 6, "rad",
                             f"[R] absolute motor angle from start-up, {_EXOSEA}"),
    "motor_upper": Parameter(math.pi / 5, math.pi / 5, "rad", f"[R] as motor_lower, {_EXOSEA}"),
    "motor_offset_mcp": Parameter(-0.06, 0.06, "rad",
                                  "[E] motor zero without homing (seed §VI), ±3.5°"),
    "motor_offset_pip": Parameter(-0.06, 0.06, "rad", "[E] as motor_offset_mcp"),
    # SEA and Bowden cable
    "pulley_motor": Parameter(13.73e-3, 13.93e-3, "m",
                              f"[R] r_m 13.83 mm (pulley D2/2 + cable/2), {_MAESTRO}; "
                              "±0.1 mm where the cable seats [E]"),
    "pulley_mcp": Parameter(12.4e-3, 12.6e-3, "m", f"[R] r_j MCP 12.5 mm, {_MAESTRO}; ±0.1 mm [E]"),
    "pulley_pip": Parameter(11.6e-3, 11.8e-3, "m", f"[R] r_j PIP 11.7 mm, {_MAESTRO}; ±0.1 mm [E]"),
    "spring_mcp": Parameter(0.9 * 1689.0, 1.1 * 1689.0, "N/m",
                            f"[R] 1689 N/m per spring, {_MAESTRO}; ±10 % rate tolerance [E]"),
    "spring_pip": Parameter(0.9 * 1407.5, 1.1 * 1407.5, "N/m",
                            f"[R] 1407.5 N/m per spring, {_MAESTRO}; ±10 % [E]"),
    "sea_rest_mcp": Parameter(math.radians(12.0), math.radians(18.0), "rad",
                              "[E] exo angle at which the springs relax, motors at zero: 15° "
                              "(the controllers' mounting choice) ± 3° as the cable clamps are "
                              "set at assembly"),
    "sea_rest_pip": Parameter(math.radians(22.0), math.radians(28.0), "rad",
                              "[E] 25° ± 3°, as sea_rest_mcp"),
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
    "exo_armature": Parameter(1e-6, 1e-6, "kg m^2",
                              "[E] small reflected inertia: keeps the stiff chain stable"),
    "finger_armature": Parameter(1e-6, 1e-6, "kg m^2", "[E] as exo_armature, finger joints"),
    # What the controllers' planar two-link model does not contain
    "mocap_tilt_x": Parameter(-math.radians(2.0), math.radians(2.0), "rad",
                              "[E] the finger's flexion plane turned about x against the "
                              "motion-capture plane (marker rigid bodies placed by hand)"),
    "mocap_tilt_y": Parameter(-math.radians(2.0), math.radians(2.0), "rad",
                              "[E] as mocap_tilt_x, about y"),
    "pen_offset_z": Parameter(-1.5e-3, 1.5e-3, "m",
                              "[E] the pen tip out of the flexion plane (pen mounting)"),
    # Sensors
    "joint_sensor_step": Parameter(2 * math.pi / 4096, 2 * math.pi / 4096, "rad",
                                   "[E] 12-bit magneto-resistive joint sensors"),
    "joint_sensor_noise": Parameter(math.radians(0.05), math.radians(0.05), "rad", "[E] sigma"),
    "joint_sensor_nonlinearity": Parameter(math.radians(0.1), math.radians(0.3), "rad",
                                           "[E] amplitude of the sensors' error periodic in "
                                           "2θ (an AMR angle sensor's harmonic error)"),
    "exo_sensor_phase_mcp": Parameter(0.0, 2 * math.pi, "rad", "[E] its phase, per sensor"),
    "exo_sensor_phase_pip": Parameter(0.0, 2 * math.pi, "rad", "[E] as above"),
    "finger_sensor_phase_mcp": Parameter(0.0, 2 * math.pi, "rad", "[E] as above"),
    "finger_sensor_phase_pip": Parameter(0.0, 2 * math.pi, "rad", "[E] as above"),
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
    "stop_timeconst": Parameter(4e-3, 4e-3, "s",
                                "[E] joint-range stops (MuJoCo limit solref): firm, not rigid"),
}

# The finger the exo drives, by subject: the seed's instrumented testbed finger (the default
# of every seed experiment), or a human finger on straps (a second, harder case).
SUBJECT_PARAMETERS: dict[str, dict[str, Parameter]] = {
    "testbed": {
        "finger_stiffness_mcp": Parameter(0.0, 0.0, "N m/rad", f"[R] no tissue: {_SEED_FINGER}"),
        "finger_stiffness_pip": Parameter(0.0, 0.0, "N m/rad", "[R] as finger_stiffness_mcp"),
        "finger_rest_mcp": Parameter(0.0, 0.0, "rad", "[R] no passive spring, so no rest"),
        "finger_rest_pip": Parameter(0.0, 0.0, "rad", "[R] as finger_rest_mcp"),
        "finger_friction": Parameter(2e-4, 1e-3, "N m",
                                     "[E] ball bearings and the sensor magnet's shaft"),
        "finger_damping": Parameter(1e-4, 5e-4, "N m s/rad", "[E] bearing damping"),
        # Rigid attachment: the exo-finger connections are the mechanism's own pin joints.
        "attachment_timeconst": Parameter(5e-4, 5e-4, "s",
                                          f"[E] {_SEED_FINGER}: rigid within MuJoCo's "
                                          "constraint softness (2 physics steps)"),
        "length_sigma": Parameter(0.2e-3, 0.2e-3, "m", "[E] sigma of a machined link length"),
        "proximal_error": Parameter(-math.sqrt(3) * 0.2e-3, math.sqrt(3) * 0.2e-3, "m",
                                    "[E] uniform with sigma length_sigma"),
        "middle_error": Parameter(-math.sqrt(3) * 0.2e-3, math.sqrt(3) * 0.2e-3, "m",
                                  "[E] uniform with sigma length_sigma (pen position)"),
        "mount_dx": Parameter(-0.5e-3, 0.5e-3, "m", "[E] exo base bolted to the testbed, distal"),
        "mount_dy": Parameter(-0.5e-3, 0.5e-3, "m", "[E] as mount_dx, palmar"),
        "rail_dy": Parameter(-0.25e-3, 0.25e-3, "m", "[E] rail pin seat on the proximal link"),
        "cuff_dx": Parameter(-0.5e-3, 0.5e-3, "m", "[E] cuff pin seat on the middle link, distal"),
        "cuff_dy": Parameter(-0.25e-3, 0.25e-3, "m", "[E] as cuff_dx, palmar"),
        "contact_timeconst": Parameter(2e-3, 2e-3, "s", "[E] rigid pen tip on the socket"),
    },
    "human": {
        "finger_stiffness_mcp": Parameter(0.03, 0.05, "N m/rad", f"[R] {_PMC}"),
        "finger_stiffness_pip": Parameter(0.03, 0.05, "N m/rad", "[E] taken as the MCP's"),
        "finger_rest_mcp": Parameter(math.radians(20.0), math.radians(35.0), "rad",
                                     f"[R] resting posture, {_LEE_JUNG}"),
        "finger_rest_pip": Parameter(math.radians(30.0), math.radians(50.0), "rad",
                                     f"[R] as finger_rest_mcp, {_LEE_JUNG}"),
        "finger_friction": Parameter(0.0, 0.0, "N m", "[E] synovial joints: no dry friction"),
        "finger_damping": Parameter(1e-3, 5e-3, "N m s/rad", "[E] passive joint damping"),
        "strap_stiffness": Parameter(2.1e3, 4.5e3, "N/m", f"[R] {_SCHIEBL} (upper arm: the "
                                     "nearest published measurement)"),
        "strap_damping_ratio": Parameter(0.5, 1.0, "1", "[E]"),
        "length_sigma": Parameter(0.5e-3, 0.5e-3, "m",
                                  "[E] sigma of a phalanx length (joint centres located to "
                                  "0.5 mm)"),
        "proximal_error": Parameter(-math.sqrt(3) * 0.5e-3, math.sqrt(3) * 0.5e-3, "m",
                                    "[E] uniform with sigma length_sigma"),
        "middle_error": Parameter(-math.sqrt(3) * 0.5e-3, math.sqrt(3) * 0.5e-3, "m",
                                  "[E] uniform with sigma length_sigma (pen position)"),
        "mount_dx": Parameter(-1.5e-3, 1.5e-3, "m", "[E] exo base placement on the hand, distal"),
        "mount_dy": Parameter(-1.5e-3, 1.5e-3, "m", "[E] exo base placement, palmar"),
        "rail_dy": Parameter(-0.75e-3, 0.75e-3, "m", "[E] rail seating on the proximal strap"),
        "cuff_dx": Parameter(-1.0e-3, 1.0e-3, "m", "[E] middle-phalanx cuff placement, distal"),
        "cuff_dy": Parameter(-0.75e-3, 0.75e-3, "m", "[E] cuff placement, palmar"),
        "contact_timeconst": Parameter(4e-3, 8e-3, "s",
                                       "[E] soft: the pen held on the finger by its tape"),
    },
}
# fmt: on


def parameter_table(subject: str = "testbed") -> dict[str, Parameter]:
    """Every plant number for one subject: :data:`PARAMETERS` and the subject's own."""
    if subject not in SUBJECT_PARAMETERS:
        raise InvalidInputError(f"subject must be one of: {', '.join(SUBJECTS)}, got "
                                f"{subject!r}")
    return {**PARAMETERS, **SUBJECT_PARAMETERS[subject]}


def override_values(v: dict, values: dict | None, what: str) -> None:
    """Overwrite sampled parameters ``v`` with ``values`` (name → number), checked in place."""
    if values is not None and not isinstance(values, dict):
        raise InvalidInputError(f"values must be a dict of parameter name to number, got "
                                f"{type(values).__name__}")
    for name, value in (values or {}).items():
        if name not in v:
            raise InvalidInputError(f"unknown {what} parameter {name!r}")
        v[name] = as_float(value, f"values[{name!r}]")


def sample_parameters(seed: int, parameters: dict[str, Parameter] | None = None, *,
                      subject: str = "testbed") -> dict[str, float]:
    """The plant's numbers for one seed: each drawn uniformly within its range [SI]."""
    table = parameter_table(subject) if parameters is None else parameters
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
    subject : str
        The finger the exo drives: ``"testbed"`` (default), the seed's mechanical
        instrumented finger (§IV.A.2: no tissue stiffness, bearing friction and damping, rigidly
        attached: the exo-finger connections are the mechanism's own pin joints), or
        ``"human"``: a finger with passive joint stiffness relaxed at its resting posture, on
        compliant straps, with a soft pen contact.
    motor_limits : str
        How the motor limits act: ``"position"`` (default, as the lab's code applies them: the
        commanded absolute motor angle is clamped, see :data:`PARAMETERS`) or
        ``"deflection"`` (the other reading: the commanded spring deflection, a torque limit).
    finger : array_like, shape (2,), optional
        Start posture: finger (MCP, PIP) angles [rad]; the loops are closed around it.
    exo : array_like, shape (2,), optional
        Start posture given as exo (MCP, PIP) angles [rad] instead (default: the SEA rest
        angles).
    force_sensor : bool
        Mount the force sensor round the pen tip as the seed's set-up was loaded: the exo holds
        the start posture for :data:`LOADED_HOLD` in free space (the springs take the finger's
        load), then the socket closes round the pen tip where it is and the sensor is tared.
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

    def __init__(self, *, seed: int = 0, subject: str = "testbed",
                 finger: np.ndarray | None = None, exo: np.ndarray | None = None,
                 force_sensor: bool = False, gravity: tuple[float, float, float] = PALM_DOWN,
                 settle: float = 0.3, values: dict[str, float] | None = None,
                 surface: tuple[tuple[float, float], tuple[float, float]] | None = None,
                 motor_limits: str = "position"):
        if surface is not None and force_sensor:
            raise InvalidInputError("a plant has the force sensor's socket or a touch surface, "
                                    "not both")
        if motor_limits not in MOTOR_LIMIT_READINGS:
            raise InvalidInputError(f"motor_limits must be one of: "
                                    f"{', '.join(MOTOR_LIMIT_READINGS)}, got {motor_limits!r}")
        plate = None if surface is None else _plate(surface)
        seed = as_seed(seed)
        settle = as_float(settle, "settle", "s", lo=0.0, hi=MAX_SETTLE)
        v = sample_parameters(seed, subject=subject)
        self.subject, self.motor_limits = subject, motor_limits
        override_values(v, values, "plant")
        # The cost of a run grows as 1/timestep: bounded so that a 1 ms step stays a few steps.
        as_float(v["timestep"], "values['timestep']", "s", lo=MIN_TIMESTEP, hi=CONTROL_DT)
        self.seed, self.values = int(seed), v
        self.dt = CONTROL_DT
        self.substeps = int(round(CONTROL_DT / v["timestep"]))
        if abs(self.substeps * v["timestep"] - CONTROL_DT) > 1e-12:  # a step is one period
            raise InvalidInputError(f"values['timestep'] must divide the {1e3 * CONTROL_DT:g} "
                                    f"ms control period, got {v['timestep']!r} s")
        self._period = self.substeps * v["timestep"]  # [s] simulated per step()
        self._noise = np.random.default_rng([int(seed), 11])
        gravity = as_vector(gravity, 3, "gravity", "m/s² (its direction is used)")
        self.model = _build(v, gravity=gravity, force_sensor=force_sensor,
                            plate=plate)
        self.data = mujoco.MjData(self.model)
        self._ids = _ids(self.model)
        self._adr = self._ids.sensor
        self._read_plan = None  # _read's addresses and sensor constants, at its first call
        self._distal = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, "index_distal")
        self._tip_force: np.ndarray | None = None
        self._exo_offset = np.array([v["exo_sensor_offset_mcp"], v["exo_sensor_offset_pip"]])
        self._finger_offset = np.array([v["finger_sensor_offset_mcp"],
                                        v["finger_sensor_offset_pip"]])
        self._exo_phase = np.array([v["exo_sensor_phase_mcp"], v["exo_sensor_phase_pip"]])
        self._finger_phase = np.array([v["finger_sensor_phase_mcp"],
                                       v["finger_sensor_phase_pip"]])
        cx, sx = math.cos(v["mocap_tilt_x"]), math.sin(v["mocap_tilt_x"])
        cy, sy = math.cos(v["mocap_tilt_y"]), math.sin(v["mocap_tilt_y"])
        self._mocap_rotation = (np.array([[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]])
                                @ np.array([[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]]))
        self._rotation_rows = self._mocap_rotation.tolist()
        self._sensor_error = tuple(zip((*self._exo_offset.tolist(), *self._finger_offset.tolist()),
                                       (*self._exo_phase.tolist(), *self._finger_phase.tolist()),
                                       strict=True))
        self._force_tare = np.zeros(3)
        self._ki = v["motor_drive_integral"] * 2.0 * math.pi * v["motor_bandwidth_hz"]  # [1/s]
        # The drive's integral may push its set-point past the command (that is how it holds a
        # clipped command under load), but no further than its torque limit can use.
        w = 2.0 * math.pi * v["motor_bandwidth_hz"]
        self._windup = v["motor_torque_limit"] / (v["motor_inertia"] * w * w)  # [rad]
        self._rest = np.array([v["sea_rest_mcp"], v["sea_rest_pip"]])
        self._alpha = np.array([v["pulley_mcp"], v["pulley_pip"]]) / v["pulley_motor"]
        self._motor_zero = np.array([v["motor_offset_mcp"], v["motor_offset_pip"]])
        self._limits = (v["motor_lower"], v["motor_upper"])
        self._motor_adr = tuple(self._ids.qpos[n] for n in MOTOR_JOINTS)
        self._integral = (0.0, 0.0)  # the drives' integral terms [rad]
        self._command = (0.0, 0.0)  # the commands within the limits [rad]
        if finger is not None:
            hold = dict(zip(FINGER_JOINTS, _posture(finger, "finger"), strict=True))
        else:
            start = (np.array([v["sea_rest_mcp"], v["sea_rest_pip"]]) if exo is None
                     else _posture(exo, "exo"))
            hold = dict(zip(EXO_JOINTS, start, strict=True))
        self._assemble(hold)
        self._center_cables()
        if force_sensor:
            self.settle(LOADED_HOLD)  # the springs take the finger's load, then the socket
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
        attach = (f"strap={v['strap_stiffness']:.0f} N/m" if "strap_stiffness" in v
                  else "rigidly attached")
        return (f"Plant(seed={self.seed}, subject={self.subject!r}, nv={self.model.nv}, "
                f"backlash=({v['backlash_mcp']:.4f}, {v['backlash_pip']:.4f}) rad, {attach}, "
                f"timestep={v['timestep']:g} s)")

    # ------------------------------------------------------------------ public
    def step(self, motor_command: np.ndarray) -> Measurement:
        """Advance one control period (1 ms) with motor position commands [rad]."""
        try:
            cmd = np.asarray(motor_command, dtype=float)
        except (TypeError, ValueError):
            raise InvalidInputError(
                f"motor_command must be 2 finite numbers, got {motor_command!r}") from None
        if cmd.shape != (2,):
            raise InvalidInputError(
                f"motor_command must be 2 finite numbers, got {motor_command!r}")
        c1, c2 = cmd.tolist()
        if not (math.isfinite(c1) and math.isfinite(c2)):
            raise InvalidInputError(
                f"motor_command must be 2 finite numbers, got {motor_command!r}")
        lo, hi = self._limits
        if self.motor_limits == "deflection":  # the spring deflection is clamped: a torque limit
            z1, z2 = self._center()
            self._command = (z1 + min(max(c1 - z1, lo), hi), z2 + min(max(c2 - z2, lo), hi))
        else:  # the absolute motor angle is clamped, as the lab's code does
            self._command = (min(max(c1, lo), hi), min(max(c2, lo), hi))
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
        f = None if force is None else as_vector(force, 3, "force", "N")
        if f is not None and float(np.max(np.abs(f))) > MAX_TIP_FORCE:
            raise InvalidInputError(f"force must be within ±{MAX_TIP_FORCE:g} N a component "
                                    f"(a push on a fingertip), got {f.tolist()}")
        self._tip_force = None if f is None else np.array(f, dtype=float)
        self._push()

    def _push(self) -> None:
        body = self._distal
        xfrc = self.data.xfrc_applied
        xfrc[body] = 0.0
        if self._tip_force is not None:
            f = self._tip_force
            xfrc[body, :3] = f
            # r × f in plain floats (np.cross costs 20 µs here; the same products and order)
            r1, r2, r3 = (self.data.xpos[body] - self.data.xipos[body]).tolist()
            f1, f2, f3 = f.tolist()
            xfrc[body, 3], xfrc[body, 4], xfrc[body, 5] = (
                r2 * f3 - r3 * f2, r3 * f1 - r1 * f3, r1 * f2 - r2 * f1)

    def settle(self, seconds: float) -> Measurement:
        """Simulate ``seconds`` with the motors holding the last command."""
        seconds = as_float(seconds, "seconds", "s", lo=0.0, hi=MAX_SETTLE)
        for _ in range(int(round(seconds / self.dt))):
            self._drive()
            self._advance()
        self._reading = self._read()
        return self._reading

    # ------------------------------------------------------------------ internals
    def _drive(self) -> None:
        """The motor drives' outer loop: set-point = command + integral of the encoder error.

        The command is already within the motor limits (:meth:`step`); the integral pushes the
        servo's set-point past it as far as a spring load needs (so that a clipped command is
        held, not sagged below), bounded by what the torque limit can use (anti-windup).
        """
        q, (a1, a2), w = self.data.qpos, self._motor_adr, self._windup
        (c1, c2), (i1, i2), k = self._command, self._integral, self._ki * self.dt
        i1 = min(max(i1 + k * (c1 - float(q[a1])), -w), w)
        i2 = min(max(i2 + k * (c2 - float(q[a2])), -w), w)
        self._integral = (i1, i2)
        self.data.ctrl[0], self.data.ctrl[1] = c1 + i1, c2 + i2

    def _center(self) -> tuple[float, float]:
        """Motor angles at which the springs carry no torque at the present exo angles [rad]."""
        e = self.joint_positions(EXO_JOINTS)
        z = self._alpha * (e - self._rest) + self._motor_zero
        return float(z[0]), float(z[1])

    def _advance(self) -> None:
        start = self.data.time
        if self._tip_force is None:
            mujoco.mj_step(self.model, self.data, nstep=self.substeps)  # one call: no Python
        else:  # the push's moment follows the tip: refreshed every physics step
            for _ in range(self.substeps):
                self._push()
                mujoco.mj_step(self.model, self.data)
        # one sum: NaN or inf anywhere (or an overflow, diverged too) makes it non-finite;
        # MuJoCo resets a diverged state to the start (finite): the clock, set back, says so
        if (not math.isfinite(sum(self.data.qpos.tolist()))
                or abs(self.data.time - start - self._period) > 1e-9):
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
        command = []
        for i, (motor, joint, rj) in enumerate(zip(MOTOR_JOINTS, EXO_JOINTS,
                                                   (v["pulley_mcp"], v["pulley_pip"]),
                                                   strict=True)):
            t = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_TENDON, f"sea_{LOOPS[i]}")
            lo, hi = self.model.tendon_lengthspring[t]
            theta_m = (0.5 * (lo + hi) + rj * self.data.qpos[self._ids.qpos[joint]]) / v[
                "pulley_motor"]
            self.data.qpos[self._ids.qpos[motor]] = theta_m
            self.data.ctrl[i] = theta_m
            command.append(float(theta_m))
        self._command = tuple(command)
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
        # Plain floats, arrays built once at the end: this runs every 1 ms control step.
        v, rng = self.values, self._noise
        if self._read_plan is None:
            a = self._adr
            self._read_plan = (
                (a["motor_mcp"], a["motor_pip"], a["exo_mcp"], a["exo_pip"], a["finger_mcp"],
                 a["finger_pip"], a["pen_tip"]),
                v["joint_sensor_step"], v["joint_sensor_noise"], v["joint_sensor_nonlinearity"],
                v["motor_encoder_step"], v["mocap_noise"], "force" in a)
        (am1, am2, ae1, ae2, af1, af2, at), q, sigma, amp, enc, mocap, has_force = (
            self._read_plan)
        sd = self.data.sensordata.tolist()
        n = rng.normal(size=8).tolist()  # one draw a step: exo, finger, force, tip
        m1, m2 = sd[am1], sd[am2]
        e1, e2 = sd[ae1], sd[ae2]
        f1, f2 = sd[af1], sd[af2]
        x, y, z = sd[at], sd[at + 1], sd[at + 2]
        (r11, r12, r13), (r21, r22, r23), _ = self._rotation_rows
        sense = self._sensor_error  # (offset, phase) per joint sensor: exo, finger
        vals = (e1, e2, f1, f2)
        reads = [round((val + off + amp * math.sin(2.0 * val + ph) + sigma * n[k]) / q) * q
                 for k, (val, (off, ph)) in enumerate(zip(vals, sense, strict=True))]
        if has_force:
            a = self._adr["force"]
            t1, t2, _ = self._force_tare.tolist()
            g1, g2 = -sd[a] - t1, -sd[a + 1] - t2  # the pen's force on the sensor, tared
            s = v["force_noise"]
            h1, h2 = g1 + s * n[4], g2 + s * n[5]
        else:
            g1 = g2 = h1 = h2 = 0.0
        # One (10, 2) array and a row of it per reading: one allocation, not ten.
        rows = np.array([
            [round(m1 / enc) * enc, round(m2 / enc) * enc], reads[:2], reads[2:], [h1, h2],
            [r11 * x + r12 * y + r13 * z + mocap * n[6],
             r21 * x + r22 * y + r23 * z + mocap * n[7]],
            [m1, m2], [e1, e2], [f1, f2], [x, y], [g1, g2]])
        return Measurement(*rows)


# ---------------------------------------------------------------------- model building
def _urdf_spec() -> mujoco.MjSpec:
    text = assets.urdf_path("index_exo").read_text(encoding="utf-8")
    head = '<robot name="index_exo">'
    if head not in text:
        raise InvalidInputError("index_exo.urdf: unexpected <robot> element")
    text = text.replace(head, head + '<mujoco><compiler fusestatic="false" '
                        'discardvisual="true" angle="radian"/></mujoco>', 1)
    return mujoco.MjSpec.from_string(text)


def _posture(q, name: str) -> np.ndarray:
    """A start posture: (MCP, PIP) angles [rad], finite and within ±π."""
    try:
        q = np.asarray(q, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name} must be (MCP, PIP) angles [rad], got {q!r}") from exc
    if q.shape != (2,) or not np.isfinite(q).all() or np.max(np.abs(q)) > math.pi:
        raise InvalidInputError(f"{name} must be 2 finite angles within ±π [rad], got "
                                f"{q.tolist() if q.ndim else q!r}")
    return q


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
        j.springref = v[f"finger_rest_{key}"]  # the passive spring relaxes at the rest posture
        j.damping = [v["finger_damping"], 0.0, 0.0]
        j.frictionloss = v["finger_friction"]
        j.armature = v["finger_armature"]
    for name in (*EXO_JOINTS, *PASSIVE_JOINTS):
        spec.joint(name).armature = v["exo_armature"]
    for name in (*FINGER_JOINTS, *EXO_JOINTS, *PASSIVE_JOINTS):
        spec.joint(name).solref_limit = [v["stop_timeconst"], 1.0]

    # Pen tip (end of the middle phalanx): a site for motion capture, a sphere for contact.
    pen = [0.0, 0.0, v["pen_offset_z"]]  # out of the flexion plane by the pen's mounting
    distal.add_site(name="pen_tip", pos=pen, size=[1e-3, 0, 0])
    distal.add_geom(name="pen", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[PEN_RADIUS, 0, 0],
                    pos=pen,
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
        # The limits act on the command (Plant.step); the drive's set-point may pass them by
        # its integral (Plant._drive), as a position loop holding a load does.
        act.ctrllimited = False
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

    # Loops: connect equalities at the closing frames: rigid pin joints on the testbed finger,
    # softened to the strap stiffness on a human finger.
    for loop in LOOPS:
        eq = spec.add_equality(name=f"loop_{loop}", type=mujoco.mjtEq.mjEQ_CONNECT,
                               objtype=mujoco.mjtObj.mjOBJ_BODY,
                               name1=f"closing_index_{loop}_1", name2=f"closing_index_{loop}_2")
        eq.solimp = [0.9, 0.9, 0.001, 0.5, 2.0]
        if "attachment_timeconst" in v:
            eq.solimp = [0.99, 0.999, 0.001, 0.5, 2.0]
            eq.solref = [v["attachment_timeconst"], 1.0]
    model = spec.compile()
    # Both anchors at the closing bodies' origins (not what qpos0 happens to give).
    model.eq_data[:, :6] = 0.0
    if "strap_stiffness" in v:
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
