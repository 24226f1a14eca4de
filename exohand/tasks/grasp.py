"""Running a grasp task (``kind = "grasp"``, parsed by :mod:`exohand.grasp.task`).

A grasp task names the fingers of the grasp, the object (a shipped everyday object, a
primitive or a mesh file, with its mass and friction), its pose in the hand frame, optionally a
box of object positions to search, the planner's settings, and a set of hand orientations
(gravity in the hand frame [m/s²]). Running it (:func:`run_grasp_task`) plans grasps at every
searched object pose (:func:`~exohand.grasp.plan_grasps`, ranked under the first
orientation), then evaluates the best ``keep`` plans in **every** orientation: the contact
forces that hold the object there under each disturbance
(:func:`~exohand.grasp.distribute_forces`, with the finger and exo links' weight in that
orientation) and the grasp's capacity (:func:`~exohand.grasp.capacity`: the heaviest object
held under gravity and the six disturbances, what binds and in which direction).
:meth:`GraspTaskResult.save` writes ``grasps.json`` (everything, SI), ``grasps.csv`` (one row
per ranked plan) and figures. The format is in ``tasks/README.md``.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._io import atomic_text, json_text
from ..grasp.task import GraspTask

__all__ = ["GraspTaskResult", "run_grasp_task"]


# ---------------------------------------------------------------------- running
@dataclass
class GraspTaskResult:
    """What :func:`run_grasp_task` found.

    Attributes
    ----------
    task : GraspTask
        What was run.
    plans : GraspPlans
        Every kept plan over the searched poses, best first (``.why`` says what was rejected).
    evaluations : list of dict
        For each of the best ``task.keep`` plans, per orientation name: ``forces``
        (:class:`~exohand.grasp.GraspForces` at ``task.mass``: per disturbance) and
        ``capacity`` (:class:`~exohand.grasp.Capacity`; with ``exo = "none"`` the human's
        budget bounds it).
    hand, hand_exo :
        The hand and its exoskeleton (None with ``exo = "none"``).
    """

    task: GraspTask
    plans: Any
    evaluations: list
    hand: Any
    hand_exo: Any

    @property
    def best(self):
        """The best plan, or None."""
        return self.plans[0] if self.plans else None

    def summary(self) -> list[dict]:
        """One row per ranked plan: rank, score, quality, and per orientation the result."""
        rows = []
        for rank, plan in enumerate(self.plans):
            row = {"rank": rank + 1, "score": plan.score,
                   "epsilon_l1": plan.quality["epsilon_l1"],
                   "isotropy": plan.quality["isotropy"],
                   "manipulability": plan.quality["manipulability"],
                   "clearance_mm": 1e3 * plan.clearance,
                   "transmission_margin_deg": (None if plan.transmission is None
                                               else math.degrees(plan.transmission)),
                   "object_x_mm": 1e3 * plan.T_hand_object[0, 3],
                   "object_y_mm": 1e3 * plan.T_hand_object[1, 3],
                   "object_z_mm": 1e3 * plan.T_hand_object[2, 3],
                   "max_ik_error_m": max(plan.ik_errors.values())}
            evaluation = self.evaluations[rank] if rank < len(self.evaluations) else None
            for o in self.task.orientations:
                slug = o.name.replace(" ", "_")
                e = None if evaluation is None else evaluation[o.name]
                cap = None if e is None else e["capacity"]
                row[f"{slug}_feasible"] = None if e is None else e["forces"].feasible
                row[f"{slug}_capacity_g"] = None if cap is None else 1e3 * cap.mass
                row[f"{slug}_direction"] = None if cap is None else cap.direction
                row[f"{slug}_limit"] = None if cap is None else "; ".join(cap.binding[:1])
            rows.append(row)
        return rows

    def to_json(self) -> dict:
        """Everything, SI, JSON-ready."""
        t = self.task
        plans = []
        for rank, plan in enumerate(self.plans):
            entry = {
                "rank": rank + 1, "score": plan.score,
                "q_rad": {f: np.asarray(v).tolist() for f, v in plan.q.items()},
                "T_hand_object": np.asarray(plan.T_hand_object).tolist(),
                "contacts": [{"finger": c.finger, "point_m": c.point.tolist(),
                              "normal": c.normal.tolist(), "mu": c.mu, "model": c.model,
                              "torsion_m": c.torsion} for c in plan.contacts],
                "quality": dict(plan.quality), "ik_errors_m": dict(plan.ik_errors),
                "normal_angles_rad": dict(plan.normal_angles), "clearance_m": plan.clearance,
                "transmission_margin_rad": plan.transmission}
            if rank < len(self.evaluations):
                entry["orientations"] = {
                    name: {"capacity": _capacity_json(e["capacity"]),
                           "disturbances": {d: _forces_json(fd)
                                            for d, fd in e["forces"].items()}}
                    for name, e in self.evaluations[rank].items()}
            plans.append(entry)
        return {"task": t.name, "description": t.description, "fingers": list(t.fingers),
                "exo": t.exo, "object": {"shape": type(t.obj).__name__.lower(),
                                         "mass_kg": t.mass, "mu": t.mu,
                                         "com_m": np.asarray(t.obj.com).tolist(),
                                         "T_hand_object": np.asarray(t.T_hand_object).tolist()},
                "orientations": {o.name: list(o.gravity) for o in t.orientations},
                "kept": len(self.plans), "rejected": dict(self.plans.rejected),
                "why": self.plans.why, "plans": plans}

    def save(self, out_dir: str | Path, *, figures: bool = True) -> list[Path]:
        """Write ``grasps.json``, ``grasps.csv`` and (optionally) figures; return the files.

        Each file goes to a temporary name and is renamed into place (atomic).
        """
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        files = [atomic_text(out / "grasps.json", json_text(self.to_json(), "grasps.json"))]
        rows = self.summary()
        buffer = io.StringIO()
        columns = list(rows[0]) if rows else ["rank"]
        writer = csv.DictWriter(buffer, fieldnames=columns, lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
        files.append(atomic_text(out / "grasps.csv", buffer.getvalue()))
        if figures and self.best is not None:
            from ..viz.plots import grasp_figures

            files += grasp_figures(self, out)
        return files


def _capacity_json(cap) -> dict:
    """A Capacity as JSON: inf (nothing bounds it) as None, with ``unbounded`` saying so."""
    def kg(v):
        return None if v is None or math.isinf(v) else float(v)

    return {"mass_kg": kg(cap.mass), "unbounded": math.isinf(cap.mass),
            "range_kg": None if cap.range is None else [kg(v) for v in cap.range],
            "binding": list(cap.binding), "direction": cap.direction}


def _forces_json(fd) -> dict:
    return {"feasible": fd.feasible, "margin": fd.margin, "binding": list(fd.binding),
            "contact_forces_N": np.asarray(fd.forces).tolist(), "residual": fd.residual,
            "friction_margins_N": np.asarray(fd.friction_margins).tolist(),
            "tau_finger_Nm": {f: np.asarray(v).tolist() for f, v in fd.tau_finger.items()},
            "tau_exo_Nm": {f: np.asarray(v).tolist() for f, v in fd.tau_exo.items()},
            "torque_margins_Nm": dict(fd.torque_margins),
            "motors_rad": {f: [m.motor for m in cmds] for f, cmds in fd.commands.items()},
            "status": fd.status}


def run_grasp_task(task: GraspTask, *, hand=None, samples: int | None = None,
                   progress=None) -> GraspTaskResult:
    """Plan the task's grasps over its object poses and evaluate the best in every orientation.

    Parameters
    ----------
    task : GraspTask
        The task.
    hand : Hand, optional
        Default: :meth:`Hand.default`.
    samples : int, optional
        Override the planner's warm starts per pose.
    progress : callable(done, total), optional
        Called after each object pose.

    Returns
    -------
    GraspTaskResult
    """
    from .._validate import bounded_int, instance
    from ..exo.hand_exo import HandExo
    from ..grasp.forces import capacity, distribute_forces
    from ..grasp.planner import MAX_SAMPLES, SAMPLE_SECONDS, GraspPlans, _plan_grasps
    from ..hand.hand import Hand

    instance(task, GraspTask, "task", "a GraspTask (exohand.tasks.load of a grasp task)")
    hand = Hand.default() if hand is None else instance(hand, Hand, "hand", "an exohand.Hand")
    if samples is not None:
        samples = bounded_int(samples, "samples", lo=1, hi=MAX_SAMPLES,
                              cost=f"≈ {SAMPLE_SECONDS:g} s each, per object pose")
    for f in task.fingers:
        hand.finger(f)  # a hand without the task's fingers fails here, not mid-run
    hand_exo = None if task.exo == "none" else HandExo.maestro(hand, mode=task.exo)
    limits = hand if hand_exo is None else hand_exo  # without an exo: the human's budget
    first = np.asarray(task.orientations[0].gravity)
    poses = task.object_poses()
    kept, rejected = [], {}
    for k, T in enumerate(poses):
        plans = _plan_grasps(hand, task.obj, T, task.fingers, hand_exo, task.mu, first,
                             task.samples if samples is None else samples, task.seed + k, 0.3,
                             task.cone, None, None, 0, task.contact_model, task.torsion,
                             task.human_budget)
        kept += plans
        for why, n in plans.rejected.items():
            rejected[why] = rejected.get(why, 0) + n
        if progress is not None:
            progress(k + 1, len(poses))
    kept.sort(key=lambda p: -p.score)  # stable: ties keep the pose and sample order
    evaluations = []
    com = task.obj.com
    for plan in kept[: task.keep]:
        per = {}
        for o in task.orientations:
            options = {"gravity": np.asarray(o.gravity), "com": com, "hand_exo": limits,
                       "q": plan.q, "T_hand_object": plan.T_hand_object,
                       "human_budget": task.human_budget, "point": plan.sites or "pad"}
            per[o.name] = {"forces": distribute_forces(plan.contacts, mass=task.mass,
                                                       **options),
                           "capacity": capacity(plan.contacts, **options)}
        evaluations.append(per)
    best = kept[: task.keep]
    if best:  # the first orientation's capacity on the plan itself, as plan_grasps does
        best = [p._replace(capacity=e[task.orientations[0].name]["capacity"])
                for p, e in zip(best, evaluations, strict=True)]
    return GraspTaskResult(task, GraspPlans(best + kept[task.keep:], rejected), evaluations,
                           hand, hand_exo)
