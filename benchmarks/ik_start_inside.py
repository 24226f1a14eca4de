"""How often the pose search's IK starts with a pad inside the object, and the trust region.

What phase one's trust region (``search._AIM_STEP``) does to those starts and to the rest.

For 8 objects × 4 grasp types (tip, palmar and lateral pinch, tripod) × 8 candidates on the
bare hand (seed 0, the planner's own draws: ``search._fit``, ``_opened``, ``_clear_start``),
each start's pads' signed distances from the object, then ``GraspIK.solve`` with
``search._AIM_STEP`` as shipped and with it off (``--no-trust``); prints the counts of starts
with a pad inside the object and of failed solves among them and among the others:

    python benchmarks/ik_start_inside.py [--no-trust]
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from exohand import Hand
from exohand.grasp import GRASP_TYPES, sweep
from exohand.grasp import planner as P
from exohand.grasp import search as S
from exohand.grasp.collisions import HandCollisions

OBJECTS = ("golf_ball", "tennis_ball", "pen", "marker", "cylinder_50mm", "box_50mm", "egg",
           "matchbox")
TYPES = ("tip_pinch", "palmar_pinch", "lateral", "tripod")
SAMPLES = 8


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-trust", action="store_true", help="search._AIM_STEP = None")
    args = parser.parse_args()
    if args.no_trust:
        S._AIM_STEP = None
    hand = Hand.default()
    objs = sweep.sweep_objects()
    total = inside = failed_in = failed_out = 0
    for name in OBJECTS:
        obj = objs[name]
        for kind in TYPES:
            gtype = GRASP_TYPES[kind]
            fingers = gtype.fingers
            ik = S.GraspIK(hand, obj, point=gtype.points, palm=gtype.palm,
                           soft_tissue=P.SOFT_TISSUE, pulp=True)
            checker = HandCollisions(hand, obj, np.eye(4), fingers, None,
                                     soft_tissue=P.SOFT_TISSUE, palm=gtype.palm)
            rng = np.random.default_rng(0)
            held = P._held(hand, fingers, None)
            pre = S.preshapes(hand, gtype, held, None, rng, checker, lambda q: True, 0)
            axes = S._principal_axes(obj)
            for k in range(SAMPLES):  # the planner's draws, in its order
                noise = {}
                for f in fingers:
                    finger = hand.finger(f)
                    noise[f] = 0.1 * 0.5 * (finger.upper - finger.lower) * rng.uniform(
                        -1.0, 1.0, finger.nq)
                    noise[f][[j for j, n in enumerate(finger.joint_names) if n in held]] = 0.0
                R0 = S._orientation(rng, k, axes, gtype, pre.direction)
                pose, q0 = S._fit(hand, obj, gtype, pre, noise, R0, None, None, rng, checker,
                                  None, aligned=k % 2 == 0)
                if pose is None:
                    continue
                q0 = S._opened(hand, q0, held)
                pose = S._clear_start(checker, pose, q0, None)
                R, t = pose[:3, :3], pose[:3, 3]
                sd = [obj.signed_distance(R.T @ (hand.fingertip_in_hand(
                    f, q0[f], point=gtype.site(f)) - t)) for f in fingers]
                cone = math.radians(35.0)
                sol = ik.solve(pose, q0, held, fingers, cone=cone, facing=min(P.FACING, cone),
                               choose=True)
                total += 1
                if min(sd) < 0.0:
                    inside += 1
                    failed_in += sol.failed
                else:
                    failed_out += sol.failed
    print(f"trust region {'off' if args.no_trust else 'on'}: {total} starts; a pad inside the "
          f"object: {inside} (the IK failed in {failed_in}); outside: {total - inside} "
          f"(failed in {failed_out})")


if __name__ == "__main__":
    main()
