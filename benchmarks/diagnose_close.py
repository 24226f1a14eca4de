"""How close the grasp check's close comes to the planned normal forces, against its joint hold.

``check_grasp`` closes the hand onto the planned posture with joint position servos
(``physics.HOLD_STIFFNESS``) and the planned torques as feed-forward. This script runs the
45 mm sphere's best plans of ``benchmarks/capacity_agreement.py`` at 0.9× their claims with the
servos' stiffness at 5 (shipped), 2, 1 and 0.5 N·m/rad, and prints for each plan whether it
holds and the middle and index fingers' normal forces after closing over the planned ones
(the gravity entry at that mass). A diagnosis: the shipped check is not changed.

    python benchmarks/diagnose_close.py [--object sphere45]
"""

from __future__ import annotations

import argparse

import numpy as np
from capacity_agreement import objects  # benchmarks/ is on sys.path when run as a script

import exohand as eh
from exohand import grasp
from exohand.grasp import physics


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--object", default="sphere45", choices=sorted(objects()))
    args = parser.parse_args()
    hand = eh.Hand.default()
    hx = eh.HandExo.maestro(hand)
    obj, centre, R = objects()[args.object]
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, centre
    plans = grasp.plan_grasps(hand, obj, T_hand_object=T, hand_exo=hx, mu=0.8, samples=12,
                              seed=0, keep=4)
    plans = [p for p in plans if p.capacity is not None and 0.0 < p.capacity.mass < np.inf]
    shipped = physics.HOLD_STIFFNESS
    try:
        for stiffness in (shipped, 2.0, 1.0, 0.5):
            physics.HOLD_STIFFNESS = stiffness
            rows = []
            for k, p in enumerate(plans):
                mass = 0.9 * p.capacity.mass
                planned = grasp.distribute_forces(
                    p.contacts, mass=mass, gravity=p.gravity, com=obj.com, hand_exo=hx, q=p.q,
                    T_hand_object=p.T_hand_object)["gravity"]
                normal = {c.finger: float(f[:3] @ c.normal)
                          for f, c in zip(planned.forces, p.contacts, strict=True)}
                check = grasp.check_grasp(p, obj, hand=hand, hand_exo=hx, mass=mass)
                closed = dict(zip((c.finger for c in p.contacts), check.closed_forces,
                                  strict=True))
                rows.append(f"plan {k} {'held' if check.held else 'drop'}, middle "
                            f"{closed['middle'] / normal['middle']:.2f}, index "
                            f"{closed['index'] / normal['index']:.2f}")
            print(f"hold {stiffness:g} N·m/rad: " + "; ".join(rows))
    finally:
        physics.HOLD_STIFFNESS = shipped


if __name__ == "__main__":
    main()
