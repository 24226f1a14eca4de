"""Where the searched lateral pinches through the exo sit, what binds, and how MuJoCo drops them.

The pose-searched lateral pinch of a 30 g sphere through the Maestro exo (8 candidates, seed
0, μ 0.8), each kept plan checked in MuJoCo at 0.9× its claimed capacity: the claim, its
binding disturbance and constraints, the sphere's centre in the hand frame [mm], MuJoCo's
normal force at each contact (thumb, index) after closing [N] and its gap then [µm] (negative:
the pulp pressed into the ball; ``GraspCheck.closed_gaps``), and every trial that failed
(displacement [mm], rotation [deg], the normal forces at its end [N]). ``--before``: the
search before the closing stage and the object's trust region (``S._CLOSE_WEIGHT = None;
S._OBJECT_STEP = None``; benchmarks/README.md, twelfth pass).

``--press``: the check's closing press (``exohand.grasp.physics.CLOSE_PRESS``; thirteenth
pass).

    python benchmarks/agreement_positions.py [--diameter 60] [--before]
                                             [--press normal|planned|normal_only]
"""

from __future__ import annotations

import argparse

import numpy as np

import exohand as eh
from exohand import grasp
from exohand.grasp import physics as Ph
from exohand.grasp import search as S


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--diameter", type=float, default=60.0, help="[mm]")
    parser.add_argument("--before", action="store_true")
    parser.add_argument("--press", default=Ph.CLOSE_PRESS,
                        choices=("normal", "planned", "normal_only"))
    args = parser.parse_args()
    Ph.CLOSE_PRESS = args.press
    if args.before:
        S._CLOSE_WEIGHT, S._OBJECT_STEP = None, None
    hand = eh.Hand.default()
    hx = eh.HandExo.maestro(hand, mode="full")
    ball = grasp.Sphere(radius=args.diameter * 5e-4, mass=0.03)
    plans = grasp.plan_grasps(hand, ball, grasp="lateral", hand_exo=hx, mu=0.8, samples=8,
                              seed=0)
    print("| plan | claim [g] | binds | what binds | centre [mm] | closed [N] | gaps [µm] | "
          "fails at 0.9x (mm, deg; end forces N) |")
    print("|---:|---:|---|---|---|---|---|---|")
    for k, plan in enumerate(plans, start=1):
        c = plan.capacity
        check = grasp.check_grasp(plan, ball, hand=hand, hand_exo=hx, mass=0.9 * c.mass)
        fails = ", ".join(
            f"{n} ({1e3 * r.displacement:.1f}, {np.degrees(r.rotation):.0f}; "
            + "/".join(f"{f:.2f}" for f in r.contact_forces) + ")"
            for n, r in check.directions.items() if not r.success) or "none"
        closed = "/".join(f"{f:.2f}" for f in check.closed_forces)
        gaps = "/".join(f"{1e6 * g:.0f}" for g in check.closed_gaps)
        centre = ", ".join(f"{1e3 * v:.0f}" for v in plan.T_hand_object[:3, 3])
        print(f"| {k} | {1e3 * c.mass:.1f} | {c.direction} | {'; '.join(c.binding)} | "
              f"{centre} | {closed} | {gaps} | {fails} |")


if __name__ == "__main__":
    main()
