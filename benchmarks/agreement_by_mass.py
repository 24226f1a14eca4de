"""MuJoCo's verdicts on a sweep's best plans, binned by the capacity they claim.

Reads a ``grasp_sweep.json`` written with the check (``exohand grasp-sweep``; default the
committed ``docs/grasp_sweep.json``) and prints, per hand and claimed-capacity bin, how many
checked plans agree (hold at 0.9×, drop at 1.5×) and how many hold at 0.9×.

    python benchmarks/agreement_by_mass.py [SWEEP.json]
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from exohand.grasp import sweep as sw

EDGES_G = (0, 60, 100, 150, 250, 400)  # [g] bin edges (the last bin open)


def main() -> None:
    path = Path(sys.argv[1]) if len(sys.argv) > 1 else (
        Path(__file__).parents[1] / "docs" / "grasp_sweep.json")
    rows, _ = sw.from_json(json.loads(path.read_text(encoding="utf-8")))
    bins = [f"{lo}–{hi} g" for lo, hi in zip(EDGES_G[:-1], EDGES_G[1:], strict=True)]
    bins.append(f"≥ {EDGES_G[-1]} g")
    print("| hand | " + " | ".join(bins) + " |")
    print("|---|" + "---:|" * len(bins))
    for hand in (*sw.HANDS, "both"):
        cells = []
        for k, lo in enumerate(EDGES_G):
            hi = EDGES_G[k + 1] if k + 1 < len(EDGES_G) else float("inf")
            checked = [c.agreement for (_, _, h), c in rows.items()
                       if (hand == "both" or h == hand) and c.agreement is not None
                       and not c.agreement.note and lo <= 1e3 * c.capacity < hi]
            agree = sum(a.agrees for a in checked)
            held = sum(a.holds_below for a in checked)
            cells.append(f"{agree} of {len(checked)} ({held} hold at 0.9×)" if checked else "–")
        print(f"| {hand} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
