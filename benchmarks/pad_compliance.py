"""Does a plan's finger press itself onto the object? Each pad's free motion under its force.

In the physics check the object is held while the hand closes, and each finger joint is a
position servo (``physics.HOLD_STIFFNESS``) with the passive stiffness beside it. A finger
whose planned joint torques carry a contact force f but which does not touch yet moves its
pad by J K⁻¹ Jᵀ f (K the joint stiffness, J the pad's hand-frame Jacobian): along the contact
normal n, positive means onto the object. For the best bare-hand plan of a sphere (pose
searched, 30 g, μ 0.8) this prints that motion per contact at multiples of the claimed
capacity (the forces recomputed there under gravity, as the check does).

``--sweep``: instead, every object of the sweep's set with ``--grasp``, through the exo or on
the bare hand (``--hand``), 8 candidates as ``exohand grasp-sweep`` plans them: per best plan,
the least of its pads' motions along n at 0.9× the claim, beside MuJoCo's verdict on it in the
committed ``docs/grasp_sweep.json`` (the same plans: the same planner, settings and seed).

    python benchmarks/pad_compliance.py [--grasp lateral] [--diameter 50] [--samples 4]
    python benchmarks/pad_compliance.py --sweep [--grasp lateral] [--hand exo]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import exohand as eh
from exohand import grasp
from exohand.grasp import physics as Ph
from exohand.grasp import sweep as sw
from exohand.grasp.forces import PASSIVE_STIFFNESS, distribute_forces
from exohand.grasp.types import PALM
from exohand.hand.sites import point_of

FACTORS = (0.1, 0.3, 0.9)


def motions(plan, obj, hand, limits, factor: float) -> list:
    """(finger, normal force [N], the free pad's motion along n [m]) per finger contact."""
    stiffness = Ph.HOLD_STIFFNESS + PASSIVE_STIFFNESS  # [N·m/rad] every finger joint
    R = plan.T_hand_object[:3, :3]
    forces = distribute_forces(plan.contacts, mass=factor * plan.capacity.mass,
                               gravity=plan.gravity, disturbances=False, com=obj.com,
                               hand_exo=limits, q=plan.q, T_hand_object=plan.T_hand_object,
                               point=plan.sites or "pad")["gravity"]
    out = []
    for c, row in zip(plan.contacts, forces.forces, strict=True):
        if c.finger == PALM:
            continue
        finger = hand.finger(c.finger)
        J = finger.T_hand_base[:3, :3] @ finger.jacobian(
            plan.q[c.finger], point=point_of(plan.sites or "pad", c.finger))
        motion = J @ (J.T @ (R @ row[:3])) / stiffness
        out.append((c.finger, float(row[:3] @ c.normal), float(motion @ (R @ c.normal))))
    return out


def sweep_rows(kind: str, which: str) -> None:
    """The sweep's best plans of one type and hand: the least pad motion, MuJoCo's verdict."""
    hand = eh.Hand.default()
    hx = eh.HandExo.maestro(hand, mode="full") if which == "exo" else None
    committed = {(r["object"], r["grasp"], r["hand"]): r["agreement"] for r in json.loads(
        (Path(__file__).parents[1] / "docs" / "grasp_sweep.json").read_text())["rows"]}
    print(f"{kind}, {which}: per best plan at 0.9× its claim")
    print("| object | claim [g] | least pad motion along n [µm] (finger) | MuJoCo |")
    print("|---|---:|---|---|")
    for name, obj in sw.sweep_objects().items():
        plans = grasp.plan_grasps(hand, obj, grasp=kind, hand_exo=hx, mass=0.03, mu=0.8,
                                  samples=8, seed=0)
        if not plans:
            continue
        finger, _, least = min(motions(plans[0], obj, hand, hx or hand, 0.9),
                               key=lambda m: m[2])
        a = sw._agreement_from(committed[name, kind, which])
        verdict = "–" if a is None else "agrees" if a.agrees else (
            "holds at 1.5×" if a.holds_below else "drops at 0.9×")
        print(f"| {name} | {1e3 * plans[0].capacity.mass:.0f} | {1e6 * least:+.1f} ({finger}) "
              f"| {verdict} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grasp", default="lateral", choices=sorted(grasp.GRASP_TYPES))
    parser.add_argument("--diameter", type=float, default=50.0, help="[mm]")
    parser.add_argument("--samples", type=int, default=4)
    parser.add_argument("--sweep", action="store_true")
    parser.add_argument("--hand", default="exo", choices=("exo", "bare"))
    args = parser.parse_args()
    if args.sweep:
        sweep_rows(args.grasp, args.hand)
        return
    hand = eh.Hand.default()
    ball = grasp.Sphere(radius=5e-4 * args.diameter, mass=0.05)
    plans = grasp.plan_grasps(hand, ball, grasp=args.grasp, mu=0.8, samples=args.samples,
                              seed=0, mass=0.03)
    if not plans:
        raise SystemExit(f"no plan: {plans.why}")
    plan = plans[0]
    print(f"{args.grasp}, {args.diameter:g} mm sphere, bare hand: claim "
          f"{1e3 * plan.capacity.mass:.0f} g; joint stiffness "
          f"{Ph.HOLD_STIFFNESS + PASSIVE_STIFFNESS:g} N·m/rad")
    print("| × claim | contact | normal force [N] | free pad's motion along n [µm] |")
    print("|---:|---|---:|---:|")
    for factor in FACTORS:
        for finger, fn, along in motions(plan, ball, hand, hand, factor):
            print(f"| {factor:g} | {finger} | {fn:.2f} | {1e6 * along:+.1f} |")


if __name__ == "__main__":
    main()
