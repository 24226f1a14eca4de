"""Controller speed: one step of each controller on the ideal plant's readings.

Run: python benchmarks/bench_control.py [--steps 3000]
Prints a Markdown table (paste it into benchmarks/README.md). A control step is O(1); the
whole reproduction is O(simulated seconds × 1 kHz).
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np
from _timing import per_call_us  # benchmarks/ is on sys.path when run as a script

from exohand.control.controllers import (
    ExoFeedbackBacklash,
    FingertipForce,
    FingertipImpedance,
    FingertipPosition,
    ModelBased,
)
from exohand.control.holding import fit_holding
from exohand.testbed.ideal import IdealPlant


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000)
    args = parser.parse_args()

    tb = IdealPlant(seed=1, start=np.radians([8.0, 13.0]))
    meas = tb.measure()
    dt = tb.params.dt
    qf_d = np.radians([30.0, 45.0])
    rows = []
    mbc = ModelBased(tb.model, dt)
    rows.append(("ModelBased.step (finger angles → exo IK → backlash inverse → PI)",
                 per_call_us(lambda: mbc.step(qf_d, None, meas), args.steps)))
    fb = ExoFeedbackBacklash(tb.model, dt)
    rows.append(("ExoFeedbackBacklash.step (Eq. 12)",
                 per_call_us(lambda: fb.step(np.radians([8.0, 13.0]), np.zeros(2), meas),
                             args.steps)))
    # A moving target (a 1.5 cm line at 0.2 Hz, as fingertip_line), so nothing is cached.
    line = [np.array([0.036, 0.050 + 0.0075 * math.sin(0.00126 * k)]) for k in range(5000)]
    k = [0]

    def moving(ctrl, v=None):
        def call():
            k[0] = (k[0] + 1) % len(line)
            return ctrl.step(line[k[0]], v, meas)
        return call

    tip = FingertipPosition(tb.model, dt)
    rows.append(("FingertipPosition.step (target → analytic IK → exo inverse → backlash "
                 "inverse → PI)", per_call_us(moving(tip), args.steps)))
    tip_ff = FingertipPosition(tb.model, dt, feedforward=True)
    rows.append(("FingertipPosition.step, + velocity feed-forward",
                 per_call_us(moving(tip_ff, np.array([0.0, 0.05])), args.steps)))
    force = FingertipForce(tb.model, dt)
    rows.append(("FingertipForce.step (J, J_fexo → exo torques → SEA deflection)",
                 per_call_us(lambda: force.step(np.array([0.3, 0.3]), None, meas), args.steps)))
    force_fb = FingertipForce(tb.model, dt, force_feedback=10.0)
    rows.append(("FingertipForce.step, + force-sensor integral loop",
                 per_call_us(lambda: force_fb.step(np.array([0.3, 0.3]), None, meas),
                             args.steps)))
    imp = FingertipImpedance(tb.model, dt)
    rows.append(("FingertipImpedance.step (K, D at the pen tip → FingertipForce chain)",
                 per_call_us(moving(imp, np.zeros(2)), args.steps)))
    # The rows above read one fixed measurement: the exo-to-finger map of the force and
    # impedance steps (Newton on the table from its last answer) then converges at once, and
    # repeats are remembered. In a closed loop the readings change every step and it takes a
    # few Newton steps: the same steps on 800 readings recorded from a closed loop.
    rec = IdealPlant(seed=1, start=np.radians([8.0, 13.0]))
    follow, reading, recorded = FingertipPosition(rec.model, dt), rec.measure(), []
    for i in range(800):
        reading = rec.step(follow.step(line[(5 * i) % len(line)], None, reading))
        recorded.append(reading)

    def changing(ctrl, target, v=None):
        def call():
            k[0] = (k[0] + 1) % len(line)
            return ctrl.step(target(k[0]), v, recorded[k[0] % len(recorded)])
        return call

    f_d = np.array([0.3, 0.3])
    for label, ctrl, target, v in (
            ("FingertipPosition.step", FingertipPosition(tb.model, dt), line.__getitem__, None),
            ("FingertipForce.step", FingertipForce(tb.model, dt), lambda _: f_d, None),
            ("FingertipForce.step, + force-sensor integral loop",
             FingertipForce(tb.model, dt, force_feedback=10.0), lambda _: f_d, None),
            ("FingertipImpedance.step", FingertipImpedance(tb.model, dt), line.__getitem__,
             np.zeros(2))):
        rows.append((f"{label}, readings changing every step (recorded closed loop)",
                     per_call_us(changing(ctrl, target, v), args.steps)))
    # The surface task's controller: + the holding map (a synthetic one: the cost does not
    # depend on its numbers) and the force-sensor loop.
    grid = np.stack(np.meshgrid(np.linspace(0.0, 0.6, 4), np.linspace(0.1, 0.7, 4)),
                    axis=-1).reshape(-1, 2)
    holding = fit_holding(tb.model, grid, 0.5 * grid + 0.01 * grid ** 2)
    surface = FingertipImpedance(tb.model, dt, holding=holding, force_feedback=10.0)
    rows.append(("FingertipImpedance.step, + holding map + force-sensor loop, readings changing "
                 "every step", per_call_us(changing(surface, line.__getitem__, np.zeros(2)),
                                           args.steps)))
    cmd = mbc.step(qf_d, None, meas)
    samples = []
    for k in range(args.steps):
        c = cmd + 0.01 * math.sin(k * 0.01)
        t0 = time.perf_counter_ns()
        tb.step(c)
        samples.append(time.perf_counter_ns() - t0)
    rows.append(("IdealPlant.step (quasi-static torque balance; wiring tests only)",
                 statistics.median(samples) / 1e3))
    print("| call | median [µs] |")
    print("| --- | ---: |")
    for name, us in rows:
        print(f"| {name} | {us:.1f} |")
    print("\nThe MuJoCo plant and `exohand reproduce`: benchmarks/bench_plant.py")


if __name__ == "__main__":
    main()
