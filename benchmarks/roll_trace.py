"""How MuJoCo's ball turns in a searched lateral pinch's failed −z trial (twelfth pass).

The pose-searched lateral pinch of a 60 mm, 30 g sphere through the Maestro exo (8
candidates, seed 0, μ 0.8), its third plan, checked at 0.9× its claim; then the −z trial
replayed on the check's own compiled model (``exohand.grasp.physics._Scene``: the closing and
the trial as ``check_grasp`` runs them), printing every 0.2 s the ball's angular speed, how
nearly its axis lies along the line between the plan's two contacts (|cos|), and the ball's
displacement [mm]. Also, for each kept plan, the ball centre's distance from that line [mm]
(the lever gravity and the disturbance have about it) and how far its two inward normals are
from antipodal [deg].

    python benchmarks/roll_trace.py [--before]
"""

from __future__ import annotations

import argparse

import mujoco
import numpy as np

import exohand as eh
from exohand import grasp
from exohand.grasp import physics as Ph
from exohand.grasp import search as S


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", action="store_true",
                        help="the search before the closing stage and the object's trust region")
    parser.add_argument("--plan", type=int, default=3, help="which kept plan (1-based)")
    args = parser.parse_args()
    if args.before:
        S._CLOSE_WEIGHT, S._OBJECT_STEP = None, None
    hand = eh.Hand.default()
    hx = eh.HandExo.maestro(hand, mode="full")
    ball = grasp.Sphere(radius=0.03, mass=0.03)
    plans = grasp.plan_grasps(hand, ball, grasp="lateral", hand_exo=hx, mu=0.8, samples=8,
                              seed=0)
    for k, plan in enumerate(plans, start=1):
        p = {c.finger: c.point for c in plan.contacts}
        u = (p["index"] - p["thumb"]) / np.linalg.norm(p["index"] - p["thumb"])
        off = -p["thumb"] - (-p["thumb"] @ u) * u  # the centre (the origin) off the line
        n = {c.finger: c.normal for c in plan.contacts}
        apart = np.degrees(np.arccos(np.clip(-n["thumb"] @ n["index"], -1.0, 1.0)))
        print(f"plan {k}: claim {1e3 * plan.capacity.mass:.1f} g, centre "
              f"{1e3 * np.linalg.norm(off):.2f} mm off the contact line, normals {apart:.1f} "
              "deg from antipodal")
    plan = plans[args.plan - 1]
    scene = Ph._Scene(plan, ball, hand)
    limits, mass, names, _, _, budget = Ph._checked(plan, ball, hand, hx,
                                                    0.9 * plan.capacity.mass, True, True,
                                                    Ph.TRIAL_SECONDS, Ph.DEFAULT_BUDGET)
    ff = Ph._feedforwards(plan, ball, hand, limits, mass, names, budget, False, True)
    check = scene.check(mass, ff, Ph.TRIAL_SECONDS)
    print("trials at 0.9x:", {n: (round(1e3 * r.displacement, 1), round(np.degrees(r.rotation)))
                             for n, r in check.directions.items()})
    # the -z trial again, from the same closed state (check() leaves the model as it was
    # built: the closing is rerun the way it runs it)
    model, data = scene.model, scene.data
    scene.close(ff[0])
    tau, _, a = ff[1]["-z"]
    data.qfrc_applied[:] = scene._torques(tau)
    data.xfrc_applied[:] = 0.0
    data.xfrc_applied[scene.body, :3] = mass * (np.asarray(a) - scene.gravity)
    T = plan.T_hand_object
    points = {c.finger: T[:3, :3] @ c.point + T[:3, 3] for c in plan.contacts}
    line = points["index"] - points["thumb"]
    line /= np.linalg.norm(line)
    dof = model.jnt_dofadr[model.body_jntadr[scene.body]]
    every = int(round(Ph.SAMPLE_SECONDS / Ph.TIMESTEP))
    for step in range(200):
        mujoco.mj_step(model, data, nstep=every)
        if step % 20:
            continue
        # a free joint's angular velocity is in the body's frame
        w = data.xmat[scene.body].reshape(3, 3) @ data.qvel[dof + 3:dof + 6]
        speed = float(np.linalg.norm(w))
        along = abs(float(w @ line)) / speed if speed > 1e-9 else float("nan")
        moved = 1e3 * (data.qpos[scene.free:scene.free + 3] - scene.pose[:3])
        t = Ph.SAMPLE_SECONDS * (step + 1)
        print(f"t {t:.2f} s: |w| {speed:.3f} rad/s, |cos(w, contact line)| {along:.2f}, "
              f"moved {np.round(moved, 1)} mm")


if __name__ == "__main__":
    main()
