"""The capacity's joint program against its programs one by one (issue 20's 1 ms target).

``grasp.capacity`` solves the upper ends of the disturbances' intervals of held masses as one
joint program (each disturbance's forces a block, the mass shared, max m: one Clarabel
solve), and falls back to one program per disturbance where the intervals do not meet. This
script times both ways in one process, interleaved in blocks of 25 calls (so that a machine
whose speed drifts, as this shared one does by 2× within minutes, slows both alike), each
call on the next of 64 grasps of the benchmarks' tripod through the exo (postures within
±0.02 rad, pads within ≈ 1 mm, normals turned by ≈ 3°: a new grasp each call, as a planner or
a controller gives them), and checks that the two give the same answers:

    python benchmarks/capacity_joint_program.py [--blocks 40]
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np
from _grasps import tripod_variants  # benchmarks/ is on sys.path when run as a script

from exohand.grasp import forces as F

BLOCK = 25  # calls per timed block


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--blocks", type=int, default=40, help="timed blocks per way")
    args = parser.parse_args()
    hx, T, cases = tripod_variants()
    g = np.array([0.0, -9.81, 0.0])

    def call(i: int, joint: bool):
        q, cs = cases[i % len(cases)]
        program = F._capacity_program(cs, com=(0.0, 0.0, 0.0), hand_exo=hx,
                                      human_budget=F.DEFAULT_BUDGET, min_normal=F.MIN_NORMAL,
                                      point="pad", branch="up")
        program.joint = joint
        t0 = time.perf_counter()
        out = program.capacity(gravity=g, q=q, T_hand_object=T, disturbances=True)
        return time.perf_counter() - t0, out, program.solved

    # the answers first: the same capacity, range, direction and binding both ways
    worst, programs = 0.0, {True: set(), False: set()}
    for i in range(len(cases)):
        (_, a, na), (_, b, nb) = call(i, True), call(i, False)
        assert (a.direction, a.binding) == (b.direction, b.binding), (i, a, b)
        worst = max(worst, abs(a.mass - b.mass) / b.mass, *(
            abs(x - y) / b.mass for x, y in zip(a.range, b.range, strict=True)))
        programs[True].add(na)
        programs[False].add(nb)
    times = {True: [], False: []}
    k = 0
    for block in range(2 * args.blocks):
        joint = block % 2 == 0
        for _ in range(BLOCK):
            times[joint].append(call(k, joint)[0])
            k += 1
    print(f"{platform.machine()}, Python {platform.python_version()}; {len(cases)} grasps, "
          f"{args.blocks} interleaved blocks of {BLOCK} calls per way\n")
    print(f"answers: the same direction and binding on all {len(cases)}; capacity and range "
          f"within {worst:.1e} relative\n")
    print("| capacity, 7 disturbances, a new grasp each call | programs solved | median [µs] "
          "| quartiles [µs] |\n| --- | ---: | ---: | ---: |")
    for joint, label in ((False, "one program per disturbance"), (True, "the joint program")):
        us = 1e6 * np.array(times[joint])
        q1, q2, q3 = np.percentile(us, [25, 50, 75])
        print(f"| {label} | {', '.join(map(str, sorted(programs[joint])))} | {q2:.0f} "
              f"| {q1:.0f}–{q3:.0f} |")


if __name__ == "__main__":
    main()
