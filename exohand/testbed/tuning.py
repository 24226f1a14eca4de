"""Every tuned number of the controllers and tasks, chosen again by a script on held-out seeds.

Run ``python -m exohand.testbed.tuning NAME [--quick]`` (``NAME`` one of :data:`TUNINGS`, or
``all``): it tries each candidate on plant seeds ≥ 101 — never the reported seeds 1–10 — picks
one by the single criterion stated in its docstring, prints the table and writes it to
``docs/tuning/NAME.json``. The shipped constants are the committed files' choices
(``tests/test_tuning.py`` checks both). ``--quick`` runs the same code on one seed, two
candidates and short runs (a test runs it): its choice means nothing.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import dataclasses
import functools
import json
import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..control.controllers import ExoFeedbackBacklash, FingertipForce, LinearFingerFeedback
from ..control.nominal import nominal_models
from ..errors import InvalidInputError
from . import experiments as ex
from .plant import PEN_RADIUS
from .task import TestbedTask, testbed_tasks

__all__ = ["HELD_OUT", "TUNINGS", "choose", "main"]

HELD_OUT = (101, 102, 103, 104)  # plant seeds for every choice: never reported
OUT = Path(__file__).resolve().parents[2] / "docs" / "tuning"


_POOL: concurrent.futures.Executor | None = None  # set by main() for the full runs


def _map(fn: Callable, args: list[tuple], **kw) -> list[float]:
    """``[fn(*a, **kw) for a in args]``, on the process pool when there is one (seed order)."""
    if _POOL is None:
        return [fn(*a, **kw) for a in args]
    return list(_POOL.map(functools.partial(_star, fn, kw), args))


def _star(fn: Callable, kw: dict, a: tuple) -> float:
    return fn(*a, **kw)


def _task(name: str) -> TestbedTask:
    return next(t for t in testbed_tasks() if t.name == name)


def _tracking_rmse(task_name: str, signal: str, seed: int, T: float, controller) -> float:
    """%RMSE of the ``signal`` joints ("exo" or "finger") in a sines task; inf if it blew up."""
    task = _task(task_name)
    ref = ex._sines(task.reference)
    plant = ex._plant("mujoco", seed, gravity=task.gravity, **{signal: ref(0.0)})
    try:
        rec = ex._simulate(plant, controller, ref, T)
    except InvalidInputError:  # the loop blew up: the command overflowed
        return math.inf
    s = ex._scored(len(rec["t"]))
    value = ex.pct_rmse(rec[signal][s], rec["desired"][s])
    return value if math.isfinite(value) else math.inf


def _exo_rmse(seed: int, T: float, *, kp: float, ki: float, rho: float) -> float:
    """FB-BL exo-joint tracking %RMSE (the exo_joint_tracking task) with the given gains."""
    ctrl = ExoFeedbackBacklash(nominal_models(), ex.DT, kp=kp, ki=ki, rho=rho)
    return _tracking_rmse("exo_joint_tracking", "exo", seed, T, ctrl)


def pi_gains(seeds, T, quick):
    """PI gains (KP, KI) of the exo-joint loops.

    Criterion: the lowest mean FB-BL exo %RMSE among the pairs whose gains × 1.5 still track
    (%RMSE < 10) on every seed — a 3.5 dB gain margin.
    """
    grid = ([(0.3, 3.0), (0.45, 5.0)] if quick else
            [(kp, ki) for kp in (0.3, 0.45, 0.6, 0.8, 1.0) for ki in (3.0, 5.0, 7.5, 10.0, 15.0)])
    rows = []
    for kp, ki in grid:
        values = _map(_exo_rmse, [(s, T) for s in seeds], kp=kp, ki=ki, rho=50.0)
        margin = _map(_exo_rmse, [(s, T) for s in seeds], kp=1.5 * kp, ki=1.5 * ki, rho=50.0)
        rows.append({"kp": kp, "ki": ki, "exo_rmse_pct": values, "margin_rmse_pct": margin,
                     "eligible": all(m < 10.0 for m in margin),
                     "score": float(np.mean(values))})
    return rows, ("kp", "ki")


def _finger_rmse(seed: int, T: float, *, kp: float, ki: float) -> float:
    """Linear-map finger %RMSE (the finger_angle_tracking task) with these PI gains."""
    ctrl = LinearFingerFeedback(nominal_models(), ex.DT, kp=kp, ki=ki)
    return _tracking_rmse("finger_angle_tracking", "finger", seed, T, ctrl)


def linear_gains(seeds, T, quick):
    """PI gains (KP, KI) of the linear map's finger-sensor loop (Eq. 13).

    Its own gains, not the exo loops': through the linkage a finger joint moves 1.8–2.7× its
    exo joint (∂θ_f/∂θ_exo of the nominal module over the task's postures), so the exo loops'
    gains make this loop 2–2.7× stiffer, past the stability the exo loops keep.
    Criterion: the lowest mean finger %RMSE among the pairs whose gains × 1.5 stay stable on
    every seed (%RMSE < 30: the unstable loops tried on seed 101 measured 54–87 %).
    """
    grid = ([(0.05, 2.0), (0.1, 1.5)] if quick else
            [(kp, ki) for kp in (0.025, 0.05, 0.075, 0.1, 0.15)
             for ki in (0.5, 1.0, 2.0, 3.0, 5.0)])
    rows = []
    for kp, ki in grid:
        values = _map(_finger_rmse, [(s, T) for s in seeds], kp=kp, ki=ki)
        margin = _map(_finger_rmse, [(s, T) for s in seeds], kp=1.5 * kp, ki=1.5 * ki)
        rows.append({"kp": kp, "ki": ki, "finger_rmse_pct": values, "margin_rmse_pct": margin,
                     "eligible": all(m < 30.0 for m in margin),
                     "score": float(np.mean(values))})
    return rows, ("kp", "ki")


def rho(seeds, T, quick):
    """Smoothness ρ [s/rad] of the backlash inverse.

    Criterion: the lowest mean FB-BL exo %RMSE (with the shipped KP, KI).
    """
    from ..control.controllers import KI, KP

    rows = []
    for r in ((20.0, 50.0) if quick else (10.0, 20.0, 50.0, 100.0, 200.0)):
        values = _map(_exo_rmse, [(s, T) for s in seeds], kp=KP, ki=KI, rho=r)
        rows.append({"rho": r, "exo_rmse_pct": values, "eligible": True,
                     "score": float(np.mean(values))})
    return rows, ("rho",)


def _force_rmse(seed: int, T: float, gain: float) -> float:
    task = _task("fingertip_force")
    ref = ex._sines(task.reference)
    plant = ex._plant("mujoco", seed, finger=np.asarray(task.reference["contact"]),
                      force_sensor=True, gravity=task.gravity)
    ctrl = FingertipForce(nominal_models(), ex.DT, force_feedback=gain, dead_band=False)
    rec = ex._simulate(plant, ctrl, ref, T)
    s = ex._scored(len(rec["t"]))
    return float(np.mean(np.sqrt(np.mean((rec["force"][s] - rec["desired"][s]) ** 2, axis=0))))


def force_feedback(seeds, T, quick):
    """The force-sensor loop's integral gain [1/s] (the force task's ``feedback`` variants).

    Criterion: the smallest gain whose mean force RMSE is within 10 % of the best gain's
    (margin against the plant's spread).
    """
    rows = []
    for g in ((5.0, 10.0) if quick else (5.0, 10.0, 20.0, 40.0)):
        values = _map(_force_rmse, [(s, T, g) for s in seeds])
        rows.append({"gain": g, "force_rmse_n": values, "score": float(np.mean(values))})
    best = min(r["score"] for r in rows)
    for r in rows:  # eligible: within 10 % of the best; the smallest such gain wins
        r["eligible"] = r["score"] <= 1.1 * best
        r["score"] = r["gain"] if r["eligible"] else math.inf
    return rows, ("gain",)


def _slide_rmse(task: TestbedTask, variant: str, seed: int, T: float) -> float:
    return ex._fingertip_surface(task, variant, seed, "mujoco", T)[0][
        f"surface_slide_rmse_mm_{variant}"]


def surface_stiffness(seeds, T, quick):
    """Tangential stiffness K_t [N/m] of the surface task.

    Criterion: the lowest mean slide RMSE of the recommended variant (calibrated models +
    holding map + force-sensor loop).
    """
    base = _task("fingertip_surface")
    # --quick skips the variant's calibration and holding runs (its choice means nothing).
    variant = "impedance_feedback" if quick else "impedance_calibrated_holding_feedback"
    rows = []
    for k_t in ((100.0, 200.0) if quick else (50.0, 100.0, 200.0, 400.0)):
        ref = dict(base.reference, stiffness=[k_t, base.reference["stiffness"][1]])
        task = dataclasses.replace(base, reference=ref)
        values = _map(_slide_rmse, [(task, variant, s, T) for s in seeds])
        rows.append({"k_t": k_t, "slide_rmse_mm": values, "eligible": True,
                     "score": float(np.mean(values))})
    return rows, ("k_t",)


def surface_plate(seeds, T, quick):
    """Height of the surface task's plate face [m] (y in the finger base frame).

    Criterion: the face whose slide (pen on the face, x 45 → 30 mm) keeps the nominal IK's MCP
    and PIP farthest from their joint limits — the nominal model's geometry only, no plant run
    (so no seed either).
    """
    from ..control.controllers import FingertipPosition

    models = nominal_models()
    ctrl = FingertipPosition(models, ex.DT)
    lo, hi = models.finger.lower, models.finger.upper
    base = _task("fingertip_surface").reference
    x = np.linspace(base["surface_point"][0], base["surface_point"][0]
                    - base["slide_length"], 16)
    rows = []
    heights = (0.0545, 0.0565) if quick else tuple(np.round(np.arange(0.050, 0.0631, 0.0025),
                                                            4))
    for h in heights:
        y = h - PEN_RADIUS  # the pen centre when it touches the face
        q = np.array([ctrl.finger_target(np.array([xi, y])) for xi in x])
        margin = float(np.min(np.minimum(q - lo, hi - q)))
        reach = all(np.allclose(ex._model_tips(models, models.exo.exo_angles(q) +
                                                np.asarray(models.exo_offset))[i],
                                [x[i], y], atol=1e-6) for i in range(len(x)))
        rows.append({"face_y_m": float(h), "min_joint_margin_rad": margin, "reachable": reach,
                     "eligible": reach, "score": -margin})
    return rows, ("face_y_m",)


# [s] the physics steps tried; the first, the plant's own, is the reference
STEPS = (2.5e-4, 5e-4, 1e-3)


class _Serial(concurrent.futures.Executor):
    """Runs each job at once, in this process (a unit of a tuning is one process's work)."""

    def submit(self, fn, /, *args, **kwargs):
        future: concurrent.futures.Future = concurrent.futures.Future()
        future.set_result(fn(*args, **kwargs))
        return future


def _metrics_at(steps: tuple[float, float], seed: int, plant: str, names: tuple[str, ...],
                T: float | None) -> dict[str, float]:
    """Every reported number of the tasks ``names`` on one seed, the physics steps set.

    ``steps``: (:data:`experiments.PHYSICS_STEP`, :data:`experiments.SURFACE_PHYSICS_STEP`)
    for this run; the process's caches of calibrations and holding maps are emptied first
    (they were made at another step).
    """
    ex.PHYSICS_STEP, ex.SURFACE_PHYSICS_STEP = steps
    ex._HOLDING_MAPS.clear()
    ex._calibration_of.cache_clear()
    ex.calibrated_models.cache_clear()
    tasks = [t for t in testbed_tasks() if t.name in names]
    results, _ = ex.reproduce(seeds=[seed], plant=plant, executor=_Serial(), tasks=tasks,
                              duration=T)
    return {k: v["exohand"] for k, v in results.items()}


def _step_rows(seeds, T, quick, surface: bool):
    """One row per physics step: its largest change of a reported number, in sd.

    Each number's change from the reference step's, over seeds and both fingers, in units of
    its seed-to-seed sd there.
    """
    if quick:  # one short task on one finger (its choice means nothing)
        names, plants, steps = ("exo_joint_tracking",), ("mujoco",), STEPS[:2]
    else:
        names = (("fingertip_surface",) if surface else
                 tuple(t.name for t in testbed_tasks() if t.name != "fingertip_surface"))
        plants, steps = ("mujoco", "mujoco_human"), STEPS
    shipped = ex.PHYSICS_STEP
    runs = {}
    for step in steps:
        pair = (shipped, step) if surface else (step, step)
        for plant in plants:
            runs[step, plant] = _map(_metrics_at, [(pair, s, plant, names, T) for s in seeds])
    rows = []
    for step in steps:
        worst, where = 0.0, None
        for plant in plants:
            ref = runs[steps[0], plant]
            for key in ref[0]:
                base = np.array([r[key] for r in ref])
                sd = float(np.std(base, ddof=1)) if base.size > 1 else 0.0
                change = float(np.max(np.abs([r[key] for r in runs[step, plant]] - base)))
                ratio = change / sd if sd > 0.0 else (0.0 if change == 0.0 else math.inf)
                if ratio > worst or where is None:
                    worst, where = ratio, f"{plant}: {key}"
        rows.append({"physics_step_s": step, "max_change_sd": worst, "worst": where,
                     "eligible": worst <= 0.1, "score": -step})
    return rows, ("physics_step_s",)


def physics_step(seeds, T, quick):
    """MuJoCo's physics step [s] in the experiments' plants (every task but the surface).

    Criterion: the largest step at which no reported number of any of these tasks (every
    variant, the calibration and holding runs at the same step) moves, on any held-out seed of
    either finger, by more than 0.1 of its seed-to-seed sd at the plant's own 2.5e-4 s step.
    """
    return _step_rows(seeds, T, quick, surface=False)


def surface_physics_step(seeds, T, quick):
    """MuJoCo's physics step [s] in the surface task's plant (its plate's stiff contact).

    Criterion: the largest step at which no reported number of the surface task (every
    variant; its calibration and holding runs at the shipped ``PHYSICS_STEP``) moves, on any
    held-out seed of either finger, by more than 0.1 of its seed-to-seed sd at 2.5e-4 s.
    """
    return _step_rows(seeds, T, quick, surface=True)


TUNINGS: dict[str, tuple[Callable, float | None, float]] = {
    # name: (function, run length [s], --quick run length [s])
    "pi_gains": (pi_gains, 12.0, 3.0),
    "linear_gains": (linear_gains, 10.0, 3.0),
    "rho": (rho, 12.0, 3.0),
    "force_feedback": (force_feedback, 12.0, 3.0),
    "surface_stiffness": (surface_stiffness, 8.0, 2.0),
    "surface_plate": (surface_plate, 0.0, 0.0),
    # run length None: each task's own (and the calibration sweeps' 8 s)
    "physics_step": (physics_step, None, 0.5),
    "surface_physics_step": (surface_physics_step, None, 0.5),
}


def choose(name: str, *, quick: bool = False) -> dict[str, Any]:
    """Run one tuning; return its table and choice (the eligible row of the lowest score)."""
    if name not in TUNINGS:
        raise InvalidInputError(f"tuning must be one of: {', '.join(TUNINGS)}, got {name!r}")
    fn, T, T_quick = TUNINGS[name]
    seeds = HELD_OUT[:1] if quick else HELD_OUT
    rows, keys = fn(seeds, T_quick if quick else T, quick)
    eligible = [r for r in rows if r["eligible"]]
    if not eligible:
        raise InvalidInputError(f"{name}: no candidate meets the criterion")
    best = min(eligible, key=lambda r: r["score"])
    criterion = " ".join(fn.__doc__.split("Criterion:", 1)[1].split())
    return {"name": name, "criterion": criterion, "seeds": list(seeds),
            "run_s": T_quick if quick else T, "quick": quick, "rows": rows,
            "choice": {k: best[k] for k in keys}}


def _json(value):
    if isinstance(value, float) and not math.isfinite(value):
        return "inf" if value > 0 else "-inf"
    if isinstance(value, dict):
        return {k: _json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json(v) for v in value]
    if isinstance(value, (np.floating, np.bool_)):
        return value.item()
    return value


def main(argv: list[str] | None = None) -> int:
    """The command line: tune one constant (or all) and write its table."""
    parser = argparse.ArgumentParser(prog="python -m exohand.testbed.tuning",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("name", choices=(*TUNINGS, "all"))
    parser.add_argument("--quick", action="store_true", help="one seed, two candidates")
    parser.add_argument("--workers", type=int, default=2, help="processes (default: 2)")
    parser.add_argument("--out", type=Path, default=None,
                        help=f"folder for NAME.json (default: {OUT}; --quick: none)")
    args = parser.parse_args(argv)
    global _POOL
    if not args.quick and args.workers > 1:
        _POOL = concurrent.futures.ProcessPoolExecutor(max_workers=args.workers)
    try:
        return _run(args)
    finally:
        if _POOL is not None:
            _POOL.shutdown()
            _POOL = None


def _run(args: argparse.Namespace) -> int:
    for name in (TUNINGS if args.name == "all" else (args.name,)):
        result = _json(choose(name, quick=args.quick))
        print(json.dumps({"name": name, "choice": result["choice"]}))
        for row in result["rows"]:
            print("  ", json.dumps(row))
        out = args.out or (None if args.quick else OUT)
        if out is not None:
            out.mkdir(parents=True, exist_ok=True)
            (out / f"{name}.json").write_text(json.dumps(result, indent=2) + "\n",
                                              encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
