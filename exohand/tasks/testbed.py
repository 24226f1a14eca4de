"""Run a testbed task (``kind = "testbed"``): its protocol on the plant, metrics, traces, figures.

:func:`run_testbed_task` runs the task's protocol with every controller variant on one plant
seed (:func:`exohand.testbed.experiments.run_protocol`) and returns a :class:`TestbedResult`,
whose :meth:`~TestbedResult.save` writes ``metrics.json``, ``traces.npz`` and the protocol's
figure. The task file format is documented in ``tasks/README.md``.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._io import atomic_text
from ..testbed.task import TestbedTask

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
        ``traces.npz``).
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
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        atomic_text(out / "metrics.json", json.dumps(
            {"task": self.task.name, "protocol": self.task.protocol, "seed": self.task.seed,
             "metrics": self.metrics, "paper": self.task.paper}, indent=2) + "\n")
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
    """Run a testbed task's protocol (:func:`exohand.testbed.experiments.run_protocol`)."""
    from ..testbed.experiments import run_protocol

    if progress is not None:
        progress(0, 1)
    result = run_protocol(task, duration=duration)
    if progress is not None:
        progress(1, 1)
    return TestbedResult(task, dict(result.metrics), dict(result.traces), result)
