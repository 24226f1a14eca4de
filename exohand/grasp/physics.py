"""A physics check of a planned grasp, independent of exohand's maps: MuJoCo.

:func:`check_grasp` loads the hand (``hand.urdf``'s ``<collision>`` shapes, its link masses)
and the object (a free body of the plan's mass) into MuJoCo at the planned posture, gravity
on in the plan's hand orientation, and holds the fingers there with joint position servos,
which at that posture press on nothing (the pads only touch the surface). The plan's finger
joint torques (:attr:`ForceDistribution.tau_finger`: pressing with the planned contact forces
and holding the joints' passive stiffness, which the model carries as MuJoCo joint springs)
are applied on top as feed-forward. MuJoCo then finds the contact forces by itself — its own
contact solver, friction cones and dynamics, none of exohand's grasp map, Jacobians or QP —
and the check reports how far the object drifts.

Contact model (MuJoCo soft contacts): the plan's μ on every geom; ``condim`` 3 for a point
contact with friction, 4 for a soft finger (its torsion coefficient [m] is MuJoCo's torsional
friction, the same |τ_n| ≤ γ f_n); elliptic cones (the exact Coulomb cone the QP's inscribed
pyramids lie inside) with ``impratio`` 10 (stiffer friction than normal force, so that a
force inside the cone does not creep); ``solref`` (2 ms, critically damped): a contact time
constant of 4 steps, the stiffest MuJoCo integrates stably at 0.5 ms; default ``solimp``.
Fingertip pulp deformation is left to that softness (a fraction of a millimetre here).

MuJoCo's ``noslip_iterations`` pass (20) is on: the least-force plans sit on the friction
cones of two contacts (zero margin), and MuJoCo's soft friction otherwise creeps — the
default test tripod then drops (555 mm over 1 s). Measured on it: holding also needs the
joint hold soft (5 N·m/rad holds, 20 drops: a stiff hold takes part of the feed-forward the
pads need) and the contacts stiff (2 ms holds, 5 ms drops); ``impratio`` 1 holds too
(0.09 mm). A plan with friction margin (a larger ``min_normal``) is less delicate.

The object is the plan's, at the plan's ``T_hand_object`` and gravity, with its own mass and
centre of mass; the feed-forward is the plan's forces under gravity alone. MuJoCo keeps its
own shapes for the object: its sphere, cylinder, box, ellipsoid and capsule geoms are the
primitives exactly; a :class:`~exohand.grasp.objects.Mesh` becomes a MuJoCo mesh, which MuJoCo
collides by its **convex hull** (its own rule for mesh geoms) — for a non-convex object (the
mug's handle) the check is that hull's, said here rather than hidden.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .. import assets
from .._validate import as_bool, as_float, instance
from ..errors import InvalidInputError
from ..hand.hand import Hand
from .contacts import grasp_matrix
from .forces import PASSIVE_STIFFNESS, REST_POSTURE
from .objects import GraspObject
from .planner import GraspPlan

__all__ = ["GraspCheck", "check_grasp"]

TIMESTEP = 5e-4  # [s]
CONTACT_TIMECONST = 2e-3  # [s] MuJoCo solref[0]: 4 steps
IMPRATIO = 10.0  # friction-to-normal impedance ratio (elliptic cones)
NOSLIP_ITERATIONS = 20  # MuJoCo's no-slip pass: removes the creep of soft friction
HOLD_STIFFNESS = 5.0  # [N·m/rad] the joint hold's position gain [E]
HOLD_DAMPING = 0.02  # [N·m·s/rad] [E]
PULP_RADIUS = 8e-3  # [m] the fingertip pulp's curvature at the contact [E]
ARMATURE = 1e-5  # [kg·m²] per finger joint: gram-scale links need it (REFERENCE §8) [E]


class GraspCheck(NamedTuple):
    """Result of :func:`check_grasp`.

    Attributes
    ----------
    drift : float
        How far the object's centre moved from its planned pose by the end [m].
    held : bool
        ``drift`` below the ``tolerance`` given.
    positions : ndarray, shape (n, 3)
        The object's centre in the hand frame, sampled every 10 ms [m].
    mass : float
        The object's mass [kg].
    contact_forces : ndarray, shape (k,)
        Total normal force MuJoCo finds between each finger of the grasp and the object at
        the end [N] (the plan's are ``plan.forces["gravity"].forces @ n``).
    """

    drift: float
    held: bool
    positions: np.ndarray
    mass: float
    contact_forces: np.ndarray


def check_grasp(plan, obj, *, hand, feedforward: bool = True, duration: float = 1.0,
                tolerance: float = 2e-3) -> GraspCheck:
    """Simulate a planned grasp in MuJoCo and measure the object's drift.

    Parameters
    ----------
    plan : GraspPlan
        From :func:`~exohand.grasp.plan_grasps`, whose forces under gravity are feasible.
    obj : GraspObject
        The object the plan grasps (placed at the plan's ``T_hand_object``).
    hand : Hand
        The hand the plan is for (its ``hand.urdf`` is what MuJoCo loads).
    feedforward : bool
        Apply the plan's finger joint torques on top of the hold (``False``: the hold alone).
    duration : float
        Simulated time [s], 0.01 to 10.
    tolerance : float
        Drift below which the object counts as held [m].

    Returns
    -------
    GraspCheck
    """
    import mujoco  # lazy: the physics check is the only grasp code that needs it

    instance(plan, GraspPlan, "plan", "a GraspPlan (exohand.grasp.plan_grasps)")
    instance(obj, GraspObject, "obj", "the exohand.grasp object the plan grasps")
    instance(hand, Hand, "hand", "an exohand.Hand")
    feedforward = as_bool(feedforward, "feedforward")
    duration = as_float(duration, "duration", "s")
    tolerance = as_float(tolerance, "tolerance", "m")
    if set(plan.q) - set(hand.finger_names) or any(c.finger not in hand.finger_names
                                                   for c in plan.contacts):
        raise InvalidInputError(f"hand has no finger of the plan's ({', '.join(plan.q)}): "
                                "give the hand the plan is for")
    held = plan.forces["gravity"]
    if not held.feasible:
        raise InvalidInputError("check_grasp needs a plan whose forces under gravity are "
                                f"feasible; this one is limited by {', '.join(held.binding)}")
    if not (isinstance(duration, (int, float)) and 0.01 <= duration <= 10.0):
        raise InvalidInputError(f"duration must be a number in [0.01, 10] s, got {duration!r}")
    if not (isinstance(tolerance, (int, float)) and tolerance > 0.0):
        raise InvalidInputError(f"tolerance must be a number > 0 [m], got {tolerance!r}")
    contacts = plan.contacts
    f = np.concatenate([row[:c.size] for row, c in zip(held.forces, contacts, strict=True)])
    w = -grasp_matrix(contacts, com=obj.com) @ f  # the load the forces balance: m g
    T = np.asarray(plan.T_hand_object, dtype=float)
    gravity = np.asarray(plan.gravity, dtype=float)  # in the hand frame
    mass = obj.mass
    if not np.allclose(w, np.concatenate([mass * (T[:3, :3].T @ gravity), np.zeros(3)]),
                       rtol=1e-6, atol=1e-9):
        raise InvalidInputError("obj must be the object the plan grasps (its mass and centre "
                                "of mass are what the plan's forces hold)")
    mu, torsion = contacts[0].mu, contacts[0].torsion
    condim = 4 if contacts[0].model == "soft" else 3

    spec = _spec(hand, obj, mass, gravity, mu, torsion, condim)
    _add_pulps(spec, hand, plan, contacts, T)
    model = spec.compile()
    data = mujoco.MjData(model)
    joints = {}
    for finger, qf in plan.q.items():
        for name, value in zip(hand.finger(finger).joint_names, qf, strict=True):
            j = model.joint(name)
            joints[name] = (int(j.qposadr[0]), int(j.dofadr[0]), float(value))
    for finger in hand.finger_names:  # the fingers not in the grasp: straight
        for name in hand.finger(finger).joint_names:
            if name not in joints:
                j = model.joint(name)
                joints[name] = (int(j.qposadr[0]), int(j.dofadr[0]), 0.0)
    obj = model.body("object")
    free = int(model.jnt_qposadr[obj.jntadr[0]])
    for qadr, _, value in joints.values():
        data.qpos[qadr] = value
    data.qpos[free:free + 3] = T[:3, 3]
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, T[:3, :3].ravel())
    data.qpos[free + 3:free + 7] = quat
    for name, (_, _, value) in joints.items():
        data.ctrl[model.actuator(f"hold_{name}").id] = value
    if feedforward:
        for finger, tau in held.tau_finger.items():
            for name, t in zip(hand.finger(finger).joint_names, tau, strict=True):
                data.qfrc_applied[joints[name][1]] = float(t)
    mujoco.mj_forward(model, data)
    start = data.qpos[free:free + 3].copy()
    positions = [start.copy()]
    steps = int(round(duration / TIMESTEP))
    every = max(1, int(round(0.01 / TIMESTEP)))
    for k in range(1, steps + 1):
        mujoco.mj_step(model, data)
        if k % every == 0:
            positions.append(data.qpos[free:free + 3].copy())
    positions = np.array(positions)
    if not np.isfinite(positions).all():
        raise InvalidInputError("the MuJoCo simulation diverged (NaN): check the plan")
    drift = float(np.linalg.norm(positions[-1] - start))
    return GraspCheck(drift, drift < tolerance, positions, mass,
                      _normal_forces(model, data, [c.finger for c in contacts], hand))


def _spec(hand, obj, mass, gravity, mu, torsion, condim):
    import mujoco

    text = assets.urdf_path("hand").read_text(encoding="utf-8")
    head = text[text.index("<robot"):text.index(">", text.index("<robot")) + 1]
    # MuJoCo imports only the URDF's collision shapes; keep static bodies (REFERENCE §8).
    text = text.replace(head, head + '<mujoco><compiler fusestatic="false" '
                        'discardvisual="true" angle="radian"/></mujoco>', 1)
    spec = mujoco.MjSpec.from_string(text)
    spec.option.timestep = TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.gravity = np.asarray(gravity, dtype=float)
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = IMPRATIO
    spec.option.noslip_iterations = NOSLIP_ITERATIONS
    friction = [mu, torsion, 0.0]
    for geom in spec.geoms:  # hand links touch the object only (contype 1 against 2)
        geom.contype, geom.conaffinity = 1, 0
        geom.condim, geom.friction = condim, friction
        geom.solref = [CONTACT_TIMECONST, 1.0]
    for finger in hand.finger_names:
        for name in hand.finger(finger).joint_names:
            j = spec.joint(name)
            # The finger joints' passive stiffness, as exohand's force QP assumes it
            # (forces.passive_torques): K (q − q_rest).
            j.stiffness = [PASSIVE_STIFFNESS, 0.0, 0.0]
            j.springref = 0.0 if name.endswith("_abad") else REST_POSTURE
            j.armature = ARMATURE
            act = spec.add_actuator(name=f"hold_{name}", target=name,
                                    trntype=mujoco.mjtTrn.mjTRN_JOINT)
            act.set_to_position(kp=HOLD_STIFFNESS, kv=HOLD_DAMPING)
    body = spec.worldbody.add_body(name="object")
    body.add_freejoint()
    geom = body.add_geom(name="object", contype=2, conaffinity=1, condim=condim,
                         friction=friction, solref=[CONTACT_TIMECONST, 1.0])
    _shape(spec, geom, obj, mujoco)
    geom.mass = mass
    return spec


def _add_pulps(spec, hand, plan, contacts, T) -> None:
    """Each touching finger's pulp: a sphere on its distal link, tangent to the object there.

    The distal link's own shapes stop colliding with the object: the planner lets them press
    :data:`~exohand.grasp.planner.SOFT_TISSUE` into it (the pulp's deformation), which a
    rigid overlap in MuJoCo would turn into a spurious squeeze.
    """
    import mujoco

    model = spec.compile()
    data = mujoco.MjData(model)
    for finger, qf in plan.q.items():
        for name, value in zip(hand.finger(finger).joint_names, qf, strict=True):
            data.qpos[model.joint(name).qposadr[0]] = value
    mujoco.mj_kinematics(model, data)
    for c in contacts:
        link = _distal_link(model, hand, c.finger)
        body = spec.body(link)
        for geom in body.geoms:
            geom.contype = 0
        n = T[:3, :3] @ c.normal  # inward normal, hand frame
        centre = T[:3, :3] @ c.point + T[:3, 3] - PULP_RADIUS * n
        b = model.body(link).id
        local = data.xmat[b].reshape(3, 3).T @ (centre - data.xpos[b])
        body.add_geom(name=f"{c.finger}_pulp", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                      size=[PULP_RADIUS, 0.0, 0.0], pos=local, contype=1, conaffinity=0,
                      condim=spec.geoms[0].condim, friction=spec.geoms[0].friction,
                      solref=[CONTACT_TIMECONST, 1.0], mass=0.0)


def _distal_link(model, hand, finger: str) -> str:
    """The MuJoCo body that carries a finger's pad: the child of its last joint."""
    last = hand.finger(finger).joint_names[-1]
    return model.body(model.jnt_bodyid[model.joint(last).id]).name


def _shape(spec, geom, shape, mujoco) -> None:
    """The object's MuJoCo geom: the primitive (sizes are half lengths), or a mesh (its hull)."""
    kind = type(shape).__name__
    if kind == "Sphere":
        geom.type, geom.size = mujoco.mjtGeom.mjGEOM_SPHERE, [shape.radius, 0.0, 0.0]
    elif kind == "Cylinder":
        geom.type = mujoco.mjtGeom.mjGEOM_CYLINDER
        geom.size = [shape.radius, 0.5 * shape.length, 0.0]
    elif kind == "Box":
        geom.type = mujoco.mjtGeom.mjGEOM_BOX
        geom.size = [0.5 * s for s in shape.size]
    elif kind == "Ellipsoid":
        geom.type, geom.size = mujoco.mjtGeom.mjGEOM_ELLIPSOID, list(shape.radii)
    elif kind == "Capsule":
        geom.type = mujoco.mjtGeom.mjGEOM_CAPSULE
        geom.size = [shape.radius, 0.5 * shape.length, 0.0]
    else:
        V, F = shape.surface_mesh()
        spec.add_mesh(name="object_mesh", uservert=np.asarray(V, dtype=float).ravel().tolist(),
                      userface=np.asarray(F, dtype=int).ravel().tolist())
        geom.type, geom.meshname = mujoco.mjtGeom.mjGEOM_MESH, "object_mesh"


def _normal_forces(model, data, fingers, hand) -> np.ndarray:
    import mujoco

    obj = model.body("object").id
    out = np.zeros(len(fingers))
    force = np.zeros(6)
    for i in range(data.ncon):
        con = data.contact[i]
        b1, b2 = model.geom_bodyid[con.geom1], model.geom_bodyid[con.geom2]
        if obj not in (b1, b2):
            continue
        other = model.body(b2 if b1 == obj else b1).name
        for k, finger in enumerate(fingers):
            if other.startswith(f"{finger}_"):
                mujoco.mj_contactForce(model, data, i, force)
                out[k] += force[0]
    return out
