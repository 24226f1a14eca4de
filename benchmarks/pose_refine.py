"""Would moving the object in the hand raise the capacity through the exo? A measured lever.

Through the exo most searched candidates that reach force closure hold less than 30 g: the
drives' flexion torque runs out in flexed postures (``benchmarks/exo_binding.py``), and the
pose search places the object where the preshape's pads are, not where the drives have torque
left. For each object × grasp type below (through the Maestro exo, 8 candidates, seed 0,
μ = 0.8), this script takes the searched candidate of the highest capacity (``mass=0``: every
candidate in force closure whose capacity range holds a massless object), then runs a pattern
search on the object's position alone: the six moves of ±step along the hand axes, each
evaluated by the fixed-pose planner (``plan_grasps(T_hand_object=..., preshape=<the current
posture>, samples=1, spread=0)``), the best taken while it gains, the step halved from 10 mm
to 2.5 mm, at most 30 evaluations. Prints each cell's capacity before and after, the
evaluations and the time. ``--grid``: instead, the fixed-pose planner's best capacity (8
candidates) for the tripod on the 50 mm sphere at 27 positions, ±10 mm round (90, 60, 10) mm
(the ball of ``tests/test_grasp.py``). ``--traces``: the searched tripod on that sphere (24
candidates, exo and bare hand), each candidate's force-closure test (and the length of the sum
of its three inward unit normals) and capacity (the ball's y, the thumb's CMC ab/ad), then the
exo tripod with ``search.EXO_KEPT = 1.0`` on 40, 50 and 60 mm balls (8 candidates):

    python benchmarks/pose_refine.py [--grid | --traces]
"""

from __future__ import annotations

import itertools
import math
import sys
import time

import numpy as np

import exohand as eh
from exohand import grasp

OBJECTS = ("sphere_20mm", "sphere_50mm", "sphere_80mm", "golf_ball", "tennis_ball", "egg",
           "cylinder_50mm", "aa_battery")
TYPES = ("tip_pinch", "palmar_pinch", "tripod")
STEPS = (0.01, 0.005, 0.0025)  # [m]
MAX_EVALUATIONS = 30


def _capacity_at(hand, hx, obj, kind, T, q):
    """(capacity [kg], posture) of the fixed-pose planner's one candidate from posture ``q``."""
    plans = grasp.plan_grasps(hand, obj, grasp=kind, T_hand_object=T, hand_exo=hx, mu=0.8,
                              samples=1, seed=0, keep=1, preshape=q, spread=0.0)
    if not plans or plans[0].capacity is None:
        return 0.0, q
    return float(plans[0].capacity.mass), plans[0].q


def grid(hand, hx) -> None:
    """The tripod's best capacity on the 50 mm sphere at 27 fixed positions."""
    ball = grasp.Sphere(radius=0.025, mass=0.03)
    rows = []
    for dx, dy, dz in itertools.product((-0.01, 0.0, 0.01), repeat=3):
        T = np.eye(4)
        T[:3, 3] = [0.09 + dx, 0.06 + dy, 0.01 + dz]
        plans = grasp.plan_grasps(hand, ball, grasp="tripod", T_hand_object=T, hand_exo=hx,
                                  mu=0.8, samples=8, seed=0, keep=8)
        caps = [p.capacity.mass for p in plans if p.capacity is not None]
        rows.append((T[:3, 3] * 1e3, 1e3 * max(caps) if caps else 0.0, len(plans)))
    print("| ball centre [mm] | best capacity [g] | plans |")
    print("|---|---:|---:|")
    for c, m, n in sorted(rows, key=lambda r: -r[1]):
        print(f"| {c[0]:.0f}, {c[1]:.0f}, {c[2]:.0f} | {m:.1f} | {n} |")


def traces(hand, hx) -> None:
    """What the searched tripod's candidates look like at the planner's checks."""
    from exohand.grasp import planner
    from exohand.grasp import search as S

    seen = []
    closure, capacity = planner.force_closure, planner.capacity

    def traced_closure(contacts, **kw):
        ok = closure(contacts, **kw)
        size = float(np.linalg.norm(np.sum([c.normal for c in contacts], axis=0)))
        seen.append(f"  force closure {ok}: |sum of the inward normals| {size:.2f}")
        return ok

    def traced_capacity(contacts, **kw):
        out = capacity(contacts, **kw)
        abad = math.degrees(kw["q"]["thumb"][0])
        seen.append(f"  capacity {1e3 * out.mass:.1f} g: ball at y = "
                    f"{1e3 * kw['T_hand_object'][1, 3]:.1f} mm, thumb CMC ab/ad {abad:.0f}°")
        return out

    planner.force_closure, planner.capacity = traced_closure, traced_capacity
    try:
        ball = grasp.Sphere(radius=0.025, mass=0.03)
        for label, exo in (("exo", hx), ("bare", None)):
            seen.clear()
            plans = grasp.plan_grasps(hand, ball, grasp="tripod", hand_exo=exo, mu=0.8,
                                      samples=24, seed=0, mass=0.0, keep=24)
            print(f"{label}: {plans.why}")
            print("\n".join(seen))
        kept, S.EXO_KEPT = S.EXO_KEPT, 1.0
        S._PRESHAPE_CACHE.__dict__.pop("entries", None)  # (libraries built with the old one)
        try:
            for r in (0.02, 0.025, 0.03):
                plans = grasp.plan_grasps(hand, grasp.Sphere(radius=r, mass=0.03),
                                          grasp="tripod", hand_exo=hx, mu=0.8, samples=8,
                                          seed=0, mass=0.0, keep=8)
                best = max((p.capacity.mass for p in plans), default=0.0)
                print(f"EXO_KEPT 1.0, {2e3 * r:.0f} mm ball: best {1e3 * best:.1f} g; "
                      f"{plans.why}")
        finally:
            S.EXO_KEPT = kept
            S._PRESHAPE_CACHE.__dict__.pop("entries", None)
    finally:
        planner.force_closure, planner.capacity = closure, capacity


def main() -> None:
    from exohand.grasp import sweep

    hand = eh.Hand.default()
    hx = eh.HandExo.maestro(hand)
    if "--grid" in sys.argv[1:]:
        grid(hand, hx)
        return
    if "--traces" in sys.argv[1:]:
        traces(hand, hx)
        return
    shapes = sweep.sweep_objects()
    print("| object | type | searched best [g] | after the position search [g] | moved [mm] "
          "| evaluations | s |")
    print("|---|---|---:|---:|---:|---:|---:|")
    reached = total = 0
    start = time.perf_counter()
    for name in OBJECTS:
        obj = shapes[name]
        for kind in TYPES:
            t0 = time.perf_counter()
            plans = grasp.plan_grasps(hand, obj, grasp=kind, hand_exo=hx, mu=0.8, samples=8,
                                      seed=0, mass=0.0, keep=8)
            total += 1
            if not plans:
                print(f"| {name} | {kind} | none | | | 0 | {time.perf_counter() - t0:.1f} |")
                continue
            best = plans[0]
            T, q, cap = best.T_hand_object.copy(), best.q, float(best.capacity.mass)
            before, T0, evaluations = cap, T.copy(), 0
            for step in STEPS:
                gained = True
                while gained and evaluations < MAX_EVALUATIONS:
                    gained, trial = False, None
                    for axis in range(3):
                        for sign in (1.0, -1.0):
                            if evaluations >= MAX_EVALUATIONS:
                                break
                            Tn = T.copy()
                            Tn[axis, 3] += sign * step
                            m, qn = _capacity_at(hand, hx, obj, kind, Tn, q)
                            evaluations += 1
                            if m > cap * (1.0 + 1e-9) and (trial is None or m > trial[0]):
                                trial = (m, Tn, qn)
                    if trial is not None:
                        cap, T, q = trial
                        gained = True
            moved = 1e3 * float(np.linalg.norm(T[:3, 3] - T0[:3, 3]))
            reached += cap >= 0.03
            print(f"| {name} | {kind} | {1e3 * before:.1f} | {1e3 * cap:.1f} | {moved:.1f} | "
                  f"{evaluations} | {time.perf_counter() - t0:.1f} |")
    print(f"\n{reached} of {total} cells reach 30 g after the position search; "
          f"{time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
