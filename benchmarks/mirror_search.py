"""How far a left hand's searched grasps are from the mirror image of the right hand's.

The same sphere (42 mm, μ = 0.8), the same seed and candidates (4), the pose searched, the
right and the left hand of ``Hand.from_dimensions()`` (bare, and wearing the Maestro exo),
the palmar pinch; plans paired by rank. Prints, per pair, the largest joint-angle difference,
the largest distance between a left contact and the mirror image of the right one (hand
frame), and both capacities; then, per candidate, how far the IK's start on the left is from
the mirror image of the right one's (position, rotation, posture); last, the worst pair on a
cylinder's lateral pinch, a cube's palmar pinch and an ellipsoid's tip pinch (6 candidates):

    python benchmarks/mirror_search.py

Both the fixed-pose planner and, since the left hand is solved as the mirrored right one, the
pose search give mirror images (``tests/test_grasp_collisions.py``); this script measures it.
"""

from __future__ import annotations

import numpy as np

import exohand as eh
from exohand import grasp
from exohand.grasp import search as S

M = np.diag([1.0, 1.0, -1.0])  # the mirror through the hand frame's xy plane


def main() -> None:
    starts = {}
    solve = S.GraspIK.solve

    def traced(self, T0, q0, held, fingers, **kw):
        starts.setdefault(self._hand.side, []).append(
            (np.array(T0), {f: np.array(v) for f, v in q0.items()}))
        return solve(self, T0, q0, held, fingers, **kw)

    S.GraspIK.solve = traced
    right, left = eh.Hand.from_dimensions(), eh.Hand.from_dimensions(side="left")
    ball = grasp.Sphere(radius=0.021, mass=0.03)
    try:
        for exo in (False, True):
            starts.clear()
            plans = {h.side: grasp.plan_grasps(
                h, ball, grasp="palmar_pinch", samples=4, seed=0, mu=0.8, mass=0.0, keep=4,
                hand_exo=eh.HandExo.maestro(h) if exo else None) for h in (right, left)}
            print(f"{'exo' if exo else 'bare'}: right {plans['right'].why}; left "
                  f"{plans['left'].why}")
            for pa, pb in zip(plans["right"], plans["left"], strict=False):  # (counts differ)
                dq = max(float(np.abs(pa.q[f] - pb.q[f]).max()) for f in pa.q)
                ha = [pa.T_hand_object[:3, :3] @ c.point + pa.T_hand_object[:3, 3]
                      for c in pa.contacts]
                hb = [pb.T_hand_object[:3, :3] @ c.point + pb.T_hand_object[:3, 3]
                      for c in pb.contacts]
                dp = max(float(np.linalg.norm(y - M @ x)) for x, y in zip(ha, hb, strict=True))
                print(f"  plans: q {dq:.2e} rad, contacts {dp:.2e} m, capacity "
                      f"{1e3 * pa.capacity.mass:.3f} vs {1e3 * pb.capacity.mass:.3f} g")
            for (Ta, qa), (Tb, qb) in zip(starts["right"], starts["left"], strict=True):
                print(f"  IK start: position {np.abs(Tb[:3, 3] - M @ Ta[:3, 3]).max():.1e} m, "
                      f"rotation {np.abs(Tb[:3, :3] - M @ Ta[:3, :3] @ M).max():.2f}, posture "
                      f"{max(float(np.abs(qa[f] - qb[f]).max()) for f in qa):.1e} rad")
        # other primitives (6 candidates each, bare hand): the worst pair of each
        for obj, kind in ((grasp.Cylinder(radius=0.01, length=0.1, mass=0.03), "lateral"),
                          (grasp.Box(size=(0.04, 0.04, 0.04), mass=0.03), "palmar_pinch"),
                          (grasp.Ellipsoid(radii=(0.02, 0.025, 0.03), mass=0.03),
                           "tip_pinch")):
            a, b = (grasp.plan_grasps(h, obj, grasp=kind, samples=6, seed=0, mu=0.8,
                                      mass=0.0, keep=6) for h in (right, left))
            dq = dp = 0.0
            for pa, pb in zip(a, b, strict=False):
                dq = max(dq, max(float(np.abs(pa.q[f] - pb.q[f]).max()) for f in pa.q))
                for ca, cb in zip(pa.contacts, pb.contacts, strict=True):
                    xa = pa.T_hand_object[:3, :3] @ ca.point + pa.T_hand_object[:3, 3]
                    xb = pb.T_hand_object[:3, :3] @ cb.point + pb.T_hand_object[:3, 3]
                    dp = max(dp, float(np.linalg.norm(xb - M @ xa)))
            print(f"{type(obj).__name__} {kind}: {len(a)} and {len(b)} plans, rejections "
                  f"{'the same' if a.rejected == b.rejected else 'differ'}; worst pair: q "
                  f"{dq:.1e} rad, contacts {dp:.1e} m")
    finally:
        S.GraspIK.solve = solve


if __name__ == "__main__":
    main()
