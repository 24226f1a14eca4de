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
    runs = []
    for path in (args.before, args.after):
        with open(path, encoding="utf-8") as f:
            runs.append(json.load(f)["rows"])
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
    for key in list(cells[0]) + [k for k in cells[1] if k not in cells[0]]:
        a, b = cells[0].get(key), cells[1].get(key)
        if a is not None and b is not None and a["kept"] == b["kept"] \
                and a["capacity_kg"] == b["capacity_kg"]:
            same += 1
            continue
        print(f"| {key[0]} | {key[1]} | {key[2]} | {_cell(a)} | {_cell(b)} |")
    print(f"\n{same} of {len(set(cells[0]) | set(cells[1]))} cells the same (plans kept and best "
          "capacity, exactly)")


def _cell(row: dict | None) -> str:
    """A cell as "kept (best capacity)"; the capacity to 0.1 g, so that a move shows."""
    if row is None:
        return "missing"
    cap = row["capacity_kg"]
    return f"{row['kept']} ({'unbounded' if cap is None else f'{1e3 * cap:.1f} g'})"


if __name__ == "__main__":
    main()
