"""Hand-level experiments: the grasp controller through the exo on the hand plant.

``hand_pinch_force`` (issue 22): a thumb–index pinch on an instrumented object, tracking a
pinch force along the contact normal

    f_d(t) = 1.25 N − 0.75 N · cos(2π t / 2 s),   0.5 … 2 N,

for :data:`PINCH_DURATION` after the close and the blend; scored from :data:`PINCH_SCORE_FROM`
on: the RMSE between each load cell's normal force (noisy) and f_d, the two fingers pooled.

The set-up (:func:`pinch_posture`, :func:`pinch_setup`)
-------------------------------------------------------
A pinch needs opposed contacts. The palmar pad points of this hand model cannot oppose: with
the thumb's CMC flexion at its 35° stop and its MCP ab/ad braced, the best the thumb and
index pad normals reach is ~139° apart (the grasp planner's 16 mm sphere pinch had ~105°).
The fingers' collision geometry is round, though: a distal segment touches a flat face with
whichever line of its capsule faces it, so the contact normal may roll about the segment's
axis away from the palmar direction. :func:`pinch_posture` finds finger angles (the models',
least squares from the grasp planner's pinch) where

* one normal n (thumb → index) is perpendicular to both distal axes: each capsule lies flat
  on its face, and the faces are parallel (n·n' = −1: opposed exactly);
* the capsule surface lines facing each other (at the pads' distance along each segment) are
  :data:`PINCH_GAP` apart along n: the object's thickness;
* each contact rolls at most :data:`PINCH_CONE` from its palmar direction, and every exo
  angle stays :data:`ROM_MARGIN` inside the module's covered ROM (:func:`exo_range`).

The object is a thin block between those two lines: a core and two load-cell plates
(``HandPlant(force_sensor=...)``), each face through its finger's contact point, each plate's
centre towards the fingertip (:func:`_plate_shift`) so that the last joint's ball clears it,
each square to its own finger's distal axis.
The search keeps every other phalanx (the URDF's collision shapes) :data:`CLEARANCE` off the
block (:func:`_clearances`). It is held there (grounded, as the seed's force sensor is on its
breadboard). The capsule radii come from the hand model (the pad points sit on the capsule
surface, at the radius); a test reads them from the plant's MuJoCo model and checks that they
agree. The fingers start at least :data:`OPENING` open on every flexion joint, opened further
until each is :data:`START_GAP` off the block, and close under the controller; the middle
finger holds its start posture (motors at their centres).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import NamedTuple

import numpy as np

from .._validate import as_float, check_name, positive
from ..control.controllers import MOTOR_LIMITS
from ..control.grasp import GraspContact, HandGraspController
from ..errors import AssemblyError, InvalidInputError, ModelError
from .hand_plant import CONTROL_DT, FINGERS, FRICTIONS, PLATE_HALF_WIDTH, PLATE_THICKNESS, HandPlant

__all__ = ["CALIBRATED", "PINCH_VARIANTS", "PinchPosture", "calibration_reference",
           "hand_pinch_force", "pinch_calibration", "pinch_plant", "pinch_posture",
           "pinch_setup", "start_gaps"]

PINCH_FINGERS = ("thumb", "index")
# The grasp planner's thumb–index pinch (tasks/grasp_pinch.toml, 16 mm sphere), rounded: the
# start of the posture search [deg].
PLAN_Q = {"thumb": (19.9, 20.0, 0.0, 25.1, -15.0), "index": (-9.9, 36.9, 40.5, 26.3)}
FREE = {"thumb": (0, 1, 3, 4), "index": (0, 1, 2, 3)}  # searched joints (thumb MCP ab/ad braced)
PINCH_GAP = 0.012  # [m] the object's thickness: a 12 mm instrumented block
PINCH_CONE = math.radians(50.0)  # [rad] largest roll of a contact from its palmar direction
# (45° leaves the roll 0.7° over and the thumb's proximal phalanx 0.1 mm short of CLEARANCE)
ROM_MARGIN = math.radians(5.0)  # [rad] every exo angle this far inside the covered ROM
CLEARANCE = 3e-3  # [m] every non-distal phalanx this far off the block at the posture (the
# test's 2 mm in the seeded plant, with 1 mm for the seeds' lengths and the sampling below)
CLEARANCE_SAMPLES = 41  # points along each shape's axis (≤ 1.2 mm apart: ≤ 0.6 mm error)
OPENING = math.radians(4.0)  # [rad] the start: every flexion joint at least this far open
OPENING_STEP = math.radians(1.0)  # [rad] the start's opening grows by this ...
START_GAP = 2e-3  # [m] ... until each finger is this far from the object (pinch_setup)
MAX_OPENING = math.radians(20.0)  # [rad] or the set-up fails (AssemblyError)
FLEXION = {"thumb": (1, 3, 4), "index": (1, 2, 3)}
PINCH_MEAN, PINCH_AMPLITUDE, PINCH_PERIOD = 1.25, 0.75, 2.0  # [N], [N], [s]: 0.5–2 N
PINCH_DURATION = 4.0  # [s] of force tracking after the blend (two periods)
MAX_PINCH = 50.0  # [N] the largest pinch force a reference may reach: the controller's MAX_FORCE
MAX_PERIOD = 3600.0  # [s] the longest reference period (a task file's longest time)
PINCH_SCORE_FROM = 0.5  # [s] into the tracking: the blend's transient left out
CONTACT_FORCE = 0.05  # [N] a plate reading above this is in contact (5 σ of its noise)
# The error's split (pinch_run's loop_rmse, model_rmse, demand_rmse) is read every this many
# scored steps: at 100 Hz, 200 samples a period of the 2 s reference; every step would add 2
# chain evaluations a finger a step, ≈ 50 s to each block of `reproduce --hand` (measured)
SPLIT_EVERY = 10
CORE_HALF_WIDTH = 0.006  # [m] the core's half width across the faces (inside the plates')
# [N/m] the force phase's tangential stiffness about each planned contact
# (HandGraspController(tangential_stiffness=)): the seed's surface task's K_t, chosen on
# held-out seeds by `python -m exohand.testbed.tuning surface_stiffness`
# (docs/tuning/surface_stiffness.json; tests/test_tuning.py checks it), not tuned here.
TANGENTIAL_STIFFNESS = 100.0
_K_T = {"tangential_stiffness": TANGENTIAL_STIFFNESS}
PINCH_VARIANTS = {  # name → HandGraspController options
    "chain": {"interaction": True, "force_sensor": False, **_K_T},
    "no_interaction": {"interaction": False, "force_sensor": False, **_K_T},
    "chain_sensor": {"interaction": True, "force_sensor": True, **_K_T},
    "no_interaction_sensor": {"interaction": False, "force_sensor": True, **_K_T},
    # the chain on drives fitted to a calibration run first (pinch_calibration)
    "chain_calibrated": {"interaction": True, "force_sensor": False, **_K_T},
}
CALIBRATED = frozenset({"chain_calibrated"})  # the variants that calibrate the drives first
# The calibration run's reference (pinch_calibration): a slow triangle CAL_LOW → CAL_HIGH →
# CAL_LOW over CAL_DURATION, wider than the task's 0.5–2 N and not its sinusoid [N], [N], [s]
CAL_LOW, CAL_HIGH, CAL_DURATION = 0.3, 2.5, 2.0


class PinchPosture(NamedTuple):
    """An opposed pinch (hand frame): see :func:`pinch_posture`.

    Attributes
    ----------
    q : dict of str to ndarray
        Finger angles [rad] with the contacts on the faces.
    normal : ndarray, shape (3,)
        Unit normal from the thumb's face to the index's [-].
    points : dict of str to ndarray
        Contact point on each capsule surface [m].
    roll : dict of str to float
        Each contact's roll from its palmar direction [rad].
    residual : float
        Largest violation left: the faces' misalignment or a clearance short [m], or an angle
        [rad].
    """

    q: dict
    normal: np.ndarray
    points: dict
    roll: dict
    residual: float


def _radius(finger) -> tuple[float, float]:
    """The distal capsule's radius and the pad's distance along the segment [m].

    The radius is the pad point's palmar distance from the segment axis (the pad sits on the
    capsule surface).
    """
    m = finger.model
    pad = m.frames[m.getFrameId(finger.pad_frame)].placement.translation
    return float(pad @ finger.palmar_axis), float(pad[0])


def _links(hand_exo) -> dict[str, list]:
    """Each pinch finger's non-distal collision shapes: ``(frame, a, b, radius)`` per shape.

    From the hand's URDF ``<collision>`` shapes (the plant's): a cylinder of half length h as
    the capsule from ``a`` to ``b`` (its axis, ± h about its centre, in the frame's
    coordinates [m]), a sphere as ``a = b``; ``radius`` [m]. Only shapes on the finger's
    moving links (not its base, fixed to the hand, nor the distal segment, which the faces
    carry).
    """
    model, geom = hand_exo.hand.collision_model
    if geom is None:
        raise ModelError("pinch_posture needs the hand's collision shapes; this hand has none")
    out = {}
    for f in PINCH_FINGERS:
        frames = {fr.name for fr in hand_exo.modules[f].finger.model.frames}
        out[f] = []
        for g in geom.geometryObjects:
            name = model.frames[g.parentFrame].name
            if (name not in frames or not name.startswith(f"{f}_")
                    or name in (f"{f}_distal", f"{f}_base")):
                continue
            c, axis = g.placement.translation, g.placement.rotation[:, 2]
            h = float(getattr(g.geometry, "halfLength", 0.0))
            out[f].append((name, c - h * axis, c + h * axis, float(g.geometry.radius)))
        if not out[f]:
            raise ModelError(f"pinch_posture: no collision shapes on the {f}'s links")
    return out


def _plate_shift(hand_exo, links: dict) -> dict[str, float]:
    """How far each plate's centre sits from its contact towards the fingertip [m].

    Each plate is square to its own finger's distal axis (:func:`_block`). Its proximal edge is
    put where the last joint's ball (the previous link's largest shape, radius r_j, its centre
    on the distal axis r_d above the face) clears it by :data:`CLEARANCE`: from the joint,
    √((r_j + CLEARANCE)² − r_d²) along the face. A plate centred on the contact leaves the
    index's DIP ball (8.5 mm over a 7.65 mm capsule, 11 mm from the pad) over the plate and
    inside it at any flexion.
    """
    out = {}
    for f in PINCH_FINGERS:
        fi = hand_exo.modules[f].finger
        r_d, s = _radius(fi)
        last = max((fi.model.getFrameId(name) for name, _, _, _ in links[f]))
        r_j = max(r for name, _, _, r in links[f] if fi.model.getFrameId(name) == last)
        edge = math.sqrt((r_j + CLEARANCE) ** 2 - r_d ** 2)
        out[f] = max(0.0, PLATE_HALF_WIDTH - s + edge)
    return out


def _block(hand_exo, q: dict, n: np.ndarray, points: dict, shift: dict) -> tuple:
    """``(T, centres, axes)``: the block's pose, each plate's face centre and edge axis (hand).

    The block's x is the normal n, its z the index's distal axis (in the face plane), its
    origin halfway between the faces under the index's plate centre; each plate is square to
    its own finger's distal axis (``axes[finger]``, in the face plane: two of its edges along
    it), its face centre ``shift[finger]`` from its contact along that axis (towards the
    tip), so the contact lies on the plate's centre line. (Square to the index's axis, as
    before, the thumb's plate met the thumb's segment at an angle: on 5 of 10 testbed seeds
    its contacts at the force phase were all on the plate's rim, and it slid off.)
    """
    axis = {}
    for f in PINCH_FINGERS:
        fi = hand_exo.modules[f].finger
        a = (fi.T_hand_base @ fi.pose(q[f], f"{f}_distal"))[:3, 0]
        a = a - (a @ n) * n
        axis[f] = a / np.linalg.norm(a)
    z = axis["index"]
    T = np.eye(4)
    T[:3, :3] = np.column_stack([n, np.cross(z, n), z])
    # the core under the index's plate: centred on the contacts, its DIP ball would clear the
    # core by less than the plate
    T[:3, 3] = 0.5 * (points["thumb"] + points["index"]) + shift["index"] * z
    return T, {f: points[f] + shift[f] * axis[f] for f in PINCH_FINGERS}, axis


def _clearances(hand_exo, q: dict, links: dict, n: np.ndarray, points: dict,
                shift: dict) -> np.ndarray:
    """Each non-distal shape's clearance from the block (core and plates) [m], negative inside.

    The block as the plant builds it (:func:`pinch_setup`): the core box and the two plates
    (:data:`PLATE_THICKNESS` behind each face, :data:`PLATE_HALF_WIDTH` square, centred at
    :func:`_block`'s face centres); each shape's clearance is the least of the boxes' signed
    distances over :data:`CLEARANCE_SAMPLES` points along its axis, less its radius.
    """
    T, centres, axes = _block(hand_exo, q, n, points, shift)
    gap = float(n @ (points["index"] - points["thumb"]))
    t, w = PLATE_THICKNESS, PLATE_HALF_WIDTH
    boxes = [(T[:3, 3], T[:3, :3], np.array([0.5 * gap - t, CORE_HALF_WIDTH, CORE_HALF_WIDTH]))]
    for f, sign in (("thumb", -1.0), ("index", 1.0)):
        R = np.column_stack([n, np.cross(axes[f], n), axes[f]])
        boxes.append((centres[f] - sign * 0.5 * t * n, R, np.array([0.5 * t, w, w])))
    s = np.linspace(0.0, 1.0, CLEARANCE_SAMPLES)[:, None]
    out = []
    for f in PINCH_FINGERS:
        fi = hand_exo.modules[f].finger
        poses = {}
        for name, a, b, r in links[f]:
            if name not in poses:
                poses[name] = fi.T_hand_base @ fi.pose(q[f], name)
            P = poses[name]
            pts = (P[:3, :3] @ (a + s * (b - a)).T).T + P[:3, 3]  # hand frame
            best = math.inf
            for c, R, half in boxes:
                d = np.abs((pts - c) @ R) - half
                sdf = (np.linalg.norm(np.maximum(d, 0.0), axis=1)
                       + np.minimum(np.max(d, axis=1), 0.0))
                best = min(best, float(np.min(sdf)))
            out.append(best - r)
    return np.array(out)


def _pinch_geometry(hand_exo, q: dict) -> tuple:
    out = {}
    for f in PINCH_FINGERS:
        fi = hand_exo.modules[f].finger
        T = fi.T_hand_base @ fi.pose(q[f], f"{f}_distal")
        r, s = _radius(fi)
        out[f] = (T[:3, 3] + s * T[:3, 0], T[:3, 0], T[:3, :3] @ fi.palmar_axis, r)
    (ot, at, yt, rt), (oi, ai, yi, ri) = out["thumb"], out["index"]
    n = np.cross(at, ai)
    n /= np.linalg.norm(n)
    if n @ yt < 0.0:
        n = -n
    points = {"thumb": ot + rt * n, "index": oi - ri * n}
    roll = {"thumb": math.acos(float(np.clip(n @ yt, -1, 1))),
            "index": math.acos(float(np.clip(-n @ yi, -1, 1)))}
    return n, points, roll


def pinch_posture(hand_exo, *, gap: float = PINCH_GAP, cone: float = PINCH_CONE,
                  margin: float = ROM_MARGIN, clearance: float = CLEARANCE) -> PinchPosture:
    """Finger angles where the thumb's and index's distal capsules lie on opposed faces.

    Least squares (scipy) over the thumb's four unbraced joints and the index's four, from
    :data:`PLAN_Q`, within the finger limits; residuals: the faces' offset from ``gap`` along
    n (the contact points' difference − gap·n) [m], each roll beyond ``cone`` [rad], each exo
    angle beyond the covered ROM less ``margin`` [rad], each non-distal phalanx's clearance
    from the block short of ``clearance`` [m] (:func:`_clearances`, the URDF's collision
    shapes), and a weak pull towards the plan.
    """
    from scipy.optimize import least_squares

    from ..exo.rom import exo_range

    plan = {f: np.radians(PLAN_Q[f]) for f in PINCH_FINGERS}
    ranges = {f: np.array(list(exo_range(hand_exo.modules[f]).values()))
              for f in PINCH_FINGERS}

    def unpack(x):
        q, i = {}, 0
        for f in PINCH_FINGERS:
            q[f] = plan[f].copy()
            q[f][list(FREE[f])] = x[i:i + len(FREE[f])]
            i += len(FREE[f])
        return q

    links = _links(hand_exo)
    shift = _plate_shift(hand_exo, links)

    def parts(x):
        q = unpack(x)
        n, p, roll = _pinch_geometry(hand_exo, q)
        clear = np.minimum(_clearances(hand_exo, q, links, n, p, shift) - clearance, 0.0)
        rom = [np.minimum(hand_exo.modules[f].exo_angles(q[f]) - ranges[f][:, 0] - margin, 0)
               + np.maximum(hand_exo.modules[f].exo_angles(q[f]) - ranges[f][:, 1] + margin, 0)
               for f in PINCH_FINGERS]
        return (p["index"] - p["thumb"] - gap * n,
                np.array([max(roll[f] - cone, 0.0) for f in PINCH_FINGERS]),
                np.concatenate(rom), clear,
                np.concatenate([(q[f] - plan[f])[list(FREE[f])] for f in PINCH_FINGERS]))

    def residuals(x):  # weights: 1 mm ~ 1° ~ 0.1 rad of pull towards the plan
        face, roll, rom, clear, pull = parts(x)
        return np.concatenate([100.0 * face, 2.0 * roll, 10.0 * rom, 100.0 * clear,
                               0.05 * pull])

    lo = np.concatenate([hand_exo.modules[f].finger.lower[list(FREE[f])] for f in PINCH_FINGERS])
    hi = np.concatenate([hand_exo.modules[f].finger.upper[list(FREE[f])] for f in PINCH_FINGERS])
    lo, hi = lo + 0.05, hi - 0.05  # [rad] off the stops
    x0 = np.clip(np.concatenate([plan[f][list(FREE[f])] for f in PINCH_FINGERS]), lo, hi)
    x = least_squares(residuals, x0, bounds=(lo, hi), xtol=1e-12, ftol=1e-12).x
    q = unpack(x)
    n, points, roll = _pinch_geometry(hand_exo, q)
    face, rolls, rom, clear, _ = parts(x)
    residual = float(max(np.max(np.abs(face)), np.max(rolls), np.max(np.abs(rom)),
                         np.max(np.abs(clear))))
    return PinchPosture(q, n, points, roll, residual)


def pinch_setup(hand_exo, *, seed: int, subject: str = "testbed",
                posture: PinchPosture | None = None, friction: str = "soft") -> tuple:
    """The pinch plant, its contacts (hand frame) and the posture: ``(plant, contacts, posture)``.

    ``contacts`` maps finger → :class:`GraspContact` with a zero force (the run sets it);
    ``friction``: the plant's (``HandPlant(friction=)``).
    """
    pp = pinch_posture(hand_exo) if posture is None else posture
    n = pp.normal
    contacts = {"thumb": GraspContact(pp.points["thumb"], n.copy(), np.zeros(3)),
                "index": GraspContact(pp.points["index"], -n, np.zeros(3))}
    # The start: each finger opened from OPENING in OPENING_STEP steps until none of its geoms
    # is within START_GAP of the object (core and plates), in this plant (its seeded lengths).
    opening = dict.fromkeys(PINCH_FINGERS, OPENING)
    while True:
        exo = {f: hand_exo.modules[f].exo_angles(q)
               for f, q in _opened(pp.q, opening, hand_exo).items()}
        plant = pinch_plant(hand_exo, pp, exo, seed=seed, subject=subject, friction=friction)
        gaps = start_gaps(plant)
        short = [f for f in PINCH_FINGERS if gaps[f] < START_GAP]
        if not short:
            return plant, contacts, pp
        for f in short:
            opening[f] += OPENING_STEP
            if opening[f] > MAX_OPENING + 1e-12:
                raise AssemblyError(f"pinch start (seed {seed}): the {f} is {gaps[f] * 1e3:.2f} "
                                    f"mm from the object with its flexion joints "
                                    f"{math.degrees(MAX_OPENING):g}° open; the start needs "
                                    f"{START_GAP * 1e3:g} mm")


def pinch_plant(hand_exo, posture: PinchPosture, exo: dict, *, seed: int,
                subject: str = "testbed", friction: str = "soft") -> HandPlant:
    """The pinch plant: the instrumented block at ``posture``, the fingers at ``exo``.

    Parameters
    ----------
    hand_exo : HandExo
        The hand and exo the posture was found for.
    posture : PinchPosture
        Where the block goes (:func:`pinch_posture`).
    exo : dict of str to ndarray
        Exo angles [rad] per pinch finger (``HandPlant(exo=...)``).
    seed : int
        The plant's seed.
    subject : str
        ``"testbed"`` or ``"human"``.
    friction : str
        MuJoCo's friction, ``"soft"`` or ``"no_slip"`` (``HandPlant(friction=)``).

    Returns
    -------
    HandPlant
        With ``force_sensor`` plates on the block's faces.
    """
    pp = posture
    n = pp.normal
    gap = float(n @ (pp.points["index"] - pp.points["thumb"]))
    T, centres, axes = _block(hand_exo, pp.q, n, pp.points,
                              _plate_shift(hand_exo, _links(hand_exo)))
    # Object frame: x along n. Each plate's face through its contact, facing its finger, square
    # to its finger's distal axis, its centre :func:`_plate_shift` towards the fingertip.
    R = T[:3, :3]
    plates = {f: (R.T @ (centres[f] - T[:3, 3]), np.array([sign, 0.0, 0.0]), R.T @ axes[f])
              for f, sign in (("thumb", -1.0), ("index", 1.0))}
    mass = 0.02
    half = (0.5 * gap - PLATE_THICKNESS, CORE_HALF_WIDTH, CORE_HALF_WIDTH)
    inertia = np.diag([half[1] ** 2 + half[2] ** 2, half[0] ** 2 + half[2] ** 2,
                       half[0] ** 2 + half[1] ** 2]) * mass / 3.0
    core = _Core("box", half, None, mass, (0.0, 0.0, 0.0), inertia, 0.8)
    return HandPlant(seed=seed, subject=subject, mode="full", obj=core, obj_pose=T, exo=exo,
                     force_sensor=plates, friction=friction)


def start_gaps(plant: HandPlant) -> dict[str, float]:
    """Each pinch finger's clearance from the object (core and plates) in the plant now [m].

    :meth:`HandPlant.object_gaps` (MuJoCo's signed distances; negative where they overlap).
    """
    return plant.object_gaps(PINCH_FINGERS)


def _opened(q: dict, opening: dict, hand_exo) -> dict:
    """The posture ``q`` with each finger's flexion joints ``opening[finger]`` [rad] open."""
    out = {}
    for f in PINCH_FINGERS:
        qf = q[f].copy()
        qf[list(FLEXION[f])] -= opening[f]
        out[f] = hand_exo.modules[f].finger.clip(qf)
    return out


class _Core(NamedTuple):
    """The instrumented object's core, as ObjectSpec-like plain data."""

    shape: str
    size: tuple
    mesh_path: None
    mass: float
    com: tuple
    inertia: np.ndarray
    friction: float


def pinch_reference(t: float, mean: float = PINCH_MEAN, amplitude: float = PINCH_AMPLITUDE,
                    period: float = PINCH_PERIOD) -> float:
    """The commanded pinch force at tracking time ``t`` [s]: 0.5–2 N by default [N].

    mean − amplitude · cos(2π t / period): it starts at its lowest, where the blend ends.
    """
    return mean - amplitude * math.cos(2.0 * math.pi * t / period)


def hand_pinch_force(*, seeds: Iterable[int] = (1, 2), subject: str = "testbed",
                     variants: Iterable[str] = tuple(PINCH_VARIANTS),
                     duration: float = PINCH_DURATION, hand_exo=None,
                     friction: str = "soft") -> dict[str, float]:
    """Run the pinch-force task per seed and variant; flat metrics, as in ``results.json``.

    ``friction``: the plant's MuJoCo friction (``HandPlant(friction=)``; the task's is
    ``"soft"``). The keys do not name it: keep runs on different frictions apart.

    Returns
    -------
    dict of str to float
        ``hand_pinch_force_rmse_<variant>`` [N] (mean over seeds) and
        ``hand_pinch_force_rmse_<variant>_seed<k>`` per seed; ``..._bias_`` the mean error
        [N], ``..._loop_rmse_`` and ``..._model_rmse_`` its split [N], ``..._contact_`` and
        ``..._saturation_`` the shares of :func:`pinch_run`, the same way.
    """
    from ..exo.hand_exo import HandExo
    from ..hand.hand import Hand

    check_name(friction, FRICTIONS, "friction")
    variants = tuple(variants)
    for v in variants:
        if v not in PINCH_VARIANTS:
            raise InvalidInputError(f"unknown pinch variant {v!r}; expected one of: "
                                    f"{', '.join(PINCH_VARIANTS)}")
    duration = as_float(duration, "duration", "s", lo=0.0, hi=60.0)
    if not duration > 0.5:
        raise InvalidInputError(f"duration must be in (0.5, 60] s, got {duration!r}")
    hx = HandExo.maestro(Hand.default()) if hand_exo is None else hand_exo
    posture = pinch_posture(hx)
    out: dict[str, float] = {}
    seeds = tuple(seeds)
    for v in variants:
        per: dict[str, list] = {}
        for seed in seeds:
            r = pinch_run(hx, seed=seed, subject=subject, variant=v, duration=duration,
                          posture=posture, friction=friction)
            for key in ("rmse", "bias", "loop_rmse", "model_rmse", "contact", "saturation"):
                out[f"hand_pinch_force_{key}_{v}_seed{seed}"] = r[key]
                per.setdefault(key, []).append(r[key])
        out.update({f"hand_pinch_force_{key}_{v}": float(np.mean(vals))
                    for key, vals in per.items()})
    return out


def pinch_run(hand_exo, *, seed: int, subject: str = "testbed", variant: str = "chain",
              duration: float = PINCH_DURATION, posture: PinchPosture | None = None,
              mean: float = PINCH_MEAN, amplitude: float = PINCH_AMPLITUDE,
              period: float = PINCH_PERIOD, score_from: float = PINCH_SCORE_FROM,
              frames: float | None = None, friction: str = "soft") -> dict:
    """One pinch run, scored from ``score_from`` [s] into the tracking.

    ``mean``, ``amplitude`` [N] and ``period`` [s] shape the commanded force
    (:func:`pinch_reference`); ``duration`` [s] is the tracking's length (after the close
    and the blend). ``frames`` [1/s]: also record the run for a replay at that rate
    (:func:`record_frame`; None: not). ``friction``: the plant's MuJoCo friction
    (``HandPlant(friction=)``; ``"soft"``, the default, is what the task runs).

    Returns a dict: ``rmse``, ``bias`` [N] of the load cells' normal force against f_d (the two
    fingers pooled); the error split in three (:func:`_delivered`), each at every
    :data:`SPLIT_EVERY`-th scored step: ``demand_rmse`` [N], the normal force the controller's
    torque demand asks for by its own model against f_d (its posture term, and with the load
    cells their integral, move it off f_d); ``loop_rmse`` [N], the force the springs' measured
    torques deliver by that model against the demand's (the torque loop's own error);
    ``model_rmse`` [N], the load cells against the springs' force (the model's error on the
    plant); ``contact``, the
    share of scored samples a plate reads more than :data:`CONTACT_FORCE` (fingers pooled);
    ``saturation``, the share of scored steps with a thumb or index motor command at its
    limit; traces ``t``, ``desired``, ``measured``; with ``frames``, ``frames``: the recording
    (:func:`stack_frames`); for a calibrated variant (:data:`CALIBRATED`), ``drive_fits``:
    what :func:`pinch_calibration` fitted.
    """
    rate = None if frames is None else _frame_rate(frames)  # checked before the set-up
    duration = as_float(duration, "duration", "s", lo=CONTROL_DT, hi=60.0)
    score_from = as_float(score_from, "score_from", "s", lo=0.0)
    if not duration - score_from >= CONTROL_DT:
        raise InvalidInputError(f"score_from must be at least one control step before the "
                                f"tracking's end (duration {duration:g} s), got {score_from:g} s")
    check_name(friction, FRICTIONS, "friction")
    check_name(variant, PINCH_VARIANTS, "pinch variant")
    # the reference: a force that always presses (a negative amplitude starts it high), at
    # most the controller's largest pad force (HandGraspController's MAX_FORCE) [N]
    mean = as_float(mean, "mean", "N", lo=0.0, hi=MAX_PINCH)
    amplitude = as_float(amplitude, "amplitude", "N", lo=-MAX_PINCH, hi=MAX_PINCH)
    if not (mean - abs(amplitude) > 0.0 and mean + abs(amplitude) <= MAX_PINCH):
        raise InvalidInputError(f"the pinch force mean ± |amplitude| must lie in (0, "
                                f"{MAX_PINCH:g}] N, got {mean:g} ± {abs(amplitude):g} N")
    period = as_float(period, "period", "s", lo=2.0 * CONTROL_DT, hi=MAX_PERIOD)
    fits = None
    if variant in CALIBRATED:  # the drives fitted on a calibration run of the same set-up
        pp = pinch_posture(hand_exo) if posture is None else posture
        hand_exo, fits = pinch_calibration(hand_exo, seed=seed, subject=subject, posture=pp,
                                           friction=friction)
        posture = pp
    plant, contacts, pp = pinch_setup(hand_exo, seed=seed, subject=subject, posture=posture,
                                      friction=friction)
    # the hand's orientation is known (as the single-finger tasks know theirs): the links'
    # weight is fed forward
    ctrl = HandGraspController(hand_exo, contacts, dt=plant.timestep, posture=pp.q,
                               gravity_hand=plant.gravity_hand, **PINCH_VARIANTS[variant])
    hold = plant.motor_centers()["middle"]
    start = ctrl.close_time + ctrl.blend_time
    n = int(round((start + duration) / plant.timestep))
    m = plant.measure()
    t_log, desired, measured, saturated = [], [], [], []
    every = None if rate is None else max(1, int(round(1.0 / (rate * plant.timestep))))
    recorded = []
    lo, hi = MOTOR_LIMITS
    delivered = []
    for k in range(n):
        t = k * plant.timestep
        f = pinch_reference(max(0.0, t - start), mean, amplitude, period)
        forces = {c: f * contacts[c].normal for c in PINCH_FINGERS}
        cmd = ctrl.step(m, forces=forces)
        cmd["middle"] = hold
        scored = t >= start + score_from
        split = scored and len(t_log) % SPLIT_EVERY == 0
        if split:  # at the readings this step used (the links' weight cache stays put)
            delivered.append([_delivered(ctrl, c, m.exo[c], contacts[c].normal)
                              for c in PINCH_FINGERS])
        m = plant.step(cmd)
        if every is not None and k % every == 0:
            recorded.append(record_frame(plant, m))
        if scored:
            t_log.append(t)
            desired.append(f)
            # the normal force each finger presses its plate with (load cell) [N]
            measured.append([float(contacts[c].normal @ m.object_force[c])
                             for c in PINCH_FINGERS])
            saturated.append(any(np.any((cmd[c] <= lo) | (cmd[c] >= hi)) for c in PINCH_FINGERS))
    d = np.array(desired)[:, None]
    y = np.array(measured)
    err = y - d
    split = np.array(delivered)  # (samples, fingers, 2): the springs' force, the demand's
    f_hat, f_dem = split[..., 0], split[..., 1]
    sub = slice(None, None, SPLIT_EVERY)  # the samples the split was read at
    out = {"rmse": float(np.sqrt(np.mean(err ** 2))), "bias": float(np.mean(err)),
           # the split: the demand against the command, the springs against the demand (the
           # torque loop), the load cells against the springs (the model)
           "demand_rmse": float(np.sqrt(np.mean((f_dem - d[sub]) ** 2))),
           "loop_rmse": float(np.sqrt(np.mean((f_hat - f_dem) ** 2))),
           "model_rmse": float(np.sqrt(np.mean((y[sub] - f_hat) ** 2))),
           "contact": float(np.mean(y > CONTACT_FORCE)), "saturation": float(np.mean(saturated)),
           "t": np.array(t_log), "desired": d[:, 0], "measured": y}
    if every is not None:
        out["frames"] = stack_frames(plant, recorded)
    if fits is not None:
        out["drive_fits"] = fits
    return out


def _delivered(ctrl: HandGraspController, finger: str, qe: np.ndarray,
               normal: np.ndarray) -> tuple[float, float]:
    """The normal forces [N] the springs' torques press with and the demand asks for, by the model.

    Each of τ̂ (the step's SEA reading, :attr:`HandGraspController.tau_measured`) and τ_d (its
    demand, :attr:`HandGraspController.tau_d`), less the links' weight's share, projected on
    the exo torques one newton along ``normal`` needs (:meth:`HandGraspController.load_torques`
    at the step's exo readings ``qe``, affine in the force; least squares over the finger's
    exo joints): what the controller believes it delivers, and what it asks for.
    """
    weight = ctrl.load_torques(finger, qe, np.zeros(3))
    unit = ctrl.load_torques(finger, qe, normal) - weight
    norm = float(unit @ unit)
    if not norm > 0.0:  # (a posture where a normal force loads no exo joint)
        raise ModelError(f"{finger}: a force along the contact normal puts no torque on the "
                         "exo joints at this posture; the pinch's error cannot be split")
    return (float(unit @ (ctrl.tau_measured[finger] - weight)) / norm,
            float(unit @ (ctrl.tau_d[finger] - weight)) / norm)


def calibration_reference(t: float) -> float:
    """The calibration run's commanded normal force at ``t`` [s] into it [N]: a triangle."""
    u = min(max(t / CAL_DURATION, 0.0), 1.0)
    return CAL_LOW + (CAL_HIGH - CAL_LOW) * (1.0 - abs(2.0 * u - 1.0))


def pinch_calibration(hand_exo, *, seed: int, subject: str = "testbed",
                      posture: PinchPosture | None = None, friction: str = "soft") -> tuple:
    """Fit the pinch fingers' SEA drives on a calibration run: ``(HandExo, fits)``.

    The task's set-up (:func:`pinch_setup`, the same seed: the lab calibrating its own device
    before the experiment) and controller (variant ``"chain"``, nominal models) tracking its
    own slow reference (:func:`calibration_reference`, 0.3–2.5–0.3 N over
    :data:`CAL_DURATION`, 2 s) instead of the task's. After the close and the blend every
    step logs each drive's cable stretch (:meth:`HandGraspController.sea_stretch`) and the
    torque the load cell's reading puts on it through the model's chain
    (:meth:`HandGraspController.load_torques`); then
    :func:`exohand.control.drive_calibration.fit_drives`. The middle finger is not logged (it
    does not touch). ``fits``: finger → each drive's :class:`DriveFit`.
    """
    from ..control.drive_calibration import fit_drives

    plant, contacts, pp = pinch_setup(hand_exo, seed=seed, subject=subject, posture=posture,
                                      friction=friction)
    ctrl = HandGraspController(hand_exo, contacts, dt=plant.timestep, posture=pp.q,
                               gravity_hand=plant.gravity_hand, **PINCH_VARIANTS["chain"])
    hold = plant.motor_centers()["middle"]
    start = ctrl.close_time + ctrl.blend_time
    m = plant.measure()
    stretch = {c: [] for c in PINCH_FINGERS}
    torque = {c: [] for c in PINCH_FINGERS}
    for k in range(int(round((start + CAL_DURATION) / plant.timestep))):
        t = k * plant.timestep
        f = calibration_reference(t - start) if t >= start else CAL_LOW
        cmd = ctrl.step(m, forces={c: f * contacts[c].normal for c in PINCH_FINGERS})
        cmd["middle"] = hold
        m = plant.step(cmd)
        if t >= start:
            for c in PINCH_FINGERS:
                stretch[c].append(ctrl.sea_stretch(c, m.motor[c], m.exo[c]))
                torque[c].append(ctrl.load_torques(c, m.exo[c], m.object_force[c]))
    return fit_drives(hand_exo, stretch, torque)


def _frame_rate(frames) -> float:
    """A replay's frame rate [1/s]: > 0 and at most one frame a control step."""
    rate = positive(frames, "frames", "1/s")
    if rate > 1.0 / CONTROL_DT:
        raise InvalidInputError(f"frames must be at most {1.0 / CONTROL_DT:g} per second (one "
                                f"a control step), got {rate:g}")
    return rate


def record_frame(plant: HandPlant, m) -> dict:
    """One replay frame of a hand-plant run: what a viewer draws (plain data, hand frame).

    ``t`` [s]; ``q``: :attr:`HandPlant.urdf_joints`' positions [rad, m]
    (:meth:`HandPlant.urdf_positions`, the sensors' instant); ``object``: each
    object geom's pose (n_geoms, 4, 4) [m]; ``pads``: each finger's pad point (MuJoCo's
    ``<finger>_pad`` body frame, true) and ``pad_forces``: the contact force its distal segment
    puts on the object (MuJoCo's contacts), (3, 3) each, fingers in
    :data:`~exohand.testbed.hand_plant.FINGERS`
    order [m, N]. ``m``: the plant's measurement this step.
    """
    return {"t": m.time, "q": plant.urdf_positions(),
            "object": np.array([g.pose for g in plant.object_geoms()]).reshape(-1, 4, 4),
            "pads": np.array([m.true_pads[f] for f in FINGERS]),
            "pad_forces": np.array([m.pad_forces[f] for f in FINGERS])}


def stack_frames(plant: HandPlant, frames: list) -> dict:
    """Frames of :func:`record_frame` as arrays, with what does not change (the traces' keys).

    ``frames_t_s`` (k,), ``frames_q`` (k, n_joints), ``frames_joints`` (n_joints,) the joint
    names, ``frames_object_T`` (k, n_geoms, 4, 4), ``frames_object_kind`` (n_geoms,) and
    ``frames_object_size_m`` (n_geoms, 3) (:class:`~exohand.testbed.hand_plant.SceneGeom`),
    mesh geoms' triangles (geom frame) stacked in ``frames_object_vertices_m`` and
    ``frames_object_faces`` with each geom's rows from ``frames_object_vertex_cuts`` and
    ``frames_object_face_cuts`` (n_geoms + 1,), ``frames_pads_m`` and ``frames_pad_forces_N``
    (k, 3, 3), ``frames_fingers`` (3,).
    """
    geoms = plant.object_geoms()
    vertices = [np.zeros((0, 3)) if g.vertices is None else g.vertices for g in geoms]
    faces = [np.zeros((0, 3), dtype=int) if g.faces is None else g.faces for g in geoms]
    return {"frames_t_s": np.array([f["t"] for f in frames]),
            "frames_q": np.array([f["q"] for f in frames]),
            "frames_joints": np.array(plant.urdf_joints),
            "frames_object_T": np.array([f["object"] for f in frames]),
            "frames_object_kind": np.array([g.kind for g in geoms], dtype="<U10"),
            "frames_object_size_m": np.array([g.size for g in geoms]).reshape(-1, 3),
            "frames_object_vertices_m": np.concatenate(vertices).reshape(-1, 3) if geoms
            else np.zeros((0, 3)),
            "frames_object_vertex_cuts": np.cumsum([0] + [len(v) for v in vertices]),
            "frames_object_faces": np.concatenate(faces).reshape(-1, 3) if geoms
            else np.zeros((0, 3), dtype=int),
            "frames_object_face_cuts": np.cumsum([0] + [len(f) for f in faces]),
            "frames_pads_m": np.array([f["pads"] for f in frames]),
            "frames_pad_forces_N": np.array([f["pad_forces"] for f in frames]),
            "frames_fingers": np.array(FINGERS)}
