"""Fingertip IK (analytic, placo) and the full index chain, against scipy's least_squares.

Run: python benchmarks/bench_ik.py [--targets 300]
Every route solves the same Eq. 10 problem (position + distal flexion, joint limits) for the
same seeded reachable targets; placo and scipy start from the same warm start (the true
posture moved by ±0.1 rad, like the previous sample of a path). Prints a Markdown table.
Time per target is independent of the number of targets; memory is constant.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from scipy.optimize import least_squares

import exohand as eh
from exohand.exo.statics import fingertip_to_exo
from exohand.hand import ik


def timed(fn, *args, **kwargs) -> tuple[float, object]:
    """Wall time of one call [µs] and its result."""
    t0 = time.perf_counter_ns()
    out = fn(*args, **kwargs)
    return (time.perf_counter_ns() - t0) / 1e3, out


def scipy_ik(finger, p, phi, w, q0):
    """Eq. 10 as a bounded nonlinear least-squares problem, with the analytic Jacobian."""
    sw = np.sqrt(w)

    def residual(q):
        return sw * np.append(finger.fingertip(q) - p, finger.distal_flexion(q) - phi)

    def jac(q):
        return sw[:, None] * np.vstack([finger.jacobian(q), [0.0, 1.0, 1.0, 1.0]])

    sol = least_squares(residual, q0, jac=jac, bounds=(finger.lower, finger.upper),
                        xtol=1e-15, ftol=1e-15, gtol=1e-15, method="trf")
    return sol.x


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--targets", type=int, default=300)
    args = parser.parse_args()

    index = eh.Hand.default().finger("index")
    exo = eh.FingerExo.maestro(index)
    rng = np.random.default_rng(0)
    q_true = index.random_configurations(args.targets, rng=rng)
    starts = index.clip(q_true + rng.uniform(-0.1, 0.1, q_true.shape))
    w = np.array(ik.DEFAULT_WEIGHTS)
    force = np.array([0.35, 0.35, 0.0])
    index.ik(index.fingertip(q_true[0]), distal_flexion=0.5, method="placo")  # build solvers

    targets = [(index.fingertip(q), index.distal_flexion(q), q0)
               for q, q0 in zip(q_true, starts, strict=True)]
    times = {k: [] for k in ("analytic", "placo", "scipy", "chain")}
    worst = {k: 0.0 for k in ("analytic", "placo", "scipy")}
    iterations = []
    # Each route in its own loop over all targets, as a control loop would run it.
    for method in ("analytic", "placo"):
        for p, phi, q0 in targets:
            dt, res = timed(index.ik, p, distal_flexion=phi, method=method, q0=q0)
            times[method].append(dt)
            worst[method] = max(worst[method], res.position_error)
            if method == "placo":
                iterations.append(res.iterations)
    for p, phi, q0 in targets:
        dt, qs = timed(scipy_ik, index, p, phi, w, q0)
        times["scipy"].append(dt)
        worst["scipy"] = max(worst["scipy"], float(np.linalg.norm(index.fingertip(qs) - p)))
    for p, phi, q0 in targets:
        dt, _ = timed(fingertip_to_exo, exo, p, distal_flexion=phi, force=force, q0=q0)
        times["chain"].append(dt)

    med = {k: statistics.median(v) for k, v in times.items()}
    print(f"index finger, {args.targets} seeded reachable targets (position + distal flexion)\n")
    print("| route | median per target [µs] | worst position error [m] | × scipy |")
    print("| --- | ---: | ---: | ---: |")
    print(f"| analytic (`method=\"analytic\"`) | {med['analytic']:.1f} | "
          f"{worst['analytic']:.1e} | {med['scipy'] / med['analytic']:.0f}× faster |")
    print(f"| placo (`method=\"placo\"`, median {statistics.median(iterations):.0f} solver "
          f"steps) | {med['placo']:.1f} | {worst['placo']:.1e} | "
          f"{med['scipy'] / med['placo']:.1f}× faster |")
    print(f"| scipy `least_squares` (trf, analytic Jacobian, tolerances 1e-15) | "
          f"{med['scipy']:.1f} | {worst['scipy']:.1e} | 1 |")
    print(f"\nfull index chain per sample (analytic IK → exo angles → Jᵀf → exo torques): "
          f"median {med['chain']:.1f} µs = {1e3 / med['chain']:.1f} kHz")


if __name__ == "__main__":
    main()
