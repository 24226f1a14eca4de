"""Manipulation tasks as data (``tasks/*.toml``): load, run, measure, save.

A task file names a finger, a fingertip path (a circle or a line on a plane), the distal
orientation held along it and the force the fingertip exerts, plus timing; the format is
documented in ``tasks/README.md``. :func:`load` checks every key and value and names the file,
the key and the expected form on any error. :func:`run` carries each sample down the
quasi-static chain (:mod:`exohand.exo.statics`) and back up through the forward models, as the
seed does in §III, and returns the traces and their metrics.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._io import EXPECTED, atomic_text, check, dotted, json_text, out_folder, within
from .._validate import bounded_int, instance, positive, unit_vector
from ..errors import InvalidInputError
from ..exo.modules import FingerExo
from ..exo.statics import exo_to_fingertip, fingertip_to_exo
from ..hand.hand import Hand
from ..hand.ik import DEFAULT_WEIGHTS

__all__ = ["MAX_SAMPLES", "FingertipPathTask", "TaskResult", "parse_fingertip_path",
           "run_fingertip_path"]

# Samples of a path, checked before any work (issue 19): ≈ 1 ms each here (the finger IK, the
# chain down and back), so the bound is about two minutes. (The duration only stamps them.)
MAX_SAMPLES = 100_000
SAMPLE_MS = 1.0
_MAX_DURATION = 1e6  # [s]



@dataclass(frozen=True)
class FingertipPathTask:
    """A fingertip path on a plane, with a held distal orientation and a fingertip force.

    All quantities SI, in the finger base frame (x distal, y palmar, z radial).

    Attributes
    ----------
    name, description : str
        Identification.
    finger : str
        ``"index"`` or ``"middle"``.
    shape : str
        ``"circle"`` (``size`` is the diameter) or ``"line"`` (``size`` is the length, along
        ``direction``).
    center : ndarray, shape (3,)
        Centre of the circle or midpoint of the line [m].
    size : float
        Diameter or length [m].
    plane_normal : ndarray, shape (3,)
        Unit normal of the surface, pointing out of it towards the finger.
    direction : ndarray, shape (3,)
        In-plane unit vector: the line's direction, or where the circle starts.
    revolutions : float
        Turns of the circle, or back-and-forth strokes of the line.
    distal_flexion : float
        θ_total held along the path [rad].
    normal_force : float
        Force pressed into the surface [N].
    friction_coefficient : float
        Tangential force along the motion per unit normal force [-] (0: frictionless).
    duration : float
        [s].
    samples : int
        Number of samples over the duration.
    weights : tuple of float
        Eq. 10 IK weights.
    source : str
        Where the task came from (file path).
    """

    name: str
    description: str
    finger: str
    shape: str
    center: np.ndarray
    size: float
    plane_normal: np.ndarray
    direction: np.ndarray
    revolutions: float
    distal_flexion: float
    normal_force: float
    friction_coefficient: float
    duration: float
    samples: int
    weights: tuple[float, float, float, float] = DEFAULT_WEIGHTS
    source: str = ""

    def with_samples(self, samples: int) -> FingertipPathTask:
        """The same task with another sample count (e.g. a short test run)."""
        from dataclasses import replace

        samples = bounded_int(samples, "samples", lo=2, hi=MAX_SAMPLES,
                              cost=f"≈ {SAMPLE_MS:g} ms each: ≈ "
                                   f"{MAX_SAMPLES * SAMPLE_MS / 60e3:.0f} min at the bound")
        return replace(self, samples=int(samples))

    def times(self) -> np.ndarray:
        """Sample times [s], (samples,)."""
        return np.linspace(0.0, self.duration, self.samples)

    def path(self) -> tuple[np.ndarray, np.ndarray]:
        """Desired fingertip positions [m] and unit velocity directions, each (samples, 3)."""
        s = np.linspace(0.0, 1.0, self.samples)
        u = self.direction
        v = np.cross(self.plane_normal, u)
        if self.shape == "circle":
            phase = 2.0 * np.pi * self.revolutions * s
            r = 0.5 * self.size
            pos = self.center + r * (np.cos(phase)[:, None] * u + np.sin(phase)[:, None] * v)
            vel = -np.sin(phase)[:, None] * u + np.cos(phase)[:, None] * v
        else:
            phase = 2.0 * np.pi * self.revolutions * s
            offset = 0.5 * self.size * np.sin(phase)  # back and forth through the midpoint
            pos = self.center + offset[:, None] * u
            vel = np.sign(np.cos(phase))[:, None] * u
        return pos, vel

    def forces(self) -> np.ndarray:
        """Desired fingertip force [N] at each sample, (samples, 3).

        The normal push into the surface plus friction × normal force along the motion.
        """
        _, vel = self.path()
        return (-self.normal_force * self.plane_normal
                + self.friction_coefficient * self.normal_force * vel)


@dataclass
class TaskResult:
    """Traces and metrics of a task run.

    Attributes
    ----------
    task : FingertipPathTask
        What was run.
    traces : dict of str to ndarray
        Column name (SI unit in the name) to values, one row per sample.
    metrics : dict of str to float
        Validation figures (see :func:`run`).
    joint_names, exo_joint_names : tuple of str
        Names used in the trace columns.
    """

    task: FingertipPathTask
    traces: dict[str, np.ndarray]
    metrics: dict[str, Any]
    joint_names: tuple[str, ...] = field(default=())
    exo_joint_names: tuple[str, ...] = field(default=())

    def save(self, out_dir: str | Path, *, figures: bool = True) -> Path:
        """Write ``traces.csv``, ``metrics.json`` and (optionally) figures; return the folder.

        Files are written to temporary names and renamed into place (atomic).
        """
        out, figures = out_folder(out_dir, figures)
        columns = list(self.traces)
        rows = np.stack([self.traces[c] for c in columns], axis=1)
        tmp = out / ".traces.csv.tmp"
        with open(tmp, "w", newline="", encoding="utf-8") as fh:
            writer = csv.writer(fh)
            writer.writerow(columns)
            writer.writerows([[repr(float(v)) for v in row] for row in rows])
        os.replace(tmp, out / "traces.csv")  # atomic: never a truncated traces.csv
        atomic_text(out / "metrics.json", json_text(self.metrics, "metrics.json"))
        if figures:
            from ..viz.plots import task_figures

            task_figures(self, out)
        return out
















# (key, kind, required, default): kinds below. Units are in the key names.
_SCHEMA: dict[str, list[tuple[str, str, bool, Any]]] = {
    "": [("name", "str", True, None), ("description", "str", False, ""),
         ("kind", "kind", True, None), ("finger", "finger", True, None),
         ("duration_s", "positive", True, None), ("samples", "count", True, None)],
    "path": [("shape", "shape", True, None), ("center_m", "vector", True, None),
             ("size_m", "positive", True, None), ("plane_normal", "unit", True, None),
             ("direction", "unit", True, None), ("revolutions", "positive", False, 1.0)],
    "orientation": [("distal_flexion_deg", "number", True, None)],
    "force": [("normal_N", "nonnegative", True, None),
              ("friction_coefficient", "nonnegative", False, 0.0)],
    "ik": [("weights", "weights", False, list(DEFAULT_WEIGHTS))],
}


# Ranges per key (the file's units): far past any finger, short of overflows and of the IK's
# own bounds (the distal flexion within ±2π).
_RANGES = {"duration_s": (0.0, _MAX_DURATION, "s"), "samples": (2, MAX_SAMPLES, ""),
           "path.center_m": (-1.0, 1.0, "m"), "path.size_m": (0.0, 1.0, "m"),
           "path.plane_normal": (-1e6, 1e6, ""), "path.direction": (-1e6, 1e6, ""),
           "path.revolutions": (0.0, 1e3, ""),
           "orientation.distal_flexion_deg": (-360.0, 360.0, "deg"),
           "force.normal_N": (0.0, 100.0, "N"), "force.friction_coefficient": (0.0, 10.0, ""),
           "ik.weights": (0.0, 1e12, "")}


def parse_fingertip_path(data: dict, source: str) -> FingertipPathTask:
    """A fingertip-path task from its TOML table (``source`` names the file in errors)."""
    values: dict[str, Any] = {}
    for section, keys in _SCHEMA.items():
        table = data if section == "" else data.get(section)
        where = f"[{section}]" if section else "the top level"
        if table is None:
            if any(required for _, _, required, _ in keys):
                raise InvalidInputError(f"{source}: missing table [{section}]")
            table = {}
        if not isinstance(table, dict):
            raise InvalidInputError(f"{source}: [{section}] must be a table")
        allowed = {k for k, *_ in keys} | ({s for s in _SCHEMA if s} if section == "" else set())
        for key in table:
            if key not in allowed:
                raise InvalidInputError(
                    f"{source}: unknown key '{dotted(section, key)}' in {where}; expected one "
                    f"of: {', '.join(sorted(allowed))}")
        for key, kind, required, default in keys:
            key_path = dotted(section, key)
            if key not in table:
                if required:
                    raise InvalidInputError(
                        f"{source}: missing key '{key_path}' ({EXPECTED[kind]})")
                values[key_path] = default
                continue
            values[key_path] = check(table[key], kind, key_path, source)
            if key_path in _RANGES:
                lo, hi, unit = _RANGES[key_path]
                within(values[key_path], lo, hi, key_path, source, unit)
    normal = _unit(values["path.plane_normal"])
    direction = np.asarray(values["path.direction"], dtype=float)
    direction = direction - normal * float(direction @ normal)  # project into the plane
    if np.linalg.norm(direction) < 1e-9:
        raise InvalidInputError(
            f"{source}: 'path.direction' must not be parallel to 'path.plane_normal'")
    return FingertipPathTask(
        name=values["name"], description=values["description"], finger=values["finger"],
        shape=values["path.shape"], center=np.asarray(values["path.center_m"], dtype=float),
        size=values["path.size_m"], plane_normal=normal, direction=_unit(direction),
        revolutions=values["path.revolutions"],
        distal_flexion=math.radians(values["orientation.distal_flexion_deg"]),
        normal_force=values["force.normal_N"],
        friction_coefficient=values["force.friction_coefficient"],
        duration=values["duration_s"], samples=values["samples"],
        weights=tuple(float(w) for w in values["ik.weights"]), source=source)








def _unit(v) -> np.ndarray:
    return unit_vector(v, 3, "direction")  # the plain v / |v|, overflow-safe


# ---------------------------------------------------------------------- running
def run_fingertip_path(task: FingertipPathTask, *, hand: Hand | None = None,
                       progress: Callable[[int, int], None] | None = None,
                       duration: float | None = None) -> TaskResult:
    """Run a fingertip-path task through the quasi-static chain (seed §III).

    For every sample: finger IK (warm-started from the previous sample) → exo angles →
    finger torques J_fᵀ f → exo torques; then back: exo angles → finger angles → fingertip, and
    exo torques → finger torques → fingertip force (Eq. 3).

    Metrics: ``max_position_error_m`` and ``max_force_error_N`` (forward models vs desired, the
    seed's validation), ``max_plane_error_m`` and ``max_path_error_m`` (simulated points' distance
    to the surface plane and to the circle or line), ``max_unbalanced_torque_Nm``,
    ``ik_converged_fraction``, ``max_ik_position_error_m``, ``max_ik_flexion_error_rad``, and the
    ranges of finger and exo angles and torques.

    Parameters
    ----------
    task : FingertipPathTask
        The task.
    hand : Hand, optional
        Whose finger to use (default :meth:`Hand.default`).
    progress : callable, optional
        Called with (samples done, total).
    duration : float, optional
        Shortens the task [s].
    """
    instance(task, FingertipPathTask, "task",
             "a FingertipPathTask (exohand.tasks.load of a fingertip-path task)")
    if duration is not None:
        from dataclasses import replace

        duration = positive(duration, "duration", "s")
        if duration > _MAX_DURATION:
            raise InvalidInputError(f"duration must be at most {_MAX_DURATION:g} s, got "
                                    f"{duration!r}")
        task = replace(task, duration=duration)
    if hand is not None and not isinstance(hand, Hand):
        raise InvalidInputError(f"hand must be an exohand.Hand, got {hand!r}")
    finger = (hand or Hand.default()).finger(task.finger)
    exo = FingerExo.maestro(finger)
    pos_des, _ = task.path()
    f_des = task.forces()
    n = task.samples
    qf_ik, qe, tau_f_des, tau_exo = (np.zeros((n, 4)) for _ in range(4))
    qf_sim, tau_f_sim = np.zeros((n, 4)), np.zeros((n, 4))
    pos_sim, f_sim = np.zeros((n, 3)), np.zeros((n, 3))
    unbalanced, ik_pos, ik_flex, converged = (np.zeros(n) for _ in range(4))
    q_prev = None
    for k in range(n):
        sample = fingertip_to_exo(exo, pos_des[k], distal_flexion=task.distal_flexion,
                                  force=f_des[k], weights=task.weights, q0=q_prev, strict=False)
        back = exo_to_fingertip(exo, sample.qe, sample.tau_exo)
        qf_ik[k], qe[k], tau_f_des[k], tau_exo[k] = (sample.qf, sample.qe, sample.tau_f,
                                                     sample.tau_exo)
        qf_sim[k], pos_sim[k], tau_f_sim[k], f_sim[k] = (back.qf, back.position, back.tau_f,
                                                         back.force)
        unbalanced[k] = back.unbalanced_torque
        ik_pos[k], ik_flex[k] = sample.ik.position_error, sample.ik.flexion_error
        converged[k] = sample.ik.converged
        q_prev = sample.qf
        if progress is not None:
            progress(k + 1, n)
    traces = _traces(task, finger.joint_names, exo.joint_names, pos_des, pos_sim, qf_ik,
                     qf_sim, qe, tau_f_des, tau_f_sim, tau_exo, f_des, f_sim)
    rel = pos_sim - task.center
    plane = np.abs(rel @ task.plane_normal)
    if task.shape == "circle":
        in_plane = rel - np.outer(rel @ task.plane_normal, task.plane_normal)
        path_err = np.abs(np.linalg.norm(in_plane, axis=1) - 0.5 * task.size)
    else:
        along = rel @ task.direction
        path_err = np.linalg.norm(rel - np.outer(along, task.direction), axis=1)
        path_err = np.maximum(path_err, np.maximum(np.abs(along) - 0.5 * task.size, 0.0))
    metrics = {
        "task": task.name,
        "samples": n,
        "max_position_error_m": float(np.max(np.linalg.norm(pos_sim - pos_des, axis=1))),
        "max_force_error_N": float(np.max(np.linalg.norm(f_sim - f_des, axis=1))),
        "max_plane_error_m": float(np.max(plane)),
        "max_path_error_m": float(np.max(path_err)),
        "max_finger_angle_error_rad": float(np.max(np.abs(qf_sim - qf_ik))),
        "max_finger_torque_error_Nm": float(np.max(np.abs(tau_f_sim - tau_f_des))),
        "max_unbalanced_torque_Nm": float(np.max(unbalanced)),
        "ik_converged_fraction": float(np.mean(converged)),
        "max_ik_position_error_m": float(np.max(ik_pos)),
        "max_ik_flexion_error_rad": float(np.max(ik_flex)),
        "finger_angle_range_rad": _ranges(finger.joint_names, qf_ik),
        "exo_angle_range_rad": _ranges(exo.joint_names, qe),
        "finger_torque_range_Nm": _ranges(finger.joint_names, tau_f_des),
        "exo_torque_range_Nm": _ranges(exo.joint_names, tau_exo),
    }
    return TaskResult(task, traces, metrics, finger.joint_names, exo.joint_names)




def _ranges(names, values) -> dict[str, list[float]]:
    return {n: [float(values[:, i].min()), float(values[:, i].max())]
            for i, n in enumerate(names)}


def _traces(task, joints, exo_joints, pos_des, pos_sim, qf_ik, qf_sim, qe, tau_des, tau_sim,
            tau_exo, f_des, f_sim) -> dict[str, np.ndarray]:
    out = {"t_s": task.times()}
    for i, a in enumerate("xyz"):
        out[f"{a}_des_m"] = pos_des[:, i]
        out[f"{a}_sim_m"] = pos_sim[:, i]
    for i, j in enumerate(joints):
        out[f"{j}_ik_rad"] = qf_ik[:, i]
        out[f"{j}_sim_rad"] = qf_sim[:, i]
    for i, j in enumerate(exo_joints):
        out[f"{j}_rad"] = qe[:, i]
    for i, j in enumerate(joints):
        out[f"tau_{j}_des_Nm"] = tau_des[:, i]
        out[f"tau_{j}_sim_Nm"] = tau_sim[:, i]
    for i, j in enumerate(exo_joints):
        out[f"tau_{j}_Nm"] = tau_exo[:, i]
    for i, a in enumerate("xyz"):
        out[f"f{a}_des_N"] = f_des[:, i]
        out[f"f{a}_sim_N"] = f_sim[:, i]
    return out
