"""Does a plan's finger press itself onto the object? Each pad's free motion under its force.

In the physics check the object is held while the hand closes, and each finger joint is a
position servo (``physics.HOLD_STIFFNESS``) with the passive stiffness beside it. A finger
whose planned joint torques carry a contact force f but which does not touch yet moves its
pad by J K⁻¹ Jᵀ f (K the joint stiffness, J the pad's hand-frame Jacobian): along the contact
normal n, positive means onto the object. For the best bare-hand plan of a sphere (pose
searched, 30 g, μ 0.8) this prints that motion per contact at multiples of the claimed
capacity (the forces recomputed there under gravity, as the check does).

    python benchmarks/pad_compliance.py [--grasp lateral] [--diameter 50] [--samples 4]
"""

from __future__ import annotations

import argparse

import exohand as eh
from exohand import grasp
from exohand.grasp import physics as Ph
from exohand.grasp.forces import PASSIVE_STIFFNESS, distribute_forces
from exohand.grasp.types import PALM
from exohand.hand.sites import point_of

FACTORS = (0.1, 0.3, 0.9)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grasp", default="lateral", choices=sorted(grasp.GRASP_TYPES))
    parser.add_argument("--diameter", type=float, default=50.0, help="[mm]")
    parser.add_argument("--samples", type=int, default=4)
    args = parser.parse_args()
    hand = eh.Hand.default()
    ball = grasp.Sphere(radius=5e-4 * args.diameter, mass=0.05)
    plans = grasp.plan_grasps(hand, ball, grasp=args.grasp, mu=0.8, samples=args.samples,
                              seed=0, mass=0.03)
    if not plans:
        raise SystemExit(f"no plan: {plans.why}")
    plan = plans[0]
    stiffness = Ph.HOLD_STIFFNESS + PASSIVE_STIFFNESS  # [N·m/rad] every finger joint
    R = plan.T_hand_object[:3, :3]
    print(f"{args.grasp}, {args.diameter:g} mm sphere, bare hand: claim "
          f"{1e3 * plan.capacity.mass:.0f} g; joint stiffness {stiffness:g} N·m/rad")
    print("| × claim | contact | normal force [N] | free pad's motion along n [µm] |")
    print("|---:|---|---:|---:|")
    for factor in FACTORS:
        forces = distribute_forces(plan.contacts, mass=factor * plan.capacity.mass,
                                   gravity=plan.gravity, disturbances=False, com=ball.com,
                                   hand_exo=hand, q=plan.q, T_hand_object=plan.T_hand_object,
                                   point=plan.sites or "pad")["gravity"]
        for c, row in zip(plan.contacts, forces.forces, strict=True):
            if c.finger == PALM:
                continue
            finger = hand.finger(c.finger)
            J = finger.T_hand_base[:3, :3] @ finger.jacobian(
                plan.q[c.finger], point=point_of(plan.sites or "pad", c.finger))
            motion = J @ (J.T @ (R @ row[:3])) / stiffness
            print(f"| {factor:g} | {c.finger} | {row[:3] @ c.normal:.2f} | "
                  f"{1e6 * float(motion @ (R @ c.normal)):+.1f} |")


if __name__ == "__main__":
    main()
