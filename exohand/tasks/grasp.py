"""Running a grasp task (``kind = "grasp"``, parsed by :mod:`exohand.grasp.task`).

:func:`run_grasp_task` plans the task's grasps and evaluates the best ones in every hand
orientation; :meth:`GraspTaskResult.save` writes ``grasps.json`` (everything, SI),
``grasps.csv`` (one row per ranked plan) and figures. The format is in ``tasks/README.md``.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._io import atomic_text, json_text, out_folder
from ..grasp.task import G, GraspTask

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
        (:class:`~exohand.grasp.ForceDistribution` at ``task.mass``), ``heaviest_mass`` [kg]
        (None with ``exo = "none"``: no actuator limit binds) and ``limit`` (what binds just
        above it).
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
                row[f"{slug}_feasible"] = None if e is None else e["forces"].feasible
                row[f"{slug}_heaviest_g"] = (None if e is None or e["heaviest_mass"] is None
                                             else 1e3 * e["heaviest_mass"])
                row[f"{slug}_limit"] = None if e is None else "; ".join(e["limit"][:1])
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
                    name: {"heaviest_mass_kg": e["heaviest_mass"], "limit": list(e["limit"]),
                           **_forces_json(e["forces"])}
                    for name, e in self.evaluations[rank].items()}
            plans.append(entry)
        return {"task": t.name, "description": t.description, "fingers": list(t.fingers),
                "exo": t.exo, "object": {"shape": type(t.obj).__name__.lower(),
                                         "mass_kg": t.mass, "mu": t.mu,
                                         "T_hand_object": np.asarray(t.obj.pose).tolist()},
                "orientations": {o.name: list(o.gravity) for o in t.orientations},
                "kept": len(self.plans), "rejected": dict(self.plans.rejected),
                "why": self.plans.why, "plans": plans}

    def save(self, out_dir: str | Path, *, figures: bool = True) -> list[Path]:
        """Write ``grasps.json``, ``grasps.csv`` and (optionally) figures; return the files.

        Each file goes to a temporary name and is renamed into place (atomic).
        """
        out, figures = out_folder(out_dir, figures)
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


def _forces_json(fd) -> dict:
    return {"feasible": fd.feasible, "binding": list(fd.binding),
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
    from ..grasp.forces import distribute_forces, gravity_wrench, heaviest_object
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
    first = np.asarray(task.orientations[0].gravity)
    poses = task.object_poses()
    kept, rejected = [], {}
    for k, T in enumerate(poses):
        plans = _plan_grasps(hand, task.obj.placed(T), task.fingers, hand_exo, task.mu,
                             task.mass, first, task.samples if samples is None else samples,
                             task.seed + k, 0.3, task.cone, None, None, 0,
                             task.contact_model, task.torsion, task.human_budget)
        kept += plans
        for why, n in plans.rejected.items():
            rejected[why] = rejected.get(why, 0) + n
        if progress is not None:
            progress(k + 1, len(poses))
    kept.sort(key=lambda p: -p.score)  # stable: ties keep the pose and sample order
    evaluations = []
    for plan in kept[: task.keep]:
        R = plan.T_hand_object[:3, :3]
        per = {}
        for o in task.orientations:
            g_hand = np.asarray(o.gravity)
            # Without an exo there are no actuator limits, so the links' weight cannot bind.
            options = {} if hand_exo is None else {
                "hand_exo": hand_exo, "q": plan.q, "T_hand_object": plan.T_hand_object,
                "gravity_hand": G * g_hand, "human_budget": task.human_budget}
            forces = distribute_forces(plan.contacts, gravity_wrench(task.mass, R.T @ g_hand),
                                       **options)
            if hand_exo is None:  # no actuator limits: no heaviest object (any mass is held)
                mass, binding = None, ()
            else:
                mass, limit = heaviest_object(plan.contacts, R.T @ g_hand, **options)
                binding = limit.binding
            per[o.name] = {"forces": forces, "heaviest_mass": mass, "limit": binding}
        evaluations.append(per)
    best = kept[: task.keep]
    if best:  # the first orientation's heaviest mass on the plan itself, as plan_grasps does
        best = [p._replace(heaviest_mass=e[task.orientations[0].name]["heaviest_mass"],
                           limit=e[task.orientations[0].name]["limit"])
                for p, e in zip(best, evaluations, strict=True)]
    return GraspTaskResult(task, GraspPlans(best + kept[task.keep:], rejected), evaluations,
                           hand, hand_exo)
