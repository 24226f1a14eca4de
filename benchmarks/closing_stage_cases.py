"""The closing stage on cases the sweep does not hold: another hand, another box, another seed.

The pose search (8 candidates, μ 0.8, 30 g) with and without the twelfth pass's closing stage
and object trust region (``S._CLOSE_WEIGHT``, ``S._OBJECT_STEP``; benchmarks/README.md): a
30 mm cube's lateral pinch by a left hand and by a 0.17 m hand, the mug's lateral pinch at
seed 1, and a 40 × 20 × 60 mm box's tip pinch at seed 2. Prints each case's plans and
rejections, before and after.

    python benchmarks/closing_stage_cases.py
"""

from __future__ import annotations

import exohand as eh
from exohand import grasp
from exohand.grasp import search as S


def cases():
    """(label, hand, object, grasp type, seed)."""
    cube = grasp.Box((0.03, 0.03, 0.03), mass=0.03)
    yield "30 mm cube, lateral, left hand", eh.Hand.from_dimensions(side="left"), cube, \
        "lateral", 0
    yield "30 mm cube, lateral, 0.17 m hand", eh.Hand.from_dimensions(hand_length=0.17), cube, \
        "lateral", 0
    yield "mug, lateral, seed 1", eh.Hand.default(), grasp.objects.load("mug"), "lateral", 1
    yield ("40 x 20 x 60 mm box, tip pinch, seed 2", eh.Hand.default(),
           grasp.Box((0.04, 0.02, 0.06), mass=0.03), "tip_pinch", 2)


def main() -> None:
    shipped = S._CLOSE_WEIGHT, S._OBJECT_STEP
    print("| case | before | after |")
    print("|---|---|---|")
    try:
        for label, hand, obj, kind, seed in cases():
            row = []
            for close, step in ((None, None), shipped):
                S._CLOSE_WEIGHT, S._OBJECT_STEP = close, step
                plans = grasp.plan_grasps(hand, obj, grasp=kind, mass=0.03, mu=0.8,
                                          samples=8, seed=seed)
                row.append(plans.why)
            print(f"| {label} | {row[0]} | {row[1]} |")
    finally:
        S._CLOSE_WEIGHT, S._OBJECT_STEP = shipped


if __name__ == "__main__":
    main()
