"""The MuJoCo physics check of a grasp: one check_grasp, one capacity_agreement, a step.

Run: python benchmarks/bench_physics.py [--repeats 3]
The tripod on a 50 mm, 20 g ball of the tests (the exo, μ = 0.8, palm up), the planner's best
plan. ``check_grasp``: compile the model, close the hand (0.4 s simulated), six 2 s trials
(4000 steps of 0.5 ms each, from the saved closed state); ``capacity_agreement``: one compiled
model, the feed-forward recomputed and the hand closed again at 0.9×, 1.5× and 2× the claim
(the trials that drop stop once the object is 5 cm away). Medians of ``--repeats`` runs.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import mujoco
import numpy as np

import exohand as eh
from exohand import grasp
from exohand.grasp import physics


def _median_s(fn, repeats: int) -> float:
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - t0)
    return statistics.median(samples)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    hand = eh.Hand.default()
    hx = eh.HandExo.maestro(hand)
    T = np.eye(4)
    T[:3, 3] = [0.09, 0.06, 0.01]
    ball = grasp.Sphere(radius=0.025, mass=0.02)
    best = grasp.plan_grasps(hand, ball, T_hand_object=T, hand_exo=hx, mu=0.8, samples=2,
                             seed=0, keep=1)[0]
    check = _median_s(lambda: grasp.check_grasp(best, ball, hand=hand, hand_exo=hx),
                      args.repeats)
    agreement = _median_s(lambda: grasp.capacity_agreement(best, ball, hand=hand, hand_exo=hx),
                          args.repeats)
    scene = physics._Scene(best, ball, hand)
    model, data = scene.model, scene.data
    mujoco.mj_resetData(model, data)
    data.qpos[scene.qpos] = scene.target
    data.ctrl[scene.acts] = scene.target
    scene._hold_object()
    mujoco.mj_step(model, data, nstep=200)
    steps = 4000
    t0 = time.perf_counter()
    mujoco.mj_step(model, data, nstep=steps)
    step_us = 1e6 * (time.perf_counter() - t0) / steps
    compile_s = _median_s(lambda: physics._Scene(best, ball, hand), args.repeats)
    print(f"{platform.processor() or platform.machine()}, MuJoCo {mujoco.__version__}, "
          f"Python {platform.python_version()}")
    print(f"scene (spec, pulps, compile): {compile_s:.3f} s; one step of the grasp "
          f"(0.5 ms, {model.nv} dofs, no-slip on): {step_us:.1f} µs")
    print(f"check_grasp (closing + six 2 s trials): {check:.2f} s")
    print(f"capacity_agreement (0.9x, 1.5x, 2x): {agreement:.2f} s")


if __name__ == "__main__":
    main()
