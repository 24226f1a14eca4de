"""Object primitives for grasp planning: sphere, cylinder, box, each with a pose in the hand frame.

Each gives the surface point nearest a given point and the inward normal there (how the
planner slides the finger pads onto any convex primitive), its collision geometry for
Pinocchio's collision checks (hpp-fcl shapes), and its volume and mass at a density.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from .._validate import as_float, as_vector
from ..errors import InvalidInputError

__all__ = ["MAX_DENSITY", "MAX_SIZE", "Box", "Cylinder", "Sphere"]

MAX_SIZE = 10.0  # [m] largest radius, length or edge: a grasped object, not a building
MAX_DENSITY = 1e5  # [kg/m³] above osmium's 22 600 with room to spare
_MAX_POINT = 1e3  # [m] query points of closest(): farther ones are not near the object
_MAX_OFFSET = 1e3  # [m] the pose's translation


def _pose(T) -> np.ndarray:
    T = np.eye(4) if T is None else T
    try:
        T = np.asarray(T, dtype=float)
    except (TypeError, ValueError, OverflowError):
        T = np.full(1, np.nan)
    if (T.shape != (4, 4) or not np.isfinite(T).all() or np.max(np.abs(T)) > _MAX_OFFSET
            or not np.allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-9)
            or np.linalg.det(T[:3, :3]) < 0 or not np.allclose(T[3], [0, 0, 0, 1])
            or np.max(np.abs(T[:3, 3])) > _MAX_OFFSET):
        raise InvalidInputError("pose must be a finite 4x4 rigid transform (T_hand_object), "
                                f"its translation within ±{_MAX_OFFSET:g} m")
    T = T.copy()
    T.setflags(write=False)
    return T


def _positive(v, name: str) -> float:
    if (isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating))
            or not math.isfinite(v) or v <= 0):
        raise InvalidInputError(f"{name} must be a finite number > 0 [m], got {v!r}")
    if v > MAX_SIZE:
        raise InvalidInputError(f"{name} must be at most {MAX_SIZE:g} m, got {v!r}")
    return float(v)


def _point(p) -> np.ndarray:
    v = as_vector(p, 3, "p", "m")
    if float(np.max(np.abs(v))) > _MAX_POINT:
        raise InvalidInputError(f"p must lie within ±{_MAX_POINT:g} m, got {v.tolist()}")
    return v


@dataclass(frozen=True)
class _Primitive:
    pose: np.ndarray = field(default=None, kw_only=True, repr=False)

    def __post_init__(self):
        object.__setattr__(self, "pose", _pose(self.pose))

    def placed(self, pose) -> _Primitive:
        """The same object at another pose in the hand frame."""
        return replace(self, pose=pose)

    def mass(self, density: float = 500.0) -> float:
        """Mass at ``density`` [kg/m³] (default 500: light wood) [kg].

        Raises
        ------
        InvalidInputError
            A density that is not a finite number in (0, :data:`MAX_DENSITY`].
        """
        rho = as_float(density, "density", "kg/m³")
        if not 0.0 < rho <= MAX_DENSITY:
            raise InvalidInputError(
                f"density must be in (0, {MAX_DENSITY:g}] [kg/m³], got {rho!r}")
        return rho * self.volume

    def surface_in_hand(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`closest` for a point in the hand frame, answered in the hand frame."""
        R, t = self.pose[:3, :3], self.pose[:3, 3]
        point, normal = self.closest(R.T @ (_point(p) - t))
        return R @ point + t, R @ normal


@dataclass(frozen=True)
class Sphere(_Primitive):
    """A sphere of ``radius`` [m], centred on its frame's origin."""

    radius: float = 0.03

    def __post_init__(self):
        super().__post_init__()
        _positive(self.radius, "radius")

    @property
    def volume(self) -> float:
        """[m³]."""
        return 4.0 / 3.0 * math.pi * self.radius ** 3

    def closest(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Surface point nearest ``p`` (object frame) [m] and the inward normal there."""
        v = _point(p)
        n = float(np.linalg.norm(v))
        u = v / n if n > 1e-12 else np.array([1.0, 0.0, 0.0])
        return self.radius * u, -u

    def collision_geometry(self):
        """The hpp-fcl shape."""
        import hppfcl

        return hppfcl.Sphere(self.radius)

    def urdf_geometry(self) -> str:
        """The URDF ``<geometry>`` element."""
        return f'<geometry><sphere radius="{self.radius!r}"/></geometry>'


@dataclass(frozen=True)
class Cylinder(_Primitive):
    """A cylinder of ``radius`` and ``length`` [m] along its frame's z, centred on the origin."""

    radius: float = 0.02
    length: float = 0.08

    def __post_init__(self):
        super().__post_init__()
        _positive(self.radius, "radius")
        _positive(self.length, "length")

    @property
    def volume(self) -> float:
        """[m³]."""
        return math.pi * self.radius ** 2 * self.length

    def closest(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Surface point nearest ``p`` (object frame) [m] and the inward normal there."""
        v = _point(p)
        rho, h = math.hypot(v[0], v[1]), 0.5 * self.length
        radial = v[:2] / rho if rho > 1e-12 else np.array([1.0, 0.0])
        side = np.array([*(self.radius * radial), min(max(v[2], -h), h)])
        cap = np.array([*(min(rho, self.radius) * radial), math.copysign(h, v[2])])
        if np.linalg.norm(side - v) <= np.linalg.norm(cap - v):
            return side, -np.array([radial[0], radial[1], 0.0])
        return cap, np.array([0.0, 0.0, -math.copysign(1.0, v[2])])

    def collision_geometry(self):
        """The hpp-fcl shape."""
        import hppfcl

        return hppfcl.Cylinder(self.radius, self.length)

    def urdf_geometry(self) -> str:
        """The URDF ``<geometry>`` element (URDF cylinders run along z too)."""
        return (f'<geometry><cylinder radius="{self.radius!r}" length="{self.length!r}"/>'
                '</geometry>')


@dataclass(frozen=True)
class Box(_Primitive):
    """A box with edge lengths ``size`` (x, y, z) [m], centred on its frame's origin."""

    size: tuple[float, float, float] = (0.05, 0.05, 0.05)

    def __post_init__(self):
        super().__post_init__()
        s = as_vector(self.size, 3, "size", "m")
        if np.any(s <= 0.0) or np.any(s > MAX_SIZE):
            raise InvalidInputError(f"size must be 3 lengths in (0, {MAX_SIZE:g}] [m], got "
                                    f"{s.tolist()}")
        object.__setattr__(self, "size", tuple(float(v) for v in s))

    @property
    def volume(self) -> float:
        """[m³]."""
        return float(np.prod(self.size))

    def closest(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Surface point nearest ``p`` (object frame) [m] and the inward normal of its face."""
        v = _point(p)
        half = 0.5 * np.asarray(self.size)
        point = np.clip(v, -half, half)
        # The face to land on: the one the point is farthest outside of (or nearest, inside).
        axis = int(np.argmax(np.abs(v) - half))
        point[axis] = math.copysign(half[axis], v[axis] if v[axis] != 0.0 else 1.0)
        normal = np.zeros(3)
        normal[axis] = -math.copysign(1.0, point[axis])
        return point, normal

    def collision_geometry(self):
        """The hpp-fcl shape."""
        import hppfcl

        return hppfcl.Box(*self.size)

    def urdf_geometry(self) -> str:
        """The URDF ``<geometry>`` element."""
        x, y, z = self.size
        return f'<geometry><box size="{x!r} {y!r} {z!r}"/></geometry>'
