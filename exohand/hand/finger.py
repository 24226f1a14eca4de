"""The human finger model: forward kinematics, Jacobian and fingertip force (seed §II.A).

A :class:`Finger` wraps a Pinocchio model of one serial finger (index, middle: 4 DOF; thumb:
5 DOF) rooted at its ``<finger>_base`` frame. Single configurations go through Pinocchio; batches
``(N, n)`` go through a vectorised closed form of the same chain, read from the Pinocchio model
itself (joint placements and axes), so both routes share one description of the finger.

The finger's kinematics are the seed's modified Denavit–Hartenberg chain (Eq. 1): MCP ab/ad and
MCP f/e on intersecting perpendicular axes, PIP and DIP axes perpendicular to the phalanges.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

from .._validate import (
    MAX_EFFORT,
    as_batch,
    as_float,
    as_int,
    as_vector,
    check_model_limits,
    check_name,
    positive,
    rigid_transform,
    unit_vector,
)
from ..errors import InvalidInputError, JointLimitError, ModelError, SingularityError
from .anthropometry import PULP_SITES
from .ik import IKResult, solve

__all__ = ["DEFAULT_MAX_CONDITION", "Finger"]

# Above this condition number of the finger Jacobian the fingertip force is not determined by
# the joint torques to any useful precision (relative error ~ cond * 1e-16 and, worse, a torque
# error of 1 mN·m maps to cond-amplified forces): fingertip_force raises SingularityError.
DEFAULT_MAX_CONDITION = 1e6


class Finger:
    """One human finger (or the thumb) on Pinocchio.

    Parameters
    ----------
    model : pinocchio.Model
        A serial chain of revolute joints named ``<name>_*``, rooted at ``<name>_base``, with
        frames ``<name>_distal`` and ``<name>_tip``. The model is copied, never mutated.
    name : str
        Finger name (``"index"``, ``"middle"``, ``"thumb"``, ...).
    T_hand_base : numpy.ndarray, optional
        4x4 pose of the finger base frame in the hand frame (identity if omitted).
    tip : str, optional
        Frame whose origin is "the fingertip" (default ``<name>_tip``; the reduced testbed
        finger uses ``<name>_distal``, the end of the middle phalanx where the pen sits).
    held : mapping of str to float, optional
        Joints locked out of ``model`` and their values [rad] (see :meth:`reduced`).
    urdf_text : str, optional
        The URDF the model came from (placo, which loads URDFs, needs it for the IK).
    palmar_axis : array_like, shape (3,), optional
        The pad's palmar direction (the way its skin faces), a unit vector in the
        ``<name>_distal`` frame (default: exohand's +y for exohand's fingers, none for
        others; :meth:`from_model` sets it from its ``palmar_axis``).

    Notes
    -----
    A ``Finger`` owns a ``pinocchio.Data`` buffer: use one object per thread.
    """

    def __init__(self, model: pin.Model, *, name: str, T_hand_base: np.ndarray | None = None,
                 tip: str | None = None, held: Mapping[str, float] | None = None,
                 urdf_text: str | None = None, check_names: bool = True,
                 palmar_axis: np.ndarray | None = None):
        if not isinstance(model, pin.Model):
            raise InvalidInputError(f"model must be a pinocchio.Model, got {type(model).__name__}")
        if not isinstance(name, str) or not name:
            raise InvalidInputError(f"name must be a non-empty string, got {name!r}")
        self._model = pin.Model(model)
        self._data = self._model.createData()
        self._name = name
        self._nq = self._model.nq
        self._joint_names = tuple(self._model.names[i] for i in range(1, self._model.njoints))
        self._check_names = bool(check_names)
        self._check_model()
        if palmar_axis is None:
            self._palmar = np.array([0.0, 1.0, 0.0]) if self._check_names else None
        else:
            self._palmar = unit_vector(palmar_axis, 3, "palmar_axis")
        if self._palmar is not None:
            self._palmar.setflags(write=False)
        self._tip_name = tip or f"{name}_tip"
        self._tip = self._frame_id(self._tip_name)
        self._held = {k: float(v) for k, v in (held or {}).items()}
        self._urdf_text = urdf_text
        self._ik_cache: dict = {}  # exohand.hand.ik's per-finger state (placo solver, structure)
        self._distal = self._frame_id(f"{name}_distal")
        # The finger pad (palmar side of the distal phalanx): the contact point for grasps;
        # models without a pad frame use the tip.
        self._pad_name = f"{name}_pad" if self._model.existFrame(f"{name}_pad") else self._tip_name
        self._pad = self._frame_id(self._pad_name)
        # The radial side of the distal phalanx (a lateral pinch's contact), where the model
        # has a ``<name>_side`` frame (exohand's index and middle fingers).
        self._side_name = f"{name}_side" if self._model.existFrame(f"{name}_side") else None
        self._side = None if self._side_name is None else self._frame_id(self._side_name)
        self._lower = np.array(self._model.lowerPositionLimit, dtype=float)
        self._upper = np.array(self._model.upperPositionLimit, dtype=float)
        self._chain = _Chain.from_model(self._model, self._tip)
        self._pad_chain = (self._chain if self._pad == self._tip
                           else _Chain.from_model(self._model, self._pad))
        self._side_chain = (None if self._side is None
                            else _Chain.from_model(self._model, self._side))
        # The pulp's other sites (exohand's fingers: PULP_SITES), where the model has them;
        # each one's chain built when first asked for (≈ 0.1 ms each: most uses never ask)
        self._pulp = {site: self._frame_id(f"{name}_{site}") for site in PULP_SITES
                      if self._model.existFrame(f"{name}_{site}")}
        self._pulp_chains: dict = {}
        self._flexion = self._flexion_indices()
        T = np.eye(4) if T_hand_base is None else rigid_transform(T_hand_base, "T_hand_base")
        self._T_hand_base = T.copy()
        self._T_hand_base.setflags(write=False)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_urdf(cls, path: str | Path, *, name: str | None = None,
                  T_hand_base: np.ndarray | None = None) -> Finger:
        """Load a finger from a URDF file (``name`` defaults to the file stem)."""
        path = _path(path, "path")
        if not path.is_file():
            raise InvalidInputError(f"URDF file not found: {path}")
        text = _read_text(path)
        model = _build_model(lambda: pin.buildModelFromXML(text), str(path))
        return cls(model, name=name or path.stem, T_hand_base=T_hand_base, urdf_text=text)

    @classmethod
    def from_urdf_string(cls, text: str, *, name: str,
                         T_hand_base: np.ndarray | None = None) -> Finger:
        """Build a finger from URDF text."""
        if not isinstance(text, str):
            raise InvalidInputError(f"text must be URDF text (a string), got {type(text).__name__}")
        model = _build_model(lambda: pin.buildModelFromXML(text), f"URDF text of '{name}'")
        return cls(model, name=name, T_hand_base=T_hand_base, urdf_text=text)

    @classmethod
    def from_model(cls, model: pin.Model, *, joints: Sequence[str], base_frame: str,
                   tip_frame: str, pad_frame: str | None = None, name: str | None = None,
                   q_ref: np.ndarray | None = None,
                   T_hand_base: np.ndarray | None = None,
                   palmar_axis: np.ndarray | None = None) -> Finger:
        """A finger from a serial sub-chain of any Pinocchio model (another robot hand).

        Every joint of ``model`` not in ``joints`` is locked at ``q_ref`` (default neutral,
        ``pinocchio.buildReducedModel``); the chain is re-rooted at ``base_frame`` (which must
        not move with ``joints``), and the finger gets exohand's frames: ``<name>_base`` (the
        base frame), ``<name>_tip`` (``tip_frame``), ``<name>_pad`` (``pad_frame``, default the
        tip) and ``<name>_distal`` (at the last joint, its x towards the tip and z along the
        last joint's axis, so that :meth:`distal_direction` is the distal phalanx's direction
        whatever the model's own frame convention). Joint names and limits are the model's.

        The placo IK needs a URDF, so these fingers answer FK, Jacobians and force mapping,
        not :meth:`ik`.

        Parameters
        ----------
        model : pinocchio.Model
            The robot.
        joints : sequence of str
            The finger's 1-DOF revolute joints, proximal to distal (a serial chain).
        base_frame, tip_frame : str
            Frames of ``model``: the finger's base and its fingertip.
        pad_frame : str, optional
            The contact point (default ``tip_frame``).
        name : str, optional
            Finger name (default ``base_frame``).
        q_ref : array_like, optional
            Configuration of ``model`` the locked joints take [rad] (default neutral).
        T_hand_base : ndarray, shape (4, 4), optional
            Pose of the base frame in the hand frame (default: its pose in ``model``'s world).
        palmar_axis : array_like, shape (3,), optional
            The pad's palmar direction — the way its contact surface faces, out of the
            finger — as a vector in the ``pad_frame`` (the tip frame if no pad frame is
            given) of ``model`` (normalised). With it the finger's pad can face a contact
            normal (:meth:`HandIK.touch <exohand.hand.hand_ik.HandIK.touch>`, the grasp
            planner); without it the finger takes positions and distal directions only.
        """
        if not isinstance(model, pin.Model):
            raise InvalidInputError(f"model must be a pinocchio.Model, got {type(model).__name__}")
        if isinstance(joints, (str, bytes)) or not isinstance(joints, Sequence):
            raise InvalidInputError(f"joints must be a sequence of joint names, got {joints!r}")
        for j in joints:  # a braced joint is a fixed joint of an exo URDF: say so
            if (isinstance(j, str) and not model.existJointName(j) and model.existFrame(j)
                    and model.frames[model.getFrameId(j)].type == pin.FrameType.FIXED_JOINT):
                raise InvalidInputError(
                    f"joint '{j}' is a fixed joint of this model (an exo URDF's braced joint, "
                    "such as thumb_mcp_abad): a finger needs every joint it has, so build it "
                    "from the bare hand's URDF (hand.urdf), where that joint is revolute")
        joints = [check_name(j, [model.names[i] for i in range(1, model.njoints)], "joint")
                  for j in joints]
        if not joints:
            raise InvalidInputError("joints must name at least one joint")
        if len(set(joints)) != len(joints):
            raise InvalidInputError(f"joints must be distinct, got {joints}")
        for f in (base_frame, tip_frame, *(() if pad_frame is None else (pad_frame,))):
            if not isinstance(f, str) or not model.existFrame(f):
                raise InvalidInputError(f"unknown frame {f!r} of the model")
        if name is not None and (not isinstance(name, str) or not name):
            # (Pinocchio's own check is a Boost.Python ArgumentError, no exohand error)
            raise InvalidInputError(f"name must be a non-empty string, got {name!r}")
        name = name or base_frame
        q = pin.neutral(model) if q_ref is None else as_vector(q_ref, model.nq, "q_ref", "rad")
        lock = [i for i in range(1, model.njoints) if model.names[i] not in joints]
        reduced = pin.buildReducedModel(model, lock, q)
        ids = [reduced.getJointId(j) for j in joints]
        for k, jid in enumerate(ids):
            if reduced.nqs[jid] != 1 or reduced.parents[jid] != (ids[k - 1] if k else 0):
                raise ModelError(f"joints {joints} are not a serial chain of 1-DOF joints "
                                 f"(at '{joints[k]}')")
        base = reduced.frames[reduced.getFrameId(base_frame)]
        if base.parentJoint != 0:
            raise ModelError(f"base frame '{base_frame}' moves with the finger's joints")
        data = reduced.createData()
        pin.framesForwardKinematics(reduced, data, pin.neutral(reduced))
        T_wb = data.oMf[reduced.getFrameId(base_frame)]
        chain = pin.Model()
        chain.name = name
        parent = 0
        for k, jid in enumerate(ids):
            M = reduced.jointPlacements[jid]
            M = T_wb.actInv(M) if k == 0 else M
            parent = chain.addJoint(parent, reduced.joints[jid], M, reduced.names[jid])
            chain.appendBodyToJoint(parent, reduced.inertias[jid], pin.SE3.Identity())
        chain.lowerPositionLimit = np.array([reduced.lowerPositionLimit[reduced.idx_qs[j]]
                                             for j in ids])
        chain.upperPositionLimit = np.array([reduced.upperPositionLimit[reduced.idx_qs[j]]
                                             for j in ids])

        def placement(frame: str) -> pin.SE3:
            fr = reduced.frames[reduced.getFrameId(frame)]
            if fr.parentJoint != ids[-1]:
                raise ModelError(f"frame '{frame}' must move with the last joint '{joints[-1]}'")
            return fr.placement

        tip = placement(tip_frame)
        pad = placement(pad_frame) if pad_frame is not None else tip
        reach = float(np.linalg.norm(tip.translation))
        if not reach > 1e-9:  # the distal direction is the last joint → tip line
            raise ModelError(f"the tip frame '{tip_frame}' lies at the last joint "
                             f"'{joints[-1]}' ({reach:.3g} m from it): the distal phalanx has "
                             "no direction; give a frame at the fingertip")
        x = tip.translation / reach
        axis = _joint_axis(reduced, ids[-1])
        z = axis - x * float(axis @ x)
        if np.linalg.norm(z) < 1e-9:
            raise ModelError(f"the tip of '{name}' lies on its last joint's axis")
        z /= np.linalg.norm(z)
        distal = pin.SE3(np.column_stack([x, np.cross(z, x), z]), np.zeros(3))
        op = pin.FrameType.OP_FRAME
        chain.addFrame(pin.Frame(f"{name}_base", 0, 0, pin.SE3.Identity(), op))
        last = chain.njoints - 1
        for label, M in (("distal", distal), ("tip", tip), ("pad", pad)):
            chain.addFrame(pin.Frame(f"{name}_{label}", last, 0, M, op))
        T = T_wb.homogeneous if T_hand_base is None else T_hand_base
        palmar = None
        if palmar_axis is not None:  # pad frame → last joint frame → <name>_distal frame
            a = unit_vector(palmar_axis, 3, "palmar_axis")
            palmar = distal.rotation.T @ (pad.rotation @ a)
        return cls(chain, name=name, T_hand_base=T, check_names=False, palmar_axis=palmar)

    def reduced(self, *, held: Mapping[str, float], tip: str | None = None) -> Finger:
        """Lock some joints of this finger (seed §IV.A.2: the testbed holds ab/ad and DIP).

        Parameters
        ----------
        held : mapping of str to float
            Joints to lock and their values [rad], e.g. ``{"index_mcp_abad": 0.0,
            "index_dip": 0.0}``.
        tip : str, optional
            Frame taken as the fingertip (e.g. ``"index_distal"``: the end of the middle
            phalanx, where the testbed's pen sits).

        Returns
        -------
        Finger
            A finger over the remaining joints (same base frame, same limits).
        """
        if not isinstance(held, Mapping):
            raise InvalidInputError(f"held must be a mapping of joint name to angle, got {held!r}")
        if tip is not None:
            self._frame_id(tip)
        q_ref = pin.neutral(self._model)
        ids = []
        for joint, value in held.items():
            check_name(joint, self._joint_names, "joint")
            jid = self._model.getJointId(joint)
            q_ref[self._model.idx_qs[jid]] = as_float(value, f"held[{joint!r}]", "rad")
            ids.append(jid)
        self.check_limits(q_ref)
        model = pin.buildReducedModel(self._model, ids, q_ref)
        return Finger(model, name=self._name, T_hand_base=self._T_hand_base, tip=tip,
                      held={**self._held, **{k: float(v) for k, v in held.items()}},
                      urdf_text=self._urdf_text, check_names=self._check_names,
                      palmar_axis=self._palmar)

    # ------------------------------------------------------------------ properties
    def __getstate__(self) -> dict:
        # pinocchio's Data pickles but does not unpickle (pin 3.8: "input stream error"), and
        # the IK's placo solvers do not pickle: a process pool gets the model and rebuilds them
        state = dict(self.__dict__)
        state["_data"] = None
        state["_ik_cache"] = {}
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._data = self._model.createData()
        for a in (self._T_hand_base, self._palmar):  # read-only views, as built
            if a is not None:
                a.setflags(write=False)

    @property
    def name(self) -> str:
        """Finger name."""
        return self._name

    @property
    def model(self) -> pin.Model:
        """A copy of the Pinocchio model (the finger's own is never exposed for mutation)."""
        return pin.Model(self._model)

    @property
    def nq(self) -> int:
        """Number of joints (4 for the fingers, 5 for the thumb)."""
        return self._nq

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names in DOF order, proximal to distal."""
        return self._joint_names

    @property
    def lower(self) -> np.ndarray:
        """Lower joint limits [rad] (a copy)."""
        return self._lower.copy()

    @property
    def upper(self) -> np.ndarray:
        """Upper joint limits [rad] (a copy)."""
        return self._upper.copy()

    @property
    def tip_frame(self) -> str:
        """Name of the frame taken as the fingertip."""
        return self._tip_name

    @property
    def pad_frame(self) -> str:
        """Name of the finger-pad frame (the tip's when the model has no ``<name>_pad``)."""
        return self._pad_name

    @property
    def side_frame(self) -> str | None:
        """Name of the radial-side contact frame (``<name>_side``), or None if there is none."""
        return self._side_name

    @property
    def palmar_axis(self) -> np.ndarray | None:
        """The pad's palmar direction in the ``<name>_distal`` frame (unit), or None."""
        return self._palmar

    def facing_axis(self, point: str) -> np.ndarray | None:
        """The way contact site ``point``'s skin faces: a unit vector, ``<name>_distal`` frame.

        ``"pad"`` and ``"tip"``: :attr:`palmar_axis`; ``"side"`` and the pulp's other sites
        (:data:`~exohand.hand.anthropometry.PULP_SITES`): from the nearest point of the
        phalanx's axis segment (the link frame's +x, from 0 to the tip) out to the site, which
        is where its skin faces (on the end sphere, from the sphere's centre).
        """
        if point in ("pad", "tip"):
            return self._palmar
        fid, _ = self._point(point)  # an unknown point is refused by name
        frame, distal = self._model.frames[fid], self._model.frames[self._distal]
        R = distal.placement.rotation.T
        # the site and the tip in the distal frame: the axis runs from 0 to the tip
        v = R @ (frame.placement.translation - distal.placement.translation)
        end = float((R @ (self._model.frames[self._tip].placement.translation
                          - distal.placement.translation))[0])
        v = v - min(max(float(v[0]), 0.0), end) * np.array([1.0, 0.0, 0.0])
        return v / float(np.linalg.norm(v))

    @property
    def held(self) -> dict[str, float]:
        """Joints locked out of this finger and their values [rad] (a copy)."""
        return dict(self._held)

    @property
    def urdf_text(self) -> str | None:
        """The URDF this finger was built from, if known."""
        return self._urdf_text

    @property
    def segment_lengths(self) -> np.ndarray:
        """Lengths of the segments between consecutive joint centres and to the tip [m]."""
        return self._chain.segment_lengths.copy()

    @property
    def T_hand_base(self) -> np.ndarray:
        """4x4 pose of the finger base frame in the hand frame (read-only view)."""
        return self._T_hand_base

    @property
    def has_planar_flexion(self) -> bool:
        """Whether all flexion axes stay parallel, so that an angle sum is the distal flexion."""
        return self._flexion is not None

    def __repr__(self) -> str:
        joints = ", ".join(self._joint_names)
        held = f", held={self._held}" if self._held else ""
        return f"Finger(name={self._name!r}, joints=[{joints}]{held})"

    # ------------------------------------------------------------------ kinematics
    def fingertip(self, q: np.ndarray, *, strict: bool = False,
                  point: str = "tip") -> np.ndarray:
        """Fingertip position in the finger base frame (seed Eq. 1).

        Parameters
        ----------
        q : array_like, shape (n,) or (N, n)
            Joint angles [rad], in :attr:`joint_names` order.
        strict : bool
            Raise :class:`JointLimitError` for angles outside the limits.
        point : str
            ``"tip"`` (the end of the distal axis), ``"pad"`` (the finger pad), the pulp's
            other sites (``"pad_distal"``, ``"pad_radial"``, ``"pad_ulnar"``) or ``"side"``
            (the distal phalanx's radial side, index and middle fingers).

        Returns
        -------
        numpy.ndarray, shape (3,) or (N, 3)
            Fingertip position [m].
        """
        qb, single = as_batch(q, self._nq, "q", "rad")
        fid, chain = self._point(point)
        if strict:
            self._check_limits(qb)
        if single:
            pin.forwardKinematics(self._model, self._data, qb[0])
            return pin.updateFramePlacement(self._model, self._data, fid).translation.copy()
        return chain.positions(qb)

    def _point(self, point: str) -> tuple[int, _Chain]:
        if point == "tip":
            return self._tip, self._chain
        if point == "pad":
            return self._pad, self._pad_chain
        if point == "side":
            if self._side is None:
                raise ModelError(f"'{self._name}' has no side contact site (a "
                                 f"'{self._name}_side' frame on its distal phalanx): exohand's "
                                 f"index and middle fingers have one; use 'pad' or 'tip'")
            return self._side, self._side_chain
        if point in PULP_SITES:
            if point not in self._pulp:
                raise ModelError(f"'{self._name}' has no {point} contact site (a "
                                 f"'{self._name}_{point}' frame on its distal phalanx): "
                                 f"exohand's fingers have one; use 'pad' or 'tip'")
            chain = self._pulp_chains.get(point)
            if chain is None:
                chain = self._pulp_chains[point] = _Chain.from_model(self._model,
                                                                     self._pulp[point])
            return self._pulp[point], chain
        raise InvalidInputError(f"unknown point {point!r}; expected one of: tip, pad, side, "
                                f"{', '.join(PULP_SITES)}")

    def jacobian(self, q: np.ndarray, *, strict: bool = False,
                 point: str = "tip") -> np.ndarray:
        """Translational Jacobian of the fingertip, ∂p_tip/∂q, in the base frame (seed Eq. 2).

        Parameters
        ----------
        q : array_like, shape (n,) or (N, n)
            Joint angles [rad].
        strict : bool
            Raise :class:`JointLimitError` for angles outside the limits.
        point : str
            A contact site (:meth:`fingertip`'s ``point``).

        Returns
        -------
        numpy.ndarray, shape (3, n) or (N, 3, n)
            Jacobian [m/rad].
        """
        qb, single = as_batch(q, self._nq, "q", "rad")
        fid, chain = self._point(point)
        if strict:
            self._check_limits(qb)
        if single:
            J = pin.computeFrameJacobian(
                self._model, self._data, qb[0], fid, pin.LOCAL_WORLD_ALIGNED
            )
            return J[:3].copy()
        return chain.jacobians(qb)

    def planar_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Jacobian in the plane of motion of a finger with parallel joints (reduced finger).

        Rows run along the plane's distal and palmar axes.

        Returns
        -------
        numpy.ndarray, shape (2, n) or (N, 2, n)
            [m/rad]; square (2×2) for the 2-DOF testbed finger.
        """
        axes = self._chain.axes_at_zero
        if not np.allclose(np.cross(axes, axes[0]), 0.0, atol=1e-12):
            raise ModelError(
                f"planar_jacobian needs parallel joint axes; '{self._name}' has "
                f"{', '.join(self._joint_names)} (use jacobian)")
        x_axis = self._chain.R[0][:, 0]
        basis = np.stack([x_axis, np.cross(axes[0], x_axis)])
        return basis @ self.jacobian(q)

    def fingertip_and_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Fingertip position (3,) [m] and Jacobian (3, n) [m/rad] in one kinematics pass."""
        qv = as_vector(q, self._nq, "q", "rad")
        J = pin.computeFrameJacobian(
            self._model, self._data, qv, self._tip, pin.LOCAL_WORLD_ALIGNED
        )
        return self._data.oMf[self._tip].translation.copy(), J[:3].copy()

    def pose(self, q: np.ndarray, frame: str | None = None) -> np.ndarray:
        """4x4 pose ``T_base_frame`` of a frame of the finger (default the tip) [m]."""
        qv = as_vector(q, self._nq, "q", "rad")
        if frame is not None and not isinstance(frame, str):
            raise InvalidInputError(f"frame must be a frame name (a string), got {frame!r}")
        fid = self._tip if frame is None else self._frame_id(frame)
        pin.forwardKinematics(self._model, self._data, qv)
        return pin.updateFramePlacement(self._model, self._data, fid).homogeneous.copy()

    def distal_flexion(self, q: np.ndarray) -> float | np.ndarray:
        """Absolute flexion of the distal phalanx θ_mcp + θ_pip + θ_dip [rad] (seed §II.A.3).

        Only defined when the flexion axes stay parallel (index, middle); the thumb's are not,
        so use :meth:`distal_direction` there. Held flexion joints count with their values.
        """
        if self._flexion is None:
            raise ModelError(
                f"distal_flexion is undefined for '{self._name}': its flexion axes are not "
                "parallel (an ab/ad joint lies between them); use distal_direction(q)"
            )
        # Angles beyond ±1e6 rad (160 000 turns) mean nothing and would overflow the sum.
        qb, single = as_batch(q, self._nq, "q", "rad", bound=1e6)
        held = sum(v for k, v in self._held.items() if not k.endswith("_abad"))
        total = qb[:, self._flexion].sum(axis=1) + held
        return float(total[0]) if single else total

    def distal_direction(self, q: np.ndarray) -> np.ndarray:
        """Unit vector along the distal phalanx (its +x) in the base frame, (3,) or (N, 3)."""
        qb, single = as_batch(q, self._nq, "q", "rad")
        if single:
            pin.forwardKinematics(self._model, self._data, qb[0])
            return pin.updateFramePlacement(
                self._model, self._data, self._distal).rotation[:, 0].copy()
        return self._chain.tip_rotations(qb)[:, :, 0]

    def ik(self, position: np.ndarray, **options) -> IKResult:
        """Fingertip inverse kinematics; see :func:`exohand.hand.ik.solve` for the options.

        Parameters
        ----------
        position : array_like, shape (3,)
            Fingertip target in the base frame [m].
        **options
            ``distal_flexion`` [rad], ``distal_direction``, ``weights``, ``q0``, ``method``,
            ``strict``, ``max_iterations``.
        """
        return solve(self, position, **options)

    # ------------------------------------------------------------------ statics
    def joint_torques(self, q: np.ndarray, f: np.ndarray, *, point: str = "tip") -> np.ndarray:
        """Joint torques that balance a fingertip force, τ = Jᵀ f.

        Parameters
        ----------
        q : array_like, shape (n,) or (N, n)
            Joint angles [rad].
        f : array_like, shape (3,) or (N, 3)
            Force the fingertip exerts on the environment, in the base frame [N].
        point : str
            Where the force acts: a contact site (:meth:`fingertip`'s ``point``).

        Returns
        -------
        numpy.ndarray, shape (n,) or (N, n)
            Joint torques [N·m].
        """
        J = self.jacobian(q, point=point)
        if J.ndim == 2:
            return J.T @ as_vector(f, 3, "f", "N")
        fb, _ = as_batch(f, 3, "f", "N")
        if fb.shape[0] != J.shape[0]:
            raise InvalidInputError(
                f"f must have shape ({J.shape[0]}, 3) to match q, got {fb.shape}"
            )
        return np.einsum("nij,ni->nj", J, fb)

    def fingertip_force(
        self, q: np.ndarray, tau: np.ndarray, *, max_condition: float = DEFAULT_MAX_CONDITION,
        point: str = "tip",
    ) -> np.ndarray:
        """Fingertip force produced by joint torques, f = (Jᵀ)† τ (seed Eq. 3).

        The left pseudo-inverse is applied as a least-squares solve of Jᵀ f = τ (an SVD of the
        n×3 matrix Jᵀ, never an explicit pseudo-inverse). With more joints than force
        components, the part of τ outside the range of Jᵀ balances no fingertip force.

        Parameters
        ----------
        q : array_like, shape (n,) or (N, n)
            Joint angles [rad].
        tau : array_like, shape (n,) or (N, n)
            Joint torques [N·m].
        max_condition : float
            Largest allowed condition number of J.
        point : str
            Where the force acts: a contact site (:meth:`fingertip`'s ``point``).

        Returns
        -------
        numpy.ndarray, shape (3,) or (N, 3)
            Force the fingertip exerts on the environment, in the base frame [N].

        Raises
        ------
        SingularityError
            If J is ill-conditioned (e.g. the straight finger, where no joint torque pushes the
            tip along the finger).
        """
        max_condition = positive(max_condition, "max_condition")
        J = self.jacobian(q, point=point)
        if J.ndim == 2:  # one configuration: plain 2-D SVD, no batch bookkeeping
            t = as_vector(tau, self._nq, "tau", "N·m")
            as_batch(t, self._nq, "tau", "N·m", bound=MAX_EFFORT)
            U, s, Vt = np.linalg.svd(J.T, full_matrices=False)
            self._check_condition(s[None], max_condition, single=True)
            return Vt.T @ ((U.T @ t) / s)
        tb, _ = as_batch(tau, self._nq, "tau", "N·m", bound=MAX_EFFORT)
        if tb.shape[0] != J.shape[0]:
            raise InvalidInputError(
                f"tau must have shape ({J.shape[0]}, {self._nq}) to match q, got {tb.shape}"
            )
        U, s, Vt = np.linalg.svd(np.swapaxes(J, 1, 2), full_matrices=False)
        self._check_condition(s, max_condition, single=False)
        return np.einsum("nji,nj->ni", Vt, np.einsum("nji,nj->ni", U, tb) / s)

    def _check_condition(self, s: np.ndarray, max_condition: float, *, single: bool) -> None:
        # a zero singular value is singular whatever max_condition allows (it would be 0/0)
        small = s[:, -1]
        cond = np.full(s.shape[0], np.inf)
        np.divide(s[:, 0], small, out=cond, where=small > 0.0)
        worst = int(np.argmax(cond))
        if cond[worst] > max_condition:
            where = "" if single else f" at row {worst}"
            raise SingularityError(
                f"fingertip_force: the Jacobian of '{self._name}' has condition number "
                f"{cond[worst]:.3g} > max_condition = {max_condition:.3g}{where}; near a "
                "singular posture (e.g. a straight finger) joint torques do not determine "
                "the fingertip force"
            )

    # ------------------------------------------------------------------ limits
    def within_limits(self, q: np.ndarray) -> bool | np.ndarray:
        """Whether ``q`` lies inside the joint limits; a bool or an (N,) bool array."""
        qb, single = as_batch(q, self._nq, "q", "rad")
        ok = np.all((qb >= self._lower) & (qb <= self._upper), axis=1)
        return bool(ok[0]) if single else ok

    def check_limits(self, q: np.ndarray) -> None:
        """Raise :class:`JointLimitError` naming the first joint outside its limits."""
        qb, _ = as_batch(q, self._nq, "q", "rad")
        self._check_limits(qb)

    def clip(self, q: np.ndarray) -> np.ndarray:
        """``q`` clipped into the joint limits [rad]."""
        qb, single = as_batch(q, self._nq, "q", "rad")
        out = np.clip(qb, self._lower, self._upper)
        return out[0] if single else out

    def random_configurations(self, n: int, *, rng: np.random.Generator) -> np.ndarray:
        """``n`` configurations drawn uniformly inside the joint limits, (n, nq) [rad]."""
        n = as_int(n, "n", lo=0)
        if not isinstance(rng, np.random.Generator):
            raise InvalidInputError(f"rng must be a numpy.random.Generator, got {rng!r}")
        return rng.uniform(self._lower, self._upper, size=(n, self._nq))

    # ------------------------------------------------------------------ internals
    def _check_limits(self, qb: np.ndarray) -> None:
        bad = np.argwhere((qb < self._lower) | (qb > self._upper))
        if bad.size:
            row, col = bad[0]
            raise JointLimitError(
                self._joint_names[col], float(qb[row, col]),
                float(self._lower[col]), float(self._upper[col]),
            )

    def _frame_id(self, frame: str) -> int:
        if not isinstance(frame, str) or not self._model.existFrame(frame):
            names = [f.name for f in self._model.frames if f.name.startswith(self._name)]
            raise InvalidInputError(
                f"unknown frame {frame!r} of finger '{self._name}'; expected one of: "
                + ", ".join(names)
            )
        return self._model.getFrameId(frame)

    def _check_model(self) -> None:
        m = self._model
        if m.nq == 0 or m.nq != m.nv or m.nq != m.njoints - 1:
            raise ModelError(
                f"finger '{self._name}' needs a chain of 1-DOF joints, got nq={m.nq}, "
                f"nv={m.nv}, {m.njoints - 1} joints"
            )
        for i in range(1, m.njoints):
            if m.parents[i] != i - 1:
                raise ModelError(f"finger '{self._name}' is not a serial chain at '{m.names[i]}'")
            if self._check_names and not m.names[i].startswith(f"{self._name}_"):
                raise ModelError(
                    f"joint '{m.names[i]}' does not belong to finger '{self._name}' "
                    f"(expected names '{self._name}_*')"
                )
        check_model_limits(m, f"the model of finger '{self._name}'")
        for frame in (f"{self._name}_base", f"{self._name}_distal", f"{self._name}_tip"):
            if not m.existFrame(frame):
                raise ModelError(f"the model of '{self._name}' lacks the frame '{frame}'")
        base = m.frames[m.getFrameId(f"{self._name}_base")]
        if base.parentJoint != 0 or not base.placement.isIdentity(1e-15):
            raise ModelError(
                f"'{self._name}_base' must be the model's root frame (identity in the world); "
                "load the finger's own URDF, not the hand's"
            )

    def _flexion_indices(self) -> np.ndarray | None:
        """Indices of the flexion joints if their axes are parallel in every configuration.

        Flexion joints are those whose axis (at zero) is parallel to the last joint's; the
        others are ab/ad joints, which must all come first.
        """
        axes = self._chain.axes_at_zero
        parallel = np.linalg.norm(np.cross(axes, axes[-1]), axis=1) < 1e-9
        flex = [i for i in range(len(axes)) if parallel[i]]
        abad = [i for i in range(len(axes)) if not parallel[i]]
        if abad and max(abad) > min(flex):
            return None  # an ab/ad joint between flexion joints turns the distal axes
        return np.array(flex)


class _Chain:
    """Vectorised forward kinematics of a serial revolute chain, read from a Pinocchio model.

    Written by hand (Pinocchio evaluates one configuration per call): for N configurations
    it applies each joint's fixed placement and Rodrigues rotation to all N at once. Rotations
    are kept as their three columns, each an (N, 3) array, and a product with a rotation only
    touches its non-zero entries — for coordinate axes five of nine — which is what makes the
    batch fast (stacked 3x3 matmuls are not).
    """

    def __init__(self, rotations, translations, axes, tip_rotation, tip_translation):
        self.R = np.asarray(rotations)  # (n, 3, 3) fixed rotation of joint i in its parent
        self.t = np.asarray(translations)  # (n, 3) fixed translation of joint i in its parent
        self.a = np.asarray(axes)  # (n, 3) joint axis in its own frame
        self.R_tip = np.asarray(tip_rotation)
        self.t_tip = np.asarray(tip_translation)
        # Rodrigues: Rot(a, q) = I + sin q K + (1 - cos q) K², entry by entry.
        self._terms = []
        for a in self.a:
            K = _skew(a)
            K2 = K @ K
            terms = [(k, j, float(k == j), K[k, j], K2[k, j])
                     for k in range(3) for j in range(3)
                     if k == j or K[k, j] != 0.0 or K2[k, j] != 0.0]
            self._terms.append(terms)
        lengths = np.linalg.norm(np.vstack([self.t[1:], self.t_tip]), axis=1)
        self.segment_lengths = lengths[lengths > 0.0]
        # Axes at zero angles in the base frame, to decide which flexion axes are parallel.
        R = np.eye(3)
        world_axes = []
        for Ri, ai in zip(self.R, self.a, strict=True):
            R = R @ Ri
            world_axes.append(R @ ai)
        self.axes_at_zero = np.array(world_axes)

    @classmethod
    def from_model(cls, model: pin.Model, tip: int) -> _Chain:
        data = model.createData()
        pin.forwardKinematics(model, data, pin.neutral(model))
        rotations, translations, axes = [], [], []
        for i in range(1, model.njoints):
            S = np.asarray(data.joints[i].S).reshape(6)
            if np.linalg.norm(S[:3]) > 1e-12 or abs(np.linalg.norm(S[3:]) - 1.0) > 1e-12:
                raise ModelError(f"joint '{model.names[i]}' is not revolute")
            M = model.jointPlacements[i]
            rotations.append(M.rotation.copy())
            translations.append(M.translation.copy())
            axes.append(S[3:].copy())
        frame = model.frames[tip]
        if frame.parentJoint != model.njoints - 1:
            raise ModelError(f"frame '{frame.name}' must hang from the last joint of the chain")
        return cls(rotations, translations, axes, frame.placement.rotation.copy(),
                   frame.placement.translation.copy())

    def _walk(self, q: np.ndarray):
        """Joint positions and axes in the base frame, and the last link's pose."""
        n = q.shape[0]
        cols = [np.zeros((n, 3)) for _ in range(3)]
        for j in range(3):
            cols[j][:, j] = 1.0
        p = np.zeros((n, 3))
        joints = []
        for i, terms in enumerate(self._terms):
            p = p + _apply(cols, self.t[i])
            if not np.array_equal(self.R[i], np.eye(3)):
                cols = [_apply(cols, self.R[i][:, j]) for j in range(3)]
            joints.append((p, _apply(cols, self.a[i])))
            s, c = np.sin(q[:, i])[:, None], np.cos(q[:, i])[:, None]
            new = [None, None, None]
            for k, j, eye, kk, kk2 in terms:
                coeff = eye + kk * s + kk2 * (1.0 - c)
                term = cols[k] * coeff
                new[j] = term if new[j] is None else new[j] + term
            cols = new
        return joints, cols, p

    def positions(self, q: np.ndarray) -> np.ndarray:
        _, cols, p = self._walk(q)
        return p + _apply(cols, self.t_tip)

    def tip_rotations(self, q: np.ndarray) -> np.ndarray:
        _, cols, _ = self._walk(q)
        return np.stack([_apply(cols, self.R_tip[:, j]) for j in range(3)], axis=2)

    def jacobians(self, q: np.ndarray) -> np.ndarray:
        joints, cols, p = self._walk(q)
        tip = p + _apply(cols, self.t_tip)
        return np.stack([np.cross(axis, tip - pj) for pj, axis in joints], axis=2)


def _apply(cols: list[np.ndarray], v: np.ndarray) -> np.ndarray:
    """R @ v for a batch of rotations given by columns, skipping zero entries of v."""
    out = None
    for k in range(3):
        if v[k] != 0.0:
            term = cols[k] * v[k]
            out = term if out is None else out + term
    return np.zeros_like(cols[0]) if out is None else out


def _skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def _joint_axis(model: pin.Model, jid: int) -> np.ndarray:
    """A 1-DOF revolute joint's axis in its own frame (from its motion subspace)."""
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    S = np.asarray(data.joints[jid].S).reshape(6)
    if np.linalg.norm(S[:3]) > 1e-12 or abs(np.linalg.norm(S[3:]) - 1.0) > 1e-12:
        raise ModelError(f"joint '{model.names[jid]}' is not revolute")
    return S[3:].copy()


def _build_model(build, what: str) -> pin.Model:
    try:
        return build()
    except Exception as exc:  # noqa: BLE001 - Pinocchio raises RuntimeError, ValueError, ...
        msg = " ".join(str(exc).split())
        raise ModelError(f"cannot build a Pinocchio model from {what}: {msg}") from exc


def _path(path: object, name: str) -> Path:
    """A filesystem path from a str or os.PathLike (anything else is an InvalidInputError)."""
    if not isinstance(path, (str, os.PathLike)):
        raise InvalidInputError(f"{name} must be a file path, got {path!r}")
    return Path(path)


def _read_text(path: Path) -> str:
    """A text file's contents as UTF-8; unreadable or non-UTF-8 files are InvalidInputError."""
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise InvalidInputError(
            f"{path}: not UTF-8 text (byte {exc.start}: {exc.reason})") from exc
    except OSError as exc:
        raise InvalidInputError(f"cannot read {path}: {exc.strerror or exc}") from exc
