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

Kept grasps are ranked by score = ε_L1 + 1 if the contact forces can hold the object's weight
(and the finger links' own, in the same hand orientation) within every limit
(:func:`~exohand.grasp.distribute_forces`); the best ``keep`` get the heaviest object they
can hold. Seeded and deterministic.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .._validate import (
    MAX_EFFORT,
    as_float,
    as_seed,
    as_vector,
    bounded_int,
    check_name,
    instance,
    unit_vector,
)
from ..errors import AssemblyError, InvalidInputError
from ..exo.hand_exo import HandExo
from ..hand.hand import Hand
from .contacts import MAX_MU, MAX_TORSION, MODELS, Contact
from .forces import (
    MAX_MASS,
    ForceDistribution,
    distribute_forces,
    gravity_wrench,
    heaviest_object,
)
from .objects import Box, Cylinder, Sphere
from .quality import ferrari_canny, force_closure, grasp_isotropy, hand_manipulability

__all__ = ["FACING", "MAX_SAMPLES", "PRESHAPE", "SAMPLE_SECONDS", "SOFT_TISSUE", "GraspPlan",
           "GraspPlans", "plan_grasps"]

SOFT_TISSUE = 1e-3  # [m] how far a contacting distal phalanx may press into the object [E]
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
_STANDARD_GRAVITY = 9.81  # [m/s²]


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
    forces : ForceDistribution
        Contact forces, finger and exo torques, motor commands and margins at the task's mass
        and hand orientation.
    heaviest_mass : float or None
        The heaviest object this grasp holds [kg] (the best ``keep`` plans with an
        exoskeleton only: without one no actuator limit binds, so there is none).
    limit : tuple of str
        What limits that mass (the binding constraints just above it).
    ik_errors : dict of str to float
        Pad-to-contact distances [m].
    normal_angles : dict of str to float
        Pad direction to contact normal angles [rad].
    clearance : float
        Smallest distance between bodies that must not touch, beyond what is allowed [m].
    transmission : float or None
        Smallest distance of any exo transmission angle from the 30°/150° limits [rad].
    score : float
        The ranking value (higher is better).
    """

    q: dict
    T_hand_object: np.ndarray
    contacts: tuple
    quality: dict
    forces: ForceDistribution
    heaviest_mass: float | None
    limit: tuple
    ik_errors: dict
    normal_angles: dict
    clearance: float
    transmission: float | None
    score: float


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


def plan_grasps(hand, obj, *, fingers: tuple[str, ...] = ("thumb", "index", "middle"),
                hand_exo=None, mu: float = 0.5, mass: float | None = None,
                gravity_hand=(0.0, -1.0, 0.0), samples: int = 24, seed: int = 0,
                spread: float = 0.3, cone: float = math.radians(35.0),
                facing: float | None = None, preshape: dict | None = None, keep: int = 3,
                model: str = "point", torsion: float = 0.0,
                human_budget: float = 0.0) -> GraspPlans:
    """Plan multi-finger grasps of ``obj`` with ``hand`` (and its exoskeleton).

    Parameters
    ----------
    hand : Hand
        The hand.
    obj : Sphere, Cylinder or Box
        The object, with its pose in the hand frame.
    fingers : tuple of str
        The fingers of the grasp: ``("thumb", "index")`` a pinch, three a tripod.
    hand_exo : HandExo, optional
        The exoskeleton the hand wears (its ROM, collisions and actuator limits then count).
    mu : float
        Friction coefficient of every contact.
    mass : float, optional
        The object's mass [kg] (default: at 500 kg/m³).
    gravity_hand : array_like, shape (3,)
        Gravity's direction in the hand frame: the hand orientation (default (0, −1, 0):
        palm up, the object resting on the fingers' palmar side).
    samples : int
        Warm starts tried, 1 to :data:`MAX_SAMPLES` (each takes up to
        :data:`SAMPLE_SECONDS`).
    seed : int
        Seeds the warm starts (``None`` is refused: a run must be repeatable).
    spread : float
        Spread of the warm starts about the preshape, as a fraction of each joint's half
        range.
    cone : float
        Largest angle between a pad's palmar direction and its contact normal [rad].
    facing : float, optional
        How near its normal the IK pulls each pad [rad] (default :data:`FACING`, at most
        ``cone``).
    preshape : dict of str to array_like, optional
        Warm-start centre per finger [rad] (default :data:`PRESHAPE`; fingers it does not
        name start about mid-range).
    keep : int
        How many of the best plans get the heaviest-object search (>= 1; with ``hand_exo``).
    model, torsion : str, float
        Contact model (``"point"`` or ``"soft"``) and soft-finger torsion [m].
    human_budget : float
        Torque budget of the human at joints the exo does not drive [N·m].

    Returns
    -------
    GraspPlans
        Ranked best first (maybe empty: ``.why`` says what rejected the samples).
    """
    hand = instance(hand, Hand, "hand", "an exohand.Hand")
    obj = instance(obj, (Sphere, Cylinder, Box), "obj", "an exohand.grasp Sphere, Cylinder or Box")
    if not isinstance(fingers, (tuple, list)) or not all(isinstance(f, str) for f in fingers):
        raise InvalidInputError(f"fingers must be a tuple of finger names, got {fingers!r}")
    for f in fingers:
        check_name(f, hand.finger_names, "finger")
    if len(set(fingers)) != len(fingers) or len(fingers) < 2:
        raise InvalidInputError(f"fingers must be two or more distinct fingers, got {fingers}")
    if hand_exo is not None:
        instance(hand_exo, HandExo, "hand_exo", "an exohand.HandExo or None")
    mu = as_float(mu, "mu", lo=0.0, hi=MAX_MU)
    if mass is not None:
        mass = as_float(mass, "mass", "kg", lo=0.0, hi=MAX_MASS)
    cost = (f"≈ {SAMPLE_SECONDS:g} s each: {MAX_SAMPLES} take ≈ "
            f"{MAX_SAMPLES * SAMPLE_SECONDS / 60:.0f} min")
    samples = bounded_int(samples, "samples", lo=1, hi=MAX_SAMPLES, cost=cost)
    keep = bounded_int(keep, "keep", lo=1, hi=MAX_SAMPLES,
                       cost="each kept plan gets a heaviest-object search, ≈ 30 QP solves")
    if seed is None:
        raise InvalidInputError("seed must be an integer >= 0, got None: plans are seeded so "
                                "that a run can be repeated (the default is 0)")
    seed = as_seed(seed)
    spread = as_float(spread, "spread", lo=0.0, hi=1.0)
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
    human_budget = as_float(human_budget, "human_budget", "N·m", lo=0.0, hi=MAX_EFFORT)
    unit_vector(gravity_hand, 3, "gravity_hand")  # non-zero (the plan uses it as given)
    g = as_vector(gravity_hand, 3, "gravity_hand")
    if float(np.max(np.abs(g))) > 1e150:  # only its direction matters: keep |g|² finite
        g = g / float(np.max(np.abs(g)))
    return _plan_grasps(hand, obj, tuple(fingers), hand_exo, mu, mass, g, samples, seed, spread,
                        cone, facing, preshape, keep, model, torsion, human_budget)


def _plan_grasps(hand, obj, fingers, hand_exo, mu, mass, g, samples, seed, spread, cone,
                 facing, preshape, keep, model, torsion, human_budget) -> GraspPlans:
    """:func:`plan_grasps` on checked inputs.

    ``keep`` 0: no heaviest-object search (the grasp task runner does its own in every
    orientation).
    """
    from ..hand.hand_ik import HandIK

    g_links = _STANDARD_GRAVITY * g / np.linalg.norm(g)  # the finger links' weight too
    mass = obj.mass() if mass is None else float(mass)
    T = obj.pose
    R, centre = T[:3, :3], T[:3, 3]
    g_object = R.T @ g
    ik = HandIK(hand, obstacle=obj)  # fingers keep apart and off the object as they move
    checker = _Collisions(hand, obj, fingers, hand_exo)
    rng = np.random.default_rng(seed)
    held = {}
    for f in hand.finger_names:  # the fingers not in the grasp stay straight
        if f not in fingers:
            finger = hand.finger(f)
            held.update(zip(finger.joint_names, np.clip(0.0, finger.lower, finger.upper),
                            strict=True))
    if hand_exo is not None:
        for f in fingers:
            if f in hand_exo.modules:
                held.update(hand_exo.modules[f].held)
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
        sol, points, normals = ik.touch(obj.surface_in_hand, fingers, cone=cone, facing=facing,
                                        q0=q0, held=held)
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
                            torsion=torsion, finger=f) for f in fingers]
        if not force_closure(contacts):
            _count(rejected, "not in force closure")
            continue
        w = gravity_wrench(mass, g_object)
        options = ({"hand_exo": hand_exo, "q": q, "T_hand_object": T,
                    "human_budget": human_budget, "gravity_hand": g_links}
                   if hand_exo is not None else {})
        forces = distribute_forces(contacts, w, **options)
        eps = ferrari_canny(contacts)
        quality = {"epsilon_l1": eps, "isotropy": grasp_isotropy(contacts),
                   "manipulability": hand_manipulability(hand, q)}
        plans.append(GraspPlan(q, T, tuple(contacts), quality, forces, None, (),
                               sol.position_errors, sol.normal_angles, clearance, margin,
                               eps + (1.0 if forces.feasible else 0.0)))
    plans.sort(key=lambda p: -p.score)
    best = []
    # Without an exo no actuator limit binds: the forces scale with the weight, so there is no
    # heaviest object (heaviest_mass stays None).
    for plan in plans[:keep] if hand_exo is not None else ():
        options = ({"hand_exo": hand_exo, "q": plan.q, "T_hand_object": T,
                    "human_budget": human_budget, "gravity_hand": g_links}
                   if hand_exo is not None else {})
        heaviest, limit = heaviest_object(plan.contacts, g_object, **options)
        best.append(plan._replace(heaviest_mass=heaviest, limit=limit.binding))
    return GraspPlans(best + plans[len(best):], rejected)


# ---------------------------------------------------------------------- internals
def _count(d: dict, key: str) -> None:
    d[key] = d.get(key, 0) + 1


def _exo_margin(hand_exo, q) -> float | None:
    """Smallest transmission-angle distance from 30°/150° over the modules (None: off ROM)."""
    lo, hi = math.radians(30.0), math.radians(150.0)
    worst = math.inf
    for f, qf in q.items():
        module = hand_exo.modules.get(f)
        if module is None:
            continue
        try:  # (as built, a posture off the module's DIP law is off its ROM too)
            mu = module.transmission_angles(qf)
            reduced = getattr(module, "reduced", None)
            if reduced is None:
                s = module.slide(module.exo_angles(qf))
            else:
                s = reduced.full.slide(reduced.full_exo_angles(module.exo_angles(qf)))
            a, b = module.geometry.slide_range
        except (AssemblyError, InvalidInputError):
            return None
        margin = float(np.min(np.minimum(mu - lo, hi - mu)))
        if margin < 0.0 or not a <= s <= b:
            return None
        worst = min(worst, margin)
    return worst


class _Collisions:
    """Pinocchio collision models of the hand (and exo) with the object, checked by distance."""

    def __init__(self, hand, obj, fingers, hand_exo):
        import pinocchio as pin

        from .. import assets

        self._pin, self._hand = pin, hand
        path = assets.urdf_path("hand_exo" if hand_exo is not None else "hand")
        self._model, self._geom, _ = pin.buildModelsFromUrdf(str(path))
        self._data = self._model.createData()
        index = self._geom.addGeometryObject(pin.GeometryObject(
            "object", 0, 0, pin.SE3(np.array(obj.pose)), obj.collision_geometry()))
        names = [g.name for g in self._geom.geometryObjects]
        owners = [_owner(n) for n in names]
        self._pairs = []  # (kind, label, allowed distance)
        for i, name in enumerate(names):
            if i == index:
                continue
            soft = any(name.startswith(f"{f}_distal") for f in fingers)
            self._geom.addCollisionPair(pin.CollisionPair(i, index))
            self._pairs.append(("object", name, -SOFT_TISSUE if soft else 0.0))
        for i in range(len(names)):
            for j in range(i + 1, len(names)):
                a, b = owners[i], owners[j]
                if index in (i, j) or a is None or b is None or a[0] == b[0] or a[1] != b[1]:
                    continue  # the palm, one finger with itself, or a finger with an exo link
                self._geom.addCollisionPair(pin.CollisionPair(i, j))
                self._pairs.append(("links", f"{names[i]} / {names[j]}", 0.0))
        self._gdata = pin.GeometryData(self._geom)

    def clearance(self, q: dict, hand_exo) -> tuple[float, str]:
        """Smallest distance beyond what is allowed [m], and a rejection reason ("" if clear)."""
        pin = self._pin
        qv = urdf_configuration(self._model, self._hand, q, hand_exo)
        pin.updateGeometryPlacements(self._model, self._data, self._geom, self._gdata, qv)
        pin.computeDistances(self._model, self._data, self._geom, self._gdata, qv)
        worst = math.inf
        for k, (kind, label, allowed) in enumerate(self._pairs):
            d = float(self._gdata.distanceResults[k].min_distance)
            if d < allowed:
                if kind == "object":
                    return d, "a hand link penetrates the object"
                return d, "exo modules collide" if "_exo_" in label else "fingers collide"
            worst = min(worst, d - allowed)
        return worst, ""


def urdf_configuration(model, hand, q: dict, hand_exo=None) -> np.ndarray:
    """Pinocchio configuration of ``hand.urdf`` / ``hand_exo.urdf`` at finger angles ``q``.

    With ``hand_exo``, every module's exo joints (as built: the full module's passive joints
    too) take the values that close its loops at ``q``; fingers not in ``q`` stay at zero.
    """
    import pinocchio as pin

    values = {}
    for f, qf in q.items():
        values.update(zip(hand.finger(f).joint_names, qf, strict=True))
        module = None if hand_exo is None else hand_exo.modules.get(f)
        if module is None:
            continue
        reduced = getattr(module, "reduced", None)
        if reduced is not None:
            values.update(reduced.full.urdf_configuration(
                reduced.full_exo_angles(module.exo_angles(qf))))
        else:
            values.update(module.urdf_configuration(module.exo_angles(qf)))
    qv = pin.neutral(model)
    for name, v in values.items():
        qv[model.idx_qs[model.getJointId(name)]] = v
    return qv


def _owner(name: str):
    """(finger, "finger" | "exo") owning a collision geometry, or None for the palm."""
    for f in ("index", "middle", "thumb"):
        if name.startswith(f"{f}_exo_"):
            return f, "exo"
        if name.startswith(f"{f}_"):
            return f, "finger"
    return None
