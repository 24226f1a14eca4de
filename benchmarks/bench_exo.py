"""Exo closed forms: median time per call (one configuration) and batched throughput.

Run: python benchmarks/bench_exo.py [--calls 3000] [--batch 100000]
Prints a Markdown table (paste it into benchmarks/README.md). Time and memory scale linearly
with the batch size (a few dozen (N,) and (N, 3) temporaries).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _timing import per_call_us  # benchmarks/ is on sys.path when run as a script

import exohand as eh
from exohand.exo import FingerExo


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=3000)
    parser.add_argument("--batch", type=int, default=100_000)
    args = parser.parse_args()

    exo = FingerExo.maestro(eh.Hand.default().finger("index"))
    qf = np.radians([5.0, 30.0, 40.0, 20.0])
    qe = exo.exo_angles(qf)
    tau = np.array([0.01, 0.05, 0.03, 0.01])
    rows = [
        ("finger_angles(qe)  (forward)", per_call_us(lambda: exo.finger_angles(qe), args.calls)),
        ("exo_angles(qf)  (inverse)", per_call_us(lambda: exo.exo_angles(qf), args.calls)),
        ("jacobian(qe)", per_call_us(lambda: exo.jacobian(qe), args.calls)),
        ("finger_torques(qe, tau)", per_call_us(lambda: exo.finger_torques(qe, tau),
                                                args.calls)),
    ]
    # A batch of assembling configurations: small moves around a pinch posture.
    rng = np.random.default_rng(0)
    QF = qf + rng.uniform(-0.3, 0.3, size=(args.batch, 4)) * np.array([0.5, 1.0, 1.0, 1.0])
    QF = exo.finger.clip(QF)
    t0 = time.perf_counter()
    QE = exo.exo_angles(QF)
    t_inv = time.perf_counter() - t0
    t0 = time.perf_counter()
    back = exo.finger_angles(QE)
    t_fwd = time.perf_counter() - t0
    err = float(np.max(np.abs(back - QF)))

    print("| call (index module) | median per call [µs] |")
    print("| --- | ---: |")
    for name, us in rows:
        print(f"| `{name}` | {us:.1f} |")
    print(f"\nbatched, N = {args.batch:,}: inverse {args.batch / t_inv / 1e6:.2f} × 10⁶/s, "
          f"forward {args.batch / t_fwd / 1e6:.2f} × 10⁶/s; max round-trip error {err:.1e} rad")


if __name__ == "__main__":
    main()
