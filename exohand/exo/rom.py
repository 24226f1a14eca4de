"""Range-of-motion coverage of an exo module, and fitting its geometry to a finger.

ROM coverage is the fraction of a grid of finger configurations inside the joint limits where
the exo inverse exists (every loop closes, the slider stays on its rail) with every
transmission angle in [30°, 150°]. It works on any :class:`~exohand.exo.ExoModule` (index,
middle, thumb); a joint the module holds (the thumb's brace) sits at its held value.

The shipped default geometries are reproducible: :data:`FIT_SETTINGS` records, per finger,
the start and the settings that :func:`fit_geometry` was given, and :func:`regenerate` reruns
that fit (``tests/test_rom.py`` checks the result equals the shipped geometry).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import fields, replace
from typing import Any, NamedTuple

import numpy as np

from .._validate import as_array, as_int, as_seed, instance, nonnegative
from ..errors import AssemblyError, InvalidInputError
from ..hand.finger import Finger
from .drive_specs import reach
from .modules import (
    START_GEOMETRY,
    THUMB_START_GEOMETRY,
    ExoGeometry,
    ExoModule,
    FingerExo,
    ThumbExo,
    ThumbExoGeometry,
)

__all__ = ["FIT_SETTINGS", "ROMReport", "default_grid", "exo_range", "finger_grid",
           "fit_geometry", "module_for", "regenerate", "rom_coverage", "rounded"]

MU_MIN, MU_MAX = math.radians(30.0), math.radians(150.0)

# How each shipped geometry was made (exohand.exo.INDEX_GEOMETRY, ...): fit_geometry(finger of
# the default hand, **settings) then rounded(). `exohand exo fit --finger NAME` uses them.
FIT_SETTINGS: dict[str, dict[str, Any]] = {
    "index": {"start": START_GEOMETRY, "candidates": 400, "rounds": 5, "seed": 4,
              "gain_weight": 0.1},
    "middle": {"start": START_GEOMETRY, "candidates": 400, "rounds": 5, "seed": 2,
               "gain_weight": 0.1},
    "thumb": {"start": THUMB_START_GEOMETRY, "candidates": 300, "rounds": 4, "seed": 1,
              "gain_weight": 0.1},
}


class ROMReport(NamedTuple):
    """Result of :func:`rom_coverage`.

    Attributes
    ----------
    coverage : float
        Fraction of grid configurations that are covered.
    covered : ndarray of bool, shape (N,)
        Per configuration.
    grid : ndarray, shape (N, n)
        Finger configurations [rad].
    reasons : dict of str to int
        Count of configurations failing each criterion (a configuration may fail several).
    condition : ndarray, shape (N,)
        Condition number of the interaction Jacobian where the inverse exists (NaN elsewhere).
    """

    coverage: float
    covered: np.ndarray
    grid: np.ndarray
    reasons: dict[str, int]
    condition: np.ndarray


# Configurations of one grid, checked before any array is made (issue 19): rom_coverage takes
# ≈ 7 µs and ≈ 0.8 kB a configuration here, so the bound is ≈ 1.5 s and ≈ 160 MB (the default
# grid has 10 920). A fit evaluates candidates × rounds coarse grids: ≈ 2 ms each.
MAX_GRID = 200_000
MAX_FIT_CANDIDATES = 100_000


def finger_grid(finger: Finger, shape: tuple[int, ...] = (7, 13, 12, 10), *,
                held: dict[int, float] | None = None) -> np.ndarray:
    """A regular grid over the finger's joint limits, (prod(shape), n) [rad].

    ``held`` joints (index → value) take that value only (their count in ``shape`` must be 1).
    """
    instance(finger, Finger, "finger", "an exohand.Finger")
    held = held or {}
    if (not isinstance(shape, (tuple, list)) or len(shape) != finger.nq
            or not all(isinstance(n, int) and not isinstance(n, bool) for n in shape)
            or min(shape) < 1):
        raise InvalidInputError(f"shape must be {finger.nq} positive counts, got {shape}")
    total = math.prod(shape)
    if total > MAX_GRID:
        raise InvalidInputError(
            f"shape {tuple(shape)} has {total} configurations; at most {MAX_GRID} (≈ 1.5 s and "
            "160 MB for the coverage at the bound)")
    axes = []
    for i, (lo, hi, n) in enumerate(zip(finger.lower, finger.upper, shape, strict=True)):
        if i in held:
            if n != 1:
                raise InvalidInputError(
                    f"joint {finger.joint_names[i]} is held: its grid count must be 1, got {n}")
            axes.append(np.array([held[i]]))
        else:
            axes.append(np.linspace(lo, hi, n))
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, finger.nq)


def default_grid(module: ExoModule, *, fine: bool = True) -> np.ndarray:
    """The ROM grid of a module: 10 920 finger or 9 216 thumb configurations (coarse: ~800)."""
    finger = module.finger
    held = {finger.joint_names.index(k): v for k, v in module.held.items()}
    if finger.nq == 4:
        shape = (7, 13, 12, 10) if fine else (3, 7, 8, 5)
    else:
        shape = (12, 8, 1, 8, 12) if fine else (5, 4, 1, 5, 8)
    return finger_grid(finger, shape, held=held)


def rom_coverage(exo: ExoModule, grid: np.ndarray | None = None) -> ROMReport:
    """ROM coverage of ``exo`` over ``grid`` (default :func:`default_grid`).

    Vectorised through :meth:`~exohand.exo.ExoModule.scan`: about 1 µs per configuration.
    """
    grid = default_grid(exo) if grid is None else as_array(grid, "grid", "rad", ndim=2)
    if grid.shape[0] > MAX_GRID:
        raise InvalidInputError(f"grid has {grid.shape[0]} configurations; at most {MAX_GRID} "
                                "(≈ 1.5 s and 160 MB at the bound)")
    scan = exo.scan(grid)
    closed = scan.failed == ""
    reasons: dict[str, int] = {}
    for loop in exo.loops:
        count = int(np.sum(scan.failed == loop))
        if count:
            reasons[f"{loop} loop cannot close"] = count
    with np.errstate(invalid="ignore"):
        mu_ok = (scan.transmission >= MU_MIN) & (scan.transmission <= MU_MAX)
        lo, hi = exo.geometry.slide_range
        slide_ok = (scan.slide >= lo) & (scan.slide <= hi)
    for j, loop in enumerate(exo.loops):
        count = int(np.sum(closed & ~mu_ok[:, j]))
        if count:
            reasons[f"{loop} transmission"] = count
    count = int(np.sum(closed & ~slide_ok))
    if count:
        reasons["slide off rail"] = count
    covered = closed & mu_ok.all(axis=1) & slide_ok
    cond = np.full(grid.shape[0], np.nan)
    if covered.any():
        cond[covered] = exo.condition(scan.qe[covered])
    return ROMReport(float(covered.mean()), covered, grid, reasons, cond)


def exo_range(module) -> dict[str, tuple[float, float]]:
    """Range [rad] of each exo joint over the module's covered ROM (:func:`default_grid`).

    For a module in the as-built mode (:class:`~exohand.exo.BuiltFingerExo`), the ranges of
    its actuated joints in the full module.
    """
    full = getattr(module, "reduced", None)
    full = module if full is None else full.full
    report = rom_coverage(full)
    if not report.covered.any():
        raise InvalidInputError(f"the module of '{full.name}' covers none of its ROM")
    qe = full.exo_angles(report.grid[report.covered])
    ranges = {name: (float(qe[:, i].min()), float(qe[:, i].max()))
              for i, name in enumerate(full.joint_names)}
    return {name: ranges[name] for name in module.joint_names}


def module_for(finger: Finger, geometry, *, brace: float = 0.0) -> ExoModule:
    """The module of ``geometry``'s kind on ``finger`` (:class:`FingerExo` or :class:`ThumbExo`)."""
    if isinstance(geometry, ThumbExoGeometry):
        return ThumbExo(finger, geometry, brace=brace)
    if isinstance(geometry, ExoGeometry):
        return FingerExo(finger, geometry)
    raise InvalidInputError(
        f"geometry must be an ExoGeometry or ThumbExoGeometry, got {geometry!r}")


def fit_geometry(finger: Finger, *, start=None, candidates: int = 400, seed: int = 0,
                 grid_shape: tuple[int, ...] | None = None, gain_weight: float = 0.0,
                 brace: float = 0.0, rounds: int = 2,
                 progress: Callable[[int, int], None] | None = None):
    """Fit a module's dimensions to a finger by a seeded random search on ROM coverage.

    Perturbs every length of ``start`` by up to ±30 % and every attachment angle by up to
    ±24°, keeps the best score on a coarse grid, then repeats around the best with half the
    spread, ``rounds`` times in all. Deterministic for a given seed; a candidate costs about
    2 µs per grid point (the vectorised :func:`rom_coverage`).

    Parameters
    ----------
    finger : Finger
        The finger (4 joints) or the thumb (5 joints) to fit.
    start : ExoGeometry or ThumbExoGeometry, optional
        Starting dimensions (default: :data:`~exohand.exo.START_GEOMETRY` for a finger,
        :data:`~exohand.exo.THUMB_START_GEOMETRY` for the thumb).
    candidates : int
        Number of candidates per round.
    seed : int
        Random seed.
    grid_shape : tuple of int, optional
        Grid for the search (default: the coarse :func:`default_grid`; coverage is re-measured
        on the fine grid by the caller).
    gain_weight : float
        Trade-off against the exo's angle gain: the score is coverage − gain_weight × the
        median over the covered grid of max_i |∂θ_f,i/∂θ_exo,i| − the exo travel over the
        covered ROM that the motors cannot reach at zero torque (relative to their reach,
        :func:`exohand.exo.drives.reach`). A gain near 1 keeps exo angle errors (sensor offsets,
        backlash, spring deflection) from being amplified at the finger, but makes the exo
        joints travel farther; 0 fits coverage and reach alone.
    brace : float
        Thumb only: the braced MCP ab/ad angle [rad].
    rounds : int
        Rounds of search, each around the best so far with half the previous spread.
    progress : callable, optional
        Called with (candidates done, total) after each candidate.

    Returns
    -------
    ExoGeometry or ThumbExoGeometry
        The best geometry found.
    """
    if start is None:
        start = THUMB_START_GEOMETRY if finger.nq == 5 else START_GEOMETRY
    instance(finger, Finger, "finger", "an exohand.Finger")
    seed, candidates = as_seed(seed), as_int(candidates, "candidates", lo=1)
    rounds = as_int(rounds, "rounds", lo=1)
    if candidates * rounds > MAX_FIT_CANDIDATES:
        raise InvalidInputError(
            f"candidates × rounds = {candidates * rounds}; at most {MAX_FIT_CANDIDATES} (≈ 2 ms "
            "each on the coarse grid: ≈ 3 min at the bound)")
    gain_weight = nonnegative(gain_weight, "gain_weight")
    rng = np.random.default_rng(seed)
    probe = module_for(finger, start, brace=brace)
    if grid_shape is None:
        grid = default_grid(probe, fine=False)
    else:
        held = {finger.joint_names.index(k): v for k, v in probe.held.items()}
        grid = finger_grid(finger, grid_shape, held=held)
    best = start
    best_score = _score(finger, best, grid, gain_weight, brace)
    spread = 0.3
    done, total = 0, rounds * candidates
    for _ in range(rounds):
        centre = best
        for _ in range(candidates):
            cand = _perturb(centre, rng, spread)
            score = _score(finger, cand, grid, gain_weight, brace)
            if score > best_score:
                best, best_score = cand, score
            done += 1
            if progress is not None:
                progress(done, total)
        spread /= 2.0
    return best


def rounded(geometry):
    """``geometry`` with lengths rounded to 0.1 mm and angles to 0.1° (as shipped)."""
    changes = {}
    for f in fields(geometry):
        kind = f.metadata.get("fit")
        value = getattr(geometry, f.name)
        if kind == "length":
            changes[f.name] = (tuple(round(v, 4) for v in value) if isinstance(value, tuple)
                               else round(value, 4))
        elif kind == "angle":
            changes[f.name] = math.radians(round(math.degrees(value), 1))
    return replace(geometry, **changes)


def regenerate(name: str, finger: Finger, *, progress: Callable[[int, int], None] | None = None):
    """Rerun the fit that made the shipped geometry of ``name`` (index, middle, thumb), rounded."""
    if name not in FIT_SETTINGS:
        raise InvalidInputError(
            f"unknown module {name!r}; expected one of: {', '.join(FIT_SETTINGS)}")
    return rounded(fit_geometry(finger, **FIT_SETTINGS[name], progress=progress))


def _score(finger: Finger, geometry, grid: np.ndarray, gain_weight: float,
           brace: float) -> float:
    try:
        exo = module_for(finger, geometry, brace=brace)
        report = rom_coverage(exo, grid)
    except (AssemblyError, InvalidInputError):
        return -np.inf  # does not even assemble with the finger straight
    if gain_weight == 0.0 or not report.covered.any():
        return report.coverage

    qe = exo.exo_angles(report.grid[report.covered])
    J = exo.jacobian(qe)
    block = J[:, list(exo.driven), :]
    gain = np.max(np.abs(np.diagonal(block, axis1=1, axis2=2)), axis=1)
    # Exo travel the motors cannot cover at zero torque, relative to their reach.
    excess = sum(max(0.0, float(np.ptp(qe[:, i])) - r) / r
                 for i, r in enumerate(reach(exo).values()))
    return report.coverage - gain_weight * float(np.median(gain)) - excess


def _perturb(g, rng: np.random.Generator, spread: float):
    """Every length scaled by up to ±spread, every angle turned by up to ±spread·80°."""
    changes = {}
    for f in fields(g):
        kind = f.metadata.get("fit")
        value = getattr(g, f.name)
        if kind == "length":
            if isinstance(value, tuple):
                changes[f.name] = tuple(float(v * (1.0 + rng.uniform(-spread, spread)))
                                        for v in value)
            else:
                changes[f.name] = float(value * (1.0 + rng.uniform(-spread, spread)))
        elif kind == "angle":
            changes[f.name] = float(value + rng.uniform(-1.0, 1.0) * spread * math.radians(80.0))
    return replace(g, **changes)
