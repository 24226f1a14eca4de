"""MuJoCo's agreement with the sweep's best plans against the friction reserve of their forces.

Run: python benchmarks/friction_reserve.py [--out DIR] [--workers 2]

The plans are the sweep's (`exohand grasp-sweep`: 8 candidates, every object, type and hand,
30 g; the reserve does not enter planning, so every variant checks the same plans); only the
forces the check feeds forward differ: `distribute_forces(friction_reserve=ρ)` — each contact
keeps 0.05 N + ρ‖m a‖ of friction — for ρ = 0 (the fixed 0.05 N alone, before), 0.5, 1 (the
shipped `FRICTION_RESERVE`) and 2, and "max": `friction_margin=10 N`, whose fallback keeps the
largest reserve the limits allow (every torque may then sit at its range's end). Each variant
is one `benchmarks/grasp_sweep.py --agreement --json` run (≈ 5 min on two cores), written to
DIR/<variant>.json and reused if it is there. Prints, per variant and hand, the plans MuJoCo
agrees with (holds at 0.9× the claim, drops at 1.5×), those held at 0.9× and at 2×, and the
heavy claims (≥ 150 g) agreed and held.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from exohand.grasp import sweep as sw

VARIANTS = {"0": "friction_reserve=0.0", "0.5": "friction_reserve=0.5",
            "1 (shipped)": "friction_reserve=1.0", "2": "friction_reserve=2.0",
            "max": "friction_margin=10.0"}
HEAVY = 0.150  # [kg]


def _settings(option: str) -> str:
    # the check's feed-forward only (physics' own name): the plans are the same in every run
    return ("import functools; P.distribute_forces = functools.partial(P.distribute_forces, "
            f"{option})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="exohand-results/friction-reserve")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    here = Path(__file__).parent
    print("| ρ | hand | agree | held at 0.9× | held at 2× | claims ≥ 150 g: agree / held at 0.9× |")
    print("|---|---|---:|---:|---:|---:|")
    for name, option in VARIANTS.items():
        path = out / f"{name.split()[0]}.json"
        if not path.exists():
            subprocess.run([sys.executable, str(here / "grasp_sweep.py"), "--samples", "8",
                            "--agreement", "--workers", str(args.workers), "--settings",
                            _settings(option), "--json", str(path)],
                           check=True, stdout=subprocess.DEVNULL)
        rows, _ = sw.from_json(json.loads(path.read_text(encoding="utf-8")))
        for hand in sw.HANDS:
            checked = [(c.capacity, c.agreement) for (_, _, h), c in rows.items()
                       if h == hand and c.agreement is not None and not c.agreement.note]
            heavy = [a for m, a in checked if m >= HEAVY]
            print(f"| {name} | {hand} | {sum(a.agrees for _, a in checked)} of {len(checked)} | "
                  f"{sum(a.holds_below for _, a in checked)} | "
                  f"{sum(a.holds_at_double for _, a in checked)} | "
                  f"{sum(a.agrees for a in heavy)} / {sum(a.holds_below for a in heavy)} "
                  f"of {len(heavy)} |")


if __name__ == "__main__":
    main()
