"""A planned grasp held through the exo on the hand plant: the hold and disturbance tasks.

Both tasks (issue 22) take a grasp from the planner (:func:`hold_plan`: the tripod of
``tasks/grasp_tripod.toml`` on its 50 mm sphere, the pose given, through the exo) and run it on
:class:`~exohand.testbed.hand_plant.HandPlant`, one run per (seed, orientation) or (seed,
disturbance) (:func:`hold_run`):

1. the ball sits at the plan's pose, held there by the plant's weld (on its support); the
   fingers start :data:`OPENING` open on every flexion joint of the plan's posture;
2. :class:`~exohand.control.grasp.HandGraspController` closes them onto the plan's posture
   (0.5 s), blends in the planned contact forces (0.2 s) through the exo's force chain and
   holds them in full for :data:`SETTLE` (0.1 s; the grasp check settles as long);
3. the weld lets go (the lift: the ball leaves its support and only the fingers hold it), and
   the controller keeps regulating the planned forces for ``hold`` seconds.

The forces are the planner's (``grasp.distribute_forces`` at the plan's posture) for the ball's
mass in that orientation: gravity alone for ``hand_grasp_hold``; for ``hand_disturbance``
each trial's own disturbance (gravity plus 10 m/s² × m along one of ±x, ±y, ±z of the world,
the grasp-planner check's set, ``grasp.disturbance_set``), which the plant applies to the ball
as a constant push (``HandPlant.push_object``) from the release on. The ball's mass is
``mass_fraction`` × the plan's capacity (``grasp.capacity``) in that hand orientation — 1.0
is the issue's goal, "held at the planned capacity".

Scored with the grasp planner's physics check's thresholds (:data:`MAX_DISPLACEMENT`,
:data:`MAX_ROTATION` from ``grasp.physics``), more strictly: held means the ball stays within
2 cm and 15° of its pose at the release for the whole hold (the check looks at the end of its
trial only). A run stops as soon as the ball is past either
(it has left the grasp: the rest of the run would only simulate a fall). Per run:
``success``, ``held_s`` (time to that point, or the whole hold), ``drift_mm`` and
``rotation_deg`` at the end, ``force_rmse`` (each pad's contact force — MuJoCo's — against its
planned force over the :data:`SETTLE` before the release [N]), ``contact`` (share of steps
after the release with every pad pressing more than :data:`CONTACT_FORCE`), ``saturation``
(share of steps after the release with a motor command at its limit).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Iterable
from functools import lru_cache

import numpy as np

from .._validate import as_bool, as_float, as_seed, as_vector, check_name, positive, rigid_transform
from ..control.controllers import MOTOR_LIMITS
from ..control.grasp import GraspContact, HandGraspController
from ..errors import InvalidInputError
from ..grasp.physics import MAX_DISPLACEMENT, MAX_ROTATION
from ..hand.sites import point_of
from .hand_experiments import PINCH_VARIANTS, record_frame, stack_frames
from .hand_plant import CONTROL_DT, FRICTIONS, SUBJECTS, HandPlant

__all__ = ["HOLD_ORIENTATIONS", "HOLD_VARIANTS", "hand_disturbance", "hand_grasp_hold",
           "hold_capacity", "hold_metrics", "hold_plan", "hold_run", "hold_runs"]

# The hand orientations of tasks/grasp_tripod.toml: gravity in the hand frame [m/s²]
HOLD_ORIENTATIONS = {"palm_up": (0.0, -9.81, 0.0), "palm_sideways": (0.0, 0.0, -9.81),
                     "palm_down": (0.0, 9.81, 0.0)}
DIRECTIONS = ("+x", "-x", "+y", "-y", "+z", "-z")  # grasp.disturbance_set's names
HOLD_DURATION = 5.0  # [s] after the release (the hold)
DISTURBANCE_DURATION = 2.0  # [s] each disturbance's trial (the physics check's TRIAL_SECONDS)
# The pinch's controller variants that need no load cell (the ball has none) and no
# calibration run (the pinch's calibrates the thumb and index drives on its block only).
HOLD_VARIANTS = {v: PINCH_VARIANTS[v] for v in ("chain", "no_interaction")}
OPENING = 0.1  # [rad] every flexion joint of the plan's posture this far open at the start
FLEXION = {"thumb": (1, 3, 4), "index": (1, 2, 3), "middle": (1, 2, 3)}
CONTACT_FORCE = 0.05  # [N] a pad pressing more than this (normal part) is in contact
# [s] the planned forces held in full after the blend, before the release: the force RMSE's
# window (during the blend the controller asks for part of them only)
SETTLE = 0.1
MAX_HOLD = 120.0  # [s] the longest hold (a testbed task's MAX_DURATION)
MASS_FRACTION = 1.0  # the ball's mass, times the plan's capacity in its orientation
# tasks/grasp_tripod.toml's object and pose, and the plan drawn for it (diagnose_hold.py's)
BALL_RADIUS, BALL_FRICTION = 0.025, 0.8  # [m], [-]
BALL_POSITION = (0.09, 0.06, 0.01)  # [m] hand frame
PLAN_SAMPLES, PLAN_SEED, PLAN_MU = 2, 1, 0.8


def hold_plan(radius: float = BALL_RADIUS, position=BALL_POSITION,
              samples: int = PLAN_SAMPLES, seed: int = PLAN_SEED) -> tuple:
    """The planner's tripod on a sphere at ``position``, through the exo: ``(hand_exo, plan, T)``.

    ``grasp.plan_grasps(T_hand_object=T, hand_exo=HandExo.maestro(Hand.default()),
    mu=0.8, samples, seed, keep=1)``'s best plan on a sphere of ``radius`` [m] at
    ``position`` [m, hand frame] (≈ 1 s; the last few kept per process). Raises
    :class:`~exohand.errors.InvalidInputError` if it finds none.
    """
    return _plan(positive(radius, "radius", "m"),
                 tuple(float(x) for x in as_vector(position, 3, "position", "m")),
                 int(samples), as_seed(seed))


@lru_cache(maxsize=4)
def _plan(radius: float, position: tuple, samples: int, seed: int) -> tuple:
    from ..exo.hand_exo import HandExo
    from ..grasp.objects import Sphere
    from ..grasp.planner import plan_grasps
    from ..hand.hand import Hand

    hand = Hand.default()
    hand_exo = HandExo.maestro(hand)
    T = np.eye(4)
    T[:3, 3] = position
    plans = plan_grasps(hand, Sphere(radius=radius, mass=0.02), grasp="tripod",
                        T_hand_object=T, hand_exo=hand_exo, mu=PLAN_MU, samples=samples,
                        seed=seed, keep=1)
    if not len(plans):
        raise InvalidInputError(f"no tripod plan on the {2e3 * radius:g} mm sphere at "
                                f"{list(position)} m (rejected: {dict(plans.rejected)})")
    return hand_exo, plans[0], T


def hold_run(hand_exo, plan, T_hand_object, *, seed: int, gravity, mass: float,
             disturbance: str = "gravity", **options) -> dict:
    """One close–release–hold run of ``plan``: :func:`hold_runs` with one disturbance.

    ``options``: :func:`hold_runs`' keywords. Returns that disturbance's dict.
    """
    return hold_runs(hand_exo, plan, T_hand_object, seed=seed, gravity=gravity, mass=mass,
                     disturbances=(disturbance,), **options)[disturbance]


def hold_runs(hand_exo, plan, T_hand_object, *, seed: int, gravity, mass: float,
              disturbances: tuple[str, ...] = ("gravity",), obj=None,
              friction: float = BALL_FRICTION, subject: str = "testbed",
              variant: str = "chain", hold: float = HOLD_DURATION,
              plant_friction: str = "soft", release: bool = True,
              frames: float | None = None) -> dict[str, dict]:
    """Close–release–hold runs of ``plan`` on ``obj`` of ``mass`` [kg], one per disturbance.

    The fingers close once (the close does not depend on the forces: the controller blends
    them in only after it); each disturbance's run goes on from a copy of the closed plant and
    controller, as a run of its own would (a test checks it bit for bit).

    Parameters
    ----------
    hand_exo : HandExo
        The exo the plan was made through (mode ``"full"``).
    plan : GraspPlan
        A plan on ``obj`` (contacts in the object frame) through ``hand_exo``'s fingers (no
        palm contact: the palm is not driven through the exo).
    T_hand_object : ndarray, shape (4, 4)
        The plan's object pose in the hand frame [m].
    seed : int
        The plant's seed.
    gravity : array_like, shape (3,)
        Gravity in the hand frame [m/s²] (the hand's orientation).
    mass : float
        The object's mass [kg], > 0.
    disturbances : tuple of str
        ``"gravity"`` and/or ``"+x" … "-z"`` (``grasp.disturbance_set``): each run holds that
        disturbance's planned forces, and the plant pushes the ball with m (a − g) from the
        release on.
    obj : GraspObject, optional
        The object the plan was made on (any shape of ``exohand.grasp.objects``; its geometry
        and mass distribution, scaled to ``mass``). Default: the tasks' 50 mm ball.
    friction : float
        The object's friction coefficient.
    subject : str
        ``"testbed"`` or ``"human"``.
    variant : str
        A :data:`HOLD_VARIANTS` controller.
    hold : float
        [s] after the release.
    plant_friction : str
        ``HandPlant(friction=)``.
    release : bool
        False: the weld keeps holding the ball (a test of the scoring).
    frames : float, optional
        Record the run for a replay at this rate [1/s] (one disturbance only).

    Returns
    -------
    dict of str to dict
        Per disturbance: ``success``, ``held_s``, ``drift_mm``, ``rotation_deg``,
        ``force_rmse`` [N], ``contact``, ``saturation`` (module docstring); ``planned`` False
        when the planner's forces do not exist for this mass and load (then that run did not
        happen: not held, 0 s); ``frames`` with ``frames``.
    """
    from ..grasp.forces import distribute_forces, disturbance_set

    _checked_plan(plan)
    check_name(variant, HOLD_VARIANTS, "hold variant")
    check_name(plant_friction, FRICTIONS, "plant friction")
    mass = positive(mass, "mass", "kg")
    seed = as_seed(seed)
    check_name(subject, SUBJECTS, "subject")
    release = as_bool(release, "release")
    T_hand_object = rigid_transform(T_hand_object, "T_hand_object")
    hold = as_float(hold, "hold", "s", lo=CONTROL_DT, hi=MAX_HOLD)
    rate = None if frames is None else positive(frames, "frames", "1/s")
    loads = disturbance_set(gravity, True)
    if isinstance(disturbances, (str, bytes)) or not isinstance(disturbances, (tuple, list)):
        raise InvalidInputError(f"disturbances must be a tuple of names of {', '.join(loads)}, "
                                f"got {disturbances!r}")
    disturbances = tuple(disturbances)
    if not disturbances or len(set(disturbances)) != len(disturbances):
        raise InvalidInputError(f"disturbances must be distinct names of {', '.join(loads)}, "
                                f"got {disturbances!r}")
    for d in disturbances:
        check_name(d, tuple(loads), "disturbance")
    if rate is not None and len(disturbances) != 1:
        raise InvalidInputError("frames records one run: give one disturbance")
    g = loads["gravity"]
    R, p = T_hand_object[:3, :3], T_hand_object[:3, 3]
    spec = _spec(obj, mass, friction)
    fingers = set(hand_exo.finger_names)
    for c in plan.contacts:
        if c.finger not in fingers:
            raise InvalidInputError(f"hold_runs drives the fingers through the exo; the plan "
                                    f"has a contact on {c.finger!r} (fingers: "
                                    f"{', '.join(sorted(fingers))})")
    planned = distribute_forces(plan.contacts, mass=mass, gravity=g, com=spec.com,
                                hand_exo=hand_exo, q=plan.q, T_hand_object=T_hand_object,
                                disturbances=disturbances != ("gravity",),
                                point=plan.sites or "pad")
    # a run that does not happen: not held, 0 s, nothing else measured (None, never NaN)
    out = {d: {"planned": bool(planned[d].feasible), "success": False, "held_s": 0.0,
               "drift_mm": None, "rotation_deg": None, "force_rmse": None, "contact": None,
               "saturation": None} for d in disturbances}
    runs = [d for d in disturbances if planned[d].feasible]
    if not runs:
        return out
    contacts = {c.finger: GraspContact(R @ c.point + p, R @ c.normal, np.zeros(3))
                for c in plan.contacts}
    start = {f: hand_exo.modules[f].exo_angles(q) for f, q in opened(plan, hand_exo).items()}
    plant = HandPlant(seed=seed, subject=subject, obj=spec,
                      obj_pose=T_hand_object, exo=start, gravity_hand=g,
                      friction=plant_friction)
    ctrl = HandGraspController(hand_exo, contacts, dt=plant.timestep, posture=plan.q,
                               gravity_hand=g, **HOLD_VARIANTS[variant])
    every = None if rate is None else max(1, int(round(1.0 / (rate * plant.timestep))))
    recorded: list = []
    m = plant.measure()
    k = 0
    # the close: no force is blended in yet (HandGraspController.step: F = 0 · f_d)
    for k in range(int(round(ctrl.close_time / plant.timestep))):
        m = plant.step(ctrl.step(m))
        if every is not None and k % every == 0:
            recorded.append(record_frame(plant, m))
    closed = (plant, ctrl, m, k + 1)
    for i, d in enumerate(runs):
        forces = {c.finger: R @ f[:3] for c, f in zip(plan.contacts, planned[d].forces,
                                                      strict=True)}
        if i + 1 < len(runs):  # a copy of the closed state (the last run takes the original)
            state = copy.deepcopy(closed[:3], {id(hand_exo): hand_exo})
        else:
            state = closed[:3]
        out[d].update(_trial(*state, closed[3], forces, mass * (loads[d] - g), hold,
                             release, every, recorded))
        if every is not None:
            out[d]["frames"] = stack_frames(state[0], recorded)
    return out


def _trial(plant, ctrl, m, k0: int, forces: dict, push: np.ndarray, hold: float,
           release: bool, every: int | None, recorded: list) -> dict:
    """The blend, the release and the hold of one run, from the closed state at step ``k0``."""
    lo, hi = MOTOR_LIMITS
    n_window = int(round(SETTLE / plant.timestep))
    n_release = int(round((ctrl.close_time + ctrl.blend_time) / plant.timestep)) + n_window
    n = n_release + int(round(hold / plant.timestep))
    errors, touching, saturated = [], [], []
    P0, k_end, dropped = None, n, False
    for k in range(k0, n):
        cmd = ctrl.step(m, forces=forces)
        m = plant.step(cmd)
        if every is not None and k % every == 0:
            recorded.append(record_frame(plant, m))
        if P0 is None:
            if k + 1 > n_release - n_window:  # the settle: the pads' forces against the plan's
                errors += [float(np.sum((m.pad_forces[f] - forces[f]) ** 2)) for f in forces]
            if k + 1 == n_release:
                P0 = m.true_object_pose.copy()
                if release:
                    plant.release_object()
                    if np.any(push):
                        plant.push_object(push)
            continue
        touching.append(all(float(ctrl.contacts[f].normal @ m.pad_forces[f]) > CONTACT_FORCE
                            for f in forces))
        saturated.append(any(np.any((cmd[f] <= lo) | (cmd[f] >= hi)) for f in forces))
        drift, turn = _moved(P0, m.true_object_pose)
        if drift > MAX_DISPLACEMENT or turn > MAX_ROTATION:
            k_end, dropped = k + 1, True
            break
    drift, turn = _moved(P0, m.true_object_pose)
    return {"success": not dropped, "held_s": (k_end - n_release) * plant.timestep,
            "drift_mm": 1e3 * drift, "rotation_deg": math.degrees(turn),
            "force_rmse": math.sqrt(float(np.mean(errors))),
            "contact": float(np.mean(touching)), "saturation": float(np.mean(saturated))}


def _moved(P0: np.ndarray, P: np.ndarray) -> tuple[float, float]:
    """(How far [m] and how much [rad] pose ``P`` is from ``P0``)."""
    cos = (float(np.trace(P0[:3, :3].T @ P[:3, :3])) - 1.0) / 2.0
    return (float(np.linalg.norm(P[:3, 3] - P0[:3, 3])),
            math.acos(min(1.0, max(-1.0, cos))))


def hold_capacity(hand_exo, plan, T, gravity, obj=None) -> float:
    """The plan's capacity in the hand orientation ``gravity`` [kg] (``grasp.capacity``).

    ``obj``: the object the plan was made on (its centre of mass counts); default the tasks'
    50 mm ball.
    """
    from ..grasp.forces import capacity

    com = (0.0, 0.0, 0.0) if obj is None else _object(obj).com
    return float(capacity(_checked_plan(plan).contacts, com=com, gravity=gravity, hand_exo=hand_exo,
                          q=plan.q, T_hand_object=T,
                          point=plan.sites or "pad").mass)


def _object(obj):
    """``obj`` if it is an exohand grasp object, else a typed error."""
    from ..grasp.objects import GraspObject

    if not isinstance(obj, GraspObject):
        raise InvalidInputError(f"obj must be an exohand.grasp object (Sphere, Box, Mesh, ...), "
                                f"got {type(obj).__name__}")
    return obj


def opened(plan, hand_exo) -> dict[str, np.ndarray]:
    """The finger angles a hold run starts from [rad]: the plan's, opened off the object.

    Every flexion joint :data:`OPENING` less; a finger touching with its side (a lateral
    pinch's index) also :data:`OPENING` ulnarly at its MCP ab/ad (positive radially): flexing
    alone slides a side along the object. Clipped to the module's finger range.
    """
    out = {}
    for f, q in plan.q.items():
        q = np.array(q, dtype=float)
        q[list(FLEXION[f])] -= OPENING
        if point_of(plan.sites or "pad", f) == "side":
            q[0] -= OPENING
        out[f] = hand_exo.modules[f].finger.clip(q)
    return out


def _checked_plan(plan):
    """``plan`` if it is a grasp plan (contacts, posture), else a typed error."""
    from ..grasp.planner import GraspPlan

    if not isinstance(plan, GraspPlan):
        raise InvalidInputError(f"plan must be an exohand.grasp.GraspPlan, got "
                                f"{type(plan).__name__}")
    return plan


def _spec(obj, mass: float, friction: float):
    """``obj`` (default the tasks' ball) as the plant's plain data, its mass ``mass`` [kg].

    The shape and centre of mass as they are, the inertia scaled with the mass (the same
    distribution).
    """
    import dataclasses

    from ..grasp.objects import Sphere

    obj = Sphere(radius=BALL_RADIUS, mass=mass) if obj is None else _object(obj)
    try:
        spec = obj.spec(friction=friction)
    except InvalidInputError:  # a mesh with no file of its object-frame vertices: write one
        spec = _mesh_spec(obj, friction)
    return dataclasses.replace(spec, mass=mass,
                               inertia=np.asarray(spec.inertia) * (mass / spec.mass))


def _mesh_spec(obj, friction: float):
    """``obj.spec`` with its object-frame vertices in a file of their own (OBJ).

    The file is named by a hash of the vertices and faces in a per-user temporary folder
    (mode 0o700), so that the same mesh is one file and a replay can read it again. Each
    writer writes a fresh temporary file and renames it into place (``os.replace``, atomic
    on POSIX): a reader (MuJoCo compiling, another process) never sees a partial file.
    """
    import dataclasses
    import hashlib
    import os
    import tempfile

    vertices, faces = obj.surface_mesh()
    digest = hashlib.sha256(np.ascontiguousarray(vertices, dtype=float).tobytes()
                            + np.ascontiguousarray(faces, dtype=np.int64).tobytes())
    folder = os.path.join(tempfile.gettempdir(), f"exohand-meshes-{os.getuid()}")
    os.makedirs(folder, mode=0o700, exist_ok=True)
    if os.stat(folder).st_uid != os.getuid() or os.path.islink(folder):
        folder = tempfile.mkdtemp(prefix="exohand-meshes-")  # not ours: one of our own
    final = os.path.join(folder, f"{digest.hexdigest()[:24]}.obj")
    fd, scratch = tempfile.mkstemp(suffix=".obj", dir=folder)
    os.close(fd)
    try:
        spec = obj.spec(friction=friction, mesh_path=scratch)
        os.replace(scratch, final)
    finally:
        if os.path.exists(scratch):
            os.remove(scratch)
    return dataclasses.replace(spec, mesh_path=final)


_MEASURES = {"success_pct": lambda r: 100.0 * r["success"], "held_s": lambda r: r["held_s"],
             "force_rmse_n": lambda r: r["force_rmse"],
             "contact_pct": lambda r: 100.0 * r["contact"],
             "saturated_pct": lambda r: 100.0 * r["saturation"]}
_UNRUN = {"success_pct": 0.0, "held_s": 0.0, "contact_pct": 0.0}  # what a run not planned counts


def hold_metrics(prefix: str, cases: dict, variant: str) -> dict[str, float]:
    """One seed's flat metrics from its runs (case → :func:`hold_runs`' dict).

    ``<prefix>_success_pct_<variant>`` (share of the cases held), ``..._held_s_...`` (mean time
    held [s]), ``..._contact_pct_...`` (mean share of steps in contact), over every case;
    ``..._force_rmse_n_...`` and ``..._saturated_pct_...``, means over the cases that ran;
    and per case ``<prefix>_success_pct_<variant>_<case>`` (0 or 100) and
    ``<prefix>_held_s_<variant>_<case>``. A case with no planned forces counts as not held,
    0 s and no contact, and is left out of the force and saturation means; a metric no case
    ran is left out (never NaN).
    """
    out: dict[str, float] = {}
    for key, value in _MEASURES.items():
        vals = [value(r) if r["planned"] else _UNRUN.get(key) for r in cases.values()]
        vals = [v for v in vals if v is not None]
        if vals:
            out[f"{prefix}_{key}_{variant}"] = float(np.mean(vals))
    for case, r in cases.items():
        out[f"{prefix}_success_pct_{variant}_{case}"] = 100.0 * float(r["planned"] and
                                                                      r["success"])
        out[f"{prefix}_held_s_{variant}_{case}"] = r["held_s"] if r["planned"] else 0.0
    return out


def _over_seeds(per_seed: dict[int, dict[str, float]]) -> dict[str, float]:
    """Each metric's mean over the seeds, with the per-seed values as ``..._seed<k>``."""
    out: dict[str, float] = {}
    keys = {k for m in per_seed.values() for k in m}
    for key in sorted(keys):
        vals = []
        for s, m in sorted(per_seed.items()):
            if key in m:
                out[f"{key}_seed{s}"] = m[key]
                vals.append(m[key])
        out[key] = float(np.mean(vals))
    return out


def hand_grasp_hold(*, seeds: Iterable[int] = (1, 2), subject: str = "testbed",
                    variants: Iterable[str] = tuple(HOLD_VARIANTS),
                    duration: float = HOLD_DURATION, mass_fraction: float = MASS_FRACTION,
                    orientations: dict | None = None) -> dict[str, float]:
    """Hold the planned tripod in each hand orientation, per seed and variant; flat metrics.

    ``orientations``: name → gravity in the hand frame [m/s²] (default
    :data:`HOLD_ORIENTATIONS`). Keys: :func:`hold_metrics`' (prefix ``hand_grasp_hold``), the
    mean over the seeds, and each seed's as ``..._seed<k>``.
    """
    hand_exo, plan, T = hold_plan()
    orientations = dict(HOLD_ORIENTATIONS if orientations is None else orientations)
    fraction = positive(mass_fraction, "mass_fraction")
    masses = {o: fraction * hold_capacity(hand_exo, plan, T, g)
              for o, g in orientations.items()}
    out: dict[str, float] = {}
    for v in tuple(variants):
        per_seed = {}
        for s in tuple(seeds):
            cases = {}
            for o, g in orientations.items():
                if masses[o] <= 0.0:  # no mass is held in this orientation: nothing to run
                    cases[o] = {"planned": False}
                    continue
                cases[o] = hold_run(hand_exo, plan, T, seed=s, gravity=g, mass=masses[o],
                                    subject=subject, variant=v, hold=duration)
            per_seed[s] = hold_metrics("hand_grasp_hold", cases, v)
        out.update(_over_seeds(per_seed))
    return out


def hand_disturbance(*, seeds: Iterable[int] = (1, 2), subject: str = "testbed",
                     variants: Iterable[str] = tuple(HOLD_VARIANTS),
                     duration: float = DISTURBANCE_DURATION,
                     mass_fraction: float = MASS_FRACTION,
                     gravity=HOLD_ORIENTATIONS["palm_up"]) -> dict[str, float]:
    """The six disturbances while holding the planned tripod, per seed and variant.

    Each disturbance is its own run from the same close (:func:`hold_runs`); the ball's mass
    is ``mass_fraction`` × the capacity in the ``gravity`` orientation.
    Keys: :func:`hold_metrics`' (prefix ``hand_disturbance``), the mean over the seeds, and
    each seed's as ``..._seed<k>``.
    """
    hand_exo, plan, T = hold_plan()
    mass = positive(mass_fraction, "mass_fraction") * hold_capacity(hand_exo, plan, T,
                                                                    gravity)
    out: dict[str, float] = {}
    for v in tuple(variants):
        per_seed = {}
        for s in tuple(seeds):
            if mass <= 0.0:
                cases = {d: {"planned": False} for d in DIRECTIONS}
            else:
                cases = hold_runs(hand_exo, plan, T, seed=s, gravity=gravity, mass=mass,
                                  disturbances=DIRECTIONS, subject=subject, variant=v,
                                  hold=duration)
            per_seed[s] = hold_metrics("hand_disturbance", cases, v)
        out.update(_over_seeds(per_seed))
    return out
