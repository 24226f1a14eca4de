"""The grasp force solve and capacity, side by side on two checkouts (before and after issue 20).

Run: PYTHONPATH=<a checkout> python benchmarks/compare_grasp.py
With a checkout of main before issue 20 it times its proxsuite ``ForceQP.solve`` and its
bisection ``heaviest_object``; with issue 20's, the Clarabel ``ForceQP.solve`` and ``capacity``
(gravity alone, and with the six disturbances). The same tripod, loads and postures.
"""

from __future__ import annotations

import statistics
import time

import numpy as np
from _grasps import tripod  # benchmarks/ is on sys.path when run as a script

from exohand import grasp


def median_us(fn, calls: int, warmup: int = 20) -> float:
    """Median wall time of ``fn(i)`` [µs] over ``calls`` calls after ``warmup``."""
    for i in range(warmup):
        fn(i)
    samples = []
    for i in range(calls):
        t0 = time.perf_counter_ns()
        fn(i)
        samples.append(time.perf_counter_ns() - t0)
    return statistics.median(samples) / 1e3


def main() -> None:
    new = hasattr(grasp, "capacity")
    hand, hx, q, T, cs = tripod()
    rng = np.random.default_rng(0)
    dirs = rng.normal(size=(64, 3))
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    loads = [grasp.gravity_wrench(0.05, (9.81 if new else 1.0) * d) for d in dirs]
    postures = [{f: v + rng.uniform(-0.01, 0.01, v.size) for f, v in q.items()}
                for _ in range(64)]
    for p in postures:
        p["thumb"][2] = 0.0  # the thumb module's brace
    problem = grasp.ForceQP(cs, hand_exo=hx)
    gk = {"gravity": [0, -9.81, 0]} if new else {"gravity_hand": [0, -9.81, 0]}
    fixed = median_us(lambda i: problem.solve(loads[i % 64], q=q, T_hand_object=T, **gk), 300)
    moving = median_us(lambda i: problem.solve(loads[i % 64], q=postures[i % 64],
                                               T_hand_object=T, **gk), 300)
    if new:
        opts = {"gravity": [0, -9.81, 0], "hand_exo": hx, "q": q, "T_hand_object": T}
        cap = median_us(lambda i: grasp.capacity(cs, **opts), 30, 3)
        one = median_us(lambda i: grasp.capacity(cs, disturbances=False, **opts), 30, 3)
        c = grasp.capacity(cs, **opts)
        print(f"issue 20: ForceQP.solve fixed {fixed:.0f} µs, moving {moving:.0f} µs; capacity "
              f"7 disturbances {cap:.0f} µs ({1e3 * c.mass:.0f} g), gravity alone {one:.0f} µs")
    else:
        opts = {"hand_exo": hx, "q": q, "T_hand_object": T, "gravity_hand": [0, -9.81, 0]}
        heaviest = median_us(lambda i: grasp.heaviest_object(cs, [0, -1, 0], **opts), 30, 3)
        m, _ = grasp.heaviest_object(cs, [0, -1, 0], **opts)
        print(f"main: ForceQP.solve fixed {fixed:.0f} µs, moving {moving:.0f} µs; "
              f"heaviest_object (gravity only, bisection) {heaviest:.0f} µs ({1e3 * m:.0f} g)")


if __name__ == "__main__":
    main()
