"""Multi-fingertip IK with placo: every finger of a grasp in one problem.

Targets: each finger's pad (or tip) on a point in the hand frame, and optionally the pad's
palmar side (the distal phalanx's +y) facing a direction — a contact's inward normal n — within
a cone. One ``placo.KinematicsSolver`` on the whole hand (``hand.urdf``, with one extra frame
per finger, ``<finger>_pad_in``: ℓ = 10 mm into the finger's palmar side from the pad), joint
limits on, soft position tasks only:

* the pad on its target p;
* ``<finger>_pad_in`` on p + ℓ n — the pad facing n, as a point instead of an orientation: the
  same units as the position, and none of the degeneracies of axis-alignment tasks
  (REFERENCE §2); 1 mm there is 5.7° of pad direction.

Two phases, so that the direction never costs position where both cannot hold: both tasks
first, then the pad tasks alone until they converge (the spare DOF stay where phase one put
them). :meth:`HandIK.touch` instead lets every pad slide over a surface: each solver step
re-aims the pad at the surface point nearest it and ``pad_in`` at that point's normal line.
In its first phase the pad task keeps only the pad's distance along that normal (a placo mask
in a custom frame), so the pads slide over the surface as the facing pulls them instead of
being held back by their own last aim point: the phase then reaches a fixed point (no joint
moving more than :data:`SLIDE_STEP_TOL` in a step) in about a hundred steps, where the full
pad task drifted for its whole 400-step cap (issue 21); the second phase, on the same
normal-only task, lands the pads to 1e-10 m in about four. A left hand is solved as its
mirror image, so that left and right answers mirror each other exactly.
Deterministic: the same warm start gives the same answer. With ``avoid_collisions`` (or an
``obstacle``, the grasped object) a hard placo self-collision constraint on the URDF's
``<collision>`` shapes keeps links of different fingers, and the obstacle and every link but
the distal phalanges, :data:`COLLISION_MARGIN` apart. The exo modules' ROM and their
collisions are not constraints here: :func:`exohand.grasp.plan_grasps` checks them on the
answer; an as-built module's DIP law is (``touch(couplings=...)``: a hard linear joint-space
constraint). ``Hand.from_model`` hands take part where their fingers have a
``palmar_axis`` (pads facing normals, ``touch``) and a collision model (their own shapes,
swapped into placo's model as the obstacle's is).
"""

from __future__ import annotations

import math
import re
from typing import NamedTuple

import numpy as np

from .._validate import (
    _show,
    as_float,
    as_vector,
    bounded_int,
    check_name,
    rigid_transform,
    unit_vector,
)
from ..errors import InvalidInputError, ModelError
from .sites import point_of, site_frame, sites

__all__ = ["COLLISION_MARGIN", "INWARD", "OBSTACLE", "HandIK", "HandIKResult"]

POSITION_TOL = 1e-10  # [m]
OBSTACLE = "obstacle"  # the URDF link of HandIK's obstacle
INWARD = 0.01  # [m] ℓ: the pad_in point's depth behind the pad, along the palmar normal
_DIRECTION_WEIGHT = 0.3  # the pad_in tasks against the pad tasks (phase one)
COLLISION_MARGIN = 1e-3  # [m] distance the avoided pairs keep (HandIK(avoid_collisions=True))
# [m] pairs farther apart than margin + this are left out of a step (each pair in a step costs
# a distance and a Jacobian row; 3 mm is more than any step moves a link once the pads are near
# the surface, and 10 mm cost 2.3× the time per touch at the same plans: issue 21)
_COLLISION_TRIGGER = 0.003
# Solver steps per phase: ≈ 1 ms each without collision avoidance, ≈ 5 ms with it (2 cores).
MAX_ITERATIONS = 5000
MAX_TARGET = 1e3  # [m]
# touch's phase 1 ends when no joint moves more than this in a step [rad]: its iteration
# converges linearly (≈ 0.95 a step), so the posture is then within ≈ 2e-4 rad of its fixed
# point; phase 2 then lands the pads on the surface to POSITION_TOL (issue 21).
SLIDE_STEP_TOL = 1e-5  # [rad]
# A QP made infeasible by the step before (it jumped a pair beyond the trigger into contact):
# that step is taken again with every pair in (:func:`retaken_step`).
RETAKE = True
_WIDE_TRIGGER = 1.0  # [m] farther apart than any two links of a hand: every pair is in


def retaken_step(robot, solver, avoid, prev: np.ndarray | None, aim=None) -> bool:
    """One placo step from the robot's state; True if it was taken from ``prev`` instead.

    placo's collision constraint is linearised over the pairs within its trigger distance
    only, and a long step can carry links that were beyond it into each other: the grasp
    search's first steps moved a joint by up to 1.9 rad and carried an index phalanx from
    20-40 mm off the middle finger to 8-16 mm inside it (measured on a 50 mm box's pinches),
    from where no step gets out: the next QP is infeasible. With :data:`RETAKE`, the step
    that led there is taken again from where it started (``prev``; ``aim()`` re-aims the
    targets there) with every pair in the constraint (``avoid``: the constraint and its
    usual trigger [m]). A failure with no ``prev`` (the first step, or right after a retaken
    one), or that is not placo's QP error, raises. A step whose QP is feasible is the same
    as without this, bit for bit.
    """
    try:
        solver.solve(True)
    except RuntimeError as exc:
        if not RETAKE or prev is None or avoid is None or not str(exc).startswith("QPError"):
            raise
        robot.state.q = prev.copy()
        robot.update_kinematics()
        if aim is not None:
            aim()
        constraint, trigger = avoid
        constraint.self_collisions_trigger = _WIDE_TRIGGER
        try:
            solver.solve(True)
        finally:
            constraint.self_collisions_trigger = trigger
        robot.update_kinematics()
        return True
    robot.update_kinematics()
    return False


class HandIKResult(NamedTuple):
    """Result of :meth:`HandIK.solve` or :meth:`HandIK.touch`.

    Attributes
    ----------
    q : dict of str to ndarray
        Joint angles of each finger [rad], inside the limits.
    position_errors : dict of str to float
        Distance of each finger's point from its target [m].
    normal_angles : dict of str to float
        Angle between each pad's palmar direction and its target direction [rad] (0 when no
        direction was asked for).
    converged : bool
        Every position error below 1e-10 m and every angle within the cone.
    iterations : int
        placo solver steps.
    direction_angles : dict of str to float
        Angle between each distal phalanx's direction and its target direction [rad] (0
        when none was asked for).
    """

    q: dict
    position_errors: dict
    normal_angles: dict
    converged: bool
    iterations: int
    direction_angles: dict | None = None


class HandIK:
    """The hand's multi-fingertip IK solver (built once, reused: warm starts).

    Parameters
    ----------
    hand : Hand
        The hand (its ``hand.urdf`` text is loaded into placo).
    point : str or dict of str to str
        A contact site (:data:`~exohand.hand.sites.POINTS`): which point of each finger
        goes on its target; or one per finger (:func:`sites`: the fingers a dict does not
        name take the pad).
    obstacle : exohand.grasp object, optional
        An object the fingers' links must not enter (any shape with a ``collision_geometry()``:
        its coal shape is what placo collides, the same one the grasp planner checks); the
        distal phalanges may touch it.
    obstacle_pose : ndarray, shape (4, 4), optional
        Where the obstacle sits in the hand frame (default: the obstacle's own ``pose`` if it
        has one, else the hand frame's origin).
    avoid_collisions : bool
        Keep links of different fingers apart (implied by ``obstacle``).
    margin : float
        Distance the avoided pairs keep [m], 0 to 0.01.
    """

    def __init__(self, hand, *, point: str = "pad", obstacle=None, obstacle_pose=None,
                 avoid_collisions: bool = False, margin: float = COLLISION_MARGIN):
        import placo  # lazy: only the IK needs it

        _check_hand(hand)
        point = sites(hand, point)
        # Pads can face a normal where every finger knows its palmar side: exohand's own
        # hands (+y of the distal link), and Hand.from_model fingers given a palmar_axis.
        # A hand without a URDF (Hand.from_model) gets one written from its chains.
        self._palmar = all(hand.finger(n).palmar_axis is not None for n in hand.finger_names)
        if obstacle is not None and not (hasattr(obstacle, "urdf_geometry")
                                         and hasattr(obstacle, "collision_geometry")):
            raise InvalidInputError(f"obstacle must be a grasp object (Sphere, Cylinder, Box, "
                                    f"Ellipsoid, Capsule, Mesh), got {obstacle!r}")
        if obstacle is not None:
            pose = obstacle_pose if obstacle_pose is not None else getattr(obstacle, "pose",
                                                                           np.eye(4))
            pose = rigid_transform(pose, "obstacle_pose")
        margin = as_float(margin, "margin", "m", lo=0.0, hi=0.01)
        self._hand, self._point = hand, point
        shapes = {}  # stand-in collision name → the from_model hand's own coal shape
        if hand.urdf_text is None:
            text, shapes = _chains_urdf(hand, point if self._palmar else None, shapes=True)
        else:
            text = _with_inward_frames(hand, point)
        self._avoid = bool(avoid_collisions) or obstacle is not None
        if obstacle is not None:
            text = text.replace("</robot>", _obstacle_link(obstacle, pose) + "</robot>")
        # A left exohand hand is solved as its mirror image (z → −z, a right hand), every
        # point and normal mirrored on the way in and out: the joint angles are the same
        # (DESIGN.md: ab/ad axes flip with the mirror), so left and right answers mirror
        # each other to rounding, where coal's GJK distances on the mirrored shapes differ
        # by 1e-7 m and move the fixed point by 1e-4 m (issue 21). Not for obstacles that
        # are not their own mirror image in their frame (a Mesh).
        self._mirror = (hand.side == "left" and hand.urdf_text is not None
                        and (obstacle is None or _self_mirror(obstacle)))
        self._M = np.diag([1.0, 1.0, -1.0]) if self._mirror else np.eye(3)
        if self._mirror:
            text = _mirror_urdf(text)
        if self._avoid:
            self._robot = _robot_with_pairs(text, _collision_pairs(hand, text, point))
        else:
            self._robot = placo.RobotWrapper("", placo.Flags.ignore_collisions, text)
        if obstacle is not None:
            # The URDF carries a stand-in (URDF has no capsule, ellipsoid or in-memory mesh):
            # the obstacle's own coal shape replaces it, so placo collides exactly that.
            for g in self._robot.collision_model.geometryObjects:
                if g.name.startswith(f"{OBSTACLE}_"):
                    g.geometry = obstacle.collision_geometry()
        if self._avoid:  # likewise a from_model hand's shapes (Hand.from_model(geometry=...))
            for g in self._robot.collision_model.geometryObjects:
                if g.name in shapes:
                    g.geometry = shapes[g.name]
        s = self._solver = placo.KinematicsSolver(self._robot)
        s.mask_fbase(True)  # placo always adds a floating base (REFERENCE §2)
        s.enable_joint_limits(True)
        if self._avoid:
            # A hard inequality on the distance of every listed pair (placo linearises it
            # about each step's posture): links of different fingers, and the obstacle with
            # every link but the distal phalanges, keep ``margin`` apart.
            avoid = s.add_avoid_self_collisions_constraint()
            avoid.configure("avoid_collisions", "hard", 1.0)
            avoid.self_collisions_margin = margin
            avoid.self_collisions_trigger = margin + _COLLISION_TRIGGER
            self._avoid_constraint = (avoid, margin + _COLLISION_TRIGGER)
        else:
            self._avoid_constraint = None
        self.retaken_steps = 0  # steps taken again with every pair (:func:`retaken_step`)
        self._position, self._inward, self._distal = {}, {}, {}
        for name in hand.finger_names:
            frame = site_frame(hand.finger(name), point_of(point, name))
            task = s.add_position_task(frame, np.zeros(3))
            task.configure(f"{name}_position", "soft", 0.0)
            self._position[name] = task
            if self._palmar:
                inward = s.add_position_task(f"{name}_pad_in", np.zeros(3))
                inward.configure(f"{name}_direction", "soft", 0.0)
                self._inward[name] = inward
            # The distal joint's point: with the tip on its target, putting it at
            # target − L d points the distal phalanx along d (L the joint-to-tip distance).
            distal = s.add_position_task(f"{name}_distal", np.zeros(3))
            distal.configure(f"{name}_distal", "soft", 0.0)
            self._distal[name] = distal
        self._joints = [j for f in hand.finger_names for j in hand.finger(f).joint_names]

    def __repr__(self) -> str:
        return (f"HandIK(fingers={list(self._hand.finger_names)}, point={self._point!r}, "
                f"avoid_collisions={self._avoid})")

    # ------------------------------------------------------------------ public
    def move_obstacle(self, pose) -> None:
        """Put the obstacle at ``pose`` (hand frame) for the next solves.

        Its collision shape's placement on the root changes (no new solver: building one
        takes ≈ 25 ms, moving it microseconds), so a pose search reuses one HandIK.
        """
        import pinocchio as pin

        pose = rigid_transform(pose, "pose")
        moved = False
        for g in self._robot.collision_model.geometryObjects:
            if g.name.startswith(f"{OBSTACLE}_"):
                g.placement = pin.SE3(pose)
                moved = True
        if not moved:
            raise InvalidInputError("this HandIK has no obstacle to move (give obstacle= when "
                                    "building it)")

    def solve(self, targets: dict[str, np.ndarray], *, normals: dict | None = None,
              directions: dict | None = None,
              cone: float = math.radians(30.0), q0: dict | None = None,
              held: dict[str, float] | None = None,
              max_iterations: int = 400) -> HandIKResult:
        """Put each finger of ``targets`` on its target point (hand frame).

        Parameters
        ----------
        targets : dict of str to array_like, shape (3,)
            Target of each finger's point in the hand frame [m].
        normals : dict of str to array_like, shape (3,), optional
            Direction each pad's palmar side should face (a contact's inward normal); only
            for exohand's hands, whose palmar side is known.
        directions : dict of str to array_like, shape (3,), optional
            Direction the distal phalanx should point (hand frame; from its last joint towards
            its tip), for any hand: with ``point="tip"`` the tip position and this direction
            fix the distal phalanx's axis.
        cone : float
            Largest accepted angle between the pad's palmar direction and its normal [rad].
        q0 : dict of str to array_like, optional
            Warm start per finger [rad] (default: mid-range).
        held : dict of str to float, optional
            Joints held at a value [rad] (e.g. the thumb's brace when it wears the exo).
        max_iterations : int
            Cap on solver steps per phase.
        """
        if not isinstance(targets, dict) or not targets:
            raise InvalidInputError("targets must be a dict naming at least one finger")
        cone, max_iterations = _cone(cone), _iterations(max_iterations)
        if normals is not None and not isinstance(normals, dict):
            raise InvalidInputError(f"normals must be a dict of finger name to direction, got "
                                    f"{normals!r}")
        p = {n: _point(v, f"targets[{n!r}]") for n, v in targets.items()}
        for n in p:
            check_name(n, self._hand.finger_names, "finger")
        if directions is not None and not isinstance(directions, dict):
            raise InvalidInputError(f"directions must be a dict of finger name to direction, "
                                    f"got {directions!r}")
        if normals and not self._palmar:
            raise ModelError("normals need exohand's palmar axis; this hand has none of its "
                             "own: give directions (the distal phalanx's) instead")
        d, e = {}, {}
        for label, given, out in (("normals", normals, d), ("directions", directions, e)):
            for n, v in (given or {}).items():
                if n not in p:
                    raise InvalidInputError(f"{label} names '{n}', which has no target")
                out[n] = _unit(v, f"{label}[{n!r}]")
        return self._restoring(lambda: self._solve(p, d, e, cone, q0, held, max_iterations))

    def _solve(self, p, d, e, cone, q0, held, max_iterations) -> HandIKResult:
        held = self._start(q0, held)
        for n, target in p.items():
            self._position[n].target_world = self._M @ target
        iterations = 0
        try:
            if d or e:  # phase 1: pads and their directions together
                self._weights(p, d, e)
                for n in d:
                    self._inward[n].target_world = self._M @ (p[n] + INWARD * d[n])
                for n in e:
                    self._distal[n].target_world = self._M @ (p[n] - self._reach(n) * e[n])
                iterations += self._iterate(p, max_iterations, tol=0.0)
            self._weights(p, {})  # phase 2: pads alone
            iterations += self._iterate(p, max_iterations, tol=POSITION_TOL)
        except RuntimeError:  # placo's QP failed: report the posture reached, not converged
            pass
        return self._result(p, d, cone, iterations, held, e)

    def touch(self, surface, fingers: tuple[str, ...], *, cone: float = math.radians(30.0),
              facing: float = 0.0, q0: dict | None = None, held: dict[str, float] | None = None,
              max_iterations: int = 200,
              couplings: dict[str, tuple[str, float, float]] | None = None,
              ) -> tuple[HandIKResult, dict, dict]:
        """Bring each finger's pad onto a surface, its palmar side facing the surface.

        Every solver step re-aims each pad at the surface point nearest it and its
        ``pad_in`` point at that point's inward normal line, the pad task keeping only the
        pad's distance along that normal, so the pads slide over the surface until they face
        it or a joint limit or a collision stops them (phase 1, until no joint moves
        :data:`SLIDE_STEP_TOL` in a step: its fixed point); then the pads alone land on the
        surface (phase 2, the distance along the normal only: a few steps to 1e-10 m), the
        contacts where they land.

        Parameters
        ----------
        surface : callable
            ``surface(p)`` → (nearest surface point, inward unit normal), hand frame, for a
            point ``p`` in the hand frame [m].
        fingers : tuple of str
            The fingers that touch.
        facing : float
            How close to the normal each pad is pulled [rad]: a pad already within this
            angle of its normal keeps its direction, one outside is pulled onto that cone's
            boundary (0: onto the normal). Less than ``cone``; above 0 the posture's spare
            freedom stays with the warm start instead of contorting the finger to face the
            normal exactly.
        cone, q0, held
            As for :meth:`solve`.
        max_iterations : int
            Cap on solver steps per phase. Phase 1 reaches its fixed point in about a
            hundred steps on the shipped set (median 95, issue 21); one that has not by 200
            is cycling (collision constraints taking turns), and more steps do not help.
        couplings : dict of str to (str, float, float), optional
            Joints that follow another on a linear law, ``follower: (leader, ratio,
            offset)``: θ_follower = offset + ratio · θ_leader [rad] (e.g. the Maestro as
            built: ``{"index_dip": ("index_pip", 0.67, 0.0)}``). A hard constraint of every
            step (two joint-space half-spaces: the law is linear, so exact), and the warm
            start is put on it first.

        Returns
        -------
        tuple
            The IK result, and the contact points and inward normals by finger (hand frame).
        """
        if not callable(surface):
            raise InvalidInputError(f"surface must be a callable p -> (point, normal), got "
                                    f"{surface!r}")
        cone, max_iterations = _cone(cone), _iterations(max_iterations)
        if not self._palmar:
            raise ModelError("touch needs exohand's palmar axis (pads facing the surface) on "
                             "every finger; this hand has none of its own: give each "
                             "Hand.from_model finger a palmar_axis")
        if not isinstance(fingers, (tuple, list)) or not fingers:
            raise InvalidInputError(f"fingers must name at least one finger, got {fingers!r}")
        for n in fingers:
            check_name(n, self._hand.finger_names, "finger")
        facing = as_float(facing, "facing", "rad", lo=0.0, hi=float(cone))
        laws = self._couplings(couplings, held)
        return self._restoring(lambda: self._touch(surface, fingers, cone, facing, q0, held,
                                                   max_iterations, laws))

    def _couplings(self, couplings, held) -> list[tuple[str, str, float, float]]:
        """Checked couplings: (follower, leader, ratio, offset) each."""
        if couplings is None:
            return []
        if not isinstance(couplings, dict):
            raise InvalidInputError(f"couplings must be a dict of joint name to (leader, ratio, "
                                    f"offset), got {couplings!r}")
        out = []
        for follower, law in couplings.items():
            check_name(follower, self._joints, "joint")
            if not isinstance(law, (tuple, list)) or len(law) != 3:
                raise InvalidInputError(f"couplings[{follower!r}] must be (leader joint, ratio, "
                                        f"offset [rad]), got {law!r}")
            leader = check_name(law[0], self._joints, "joint")
            if leader == follower or leader in couplings:
                raise InvalidInputError(f"couplings[{follower!r}]: its leader '{leader}' must "
                                        "be another joint, itself no follower")
            if held and follower in held:
                raise InvalidInputError(f"joint '{follower}' is both held and coupled")
            out.append((follower, leader, as_float(law[1], f"couplings[{follower!r}] ratio"),
                        as_float(law[2], f"couplings[{follower!r}] offset", "rad")))
        return out

    def _coupled(self, laws):
        """The hard constraint A q ≤ b, −A q ≤ −b of the couplings (None without any)."""
        if not laws:
            return None
        nq = len(self._robot.state.q)
        A, b = np.zeros((2 * len(laws), nq)), np.zeros(2 * len(laws))
        for k, (follower, leader, ratio, offset) in enumerate(laws):
            row = np.zeros(nq)
            row[self._robot.get_joint_offset(follower)] = 1.0
            row[self._robot.get_joint_offset(leader)] = -ratio
            A[2 * k], b[2 * k] = row, offset
            A[2 * k + 1], b[2 * k + 1] = -row, -offset
        constraint = self._solver.add_joint_space_half_spaces_constraint(A, b)
        constraint.configure("couplings", "hard", 1.0)
        return constraint

    def _touch(self, surface, fingers, cone, facing, q0, held, max_iterations, laws=()):
        held = self._start(q0, held, laws)
        coupled = self._coupled(laws)
        frames = {f: site_frame(self._hand.finger(f), point_of(self._point, f)) for f in fingers}
        cos_f, sin_f = math.cos(facing), math.sin(facing)
        M = self._M  # hand frame ↔ placo's world (mirrored for a left hand)
        inward = {f: f"{f}_pad_in" for f in fingers}

        def aim():
            out = {}
            for f in fingers:
                here = M @ self._robot.get_T_world_frame(frames[f])[:3, 3]  # hand frame
                point, n = _surface_answer(surface(here))
                d = n
                if facing > 0.0:  # the palmar direction now, pulled only onto the cone
                    u = (M @ self._robot.get_T_world_frame(inward[f])[:3, 3] - here) / INWARD
                    un = float(u @ n)
                    w = u - n * un
                    norm_w = math.sqrt(float(w @ w))
                    if un < cos_f and norm_w > 1e-12:
                        d = cos_f * n + (sin_f / norm_w) * w
                    elif un >= cos_f:
                        d = u
                self._position[f].target_world = M @ point
                self._inward[f].target_world = M @ (point + INWARD * d)
                # only the pad's distance to the surface: it slides freely (the mask is on
                # z of this frame while the phases run, off for the final aim)
                self._position[f].mask.R_custom_world = _normal_rows(M @ n)
                out[f] = (point, n)
            return out

        for f in fingers:
            self._position[f].mask.set_axises("z", "custom")
        contacts = aim()
        self._weights(contacts, contacts)
        iterations = 0
        try:
            iterations += self._iterate(contacts, max_iterations, tol=0.0, before=aim,
                                        step=SLIDE_STEP_TOL)
            # Phase 2: the pads alone, still re-aimed at the nearest surface point each step
            # and still only along its normal (a Newton step on the distance to the surface),
            # so that a pad a joint limit holds off its phase-1 target lands on the surface.
            self._weights(contacts, {})
            iterations += self._iterate(contacts, max_iterations, tol=POSITION_TOL, before=aim)
        except RuntimeError:  # placo's QP failed: report where the pads got, not converged
            pass
        finally:
            self._unmask()
            if coupled is not None:
                self._solver.remove_constraint(coupled)
        contacts = aim()
        p = {f: c[0] for f, c in contacts.items()}
        d = {f: c[1] for f, c in contacts.items()}
        return self._result(p, d, cone, iterations, held), p, d

    # ------------------------------------------------------------------ internals
    def _start(self, q0, held, laws=()) -> dict:
        hand = self._hand
        if held is not None and not isinstance(held, dict):
            raise InvalidInputError(f"held must be a dict of joint name to angle, got {held!r}")
        if q0 is not None and not isinstance(q0, dict):
            raise InvalidInputError(f"q0 must be a dict of finger name to angles, got {q0!r}")
        held = dict(held or {})
        limits = {j: (f, k) for f in hand.finger_names
                  for k, j in enumerate(hand.finger(f).joint_names)}
        for joint, value in list(held.items()):
            check_name(joint, self._joints, "joint")
            f, k = limits[joint]
            lo, hi = float(hand.finger(f).lower[k]), float(hand.finger(f).upper[k])
            held[joint] = as_float(value, f"held[{joint!r}]", "rad", lo=lo, hi=hi)
        for name in q0 or {}:
            check_name(name, hand.finger_names, "finger")
        starts = {}  # every start checked before the solver changes
        for name in hand.finger_names:
            finger = hand.finger(name)
            starts[name] = (0.5 * (finger.lower + finger.upper) if q0 is None or name not in q0
                            else np.clip(as_vector(q0[name], finger.nq, f"q0[{name!r}]", "rad"),
                                         finger.lower, finger.upper))
        self._unmask()
        for joint in self._joints:
            if joint in held:
                self._solver.mask_dof(joint)
            else:
                self._solver.unmask_dof(joint)
        values = {j: float(held.get(j, v)) for name in hand.finger_names
                  for j, v in zip(hand.finger(name).joint_names, starts[name], strict=True)}
        for follower, leader, ratio, offset in laws:  # the warm start on each law
            f, k = limits[follower]
            values[follower] = float(np.clip(offset + ratio * values[leader],
                                             hand.finger(f).lower[k], hand.finger(f).upper[k]))
        for joint, value in values.items():
            self._robot.set_joint(joint, value)
        self._robot.update_kinematics()
        return held

    def _unmask(self) -> None:
        """Every pad task back on all three axes (touch's phase 1 keeps only the normal)."""
        for task in self._position.values():
            task.mask.set_axises("xyz", "task")

    def _restoring(self, run):
        """``run()``; if it raises, the solver's posture is put back as it was.

        A rejected call (a bad warm start, a surface callback that raises) leaves the warm
        start untouched.
        """
        q = np.array(self._robot.state.q, dtype=float)
        try:
            return run()
        except BaseException:
            self._robot.state.q = q
            self._robot.update_kinematics()
            raise

    def _weights(self, pads: dict, directions: dict, distal: dict | None = None) -> None:
        for name, task in self._position.items():
            task.configure(f"{name}_position", "soft", 1.0 if name in pads else 0.0)
        for name, task in self._inward.items():
            task.configure(f"{name}_direction", "soft",
                           _DIRECTION_WEIGHT if name in directions else 0.0)
        for name, task in self._distal.items():
            task.configure(f"{name}_distal", "soft",
                           _DIRECTION_WEIGHT if distal and name in distal else 0.0)

    def _reach(self, name: str) -> float:
        """Distance from the distal frame (the last joint) to the finger's point [m]."""
        finger = self._hand.finger(name)
        model = finger.model
        point = model.frames[finger._point(point_of(self._point, name))[0]]
        distal = model.frames[model.getFrameId(f"{name}_distal")]
        return float(np.linalg.norm(point.placement.translation
                                    - distal.placement.translation))

    def _iterate(self, p: dict, max_iterations: int, *, tol: float, before=None,
                 step: float = 1e-12) -> int:
        """Solve until every pad is within ``tol`` of its target or the joints stop moving."""
        last = np.array(self._robot.state.q, dtype=float)
        prev = None  # the state the last step started from (None: that step was retaken)
        frames = {n: site_frame(self._hand.finger(n), point_of(self._point, n)) for n in p}
        for it in range(1, max_iterations + 1):
            if before is not None:
                before()
            start = last
            if retaken_step(self._robot, self._solver, self._avoid_constraint, prev, before):
                start, prev = prev, None
                self.retaken_steps += 1
            else:
                prev = last
            q = np.array(self._robot.state.q, dtype=float)
            err = math.inf if tol <= 0.0 else max(  # (tol 0: only the step ends it)
                float(np.linalg.norm(self._robot.get_T_world_frame(frames[n])[:3, 3]
                                     - np.asarray(self._position[n].target_world)))
                for n in p)
            if err <= tol or float(np.max(np.abs(q - start))) < step:
                return it
            last = q
        return max_iterations

    def _result(self, p: dict, d: dict, cone: float, iterations: int, held: dict,
                e: dict | None = None):
        hand = self._hand
        q, errors, angles, distal = {}, {}, {}, {}
        for name in p:
            finger = hand.finger(name)
            q[name] = np.clip(np.array([self._robot.get_joint(j) for j in finger.joint_names]),
                              finger.lower, finger.upper)
            here = hand.fingertip_in_hand(name, q[name], point=self._point)
            errors[name] = float(np.linalg.norm(here - p[name]))
            if name in d:
                R = finger.T_hand_base[:3, :3] @ finger.pose(q[name], f"{name}_distal")[:3, :3]
                palmar = R @ finger.facing_axis(point_of(self._point, name))
                angles[name] = math.atan2(float(np.linalg.norm(np.cross(palmar, d[name]))),
                                          float(palmar @ d[name]))
            else:
                angles[name] = 0.0
            distal[name] = 0.0
            if e and name in e:
                u = finger.T_hand_base[:3, :3] @ finger.distal_direction(q[name])
                distal[name] = math.atan2(float(np.linalg.norm(np.cross(u, e[name]))),
                                          float(u @ e[name]))
        converged = (max(errors.values()) <= POSITION_TOL
                     and max(angles.values()) <= cone and max(distal.values()) <= cone)
        return HandIKResult(q, errors, angles, bool(converged), iterations, distal)


def _with_inward_frames(hand, point: str) -> str:
    """``hand.urdf`` with a ``<finger>_pad_in`` frame ℓ behind each pad, on its distal link."""
    text = hand.urdf_text
    extra = []
    for name in hand.finger_names:
        finger = hand.finger(name)
        link = _pad_link(hand, name, text, point)
        # The pad point in the distal link (= joint) frame, then ℓ along the palmar axis.
        xyz = _pad_in_offset(finger, point)
        extra.append(
            f'  <joint name="{name}_pad_in_joint" type="fixed">\n'
            f'    <parent link="{link}"/>\n    <child link="{name}_pad_in"/>\n'
            f'    <origin xyz="{xyz[0]!r} {xyz[1]!r} {xyz[2]!r}" rpy="0 0 0"/>\n  </joint>\n'
            f'  <link name="{name}_pad_in"/>\n')
    return text.replace("</robot>", "".join(extra) + "</robot>")


def _pad_in_offset(finger, point: str) -> list[float]:
    """The ``<finger>_pad_in`` point in the last joint's frame [m]: ℓ behind the pad.

    The pad (or tip) point, moved :data:`INWARD` along the finger's palmar axis (given in the
    ``<finger>_distal`` frame) — into the finger, the way the pad's contact normal points.
    """
    site = point_of(point, finger.name)
    model = finger.model
    frame = model.frames[finger._point(site)[0]]
    distal = model.frames[model.getFrameId(f"{finger.name}_distal")]
    axis = distal.placement.rotation @ finger.facing_axis(site)
    return [float(v) for v in frame.placement.translation + INWARD * axis]


def _chains_urdf(hand, point: str | None = None, *, shapes: bool = False):
    """A URDF of a hand's finger chains (any Pinocchio hand), for placo.

    Each finger's chain in its own Pinocchio model (``Finger.from_model``) becomes a link per
    joint with its placement and axis, hung at ``T_hand_base`` from a ``hand`` root, and a
    fixed link per exohand frame (``<finger>_distal``, ``_tip``, ``_pad``); with ``point``
    (every finger has a palmar axis) a ``<finger>_pad_in`` frame too.

    With ``shapes``, also every collision shape of the hand's ``collision_model`` that hangs
    from the palm or a finger joint, as a ``<collision>`` stand-in at its placement, and
    returns ``(text, {collision name: coal shape})`` so that the caller swaps the shapes in
    (URDF cannot carry them all). The palm's shapes sit where they are in the model's world.
    """
    body = "".join(_chain_lines(hand.finger(name), name, hand.finger(name).T_hand_base)
                   + ("" if point is None else _pad_in_lines(hand.finger(name), point))
                   for name in hand.finger_names)
    text = f'<?xml version="1.0"?>\n<robot name="hand_from_model">\n  <link name="hand"/>\n' \
           f"{body}</robot>\n"
    if not shapes:
        return text
    model, geom = hand.collision_model
    found = {}
    if geom is not None:
        links = {j: f"{f}_link_{k + 1}" for f in hand.finger_names
                 for k, j in enumerate(hand.finger(f).joint_names)}
        per_link: dict[str, list] = {}
        for g in geom.geometryObjects:
            link = "hand" if g.parentJoint == 0 else links.get(model.names[g.parentJoint])
            if link is not None:
                per_link.setdefault(link, []).append(g)
        for link, objects in per_link.items():
            body = []
            for k, g in enumerate(objects):
                body.append(f"    <collision>\n      {_origin(g.placement)}\n"
                            f'      <geometry><sphere radius="0.001"/></geometry>\n'
                            f"    </collision>\n")
                found[f"{link}_{k}"] = g.geometry
            text = text.replace(f'<link name="{link}"/>',
                                f'<link name="{link}">\n{"".join(body)}  </link>', 1)
    return text, found


def _origin(M) -> str:
    """A URDF ``<origin>`` of a pinocchio.SE3."""
    import pinocchio as pin

    xyz = " ".join(repr(float(v)) for v in M.translation)
    rpy = " ".join(repr(float(v)) for v in pin.rpy.matrixToRpy(M.rotation))
    return f'<origin xyz="{xyz}" rpy="{rpy}"/>'


def chain_urdf(finger) -> str:
    """A URDF of one ``Finger.from_model`` chain rooted at its base frame (for its placo IK)."""
    body = _chain_lines(finger, finger.name, np.eye(4))
    return f'<?xml version="1.0"?>\n<robot name="{finger.name}_from_model">\n' \
           f'  <link name="hand"/>\n{body}</robot>\n'


def _chain_lines(finger, name: str, T_root_base: np.ndarray) -> str:
    import pinocchio as pin

    def origin(M) -> str:
        xyz = " ".join(repr(float(v)) for v in M.translation)
        rpy = " ".join(repr(float(v)) for v in pin.rpy.matrixToRpy(M.rotation))
        return f'<origin xyz="{xyz}" rpy="{rpy}"/>'

    model = finger.model
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    parent = f"{name}_base"
    out = [f'  <joint name="{name}_base_joint" type="fixed">\n'
           f'    <parent link="hand"/>\n    <child link="{parent}"/>\n'
           f'    {origin(pin.SE3(T_root_base))}\n  </joint>\n'
           f'  <link name="{parent}"/>\n']
    for j in range(1, model.njoints):
        axis = np.asarray(data.joints[j].S).reshape(6)[3:]
        child = f"{name}_link_{j}"
        lo, hi = model.lowerPositionLimit[j - 1], model.upperPositionLimit[j - 1]
        out.append(f'  <joint name="{model.names[j]}" type="revolute">\n'
                   f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
                   f'    {origin(model.jointPlacements[j])}\n'
                   f'    <axis xyz="{" ".join(repr(float(v)) for v in axis)}"/>\n'
                   f'    <limit lower="{float(lo)!r}" upper="{float(hi)!r}" effort="10" '
                   f'velocity="10"/>\n  </joint>\n  <link name="{child}"/>\n')
        parent = child
    for label in ("distal", "tip", "pad"):
        frame = model.frames[model.getFrameId(f"{name}_{label}")]
        out.append(f'  <joint name="{name}_{label}_joint" type="fixed">\n'
                   f'    <parent link="{parent}"/>\n    <child link="{name}_{label}"/>\n'
                   f'    {origin(frame.placement)}\n  </joint>\n'
                   f'  <link name="{name}_{label}"/>\n')
    return "".join(out)


def _pad_in_lines(finger, point: str) -> str:
    name = finger.name
    x, y, z = _pad_in_offset(finger, point)
    return (f'  <joint name="{name}_pad_in_joint" type="fixed">\n'
            f'    <parent link="{name}_link_{finger.nq}"/>\n'
            f'    <child link="{name}_pad_in"/>\n'
            f'    <origin xyz="{x!r} {y!r} {z!r}" rpy="0 0 0"/>\n  </joint>\n'
            f'  <link name="{name}_pad_in"/>\n')


def _pad_link(hand, name: str, text: str, point: str) -> str:
    """The URDF link that carries finger ``name``'s pad (or tip) frame."""
    finger = hand.finger(name)
    model = finger.model
    frame = model.frames[finger._point(point_of(point, name))[0]]
    parent = model.names[frame.parentJoint]
    link = re.search(rf'<joint name="{re.escape(parent)}" type="revolute">.*?'
                     r'<child link="([^"]+)"/>', text, re.S)
    if link is None:
        raise ModelError(f"hand URDF: no revolute joint '{parent}' for the pad of '{name}'")
    return link.group(1)


def _collision_pairs(hand, text: str, point: str) -> list[list[str]]:
    """Link pairs the IK keeps apart.

    Links of different fingers (the palm aside), and the obstacle with every finger link
    except the distal phalanges, which touch it.
    """
    colliding = re.findall(r'<link name="([^"]+)">(?:(?!</link>).)*?<collision>', text, re.S)

    def owner(link: str) -> str | None:
        return next((f for f in hand.finger_names if link.startswith(f"{f}_")), None)

    pads = {_pad_link(hand, f, text, point) for f in hand.finger_names}
    pairs = []
    for i, a in enumerate(colliding):
        for b in colliding[i + 1:]:
            if OBSTACLE in (a, b):
                other = b if a == OBSTACLE else a
                if owner(other) is not None and other not in pads:
                    pairs.append([a, b])
            elif owner(a) is not None and owner(b) is not None and owner(a) != owner(b):
                pairs.append([a, b])
    return pairs


def _robot_with_pairs(text: str, pairs: list[list[str]]):
    """A placo robot with collisions, checking only ``pairs``.

    placo first checks every pair at the neutral posture and warns on stderr about links
    that overlap at their shared joints by construction; the pair list then replaces them.
    That warning is silenced (file descriptor 2, as it comes from C++).
    """
    import json
    import os
    import tempfile

    import placo

    fd = os.dup(2)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)
            robot = placo.RobotWrapper("", 0, text)
    finally:
        os.dup2(fd, 2)
        os.close(fd)
    with tempfile.TemporaryDirectory() as folder:  # placo reads the pairs from a file
        path = os.path.join(folder, "pairs.json")
        with open(path, "w", encoding="utf-8") as f:
            json.dump(pairs, f)
        robot.load_collision_pairs(path)
    return robot


def _obstacle_link(obj, T: np.ndarray) -> str:
    """A fixed URDF link ``obstacle`` at pose ``T`` (its shape is replaced after loading)."""
    import pinocchio as pin

    xyz = " ".join(repr(float(v)) for v in T[:3, 3])
    rpy = " ".join(repr(float(v)) for v in pin.rpy.matrixToRpy(T[:3, :3]))
    return (f'  <joint name="{OBSTACLE}_joint" type="fixed">\n    <parent link="hand"/>\n'
            f'    <child link="{OBSTACLE}"/>\n    <origin xyz="{xyz}" rpy="{rpy}"/>\n'
            f'  </joint>\n  <link name="{OBSTACLE}">\n    <collision>\n'
            f'      <origin xyz="0 0 0" rpy="0 0 0"/>\n      {obj.urdf_geometry()}\n'
            f'    </collision>\n  </link>\n')


def _self_mirror(obj) -> bool:
    """Whether a grasp object is its own mirror image through its frame's xy plane.

    The primitives are (centred, their axes on the frame's); a mesh in general is not.
    """
    return type(obj).__name__ in ("Sphere", "Cylinder", "Box", "Ellipsoid", "Capsule")


def _mirror_urdf(text: str) -> str:
    """The mirror image of a URDF through the root frame's xy plane (z → −z).

    Every origin's position mirrors and its rotation R becomes M R M (rpy (r, p, y) → (−r, −p,
    y)); every joint axis a becomes −M a, so that a joint angle turns the mirrored link as the
    original one turns, mirrored. Spheres, boxes and cylinders keep their sizes; a collision
    shape that is its own mirror image in its link (centred on the link's xy plane, each of
    its axes in that plane or along z) keeps its origin too, so that the mirror of a left
    hand places its shapes exactly as the right hand does (the same numbers into coal).
    """
    def numbers(tag: str, key: str) -> tuple[float, float, float]:
        m = re.search(rf'{key}="([^"]*)"', tag)
        return tuple(float(v) for v in m.group(1).split()) if m else (0.0, 0.0, 0.0)

    def origin(tag: str, shape: bool) -> str:
        (x, y, z), (r, p, w) = numbers(tag, "xyz"), numbers(tag, "rpy")
        if shape and z == 0.0 and _own_mirror(r, p, w):
            return tag
        return f'<origin xyz="{x!r} {y!r} {-z!r}" rpy="{-r!r} {-p!r} {w!r}"/>'

    def axis(m: re.Match) -> str:
        x, y, z = (float(v) for v in m.group(1).split())
        return f'<axis xyz="{-x!r} {-y!r} {z!r}"/>'

    parts = re.split(r"(<collision>.*?</collision>)", text, flags=re.S)
    out = []
    for k, part in enumerate(parts):
        out.append(re.sub(r"<origin\b[^>]*/>", lambda m, c=k % 2: origin(m.group(0), bool(c)),
                          part))
    return re.sub(r'<axis\s+xyz="([^"]*)"\s*/>', axis, "".join(out))


def _own_mirror(r: float, p: float, y: float) -> bool:
    """Whether every axis of the rotation rpy(r, p, y) lies in the xy plane or along z."""
    import pinocchio as pin

    R = pin.rpy.rpyToMatrix(r, p, y)
    return all(abs(R[2, k]) < 1e-12 or abs(abs(R[2, k]) - 1.0) < 1e-12 for k in range(3))


def _normal_rows(n: np.ndarray) -> np.ndarray:
    """The custom mask frame (placo) for a mask on z: third row ``n``, the others unused."""
    R = np.zeros((3, 3))
    R[2] = n
    return R


def _surface_answer(answer) -> tuple[np.ndarray, np.ndarray]:
    """A surface callback's (point, unit normal), checked; a fast path for plain answers.

    Called once per finger per solver step: finite float (3,) arrays within range skip the
    full checks, anything else goes through them (and their error messages).
    """
    if not isinstance(answer, tuple) or len(answer) != 2:
        raise InvalidInputError(f"surface(p) must return (point, normal), got {answer!r}")
    p, n = answer
    if (isinstance(p, np.ndarray) and isinstance(n, np.ndarray) and p.shape == n.shape == (3,)
            and p.dtype == n.dtype == np.float64):
        length = math.sqrt(float(n @ n))
        if (math.isfinite(length) and 1e-150 < length < 1e150
                and float(np.max(np.abs(p))) <= MAX_TARGET):  # NaN fails the comparison
            return p.copy(), n / length
    return _point(p, "surface point"), _unit(n, "surface normal")


def _point(v, name: str) -> np.ndarray:
    """A target point in the hand frame [m], within ±MAX_TARGET.

    Farther ones mean nothing to a hand and would overflow the solver's squared errors.
    """
    p = as_vector(v, 3, name, "m")
    if float(np.max(np.abs(p))) > MAX_TARGET:
        raise InvalidInputError(f"{name} must lie within ±{MAX_TARGET:g} m of the hand frame, "
                                f"got {p.tolist()}")
    return p


def _unit(v, name: str) -> np.ndarray:
    return unit_vector(v, 3, name)  # overflow-safe; the plain u / |u| for ordinary vectors


def _check_hand(hand) -> None:
    """Raise unless ``hand`` is an exohand.Hand.

    Checked by what a HandIK reads of it: hand.py imports this module's chain writer through
    the finger's IK, so the class cannot be imported here.
    """
    if not all(hasattr(hand, a) for a in ("finger_names", "finger", "urdf_text",
                                            "fingertip_in_hand")):
        raise InvalidInputError(
            f"hand must be an exohand.Hand, got {_show(hand)} (type {type(hand).__name__})")


def _cone(cone) -> float:
    v = as_float(cone, "cone", "rad", expect="an angle in (0, π]")
    if not 0.0 < v <= math.pi:
        raise InvalidInputError(f"cone must be an angle in (0, π] [rad], got {v!r}")
    return v


def _iterations(n) -> int:
    return bounded_int(n, "max_iterations", lo=1, hi=MAX_ITERATIONS,
                       cost="≈ 5 ms a step with collision avoidance: 25 s at the bound")
