"""Contact forces and grasp capacity through the exoskeleton, on the exact friction cones.

Variables: the contact forces f (object frame; 3 per point contact, 4 per soft finger). Every
program here is a second-order cone program (Clarabel, an interior-point conic solver), so the
friction cones are exact — no pyramids (those are left to :mod:`.quality`, which says so):

    G f + w = 0                                (the contacts balance the load w, about ``com``)
    ‖f_t,i‖ ≤ μ_i f_n,i                         (the exact Coulomb cone; μ = 0: f_t = 0)
    ‖(f_t,i, μ_i τ_n,i / γ_i)‖ ≤ μ_i f_n,i      (a soft finger: MuJoCo's coupled elliptic cone,
                                                inside the separate |τ_n| ≤ γ f_n bound)
    f_n,i ≥ f_min                              (every contact presses: ``min_normal``)
    τ_lo ≤ τ_exo(f) ≤ τ_hi                     (every actuated exo joint's SEA torque range)
    |τ_human(f)| ≤ budget                      (joints no motor drives: the human's)

with τ_exo(f) affine in f: for the contact on finger F, the force the pad exerts on the object
(f_i, object frame) is rotated into F's base frame, τ_f = J_padᵀ f + τ_passive(q) + τ_g(q) —
the torque that presses with f, holds the finger's passive stiffness at the grasp posture
(:func:`passive_torques`) and the weight of its links in the hand's orientation — and
τ_exo = J_feᵀ τ_f. The SEA range at the posture is the spring law with each motor at the lab's
absolute motor-angle limits (:meth:`exohand.exo.drives.JointDrive.torque_range`). Held joints
(and, on a bare :class:`~exohand.Hand`, every joint) take the human's torque within
``human_budget``.

**Capacity** (:func:`capacity`): the largest object mass m such that, for each disturbance of
the set — gravity in the evaluated hand orientation, alone and plus :data:`DISTURBANCE` × m
along each of ±x, ±y, ±z of the world (DexGraspBench's six directions, used by BODex) — forces
exist (each disturbance its own) within all of the above. The load is m·a_d, so the program is
jointly convex in (f, m): max m and min m per disturbance give the ends of its feasible
interval of masses (never a bisection), and the capacity's interval is their intersection.
Convexity also says which of those programs are implied (:class:`_CapacityProgram`): under
Earth's gravity with the six directions, six programs one by one. Where the intervals meet
(every grasp that holds something), the upper ends are one **joint program** instead
(:class:`_JointProgram`: each disturbance's forces a block, the mass shared, max m): its
answer is the least upper end, and its duals say which disturbance that is. ``binding`` lists
the constraints active at the binding disturbance's upper end, read from the program's duals
(each constraint's ‖Aᵀz‖: unchanged by scaling its rows).

**Forces** (:func:`distribute_forces`, :class:`ForceQP`): the least-force answer that keeps a
stated margin from every cone and range — each contact's friction margin μ f_n − ‖f_t‖ at
least :data:`FRICTION_MARGIN` + :data:`FRICTION_RESERVE` × ‖m a‖ (a fixed part, and a part
that grows with the load: a reserve of 0.05 N alone is the cone's edge under a heavy load; in
:func:`distribute_forces` the set's largest ‖m a‖ for every disturbance),
each torque at least :data:`TORQUE_MARGIN` of its range from either end. Where the load does
not leave that much, the torque margin gives way first (the largest fraction of it that fits:
one more program), then the friction margin (a slip drops the object; a torque at its range's
end is still delivered); ``margin`` reports the fractions kept. Not least force on the cone
edge: a plan there slips at the first disturbance (and, in MuJoCo's soft contacts, drops:
measured on the README's tripod, the least-force plan drops, the one with 0.05 N of friction
in reserve holds; over the grasp sweep, heavy plans with 0.05 N alone drop, and hold with a
reserve that grows with the load: ``benchmarks/README.md``, fifteenth pass).

Left out (and said so in the README's limitations): the weight of the exo links (carried by the exo
structure and its cuff straps, not by the fingers' joints), the soft finger's torsional moment
at the joints (taken by the pad's deformation), and friction inside the exo joints.
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from collections.abc import Mapping
from typing import NamedTuple

import numpy as np

from .._validate import (
    MAX_EFFORT,
    as_float,
    as_vector,
    check_name,
    instance,
    rigid_transform,
)
from ..errors import InvalidInputError
from ..exo.drives import MotorCommand
from ..exo.hand_exo import HandExo
from ..exo.modules import ThumbExo
from ..hand.hand import Hand
from ..hand.sites import POINTS, point_of
from .contacts import _contacts, grasp_matrix, reference_point

__all__ = ["DEFAULT_BUDGET", "DISTURBANCE", "DISTURBANCES", "FRICTION_MARGIN", "FRICTION_RESERVE",
           "GRAVITY_RANGE",
           "HUMAN_BUDGET", "HUMAN_PINCH_FORCE", "MAX_MASS", "MAX_QP_ROWS", "MIN_NORMAL",
           "OBJECTIVES", "PASSIVE_STIFFNESS", "REST_POSTURE", "TORQUE_MARGIN", "Capacity",
           "ForceDistribution", "ForceQP", "GraspForces", "capacity", "disturbance_set",
           "distribute_forces", "gravity_wrench", "passive_torques", "world_axes"]

OBJECTIVES = ("force", "effort")
# Passive joint stiffness of a healthy finger [N·m/rad]: MCP 0.03-0.05 (PMC7775510, Table 2;
# REFERENCE §8) — 0.04 [R] for every joint of the fingers and the thumb [E beyond the MCP].
PASSIVE_STIFFNESS = 0.04
# The relaxed posture the passive torques pull towards [E]: a light flexion of every flexion
# joint, ab/ad at 0.
REST_POSTURE = math.radians(15.0)
MIN_NORMAL = 0.1  # [N] every contact presses at least this much [E]: the fingers stay on it
# The stated margins of the default force objective [E]: 0.05 N of friction in reserve at
# every contact (a tangential disturbance it takes before slipping; 0 where μ = 0, which has
# none), and a tenth of each torque range at either end (a tenth of the motor's range).
FRICTION_MARGIN = 0.05  # [N]
# ... and a reserve that grows with the load [E]: each contact keeps a further FRICTION_RESERVE
# × the load's force [N] of friction (one more load the size of the object's own on any single
# contact before it slips; the capacity's disturbance, 10 m/s² × m, is about the weight), the
# largest load of the set for each of its disturbances (distribute_forces). A fixed reserve
# vanishes next to heavy forces: least force with 0.05 N alone sits on the cone edge under a
# heavy load, and MuJoCo's check drops it (benchmarks/README.md, fifteenth to seventeenth pass).
FRICTION_RESERVE = 1.0  # [-] fraction of the (largest) load's force |m a|
TORQUE_MARGIN = 0.1  # [-] fraction of each torque range's width
# The disturbance of the capacity (DexGraspBench, REFERENCE §10): 10 m/s² × m along each world
# axis, both ways, on top of gravity.
DISTURBANCE = 10.0  # [m/s²]
DISTURBANCES = ("gravity", "+x", "-x", "+y", "-y", "+z", "-z")
# Gravity as an acceleration [m/s²]: 1 (below the Moon's 1.6) to three times Earth's. A unit
# direction (the old convention, |g| = 1 exactly) is refused by name, and the planner and the
# task files call it differently now (`gravity`, `gravity_mps2`): an old call fails loudly.
GRAVITY_RANGE = (1.0, 30.0)
# The human's torque budget without an exo [N·m, per joint]: the pulp-pinch strength of women
# (the weaker group), 16 % of their 81 lb mean grip (Crosby & Wehbé, J Hand Surg 19A, 1994:
# [R]) = 57.6 N at the index pad, times the pad's 11 mm lever about the DIP (60 % along the
# 18.4 mm distal phalanx, REFERENCE §5 [E]): the torque every joint of the pinch chain supplies
# at least (the proximal joints, with longer levers, supply more: a conservative budget).
HUMAN_PINCH_FORCE = 0.16 * 81.0 * 0.45359237 * 9.80665  # [N] ≈ 57.6
HUMAN_BUDGET = round(HUMAN_PINCH_FORCE * 0.011, 3)  # [N·m] ≈ 0.634
MAX_MASS = 1e4  # [kg]: a capacity at this bound is reported as inf (nothing limits it)
# Bounds checked before any work (issue 19): the inequality rows of one program (cones,
# minimum normal forces, torque limits).
MAX_QP_ROWS = 1024
_MAX_GRAVITY = GRAVITY_RANGE[1]
_TOL = 1e-7  # [N, N·m] a constraint met within this counts as met (Clarabel solves to 1e-8)
_ONE = np.ones(1)
_BALANCE = "wrench balance (G f = −w has no solution with these contacts)"


class _Default:
    def __repr__(self) -> str:
        return "DEFAULT_BUDGET"


# human_budget's default: 0 with an exoskeleton (a passive hand: the exo does the work),
# HUMAN_BUDGET on a bare hand (the human does it all).
DEFAULT_BUDGET = _Default()


class ForceDistribution(NamedTuple):
    """Result of :meth:`ForceQP.solve` (and one disturbance of :func:`distribute_forces`).

    Attributes
    ----------
    feasible : bool
        Whether every constraint holds.
    binding : tuple of str
        Feasible: the inequality constraints active at the answer (within 1e-7); infeasible:
        the constraints that conflict (the support of the solver's infeasibility certificate),
        most involved first.
    forces : ndarray, shape (k, 3 or 4)
        Contact forces on the object, object frame [N] (a soft finger's moment [N·m] last);
        for an infeasible problem the least-squares balance −G⁺w (outside some limit).
    residual : float
        ‖G f + w‖ [N, N·m].
    friction_margins : ndarray, shape (k,)
        Distance from each exact friction cone [N] (:func:`~exohand.grasp.friction_margin`).
    tau_finger : dict of str to ndarray
        Finger joint torques the actuators must supply [N·m] (with exo: pressing, passive
        stiffness and link weight).
    tau_exo : dict of str to ndarray
        Exo joint torques [N·m].
    torque_margins : dict of str to float
        Per exo joint, the distance of its torque from the nearer end of its SEA range [N·m].
    commands : dict of str to tuples of MotorCommand
        Per finger, the :class:`~exohand.exo.drives.MotorCommand` of each exo joint.
    status : str
        The solver's status.
    margin : tuple of float
        The fractions of the stated margins kept, (friction, torque): (1, 1) all of them;
        where the load does not leave them, the torque margin gives way first, then the
        friction margin ((0, 0) for an infeasible problem).
    """

    feasible: bool
    binding: tuple[str, ...]
    forces: np.ndarray
    residual: float
    friction_margins: np.ndarray
    tau_finger: dict
    tau_exo: dict
    torque_margins: dict
    commands: dict
    status: str
    margin: tuple[float, float] = (1.0, 1.0)


class GraspForces(dict):
    """Per disturbance name (:data:`DISTURBANCES`), its :class:`ForceDistribution`."""

    @property
    def feasible(self) -> bool:
        """Whether every disturbance is held."""
        return all(d.feasible for d in self.values())

    @property
    def gravity(self) -> ForceDistribution:
        """The forces under gravity alone."""
        return self["gravity"]


class Capacity(NamedTuple):
    """Result of :func:`capacity`.

    Attributes
    ----------
    mass : float
        The capacity [kg]: the largest mass held under every disturbance (``inf`` if nothing
        limits it; 0 if no mass is held under all of them).
    range : tuple of float or None
        (lo, hi) [kg]: every mass in it is held under every disturbance (lo > 0 when a light
        object cannot be held, e.g. the minimum normal forces of a tray need a weight to
        balance); None when no mass is.
    binding : tuple of str
        The constraints active at the binding disturbance's limit (from the duals; with no
        mass held, those its infeasibility certificate involves), most involved first.
    direction : str
        The binding disturbance (one of :data:`DISTURBANCES`, or a custom one's name).
    """

    mass: float
    range: tuple[float, float] | None
    binding: tuple[str, ...]
    direction: str


def gravity_wrench(mass: float, gravity, *, com=(0.0, 0.0, 0.0)) -> np.ndarray:
    """The weight of an object as a wrench about the object frame's origin [N, N·m].

    Parameters
    ----------
    mass : float
        [kg], ≥ 0.
    gravity : array_like, shape (3,)
        Gravity's acceleration in the object frame [m/s²], |g| in :data:`GRAVITY_RANGE`.
    com : array_like, shape (3,)
        Centre of mass in the object frame [m].
    """
    mass = as_float(mass, "mass", "kg", lo=0.0, hi=MAX_MASS)
    force = mass * _gravity(gravity, "gravity")
    return np.concatenate([force, np.cross(reference_point(com), force)])


def world_axes(gravity) -> np.ndarray:
    """The world frame's axes in the hand frame (columns x, y, z), z up (against gravity).

    The hand frame turned by the smallest rotation that makes its axis nearest to the
    vertical (±x, ±y or ±z of the hand) vertical; that axis becomes the world's z, the next
    hand axis (cyclically) its x. For a hand orientation with gravity along a hand axis (the
    task files' palm up, sideways, down) the world's ±x, ±y, ±z are the hand's. Seams only
    where two hand axes are equally near the vertical.
    """
    gv = _gravity(gravity, "gravity").tolist()
    norm = math.sqrt(sum(v * v for v in gv))
    up = [-v / norm for v in gv]
    k = max(range(3), key=lambda i: abs(up[i]))
    e = [0.0, 0.0, 0.0]
    e[k] = math.copysign(1.0, up[k])
    # Rodrigues for the rotation taking e to up, applied to the next hand axis x_h:
    # R x = x cos θ + (a × x) sin θ + a (a·x)(1 − cos θ), a sin θ = e × up, cos θ = e·up
    c = sum(ei * ui for ei, ui in zip(e, up, strict=True))
    axis = _cross(e, up)
    x = [0.0, 0.0, 0.0]
    x[(k + 1) % 3] = 1.0
    s = math.sqrt(sum(v * v for v in axis))
    if s > 1e-15:
        a = [v / s for v in axis]
        ax = _cross(a, x)
        dot = sum(ai * xi for ai, xi in zip(a, x, strict=True))
        x = [xi * c + axi * s + ai * dot * (1.0 - c) for xi, axi, ai in zip(x, ax, a,
                                                                             strict=True)]
    return np.array([x, _cross(up, x), up]).T


def _cross(a, b) -> list[float]:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def disturbance_set(gravity, disturbances=True) -> dict[str, np.ndarray]:
    """The accelerations of the disturbance set, hand frame [m/s²], by name.

    ``True``: gravity alone, then gravity + :data:`DISTURBANCE` along +x, −x, +y, −y, +z, −z of
    :func:`world_axes`; ``False``: gravity alone; an (n, 3) array [m/s²] (n ≤ 32): gravity
    alone, then gravity plus each row (hand frame), named ``"d0"``, ``"d1"``, ….
    """
    g = _gravity(gravity, "gravity")
    out = {"gravity": g}
    if disturbances is True:
        W = world_axes(g)
        for name, col, sign in (("+x", 0, 1.0), ("-x", 0, -1.0), ("+y", 1, 1.0),
                                ("-y", 1, -1.0), ("+z", 2, 1.0), ("-z", 2, -1.0)):
            out[name] = g + sign * DISTURBANCE * W[:, col]
    elif disturbances is False:
        pass
    else:
        if isinstance(disturbances, (bool, np.bool_, str, bytes)):
            raise InvalidInputError("disturbances must be True, False or an (n, 3) array of "
                                    f"accelerations [m/s²], got {disturbances!r}")
        try:
            D = np.asarray(disturbances, dtype=float)
        except (TypeError, ValueError):
            D = np.full(1, np.nan)
        if D.ndim != 2 or D.shape[1] != 3 or not 1 <= D.shape[0] <= 32 or not np.isfinite(
                D).all() or float(np.max(np.abs(D))) > 10.0 * _MAX_GRAVITY:
            raise InvalidInputError(
                "disturbances must be True, False or an (n, 3) array of accelerations "
                f"[m/s²] (1 <= n <= 32, each within ±{10 * _MAX_GRAVITY:g}), got "
                f"{getattr(D, 'shape', '?')}")
        for i, d in enumerate(D):
            out[f"d{i}"] = g + d
    return out


def capacity(contacts, *, com=(0.0, 0.0, 0.0), gravity, hand_exo=None, q: dict | None = None,
             T_hand_object=None, human_budget=DEFAULT_BUDGET, disturbances=True,
             min_normal: float = MIN_NORMAL, point: str | Mapping[str, str] = "pad",
             branch: str = "up") -> Capacity:
    """The grasp's capacity: the heaviest object it holds under every disturbance [kg].

    Parameters
    ----------
    contacts : sequence of Contact
        The grasp, object frame (with ``finger`` names when ``hand_exo`` is given).
    com : array_like, shape (3,)
        The object's centre of mass, object frame [m].
    gravity : array_like, shape (3,)
        Gravity in the hand frame [m/s²] (the hand orientation), |g| in :data:`GRAVITY_RANGE`.
    hand_exo : HandExo or Hand, optional
        The hand wearing the exoskeleton (its SEA torque ranges and the human's budget at the
        held joints bound the forces), or a bare :class:`~exohand.Hand` (the human drives
        every joint, within ``human_budget``). None: only the cones and normal forces bind.
    q : dict of str to ndarray, optional
        Finger angles at the grasp [rad] (needed with ``hand_exo``).
    T_hand_object : ndarray, shape (4, 4), optional
        The object frame in the hand frame (default: the same frame).
    human_budget : float or None
        The human's torque at each joint no motor drives [N·m]; default 0 with a HandExo
        (a passive hand), :data:`HUMAN_BUDGET` on a bare hand; None: unbounded.
    disturbances : bool or array_like
        See :func:`disturbance_set` (default: gravity and the six world directions).
    min_normal : float
        Smallest normal force at every contact [N].
    point, branch : str (point: or a dict of one site per finger)
        As for :func:`distribute_forces`.

    Returns
    -------
    Capacity
        ``mass`` is ``inf`` when nothing bounds it (no exo, or an unbounded budget), never an
        error.

    Notes
    -----
    Safe to call from several threads at once: each thread keeps its own programs of the
    last :data:`CAPACITY_CACHE_SIZE` grasp signatures (the fingers, contact models and which
    contacts are frictionless, the hand, budget, point and branch) and rebinds one to the
    contacts' values; the answer is the one a program built for this call gives, bit for bit.
    """
    problem = _capacity_program(contacts, com=com, hand_exo=hand_exo,
                                human_budget=human_budget, min_normal=min_normal, point=point,
                                branch=branch)
    return problem.capacity(gravity=gravity, q=q, T_hand_object=T_hand_object,
                            disturbances=disturbances)


def distribute_forces(contacts, *, mass: float, gravity, com=(0.0, 0.0, 0.0), hand_exo=None,
                      q: dict | None = None, T_hand_object=None,
                      human_budget=DEFAULT_BUDGET, disturbances=True,
                      min_normal: float = MIN_NORMAL, friction_margin: float = FRICTION_MARGIN,
                      torque_margin: float = TORQUE_MARGIN, objective: str = "force",
                      point: str | Mapping[str, str] = "pad", branch: str = "up",
                      friction_reserve: float = FRICTION_RESERVE) -> GraspForces:
    """Contact forces that hold an object of ``mass`` under each disturbance, within every limit.

    Parameters
    ----------
    contacts : sequence of Contact
        The grasp, object frame (with ``finger`` names when ``hand_exo`` is given).
    mass : float
        The object's mass [kg].
    gravity : array_like, shape (3,)
        Gravity in the hand frame [m/s²]: the object's weight and the finger links'.
    com : array_like, shape (3,)
        Centre of mass, object frame [m]: the torque reference.
    hand_exo, q, T_hand_object, human_budget, disturbances
        As for :func:`capacity`.
    min_normal : float
        Smallest normal force at every contact [N].
    friction_margin : float
        Friction kept in reserve at every contact with μ > 0 [N] (0: on the cone if need be).
    torque_margin : float
        Fraction of each torque range kept from either end, in [0, 0.5).
    objective : str
        ``"force"`` (least Σ‖f‖² within the margins) or ``"effort"`` (least Σ (τ/range)²).
    point : str or dict of str to str
        A contact site (:data:`~exohand.hand.sites.POINTS`): where each finger touches; or
        one per finger (a dict).
    branch : str
        Backlash branch of the motor commands (``"up"``: tension rising).
    friction_reserve : float
        Friction kept in reserve at every contact with μ > 0 on top of ``friction_margin``,
        as a fraction of the largest load's force of the set, max ‖m a‖ [-] in [0, 100] (0:
        the fixed margin alone).

    Returns
    -------
    GraspForces
        Per disturbance (``"gravity"``, ``"+x"``, …) its forces, joint and exo torques and
        motor commands.
    """
    mass = as_float(mass, "mass", "kg", lo=0.0, hi=MAX_MASS)
    problem = ForceQP(contacts, hand_exo=hand_exo, com=com, min_normal=min_normal,
                      friction_margin=friction_margin, torque_margin=torque_margin,
                      objective=objective, human_budget=human_budget, point=point,
                      branch=branch, friction_reserve=friction_reserve)
    accelerations = disturbance_set(gravity, disturbances)
    g = accelerations["gravity"]
    R = _rotation(T_hand_object)
    out = GraspForces()
    # One reserve for the whole set, sized by its largest load: the object meets any of the set
    # from any other, and under a load that nearly cancels gravity (g + 10 m/s² upwards) a
    # reserve of its own would vanish with it (measured: the trial the sweep's plans dropped
    # most, benchmarks/README.md, seventeenth pass).
    loads = {name: np.concatenate([mass * (R.T @ a), np.zeros(3)])  # about com: no torque
             for name, a in accelerations.items()}
    # (each ‖m a‖ as ForceQP.solve takes it: one wrench alone answers bit for bit as there)
    largest = max(math.sqrt(sum(x * x for x in w[:3].tolist())) for w in loads.values())
    for name, w in loads.items():
        out[name] = problem.solve(w, q=q, T_hand_object=T_hand_object, gravity=g,
                                  reserve_load=largest)
    return out


class ForceQP:
    """The force distribution of one grasp, built once and re-solved (what the bench times).

    The contact set, the exo's structure and the options are checked and the constant part of
    the program (grasp matrix, cones, minimum normal forces: its sparsity pattern and values)
    built once; each :meth:`solve` fills in what the load and the posture change (the torque
    rows: their maps are kept while the posture, the pose and gravity stay) and re-solves the
    kept Clarabel solver with the new values.

    Parameters
    ----------
    contacts : sequence of Contact
        The grasp (with ``finger`` names when ``hand_exo`` is given).
    hand_exo, com, min_normal, friction_margin, torque_margin, objective, human_budget, point,
    branch
        As for :func:`distribute_forces`.

    Notes
    -----
    Owns solvers and Pinocchio data: use one object per thread.
    """

    def __init__(self, contacts, *, hand_exo=None, com=(0.0, 0.0, 0.0),
                 min_normal: float = MIN_NORMAL, friction_margin: float = FRICTION_MARGIN,
                 torque_margin: float = TORQUE_MARGIN, objective: str = "force",
                 human_budget=DEFAULT_BUDGET, point: str | Mapping[str, str] = "pad",
                 branch: str = "up", friction_reserve: float = FRICTION_RESERVE):
        check_name(objective, OBJECTIVES, "objective")
        self._base = _Structure(contacts, com=com, hand_exo=hand_exo, human_budget=human_budget,
                                min_normal=min_normal, point=point, branch=branch)
        if objective == "effort" and not self._base.limits.rows:
            raise InvalidInputError("objective='effort' needs hand_exo (the actuators' limits)")
        self._fmargin = _nonnegative(friction_margin, "friction_margin", "N")
        self._tmargin = as_float(torque_margin, "torque_margin", lo=0.0, hi=0.499)
        self._reserve = as_float(friction_reserve, "friction_reserve", lo=0.0, hi=100.0)
        self._objective = objective
        self._least = _Program(self._base, None)  # least force (or effort), margins in b
        self._max_t = None  # the largest fraction of the margins (built when first needed)
        self._scale = None  # the largest fraction of the load (why an infeasible one fails)
        self._maps_key, self._maps = None, None
        self._force_terms = None  # least force's P and q: one per problem

    def __repr__(self) -> str:
        b = self._base
        return (f"ForceQP(contacts={len(b.cs)}, variables={b.n}, "
                f"inequalities={b.inequality_rows}, exo={b.limits.rows != []}, "
                f"objective={self._objective!r})")

    def solve(self, wrench, *, q: dict | None = None, T_hand_object=None,
              gravity=None, reserve_load: float | None = None) -> ForceDistribution:
        """Contact forces that hold the object against ``wrench`` (about ``com``).

        Parameters
        ----------
        wrench : array_like, shape (6,)
            External load on the object about ``com``, object frame [N, N·m] (its weight
            m·g and any disturbance: ``[m a, 0]``).
        q, T_hand_object : optional
            As for :func:`distribute_forces` (``q`` with ``hand_exo``).
        gravity : array_like, shape (3,), optional
            Gravity in the hand frame [m/s²] for the finger links' weight (default: none).
        reserve_load : float, optional
            The force [N] the friction reserve is sized by (``friction_reserve`` times it at
            every contact): default the wrench's own ‖m a‖; :func:`distribute_forces` gives
            every disturbance of a set the set's largest.

        Returns
        -------
        ForceDistribution
        """
        w = as_vector(wrench, 6, "wrench", "N, N·m")
        if max(map(abs, w.tolist())) > MAX_EFFORT:
            raise InvalidInputError(f"wrench must lie within ±{MAX_EFFORT:g} [N, N·m], got "
                                    f"{w.tolist()}")
        b = self._base
        key = _maps_key(q, T_hand_object, gravity)
        if key is None or key != self._maps_key:  # the same posture: all of this is kept
            self._maps = self._posture(q, T_hand_object, gravity)
            self._maps_key = key
        M, c, lo, hi, post = self._maps
        torque, d_rows, (P, qv) = post.torque, post.d_rows, post.objective
        n = b.n
        d_cone = post.d_cone
        # The least-force program at this posture: only the load changes its values.
        rhs = post.b_margins.copy()
        rhs[:6] = -w
        # the load's share of the friction reserve, on every cone alike [N]
        if reserve_load is None:
            w1, w2, w3 = w[:3].tolist()
            reserve_load = math.sqrt(w1 * w1 + w2 * w2 + w3 * w3)
        else:
            reserve_load = as_float(reserve_load, "reserve_load", "N", lo=0.0, hi=MAX_EFFORT)
        reserve = self._reserve * reserve_load if len(d_cone) else 0.0
        if reserve > 0.0:
            d_cone = d_cone + reserve
            rhs[self._least.first] -= reserve
        first = sol = self._least.run(post.data, rhs, post.pdata, qv, check=False)
        if sol.ok:  # checked on the answer returned: the balance exact, then every row
            answer, sol.ok, active = b.checked_answer(post, sol.x[:n], w, reserve)
        kept = (1.0, 1.0)
        if not sol.ok and (self._fmargin > 0.0 or self._tmargin > 0.0 or reserve > 0.0):
            # The margins do not fit. Friction first (a slip drops the object; a torque at
            # its range's end is still delivered): the largest fraction of the torque margin
            # with all of the friction margin, else the largest fraction of the friction
            # margin with no torque margin — each one program (max t) — then the least force
            # there.
            if self._max_t is None:
                self._max_t = _Program(b, "t")
            zero_c, zero_r = np.zeros_like(d_cone), np.zeros_like(d_rows)
            stages = ((d_cone, zero_r, zero_c, d_rows, lambda t: (1.0, t)),
                      (zero_c, zero_r, d_cone, zero_r, lambda t: (t, 0.0)))
            for fixed_c, fixed_r, var_c, var_r, fractions in stages:
                sol_t = self._max_t.solve(None, None, w, torque, cone_shift=fixed_c,
                                          row_shift=fixed_r, extra_column=(var_c, var_r),
                                          bounds=(0.0, 1.0))
                if not sol_t.ok:
                    continue
                kept = fractions(max(float(sol_t.x[n]) * (1.0 - 1e-6), 0.0))
                sol = self._least.solve(P, qv, w, torque, cone_shift=kept[0] * d_cone,
                                        row_shift=kept[1] * d_rows)
                if not sol.ok:  # within the solver's tolerance of t*: its own point
                    sol = sol_t
                break
        if sol.ok:
            if sol is not first:
                answer = b.answer(post, sol.x[:n], w)
                active = b.active_at(answer, lo, hi)
            return b.result(answer, post, True, active, sol.status, kept)
        # Infeasible: what binds is what stops the largest fraction s of this load (the
        # duals there), or, if not even s = 0 holds, what the certificate involves — unless
        # no forces at all make this load (w outside G's range: the contacts' geometry).
        if float(np.linalg.norm(b.G @ (b.G_pinv @ w) - w)) > 1e-9 * max(
                float(np.linalg.norm(w)), 1e-12):
            return b.result(b.answer(post, -b.G_pinv @ w, w, project=False), post, False,
                            (_BALANCE,), sol.status, (0.0, 0.0))
        if self._scale is None:
            self._scale = _Program(b, "m")
        # G f + s w = 0: the load's fraction s is the extra variable (the balance's b is 0)
        sol_s = self._scale.solve(None, None, np.zeros(6), torque, mass_column=w,
                                  bounds=(0.0, 1.0))
        binding = ((b.dual_groups(sol_s) or (_BALANCE,)) if sol_s.ok
                   else b.certificate_groups(sol_s))
        return b.result(b.answer(post, -b.G_pinv @ w, w, project=False), post, False, binding,
                        sol.status, (0.0, 0.0))

    def _posture(self, q, T_hand_object, gravity) -> tuple:
        """(M, c, lo, hi, what the solves at this posture reuse): built once per posture."""
        b = self._base
        M, c, lo, hi, maps = b.limits.affine(q, T_hand_object, gravity)
        torque = b.torque_values(M, c, lo, hi)
        prog = self._least
        post = _Posture()
        post.maps, post.torque = maps, torque
        # The stated margins: friction in N on each cone's first row, a fraction of each
        # torque range (its rows normalised, their margins with them).
        post.d_rows = self._tmargin * np.concatenate([hi - lo, hi - lo]) * torque[2]
        post.d_cone = np.full(len(b.socs), self._fmargin)
        if self._objective == "force":  # the same at every posture (and the same arrays)
            if self._force_terms is None:
                P, qv = self._objective_terms(M, c, hi - lo)
                self._force_terms = (P, qv), P[prog.prow, prog.pcol]
            post.objective, post.pdata = self._force_terms
        else:
            post.objective = P, _ = self._objective_terms(M, c, hi - lo)
            post.pdata = P[prog.prow, prog.pcol]
        post.data = prog.values(torque)
        post.A = prog.dense(post.data)
        post.b_nominal = prog.rhs(np.zeros(6), torque)
        post.b_margins = prog.rhs(np.zeros(6), torque, cone_shift=post.d_cone,
                                  row_shift=post.d_rows)
        post.shift = post.b_nominal - post.b_margins  # the margins, row by row
        b.prepare(post, M, c, lo, hi, maps)
        return M, c, lo, hi, post

    def _objective_terms(self, M, c, width):
        n = self._base.n
        if self._objective == "effort":
            scale = 1.0 / np.where(width > 0.0, width, 1.0)
            Ms, cs = M * scale[:, None], c * scale
            return 1e-6 * np.eye(n) + Ms.T @ Ms, Ms.T @ cs
        return np.eye(n), np.zeros(n)


class _CapacityProgram:
    """The capacity's programs of one grasp, on the mass: no bisection anywhere.

    First the joint program of the upper ends (:meth:`_joint`, one solve): where it holds a
    mass (the disturbances' intervals meet) it is the answer. Otherwise, or with one
    disturbance, per disturbance one program for the upper end of its interval of masses
    (max m), one by one. Two facts of convexity (the forces that hold a load form a convex
    set, jointly in (f, m)) save programs:

    * gravity alone is implied where the set holds an opposite pair (g ± d: DexGraspBench's
      ±x, ±y, ±z): its load per kg is their mean, so a mass both hold, it holds too — its
      interval contains theirs, and it never binds alone (not solved);
    * a massless object (every lower end 0) is held as soon as two upper ends lie on opposite
      loads (g ± 10 ẑ with |g| < 10: +z and −z): a mix of their forces holds no load at all.
      Otherwise min m along one disturbance says it (m = 0 is held under all or none), and if
      it is not, min m along every one gives the lower ends.
    """

    def __init__(self, contacts, *, com, hand_exo, human_budget, min_normal, point, branch):
        self._base = _Structure(contacts, com=com, hand_exo=hand_exo, human_budget=human_budget,
                                min_normal=min_normal, point=point, branch=branch)
        self._prog = _Program(self._base, "m")
        self._values = None  # A's values and b at this call's posture, but for the load
        self._loads = None  # the last call's loads per kg (for its disturbances and pose)
        self._joints = {}  # the joint programs (_JointProgram), by their number of loads
        self.joint = True  # tests, benchmarks: False solves the disturbances one by one
        self.row_scale = 1.0  # tests: the torque rows (and their bounds) times this
        self.solved = 0  # programs solved by the last capacity() (the benchmark reports it)

    def rebind(self, cs, com, fmin: float) -> None:
        """Take another grasp of the same signature (checked contacts, ``com``, f_min)."""
        self._base.bind(cs, com, fmin)
        self._prog.rebind()  # (a joint program takes every value per call: nothing kept)

    def capacity(self, *, gravity, q, T_hand_object, disturbances) -> Capacity:
        b = self._base
        # the checks and the set, kept for the same values (the pose's check is 35 µs)
        if disturbances is True or disturbances is False:
            accelerations = b.limits._checked(f"disturbances {disturbances}", gravity,
                                              lambda g: disturbance_set(g, disturbances))
        else:
            accelerations = disturbance_set(gravity, disturbances)
        g = accelerations["gravity"]
        R = b.limits._checked("R", T_hand_object, _rotation)
        M, c, lo, hi, _ = b.limits.affine(q, T_hand_object, g)
        if self.row_scale != 1.0:
            M, c, lo, hi = (x * self.row_scale for x in (M, c, lo, hi))
        torque = b.torque_values(M, c, lo, hi)
        # every program's A and b but for the load column (_end): once per call
        self._values = self._prog.values(torque), self._prog.rhs(np.zeros(6), torque,
                                                                  bounds=(0.0, MAX_MASS))
        kept = self._loads
        if kept is None or kept[0] is not accelerations or kept[1] is not R:
            # (both kept above while their values stay: then so are the loads)
            loads = {name: np.concatenate([R.T @ a, np.zeros(3)])  # per kg, about com
                     for name, a in accelerations.items()}
            implied = len(loads) > 1 and _has_opposite_pair(
                [a - g for a in accelerations.values()])
            pairs = _opposite_pairs({n: w for n, w in loads.items()
                                     if not (implied and n == "gravity")})
            self._loads = kept = (accelerations, R, loads, implied, pairs)
        loads, implied, pairs = dict(kept[2]), kept[3], kept[4]
        if implied:
            gravity_load = loads.pop("gravity")
        self.solved = 0
        if self.joint and len(loads) > 1:
            out = self._joint(loads, pairs, torque)
            if out is not None:
                return out
        highs = {name: self._end(w, torque, "max", check=False) for name, w in loads.items()}
        self._prog.met_all(list(highs.values()), [loads[name] for name in highs])
        feasible = {name: float(h.x[b.n]) for name, h in highs.items() if h.ok}
        # two held upper ends on opposite loads: a massless object is held (_opposite_pairs)
        shared = any(feasible.get(u, 0.0) > 0.0 and feasible.get(v, 0.0) > 0.0
                     for u, v in pairs)
        lows = {}
        if not shared and feasible:
            name = next(iter(feasible))
            lows[name] = low = self._end(loads[name], torque, "min")
            shared = low.ok and float(low.x[b.n]) <= 1e-9  # m = 0 held: every lo is 0
        intervals, bindings = {}, {}
        for name, w in loads.items():
            high = highs[name]
            if not high.ok:  # no mass at all is held under this disturbance
                intervals[name], bindings[name] = None, b.certificate_groups(high)
                continue
            if shared:
                m_lo = 0.0
            else:
                low = lows.get(name) or self._end(w, torque, "min")
                if not low.ok:  # (not expected: the upper end was feasible)
                    intervals[name], bindings[name] = None, b.certificate_groups(low)
                    continue
                m_lo = max(float(low.x[b.n]), 0.0)
            m_hi = _clean(feasible[name], 1.0)  # an upper end at the tolerance of 0 is 0
            # nothing bounds it: the bound's row alone (un-equilibrated, Clarabel stops at
            # 1e4 × (1 − 4e-6) on a tray: 1e-4, so within 1 kg of 10 t reads as unbounded)
            if m_hi >= MAX_MASS * (1.0 - 1e-4):
                intervals[name], bindings[name] = (_clean(m_lo, 1.0), math.inf), ()
            else:
                intervals[name] = (_clean(m_lo, m_hi), max(m_hi, m_lo))
                bindings[name] = high  # its duals are read only if it binds
        out = _combine(intervals, bindings)
        if implied and out.mass == math.inf:  # gravity's interval holds ±x's: inf too
            out = out._replace(direction="gravity")  # the first of equals, as solved
        elif implied and out.mass == 0.0:
            # Gravity alone never binds a finite capacity, but if it holds nothing itself it
            # is the answer's reason (one more program, only here).
            high = self._end(gravity_load, torque, "max")
            if not high.ok:
                out = out._replace(binding=b.certificate_groups(high), direction="gravity")
            elif _clean(float(high.x[b.n]), 1.0) == 0.0:
                out = out._replace(binding=b.dual_groups(high), direction="gravity")
        if isinstance(out.binding, _Solution):
            out = out._replace(binding=b.dual_groups(out.binding))
        return out

    def _joint(self, loads: dict, pairs, torque) -> Capacity | None:
        """The capacity from one joint program (:class:`_JointProgram`), or None.

        Its max t is the least upper end when the disturbances' intervals of held masses
        meet; the block whose duals carry the objective is the binding disturbance, and its
        duals say what binds (as that disturbance's own program's would). None where the
        programs one by one must say more: no mass held under all (the intervals do not
        meet, or one is empty: which, and why), a capacity at the tolerance of 0, or none
        bounded (the caller then solves them one by one, as before the joint program).
        """
        b = self._base
        names = list(loads)
        joint = self._joints.get(len(names))
        if joint is None:
            joint = self._joints[len(names)] = _JointProgram(self._prog, len(names))
        W = np.array([loads[name] for name in names])
        data, rhs = self._values
        self.solved += 1
        sol = joint.run(data, rhs, W, "max")
        if sol is None:
            return None
        t, beta, z = sol
        m_hi = _clean(t, 1.0)
        if m_hi == 0.0 or m_hi >= MAX_MASS * (1.0 - 1e-4):
            return None
        k = int(np.flatnonzero(beta >= 1e-3 * float(beta.max()))[0])  # the first of equals
        binding = b.dual_groups(joint.block(k, data, W[k], z))
        # every disturbance holds m_hi > 0, so two opposite ones mean a massless object is
        # held (_opposite_pairs); otherwise the lower ends, as one by one
        m_lo = 0.0
        if not pairs:
            first = self._end(W[0], torque, "min")
            if not first.ok:
                return None
            if float(first.x[b.n]) > 1e-9:  # m = 0 is not held: every lower end
                lows = [first] + [self._end(w, torque, "min") for w in W[1:]]
                if not all(low.ok for low in lows):
                    return None
                m_lo = max(_clean(max(float(low.x[b.n]), 0.0), m_hi) for low in lows)
        if m_lo > m_hi * (1.0 + 1e-9):  # (not expected: the joint program held m_hi)
            return None
        return Capacity(m_hi, (m_lo, m_hi), binding, names[k])

    def _end(self, w, torque, objective, *, check: bool = True):
        """The program max m (or min m) with the load m·w: the rest of A and b as kept.

        ``check=False``: the answer is not yet checked against the program (``ok`` the
        solver's status and a finite x): :meth:`_Program.met_all` does, for several at once.
        """
        self.solved += 1
        prog = self._prog
        data, b = self._values
        return prog.run_load(data, b, w, *prog.lp_terms(objective), check=check)


# The capacity's programs of the last few grasp signatures, per thread (:func:`_capacity_program`).
CAPACITY_CACHE_SIZE = 8
_CAPACITY_CACHE = threading.local()


def _signature(cs, hand_exo, budget, point, branch: str) -> tuple:
    """What a grasp's programs are built from, but for the contacts' values (:meth:`bind`).

    Per contact its finger, model and which zero rows and cone it has; the hand (by
    identity: HandExo and Hand expose copies only, their drives are frozen), the checked
    budget, the point and the backlash branch.
    """
    # each finger contact's site (what its Jacobian is taken at), hashable, checked before
    sites = tuple(point_of(point, c.finger) for c in cs if c.finger not in (None, "palm"))
    return (tuple((c.finger, c.model, c.mu == 0.0, c.torsion > 0.0) for c in cs), id(hand_exo),
            budget, sites, branch)


def _capacity_program(contacts, *, com, hand_exo, human_budget, min_normal, point,
                      branch) -> _CapacityProgram:
    """A :class:`_CapacityProgram` for this grasp: a kept one of its signature, or a new one.

    Building one (the structure, the finger models' copies, the program's pattern) costs
    ≈ 0.7 ms and depends on the signature only (:func:`_signature`), but for a few arrays.
    The last :data:`CAPACITY_CACHE_SIZE` signatures' programs are kept per thread
    (``threading.local``: a solver or a Pinocchio ``Data`` is never shared between threads)
    and rebound to the new contacts' values (their Clarabel solvers kept, given every value
    anew and not equilibrating: the answers are those of a new program, bit for bit). Every
    input is checked as for a new one: the checks that a kept program skips (the fingers
    against the hand, the number of rows) depend on the signature only, and passed when it
    was built. Memory: per thread at most CAPACITY_CACHE_SIZE programs, each O(disturbances
    × contacts × torque rows) numbers with its finger models' copies and its two solvers
    (≈ 0.5 MB of resident memory for a three-finger grasp, measured with 40 kept: 0.3 MB
    before the joint program), so ≈ 4 MB per thread that calls capacity().
    """
    cs, com_v, fmin = _Structure.inputs(contacts, com, hand_exo, min_normal, point, branch)
    budget = None if hand_exo is None else _budget(hand_exo, human_budget)
    key = _signature(cs, hand_exo, budget, point, branch)
    cache = getattr(_CAPACITY_CACHE, "programs", None)
    if cache is None:
        cache = _CAPACITY_CACHE.programs = OrderedDict()
    kept = cache.get(key)
    if kept is not None and kept[0] is hand_exo:
        cache.move_to_end(key)
        kept[1].rebind(cs, com_v, fmin)
        return kept[1]
    problem = _CapacityProgram(cs, com=com_v, hand_exo=hand_exo, human_budget=human_budget,
                               min_normal=fmin, point=point, branch=branch)
    cache[key] = (hand_exo, problem)
    if len(cache) > CAPACITY_CACHE_SIZE:
        cache.popitem(last=False)
    return problem


def _has_opposite_pair(vectors) -> bool:
    """Whether two of the (non-zero) vectors are opposite: d and −d (to 1e-12)."""
    for i, u in enumerate(vectors):
        nu = float(np.linalg.norm(u))
        if nu == 0.0:
            continue
        for v in vectors[i + 1:]:
            if float(np.linalg.norm(u + v)) <= 1e-12 * nu:
                return True
    return False


def _opposite_pairs(loads: dict) -> list[tuple[str, str]]:
    """The pairs of loads (per kg) that are opposite, w₂ = −k w₁ with k > 0 (to 1e-12).

    Held upper ends m₁ w₁ and m₂ w₂ of such a pair (both m > 0, forces only) mean a massless
    object is held: the mix λ m₁ w₁ + (1 − λ) m₂ w₂ = 0 at λ = k m₂ / (m₁ + k m₂) is held
    too (the set is convex).
    """
    units = {}
    for name, w in loads.items():
        u = w[:3].tolist()
        n = math.hypot(*u)
        if n > 0.0:
            units[name] = [x / n for x in u]
    names = list(units)
    return [(a, b) for i, a in enumerate(names) for b in names[i + 1:]
            if math.hypot(*(x + y for x, y in zip(units[a], units[b], strict=True))) <= 1e-12]


def _clean(m_lo: float, scale: float) -> float:
    """A lower end at the solver's tolerance of 0 is 0."""
    return 0.0 if m_lo <= 1e-7 * max(scale, 1e-3) else m_lo


def _combine(intervals: dict, bindings: dict) -> Capacity:
    empty = [name for name, iv in intervals.items() if iv is None]
    if empty:
        return Capacity(0.0, None, bindings[empty[0]], empty[0])
    lo = max(iv[0] for iv in intervals.values())
    direction = min(intervals, key=lambda name: intervals[name][1])  # first of equals
    hi = intervals[direction][1]
    if hi == math.inf:
        return Capacity(math.inf, (lo, math.inf), (), direction)
    if lo > hi * (1.0 + 1e-9):  # each disturbance holds some mass, not one for all
        return Capacity(0.0, None, bindings[direction], direction)
    return Capacity(hi, (lo, min(lo, hi) if lo > hi else hi), bindings[direction], direction)


def _maps_key(q, T, g):
    """A key that identifies (q, T, gravity) exactly, or None (then the maps are recomputed)."""
    def real(x) -> tuple:
        # the shape too: the same bytes in another shape must reach the checks (they refuse)
        if type(x) is np.ndarray and x.dtype == np.float64:  # the usual case: no copy
            return x.shape, x.tobytes()
        if type(x) in (list, tuple) and all(type(v) in (float, int) for v in x):
            return tuple((type(v), v) for v in x)  # plain numbers (how gravity is given)
        a = np.asarray(x)
        if a.dtype.kind not in "fiu":  # complex, strings, objects: no key (the checks refuse)
            raise TypeError
        return a.shape, a.astype(float).tobytes()

    try:
        key = (None if T is None else real(T), None if g is None else real(g))
        if q is not None:
            if not isinstance(q, dict):
                return None
            key += tuple((name, real(q[name])) for name in sorted(q))
    except (TypeError, ValueError, AttributeError):
        return None
    return key


class _Limits:
    """The torque rows of a grasp: τ = M f + c within [lo, hi], affine in the forces.

    Per finger touching (with a HandExo): each actuated exo joint's SEA range, and the human's
    budget at its held joints; on a bare Hand: the budget at every joint. No rows without a
    hand (hand_exo None).
    """

    def __init__(self, cs, offsets, hand_exo, human_budget, point, branch):
        self.point, self.branch = point, branch
        self._memo = {}  # the last checked pose and gravity, by their bytes
        self.fingers, self.rows = [], []  # rows: (name, finger index, kind)
        self.n = int(offsets[-1])
        if hand_exo is None:
            self.budget = None
            return
        self.budget = budget = _budget(hand_exo, human_budget)
        hand = hand_exo.hand if isinstance(hand_exo, HandExo) else hand_exo
        seen = set()
        for i, c in enumerate(cs):
            if c.finger == "palm":  # the palm is the hand's own structure: no joint, no limit
                continue
            if c.finger is None:
                raise InvalidInputError(f"contact {i} names no finger; with hand_exo each must")
            if c.finger in seen:
                raise InvalidInputError(f"two contacts on finger '{c.finger}'")
            seen.add(c.finger)
            check_name(c.finger, hand.finger_names, "finger")
            finger = hand.finger(c.finger)
            f = {"name": c.finger, "finger": finger, "col": int(offsets[i]),
                 "R_bh": finger.T_hand_base[:3, :3].copy(), "model": finger.model,
                 "rest": np.array([0.0 if j.endswith("_abad") else REST_POSTURE
                                   for j in finger.joint_names]), "module": None}
            f["data"] = f["model"].createData()
            if isinstance(hand_exo, HandExo):
                module = hand_exo.modules.get(c.finger)
                if module is None:
                    raise InvalidInputError(
                        f"contact {i} is on '{c.finger}', which wears no module; modules: "
                        f"{', '.join(hand_exo.modules)}")
                drives = hand_exo.drives[c.finger]
                # Held joints take the human's torque (what they need beyond what the exo
                # applies there), except the thumb's brace (structural).
                human = [] if isinstance(module, ThumbExo) else list(module.held)
                f.update(module=module, drives=drives, joints=module.joint_names,
                         kk=np.array([2.0 * d.sea.k * d.sea.r_j for d in drives]),
                         r_m=np.array([d.sea.r_m for d in drives]),
                         r_j=np.array([d.sea.r_j for d in drives]),
                         theta0=np.array([d.sea.theta_j0 for d in drives]),
                         offset=np.array([d.backlash[0] if branch == "up" else d.backlash[1]
                                          for d in drives]),
                         m_lo=np.array([d.motor_limits[0] for d in drives]),
                         m_hi=np.array([d.motor_limits[1] for d in drives]))
                # the SEA range's ends at θ_exo = θ₀: kk (r_m (m − offset)) [N·m]
                f["t_lo0"] = f["kk"] * (f["r_m"] * (f["m_lo"] - f["offset"]))
                f["t_hi0"] = f["kk"] * (f["r_m"] * (f["m_hi"] - f["offset"]))
            else:
                human = list(finger.joint_names)
                f.update(joints=())
            f["human_joints"] = human if budget is not None else []
            f["human_idx"] = [finger.joint_names.index(j) for j in f["human_joints"]]
            f["nq"], f["fid"] = finger.nq, finger._point(point_of(point, c.finger))[0]
            for j in f["joints"]:
                self.rows.append((f"torque limit of {j}", len(self.fingers), "exo"))
            for j in f["human_joints"]:
                self.rows.append((f"human torque budget at {j}", len(self.fingers), "human"))
            self.fingers.append(f)
        self._stack()

    def _stack(self) -> None:
        """Where each torque row's values go in M, and the rows' constant bounds, stacked.

        Rows per finger: its exo joints, then its human ones (what :meth:`affine` stacks).
        """
        cols, lo0, hi0, exo_rows = [], [], [], []
        for f in self.fingers:
            r, h = len(f["joints"]), len(f["human_idx"])
            exo_rows += range(len(cols), len(cols) + r)
            cols += [f["col"]] * (r + h)
            if r:
                lo0 += f["t_lo0"].tolist()
                hi0 += f["t_hi0"].tolist()
            if h:
                lo0 += [-self.budget] * h
                hi0 += [self.budget] * h
        self._row_ix = np.arange(len(cols))[:, None]
        self._col_ix = np.array(cols, dtype=np.int64).reshape(-1, 1) + np.arange(3)
        self._lo0, self._hi0 = np.array(lo0, dtype=float), np.array(hi0, dtype=float)
        self._exo_rows = np.array(exo_rows, dtype=np.int64)
        exo = [f for f in self.fingers if f["module"] is not None]
        self._kk_rj = np.concatenate([f["kk"] * f["r_j"] for f in exo]) if exo else None
        self._theta0 = np.concatenate([f["theta0"] for f in exo]) if exo else None

    def _checked(self, slot: str, x, check):
        """``check(x)``, kept for the same values (the pose's orthonormality check is 35 µs)."""
        if type(x) is np.ndarray and x.dtype == np.float64:
            key = (x.shape, x.tobytes())
        elif type(x) in (list, tuple) and all(type(v) in (float, int) for v in x):
            # plain numbers (a list of them: how gravity is usually given); the types are
            # part of the key
            key = tuple((type(v), v) for v in x)
        else:
            key = None
        kept = self._memo.get(slot)
        if key is not None and kept is not None and kept[0] == key:
            return kept[1]
        value = check(x)
        if key is not None:
            self._memo[slot] = (key, value)
        return value

    def _rotations(self, T_hand_object) -> list[np.ndarray]:
        """Check the pose and give the object frame's rotation in each finger's base frame."""
        R = _rotation(T_hand_object)
        return [f["R_bh"].T @ R for f in self.fingers]

    def _set_gravity(self, gravity) -> bool:
        """Check gravity [m/s², hand frame] and set it in every finger's own model copy."""
        import pinocchio as pin

        g_hand = _gravity(gravity, "gravity")
        for f in self.fingers:
            f["model"].gravity = pin.Motion(f["R_bh"].T @ g_hand, np.zeros(3))
        return True

    def affine(self, q, T_hand_object, gravity):
        """(M, c, lo, hi, per-finger maps): every torque row's τ = M f + c ∈ [lo, hi]."""
        if not self.fingers:
            if T_hand_object is not None:
                _rotation(T_hand_object)
            if gravity is not None:
                _gravity(gravity, "gravity")
            return np.zeros((0, self.n)), np.zeros(0), np.zeros(0), np.zeros(0), []
        if q is None:
            raise InvalidInputError("with hand_exo, give q (finger angles)")
        if not isinstance(q, dict):
            raise InvalidInputError(
                f"q must be a dict of finger name to joint angles, got {type(q).__name__}")
        import pinocchio as pin

        # per finger: the object frame's rotation into its base frame; gravity set in its
        # own model copy (both kept while the pose and gravity stay the same)
        R_fo = self._checked("T", T_hand_object, self._rotations)
        has_g = gravity is not None and self._checked("g", gravity, self._set_gravity)
        blocks, cs, qes, maps = [], [], [], []  # each finger's rows, stacked once at the end
        for f, R in zip(self.fingers, R_fo, strict=True):
            name, model, data = f["name"], f["model"], f["data"]
            if name not in q:
                raise InvalidInputError(f"q has no angles for finger '{name}'")
            qf = as_vector(q[name], f["nq"], f"q[{name!r}]", "rad")
            # the pad's (3, n) Jacobian in the base frame (Finger.jacobian, on the own copy:
            # its gravity does not enter), then the links' weight on the same data
            J = pin.computeFrameJacobian(model, data, qf, f["fid"], pin.LOCAL_WORLD_ALIGNED)[:3]
            Mf = J.T @ R  # τ_f = Jᵀ R_bhᵀ R_ho f_i + bias
            bias = PASSIVE_STIFFNESS * (qf - f["rest"])  # passive_torques
            if has_g:  # the links' weight (the model's gravity set by _set_gravity)
                bias += pin.computeGeneralizedGravity(model, data, qf)
            maps.append({"Mf": Mf, "cf": bias})
            idx = f["human_idx"]
            if f["module"] is not None:
                qe, Jfe = f["module"].exo_angles_and_jacobian(qf)
                Me, ce = Jfe.T @ Mf, Jfe.T @ bias
                blocks.append(Me)
                cs.append(ce)
                qes.append(qe)
                maps[-1]["qe"] = qe
                if idx:
                    A = f["module"].applied_map(qe)[idx]
                    blocks.append(Mf[idx] - A @ Me)
                    cs.append(bias[idx] - A @ ce)
            elif idx:
                blocks.append(Mf[idx])
                cs.append(bias[idx])
        k = len(self.rows)
        M = np.zeros((k, self.n))
        if not k:
            return M, np.zeros(0), np.zeros(0), np.zeros(0), maps
        M[self._row_ix, self._col_ix] = np.concatenate(blocks)
        if not qes:  # the human's budget only
            return M, np.concatenate(cs), self._lo0.copy(), self._hi0.copy(), maps
        # the SEA ends at θ₀ (∓ the budget at human rows), moved by each spring's preload
        spring = self._kk_rj * (np.concatenate(qes) - self._theta0)
        if len(self._exo_rows) == k:  # every row an exo joint's
            lo, hi = self._lo0 - spring, self._hi0 - spring
        else:
            lo, hi = self._lo0.copy(), self._hi0.copy()
            lo[self._exo_rows] -= spring
            hi[self._exo_rows] -= spring
        return M, np.concatenate(cs), lo, hi, maps


class _Structure:
    """Rows, cones and names of one grasp's programs (the constant part, built once).

    Row order of one copy (Clarabel's cones in turn): the zero cone (the balance G f + w = 0,
    then f_t = 0 of frictionless contacts and τ_n = 0 of soft fingers without torsion), the
    nonnegative cone (minimum normal forces, every torque row's upper then lower bound, and
    with an extra variable e its two bounds), then one second-order cone per contact with
    μ > 0 (the friction cone: s = (μ f_n − margin, f_t1, f_t2[, μ τ_n / γ])).
    """

    def __init__(self, contacts, *, com, hand_exo, human_budget, min_normal, point, branch):
        cs, com, fmin = _Structure.inputs(contacts, com, hand_exo, min_normal, point, branch)
        self.offsets = np.cumsum([0] + [c.size for c in cs])
        self.n = int(self.offsets[-1])
        self.limits = _Limits(cs, self.offsets, hand_exo, human_budget, point, branch)
        # zero-cone rows beyond the balance: the contact and the columns of each (their values
        # are the contacts' own: bind), and their groups' names with their rows within eq
        eq_cols, eq_groups = [], []
        for i, c in enumerate(cs):
            o = int(self.offsets[i])
            if c.mu == 0.0:  # exact: no tangential force at all, and no margin to keep
                eq_groups.append((f"no friction at contact {i}{_on(c)} (mu = 0)",
                                  [len(eq_cols), len(eq_cols) + 1]))
                eq_cols += [(i, np.arange(o, o + 3))] * 2
            if c.model == "soft" and (c.torsion == 0.0 or c.mu == 0.0):
                eq_groups.append((f"no torsion at contact {i}{_on(c)}", [len(eq_cols)]))
                eq_cols.append((i, np.array([o + 3])))
        self._eq_cols, self.eq_groups = eq_cols, eq_groups
        self.eq_zeros = np.zeros(len(eq_cols))
        self.n_zero = 6 + len(eq_cols)
        self.k = len(self.limits.rows)
        self.n_nonneg = len(cs) + 2 * self.k
        self.t_rows = np.arange(self.n_zero + len(cs), self.n_zero + len(cs) + 2 * self.k)
        self.socs = [(i, 4 if c.model == "soft" and c.torsion > 0.0 else 3)
                     for i, c in enumerate(cs) if c.mu > 0.0]
        rows = self.n_nonneg + sum(d for _, d in self.socs)
        if rows > MAX_QP_ROWS:
            raise InvalidInputError(
                f"the force program would have {rows} inequality rows ({len(cs)} contacts + "
                f"the limits); at most {MAX_QP_ROWS}: use fewer contacts")
        self.inequality_rows = rows
        self._soc_contacts = np.array([i for i, _ in self.socs], dtype=int)
        self._uniform = len({c.size for c in cs}) == 1
        self._soft = np.array([i for i, c in enumerate(cs) if c.model == "soft"], dtype=int)
        self._frictionless = np.array([i for i, c in enumerate(cs) if c.mu == 0.0], dtype=int)
        self._spin_in_cone = any(d == 4 for _, d in self.socs)
        self._cones_only = all(c.model == "point" and c.mu > 0.0 for c in cs)
        self._exo = _ExoRows(self.limits)
        # rows of the least-force program (no extra variable): the minimum normal forces,
        # each cone's head and its tail (index `rows`: a padded zero)
        self._normal_rows = slice(self.n_zero, self.n_zero + len(cs))
        m, self._heads, _ = self.layout(False)
        self._tails = np.full((len(self.socs), 3), m, dtype=np.int64)
        for j, ((_, dim), row) in enumerate(zip(self.socs, self._heads, strict=True)):
            self._tails[j, :dim - 1] = np.arange(row + 1, row + dim)
        self._heads_list = self._heads.tolist()  # (the cones of checked_answer, on floats)
        self._tails_list = [list(range(h + 1, h + d)) for h, (_, d) in zip(
            self._heads_list, self.socs, strict=True)]
        # the stacked answer's layout (:meth:`answer`): slacks (and a padded 0) | τ | finger
        # torques, and each finger's rows among the last
        m, _, _ = self.layout(False)
        self._finger_cuts = np.cumsum(
            [0] + [f["finger"].nq for f in self.limits.fingers]).tolist()
        self._answer_cuts = (m + 1, m + 1 + self.k, m + 1 + self.k + self._finger_cuts[-1])
        dims = {d for _, d in self.socs}
        self._cone_block = None  # every cone the same size: its rows are one (k, d) block
        if len(dims) == 1:
            d, h = dims.pop(), int(self._heads[0])
            self._cone_block = (h, h + d * len(self.socs), d)
        self._fidx = np.array([np.arange(o, o + 3) for o in self.offsets[:-1]])
        # a soft finger's moment (index n: a padded zero for point contacts) and its scale
        self._spin_idx = np.array([self.offsets[i] + 3 if d == 4 else self.n
                                   for i, d in self.socs], dtype=int)
        self.names = ([f"minimum normal force of contact {i}{_on(c)}" for i, c in enumerate(cs)]
                      + [f"{name} (upper)" for name, _, _ in self.limits.rows]
                      + [f"{name} (lower)" for name, _, _ in self.limits.rows]
                      + [f"friction cone of contact {i}{_on(cs[i])}" for i, _ in self.socs]
                      + [name for name, _ in eq_groups])
        self.bind(cs, com, fmin)

    @staticmethod
    def inputs(contacts, com, hand_exo, min_normal, point, branch) -> tuple:
        """The checked contacts, ``com`` [m] and minimum normal force [N] (the checks first)."""
        cs = _contacts(contacts)
        if not isinstance(point, (str, Mapping)):
            raise InvalidInputError(f"point must be one of {', '.join(POINTS)} or a mapping "
                                    f"finger -> one of them, got {point!r}")
        for site in [point] if isinstance(point, str) else point.values():
            check_name(site, POINTS, "point")
        check_name(branch, ("up", "down"), "backlash branch")
        fmin = _nonnegative(min_normal, "min_normal", "N")
        if hand_exo is not None:
            instance(hand_exo, (HandExo, Hand), "hand_exo",
                     "an exohand.HandExo, an exohand.Hand (no exo) or None")
        return cs, reference_point(com), fmin

    def bind(self, cs, com, fmin: float) -> None:
        """Set what depends on the contacts' values: points, normals, μ, γ, ``com``, f_min.

        ``cs`` (checked) has the signature the structure was built for (:func:`_signature`):
        the same fingers, models, sizes and zero rows. Everything is computed first, then
        set, so an error leaves the structure as it was.
        """
        G = grasp_matrix(cs, com=com)
        eq = []  # the zero rows' vectors over their contact's variables
        for i, c in enumerate(cs):
            t1, t2 = c.tangents
            if c.mu == 0.0:
                eq += [(i, np.append(t1, 0.0)[:c.size]), (i, np.append(t2, 0.0)[:c.size])]
            if c.model == "soft" and (c.torsion == 0.0 or c.mu == 0.0):
                eq.append((i, np.array([0.0, 0.0, 0.0, 1.0])))
        E = np.zeros((len(eq), self.n))
        for r, (i, vec) in enumerate(eq):
            E[r, self.offsets[i]:self.offsets[i] + len(vec)] = vec
        eq_matrix = np.vstack([G, E])
        spin_scale = np.array([cs[i].mu / cs[i].torsion if d == 4 else 0.0
                               for i, d in self.socs])
        self.cs, self.com, self.fmin, self.G = cs, com, fmin, G
        self.eq, self.eq_matrix, self._pinv, self._z_base = eq, eq_matrix, None, None
        self._normals = np.array([c.normal for c in cs])
        self._soc_mu = np.array([cs[i].mu for i, _ in self.socs])
        self._mu = np.array([c.mu for c in cs])
        self._torsion = np.array([cs[i].torsion for i in self._soft])
        self._spin_scale = spin_scale

    def _pinvs(self) -> tuple:
        """(G⁺, E⁺, the projection P, its load map L, [P, −L]), on first use per grasp.

        The forces' answers need them, a capacity does not (two SVDs).
        """
        if self._pinv is None:
            G_pinv = np.linalg.pinv(self.G)
            # (no zero rows beyond the balance: the same pseudo-inverse)
            eq_pinv = np.linalg.pinv(self.eq_matrix) if self.eq else G_pinv
            # x ↦ the point of the balance (and the zero rows) nearest x: x − E⁺(E x − (−w, 0))
            project = np.eye(self.n) - eq_pinv @ self.eq_matrix
            load = eq_pinv[:, :6]
            self._pinv = (G_pinv, eq_pinv, project, load, np.hstack([project, -load]))
        return self._pinv

    @property
    def G_pinv(self) -> np.ndarray:
        """G⁺ (n × 6)."""
        return self._pinvs()[0]

    @property
    def eq_pinv(self) -> np.ndarray:
        """The pseudo-inverse of the zero rows (the balance and the rows of μ = 0, γ = 0)."""
        return self._pinvs()[1]

    @property
    def eq_project(self) -> np.ndarray:
        """The projection x ↦ x − E⁺ E x onto the zero rows' null space (n × n)."""
        return self._pinvs()[2]

    @property
    def eq_load(self) -> np.ndarray:
        """E⁺'s balance columns (n × 6): the projection's load term."""
        return self._pinvs()[3]

    def layout(self, extra: bool):
        """(rows of one copy, first rows of the cones, the bound rows of e or None)."""
        e = 2 if extra else 0
        first, row = [], self.n_zero + self.n_nonneg + e
        for _, dim in self.socs:
            first.append(row)
            row += dim
        bounds = (self.n_zero + self.n_nonneg, self.n_zero + self.n_nonneg + 1) if extra else None
        return row, np.array(first, dtype=int), bounds

    def constant_rows(self, extra: bool):
        """A (rows × n[+1]) and b of one copy: the values that never change.

        The torque rows and the balance's load are left at zero (filled per solve).
        """
        n = self.n
        m, first, bounds = self.layout(extra)
        A = np.zeros((m, n + (1 if extra else 0)))
        b = np.zeros(m)
        A[:6, :n] = self.G
        for r, (i, vec) in enumerate(self.eq, start=6):
            A[r, self.offsets[i]:self.offsets[i] + len(vec)] = vec
        r = self.n_zero
        for i, ct in enumerate(self.cs):  # −n·f ≤ −f_min
            A[r + i, self.offsets[i]:self.offsets[i] + 3] = -ct.normal
            b[r + i] = -self.fmin
        if extra:
            A[bounds[0], n], A[bounds[1], n] = -1.0, 1.0  # lo ≤ e ≤ hi (b per solve)
        for (i, dim), row in zip(self.socs, first, strict=True):
            ct = self.cs[i]
            o = self.offsets[i]
            t1, t2 = ct.tangents
            A[row, o:o + 3] = -ct.mu * ct.normal
            A[row + 1, o:o + 3] = -t1
            A[row + 2, o:o + 3] = -t2
            if dim == 4:
                A[row + 3, o + 3] = -ct.mu / ct.torsion
        return A, b

    def pattern(self, extra: bool) -> np.ndarray:
        """Where a copy's A can be non-zero, from the contacts' signature alone.

        Not from A's values (a normal along an axis has zeros): a kept solver then takes the
        values of any grasp of the same signature (:func:`_capacity_program`).
        """
        n = self.n
        m, first, bounds = self.layout(extra)
        P = np.zeros((m, n + (1 if extra else 0)), dtype=bool)
        P[:6, :n] = True  # G
        for r, (_, cols) in enumerate(self._eq_cols, start=6):
            P[r, cols] = True
        for i in range(len(self.cs)):  # −n·f ≤ −f_min
            P[self.n_zero + i, self.offsets[i]:self.offsets[i] + 3] = True
        if extra:
            P[bounds[0], n] = P[bounds[1], n] = True
        for (i, dim), row in zip(self.socs, first, strict=True):
            o = self.offsets[i]
            P[row:row + 3, o:o + 3] = True
            if dim == 4:
                P[row + 3, o + 3] = True
        for j, (_, fi, _) in enumerate(self.limits.rows):
            col = self.limits.fingers[fi]["col"]
            P[self.t_rows[j], col:col + 3] = True
            P[self.t_rows[self.k + j], col:col + 3] = True
        if extra:  # e's column: the load (mass), or a margin on the cones and torque rows
            _, first, _ = self.layout(True)
            P[:6, self.n] = True
            P[first, self.n] = True
            P[self.t_rows, self.n] = True
        return P

    def torque_values(self, M, c, lo, hi):
        """The torque rows, normalised: (their 3 force coefficients (2k, n), b, the scale).

        τ = M f + c ≤ hi and −τ ≤ −lo, each divided by ‖M row‖: a row's scale (its units)
        changes nothing in the program or its duals' ranking.
        """
        if not self.k:
            return np.zeros((0, self.n)), np.zeros(0), np.zeros(0)
        norm = np.sqrt((M * M).sum(axis=1))
        s = np.divide(1.0, norm, out=np.ones_like(norm), where=norm > 0.0)
        Ms = M * s[:, None]
        rows = np.concatenate([Ms, -Ms])
        rhs = np.concatenate([(hi - c) * s, (c - lo) * s])
        return rows, rhs, np.concatenate([s, s])

    def cones(self, extra: bool, copies: int = 1):
        """Clarabel's cones, and the (kind, size) layout, for ``copies`` copies."""
        import clarabel

        e = 2 if extra else 0
        one = [("zero", self.n_zero), ("nonneg", self.n_nonneg + e)] + [
            ("soc", d) for _, d in self.socs]
        layout = one * copies
        make = {"zero": clarabel.ZeroConeT, "nonneg": clarabel.NonnegativeConeT,
                "soc": clarabel.SecondOrderConeT}
        return [make[k](d) for k, d in layout if d > 0], layout

    def answer(self, post, x, w, *, project: bool = True) -> _Answer:
        """x_raw, w ↦ :class:`_Answer` at one posture: the projection, one stacked product.

        The projection x − E⁺(E x − (−w, 0)) puts the balance (and the zero rows) exact; the
        stacked rows (:meth:`prepare`) give the slacks, τ and the finger torques.
        """
        if project:
            _, _, eq_project, eq_load, _ = self._pinvs()
            x = eq_project @ x - eq_load @ w
        y = post.Y @ x + post.y0
        a, c, d = self._answer_cuts
        s = y[:a]
        if self._cone_block is not None:
            lo, hi, dim = self._cone_block
            block = s[lo:hi].reshape(-1, dim)
            tail = block[:, 1:]
            room = block[:, 0] - np.sqrt((tail * tail).sum(axis=1))
        elif self.socs:
            tail = s[self._tails]
            room = s[self._heads] - np.sqrt((tail * tail).sum(axis=1))
        else:
            room = s[:0]
        return _Answer(x, s, room, y[a:c], y[c:d], self._finger_cuts, self.G @ x + w)

    def within(self, answer, shift) -> bool:
        """Whether an answer meets every inequality row with the margins ``shift``."""
        a, z = self.n_zero, self.n_zero + self.n_nonneg
        if float((answer.s[a:z] - shift[a:z]).min()) < -_TOL:
            return False
        return not self.socs or float((answer.room - shift[self._heads]).min()) >= -_TOL

    def active_at(self, answer, lo, hi) -> tuple[str, ...]:
        """Inequality groups active at a feasible answer (within 1e-7), in row order."""
        s, tau = answer.s, answer.tau
        act = np.concatenate([s[self._normal_rows], hi - tau, tau - lo, answer.room]) <= _TOL
        return tuple(self.names[i] for i in np.flatnonzero(act))

    def _group_activity(self, sol):
        """‖A_gᵀ z_g‖ of every inequality group (unchanged by scaling its rows)."""
        A, z = sol.A, sol.z
        _, first, _ = self.layout(sol.extra)
        a, e = self.n_zero, self.n_zero + self.n_nonneg
        Ar = A[a:e]  # (the norms as np.linalg.norm computes them, without its wrapper)
        out = (np.abs(z[a:e]) * np.sqrt(np.add.reduce(Ar * Ar, axis=1))).tolist()
        for row, (_, dim) in zip(first.tolist(), self.socs, strict=True):
            v = A[row:row + dim].T @ z[row:row + dim]
            out.append(math.sqrt(v.dot(v)))
        for _, rows_eq in self.eq_groups:  # μ = 0 (or γ = 0) rows: equalities, any sign
            r = 6 + np.array(rows_eq)
            v = A[r].T @ z[r]
            out.append(math.sqrt(v.dot(v)))
        return np.array(out)

    def dual_groups(self, sol) -> tuple[str, ...]:
        """Groups whose dual is not zero (≥ 1e-6 of the largest), most involved first."""
        return self._ranked(self._group_activity(sol), 1e-6)

    def certificate_groups(self, sol) -> tuple[str, ...]:
        """The groups an infeasibility certificate involves most, or the wrench balance.

        Those within 1 % of the largest (an interior-point certificate is not sparse).
        """
        if sol.z is None or not np.all(np.isfinite(sol.z)):
            return (f"the solver did not converge ({sol.status})",)
        return self._ranked(self._group_activity(sol), 1e-2) or (_BALANCE,)

    def _ranked(self, act, rel) -> tuple[str, ...]:
        if not act.size or not float(np.max(act)) > 0.0:
            return ()
        keep = np.flatnonzero(act >= rel * float(np.max(act)))
        keep = keep[np.argsort(-act[keep], kind="stable")]
        return tuple(self.names[i] for i in keep)

    def prepare(self, post, M, c, lo, hi, maps) -> None:
        """Store in ``post`` the maps that turn one solver answer into a result at once.

        One stacked affine map of the forces gives every row's slack without the margins,
        the torque rows' τ and every finger's joint torques; the motor commands of every exo
        joint come out in one pass (drives.JointDrive.command, vectorised).
        """
        fingers = self.limits.fingers
        n, ly = self.n, self._answer_cuts[2]
        m, t0, f0 = self._answer_cuts[0] - 1, self._answer_cuts[0], self._answer_cuts[1]
        if self._z_base is None:  # the constant rows: the padded 0, the residual G x + w
            Z = np.zeros((ly + 6 + len(self.cs) + 2 * self.k + self.n_nonneg, n + 7))
            Z[ly:ly + 6, :n], Z[ly:ly + 6, n:n + 6] = self.G, np.eye(6)
            self._z_base = Z
        Z = self._z_base.copy()
        # rows y = Y x + y₀ (u = (x, w, 1)): the slacks b − A x (and a padded 0) | τ | the
        # finger torques
        Z[:m, :n], Z[:m, -1] = -post.A, post.b_nominal
        Z[t0:f0, :n], Z[t0:f0, -1] = M, c
        for f, mp, a, z in zip(fingers, maps, self._finger_cuts[:-1], self._finger_cuts[1:],
                               strict=True):
            Z[f0 + a:f0 + z, f["col"]:f["col"] + 3], Z[f0 + a:f0 + z, -1] = mp["Mf"], mp["cf"]
        # then what binds in `names` order before the cones (the minimum normal forces'
        # slacks, hi − τ, τ − lo), and the nonnegative rows' slacks less the margins
        r0, r1 = ly + 6, ly + 6 + len(self.cs)
        r2, r3 = r1 + self.k, r1 + 2 * self.k
        Z[r0:r1] = Z[self._normal_rows]
        Z[r1:r2], Z[r2:r3] = -Z[t0:f0], Z[t0:f0]
        Z[r1:r2, -1] += hi
        Z[r2:r3, -1] -= lo
        z0, z1 = self.n_zero, self.n_zero + self.n_nonneg
        Z[r3:] = Z[z0:z1]
        Z[r3:, -1] -= post.shift[z0:z1]
        post.Z, post.Y, post.y0 = Z, Z[:ly, :n], Z[:ly, -1]
        post.head_shift = post.shift[self._heads].tolist()
        exo = [m for f, m in zip(fingers, maps, strict=True) if f["module"] is not None]
        if exo:
            e = self._exo
            post.spring = e.r_j * (np.concatenate([m["qe"] for m in exo]) - e.theta0)
            post.t_lo, post.t_hi = lo[e.rows], hi[e.rows]
            post.spring_l = post.spring.tolist()
            post.t_lo_l, post.t_hi_l = post.t_lo.tolist(), post.t_hi.tolist()

    def checked_answer(self, post, x, w, reserve: float = 0.0) -> tuple:
        """(:class:`_Answer`, whether it meets the margins, what binds) for a solver's x.

        ``reserve``: friction [N] each cone keeps on top of the posture's margins.

        :meth:`answer`, :meth:`within` and :meth:`active_at` in two products (the projection,
        then the rows :meth:`prepare` stacks; the same numbers to rounding) and plain floats
        for the few cones; what binds is None when the margins are not met.
        """
        n = self.n
        u = np.concatenate((x, w, _ONE))  # (x, w, 1): x projected onto the balance first
        u[:n] = self._pinvs()[4] @ u[:n + 6]
        z = post.Z @ u
        zl = z.tolist()  # (the checks on plain floats: a hundred numbers)
        a, c, d = self._answer_cuts
        r_end = d + 6
        a_end = r_end + len(self.cs) + 2 * self.k
        rooms = [zl[head] - math.sqrt(sum(zl[t] * zl[t] for t in tail))
                 for head, tail in zip(self._heads_list, self._tails_list, strict=True)]
        answer = _Answer(u[:n], z[:a], np.array(rooms), z[a:c], z[c:d], self._finger_cuts,
                         z[d:r_end])
        if min(zl[a_end:]) < -_TOL or any(
                r - h - reserve < -_TOL for r, h in zip(rooms, post.head_shift, strict=True)):
            return answer, False, None
        act = [i for i, v in enumerate(zl[r_end:a_end]) if v <= _TOL]
        k = a_end - r_end
        act += [k + j for j, r in enumerate(rooms) if r <= _TOL]
        return answer, True, tuple(self.names[i] for i in act)

    def result(self, answer, post, feasible, binding, status, margin) -> ForceDistribution:
        cs, x = self.cs, answer.x
        if self._uniform:  # every contact the same size: one reshape
            F = x.reshape(len(cs), -1).copy()
        else:
            F = np.zeros((len(cs), max(c.size for c in cs)))
            for i, c in enumerate(cs):
                F[i, :c.size] = x[self.offsets[i]:self.offsets[i + 1]]
        tf, cut = answer.tau_finger, answer.finger_cuts
        tau_f = {f["name"]: tf[cut[i]:cut[i + 1]] for i, f in enumerate(self.limits.fingers)}
        tau_e, margins, commands = {}, {}, {}
        e = self._exo
        if e is not None:
            te = answer.tau[e.rows]
            # a dozen joints: plain floats (the same operations as numpy's, element-wise)
            te_l = te.tolist()
            defl_l = [t / kk for t, kk in zip(te_l, e.kk_l, strict=True)]
            motor_l = [(d + sp) / rm + off for d, sp, rm, off in zip(
                defl_l, post.spring_l, e.r_m_l, e.offset_l, strict=True)]
            margin_j = [min(t - lo, hi - t) for t, lo, hi in zip(
                te_l, post.t_lo_l, post.t_hi_l, strict=True)]
            saturated = [m < lo or m > hi for m, lo, hi in zip(
                motor_l, e.m_lo_l, e.m_hi_l, strict=True)]
            every = list(map(MotorCommand, te_l, defl_l, motor_l, saturated, margin_j))
            for name, a, z in e.cuts:
                tau_e[name], commands[name] = te[a:z], tuple(every[a:z])
            margins = dict(zip(e.joints, margin_j, strict=True))
        return ForceDistribution(
            bool(feasible), tuple(binding), F, math.sqrt(answer.residual @ answer.residual),
            self.friction_margins(F, answer), tau_f, tau_e, margins, commands, status,
            (float(margin[0]), float(margin[1])))

    def friction_margins(self, F, s=None) -> np.ndarray:
        """:func:`~exohand.grasp.friction_margin` of every contact, without re-validating.

        With ``s`` (an :class:`_Answer` of these forces) the cones' heads and tails are read
        from its slacks; only frictionless contacts are computed from the forces.
        """
        N = self._normals
        if s is None:
            fn = np.einsum("ij,ij->i", F[:, :3], N)
            ft = F[:, :3] - fn[:, None] * N
            out = self._mu * fn - np.sqrt(np.einsum("ij,ij->i", ft, ft))
        else:
            s, room = s.s, s.room
            fn = s[self._normal_rows] + self.fmin
            if self._cones_only:  # every contact a point contact with a cone: its room
                if float(fn.min()) >= 0.0:
                    return room.copy()
                return np.where(fn < 0.0, np.minimum(room, fn), room)
            out = np.empty(len(fn))
            if self._spin_in_cone:  # the room counts μ τ_n / γ: the tangential force alone
                t = s[self._tails[:, :2]]
                out[self._soc_contacts] = s[self._heads] - np.sqrt((t * t).sum(axis=1))
            elif self.socs:
                out[self._soc_contacts] = room
            if self._frictionless.size:
                i = self._frictionless
                ft = F[i, :3] - fn[i, None] * N[i]
                out[i] = -np.sqrt(np.einsum("ij,ij->i", ft, ft))
        out = np.where(fn < 0.0, np.minimum(out, fn), out)
        if self._soft.size:  # the separate |τ_n| ≤ γ f_n bound (γ = 0: no moment at all)
            i = self._soft
            spin = np.abs(F[i, 3])
            bound = np.where(self._torsion > 0.0,
                             fn[i] - spin / np.where(self._torsion > 0.0, self._torsion, 1.0),
                             -spin)
            out[i] = np.minimum(out[i], bound)
        return out


class _ExoRows:
    """The exo joints of a grasp's torque rows, stacked (None when no finger wears a module).

    Their rows in M (each finger's exo rows, then its human rows: :meth:`_Limits.affine`),
    and each drive's constants, for every motor command at once.
    """

    def __new__(cls, limits):
        if not any(f["module"] is not None for f in limits.fingers):
            return None
        return super().__new__(cls)

    def __init__(self, limits):
        exo = [f for f in limits.fingers if f["module"] is not None]
        rows, row = [], 0
        for f in limits.fingers:
            r = len(f["joints"]) if f["module"] is not None else 0
            rows += range(row, row + r)
            row += r + len(f["human_idx"])
        self.rows = np.array(rows, dtype=int)
        self.fingers = [f["name"] for f in exo]
        self.joints = [j for f in exo for j in f["joints"]]
        self.split = np.cumsum([0] + [len(f["joints"]) for f in exo]).tolist()
        self.cuts = list(zip(self.fingers, self.split[:-1], self.split[1:], strict=True))
        for key in ("kk", "r_m", "r_j", "theta0", "offset", "m_lo", "m_hi"):
            setattr(self, key, np.concatenate([f[key] for f in exo]))
            setattr(self, key + "_l", getattr(self, key).tolist())  # (the results' floats)


class _Answer(NamedTuple):
    """One answer at a posture: forces, slacks, torques (:meth:`_Structure.answer`)."""

    x: np.ndarray  # the forces [N, N·m]
    s: np.ndarray  # each row's slack b − A x without the margins, a padded 0 last
    room: np.ndarray  # each cone's head less its tail's norm (≥ 0 inside) [N]
    tau: np.ndarray  # the torque rows' τ = M f + c [N·m]
    tau_finger: np.ndarray  # every finger's joint torques, stacked [N·m]
    finger_cuts: list  # where each finger's torques start and end in tau_finger
    residual: np.ndarray  # G f + w [N, N·m]


class _Posture:
    """What the least-force solves at one (q, T_hand_object, gravity) reuse (set by ForceQP).

    The torque rows' maps and their program values (``data``, its dense ``A``, the right-hand
    sides with and without the margins), the objective, and the stacked maps that turn one
    answer into finger and exo torques and motor commands (:meth:`_Structure.outputs_into`).
    """


class _Solution:
    def __init__(self, ok, x, solution, status, program, data):
        self.ok, self.x, self._solution, self.status = ok, x, solution, status
        self._program, self._data = program, data

    @property
    def z(self) -> np.ndarray | None:
        """The duals, read only for what binds: taken from the solver's answer when asked."""
        z = self._solution.z
        return None if z is None else np.array(z, dtype=float)

    @property
    def A(self) -> np.ndarray:
        """The program's A as solved (dense; for reading the duals)."""
        p = self._program
        A = np.zeros(p.shape)
        A[p.rows, p.cols] = self._data
        return A

    @property
    def extra(self) -> bool:
        return self._program.extra is not None


# Whether a program's Clarabel solver equilibrates its data (Ruiz scaling, at build time). None of
# them does: their rows are already of unit scale (G's force rows, the cones' μn, t₁, t₂, the
# torque rows normalised by torque_values) but for G's moment rows [m] and the load column [m/s²],
# and without it a kept solver's data update answers bit for bit as a new solver does, so one
# solver serves every grasp of a signature and every posture (tests/test_grasp_capacity.py,
# tests/test_grasp.py; the same iterations on the tripod's six capacity programs, 74 vs 77; the
# force solves' time the same, interleaved). With it a kept least-force solver answered 4e-7 N off
# a new one once a friction reserve grew the forces (the stale scaling of its first data), the
# capacity's 7e-9 relative.
_EQUILIBRATE = {None: False, "t": False, "m": False}


class _Program:
    """One conic program of a grasp, kept in a Clarabel solver and re-solved with new values.

    ``extra``: None (variables f), ``"t"`` (f and a margin fraction t) or ``"m"`` (f and a
    mass, or a fraction of the load). The sparsity pattern is fixed when it is built (the
    torque rows' three force columns of their contact, G, the cones); each solve writes the
    new values into the kept solver (Clarabel's data update) and solves.
    """

    def __init__(self, base: _Structure, extra: str | None):
        self.base, self.extra = base, extra
        ext = extra is not None
        A, b = base.constant_rows(ext)
        pattern = base.pattern(ext)
        self.shape = A.shape
        cols, rows = np.nonzero(pattern.T)  # column-major: CSC order
        self.rows, self.cols = rows, cols
        self.indptr = np.concatenate([[0], np.cumsum(np.bincount(cols, minlength=A.shape[1]))])
        pos = np.full(A.shape, -1, dtype=np.int64)
        pos[rows, cols] = np.arange(len(rows))
        self.data0, self.b0 = A[rows, cols], b
        N = A.shape[1]
        # P's pattern: each contact's block and the diagonal (the effort objective couples a
        # contact's own forces only; least force is the identity, the LPs zero).
        pu = np.eye(N, dtype=bool)
        for i in range(len(base.cs)):
            o = base.offsets[i]
            pu[o:o + 3, o:o + 3] = True
        pc, pr = np.nonzero(np.triu(pu).T)
        self.prow, self.pcol = pr, pc
        self.pindptr = np.concatenate([[0], np.cumsum(np.bincount(pc, minlength=N))])
        self.cones, layout = base.cones(ext, 1)
        m, self.first, self.bounds = base.layout(ext)
        # the cone checks, vectorised: zero rows, nonnegative rows, each SOC's head and tail
        self.zero = np.arange(base.n_zero)
        self.nonneg = np.arange(base.n_zero, base.n_zero + base.n_nonneg + (2 if ext else 0))
        tails = np.full((len(base.socs), 3), m, dtype=np.int64)  # index m: a padded zero
        for j, ((_, dim), row) in enumerate(zip(base.socs, self.first, strict=True)):
            tails[j, :dim - 1] = np.arange(row + 1, row + dim)
        self.tails = tails
        self._zero_end, self._nonneg_end = base.n_zero, int(self.nonneg[-1]) + 1 if len(
            self.nonneg) else base.n_zero
        self._slack = np.zeros(m + 1)  # the slacks, and a padded zero for the tails
        n, t = base.n, base.t_rows
        force_cols = np.zeros((2 * base.k, 3), dtype=np.int64)
        for j, (_, fi, _) in enumerate(base.limits.rows):
            col = base.limits.fingers[fi]["col"]
            force_cols[j] = force_cols[base.k + j] = np.arange(col, col + 3)
        self.t_pos = pos[t[:, None], force_cols]  # where the torque rows' values go
        self.force_cols, self.trow_index = force_cols, np.arange(2 * base.k)[:, None]
        if ext:
            self.load_pos = pos[np.arange(6), n]
            self._load_idx = np.ascontiguousarray(self.load_pos, dtype=np.int64)
            self.cone_pos, self.trow_pos = pos[self.first, n], pos[t, n]
        self.solver, self.P_last, self.q_last, self._lp = None, None, None, {}
        self._data_last, self._csc, self._load_base, self._b_last = None, None, None, None
        self._dense_kept = None

    def rebind(self) -> None:
        """Take the constant values of the structure's grasp now (:meth:`_Structure.bind`).

        The kept solver takes the new grasp's values at the next solve (a data update, not a
        new solver: ≈ 90 µs saved). That answers exactly as a new program does because this
        program does not equilibrate (:data:`_EQUILIBRATE`): Clarabel's update keeps the
        equilibration of the data a solver was built with, so an equilibrating kept solver
        answered another grasp 7e-9 relative off, and differently after different grasps.
        """
        A, self.b0 = self.base.constant_rows(self.extra is not None)
        self.data0 = A[self.rows, self.cols]
        if _EQUILIBRATE[self.extra]:
            self.solver = None
        self.P_last, self.q_last, self._data_last, self._load_base = None, None, None, None

    def values(self, torque, *, mass_column=None, extra_column=None) -> np.ndarray:
        """A's values (CSC order) with the torque rows and the extra column filled in."""
        base = self.base
        data = self.data0.copy()
        if base.k:
            data[self.t_pos] = torque[0][self.trow_index, self.force_cols]
        if mass_column is not None:
            data[self.load_pos] = mass_column
        if extra_column is not None:
            d_cone, d_rows = extra_column
            data[self.cone_pos] = d_cone
            if base.k:
                data[self.trow_pos] = d_rows
        return data

    def rhs(self, w, torque, *, cone_shift=None, row_shift=None, bounds=None) -> np.ndarray:
        """b: the balance's −w, the torque rows' bounds, the margins and e's bounds."""
        base = self.base
        b = self.b0.copy()
        b[:6] = -w
        if base.k:
            b[base.t_rows] = torque[1]
            if row_shift is not None:
                b[base.t_rows] -= row_shift
        if cone_shift is not None and len(self.first):
            b[self.first] -= cone_shift
        if bounds is not None:
            b[self.bounds[0]], b[self.bounds[1]] = -bounds[0], bounds[1]
        return b

    def dense(self, data) -> np.ndarray:
        """A as a dense array (small: for the residual and the slacks of one posture)."""
        A = np.zeros(self.shape)
        A[self.rows, self.cols] = data
        return A

    def solve(self, P, q, w, torque, *, cone_shift=None, row_shift=None, mass_column=None,
              extra_column=None, bounds=None, objective="max") -> _Solution:
        """Solve with load ``w`` (the balance's b), the torque rows, and the extra column.

        ``P``, ``q``: the objective ½ xᵀP x + qᵀx; None with an extra variable: ``objective``
        "max" (max e) or "min" (min e).
        """
        data = self.values(torque, mass_column=mass_column, extra_column=extra_column)
        b = self.rhs(w, torque, cone_shift=cone_shift, row_shift=row_shift, bounds=bounds)
        if P is None:  # an LP on the extra variable: max e or min e
            pdata, q = self.lp_terms(objective)
        else:
            pdata = P[self.prow, self.pcol]
        return self.run(data, b, pdata, q)

    def lp_terms(self, objective: str) -> tuple:
        """P's values and q of max e or min e (the same arrays each time)."""
        terms = self._lp.get(objective)
        if terms is None:
            q = np.zeros(self.shape[1])
            q[self.base.n] = -1.0 if objective == "max" else 1.0
            terms = self._lp[objective] = (np.zeros(len(self.prow)), q)
        return terms

    def run(self, data, b, pdata, q, A=None, *, check: bool = True) -> _Solution:
        """Solve with these values (A's ``data``, ``b``, P's ``pdata``, ``q``), kept solver.

        Only what changed since the last solve is passed to the solver. ``A``: ``data`` as
        a dense array, for a faster check of the answer; ``check=False``: ``ok`` is the
        solver's status and a finite x only (the caller checks the answer it returns).
        """
        if self.solver is None:
            import clarabel
            import scipy.sparse as sp

            if self._csc is None:  # the settings and the matrices' patterns, once
                s = clarabel.DefaultSettings()
                s.verbose = False
                s.presolve_enable = False  # every row kept: later solves only change values
                s.iterative_refinement_enable = False  # 30 % faster here, the same answers
                s.equilibrate_enable = _EQUILIBRATE[self.extra]
                if self.extra is None:
                    # the forces' program: 1e-10, not Clarabel's 1e-8 — a re-solve agrees
                    # with a fresh solver to 3e-8 N, not 4e-7 N (measured on the tripod); 1-2
                    # iterations more. The programs on a mass or a margin keep 1e-8 (a
                    # capacity to 1e-8).
                    s.tol_gap_abs = s.tol_gap_rel = s.tol_feas = 1e-10
                N = self.shape[1]
                self._csc = (s, sp.csc_matrix((pdata, self.prow, self.pindptr), shape=(N, N)),
                             sp.csc_matrix((data, self.rows, self.indptr), shape=self.shape))
            s, P_csc, A_csc = self._csc
            P_csc.data, A_csc.data = pdata, data  # (the solver copies them)
            self.solver = clarabel.DefaultSolver(P_csc, q, A_csc, b, self.cones, s)
        else:  # only what changed
            same_p = (pdata is self.P_last and q is self.q_last) or (
                self.P_last is not None and np.array_equal(pdata, self.P_last)
                and np.array_equal(q, self.q_last))
            same_a = data is self._data_last
            if same_p and same_a:
                self.solver.update(b=b)
            elif same_p:
                self.solver.update(A=data, b=b)
            else:
                self.solver.update(P=pdata, q=q, A=data, b=b)
        self.P_last, self.q_last, self._data_last = pdata, q, data
        self._load_base = None
        return self._solved(data, b, A, check)

    def run_load(self, base, b, w, pdata, q, *, check: bool = True) -> _Solution:
        """:meth:`run` with A's ``base`` values but for the load column (:attr:`load_pos`): w.

        A kept solver that last solved with this same ``base`` and ``b`` (the arrays, by
        identity) gets the load column alone (and q if it changed), a partial data update
        (3 µs against 14 µs for all of A and b); the answer is the same, bit for bit, where the
        program does not equilibrate (:data:`_EQUILIBRATE`: the capacity's, its one user).
        """
        data = base.copy()
        data[self.load_pos] = w
        if (self.solver is None or self._load_base is not base or self._b_last is not b
                or pdata is not self.P_last and not np.array_equal(pdata, self.P_last)):
            out = self.run(data, b, pdata, q, check=check)
            self._load_base, self._b_last = base, b
            return out
        if q is self.q_last or np.array_equal(q, self.q_last):
            self.solver.update(A=(self._load_idx, w))
        else:
            self.solver.update(q=q, A=(self._load_idx, w))
        self.q_last, self._data_last = q, data
        return self._solved(data, b, None, check)

    def met_all(self, solutions, loads) -> None:
        """:meth:`_met` for several answers of :meth:`run_load` at once (one stacked check).

        Each solution's load column was ``loads[i]``, the rest of A and b those of the last
        :meth:`run_load`; an answer that does not meet its program within _TOL gets
        ``ok = False`` (as :meth:`run` with ``check=True`` gives it). ≈ 15 µs for six,
        against ≈ 12 µs each one at a time.
        """
        todo = [i for i, sol in enumerate(solutions) if sol.ok]
        if not todo:
            return
        bad = self.unmet(np.array([solutions[i].x for i in todo]),
                         np.array([loads[i] for i in todo]), self._load_base, self._b_last)
        for i, b in zip(todo, bad.tolist(), strict=True):
            if b:
                solutions[i].ok = False

    def dense_of(self, base) -> np.ndarray:
        """:meth:`dense` of ``base``, kept for the last array passed (read-only).

        By identity: the capacity's values, made anew per call and never changed.
        """
        kept = self._dense_kept
        if kept is None or kept[0] is not base:
            A = self.dense(base)
            A.flags.writeable = False
            self._dense_kept = kept = (base, A)
        return kept[1]

    def unmet(self, X, W, base, b) -> np.ndarray:
        """Per row of X (answers (f, m)), whether it misses A x + s = b, s in the cones (_TOL).

        A: ``base`` (A's values but for the load column) with the load column ``W``'s row
        (the answer's load per kg); b: ``b``.
        """
        m = self.shape[0]
        S = np.zeros((len(X), m + 1))  # the slacks, and a padded zero for the tails
        S[:, :m] = b - X @ self.dense_of(base).T
        S[:, :6] -= W * X[:, self.base.n, None]
        return self._misses(S)

    def _solved(self, data, b, A, check) -> _Solution:
        """Solve the kept solver's program (``data``, ``b``: its values) and read the answer."""
        sol = self.solver.solve()
        status = str(sol.status)
        xs = sol.x
        x = np.array(xs)
        # a NaN or inf anywhere makes the sum non-finite (so does an overflow: refused too)
        ok = status in ("Solved", "AlmostSolved") and math.isfinite(sum(xs)) and (
            not check or self._met(data, b, x, A))
        return _Solution(ok, x, sol, status.lower(), self, data)

    def _met(self, data, b, x, A=None) -> bool:
        """Whether A x + s = b with s in the cones, within _TOL (the answer is trusted)."""
        s = self._slack
        s[:-1] = b - (A @ x if A is not None else np.bincount(
            self.rows, weights=data * x[self.cols], minlength=self.shape[0]))
        return not bool(self._misses(s[None, :])[0])

    def _misses(self, S) -> np.ndarray:
        """Per row of S (the slacks b − A x, then a padded zero), whether they leave the cones.

        The zero rows within 1e-6, the nonnegative ones and each second-order cone within
        _TOL (:meth:`_met` for one answer, :meth:`unmet` for several).
        """
        nz, nn = self._zero_end, self._nonneg_end  # the zero rows, then the nonnegative ones
        bad = np.zeros(len(S), dtype=bool)
        if nz:
            bad |= np.abs(S[:, :nz]).max(axis=1) > 1e-6
        if nn > nz:
            bad |= S[:, nz:nn].min(axis=1) < -_TOL
        if self.first.size:
            tails = S[:, self.tails]
            bad |= (np.sqrt((tails * tails).sum(axis=2)) - S[:, self.first]).max(axis=1) > _TOL
        return bad


class _BlockDual(NamedTuple):
    """One block of a joint program's answer, read as its own program's (:meth:`dual_groups`)."""

    A: np.ndarray
    z: np.ndarray
    extra: bool = True


class _JointProgram:
    """The capacity's programs on the mass under K loads as one: max t (or min t).

    Variables (f₁, …, f_K, t): block k is the single program on the mass (``prog``, a
    :class:`_Program` with ``extra="m"``) with its own forces f_k and the load t·w_k, the mass t
    shared. Its max t is the least of the K upper ends when the K intervals of held masses
    meet (then no other block limits t), in one Clarabel solve instead of K: 499 µs against
    653 µs for the six programs one after the other (interleaved, the benchmarks' tripod;
    ``benchmarks/README.md``). By LP duality the blocks' shares of the objective, β_k =
    A_k[:, t]·z_k, sum to 1 and vanish where a block does not bind. Kept per grasp signature
    with the single program; every value is passed per call and nothing equilibrates
    (:data:`_EQUILIBRATE`), so the answer does not depend on the grasps solved before.
    """

    def __init__(self, prog: _Program, K: int):
        import clarabel

        n, m = prog.base.n, prog.shape[0]
        ip, rows = prog.indptr, prog.rows
        self.prog, self.K, self.n, self.m = prog, K, n, m
        self._nf = int(ip[n])  # the single program's values in its force columns (CSC order)
        f_counts, t_rows = np.diff(ip[:n + 1]), rows[ip[n]:ip[n + 1]]
        # CSC: every block's force columns (rows shifted by k·m), then t's one column
        self.rows = np.concatenate([rows[:self._nf] + k * m for k in range(K)]
                                   + [t_rows + k * m for k in range(K)])
        self.indptr = np.concatenate(
            [[0], np.cumsum(np.concatenate([np.tile(f_counts, K), [K * len(t_rows)]]))])
        self.shape = (K * m, K * n + 1)
        self._load_in_t = prog.load_pos - ip[n]  # the load's places in one block's t column
        self.cones = list(prog.cones) * K
        N = self.shape[1]
        self._q = {"max": np.zeros(N), "min": np.zeros(N)}
        self._q["max"][-1], self._q["min"][-1] = -1.0, 1.0
        self._P = np.zeros(0)
        self.solver, self._q_last = None, None
        s = clarabel.DefaultSettings()
        s.verbose = False
        s.presolve_enable = False  # every row kept: later solves only change values
        s.iterative_refinement_enable = False
        s.equilibrate_enable = _EQUILIBRATE["m"]  # False: a data update answers bit for bit
        self._settings = s

    def values(self, base, W) -> np.ndarray:
        """A's values (CSC order): every block's force columns, then t's (the loads ``W``)."""
        T = np.tile(base[self._nf:], (self.K, 1))
        T[:, self._load_in_t] = W
        return np.concatenate([np.tile(base[:self._nf], self.K), T.ravel()])

    def run(self, base, b, W, objective: str):
        """Solve with the single program's ``base`` values and ``b``, loads ``W`` (K, 6).

        Returns (t, β (K,), z), or None if the solver did not solve it (infeasible: no mass
        held under every load) or its answer misses a block's program (checked as
        :meth:`_Program.unmet`).
        """
        import scipy.sparse as sp

        q = self._q[objective]
        if self.solver is None:
            import clarabel

            N = self.shape[1]
            P = sp.csc_matrix((self._P, np.zeros(0, dtype=np.int64),
                               np.zeros(N + 1, dtype=np.int64)), shape=(N, N))
            A = sp.csc_matrix((self.values(base, W), self.rows, self.indptr), shape=self.shape)
            self.solver = clarabel.DefaultSolver(P, q, A, np.tile(b, self.K), self.cones,
                                                 self._settings)
        else:
            # As lists: Clarabel reads a list of floats 4× faster than an array of them (14
            # against 56 µs for A's 1182 values); the same values, in the order of values().
            T = np.tile(base[self._nf:], (self.K, 1))
            T[:, self._load_in_t] = W
            data, bj = base[:self._nf].tolist() * self.K + T.ravel().tolist(), b.tolist() * self.K
            if q is self._q_last:
                self.solver.update(A=data, b=bj)
            else:
                self.solver.update(q=q, A=data, b=bj)
        self._q_last = q
        sol = self.solver.solve()
        if str(sol.status) not in ("Solved", "AlmostSolved"):
            return None
        x = np.array(sol.x)
        if not math.isfinite(float(x.sum())):
            return None
        n, K = self.n, self.K
        X = np.empty((K, n + 1))
        X[:, :n] = x[:-1].reshape(K, n)
        X[:, n] = x[-1]
        if self.prog.unmet(X, W, base, b).any():
            return None
        z = np.array(sol.z)
        C = np.tile(self.prog.dense_of(base)[:, n], (K, 1))
        C[:, :6] = W
        beta = (C * z.reshape(K, self.m)).sum(axis=1)
        return float(x[-1]), beta, z

    def block(self, k: int, base, w, z) -> _BlockDual:
        """Block k's A (its own program's, the load ``w``) and duals."""
        A = self.prog.dense_of(base).copy()
        A[:6, self.n] = w
        return _BlockDual(A, z[k * self.m:(k + 1) * self.m])


# ---------------------------------------------------------------------- internals
def _on(c) -> str:
    return f" ({c.finger})" if c.finger else ""


def _nonnegative(v, name: str, unit: str) -> float:
    x = as_float(v, name, unit, expect="a finite number >= 0")
    if not 0.0 <= x <= MAX_EFFORT:
        raise InvalidInputError(f"{name} must be in [0, {MAX_EFFORT:g}] [{unit}], got {v!r}")
    return x


def _budget(hand_exo, human_budget) -> float | None:
    """The human's torque budget [N·m] of a grasp with ``hand_exo`` (not None); None: unbounded."""
    if isinstance(human_budget, _Default):
        return 0.0 if isinstance(hand_exo, HandExo) else HUMAN_BUDGET
    if human_budget is None:
        return None
    return _nonnegative(human_budget, "human_budget", "N·m")


def _gravity(g, name: str) -> np.ndarray:
    """Gravity [m/s²] with |g| in GRAVITY_RANGE (a unit direction is refused, naming why)."""
    v = as_vector(g, 3, name, "m/s²")
    norm = float(np.linalg.norm(v)) if float(np.max(np.abs(v))) < 1e150 else math.inf
    lo, hi = GRAVITY_RANGE
    if abs(norm - 1.0) <= 1e-9:  # the old convention's unit direction: refused by name
        raise InvalidInputError(
            f"{name} looks like a unit direction (|{name}| = 1): it is gravity's acceleration "
            f"[m/s²] now, |{name}| in [{lo:g}, {hi:g}] (9.81 on Earth): scale it by 9.81")
    if not lo <= norm <= hi:
        raise InvalidInputError(
            f"{name} must be gravity's acceleration [m/s²] with |{name}| in [{lo:g}, {hi:g}] "
            f"(9.81 on Earth; a direction is no longer accepted: scale it by 9.81), got "
            f"|{name}| = {norm:.6g}")
    return v


def _rotation(T_hand_object) -> np.ndarray:
    if T_hand_object is None:
        return np.eye(3)
    try:
        T = rigid_transform(T_hand_object, "T_hand_object")
    except InvalidInputError as exc:
        raise InvalidInputError(
            f"T_hand_object must be a finite 4x4 rigid transform: {exc}") from exc
    return T[:3, :3].copy()


def passive_torques(finger, q: np.ndarray) -> np.ndarray:
    """Torques that hold a finger's passive stiffness at posture ``q`` [N·m].

    K (q − q_rest) with K = :data:`PASSIVE_STIFFNESS` and q_rest = :data:`REST_POSTURE` for
    every flexion joint, 0 for the ab/ad joints.
    """
    rest = np.array([0.0 if n.endswith("_abad") else REST_POSTURE for n in finger.joint_names])
    return PASSIVE_STIFFNESS * (np.asarray(q, dtype=float) - rest)
