"""Run a testbed task (``kind = "testbed"``): its protocol on the plant, metrics, traces, figures.

:func:`run_testbed_task` runs the task's protocol with every controller variant on one plant
seed (:func:`exohand.testbed.experiments.run_protocol`) and returns a :class:`TestbedResult`,
whose :meth:`~TestbedResult.save` writes ``metrics.json``, ``traces.npz`` and the protocol's
figure. The task file format is documented in ``tasks/README.md``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._io import atomic_text, json_text, out_folder
from .._validate import instance, positive
from ..errors import InvalidInputError
from ..testbed.task import MAX_DURATION, TestbedTask, min_duration

__all__ = ["TestbedResult", "run_testbed_task"]


@dataclass
class TestbedResult:
    """Metrics and traces of a testbed task (``kind = "testbed"``) run by :func:`run`.

    Attributes
    ----------
    task : exohand.testbed.task.TestbedTask
        What was run.
    metrics : dict of str to float
        The protocol's metrics (see :func:`exohand.testbed.experiments.run_protocol`).
    traces : dict of str to ndarray
        Time series, SI, units in the names (arrays of different lengths, so saved as
        ``traces.npz``); a hand-plant run's also holds its replay (``<variant>/frames_*``:
        :func:`exohand.testbed.hand_experiments.stack_frames`, joint names as strings).
    run : exohand.testbed.experiments.ProtocolResult
        The protocol result itself (for :func:`exohand.testbed.experiments.write_figures`).
    """

    __test__ = False  # not a pytest test class

    task: Any
    metrics: dict[str, Any]
    traces: dict[str, np.ndarray]
    run: Any

    def save(self, out_dir: str | Path, *, figures: bool = True) -> Path:
        """Write ``metrics.json``, ``traces.npz`` and (optionally) figures; return the folder.

        Each file is written to a temporary name and renamed into place, so an interrupted
        save never leaves a truncated file.
        """
        out, figures = out_folder(out_dir, figures)
        atomic_text(out / "metrics.json", json_text(
            {"task": self.task.name, "protocol": self.task.protocol, "seed": self.task.seed,
             "metrics": self.metrics, "paper": self.task.paper}, "metrics.json"))
        if self.traces:
            tmp = out / ".traces.npz.tmp"
            with open(tmp, "wb") as fh:
                np.savez(fh, **{k: np.asarray(v) for k, v in self.traces.items()})
            os.replace(tmp, out / "traces.npz")
        if figures:
            from ..testbed.experiments import write_figures

            write_figures(self.run.jobs, out)
        return out


def run_testbed_task(task: TestbedTask, duration: float | None = None,
                     progress: Callable[[int, int], None] | None = None) -> TestbedResult:
    """Run a testbed task's protocol (:func:`exohand.testbed.experiments.run_protocol`).

    Raises
    ------
    InvalidInputError
        A ``duration`` outside [:func:`~exohand.testbed.task.min_duration`,
        :data:`~exohand.testbed.task.MAX_DURATION`] (checked before the run), or a metric
        the run could not score (NaN: nothing is returned that would be written as NaN).
    """
    from ..testbed.experiments import run_protocol

    instance(task, TestbedTask, "task", "a TestbedTask (exohand.tasks.load of a testbed task)")
    if duration is not None:
        duration = check_duration(task, duration)
    if progress is not None:
        progress(0, 1)
    result = run_protocol(task, duration=duration)
    if progress is not None:
        progress(1, 1)
    bad = [k for k, v in result.metrics.items() if not math.isfinite(v)]
    if bad:
        raise InvalidInputError(
            f"{task.name}: the run could not score {', '.join(bad)} (NaN or inf); a longer "
            "duration may")
    return TestbedResult(task, dict(result.metrics), dict(result.traces), result)


def check_duration(task: TestbedTask, duration: float) -> float:
    """A run duration for ``task`` [s]: long enough to score, at most MAX_DURATION."""
    duration = positive(duration, "duration", "s")
    shortest = min_duration(task)
    if not shortest <= duration <= MAX_DURATION:
        raise InvalidInputError(
            f"duration must be in [{shortest:.3g}, {MAX_DURATION:g}] s for '{task.name}' "
            f"(shorter runs cannot be scored; a simulated second costs 0.5–11 s here), got "
            f"{duration!r}")
    return duration
