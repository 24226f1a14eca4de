"""A diagnosis of the hand-hold task (issue 22): a planned tripod held through the exo.

The task itself is :mod:`exohand.testbed.hand_hold` (the ball at the plan's capacity); this
script runs its core with diagnostics and options that change the plant. The grasp planner's
tripod on the 50 mm sphere of ``tasks/grasp_tripod.toml`` (through the
exo, its pose given: ``grasp.plan_grasps(T_hand_object=...)``, samples 2, seed 1), then per
testbed seed and hand orientation (palm up, sideways, down) the hand plant: the fingers start
0.1 rad open on every flexion joint, :class:`~exohand.control.grasp.HandGraspController`
closes them onto the plan's posture and blends in the planned forces for that orientation
(``grasp.distribute_forces``, the ball's mass), the ball is released when the blend ends and
the run goes on for ``--hold`` seconds. Printed per run: the ball's drift and rotation from its
pose at the release (the grasp planner's check counts < 20 mm and < 15° as held), each
finger's pad normal force just before the release against the plan's, the error of its
tangential part, what the weld holding the ball carries then (the contact forces' sum plus
the weight: what the fingers leave unbalanced), the share of the steps after the release
with each pad in contact (> 0.05 N), and how far MuJoCo's contact points sit from the planned
ones at the release.

    python benchmarks/diagnose_hold.py [SEED ...] [--mass 0.02] [--hold 2.0] [--shrink 0.0]
                                       [--hold-stiffness K] [--freeze-motors] [--condim 4]
                                       [--tangential-stiffness 100] [--squeeze 2] [--exact]
                                       [--contact-from-run] [--frictionless] [--weightless]
                                       [--midpoint all|PREFIX,...] [--object-stiffness K]
                                       [--object-source pads|mocap] [--finger-damping B]
                                       [--no-creep] [--drives] [--statics] [--trace]
                                       [--grasp-check]

``--shrink``: the plant's ball that much smaller in radius than the planned one [m] (the hand
plant's test does it: the URDF's capsules are fatter than the planner's pad points).
"""

from __future__ import annotations

import argparse
import math

import mujoco
import numpy as np

import exohand as eh
from exohand import grasp
from exohand.control.grasp import GraspContact, HandGraspController
from exohand.testbed.hand_plant import BRACED, HandPlant, hand_parameter_table

FLEXION = {"thumb": (1, 3, 4), "index": (1, 2, 3), "middle": (1, 2, 3)}
ORIENTATIONS = {"palm up": (0.0, -9.81, 0.0), "palm sideways": (0.0, 0.0, -9.81),
                "palm down": (0.0, 9.81, 0.0)}
OPENING = 0.1  # [rad] on every flexion joint at the start
CONTACT = 0.05  # [N]
OBJECT_DAMPING = 1.0  # [N s/m] with --object-stiffness
OBJECT_PUSH = 1.0  # [N] the largest push --object-stiffness adds (a fallen ball is metres off)


def run(hx, plan, T, obj, seed: int, gravity, mass: float, hold: float, shrink: float,
        hold_stiffness: float | None = None, freeze: bool = False,
        condim: int | None = None, tangential: float = 0.0, squeeze: float = 1.0,
        exact: bool = False, at: dict | None = None, frictionless: bool = False,
        midpoint: tuple = (), weightless: bool = False, object_stiffness: float = 0.0,
        no_creep: bool = False, trace: bool = False, source: str = "pads",
        finger_damping: float | None = None) -> dict:
    """One close–release–hold run; its drift [mm], rotation [°], forces and contact shares.

    ``at``: finger → a point fixed on its distal segment (distal frame) [m] where the
    controller puts the contact instead of the plan's (``--contact-from-run``).
    """
    R, p = T[:3, :3], T[:3, 3]
    fd = grasp.distribute_forces(plan.contacts, mass=squeeze * mass, gravity=gravity,
                                 com=obj.com,
                                 hand_exo=hx, q=plan.q, T_hand_object=T,
                                 disturbances=False)["gravity"]
    contacts = {c.finger: GraspContact(R @ c.point + p, R @ c.normal, R @ f[:3])
                for c, f in zip(plan.contacts, fd.forces, strict=True)}
    for f, offset in (at or {}).items():  # that point where the planned posture puts it
        fi = hx.modules[f].finger
        D = fi.T_hand_base @ fi.pose(plan.q[f], f"{f}_distal")
        c = contacts[f]
        contacts[f] = GraspContact(D[:3, :3] @ offset + D[:3, 3], c.normal, c.force)
    start = {}
    for f, q in plan.q.items():
        q = q.copy()
        q[list(FLEXION[f])] -= OPENING
        start[f] = hx.modules[f].exo_angles(hx.modules[f].finger.clip(q))
    ball = grasp.Sphere(radius=obj.radius - shrink, mass=mass).spec(friction=0.8)
    table = hand_parameter_table("testbed")
    values = {}
    if midpoint:  # --midpoint: those parameters at their range's middle (first: the options
        # below override it)
        values.update({k: 0.5 * (p.low + p.high) for k, p in table.items()
                       if "all" in midpoint or k.startswith(midpoint)})
    if exact:  # --exact: the plant's geometry as the controller's model has it (segment-length
        # errors and exo mount offsets zeroed; what the model's geometry error costs)
        kinds = ("proximal_error", "middle_error", "mount_dx", "mount_dy")
        values.update({f"{k}_{f}": 0.0 for k in kinds for f in ("index", "middle", "thumb")})
    if frictionless:  # --frictionless: no sheath friction, no finger-joint dry friction
        values.update({k: 0.0 for k in table if k.startswith(("sheath_mu_", "finger_friction_"))})
    if finger_damping is not None:  # --finger-damping: every finger joint's, N m s/rad
        values.update({k: finger_damping for k in table if k.startswith("finger_damping_")})
    plant = HandPlant(seed=seed, subject="testbed", obj=ball, obj_pose=T, exo=start,
                      gravity_hand=gravity, values=values,
                      friction="no_slip" if no_creep else "soft")
    if weightless:  # --weightless: hand and exo links at 1e-3 of their mass (motors kept)
        model = plant.model
        for b in range(1, model.nbody):
            if b != plant._layout.object_body and not model.body(b).name.startswith("motor_"):
                model.body_mass[b] *= 1e-3
                model.body_inertia[b] *= 1e-3
        # the constants MuJoCo derives from the masses (the constraints' softness uses them),
        # on a scratch MjData so that the plant's state is left as it is
        mujoco.mj_setConst(model, mujoco.MjData(model))
    if condim is not None:  # --condim: the compiled model's ball geom edited (a diagnostic)
        plant.model.geom_condim[plant.model.geom("object").id] = condim
    options = {"tangential_stiffness": tangential}
    if hold_stiffness is not None:
        options["hold_stiffness"] = hold_stiffness
    g_model = np.zeros(3) if weightless else np.asarray(gravity, dtype=float)
    ctrl = HandGraspController(hx, contacts, dt=plant.timestep, posture=plan.q,
                               gravity_hand=g_model, **options)
    release = ctrl.close_time + ctrl.blend_time
    m = plant.measure()
    before, after, P0 = None, [], None
    cmd = None
    goal, centroid, velocity = None, None, np.zeros(3)
    for k in range(int(round((release + hold) / plant.timestep))):
        if not (freeze and P0 is not None):  # --freeze-motors: the release's set-points kept
            forces = None
            if object_stiffness > 0.0:  # --object-stiffness: held where it was at the release
                centroid, velocity = _object_position(ctrl, hx, contacts, m, centroid,
                                                      velocity, plant.timestep, source)
                if P0 is not None:
                    goal = centroid if goal is None else goal
                    push = object_stiffness * (goal - centroid) - OBJECT_DAMPING * velocity
                    push *= min(1.0, OBJECT_PUSH / max(float(np.linalg.norm(push)), 1e-12))
                    forces = {f: c.force + push / len(contacts) for f, c in contacts.items()}
            cmd = ctrl.step(m, forces=forces)
        m = plant.step(cmd)
        if P0 is None and k * plant.timestep >= release:
            before = {f: float(c.normal @ m.pad_forces[f]) for f, c in contacts.items()}
            # what the weld carries: the contacts' sum plus the weight, off zero [N]
            held_by_weld = float(np.linalg.norm(sum(m.pad_forces.values()) + m.other_force
                                                + mass * np.asarray(gravity)))
            tangential = {f: float(np.linalg.norm(
                (np.eye(3) - np.outer(c.normal, c.normal)) @ (m.pad_forces[f] - c.force)))
                for f, c in contacts.items()}
            offsets = _contact_offsets(plant, contacts)
            delivery = {f: _delivery_error(plant, ctrl, hx, f, m) for f in contacts}
            statics = {f: _statics(plant, ctrl, hx, f, m, contacts[f]) for f in contacts}
            force_error = {f: float(np.linalg.norm(m.pad_forces[f] - c.force))
                           for f, c in contacts.items()}
            touch = _contact_points(plant, hx, m)
            plant.release_object()
            P0 = m.true_object_pose.copy()
        elif P0 is not None:
            if trace and len(after) % 10 == 0 and len(after) <= 150:  # --trace, every 10 ms
                moved = 1e3 * (m.true_object_pose[:3, 3] - P0[:3, 3])
                normal = {f: float(c.normal @ m.pad_forces[f]) for f, c in contacts.items()}
                print(f"t + {len(after)} ms: ball moved {np.round(moved, 2).tolist()} mm; "
                      "pad normal / tangential [N]: " + ", ".join(
                          f"{f} {normal[f]:.2f} / "
                          f"{np.linalg.norm(m.pad_forces[f] - normal[f] * c.normal):.2f}"
                          for f, c in contacts.items()))
            after.append([float(c.normal @ m.pad_forces[f]) > CONTACT
                          for f, c in contacts.items()])
    P = m.true_object_pose
    cos = (np.trace(P0[:3, :3].T @ P[:3, :3]) - 1.0) / 2.0
    return {"drift_mm": 1e3 * float(np.linalg.norm(P[:3, 3] - P0[:3, 3])),
            "rotation_deg": math.degrees(math.acos(float(np.clip(cos, -1.0, 1.0)))),
            "before_N": before,
            "planned_N": {f: float(c.normal @ c.force) for f, c in contacts.items()},
            "weld_N": held_by_weld, "tangential_error_N": tangential,
            "contact_offset_mm": offsets, "contact_points": touch,
            "delivery_N": delivery, "force_error_N": force_error, "statics": statics,
            "contact": dict(zip(contacts, np.mean(after, axis=0).tolist(), strict=True))}


def _object_position(ctrl, hx, contacts, m, last, velocity, dt, source: str):
    """(The object's position estimate [m], its 20 Hz low-passed velocity [m/s]).

    ``source`` ``"pads"``: the contact points' centroid at the posture the exo encoders give
    (the controller's models); ``"mocap"``: the object's motion-capture marker. ``last``: the
    previous step's estimate (None at the first).
    """
    if source == "mocap":
        c = m.object_pose[:3, 3].copy()
        if last is not None:
            a = 1.0 - math.exp(-2.0 * math.pi * 20.0 * dt)
            velocity = velocity + a * ((c - last) / dt - velocity)
        return c, velocity
    points = []
    for f in contacts:
        module = hx.modules[f]
        fi = module.finger
        _, D = ctrl._contact_state(f, fi.clip(module.finger_angles(m.exo[f])))
        T = fi.T_hand_base @ D
        points.append(T[:3, :3] @ ctrl._offset[f] + T[:3, 3])
    c = np.mean(points, axis=0)
    if last is not None:
        a = 1.0 - math.exp(-2.0 * math.pi * 20.0 * dt)
        velocity = velocity + a * ((c - last) / dt - velocity)
    return c, velocity


def _delivery_error(plant, ctrl, hx, f: str, m) -> float:
    """How far the springs' torques miss the controller's, as a pad force [N].

    Each SEA's true torque (the plant's own spring law, dead band and offsets, at the true motor
    and exo angles) less the controller's demand, mapped to a force on the object by the
    model's chain at the finger posture the model gives for the true exo angles (least
    squares over the finger's four exo joints).
    """
    v, module = plant.values, hx.modules[f]
    tau = []
    for i, name in enumerate(module.joint_names):
        j = f"{f}_{name.split('_exo_')[1]}"
        rm, rj = v["pulley_motor"], v[f"pulley_{j}"]
        c, a = v[f"backlash_{j}"], v[f"backlash_asymmetry_{j}"]
        x = (rm * (m.true_motor[f][i] - v[f"motor_offset_{j}"])
             - rj * (m.true_exo[f][i] - v[f"sea_rest_{j}"]))
        hi, lo = rm * c * (1.0 + a), -rm * c * (1.0 - a)
        x = x - hi if x > hi else (x - lo if x < lo else 0.0)
        tau.append(2.0 * v[f"spring_{j}"] * rj * x)
    qf = module.finger.clip(module.finger_angles(m.true_exo[f]))
    Jc, _ = ctrl._contact_state(f, qf)
    _, J = module.exo_angles_and_jacobian(qf)
    A = J.T @ Jc.T @ module.finger.T_hand_base[:3, :3].T
    df = np.linalg.lstsq(A, np.array(tau) - ctrl.tau_d[f], rcond=None)[0]
    return float(np.linalg.norm(df))


def _statics(plant, ctrl, hx, f: str, m, c) -> tuple[float, float, float, float]:
    """The contact's torques on finger ``f``'s joints in the plant against the plan's.

    Returns (|τ_c − τ_plan| [N·m], the smallest singular value of the map from the pad force
    to those torques [m], the force error that torque error alone makes through the map (least
    squares) [N], the pad force's error [N]). τ_c: MuJoCo's contact forces on the finger's
    links through their joint Jacobians (``mujoco.mj_jac``) at the true angles; τ_plan: the
    contact's planned force (without the tangential-stiffness term of
    ``--tangential-stiffness``) at the controller's contact point (the plan's, or
    ``--contact-from-run``'s) through the controller's contact Jacobian at the same angles. A
    braced thumb joint (a revolute brace) is left out. What the torque error leaves of the
    force error is the contact's place.
    """
    import mujoco

    model, data, lay = plant.model, plant.data, plant._layout
    names = tuple(j for j in plant.joint_names["finger"][f] if j != BRACED)
    dofs = [int(model.joint(j).dofadr[0]) for j in names]
    bodies = {b for b in range(model.nbody) if any(
        int(model.jnt_bodyid[model.joint(j).id]) == b for j in names)}
    tau = np.zeros(model.nv)
    f6, jacp = np.zeros(6), np.zeros((3, model.nv))
    for i in range(data.ncon):
        con = data.contact[i]
        if con.geom1 in lay.object_geoms:
            hand_geom, sign = con.geom2, 1.0  # the object (geom1) pushes the hand (geom2)
        elif con.geom2 in lay.object_geoms:
            hand_geom, sign = con.geom1, -1.0
        else:
            continue
        body = int(model.geom_bodyid[hand_geom])
        if not _descends(model, body, bodies):
            continue
        mujoco.mj_contactForce(model, data, i, f6)
        force = sign * (con.frame.reshape(3, 3).T @ f6[:3])
        mujoco.mj_jac(model, data, jacp, None, con.pos, body)
        tau += jacp.T @ force
    module = hx.modules[f]
    fi = module.finger
    read = {j: float(data.qpos[model.joint(j).qposadr[0]]) for j in names}
    qf = np.array([read.get(j, module.held.get(j, 0.0)) for j in fi.joint_names])
    Jc, _ = ctrl._contact_state(f, qf)
    rows = [fi.joint_names.index(j) for j in names]  # the plant's joints (no braced one)
    A = -(Jc.T @ fi.T_hand_base[:3, :3].T)[rows]  # force on the object -> finger torques
    error = tau[dofs] - A @ c.force
    df = np.linalg.lstsq(A, error, rcond=None)[0]
    sigma = np.linalg.svd(A, compute_uv=False)[-1]
    return (float(np.linalg.norm(error)), float(sigma), float(np.linalg.norm(df)),
            float(np.linalg.norm(m.pad_forces[f] - c.force)))


def _descends(model, body: int, roots: set) -> bool:
    """Whether ``body`` is one of ``roots`` or below one of them in MuJoCo's tree."""
    while body > 0:
        if body in roots:
            return True
        body = int(model.body_parentid[body])
    return False


def _touch_points(plant) -> dict:
    """Per finger touching the ball: its distal-segment contacts' mean point, hand frame [m].

    Weighted by MuJoCo's normal forces.
    """
    import mujoco

    m, d, lay = plant.model, plant.data, plant._layout
    owner = {b: f for f, b in lay.pad_bodies.items()}
    sums: dict = {}
    f6 = np.zeros(6)
    for i in range(d.ncon):
        con = d.contact[i]
        other = con.geom2 if con.geom1 in lay.object_geoms else (
            con.geom1 if con.geom2 in lay.object_geoms else None)
        finger = None if other is None else owner.get(int(m.geom_bodyid[other]))
        if finger is not None:
            mujoco.mj_contactForce(m, d, i, f6)
            s = sums.setdefault(finger, [np.zeros(3), 0.0])
            s[0] += f6[0] * con.pos
            s[1] += f6[0]
    return {f: p / w for f, (p, w) in sums.items() if w > 0.0}


def _contact_offsets(plant, contacts) -> dict:
    """Per finger: how far MuJoCo's contact points with the ball sit from the planned one [mm].

    None where the finger does not touch.
    """
    touch = _touch_points(plant)
    return {f: (1e3 * float(np.linalg.norm(touch[f] - c.point)) if f in touch else None)
            for f, c in contacts.items()}


def _contact_points(plant, hx, m) -> dict:
    """Per finger touching the ball: where its contacts are on its distal segment [m].

    :func:`_touch_points` in the distal frame at the plant's true finger angles (the
    controller's model of the segment; a braced joint at its brace).
    """
    out = {}
    for f, p in _touch_points(plant).items():
        module = hx.modules[f]
        fi = module.finger
        read = dict(zip(plant.joint_names["finger"][f], m.true_finger[f], strict=True))
        q = np.array([read.get(j, module.held.get(j, 0.0)) for j in fi.joint_names])
        D = fi.T_hand_base @ fi.pose(fi.clip(q), f"{f}_distal")
        out[f] = D[:3, :3].T @ (p - D[:3, 3])
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("seeds", nargs="*", type=int, default=[1])
    parser.add_argument("--mass", type=float, default=0.02, help="the ball's [kg]")
    parser.add_argument("--hold", type=float, default=2.0, help="[s] after the release")
    parser.add_argument("--shrink", type=float, default=0.0, help="[m] off the plant's ball")
    parser.add_argument("--hold-stiffness", type=float, default=None,
                        help="[N·m/rad] the force phase's posture term (default: the "
                             "controller's HOLD_STIFFNESS)")
    parser.add_argument("--condim", type=int, default=None, choices=(1, 3, 4, 6),
                        help="MuJoCo's contact dimension on the ball (the plant's is 3: no "
                             "torsional friction; 4 adds it, the plant's torsion length)")
    parser.add_argument("--tangential-stiffness", type=float, default=0.0,
                        help="[N/m] HandGraspController(tangential_stiffness=) (default 0; "
                             "the pinch task uses hand_experiments.TANGENTIAL_STIFFNESS)")
    parser.add_argument("--squeeze", type=float, default=1.0,
                        help="plan the forces for this many times the ball's mass (a grip "
                             "safety margin; default 1)")
    parser.add_argument("--exact", action="store_true",
                        help="the plant's segment-length errors and exo mount offsets zeroed "
                             "(its geometry the controller's model)")
    parser.add_argument("--contact-from-run", action="store_true",
                        help="run twice: the second puts each finger's contact where MuJoCo's "
                             "contacts were on its segment at the first run's release")
    parser.add_argument("--midpoint", default="",
                        help="comma-separated parameter-name prefixes (or 'all') set to their "
                             "range's middle, the controller's nominal value")
    parser.add_argument("--weightless", action="store_true",
                        help="the plant's hand and exo links at 1e-3 of their mass, the "
                             "controller's weight terms off")
    parser.add_argument("--object-stiffness", type=float, default=0.0,
                        help="[N/m] after the release, hold the object where it was then: each "
                             "pad's force += K (x0 - x^)/n - D v^/n, D = OBJECT_DAMPING")
    parser.add_argument("--object-source", choices=("pads", "mocap"), default="pads",
                        help="--object-stiffness's position: the pads' centroid from the exo "
                             "encoders, or the object's motion capture")
    parser.add_argument("--finger-damping", type=float, default=None,
                        help="[N·m·s/rad] every finger joint's damping (the testbed's: "
                             "1e-4-5e-4 sampled; the human's 1e-3-5e-3)")
    parser.add_argument("--no-creep", action="store_true",
                        help="HandPlant(friction='no_slip'): the grasp physics check's "
                             "friction (impratio 10, MuJoCo's no-slip pass) instead of the "
                             "plant's default 'soft' (impratio 1, no no-slip pass)")
    parser.add_argument("--trace", action="store_true",
                        help="print the ball's motion and the pad forces every 10 ms for the "
                             "first 150 ms after the release")
    parser.add_argument("--statics", action="store_true",
                        help="also print, per finger at the release, how far the contact's "
                             "torques on the finger joints are from the plan's and what force "
                             "error that makes")
    parser.add_argument("--drives", action="store_true",
                        help="also print, per finger at the release, the springs' torque error "
                             "as a pad force and the pad force's error [N]")
    parser.add_argument("--grasp-check", action="store_true",
                        help="first, the same plan in the grasp planner's own MuJoCo check "
                             "(grasp.check_grasp: finger joints held by servos plus the "
                             "planned torques, no exo, its no-slip friction), palm up as "
                             "planned, at --mass and at the plan's capacity")
    parser.add_argument("--frictionless", action="store_true",
                        help="the plant's sheath friction and finger-joint dry friction zeroed")
    parser.add_argument("--freeze-motors", action="store_true",
                        help="after the release, hold the motors at their last set-points "
                             "(no torque loop)")
    args = parser.parse_args()
    hand = eh.Hand.default()
    hx = eh.HandExo.maestro(hand)
    obj = grasp.Sphere(radius=0.025, mass=args.mass)
    T = np.eye(4)
    T[:3, 3] = [0.09, 0.06, 0.01]  # tasks/grasp_tripod.toml's pose
    plan = grasp.plan_grasps(hand, obj, grasp="tripod", T_hand_object=T, hand_exo=hx, mu=0.8,
                             samples=2, seed=1, keep=1)[0]
    print(f"plan: tripod, capacity {1e3 * plan.capacity.mass:.1f} g, ball {1e3 * args.mass:g} g"
          f", hold {args.hold:g} s after the release\n")
    if args.grasp_check:
        for m in (args.mass, plan.capacity.mass):
            check = grasp.check_grasp(plan, grasp.Sphere(radius=obj.radius, mass=m), hand=hand,
                                      hand_exo=hx, mass=m)
            print(f"grasp.check_grasp at {1e3 * m:.1f} g: held in "
                  f"{sum(d.success for d in check.directions.values())} of 6 (" + ", ".join(
                      f"{k} {1e3 * d.displacement:.1f} mm / {math.degrees(d.rotation):.0f}°"
                      for k, d in check.directions.items()) + ")")
        print()
    print("| seed | orientation | drift [mm] | rotation [°] | pad normal force before the "
          "release / planned [N] | tangential force error [N] | weld's share [N] | in contact "
          "after the release | contact point off the plan [mm] |")
    print("| ---: | --- | ---: | ---: | --- | --- | ---: | --- | --- |")
    for seed in args.seeds:
        for name, g in ORIENTATIONS.items():
            extra = {"frictionless": args.frictionless, "weightless": args.weightless,
                     "object_stiffness": args.object_stiffness, "no_creep": args.no_creep,
                     "trace": args.trace, "source": args.object_source,
                     "finger_damping": args.finger_damping,
                     "midpoint": tuple(p for p in args.midpoint.split(",") if p)}
            options = (args.hold_stiffness, args.freeze_motors, args.condim,
                       args.tangential_stiffness, args.squeeze, args.exact)
            r = run(hx, plan, T, obj, seed, g, args.mass, args.hold, args.shrink, *options,
                    **extra)
            if args.contact_from_run:
                r = run(hx, plan, T, obj, seed, g, args.mass, args.hold, args.shrink, *options,
                        at=r["contact_points"], **extra)
            forces = ", ".join(f"{f} {r['before_N'][f]:.2f} / {r['planned_N'][f]:.2f}"
                               for f in r["planned_N"])
            touch = ", ".join(f"{f} {v:.2f}" for f, v in r["contact"].items())
            tangential = ", ".join(f"{f} {v:.2f}" for f, v in r["tangential_error_N"].items())
            offset = ", ".join(f"{f} " + ("—" if v is None else f"{v:.1f}")
                               for f, v in r["contact_offset_mm"].items())
            print(f"| {seed} | {name} | {r['drift_mm']:.0f} | {r['rotation_deg']:.0f} | "
                  f"{forces} | {tangential} | {r['weld_N']:.2f} | {touch} | {offset} |")
            if args.statics:
                print("|  | the contact's finger-joint torques off the plan's [mN·m] / the "
                      "map's weakest singular value [mm] / the force error they make / the "
                      "pad force's error [N]: " + ", ".join(
                          f"{f} {1e3 * a:.2f} / {1e3 * b:.1f} / {x:.3f} / {y:.3f}"
                          for f, (a, b, x, y) in r["statics"].items()) + " |")
            if args.drives:
                print("|  | springs' error as a pad force / the pad force's error [N]: "
                      + ", ".join(f"{f} {r['delivery_N'][f]:.2f} / {r['force_error_N'][f]:.2f}"
                                  for f in r["planned_N"]) + " |")


if __name__ == "__main__":
    main()
