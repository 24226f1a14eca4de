"""The hand plant: index, middle and thumb wearing the Maestro-style exo, in MuJoCo.

The whole-hand sibling of :mod:`exohand.testbed.plant`, under the same rules: it stands in for
hardware, imports no model code (``hand``, ``exo``, ``control``, ``models``, ``grasp``, …;
the import contract in ``pyproject.toml`` checks it), and is built from the shipped
``urdf/hand_exo.urdf`` (through :func:`exohand.assets.urdf_path`) and its own parameter table
(:func:`parameter_table`, every number [R] sourced or [E] estimated, with a range sampled per
seed). What it builds from the URDF:

* the **loops**, all nine (three per finger) in ``mode="full"``, closed by MuJoCo ``connect``
  equalities at the ``closing_<finger>_<loop>_1/_2`` frames: rigid pins on the mechanical
  testbed fingers, softened to a strap's measured stiffness on a human hand. In
  ``mode="built"`` (the Maestro as built) the index and middle modules lose their DIP four-bar:
  the finger's ab/ad is held (its joint removed, at ``built_abad``), the exo ab/ad follows
  passively and the DIP follows θ_dip = k θ_pip (a joint equality, k = ``dip_coupling``), so
  seven loops remain;
* the thumb's braced MCP ab/ad (``thumb_mcp_abad``): a ``fixed`` joint of the shipped URDF
  (the brace in the model itself: nothing to hold); a URDF that has it revolute gets it held
  at ``thumb_brace`` by a joint equality;
* per actuated exo joint (:data:`ACTUATED`): a **motor** hinge with its reflected inertia and a
  position servo whose command is clamped to the motor limits, the **SEA** as a fixed tendon
  ``r_m θ_m − r_j θ_j`` (two springs, a two-value ``springlength`` for the cable's dead band)
  and the **sheath friction** as a tendon ``r_j θ_j`` with a capstan-law ``frictionloss``;
* the finger joints' passive stiffness (relaxed at a resting posture), damping and dry friction
  per subject, and their range stops;
* a **free object** (:class:`ObjectSpec`-like plain data: shape, size, mass, centre of mass,
  inertia, friction), held where ``obj_pose`` puts it until :meth:`HandPlant.release_object`,
  touching the palm and the finger links (not the exo links) with the object's friction;
* **sensors** as MuJoCo sensors: ``jointpos`` of the motors, the exo joints and the finger
  joints (quantised, noise and zero offsets applied here), ``framepos`` of the pads and
  ``framepos``/``framequat`` of the object (motion capture, marker noise); the pads' contact
  forces are MuJoCo's own (:func:`mujoco.mj_contactForce`), not a map of exohand's;
* with ``force_sensor={finger: (point, normal[, axis]), …}`` the object is **instrumented**:
  a thin load-cell plate at each named contact (its face through ``point``, facing ``normal``,
  two of its edges along ``axis`` if given, in the object frame), each a rigid child body of
  the object reading, as a rigid load cell does in statics, the contact forces on it
  (MuJoCo's own: the force each finger presses with). The
  instrument is the task's *environment*, not a plant number: like ``Plant(force_sensor=True)``
  it changes nothing in the parameter table.

The object arrives as plain data so that the plant imports nothing from ``grasp``: any object
with the attributes of ``exohand.types.ObjectSpec`` will do (:func:`object_spec_fields`). A
``"mesh"`` object is one MuJoCo mesh geom, which MuJoCo collides by its convex hull: a
non-convex mesh (the mug) is its hull here, unlike in the grasp layer's physics check, which
collides its convex pieces (``grasp.Mesh.convex_pieces``; an ``ObjectSpec`` carries one file).

Frames: the world is the hand frame (the ``hand`` link is fixed at the world origin), x
distal, y palmar, z radial; ``gravity_hand`` is gravity in it [m/s²].
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from typing import Any, NamedTuple

import mujoco
import numpy as np

from .. import assets
from .._validate import as_float, as_seed, as_vector, check_name, rigid_transform
from ..errors import AssemblyError, InvalidInputError, ModelError
from .plant import Parameter, override_values

__all__ = ["ACTUATED", "FINGERS", "FRICTIONS", "HandMeasurement", "HandPlant", "LOOPS", "MODES",
           "NO_SLIP_IMPRATIO", "NO_SLIP_ITERATIONS", "SUBJECTS", "SceneGeom",
           "hand_parameter_table", "object_spec_fields", "sample_hand_parameters"]

FINGERS = ("index", "middle", "thumb")
MODES = ("full", "built")
SUBJECTS = ("human", "testbed")
# MuJoCo's friction, two ways (HandPlant(friction=)): "soft" as MuJoCo's defaults leave it (its
# friction is a soft constraint, so a tangential load inside the cone slides slowly: a held
# object creeps), "no_slip" with the grasp physics check's settings (grasp.physics.IMPRATIO and
# NOSLIP_ITERATIONS; a test checks they agree): impratio 10 and MuJoCo's no-slip pass, which
# removes that creep.
FRICTIONS = ("soft", "no_slip")
NO_SLIP_IMPRATIO = 10.0
NO_SLIP_ITERATIONS = 20
SHAPES = ("sphere", "cylinder", "box", "ellipsoid", "capsule", "mesh")
# The exo joints of each module, in exo order (qe[i] mainly drives finger joint i).
EXO_KINDS = {"index": ("mcp_abad", "mcp", "pip", "dip"),
             "middle": ("mcp_abad", "mcp", "pip", "dip"),
             "thumb": ("cmc_abad", "cmc", "mcp", "ip")}
FINGER_KINDS = {"index": ("mcp_abad", "mcp", "pip", "dip"),
                "middle": ("mcp_abad", "mcp", "pip", "dip"),
                "thumb": ("cmc_abad", "cmc", "mcp_abad", "mcp", "ip")}
LOOP_KINDS = {"index": ("mcp", "pip", "dip"), "middle": ("mcp", "pip", "dip"),
              "thumb": ("cmc", "mcp", "ip")}
PASSIVE_KINDS = {"index": ("mcp_slide", "pip_coupler", "dip_coupler"),
                 "middle": ("mcp_slide", "pip_coupler", "dip_coupler"),
                 "thumb": ("cmc_slide", "mcp_coupler", "ip_coupler")}
# Actuated exo joints by mode: every exo joint (the seed's general design), or the Maestro as
# built (index and middle: MCP and PIP; the thumb's four) — as HandExo.maestro(mode=...).
ACTUATED = {"full": EXO_KINDS,
            "built": {"index": ("mcp", "pip"), "middle": ("mcp", "pip"),
                      "thumb": EXO_KINDS["thumb"]}}
LOOPS = {"full": LOOP_KINDS,
         "built": {"index": ("mcp", "pip"), "middle": ("mcp", "pip"), "thumb": LOOP_KINDS["thumb"]}}
BRACED = "thumb_mcp_abad"  # the thumb module's braced joint (a revolute joint, or fixed)

CONTROL_DT = 1e-3  # [s] one step(): the 1 kHz control loop
MIN_TIMESTEP = 1e-5  # [s]
MAX_GRAVITY = 100.0  # [m/s²] a hand on a centrifuge at most
MAX_SETTLE = 10.0  # [s]
# [N] largest push_object component: 100 × the weight of a 1 kg object — beyond it MuJoCo's
# step diverges within a control period (1e12 N reset its state to the start)
MAX_PUSH = 1e3
PALM_DOWN = (0.0, 9.81, 0.0)  # [m/s²] gravity in the hand frame, y palmar pointing down
ASSEMBLY_STEP = 0.05  # [rad] continuation step of the start-posture closure
CONTACT_TORSION = 0.005  # [m] torsional friction length of the object geom (condim 3: unused)
# The instrumented object's load-cell plates (force_sensor=...): size, mass, noise.
PLATE_THICKNESS = 2e-3  # [m] [E] an aluminium cover over a thin load cell
PLATE_HALF_WIDTH = 10e-3  # [m] [E] a 20 mm square face: a pad's contact patch and its drift
PLATE_MASS = 1e-3  # [kg] [E] each plate, on top of the object's own mass
FORCE_NOISE = 0.01  # [N] [E] sigma per axis, a small strain-gauge load cell (as plant.FORCE)

_MAESTRO = "REFERENCE §3 (Maestro group's code)"
_EXOSEA = ("cMaestroHand exosea.cpp: the desired motor angle is clamped to [−π/6, π/5] "
           "(finger.cpp 'Full ROM Limits')")
_PMC = "PMC7775510 Table 2 (healthy index MCP passive stiffness)"
_SCHIEBL = ("Schiebl et al. 2025, Sensors 25(15):4605: human-exoskeleton interface, median "
            "translational stiffness 2.1-4.5 N/mm")
_LEE_JUNG = ("Lee & Jung 2014, Int J Occup Saf Ergon 20(1):91-101 (resting finger angles); "
             "the range is our reading")
_SEED_FINGER = "seed §IV.A.2: a mechanical testbed finger rigidly attached to the exo"

# Drive data per exo joint kind: (spring k [N/m], joint pulley r_j [m], half dead band at the
# motor [rad], SEA rest angle [deg], source). Index MCP/PIP springs and pulleys and the backlash
# offsets are the Maestro group's [R]; the joints it gives no numbers for take the nearest
# drive [E]. The rest angle (exo angle where the springs relax with the motor at zero) is a
# mounting choice, and this exo is mounted as its design says: each zero-torque motor angle
# centred in the motor range over its module's ROM (exohand.exo.drives.maestro_drives on
# HandExo.maestro(Hand.default()), the model of hand_exo.urdf; written here as numbers, to
# 0.01°, and checked against it by tests/test_hand_plant.py). Until 2026-12-24 they were 0-25°
# estimates, up to 26.7° off the design (thumb IP 0°), which left motors unable to relax their
# springs at flexed postures: the pinch's index DIP motor sat at its upper limit (seeds 1, 2:
# 100 %, 66 % of the steps).
_REST_SOURCE = "the exo's design mounting (drives.maestro_drives: motor range centred on the ROM)"
_DRIVES = {
    ("index", "mcp_abad"): (1689.0, 12.5e-3, 0.005, -3.32, "[E] the index MCP drive"),
    ("index", "mcp"): (1689.0, 12.5e-3, 0.005, 8.98, f"[R] index MCP, {_MAESTRO}"),
    ("index", "pip"): (1407.5, 11.7e-3, 0.035, 27.21, f"[R] index PIP, {_MAESTRO}"),
    ("index", "dip"): (1407.5, 10.0e-3, 0.035, 28.27, "[E] the PIP drive, 10 mm pulley"),
    ("middle", "mcp_abad"): (1689.0, 12.5e-3, 0.010, -3.32, "[E] the index MCP drive"),
    ("middle", "mcp"): (1689.0, 12.5e-3, 0.010, 7.84,
                        f"[R] index MCP springs, pulley; middle MCP backlash, {_MAESTRO}"),
    ("middle", "pip"): (1407.5, 11.7e-3, 0.020, 15.40,
                        f"[R] index PIP springs, pulley; middle PIP backlash, {_MAESTRO}"),
    ("middle", "dip"): (1407.5, 10.0e-3, 0.020, 15.32, "[E] the PIP drive, 10 mm pulley"),
    ("thumb", "cmc_abad"): (1689.0, 12.5e-3, 0.015, 8.76,
                            f"[E] the MCP drive; [R] backlash thumb 0.015-0.045, {_MAESTRO}"),
    ("thumb", "cmc"): (1689.0, 12.5e-3, 0.015, -0.58, "[E] as thumb cmc_abad"),
    ("thumb", "mcp"): (1689.0, 12.5e-3, 0.030, 16.15, "[E] as thumb cmc_abad"),
    ("thumb", "ip"): (1407.5, 10.0e-3, 0.045, 26.69, "[E] the PIP drive, 10 mm pulley"),
}
# Resting posture of a relaxed human finger joint [deg] (low, high), and its source.
_REST = {
    "mcp_abad": (-5.0, 5.0, "[E] near neutral"),
    "mcp": (20.0, 35.0, f"[R] {_LEE_JUNG}"),
    "pip": (30.0, 50.0, f"[R] {_LEE_JUNG}"),
    "dip": (10.0, 25.0, "[E] less flexed than the PIP at rest"),
    "cmc_abad": (10.0, 30.0, "[E] thumb relaxed in slight abduction"),
    "cmc": (0.0, 15.0, "[E]"),
    "ip": (5.0, 20.0, "[E]"),
}


# ---------------------------------------------------------------------- parameter table
def _global_table() -> dict[str, Parameter]:
    P = Parameter
    # fmt: off
    return {
        "timestep": P(2.5e-4, 2.5e-4, "s", "[E] 4 physics steps per 1 kHz control step"),
        "motor_bandwidth_hz": P(10.0, 20.0, "Hz", "[E] position loop of a small geared DC motor"),
        "motor_inertia": P(2.2e-4, 4.8e-4, "kg m^2",
                           "[E] rotor 0.5-1.1 g cm^2 reflected through the 66:1 gearbox"),
        "motor_drive_integral": P(0.2, 0.2, "1",
                                  "[E] the drive's integral rate as a share of its bandwidth"),
        "motor_torque_limit": P(0.5, 0.5, "N m", "[E] gearbox output, continuous"),
        "motor_lower": P(-math.pi / 6, -math.pi / 6, "rad", f"[R] {_EXOSEA}"),
        "motor_upper": P(math.pi / 5, math.pi / 5, "rad", f"[R] {_EXOSEA}"),
        "pulley_motor": P(13.73e-3, 13.93e-3, "m",
                          f"[R] r_m 13.83 mm, {_MAESTRO}; ±0.1 mm where the cable seats [E]"),
        "exo_armature": P(1e-6, 1e-6, "kg m^2", "[E] keeps the stiff chain stable"),
        "finger_armature": P(1e-6, 1e-6, "kg m^2", "[E] as exo_armature, finger joints"),
        "stop_timeconst": P(4e-3, 4e-3, "s", "[E] joint-range stops: firm, not rigid"),
        "dip_coupling": P(0.6, 0.74, "1",
                          f"[R] θ_dip = 0.67 θ_pip, {_MAESTRO} (as built); ±10 % [E]"),
        "built_abad": P(0.0, 0.0, "rad", "[R] as built the finger ab/ad is held at 0 "
                        "(seed §IV.A: MCP ab/ad limited by the testbed finger's design)"),
        "thumb_brace": P(0.0, 0.0, "rad", "[E] the thumb module braces the MCP ab/ad straight"),
        "strap_damping_ratio": P(0.5, 1.0, "1", "[E] damping of a soft loop (human subject)"),
        # Sensors
        "joint_sensor_step": P(2 * math.pi / 4096, 2 * math.pi / 4096, "rad",
                               "[E] 12-bit magneto-resistive joint sensors"),
        "joint_sensor_noise": P(math.radians(0.05), math.radians(0.05), "rad", "[E] sigma"),
        "motor_encoder_step": P(2 * math.pi / (4 * 256 * 66), 2 * math.pi / (4 * 256 * 66), "rad",
                                f"[R] 256 counts x4, 66:1 gearbox, {_MAESTRO}"),
        "mocap_noise": P(0.2e-3, 0.2e-3, "m", "[E] sigma of an OptiTrack marker position"),
    }
    # fmt: on


def _finger_table(subject: str) -> dict[str, Parameter]:
    P, out = Parameter, {}
    human = subject == "human"
    for f in FINGERS:
        for kind in EXO_KINDS[f]:
            k, rj, c, rest, src = _DRIVES[(f, kind)]
            j = f"{f}_{kind}"
            out[f"pulley_{j}"] = P(rj - 0.1e-3, rj + 0.1e-3, "m", f"{src}; ±0.1 mm [E]")
            out[f"spring_{j}"] = P(0.9 * k, 1.1 * k, "N/m", f"{src}; ±10 % rate tolerance [E]")
            out[f"backlash_{j}"] = P(0.5 * c, 1.5 * c, "rad", f"{src}; ±50 % [E]")
            out[f"backlash_asymmetry_{j}"] = P(-0.2, 0.2, "1",
                                               "[E] c_r = c(1 + a), c_l = -c(1 - a)")
            out[f"sea_rest_{j}"] = P(math.radians(rest - 3.0), math.radians(rest + 3.0), "rad",
                                     f"[R] exo angle where the springs relax, motor at zero: "
                                     f"{rest:g}°, {_REST_SOURCE}; ± 3° [E] as the cable "
                                     f"clamps are set")
            out[f"motor_offset_{j}"] = P(-0.06, 0.06, "rad", "[E] motor zero without homing")
            out[f"sheath_mu_{j}"] = P(0.1, 0.2, "1", "[E] steel cable on a polymer liner "
                                      "(REFERENCE §8), capstan T_out = T_in exp(-mu phi)")
            out[f"sheath_wrap_{j}"] = P(math.pi / 2, math.pi, "rad",
                                        "[E] total bend of the sheath, forearm to hand dorsum")
            out[f"cable_pretension_{j}"] = P(1.0, 3.0, "N", "[E] cable tension at rest")
            out[f"exo_sensor_offset_{j}"] = P(-0.0076, 0.0076, "rad", "[E] zero offset, ±0.43°")
        for kind in FINGER_KINDS[f]:
            j = f"{f}_{kind}"
            out[f"finger_sensor_offset_{j}"] = P(-0.0076, 0.0076, "rad", "[E] zero offset")
            if human:
                src = f"[R] {_PMC}" if (kind == "mcp" and f != "thumb") else "[E] as the MCP's"
                out[f"finger_stiffness_{j}"] = P(0.03, 0.05, "N m/rad", src)
                lo, hi, src = _REST["mcp" if (f, kind) == ("thumb", "mcp") else kind]
                out[f"finger_rest_{j}"] = P(math.radians(lo), math.radians(hi), "rad", src)
                out[f"finger_damping_{j}"] = P(1e-3, 5e-3, "N m s/rad", "[E] passive damping")
                out[f"finger_friction_{j}"] = P(0.0, 0.0, "N m", "[E] synovial: no dry friction")
            else:
                out[f"finger_stiffness_{j}"] = P(0.0, 0.0, "N m/rad",
                                                 f"[R] no tissue: {_SEED_FINGER}")
                out[f"finger_rest_{j}"] = P(0.0, 0.0, "rad", "[R] no passive spring, so no rest")
                out[f"finger_damping_{j}"] = P(1e-4, 5e-4, "N m s/rad", "[E] bearing damping")
                out[f"finger_friction_{j}"] = P(2e-4, 1e-3, "N m",
                                                "[E] ball bearings and the sensor magnet's shaft")
        sigma = 0.5e-3 if human else 0.2e-3
        spread = math.sqrt(3.0) * sigma
        what = "a phalanx (joint centres located to 0.5 mm)" if human else "a machined link"
        out[f"proximal_error_{f}"] = P(-spread, spread, "m",
                                       f"[E] length error of {what}, sigma {sigma * 1e3:g} mm "
                                       "(the first segment: proximal phalanx, thumb metacarpal)")
        out[f"middle_error_{f}"] = P(-spread, spread, "m", f"[E] as proximal_error_{f}, second "
                                     "segment (intermediate phalanx, thumb proximal)")
        mount = 1.5e-3 if human else 0.5e-3
        out[f"mount_dx_{f}"] = P(-mount, mount, "m", "[E] exo base placement, distal"
                                 + (" (on the hand)" if human else " (bolted to the testbed)"))
        out[f"mount_dy_{f}"] = P(-mount, mount, "m", f"[E] as mount_dx_{f}, palmar")
        if human:
            for loop in LOOP_KINDS[f]:
                out[f"strap_stiffness_{f}_{loop}"] = P(2.1e3, 4.5e3, "N/m",
                                                       f"[R] {_SCHIEBL} (upper arm: the nearest "
                                                       "published measurement)")
    if human:
        out["contact_timeconst"] = P(4e-3, 8e-3, "s", "[E] soft: skin on the pads and palm")
    else:
        out["attachment_timeconst"] = P(5e-4, 5e-4, "s", f"[E] {_SEED_FINGER}: rigid within "
                                        "MuJoCo's constraint softness (2 physics steps)")
        out["contact_timeconst"] = P(2e-3, 2e-3, "s", "[E] rigid: the testbed's hard pads")
    return out


def hand_parameter_table(subject: str = "human") -> dict[str, Parameter]:
    """Every hand-plant number for one subject, each with its range, unit and source.

    Parameters
    ----------
    subject : str
        ``"human"`` or ``"testbed"``.

    Returns
    -------
    dict
        Name → :class:`~exohand.testbed.plant.Parameter` (per-finger numbers are named
        ``<quantity>_<finger>_<joint>``).
    """
    check_name(subject, SUBJECTS, "subject")
    return {**_global_table(), **_finger_table(subject)}


def sample_hand_parameters(seed: int, *, subject: str = "human") -> dict[str, float]:
    """The hand plant's numbers for one seed: each drawn uniformly within its range [SI]."""
    seed = as_seed(seed)
    table = hand_parameter_table(subject)
    draws = np.random.default_rng([seed, 22]).uniform(size=len(table))
    return {name: float(p.low + u * (p.high - p.low))
            for (name, p), u in zip(table.items(), draws, strict=True)}


# ---------------------------------------------------------------------- plain data
class SceneGeom(NamedTuple):
    """One of the object's collision geoms as MuJoCo simulates it (:meth:`HandPlant.object_geoms`).

    Attributes
    ----------
    kind : str
        ``"box"``, ``"sphere"``, ``"capsule"``, ``"cylinder"``, ``"ellipsoid"`` or ``"mesh"``.
    size : ndarray, shape (3,)
        MuJoCo's geom size [m]: half sizes (box), radii (ellipsoid), radius (sphere), radius
        and half length (capsule, cylinder; along the geom's z).
    pose : ndarray, shape (4, 4)
        ``T_hand_geom`` now [m].
    vertices, faces : ndarray or None
        A mesh geom's triangles in the geom frame [m] (None for the others).
    """

    kind: str
    size: np.ndarray
    pose: np.ndarray
    vertices: np.ndarray | None = None
    faces: np.ndarray | None = None


class HandMeasurement(NamedTuple):
    """Sensor readings after one step, and the truth (for scoring only).

    Per-finger fields are dicts keyed ``"index"``, ``"middle"``, ``"thumb"``, their entries in
    the order of :attr:`HandPlant.joint_names`. All in the hand frame, SI.

    Attributes
    ----------
    time : float
        Simulated time [s].
    motor : dict of ndarray
        Motor encoders at the gearbox output, one per actuated exo joint [rad].
    exo, finger : dict of ndarray
        Exo and finger joint sensors [rad].
    pads : dict of ndarray, shape (3,)
        Motion capture of each finger's pad [m].
    object_pose : ndarray, shape (4, 4), or None
        Motion capture of the object (``T_hand_object``: position noisy) [m]; None without one.
    pad_forces : dict of ndarray, shape (3,)
        MuJoCo's contact force each finger's distal segment exerts on the object [N].
    other_force : ndarray, shape (3,)
        The contact force the rest of the hand (palm, other phalanges) exerts on it [N].
    true_motor, true_exo, true_finger, true_pads, true_object_pose
        The plant's values of the above (no noise, offsets or quantisation).
    object_force : dict of ndarray, shape (3,), or None
        With ``force_sensor``: finger name → the force the hand exerts on the load-cell plate
        facing that finger, hand frame [N] (MuJoCo's contact forces on it, noise added);
        None without the instrumented block.
    true_object_force : dict of ndarray, or None
        The same, noise-free.
    """

    time: float
    motor: dict
    exo: dict
    finger: dict
    pads: dict
    object_pose: np.ndarray | None
    pad_forces: dict
    other_force: np.ndarray
    true_motor: dict
    true_exo: dict
    true_finger: dict
    true_pads: dict
    true_object_pose: np.ndarray | None
    object_force: dict | None = None
    true_object_force: dict | None = None


def object_spec_fields(obj: Any) -> dict[str, Any]:
    """Read and check an object given as plain data (``exohand.types.ObjectSpec``-like).

    Any object with these attributes will do (duck-typed), in its own frame, SI:
    ``shape`` (``"sphere"``, ``"cylinder"``, ``"box"``, ``"ellipsoid"``, ``"capsule"``,
    ``"mesh"``), ``size`` (MuJoCo's geom sizes: radii and half lengths [m] — sphere ``(r,)``,
    cylinder and capsule ``(r, half_length)`` along z, box ``(hx, hy, hz)``, ellipsoid
    ``(rx, ry, rz)``, mesh ``()``), ``mesh_path`` (str for a mesh, vertices in the object frame
    [m]; else None), ``mass`` [kg], ``com`` (3,) [m], ``inertia`` (3, 3) about the centre of
    mass [kg m²], ``friction`` μ [-].

    Raises
    ------
    InvalidInputError
        A missing attribute or a value outside the above (the message names it).
    """
    names = ("shape", "size", "mesh_path", "mass", "com", "inertia", "friction")
    missing = [n for n in names if not hasattr(obj, n)]
    if missing:
        raise InvalidInputError(f"obj must have the attributes of exohand.types.ObjectSpec "
                                f"({', '.join(names)}); missing: {', '.join(missing)}")
    shape = check_name(obj.shape, SHAPES, "object shape")
    counts = {"sphere": 1, "cylinder": 2, "capsule": 2, "box": 3, "ellipsoid": 3, "mesh": 0}
    try:
        size = np.asarray(obj.size, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"object size must be lengths [m], got {obj.size!r}") from exc
    if size.size != counts[shape] or not np.all(np.isfinite(size)) or np.any(size <= 0.0):
        raise InvalidInputError(f"object size of a {shape} must be {counts[shape]} finite "
                                f"lengths > 0 [m] (radii, half lengths), got {size.tolist()}")
    if shape == "mesh" and not (isinstance(obj.mesh_path, str) and obj.mesh_path):
        raise InvalidInputError(f"a mesh object needs mesh_path, got {obj.mesh_path!r}")
    if shape == "mesh" and not os.path.isfile(obj.mesh_path):
        raise InvalidInputError(f"the object's mesh_path is not a file: {obj.mesh_path!r}")
    mass = as_float(obj.mass, "object mass", "kg", lo=0.0)
    if not mass > 0.0:
        raise InvalidInputError(f"object mass must be > 0 [kg], got {mass!r}")
    com = as_vector(np.asarray(obj.com, dtype=float), 3, "object com", "m")
    try:
        inertia = np.asarray(obj.inertia, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"object inertia must be a (3, 3) tensor [kg m²], got "
                                f"{obj.inertia!r}") from exc
    if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
        raise InvalidInputError(f"object inertia must be a finite (3, 3) tensor [kg m²], got "
                                f"shape {inertia.shape}")
    if not np.allclose(inertia, inertia.T, rtol=1e-9, atol=1e-15):
        raise InvalidInputError(f"object inertia must be symmetric [kg m²], got "
                                f"{inertia.tolist()}")
    moments = np.linalg.eigvalsh(0.5 * (inertia + inertia.T))
    if not moments[0] > 0.0:
        raise InvalidInputError(f"object inertia must be positive definite [kg m²], got "
                                f"principal moments {moments.tolist()}")
    # a rigid body's principal moments obey A + B ≥ C (MuJoCo refuses others)
    if moments[0] + moments[1] < moments[2] * (1.0 - 1e-9):
        raise InvalidInputError(f"object inertia is no rigid body's: its principal moments "
                                f"{moments.tolist()} [kg m²] break A + B ≥ C")
    friction = as_float(obj.friction, "object friction", lo=0.0)
    return {"shape": shape, "size": size, "mesh_path": obj.mesh_path, "mass": mass, "com": com,
            "inertia": 0.5 * (inertia + inertia.T), "friction": friction}


@dataclass(frozen=True)
class _Layout:
    """Index arrays into MuJoCo's state and sensors, built once."""

    motor_qpos: np.ndarray  # (n_motors,)
    sensor: dict  # field -> finger -> index array into sensordata
    pad_bodies: dict  # finger -> distal body id
    object_body: int  # -1 without an object
    object_geom: int
    object_joint_qpos: int
    object_geoms: frozenset = frozenset()  # the block's geom ids (core and plates)
    plates: dict | None = None  # finger -> (plate geom id, site id), force_sensor only


class HandPlant:
    """Index, middle and thumb wearing the Maestro-style exo, holding an object, in MuJoCo.

    Parameters
    ----------
    seed : int
        Selects the plant's numbers (:func:`sample_hand_parameters`) and seeds its noise.
    subject : str
        ``"human"`` (default): passive joint stiffness relaxed at a resting posture, loops on
        compliant straps, soft skin contacts; or ``"testbed"``: mechanical fingers (bearing
        friction and damping, no tissue) rigidly attached to the exo.
    mode : str
        ``"full"`` (default): every exo joint actuated (12 motors, nine loops); ``"built"``:
        the Maestro as built (index and middle MCP and PIP, the thumb's four: 8 motors, seven
        loops; finger ab/ad held, DIP coupled).
    obj : ObjectSpec-like, optional
        The object (see :func:`object_spec_fields`); None: the hand alone.
    obj_pose : array_like, shape (4, 4), optional
        ``T_hand_object``, where the object is held until :meth:`release_object` (default:
        1 dm in front of the palm).
    gravity_hand : array_like, shape (3,)
        Gravity in the hand frame [m/s²] (default palm down, 9.81 m/s² along +y).
    exo : dict, optional
        Start posture: finger name → its actuated exo angles [rad] (default: the SEA rest
        angles); the loops are closed around it and the motors centred in their dead bands.
    settle : float
        Seconds simulated at the start posture before the first step [s].
    values : dict, optional
        Override sampled values by name (tests).
    force_sensor : dict, optional
        Finger name → (point (3,), outward normal (3,)) or (point, normal, axis (3,)) in the
        object frame [m]: a load-cell plate per finger, its face through the point, facing
        along the normal, two of its edges along ``axis`` (its component in the face; default:
        the object's z, or x where the normal is near z)
        (:attr:`HandMeasurement.object_force`). Each plate is :data:`PLATE_THICKNESS` thick
        and :data:`PLATE_HALF_WIDTH` wide (half), adds :data:`PLATE_MASS` to the object, touches the
        hand like the object does; readings carry :data:`FORCE_NOISE`.
    friction : str
        MuJoCo's friction (:data:`FRICTIONS`): ``"soft"`` (default; MuJoCo's impratio 1 and no
        no-slip pass: a tangential load inside the friction cone creeps — a 20 g ball at rest
        in a squeezed tripod drifts 0.68 mm in 0.5 s, ``tests/test_hand_plant.py``) or
        ``"no_slip"`` (the grasp physics check's: impratio :data:`NO_SLIP_IMPRATIO` and
        :data:`NO_SLIP_ITERATIONS` no-slip iterations; < 1 µm there, ≈ 25 % more time a step,
        ``benchmarks/bench_hand_plant.py``).
    """

    def __init__(self, *, seed: int = 0, subject: str = "human", mode: str = "full",
                 obj: Any = None, obj_pose: np.ndarray | None = None,
                 gravity_hand: tuple[float, float, float] = PALM_DOWN,
                 exo: dict | None = None, settle: float = 0.0,
                 values: dict[str, float] | None = None,
                 force_sensor: dict | None = None, friction: str = "soft"):
        self.seed = as_seed(seed)
        self.friction = check_name(friction, FRICTIONS, "friction")
        self.subject = check_name(subject, SUBJECTS, "subject")
        self.mode = check_name(mode, MODES, "mode")
        g = as_vector(gravity_hand, 3, "gravity_hand", "m/s²")
        if float(np.linalg.norm(g)) > MAX_GRAVITY:
            raise InvalidInputError(f"gravity_hand must be at most {MAX_GRAVITY:g} m/s², got "
                                    f"|g| = {float(np.linalg.norm(g)):.6g} m/s²")
        self.gravity_hand = g.copy()
        settle = as_float(settle, "settle", "s", lo=0.0, hi=MAX_SETTLE)
        self.object = None if obj is None else object_spec_fields(obj)
        if obj_pose is None:
            T = np.eye(4)
            T[:3, 3] = (0.1, 0.05, 0.0)
        else:
            if self.object is None:
                raise InvalidInputError("obj_pose needs an object (obj=...)")
            T = rigid_transform(obj_pose, "obj_pose", tol=1e-6)
            if np.max(np.abs(T[:3, 3])) > 0.5:
                raise InvalidInputError(f"obj_pose must put the object within 0.5 m of the hand, "
                                        f"got {T[:3, 3].tolist()} m")
        self.obj_pose = T.copy()
        self.force_sensor = _plates(force_sensor, self.object)
        v = sample_hand_parameters(self.seed, subject=self.subject)
        override_values(v, values, "hand-plant")
        as_float(v["timestep"], "values['timestep']", "s", lo=MIN_TIMESTEP, hi=CONTROL_DT)
        self.values = v
        self.substeps = int(round(CONTROL_DT / v["timestep"]))
        if abs(self.substeps * v["timestep"] - CONTROL_DT) > 1e-12:  # a step is one period
            raise InvalidInputError(f"values['timestep'] must divide the {1e3 * CONTROL_DT:g} "
                                    f"ms control period, got {v['timestep']!r} s")
        self._period = self.substeps * v["timestep"]  # [s] simulated per step()
        start = self._start_posture(exo)

        self.model, self.braced = _build(v, subject=self.subject, mode=self.mode, gravity=g,
                                         obj=self.object, T=T, plates=self.force_sensor)
        if self.friction == "no_slip":
            self.model.opt.impratio = NO_SLIP_IMPRATIO
            self.model.opt.noslip_iterations = NO_SLIP_ITERATIONS
        self.data = mujoco.MjData(self.model)
        self._names = _joint_names(self.model, self.mode)
        self._qadr = {mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_JOINT, j):
                      int(self.model.jnt_qposadr[j]) for j in range(self.model.njnt)}
        self._dadr = {mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_JOINT, j):
                      int(self.model.jnt_dofadr[j]) for j in range(self.model.njnt)}
        self._layout = _layout(self.model, self._names)
        self._reader = None  # what each read indexes (_Reader), built on the first
        self._urdf_sensors = None  # the URDF joints' position sensors (urdf_positions)
        self._motors = [f"motor_{f}_{k}" for f in FINGERS for k in ACTUATED[self.mode][f]]
        self._sea = [f"{f}_{k}" for f in FINGERS for k in ACTUATED[self.mode][f]]
        w = 2.0 * math.pi * v["motor_bandwidth_hz"]
        self._ki = v["motor_drive_integral"] * w * CONTROL_DT
        self._windup = v["motor_torque_limit"] / (v["motor_inertia"] * w * w)
        self._limits = (v["motor_lower"], v["motor_upper"])
        self._errors = self._sensor_errors()
        self._assemble(start)
        self._center_cables()
        self._initial = (self.data.qpos.copy(), self._command.copy())
        self.reset(settle=settle)

    # ------------------------------------------------------------------ public
    def __repr__(self) -> str:
        v = self.values
        attach = ("rigidly attached" if self.subject == "testbed" else
                  f"straps {min(x for k, x in v.items() if k.startswith('strap_stiffness_')):.0f}-"
                  f"{max(x for k, x in v.items() if k.startswith('strap_stiffness_')):.0f} N/m")
        obj = ("no object" if self.object is None else
               f"{self.object['shape']} {self.object['mass'] * 1e3:.0f} g, "
               f"mu={self.object['friction']:g}")
        return (f"HandPlant(seed={self.seed}, subject={self.subject!r}, mode={self.mode!r}, "
                f"motors={len(self._motors)}, loops={self.model.neq - self._n_other_eq}, "
                f"{attach}, {obj}, friction={self.friction!r}, timestep={v['timestep']:g} s)")

    @property
    def timestep(self) -> float:
        """Simulated time one :meth:`step` advances: the 1 kHz control period [s]."""
        return CONTROL_DT

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return float(self.data.time)

    @property
    def joint_names(self) -> dict[str, dict[str, tuple[str, ...]]]:
        """Field (``"motor"``, ``"exo"``, ``"finger"``) → finger → joint names, in reading order."""
        return {field: dict(per) for field, per in self._names.items()}

    @property
    def actuated(self) -> dict[str, tuple[str, ...]]:
        """Finger → its actuated exo joints (one motor and one SEA each)."""
        return {f: tuple(f"{f}_exo_{k}" for k in ACTUATED[self.mode][f]) for f in FINGERS}

    def reset(self, *, settle: float = 0.0) -> HandMeasurement:
        """Back to the assembled start posture (object held, motors centred), noise re-seeded."""
        settle = as_float(settle, "settle", "s", lo=0.0, hi=MAX_SETTLE)
        mujoco.mj_resetData(self.model, self.data)
        qpos, command = self._initial
        self.data.qpos[:] = qpos
        self._command = command.copy()
        self._integral = np.zeros_like(command)
        self.data.ctrl[:] = command
        if self._hold_eq >= 0:
            self.data.eq_active[self._hold_eq] = 1
        self._noise = np.random.default_rng([self.seed, 23])
        mujoco.mj_forward(self.model, self.data)
        return self.settle(settle)

    def step(self, commands: dict | None = None) -> HandMeasurement:
        """Advance one control period with motor position set-points [rad].

        Parameters
        ----------
        commands : dict, optional
            Finger name → its motors' set-points [rad], one per actuated exo joint in the order
            of :attr:`actuated`; fingers left out (or ``None``) hold their last command. Each
            set-point is clamped to the motor limits (as the lab's code does).

        Returns
        -------
        HandMeasurement
        """
        if commands is not None:
            if not isinstance(commands, dict):
                raise InvalidInputError(f"commands must be a dict of finger name to motor "
                                        f"set-points [rad], got {type(commands).__name__}")
            lo, hi = self._limits
            start = 0
            new = self._command.copy()
            for f in FINGERS:
                n = len(ACTUATED[self.mode][f])
                if f in commands and commands[f] is not None:
                    c = as_vector(commands[f], n, f"commands[{f!r}]", "rad")
                    new[start:start + n] = np.clip(c, lo, hi)
                start += n
            for f in commands:
                check_name(f, FINGERS, "finger in commands")
            self._command = new
        self._drive()
        self._advance()
        return self._read()

    def settle(self, seconds: float) -> HandMeasurement:
        """Simulate ``seconds`` [s] with the motors holding their last command."""
        seconds = as_float(seconds, "seconds", "s", lo=0.0, hi=MAX_SETTLE)
        for _ in range(int(round(seconds / CONTROL_DT))):
            self._drive()
            self._advance()
        return self._read()

    def motor_centers(self) -> dict[str, np.ndarray]:
        """Motor angles that put every SEA mid dead band at the present exo angles [rad]."""
        out, i = {}, 0
        for f in FINGERS:
            n = len(ACTUATED[self.mode][f])
            out[f] = np.array([self._center(name) for name in self._sea[i:i + n]])
            i += n
        return out

    def object_gaps(self, fingers=FINGERS) -> dict[str, float]:
        """Each finger's clearance from the object (and its plates) now [m] (a set-up check).

        The smallest of MuJoCo's signed distances (:func:`mujoco.mj_geomDistance`, searched
        to 5 cm) between the colliding geoms of the finger's bodies (``<finger>_*``) and the
        object's; negative where they overlap. The plant's true geometry: for placing a
        task's object, not a sensor reading.
        """
        if self._layout.object_body < 0:
            raise InvalidInputError("object_gaps needs an object (obj=...)")
        m, d = self.model, self.data
        for f in fingers:
            check_name(f, FINGERS, "finger")
        mujoco.mj_forward(m, d)
        name = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, int(b)) or ""
                for b in m.geom_bodyid]
        obj = [g for g in range(m.ngeom) if name[g] == "object" or name[g].startswith("plate_")]
        out = {}
        for f in fingers:
            geoms = [g for g in range(m.ngeom) if name[g].startswith(f"{f}_")
                     and m.geom_contype[g]]
            out[f] = min(float(mujoco.mj_geomDistance(m, d, g, o, 0.05, None))
                         for g in geoms for o in obj)
        return out

    def release_object(self) -> None:
        """Let go of the object: from now on only the hand and gravity hold it."""
        if self._hold_eq >= 0:
            self.data.eq_active[self._hold_eq] = 0

    def push_object(self, force: np.ndarray | None) -> None:
        """Push the object at its centre of mass with a constant force [N] (hand frame), or stop.

        Applied through MuJoCo's ``xfrc_applied`` (no moment about the centre of mass); at
        most :data:`MAX_PUSH` a component. A refused force leaves the current push on.
        """
        b = self._layout.object_body
        if b < 0:
            raise InvalidInputError("push_object needs an object (obj=...)")
        # checked first: a refused force leaves the push that was on
        f = None if force is None else as_vector(force, 3, "force", "N")
        if f is not None and float(np.max(np.abs(f))) > MAX_PUSH:
            raise InvalidInputError(f"force must be within ±{MAX_PUSH:g} N a component (a push "
                                    f"on a hand-held object), got {f.tolist()}")
        self.data.xfrc_applied[b] = 0.0
        if f is not None:
            self.data.xfrc_applied[b, :3] = f

    def closure_residuals(self) -> dict[str, float]:
        """Distance between each closed loop's two closing frames [m], by ``<finger>_<loop>``."""
        d = self.data
        return {name: float(np.linalg.norm(d.xpos[b1] - d.xpos[b2]))
                for name, (b1, b2) in self._loop_bodies.items()}

    def loop_forces(self) -> dict[str, float]:
        """Magnitude of each loop's constraint force [N] (MuJoCo's ``efc_force``)."""
        d = self.data
        out = {}
        for name, eq in self._loop_eq.items():
            rows = np.flatnonzero((d.efc_type[:d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY)
                                  & (d.efc_id[:d.nefc] == eq))
            out[name] = float(np.linalg.norm(d.efc_force[rows]))
        return out

    def joint_positions(self, names: tuple[str, ...]) -> np.ndarray:
        """Simulated positions of joints by name [rad or m]."""
        try:
            return np.array([self.data.qpos[self._qadr[n]] for n in names])
        except KeyError as exc:
            raise InvalidInputError(f"the hand plant has no joint {exc.args[0]!r}") from None

    def measure(self) -> HandMeasurement:
        """The sensor readings now, without stepping (fresh noise)."""
        return self._read()

    @property
    def urdf_joints(self) -> tuple[str, ...]:
        """The joints of ``urdf/hand_exo.urdf`` in the plant, in MuJoCo's order.

        Finger, exo and passive loop joints (the names the URDF gives them; the braced thumb
        joint is ``fixed`` there); the motors and the object's free joint are the plant's own.
        :meth:`urdf_positions` gives their positions as a viewer shows them on the URDF.
        """
        m = self.model
        own = {*self._motors, "object"}
        names = (mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(m.njnt))
        return tuple(n for n in names if n not in own)

    def urdf_positions(self) -> np.ndarray:
        """:attr:`urdf_joints`' positions [rad, m] at the instant the sensors read (true).

        MuJoCo's joint-position sensors, computed with the pads' motion capture and the
        geoms' poses at the start of the last physics step, so a frame made of them is one
        instant (``data.qpos`` is one integration step later: 0.3 mm apart at the index pad
        when the fingers move, measured).
        """
        if self._urdf_sensors is None:
            m = self.model
            self._urdf_sensors = np.array([int(m.sensor(f"q_{j}").adr[0])
                                           for j in self.urdf_joints])
        return self.data.sensordata[self._urdf_sensors].copy()

    def object_geoms(self) -> list[SceneGeom]:
        """The object's collision geoms now, hand frame (the load-cell plates among them).

        Empty without an object. For a viewer: MuJoCo's own shapes at MuJoCo's own poses.
        """
        m, d = self.model, self.data
        kinds = {int(mujoco.mjtGeom.mjGEOM_BOX): "box", int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere",
                 int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule",
                 int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder",
                 int(mujoco.mjtGeom.mjGEOM_ELLIPSOID): "ellipsoid",
                 int(mujoco.mjtGeom.mjGEOM_MESH): "mesh"}
        out = []
        for g in sorted(self._layout.object_geoms):
            T = np.eye(4)
            T[:3, :3] = d.geom_xmat[g].reshape(3, 3)
            T[:3, 3] = d.geom_xpos[g]
            kind = kinds.get(int(m.geom_type[g]))
            if kind is None:  # (the plant builds none of the others)
                continue
            vertices = faces = None
            if kind == "mesh":
                mesh = int(m.geom_dataid[g])
                va, vn = int(m.mesh_vertadr[mesh]), int(m.mesh_vertnum[mesh])
                fa, fn = int(m.mesh_faceadr[mesh]), int(m.mesh_facenum[mesh])
                vertices = m.mesh_vert[va:va + vn].copy()
                faces = m.mesh_face[fa:fa + fn].copy()
            out.append(SceneGeom(kind, m.geom_size[g].copy(), T, vertices, faces))
        return out

    # ------------------------------------------------------------------ internals
    def _start_posture(self, exo: dict | None) -> dict[str, float]:
        v, hold = self.values, {}
        if exo is not None and not isinstance(exo, dict):
            raise InvalidInputError(f"exo must be a dict of finger name to exo angles [rad], got "
                                    f"{type(exo).__name__}")
        for f in exo or {}:
            check_name(f, FINGERS, "finger in exo")
        for f in FINGERS:
            kinds = ACTUATED[self.mode][f]
            if exo is not None and f in exo:
                q = as_vector(exo[f], len(kinds), f"exo[{f!r}]", "rad")
                if np.max(np.abs(q)) > math.pi:
                    raise InvalidInputError(f"exo[{f!r}] must be angles within ±π [rad], got "
                                            f"{q.tolist()}")
            else:
                q = [v[f"sea_rest_{f}_{k}"] for k in kinds]
            hold.update({f"{f}_exo_{k}": float(x) for k, x in zip(kinds, q, strict=True)})
        return hold

    def _sensor_errors(self) -> dict[str, np.ndarray]:
        v = self.values
        out = {}
        for field, key in (("exo", "exo_sensor_offset"), ("finger", "finger_sensor_offset")):
            offs = []
            for f in FINGERS:
                for name in self._names[field][f]:
                    kind = name.removeprefix(f"{f}_exo_").removeprefix(f"{f}_")
                    offs.append(v[f"{key}_{f}_{kind}"])
            out[field] = np.array(offs)
        return out

    @property
    def _hold_eq(self) -> int:
        return int(self.model.eq("object_hold").id) if self._layout.object_body >= 0 else -1

    @property
    def _n_other_eq(self) -> int:
        return self.model.neq - len(self._loop_eq)

    @property
    def _loop_eq(self) -> dict[str, int]:
        m = self.model
        return {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_EQUALITY, i).removeprefix("loop_"): i
                for i in range(m.neq)
                if mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_EQUALITY, i).startswith("loop_")}

    @property
    def _loop_bodies(self) -> dict[str, tuple[int, int]]:
        m = self.model
        return {name: (int(m.body(f"closing_{name}_1").id), int(m.body(f"closing_{name}_2").id))
                for name in self._loop_eq}

    def _drive(self) -> None:
        """The drives' outer loop: set-point = command + a bounded integral of the error."""
        q = self.data.qpos[self._layout.motor_qpos]
        self._integral = np.clip(self._integral + self._ki * (self._command - q),
                                 -self._windup, self._windup)
        self.data.ctrl[:] = self._command + self._integral

    def _advance(self) -> None:
        start = self.data.time
        mujoco.mj_step(self.model, self.data, nstep=self.substeps)
        # MuJoCo resets a diverged state (bad accelerations, positions or velocities) to the
        # start, its qpos then finite: the clock, set back, says so
        if (abs(self.data.time - start - self._period) > 1e-9
                or not np.isfinite(self.data.qpos).all()):
            raise AssemblyError(f"hand plant (seed {self.seed}): the simulation diverged "
                                f"(MuJoCo reset its state)")

    def _center(self, sea: str) -> float:
        m, v = self.model, self.values
        t = m.tendon(f"sea_{sea}").id
        lo, hi = m.tendon_lengthspring[t]
        e = self.data.qpos[self._qadr[sea.replace("_", "_exo_", 1)]]
        return float((0.5 * (lo + hi) + v[f"pulley_{sea}"] * e) / v["pulley_motor"])

    def _center_cables(self) -> None:
        """Motors where the SEA tendons sit mid dead band; servos commanded to hold there."""
        command = np.array([self._center(s) for s in self._sea])
        self.data.qpos[self._layout.motor_qpos] = command
        self._command = command
        mujoco.mj_forward(self.model, self.data)

    def _assemble(self, hold: dict[str, float]) -> None:
        """Close every loop with the actuated exo joints at ``hold`` [rad].

        By continuation from the URDF's zero configuration (assembled): the held joints walk to
        their targets in steps of at most :data:`ASSEMBLY_STEP`, each closed by Gauss–Newton on
        the closing-frame gaps and the joint equalities (the plant's own solver).
        """
        start = {n: float(self.data.qpos[self._qadr[n]]) for n in hold}
        span = max(abs(x - start[k]) for k, x in hold.items())
        n = max(1, math.ceil(span / ASSEMBLY_STEP))
        for i in range(0, n + 1):
            self._close({k: start[k] + i / n * (x - start[k]) for k, x in hold.items()})

    def _close(self, hold: dict[str, float]) -> None:
        m, d = self.model, self.data
        for name, value in hold.items():
            d.qpos[self._qadr[name]] = value
        if self.braced:
            d.qpos[self._qadr[BRACED]] = self.values["thumb_brace"]
        fixed = {*hold, *self._motors, BRACED, "object"}
        free = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(m.njnt)]
        free = [n for n in free if n not in fixed]
        cols = np.array([self._dadr[n] for n in free])
        adrs = np.array([self._qadr[n] for n in free])
        bodies = list(self._loop_bodies.values())
        couplings = [(self._dadr[f"{f}_dip"], self._dadr[f"{f}_pip"], self._qadr[f"{f}_dip"],
                      self._qadr[f"{f}_pip"]) for f in ("index", "middle")
                     if self.mode == "built"]
        k = self.values["dip_coupling"]
        jp1, jp2 = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        for _ in range(60):
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            r = [d.xpos[b1] - d.xpos[b2] for b1, b2 in bodies]
            rows = []
            for b1, b2 in bodies:
                mujoco.mj_jacBody(m, d, jp1, None, b1)
                mujoco.mj_jacBody(m, d, jp2, None, b2)
                rows.append((jp1 - jp2)[:, cols])
            for dd, dp, qd, qp in couplings:
                r.append(np.array([d.qpos[qd] - k * d.qpos[qp]]))
                row = np.zeros((1, m.nv))
                row[0, dd], row[0, dp] = 1.0, -k
                rows.append(row[:, cols])
            res = np.concatenate(r)
            if np.max(np.abs(res)) < 1e-13:
                break
            dx = np.linalg.lstsq(np.vstack(rows), -res, rcond=None)[0]
            d.qpos[adrs] += dx
        else:
            raise AssemblyError(f"hand plant (seed {self.seed}): the loops do not close with "
                                f"the exo joints at {hold} (residual {np.max(np.abs(res)):.3g} m)")
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)

    def _read(self) -> HandMeasurement:
        """The sensors at this instant, with their noise and quantisation.

        One noise draw per read (the same numbers as one draw per sensor: numpy's Generator
        draws normals in sequence), the sensors read by one index array per field, and the
        contacts summed in one pass over MuJoCo's contact array (each sum in contact order).
        """
        v, d, lay = self.values, self.data, self._layout
        sd = d.sensordata
        r = self._reader
        if r is None:
            r = self._reader = _Reader(lay)
        enc, step, sigma = v["motor_encoder_step"], v["joint_sensor_step"], v["joint_sensor_noise"]
        mocap = v["mocap_noise"]
        pad_forces, other, plate_true = self._contact_sums()
        z = self._noise.normal(size=r.draws)
        out, true = {}, {}
        for field in ("motor", "exo", "finger"):
            allv = sd[r.index[field]]
            if field == "motor":
                meas = np.round(allv / enc) * enc
            else:
                a, b = r.noise[field]
                noisy = allv + self._errors[field] + sigma * z[a:b]
                meas = np.round(noisy / step) * step
            out[field] = {f: meas[i:j] for f, i, j in r.cuts[field]}
            true[field] = {f: allv[i:j] for f, i, j in r.cuts[field]}
        pads_all = sd[r.index["pad"]]
        true_pads = {f: pads_all[i:j] for f, i, j in r.cuts["pad"]}
        a = r.noise["pad"][0]
        pads = {f: true_pads[f] + mocap * z[a + i:a + j] for f, i, j in r.cuts["pad"]}
        if plate_true is None:
            plate_noisy = None
        else:
            a = r.noise["plates"][0]
            plate_noisy = {f: x + FORCE_NOISE * z[a + 3 * k:a + 3 * k + 3]
                           for k, (f, x) in enumerate(plate_true.items())}
        if lay.object_body >= 0:
            T = np.eye(4)
            T[:3, 3] = sd[lay.sensor["object_pos"]]
            quat = sd[lay.sensor["object_quat"]]
            R = np.zeros(9)
            mujoco.mju_quat2Mat(R, quat)
            T[:3, :3] = R.reshape(3, 3)
            Tm = T.copy()
            a = r.noise["object"][0]
            Tm[:3, 3] += mocap * z[a:a + 3]
        else:
            T = Tm = None
        return HandMeasurement(
            time=float(d.time), motor=out["motor"], exo=out["exo"], finger=out["finger"],
            pads=pads, object_pose=Tm, pad_forces=pad_forces, other_force=other,
            true_motor=true["motor"], true_exo=true["exo"], true_finger=true["finger"],
            true_pads=true_pads, true_object_pose=T, object_force=plate_noisy,
            true_object_force=plate_true)

    def _contact_sums(self):
        """(forces on the object from each distal segment, from the rest, on each plate) [N].

        One pass over MuJoCo's contacts (their geoms and frames read as arrays), each
        contact's force (:func:`mujoco.mj_contactForce`, the force geom1 exerts on geom2 in
        the contact frame, whose first row is the normal from geom1 to geom2) computed once
        and added, in contact order, to the sums it belongs to. A rigid load cell in statics
        reads the contact forces on its plate, so the plates' sums are the load cells (MuJoCo's
        ``force`` sensor on the jointless plate read tens of newtons with nothing touching it,
        so it is not used).
        """
        m, d, lay = self.model, self.data, self._layout
        pads = {f: np.zeros(3) for f in FINGERS}
        other = np.zeros(3)
        plates = lay.plates
        plate = None if plates is None else {f: np.zeros(3) for f in plates}
        geoms = lay.object_geoms
        ncon = d.ncon
        if not ncon or (not geoms and plates is None):
            return pads, other, plate
        r = self._reader
        if r is None:
            r = self._reader = _Reader(lay)
        contact = d.contact
        g1, g2 = contact.geom1.tolist(), contact.geom2.tolist()
        frames = contact.frame
        owner, plate_owner, body = r.pad_owner, r.plate_owner, m.geom_bodyid
        f6 = np.zeros(6)
        for i in range(ncon):
            a, b = g1[i], g2[i]
            on1, on2 = a in geoms, b in geoms
            p = None if plate_owner is None else plate_owner.get(b, plate_owner.get(a))
            if not (on1 or on2) and p is None:
                continue
            mujoco.mj_contactForce(m, d, i, f6)
            world = frames[i].reshape(3, 3).T @ f6[:3]  # the force geom1 exerts on geom2
            if on1 or on2:
                on_object = world if on2 else -world
                finger = owner.get(int(body[a if on2 else b]))
                if finger is None:
                    other += on_object
                else:
                    pads[finger] += on_object
            if p is not None:
                plate[p] += world if b in plate_owner else -world
        return pads, other, plate


class _Reader:
    """What :meth:`HandPlant._read` indexes each step, built on the first read.

    Per sensor field one index array into ``sensordata`` (the fingers in :data:`FINGERS`
    order) and each finger's slice of it; where each noise's numbers sit in the step's one
    draw (the order the sensors were drawn one by one: exo, finger, pads, plates, object).
    """

    def __init__(self, lay: _Layout):
        self.index, self.cuts, self.noise = {}, {}, {}
        n = 0
        for field in ("motor", "exo", "finger", "pad"):
            idx = [np.asarray(lay.sensor[field][f]).reshape(-1) for f in FINGERS]
            self.index[field] = np.concatenate(idx)
            ends = np.cumsum([0] + [len(i) for i in idx]).tolist()
            self.cuts[field] = list(zip(FINGERS, ends[:-1], ends[1:], strict=True))
            if field != "motor":
                self.noise[field] = (n, n + ends[-1])
                n += ends[-1]
        if lay.plates is not None:
            self.noise["plates"] = (n, n + 3 * len(lay.plates))
            n += 3 * len(lay.plates)
        if lay.object_body >= 0:
            self.noise["object"] = (n, n + 3)
            n += 3
        self.draws = n
        self.pad_owner = {b: f for f, b in lay.pad_bodies.items()}
        self.plate_owner = (None if lay.plates is None
                            else {geom: f for f, (geom, _) in lay.plates.items()})


# ---------------------------------------------------------------------- model building
def _urdf_spec() -> mujoco.MjSpec:
    text = assets.urdf_path("hand_exo").read_text(encoding="utf-8")
    extra = ('<mujoco><compiler fusestatic="false" discardvisual="true" angle="radian"/>'
             '</mujoco>')
    text, n = re.subn(r"(<robot\b[^>]*>)", lambda mm: mm.group(1) + extra, text, count=1)
    if n != 1:
        raise ModelError("hand_exo.urdf: no <robot> element")
    return mujoco.MjSpec.from_string(text)


def _lengthen(body, error: float) -> None:
    """Move a body along its offset from its parent by ``error`` [m] (a segment length error)."""
    pos = np.asarray(body.pos, dtype=float)
    norm = float(np.linalg.norm(pos))
    if norm > 1e-9:
        body.pos = pos + error * pos / norm


def _build(v: dict[str, float], *, subject: str, mode: str, gravity: np.ndarray,
           obj: dict | None, T: np.ndarray, plates: dict | None = None
           ) -> tuple[mujoco.MjModel, bool]:
    spec = _urdf_spec()
    spec.option.timestep = v["timestep"]
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.gravity = gravity
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    joints = {j.name for j in spec.joints}
    braced = BRACED in joints  # fixed in the shipped URDF; revolute in one that leaves it here
    required = {f"{f}_exo_{k}" for f in FINGERS for k in EXO_KINDS[f]}
    if not required <= joints:
        raise ModelError(f"hand_exo.urdf lacks exo joints: {sorted(required - joints)}")

    if mode == "built":
        for f in ("index", "middle"):
            spec.delete(spec.body(f"{f}_exo_dip_link"))  # the DIP four-bar: DIP coupled instead
            spec.delete(spec.joint(f"{f}_mcp_abad"))  # held at built_abad (0: the URDF's zero)
        if v["built_abad"] != 0.0:
            raise InvalidInputError("built_abad other than 0 is not modelled (the URDF's zero)")

    ct = v["contact_timeconst"]
    for geom in spec.geoms:
        body = geom.parent.name
        if "_exo_" in body or body.startswith("closing_"):
            geom.contype, geom.conaffinity = 0, 0  # the exo's links touch nothing
        else:  # palm and phalanges: they touch the object only
            geom.contype, geom.conaffinity = 1, 0
            geom.condim, geom.friction = 3, [0.0, 0.0, 0.0]  # the object's μ rules (max)
            geom.solref = [ct, 1.0]

    # Geometry as worn: segment lengths and the exo's base placement.
    segments = {"index": ("index_intermediate", "index_distal"),
                "middle": ("middle_intermediate", "middle_distal"),
                "thumb": ("thumb_mcp_link", "thumb_distal")}
    for f, (first, second) in segments.items():
        _lengthen(spec.body(first), v[f"proximal_error_{f}"])
        _lengthen(spec.body(second), v[f"middle_error_{f}"])
        crank = spec.body(f"{f}_exo_crank_base")
        crank.pos = np.asarray(crank.pos) + np.array([v[f"mount_dx_{f}"], v[f"mount_dy_{f}"], 0.0])

    finger_joints = [f"{f}_{k}" for f in FINGERS for k in FINGER_KINDS[f]
                     if f"{f}_{k}" in {j.name for j in spec.joints}]
    for name in finger_joints:
        j = spec.joint(name)
        j.stiffness = [v[f"finger_stiffness_{name}"], 0.0, 0.0]
        j.springref = v[f"finger_rest_{name}"]
        j.damping = [v[f"finger_damping_{name}"], 0.0, 0.0]
        j.frictionloss = v[f"finger_friction_{name}"]
        j.armature = v["finger_armature"]
        j.solref_limit = [v["stop_timeconst"], 1.0]
    for j in spec.joints:
        if "_exo_" in j.name:
            j.armature = v["exo_armature"]
            j.solref_limit = [v["stop_timeconst"], 1.0]

    # Motors, SEA tendons with the cable's dead band, sheath friction.
    w = 2.0 * math.pi * v["motor_bandwidth_hz"]
    inertia, rm = v["motor_inertia"], v["pulley_motor"]
    for f in FINGERS:
        for kind in ACTUATED[mode][f]:
            name, joint = f"motor_{f}_{kind}", f"{f}_exo_{kind}"
            body = spec.worldbody.add_body(name=name + "_rotor", pos=[-0.3, 0.0, 0.0])
            body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.005, 0, 0], contype=0,
                          conaffinity=0, mass=1e-3)
            body.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1],
                           armature=inertia)
            act = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
            act.set_to_position(kp=inertia * w * w, kv=2.0 * inertia * w)
            act.ctrllimited = False  # the limits act on the command (HandPlant.step)
            act.forcelimited = True
            act.forcerange = [-v["motor_torque_limit"], v["motor_torque_limit"]]
            j = f"{f}_{kind}"
            rj, c, a = v[f"pulley_{j}"], v[f"backlash_{j}"], v[f"backlash_asymmetry_{j}"]
            center = rm * v[f"motor_offset_{j}"] - rj * v[f"sea_rest_{j}"]
            sea = spec.add_tendon(name=f"sea_{j}")
            sea.wrap_joint(name, rm)
            sea.wrap_joint(joint, -rj)
            sea.stiffness = [2.0 * v[f"spring_{j}"], 0.0, 0.0]  # two springs on the cable
            sea.springlength = [center - rm * c * (1.0 - a), center + rm * c * (1.0 + a)]
            sheath = spec.add_tendon(name=f"sheath_{j}")
            sheath.wrap_joint(joint, rj)
            sheath.frictionloss = v[f"cable_pretension_{j}"] * (
                1.0 - math.exp(-v[f"sheath_mu_{j}"] * v[f"sheath_wrap_{j}"]))

    # Sensors: encoders, motion capture of the pads and the object.
    present = {j.name for j in spec.joints}
    for j in sorted(present):
        spec.add_sensor(name=f"q_{j}", type=mujoco.mjtSensor.mjSENS_JOINTPOS,
                        objtype=mujoco.mjtObj.mjOBJ_JOINT, objname=j)
    for f in FINGERS:
        spec.add_sensor(name=f"pad_{f}", type=mujoco.mjtSensor.mjSENS_FRAMEPOS,
                        objtype=mujoco.mjtObj.mjOBJ_XBODY, objname=f"{f}_pad",
                        reftype=mujoco.mjtObj.mjOBJ_XBODY, refname="hand")

    if obj is not None:
        _add_object(spec, obj, T, ct, plates)

    # Loops: connect equalities at the closing frames.
    for f in FINGERS:
        for loop in LOOPS[mode][f]:
            eq = spec.add_equality(name=f"loop_{f}_{loop}", type=mujoco.mjtEq.mjEQ_CONNECT,
                                   objtype=mujoco.mjtObj.mjOBJ_BODY,
                                   name1=f"closing_{f}_{loop}_1", name2=f"closing_{f}_{loop}_2")
            if subject == "testbed":
                eq.solimp = [0.99, 0.999, 0.001, 0.5, 2.0]
                eq.solref = [v["attachment_timeconst"], 1.0]
            else:
                eq.solimp = [0.9, 0.9, 0.001, 0.5, 2.0]
    if mode == "built":
        for f in ("index", "middle"):
            eq = spec.add_equality(name=f"dip_{f}", type=mujoco.mjtEq.mjEQ_JOINT,
                                   name1=f"{f}_dip", name2=f"{f}_pip")
            eq.data = [0.0, v["dip_coupling"]] + [0.0] * 10
            eq.solref = [2.0 * v["timestep"] * 4, 1.0]
    if braced:
        eq = spec.add_equality(name="thumb_brace", type=mujoco.mjtEq.mjEQ_JOINT, name1=BRACED)
        eq.data = [v["thumb_brace"]] + [0.0] * 11
        eq.solref = [2.0 * v["timestep"] * 4, 1.0]
    try:
        model = spec.compile()
    except ValueError as exc:  # (a mesh file MuJoCo cannot read, after the checks above)
        raise InvalidInputError(f"the hand plant does not compile in MuJoCo: {exc}") from exc
    for i in range(model.neq):  # both anchors at the closing bodies' origins
        if model.eq_type[i] == mujoco.mjtEq.mjEQ_CONNECT:
            model.eq_data[i, :6] = 0.0
    if subject == "human":
        _soften_loops(model, v)
    return model, braced


def _plates(force_sensor, obj: dict | None) -> dict | None:
    """Check ``force_sensor``: finger name → (point, unit normal, unit edge axis in the face).

    In the object frame [m]; the edge axis is the given axis's component in the face, or None
    without one (:func:`_add_object` then takes the object's z, or x where the normal is
    within 26° of z).
    """
    if force_sensor is None:
        return None
    if not isinstance(force_sensor, dict) or not force_sensor:
        raise InvalidInputError(f"force_sensor must be a dict of finger name to (point, normal) "
                                f"in the object frame [m], got {force_sensor!r}")
    if obj is None:
        raise InvalidInputError("force_sensor needs an object (obj=...) to carry the plates")
    out = {}
    for f, where in force_sensor.items():
        check_name(f, FINGERS, "finger in force_sensor")
        if not isinstance(where, (tuple, list)) or len(where) not in (2, 3):
            raise InvalidInputError(f"force_sensor[{f!r}] must be (point, normal) or (point, "
                                    f"normal, axis), got {where!r}")
        point = as_vector(where[0], 3, f"force_sensor[{f!r}] point", "m")
        normal = as_vector(where[1], 3, f"force_sensor[{f!r}] normal")
        if np.max(np.abs(point)) > 0.2:
            raise InvalidInputError(f"force_sensor[{f!r}] point must lie within 0.2 m of the "
                                    f"object's frame, got {point.tolist()} m")
        norm = float(np.linalg.norm(normal))
        if abs(norm - 1.0) > 1e-6:
            raise InvalidInputError(f"force_sensor[{f!r}] normal must be a unit vector, got "
                                    f"|n| = {norm:.6g}")
        normal = normal / norm
        if len(where) == 2:  # the plate's edges from the object's z (x): _add_object
            out[f] = (point.copy(), normal, None)
            continue
        axis = as_vector(where[2], 3, f"force_sensor[{f!r}] axis")
        size = float(np.max(np.abs(axis)))
        if not 1e-9 <= size <= 1e3:  # (|axis| of 1e308-sized input would overflow)
            raise InvalidInputError(f"force_sensor[{f!r}] axis must be a non-zero direction, "
                                    f"each component within ±1e3 and the largest at least "
                                    f"1e-9, got {axis.tolist()}")
        axis = axis / size
        edge = axis - (axis @ normal) * normal  # its component in the face
        if not float(np.linalg.norm(edge)) > 0.1 * float(np.linalg.norm(axis)):
            raise InvalidInputError(f"force_sensor[{f!r}] axis must lie in the plate's face "
                                    f"(at most 84° from it), got {where[2]!r} for normal "
                                    f"{normal.tolist()}")
        out[f] = (point.copy(), normal, edge / np.linalg.norm(edge))
    return out


def _add_object(spec: mujoco.MjSpec, obj: dict, T: np.ndarray, ct: float,
                plates: dict | None = None) -> None:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, T[:3, :3].reshape(-1))
    body = spec.worldbody.add_body(name="object", pos=T[:3, 3], quat=quat)
    body.add_freejoint(name="object")
    body.explicitinertial = True
    body.mass = obj["mass"]
    body.ipos = obj["com"]
    j = obj["inertia"]
    body.fullinertia = [j[0, 0], j[1, 1], j[2, 2], j[0, 1], j[0, 2], j[1, 2]]
    geom = body.add_geom(name="object", contype=0, conaffinity=1, condim=3,
                         friction=[obj["friction"], CONTACT_TORSION, 1e-4], solref=[ct, 1.0],
                         mass=0.0)
    types = {"sphere": mujoco.mjtGeom.mjGEOM_SPHERE, "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
             "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE, "box": mujoco.mjtGeom.mjGEOM_BOX,
             "ellipsoid": mujoco.mjtGeom.mjGEOM_ELLIPSOID, "mesh": mujoco.mjtGeom.mjGEOM_MESH}
    geom.type = types[obj["shape"]]
    if obj["shape"] == "mesh":
        spec.add_mesh(name="object_mesh", file=str(obj["mesh_path"]))
        geom.meshname = "object_mesh"
    else:
        size = np.zeros(3)
        size[:obj["size"].size] = obj["size"]
        geom.size = size
    for finger, (point, normal, edge) in (plates or {}).items():
        # The plate's x axis is the outward normal, its z the edge direction (or the object's z,
        # x where the normal is near z); its face (x = +t/2) passes through point.
        t, w = PLATE_THICKNESS, PLATE_HALF_WIDTH
        if edge is None:
            helper = np.array([0.0, 0.0, 1.0]) if abs(normal[2]) < 0.9 else np.array([1.0, 0, 0])
            y = np.cross(helper, normal)
            y /= np.linalg.norm(y)
            R = np.column_stack([normal, y, np.cross(normal, y)])
        else:
            R = np.column_stack([normal, np.cross(edge, normal), edge])
        q = np.zeros(4)
        mujoco.mju_mat2Quat(q, R.reshape(-1))
        plate = body.add_body(name=f"plate_{finger}", pos=point - 0.5 * t * normal, quat=q)
        plate.explicitinertial = True
        plate.mass = PLATE_MASS
        plate.inertia = [PLATE_MASS * 2.0 * w * w / 3.0, PLATE_MASS * (t * t / 4 + w * w) / 3.0,
                         PLATE_MASS * (t * t / 4 + w * w) / 3.0]
        plate.add_geom(name=f"plate_{finger}", type=mujoco.mjtGeom.mjGEOM_BOX,
                       size=[0.5 * t, w, w], contype=0, conaffinity=1, condim=3,
                       friction=[obj["friction"], CONTACT_TORSION, 1e-4], solref=[ct, 1.0],
                       mass=0.0)
        plate.add_site(name=f"plate_{finger}", pos=[0, 0, 0])
    body.add_site(name="object_frame", pos=[0, 0, 0])
    spec.add_sensor(name="object_pos", type=mujoco.mjtSensor.mjSENS_FRAMEPOS,
                    objtype=mujoco.mjtObj.mjOBJ_SITE, objname="object_frame",
                    reftype=mujoco.mjtObj.mjOBJ_XBODY, refname="hand")
    spec.add_sensor(name="object_quat", type=mujoco.mjtSensor.mjSENS_FRAMEQUAT,
                    objtype=mujoco.mjtObj.mjOBJ_SITE, objname="object_frame",
                    reftype=mujoco.mjtObj.mjOBJ_XBODY, refname="hand")
    # Held where obj_pose puts it (a hand offering it) until release_object. The weld's point
    # is the object's origin (data[0:3], world coordinates; the relative pose from qpos0): the
    # spec's default data puts it 1 m away, (0, 1, 0), where the weld's softness let a held
    # 22 g block drift 13 mm in 0.1 s and swing off under contact. As stiff as the plant's
    # other held joints (brace, DIP coupling): 8 time steps.
    hold = spec.add_equality(name="object_hold", type=mujoco.mjtEq.mjEQ_WELD,
                             objtype=mujoco.mjtObj.mjOBJ_BODY, name1="object", name2="world")
    hold.data = list(T[:3, 3]) + [0.0] * 7 + [1.0, 0.0]  # anchor, relpose (qpos0), torquescale
    hold.solref = [8.0 * spec.option.timestep, 1.0]


def _soften_loops(model: mujoco.MjModel, v: dict[str, float]) -> None:
    """Size each loop's soft constraint so that its static stiffness is the strap's [N/m].

    As :mod:`exohand.testbed.plant` does it: with ``solref = (−k, −b)`` a soft equality row
    settles at r = d R f / k under a constraint force f (R its regulariser, d its impedance),
    so k = d R K_strap; b gives the damping ratio on the row's inertia 1/A_diag.
    """
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    for i in range(model.neq):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_EQUALITY, i)
        if not name.startswith("loop_"):
            continue
        rows = np.flatnonzero((data.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY)
                              & (data.efc_id == i))
        if rows.size == 0:
            raise AssemblyError(f"hand plant: loop equality {name} has no constraint rows")
        R = float(np.mean(data.efc_R[rows]))
        d = float(np.mean(data.efc_KBIP[rows, 2]))
        inv_mass = R * d / (1.0 - d)
        K = v[f"strap_stiffness_{name.removeprefix('loop_')}"]
        model.eq_solref[i] = [-d * R * K,
                              -d * R * 2.0 * v["strap_damping_ratio"] * math.sqrt(K / inv_mass)]


def _joint_names(model: mujoco.MjModel, mode: str) -> dict[str, dict[str, tuple[str, ...]]]:
    present = {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(model.njnt)}
    return {
        "motor": {f: tuple(f"motor_{f}_{k}" for k in ACTUATED[mode][f]) for f in FINGERS},
        "exo": {f: tuple(n for k in EXO_KINDS[f] if (n := f"{f}_exo_{k}") in present)
                for f in FINGERS},
        "finger": {f: tuple(n for k in FINGER_KINDS[f] if (n := f"{f}_{k}") in present)
                   for f in FINGERS},
    }


def _layout(model: mujoco.MjModel, names: dict) -> _Layout:
    def adr(sensor: str, n: int = 1) -> np.ndarray:
        a = int(model.sensor_adr[model.sensor(sensor).id])
        return np.arange(a, a + n)

    sensor: dict[str, dict] = {field: {f: np.concatenate(
        [adr(f"q_{n}") for n in per[f]]) if per[f] else np.zeros(0, dtype=int) for f in FINGERS}
        for field, per in names.items()}
    sensor["pad"] = {f: adr(f"pad_{f}", 3) for f in FINGERS}
    geoms, plates = frozenset(), None
    try:
        body, geom = int(model.body("object").id), int(model.geom("object").id)
        sensor["object_pos"], sensor["object_quat"] = adr("object_pos", 3), adr("object_quat", 4)
        qadr = int(model.jnt_qposadr[model.joint("object").id])
        geoms = frozenset([geom])
    except KeyError:
        body = geom = qadr = -1
    found = {f: f"plate_{f}" for f in FINGERS
             if _has(model, mujoco.mjtObj.mjOBJ_SITE, f"plate_{f}")}
    if found:
        plates = {f: (int(model.geom(n).id), int(model.site(n).id)) for f, n in found.items()}
        geoms = geoms | {int(model.geom(n).id) for n in found.values()}
    motor_qpos = np.array([int(model.jnt_qposadr[model.joint(n).id])
                           for f in FINGERS for n in names["motor"][f]])
    pad_bodies = {f: int(model.body(f"{f}_distal").id) for f in FINGERS}
    return _Layout(motor_qpos, sensor, pad_bodies, body, geom, qadr, geoms, plates)


def _has(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str) -> bool:
    return mujoco.mj_name2id(model, kind, name) >= 0
