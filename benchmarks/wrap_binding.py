"""What binds a medium wrap through the exoskeleton, and whether MuJoCo holds a bare-hand wrap.

Run: python benchmarks/wrap_binding.py [--samples 8] [--objects tennis_ball,cylinder_50mm,...]

For each object: every wrap candidate that reaches the capacity step through the exo (full
mode), its capacity and what binds (the program's duals); then the best bare-hand wrap's
(planned at the object's own mass) ``check_grasp`` at that mass and its
``capacity_agreement`` (MuJoCo, six disturbances at 0.9×, 1.5× and 2× the claim).
"""

from __future__ import annotations

import argparse

import exohand as eh
from exohand import grasp
from exohand.grasp import planner as P
from exohand.grasp import sweep


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--samples", type=int, default=8)
    p.add_argument("--objects", default="tennis_ball,baseball,sphere_50mm,cylinder_50mm,"
                                        "small_bottle")
    args = p.parse_args()
    hand = eh.Hand.default()
    hx = eh.HandExo.maestro(hand)
    objects = sweep.sweep_objects()
    seen = []
    capacity = P.capacity

    def recorded(contacts, **kwargs):
        out = capacity(contacts, **kwargs)
        seen.append(out)
        return out

    print("| object | exo: candidates at the capacity step | capacity [g] | what binds (first two) "
          "| bare: MuJoCo holds its own mass | bare: best claim [g] | MuJoCo holds at 0.9× "
          "| drops at 1.5× | holds at 2× | trials failed at 0.9× |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name in args.objects.split(","):
        obj = objects[name]
        seen.clear()
        P.capacity = recorded
        try:
            grasp.plan_grasps(hand, obj, grasp="medium_wrap", hand_exo=hx, mass=0.03, mu=0.8,
                              samples=args.samples, seed=0)
        finally:
            P.capacity = capacity
        caps = ", ".join(f"{1e3 * c.mass:.0f}" for c in seen) or "—"
        binds = "; ".join(sorted({", ".join(c.binding[:2]) for c in seen})) or "—"
        # planned at the object's own mass: the check holds that mass, as the plan's forces do
        bare = grasp.plan_grasps(hand, obj, grasp="medium_wrap", mu=0.8, samples=args.samples,
                                 seed=0)
        if len(bare):
            plan = bare[0]
            a = grasp.capacity_agreement(plan, obj, hand=hand)
            own = grasp.check_grasp(plan, obj, hand=hand).held
            failed = ", ".join(d for d, v in a.checks[0.9].directions.items()
                               if not v.success) or "none"
            row = (f"{1e3 * obj.mass:.0f} g: {own} | "
                   f"{1e3 * plan.capacity.mass:.0f} | {a.holds_below} | {a.drops_above} | "
                   f"{a.holds_at_double} | {failed}")
        else:
            row = "no plan | | | | |"
        print(f"| {name} | {len(seen)} | {caps} | {binds} | {row} |")


if __name__ == "__main__":
    main()
