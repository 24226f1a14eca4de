"""Fingertip IK (analytic, placo) and the full index chain, against scipy's least_squares.

Run: python benchmarks/bench_ik.py [--targets 300] [--touch 24]
Every route solves the same Eq. 10 problem (position + distal flexion, joint limits) for the
same seeded reachable targets; placo and scipy start from the same warm start (the true
posture moved by ±0.1 rad, like the previous sample of a path). Prints a Markdown table.
Time per target is independent of the number of targets; memory is constant.

``--touch N``: the grasp planner's warm starts instead (issue 21) — ``plan_grasps`` on the 50 mm
sphere tripod of tests/test_grasp.py with the exo, N seeded samples: candidates per second,
``HandIK.touch`` time per warm start, the solver steps of its two phases, the plans kept and
their median ε_L1.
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


def touch_table(samples: int) -> None:
    """The planner's warm starts on the 50 mm sphere tripod with the exo (Markdown)."""
    from exohand.grasp import Sphere, plan_grasps
    from exohand.hand.hand_ik import HandIK

    phases, touches = [], []
    iterate, touch = HandIK._iterate, HandIK.touch

    def counted(self, p, cap, **kw):  # the steps of each phase, in call order
        n = iterate(self, p, cap, **kw)
        phases.append((kw["tol"] > 0.0, n, cap))
        return n

    def timed_touch(self, *a, **kw):
        t0 = time.perf_counter()
        out = touch(self, *a, **kw)
        touches.append(time.perf_counter() - t0)
        return out

    hand = eh.Hand.default()
    hx = eh.HandExo.maestro(hand)
    T = np.eye(4)
    T[:3, 3] = [0.09, 0.06, 0.01]
    sphere = Sphere(radius=0.025, mass=0.05)
    plan_grasps(hand, sphere, T_hand_object=T, hand_exo=hx, mu=0.8, samples=1)  # warm up
    HandIK._iterate, HandIK.touch = counted, timed_touch
    try:
        t0 = time.perf_counter()
        plans = plan_grasps(hand, sphere, T_hand_object=T, hand_exo=hx, mu=0.8,
                            samples=samples, seed=0, keep=1)
        wall = time.perf_counter() - t0
    finally:
        HandIK._iterate, HandIK.touch = iterate, touch
    one = [n for second, n, _ in phases if not second]
    two = [n for second, n, _ in phases if second]
    capped = sum(1 for second, n, cap in phases if not second and n >= cap)
    eps = [p.quality["epsilon_l1"] for p in plans]
    print(f"plan_grasps, 50 mm sphere tripod with the exo, {samples} samples (seed 0)\n")
    print("| quantity | value |")
    print("| --- | ---: |")
    print(f"| candidates per second (whole planner loop, capacity of the best) | "
          f"{samples / wall:.1f} |")
    print(f"| `HandIK.touch` per warm start, median [ms] | "
          f"{1e3 * statistics.median(touches):.1f} |")
    print(f"| phase 1 solver steps, median (at its cap) | {statistics.median(one):.0f} "
          f"({capped} of {len(one)}) |")
    print(f"| phase 2 solver steps, median | {statistics.median(two):.0f} |")
    print(f"| plans kept | {len(plans)} of {samples} |")
    print(f"| median ε_L1 of the kept plans | {statistics.median(eps):.4f} |")
    held = sum(p.forces["gravity"].feasible for p in plans)
    print(f"| plans the gravity case holds (`forces[\"gravity\"].feasible`) | {held} |")
    print(f"\n{plans.why}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--targets", type=int, default=300)
    parser.add_argument("--touch", type=int, default=0,
                        help="time the grasp planner's warm starts instead (N samples)")
    args = parser.parse_args()
    if args.touch:
        touch_table(args.touch)
        return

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
