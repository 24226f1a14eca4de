"""The grasp search: the object's pose in the hand found with the fingers' posture.

Two parts. The candidates (:class:`_Preshapes`, :func:`_orientation`, :func:`_fit_position`):
a preshape drawn from a grasp type's best-opposed postures, an orientation, and the position
that lays the object's surface on the preshape's pads. Then :class:`GraspIK`, HandIK's
surface-touching IK with the object on a free joint: its pose relative to the hand is a
decision variable of the same QP, as GraspIt!, DexGraspNet and BODex move the hand about the
object. One ``placo.KinematicsSolver`` on the hand's URDF plus the object as a link on a
``floating`` joint; soft tasks, every one relative to the object's frame (placo's relative
position task, so that a target stays on the object while it moves):

* each touching finger's pad on the object's surface point nearest it, re-aimed every step
  (the pads slide over the surface); a two-finger pinch's pads (with :data:`OPPOSE`) on the
  ends of one chord of the object instead — through the middle of their nearest points, along
  the bisector of the two inward normals (:func:`_chord`) — so that they close across the
  object from each other: each on its own nearest point, a pen's pads ended 14-100 mm apart
  along its axis, out of each other's friction cones;
* its ``<finger>_pad_in`` point (10 mm off the pad on its palmar side) on that point's inward
  normal line, pulled onto a cone of ``facing`` about it — the pad faces the surface;
* a palm-opposed grasp also puts a point of the palm's palmar face on the surface that way;
* the object's start pose, held very weakly (a cylinder between two pads could slide off
  along its axis).

A hard placo collision constraint keeps links of different fingers, and the object with every
link but the touching distal phalanges (and the palm, for a palm grasp), ``margin`` apart: a
start inside the object pushes it out. It is linearised over the pairs within
``margin + _TRIGGER`` only; a step that jumps a pair beyond that into contact leaves the next QP
infeasible, and that step is taken again with every pair in
(:func:`exohand.hand.hand_ik.retaken_step`). A step moves the object at most
:data:`_OBJECT_STEP` (a trust region: its weak anchor left the QP free to carry it tens of
millimetres a step). The touching distal phalanges press in no deeper than the planner's
soft-tissue allowance: each has a core (its shapes that much thinner, a link of its own) that
the constraint keeps ``margin`` off the object (:func:`_cores`). Two phases. Phase one runs
twice: the hand first closes on the object where the pose fit put it (its anchor weighted
:data:`_CLOSE_WEIGHT`), then the object is let go (the weak anchor) to settle where the pads
reach — free from the start, a box slid along its faces until the pads went over its edges.
Each run takes every task until the contacts are within 0.1 mm and the pads within 1° of their
facing targets, or neither the largest gap nor the largest facing error shrank by 1 % over 20
steps (it stalled: the limits, the collision constraint and the tasks balance; before this rule
32-34 % of phase ones ran to the 200-step cap, ``python benchmarks/grasp_ik_iterations.py``),
or the posture stops moving; each contact aimed at most :data:`_AIM_STEP` from where it is (a
trust region: from an opened preshape 45 mm off a pen, one step carried the pen 38 mm and the
pads through it, onto its far side); then, the object pinned where phase one left it, the
contacts alone until they are on the surface (:data:`POSITION_TOL`) or stop getting nearer,
each on its own nearest point. A palm grasp's object is laid on the palm's face exactly before
phase two (the pinned object cannot close phase one's last gap there); its palm contact is
where the face touches it. The exoskeleton is not in this IK (its closed loops are not
placo's): :func:`~exohand.grasp.plan_grasps` checks its ROM and collisions on the answer.
Deterministic: the same start gives the same answer.

A pad is a patch of skin: built with ``pulp=True`` (the planner, with :data:`PULP_SEARCH`),
after phase one each finger touching with its pad goes on with whichever of its pulp's sites
(:data:`~exohand.hand.sites.PULP`: the pad, tilted towards the tip, rolled to either side)
faces the surface best, phase one again from there — a flat face or a cylinder pinched with
the fingertip tilted onto it touches nearer the tip.
"""

from __future__ import annotations

import math
import re
import threading
import warnings
from collections import OrderedDict
from typing import NamedTuple

import numpy as np

from ..errors import AssemblyError, InvalidInputError, ModelError
from ..hand.sites import PULP, point_of, site_frame, sites
from .collisions import _inside_gap

__all__ = ["POSITION_TOL", "STEP_TOL", "GraspIK", "GraspIKResult"]

POSITION_TOL = 1e-9  # [m] a contact counts as on the surface
_NEAR, _NEAR_ANGLE = 1e-4, math.radians(1.0)  # phase one ends this near: [m], beyond facing [rad]
STEP_TOL = 1e-7  # [rad or m] the posture has stopped: no joint (or object coordinate) moves more
_INWARD_WEIGHT = 0.3  # the pad_in tasks against the pad tasks (phase one)
_TRIGGER = 0.01  # [m] pairs farther apart than margin + this are left out of a step
PALM_FRAME = "palm_contact"
_STALL, _STALL_GAIN = 20, 0.01  # steps, and the fraction the largest gap (in phase one, or
# the largest facing error) must shrink over them
_ANCHOR_WEIGHT = 1e-6  # the object's start pose against the contact tasks (phase one)
_CLOSE_WEIGHT = 1.0  # the same while the hand first closes on it (None: no closing stage)
_OBJECT_STEP = 3e-3  # [m] a step moves the object at most this far (None: no cap)
RETARGET = False  # True: after a pulp switch the closing stage holds the object where it
# settled (False: at the fit's pose; measured, benchmarks/README.md thirteenth pass)
_DRIFT = 0.1  # [m] an object moved this far from its start ends the solve (failed)
_PIN_WEIGHT = 1e3  # the object held where phase one left it (phase two)
STALL_ONE = True  # phase one ends when it stalls too
PALM_REST = True  # a palm grasp's object laid on the palm's face exactly before phase two
CORE = True  # the touching phalanges' cores kept off the object (:func:`_cores`)
PULP_SEARCH = True  # a pad touches with its pulp's best-facing site (:meth:`GraspIK.solve`)
OPPOSE = True  # a two-finger pinch's pads aimed at the ends of a chord (module docstring)
_AIM_STEP = 0.01  # [m] phase one aims a contact at most this far from where it is
_TRACE_STEPS, _TRACE_TOL = 64, 1e-9  # sphere-tracing steps, and [m] how near counts as a hit
_CORE, _CORE_SLACK = "_core", 1e-4  # the core links' suffix; [m] kept below the allowance (the
# collision constraint is linearised per step)


class GraspIKResult(NamedTuple):
    """Result of :meth:`GraspIK.solve`.

    Attributes
    ----------
    q : dict of str to ndarray
        Joint angles of each touching finger [rad].
    T_hand_object : ndarray, shape (4, 4)
        The object's pose in the hand frame.
    points, normals : dict of str to ndarray
        Contact points and inward normals by finger (and ``"palm"``), object frame.
    position_errors : dict of str to float
        Distance of each contact point of the hand from the surface [m]; for the palm (with
        :data:`PALM_REST`) the magnitude of the palm box's signed distance from the object
        (a gap or a penetration).
    normal_angles : dict of str to float
        Angle between each pad's palmar direction and the inward normal [rad].
    iterations : tuple of int
        placo steps in phase one and phase two.
    failed : bool
        placo's QP failed (a start it could not push out of a collision).
    sites : dict of str to str
        The site each touching finger touched with.
    """

    q: dict
    T_hand_object: np.ndarray
    points: dict
    normals: dict
    position_errors: dict
    normal_angles: dict
    iterations: tuple
    failed: bool
    sites: dict


class GraspIK:
    """Fingers of a grasp and a free object, brought into contact (built once, reused).

    Parameters
    ----------
    hand : Hand
        An exohand hand (its URDF and palmar axes; ``Hand.from_model`` hands have neither).
    obj : GraspObject
        The object (its coal shape is what placo collides).
    point : str
        A contact site (:data:`~exohand.hand.sites.POINTS`): which point of each finger
        touches; or one per finger (:func:`exohand.hand.sites.sites`: the fingers a dict
        does not name, the pad).
    palm : bool
        The palm touches too (a palm-opposed grasp).
    margin : float
        Distance the avoided pairs keep [m].
    soft_tissue : float
        How far a touching distal phalanx may press into the object [m] (the planner's
        check, :data:`~exohand.grasp.planner.SOFT_TISSUE`): its core, the phalanx's shapes
        that much (plus ``margin``, less :data:`_CORE_SLACK`) thinner, is kept ``margin``
        off the object.
    pulp : bool
        Also build the tasks of the pulp's other sites (:data:`~exohand.hand.sites.PULP`) of
        every finger that touches with its pad, so that :meth:`solve` can touch with any.

    Attributes
    ----------
    retaken_steps : int
        Steps taken again with every pair in the collision constraint, over every solve so
        far (:func:`exohand.hand.hand_ik.retaken_step`; for tests and benchmarks).
    """

    def __init__(self, hand, obj, *, point: str = "pad", palm: bool = False,
                 margin: float = 1e-3, soft_tissue: float = 2e-3, pulp: bool = False):
        import placo

        from ..hand import hand_ik as H

        if hand.urdf_text is None:
            raise ModelError("the grasp search needs the hand's URDF (its links' collision "
                             "geometry and palmar axes); a Hand.from_model hand has none")
        point = sites(hand, point)  # one site, or one per finger of the hand
        self._hand, self._obj, self._point, self._palm = hand, obj, point, bool(palm)
        text = H._with_inward_frames(hand, point)
        # the pulp's other sites: each finger touching with its pad may touch with any (the
        # tasks of the one :meth:`solve` is given are weighted, the others' zero)
        self._sites = {f: [point_of(point, f)] for f in hand.finger_names}
        if pulp:
            extra_in = []
            for f in hand.finger_names:
                finger = hand.finger(f)
                if point_of(point, f) != "pad" or finger.palmar_axis is None:
                    continue
                for site in PULP[1:]:
                    try:
                        finger._point(site)
                    except ModelError:  # a finger without that site
                        continue
                    self._sites[f].append(site)
                    xyz = H._pad_in_offset(finger, {f: site})
                    extra_in.append(
                        f'  <joint name="{f}_{site}_in_joint" type="fixed">\n'
                        f'    <parent link="{H._pad_link(hand, f, text, point)}"/>\n'
                        f'    <child link="{f}_{site}_in"/>\n'
                        f'    <origin xyz="{xyz[0]!r} {xyz[1]!r} {xyz[2]!r}" rpy="0 0 0"/>\n'
                        f'  </joint>\n  <link name="{f}_{site}_in"/>\n')
            text = text.replace("</robot>", "".join(extra_in) + "</robot>")
        self._root = re.search(r'<link name="([^"]+)"', hand.urdf_text).group(1)
        extra = H._obstacle_link(obj, np.eye(4)).replace('type="fixed"', 'type="floating"')
        if self._palm:
            face = [float(v) for v in _palm_face(hand)]
            self._palm_point = np.array(face)
            extra += (f'  <joint name="{PALM_FRAME}_joint" type="fixed">\n'
                      f'    <parent link="{self._root}"/>\n    <child link="{PALM_FRAME}"/>\n'
                      f'    <origin xyz="{face[0]!r} {face[1]!r} {face[2]!r}" rpy="0 0 0"/>\n'
                      f'  </joint>\n  <link name="{PALM_FRAME}"/>\n'
                      f'  <joint name="{PALM_FRAME}_in_joint" type="fixed">\n'
                      f'    <parent link="{self._root}"/>\n'
                      f'    <child link="{PALM_FRAME}_in"/>\n'
                      f'    <origin xyz="{face[0]!r} {face[1] + H.INWARD!r} {face[2]!r}" '
                      f'rpy="0 0 0"/>\n  </joint>\n  <link name="{PALM_FRAME}_in"/>\n')
        if CORE:
            extra += _cores(text, [H._pad_link(hand, f, text, point) for f in hand.finger_names],
                            soft_tissue + margin - _CORE_SLACK)
        text = text.replace("</robot>", extra + "</robot>")
        # A left exohand hand is solved as its mirror image (z → −z: a right hand), every pose
        # and point mirrored on the way in and out, as HandIK does: coal's distances on the
        # mirrored shapes differ by ≈ 1e-7 m, which the free object's IK amplified to plans 15
        # mm apart (benchmarks/mirror_search.py). Not for an object that is not its own
        # mirror image in its frame (a Mesh).
        self._mirror = hand.side == "left" and H._self_mirror(obj)
        self._M = np.diag([1.0, 1.0, -1.0, 1.0])  # (on poses; its 3 x 3 block on points)
        if self._mirror:
            text = H._mirror_urdf(text)
        self._palm_shape = (_Palm(hand, urdf_text=H._mirror_urdf(hand.urdf_text)
                                  if self._mirror else None)
                            if self._palm and PALM_REST else None)
        self._robot = H._robot_with_pairs(text, self._pairs(text, H))
        for g in self._robot.collision_model.geometryObjects:
            if g.name.startswith(f"{H.OBSTACLE}_"):
                g.geometry = obj.collision_geometry()
        s = self._solver = placo.KinematicsSolver(self._robot)
        s.mask_fbase(True)
        s.enable_joint_limits(True)
        avoid = s.add_avoid_self_collisions_constraint()
        avoid.configure("avoid_collisions", "hard", 1.0)
        avoid.self_collisions_margin = margin
        avoid.self_collisions_trigger = margin + _TRIGGER
        self._avoid = (avoid, margin + _TRIGGER)
        self.retaken_steps = 0
        # The object's start pose, held very weakly: a pad pair leaves a cylinder free to slide
        # along its axis, and nothing else would bound that drift.
        self._anchor = s.add_frame_task(H.OBSTACLE, np.eye(4))
        self._anchor.configure("object_anchor", "soft", _ANCHOR_WEIGHT)
        self._inward_length = H.INWARD
        self._obstacle = H.OBSTACLE
        V = obj.surface_mesh()[0]  # (a ray started this far out is outside the object)
        self._reach = 2.0 * float(np.max(np.linalg.norm(V - V.mean(axis=0), axis=1))) + 1e-3
        self._pos, self._inw = {}, {}  # the tasks of each contact's site in this solve
        self._site_tasks = {}  # (contact, site) -> (frame, inward frame, position, direction)
        names = list(hand.finger_names) + ([PALM_FRAME] if self._palm else [])
        for name in names:
            for site in ([None] if name == PALM_FRAME else self._sites[name]):
                if name == PALM_FRAME:
                    frame, inward = PALM_FRAME, f"{PALM_FRAME}_in"
                else:
                    frame = site_frame(hand.finger(name), site)
                    inward = (f"{name}_pad_in" if site == point_of(point, name)
                              else f"{name}_{site}_in")
                t = s.add_relative_position_task(H.OBSTACLE, frame, np.zeros(3))
                t.configure(f"{name}_{site}_position", "soft", 0.0)
                u = s.add_relative_position_task(H.OBSTACLE, inward, np.zeros(3))
                u.configure(f"{name}_{site}_direction", "soft", 0.0)
                self._site_tasks[name, site] = (frame, inward, t, u)
                if site is None or site == point_of(point, name):
                    self._pos[name], self._inw[name] = t, u
        model = self._robot.model
        j = model.getJointId(f"{H.OBSTACLE}_joint")
        self._iq = int(model.idx_qs[j])
        self._joints = [n for f in hand.finger_names for n in hand.finger(f).joint_names]

    def _palm_contact(self, T) -> tuple[float, np.ndarray]:
        """(signed gap palm → object [m], the object's point nearest the palm, object frame)."""
        gap, _, point = self._palm_shape.nearest(self._obj, T[:3, 3], T[:3, :3])
        # coal's witness lies on its shape to its GJK tolerance (5e-9 m off a cylinder,
        # measured): the contact is the surface's point nearest it
        return gap, self._obj.closest(T[:3, :3].T @ (point - T[:3, 3]))[0]

    def _rest_on_palm(self) -> None:
        """Move the object along coal's normal until it touches the palm's face (to 1e-12 m)."""
        robot = self._robot
        for _ in range(4):
            Tob = np.array(robot.get_T_world_frame(self._obstacle), dtype=float)
            gap, n, _ = self._palm_shape.nearest(self._obj, Tob[:3, 3], Tob[:3, :3])
            if abs(gap) <= 1e-12:
                break
            q = np.array(robot.state.q, dtype=float)
            q[self._iq:self._iq + 3] -= gap * n
            robot.state.q = q
            robot.update_kinematics()

    def _facing_error(self) -> float:
        """The largest angle between a pad's palmar direction and its pad_in target's [rad]."""
        robot = self._robot
        worst = 0.0
        for n, task in self._inw.items():
            if n == PALM_FRAME or n not in self._active:
                continue
            pad = robot.get_T_world_frame(self._frames[n])[:3, 3]
            u = robot.get_T_world_frame(self._inwards[n])[:3, 3] - pad
            Tob = robot.get_T_world_frame(self._obstacle)
            target = Tob[:3, :3] @ np.asarray(task.target) + Tob[:3, 3] - pad
            worst = max(worst, _angle(u, target))
        return worst

    def _pairs(self, text: str, H) -> list[list[str]]:
        """Finger links of different fingers; the object with every link but the pads'."""
        hand = self._hand
        pairs = [p for p in H._collision_pairs(hand, text, self._point)
                 if H.OBSTACLE not in p and not any(x.endswith(_CORE) for x in p)]
        colliding = re.findall(r'<link name="([^"]+)">(?:(?!</link>).)*?<collision>', text,
                               re.S)
        pads = {H._pad_link(hand, f, text, self._point) for f in hand.finger_names}
        for link in colliding:
            if link == H.OBSTACLE or link in pads:
                continue
            if self._palm and link == self._root:
                continue  # the palm touches the object in a palm grasp
            pairs.append([H.OBSTACLE, link])
        return pairs

    def solve(self, T0, q0: dict, held: dict, fingers: tuple[str, ...], *,
              cone: float, facing: float, max_iterations: int = 200,
              sites: dict | None = None, choose: bool = False) -> GraspIKResult:
        """Close ``fingers`` (and the palm) onto the object, which may move.

        Parameters
        ----------
        T0 : ndarray, shape (4, 4)
            The object's starting pose in the hand frame.
        q0 : dict of str to ndarray
            Starting angles of the touching fingers [rad] (others start straight).
        held : dict of str to float
            Joints held at a value [rad].
        fingers : tuple of str
            The touching fingers.
        cone, facing : float
            The accepted and the pulled-to angle between pad and normal [rad].
        max_iterations : int
            Cap on each run of a phase's steps (phase one runs twice, the closing stage and
            the settling, and twice more after a pulp site is chosen; ``iterations[0]`` sums
            them).
        sites : dict of str to str, optional
            The site each touching finger touches with (default the one it was built with);
            a pulp site needs ``pulp=True`` at construction.
        choose : bool
            After phase one, each finger built with its pulp's sites goes on with the one
            whose skin faces the surface best (:meth:`_face_with_pulp`), phase one again from
            there, then phase two.
        """
        import pinocchio as pin

        hand, robot, s = self._hand, self._robot, self._solver
        for f in hand.finger_names:
            finger = hand.finger(f)
            start = q0.get(f, np.zeros(finger.nq))
            for name, v in zip(finger.joint_names, start, strict=True):
                lo, hi = finger.lower[finger.joint_names.index(name)], \
                    finger.upper[finger.joint_names.index(name)]
                robot.set_joint(name, float(np.clip(held.get(name, v), lo, hi)))
        for name in self._joints:
            (s.mask_dof if name in held or not any(
                name in hand.finger(f).joint_names for f in fingers) else s.unmask_dof)(name)
        q = np.array(robot.state.q, dtype=float)
        T0 = np.asarray(T0, dtype=float)
        if self._mirror:  # placo's world is the hand frame mirrored
            T0 = self._M @ T0 @ self._M
        quat = pin.Quaternion(T0[:3, :3])
        q[self._iq:self._iq + 3] = T0[:3, 3]
        q[self._iq + 3:self._iq + 7] = [quat.x, quat.y, quat.z, quat.w]
        robot.state.q = q
        robot.update_kinematics()
        self._anchor.T_world_frame = T0
        self._anchor.configure("object_anchor", "soft", _ANCHOR_WEIGHT)
        names = list(fingers) + ([PALM_FRAME] if self._palm else [])
        used = {f: point_of(self._point, f) for f in fingers}
        for f, site in (sites or {}).items():
            if f not in used or site not in self._sites[f]:
                raise InvalidInputError(f"sites[{f!r}] = {site!r}: this GraspIK touches "
                                        f"{f!r} with one of {self._sites.get(f)}")
            used[f] = site
        for _, _, t, u in self._site_tasks.values():  # every site's tasks off, then this one's
            t.configure("position", "soft", 0.0)
            u.configure("direction", "soft", 0.0)
        self._pos, self._inw, frames, inwards = {}, {}, {}, {}
        for n in hand.finger_names + ((PALM_FRAME,) if self._palm else ()):
            site = None if n == PALM_FRAME else used.get(n, point_of(self._point, n))
            frames[n], inwards[n], self._pos[n], self._inw[n] = self._site_tasks[n, site]
        frames = {n: frames[n] for n in names}
        self._frames, self._inwards, self._active = frames, inwards, set(names)
        cos_f, sin_f = math.cos(facing), math.sin(facing)
        L = self._inward_length

        active = list(names)  # the contacts aimed (phase two: the palm's is exact, below)
        # A two-finger pinch's pads are aimed at a chord's ends in phase one (OPPOSE): each at
        # its own nearest point left a pen's pads 14-100 mm apart along its axis, not in force
        # closure.
        across = [fingers[1]] if OPPOSE and len(fingers) == 2 and not self._palm else []

        def aim():
            Tob = robot.get_T_world_frame(self._obstacle)
            R, t = Tob[:3, :3], Tob[:3, 3]
            if not np.isfinite(Tob).all() or float(np.linalg.norm(t - T0[:3, 3])) > _DRIFT:
                raise RuntimeError("the object drifted away")  # reported as a failed solve
            out = {}
            for n in active:
                here = R.T @ (robot.get_T_world_frame(frames[n])[:3, 3] - t)
                p, nrm = self._obj.closest(here)
                out[n] = (p, nrm, here)
            if across and phase_one[0]:
                # the chord through the middle of the two nearest points along the bisector
                # of their inward normals (the first's, and the reverse of the second's): the
                # first pad aimed where it enters, the second where it leaves. An antipodal
                # pair (normals along their chord) is where both targets stay put.
                (p0, n0, h0), (p1, n1, h1) = out[fingers[0]], out[fingers[1]]
                axis = n0 - n1
                size = float(np.linalg.norm(axis))
                hit = (_chord(self._obj, 0.5 * (p0 + p1), axis / size, self._reach)
                       if size > 1e-6 else None)
                if hit is not None:
                    out[fingers[0]], out[fingers[1]] = (*hit[0], h0), (*hit[1], h1)
            for n, (p, nrm, here) in out.items():
                u = R.T @ (robot.get_T_world_frame(inwards[n])[:3, 3]
                           - robot.get_T_world_frame(frames[n])[:3, 3]) / L
                d = nrm
                if facing > 0.0 and n != PALM_FRAME:
                    c = float(u @ nrm)
                    w = u - nrm * c
                    if c >= cos_f:
                        d = u
                    elif np.linalg.norm(w) > 1e-12:
                        d = cos_f * nrm + sin_f * w / np.linalg.norm(w)
                if phase_one[0] and _AIM_STEP is not None:  # phase one: a trust region
                    gap = p - here
                    size = float(np.linalg.norm(gap))
                    if size > _AIM_STEP:
                        p = here + gap * (_AIM_STEP / size)
                self._pos[n].target = p
                self._inw[n].target = p + L * d
            return out

        for n, task in self._pos.items():
            task.configure(f"{n}_position", "soft", 1.0 if n in names else 0.0)
        for n, task in self._inw.items():
            task.configure(f"{n}_direction", "soft", _INWARD_WEIGHT if n in names else 0.0)
        failed, its = False, [0, 0]
        phase_one = [True]  # (the pinch's chord and the trust region: phase one only)

        def phase_one_steps() -> int:
            # The hand first closes on the object where the pose fit put it (its anchor
            # strong); then the object is let go (the anchor weak) to settle where the pads
            # reach. With the object free from the start, it slid along a box's faces until
            # the pads went over its edges onto adjacent faces (benchmarks/README.md, twelfth
            # pass).
            n = 0
            if _CLOSE_WEIGHT is not None:
                self._anchor.configure("object_anchor", "soft", _CLOSE_WEIGHT)
                n = self._iterate(aim, max_iterations, near=(_NEAR, facing + _NEAR_ANGLE))
                self._anchor.configure("object_anchor", "soft", _ANCHOR_WEIGHT)
            return n + self._iterate(aim, max_iterations, near=(_NEAR, facing + _NEAR_ANGLE))

        try:
            its[0] = phase_one_steps()
            if choose and self._face_with_pulp(used, fingers):
                if RETARGET:
                    self._anchor.T_world_frame = np.array(
                        robot.get_T_world_frame(self._obstacle))
                its[0] += phase_one_steps()
            # Phase 2: the object pinned where phase one left it (the anchor, strong), the
            # contacts alone onto the surface, as HandIK.touch's second phase: a free object
            # would let the pads roll off their facing.
            if self._palm_shape is not None:
                # The palm is fixed and the object pinned in phase two: where phase one left
                # a gap of tens of µm between the palm's contact point and the surface it
                # would stay (measured: 20-90 µm on a 50 mm cylinder, every candidate refused
                # as "does not rest on the palm"). The object is laid on the palm's face
                # exactly, along coal's normal; its contact with the palm is then where the
                # face touches it, not the fixed point phase one aimed at. (Phase two's pin
                # is soft: where a pad cannot reach, its pull still moves the object off the
                # palm by up to 2 µm — measured — and the candidate is refused for the pad.)
                self._rest_on_palm()
                active.remove(PALM_FRAME)
                self._pos[PALM_FRAME].configure(f"{PALM_FRAME}_position", "soft", 0.0)
                self._inw[PALM_FRAME].configure(f"{PALM_FRAME}_direction", "soft", 0.0)
            phase_one[0] = False
            self._anchor.T_world_frame = np.array(robot.get_T_world_frame(self._obstacle))
            self._anchor.configure("object_anchor", "soft", _PIN_WEIGHT)
            for n, task in self._inw.items():
                if n != PALM_FRAME:  # (the palm keeps facing)
                    task.configure(f"{n}_direction", "soft", 0.0)
            its[1] = self._iterate(aim, max_iterations, names=names)
        except RuntimeError:  # placo's QP failed: a start it cannot push out of a collision
            failed = True
        phase_one[0] = False
        if failed:  # where the solve stopped may be far off: report the start's contacts
            q = np.array(robot.state.q, dtype=float)
            q[self._iq:self._iq + 3] = T0[:3, 3]
            q[self._iq + 3:self._iq + 7] = [quat.x, quat.y, quat.z, quat.w]
            robot.state.q = q
            robot.update_kinematics()
        contacts = aim()
        Tob = np.array(robot.get_T_world_frame(self._obstacle), dtype=float)
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = Tob[:3, :3], Tob[:3, 3]
        qd, errors, angles, points, normals = {}, {}, {}, {}, {}
        for f in fingers:
            finger = hand.finger(f)
            qd[f] = np.clip(np.array([robot.get_joint(j) for j in finger.joint_names]),
                            finger.lower, finger.upper)
        if self._palm_shape is not None and PALM_FRAME not in contacts:
            gap, point = self._palm_contact(T)
            contacts[PALM_FRAME] = (point, self._obj.closest(point)[1], point)
            errors["palm"] = abs(gap)
        if self._mirror:  # back from placo's mirrored world (object-frame points mirror too)
            T = self._M @ T @ self._M
            M = self._M[:3, :3]
            contacts = {n: (M @ p, M @ nrm, M @ here) for n, (p, nrm, here) in contacts.items()}
        for n, (p, nrm, here) in contacts.items():
            key = "palm" if n == PALM_FRAME else n
            errors.setdefault(key, float(np.linalg.norm(here - p)))
            points[key], normals[key] = p, nrm
            if n != PALM_FRAME:
                finger = hand.finger(n)
                Rd = finger.T_hand_base[:3, :3] @ finger.pose(qd[n], f"{n}_distal")[:3, :3]
                # the way the site's skin faces (the pad's: the distal +y)
                palmar = T[:3, :3].T @ (Rd @ finger.facing_axis(used[n]))
                angles[key] = math.atan2(float(np.linalg.norm(np.cross(palmar, nrm))),
                                         float(palmar @ nrm))
        return GraspIKResult(qd, T, points, normals, errors, angles, tuple(its), failed, used)

    def _face_with_pulp(self, used: dict, fingers) -> bool:
        """After phase one, each finger touches with the pulp site that faces the surface best.

        For every site of a touching finger's pulp: the angle between the way its skin faces
        and the inward normal at the surface point nearest it; the least wins. Returns whether
        any finger changed site (its tasks then swapped in for phase one to go on).
        """
        robot = self._robot
        Tob = robot.get_T_world_frame(self._obstacle)
        R, t = Tob[:3, :3], Tob[:3, 3]
        changed = False
        for f in fingers:
            options = self._sites[f]
            if len(options) < 2:
                continue
            best = None
            for site in options:
                frame, inward, _, _ = self._site_tasks[f, site]
                p = robot.get_T_world_frame(frame)[:3, 3]
                u = robot.get_T_world_frame(inward)[:3, 3] - p
                n = R @ self._obj.closest(R.T @ (p - t))[1]
                angle = _angle(u, n)
                if best is None or angle < best[0] - 1e-12:
                    best = (angle, site)
            if best[1] != used[f]:
                _, _, t_old, u_old = self._site_tasks[f, used[f]]
                t_old.configure("position", "soft", 0.0)
                u_old.configure("direction", "soft", 0.0)
                used[f] = best[1]
                frame, inward, t_new, u_new = self._site_tasks[f, best[1]]
                self._frames[f], self._inwards[f] = frame, inward  # (aim's own dicts)
                self._pos[f], self._inw[f] = t_new, u_new
                t_new.configure(f"{f}_position", "soft", 1.0)
                u_new.configure(f"{f}_direction", "soft", _INWARD_WEIGHT)
                changed = True
        return changed

    def _iterate(self, aim, max_iterations: int, names=None, near=None) -> int:
        """Step until the posture stops, or every contact is within ``near`` of the surface.

        ``near``: (distance [m], angle [rad]) for phase one — every contact that near and every
        pad within that angle of its target direction; with ``names`` (phase two) the
        contacts within :data:`POSITION_TOL`.
        """
        from ..hand.hand_ik import retaken_step

        robot = self._robot
        last = np.array(robot.state.q, dtype=float)
        prev = None  # the state the last step started from (None: that step was retaken)
        gaps, angles = [], []
        for it in range(1, max_iterations + 1):
            contacts = aim()
            gap = max(float(np.linalg.norm(c[2] - c[0])) for c in contacts.values())
            if names is not None and gap <= POSITION_TOL:
                return it - 1
            if near is not None:
                angle = self._facing_error()
                if gap <= near[0] and angle <= near[1]:
                    return it - 1
                angles.append(angle)
            gaps.append(gap)
            # Stalled: the contacts got no nearer (and, in phase one, the pads turned no nearer
            # their facing) over the last _STALL steps: a posture where the tasks, the limits
            # and the collision constraint balance; it only creeps on.
            if len(gaps) > _STALL and gap > (1.0 - _STALL_GAIN) * gaps[-_STALL - 1] and (
                    near is None or not STALL_ONE
                    or angles[-1] > (1.0 - _STALL_GAIN) * angles[-_STALL - 1]):
                if names is not None or STALL_ONE:
                    return it
            start = last
            # a step whose QP is infeasible is taken again from prev, the state last dropped
            if retaken_step(self._robot, self._solver, self._avoid, prev, aim):
                self.retaken_steps += 1
                start, prev = prev, None
                gaps.pop()
                if angles:
                    angles.pop()
            else:
                prev = last
            q = self._object_step_capped(start)
            if float(np.max(np.abs(q - start))) < STEP_TOL:
                return it
            last = q
        return max_iterations

    def _object_step_capped(self, start: np.ndarray) -> np.ndarray:
        """The state after a step from ``start``, the object moved at most :data:`_OBJECT_STEP`.

        A trust region on the free object, as :data:`_AIM_STEP` is on the targets: the object
        costs the QP nothing to move (its anchor is weak), and from an opened preshape the
        first steps carried a 50 mm box 52 mm, until the pads sat on its edges (measured,
        ``benchmarks/README.md``, twelfth pass). A longer step is shortened, every coordinate
        by the same factor (the quaternion renormalised: the cap is on the translation, linear
        in the factor). Returns the (possibly shortened) state.
        """
        robot, i = self._robot, self._iq
        q = np.array(robot.state.q, dtype=float)
        if _OBJECT_STEP is None:
            return q
        moved = float(np.linalg.norm(q[i:i + 3] - start[i:i + 3]))
        if moved <= _OBJECT_STEP:
            return q
        q = start + (_OBJECT_STEP / moved) * (q - start)
        q[i + 3:i + 7] /= np.linalg.norm(q[i + 3:i + 7])
        robot.state.q = q
        robot.update_kinematics()
        return q


def _chord(obj, c, n, reach: float) -> tuple | None:
    """Where the line through ``c`` along the unit ``n`` enters and leaves ``obj``.

    Object frame [m]. Sphere tracing from ``reach`` beyond ``c`` either way (outside the
    object when ``reach`` is at least its diameter): outside, the signed distance is a step
    that cannot cross the surface, so each end converges on the first surface point along
    the line from its side (a non-convex object: its first entry and last exit), to
    :data:`_TRACE_TOL`. Written here: coal's distance queries have no ray cast.

    Returns
    -------
    tuple or None
        ((entry, inward normal), (exit, inward normal)), the points on the surface
        (``obj.closest`` of the traced ones); None if the line misses the object or an end
        takes more than :data:`_TRACE_STEPS` steps (a line grazing it).
    """
    ends = []
    for sign in (-1.0, 1.0):
        x = c + sign * reach * n
        for _ in range(_TRACE_STEPS):
            d = obj.signed_distance(x)
            if d <= _TRACE_TOL:
                break
            x = x - sign * d * n
            if sign * float((x - c) @ n) < 0.0:  # past the middle: the line misses it
                return None
        else:
            return None
        ends.append(obj.closest(x))
    return ends[0], ends[1]


def _angle(a, b) -> float:
    return math.atan2(float(np.linalg.norm(np.cross(a, b))), float(a @ b))


def _cores(text: str, links: list[str], shrink: float) -> str:
    """URDF links ``<link>_core``: each link's cylinders and spheres ``shrink`` thinner.

    The pad's own phalanx touches the object, so the IK cannot keep it off; without a bound
    its far end pressed 2.2-3.6 mm into a flat face (a cylinder's end, the thumb pad tilted
    13-20°), past the planner's soft-tissue allowance, and every such candidate was refused.
    The IK keeps the core ``margin`` off the object instead: the phalanx presses in at most
    ``shrink − margin``, anywhere along it, while its pad touches (the pad is on the phalanx's
    surface, ``shrink`` outside its core). Other shapes are left out of the core.
    """
    out = ""
    for link in links:
        body = re.search(rf'<link name="{re.escape(link)}">(.*?)</link>', text, re.S)
        shapes = []
        for col in re.findall(r"<collision>(.*?)</collision>", body.group(1) if body else "",
                              re.S):
            origin = re.search(r"<origin[^>]*/>", col)
            cyl = re.search(r'<cylinder radius="([^"]+)" length="([^"]+)"/>', col)
            sph = re.search(r'<sphere radius="([^"]+)"/>', col)
            if cyl and float(cyl.group(1)) > shrink:
                geom = f'<cylinder radius="{float(cyl.group(1)) - shrink!r}" ' \
                       f'length="{cyl.group(2)}"/>'
            elif sph and float(sph.group(1)) > shrink:
                geom = f'<sphere radius="{float(sph.group(1)) - shrink!r}"/>'
            else:
                continue
            shapes.append(f"    <collision>{origin.group(0) if origin else ''}"
                          f"<geometry>{geom}</geometry></collision>\n")
        if not shapes:  # the IK then has no bound on how deep this phalanx presses in
            warnings.warn(f"the hand URDF's pad link '{link}' has no cylinder or sphere "
                          f"thicker than {1e3 * shrink:.1f} mm: the grasp IK cannot bound how "
                          "far it presses into the object (the planner's check still does)",
                          UserWarning, stacklevel=4)
            continue
        if shapes:
            out += (f'  <joint name="{link}{_CORE}_joint" type="fixed">\n'
                    f'    <parent link="{link}"/>\n    <child link="{link}{_CORE}"/>\n'
                    f'    <origin xyz="0 0 0" rpy="0 0 0"/>\n  </joint>\n'
                    f'  <link name="{link}{_CORE}">\n{"".join(shapes)}  </link>\n')
    return out


def _palm_face(hand) -> np.ndarray:
    """The palm's contact point on its palmar face (the root link's collision box, +y) [m]."""
    import pinocchio as pin

    model = pin.buildModelFromXML(hand.urdf_text)
    geom = pin.buildGeomFromUrdfString(model, hand.urdf_text, pin.GeometryType.COLLISION)
    for g in geom.geometryObjects:
        if g.parentJoint == 0 and hasattr(g.geometry, "halfSide"):
            centre = np.asarray(g.placement.translation, dtype=float)
            half = np.asarray(g.geometry.halfSide, dtype=float)
            # half-way between the palm's centre and its distal edge (the knuckles), where
            # the fingers can wrap an object of a few centimetres [E]
            return centre + np.array([0.5 * half[0], half[1], 0.0])
    raise InvalidInputError("the hand's palm has no box collision shape: no palmar face")


# ---------------------------------------------------------------------- the pose candidates
_PALM_CLEARANCE = 2e-3  # [m] how far a pad-opposition fit keeps the object off the palm
_FIT_ITERATIONS = 12  # Levenberg–Marquardt steps of the pose fit (3-6 on the primitives)
_FIT_DAMPING = 1e-4  # its damping [-] (unit-normal rows)
_FIT_STEP = 0.01  # [m] its longest step
_FIT_CENTRE = 0.1  # weight of the centre-on-the-pads'-normals rows against the surface rows
ALIGN = True  # an axis-aligned candidate turned to each drawn preshape's push (:func:`_push`)
CENTRE_PUSH = True  # the fit's centre on the line between the pads, not their normals
CLEAR_FIT = True  # fits the links enter are moved out of them (:func:`_fit_clear`)
_CLEAR_GAP = 1.5e-3  # [m] how far beyond its allowance the clear fit keeps every link
_CLEAR_ITERATIONS = 20  # its Levenberg–Marquardt steps
_LIFT, _LIFTS = 5e-3, 8  # [m] and count: how a start is lifted out of a collision
OPENING = 0.25  # [rad] how far each flexion joint opens before the IK closes it
APERTURES = 24  # preshapes the pose fit tries per candidate (the best clear fit is kept)
CLEAR_TRIES = 24  # how many blocked fits, best first, are moved out of the links (all)
CLEAR_BOUND = True  # only those that fit better than the best clear fit


class _Preshapes:
    """Warm starts of a grasp type: postures in its preshape box where the pads oppose.

    :data:`LIBRARY` postures drawn uniformly (seeded) between the type's ``open`` and
    ``closed`` joint values (any other hand's fingers: their middle half range), the held
    joints at their values; with an exoskeleton only those inside every module's ROM. Each is
    scored by its opposition: the largest angle between a pad's palmar direction and the
    direction to the opposing pads (the thumb against the others' centroid, each other pad
    against the thumb's) — Iberall's opposition space as a filter; the best :data:`KEPT`
    fraction is kept (a palm grasp, whose opposition is the palm, keeps them all
    unscored). What the search then draws from.
    """

    def __init__(self, hand, gtype, held, hand_exo, rng, checker, rom):
        self.fingers = gtype.fingers
        try:
            self.palm = _Palm(hand)  # keeps pad-opposition fits off the palm
        except ModelError:  # a hand without palm geometry
            self.palm = None
        box = {}
        for f in gtype.fingers:
            finger = hand.finger(f)
            lo, hi = finger.lower, finger.upper
            o, c = gtype.open.get(f), gtype.closed.get(f)
            if o is None or len(o) != finger.nq or len(c) != finger.nq:
                o, c = lo + 0.25 * (hi - lo), lo + 0.75 * (hi - lo)
            o, c = np.asarray(o, dtype=float), np.asarray(c, dtype=float)
            box[f] = (np.clip(np.minimum(o, c), lo, hi), np.clip(np.maximum(o, c), lo, hi))
        postures, scores, pads = [], [], []
        for _ in range(LIBRARY):
            q = {}
            for f, (lo, hi) in box.items():
                v = rng.uniform(lo, hi)
                for j, name in enumerate(hand.finger(f).joint_names):
                    if name in held:
                        v[j] = held[name]
                q[f] = v
            if hand_exo is not None and not rom(q):
                continue
            if not checker.links_clear(q, hand_exo):
                continue
            p = {f: hand.fingertip_in_hand(f, q[f], point=gtype.points) for f in q}
            u = {f: _palmar(hand, f, q[f], gtype.site(f)) for f in q}
            postures.append(q)
            scores.append(_opposition(p, u, gtype))
            pads.append(np.array([p[f] for f in gtype.fingers]))
        self.apertures = None
        if not postures:
            raise AssemblyError(f"no posture of the {gtype.name} preshape is inside the exo's "
                                f"ROM ({LIBRARY} drawn)")
        order = np.argsort(scores, kind="stable")[:max(1, int(KEPT * len(scores)))]
        if hand_exo is not None and EXO_KEPT < 1.0:  # of those, the most flexion torque left
            flex = np.array([_flexion_reserve(hand_exo, postures[i]) for i in order])
            order = order[np.argsort(-flex, kind="stable")[:max(1, int(EXO_KEPT * len(order)))]]
        self.postures = [postures[i] for i in order]
        self.pads = [pads[i] for i in order]
        self.direction = _opposition_direction(np.mean(self.pads, axis=0), gtype)
        # a posture's aperture: its pads' largest distance from their centroid [m]
        self.apertures = np.array([float(np.max(np.linalg.norm(P - P.mean(axis=0), axis=1)))
                                   for P in self.pads])

    def draw(self, rng, size: float) -> dict:
        """A kept posture at random, among those whose aperture suits an object of ``size``.

        ``size``: the object's half width across the grasp [m]; postures whose aperture is
        within ±40 % of it (all of them if none is).
        """
        near = np.flatnonzero(np.abs(self.apertures - size) <= 0.4 * size)
        pool = near if near.size else np.arange(len(self.postures))
        return self.postures[int(pool[int(rng.integers(0, pool.size))])]


def preshapes(hand, gtype, held, hand_exo, rng, checker, rom, seed: int) -> _Preshapes:
    """:class:`_Preshapes` of a grasp type, kept per process for the same hand, type, exo, seed.

    Building the library draws and checks :data:`LIBRARY` postures (through an exo ≈ 2-4 s:
    each posture's ROM and links), and it depends on none of the object: a sweep, or a user
    planning several objects, builds it once. ``rng`` must be the fresh ``default_rng(seed)``
    the search then goes on drawing from: a kept library sets it to the state the build left
    it in, so the candidates are those of a fresh build, bit for bit.
    """
    cache = _PRESHAPE_CACHE.__dict__.setdefault("entries", OrderedDict())
    key = (id(hand), id(gtype), id(hand_exo), seed)
    hit = cache.get(key)
    if (hit is not None and hit[0] is hand and hit[1] is gtype and hit[2] is hand_exo
            and hit[3] == held):
        cache.move_to_end(key)
        rng.bit_generator.state = hit[5]
        return hit[4]
    built = _Preshapes(hand, gtype, held, hand_exo, rng, checker, rom)
    # the objects themselves are kept too: their ids cannot be reused while the entry lives
    cache[key] = (hand, gtype, hand_exo, dict(held), built, rng.bit_generator.state)
    while len(cache) > PRESHAPE_CACHE_SIZE:
        cache.popitem(last=False)
    return built


PRESHAPE_CACHE_SIZE = 16  # libraries kept per thread (≈ 1500 postures each: ~0.5 MB)
_PRESHAPE_CACHE = threading.local()
LIBRARY = 1500  # postures drawn per preshape
KEPT = 0.4  # the best-opposed fraction kept
EXO_KEPT = 0.3  # with an exo, the fraction of those with the most flexion torque left


def _flexion_reserve(hand_exo, q: dict) -> float:
    """The smallest flexion torque any exo drive can still add at posture ``q`` [N·m].

    Each drive's upper torque (:meth:`~exohand.exo.drives.JointDrive.torque_range`, the
    spring law at the motor's upper limit) at the posture's exo angles: in flexed postures
    the springs' zero-torque motor angle sits near the motor's upper stop, and what binds a
    grasp through the exo is that upper limit (measured on the sweep, issue 21).
    """
    worst = math.inf
    for f, qf in q.items():
        module = hand_exo.modules.get(f)
        if module is None:
            continue
        qe = module.exo_angles(qf)
        for d in hand_exo.drives[f]:
            worst = min(worst, float(d.torque_range(float(qe[module.joint_names.index(
                d.joint)]))[1]))
    return worst


def _opposition(p: dict, u: dict, gtype) -> float:
    """Largest angle between a pad's palmar direction and where its opposition lies [rad]."""
    if gtype.palm:  # a wrap's opposition is the palm's, which the pose fit lays on: no filter
        return 0.0
    thumb = "thumb" if "thumb" in p else gtype.fingers[0]
    others = np.mean([p[f] for f in p if f != thumb], axis=0)
    d = others - p[thumb]
    d = d / max(float(np.linalg.norm(d)), 1e-12)
    worst = math.acos(float(np.clip(u[thumb] @ d, -1.0, 1.0)))
    for f in p:
        if f != thumb:
            e = p[thumb] - p[f]
            e = e / max(float(np.linalg.norm(e)), 1e-12)
            worst = max(worst, math.acos(float(np.clip(u[f] @ e, -1.0, 1.0))))
    return worst


def _opposition_direction(pads: np.ndarray, gtype) -> np.ndarray:
    """The grasp's natural direction in the hand frame: thumb to the others (z for a wrap)."""
    if gtype.palm:
        return np.array([0.0, 0.0, 1.0])
    k = gtype.fingers.index("thumb") if "thumb" in gtype.fingers else 0
    d = np.mean(np.delete(pads, k, axis=0), axis=0) - pads[k]
    return d / max(float(np.linalg.norm(d)), 1e-12)


def _push(inward: np.ndarray, gtype) -> np.ndarray:
    """The direction the thumb's pad pushes against the others' (hand frame).

    The bisector of its palmar direction and the reverse of the others' mean: two parallel
    faces across it meet every pad tilted least.
    """
    k = gtype.fingers.index("thumb") if "thumb" in gtype.fingers else 0
    d = inward[k] - np.mean(np.delete(inward, k, axis=0), axis=0)
    return d / max(float(np.linalg.norm(d)), 1e-12)


def _principal_axes(obj) -> np.ndarray:
    """The object's principal axes of inertia (columns), largest moment first."""
    w, V = np.linalg.eigh(np.asarray(obj.inertia, dtype=float))
    return V[:, ::-1]


def _orientation(rng, k, axes, gtype, direction) -> np.ndarray:
    """The candidate's object orientation in the hand frame (see the module docstring)."""
    if k % 2 == 1:  # uniform on SO(3): a normalised Gaussian quaternion (Shoemake)
        qv = rng.standard_normal(4)
        return _quat_matrix(qv / np.linalg.norm(qv))
    # a wrap: the object's long axis (least moment) across the palm; a pinch or tripod: its
    # thinnest direction (largest or middle moment) along the opposition
    a = axes[:, 2] if gtype.palm else axes[:, int(rng.integers(0, 2))]
    a = a * (1.0 if rng.uniform() < 0.5 else -1.0)
    R_align = _rotation_between(a, direction)
    return _axis_angle(direction, rng.uniform(-math.pi, math.pi)) @ R_align


def _fit(hand, obj, gtype, preshapes, noise, R, T, palm, rng, checker, hand_exo,
         aligned=False):
    """Of :data:`APERTURES` drawn preshapes, the one the object fits best, and that fit.

    A fit where the object enters a link it must not touch (the checker's rules: any but the
    touching distal phalanges, and a palm it rests on) counts behind every clear one: the
    IK's collision constraint cannot start from inside an object. Blocked fits are moved out
    of the links (:func:`_fit_clear`, the costly part: 72 % of a golf-ball tripod search's
    time, where every fit was blocked), at most :data:`CLEAR_TRIES` of them, best first; with
    :data:`CLEAR_BOUND` only those that fit better than the best clear fit (a heuristic:
    clearing usually raises the residual, but :func:`_fit_position`'s palm step and iteration
    cap can leave one that it lowers; the answers of the 12 searches compared were the same).
    Returns (T_hand_object, q0), or (None, None) when no fit converges.
    """
    fits = []  # (residual, order, pose, q0, pads, inward, push) of the blocked fits
    best = None  # ((blocked, residual), pose, q0)
    size = _half_width(obj, R if T is None else T[:3, :3], preshapes.direction)
    for _ in range(APERTURES):
        q0 = {}
        for f, v in preshapes.draw(rng, size).items():
            finger = hand.finger(f)
            q0[f] = np.clip(v + noise[f], finger.lower, finger.upper)
        pads = np.array([hand.fingertip_in_hand(f, q0[f], point=gtype.points)
                         for f in gtype.fingers])
        inward = np.array([_palmar(hand, f, q0[f], gtype.site(f)) for f in gtype.fingers])
        push = None
        if T is not None:
            pose, residual = T, _residual(obj, T, pads)
        else:
            Rq = R
            if aligned and ALIGN:  # the axis laid along this posture's own push, not the mean's
                Rq = _rotation_between(preshapes.direction, _push(inward, gtype)) @ R
            push = None if gtype.palm else _push(inward, gtype)
            pose, residual = _fit_position(obj, Rq, pads, inward, palm, preshapes.palm, push)
        if pose is None:
            continue
        checker.move_object(pose)
        if checker.clearance(q0, hand_exo)[1]:
            fits.append((residual, len(fits), pose, q0, pads, inward, push))
        elif best is None or residual < best[0][1]:
            best = ((False, residual), pose, q0)
    if T is not None or not CLEAR_FIT:
        fits.sort(key=lambda f: f[:2])
        if best is None and fits:
            best = ((True, fits[0][0]), fits[0][2], fits[0][3])
        return (None, None) if best is None else (best[1], best[2])
    # Clearing moves a fit off its least-squares optimum (its residual usually grows): a
    # blocked fit is cleared only if it fits better than the best clear one.
    bound = math.inf if best is None or not CLEAR_BOUND else best[0][1]
    tries = sorted((f for f in fits if f[0] < bound), key=lambda f: f[:2])[:CLEAR_TRIES]
    for _, _, pose, q0, pads, inward, push in tries:
        checker.pose_links(q0, hand_exo)
        pose, residual = _fit_clear(obj, pose, pads, inward, palm, checker, push)
        checker.move_object(pose)
        score = (bool(checker.clearance(q0, hand_exo)[1]), residual)
        if best is None or score < best[0]:
            best = (score, pose, q0)
    return (None, None) if best is None else (best[1], best[2])


def _clear_start(checker, pose, q0, hand_exo) -> np.ndarray:
    """``pose`` moved out along the hand's palmar side (+y) until no link enters the object.

    The IK's hard collision constraint cannot start from deep inside an object (placo's QP is
    then infeasible); steps of :data:`_LIFT` [m], at most :data:`_LIFTS` of them.
    """
    out = np.array(pose, dtype=float)
    for _ in range(_LIFTS):
        checker.move_object(out)
        if checker.clearance(q0, hand_exo)[1] != "a hand link penetrates the object":
            break
        out[1, 3] += _LIFT
    return out


def _opened(hand, q0: dict, held: dict) -> dict:
    """``q0`` with every flexion joint opened by :data:`OPENING` (ab/ad and held joints kept).

    The pose fit puts the pads on the surface; the IK closes onto it from this opened
    posture, which keeps the start clear of the object as a hand approaches it open.
    """
    out = {}
    for f, v in q0.items():
        finger = hand.finger(f)
        w = v.copy()
        for j, name in enumerate(finger.joint_names):
            if name not in held and not name.endswith("_abad"):
                w[j] = max(float(finger.lower[j]), w[j] - OPENING)
        out[f] = w
    return out


def _half_width(obj, R, direction) -> float:
    """Half the object's width along ``direction`` (hand frame) at orientation ``R`` [m]."""
    V = obj.surface_mesh()[0]
    x = V @ (R.T @ direction)
    return 0.5 * float(x.max() - x.min())


def _residual(obj, T, pads) -> float:
    R, t = T[:3, :3], T[:3, 3]
    return float(np.sqrt(np.mean([obj.signed_distance(R.T @ (p - t)) ** 2 for p in pads])))


def _fit_position(obj, R, pads, inward, palm, clear=None, push=None):
    """The object's position: its surface through the pads, its centre in front of them.

    Least squares in the object's position c (Levenberg–Marquardt): every pad's signed
    distance from the surface, and, weighted by :data:`_FIT_CENTRE`, the distance of the centre
    of mass from a line (:func:`_centre_lines`): with ``push`` (the thumb's push, a pad grasp)
    the line through the pads' centroid along it, so that the centre lies between the pads —
    two pads leave the surface fit a circle of positions; without it each pad's palmar normal
    line, which puts the object where tilted pads face, off to one side (the pads then sat at
    a box's edges and slid onto adjacent faces). A palm-opposed grasp also lays the object on
    the palm's face exactly. Returns (pose or None, the surface residual RMS [m] plus the
    centre term's).
    """
    c = pads.mean(axis=0) - R @ obj.com
    lines = _centre_lines(pads, inward, push)
    w = math.sqrt(_FIT_CENTRE)
    for _ in range(_FIT_ITERATIONS):
        rows, res = [], []
        for p in pads:
            _, n_in, sd = obj._closest_signed(R.T @ (p - c))
            # d sd(p − c)/dc = −(outward normal) = +n_in (inward), in the hand frame
            rows.append(R @ n_in)
            res.append(sd)
        for a, Pk in lines:  # (centre − a) off the line, centre = c + R com
            rows.extend(w * Pk)
            res.extend(w * Pk @ (c + R @ obj.com - a))
        if palm is not None:  # the object on the palm's face, weighted to hold exactly
            d, n = palm.distance(obj, c, R)
            rows.append(10.0 * n)
            res.append(10.0 * d)
        step, length = _damped_step(np.array(rows), np.array(res))
        c = c + step
        if length < 1e-9:
            break
    if not np.isfinite(c).all():
        return None, math.inf
    if palm is not None:
        for _ in range(4):  # the palm residual to zero exactly, along its normal
            d, n = palm.distance(obj, c, R)
            c = c - d * n
    elif clear is not None:  # off the palm if the fit put the object into it
        d, n = clear.distance(obj, c, R)
        if d < _PALM_CLEARANCE:
            c = c + (_PALM_CLEARANCE - d) * n
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = R, c
    if not np.isfinite(pose).all() or float(np.max(np.abs(c))) > 1.0:
        return None, math.inf
    off = [float(np.linalg.norm(Pk @ (c + R @ obj.com - a))) for a, Pk in lines]
    return pose, math.hypot(_residual(obj, pose, pads), w * math.sqrt(np.mean(np.square(off))))


def _centre_lines(pads, inward, push=None) -> list:
    """The lines the fit keeps the centre of mass near: (a point, the projection off it).

    Without ``push``, each pad's palmar normal line (a pinch holds where the pads face the
    centre). With ``push`` (unit, hand frame), one line through the pads' centroid along it,
    counted once per pad: the centre between the pads, whatever their tilt.
    """
    if push is None or not CENTRE_PUSH:
        return [(p, np.eye(3) - np.outer(u, u)) for p, u in zip(pads, inward, strict=True)]
    d = np.asarray(push, dtype=float)
    return [(pads.mean(axis=0), np.eye(3) - np.outer(d, d))] * len(pads)


def _fit_clear(obj, pose, pads, inward, palm, checker, push=None):
    """A fit the links enter moved out of them, its surface kept on the pads.

    Levenberg–Marquardt in the object's position from ``pose``: :func:`_fit_position`'s rows
    (the pads' signed distances, the centre term, the palm's) and one row per link nearer the
    object than it may be by :data:`_CLEAR_GAP` (its gap, moved along coal's normal), the
    links where ``checker.pose_links`` put them. A flat face or a cylinder's side leaves the
    pads free to slide over it: the fit slides the object out of a curled finger rather than
    lay it in the finger's curl (without this, every 50 mm box of a palmar pinch started
    20-30 mm inside the index's proximal and middle phalanges). Returns (pose, the residual as
    :func:`_fit_position`'s).
    """
    R, c = pose[:3, :3], pose[:3, 3].copy()
    lines = _centre_lines(pads, inward, push)
    w = math.sqrt(_FIT_CENTRE)
    T = np.array(pose, dtype=float)
    for _ in range(_CLEAR_ITERATIONS):
        T[:3, 3] = c
        gaps, normals = checker.object_gaps(T, below=_CLEAR_GAP)  # (only the near are exact)
        near = gaps < _CLEAR_GAP
        if not near.any():
            break
        rows, res = [], []
        for p in pads:
            _, n_in, sd = obj._closest_signed(R.T @ (p - c))
            rows.append(R @ n_in)
            res.append(sd)
        for a, Pk in lines:
            rows.extend(w * Pk)
            res.extend(w * Pk @ (c + R @ obj.com - a))
        if palm is not None:
            d, n = palm.distance(obj, c, R)
            rows.append(10.0 * n)
            res.append(10.0 * d)
        rows.extend(normals[near])
        res.extend(gaps[near] - _CLEAR_GAP)
        step, length = _damped_step(np.array(rows), np.array(res))
        c = c + step
        if length < 1e-9 or not np.isfinite(c).all():
            break
    if not np.isfinite(c).all() or float(np.max(np.abs(c))) > 1.0:
        return pose, math.inf
    T[:3, 3] = c
    off = [float(np.linalg.norm(Pk @ (c + R @ obj.com - a))) for a, Pk in lines]
    return T, math.hypot(_residual(obj, T, pads), w * math.sqrt(np.mean(np.square(off))))


def _palmar(hand, f, q, site: str = "pad") -> np.ndarray:
    """The way finger ``f``'s contact site faces, in the hand frame.

    The pad's (and tip's) palmar direction: +y of the distal link; the side's and the pulp's
    other sites': :meth:`~exohand.hand.finger.Finger.facing_axis`.
    """
    finger = hand.finger(f)
    R = finger.pose(q, f"{f}_distal")[:3, :3]
    u = R[:, 1] if site in ("pad", "tip") else R @ finger.facing_axis(site)
    return finger.T_hand_base[:3, :3] @ u


def _quat_matrix(q) -> np.ndarray:
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _axis_angle(axis, angle) -> np.ndarray:
    a = np.asarray(axis, dtype=float)
    K = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * K @ K


def _rotation_between(a, b) -> np.ndarray:
    """The smallest rotation taking unit vector ``a`` to unit vector ``b``."""
    v, c = np.cross(a, b), float(a @ b)
    s = float(np.linalg.norm(v))
    if s < 1e-12:
        if c > 0.0:
            return np.eye(3)
        perp = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        return _axis_angle(perp / np.linalg.norm(perp), math.pi)
    return _axis_angle(v / s, math.atan2(s, c))


class _Palm:
    """The palm's collision shape (the hand URDF's root link) and its contacts with objects."""

    def __init__(self, hand, urdf_text: str | None = None):
        import coal
        import pinocchio as pin

        if hand.urdf_text is None:
            raise ModelError("a palm-opposed grasp needs the hand's palm geometry; a "
                             "Hand.from_model hand has none: choose a pad-opposition grasp")
        text = hand.urdf_text if urdf_text is None else urdf_text  # (or its mirror image)
        model = pin.buildModelFromXML(text)
        geom = pin.buildGeomFromUrdfString(model, text, pin.GeometryType.COLLISION)
        root = model.frames[1].name if model.nframes > 1 else ""
        shapes = [g for g in geom.geometryObjects if g.parentJoint == 0
                  and g.name.rsplit("_", 1)[0] == root]
        if not shapes:
            raise ModelError(f"the hand URDF's root link '{root}' has no collision shape: no palm")
        self._coal = coal
        self.shape = shapes[0].geometry
        self.placement = coal.Transform3s(shapes[0].placement.rotation,
                                          shapes[0].placement.translation)
        self.shape.computeLocalAABB()  # (a box: its centre is the placement's origin)
        self._radius = float(self.shape.aabb_radius)

    def distance(self, obj, c, R) -> tuple[float, np.ndarray]:
        """Signed distance palm → object at pose (R, c) [m], and its normal (palm to object)."""
        gap, normal, _ = self.nearest(obj, c, R)
        return gap, normal

    def nearest(self, obj, c, R) -> tuple[float, np.ndarray, np.ndarray]:
        """(signed distance [m], normal palm → object, the object's nearest point), hand frame."""
        coal = self._coal
        req, res = coal.DistanceRequest(), coal.DistanceResult()
        req.enable_signed_distance = True
        coal.distance(self.shape, self.placement, obj.collision_geometry(),
                      coal.Transform3s(R, c), req, res)
        d, normal = float(res.min_distance), np.asarray(res.normal, dtype=float)
        if not obj.collision_signed and d >= 0.0:  # a mesh's triangles (no inside): the
            # side from the palm's centre; crossing (d < 0), coal's depth steers as before
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = R, c
            inside = _inside_gap(obj, T, None, np.asarray(self.placement.getTranslation()),
                                 self._radius)
            if inside is not None:
                d, normal = inside
        return d, normal, np.asarray(res.getNearestPoint2(), dtype=float)


_EYE3 = np.eye(3)
_EYE3.flags.writeable = False


def _damped_step(A: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, float]:
    """A Levenberg–Marquardt step of the position fit [m] and its length before the cap.

    Two pads leave the position along their line free, and nearly collinear normals make
    Gauss–Newton's step long: a damped step, at most _FIT_STEP long, stays where the
    linearisation holds.
    """
    step = np.linalg.solve(A.T @ A + _FIT_DAMPING * _EYE3, -A.T @ r)
    length = math.sqrt(step.dot(step))  # np.linalg.norm's own sum, bit for bit
    if length > _FIT_STEP:
        step *= _FIT_STEP / length
    return step, length
