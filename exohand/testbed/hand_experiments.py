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
(``HandPlant(force_sensor=...)``), each face through its finger's contact point. It is held
there (grounded, as the seed's force sensor is on its breadboard). The capsule radii come
from the hand model (the pad points sit on the capsule surface, at the radius); a test reads
them from the plant's MuJoCo model and checks that they agree. The fingers start
:data:`OPENING` open on every flexion joint and close under the controller; the middle
finger holds its start posture (motors at their centres).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import NamedTuple

import numpy as np

from ..control.controllers import MOTOR_LIMITS
from ..control.grasp import GraspContact, HandGraspController
from ..errors import InvalidInputError
from .hand_plant import PLATE_THICKNESS, HandPlant

__all__ = ["PINCH_VARIANTS", "PinchPosture", "hand_pinch_force", "pinch_posture", "pinch_setup"]

PINCH_FINGERS = ("thumb", "index")
# The grasp planner's thumb–index pinch (tasks/grasp_pinch.toml, 16 mm sphere), rounded: the
# start of the posture search [deg].
PLAN_Q = {"thumb": (19.9, 20.0, 0.0, 25.1, -15.0), "index": (-9.9, 36.9, 40.5, 26.3)}
FREE = {"thumb": (0, 1, 3, 4), "index": (0, 1, 2, 3)}  # searched joints (thumb MCP ab/ad braced)
PINCH_GAP = 0.012  # [m] the object's thickness: a 12 mm instrumented block
PINCH_CONE = math.radians(45.0)  # [rad] largest roll of a contact from its palmar direction
ROM_MARGIN = math.radians(5.0)  # [rad] every exo angle this far inside the covered ROM
OPENING = math.radians(4.0)  # [rad] the start: every flexion joint this far open
FLEXION = {"thumb": (1, 3, 4), "index": (1, 2, 3)}
PINCH_MEAN, PINCH_AMPLITUDE, PINCH_PERIOD = 1.25, 0.75, 2.0  # [N], [N], [s]: 0.5–2 N
PINCH_DURATION = 4.0  # [s] of force tracking after the blend (two periods)
PINCH_SCORE_FROM = 0.5  # [s] into the tracking: the blend's transient left out
CONTACT_FORCE = 0.05  # [N] a plate reading above this is in contact (5 σ of its noise)
CORE_HALF_WIDTH = 0.006  # [m] the core's half width across the faces (inside the plates')
PINCH_VARIANTS = {  # name → HandGraspController options
    "chain": {"interaction": True, "force_sensor": False},
    "no_interaction": {"interaction": False, "force_sensor": False},
    "chain_sensor": {"interaction": True, "force_sensor": True},
    "no_interaction_sensor": {"interaction": False, "force_sensor": True},
}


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
        Largest violation left: the faces' misalignment [m], or an angle [rad].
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
                  margin: float = ROM_MARGIN) -> PinchPosture:
    """Finger angles where the thumb's and index's distal capsules lie on opposed faces.

    Least squares (scipy) over the thumb's four unbraced joints and the index's four, from
    :data:`PLAN_Q`, within the finger limits; residuals: the faces' offset from ``gap`` along
    n (the contact points' difference − gap·n) [m], each roll beyond ``cone`` [rad], each exo
    angle beyond the covered ROM less ``margin`` [rad], and a weak pull towards the plan.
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

    def parts(x):
        q = unpack(x)
        n, p, roll = _pinch_geometry(hand_exo, q)
        rom = [np.minimum(hand_exo.modules[f].exo_angles(q[f]) - ranges[f][:, 0] - margin, 0)
               + np.maximum(hand_exo.modules[f].exo_angles(q[f]) - ranges[f][:, 1] + margin, 0)
               for f in PINCH_FINGERS]
        return (p["index"] - p["thumb"] - gap * n,
                np.array([max(roll[f] - cone, 0.0) for f in PINCH_FINGERS]),
                np.concatenate(rom), np.concatenate([(q[f] - plan[f])[list(FREE[f])]
                                                     for f in PINCH_FINGERS]))

    def residuals(x):  # weights: 1 mm ~ 1° ~ 0.1 rad of pull towards the plan
        face, roll, rom, pull = parts(x)
        return np.concatenate([100.0 * face, 2.0 * roll, 10.0 * rom, 0.05 * pull])

    lo = np.concatenate([hand_exo.modules[f].finger.lower[list(FREE[f])] for f in PINCH_FINGERS])
    hi = np.concatenate([hand_exo.modules[f].finger.upper[list(FREE[f])] for f in PINCH_FINGERS])
    lo, hi = lo + 0.05, hi - 0.05  # [rad] off the stops
    x0 = np.clip(np.concatenate([plan[f][list(FREE[f])] for f in PINCH_FINGERS]), lo, hi)
    x = least_squares(residuals, x0, bounds=(lo, hi), xtol=1e-12, ftol=1e-12).x
    q = unpack(x)
    n, points, roll = _pinch_geometry(hand_exo, q)
    face, rolls, rom, _ = parts(x)
    residual = float(max(np.max(np.abs(face)), np.max(rolls), np.max(np.abs(rom))))
    return PinchPosture(q, n, points, roll, residual)


def pinch_setup(hand_exo, *, seed: int, subject: str = "testbed",
                posture: PinchPosture | None = None) -> tuple:
    """The pinch plant, its contacts (hand frame) and the posture: ``(plant, contacts, posture)``.

    ``contacts`` maps finger → :class:`GraspContact` with a zero force (the run sets it).
    """
    pp = pinch_posture(hand_exo) if posture is None else posture
    n = pp.normal
    centre = 0.5 * (pp.points["thumb"] + pp.points["index"])
    gap = float(n @ (pp.points["index"] - pp.points["thumb"]))
    y = np.cross(n, pp.points["index"] - pp.points["thumb"] + np.array([0.0, 0.0, 1.0]))
    y /= np.linalg.norm(y)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([n, y, np.cross(n, y)])
    T[:3, 3] = centre
    q0 = {}
    for f in PINCH_FINGERS:
        q = pp.q[f].copy()
        q[list(FLEXION[f])] -= OPENING
        q0[f] = hand_exo.modules[f].finger.clip(q)
    exo = {f: hand_exo.modules[f].exo_angles(q0[f]) for f in PINCH_FINGERS}
    # Object frame: x along n. Each plate's face through its contact, facing its finger.
    plates = {"thumb": (np.array([-0.5 * gap, 0.0, 0.0]), np.array([-1.0, 0.0, 0.0])),
              "index": (np.array([0.5 * gap, 0.0, 0.0]), np.array([1.0, 0.0, 0.0]))}
    contacts = {"thumb": GraspContact(pp.points["thumb"], n.copy(), np.zeros(3)),
                "index": GraspContact(pp.points["index"], -n, np.zeros(3))}
    mass = 0.02
    half = (0.5 * gap - PLATE_THICKNESS, CORE_HALF_WIDTH, CORE_HALF_WIDTH)
    inertia = np.diag([half[1] ** 2 + half[2] ** 2, half[0] ** 2 + half[2] ** 2,
                       half[0] ** 2 + half[1] ** 2]) * mass / 3.0
    core = _Core("box", half, None, mass, (0.0, 0.0, 0.0), inertia, 0.8)
    plant = HandPlant(seed=seed, subject=subject, mode="full", obj=core, obj_pose=T, exo=exo,
                      force_sensor=plates)
    return plant, contacts, pp


class _Core(NamedTuple):
    """The instrumented object's core, as ObjectSpec-like plain data."""

    shape: str
    size: tuple
    mesh_path: None
    mass: float
    com: tuple
    inertia: np.ndarray
    friction: float


def pinch_reference(t: float) -> float:
    """The commanded pinch force at tracking time ``t`` [s]: 0.5–2 N [N]."""
    return PINCH_MEAN - PINCH_AMPLITUDE * math.cos(2.0 * math.pi * t / PINCH_PERIOD)


def hand_pinch_force(*, seeds: Iterable[int] = (1, 2), subject: str = "testbed",
                     variants: Iterable[str] = tuple(PINCH_VARIANTS),
                     duration: float = PINCH_DURATION, hand_exo=None) -> dict[str, float]:
    """Run the pinch-force task per seed and variant; flat metrics, as in ``results.json``.

    Returns
    -------
    dict of str to float
        ``hand_pinch_force_rmse_<variant>`` [N] (mean over seeds) and
        ``hand_pinch_force_rmse_<variant>_seed<k>`` per seed; ``..._bias_`` the mean error
        [N], ``..._contact_`` and ``..._saturation_`` the shares of :func:`pinch_run`, the same
        way.
    """
    from ..exo.hand_exo import HandExo
    from ..hand.hand import Hand

    variants = tuple(variants)
    for v in variants:
        if v not in PINCH_VARIANTS:
            raise InvalidInputError(f"unknown pinch variant {v!r}; expected one of: "
                                    f"{', '.join(PINCH_VARIANTS)}")
    if not 0.5 < float(duration) <= 60.0:
        raise InvalidInputError(f"duration must be in (0.5, 60] s, got {duration!r}")
    hx = HandExo.maestro(Hand.default()) if hand_exo is None else hand_exo
    posture = pinch_posture(hx)
    out: dict[str, float] = {}
    seeds = tuple(seeds)
    for v in variants:
        rmses, biases, contact, sat = [], [], [], []
        for seed in seeds:
            r = pinch_run(hx, seed=seed, subject=subject, variant=v, duration=duration,
                          posture=posture)
            out[f"hand_pinch_force_rmse_{v}_seed{seed}"] = r["rmse"]
            out[f"hand_pinch_force_bias_{v}_seed{seed}"] = r["bias"]
            out[f"hand_pinch_force_contact_{v}_seed{seed}"] = r["contact"]
            out[f"hand_pinch_force_saturation_{v}_seed{seed}"] = r["saturation"]
            rmses.append(r["rmse"])
            biases.append(r["bias"])
            contact.append(r["contact"])
            sat.append(r["saturation"])
        out[f"hand_pinch_force_rmse_{v}"] = float(np.mean(rmses))
        out[f"hand_pinch_force_bias_{v}"] = float(np.mean(biases))
        out[f"hand_pinch_force_contact_{v}"] = float(np.mean(contact))
        out[f"hand_pinch_force_saturation_{v}"] = float(np.mean(sat))
    return out


def pinch_run(hand_exo, *, seed: int, subject: str = "testbed", variant: str = "chain",
              duration: float = PINCH_DURATION, posture: PinchPosture | None = None) -> dict:
    """One pinch run, scored from :data:`PINCH_SCORE_FROM` into the tracking.

    Returns a dict: ``rmse``, ``bias`` [N] of the load cells' normal force against f_d (the two
    fingers pooled); ``contact``, the share of scored samples a plate reads more than
    :data:`CONTACT_FORCE` (fingers pooled); ``saturation``, the share of scored steps with a
    thumb or index motor command at its limit; traces ``t``, ``desired``, ``measured``.
    """
    plant, contacts, pp = pinch_setup(hand_exo, seed=seed, subject=subject, posture=posture)
    ctrl = HandGraspController(hand_exo, contacts, dt=plant.timestep, posture=pp.q,
                               **PINCH_VARIANTS[variant])
    hold = plant.motor_centers()["middle"]
    start = ctrl.close_time + ctrl.blend_time
    n = int(round((start + duration) / plant.timestep))
    m = plant.measure()
    t_log, desired, measured, saturated = [], [], [], []
    lo, hi = MOTOR_LIMITS
    for k in range(n):
        t = k * plant.timestep
        f = pinch_reference(max(0.0, t - start))
        forces = {c: f * contacts[c].normal for c in PINCH_FINGERS}
        cmd = ctrl.step(m, forces=forces)
        cmd["middle"] = hold
        m = plant.step(cmd)
        if t >= start + PINCH_SCORE_FROM:
            t_log.append(t)
            desired.append(f)
            # the normal force each finger presses its plate with (load cell) [N]
            measured.append([float(contacts[c].normal @ m.object_force[c])
                             for c in PINCH_FINGERS])
            saturated.append(any(np.any((cmd[c] <= lo) | (cmd[c] >= hi)) for c in PINCH_FINGERS))
    d = np.array(desired)[:, None]
    y = np.array(measured)
    err = y - d
    return {"rmse": float(np.sqrt(np.mean(err ** 2))), "bias": float(np.mean(err)),
            "contact": float(np.mean(y > CONTACT_FORCE)), "saturation": float(np.mean(saturated)),
            "t": np.array(t_log), "desired": d[:, 0], "measured": y}
