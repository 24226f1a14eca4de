"""The seed's experiments (§IV.B–V) rerun on the MuJoCo testbed, and ``exohand reproduce``.

Each protocol is a task file (``kind = "testbed"``) in ``tasks/``; every (protocol, controller
variant, plant seed) is one independent :class:`Job` that runs the seed's controllers
(:mod:`exohand.control`, holding only the nominal :class:`~exohand.control.ModelSet`) on the
MuJoCo plant (:mod:`exohand.testbed.plant`, which shares no model code) and scores it as the seed
did, from the sensors the seed had:

* exo joint tracking — exo angle sensors;
* finger angle tracking — the instrumented finger's joint sensors;
* fingertip position — "motion capture": the true pen tip plus marker noise;
* fingertip force — the force sensor;
* model evaluation — noisy motion-capture angles and positions fed to the forward and inverse
  models, compared with motion capture;
* motor tracking — motor encoders against the motor commands.

%RMSE of a signal is its RMSE divided by the range (max − min) of the desired signal, × 100,
averaged over the joints (or axes) of the task. :func:`reproduce` maps the jobs over one
:class:`concurrent.futures.Executor` (a process pool on the machine's cores by default; a Dask
``Client(...).get_executor()`` runs them on a cluster) and reports each metric's mean, standard
deviation and per-seed values over the plant seeds.
"""

from __future__ import annotations

import concurrent.futures
import functools
import math
import os
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from .._validate import as_array, as_float, as_seed, positive
from ..control.controllers import (
    MOTOR_LIMITS,
    ExoFeedback,
    ExoFeedbackBacklash,
    FingertipForce,
    FingertipPosition,
    LinearFingerFeedback,
    ModelBased,
    MotorLimits,
)
from ..control.holding import HoldingMap, fit_holding
from ..control.nominal import ModelSet, nominal_models
from ..errors import InvalidInputError
from ..types import Measurement
from .task import TestbedTask, testbed_tasks

__all__ = ["VARIANTS", "Job", "JobResult", "ProtocolResult", "TestbedTask",
           "calibration_run", "jobs", "markdown", "pct_rmse", "reproduce", "run_job",
           "run_protocol"]



def _unit(metric: str) -> str:
    """Unit of a metric from its name: ``*_pct*`` %, ``*_mm*`` mm, ``*_n*`` N, ``*_s*`` s."""
    parts = metric.split("_")
    for token, unit in (("pct", "%"), ("mm", "mm"), ("n", "N"), ("s", "s")):
        if token in parts:
            return unit
    raise InvalidInputError(f"metric {metric!r} names no unit (pct, mm, n or s)")




@dataclass
class ProtocolResult:
    """Metrics and traces of one protocol run.

    Attributes
    ----------
    task : TestbedTask
    metrics : dict of str to float
        The seed's metric names (see :func:`reproduce`) and comparison figures.
    traces : dict of str to ndarray
        Time series for the figures, SI, units in the names.
    jobs : list of JobResult
        The (variant) jobs it ran, for :func:`write_figures`.
    """

    task: TestbedTask
    metrics: dict[str, float]
    traces: dict[str, np.ndarray] = field(default_factory=dict)
    jobs: list = field(default_factory=list)


def pct_rmse(measured: np.ndarray, desired: np.ndarray) -> float:
    """%RMSE: RMSE over the range of the desired signal × 100, averaged over columns.

    ``measured`` and ``desired`` are (N,) or (N, k) arrays of the same shape, N >= 2.
    """
    m = as_array(measured, "measured")
    d = as_array(desired, "desired")
    if m.shape != d.shape or m.ndim not in (1, 2) or m.shape[0] < 2:
        raise InvalidInputError(
            f"pct_rmse needs measured and desired of the same shape (N,) or (N, k) with N >= 2, "
            f"got {m.shape} and {d.shape}")
    # %RMSE is scale-free: normalise first, so that huge signals cannot overflow the squares.
    scale = max(float(np.max(np.abs(m))), float(np.max(np.abs(d))), np.finfo(float).tiny)
    m = np.atleast_2d(m.T).T / scale
    d = np.atleast_2d(d.T).T / scale
    rmse = np.sqrt(np.mean((m - d) ** 2, axis=0))
    span = np.ptp(d, axis=0)
    if np.any(span <= 0.0):
        raise InvalidInputError("%RMSE needs a desired signal that moves (zero range)")
    return float(np.mean(100.0 * rmse / span))


# ---------------------------------------------------------------------- plants
DT = 1e-3  # [s] the seed's 1 kHz control loop
REPLAY_FPS = 30.0  # [1/s] frames a hand-plant run records for its replay (--view)
# "mujoco": the testbed on the seed's instrumented finger (every seed experiment's default);
# "mujoco_human": the same on a human finger (the second results block); "ideal": wiring tests.
PLANTS = ("mujoco", "mujoco_human", "ideal")
_SUBJECT = {"mujoco": "testbed", "mujoco_human": "human"}


# [s] MuJoCo's physics step in the experiments' plants (the plant's own default, 2.5e-4 s,
# is the reference the choice is measured against): the largest step that changes no reported
# number by more than a tenth of its seed-to-seed sd, chosen on held-out seeds by
# ``python -m exohand.testbed.tuning physics_step`` (every task but the surface, and every
# calibration and holding run) and ``surface_physics_step`` (the surface task: its plate's
# stiff contact).
PHYSICS_STEP = 2.5e-4
SURFACE_PHYSICS_STEP = 2.5e-4


def _mujoco(kind: str, seed: int, *, step: float | None = None, **options):
    """The MuJoCo plant of a plant kind ("mujoco" or "mujoco_human").

    ``step``: its physics step [s] (default :data:`PHYSICS_STEP`); a ``values`` override of
    ``timestep`` wins.
    """
    from .plant import Plant

    if kind not in _SUBJECT:
        raise InvalidInputError(f"this run needs the MuJoCo plant (plant='mujoco' or "
                                f"'mujoco_human'), got {kind!r}")
    values = {"timestep": PHYSICS_STEP if step is None else step,
              **(options.pop("values", None) or {})}
    return Plant(seed=seed, subject=_SUBJECT[kind], values=values, **options)
MOCAP_ANGLE_NOISE = math.radians(0.5)  # [E] σ of a joint angle from rigid-body markers [rad]


@functools.lru_cache(maxsize=1)
def _nominal() -> ModelSet:
    return nominal_models()


def _plant(kind: str, seed: int, *, finger=None, exo=None, force_sensor: bool = False,
           gravity=(0.0, 1.0, 0.0), **options):
    """A plant at a start posture: the MuJoCo testbed, or the ideal one for wiring tests."""
    if kind in _SUBJECT:
        return _mujoco(kind, seed, finger=finger, exo=exo, force_sensor=force_sensor,
                       gravity=tuple(gravity), **options)
    if kind == "ideal":
        from .ideal import IdealPlant

        models = _nominal()
        start = exo if exo is not None else (
            models.exo.exo_angles(np.asarray(finger)) if finger is not None else None)
        return IdealPlant(seed=seed, contact=np.asarray(finger) if force_sensor else None,
                          start=start)
    raise InvalidInputError(f"plant must be one of: {', '.join(PLANTS)}, got {kind!r}")


# ---------------------------------------------------------------------- simulation
_RECORDED = ("motor", "exo", "finger", "force", "tip", "true_motor", "true_exo", "true_finger",
             "true_tip", "true_force")


def _simulate(plant, controller, reference: Callable[[float], np.ndarray],
              duration: float) -> dict[str, np.ndarray]:
    """Run one controller for ``duration`` on ``plant``; record sensors and truth."""
    n = int(round(duration / DT))
    meas = plant.measure()
    desired, commands, readings = [], [], []
    ahead_t, ahead = None, None  # the last step's look-ahead: reused where t is the same float
    for k in range(n):
        t = k * DT
        r = ahead if t == ahead_t else reference(t)
        ahead_t = t + DT
        ahead = reference(ahead_t)
        velocity = (ahead - r) / DT
        cmd = controller.step(r, velocity, meas)
        meas = plant.step(cmd)
        desired.append(r)
        commands.append(cmd)
        readings.append(meas)
    # (n, 2) arrays built once at the end, not row by row
    rec = {"desired": np.array(desired, dtype=float).reshape(n, 2),
           "command": np.array(commands, dtype=float).reshape(n, 2)}
    fields = Measurement._fields
    for key in _RECORDED:
        i = fields.index(key)
        rec[key] = np.array([m[i] for m in readings], dtype=float).reshape(n, 2)
    rec["t"] = np.arange(n) * DT
    return rec


def _sines(ref: dict) -> Callable[[float], np.ndarray]:
    off, amp = np.asarray(ref["offset"]), np.asarray(ref["amplitude"])
    freq, phase = np.asarray(ref["frequency"]), np.asarray(ref["phase"])

    def reference(t: float) -> np.ndarray:
        return off + amp * np.sin(2.0 * np.pi * freq * t + phase)
    return reference


def path_reference(ref: dict) -> Callable[[float], np.ndarray]:
    """The pen-tip path of a ``fingertip_path`` task: position (x, y) [m] at time t [s]."""
    center, size, f = np.asarray(ref["center"]), ref["size"], ref["frequency"]
    d = np.asarray(ref["direction"]) / np.linalg.norm(ref["direction"])
    if ref["shape"] == "line":
        def reference(t: float) -> np.ndarray:
            return center + 0.5 * size * math.sin(2.0 * math.pi * f * t) * d
    else:
        n = np.array([-d[1], d[0]])

        def reference(t: float) -> np.ndarray:
            a = 2.0 * math.pi * f * t
            return center + 0.5 * size * (math.cos(a) * d + math.sin(a) * n)
    return reference


def _scored(n: int) -> slice:
    """Score after the first second (start-up transient of the integrators)."""
    return slice(min(int(round(1.0 / DT)), n // 4), n)


def _decimate(traces: dict[str, np.ndarray], every: int = 10) -> dict[str, np.ndarray]:
    """Every ``every``-th sample of each trace; a replay's ``frames_*`` are kept whole.

    They are recorded at their own rate (:data:`REPLAY_FPS`) and carry per-run constants.
    """
    return {k: np.asarray(v).copy() if k.startswith("frames_") else np.asarray(v)[::every].copy()
            for k, v in traces.items()}


# ---------------------------------------------------------------------- calibration
_SWEEPS = ({"frequency": np.array([0.23, 0.37]), "phase": np.zeros(2)},
           {"frequency": np.array([0.31, 0.17]), "phase": np.array([1.0, 2.0])})


def calibration_run(seed: int, *, plant: str = "mujoco", duration: float = 8.0,
                    models: ModelSet | None = None, sweep: int = 0, tips: bool = False,
                    values: dict[str, float] | None = None) -> tuple:
    """Log exo and finger sensors while the exo sweeps its range (for :func:`calibrate`).

    Both exo joints follow incommensurate sines under FB + backlash inverse, covering the
    finger's working range; every 10th sample after the first 0.5 s is kept. ``sweep`` picks
    one of two sine sets (the second for held-out checks). With ``tips`` the motion-capture
    pen tips of the same samples are returned too (for :func:`calibrate_fingertip`);
    ``values`` overrides plant parameters (tests).
    """
    models = models or _nominal()
    ref = _sines({"offset": np.radians([15.0, 27.0]), "amplitude": np.radians([10.0, 12.0]),
                  **_SWEEPS[sweep]})
    if values is not None:
        tb = _mujoco(plant, seed, exo=ref(0.0), values=values)
    else:
        tb = _plant(plant, seed, exo=ref(0.0))
    rec = _simulate(tb, ExoFeedbackBacklash(models, DT), ref, duration)
    keep = slice(int(round(0.5 / DT)), None, 10)
    if tips:
        return models, rec["exo"][keep], rec["finger"][keep], rec["tip"][keep]
    return models, rec["exo"][keep], rec["finger"][keep]


# The fingertip calibration's sweep: the exo's range wide enough that the finger moves ≈ 70° at
# both joints (a ±10°/±12° sweep moves it ≈ 25° and leaves the phalanx lengths to ≈ 1 mm).
_TIP_SWEEP = {"offset": np.radians([15.0, 27.0]), "amplitude": np.radians([18.0, 22.0]),
              "frequency": np.array([0.23, 0.37]), "phase": np.zeros(2)}
N_EXO, N_TIP = 12, 7  # calibration vector layout: exo | fingertip | exo on the fitted finger


def fingertip_calibration_run(seed: int, *, plant: str = "mujoco", duration: float = 8.0,
                              values: dict[str, float] | None = None
                              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Log exo and finger sensors and motion-capture pen tips over a wide exo sweep [rad, m].

    The exo follows :data:`_TIP_SWEEP` under FB + backlash inverse (8 s); every 10th sample
    after 0.5 s is kept. Returns (exo readings, finger readings, mocap tips), each (N, 2).
    """
    ref = _sines(_TIP_SWEEP)
    if values is not None:
        tb = _mujoco(plant, seed, exo=ref(0.0), values=values)
    else:
        tb = _plant(plant, seed, exo=ref(0.0))
    rec = _simulate(tb, ExoFeedbackBacklash(_nominal(), DT), ref, duration)
    keep = slice(int(round(0.5 / DT)), None, 10)
    return rec["exo"][keep], rec["finger"][keep], rec["tip"][keep]


# Finger postures held off contact for the holding map (exohand.control.holding): MCP × PIP [deg],
# spanning the fingertip and surface tasks' postures (the map holds its edge value outside),
# within the exo's reach at the motor limits.
HOLD_GRID_DEG = ((10.0, 30.0, 50.0, 70.0), (5.0, 30.0, 55.0, 80.0))
_HOLD_MOVE, _HOLD_STILL, _HOLD_AVERAGE = 0.25, 0.35, 0.2  # [s] per posture


def holding_run(seed: int, *, plant: str = "mujoco", models: ModelSet | None = None,
                gravity: tuple[float, float, float] = (0.0, 1.0, 0.0),
                values: dict[str, float] | None = None, scale: float = 1.0
                ) -> tuple[np.ndarray, np.ndarray]:
    """Hold a grid of postures still off contact; log exo and motor readings [rad].

    The exo visits :data:`HOLD_GRID_DEG` (as exo angles through the models) under FB +
    backlash inverse, in a serpentine and then back, so each posture is approached from both
    sides (but the turnaround posture, held twice in a row); each move takes 0.25 s (minimum
    jerk), each hold 0.35 s, and the readings are averaged over its last 0.2 s. Returns
    (exo, motor), each (2 × 16, 2), for :func:`exohand.control.holding.fit_holding`.
    ``scale`` (0, 1] shortens every move and hold alike (``reproduce --quick``'s smoke run).
    """
    scale = as_float(scale, "scale", "", lo=0.05, hi=1.0)
    models = models or _nominal()
    rows = [(a, b) for i, a in enumerate(HOLD_GRID_DEG[0])
            for b in (HOLD_GRID_DEG[1] if i % 2 == 0 else HOLD_GRID_DEG[1][::-1])]
    # And back: every posture twice, from the two sides (the turnaround's two holds are
    # consecutive; the first hold is the start posture itself).
    rows = rows + rows[::-1]
    targets = models.exo.exo_angles(np.radians(rows)) + np.asarray(models.exo_offset)
    if values is not None:
        tb = _mujoco(plant, seed, exo=targets[0], gravity=tuple(gravity), values=values)
    else:
        tb = _plant(plant, seed, exo=targets[0], gravity=gravity)
    ctrl = ExoFeedbackBacklash(models, DT)
    meas = tb.measure()
    n_move = int(round(scale * _HOLD_MOVE / DT))
    n_still = int(round(scale * _HOLD_STILL / DT))
    n_avg = int(round(scale * _HOLD_AVERAGE / DT))
    exo, motor = [], []
    last = targets[0]
    for target in targets:
        for k in range(n_move + n_still):
            s = min(1.0, (k + 1) / n_move)
            r = last + (10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5) * (target - last)
            meas = tb.step(ctrl.step(r, np.zeros(2), meas))
            if k >= n_move + n_still - n_avg:
                exo.append(meas.exo)
                motor.append(meas.motor)
        last = target
    e = np.array(exo).reshape(len(targets), n_avg, 2).mean(axis=1)
    m = np.array(motor).reshape(len(targets), n_avg, 2).mean(axis=1)
    return e, m


_HOLDING_MAPS: dict[tuple, Any] = {}


def _nominal_holding_map(seed: int, plant: str, gravity: tuple[float, float, float]
                         ) -> HoldingMap:
    """One seed's holding map, once per process (variants share it; a :class:`Job` may bring it).

    Run on the nominal models: the map is a function of the raw exo readings, so the
    calibrated variants use the same one.
    """
    key = (int(seed), plant, tuple(float(g) for g in gravity))
    if key not in _HOLDING_MAPS:
        if len(_HOLDING_MAPS) > 32:
            _HOLDING_MAPS.clear()
        _HOLDING_MAPS[key] = holding_map(seed, plant=plant, gravity=gravity)
    return _HOLDING_MAPS[key]


def holding_map(seed: int, *, plant: str = "mujoco", models: ModelSet | None = None,
                gravity: tuple[float, float, float] = (0.0, 1.0, 0.0),
                scale: float = 1.0) -> HoldingMap:
    """The holding map of one plant seed (:func:`holding_run` → ``fit_holding``)."""
    models = models or _nominal()
    exo, motor = holding_run(seed, plant=plant, models=models, gravity=gravity, scale=scale)
    return fit_holding(models, exo, motor)


def holding_map_of(seed: int, plant: str, gravity: tuple[float, float, float],
                   scale: float = 1.0) -> HoldingMap:
    """:func:`holding_map` on the nominal models (a picklable preparation job)."""
    return holding_map(seed, plant=plant, gravity=gravity, scale=scale)


def calibration_vector(seed: int, plant: str = "mujoco", duration: float = 8.0
                       ) -> tuple[float, ...]:
    """Calibrate on logged sweeps of this plant: every fitted parameter, as one tuple.

    Layout: the exo calibration on the nominal finger (:data:`N_EXO`, the finger tracking's
    ``mbc_calibrated``), the fingertip calibration (:data:`N_TIP`), and the exo calibration
    on the calibrated finger (:data:`N_EXO`; the fingertip tasks' ``mbc_calibrated``).
    """
    from ..control.calibration import calibrate, calibrate_fingertip

    nominal, qe_log, qf_log = calibration_run(seed, plant=plant, duration=duration)
    exo = calibrate(nominal, qe_log, qf_log)
    _, qf_tip, tips = fingertip_calibration_run(seed, plant=plant, duration=duration)
    tip = calibrate_fingertip(nominal, qf_tip, tips)
    both = calibrate(nominal, qe_log, qf_log, lengths=tuple(tip.lengths))
    return (*exo.parameters.values(), *tip.parameters.values(), *both.parameters.values())


@functools.lru_cache(maxsize=8)
def _calibration_of(seed: int, plant: str, sweep: float) -> tuple[float, ...]:
    return calibration_vector(seed, plant, sweep)


@functools.lru_cache(maxsize=8)
def calibrated_models(seed: int, plant: str = "mujoco",
                      vector: tuple[float, ...] | None = None, *,
                      fingertip: bool = False) -> ModelSet:
    """The nominal models calibrated on logged sweeps of this plant (cached per process).

    ``fingertip``: the finger calibrated from motion capture too (lengths, motion-capture
    frame) and the exo calibrated on it; otherwise the exo calibration on the nominal finger.
    """
    from ..control.calibration import _models

    if vector is None:
        vector = calibration_vector(seed, plant)
    v = np.asarray(vector, dtype=float)
    if not fingertip:
        return _models(_nominal(), v[:N_EXO])
    tip = v[N_EXO:N_EXO + N_TIP]
    models = _models(_nominal(), v[N_EXO + N_TIP:], lengths=(float(tip[0]), float(tip[1])))
    return models._replace(mocap_frame=(float(tip[2]), float(tip[3]), float(tip[4])))


# The outer force loop's integral gain [1/s] (the ``feedback`` variants): chosen on held-out
# seeds 101-104 by `python -m exohand.testbed.tuning force_feedback` (docs/tuning/).
FORCE_FEEDBACK = 10.0

# ---------------------------------------------------------------------- jobs
SURFACE_VARIANTS = ("impedance", "impedance_holding", "impedance_feedback",
                    "impedance_holding_feedback", "impedance_calibrated_holding_feedback")
VARIANTS: dict[str, tuple[str, ...]] = {
    "exo_joint_tracking": ("fb", "fb_bl"),
    "finger_angle_tracking": ("linear", "mbc", "mbc_calibrated"),
    # *_deflection_limits: the motor limits read as a clamp on the commanded spring deflection
    # (a torque limit) instead of on the absolute motor angle, as the lab's code applies them:
    # reported beside it, so that the reading rests on the source, not on the scores.
    "fingertip_path": ("mbc_nominal", "mbc_calibrated", "mbc_calibrated_ff", "linear",
                       "mbc_calibrated_deflection_limits"),
    "fingertip_force": ("model", "no_model", "feedback", "feedback_no_model", "holding",
                        "feedback_holding"),
    "fingertip_impedance": ("impedance",),
    "fingertip_surface": SURFACE_VARIANTS,
    "model_evaluation": ("nominal",),
    # the hand plant (exohand.testbed.hand_experiments): run by ``reproduce(hand=True)``
    "hand_pinch_force": ("chain", "no_interaction", "chain_sensor", "no_interaction_sensor",
                         "chain_calibrated"),
    # (exohand.testbed.hand_hold: no load cell in the ball, no calibration run of its own)
    "hand_grasp_hold": ("chain", "no_interaction"),
    "hand_disturbance": ("chain", "no_interaction"),
    "motor_tracking": ("servo",),
}
# The fingertip metric without a variant suffix is this variant's (the seed's §VI remedy:
# the model calibrated on logged data). Fixed before any result was seen.
RECOMMENDED_PATH_VARIANT = "mbc_calibrated"


class Job(NamedTuple):
    """One independent run: a task, a controller variant, a plant seed."""

    task: TestbedTask
    variant: str
    seed: int
    plant: str = "mujoco"
    duration: float | None = None
    calibration: tuple[float, ...] | None = None  # the fitted parameters, for *_calibrated
    holding: Any = None  # the seed's HoldingMap, for *_holding* (else run in the job)
    # a model_evaluation task scored on this finger tracking's own run (the same reference,
    # hand orientation and length: reproduce() merges the two jobs, one simulation, not two)
    evaluate: TestbedTask | None = None


class JobResult(NamedTuple):
    """Metrics and (decimated) traces of one :class:`Job`."""

    task: str
    protocol: str
    variant: str
    seed: int
    metrics: dict[str, float]
    traces: dict[str, np.ndarray]


def run_job(job: Job) -> JobResult:
    """Run one (task, variant, seed) job on its plant and score it."""
    task = job.task
    if job.variant not in VARIANTS[task.protocol]:
        raise InvalidInputError(f"variant must be one of: {', '.join(VARIANTS[task.protocol])}, "
                                f"got {job.variant!r}")
    T = job.duration or task.duration
    runner = {"exo_joint_tracking": _exo_tracking, "finger_angle_tracking": _finger_tracking,
              "fingertip_path": _fingertip_path, "fingertip_force": _fingertip_force,
              "fingertip_impedance": _fingertip_impedance,
              "fingertip_surface": _fingertip_surface,
              "model_evaluation": _model_evaluation, "motor_tracking": _motor_tracking,
              "hand_pinch_force": _hand_pinch_force, "hand_grasp_hold": _hand_grasp_hold,
              "hand_disturbance": _hand_disturbance}
    vector = job.calibration
    # (a hand variant's calibration is its own run: hand_experiments.pinch_calibration)
    finger_calibrated = "calibrated" in job.variant and task.protocol not in HAND_PROTOCOLS
    if finger_calibrated and vector is None and job.duration is not None:
        # A shortened run calibrates on sweeps shortened alike (as reproduce --quick does).
        vector = _calibration_of(job.seed, job.plant, min(8.0, 2.0 * job.duration))
    if finger_calibrated:
        calibrated_models(job.seed, job.plant, vector)  # warm the cache
    if job.holding is not None:
        _HOLDING_MAPS[(job.seed, job.plant, tuple(float(g) for g in task.gravity))] = job.holding
    if job.evaluate is not None:
        if not _evaluates(job.evaluate, task, job.variant):
            raise InvalidInputError(
                "evaluate: a model_evaluation task with this finger tracking's reference and "
                "hand orientation, on its model-based variant (mbc)")
        metrics, traces = _finger_tracking(task, job.variant, job.seed, job.plant, T, vector,
                                           evaluate=True)
    else:
        metrics, traces = runner[task.protocol](task, job.variant, job.seed, job.plant, T,
                                                vector)
    return JobResult(task.name, task.protocol, job.variant, job.seed, metrics,
                     _decimate(traces))


def _models_for(variant: str, seed: int, plant: str, vector=None, *,
                fingertip: bool = False) -> ModelSet:
    if "calibrated" in variant:
        return calibrated_models(seed, plant, vector, fingertip=fingertip)
    return _nominal()


def _exo_tracking(task, variant, seed, plant, T, vector=None):
    ref = _sines(task.reference)
    tb = _plant(plant, seed, exo=ref(0.0), gravity=task.gravity)
    ctrl = (ExoFeedback if variant == "fb" else ExoFeedbackBacklash)(_nominal(), DT)
    rec = _simulate(tb, ctrl, ref, T)
    s = _scored(len(rec["t"]))
    metrics = {f"exo_rmse_pct_{variant}": pct_rmse(rec["exo"][s], rec["desired"][s])}
    return metrics, {"t_s": rec["t"], "desired_rad": rec["desired"], "exo_rad": rec["exo"],
                     "motor_rad": rec["motor"], "true_exo_rad": rec["true_exo"],
                     "true_motor_rad": rec["true_motor"]}


def _finger_tracking(task, variant, seed, plant, T, vector=None, *, evaluate=False):
    ref = _sines(task.reference)
    models = _models_for(variant, seed, plant, vector)
    tb = _plant(plant, seed, finger=ref(0.0), gravity=task.gravity)
    ctrl = LinearFingerFeedback(models, DT) if variant == "linear" else ModelBased(models, DT)
    rec = _simulate(tb, ctrl, ref, T)
    s = _scored(len(rec["t"]))
    metrics = {f"finger_rmse_pct_{variant}": pct_rmse(rec["finger"][s], rec["desired"][s])}
    if evaluate:  # the model evaluation's run is this one (see Job.evaluate)
        metrics.update(_model_scores(rec, seed, models)[0])
    return metrics, {"t_s": rec["t"], "desired_rad": rec["desired"], "finger_rad": rec["finger"]}


def _evaluates(evaluation: TestbedTask, tracking: TestbedTask, variant: str) -> bool:
    """Whether ``evaluation``'s run is ``tracking``'s ``variant`` run (then it is scored there).

    The model evaluation records model-based finger tracking on the nominal models: the same
    controller, reference, hand orientation and plant as the finger task's ``mbc``.
    """
    a, b = evaluation.reference, tracking.reference
    return (evaluation.protocol == "model_evaluation"
            and tracking.protocol == "finger_angle_tracking" and variant == "mbc"
            and a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
            and np.array_equal(evaluation.gravity, tracking.gravity))


def _merged(todo: list[Job]) -> list[Job]:
    """``todo`` with each model evaluation scored on its seed's finger tracking run.

    Where a ``model_evaluation`` job's run is an ``mbc`` finger tracking job's (the same seed,
    plant, length, reference and hand orientation: :func:`_evaluates`), that job scores it
    (:attr:`Job.evaluate`) and the evaluation's own job goes: one simulation, the same numbers.
    """
    out, dropped = list(todo), set()
    for i, j in enumerate(todo):
        if j.task.protocol != "model_evaluation":
            continue
        for m, k in enumerate(out):
            if (m not in dropped and k.evaluate is None and k.seed == j.seed
                    and k.plant == j.plant
                    and (k.duration or k.task.duration) == (j.duration or j.task.duration)
                    and _evaluates(j.task, k.task, k.variant)):
                out[m] = k._replace(evaluate=j.task)
                dropped.add(i)
                break
    return [k for m, k in enumerate(out) if m not in dropped]


def _fingertip_path(task, variant, seed, plant, T, vector=None):
    ref = path_reference(task.reference)
    models = _models_for(variant, seed, plant, vector, fingertip=True)
    ctrl = FingertipPosition(models, DT, linear=variant == "linear",
                             feedforward=variant.endswith("_ff"))
    options = {}
    if variant.endswith("_deflection_limits"):
        # The plant clamps the spring deflection; the controller's absolute clamp steps aside.
        options["motor_limits"] = "deflection"
        ctrl.limiter = MotorLimits((-math.pi, math.pi))
    tb = _plant(plant, seed, finger=ctrl.finger_target(ref(0.0)), gravity=task.gravity,
                **options)
    rec = _simulate(tb, ctrl, ref, T)
    s = _scored(len(rec["t"]))
    err = np.linalg.norm(rec["tip"][s] - rec["desired"][s], axis=1)  # motion capture
    value = 1e3 * float(np.sqrt(np.mean(err ** 2)))
    shape = task.reference["shape"]
    metric = f"fingertip_{shape}_rmse_mm"
    metrics = {f"{metric}_{variant}": value}
    if variant != "linear":
        # Where the error comes from: the pen tip the controller's model gives from the exo
        # readings, against the target (how well the loop tracks its model) and against motion
        # capture (how wrong the model is on the plant, in the loop).
        tip_model = _model_tips(models, rec["exo"][s])
        rms = lambda a, b: 1e3 * float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=1))))  # noqa: E731
        metrics[f"fingertip_{shape}_loop_rmse_mm_{variant}"] = rms(tip_model, rec["desired"][s])
        metrics[f"fingertip_{shape}_model_rmse_mm_{variant}"] = rms(tip_model, rec["tip"][s])
    command = rec["command"][s]
    if options.get("motor_limits") == "deflection":
        # At a limit here means the plant's deflection clamp acted (scoring reads the plant's
        # own numbers, like the true_* readings).
        v = tb.values
        alpha = np.array([v["pulley_mcp"], v["pulley_pip"]]) / v["pulley_motor"]
        center = (alpha * (rec["true_exo"][s] - [v["sea_rest_mcp"], v["sea_rest_pip"]])
                  + [v["motor_offset_mcp"], v["motor_offset_pip"]])
        command = command - center
    metrics[f"fingertip_{shape}_saturated_pct_{variant}"] = _saturated_pct(command)
    if variant == RECOMMENDED_PATH_VARIANT:
        metrics[metric] = value
    return metrics, {"t_s": rec["t"], "desired_m": rec["desired"], "tip_m": rec["tip"]}


def _saturated_pct(command: np.ndarray) -> float:
    """% of control steps with a motor command at a motor limit (the controller clipped it)."""
    lo, hi = MOTOR_LIMITS
    return 100.0 * float(np.mean(np.any((command <= lo + 1e-12) | (command >= hi - 1e-12),
                                        axis=1)))


def _model_tips(models: ModelSet, exo: np.ndarray) -> np.ndarray:
    """Pen tips in the motion-capture frame the models give for exo readings (N, 2) [m]."""
    qf = models.exo.finger_angles(exo - np.asarray(models.exo_offset))
    L = models.finger.segment_lengths
    x0, y0, phi = models.mocap_frame
    a1, a12 = qf[:, 0] + phi, qf[:, 0] + qf[:, 1] + phi
    return np.stack([x0 + L[0] * np.cos(a1) + L[1] * np.cos(a12),
                     y0 + L[0] * np.sin(a1) + L[1] * np.sin(a12)], axis=1)


def _fingertip_force(task, variant, seed, plant, T, vector=None):
    ref = _sines(task.reference)
    contact = np.asarray(task.reference["contact"])
    tb = _plant(plant, seed, finger=contact, force_sensor=True, gravity=task.gravity)
    holding = (_nominal_holding_map(seed, plant, tuple(task.gravity))
               if variant.endswith("holding") else None)
    # The set-up is loaded (Plant(force_sensor=True)): the springs already carry the finger's
    # load at the tare, so the first-step zero sits on the loaded side of the dead band and no
    # mid-band shift is added (as FingertipImpedance does).
    ctrl = FingertipForce(_nominal(), DT, interaction_model=not variant.endswith("no_model"),
                          force_feedback=FORCE_FEEDBACK if variant.startswith("feedback")
                          else 0.0, holding=holding, dead_band=False)
    rec = _simulate(tb, ctrl, ref, T)
    s = _scored(len(rec["t"]))
    rmse = np.sqrt(np.mean((rec["force"][s] - rec["desired"][s]) ** 2, axis=0))
    name = "force_rmse_n" if variant == "model" else f"force_rmse_n_{variant}"
    corr = [float(np.corrcoef(rec["force"][s][:, i], rec["desired"][s][:, i])[0, 1])
            for i in range(2)]
    # Correlation of measured with desired force per axis, × 100 (does FX follow at all?).
    return ({name: float(np.mean(rmse)), f"force_corr_pct_x_{variant}": 100.0 * corr[0],
             f"force_corr_pct_y_{variant}": 100.0 * corr[1],
             f"force_saturated_pct_{variant}": _saturated_pct(rec["command"][s]),
             # The error's constant part (mean over the axes of |mean(measured − desired)|).
             f"force_bias_n_{variant}": float(np.mean(np.abs(np.mean(
                 rec["force"][s] - rec["desired"][s], axis=0))))},
            {"t_s": rec["t"], "desired_N": rec["desired"], "force_N": rec["force"]})


def _fingertip_impedance(task, variant, seed, plant, T, vector=None):
    """Commanded vs measured pen-tip stiffness along the MCP's tangent (known tip forces).

    Twice on the same plant seed: with the commanded stiffness, and with K = 0 (the plant's
    own stiffness: the finger's passive joints, the exo's weight and friction, which the
    controller leaves in parallel). Each run holds the start posture for 0.2 T, then pushes
    the pen tip with ±F along the tangent (``Plant.apply_tip_force``) for 0.2 T each, twice;
    stiffness = 2F / (travel between the mean +F and −F positions, last 30 % of each push).
    """
    if plant not in _SUBJECT:
        raise InvalidInputError("fingertip_impedance pushes the pen tip: it needs the MuJoCo "
                                "plant (plant='mujoco' or 'mujoco_human')")
    ref = task.reference
    K, F, D = ref["stiffness"], ref["force"], ref["damping"]
    own, _ = _stiffness_probe(seed, plant, ref, 0.0, D, F, T, task.gravity)
    k, traces = _stiffness_probe(seed, plant, ref, K, D, F, T, task.gravity)
    # Whether the pushed tip settles: the tip's sd along the tangent in the windows the
    # stiffness is read from (a limit cycle makes that stiffness an oscillation's mean).
    x, n = traces["tangent_m"], len(traces["tangent_m"]) // 5
    swing = max(float(np.std(x[i * n:(i + 1) * n][-max(n * 3 // 10, 1):])) for i in range(1, 5))
    return ({"fingertip_stiffness_pct_impedance": 100.0 * k / K,
             "fingertip_own_stiffness_pct_impedance": 100.0 * own / K,
             "fingertip_swing_mm_impedance": 1e3 * swing}, traces)


def _stiffness_probe(seed, plant, ref, K, D, F, T, gravity):
    from ..control.controllers import FingertipImpedance

    tb = _mujoco(plant, seed, finger=np.asarray(ref["contact"]), gravity=tuple(gravity))
    ctrl = FingertipImpedance(_nominal(), DT, stiffness=(K, K), damping=(D, D))
    meas = tb.measure()
    p_d = np.array(ctrl.tip_estimate(tuple(meas.exo.tolist())))
    tip = meas.true_tip
    u = np.array([-tip[1], tip[0]]) / np.linalg.norm(tip)  # the MCP's tangent at the start
    n = max(int(round(0.2 * T / DT)), 10)
    plan = [0.0, F, -F, F, -F]
    t, x, f, ends = [], [], [], []
    for phase, force in enumerate(plan):
        tb.apply_tip_force(np.array([*(force * u), 0.0]) if force else None)
        xs = []
        for _ in range(n):
            meas = tb.step(ctrl.step(p_d, np.zeros(2), meas))
            xs.append(float(meas.true_tip @ u))
        ends.append(np.mean(xs[-max(n * 3 // 10, 1):]))
        t += list((phase * n + np.arange(n)) * DT)
        x += xs
        f += [force] * n
    tb.apply_tip_force(None)
    up, down = np.mean(ends[1::2]), np.mean(ends[2::2])
    x0 = float(tip @ u)
    return 2.0 * F / (up - down), {"t_s": np.array(t), "tangent_m": np.array(x) - x0,
                                   "force_N": np.array(f), "stiffness_N_per_m": np.full(1, K)}


def _surface_axes(ref: dict) -> tuple[np.ndarray, np.ndarray]:
    """The surface's unit normal n and the slide's unit direction u ⟂ n (checked)."""
    n = np.asarray(ref["surface_normal"], dtype=float)
    u = np.asarray(ref["slide_direction"], dtype=float)
    if not np.linalg.norm(n) > 1e-9:
        raise InvalidInputError(f"fingertip_surface: surface_normal must be non-zero, got "
                                f"{n.tolist()}")
    n = n / np.linalg.norm(n)
    u = u - (u @ n) * n  # the slide stays on the surface
    if not np.linalg.norm(u) > 1e-9:
        raise InvalidInputError(f"fingertip_surface: slide_direction must not be along the "
                                f"normal (nor zero), got {ref['slide_direction']}")
    return n, u / np.linalg.norm(u)


def surface_reference(ref: dict, start: np.ndarray, pen_radius: float, scale: float = 1.0
                      ) -> Callable[[float], np.ndarray]:
    """The virtual pen-centre target of a ``fingertip_surface`` task at time t [m].

    From ``start`` (the pen tip the controller estimates at t = 0) to the contact point —
    the surface point lifted by the pen's radius and pushed δ = F_n / K_n behind the surface,
    K_n the commanded stiffness along the normal — in ``approach_s``; held ``hold_s``; slid
    ``slide_length_m`` along ``slide_direction`` in ``slide_s``; held to the end. Moves are
    minimum jerk. ``scale`` < 1 shortens every phase alike (a run shorter than the task).
    """
    n, u = _surface_axes(ref)
    k_n = float(n @ (np.asarray(ref["stiffness"]) * n))
    if not k_n > 0.0:
        raise InvalidInputError(f"fingertip_surface: the stiffness along the normal must be > 0 "
                                f"N/m (it sets the target's depth F_n / K_n), got {k_n:g}")
    contact = (np.asarray(ref["surface_point"]) + pen_radius * n
               - ref["normal_force"] / k_n * n)
    t_a, t_h, t_s = (scale * ref[k] for k in ("approach_s", "hold_s", "slide_s"))
    slide = ref["slide_length"] * u
    start = np.asarray(start, dtype=float)

    def mj(s: float) -> float:
        s = min(max(s, 0.0), 1.0)
        return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)

    def reference(t: float) -> np.ndarray:
        if t < t_a:
            return start + mj(t / t_a) * (contact - start)
        return contact + mj((t - t_a - t_h) / t_s) * slide
    return reference


def _fingertip_surface(task, variant, seed, plant, T, vector=None):
    """Touch a rigid plate, hold the normal force, slide along a line (impedance control).

    The plant carries the plate on a rigid force sensor (``Plant(surface=...)``); the
    controller is :class:`~exohand.control.FingertipImpedance` with the task's K and D on the
    nominal models (``_calibrated``: the fingertip calibration's, as in the fingertip tasks'
    recommended variant), and by variant the free-space holding map (``_holding``: motor zeros and
    passive torque compensated, :mod:`exohand.control.holding`) and the force-sensor integral loop
    (``_feedback``). Scored from 0.3 s after the approach ends: the normal force (sensor)
    against the task's, the pen tip (motion capture) along the slide against the target's
    slide coordinate, and the share of steps in contact (true normal force > 10 % of the
    task's).
    """
    if plant not in _SUBJECT:
        raise InvalidInputError("fingertip_surface needs the plate: the MuJoCo plant "
                                "(plant='mujoco' or 'mujoco_human')")
    from ..control.controllers import FingertipImpedance
    from .plant import PEN_RADIUS

    ref = task.reference
    models = _models_for(variant, seed, plant, vector, fingertip=True)
    n, u = _surface_axes(ref)
    point = np.asarray(ref["surface_point"], dtype=float)
    start = point + (PEN_RADIUS + ref["gap"]) * n
    ctrl_probe = FingertipPosition(models, DT)
    holding = (_nominal_holding_map(seed, plant, tuple(task.gravity))
               if "holding" in variant else None)
    tb = _mujoco(plant, seed, finger=ctrl_probe.finger_target(start),
                 gravity=tuple(task.gravity), surface=(tuple(point), tuple(n)),
                 step=SURFACE_PHYSICS_STEP)
    ctrl = FingertipImpedance(models, DT, stiffness=tuple(ref["stiffness"]),
                              damping=tuple(ref["damping"]), holding=holding,
                              force_feedback=FORCE_FEEDBACK if "feedback" in variant else 0.0)
    meas = tb.measure()
    scale = min(1.0, T / task.duration)
    reference = surface_reference(ref, np.array(ctrl.tip_estimate(tuple(meas.exo.tolist()))),
                                  PEN_RADIUS, scale)
    rec = _simulate(tb, ctrl, reference, T)
    s = slice(int(round((scale * ref["approach_s"] + 0.3) / DT)), len(rec["t"]))
    f_n = -(rec["force"] @ n)  # the pen pushes into the plate: along −n
    stiffness = np.asarray(ref["stiffness"], dtype=float)
    true_n = -(rec["true_force"] @ n)
    force_rmse = float(np.sqrt(np.mean((f_n[s] - ref["normal_force"]) ** 2)))
    along = (rec["tip"][s] - rec["desired"][s]) @ u
    p_hat = _model_tips(models, rec["exo"][s])
    rms = lambda a: 1e3 * float(np.sqrt(np.mean(a ** 2)))  # noqa: E731
    metrics = {
        f"surface_force_rmse_n_{variant}": force_rmse,
        f"surface_slide_rmse_mm_{variant}": rms(along),
        f"surface_contact_pct_{variant}": 100.0 * float(np.mean(true_n[s] > 0.1 * ref[
            "normal_force"])),
        # Where the slide error comes from: the loop against its own pen-tip estimate, and
        # that estimate against motion capture.
        f"surface_loop_rmse_mm_{variant}": rms((p_hat - rec["desired"][s]) @ u),
        f"surface_model_rmse_mm_{variant}": rms((p_hat - rec["tip"][s]) @ u),
        # The plate's friction against the slide, over the tangential stiffness: the lag a
        # spring K_t must have to drag the pen (measured friction force, not a model).
        f"surface_friction_lag_mm_{variant}": rms((rec["force"][s] @ u)
                                                  / float(u @ (np.asarray(ref["stiffness"]) * u))),
        # Where the normal force error comes from: the torque chain against the impedance
        # law's stiffness force (K (p_d − p̂))·(−n) (its damping term is ≈ 2 % of that
        # here, measured on seed 1), and the models' pen tip against motion capture along
        # the normal (× K_n: its force share).
        f"surface_chain_rmse_n_{variant}": float(np.sqrt(np.mean(
            (f_n[s] - ((rec["desired"][s] - p_hat) * stiffness) @ -n) ** 2))),
        f"surface_normal_model_rmse_mm_{variant}": rms((p_hat - rec["tip"][s]) @ n),
        f"surface_saturated_pct_{variant}": _saturated_pct(rec["command"][s]),
    }
    return metrics, {"t_s": rec["t"], "normal_force_N": f_n, "along_m": rec["tip"] @ u,
                     "desired_along_m": rec["desired"] @ u,
                     "target_force_N": np.full(1, ref["normal_force"])}


def _model_evaluation(task, variant, seed, plant, T, vector=None):
    """Seed §IV.B.5: motion-capture ground truth through the forward and inverse models.

    The finger model maps mocap finger angles to the pen tip (vs the mocap tip); the
    finger-exo model maps mocap exo angles to finger angles (vs the mocap finger angles).
    Both are the controllers' nominal models.
    """
    ref = _sines(task.reference)
    model = _nominal()
    tb = _plant(plant, seed, finger=ref(0.0), gravity=task.gravity)
    rec = _simulate(tb, ModelBased(model, DT), ref, T)
    return _model_scores(rec, seed, model)


def _model_scores(rec, seed, model):
    """The model evaluation's metrics and traces from a model-based finger tracking run."""
    s = _scored(len(rec["t"]))
    rng = np.random.default_rng([seed, 3])
    finger_m = rec["true_finger"][s] + MOCAP_ANGLE_NOISE * rng.normal(size=(len(rec["t"][s]), 2))
    exo_m = rec["true_exo"][s] + MOCAP_ANGLE_NOISE * rng.normal(size=(len(rec["t"][s]), 2))
    tip_m = rec["tip"][s]
    tip_model = np.array([model.finger.fingertip(q)[:2] for q in finger_m])
    finger_model = model.exo.finger_angles(exo_m)
    metrics = {"finger_model_rmse_pct": pct_rmse(tip_model, tip_m),
               "exo_model_rmse_pct": pct_rmse(finger_model, finger_m)}
    return metrics, {"t_s": rec["t"][s], "tip_mocap_m": tip_m, "tip_model_m": tip_model}


@functools.lru_cache(maxsize=1)
def _pinch_models():
    """The hand, its exo and the pinch posture the hand tasks use (once per process)."""
    from ..exo.hand_exo import HandExo
    from ..hand.hand import Hand
    from .hand_experiments import pinch_posture

    hand_exo = HandExo.maestro(Hand.default())
    return hand_exo, pinch_posture(hand_exo)


def _hand_pinch_force(task, variant, seed, plant, T, vector=None):
    """Thumb–index pinch on an instrumented block through the exo (the hand plant).

    :func:`exohand.testbed.hand_experiments.pinch_run`: close, blend, then track the task's
    sinusoidal normal force for ``T`` [s] with the variant's :class:`HandGraspController`
    (``chain``: the interaction model; ``no_interaction``: τ_e = Cᵀ τ_f; ``*_sensor``: the
    load cells' integral loop); scored from ``score_from_s`` (scaled with a shortened run).
    The plant kind picks the hand plant's subject (``"mujoco"`` the testbed hand).
    """
    from .hand_experiments import pinch_run

    if plant not in _SUBJECT:
        raise InvalidInputError("hand_pinch_force runs the hand plant: plant='mujoco' or "
                                "'mujoco_human'")
    ref = task.reference
    hand_exo, posture = _pinch_models()
    score_from = ref["score_from_s"] * min(1.0, T / task.duration)
    r = pinch_run(hand_exo, seed=seed, subject=_SUBJECT[plant], variant=variant, duration=T,
                  posture=posture, mean=ref["mean"], amplitude=ref["amplitude"],
                  period=ref["period_s"], score_from=score_from, frames=REPLAY_FPS)
    metrics = {f"hand_pinch_force_rmse_n_{variant}": r["rmse"],
               f"hand_pinch_force_bias_n_{variant}": r["bias"],
               f"hand_pinch_force_demand_rmse_n_{variant}": r["demand_rmse"],
               f"hand_pinch_force_loop_rmse_n_{variant}": r["loop_rmse"],
               f"hand_pinch_force_model_rmse_n_{variant}": r["model_rmse"],
               f"hand_pinch_force_contact_pct_{variant}": 100.0 * r["contact"],
               f"hand_pinch_force_saturated_pct_{variant}": 100.0 * r["saturation"]}
    desired = np.repeat(r["desired"][:, None], 2, axis=1)
    # the run recorded for a replay (``exohand run hand_pinch_force --view``): ≈ 150 frames
    return metrics, {"t_s": r["t"], "desired_N": desired, "force_N": r["measured"],
                     **r["frames"]}


def _hand_grasp_hold(task, variant, seed, plant, T, vector=None):
    """Hold the planned tripod through the exo in three hand orientations (the hand plant).

    :func:`exohand.testbed.hand_hold.hold_run` per orientation of
    :data:`~exohand.testbed.hand_hold.HOLD_ORIENTATIONS`, the ball at ``mass_fraction`` × the
    plan's capacity there, held ``T`` [s] after the release; scored by
    :func:`~exohand.testbed.hand_hold.hold_metrics`. The palm-up run is recorded for a replay
    (``exohand run hand_grasp_hold --view``).
    """
    from .hand_hold import HOLD_ORIENTATIONS, hold_capacity, hold_metrics, hold_plan, hold_run

    if plant not in _SUBJECT:
        raise InvalidInputError("hand_grasp_hold runs the hand plant: plant='mujoco' or "
                                "'mujoco_human'")
    hand_exo, plan, pose = hold_plan()
    cases, traces = {}, {}
    for i, (name, g) in enumerate(HOLD_ORIENTATIONS.items()):
        mass = task.reference["mass_fraction"] * hold_capacity(hand_exo, plan, pose, g)
        if mass <= 0.0:  # the plan holds nothing in this orientation: nothing to run
            cases[name] = {"planned": False}
            continue
        cases[name] = r = hold_run(hand_exo, plan, pose, seed=seed, gravity=g, mass=mass,
                                   subject=_SUBJECT[plant], variant=variant, hold=T,
                                   frames=REPLAY_FPS if i == 0 else None)
        if "frames" in r:
            traces = r.pop("frames")
    return hold_metrics("hand_grasp_hold", cases, variant), traces


def _hand_disturbance(task, variant, seed, plant, T, vector=None):
    """The six disturbances while holding the planned tripod, palm up (the hand plant).

    :func:`exohand.testbed.hand_hold.hold_runs` over
    :data:`~exohand.testbed.hand_hold.DIRECTIONS` from one close, the ball at
    ``mass_fraction`` × the plan's capacity, each run ``T`` [s] after the release.
    """
    from .hand_hold import (
        DIRECTIONS,
        HOLD_ORIENTATIONS,
        hold_capacity,
        hold_metrics,
        hold_plan,
        hold_runs,
    )

    if plant not in _SUBJECT:
        raise InvalidInputError("hand_disturbance runs the hand plant: plant='mujoco' or "
                                "'mujoco_human'")
    hand_exo, plan, pose = hold_plan()
    g = HOLD_ORIENTATIONS["palm_up"]
    mass = task.reference["mass_fraction"] * hold_capacity(hand_exo, plan, pose, g)
    if mass <= 0.0:
        cases = {d: {"planned": False} for d in DIRECTIONS}
    else:
        cases = hold_runs(hand_exo, plan, pose, seed=seed, gravity=g, mass=mass,
                          disturbances=DIRECTIONS, subject=_SUBJECT[plant], variant=variant,
                          hold=T)
    return hold_metrics("hand_disturbance", cases, variant), {}


def _motor_tracking(task, variant, seed, plant, T, vector=None):
    amp, off = task.reference["amplitude"], task.reference["offset"]
    metrics, per_speed = {}, []
    for f in task.reference["frequencies"]:
        tb = _plant(plant, seed, gravity=task.gravity)
        n = int(round(T / DT))
        cmd = off + amp * np.sin(2.0 * math.pi * f * DT * np.arange(n))
        enc = np.zeros((n, 2))
        for k in range(n):
            enc[k] = tb.step(np.full(2, cmd[k])).motor
        s = _scored(n)  # the motors start at rest, away from the sine
        value = pct_rmse(enc[s], np.stack([cmd, cmd], axis=1)[s])
        metrics[f"motor_rmse_pct_{f:g}hz"] = value
        per_speed.append(value)
    metrics["motor_rmse_pct"] = float(np.mean(per_speed))
    return metrics, {}


def run_protocol(task: TestbedTask, *, seed: int | None = None, plant: str = "mujoco",
                 duration: float | None = None,
                 variants: Iterable[str] | None = None) -> ProtocolResult:
    """Run every variant (or the ones named) of one experiment on one plant seed, in turn.

    Parameters
    ----------
    task : TestbedTask
        The protocol and its parameters.
    seed : int, optional
        Plant seed (default: the task's).
    plant : str
        ``"mujoco"`` (the testbed) or ``"ideal"`` (wiring tests only).
    duration : float, optional
        Override the task's duration [s] (short runs in tests).
    variants : iterable of str, optional
        Default: every variant of the protocol (:data:`VARIANTS`).
    """
    if not isinstance(task, TestbedTask):
        raise InvalidInputError(
            f"task must be a TestbedTask (exohand.tasks.load of a testbed task), got {task!r}")
    if duration is not None:
        duration = positive(duration, "duration", "s")
    seed = task.seed if seed is None else as_seed(seed)
    metrics: dict[str, float] = {}
    traces: dict[str, np.ndarray] = {}
    jobs = []
    for variant in (VARIANTS[task.protocol] if variants is None else tuple(variants)):
        r = run_job(Job(task, variant, seed, plant, duration))
        jobs.append(r)
        metrics.update(r.metrics)
        traces.update({f"{variant}/{k}": v for k, v in r.traces.items()})
    return ProtocolResult(task, metrics, traces, jobs)


# ---------------------------------------------------------------------- reproduce
RESULT_METRICS = (
    "exo_rmse_pct_fb", "exo_rmse_pct_fb_bl",
    "finger_rmse_pct_linear", "finger_rmse_pct_mbc", "finger_rmse_pct_mbc_calibrated",
    "fingertip_line_rmse_mm", "fingertip_circle_rmse_mm",
    "fingertip_line_rmse_mm_mbc_nominal", "fingertip_line_rmse_mm_mbc_calibrated",
    "fingertip_line_rmse_mm_linear",
    "fingertip_circle_rmse_mm_mbc_nominal", "fingertip_circle_rmse_mm_mbc_calibrated",
    "fingertip_circle_rmse_mm_linear",
    "fingertip_line_rmse_mm_mbc_calibrated_ff", "fingertip_circle_rmse_mm_mbc_calibrated_ff",
    "fingertip_line_rmse_mm_mbc_calibrated_deflection_limits",
    "fingertip_circle_rmse_mm_mbc_calibrated_deflection_limits",
    "force_rmse_n", "force_rmse_n_no_model", "force_rmse_n_feedback",
    "force_rmse_n_feedback_no_model", "force_rmse_n_holding", "force_rmse_n_feedback_holding",
    "fingertip_stiffness_pct_impedance", "fingertip_own_stiffness_pct_impedance",
    "fingertip_swing_mm_impedance",
    *(f"surface_{m}_{v}" for m in ("force_rmse_n", "slide_rmse_mm", "contact_pct")
      for v in SURFACE_VARIANTS),
    "finger_model_rmse_pct", "exo_model_rmse_pct", "motor_rmse_pct")
DEFAULT_SEEDS = tuple(range(1, 11))
QUICK_SEEDS = (1, 2)
QUICK_DURATION = 2.0  # [s] cap on each run with --quick (calibration sweeps: twice this)
QUICK_HOLDING_SCALE = 0.5  # --quick: the holding run's moves and holds at this fraction




# the hand plant's tasks: reproduce(hand=True) runs them
HAND_PROTOCOLS = ("hand_pinch_force", "hand_grasp_hold", "hand_disturbance")


def seed_tasks() -> list[TestbedTask]:
    """The shipped testbed tasks of the seed's experiments (the single-finger testbed)."""
    return [t for t in testbed_tasks() if t.protocol not in HAND_PROTOCOLS]


def hand_tasks() -> list[TestbedTask]:
    """The shipped testbed tasks on the hand plant (beyond the seed)."""
    return [t for t in testbed_tasks() if t.protocol in HAND_PROTOCOLS]


def jobs(*, seeds: Iterable[int] = DEFAULT_SEEDS, plant: str = "mujoco",
         duration: float | None = None, tasks: Iterable[TestbedTask] | None = None) -> list[Job]:
    """Every (task, variant, seed) job, longest first (so a pool finishes together).

    ``tasks``: default the seed's experiments (:func:`seed_tasks`).
    """
    todo = list(seed_tasks() if tasks is None else tasks)
    out = [Job(t, v, int(s), plant, None if duration is None else min(duration, t.duration))
           for t in todo for v in VARIANTS[t.protocol] for s in seeds]
    return sorted(out, key=lambda j: -(j.duration or j.task.duration))


def reproduce(*, seeds: Iterable[int] = DEFAULT_SEEDS, quick: bool = False,
              executor: concurrent.futures.Executor | None = None, plant: str = "mujoco",
              progress: Callable[[int, int], None] | None = None,
              tasks: Iterable[TestbedTask] | None = None, duration: float | None = None,
              ) -> tuple[dict[str, dict[str, Any]], list[JobResult]]:
    """Run every experiment, variant and plant seed; aggregate over the seeds.

    Parameters
    ----------
    seeds : iterable of int
        Plant seeds (default 1–10).
    quick : bool
        Seeds 1–2 and runs capped at :data:`QUICK_DURATION` (a smoke run).
    executor : concurrent.futures.Executor, optional
        Where the jobs run (default: a process pool on every core). Any executor works, e.g.
        ``dask.distributed.Client(...).get_executor()`` for a cluster.
    plant : str
        ``"mujoco"`` (the testbed; every reported number) or ``"ideal"``.
    progress : callable, optional
        Called with (done, total) as jobs finish.
    tasks : iterable of TestbedTask, optional
        A subset of the shipped tasks (default: all of them).
    duration : float, optional
        Cap on each run [s].

    Returns
    -------
    results : dict
        ``{metric: {"exohand": mean, "sd": sample sd, "seeds": [value per seed, in seed
        order], "paper": value or None, "unit": str}}``.
    job_results : list of JobResult
    """
    cap = QUICK_DURATION if quick else duration
    todo = _merged(jobs(seeds=QUICK_SEEDS if quick else seeds, plant=plant, duration=cap,
                        tasks=tasks))
    own = executor is None
    if own:
        executor = concurrent.futures.ProcessPoolExecutor(max_workers=os.cpu_count() or 1)
    # Calibrated variants wait for their seed's calibration, holding variants for its holding
    # map (one preparation job per seed each, shared by every variant that needs it).
    sweep = 8.0 if cap is None else min(8.0, 2.0 * cap)  # [s] the calibration sweeps
    # the holding run's moves and holds: halved in the smoke run (--quick), as its runs are cut
    hold = QUICK_HOLDING_SCALE if quick else 1.0
    prep_calls = {"calibration": lambda seed, gravity: (calibration_vector, seed, plant, sweep),
                  "holding": lambda seed, gravity: (holding_map_of, seed, plant, gravity, hold)}
    needs: list[tuple[Job, set[tuple]]] = []  # (a Job holds dicts: not hashable)
    first = []
    for j in todo:
        want = set()
        if "calibrated" in j.variant and j.task.protocol not in HAND_PROTOCOLS:
            want.add(("calibration", j.seed, None))
        if "holding" in j.variant:
            want.add(("holding", j.seed, tuple(j.task.gravity)))
        if want:
            needs.append((j, want))
        else:
            first.append(j)
    preps = sorted({w for _, want in needs for w in want}, key=str)
    total = len(todo) + len(preps)
    ready: dict[tuple, Any] = {}
    try:
        pending = {}
        for key in preps:
            fn, *args = prep_calls[key[0]](key[1], key[2])
            pending[executor.submit(fn, *args)] = key
        pending.update({executor.submit(run_job, j): None for j in first})
        done: list[JobResult] = []
        count = 0
        while pending:
            finished, _ = concurrent.futures.wait(
                pending, return_when=concurrent.futures.FIRST_COMPLETED)
            for fut in finished:
                key = pending.pop(fut)
                if key is None:
                    done.append(fut.result())
                else:
                    ready[key] = fut.result()
                    go = [j for j, want in needs if want <= ready.keys()]
                    needs = [(j, want) for j, want in needs if not want <= ready.keys()]
                    for j in go:
                        pending[executor.submit(run_job, j._replace(
                            calibration=ready.get(("calibration", j.seed, None)),
                            holding=ready.get(("holding", j.seed, tuple(j.task.gravity)))))
                        ] = None
                count += 1
                if progress is not None:
                    progress(count, total)
    finally:
        if own:
            executor.shutdown(cancel_futures=True)
    done.sort(key=lambda r: (r.task, r.variant, r.seed))
    papers: dict[str, float] = {}
    ran = [j.task for j in todo] + [j.evaluate for j in todo if j.evaluate is not None]
    for t in {t.name: t for t in ran}.values():
        papers.update(t.paper)
    values: dict[str, list[tuple[int, float]]] = {}
    for r in done:
        for name, value in r.metrics.items():
            values.setdefault(name, []).append((r.seed, value))
    results = {}
    for name, pairs in values.items():
        v = np.array([x for _, x in sorted(pairs)])
        results[name] = {"exohand": float(np.mean(v)),
                         "sd": float(np.std(v, ddof=1)) if v.size > 1 else 0.0,
                         "seeds": [float(x) for x in v], "paper": papers.get(name),
                         "unit": _unit(name)}
    missing = [m for m in RESULT_METRICS if m not in results]
    if tasks is None and missing:
        raise InvalidInputError(f"the shipped tasks do not produce: {', '.join(missing)}")
    return results, done


# (name, plant kind, key prefix) of each results block
BLOCKS = (("testbed", "mujoco", ""), ("human", "mujoco_human", "human_"))


def reproduce_blocks(*, seeds: Iterable[int] = DEFAULT_SEEDS, quick: bool = False,
                     executor: concurrent.futures.Executor | None = None,
                     progress: Callable[[str, int, int], None] | None = None,
                     blocks: Iterable[str] = ("testbed", "human"), hand: bool = False,
                     ) -> tuple[dict[str, Any], list[JobResult]]:
    """:func:`reproduce` on the testbed finger (the seed's experiments) and on a human finger.

    Returns one flat ``results`` dict: the testbed block's metrics under their names, the
    human block's as ``human_<name>``, and ``timing_s`` = {block: wall seconds}. ``hand``:
    the hand plant's tasks instead (:func:`hand_tasks`; the blocks its two subjects).
    """
    wanted = tuple(blocks)
    for name in wanted:
        if name not in {b[0] for b in BLOCKS}:
            raise InvalidInputError(f"block must be one of: testbed, human, got {name!r}")
    results: dict[str, Any] = {}
    runs: list[JobResult] = []
    timing = {}
    own = executor is None
    if own:
        executor = concurrent.futures.ProcessPoolExecutor(max_workers=os.cpu_count() or 1)
    try:
        for name, plant, prefix in BLOCKS:
            if name not in wanted:
                continue
            start = time.perf_counter()
            report = None if progress is None else functools.partial(progress, name)
            block, done = reproduce(seeds=seeds, quick=quick, executor=executor, plant=plant,
                                    progress=report, tasks=hand_tasks() if hand else None)
            timing[name] = time.perf_counter() - start
            results.update({prefix + k: v for k, v in block.items()})
            if not prefix:
                runs = done
    finally:
        if own:
            executor.shutdown(cancel_futures=True)
    results["timing_s"] = timing
    return results, runs


# ---------------------------------------------------------------------- the README block
_DESCRIPTIONS = {
    "exo_rmse_pct_fb": "exo joints, PI + lossless feed-forward (Eq. 11)",
    "exo_rmse_pct_fb_bl": "exo joints, PI + backlash inverse (Eq. 12)",
    "finger_rmse_pct_linear": "finger joints, linear map + finger-sensor PI (Eq. 13)",
    "finger_rmse_pct_mbc": "finger joints, model-based (Fig. 11), nominal model",
    "finger_rmse_pct_mbc_calibrated": "finger joints, model-based, calibrated model",
    "fingertip_line_rmse_mm": f"line, the recommended variant ({RECOMMENDED_PATH_VARIANT})",
    "fingertip_circle_rmse_mm": f"circle, the recommended variant ({RECOMMENDED_PATH_VARIANT})",
    "force_rmse_n": "force in X and Y, SEA torque control with the interaction model",
    "force_rmse_n_no_model": "force, exo torques = finger torques (no interaction model)",
    "force_rmse_n_feedback": "force, with the interaction model + integral force-sensor loop",
    "force_rmse_n_feedback_no_model": "force, force-sensor loop without the interaction model",
    "force_rmse_n_holding": "force, interaction model, zero and passive torque from the "
                            "free-space holding map (no sensor)",
    "force_rmse_n_feedback_holding": "force, holding map + force-sensor loop",
    "fingertip_stiffness_pct_impedance": "impedance: measured / commanded tip stiffness (tangent)",
    "fingertip_own_stiffness_pct_impedance": "impedance off (K = 0): the plant's own, / commanded",
    "fingertip_swing_mm_impedance": "impedance: the pushed tip's sd where the stiffness is read "
                                    "(a limit cycle if large)",
    "finger_model_rmse_pct": "finger model vs motion capture (tip)",
    "exo_model_rmse_pct": "finger-exo model vs motion capture (finger angles)",
    "motor_rmse_pct": "motor encoders vs commands, 0.1–1 Hz",
}
for _v, _d in (("impedance", "impedance, zero at the first step"),
               ("impedance_holding", "impedance + free-space holding map"),
               ("impedance_feedback", "impedance + force-sensor integral loop"),
               ("impedance_holding_feedback", "holding map + force-sensor loop"),
               ("impedance_calibrated_holding_feedback",
                "calibrated models + holding map + force-sensor loop")):
    _DESCRIPTIONS[f"surface_force_rmse_n_{_v}"] = f"surface: normal force vs 0.5 N, {_d}"
    _DESCRIPTIONS[f"surface_slide_rmse_mm_{_v}"] = f"surface: slide, pen tip along it, {_d}"
    _DESCRIPTIONS[f"surface_contact_pct_{_v}"] = f"surface: steps in contact, {_d}"
for _shape in ("line", "circle"):
    for _v, _d in (("mbc_nominal", "model-based, nominal model"),
                   ("mbc_calibrated", "model-based, calibrated finger and exo"),
                   ("mbc_calibrated_ff", "calibrated, + target-velocity feed-forward"),
                   ("linear", "linear map + finger-sensor PI"),
                   ("mbc_calibrated_deflection_limits",
                    "calibrated, motor limits read as a spring-deflection (torque) clamp")):
        _DESCRIPTIONS[f"fingertip_{_shape}_rmse_mm_{_v}"] = f"{_shape}, {_d}"

TIE_RTOL = 1e-9  # relative: a seed's two variants this close are a tie (round-off)
COMPARISONS = (
    ("exo_rmse_pct_fb_bl", "exo_rmse_pct_fb"),
    ("finger_rmse_pct_mbc", "finger_rmse_pct_linear"),
    ("finger_rmse_pct_mbc_calibrated", "finger_rmse_pct_linear"),
    ("finger_rmse_pct_mbc_calibrated", "finger_rmse_pct_mbc"),
    ("fingertip_line_rmse_mm_mbc_nominal", "fingertip_line_rmse_mm_linear"),
    ("fingertip_line_rmse_mm_mbc_calibrated", "fingertip_line_rmse_mm_linear"),
    ("fingertip_line_rmse_mm_mbc_calibrated", "fingertip_line_rmse_mm_mbc_nominal"),
    ("fingertip_circle_rmse_mm_mbc_nominal", "fingertip_circle_rmse_mm_linear"),
    ("fingertip_circle_rmse_mm_mbc_calibrated", "fingertip_circle_rmse_mm_linear"),
    ("fingertip_circle_rmse_mm_mbc_calibrated", "fingertip_circle_rmse_mm_mbc_nominal"),
    ("fingertip_line_rmse_mm_mbc_calibrated_ff", "fingertip_line_rmse_mm_mbc_calibrated"),
    ("fingertip_circle_rmse_mm_mbc_calibrated_ff", "fingertip_circle_rmse_mm_mbc_calibrated"),
    ("force_rmse_n", "force_rmse_n_no_model"),
    ("force_rmse_n_feedback", "force_rmse_n"),
    ("force_rmse_n_feedback", "force_rmse_n_feedback_no_model"),
    ("force_rmse_n_holding", "force_rmse_n"),
    ("force_rmse_n_feedback_holding", "force_rmse_n_feedback"),
    ("surface_force_rmse_n_impedance_holding", "surface_force_rmse_n_impedance"),
    ("surface_force_rmse_n_impedance_feedback", "surface_force_rmse_n_impedance"),
    ("surface_force_rmse_n_impedance_holding_feedback", "surface_force_rmse_n_impedance_feedback"),
    ("surface_slide_rmse_mm_impedance_holding", "surface_slide_rmse_mm_impedance"),
    ("surface_slide_rmse_mm_impedance_feedback", "surface_slide_rmse_mm_impedance"),
    ("surface_slide_rmse_mm_impedance_holding_feedback",
     "surface_slide_rmse_mm_impedance_feedback"),
    ("surface_force_rmse_n_impedance_calibrated_holding_feedback",
     "surface_force_rmse_n_impedance_holding_feedback"),
    ("surface_slide_rmse_mm_impedance_calibrated_holding_feedback",
     "surface_slide_rmse_mm_impedance_holding_feedback"),
    # The two readings of the motor limits (the lab's code says which one is the hardware's).
    ("fingertip_line_rmse_mm_mbc_calibrated_deflection_limits",
     "fingertip_line_rmse_mm_mbc_calibrated"),
    ("fingertip_circle_rmse_mm_mbc_calibrated_deflection_limits",
     "fingertip_circle_rmse_mm_mbc_calibrated"),
)


# Measured causes, printed under the table: where the fingertip and force errors come from.
DIAGNOSTICS = (
    ("fingertip_line_saturated_pct_mbc_calibrated_deflection_limits",
     "line, motor limits read as a deflection clamp: control steps at a limit"),
    ("fingertip_circle_saturated_pct_mbc_calibrated_deflection_limits",
     "circle, the same"),
    ("fingertip_line_loop_rmse_mm_mbc_calibrated",
     "line: the models' pen tip (from the exo readings) vs the target — the loop's own error"),
    ("fingertip_line_model_rmse_mm_mbc_calibrated",
     "line: motion capture vs the models' pen tip — the calibrated models' error on the plant"),
    ("fingertip_line_saturated_pct_mbc_calibrated", "line: control steps at a motor limit"),
    ("fingertip_circle_loop_rmse_mm_mbc_calibrated", "circle: the loop's own error"),
    ("fingertip_circle_model_rmse_mm_mbc_calibrated", "circle: the calibrated models' error"),
    ("fingertip_circle_saturated_pct_mbc_calibrated", "circle: control steps at a motor limit"),
    ("force_corr_pct_x_model", "force, interaction model, no sensor: corr(FX, desired) × 100"),
    ("force_corr_pct_y_model", "the same, FY"),
    ("force_corr_pct_x_feedback", "force with the force-sensor loop: corr(FX, desired) × 100"),
    ("force_corr_pct_y_feedback", "the same, FY"),
    ("force_corr_pct_x_holding", "force, holding map, no sensor: corr(FX, desired) × 100"),
    ("force_corr_pct_y_holding", "the same, FY"),
    ("force_bias_n_model", "force, interaction model, no sensor: the error's constant part"),
    ("force_bias_n_holding", "force, holding map, no sensor: the error's constant part"),
    *((f"surface_{m}_{v}", f"surface, {v}: {w}")
      for v in SURFACE_VARIANTS
      for m, w in (("loop_rmse_mm", "the models' pen tip vs the target along the slide"),
                   ("model_rmse_mm", "motion capture vs the models' pen tip along the slide"),
                   ("friction_lag_mm", "measured plate friction / K_t (the lag it forces)"),
                   ("chain_rmse_n", "normal force vs the impedance law's K_n (p_d − p̂)"),
                   ("normal_model_rmse_mm", "motion capture vs the models' pen tip, normal"))),
)


def _g(x: float) -> str:
    return f"{x:.3g}"


def markdown(results: dict[str, dict[str, Any]], *, headline: bool = False) -> str:
    """The results page's block: the table over seeds and the paired comparisons.

    Every sentence is generated from the numbers: a comparison reads "lower in k of n seeds"
    with the mean and sd of the per-seed difference, whichever way it goes. ``headline=True``
    gives the README's short table instead: each metric the seed reports, beside its value.
    """
    n = len(results[RESULT_METRICS[0]]["seeds"])
    if headline:
        lines = [f"Mean ± sd over {n} plant seeds; the full table, the diagnostics and the paired "
                 "comparisons are on the results page.", "",
                 "| experiment | exohand | paper | unit |", "| --- | --- | --- | --- |"]
        for name in RESULT_METRICS:
            r = results[name]
            if r["paper"] is not None:
                lines.append(f"| {_DESCRIPTIONS[name]} | {_g(r['exohand'])} ± {_g(r['sd'])} | "
                             f"{r['paper']:g} | {r['unit']} |")
        return "\n".join(lines) + "\n"
    lines = [f"Over {n} plant seeds (mean ± sd; min–max of the per-seed values):", "",
             "| metric | exohand | min–max | paper | unit | variant |",
             "| --- | --- | --- | --- | --- | --- |"]
    for name in RESULT_METRICS:
        r = results[name]
        paper = "—" if r["paper"] is None else f"{r['paper']:g}"
        lines.append(f"| `{name}` | {_g(r['exohand'])} ± {_g(r['sd'])} | "
                     f"{_g(min(r['seeds']))}–{_g(max(r['seeds']))} | {paper} | {r['unit']} | "
                     f"{_DESCRIPTIONS[name]} |")
    diag = [d for d in DIAGNOSTICS if d[0] in results]
    if diag:
        lines += ["", "Where the errors come from (same runs):", "",
                  "| diagnostic | exohand | min–max | unit | what |",
                  "| --- | --- | --- | --- | --- |"]
        for name, what in diag:
            r = results[name]
            lines.append(f"| `{name}` | {_g(r['exohand'])} ± {_g(r['sd'])} | "
                         f"{_g(min(r['seeds']))}–{_g(max(r['seeds']))} | {r['unit']} | {what} |")
    if any(f"human_{name}" in results for name in RESULT_METRICS):
        lines += ["", "On a human finger (beyond the seed): the same experiments with the exo on "
                  "a finger with passive joint stiffness, on compliant straps "
                  "(`Plant(subject=\"human\")`), beside the testbed finger's:", "",
                  "| metric | human finger | min–max | testbed finger | unit |",
                  "| --- | --- | --- | --- | --- |"]
        for name in RESULT_METRICS:
            h = results.get(f"human_{name}")
            if h is None:
                continue
            lines.append(f"| `{name}` | {_g(h['exohand'])} ± {_g(h['sd'])} | "
                         f"{_g(min(h['seeds']))}–{_g(max(h['seeds']))} | "
                         f"{_g(results[name]['exohand'])} | {h['unit']} |")
    lines += ["", "What holds and what does not, seed by seed (paired: the same plant for both "
              "variants):", ""]
    for better, worse in COMPARISONS:
        a, b = np.array(results[better]["seeds"]), np.array(results[worse]["seeds"])
        diff = a - b
        # A pair within round-off is a tie, not a win: two variants that run the same
        # arithmetic in another order differ by round-off, with a sign that changes between
        # CPUs (the path tasks' two motor-limit readings, whose limits never bind: ≤ 3.9e-14
        # of the value per seed). The smallest real per-seed difference of the comparisons in
        # the 10-seed run of 2026-12-24 is 3.3e-5 of the value; 1e-9 sits between.
        tie = np.abs(diff) <= TIE_RTOL * np.maximum(np.abs(a), np.abs(b))
        unit = results[better]["unit"]
        if tie.all():
            lines.append(f"- `{better}` equals `{worse}` in all {diff.size} seeds to round-off "
                         f"(relative difference ≤ {TIE_RTOL:g}).")
            continue
        k = int(np.sum((diff < 0) & ~tie))
        sd = float(np.std(diff, ddof=1)) if diff.size > 1 else 0.0
        ties = f", equal to round-off in {int(tie.sum())}" if tie.any() else ""
        lines.append(f"- `{better}` is lower than `{worse}` in {k} of {diff.size} seeds{ties} "
                     f"(difference {_g(float(np.mean(diff)))} ± {_g(sd)} {unit}).")
    return "\n".join(lines) + "\n"


# The hand results' tables: per task its measures (metric infix → what it is), in order
_HAND_TABLES = {
    "hand_pinch_force": {
        "rmse_n": "pinch force RMSE (plates' normal force vs commanded)",
        "bias_n": "its constant part (mean error)",
        "demand_rmse_n": "the torque demand's force by the model vs commanded (its posture "
                         "term; the cells' integral)",
        "loop_rmse_n": "the springs' force by the model vs the demand's: the torque loop's "
                       "own error",
        "model_rmse_n": "plates vs the springs' force by the model: the model's error",
        "contact_pct": "samples with a plate in contact",
        "saturated_pct": "steps with a thumb or index motor at its limit"},
    "hand_grasp_hold": {
        "success_pct": "held the whole hold (< 2 cm, < 15°), of the three orientations",
        "held_s": "time held after the release (mean of the three)",
        "force_rmse_n": "pads' contact forces vs the plan's, 0.1 s before the release",
        "contact_pct": "steps after the release with every pad in contact",
        "saturated_pct": "steps with a motor at its limit after the release"},
    "hand_disturbance": {
        "success_pct": "held the whole run (< 2 cm, < 15°), of the six disturbances",
        "held_s": "time held after the release (mean of the six)",
        "force_rmse_n": "pads' contact forces vs the plan's, 0.1 s before the release",
        "contact_pct": "steps after the release with every pad in contact",
        "saturated_pct": "steps with a motor at its limit after the release"},
}
# name → (task, measure, variant) of every metric in the tables
_HAND_ROWS = {f"{task}_{m}_{v}": (task, m, v) for task, measures in _HAND_TABLES.items()
              for v in VARIANTS[task] for m in measures}
HAND_RESULT_METRICS = tuple(_HAND_ROWS)
_HAND_VARIANTS = {"chain": "through the exo's force chain (the interaction model)",
                  "no_interaction": "exo torques = finger torques (no interaction model)",
                  "chain_sensor": "the chain + the load cells' integral loop",
                  "no_interaction_sensor": "no interaction model + the load cells' loop",
                  "chain_calibrated": "the chain on drives fitted to a calibration run"}


def hand_markdown(results: dict[str, dict[str, Any]]) -> str:
    """The hand results page's block (``reproduce --hand``): both hands, every variant."""
    n = len(results[HAND_RESULT_METRICS[0]]["seeds"])
    lines = [f"Over {n} plant seeds (mean ± sd; min–max of the per-seed values), the testbed "
             "hand (mechanical finger joints, rigid attachments) beside the human hand "
             "(straps, passive joint stiffness):"]
    task = None
    for name, (t, measure, variant) in _HAND_ROWS.items():
        if t != task:
            task = t
            lines += ["", f"**`{task}`**", "",
                      "| metric | testbed hand | min–max | human hand | min–max | unit | what |",
                      "| --- | --- | --- | --- | --- | --- | --- |"]
        cols = []
        for r in (results.get(name), results.get(f"human_{name}")):  # (absent: no run made it)
            cols += (["—", "—"] if r is None else
                     [f"{_g(r['exohand'])} ± {_g(r['sd'])}",
                      f"{_g(min(r['seeds']))}–{_g(max(r['seeds']))}"])
        lines.append(f"| `{name}` | {' | '.join(cols)} | {_unit(name)} | "
                     f"{_HAND_TABLES[task][measure]}; {_HAND_VARIANTS[variant]} |")
    return "\n".join(lines) + "\n"


def write_figures(job_results: list[JobResult], out_dir: str | Path) -> list[Path]:
    """Figures after the seed's Figs. 13–17 and 2b, every seed drawn (:mod:`exohand.viz.plots`)."""
    from ..viz.plots import testbed_figures

    return testbed_figures(job_results, Path(out_dir))
