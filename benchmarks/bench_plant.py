"""The MuJoCo plant: physics steps per second, and the share of plant, controller and logging.

Run: python benchmarks/bench_plant.py [--seconds 5]
Prints a Markdown table (paste it into benchmarks/README.md). One control step (1 ms) is four
MuJoCo steps of 0.25 ms plus sensor read-out; a run is O(simulated seconds × 1 kHz).
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from exohand import tasks
from exohand.control.controllers import ExoFeedbackBacklash, FingertipPosition
from exohand.control.nominal import nominal_models
from exohand.testbed.experiments import DT, path_reference
from exohand.testbed.plant import Plant


def _split(plant, controller, reference, seconds):
    """Time plant, controller and logging separately over a closed-loop run [s each]."""
    n = int(round(seconds / DT))
    log = np.zeros((n, 6))
    t_plant = t_ctrl = t_log = 0.0
    meas = plant.measure()
    for k in range(n):
        t0 = time.perf_counter()
        r = reference(k * DT)
        cmd = controller.step(r, np.zeros(2), meas)
        t1 = time.perf_counter()
        meas = plant.step(cmd)
        t2 = time.perf_counter()
        log[k, :2], log[k, 2:4], log[k, 4:] = meas.exo, meas.motor, cmd
        t3 = time.perf_counter()
        t_ctrl += t1 - t0
        t_plant += t2 - t1
        t_log += t3 - t2
    return t_plant, t_ctrl, t_log, n


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0, help="simulated seconds per row")
    args = parser.parse_args()
    models = nominal_models()

    plant = Plant(seed=1)
    raw = int(args.seconds / plant.values["timestep"])
    t0 = time.perf_counter()
    for _ in range(raw):
        mujoco.mj_step(plant.model, plant.data)
    physics = raw / (time.perf_counter() - t0)

    rows = []

    def ref(t):
        return np.radians([15.0, 25.0]) + np.radians(8.0) * np.sin(1.57 * t)

    rows.append(("exo tracking, FB-BL",
                 *_split(Plant(seed=1, exo=ref(0.0)), ExoFeedbackBacklash(models, DT), ref,
                         args.seconds)))
    path = path_reference(tasks.load("fingertip_circle").reference)
    tip = FingertipPosition(models, DT)
    rows.append(("fingertip circle, MBC + projected IK",
                 *_split(Plant(seed=1, finger=tip.finger_target(path(0.0))), tip, path,
                         args.seconds)))
    t0 = time.perf_counter()
    Plant(seed=1, force_sensor=True, finger=np.radians([35.0, 45.0]))
    build = time.perf_counter() - t0

    print(f"MuJoCo {mujoco.__version__}: {physics:,.0f} physics steps/s (0.25 ms each, "
          f"mj_step alone); building a plant (compile + assemble + 0.3 s settle) "
          f"{1e3 * build:.0f} ms\n")
    print("| closed loop | control steps/s | plant | controller | logging |")
    print("| --- | ---: | ---: | ---: | ---: |")
    for name, tp, tc, tl, n in rows:
        total = tp + tc + tl
        print(f"| {name} | {n / total:,.0f} | {100 * tp / total:.0f} % | "
              f"{100 * tc / total:.0f} % | {100 * tl / total:.0f} % |")


if __name__ == "__main__":
    main()
