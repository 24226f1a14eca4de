"""Does MuJoCo agree with the planner's capacities? A table per plan (issue 21 item 4).

For each object the planner's best plans (``plan_grasps(hand, obj, T_hand_object=..., ...)``
with the Maestro exo, palm up) get :func:`exohand.grasp.capacity_agreement`: the six
disturbance trials at 0.9×, 1.5× and 2× the claimed capacity. A plan agrees when it holds at
0.9× and drops at 1.5×; one that still holds at 2× is flagged (its claim is conservative).

Run: python benchmarks/capacity_agreement.py [--samples 12] [--keep 3] [--objects sphere40,...]
[--also 1.0,1.2] [--margins] (``--also``: check_grasp at more multiples of the claim, a column
each; ``--margins``: after each row, the plan's forces at 0.9× its claim in the binding
direction — the fractions of the stated friction and torque margins kept, the smallest
friction margin and the normal forces — and, per finger, MuJoCo's normal force after closing
in the 0.9× check over the planned one).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import exohand as eh
from exohand import grasp


def objects() -> dict:
    """Name → (object, its centre in the hand frame [m], its orientation)."""
    lying = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # axis along x
    return {
        "sphere40": (grasp.Sphere(radius=0.020, mass=0.03), [0.10, 0.06, 0.01], np.eye(3)),
        "sphere45": (grasp.Sphere(radius=0.0225, mass=0.03), [0.095, 0.06, 0.01], np.eye(3)),
        "sphere50": (grasp.Sphere(radius=0.025, mass=0.03), [0.09, 0.06, 0.01], np.eye(3)),
        "sphere55": (grasp.Sphere(radius=0.0275, mass=0.03), [0.0875, 0.0625, 0.01],
                     np.eye(3)),
        "sphere60": (grasp.Sphere(radius=0.030, mass=0.03), [0.085, 0.065, 0.01], np.eye(3)),
        "cylinder40": (grasp.Cylinder(radius=0.020, length=0.08, mass=0.03),
                       [0.09, 0.06, 0.01], lying),
        "egg": (grasp.objects.load("egg"), [0.09, 0.06, 0.01], lying),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=12)
    parser.add_argument("--keep", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--objects", default=",".join(objects()))
    parser.add_argument("--also", default="", help="more factors, e.g. 1.0,1.2")
    parser.add_argument("--margins", action="store_true",
                        help="print each plan's force margins at 0.9x in the binding direction")
    args = parser.parse_args()
    hand = eh.Hand.default()
    hx = eh.HandExo.maestro(hand)
    table = objects()
    also = [float(f) for f in args.also.split(",") if f]
    print(f"{'object':<11} {'plan':>4} {'capacity g':>10} {'binds':>5} {'0.9x':>5} "
          f"{'1.5x':>5} {'2x':>5} {'agrees':>6}" + "".join(f" {f'{f:g}x':>5}" for f in also)
          + "  fails at 1.5x")
    agree, total, flagged = 0, 0, []
    per_check = []
    for name in args.objects.split(","):
        obj, centre, R = table[name]
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, centre
        plans = grasp.plan_grasps(hand, obj, T_hand_object=T, hand_exo=hx, mu=0.8,
                                  samples=args.samples, seed=args.seed, keep=args.keep)
        best = [p for p in plans if p.capacity is not None]
        if not best:
            print(f"{name:<11}    - no plan: {plans.why}")
            continue
        n_obj = a_obj = 0
        for k, plan in enumerate(best):
            cap = plan.capacity
            if not 0.0 < cap.mass < float("inf"):
                print(f"{name:<11} {k:>4} {1e3 * cap.mass:>10.1f}  (no finite claim: skipped)")
                continue
            t0 = time.perf_counter()
            a = grasp.capacity_agreement(plan, obj, hand=hand, hand_exo=hx)
            per_check.append((time.perf_counter() - t0) / len(a.checks))
            total += 1
            n_obj += 1
            agree += a.agrees
            a_obj += a.agrees
            if a.holds_at_double:
                flagged.append(f"{name} plan {k}")
            yes = {True: "held", False: "drop"}

            def check(mass, plan=plan, obj=obj):
                return grasp.check_grasp(plan, obj, hand=hand, hand_exo=hx, mass=mass)

            extra = "".join(f" {yes[check(f * cap.mass).held]:>5}" for f in also)
            print(f"{name:<11} {k:>4} {1e3 * cap.mass:>10.1f} {cap.direction:>5} "
                  f"{yes[a.checks[0.9].held]:>5} {yes[a.checks[1.5].held]:>5} "
                  f"{yes[a.checks[2.0].held]:>5} {str(a.agrees):>6}{extra}  "
                  f"{','.join(a.checks[1.5].failed) or '-'}"
                  + ("" if a.holds_below else
                     f"  (0.9x fails: {','.join(a.checks[0.9].failed)})"))
            if args.margins:
                print(_margins(plan, obj, hx, cap, a.checks[0.9].closed_forces))
        if n_obj:
            print(f"{name:<11} agreement {a_obj}/{n_obj}")
    if total:
        print(f"agreement: {agree}/{total} plans ({100.0 * agree / total:.0f} %); "
              f"hold at 2x: {', '.join(flagged) or 'none'}; "
              f"one check_grasp (six 2 s trials) {np.mean(per_check):.2f} s on average")


def _margins(plan, obj, hx, cap, closed) -> str:
    """The plan's forces at 0.9× its claim, and how closing in MuJoCo met them.

    The margins kept and the normal forces in the binding direction, and per finger MuJoCo's
    normal force after closing (``closed``, the 0.9× check's) over the gravity entry's.
    """
    forces = grasp.distribute_forces(plan.contacts, mass=0.9 * cap.mass, gravity=plan.gravity,
                                     com=obj.com, hand_exo=hx, q=plan.q,
                                     T_hand_object=plan.T_hand_object)

    def normals(entry):
        return np.array([float(x[:3] @ c.normal) for x, c in zip(entry.forces, plan.contacts,
                                                                  strict=True)])

    f = forces[cap.direction]
    ratio = np.asarray(closed) / normals(forces["gravity"])
    return (f"{'':<16}at 0.9x, {cap.direction}: margins kept {f.margin[0]:.2f} (friction) / "
            f"{f.margin[1]:.2f} (torque), smallest friction margin "
            f"{1e3 * float(np.min(f.friction_margins)):.1f} mN, normal forces "
            f"{', '.join(f'{x:.2f}' for x in normals(f))} N; closed / planned (gravity): "
            + ", ".join(f"{c.finger} {r:.2f}" for c, r in zip(plan.contacts, ratio, strict=True)))


if __name__ == "__main__":
    main()
