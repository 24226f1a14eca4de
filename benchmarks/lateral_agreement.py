"""Does MuJoCo agree with the lateral (key) pinch's capacities? Searched poses, 30 g spheres.

The ``lateral`` grasp type presses the thumb's pad against the index finger's radial side
(the ``side`` contact site): its Jacobian, its forces and its capacity are taken there, and
:func:`exohand.grasp.check_grasp` puts the index's MuJoCo pulp on that side. For spheres of
20-80 mm at 30 g the planner searches the pose (8 candidates, seed 0, μ = 0.8, palm up) through
the Maestro exo and on the bare hand; each kept plan gets
:func:`exohand.grasp.capacity_agreement` (the six disturbance trials at 0.9×, 1.5× and 2× its
claim: it agrees when it holds at 0.9× and drops at 1.5×).

    python benchmarks/lateral_agreement.py [--samples 8] [--grasp palmar_pinch] [--hands exo]

``--grasp``: another grasp type on the same spheres; ``--hands``: ``exo``, ``bare`` or both.
"""

from __future__ import annotations

import argparse
import time

import exohand as eh
from exohand import grasp

DIAMETERS_MM = (20, 40, 50, 60, 80)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=8)
    parser.add_argument("--grasp", default="lateral", choices=sorted(grasp.GRASP_TYPES))
    parser.add_argument("--hands", default="exo,bare", help="exo, bare or exo,bare")
    args = parser.parse_args()
    hands = args.hands.split(",")
    if not hands or set(hands) - {"exo", "bare"}:
        parser.error(f"--hands takes exo, bare or exo,bare, got {args.hands!r}")
    hand = eh.Hand.default()
    hx = eh.HandExo.maestro(hand)
    start = time.perf_counter()
    print("| sphere | hand | plan | claimed capacity [g] | holds at 0.9× | drops at 1.5× | "
          "holds at 2× | agrees |")
    print("|---|---|---:|---:|---|---|---|---|")
    agree = total = 0
    for d in DIAMETERS_MM:
        obj = grasp.Sphere(radius=d * 5e-4, mass=0.03)
        for label, exo in (("exo", hx), ("bare", None)):
            if label not in hands:
                continue
            plans = grasp.plan_grasps(hand, obj, grasp=args.grasp, hand_exo=exo, mu=0.8,
                                      samples=args.samples, seed=0)
            if not plans:
                print(f"| {d} mm | {label} | none | | | | | |")
                continue
            for k, plan in enumerate(plans, start=1):
                a = grasp.capacity_agreement(plan, obj, hand=hand, hand_exo=exo)
                ok = a.holds_below and a.drops_above
                total += 1
                agree += ok
                print(f"| {d} mm | {label} | {k} | {1e3 * a.capacity:.1f} | {a.holds_below} | "
                      f"{a.drops_above} | {a.holds_at_double} | {ok} |")
    print(f"\n{agree} of {total} plans agree; {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
