"""Grasp planning on object primitives: reach the object, reject collisions, rank.

For each sample the planner starts the fingers of the grasp from a seeded random posture about
a precision-grasp preshape (:data:`PRESHAPE`: the thumb opposed) and slides every pad onto the
object (:meth:`exohand.hand.hand_ik.HandIK.touch`: each solver step aims each pad at the surface
point nearest it, and pulls its palmar side to within :data:`FACING` of that point's inward
normal), so the contact set is sampled through the posture. The IK keeps the links of
different fingers, and the object and every link but the distal phalanges, 1 mm apart as
they move (placo's self-collision constraint on the URDF's ``<collision>`` geometry):
without it the fingers slid into each other and through the object on every sample. It keeps
the grasp if

* every pad is on the surface (1e-6 m) and faces it within the cone;
* with an exoskeleton, every module assembles there with its transmission angles in 30…150°
  and its slider on the rail (the exo's ROM);
* nothing collides (Pinocchio's collision models of the URDFs' ``<collision>`` geometry with
  hpp-fcl): the object against every hand link — the contacting distal phalanges may press
  :data:`SOFT_TISSUE` into it —, links of different fingers against each other, and with an
  exoskeleton the links of different modules against each other; the fingers not in the grasp
  stay straight;
* it is in force closure.

Kept grasps are ranked by score = ε_L1 (torques about the object's centre of mass) + 1 if the
contact forces can hold the object (its own mass) under gravity and every disturbance of the
capacity's set, with the finger links' own weight in the same hand orientation, within every
limit (:func:`~exohand.grasp.distribute_forces`); the best ``keep`` get their
:func:`~exohand.grasp.capacity`. Without an exoskeleton the human's budget bounds the joint
torques (:data:`~exohand.grasp.forces.HUMAN_BUDGET`). The object is any
:class:`~exohand.grasp.objects.GraspObject` (primitive or mesh) at ``T_hand_object``, which
the planner keeps fixed (the pose search is the next issue's). Seeded and deterministic.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .._validate import (
    as_float,
    as_seed,
    as_vector,
    bounded_int,
    check_name,
    instance,
    rigid_transform,
)
from ..errors import AssemblyError, InvalidInputError
from ..exo.hand_exo import HandExo
from ..hand.hand import Hand
from ..hand.sites import point_of
from .collisions import HandCollisions
from .contacts import MAX_MU, MAX_TORSION, MODELS, Contact
from .forces import (
    DEFAULT_BUDGET,
    MAX_MASS,
    Capacity,
    GraspForces,
    _gravity,
    _nonnegative,
    capacity,
    distribute_forces,
)
from .objects import GraspObject
from .quality import ferrari_canny, force_closure, grasp_isotropy, hand_manipulability

__all__ = ["FACING", "MAX_SAMPLES", "PRESHAPE", "SAMPLE_SECONDS", "SOFT_TISSUE", "GraspPlan",
           "GraspPlans", "plan_grasps"]

# [m] how far a touching distal phalanx (or a palm the object rests on) may press into the
# object: the fingertip pulp compresses ≈ 1.5-2 mm under 1 N (Serina, Mote & Rempel,
# J. Biomech. 30, 1997) [E]
SOFT_TISSUE = 2e-3
# Where the warm starts are drawn around, per finger of exohand's hand [rad] (others: mid-range):
# a precision-grasp preshape [E] — fingers half curled at rest ab/ad with DIP ≈ 2/3 PIP, the
# thumb palmar-abducted (opposed) and lightly flexed, its brace at 0.
# How near its normal the IK pulls each pad [rad] (the rest of the cone is left to the posture:
# pulling pads exactly onto their normals drives ab/ad to its limits and the fingers across
# each other; measured on the default hand, see the closing note of issue 9) [E].
FACING = math.radians(10.0)
PRESHAPE = {"index": (0.0, 0.7, 0.8, 0.5), "middle": (0.0, 0.7, 0.8, 0.5),
            "thumb": (0.5, 0.25, 0.0, 0.4, 0.35)}
_REACH_TOL = 1e-6  # [m]
# Warm starts per call, checked before any work (issue 19): a sample (the multi-pad IK with
# collision avoidance, the collision and ROM checks, the force QP) takes up to
# SAMPLE_SECONDS here (2 cores; most take a third of it), so the bound is about 15 minutes.
MAX_SAMPLES = 2000
SAMPLE_SECONDS = 0.5


class GraspPlan(NamedTuple):
    """One planned grasp.

    Attributes
    ----------
    q : dict of str to ndarray
        Finger angles [rad].
    T_hand_object : ndarray, shape (4, 4)
        Object pose in the hand frame.
    contacts : tuple of Contact
        In the object frame.
    quality : dict of str to float
        ``epsilon_l1``, ``isotropy``, ``manipulability`` (every plan is in force closure).
    forces : GraspForces
        Per disturbance, the contact forces, finger and exo torques, motor commands and
        margins at the object's mass in the planned hand orientation.
    capacity : Capacity or None
        The grasp's :func:`~exohand.grasp.capacity` (the best ``keep`` plans; None for the
        others).
    ik_errors : dict of str to float
        Pad-to-contact distances [m].
    normal_angles : dict of str to float
        Pad direction to contact normal angles [rad].
    clearance : float
        Smallest distance between bodies that must not touch, beyond what is allowed [m].
    transmission : float or None
        Smallest distance of any exo transmission angle from the 30°/150° limits [rad].
    score : float
        The ranking value (higher is better): ε_L1 + 1 if the forces hold the object at a
        given pose; the capacity [kg] (+ ε_L1 / 1000 for ties) when the pose was searched.
    gravity : ndarray, shape (3,)
        Gravity in the hand frame [m/s²]: the orientation planned for.
    grasp : str or None
        The grasp type's name (:data:`~exohand.grasp.types.GRASP_TYPES`) when one was given.
    preshape : dict of str to ndarray or None
        The warm start the IK closed from [rad] (the physics check closes from it).
    sites : dict of str to str or None
        Each finger's contact site (``"pad"``, ``"tip"``, ``"side"``; None: every finger's
        pad): where the contact sits on the finger, what its Jacobian is taken at.
    """

    q: dict
    T_hand_object: np.ndarray
    contacts: tuple
    quality: dict
    forces: GraspForces
    capacity: Capacity | None
    ik_errors: dict
    normal_angles: dict
    clearance: float
    transmission: float | None
    score: float
    gravity: np.ndarray
    grasp: str | None = None
    preshape: dict | None = None
    sites: dict | None = None


class GraspPlans(list):
    """Ranked :class:`GraspPlan` s (best first), with why the other samples were rejected.

    Attributes
    ----------
    rejected : dict of str to int
        Reason → number of samples.
    """

    def __init__(self, plans, rejected: dict[str, int]):
        super().__init__(plans)
        self.rejected = dict(rejected)

    @property
    def why(self) -> str:
        """One line: how many grasps were kept, and the rejections by reason."""
        parts = ", ".join(f"{k}: {v}" for k, v in sorted(self.rejected.items(),
                                                          key=lambda kv: (-kv[1], kv[0])))
        return f"{len(self)} grasps kept; rejected: {parts or 'none'}"


def plan_grasps(hand, obj, *, T_hand_object=None, grasp=None,
                fingers: tuple[str, ...] = ("thumb", "index", "middle"),
                hand_exo=None, mu: float = 0.5, gravity=(0.0, -9.81, 0.0), samples: int = 24,
                seed: int = 0, spread: float | None = None, cone: float = math.radians(35.0),
                facing: float | None = None, preshape: dict | None = None, keep: int = 3,
                model: str = "point", torsion: float = 0.0, mass: float | None = None,
                human_budget=DEFAULT_BUDGET) -> GraspPlans:
    """Plan multi-finger grasps of ``obj`` with ``hand`` (and its exoskeleton).

    Parameters
    ----------
    hand : Hand
        The hand.
    obj : GraspObject
        The object (a primitive or a :class:`~exohand.grasp.objects.Mesh`), in its own frame;
        its ``mass`` and ``com`` are what the forces hold.
    T_hand_object : ndarray, shape (4, 4), optional
        Where the object sits in the hand frame, kept fixed. ``None``: the pose is searched
        with the posture (:mod:`exohand.grasp.search`), plans are ranked by capacity and
        only those that hold ``mass`` are kept.
    grasp : str or GraspType, optional
        A grasp type of :data:`~exohand.grasp.types.GRASP_TYPES` (or a custom one): its
        fingers, contact model and torsion replace ``fingers``, ``model`` and ``torsion``
        (default with a searched pose: ``"tripod"``).
    fingers : tuple of str
        The fingers of the grasp: ``("thumb", "index")`` a pinch, three a tripod.
    hand_exo : HandExo, optional
        The exoskeleton the hand wears (its ROM, collisions and actuator limits then count);
        without one the human's budget bounds the joint torques.
    mu : float
        Friction coefficient of every contact, in [0, 10].
    gravity : array_like, shape (3,)
        Gravity in the hand frame [m/s²], |g| in [1, 30]: the hand orientation (default
        (0, −9.81, 0): palm up, the object resting on the fingers' palmar side).
    samples : int
        Warm starts tried, 1 to :data:`MAX_SAMPLES` (each takes up to
        :data:`SAMPLE_SECONDS`).
    seed : int
        Seeds the warm starts (``None`` is refused: a run must be repeatable).
    spread : float, optional
        Spread of the warm starts about the preshape, as a fraction of each joint's half
        range (default 0.3 at a given pose, 0.1 about a searched pose's preshape).
    cone : float
        Largest angle between a pad's palmar direction and its contact normal [rad].
    facing : float, optional
        How near its normal the IK pulls each pad [rad] (default :data:`FACING`, at most
        ``cone``).
    preshape : dict of str to array_like, optional
        Warm-start centre per finger [rad] (default :data:`PRESHAPE`; fingers it does not
        name start about mid-range).
    keep : int
        With a searched pose, how many plans are returned, best first (each with its
        capacity); at a given pose, how many of the best get their capacity (every plan is
        returned, the rest with ``capacity=None``). >= 1.
    model, torsion : str, float
        Contact model (``"point"`` or ``"soft"``) and soft-finger torsion [m].
    mass : float, optional
        The mass the forces hold [kg] (default ``obj.mass``); with a searched pose every kept
        plan must hold it too.
    human_budget : float or None
        Torque budget of the human at joints no motor drives [N·m] (default: 0 with an exo,
        :data:`~exohand.grasp.forces.HUMAN_BUDGET` without; None: unbounded).

    Returns
    -------
    GraspPlans
        Ranked best first (maybe empty: ``.why`` says what rejected the samples).
    """
    hand = instance(hand, Hand, "hand", "an exohand.Hand")
    obj = instance(obj, GraspObject, "obj",
                   "an exohand.grasp object (Sphere, Cylinder, Box, Ellipsoid, Capsule, Mesh)")
    gtype = None
    if grasp is not None or T_hand_object is None:
        from .types import GRASP_TYPES, GraspType

        gtype = grasp if isinstance(grasp, GraspType) else GRASP_TYPES[
            check_name("tripod" if grasp is None else grasp, GRASP_TYPES, "grasp type")]
        fingers, model, torsion = gtype.fingers, gtype.model, gtype.torsion
    if T_hand_object is None:
        T = None
    else:
        T = rigid_transform(T_hand_object, "T_hand_object")
        if float(np.max(np.abs(T[:3, 3]))) > 1.0:
            raise InvalidInputError(f"T_hand_object must put the object within ±1 m of the "
                                    f"hand, got {T[:3, 3].tolist()}")
    if not isinstance(fingers, (tuple, list)) or not all(isinstance(f, str) for f in fingers):
        raise InvalidInputError(f"fingers must be a tuple of finger names, got {fingers!r}")
    for f in fingers:
        check_name(f, hand.finger_names, "finger")
    palm = gtype is not None and gtype.palm
    if len(set(fingers)) != len(fingers) or len(fingers) + int(palm) < 2:
        raise InvalidInputError(f"fingers must be two or more distinct fingers, got {fingers}")
    if hand_exo is not None:
        instance(hand_exo, HandExo, "hand_exo", "an exohand.HandExo or None")
        hand_exo.check_worn_by(hand)
        missing = [f for f in fingers if f not in hand_exo.modules]
        if missing:
            raise InvalidInputError(f"fingers {', '.join(missing)} wear no exo module; "
                                    f"modules: {', '.join(hand_exo.modules)}")
    mu = as_float(mu, "mu", lo=0.0, hi=MAX_MU)
    cost = (f"≈ {SAMPLE_SECONDS:g} s each: {MAX_SAMPLES} take ≈ "
            f"{MAX_SAMPLES * SAMPLE_SECONDS / 60:.0f} min")
    samples = bounded_int(samples, "samples", lo=1, hi=MAX_SAMPLES, cost=cost)
    keep = bounded_int(keep, "keep", lo=1, hi=MAX_SAMPLES,
                       cost="each kept plan gets a capacity, ≈ 7 conic programs")
    if seed is None:
        raise InvalidInputError("seed must be an integer >= 0, got None: plans are seeded so "
                                "that a run can be repeated (the default is 0)")
    seed = as_seed(seed)
    spread = as_float((0.3 if T is not None else 0.1) if spread is None else spread, "spread",
                      lo=0.0, hi=1.0)
    mass = obj.mass if mass is None else as_float(mass, "mass", "kg", lo=0.0, hi=MAX_MASS)
    cone = as_float(cone, "cone", "rad", expect="an angle in (0, π/2]")
    if not 0.0 < cone <= 0.5 * math.pi:
        raise InvalidInputError(f"cone must be an angle in (0, π/2] [rad], got {cone!r}")
    if facing is not None:
        facing = as_float(facing, "facing", "rad", lo=0.0, hi=cone)
    if preshape is not None:
        if not isinstance(preshape, dict):
            raise InvalidInputError(f"preshape must be a dict of finger name to joint angles "
                                    f"[rad], got {preshape!r}")
        preshape = {check_name(f, hand.finger_names, "finger"):
                    as_vector(v, hand.finger(f).nq, f"preshape[{f!r}]", "rad")
                    for f, v in preshape.items()}
    check_name(model, MODELS, "contact model")
    torsion = as_float(torsion, "torsion", "m", lo=0.0, hi=MAX_TORSION)
    if human_budget is not None and human_budget is not DEFAULT_BUDGET:
        human_budget = _nonnegative(human_budget, "human_budget", "N·m")
    g = _gravity(gravity, "gravity")
    if T is None:
        return _search_grasps(hand, obj, gtype, hand_exo, mass, mu, g, samples, seed, keep,
                              spread, cone, facing, human_budget)
    if palm:
        raise InvalidInputError(f"grasp '{gtype.name}' rests the object on the palm, which "
                                "needs the searched pose: give T_hand_object=None")
    point = "pad" if gtype is None else gtype.points
    plans = _plan_grasps(hand, obj, T, tuple(fingers), hand_exo, mu, g, samples, seed, spread,
                         cone, facing, preshape, keep, model, torsion, human_budget, mass,
                         point=point)
    if gtype is not None:
        plans[:] = [p._replace(grasp=gtype.name) for p in plans]
    return plans


def _plan_grasps(hand, obj, T, fingers, hand_exo, mu, g, samples, seed, spread, cone,
                 facing, preshape, keep, model, torsion, human_budget,
                 mass: float | None = None, point="pad") -> GraspPlans:
    """:func:`plan_grasps` on checked inputs (``T``: T_hand_object, ``g``: gravity [m/s²]).

    ``mass``: the forces' [kg] (default ``obj.mass``); ``point``: the contact site, or one
    per finger (:func:`exohand.hand.sites.sites`).

    ``keep`` 0: no capacity (the grasp task runner computes its own in every orientation).
    """
    from ..hand.hand_ik import HandIK

    R, centre = T[:3, :3], T[:3, 3]
    ik = HandIK(hand, point=point, obstacle=obj, obstacle_pose=T)  # apart, off the object
    sites = {f: point_of(point, f) for f in fingers}
    checker = HandCollisions(hand, obj, T, fingers, hand_exo, soft_tissue=SOFT_TISSUE)
    surface = obj.in_hand(T)
    limits = hand if hand_exo is None else hand_exo  # without an exo, the human's budget
    com = obj.com
    rng = np.random.default_rng(seed)
    held = _held(hand, fingers, hand_exo)
    facing = min(FACING, cone) if facing is None else facing
    shapes = PRESHAPE if preshape is None else preshape
    starts = {}
    for f in fingers:
        finger = hand.finger(f)
        mid = 0.5 * (finger.lower + finger.upper)
        starts[f] = (np.clip(np.asarray(shapes[f], dtype=float), finger.lower, finger.upper)
                     if f in shapes and len(shapes[f]) == finger.nq else mid)
    rejected: dict[str, int] = {}
    plans = []
    for _ in range(samples):
        q0 = {}
        for f in fingers:
            finger = hand.finger(f)
            half = 0.5 * (finger.upper - finger.lower)
            q0[f] = np.clip(starts[f] + spread * half * rng.uniform(-1.0, 1.0, finger.nq),
                            finger.lower, finger.upper)
        sol, points, normals = ik.touch(surface, fingers, cone=cone, facing=facing, q0=q0,
                                        held=held, couplings=_dip_laws(hand, fingers, hand_exo))
        if max(sol.position_errors.values()) > _REACH_TOL:
            _count(rejected, "a pad cannot reach the surface")
            continue
        if max(sol.normal_angles.values()) > cone:
            _count(rejected, "a pad cannot face the surface within the cone")
            continue
        q = sol.q
        margin = None
        if hand_exo is not None:
            margin = _exo_margin(hand_exo, q)
            if margin is None:
                _count(rejected, "outside an exo module's ROM")
                continue
        clearance, what = checker.clearance(q, hand_exo)
        if what:
            _count(rejected, what)
            continue
        contacts = [Contact(R.T @ (points[f] - centre), R.T @ normals[f], mu=mu, model=model,
                            torsion=torsion, finger=f,
                            tangent=R.T @ _hand_tangent(hand, f, q, normals[f]))
                    for f in fingers]
        if not force_closure(contacts, com=com):
            _count(rejected, "not in force closure")
            continue
        forces = distribute_forces(contacts, mass=obj.mass if mass is None else mass,
                                   gravity=g, com=com, hand_exo=limits, q=q, T_hand_object=T,
                                   human_budget=human_budget, point=sites)
        eps = ferrari_canny(contacts, com=com)
        quality = {"epsilon_l1": eps, "isotropy": grasp_isotropy(contacts, com=com),
                   "manipulability": hand_manipulability(hand, q, point=sites)}
        plans.append(GraspPlan(q, T, tuple(contacts), quality, forces, None,
                               sol.position_errors, sol.normal_angles, clearance, margin,
                               eps + (1.0 if forces.feasible else 0.0), g, sites=sites))
    plans.sort(key=lambda p: -p.score)
    best = [plan._replace(capacity=capacity(plan.contacts, com=com, gravity=g,
                                            hand_exo=limits, q=plan.q, T_hand_object=T,
                                            human_budget=human_budget, point=sites))
            for plan in plans[:keep]]
    return GraspPlans(best + plans[len(best):], rejected)


def _search_grasps(hand, obj, gtype, hand_exo, mass, mu, g, samples, seed, keep, spread,
                   cone, facing, human_budget) -> GraspPlans:
    """:func:`plan_grasps` with the object's pose searched (checked inputs).

    Every candidate: a preshape drawn from the grasp type's (the best-opposed postures), an
    orientation, the position that lays the surface on the preshape's pads
    (:mod:`exohand.grasp.search`), then :class:`~exohand.grasp.search.GraspIK` closes the
    fingers from the opened preshape with the object free; the checks are the given pose's.
    Plans are ranked by capacity (ties by ε_L1), and only those whose capacity range holds
    ``mass`` are kept.
    """
    from . import search as S

    fingers = gtype.fingers
    ik = S.GraspIK(hand, obj, point=gtype.points, palm=gtype.palm, soft_tissue=SOFT_TISSUE,
                   pulp=bool(S.PULP_SEARCH))
    checker = HandCollisions(hand, obj, np.eye(4), fingers, hand_exo, soft_tissue=SOFT_TISSUE,
                             palm=gtype.palm)
    palm = S._Palm(hand) if gtype.palm else None
    limits = hand if hand_exo is None else hand_exo  # without an exo, the human's budget
    com = obj.com
    rng = np.random.default_rng(seed)
    held = _held(hand, fingers, hand_exo)
    facing = min(FACING, cone) if facing is None else facing

    def rom(q) -> bool:
        return hand_exo is None or _exo_margin(hand_exo, q) is not None

    preshapes = S.preshapes(hand, gtype, held, hand_exo, rng, checker, rom, seed)
    # A left exohand hand is the mirror image of a right one (z → −z): its candidates are the
    # right hand's, mirrored (the preshapes and pads already are; the orientation is drawn so)
    mirror = np.diag([1.0, 1.0, -1.0]) if hand.side == "left" else None
    axes = S._principal_axes(obj)
    rejected: dict[str, int] = {}
    plans = []
    for k in range(samples):
        noise = {}
        for f in fingers:
            finger = hand.finger(f)
            noise[f] = spread * 0.5 * (finger.upper - finger.lower) * rng.uniform(
                -1.0, 1.0, finger.nq)
            noise[f][[j for j, n in enumerate(finger.joint_names) if n in held]] = 0.0
        if mirror is None:
            R0 = S._orientation(rng, k, axes, gtype, preshapes.direction)
        else:  # a left hand: the right hand's draw, mirrored (the same numbers from rng)
            R0 = mirror @ S._orientation(rng, k, axes, gtype, mirror @ preshapes.direction) \
                @ mirror
        pose, q0 = S._fit(hand, obj, gtype, preshapes, noise, R0, None, palm, rng, checker,
                          hand_exo, aligned=k % 2 == 0 and not gtype.palm)
        if pose is None:
            _count(rejected, "no object pose fits the preshape")
            continue
        q0 = S._opened(hand, q0, held)
        pose = S._clear_start(checker, pose, q0, hand_exo)
        sol = ik.solve(pose, q0, held, fingers, cone=cone, facing=facing,
                       choose=S.PULP_SEARCH)
        sites = sol.sites  # (the pulp's site each pad touches with)
        pose, q = sol.T_hand_object, sol.q
        if sol.failed:  # (its contacts are the start's: counted as unreachable before)
            _count(rejected, "the IK failed (its start in a collision, or the object drifted "
                             "away)")
            continue
        if max(v for f, v in sol.position_errors.items() if f != "palm") > _REACH_TOL:
            _count(rejected, "a pad cannot reach the surface")
            continue
        if sol.position_errors.get("palm", 0.0) > _REACH_TOL:
            _count(rejected, "the object does not rest on the palm")
            continue
        if max(sol.normal_angles.values()) > cone:
            _count(rejected, "a pad cannot face the surface within the cone")
            continue
        margin = None
        if hand_exo is not None:
            margin = _exo_margin(hand_exo, q)
            if margin is None:
                _count(rejected, "outside an exo module's ROM")
                continue
        checker.move_object(pose)
        clearance, what = checker.clearance(q, hand_exo)
        if what:
            _count(rejected, what)
            continue
        Ro = pose[:3, :3]
        contacts = [Contact(sol.points[f], sol.normals[f], mu=mu, model=gtype.model,
                            torsion=gtype.torsion, finger=f,
                            tangent=Ro.T @ _hand_tangent(hand, f, q, Ro @ sol.normals[f]))
                    for f in fingers]
        if gtype.palm:
            contacts.append(Contact(sol.points["palm"], sol.normals["palm"], mu=mu,
                                    model="point", finger="palm",
                                    tangent=Ro.T @ _hand_tangent(hand, "palm", q,
                                                                 Ro @ sol.normals["palm"])))
        if not force_closure(contacts, com=com):
            _count(rejected, "not in force closure")
            continue
        options = {"com": com, "gravity": g, "hand_exo": limits, "q": q,
                   "T_hand_object": pose, "human_budget": human_budget, "point": sites}
        cap = capacity(contacts, **options)
        if cap.range is None or not cap.range[0] <= mass <= cap.range[1]:
            _count(rejected, "needs a heavier object" if cap.range is not None
                   and mass < cap.range[0] else "holds less than the mass")
            continue
        forces = distribute_forces(contacts, mass=mass, **options)
        eps = ferrari_canny(contacts, com=com)
        quality = {"epsilon_l1": eps, "isotropy": grasp_isotropy(contacts, com=com),
                   "manipulability": hand_manipulability(hand, q, point=sites)}
        plans.append(GraspPlan(q, pose, tuple(contacts), quality, forces, cap,
                               {f: v for f, v in sol.position_errors.items()},
                               sol.normal_angles, clearance, margin,
                               cap.mass + 1e-3 * eps, g, gtype.name, q0, sites))
    plans.sort(key=lambda p: -p.score)  # stable: ties keep the candidate order
    if len(plans) > keep:
        _count(rejected, "ranked below the best kept", len(plans) - keep)
    return GraspPlans(plans[:keep], rejected)


# ---------------------------------------------------------------------- internals
def _held(hand, fingers, hand_exo) -> dict[str, float]:
    """Joints the IK holds [rad]: the fingers not in the grasp straight, the modules' held."""
    held = {}
    for f in hand.finger_names:
        if f not in fingers:
            finger = hand.finger(f)
            held.update(zip(finger.joint_names, np.clip(0.0, finger.lower, finger.upper),
                            strict=True))
    if hand_exo is not None:
        for f in fingers:
            if f in hand_exo.modules:
                held.update(hand_exo.modules[f].held)
    return held


def _hand_tangent(hand, f: str, q: dict, n: np.ndarray) -> np.ndarray:
    """A contact's first tangent t₁ in the hand frame: along the touching phalanx.

    The pyramids that linearise the friction cones (ε_L1, force closure) are then fixed to the
    hand, not to the object's frame: rotating the frame an object is described in leaves a
    plan's ε and closure as they are (with the normal's own default tangent, ε moved by up to
    161 %: ``benchmarks/epsilon_frame.py``), and a left hand's mirrored grasp gets the mirrored
    pyramid (the edge set is symmetric about t₁). The distal phalanx's +x (the palm's: the
    hand's distal +x); its +z (the flexion axis, ⟂ x) where x lies within ≈ 6° of the normal n
    (only a model whose distal frame is not along its phalanx gets there).
    """
    if f == "palm":
        axes = np.eye(3)
    else:
        finger = hand.finger(f)
        axes = finger.T_hand_base[:3, :3] @ finger.pose(q[f], frame=f"{f}_distal")[:3, :3]
    x, z = axes[:, 0], axes[:, 2]
    return x if np.linalg.norm(x - n * float(x @ n)) > 0.1 else z


def _count(d: dict, key: str, n: int = 1) -> None:
    d[key] = d.get(key, 0) + n


def _dip_laws(hand, fingers, hand_exo) -> dict | None:
    """The as-built modules' DIP laws as HandIK couplings (None: no module couples a joint)."""
    laws = {}
    for f in fingers:
        reduced = None if hand_exo is None else getattr(hand_exo.modules.get(f), "reduced", None)
        if reduced is not None:  # θ_dip = offset + k θ_pip (ab/ad is held)
            offset, k = reduced.dip_law
            names = hand.finger(f).joint_names
            laws[names[3]] = (names[2], k, offset)
    return laws or None


def _exo_margin(hand_exo, q) -> float | None:
    """Smallest transmission-angle distance from 30°/150° over the modules (None: off ROM)."""
    lo, hi = math.radians(30.0), math.radians(150.0)
    worst = math.inf
    for f, qf in q.items():
        module = hand_exo.modules.get(f)
        if module is None:
            continue
        try:  # (as built, a posture off the module's DIP law is off its ROM too)
            reduced = getattr(module, "reduced", None)
            if reduced is None:  # one pass of the closed forms for both (as the two calls)
                state = module.state(module.exo_angles(qf))
                mu, s = state.transmission, state.slide
            else:
                mu = module.transmission_angles(qf)
                s = reduced.full.slide(reduced.full_exo_angles(module.exo_angles(qf)))
            a, b = module.geometry.slide_range
        except (AssemblyError, InvalidInputError):
            return None
        margin = float(np.min(np.minimum(mu - lo, hi - mu)))
        if margin < 0.0 or not a <= s <= b:
            return None
        worst = min(worst, margin)
    return worst
