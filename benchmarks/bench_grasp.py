"""Grasp analysis per call: exact-cone forces, the capacity, ε, a mesh's nearest point.

Also the planner end to end.

Run: python benchmarks/bench_grasp.py [--calls 300]
A three-finger grasp at the pads of a tripod-like posture of the default hand, wearing the
exoskeleton (full mode). The force program has 9 variables, 6 equalities, 3 minimum normal
forces, 24 torque rows (12 exo joints, both ends) and 3 second-order cones (Clarabel).
``ForceQP`` is built once for the grasp and re-solved, as a controller holding the grasp
would: "fixed posture" takes the next of 64 loads (the object's weight turning) at the same
posture (the torque maps kept), "posture moving" also the next of 64 postures near the grasp
(every Jacobian and exo map recomputed), so no call repeats the one before. ``capacity`` runs
its programs on the mass (the joint program of the upper ends; one per disturbance where the
intervals do not meet), on the tripod each call, and on the next of 64 perturbed tripods
(``_grasps.tripod_variants``: a new grasp each call). Targets (issue 20): reused solve
≤ 200 µs fixed, ≤ 400 µs moving; capacity ≤ 1 ms per grasp.
"""

from __future__ import annotations

import argparse
import platform

import numpy as np
from _grasps import tripod, tripod_variants  # benchmarks/ is on sys.path as a script
from _timing import per_call_us

from exohand import grasp
from exohand.hand.hand_ik import HandIK


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=300)
    args = parser.parse_args()
    hand, hx, q, T, contacts = tripod()
    pads = hand.fingertips_in_hand(q, point="pad")
    g = np.array([0.0, -9.81, 0.0])

    rng = np.random.default_rng(0)
    g_dirs = rng.normal(size=(64, 3))
    loads = [grasp.gravity_wrench(0.05, 9.81 * d / np.linalg.norm(d)) for d in g_dirs]
    postures = [{f: v + rng.uniform(-0.01, 0.01, v.size) for f, v in q.items()}
                for _ in range(64)]
    for p in postures:
        p["thumb"][2] = 0.0  # the thumb module's brace
    problem = grasp.ForceQP(contacts, hand_exo=hx)
    k = [0]

    def fixed():
        i = k[0] = (k[0] + 1) % 64
        return problem.solve(loads[i], q=q, T_hand_object=T, gravity=g)

    def moving():
        i = k[0] = (k[0] + 1) % 64
        return problem.solve(loads[i], q=postures[i], T_hand_object=T, gravity=g)

    options = {"hand_exo": hx, "q": q, "T_hand_object": T, "gravity": g}
    egg = grasp.objects.load("egg")
    points = rng.normal(size=(64, 3)) * 0.03

    def nearest():
        i = k[0] = (k[0] + 1) % 64
        return egg.closest(points[i])

    hx_v, T_v, variants = tripod_variants()  # 64 grasps of the tripod's signature

    def new_grasp():
        i = k[0] = (k[0] + 1) % 64
        q_i, cs_i = variants[i]
        return grasp.capacity(cs_i, gravity=g, hand_exo=hx_v, q=q_i, T_hand_object=T_v)

    ik = HandIK(hand)
    rows = [
        ("grasp_matrix (3 contacts)", per_call_us(lambda: grasp.grasp_matrix(contacts),
                                                  args.calls)),
        ("stacked pad Jacobian (3 fingers)",
         per_call_us(lambda: hand.stacked_jacobian(q, point="pad"), args.calls)),
        ("ForceQP.solve through HandExo, reused, fixed posture (target 200)",
         per_call_us(fixed, args.calls)),
        ("ForceQP.solve through HandExo, reused, posture moving (target 400)",
         per_call_us(moving, args.calls)),
        ("distribute_forces, 7 disturbances (built each call)",
         per_call_us(lambda: grasp.distribute_forces(contacts, mass=0.05, **options),
                     max(args.calls // 10, 10), warmup=3)),
        ("capacity, 7 disturbances (target 1000)",
         per_call_us(lambda: grasp.capacity(contacts, **options), args.calls, warmup=20)),
        ("capacity, 7 disturbances, a new grasp each call (target 1000)",
         per_call_us(new_grasp, max(args.calls, 64), warmup=64)),
        ("force_closure (LP)", per_call_us(lambda: grasp.force_closure(contacts), args.calls)),
        ("ferrari_canny L1, m = 8", per_call_us(lambda: grasp.ferrari_canny(contacts),
                                                args.calls)),
        ("Mesh.closest (the egg, 1472 faces)", per_call_us(nearest, args.calls)),
        ("multi-fingertip IK (3 pads, from mid-range)",
         per_call_us(lambda: ik.solve(pads), max(args.calls // 3, 10), warmup=5)),
    ]
    print(f"{platform.machine()}, Python {platform.python_version()}\n")
    print("| call | median per call [µs] |\n| --- | ---: |")
    for name, us in rows:
        print(f"| `{name}` | {us:.0f} |")

    # End to end: the planner on the README's ball (time grows with the warm starts; the
    # first call also builds the IK and collision models).
    import time

    T_ball = np.eye(4)
    T_ball[:3, 3] = [0.09, 0.06, 0.01]
    ball = grasp.Sphere(radius=0.025, mass=0.05)
    for samples in (6, 24):
        t0 = time.perf_counter()
        plans = grasp.plan_grasps(hand, ball, T_hand_object=T_ball, hand_exo=hx, mu=0.8,
                                  samples=samples, seed=0)
        print(f"\nplan_grasps, tripod on a 50 mm ball, {samples} warm starts: "
              f"{time.perf_counter() - t0:.1f} s ({plans.why})", end="")
    print()


if __name__ == "__main__":
    main()
