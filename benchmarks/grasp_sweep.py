"""The pose search over the shipped objects and primitives: which grasp types find plans.

:func:`exohand.grasp.sweep.plan_sweep` (what ``exohand grasp-sweep`` runs for the docs page, at
8 candidates) with more candidates or a subset: every object of
:func:`~exohand.grasp.sweep.sweep_objects` (the shipped set and spheres, cylinders and boxes
of 20, 50 and 80 mm) × every grasp type × (through the exo, bare hand), the pose searched, a
fixed mass; prints the markdown tables and the wall time. Seeded (``--seed``, default 0), on a
process pool of ``--workers`` processes.

    python benchmarks/grasp_sweep.py [--samples 24] [--mass 0.03] [--workers 2] [--types ...]
                                     [--objects ...] [--settings "S.CORE = False"] [--seed 0]
                                     [--agreement] [--json OUT.json]

``--settings``: Python statements run in every worker before it plans, with ``S`` the module
:mod:`exohand.grasp.search` and ``P`` :mod:`exohand.grasp.physics` (their switches: a
change's "before"). ``--agreement``: also MuJoCo's check of each cell's best plan (as ``exohand
grasp-sweep`` does by default). ``--json``: also write the
run as an ``exohand grasp-sweep`` result file, for ``benchmarks/compare_sweeps.py``
(``--samples 8`` and every object and type: the docs page's sweep, with the settings).
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor

from exohand.grasp import sweep as sw
from exohand.grasp.types import GRASP_TYPES


def _setting(statements: str) -> None:
    """Run ``statements`` in this worker (the pool's initializer).

    ``S`` is the search module, ``P`` the physics check's.
    """
    from exohand.grasp import physics as P
    from exohand.grasp import search as S

    exec(statements, {"S": S, "P": P})  # noqa: S102 (a benchmark's own command line)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=24)
    parser.add_argument("--mass", type=float, default=0.03, help="[kg]")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--types", default=",".join(GRASP_TYPES),
                        help="comma-separated grasp types (default: all)")
    parser.add_argument("--objects", default="",
                        help="comma-separated object names (default: every one)")
    parser.add_argument("--settings", default="",
                        help='statements on S = exohand.grasp.search and P = '
                             'exohand.grasp.physics, e.g. "S.CORE = False"')
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--agreement", action="store_true",
                        help="also check each cell's best plan in MuJoCo")
    parser.add_argument("--json", default="", help="also write the run to this JSON file")
    args = parser.parse_args()
    objects = sw.sweep_objects()
    if args.objects:
        objects = {n: o for n, o in objects.items() if n in args.objects.split(",")}
    settings = {"samples": args.samples, "mass": args.mass, "mu": 0.8, "seed": args.seed,
                "agreement": args.agreement}
    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.workers, initializer=_setting,
                             initargs=(args.settings,)) as pool:
        rows = sw.plan_sweep(objects, grasps=args.types.split(","), samples=args.samples,
                             mass=args.mass, mu=0.8, seed=args.seed, executor=pool,
                             agreement=args.agreement)
    if args.json:
        data = sw.to_json(rows, settings)
        data["wall_s"] = time.perf_counter() - t0
        data["settings_code"] = args.settings
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(data, fh, indent=1)
    if args.settings:
        print(f"settings: {args.settings}\n")
    print(sw.markdown(rows, settings))
    seconds = sum(c.seconds for c in rows.values())
    print(f"(total {time.perf_counter() - t0:.0f} s on {args.workers} workers; "
          f"{seconds / len(rows):.1f} s per object, type and hand)")


if __name__ == "__main__":
    main()
