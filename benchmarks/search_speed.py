"""Where the pose search's time goes, per candidate: preshape library, fit, IK, the rest.

``plan_grasps`` with the pose searched on a few sweep cells (8 candidates, seed 0, μ = 0.8,
30 g), each planned twice in one process (the second call is what a sweep's or a user's next
object pays); the parts timed by wrapping ``search._Preshapes``, ``search._fit`` and
``GraspIK.solve``. Run it on two checkouts to compare (it uses nothing newer than issue 21's
search):

    python benchmarks/search_speed.py
"""

from __future__ import annotations

import time

import exohand as eh
from exohand import grasp
from exohand.grasp import search as S

CELLS = (("golf_ball", "tripod", True), ("egg", "palmar_pinch", True),
         ("tennis_ball", "palmar_pinch", True), ("golf_ball", "tripod", False),
         ("egg", "palmar_pinch", False), ("box_50mm", "palmar_pinch", False))
SAMPLES = 8


def main() -> None:
    hand = eh.Hand.default()
    hx = eh.HandExo.maestro(hand)
    parts = {"preshapes": 0.0, "fit": 0.0, "ik": 0.0}

    def timed(owner, name, key):
        original = getattr(owner, name)

        def call(*args, **kwargs):
            start = time.perf_counter()
            try:
                return original(*args, **kwargs)
            finally:
                parts[key] += time.perf_counter() - start
        setattr(owner, name, call)

    timed(S._Preshapes, "__init__", "preshapes")
    timed(S, "_fit", "fit")
    timed(S.GraspIK, "solve", "ik")
    from exohand.grasp import sweep

    objects = sweep.sweep_objects()
    print("| object | type | hand | call | total [s] | candidates/s | preshapes | fit | IK | "
          "the rest |")
    print("|---|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for name, gtype, exo in CELLS:
        obj = objects[name]
        for call in (1, 2):
            for k in parts:
                parts[k] = 0.0
            start = time.perf_counter()
            grasp.plan_grasps(hand, obj, grasp=gtype, samples=SAMPLES, seed=0, mass=0.03,
                              mu=0.8, hand_exo=hx if exo else None)
            total = time.perf_counter() - start
            rest = total - sum(parts.values())
            print(f"| {name} | {gtype} | {'exo' if exo else 'bare'} | {call} | {total:.2f} | "
                  f"{SAMPLES / total:.1f} | {parts['preshapes']:.2f} | {parts['fit']:.2f} | "
                  f"{parts['ik']:.2f} | {rest:.2f} |", flush=True)


if __name__ == "__main__":
    main()
