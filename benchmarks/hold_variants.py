"""Why the planned tripod drops on the hand plant: the hold task's core with one thing changed.

The hold task (:mod:`exohand.testbed.hand_hold`) closes the planned tripod on the 50 mm sphere
through the exo, blends in the planned forces and lets go of the ball; in every run the ball
leaves the grasp within 0.03-0.35 s. This script reruns that core on testbed seeds and the three
hand orientations with one of these changed, and prints per run how long the ball stayed
within 2 cm and 15° of its pose at the release (the task's rule) and where it was at the end:

* ``--cone-mu MU``: the planned forces distributed as if the friction coefficient were MU (a
  grip with a friction margin: each pad's tangential force ≤ MU × its normal force), the
  plant's friction left at 0.8;
* ``--contact-stiffness K [--contact-damping D]``: after the release each contact point held
  where it was then, f += K (p₀ − p̂) − D v̂ [N/m, N·s/m], p̂ the contact point at the posture
  the exo encoders give (the controller's models), down the same force chain;
* ``--release-ramp S``: the support let go over S seconds instead of at once (the weld holding
  the ball softened, its time constant τ₀ / (1 − t/S), then off);
* ``--mass-fraction X``: the ball at X × the plan's capacity in that orientation;
* ``--friction no_slip``: ``HandPlant(friction="no_slip")`` (MuJoCo's no-slip pass, impratio 10);
* ``--condim 4``: the plant's object contacts with torsional friction (MuJoCo's condim 4,
  the plant's torsion length ``CONTACT_TORSION``; condim 3, none, is the plant's);
* ``--no-rotation-limit``: the ball counted as held while within 2 cm, however it turns;
* ``--object NAME --grasp TYPE``: instead of the task's plan, the planner's best two plans of
  that type on a sweep object (``grasp.sweep.sweep_objects``), its pose searched, through the
  exo (12 candidates, seed 0, 30 g).

``--cone-use`` prints the planned forces' tangential / normal ratio per pad for the task's
plan and every plan of a 24-candidate search at its pose, and the angles between the pads'
normals; ``--trace`` prints MuJoCo's contact forces and slip speeds every 5 ms after the release
(seed and orientation: the first given).

    python benchmarks/hold_variants.py [--seeds 1 2] [--hold 2] [--cone-mu 0.5]
        [--contact-stiffness 100] [--contact-damping 0.5] [--release-ramp 0.5]
        [--mass-fraction 1] [--friction soft|no_slip] [--no-rotation-limit] [--cone-use]
        [--trace] [--object golf_ball --grasp palmar_pinch] [--condim 4]
"""

from __future__ import annotations

import argparse
import copy
import itertools
import math

import mujoco
import numpy as np

from exohand.control.grasp import GraspContact, HandGraspController
from exohand.grasp.forces import distribute_forces
from exohand.testbed import hand_hold as H
from exohand.testbed.hand_plant import HandPlant

VELOCITY_CUTOFF = 20.0  # [Hz] the contact points' velocity low-pass (the controller's own)


def planned_forces(hx, plan, T, gravity, mass: float, mu: float | None, com=(0.0, 0.0, 0.0)):
    """Per finger the planned force on the object, hand frame [N] (None: not feasible)."""
    contacts = plan.contacts
    if mu is not None:  # the same contacts with another friction coefficient
        contacts = []
        for c in plan.contacts:
            c2 = copy.copy(c)
            object.__setattr__(c2, "mu", mu)  # (a frozen dataclass: a copy changed)
            contacts.append(c2)
    fd = distribute_forces(tuple(contacts), mass=mass, gravity=np.asarray(gravity, float),
                           com=np.asarray(com, float), hand_exo=hx, q=plan.q, T_hand_object=T,
                           disturbances=False)["gravity"]
    if not fd.feasible:
        return None
    R = T[:3, :3]
    return {c.finger: R @ f[:3] for c, f in zip(plan.contacts, fd.forces, strict=True)}


def ratios(plan, forces, T) -> dict:
    """Each pad's planned tangential / normal force."""
    out = {}
    for c in plan.contacts:
        n, f = T[:3, :3] @ c.normal, forces[c.finger]
        fn = float(n @ f)
        out[c.finger] = float(np.linalg.norm(f - fn * n)) / fn
    return out


def contact_point(ctrl, hx, f: str, m) -> np.ndarray:
    """The contact point at the posture the exo encoders give, hand frame [m]."""
    module = hx.modules[f]
    fi = module.finger
    _, D = ctrl._contact_state(f, fi.clip(module.finger_angles(m.exo[f])))
    T = fi.T_hand_base @ D
    return T[:3, :3] @ ctrl._offset[f] + T[:3, 3]


def mujoco_contacts(plant) -> list:
    """(hand body, normal force [N], tangential force [N], slip speed [mm/s]) per ball contact."""
    M, D, lay = plant.model, plant.data, plant._layout
    ob = lay.object_body
    f6, jo, jb = np.zeros(6), np.zeros((3, M.nv)), np.zeros((3, M.nv))
    out = []
    for i in range(D.ncon):
        c = D.contact[i]
        if c.geom1 not in lay.object_geoms and c.geom2 not in lay.object_geoms:
            continue
        other = c.geom2 if c.geom1 in lay.object_geoms else c.geom1
        body = int(M.geom_bodyid[other])
        mujoco.mj_contactForce(M, D, i, f6)
        mujoco.mj_jac(M, D, jo, None, c.pos, ob)
        mujoco.mj_jac(M, D, jb, None, c.pos, body)
        rel = (jo - jb) @ D.qvel
        n = c.frame[:3]
        slip = float(np.linalg.norm(rel - (rel @ n) * n))
        out.append((mujoco.mj_id2name(M, mujoco.mjtObj.mjOBJ_BODY, body), float(f6[0]),
                    float(np.linalg.norm(f6[1:3])), 1e3 * slip))
    return out


def run(hx, plan, T, seed: int, gravity, mass: float, a, obj=None) -> dict:
    """One close–blend–release–hold run with the options of ``a`` (``obj``: the ball)."""
    spec = H._spec(obj, mass, H.BALL_FRICTION)
    forces = planned_forces(hx, plan, T, gravity, mass, a.cone_mu, spec.com)
    if forces is None:
        return {"planned": False}
    R, p = T[:3, :3], T[:3, 3]
    contacts = {c.finger: GraspContact(R @ c.point + p, R @ c.normal, np.zeros(3))
                for c in plan.contacts}
    start = {}
    for f, q in plan.q.items():
        q = np.array(q, dtype=float)
        q[list(H.FLEXION[f])] -= H.OPENING
        start[f] = hx.modules[f].exo_angles(hx.modules[f].finger.clip(q))
    plant = HandPlant(seed=seed, subject="testbed", obj=spec,
                      obj_pose=T, exo=start, gravity_hand=gravity, friction=a.friction)
    if a.condim is not None:  # the compiled model's object geom (a diagnostic)
        plant.model.geom_condim[plant.model.geom("object").id] = a.condim
    ctrl = HandGraspController(hx, contacts, dt=plant.timestep, posture=plan.q,
                               gravity_hand=gravity, **H.HOLD_VARIANTS["chain"])
    dt = plant.timestep
    eq, tau0 = plant._hold_eq, float(plant.model.eq_solref[plant._hold_eq][0])
    n_release = int(round((ctrl.close_time + ctrl.blend_time + H.SETTLE) / dt))
    n = n_release + int(round(a.hold / dt))
    lowpass = 1.0 - math.exp(-2.0 * math.pi * VELOCITY_CUTOFF * dt)
    turn_limit = math.inf if a.no_rotation_limit else H.MAX_ROTATION
    m, P0, anchor, last = plant.measure(), None, None, None
    velocity = {f: np.zeros(3) for f in contacts}
    held, k_release = a.hold, None
    n_window, errors = int(round(H.SETTLE / dt)), []
    for k in range(n):
        asked = forces
        if P0 is not None and a.contact_stiffness > 0.0:
            points = {f: contact_point(ctrl, hx, f, m) for f in contacts}
            anchor = points if anchor is None else anchor
            if last is not None:
                for f in contacts:
                    velocity[f] += lowpass * ((points[f] - last[f]) / dt - velocity[f])
            last = points
            asked = {f: forces[f] + a.contact_stiffness * (anchor[f] - points[f])
                     - a.contact_damping * velocity[f] for f in contacts}
        m = plant.step(ctrl.step(m, forces=asked))
        if P0 is None:
            if k + 1 > n_release - n_window:  # the pads' forces against the plan's (the task's)
                errors += [float(np.sum((m.pad_forces[f] - forces[f]) ** 2)) for f in forces]
            if k + 1 == n_release:
                P0, k_release = m.true_object_pose.copy(), k + 1
                if a.release_ramp == 0.0:
                    plant.release_object()
            continue
        t = (k + 1 - k_release) * dt
        if a.release_ramp > 0.0 and plant.data.eq_active[eq]:
            if t < a.release_ramp:
                plant.model.eq_solref[eq][0] = tau0 / max(1e-3, 1.0 - t / a.release_ramp)
            else:
                plant.release_object()
        if a.trace and k % 5 == 4 and t <= 0.1:
            drift, turn = H._moved(P0, m.true_object_pose)
            print(f"    t + {1e3 * t:.0f} ms: drift {1e3 * drift:.2f} mm, turned "
                  f"{math.degrees(turn):.1f}°; (body, normal N, tangential N, slip mm/s): "
                  + "; ".join(f"{b} {fn:.2f} {ft:.2f} {v:.0f}"
                              for b, fn, ft, v in mujoco_contacts(plant)))
        drift, turn = H._moved(P0, m.true_object_pose)
        if drift > H.MAX_DISPLACEMENT or turn > turn_limit:
            held = t
            break
    drift, turn = H._moved(P0, m.true_object_pose)
    return {"planned": True, "held_s": held, "success": held >= a.hold,
            "drift_mm": 1e3 * drift, "rotation_deg": math.degrees(turn),
            "ratios": ratios(plan, forces, T), "force_rmse": math.sqrt(float(np.mean(errors)))}


def cone_use(hx, plan, T) -> None:
    """The planned forces' tangential / normal ratios: the task's plan, then a wider search."""
    from exohand.grasp.objects import Sphere
    from exohand.grasp.planner import plan_grasps

    print("the task's plan (μ 0.8): tangential / normal force per pad, gravity case")
    for label, fraction in (("at the capacity", 1.0), ("at half of it", 0.5)):
        for o, g in H.HOLD_ORIENTATIONS.items():
            mass = fraction * H.hold_capacity(hx, plan, T, g)
            r = ratios(plan, planned_forces(hx, plan, T, g, mass, None), T)
            print(f"  {label}, {o} ({1e3 * mass:.1f} g): "
                  + ", ".join(f"{f} {v:.2f}" for f, v in r.items()))
    normals = {c.finger: c.normal for c in plan.contacts}
    print("  angles between the pads' normals: " + ", ".join(
        f"{a}–{b} {math.degrees(math.acos(float(np.clip(normals[a] @ normals[b], -1, 1)))):.0f}°"
        for a, b in itertools.combinations(normals, 2)))
    plans = plan_grasps(hx.hand, Sphere(radius=H.BALL_RADIUS, mass=0.02), grasp="tripod",
                        T_hand_object=T, hand_exo=hx, mu=H.PLAN_MU, samples=24,
                        seed=H.PLAN_SEED, keep=24)
    g = H.HOLD_ORIENTATIONS["palm_up"]
    worst = []
    for pl in plans:
        cap = H.hold_capacity(hx, pl, T, g)
        forces = planned_forces(hx, pl, T, g, 0.5 * cap, None) if cap > 0.0 else None
        if forces is not None:
            worst.append(max(ratios(pl, forces, T).values()))
    print(f"24 candidates at the task's pose: {len(worst)} plans hold mass palm up; the largest "
          f"ratio per plan at half its capacity: {min(worst):.2f}–{max(worst):.2f} "
          f"(median {float(np.median(worst)):.2f})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--hold", type=float, default=2.0, help="[s] after the release")
    parser.add_argument("--cone-mu", type=float, default=None)
    parser.add_argument("--contact-stiffness", type=float, default=0.0, help="[N/m]")
    parser.add_argument("--contact-damping", type=float, default=0.0, help="[N·s/m]")
    parser.add_argument("--release-ramp", type=float, default=0.0, help="[s]")
    parser.add_argument("--mass-fraction", type=float, default=1.0)
    parser.add_argument("--friction", default="soft", choices=("soft", "no_slip"))
    parser.add_argument("--no-rotation-limit", action="store_true")
    parser.add_argument("--orientations", nargs="+", default=list(H.HOLD_ORIENTATIONS),
                        choices=list(H.HOLD_ORIENTATIONS))
    parser.add_argument("--condim", type=int, default=None, choices=(3, 4, 6))
    parser.add_argument("--cone-use", action="store_true")
    parser.add_argument("--trace", action="store_true")
    parser.add_argument("--object", default=None, help="a sweep object (with --grasp)")
    parser.add_argument("--grasp", default="palmar_pinch")
    a = parser.parse_args()
    hx, plan, T = H.hold_plan()
    if a.cone_use:
        cone_use(hx, plan, T)
        return
    obj, plans = None, [plan]
    if a.object is not None:
        from exohand.grasp.planner import plan_grasps
        from exohand.grasp.sweep import sweep_objects

        obj = sweep_objects()[a.object]
        plans = list(plan_grasps(hx.hand, obj, grasp=a.grasp, hand_exo=hx, mass=0.03,
                                 mu=H.PLAN_MU, samples=12, seed=0, keep=2))
        print(f"{a.grasp} on {a.object}: capacities "
              + ", ".join(f"{1e3 * p.capacity.mass:.0f} g" for p in plans))
    held = runs = 0
    for i, pl in enumerate(plans):
        T = pl.T_hand_object if obj is not None else T
        for seed in a.seeds:
            for o in a.orientations:
                g = H.HOLD_ORIENTATIONS[o]
                mass = a.mass_fraction * H.hold_capacity(hx, pl, T, g, obj=obj)
                runs += 1
                r = run(hx, pl, T, seed, g, mass, a, obj) if mass > 0.0 else {"planned": False}
                if not r["planned"]:
                    print(f"plan {i}, seed {seed}, {o}: no forces for {1e3 * mass:.1f} g")
                    continue
                held += r["success"]
                print(f"plan {i}, seed {seed}, {o} ({1e3 * mass:.1f} g): held "
                      f"{r['held_s']:.3f} s, drift {r['drift_mm']:.1f} mm, turned "
                      f"{r['rotation_deg']:.1f}°; pad force RMSE before the release "
                      f"{r['force_rmse']:.2f} N; planned tangential / normal "
                      + ", ".join(f"{f} {v:.2f}" for f, v in r["ratios"].items()), flush=True)
                if a.trace:
                    a.trace = False  # the first run only
    print(f"held {held} of {runs}")


if __name__ == "__main__":
    main()
