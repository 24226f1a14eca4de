"""Finger model speed: median time per call of FK, Jacobian and force mapping; batched FK.

Run: python benchmarks/bench_finger.py [--calls 5000] [--batch 100000]
Prints a Markdown table (paste it into benchmarks/README.md). Time scales linearly with the
number of configurations; a batch of N needs about 40·N·8 bytes of temporaries (a handful of
(N, 3, 3) arrays).
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np
from _timing import per_call_us  # benchmarks/ is on sys.path when run as a script

import exohand as eh


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=5000)
    parser.add_argument("--batch", type=int, default=100_000)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()

    index = eh.Hand.default().finger("index")
    q = np.radians([5.0, 30.0, 40.0, 20.0])
    tau = np.array([0.0, 0.10, 0.05, 0.02])
    f = np.array([0.0, 0.5, 0.0])
    rows = [
        ("fingertip(q)  (Pinocchio FK)", per_call_us(lambda: index.fingertip(q), args.calls)),
        ("jacobian(q)", per_call_us(lambda: index.jacobian(q), args.calls)),
        ("fingertip_and_jacobian(q)", per_call_us(lambda: index.fingertip_and_jacobian(q),
                                                  args.calls)),
        ("joint_torques(q, f)  (Jᵀf)", per_call_us(lambda: index.joint_torques(q, f),
                                                   args.calls)),
        ("fingertip_force(q, tau)  (Eq. 3)", per_call_us(lambda: index.fingertip_force(q, tau),
                                                         args.calls)),
    ]

    qs = index.random_configurations(args.batch, rng=np.random.default_rng(0))
    best = float("inf")
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        tips = index.fingertip(qs)
        best = min(best, time.perf_counter() - t0)
    check = np.array([index.fingertip(qi) for qi in qs[:2000]])  # Pinocchio, one at a time
    err = float(np.max(np.abs(tips[:2000] - check)))

    print(f"index finger, {platform.processor() or platform.machine()}, "
          f"Python {platform.python_version()}, numpy {np.__version__}\n")
    print("| call | median per call [µs] |")
    print("| --- | ---: |")
    for name, us in rows:
        print(f"| `{name}` | {us:.2f} |")
    print(f"\nbatched fingertip(q) for N = {args.batch:,}: {best * 1e3:.2f} ms "
          f"(best of {args.repeats}) = {args.batch / best / 1e6:.2f} × 10⁶ configurations/s; "
          f"max |batched − Pinocchio| over 2000 = {err:.1e} m")


if __name__ == "__main__":
    main()
