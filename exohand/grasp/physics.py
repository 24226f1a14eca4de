"""A physics check of a planned grasp, independent of exohand's maps: MuJoCo.

:func:`check_grasp` loads the hand (``hand.urdf_text``'s ``<collision>`` shapes and link
masses: the hand given, so a left hand or another size is its own) and the object (a free
body with the object's mass, centre of mass and inertia) into MuJoCo, **closes** the fingers
onto the planned posture, and then runs one independent trial per disturbance from that same
closed state. MuJoCo finds the contact forces by itself — its own contact solver, friction
cones and dynamics, none of exohand's grasp map, Jacobians or QP — and the check reports how
far the object moves.

**Closing.** The grasping fingers start opened: from ``plan.preshape`` (a dict finger →
angles, if the plan has one) or else with every flexion joint backed off by :data:`OPENING`
(clipped to its range; ab/ad joints and the fingers not in the grasp stay where the plan has
them). A preshape is the grasp type's, not fitted to where the object sits: a finger whose
straight path from it to the planned posture passes through the held object (MuJoCo's own
collision test, sampled) starts instead from the planned posture backed off along that
opening, as far as its path stays clear (:meth:`_Scene._clear_starts`).
Over :data:`CLOSE_SECONDS` the joint position servos' targets move to the planned
posture (a smooth step) and a feed-forward ramps in with them that presses each pad with its
planned normal force along the contact normal only (:data:`CLOSE_PRESS`: pushed along a
planned force that leans in its cone, a free pad can run along the surface instead of onto it
and never touch; measured in ``benchmarks/README.md``, thirteenth pass); then, over
:data:`SETTLE_SECONDS` at the planned posture, that press is blended into the gravity entry's
planned torques, so that the contacts carry the planned tangential forces before the object
is let go (``CLOSE_PRESS = "planned"``: the planned torques from the start, as before). During
closing the object is held at the
plan's ``T_hand_object`` (its free joint reset every step): it cannot be pushed away while the
fingers arrive, so the pose after closing is the planned pose, and the state then (positions,
velocities, the solver's warm start) is saved. Each trial restores it, sets its own load and
feed-forward and releases the object for ``duration`` (default :data:`TRIAL_SECONDS`).

**The disturbances** are :func:`~exohand.grasp.forces.disturbance_set` (``plan.gravity``):
gravity in the plan's hand orientation, plus :data:`~exohand.grasp.forces.DISTURBANCE` × m
along ±x, ±y, ±z of :func:`~exohand.grasp.forces.world_axes` — trials ``"+x"`` … ``"-z"``
(``disturbances=False``: gravity alone, one trial ``"gravity"``). The hand is fixed in
MuJoCo's world, so its frame is the hand frame. In the trial of disturbance d the object's
load is m·a_d, a_d = g + 10 m/s² along the axis: a constant inertial load on the object is an
extra gravity on the object, applied as MuJoCo gravity g plus the force m (a_d − g) at the
object's centre of mass (``xfrc_applied``). The finger links carry gravity g only, as in the
force program: :func:`~exohand.grasp.forces.distribute_forces` puts the disturbance on the
object's wrench and the links' weight under gravity alone in every entry.

**Feed-forward.** Each trial applies its own disturbance's planned finger joint torques
(:attr:`~exohand.grasp.forces.ForceDistribution.tau_finger`: pressing with the planned contact
forces, holding the joints' passive stiffness — carried here as MuJoCo joint springs — and the
links' weight) on top of the servos' hold; :attr:`DirectionCheck.feedforward` says which. With
``mass=None`` these are ``plan.forces`` (at the object's mass); with a mass, they are
recomputed at that mass (:func:`~exohand.grasp.forces.distribute_forces`, the limits of
``hand_exo`` or, without one, the human's budget on ``hand``, as the planner does) and the
object in MuJoCo gets that mass (its inertia scaled with it). Where a disturbance's forces are
**infeasible** at that mass, the trial still runs, with the forces at the heaviest mass that
disturbance (with gravity) holds within every limit — the most the actuators deliver towards
that load, from :func:`~exohand.grasp.forces.capacity` (the lightest where the object is too
light for its minimum normal forces) — or none if it holds no mass; it is
expected to fail (the point of :func:`capacity_agreement`'s 1.5×). The exo's SEAs, cables and
motors are **not** simulated here (the hand-plant issue does that): the torques act at the
finger joints exactly as planned.

**Success**: the object's frame within :data:`MAX_DISPLACEMENT` (2 cm) and
:data:`MAX_ROTATION` (15°) of its pose after closing at the end of the trial (DexGraspBench's
six directions, REFERENCE §10, with a stricter test). A trial stops early once the object is
:data:`LOST` (5 cm) away: it has left the grasp (its reported displacement is then the one at
that moment, already a failure). A trial whose simulation diverges (MuJoCo resets a diverged
state to the model's start, finite again; the check reads its clock) is lost too, its
displacement inf; a closing that diverges loses every trial.

**Agreement with the capacity** (:func:`capacity_agreement`): the six trials at 0.9×, 1.5×
and 2× the plan's claimed capacity (:data:`FACTORS`), each mass with its own recomputed
feed-forward, on one compiled model (the object's mass and inertia changed in place, then
``mj_setConst``); it holds below if all six hold at 0.9×, drops above if one fails at 1.5×,
and ``holds_at_double`` flags a claim still held at 2× (a conservative one).

**Fixed parameters** (chosen with the first version of this check, before any agreement run,
and unchanged since): :data:`TIMESTEP` 0.5 ms, implicit-fast integrator; contacts ``solref``
(:data:`CONTACT_TIMECONST` 2 ms, critically damped: 4 steps, the stiffest MuJoCo integrates
stably at 0.5 ms), default ``solimp``; elliptic cones with :data:`IMPRATIO` 10 (stiffer
friction than normal force: a force inside the cone does not creep) and MuJoCo's no-slip pass
(:data:`NOSLIP_ITERATIONS` 20); joint hold :data:`HOLD_STIFFNESS` 5 N·m/rad and
:data:`HOLD_DAMPING` 0.02 N·m·s/rad; each touching finger's pulp a sphere of
:data:`PULP_RADIUS` 8 mm on its distal link, tangent to the object at the planned contact (the
distal link's own shapes then do not collide with the object); :data:`ARMATURE` 1e-5 kg·m² on
every finger joint. Measured on the default test tripod with the first version: holding needs
the no-slip pass (without it soft friction creeps: a least-force plan dropped, 555 mm over
1 s), a soft hold (5 N·m/rad holds, 20 drops: a stiff hold takes part of the feed-forward the
pads need) and stiff contacts (2 ms holds, 5 ms drops); ``impratio`` 1 holds too (0.09 mm).
These are unchanged; the closing's feed-forward (:data:`CLOSE_PRESS`) was changed after
agreement runs, for a planned contact the closing did not make, with every variant's
agreement reported (``benchmarks/README.md``, thirteenth pass).

**Contact model.** The plan's μ per contact; ``condim`` 3 for a point contact with friction,
4 for a soft finger, whose MuJoCo geom friction is ``[μ, γ, 0]`` — MuJoCo's sliding and
torsional coefficients, the torsional one a length [m] (the moment is at most γ f_n) — and
with elliptic cones MuJoCo's condim-4 cone is the coupled (‖f_t‖/μ)² + (τ_n/γ)² ≤ f_n²: the
very cone :mod:`.forces` plans inside (REFERENCE §9), so a planned soft contact force is inside
MuJoCo's cone. The object's geom has friction 0 (MuJoCo takes the larger of two geoms' values,
so each pulp's are the contact's); the other hand links touch it with the plan's largest μ.
MuJoCo keeps its own shapes for the object: its sphere, cylinder, box, ellipsoid and capsule
geoms are the primitives exactly; a :class:`~exohand.grasp.objects.Mesh` becomes one MuJoCo
mesh geom per convex piece (:meth:`~exohand.grasp.objects.Mesh.convex_pieces`: a convex mesh
is one; a non-convex one CoACD's decomposition), because MuJoCo collides a mesh geom by its
convex hull, which would fill a mug's cavity and its handle's hole. The pieces' union exceeds
a non-convex mesh where a piece bridges a concave stretch (the mug: ≤ 1.13 mm), so the check's
object is that much fuller there than the planner's, whose links collide the triangles.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .._validate import as_bool, as_float, check_name, instance
from ..errors import InvalidInputError
from ..exo.hand_exo import HandExo
from ..hand.hand import Hand
from ..hand.sites import point_of
from .contacts import grasp_matrix
from .forces import (
    DEFAULT_BUDGET,
    PASSIVE_STIFFNESS,
    REST_POSTURE,
    capacity,
    distribute_forces,
    disturbance_set,
)
from .objects import GraspObject
from .planner import GraspPlan
from .types import PALM

__all__ = ["FACTORS", "CapacityAgreement", "DirectionCheck", "GraspCheck", "capacity_agreement",
           "check_grasp"]

TIMESTEP = 5e-4  # [s]
CONTACT_TIMECONST = 2e-3  # [s] MuJoCo solref[0]: 4 steps
IMPRATIO = 10.0  # friction-to-normal impedance ratio (elliptic cones)
NOSLIP_ITERATIONS = 20  # MuJoCo's no-slip pass: removes the creep of soft friction
HOLD_STIFFNESS = 5.0  # [N·m/rad] the joint hold's position gain [E]
HOLD_DAMPING = 0.02  # [N·m·s/rad] [E]
PULP_RADIUS = 8e-3  # [m] the fingertip pulp's curvature at the contact [E]
ARMATURE = 1e-5  # [kg·m²] per finger joint: gram-scale links need it (REFERENCE §8) [E]
TRIAL_SECONDS = 2.0  # [s] each disturbance's trial (DexGraspBench, REFERENCE §10)
CLOSE_SECONDS = 0.3  # [s] the fingers' ramp from open to the planned posture [E]
SETTLE_SECONDS = 0.1  # [s] at the planned posture before the object is released [E]
OPENING = math.radians(20.0)  # [rad] flexion backed off at the start of closing [E]
# A closing's path is sampled at this many points from the planned posture to its start; a
# finger whose links overlap the held object by more than at the planned posture plus this
# starts elsewhere (:meth:`_Scene._clear_starts`).
CLEAR_SAMPLES = 21
CLEAR_TOLERANCE = 2e-4  # [m]
MAX_DISPLACEMENT = 0.02  # [m] success: the object within this of its pose after closing
MAX_ROTATION = math.radians(15.0)  # [rad] and within this rotation
LOST = 0.05  # [m] a trial stops once the object is this far: it has left the grasp
SAMPLE_SECONDS = 0.01  # [s] the object's position is sampled this often
GAP_REACH = 0.05  # [m] GraspCheck.closed_gaps looks this far
CLOSE_PRESS = "normal"  # closing presses along the contact normals, then settles into the
# planned torques ("planned": those throughout; "normal_only": no settling into them)
CLOSE_PRESSES = ("normal", "planned", "normal_only")
FACTORS = (0.9, 1.5, 2.0)  # capacity_agreement's masses, times the claimed capacity
MAX_CHECK_MASS = 10.0  # [kg] the heaviest object check_grasp simulates


class DirectionCheck(NamedTuple):
    """One trial of :func:`check_grasp`.

    Attributes
    ----------
    displacement : float
        How far the object's frame moved from its pose after closing, at the end [m]; inf
        where the simulation diverged (MuJoCo reset its state).
    rotation : float
        Its rotation from that pose at the end [rad].
    success : bool
        ``displacement`` < :data:`MAX_DISPLACEMENT` and ``rotation`` < :data:`MAX_ROTATION`.
    feedforward : str
        Which finger joint torques the trial applied: ``"planned"``; where the planned ones
        are infeasible, ``"infeasible at … g: the forces at the heaviest mass held, … g"``
        (or the lightest, for an object too light); or ``"none …"``.
    acceleration : ndarray, shape (3,)
        The object's load per kg, hand frame [m/s²] (gravity and the disturbance).
    contact_forces : ndarray, shape (k,)
        Normal force MuJoCo finds between each contact's finger and the object at the end [N].
    positions : ndarray, shape (n, 3)
        The object's frame origin in the hand frame, every :data:`SAMPLE_SECONDS` [m].
    """

    displacement: float
    rotation: float
    success: bool
    feedforward: str
    acceleration: np.ndarray
    contact_forces: np.ndarray
    positions: np.ndarray


class GraspCheck(NamedTuple):
    """Result of :func:`check_grasp`.

    Attributes
    ----------
    directions : dict of str to DirectionCheck
        Per trial (``"+x"``, ``"-x"``, ``"+y"``, ``"-y"``, ``"+z"``, ``"-z"``, or ``"gravity"``
        alone), its result.
    held : bool
        Every trial succeeded.
    mass : float
        The object's mass simulated [kg].
    closed_pose : ndarray, shape (4, 4)
        The object's pose in the hand frame after closing (the trials' reference).
    closed_forces : ndarray, shape (k,)
        Normal force on each contact's finger after closing, the object still held [N].
    contact_model : str
        The MuJoCo contact model of the check (condim and cone).
    closed_gaps : ndarray, shape (k,)
        After closing, the distance between each contact's finger (any of its geoms MuJoCo
        collides with the object: a touching finger's pulp and its other links; the palm's for
        a palm contact) and the object [m], MuJoCo's ``mj_geomDistance``: negative where they
        overlap, :data:`GAP_REACH` where they are at least that far apart. A contact with no
        force and a gap > 0 never touched (a planned contact the closing did not make).
    """

    directions: dict
    held: bool
    mass: float
    closed_pose: np.ndarray
    closed_forces: np.ndarray
    contact_model: str
    closed_gaps: np.ndarray

    @property
    def drift(self) -> float:
        """The largest displacement over the trials [m]."""
        return max(d.displacement for d in self.directions.values())

    @property
    def failed(self) -> tuple[str, ...]:
        """The trials that did not succeed."""
        return tuple(name for name, d in self.directions.items() if not d.success)


class CapacityAgreement(NamedTuple):
    """Result of :func:`capacity_agreement`.

    Attributes
    ----------
    holds_below : bool
        All six trials held at 0.9 × the claimed capacity.
    drops_above : bool
        At least one trial failed at 1.5 ×.
    checks : dict of float to GraspCheck
        Per factor of :data:`FACTORS` (0.9, 1.5, 2.0), the check at that multiple.
    capacity : float
        The claimed capacity [kg].
    """

    holds_below: bool
    drops_above: bool
    checks: dict
    capacity: float

    @property
    def holds_at_double(self) -> bool:
        """All six trials held at 2 × the claim (the claim is then conservative)."""
        return self.checks[2.0].held

    @property
    def agrees(self) -> bool:
        """Holds below and drops above."""
        return self.holds_below and self.drops_above


def check_grasp(plan, obj, *, hand, hand_exo=None, mass=None, disturbances: bool = True,
                feedforward: bool = True, duration: float = TRIAL_SECONDS,
                human_budget=DEFAULT_BUDGET) -> GraspCheck:
    """Close the hand on a planned grasp in MuJoCo and disturb the object, trial by trial.

    Parameters
    ----------
    plan : GraspPlan
        From :func:`~exohand.grasp.plan_grasps` (its ``preshape``, if it has one, is where
        closing starts).
    obj : GraspObject
        The object the plan grasps (placed at the plan's ``T_hand_object``).
    hand : Hand
        The hand the plan is for, with a URDF (``hand.urdf_text``: what MuJoCo loads).
    hand_exo : HandExo, optional
        The exoskeleton the plan was planned with: its limits bound the forces recomputed at
        ``mass`` (and the fallback of an infeasible disturbance). None: the human's budget.
    mass : float, optional
        The object's mass [kg], in (0, 10]; None: ``obj.mass``, with the plan's own forces.
    disturbances : bool
        ``True``: the six trials ``"+x"`` … ``"-z"``; ``False``: one trial under gravity.
    feedforward : bool
        Apply the planned finger joint torques (``False``: the servos' hold alone).
    duration : float
        Each trial's simulated time [s], 0.01 to 10.
    human_budget : float or None
        As for :func:`~exohand.grasp.plan_grasps` (give the plan's if it was not the default).

    Returns
    -------
    GraspCheck
    """
    limits, m, names, feedforward, duration, budget = _checked(
        plan, obj, hand, hand_exo, mass, disturbances, feedforward, duration, human_budget)
    ff = _feedforwards(plan, obj, hand, limits, m, names, budget, mass is None, feedforward)
    return _Scene(plan, obj, hand).check(m, ff, duration)


def capacity_agreement(plan, obj, *, hand, hand_exo=None,
                       human_budget=DEFAULT_BUDGET) -> CapacityAgreement:
    """Whether MuJoCo agrees with the plan's claimed capacity: holds at 0.9×, drops at 1.5×.

    Runs :func:`check_grasp` (six disturbances, planned feed-forward recomputed at each mass)
    at each multiple of :data:`FACTORS` of the claim, on one compiled MuJoCo model.

    Parameters
    ----------
    plan : GraspPlan
        The claim is ``plan.capacity.mass``; a plan without a capacity gets one here
        (:func:`~exohand.grasp.capacity`, as the planner computes it).
    obj, hand, hand_exo, human_budget
        As for :func:`check_grasp` (``obj.mass`` does not enter: the masses checked are the
        claim's multiples, each with its forces recomputed).

    Returns
    -------
    CapacityAgreement

    Raises
    ------
    InvalidInputError
        The claim is 0 (nothing to hold) or infinite (nothing limits it: no claim to check),
        or 2 × it is beyond :data:`MAX_CHECK_MASS`.
    """
    # (the masses checked are the claim's multiples: obj's own mass, or the mass the plan was
    # asked to hold, does not enter)
    limits, _, names, _, duration, budget = _checked(
        plan, obj, hand, hand_exo, None, True, True, TRIAL_SECONDS, human_budget,
        own_mass=False)
    cap = plan.capacity
    if cap is None:
        cap = capacity(plan.contacts, com=obj.com, gravity=plan.gravity, hand_exo=limits,
                       q=plan.q, T_hand_object=plan.T_hand_object, human_budget=budget,
                       point=plan.sites or "pad")
    claim = float(cap.mass)
    if not 0.0 < claim < math.inf:
        raise InvalidInputError(
            f"capacity_agreement needs a finite capacity > 0 [kg], got {claim!r} (0: the grasp "
            "holds no mass under every disturbance; inf: nothing bounds it, no claim)")
    if FACTORS[-1] * claim > MAX_CHECK_MASS:
        raise InvalidInputError(f"the capacity {claim:.6g} kg times {FACTORS[-1]:g} is beyond "
                                f"the {MAX_CHECK_MASS:g} kg check_grasp simulates")
    scene = _Scene(plan, obj, hand)  # one compiled model: the masses change in place
    checks = {}
    for factor in FACTORS:
        m = factor * claim
        checks[factor] = scene.check(
            m, _feedforwards(plan, obj, hand, limits, m, names, budget, False, True), duration)
    return CapacityAgreement(checks[0.9].held, not checks[1.5].held, checks, claim)


# ---------------------------------------------------------------------- internals
def _checked(plan, obj, hand, hand_exo, mass, disturbances, feedforward, duration, budget, *,
             own_mass: bool = True):
    """The inputs checked (``own_mass``: with ``mass=None``, the plan's forces hold obj.mass).

    Returns (limits, mass [kg], the trials' names, feedforward, duration, human budget).
    """
    instance(plan, GraspPlan, "plan", "a GraspPlan (exohand.grasp.plan_grasps)")
    instance(obj, GraspObject, "obj", "the exohand.grasp object the plan grasps")
    instance(hand, Hand, "hand", "an exohand.Hand")
    if hand_exo is not None:
        instance(hand_exo, HandExo, "hand_exo", "an exohand.HandExo or None")
        hand_exo.check_worn_by(hand)
    if hand.urdf_text is None:
        raise InvalidInputError("the physics check needs a hand with a URDF (hand.urdf_text: "
                                "Hand.default(), Hand.from_dimensions or Hand.from_urdf_dir); "
                                "this one was built from a Pinocchio model (Hand.from_model)")
    disturbances = as_bool(disturbances, "disturbances")
    feedforward = as_bool(feedforward, "feedforward")
    duration = as_float(duration, "duration", "s", lo=0.01, hi=10.0)
    if budget is not None and budget is not DEFAULT_BUDGET:
        budget = as_float(budget, "human_budget", "N·m", lo=0.0, hi=1e3)
    contacts = plan.contacts
    if set(plan.q) - set(hand.finger_names) or any(c.finger not in plan.q and c.finger != PALM
                                                   for c in contacts):
        raise InvalidInputError(f"hand has no finger of the plan's ({', '.join(plan.q)}): "
                                "give the hand the plan is for")
    T = np.asarray(plan.T_hand_object, dtype=float)
    for c in contacts:  # the plan's pads are on its contacts: the hand is the plan's
        if c.finger == PALM:  # (the palm's contact is where the object rests on its face)
            continue
        site = point_of(plan.sites or "pad", c.finger)
        pad = hand.fingertip_in_hand(c.finger, plan.q[c.finger], point=site)
        gap = float(np.linalg.norm(pad - (T[:3, :3] @ c.point + T[:3, 3])))
        if gap > 1e-3:
            raise InvalidInputError(
                f"hand must be the hand the plan is for: its {c.finger} {site} at the plan's "
                f"posture is {1e3 * gap:.1f} mm from the planned contact (at most 1 mm)")
    # obj must be the plan's: the plan's forces under gravity balance its weight about its com
    held = plan.forces["gravity"]
    f = np.concatenate([row[:c.size] for row, c in zip(held.forces, contacts, strict=True)])
    w = -grasp_matrix(contacts, com=obj.com) @ f
    g_obj = T[:3, :3].T @ np.asarray(plan.gravity, dtype=float)
    m_plan = float(w[:3] @ g_obj / (g_obj @ g_obj))
    if not np.allclose(w, np.concatenate([m_plan * g_obj, np.zeros(3)]), rtol=1e-6,
                       atol=1e-9) or (mass is None and own_mass and not math.isclose(
                           m_plan, obj.mass, rel_tol=1e-6, abs_tol=1e-9)):
        raise InvalidInputError("obj must be the object the plan grasps (its mass and centre "
                                "of mass are what the plan's forces hold)")
    if mass is None:
        m = float(obj.mass)
    else:
        m = as_float(mass, "mass", "kg", expect="a mass in (0, 10] kg")
        if not 0.0 < m <= MAX_CHECK_MASS:
            raise InvalidInputError(f"mass must be in (0, {MAX_CHECK_MASS:g}] [kg], got {m!r}")
    names = list(disturbance_set(plan.gravity, disturbances))
    if disturbances:
        names.remove("gravity")  # the six trials (gravity is on in each)
    limits = hand if hand_exo is None else hand_exo
    return limits, m, names, feedforward, duration, budget


def _feedforwards(plan, obj, hand, limits, mass, names, budget, own, on) -> tuple:
    """The closing torques, and per trial its feed-forward.

    Returns ((the press, the settled torques) by finger while closing, {trial: (torques by
    finger, what they are, the load per kg [m/s²])}). The press (:data:`CLOSE_PRESS`) acts
    only while the object is held: like the settled torques it is not checked against the
    exo's SEA ranges here (the SEAs are not simulated; the planned torques are within them).
    """
    check_name(CLOSE_PRESS, CLOSE_PRESSES, "physics.CLOSE_PRESS")
    accelerations = disturbance_set(plan.gravity, True)
    if not on:
        return ({}, {}), {n: ({}, "none (feedforward=False)", accelerations[n]) for n in names}
    options = {"com": obj.com, "hand_exo": limits, "q": plan.q,
               "T_hand_object": plan.T_hand_object, "human_budget": budget,
               "point": plan.sites or "pad"}
    if own and all(n in plan.forces for n in ("gravity", *names)):
        forces = plan.forces
    else:
        forces = distribute_forces(plan.contacts, mass=mass, gravity=plan.gravity,
                                   disturbances=names != ["gravity"], **options)
    out, pressed = {}, {}  # pressed: the contact forces each entry's torques press with
    for n in dict.fromkeys(["gravity", *names]):
        entry = forces[n]
        if entry.feasible:
            out[n] = (entry.tau_finger, "planned", accelerations[n])
            pressed[n] = entry.forces
            continue
        # Infeasible at this mass: the forces at the nearest mass this disturbance (with
        # gravity) holds within every limit — the heaviest, or the lightest where the object
        # is too light (a capacity range starting above 0) — or none.
        extra = False if n == "gravity" else (accelerations[n] - accelerations["gravity"])[None]
        cap = capacity(plan.contacts, gravity=plan.gravity, disturbances=extra, **options)
        label, tau = "none (infeasible at every mass)", {}
        if cap.range is not None and 0.0 < cap.mass < math.inf:
            lo, hi = cap.range
            near = lo * (1.0 + 1e-6) if mass < lo else hi * (1.0 - 1e-6)
            at = distribute_forces(plan.contacts, mass=near, gravity=plan.gravity,
                                   disturbances=extra, **options)
            best = at["gravity" if n == "gravity" else "d0"]
            if best.feasible:
                label = (f"infeasible at {1e3 * mass:.4g} g: the forces at the "
                         f"{'lightest' if mass < lo else 'heaviest'} mass held, "
                         f"{1e3 * near:.4g} g")
                tau = best.tau_finger
                pressed[n] = best.forces
        out[n] = (tau, label, accelerations[n])
    settled = out["gravity"][0]  # closing ends pressing with the gravity entry's torques
    press = settled
    if CLOSE_PRESS != "planned" and "gravity" in pressed:
        press = _normal_press(plan, hand, settled, pressed["gravity"])
        if CLOSE_PRESS == "normal_only":  # (measured, not shipped: the trials then start
            settled = press               # from normal forces, the tangential ones a step)
    return (press, settled), {n: out[n] for n in names}


def _normal_press(plan, hand, tau: dict, forces) -> dict:
    """``tau`` less each contact's tangential force: the pads press along the normals only.

    Where a planned force leans in its cone, the free finger's pad moves along J K⁻¹ Jᵀ f (K
    the hold's stiffness), which can run along the surface instead of onto it: a pad that
    has not touched yet may then never reach it (measured: benchmarks/README.md, thirteenth
    pass). Along the normal alone, nᵀ J K⁻¹ Jᵀ n > 0: the pad moves onto the surface.
    """
    R = np.asarray(plan.T_hand_object, dtype=float)[:3, :3]
    out = {f: np.array(t, dtype=float) for f, t in tau.items()}
    for c, row in zip(plan.contacts, forces, strict=True):
        if c.finger == PALM or c.finger not in out:
            continue
        f = np.asarray(row[:3], dtype=float)
        tangential = R @ (f - (f @ c.normal) * c.normal)
        finger = hand.finger(c.finger)
        site = point_of(plan.sites or "pad", c.finger)
        out[c.finger] -= finger.joint_torques(
            plan.q[c.finger], finger.T_hand_base[:3, :3].T @ tangential, point=site)
    return out


class _Scene:
    """The compiled MuJoCo model of one plan (hand, pulps, object), reused across masses."""

    def __init__(self, plan, obj, hand):
        import mujoco

        self._mj = mujoco
        contacts = plan.contacts
        T = np.asarray(plan.T_hand_object, dtype=float)
        spec = _spec(hand, obj, plan.gravity, contacts)
        _add_pulps(spec, hand, plan, contacts, T)
        model = spec.compile()
        self.model, self.data = model, mujoco.MjData(model)
        self.hand, self.fingers = hand, [c.finger for c in contacts]
        self.bodies = [_root(hand) if f == PALM else f"{f}_" for f in self.fingers]
        self.T = T
        # joint addresses, the planned posture, and the open one closing starts from
        preshape = getattr(plan, "preshape", None)
        qpos, dofs, target, start, acts = [], [], [], [], []
        self.dof_of = {}
        for finger in hand.finger_names:
            fg = hand.finger(finger)
            if finger in plan.q:
                q = np.asarray(plan.q[finger], dtype=float)
                if isinstance(preshape, dict) and finger in preshape:
                    q0 = np.clip(np.asarray(preshape[finger], dtype=float), fg.lower, fg.upper)
                else:
                    flex = np.array([0.0 if n.endswith("_abad") else 1.0
                                     for n in fg.joint_names])
                    if point_of(plan.sites or "pad", finger) == "side":
                        # a side contact backs off ulnarly (its MCP ab/ad, positive
                        # radially: flexing alone slides it along the object)
                        flex[[n.endswith("_mcp_abad") for n in fg.joint_names]] = 1.0
                    q0 = np.clip(q - OPENING * flex, np.minimum(fg.lower, q), q)
            else:  # the fingers not in the grasp: straight (as the planner keeps them)
                q = q0 = np.clip(0.0, fg.lower, fg.upper)
            for name, qi, q0i in zip(fg.joint_names, q, q0, strict=True):
                j = model.joint(name)
                qpos.append(int(j.qposadr[0]))
                dofs.append(int(j.dofadr[0]))
                self.dof_of[name] = int(j.dofadr[0])
                target.append(float(qi))
                start.append(float(q0i))
                acts.append(model.actuator(f"hold_{name}").id)
        self.qpos, self.dofs = np.array(qpos), np.array(dofs)
        self.target, self.start, self.acts = np.array(target), np.array(start), np.array(acts)
        body = model.body("object")
        self.body = body.id
        self.free = int(model.jnt_qposadr[body.jntadr[0]])
        self.free_dof = int(model.jnt_dofadr[body.jntadr[0]])
        self.mass0 = float(model.body_mass[self.body])
        self.inertia0 = model.body_inertia[self.body].copy()
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, T[:3, :3].ravel())
        self.pose = np.concatenate([T[:3, 3], quat])
        self.moved_starts = self._clear_starts(plan, hand)
        self.gravity = np.asarray(plan.gravity, dtype=float)
        self.sig = mujoco.mjtState.mjSTATE_INTEGRATION
        self.model_name = ("condim 4 (soft finger, MuJoCo's coupled elliptic cone "
                           "(|f_t|/mu)^2 + (tau_n/gamma)^2 <= f_n^2)"
                           if contacts[0].model == "soft" and contacts[0].torsion > 0.0
                           else "condim 3 (point contact with friction, elliptic cone)")

    def _finger_slices(self, hand) -> dict:
        """Each finger's entries in :attr:`qpos` / :attr:`target` / :attr:`start`."""
        out, k = {}, 0
        for finger in hand.finger_names:
            n = len(hand.finger(finger).joint_names)
            out[finger] = slice(k, k + n)
            k += n
        return out

    def _penetration(self, q: np.ndarray, fingers) -> dict:
        """Deepest overlap [m] (≥ 0) of each finger's links with the held object at ``q``."""
        mj, model, data = self._mj, self.model, self.data
        mj.mj_resetData(model, data)
        data.qpos[self.qpos] = q
        self._hold_object()
        mj.mj_forward(model, data)
        out = dict.fromkeys(fingers, 0.0)
        for i in range(data.ncon):
            con = data.contact[i]
            b1, b2 = model.geom_bodyid[con.geom1], model.geom_bodyid[con.geom2]
            if self.body not in (b1, b2):
                continue
            name = model.body(b2 if b1 == self.body else b1).name
            for f in fingers:
                if name.startswith(f"{f}_"):
                    out[f] = max(out[f], -float(con.dist))
        return out

    def _clear_starts(self, plan, hand) -> tuple[str, ...]:
        """Move each grasping finger's closing start where its path clears the held object.

        The closing runs every finger along the straight line from its start to the planned
        posture, with the object held at its planned pose. A preshape is the grasp type's box,
        not fitted to where the object sits, and may put a finger's links inside the object
        (measured: the golf ball's bare tripod started its index 14 mm inside the ball; the
        closing jammed it there at 245 N and never made the thumb's contact). Where any of
        :data:`CLEAR_SAMPLES` points of that line overlaps the object by more than the
        planned posture does (plus :data:`CLEAR_TOLERANCE`), the finger starts instead from
        the planned posture backed off along the default opening (:data:`OPENING` on its
        flexion joints), as far as the line stays clear. Returns the fingers moved.
        """
        slices = self._finger_slices(hand)
        fingers = [f for f in hand.finger_names if f in plan.q]
        flex = {}
        for f in fingers:
            fg = hand.finger(f)
            v = np.array([0.0 if n.endswith("_abad") else 1.0 for n in fg.joint_names])
            if point_of(plan.sites or "pad", f) == "side":
                v[[n.endswith("_mcp_abad") for n in fg.joint_names]] = 1.0
            flex[f] = v
        steps = np.linspace(0.0, 1.0, CLEAR_SAMPLES)
        at_target = self._penetration(self.target, fingers)

        def blocked(start: np.ndarray) -> dict:
            """Per finger, the first step along target → start that overlaps (None: clear)."""
            out = dict.fromkeys(fingers)
            for s in steps[1:]:
                pen = self._penetration(self.target + s * (start - self.target), fingers)
                for f in fingers:
                    if out[f] is None and pen[f] > at_target[f] + CLEAR_TOLERANCE:
                        out[f] = s
            return out

        first = blocked(self.start)
        moved = tuple(f for f in fingers if first[f] is not None)
        if not moved:
            return ()
        opened = self.start.copy()
        for f in moved:
            fg, sl = hand.finger(f), slices[f]
            q = self.target[sl]
            opened[sl] = np.clip(q - OPENING * flex[f], np.minimum(fg.lower, q), q)
        again = blocked(opened)
        for f in moved:
            sl = slices[f]
            s = 1.0 if again[f] is None else float(steps[np.searchsorted(steps, again[f]) - 1])
            self.start[sl] = self.target[sl] + s * (opened[sl] - self.target[sl])
        return moved

    def _set_mass(self, mass: float) -> None:
        m = self.model
        m.body_mass[self.body] = mass
        m.body_inertia[self.body] = self.inertia0 * (mass / self.mass0)
        self._mj.mj_setConst(m, self.data)

    def _torques(self, tau: dict) -> np.ndarray:
        out = np.zeros(self.model.nv)
        for finger, t in tau.items():
            for name, ti in zip(self.hand.finger(finger).joint_names, t, strict=True):
                out[self.dof_of[name]] = float(ti)
        return out

    def close(self, closing: tuple) -> bool:
        """Close the hand on the held object; True if MuJoCo's simulation diverged meanwhile.

        The targets and the press ramp in over :data:`CLOSE_SECONDS`, then over
        :data:`SETTLE_SECONDS` the press is blended into the gravity entry's torques
        (``closing`` = (press, settled) by finger; one and the same with
        ``CLOSE_PRESS = "planned"``).
        """
        mj, model, data = self._mj, self.model, self.data
        press, settled = (self._torques(t) for t in closing)
        mj.mj_resetData(model, data)
        data.qpos[self.qpos] = self.start
        self._hold_object()
        n_close = int(round(CLOSE_SECONDS / TIMESTEP))
        n_settle = int(round(SETTLE_SECONDS / TIMESTEP))
        for k in range(n_close + n_settle):
            s = min(1.0, (k + 1) / n_close)
            s = s * s * (3.0 - 2.0 * s)  # a smooth step
            data.ctrl[self.acts] = self.start + s * (self.target - self.start)
            if k < n_close:
                data.qfrc_applied[:] = s * press
            else:  # the contacts made: the planned tangential forces taken up, still held
                w = (k + 1 - n_close) / n_settle
                w = w * w * (3.0 - 2.0 * w)
                data.qfrc_applied[:] = (1.0 - w) * press + w * settled
            mj.mj_step(model, data)
            self._hold_object()
        mj.mj_forward(model, data)
        # (a diverged state is reset to the start, the clock with it)
        return abs(data.time - (n_close + n_settle) * TIMESTEP) > 1e-9

    def check(self, mass: float, ff: tuple, duration: float) -> GraspCheck:
        closing, feedforwards = ff
        mj, model, data = self._mj, self.model, self.data
        self._set_mass(mass)
        # Closing: the object held at its planned pose, pressed on, then the gravity entry's
        # torques (also for a trial of gravity alone).
        diverged = self.close(closing)
        closed_forces = _normal_forces(model, data, self.bodies)
        closed_gaps = _gaps(model, data, self.bodies)
        state = np.zeros(mj.mj_stateSize(model, self.sig))
        mj.mj_getState(model, data, state, self.sig)
        every = max(1, int(round(SAMPLE_SECONDS / TIMESTEP)))
        chunks = max(1, int(round(duration / (every * TIMESTEP))))
        q0 = self.pose[3:]
        out = {}
        for name, (tau, label, a) in feedforwards.items():
            mj.mj_setState(model, data, state, self.sig)
            data.qfrc_applied[:] = self._torques(tau)
            data.xfrc_applied[:] = 0.0
            data.xfrc_applied[self.body, :3] = mass * (np.asarray(a) - self.gravity)
            positions = [data.qpos[self.free:self.free + 3].copy()]
            lost = diverged
            for _ in range(chunks if not diverged else 0):
                start = data.time
                mj.mj_step(model, data, nstep=every)
                p = data.qpos[self.free:self.free + 3].copy()
                positions.append(p)
                # MuJoCo resets a diverged state to the model's start (its qpos then finite):
                # the clock, set back, says so
                lost = abs(data.time - start - every * TIMESTEP) > 1e-9
                if lost or not np.isfinite(p).all() or np.linalg.norm(
                        p - self.pose[:3]) > LOST:
                    break
            p = positions[-1]
            quat = data.qpos[self.free + 3:self.free + 7]
            if not lost and np.isfinite(p).all() and np.isfinite(quat).all():
                disp = float(np.linalg.norm(p - self.pose[:3]))
                dot = abs(float(quat @ q0)) / max(float(np.linalg.norm(quat)), 1e-300)
                rot = 2.0 * math.acos(min(1.0, dot))
            else:  # diverged: reported as lost
                disp, rot = math.inf, math.pi
            out[name] = DirectionCheck(disp, rot, disp < MAX_DISPLACEMENT and rot < MAX_ROTATION,
                                       label, np.asarray(a, dtype=float).copy(),
                                       _normal_forces(model, data, self.bodies),
                                       np.array(positions))
        return GraspCheck(out, all(d.success for d in out.values()), float(mass),
                          self.T.copy(), closed_forces, self.model_name, closed_gaps)

    def _hold_object(self) -> None:
        d = self.data
        d.qpos[self.free:self.free + 7] = self.pose
        d.qvel[self.free_dof:self.free_dof + 6] = 0.0


def _spec(hand, obj, gravity, contacts):
    import mujoco

    text = hand.urdf_text
    head = text[text.index("<robot"):text.index(">", text.index("<robot")) + 1]
    # MuJoCo imports only the URDF's collision shapes; keep static bodies (REFERENCE §8).
    text = text.replace(head, head + '<mujoco><compiler fusestatic="false" '
                        'discardvisual="true" angle="radian"/></mujoco>', 1)
    spec = mujoco.MjSpec.from_string(text)
    spec.option.timestep = TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.gravity = np.asarray(gravity, dtype=float)
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = IMPRATIO
    spec.option.noslip_iterations = NOSLIP_ITERATIONS
    mu = max(c.mu for c in contacts)
    for geom in spec.geoms:  # hand links touch the object only (contype 1 against 2)
        geom.contype, geom.conaffinity = 1, 0
        geom.condim, geom.friction = 3, [mu, 0.0, 0.0]
        geom.solref = [CONTACT_TIMECONST, 1.0]
    for finger in hand.finger_names:
        for name in hand.finger(finger).joint_names:
            j = spec.joint(name)
            # The finger joints' passive stiffness, as exohand's force QP assumes it
            # (forces.passive_torques): K (q − q_rest).
            j.stiffness = [PASSIVE_STIFFNESS, 0.0, 0.0]
            j.springref = 0.0 if name.endswith("_abad") else REST_POSTURE
            j.armature = ARMATURE
            act = spec.add_actuator(name=f"hold_{name}", target=name,
                                    trntype=mujoco.mjtTrn.mjTRN_JOINT)
            act.set_to_position(kp=HOLD_STIFFNESS, kv=HOLD_DAMPING)
    body = spec.worldbody.add_body(name="object")
    body.add_freejoint()
    # the object's own mass, centre of mass and inertia (not MuJoCo's from its shape)
    body.explicitinertial = True
    body.mass = float(obj.mass)
    body.ipos = np.asarray(obj.com, dtype=float)
    I = np.asarray(obj.inertia, dtype=float)  # noqa: E741
    body.fullinertia = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
    contact = {"contype": 2, "conaffinity": 1, "condim": 1, "friction": [0.0, 0.0, 0.0],
               "solref": [CONTACT_TIMECONST, 1.0], "mass": 0.0}  # every geom of the object
    _shape(spec, body, contact, obj, mujoco)
    return spec


def _add_pulps(spec, hand, plan, contacts, T) -> None:
    """Each touching finger's pulp: a sphere on its distal link, tangent to the object there.

    The distal link's own shapes stop colliding with the object: the planner lets them press
    :data:`~exohand.grasp.planner.SOFT_TISSUE` into it (the pulp's deformation), which a
    rigid overlap in MuJoCo would turn into a spurious squeeze. Each pulp has its contact's
    model: condim 3 and friction [μ, 0, 0], or condim 4 and [μ, γ, 0] for a soft finger.
    """
    import mujoco

    model = spec.compile()
    data = mujoco.MjData(model)
    for finger, qf in plan.q.items():
        for name, value in zip(hand.finger(finger).joint_names, qf, strict=True):
            data.qpos[model.joint(name).qposadr[0]] = value
    mujoco.mj_kinematics(model, data)
    for c in contacts:
        if c.finger == PALM:  # the palm's own box touches the object (it rests on its face)
            continue
        link = _distal_link(model, hand, c.finger)
        body = spec.body(link)
        for geom in body.geoms:
            geom.contype = 0
        n = T[:3, :3] @ c.normal  # inward normal, hand frame
        centre = T[:3, :3] @ c.point + T[:3, 3] - PULP_RADIUS * n
        b = model.body(link).id
        local = data.xmat[b].reshape(3, 3).T @ (centre - data.xpos[b])
        soft = c.model == "soft" and c.torsion > 0.0
        body.add_geom(name=f"{c.finger}_pulp", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                      size=[PULP_RADIUS, 0.0, 0.0], pos=local, contype=1, conaffinity=0,
                      condim=4 if soft else 3,
                      friction=[c.mu, c.torsion if soft else 0.0, 0.0],
                      solref=[CONTACT_TIMECONST, 1.0], mass=0.0)


def _distal_link(model, hand, finger: str) -> str:
    """The MuJoCo body that carries a finger's pad: the child of its last joint."""
    last = hand.finger(finger).joint_names[-1]
    return model.body(model.jnt_bodyid[model.joint(last).id]).name


def _shape(spec, body, contact: dict, shape, mujoco) -> None:
    """The object's MuJoCo geoms on ``body``, each with the ``contact`` attributes.

    The primitive (MuJoCo's sizes are half lengths), or a mesh's convex pieces, one mesh geom
    each (the first named ``object``).
    """
    geom = body.add_geom(name="object", **contact)
    kind = type(shape).__name__
    if kind == "Sphere":
        geom.type, geom.size = mujoco.mjtGeom.mjGEOM_SPHERE, [shape.radius, 0.0, 0.0]
    elif kind == "Cylinder":
        geom.type = mujoco.mjtGeom.mjGEOM_CYLINDER
        geom.size = [shape.radius, 0.5 * shape.length, 0.0]
    elif kind == "Box":
        geom.type = mujoco.mjtGeom.mjGEOM_BOX
        geom.size = [0.5 * s for s in shape.size]
    elif kind == "Ellipsoid":
        geom.type, geom.size = mujoco.mjtGeom.mjGEOM_ELLIPSOID, list(shape.radii)
    elif kind == "Capsule":
        geom.type = mujoco.mjtGeom.mjGEOM_CAPSULE
        geom.size = [shape.radius, 0.5 * shape.length, 0.0]
    else:  # a mesh: its convex pieces (itself if convex), one mesh geom each
        for i, (V, F) in enumerate(shape.convex_pieces()):
            g = geom if i == 0 else body.add_geom(name=f"object_{i}", **contact)
            spec.add_mesh(name=f"object_mesh_{i}",
                          uservert=np.asarray(V, dtype=float).ravel().tolist(),
                          userface=np.asarray(F, dtype=int).ravel().tolist())
            g.type, g.meshname = mujoco.mjtGeom.mjGEOM_MESH, f"object_mesh_{i}"


def _root(hand) -> str:
    """The hand URDF's root link: the palm, a MuJoCo body of that name."""
    import re

    return re.search(r'<link name="([^"]+)"', hand.urdf_text).group(1)


def _gaps(model, data, fingers) -> np.ndarray:
    """Least distance between each contact's bodies and the object [m].

    ``fingers`` as for :func:`_normal_forces`; :data:`GAP_REACH` where it is at least that.
    Only the geom pairs MuJoCo collides count (its contype/conaffinity rule): a touching
    distal link's own shapes are switched off for its pulp (:func:`_add_pulps`) and may
    overlap the object without a contact.
    """
    import mujoco

    obj = model.body("object").id
    mine = [g for g in range(model.ngeom) if model.geom_bodyid[g] == obj]
    out = np.full(len(fingers), GAP_REACH)
    for g in range(model.ngeom):
        other = model.body(model.geom_bodyid[g]).name
        for k, prefix in enumerate(fingers):
            if other == prefix or (prefix.endswith("_") and other.startswith(prefix)):
                for h in mine:
                    if not (model.geom_contype[g] & model.geom_conaffinity[h]
                            or model.geom_contype[h] & model.geom_conaffinity[g]):
                        continue
                    out[k] = min(out[k], mujoco.mj_geomDistance(model, data, g, h, GAP_REACH,
                                                                None))
    return out


def _normal_forces(model, data, fingers) -> np.ndarray:
    """Total normal force between each contact's bodies and the object [N].

    ``fingers``: per contact a body-name prefix (``<finger>_``: every body of that finger) or
    the palm's body name.
    """
    import mujoco

    obj = model.body("object").id
    out = np.zeros(len(fingers))
    force = np.zeros(6)
    for i in range(data.ncon):
        con = data.contact[i]
        b1, b2 = model.geom_bodyid[con.geom1], model.geom_bodyid[con.geom2]
        if obj not in (b1, b2):
            continue
        other = model.body(b2 if b1 == obj else b1).name
        for k, prefix in enumerate(fingers):
            if other == prefix or (prefix.endswith("_") and other.startswith(prefix)):
                mujoco.mj_contactForce(model, data, i, force)
                out[k] += force[0]
    return out
