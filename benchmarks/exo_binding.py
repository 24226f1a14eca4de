"""What holds the searched grasps' capacities down through the exo: the constraints that bind.

Through the exo most candidates that reach the surface in force closure hold less than the
sweep's 30 g (`docs/grasp_sweep.json`: 241 of 287). This script plans the pose-searched grasps
of a few objects through the Maestro exo with ``mass=0`` (every candidate whose capacity range
holds a massless object is kept, up to ``--keep``), and counts, over those plans, the
constraints the capacity program names as binding (``Capacity.binding``: from the duals of
the binding disturbance's program) and the binding disturbance (``Capacity.direction``).

    python benchmarks/exo_binding.py [--samples 8] [--keep 8]
"""

from __future__ import annotations

import argparse
import collections
import re
import time

import numpy as np

import exohand as eh
from exohand import grasp
from exohand.grasp import sweep

OBJECTS = ("tennis_ball", "golf_ball", "baseball", "egg", "can", "cylinder_50mm", "box_50mm",
           "sphere_50mm")
TYPES = ("tip_pinch", "palmar_pinch", "tripod", "lateral")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=8)
    parser.add_argument("--keep", type=int, default=8)
    args = parser.parse_args()
    hand = eh.Hand.default()
    hx = eh.HandExo.maestro(hand)
    objects = sweep.sweep_objects()
    start = time.perf_counter()
    anywhere, directions, masses = collections.Counter(), collections.Counter(), []
    drive = 0  # plans where some drive's torque limit binds
    for name in OBJECTS:
        for kind in TYPES:
            plans = grasp.plan_grasps(hand, objects[name], grasp=kind, hand_exo=hx, mu=0.8,
                                      samples=args.samples, seed=0, mass=0.0, keep=args.keep)
            for plan in plans:
                masses.append(plan.capacity.mass)
                directions[plan.capacity.direction] += 1
                drive += any(b.startswith("torque limit") for b in plan.capacity.binding)
                # a contact's constraint counted per contact index (its finger's name dropped),
                # a torque limit per joint and end
                anywhere.update({re.sub(r" \((?!upper\)|lower\))\w+\)$", "", b)
                                 for b in plan.capacity.binding})
    masses = np.array(masses)
    print(f"{len(masses)} plans ({len(OBJECTS)} objects x {', '.join(TYPES)}; "
          f"{args.samples} candidates, seed 0, mu = 0.8, through the Maestro exo); "
          f"{int((masses < 0.03).sum())} hold less than 30 g; median "
          f"{1e3 * float(np.median(masses)):.1f} g; a drive's torque limit binds in {drive}\n")
    print("| binding constraint | plans it binds in |\n|---|---:|")
    for what, n in anywhere.most_common():
        print(f"| {what} | {n} |")
    print("\n| binding disturbance | plans |\n|---|---:|")
    for what, n in directions.most_common():
        print(f"| {what} | {n} |")
    print(f"\n{time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
