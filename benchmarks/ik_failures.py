"""Why the pose search's IK fails (QP infeasible or object drifted), with and without the retake.

Run: python benchmarks/ik_failures.py [--samples 8] [--objects box_50mm,...] [--types ...]

For every object × grasp type (bare hand, pose searched, 30 g, μ = 0.8, seed 0) and both
settings of :data:`exohand.hand.hand_ik.RETAKE`: the candidates whose ``GraspIK`` raised, by
cause (placo's infeasible QP, the object drifted farther than the search allows), the steps
taken again, the plans kept and the wall time. The default set is the fifth pass's
(benchmarks/README.md): the sweep's 50 mm box and cylinder, the pen, the can and the matchbox.
"""

from __future__ import annotations

import argparse
import time
from collections import Counter


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=8)
    parser.add_argument("--objects", default="box_50mm,cylinder_50mm,pen,can,matchbox")
    parser.add_argument("--types", default="tip_pinch,palmar_pinch,tripod")
    args = parser.parse_args()

    import exohand as eh
    from exohand import grasp
    from exohand.grasp import search as S
    from exohand.grasp import sweep
    from exohand.hand import hand_ik as H

    objects = sweep.sweep_objects()
    hand = eh.Hand.default()
    causes: Counter = Counter()
    iterate, init = S.GraspIK._iterate, S.GraspIK.__init__
    built = []

    def counted(self, *a, **k):
        try:
            return iterate(self, *a, **k)
        except RuntimeError as exc:
            causes["QP infeasible" if str(exc).startswith("QPError") else "drifted"] += 1
            raise

    def kept_init(self, *a, **k):
        init(self, *a, **k)
        built.append(self)

    S.GraspIK._iterate, S.GraspIK.__init__ = counted, kept_init
    print("| retake | candidates | QP infeasible | drifted | steps retaken | plans kept | "
          "seconds |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    try:
        for retake in (False, True):
            H.RETAKE = retake
            causes.clear()
            built.clear()
            kept = n = 0
            t0 = time.perf_counter()
            for name in args.objects.split(","):
                for kind in args.types.split(","):
                    plans = grasp.plan_grasps(hand, objects[name], grasp=kind, mass=0.03,
                                              mu=0.8, samples=args.samples, seed=0)
                    kept += len(plans)
                    n += args.samples
            seconds = time.perf_counter() - t0
            print(f"| {'on' if retake else 'off'} | {n} | {causes['QP infeasible']} | "
                  f"{causes['drifted']} | {sum(ik.retaken_steps for ik in built)} | {kept} | "
                  f"{seconds:.0f} |")
    finally:
        S.GraspIK._iterate, S.GraspIK.__init__ = iterate, init
        H.RETAKE = True


if __name__ == "__main__":
    main()
