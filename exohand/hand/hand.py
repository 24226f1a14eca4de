"""A hand: index, middle and thumb, each a :class:`~exohand.hand.finger.Finger`, in one hand frame.

Exoskeleton modules join the hand in :mod:`exohand.exo`; this module knows only the human side.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pinocchio as pin

from .. import assets
from .._validate import as_vector, check_name
from ..errors import InvalidInputError, ModelError
from . import urdf
from .anthropometry import DEFAULT_HAND_BREADTH, DEFAULT_HAND_LENGTH, FINGERS, SIDES, hand_geometry
from .finger import Finger
from .sites import point_of

__all__ = ["Hand"]


class Hand:
    """Fingers of one hand, each with its base pose in the hand frame.

    Parameters
    ----------
    fingers : dict of str to Finger
        The fingers by name; each carries its ``T_hand_base``.
    side : str
        ``"right"`` or ``"left"``.
    urdf_text : str, optional
        The whole hand's URDF (exohand's hands).
    collision_model : tuple of (pinocchio.Model, pinocchio.GeometryModel or None), optional
        The robot and its collision shapes, for hands without a URDF (``from_model``).
    """

    def __init__(self, fingers: dict[str, Finger], *, side: str = "right",
                 urdf_text: str | None = None,
                 collision_model: tuple[pin.Model, pin.GeometryModel | None] | None = None):
        if not isinstance(fingers, dict) or not fingers:
            raise ModelError("a Hand needs at least one finger (a dict of name to Finger)")
        for name, finger in fingers.items():
            if not isinstance(finger, Finger):
                raise InvalidInputError(f"fingers[{name!r}] must be a Finger, got {finger!r}")
        self._fingers = dict(fingers)
        self._side = check_name(side, SIDES, "side")
        self._urdf_text = urdf_text
        self._collision = collision_model

    @classmethod
    def default(cls) -> Hand:
        """The default right hand (HL = 0.19 m, HB = 0.085 m) from the shipped URDFs."""
        return cls.from_urdf_dir(assets.urdf_dir())

    @classmethod
    def from_dimensions(
        cls,
        *,
        hand_length: float = DEFAULT_HAND_LENGTH,
        hand_breadth: float = DEFAULT_HAND_BREADTH,
        side: str = "right",
        fingers: tuple[str, ...] | None = None,
    ) -> Hand:
        """A hand scaled from hand length and breadth [m] (Buchholz ratios), right or left.

        ``fingers``: build only these (default: all five). Such a hand has no whole-hand URDF
        (``urdf_text`` None); a model that needs one finger builds in 3 ms instead of 7.
        """
        geos = hand_geometry(hand_length=hand_length, hand_breadth=hand_breadth, side=side)
        if fingers is not None:
            names = [check_name(n, tuple(geos), "finger") for n in fingers]
            if not names:
                raise InvalidInputError("fingers must name at least one finger, or be None")
        text = urdf.hand_urdf(geos)
        hand_model = pin.buildModelFromXML(text)
        built = {
            name: Finger.from_urdf_string(
                urdf.finger_urdf(g), name=name, T_hand_base=_base_pose(hand_model, name))
            for name, g in geos.items() if fingers is None or name in names
        }
        return cls(built, side=side, urdf_text=text if fingers is None else None)

    @classmethod
    def from_model(cls, model: pin.Model, *, fingers: dict[str, dict],
                   side: str = "right", geometry: pin.GeometryModel | None = None) -> Hand:
        """A hand from any Pinocchio model (another robot hand), one finger per entry.

        Parameters
        ----------
        model : pinocchio.Model
            The robot; its world frame is the hand frame.
        fingers : dict of str to dict
            Finger name → the keyword arguments of :meth:`Finger.from_model` (``joints``,
            ``base_frame``, ``tip_frame``, optionally ``pad_frame``, ``palmar_axis`` and
            ``q_ref``).
        side : str
            ``"right"`` or ``"left"``.
        geometry : pinocchio.GeometryModel, optional
            The robot's collision model (e.g. ``pinocchio.buildModelsFromUrdf(path)[1]``), on
            ``model``: the grasp planner checks its links against the object and each other
            (fingers told apart by their joints). Without it the planner checks no link
            collisions for this hand and says so (a ``UserWarning`` on each call).
        """
        if geometry is not None and not isinstance(geometry, pin.GeometryModel):
            raise InvalidInputError(f"geometry must be a pinocchio.GeometryModel (the model's "
                                    f"collision geometry) or None, got {type(geometry).__name__}")
        if geometry is not None:
            for g in geometry.geometryObjects:
                if not 0 <= g.parentJoint < model.njoints:
                    raise InvalidInputError(f"geometry object '{g.name}' hangs from joint "
                                            f"{g.parentJoint}, which model does not have")
        if not isinstance(fingers, dict) or not fingers:
            raise InvalidInputError("fingers must be a dict of finger name to its chain")
        built = {}
        for name, spec in fingers.items():
            if not isinstance(spec, dict):
                raise InvalidInputError(f"fingers[{name!r}] must be a dict of keyword arguments")
            unknown = set(spec) - {"joints", "base_frame", "tip_frame", "pad_frame",
                                   "palmar_axis", "q_ref"}
            if unknown:
                raise InvalidInputError(
                    f"fingers[{name!r}] has unknown keys {sorted(unknown)}; expected joints, "
                    "base_frame, tip_frame, pad_frame, palmar_axis, q_ref")
            built[name] = Finger.from_model(model, name=name, **spec)
        return cls(built, side=side,
                   collision_model=(pin.Model(model), None if geometry is None
                                    else geometry.copy()))

    @classmethod
    def from_urdf_dir(cls, folder: str | Path, *, side: str | None = None) -> Hand:
        """Load ``hand.urdf`` (base poses) and ``<finger>.urdf`` of each finger from a folder."""
        if not isinstance(folder, (str, os.PathLike)):
            raise InvalidInputError(f"folder must be a folder path, got {folder!r}")
        folder = Path(folder)
        hand_file = folder / "hand.urdf"
        if not hand_file.is_file():
            raise ModelError(f"no hand.urdf in {folder}")
        hand_model = pin.buildModelFromUrdf(str(hand_file))
        fingers = {}
        for name in FINGERS:
            if hand_model.existFrame(f"{name}_base"):
                fingers[name] = Finger.from_urdf(
                    folder / f"{name}.urdf", name=name, T_hand_base=_base_pose(hand_model, name))
        if side is None:
            side = "left" if hand_model.name.endswith("left") else "right"
        return cls(fingers, side=side, urdf_text=hand_file.read_text(encoding="utf-8"))

    @property
    def side(self) -> str:
        """``"right"`` or ``"left"``."""
        return self._side

    @property
    def urdf_text(self) -> str | None:
        """The URDF of the whole hand (all fingers in the hand frame), if known."""
        return self._urdf_text

    @property
    def collision_model(self) -> tuple[pin.Model, pin.GeometryModel | None]:
        """The whole hand's Pinocchio model and collision geometry (None: none known).

        Built from :attr:`urdf_text` for exohand's hands (the ``<collision>`` shapes, on first
        use); for ``Hand.from_model`` hands the robot and the ``geometry`` given there.
        Copies: changing them changes nothing here.
        """
        if self._collision is None:
            if self._urdf_text is None:
                return pin.Model(), None
            model = pin.buildModelFromXML(self._urdf_text)
            self._collision = (model, pin.buildGeomFromUrdfString(model, self._urdf_text,
                                                                  pin.COLLISION))
        model, geom = self._collision
        return pin.Model(model), None if geom is None else geom.copy()

    @property
    def finger_names(self) -> tuple[str, ...]:
        """Names of the fingers, in DESIGN.md order."""
        return tuple(self._fingers)

    def finger(self, name: str) -> Finger:
        """The finger called ``name`` (``"index"``, ``"middle"``, ``"thumb"``)."""
        return self._fingers[check_name(name, self._fingers, "finger")]

    def fingertip_in_hand(self, name: str, q: np.ndarray, *,
                          point: str | Mapping[str, str] = "tip") -> np.ndarray:
        """Fingertip (or pad, or side) of finger ``name`` in the hand frame [m], (3,) or (N, 3).

        ``point``: a contact site (:data:`~exohand.hand.sites.POINTS`), or one per finger
        (:func:`point_of`).
        """
        finger = self.finger(name)
        p = finger.fingertip(q, point=point_of(point, name))
        T = finger.T_hand_base
        return p @ T[:3, :3].T + T[:3, 3]

    def fingertips_in_hand(self, q: dict[str, np.ndarray], *,
                           point: str | Mapping[str, str] = "tip") -> dict[str, np.ndarray]:
        """Fingertips (or pads) of several fingers in the hand frame [m], keyed like ``q``."""
        _check_dict(q, "q")
        return {name: self.fingertip_in_hand(name, qi, point=point) for name, qi in q.items()}

    def jacobians(self, q: dict[str, np.ndarray], *,
                  point: str | Mapping[str, str] = "tip") -> dict[str, np.ndarray]:
        """Fingertip (or pad) Jacobians in the hand frame, (3, n) per finger [m/rad].

        ∂p/∂q of each finger's point, expressed in the hand frame (R_hand_base · J_base).
        """
        _check_dict(q, "q")
        out = {}
        for name, qi in q.items():
            finger = self.finger(name)
            out[name] = finger.T_hand_base[:3, :3] @ finger.jacobian(qi,
                                                                     point=point_of(point, name))
        return out

    def stacked_jacobian(self, q: dict[str, np.ndarray], *,
                         point: str | Mapping[str, str] = "tip") -> np.ndarray:
        """The hand Jacobian: per-finger hand-frame Jacobians on a block diagonal.

        Rows are (x, y, z) of each finger of ``q`` in turn, columns its joints in turn:
        shape (3k, Σ n) [m/rad].
        """
        if isinstance(q, dict):  # one configuration per finger here (a batch has no block)
            for name, v in q.items():
                as_vector(v, self.finger(name).nq, f"q[{name!r}]", "rad")
        blocks = self.jacobians(q, point=point)
        rows, cols = 3 * len(blocks), sum(b.shape[1] for b in blocks.values())
        J = np.zeros((rows, cols))
        c = 0
        for r, block in enumerate(blocks.values()):
            J[3 * r:3 * r + 3, c:c + block.shape[1]] = block
            c += block.shape[1]
        return J

    def joint_torques(self, q: dict[str, np.ndarray], forces: dict[str, np.ndarray], *,
                      point: str | Mapping[str, str] = "tip") -> dict[str, np.ndarray]:
        """Joint torques τ = Jᵀ f of each finger for forces given in the hand frame [N·m].

        Parameters
        ----------
        q : dict of str to array_like
            Joint angles of each finger [rad].
        forces : dict of str to array_like, shape (3,)
            Force each fingertip (or pad) exerts on the environment, in the hand frame [N];
            the keys must be those of ``q``.
        point : str or dict of str to str
            A contact site (:data:`~exohand.hand.sites.POINTS`), or one per finger.
        """
        self._same_fingers(q, forces, "forces")
        out = {}
        for name, qi in q.items():
            finger = self.finger(name)
            f_base = finger.T_hand_base[:3, :3].T @ as_vector(forces[name], 3, f"forces[{name!r}]",
                                                              "N")
            out[name] = finger.joint_torques(qi, f_base, point=point_of(point, name))
        return out

    def fingertip_forces(self, q: dict[str, np.ndarray], torques: dict[str, np.ndarray], *,
                         point: str | Mapping[str, str] = "tip") -> dict[str, np.ndarray]:
        """Fingertip forces in the hand frame from joint torques, Eq. 3 per finger [N].

        Raises
        ------
        SingularityError
            If a finger's Jacobian is ill-conditioned (the message names the finger).
        """
        self._same_fingers(q, torques, "torques")
        out = {}
        for name, qi in q.items():
            finger = self.finger(name)
            f_base = finger.fingertip_force(qi, torques[name], point=point_of(point, name))
            out[name] = finger.T_hand_base[:3, :3] @ f_base
        return out

    def _same_fingers(self, q: dict, other: dict, what: str) -> None:
        _check_dict(q, "q")
        _check_dict(other, what)
        for name in q:
            self.finger(name)
        if set(other) != set(q):
            raise InvalidInputError(
                f"{what} must have the fingers of q ({', '.join(q)}), got {', '.join(other)}")

    def neutral(self) -> dict[str, np.ndarray]:
        """Zero joint angles of every finger, keyed by finger name [rad]."""
        return {name: np.zeros(f.nq) for name, f in self._fingers.items()}

    def __repr__(self) -> str:
        return f"Hand(side={self._side!r}, fingers={list(self._fingers)})"


def _base_pose(hand_model: pin.Model, name: str) -> np.ndarray:
    data = hand_model.createData()
    pin.framesForwardKinematics(hand_model, data, pin.neutral(hand_model))
    return data.oMf[hand_model.getFrameId(f"{name}_base")].homogeneous.copy()


def _check_dict(d, what: str) -> None:
    if not isinstance(d, dict):
        kind = "joint angles" if what == "q" else "values"
        raise InvalidInputError(f"{what} must be a dict of finger name to {kind}, got {d!r}")

