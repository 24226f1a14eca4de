"""Exo closed forms against the numerical loop closures (Pinocchio, placo), per configuration.

Run: python benchmarks/bench_exo.py [--calls 3000] [--batch 100000] [--closures 200]
Prints a Markdown table (paste it into benchmarks/README.md). Closed-form time and memory scale
linearly with the batch (a few dozen (N,) temporaries); a numerical closure costs a handful of
Gauss–Newton or QP iterations per configuration.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _timing import per_call_us  # benchmarks/ is on sys.path when run as a script

import exohand as eh
from exohand import assets
from exohand.exo.loops import ClosedLoopModel, PlacoClosure


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=3000)
    parser.add_argument("--batch", type=int, default=100_000)
    parser.add_argument("--closures", type=int, default=200)
    args = parser.parse_args()

    index = eh.Hand.default().finger("index")
    exo = eh.FingerExo.maestro(index)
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

    rng = np.random.default_rng(0)
    QF = index.random_configurations(args.batch, rng=rng)  # the whole ROM (100 % covered)
    t0 = time.perf_counter()
    QE = exo.exo_angles(QF)
    t_inv = time.perf_counter() - t0
    t0 = time.perf_counter()
    back = exo.finger_angles(QE)
    t_fwd = time.perf_counter() - t0
    err = float(np.max(np.abs(back - QF)))

    # Numerical closures of urdf/index_exo.urdf from the closed form moved by ±0.05 rad / ±2 mm.
    clm = ClosedLoopModel.from_urdf(assets.urdf_path("index_exo"))
    placo_closure = PlacoClosure(assets.urdf_path("index_exo"), fixed=exo.joint_names)
    values = exo.urdf_configuration(QE[: args.closures])
    starts = []
    for i in range(args.closures):
        q0 = clm.configuration({k: v[i] for k, v in values.items()})
        for j, name in enumerate(clm.joint_names):
            if name not in exo.joint_names:
                q0[j] += rng.uniform(-1, 1) * (0.002 if name.endswith("_slide") else 0.05)
        starts.append(q0)
    t0 = time.perf_counter()
    pin_res = [clm.close(q0, fixed=exo.joint_names) for q0 in starts]
    t_pin = (time.perf_counter() - t0) / args.closures
    t0 = time.perf_counter()
    placo_res = [placo_closure.close(clm.values(q0)) for q0 in starts]
    t_placo = (time.perf_counter() - t0) / args.closures
    t_cf = per_call_us(lambda: exo.urdf_configuration(qe), args.calls) * 1e-6

    print("| call (index module) | median per call [µs] |")
    print("| --- | ---: |")
    for name, us in rows:
        print(f"| `{name}` | {us:.1f} |")
    print(f"\nbatched over the ROM, N = {args.batch:,}: inverse {args.batch / t_inv / 1e6:.2f} × "
          f"10⁶/s, forward {args.batch / t_fwd / 1e6:.2f} × 10⁶/s; max round-trip error "
          f"{err:.1e} rad\n")
    print("| loop closure, one configuration | mean time [µs] | iterations (mean) "
          "| × closed form |")
    print("| --- | ---: | ---: | ---: |")
    print(f"| closed form (`urdf_configuration`) | {t_cf * 1e6:.1f} | — | 1 |")
    print(f"| Pinocchio Gauss–Newton (`ClosedLoopModel.close`) | {t_pin * 1e6:.0f} | "
          f"{np.mean([r.iterations for r in pin_res]):.1f} | {t_pin / t_cf:.0f} |")
    print(f"| placo hard tasks (`PlacoClosure.close`) | {t_placo * 1e6:.0f} | "
          f"{np.mean([r.iterations for r in placo_res]):.1f} | {t_placo / t_cf:.0f} |")


if __name__ == "__main__":
    main()
