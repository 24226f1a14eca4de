"""The hand pinch's chain variant with a controller option changed, on any seeds (held-out ones).

Runs ``hand_experiments.pinch_run`` (variant ``chain`` unless ``--variant``, subject
``"testbed"`` unless ``--subject``, the task's 4 s unless ``--duration``) per seed with one
``HandGraspController`` option overridden, beside the shipped options, and prints each seed's
RMSE and contact share (a boolean option takes 1 and 0):

    python benchmarks/pinch_variants.py --option tangential_stiffness --values 100 0 \
        --seeds 101 102 103 104

(the comparison `docs/hand_results.md` quotes for the tangential stiffness on held-out seeds);
``--friction no_slip`` runs it on ``HandPlant(friction="no_slip")``;

    python benchmarks/pinch_variants.py --variant chain_sensor --option anti_windup \
        --values 1 0 --seeds 1 2 3 --subject human

the load cells' loop with and without its anti-windup (`docs/hand_results.md`).
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor

import numpy as np

BOOLEAN = ("interaction", "force_sensor", "anti_windup")  # options given as 1 / 0


def _run(option: str, value: float, seed: int, duration: float, friction: str = "soft",
         variant: str = "chain", subject: str = "testbed") -> tuple[float, float]:
    import exohand as eh
    from exohand.testbed import hand_experiments as he

    value = bool(value) if option in BOOLEAN else value
    he.PINCH_VARIANTS[variant] = dict(he.PINCH_VARIANTS[variant], **{option: value})
    hx = eh.HandExo.maestro(eh.Hand.default())
    r = he.pinch_run(hx, seed=seed, variant=variant, duration=duration, subject=subject,
                     posture=he.pinch_posture(hx), friction=friction)
    return r["rmse"], r["contact"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--option", default="tangential_stiffness",
                        help="a HandGraspController keyword (default: tangential_stiffness)")
    parser.add_argument("--values", type=float, nargs="+", default=[100.0, 0.0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[101, 102, 103, 104])
    parser.add_argument("--duration", type=float, default=4.0, help="[s] of tracking")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--variant", default="chain",
                        help="a pinch variant without a calibration run (default: chain)")
    parser.add_argument("--subject", choices=("testbed", "human"), default="testbed")
    parser.add_argument("--friction", choices=("soft", "no_slip"), default="soft",
                        help="the plant's MuJoCo friction (HandPlant(friction=); default soft)")
    args = parser.parse_args()
    jobs = [(args.option, v, s, args.duration, args.friction, args.variant, args.subject)
            for v in args.values for s in args.seeds]
    with ProcessPoolExecutor(args.workers) as pool:
        out = list(pool.map(_run, *zip(*jobs, strict=True)))
    print(f"| {args.option} | " + " | ".join(f"seed {s}" for s in args.seeds)
          + " | mean RMSE [N] |")
    print("|---|" + "---|" * (len(args.seeds) + 1))
    for i, v in enumerate(args.values):
        rows = out[i * len(args.seeds):(i + 1) * len(args.seeds)]
        cells = [f"{r:.3f} N ({100 * c:.0f} %)" for r, c in rows]
        print(f"| {v:g} | " + " | ".join(cells) + f" | {np.mean([r for r, _ in rows]):.3f} |")
    print("\n(each cell: RMSE, and the share of samples with a plate in contact)")


if __name__ == "__main__":
    main()
