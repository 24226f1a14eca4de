"""Grasp analysis per call: grasp matrix + hand Jacobians + force QP, Ferrari–Canny ε.

Run: python benchmarks/bench_grasp.py [--calls 300]
A three-finger grasp at the pads of a tripod-like posture of the default hand, wearing the
exoskeleton (full mode). The force QP has 9 variables, 6 equalities and ~50 inequalities
(8-facet cones, minimum normal forces, 12 exo torque limits); its cost grows with the cube of
the contact count, ε_L1 with the number of primitive wrenches (3 × facets) through qhull.
``distribute_forces`` builds its problem on every call; a ``ForceQP`` is built once for the
grasp and re-solved (its proxsuite QP updated and warm-started), as a controller holding the
grasp would: each timed call takes the next of 64 hand orientations (the object's weight
turning) and the next of 64 postures near the grasp (every Jacobian and exo map recomputed),
so no call repeats the one before.
"""

from __future__ import annotations

import argparse
import platform

import numpy as np
from _timing import per_call_us  # benchmarks/ is on sys.path when run as a script

import exohand as eh
from exohand import grasp
from exohand.hand.hand_ik import HandIK


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=300)
    args = parser.parse_args()
    hand = eh.Hand.default()
    hx = eh.HandExo.maestro(hand)
    q = {"index": np.radians([0.0, 40.0, 45.0, 25.0]),
         "middle": np.radians([0.0, 35.0, 50.0, 25.0]),
         "thumb": np.radians([30.0, 15.0, 0.0, 25.0, 20.0])}
    pads = hand.fingertips_in_hand(q, point="pad")
    centre = np.mean(list(pads.values()), axis=0)
    T = np.eye(4)
    T[:3, 3] = centre
    contacts = [grasp.Contact(p - centre, centre - p, mu=0.8, finger=n) for n, p in pads.items()]
    w = grasp.gravity_wrench(0.05, [0.0, 0.0, -1.0])

    def chain():
        grasp.grasp_matrix(contacts)
        hand.stacked_jacobian(q, point="pad")
        return grasp.distribute_forces(contacts, w, hand_exo=hx, q=q, T_hand_object=T)

    rng = np.random.default_rng(0)
    g_dirs = rng.normal(size=(64, 3))
    wrenches = [grasp.gravity_wrench(0.05, g) for g in g_dirs]
    postures = [{f: v + rng.uniform(-0.01, 0.01, v.size) for f, v in q.items()}
                for _ in range(64)]
    for p in postures:
        p["thumb"][2] = 0.0  # the thumb module's brace
    problem = grasp.ForceQP(contacts, hand_exo=hx)
    k = [0]

    def reused():
        i = k[0] = (k[0] + 1) % 64
        grasp.grasp_matrix(contacts)
        hand.stacked_jacobian(postures[i], point="pad")
        return problem.solve(wrenches[i], q=postures[i], T_hand_object=T)

    ik = HandIK(hand)
    rows = [
        ("grasp_matrix (3 contacts)", per_call_us(lambda: grasp.grasp_matrix(contacts),
                                                  args.calls)),
        ("stacked pad Jacobian (3 fingers)",
         per_call_us(lambda: hand.stacked_jacobian(q, point="pad"), args.calls)),
        ("force QP alone (no exo)", per_call_us(lambda: grasp.distribute_forces(contacts, w),
                                                args.calls)),
        ("G + Jacobians + force QP through HandExo", per_call_us(chain, args.calls)),
        ("G + Jacobians + ForceQP.solve through HandExo (reused)",
         per_call_us(reused, args.calls)),
        ("force_closure (LP)", per_call_us(lambda: grasp.force_closure(contacts), args.calls)),
        ("ferrari_canny L1, m = 8", per_call_us(lambda: grasp.ferrari_canny(contacts),
                                                args.calls)),
        ("multi-fingertip IK (3 pads, from mid-range)",
         per_call_us(lambda: ik.solve(pads), max(args.calls // 3, 10), warmup=5)),
    ]
    print(f"{platform.machine()}, Python {platform.python_version()}\n")
    print("| call | median per call [µs] |\n| --- | ---: |")
    for name, us in rows:
        print(f"| `{name}` | {us:.0f} |")

    # End to end: the planner on the README's sphere (time grows with the warm starts; the
    # first call also builds the IK and collision models).
    import time

    T_sphere = np.eye(4)
    T_sphere[:3, 3] = [0.09, 0.06, 0.01]
    sphere = grasp.Sphere(radius=0.025, pose=T_sphere)
    for samples in (6, 24):
        t0 = time.perf_counter()
        plans = grasp.plan_grasps(hand, sphere, hand_exo=hx, mu=0.8, samples=samples, seed=0)
        print(f"\nplan_grasps, tripod on a 50 mm sphere, {samples} warm starts: "
              f"{time.perf_counter() - t0:.1f} s ({plans.why})", end="")
    print()


if __name__ == "__main__":
    main()
