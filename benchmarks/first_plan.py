"""How long until a shipped object's first valid plan, from a sweep's own job times.

The grasp-planner issue asks for a first valid grasp on each shipped object in ≤ 10 s on 2
cores. A sweep (``exohand grasp-sweep``; default the committed ``docs/grasp_sweep.json``)
times each (object, grasp type, hand) job of 8 candidates; here the jobs of one object and
hand run in :data:`~exohand.grasp.types.GRASP_TYPES` order on ``--workers`` workers (each
next job to the first free one), and the first valid plan arrives when the first job that
keeps a plan ends. An upper bound: a job's plans are only counted once its 8 candidates are
done.

    python benchmarks/first_plan.py [SWEEP.json] [--workers 2]
"""

from __future__ import annotations

import argparse
import heapq
import json
from pathlib import Path

from exohand.grasp import objects as O
from exohand.grasp import sweep as sw
from exohand.grasp.types import GRASP_TYPES

LIMIT_S = 10.0  # the issue's


def first_plan(cells: list, workers: int) -> tuple[float | None, str | None]:
    """(seconds, grasp type) of the first job with a plan, ``cells`` [(type, cell)] in order."""
    free = [0.0] * workers  # when each worker is free again
    heapq.heapify(free)
    best = (None, None)
    for kind, cell in cells:
        end = heapq.heappop(free) + cell.seconds
        heapq.heappush(free, end)
        if cell.kept and (best[0] is None or end < best[0]):
            best = (end, kind)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep", nargs="?",
                        default=str(Path(__file__).parents[1] / "docs" / "grasp_sweep.json"))
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    rows, settings = sw.from_json(json.loads(Path(args.sweep).read_text(encoding="utf-8")))
    names = sorted(O.names())
    print(f"{args.sweep}: {settings.get('samples')} candidates a job, {args.workers} workers\n")
    print("| object | exo: first plan [s] (type) | bare: first plan [s] (type) |")
    print("|---|---:|---:|")
    within = {h: 0 for h in sw.HANDS}
    for name in names:
        cols = []
        for hand in sw.HANDS:
            cells = [(k, rows[(name, k, hand)]) for k in GRASP_TYPES if (name, k, hand) in rows]
            t, kind = first_plan(cells, args.workers)
            if t is None:
                cols.append(f"none ({sum(c.seconds for _, c in cells):.1f} s for all)")
            else:
                cols.append(f"{t:.1f} ({kind})")
                within[hand] += t <= LIMIT_S
        print(f"| {name} | " + " | ".join(cols) + " |")
    print()
    for hand in sw.HANDS:
        print(f"{hand}: a first plan within {LIMIT_S:g} s on {within[hand]} of {len(names)} "
              "shipped objects")


if __name__ == "__main__":
    main()
