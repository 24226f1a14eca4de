"""The planner over an object set: which grasp types find plans, and what the best one holds.

:func:`plan_sweep` runs :func:`~exohand.grasp.plan_grasps` with the object's pose searched for
every object × grasp type × hand (bare, or wearing the exoskeleton), one job each, on an
executor (a process pool on the machine's cores by default, or any
:class:`concurrent.futures.Executor`; a Dask client's ``get_executor()`` has that interface,
not tested here), and reports per job the plans kept,
the best plan's capacity, the rejections by cause and the wall time, and (``agreement=True``)
whether MuJoCo agrees with the best plan's claimed capacity
(:func:`~exohand.grasp.physics.capacity_agreement`). :func:`sweep_objects` is
the set the grasp-planner issue measures (the shipped objects and spheres, cylinders and
boxes of 20, 50 and 80 mm); :func:`markdown` its tables. ``exohand grasp-sweep`` runs it and
writes the docs page's block (``docs/grasp_sweep.md``).

Cost: a job takes ≈ 0.3-2 s per candidate (``samples`` of them; meshes the slowest), and the
physics check of its best plan ≈ 0.1-3 s more (18 trials of at most 2 s simulated; a trial
stops once the object is lost); memory is one planner per worker (≈ 0.2 GB resident).
"""

from __future__ import annotations

import concurrent.futures
import math
import os
import time
from collections.abc import Callable, Iterable, Mapping
from typing import Any, NamedTuple

from .._validate import as_bool, as_float, as_seed, bounded_int, check_name, instance
from ..errors import InvalidInputError
from .contacts import MAX_MU
from .forces import MAX_MASS
from .objects import GraspObject
from .planner import MAX_SAMPLES

__all__ = ["HANDS", "SIZES", "CellAgreement", "SweepCell", "check_plan", "markdown",
           "plan_sweep", "sweep_objects"]

SIZES = (0.020, 0.050, 0.080)  # [m] the primitives' diameter (cylinders twice as long)
HANDS = ("exo", "bare")  # the hand wearing the exoskeleton (full mode), the bare hand
PRIMITIVE_MASS = 0.05  # [kg] each primitive's own mass (the sweep's mass is what must hold)


class CellAgreement(NamedTuple):
    """MuJoCo's check of a job's best plan: :func:`~exohand.grasp.physics.capacity_agreement`.

    Attributes
    ----------
    holds_below : bool
        All six disturbance trials held at 0.9 × the claimed capacity.
    drops_above : bool
        At least one failed at 1.5 ×.
    holds_at_double : bool
        All six held at 2 × (the claim is conservative).
    failed_below : tuple of str
        The trials that failed at 0.9 × (``"+x"`` … ``"-z"``).
    untouched : int
        The plan's contacts with no force after the 0.9 × check's closing (a planned contact
        the closing did not make: :attr:`~exohand.grasp.physics.GraspCheck.closed_gaps`).
    note : str
        Empty when checked; else why the plan was not checked (a claim of 0 or inf, or 2 × it
        beyond the masses the check simulates); the flags are then False.
    seconds : float
        Wall time of the check [s].
    """

    holds_below: bool
    drops_above: bool
    holds_at_double: bool
    failed_below: tuple[str, ...]
    untouched: int
    note: str
    seconds: float

    @property
    def agrees(self) -> bool:
        """Holds below and drops above."""
        return self.holds_below and self.drops_above

    @property
    def verdict(self) -> str:
        """The verdict in words.

        "agrees", "drops at 0.9× (the trials)" or "holds at 1.5×", with ", holds at 2×" where
        it does; "not checked".
        """
        if self.note:
            return "not checked"
        if not self.holds_below:
            text = "drops at 0.9× (" + ", ".join(self.failed_below) + ")"
            if not self.drops_above:
                text += ", holds at 1.5×"
        else:
            text = "agrees" if self.drops_above else "holds at 1.5×"
        return text + (", holds at 2×" if self.holds_at_double else "")


class SweepCell(NamedTuple):
    """One job of a sweep: one object, one grasp type, one hand.

    Attributes
    ----------
    kept : int
        Plans kept (at most the planner's ``keep``).
    capacity : float
        The best plan's capacity [kg] (0 when none is kept; inf when nothing bounds it, which
        the sweep's hands, with the exo's limits or the human's budget, do not give).
    rejected : dict of str to int
        The planner's rejections by cause.
    seconds : float
        Wall time of the job's planning [s].
    agreement : CellAgreement or None
        The physics check of the best plan (None: no plan kept, or not asked for).
    """

    kept: int
    capacity: float
    rejected: dict
    seconds: float
    agreement: CellAgreement | None = None


def sweep_objects() -> dict[str, GraspObject]:
    """The grasp-planner issue's set: the shipped objects, then primitives of :data:`SIZES`."""
    from .. import grasp
    from ..models.objects import OBJECTS
    from .objects import load

    out = {name: load(name) for name in OBJECTS}
    for s in SIZES:
        mm = round(1e3 * s)
        out[f"sphere_{mm}mm"] = grasp.Sphere(0.5 * s, mass=PRIMITIVE_MASS)
        out[f"cylinder_{mm}mm"] = grasp.Cylinder(0.5 * s, 2.0 * s, mass=PRIMITIVE_MASS)
        out[f"box_{mm}mm"] = grasp.Box((s, s, s), mass=PRIMITIVE_MASS)
    return out


def plan_sweep(objects: Mapping[str, GraspObject] | None = None, *, hand=None,
               grasps: Iterable[str] | None = None, hands: Iterable[str] = HANDS,
               mass: float = 0.03, mu: float = 0.8, samples: int = 8, seed: int = 0,
               executor: concurrent.futures.Executor | None = None,
               progress: Callable[[int, int], None] | None = None,
               agreement: bool = False) -> dict[tuple[str, str, str], SweepCell]:
    """Plan every object with every grasp type, on the bare hand and through the exo.

    Parameters
    ----------
    objects : dict of str to GraspObject, optional
        Name → object (default :func:`sweep_objects`).
    hand : Hand, optional
        The hand (default ``Hand.default()``); the exo is ``HandExo.maestro(hand, "full")``.
    grasps : iterable of str, optional
        Grasp types of :data:`~exohand.grasp.types.GRASP_TYPES` (default: every one).
    hands : iterable of str
        ``"exo"`` and/or ``"bare"``.
    mass : float
        The mass every kept plan must hold [kg].
    mu : float
        Friction coefficient of every contact [-].
    samples : int
        Candidates per job (the planner's ``samples``).
    seed : int
        The planner's seed, the same for every job.
    executor : concurrent.futures.Executor, optional
        Where the jobs run (default: a process pool on every core, shut down at the end).
    progress : callable, optional
        Called with (jobs done, jobs in all) as each job ends.
    agreement : bool
        Also check each job's best plan in MuJoCo
        (:func:`~exohand.grasp.physics.capacity_agreement`, with the job's hand and exo):
        :attr:`SweepCell.agreement`.

    Returns
    -------
    dict of (object, grasp, hand) to SweepCell
        In the order object × grasp × hand of the arguments.
    """
    from ..hand.hand import Hand
    from .types import GRASP_TYPES

    if objects is not None and not isinstance(objects, Mapping):
        raise InvalidInputError(f"objects must be a dict of name to grasp object, got "
                                f"{type(objects).__name__}")
    objects = sweep_objects() if objects is None else dict(objects)
    if not objects:
        raise InvalidInputError("objects must name at least one object")
    for name, obj in objects.items():
        if not isinstance(name, str):
            raise InvalidInputError(f"objects must be keyed by name (str), got {name!r}")
        instance(obj, GraspObject, f"objects[{name!r}]", "an exohand.grasp object")
    hand = Hand.default() if hand is None else instance(hand, Hand, "hand", "an exohand.Hand")
    for label, names in (("grasps", grasps), ("hands", hands)):
        if isinstance(names, str) or (names is not None and not isinstance(names, Iterable)):
            raise InvalidInputError(f"{label} must be a tuple of names, got {names!r}")
    grasps = tuple(GRASP_TYPES) if grasps is None else tuple(grasps)
    hands = tuple(hands)
    if not grasps or not hands:
        raise InvalidInputError("grasps and hands must each name at least one")
    for g in grasps:
        check_name(g, GRASP_TYPES, "grasp type")
    for h in hands:
        check_name(h, HANDS, "hand")
    if len(set(grasps)) < len(grasps) or len(set(hands)) < len(hands):
        raise InvalidInputError(f"grasps and hands must not repeat a name, got {grasps}, "
                                f"{hands}")
    if executor is not None and not isinstance(executor, concurrent.futures.Executor):
        raise InvalidInputError(f"executor must be a concurrent.futures.Executor (a process "
                                f"pool, a Dask client's get_executor()) or None, got "
                                f"{type(executor).__name__}")
    mass = as_float(mass, "mass", "kg", lo=0.0, hi=MAX_MASS)
    mu = as_float(mu, "mu", lo=0.0, hi=MAX_MU)
    samples = bounded_int(samples, "samples", lo=1, hi=MAX_SAMPLES,
                          cost="each candidate ≈ 0.3-2 s, per job")
    seed = as_seed(seed)
    agreement = as_bool(agreement, "agreement")
    if agreement and hand.urdf_text is None:  # (before any planning, not in a worker after it)
        raise InvalidInputError("agreement=True needs a hand with a URDF (hand.urdf_text: what "
                                "MuJoCo's check loads); this one was built from a Pinocchio "
                                "model (Hand.from_model)")
    jobs = [(name, obj, g, h, hand, mass, mu, samples, seed, agreement)
            for name, obj in objects.items() for g in grasps for h in hands]
    own = executor is None
    if own:
        executor = concurrent.futures.ProcessPoolExecutor(max_workers=os.cpu_count() or 1)
    out: dict[tuple[str, str, str], SweepCell] = {}
    futures = {}
    try:
        futures = {executor.submit(_job, *job): (job[0], job[2], job[3]) for job in jobs}
        for done, future in enumerate(concurrent.futures.as_completed(futures), start=1):
            out[futures[future]] = future.result()  # a job's error ends the sweep, raised
            if progress is not None:
                progress(done, len(jobs))
    finally:
        for future in futures:  # (a given executor's pending jobs too, when one failed)
            future.cancel()
        if own:
            executor.shutdown(cancel_futures=True)
    return {(n, g, h): out[n, g, h] for n in objects for g in grasps for h in hands}


# A worker's hand and exo, kept across its jobs: each job's hand arrives as a new copy (pickled),
# and the planner keeps a grasp type's preshape library per hand and exo object
# (:func:`exohand.grasp.search.preshapes`), which then serves every object of the sweep.
_WORKER: dict = {}


def _worker_hand(hand):
    """The worker's first copy of a hand with the same URDF (``hand`` itself if it has none)."""
    if hand.urdf_text is None:  # (a Hand.from_model hand: nothing to key it on)
        return hand
    return _WORKER.setdefault(("hand", hand.side, hand.finger_names, hand.urdf_text), hand)


def _job(name, obj, kind, which, hand, mass, mu, samples, seed, agreement) -> SweepCell:
    from ..exo.hand_exo import HandExo
    from .planner import plan_grasps

    hand = _worker_hand(hand)
    hx = None
    if which == "exo":
        key = ("exo", id(hand))
        if key not in _WORKER:
            _WORKER[key] = HandExo.maestro(hand, mode="full")
        hx = _WORKER[key]
    t0 = time.perf_counter()
    plans = plan_grasps(hand, obj, grasp=kind, hand_exo=hx, mass=mass, mu=mu,
                        samples=samples, seed=seed)
    best = float(plans[0].capacity.mass) if plans else 0.0
    seconds = time.perf_counter() - t0
    check = check_plan(plans[0], obj, hand=hand, hand_exo=hx) if agreement and plans else None
    return SweepCell(len(plans), best, dict(plans.rejected), seconds, check)


def check_plan(plan, obj: GraspObject, *, hand, hand_exo=None) -> CellAgreement:
    """MuJoCo's check of one plan's claimed capacity, or why it is not checked.

    :func:`~exohand.grasp.physics.capacity_agreement` (six 2 s disturbance trials at 0.9×,
    1.5× and 2× the claim), summed up; a claim of 0 or inf, or one whose double is beyond the
    check's :data:`~exohand.grasp.physics.MAX_CHECK_MASS`, is not simulated (``note`` says
    why). Wall time ≈ 0.1-3 s.

    Parameters
    ----------
    plan : GraspPlan
        A plan of :func:`~exohand.grasp.plan_grasps`, with its capacity.
    obj : GraspObject
        The object it grasps (any mass: the masses checked are the claim's multiples).
    hand : Hand
        The hand it is for, with a URDF.
    hand_exo : HandExo, optional
        The exo it was planned through (its limits bound the recomputed forces).

    Returns
    -------
    CellAgreement
    """
    from .physics import FACTORS, MAX_CHECK_MASS, capacity_agreement

    hx = hand_exo

    claim = float(plan.capacity.mass)
    t0 = time.perf_counter()
    why = ("the claim is 0 (the plan holds no mass under every disturbance)" if claim <= 0.0
           else "the claim is infinite (nothing bounds it)" if not math.isfinite(claim)
           else f"{FACTORS[-1]:g} × the claim is beyond the check's {MAX_CHECK_MASS:g} kg"
           if FACTORS[-1] * claim > MAX_CHECK_MASS else "")
    if why:
        return CellAgreement(False, False, False, (), 0, f"not checked: {why}", 0.0)
    a = capacity_agreement(plan, obj, hand=hand, hand_exo=hx)
    below = a.checks[FACTORS[0]]
    return CellAgreement(a.holds_below, a.drops_above, a.holds_at_double, below.failed,
                         int((below.closed_forces <= 0.0).sum()), "",
                         time.perf_counter() - t0)


def to_json(sweep: Mapping[tuple[str, str, str], SweepCell], settings: Mapping[str, Any]
            ) -> dict:
    """The sweep as JSON-ready data: its settings and one row per job."""
    return {"settings": dict(settings),
            "rows": [{"object": n, "grasp": g, "hand": h, "kept": c.kept,
                      # JSON has no inf: an unbounded capacity is written as null
                      "capacity_kg": None if math.isinf(c.capacity) else c.capacity,
                      "rejected": c.rejected,
                      "seconds": c.seconds,
                      "agreement": None if c.agreement is None else {
                          **c.agreement._asdict(),
                          "failed_below": list(c.agreement.failed_below)}}
                     for (n, g, h), c in sweep.items()]}


def from_json(data: Mapping[str, Any]) -> tuple[dict, dict]:
    """(sweep, settings) from :func:`to_json`'s data (a ``grasp_sweep.json``)."""
    try:
        rows = {(r["object"], r["grasp"], r["hand"]):
                SweepCell(int(r["kept"]), math.inf if r["capacity_kg"] is None
                          else float(r["capacity_kg"]), dict(r["rejected"]),
                          float(r["seconds"]), _agreement_from(r.get("agreement")))
                for r in data["rows"]}
        return rows, dict(data["settings"])
    except (KeyError, TypeError, ValueError) as exc:
        raise InvalidInputError(f"not a grasp sweep's results: {exc!r}") from exc


def _agreement_from(a) -> CellAgreement | None:
    """A :class:`CellAgreement` from its JSON form (None stays None)."""
    if a is None:
        return None
    return CellAgreement(bool(a["holds_below"]), bool(a["drops_above"]),
                         bool(a["holds_at_double"]), tuple(a["failed_below"]),
                         int(a["untouched"]), str(a["note"]), float(a["seconds"]))


def _agreement_text(c: SweepCell) -> str:
    """A cell of the agreement table (a plan held at 2× its claim in bold: flagged)."""
    if c.agreement is None:
        return "–"
    return c.agreement.verdict.replace(", holds at 2×", ", **holds at 2×**")


def markdown(sweep: Mapping[tuple[str, str, str], SweepCell], settings: Mapping[str, Any]
             ) -> str:
    """The docs page's block: per hand, objects × grasp types (plans kept, best capacity).

    Deterministic in the sweep's answers (no wall times): the block CI compares.
    """
    objects = list(dict.fromkeys(k[0] for k in sweep))
    grasps = list(dict.fromkeys(k[1] for k in sweep))
    hands = list(dict.fromkeys(k[2] for k in sweep))
    mass_g = 1e3 * float(settings["mass"])
    lines = [f"{settings['samples']} candidates per object and grasp type, seed "
             f"{settings['seed']}, μ = {settings['mu']:g}, every kept plan holding "
             f"{mass_g:g} g. A cell: plans kept (at most 3) and the best one's capacity.", ""]
    for h in hands:
        title = ("Through the exoskeleton (full mode)" if h == "exo" else "The bare hand "
                 "(the human's joint torque budget)")
        lines += [f"**{title}**", "", "| object | " + " | ".join(grasps) + " |",
                  "|---|" + "---|" * len(grasps)]
        two = one = 0
        for n in objects:
            cells = [sweep[n, g, h] for g in grasps]
            lines.append(f"| {n} | " + " | ".join(
                f"{c.kept} ({1e3 * c.capacity:.0f} g)" if c.kept else "0" for c in cells)
                + " |")
            types = sum(c.kept > 0 for c in cells)
            two += types >= 2
            one += types >= 1
        lines += ["", f"Objects with plans for two types or more: {two} of {len(objects)} "
                      f"({100.0 * two / len(objects):.0f} %); for one or more: {one}.", ""]
    for h in hands:
        given = [sweep[n, g, h].agreement for n in objects for g in grasps]
        checked = [a for a in given if a is not None and not a.note]
        unchecked = sum(a is not None and bool(a.note) for a in given)
        if not checked and not unchecked:
            continue
        title = "through the exoskeleton" if h == "exo" else "on the bare hand"
        lines += [f"**MuJoCo's check of each cell's best plan, {title}** (six 2 s disturbance "
                  "trials at 0.9×, 1.5× and 2× its capacity: it agrees when it holds at 0.9× "
                  "and drops at 1.5×; the trials that fail at 0.9× named)", "",
                  "| object | " + " | ".join(grasps) + " |", "|---|" + "---|" * len(grasps)]
        for n in objects:
            lines.append(f"| {n} | " + " | ".join(_agreement_text(sweep[n, g, h])
                                                  for g in grasps) + " |")
        agree = sum(a.agrees for a in checked)
        share = f" ({100.0 * agree / len(checked):.0f} %)" if checked else ""
        lines += ["", f"Best plans MuJoCo agrees with: {agree} of {len(checked)}{share}; "
                      "held at 0.9×: "
                      f"{sum(a.holds_below for a in checked)}; dropped at 1.5×: "
                      f"{sum(a.drops_above for a in checked)}; held at 2×: "
                      f"{sum(a.holds_at_double for a in checked)}; with a planned contact "
                      f"the closing did not make: {sum(a.untouched > 0 for a in checked)}"
                      + (f"; not checked (a claim of 0, inf or beyond the check's masses): "
                         f"{unchecked}" if unchecked else "") + ".", ""]
    return "\n".join(lines)
