"""Two grasp-sweep runs side by side: coverage, plans, IK failures, time, and the cells that moved.

Run: python benchmarks/compare_sweeps.py BEFORE.json AFTER.json

Each file is an ``exohand grasp-sweep`` result (``grasp_sweep.json``; the committed one is
``docs/grasp_sweep.json``, an older one ``git show <commit>:docs/grasp_sweep.json``). Per hand
(through the exo, bare): objects with plans for two types or more and for one or more, plans
kept, candidates lost to a failed IK, and the jobs' summed seconds; then each (object, type,
hand) cell whose plans kept or best capacity differ, and how many are the same.
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict

_IK_FAILED = "the IK failed"  # the planner's rejection reason starts so


def summary(rows: list[dict], hand: str) -> tuple[int, int, int, int, float]:
    """(objects with ≥ 2 types, with ≥ 1, plans kept, IK failures, seconds) of one hand."""
    types = defaultdict(int)
    kept = failed = 0
    seconds = 0.0
    for r in rows:
        if r["hand"] != hand:
            continue
        types[r["object"]] += r["kept"] > 0
        kept += r["kept"]
        failed += sum(v for k, v in r["rejected"].items() if k.startswith(_IK_FAILED))
        seconds += r["seconds"]
    return sum(v >= 2 for v in types.values()), sum(v >= 1 for v in types.values()), kept, \
        failed, seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before")
    parser.add_argument("after")
    args = parser.parse_args()
    runs = [json.load(open(p, encoding="utf-8"))["rows"] for p in (args.before, args.after)]
    print("| hand | run | objects with ≥ 2 types | with ≥ 1 | plans kept | candidates lost to "
          "a failed IK | jobs' seconds |")
    print("|---|---|---:|---:|---:|---:|---:|")
    for hand in ("exo", "bare"):
        for label, rows in zip(("before", "after"), runs, strict=True):
            two, one, kept, failed, seconds = summary(rows, hand)
            print(f"| {hand} | {label} | {two} | {one} | {kept} | {failed} | {seconds:.0f} |")
    cells = [{(r["object"], r["grasp"], r["hand"]): r for r in rows} for rows in runs]
    same = 0
    print("\n| object | type | hand | before: kept (best g) | after |")
    print("|---|---|---|---|---|")
    for key, a in cells[0].items():
        b = cells[1].get(key)
        if b is not None and a["kept"] == b["kept"] and a["capacity_kg"] == b["capacity_kg"]:
            same += 1
            continue

        def cell(r):
            return "missing" if r is None else \
                f"{r['kept']} ({1e3 * (r['capacity_kg'] or 0.0):.0f} g)"
        print(f"| {key[0]} | {key[1]} | {key[2]} | {cell(a)} | {cell(b)} |")
    print(f"\n{same} of {len(cells[0])} cells the same (plans kept and best capacity, exactly)")


if __name__ == "__main__":
    main()
