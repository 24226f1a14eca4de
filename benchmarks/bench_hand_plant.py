"""The hand plant: µs per ``step()`` (one 1 ms control period) beside the single-finger plant's.

Run: python benchmarks/bench_hand_plant.py [--calls 2000]
Prints a Markdown table (paste it into benchmarks/README.md). Both plants run four MuJoCo steps
of 0.25 ms per control step plus their sensor read-out; the hand plant's rows also read the
contact forces on the object. Rows marked "no creep" are ``HandPlant(friction="no_slip")``
(the grasp physics check's impratio and no-slip pass), the others the default ``"soft"``
(impratio 1, no no-slip pass); the two are also timed in alternating blocks (the last lines:
the ratio of their times under the same load).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _timing import per_call_us  # noqa: E402

from exohand.testbed.hand_plant import HandPlant  # noqa: E402
from exohand.testbed.plant import Plant  # noqa: E402


class _Ball:
    shape, size, mesh_path, mass, com, friction = "sphere", (0.02,), None, 0.02, (0, 0, 0), 0.8
    inertia = np.eye(3) * 0.4 * 0.02 * 0.02**2


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=2000, help="timed steps per row")
    args = parser.parse_args()
    rows = []
    finger = Plant(seed=1)
    hold = finger.measure().true_motor
    rows.append(("Plant (index, pen finger)", finger.model.nv,
                 per_call_us(lambda: finger.step(hold), args.calls)))
    for subject, mode, obj, no_creep in (
            ("testbed", "built", None, False), ("testbed", "full", None, False),
            ("testbed", "full", None, True), ("human", "full", None, False),
            ("human", "full", _Ball(), False), ("human", "full", _Ball(), True)):
        plant = HandPlant(seed=1, subject=subject, mode=mode, obj=obj,
                          friction="no_slip" if no_creep else "soft")
        cmd = plant.motor_centers()
        label = (f"HandPlant ({subject}, {mode}{', ball held' if obj else ''}"
                 f"{', no creep' if no_creep else ''})")
        rows.append((label, plant.model.nv, per_call_us(lambda p=plant, c=cmd: p.step(c),
                                                          args.calls)))
    print("| plant | nv | µs per step() (1 ms) |")
    print("| --- | --- | --- |")
    for label, nv, us in rows:
        print(f"| {label} | {nv} | {us:.0f} |")
    print()
    for subject, obj in (("testbed", None), ("human", _Ball())):
        ratios = _paired(subject, obj)
        q1, med, q3 = np.percentile(ratios, [25, 50, 75])
        print(f"no creep / soft, {subject} full{', ball held' if obj else ''}: median "
              f"x{med:.2f} (quartiles x{q1:.2f}-x{q3:.2f}) over {len(ratios)} interleaved "
              f"blocks of {BLOCK} steps")


BLOCK, BLOCKS = 100, 40


def _paired(subject: str, obj) -> np.ndarray:
    """Per block, the no-slip plant's time over the soft one's, the two timed in turn.

    Alternating blocks of :data:`BLOCK` steps on the two plants (the same seed and posture)
    puts both under the same machine load, which the separate rows above do not.
    """
    plants = [HandPlant(seed=1, subject=subject, obj=obj, friction=f)
              for f in ("soft", "no_slip")]
    cmds = [p.motor_centers() for p in plants]
    for p, c in zip(plants, cmds, strict=True):  # warm up
        for _ in range(BLOCK):
            p.step(c)
    ratios = []
    for _ in range(BLOCKS):
        t = []
        for p, c in zip(plants, cmds, strict=True):
            t0 = time.perf_counter_ns()
            for _ in range(BLOCK):
                p.step(c)
            t.append(time.perf_counter_ns() - t0)
        ratios.append(t[1] / t[0])
    return np.array(ratios)


if __name__ == "__main__":
    main()
