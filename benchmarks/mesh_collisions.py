"""What a non-convex mesh's collisions cost: the sign checks and the convex pieces.

The mug (the object set's non-convex mesh) collides in the planner as the BVH of its
triangles, whose distance has no inside; :class:`~exohand.grasp.collisions.HandCollisions`
takes a link's side from the mesh's own ``signed_distance`` (``collisions.signed_gap``).
This script times ``HandCollisions.clearance`` with those checks and without them (the same
object, the checks switched off on the instance), at a posture whose links sit round the mug,
then CoACD's decomposition for MuJoCo (``Mesh.convex_pieces``, run anew: the shipped file
and the cache bypassed), the mug loaded again with its shipped pieces, and how far the pieces
reach outside the mesh (sampled on their surfaces, seeded); last, the bare hand's lateral
pinches of the mug (its mass set to 30 g; 8 candidates, seed 0, μ = 0.8) checked in MuJoCo at
0.9× their claims, on the pieces and on the mug as one mesh geom (MuJoCo's hull, the check
before the pieces):

    python benchmarks/mesh_collisions.py
"""

from __future__ import annotations

import os
import tempfile
import time

import numpy as np
from _timing import per_call_us  # benchmarks/ is on sys.path when run as a script

import exohand as eh
from exohand.grasp import objects
from exohand.grasp.collisions import HandCollisions


def main() -> None:
    import trimesh

    hand = eh.Hand.default()
    mug = objects.load("mug")
    T = np.eye(4)
    T[:3, 3] = [0.06, 0.07, 0.0]  # the mug beside the palm, the flexed fingers round it
    checks = HandCollisions(hand, mug, T, ("thumb", "index"))
    q = {f: np.full(len(hand.finger(f).joint_names), 0.3) for f in hand.finger_names}
    for run in range(3):
        signed = per_call_us(lambda: checks.clearance(q), 300, warmup=20)
        kept, checks._obj = checks._obj, None
        unsigned = per_call_us(lambda: checks.clearance(q), 300, warmup=20)
        checks._obj = kept
        print(f"run {run + 1}: clearance on the mug {signed:.0f} µs with the sign checks, "
              f"{unsigned:.0f} µs without")
    with tempfile.TemporaryDirectory() as cache:
        before = os.environ.get("EXOHAND_CACHE_DIR")
        os.environ["EXOHAND_CACHE_DIR"] = cache
        shipped = objects._read_pieces
        objects._read_pieces = lambda path: None  # neither the shipped file nor the cache
        t0 = time.perf_counter()
        pieces = objects.load("mug").convex_pieces()
        fresh = time.perf_counter() - t0
        objects._read_pieces = shipped
        t0 = time.perf_counter()
        objects.load("mug").convex_pieces()  # (from the object set's shipped file)
        cached = time.perf_counter() - t0
        if before is None:
            del os.environ["EXOHAND_CACHE_DIR"]
        else:
            os.environ["EXOHAND_CACHE_DIR"] = before
    outside = np.array([mug.signed_distance(p) for V, F in pieces for p in
                        trimesh.sample.sample_surface(trimesh.Trimesh(V, F), 400, seed=0)[0]])
    volume = sum(trimesh.Trimesh(V, F).volume for V, F in pieces)
    print(f"convex pieces: {len(pieces)}, decomposed in {fresh:.1f} s, read back in "
          f"{1e3 * cached:.0f} ms; outside the mesh at most {1e3 * outside.max():.2f} mm "
          f"(99 % within {1e3 * np.quantile(outside, 0.99):.2f} mm); their volumes sum to "
          f"{volume / mug.volume:.3f}x the mug's")
    light = eh.grasp.Mesh(mug.vertices, mug.faces, mass=0.03, name="mug")
    plans = eh.grasp.plan_grasps(hand, light, grasp="lateral", mu=0.8, samples=8, seed=0)
    for shape in ("pieces", "hull"):
        if shape == "hull":  # one mesh geom: MuJoCo collides its convex hull
            light.__dict__["_pieces"] = ((light.vertices, light.faces),)
        for k, plan in enumerate(plans, start=1):
            t0 = time.perf_counter()
            check = eh.grasp.check_grasp(plan, light, hand=hand, mass=0.9 * plan.capacity.mass)
            took = time.perf_counter() - t0
            held = [d for d, trial in check.directions.items() if trial.success]
            print(f"lateral plan {k} ({1e3 * plan.capacity.mass:.1f} g) on the {shape}: "
                  f"{len(held)} of 6 trials held at 0.9x ({', '.join(held) or 'none'}); "
                  f"check_grasp {took:.2f} s")


if __name__ == "__main__":
    main()
