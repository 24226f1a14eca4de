"""One control step of the hand (plant and grasp controller) beside the single finger's.

Run: python benchmarks/bench_hand_control.py [--duration 1.0] [--seed 1]

The hand-plant issue's speed target: one control step of the hand plant and its controller
≤ 3× the single-finger plant's, in the same run. Both are timed inside real task runs, by
wrapping the classes' ``step`` methods (wall time per call, mean over the run):

* the single finger: the seed's force task (``fingertip_force``, variant ``model``: SEA torque
  control with the interaction model), ``Plant.step`` and ``FingertipForce.step``;
* the hand: the thumb–index pinch (``hand_experiments.pinch_run``, variant ``chain``, subject
  ``testbed``), ``HandPlant.step`` and ``HandGraspController.step``.

Prints a Markdown table (paste it into benchmarks/README.md).
"""

from __future__ import annotations

import argparse
import time
from contextlib import contextmanager


@contextmanager
def timed(cls, name: str, log: dict):
    """Wrap ``cls.step`` for the block: its calls' count and wall time go into ``log[name]``."""
    original = cls.step
    log[name] = [0, 0.0]

    def step(self, *args, **kwargs):
        t0 = time.perf_counter()
        out = original(self, *args, **kwargs)
        entry = log[name]
        entry[0] += 1
        entry[1] += time.perf_counter() - t0
        return out

    cls.step = step
    try:
        yield
    finally:
        cls.step = original


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=1.0, help="tracking time per run [s]")
    parser.add_argument("--seed", type=int, default=1, help="plant seed")
    args = parser.parse_args()

    import exohand as eh
    from exohand import tasks
    from exohand.control.controllers import FingertipForce
    from exohand.control.grasp import HandGraspController
    from exohand.testbed import experiments, hand_experiments
    from exohand.testbed.hand_plant import HandPlant
    from exohand.testbed.plant import Plant

    log: dict = {}
    task = tasks.load("fingertip_force")
    with timed(Plant, "finger plant", log), timed(FingertipForce, "finger controller", log):
        experiments.run_protocol(task, seed=args.seed, duration=args.duration,
                                 variants=["model"])
    hx = eh.HandExo.maestro(eh.Hand.default())
    with timed(HandPlant, "hand plant", log), timed(HandGraspController, "hand controller",
                                                    log):
        hand_experiments.pinch_run(hx, seed=args.seed, variant="chain",
                                   duration=args.duration)
    us = {k: 1e6 * t / max(n, 1) for k, (n, t) in log.items()}
    finger = us["finger plant"] + us["finger controller"]
    hand = us["hand plant"] + us["hand controller"]
    print("| step | calls | µs per call |")
    print("| --- | ---: | ---: |")
    for k, (n, _) in log.items():
        print(f"| {k} | {n} | {us[k]:.0f} |")
    print(f"| single finger, plant + controller | | {finger:.0f} |")
    print(f"| hand (thumb + index), plant + controller | | {hand:.0f} |")
    print(f"\nhand / single finger: {hand / finger:.2f}× (target ≤ 3×)")


if __name__ == "__main__":
    main()
