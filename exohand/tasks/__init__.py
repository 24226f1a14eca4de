"""Manipulation tasks as data (``tasks/*.toml``): load, run, measure, save.

Three kinds of task file, each with its own parser and runner:

- ``kind = "fingertip_path"`` (:mod:`.fingertip_path`): a fingertip path on a surface carried
  down the quasi-static chain and back, as the seed does in §III;
- ``kind = "testbed"`` (:mod:`exohand.testbed.task`, run by :mod:`.testbed`): one of the seed's
  experiments (§IV–V) with its controllers on the testbed plant;
- ``kind = "grasp"`` (:mod:`exohand.grasp.task`, run by :mod:`.grasp`): grasp planning.

The format is documented in ``tasks/README.md``. :func:`load` checks every key and value and
names the file, the key and the expected form on any error.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

from .._io import read_task_file, task_names
from .._validate import positive
from ..errors import InvalidInputError
from ..grasp.task import GraspTask, parse_grasp_task
from ..hand.hand import Hand
from ..testbed.task import TestbedTask, parse_testbed_task
from .fingertip_path import FingertipPathTask, TaskResult, parse_fingertip_path, run_fingertip_path
from .grasp import GraspTaskResult, run_grasp_task
from .testbed import TestbedResult, run_testbed_task

__all__ = ["FingertipPathTask", "GraspTask", "GraspTaskResult", "TaskResult", "TestbedResult",
           "TestbedTask", "load", "names", "run"]


def names() -> tuple[str, ...]:
    """Names of the shipped tasks."""
    return task_names()


def load(name_or_path: str | os.PathLike) -> FingertipPathTask | TestbedTask | GraspTask:
    """Load a task by name (from ``tasks/``) or from a ``.toml`` path.

    Raises
    ------
    InvalidInputError
        Unknown task, unreadable TOML, unknown key, missing key or bad value; the message
        names the file, the key and the expected form.
    """
    data, path = read_task_file(name_or_path)
    kind = data.get("kind")
    if kind == "testbed":
        return parse_testbed_task(data, str(path))
    if kind == "grasp":
        return parse_grasp_task(data, str(path), Hand.default().finger_names)
    return parse_fingertip_path(data, str(path))


def run(task: FingertipPathTask | TestbedTask | GraspTask | str | Path, *,
        hand: Hand | None = None, progress: Callable[[int, int], None] | None = None,
        duration: float | None = None) -> TaskResult | TestbedResult | GraspTaskResult:
    """Run a task of any kind and return its result (``result.save(out_dir)`` writes it).

    A fingertip-path task runs :func:`.fingertip_path.run_fingertip_path`; a testbed task its
    protocol with the seed's controllers on the plant (:func:`.testbed.run_testbed_task`;
    ``hand`` does not apply); a grasp task plans and evaluates its grasps
    (:func:`.grasp.run_grasp_task`; ``duration`` does not apply).

    Parameters
    ----------
    task : task or str or Path
        The task, or a name/path for :func:`load`.
    hand : Hand, optional
        Whose fingers to use (default :meth:`Hand.default`).
    progress : callable, optional
        Called with (steps done, total).
    duration : float, optional
        Shortens a fingertip-path or testbed task [s].
    """
    if isinstance(task, (str, os.PathLike)):
        task = load(task)
    if duration is not None:
        duration = positive(duration, "duration", "s")
    if isinstance(task, TestbedTask):
        return run_testbed_task(task, duration, progress)
    if isinstance(task, GraspTask):
        if duration is not None:
            raise InvalidInputError(f"duration does not apply to the grasp task '{task.name}'")
        return run_grasp_task(task, hand=hand, progress=progress)
    if isinstance(task, FingertipPathTask):
        return run_fingertip_path(task, hand=hand, progress=progress, duration=duration)
    raise InvalidInputError(f"task must be a task, a task name or a .toml path, got {task!r}")

