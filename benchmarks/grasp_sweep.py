"""The pose search over the shipped objects and primitives: which grasp types find plans.

For every object of :data:`exohand.models.objects.OBJECTS` and spheres, cylinders and boxes of
20, 50 and 80 mm, and every grasp type of :data:`exohand.grasp.types.GRASP_TYPES`: plan with
the object's pose searched (``plan_grasps(T_hand_object=None)``) at a fixed mass, with the
exoskeleton (full mode) and without it, and print a markdown table: the plans kept and the best
capacity [g], then how many objects got plans for two types or more. Seeded (seed 0), on a
process pool of ``--workers`` processes.

    python benchmarks/grasp_sweep.py [--samples 32] [--mass 0.03] [--workers 2] [--types ...]
                                     [--objects ...]
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor

import exohand as eh
from exohand import grasp
from exohand.grasp.objects import load
from exohand.grasp.types import GRASP_TYPES
from exohand.models.objects import OBJECTS

SIZES = (0.020, 0.050, 0.080)  # [m] the primitives' diameter (cylinders 2x as long)


def objects() -> dict:
    """Name → GraspObject: the shipped set, then the primitives."""
    out = {name: load(name) for name in OBJECTS}
    for s in SIZES:
        mm = round(1e3 * s)
        out[f"sphere_{mm}mm"] = grasp.Sphere(0.5 * s, mass=0.05)
        out[f"cylinder_{mm}mm"] = grasp.Cylinder(0.5 * s, 2.0 * s, mass=0.05)
        out[f"box_{mm}mm"] = grasp.Box((s, s, s), mass=0.05)
    return out


def run(job):
    name, kind, exo, samples, mass = job
    hand = eh.Hand.default()
    hx = eh.HandExo.maestro(hand, mode="full") if exo else None
    obj = objects()[name]
    t0 = time.perf_counter()
    plans = grasp.plan_grasps(hand, obj, grasp=kind, hand_exo=hx, mass=mass, mu=0.8,
                              samples=samples, seed=0)
    best = plans[0].capacity.mass if plans else 0.0
    return name, kind, exo, len(plans), best, time.perf_counter() - t0, plans.why


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=32)
    parser.add_argument("--mass", type=float, default=0.03, help="[kg]")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--types", default=",".join(GRASP_TYPES),
                        help="comma-separated grasp types (default: all)")
    parser.add_argument("--objects", default="",
                        help="comma-separated object names (default: every one)")
    args = parser.parse_args()
    names, kinds = list(objects()), args.types.split(",")
    if args.objects:
        names = [n for n in names if n in args.objects.split(",")]
    jobs = [(n, k, exo, args.samples, args.mass) for exo in (True, False) for n in names
            for k in kinds]
    results = {}
    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        for name, kind, exo, n, best, seconds, _ in pool.map(run, jobs):
            results[name, kind, exo] = (n, best, seconds)
    for exo in (True, False):
        print(f"\n### {'with the exoskeleton (full)' if exo else 'bare hand'}, "
              f"{1e3 * args.mass:g} g, {args.samples} candidates, seed 0\n")
        print("| object | " + " | ".join(kinds) + " |")
        print("|---|" + "---|" * len(kinds))
        for name in names:
            cells = []
            for k in kinds:
                n, best, _ = results[name, k, exo]
                cells.append(f"{n} ({1e3 * best:.0f} g)" if n else "0")
            print(f"| {name} | " + " | ".join(cells) + " |")
        two = sum(1 for name in names if sum(results[name, k, exo][0] > 0 for k in kinds) >= 2)
        any_ = sum(1 for name in names if any(results[name, k, exo][0] > 0 for k in kinds))
        mean = sum(r[2] for key, r in results.items() if key[2] == exo) / (len(names)
                                                                           * len(kinds))
        print(f"\nobjects with plans for >= 2 types: {two} / {len(names)}; for >= 1: "
              f"{any_} / {len(names)}; mean {mean:.1f} s per object and type")
    print(f"\n(total {time.perf_counter() - t0:.0f} s on {args.workers} workers)")


if __name__ == "__main__":
    main()
