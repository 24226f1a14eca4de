"""The hand pinch with MuJoCo's friction two ways: the plant's soft default against no-slip.

``exohand reproduce --hand`` runs ``hand_pinch_force`` on ``HandPlant(friction="soft")``,
MuJoCo's default friction, under which a tangential load inside the friction cone creeps
(``tests/test_hand_plant.py``: a held ball drifts 0.68 mm in 0.5 s at rest). The grasp physics
check removes that creep (``friction="no_slip"``: impratio 10 and MuJoCo's no-slip pass). This
runs every pinch variant over seeds 1-10 on both, testbed and human hand, and prints one
Markdown table (paste it into ``benchmarks/README.md``): per variant the mean RMSE [N], its
range over the seeds, the mean bias [N] and the share of samples a plate reads contact (the
two plates pooled).

    python benchmarks/pinch_friction.py [--seeds 10] [--workers 2]
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor

from exohand.testbed.hand_experiments import PINCH_VARIANTS, hand_pinch_force
from exohand.testbed.hand_plant import FRICTIONS

SUBJECTS = ("testbed", "human")


def job(args: tuple) -> tuple:
    subject, friction, seeds = args
    t = time.perf_counter()
    out = hand_pinch_force(seeds=seeds, subject=subject, friction=friction)
    return subject, friction, out, time.perf_counter() - t


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10, help="seeds 1..N")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    seeds = tuple(range(1, args.seeds + 1))
    jobs = [(s, f, seeds) for s in SUBJECTS for f in FRICTIONS]
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        results = {(s, f): (out, wall) for s, f, out, wall in pool.map(job, jobs)}
    print(f"seeds {seeds[0]}-{seeds[-1]}; RMSE mean (range) / bias mean [N] / plate samples in "
          "contact [%]\n")
    print("| hand | variant | " + " | ".join(f"friction {f!r}" for f in FRICTIONS) + " |")
    print("| --- | --- | " + " | ".join("---" for _ in FRICTIONS) + " |")
    for s in SUBJECTS:
        for v in PINCH_VARIANTS:
            cells = []
            for f in FRICTIONS:
                out = results[(s, f)][0]
                per = [out[f"hand_pinch_force_rmse_{v}_seed{k}"] for k in seeds]
                cells.append(f"{out[f'hand_pinch_force_rmse_{v}']:.3f} ({min(per):.3f}–"
                             f"{max(per):.3f}) / {out[f'hand_pinch_force_bias_{v}']:+.3f} / "
                             f"{100 * out[f'hand_pinch_force_contact_{v}']:.0f}")
            print(f"| {s} | {v} | " + " | ".join(cells) + " |")
    print("\nwall [s]: " + ", ".join(f"{s} {f} {results[(s, f)][1]:.0f}"
                                     for s in SUBJECTS for f in FRICTIONS))


if __name__ == "__main__":
    main()
