"""Grasped objects of any shape, each in its own frame: primitives and watertight meshes.

Every object — :class:`Sphere`, :class:`Cylinder`, :class:`Box`, :class:`Ellipsoid`,
:class:`Capsule` and :class:`Mesh` — has the same interface, in its own frame (SI):

* ``mass`` [kg], ``com`` [m] and ``inertia`` [kg m², about the centre of mass], from exactly
  one of ``mass=`` or ``density=`` (uniform density);
* ``closest(p)`` → (the surface point nearest ``p``, the inward unit normal there) and
  ``signed_distance(p)`` (negative inside) for a point ``p`` in the object frame;
* ``collision_geometry()``: its one coal shape (a primitive; a convex mesh as coal's convex
  polytope, any other mesh as a BVH of its triangles, whose distance has no sign:
  ``collision_signed`` False, the checks then take the side from ``signed_distance``), built
  once and shared by everything that collides with it — the planner's Pinocchio collision
  checks and the IK's placo obstacle (:class:`exohand.hand.hand_ik.HandIK`);
* ``Mesh.convex_pieces()``: the solid as convex pieces for MuJoCo, which collides a mesh by
  its hull (a non-convex mesh: CoACD's decomposition);
* ``surface_mesh()`` → (vertices, faces) for drawing and for MuJoCo;
* ``spec(friction=...)`` → an :class:`exohand.types.ObjectSpec`, the object as plain data for
  a physics plant (MuJoCo's sizes: radii and half lengths); :func:`from_spec` builds the
  object back.

An object never carries a pose in the hand: where it sits is ``T_hand_object``, given to
:func:`~exohand.grasp.plan_grasps` and the force and capacity functions. The shipped set of
everyday objects (dimensions and their sources in :mod:`exohand.models.objects`) is read with
:func:`load`.

Mesh distances are exact for the triangles: coal's distance query on the mesh's BVH gives the
nearest point, and the angle-weighted pseudo-normal of its feature (face, edge or vertex;
Bærentzen & Aanæs 2005) its side, which is exact for a watertight mesh.
"""

from __future__ import annotations

import abc
import functools
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

import numpy as np

from .._validate import as_array, as_float, as_vector, check_name, instance, rigid_transform
from ..errors import InvalidInputError, ModelError
from ..types import ObjectSpec

__all__ = ["DECOMPOSITION", "MAX_DENSITY", "MAX_FACES", "MAX_MASS", "MAX_SIZE", "Box", "Capsule",
           "Cylinder", "Ellipsoid", "GraspObject", "Mesh", "Sphere", "from_spec", "load", "names",
           "pieces_cache_dir", "write_shipped_pieces"]

MAX_SIZE = 10.0  # [m] largest radius, length or edge: a grasped object, not a building
MAX_DENSITY = 1e5  # [kg/m³] above osmium's 22 600 with room to spare
MAX_MASS = 1e4  # [kg]
# Triangles of a mesh: loading and building its BVH take ≈ 5 µs per triangle (200 000: ≈ 1 s);
# a closest-point query ≈ 20 µs, growing only with the BVH's depth.
MAX_FACES = 200_000
_MAX_FILE_BYTES = 100 * 2 ** 20  # a mesh file: 100 MiB
_MAX_POINT = 1e3  # [m] query points of closest(): farther ones are not near the object
_FORMATS = (".obj", ".stl", ".ply")
_MIN_VOLUME = 1e-15  # [m³] (a 0.1 mm cube): below it a mesh "has no volume"


def _positive(v, name: str) -> float:
    x = as_float(v, name, "m", expect="a finite number > 0")
    if not x > 0.0:
        raise InvalidInputError(f"{name} must be a finite number > 0 [m], got {v!r}")
    if x > MAX_SIZE:
        raise InvalidInputError(f"{name} must be at most {MAX_SIZE:g} m, got {v!r}")
    return x


def _point(p) -> np.ndarray:
    if type(p) is np.ndarray and p.dtype == np.float64 and p.shape == (3,):
        # the searches' inner loops (35 k calls a tripod search): plain floats, no numpy
        # reductions; NaN and inf fail the comparison and reach the checks below
        x, y, z = p.tolist()
        if (-_MAX_POINT <= x <= _MAX_POINT and -_MAX_POINT <= y <= _MAX_POINT
                and -_MAX_POINT <= z <= _MAX_POINT):
            return p
    v = as_vector(p, 3, "p", "m")
    if float(np.max(np.abs(v))) > _MAX_POINT:
        raise InvalidInputError(f"p must lie within ±{_MAX_POINT:g} m, got {v.tolist()}")
    return v


def _norm(v: np.ndarray) -> float:
    """‖v‖ of a 1-D float array, bit for bit ``np.linalg.norm``'s own sqrt(v·v).

    Without its wrapper: ≈ 5 µs a call saved in the searches' inner loops. (``ravel("K")``
    as numpy does: a strided view's dot product could sum in another order.)
    """
    v = v.ravel(order="K")
    return math.sqrt(v.dot(v))


def _mass_from(mass, density, volume: float, what: str) -> tuple[float, float]:
    """(mass [kg], density [kg/m³]) from exactly one of them."""
    if not (math.isfinite(volume) and volume > 0.0):  # e.g. a radius of 1e-300 m: 0 m³
        raise InvalidInputError(f"{what} has no volume ({volume!r} m³): its dimensions are "
                                "too small for a grasped object")
    if (mass is None) == (density is None):
        raise InvalidInputError(f"{what}: give exactly one of mass= [kg] or density= [kg/m³], "
                                f"got mass={mass!r}, density={density!r}")
    if mass is not None:
        m = as_float(mass, "mass", "kg", expect="a finite number > 0")
        if not 0.0 < m <= MAX_MASS:
            raise InvalidInputError(f"mass must be in (0, {MAX_MASS:g}] [kg], got {mass!r}")
        rho = m / volume
        if rho > MAX_DENSITY:
            raise InvalidInputError(
                f"{what}: mass {m!r} kg in {volume:.6g} m³ is a density of {rho:.6g} kg/m³; "
                f"at most {MAX_DENSITY:g}")
        return m, rho
    rho = as_float(density, "density", "kg/m³", expect="a finite number > 0")
    if not 0.0 < rho <= MAX_DENSITY:
        raise InvalidInputError(f"density must be in (0, {MAX_DENSITY:g}] [kg/m³], got "
                                f"{density!r}")
    m = rho * volume
    if m > MAX_MASS:
        raise InvalidInputError(f"{what}: density {rho!r} kg/m³ over {volume:.6g} m³ is "
                                f"{m:.6g} kg; at most {MAX_MASS:g}")
    return m, rho


class GraspObject(abc.ABC):
    """What every grasped object provides (the interface of the primitives and meshes)."""

    mass: float
    density: float

    @property
    @abc.abstractmethod
    def volume(self) -> float:
        """[m³]."""

    @property
    def com(self) -> np.ndarray:
        """Centre of mass in the object frame [m] (the origin for the primitives)."""
        return np.zeros(3)

    @property
    @abc.abstractmethod
    def inertia(self) -> np.ndarray:
        """Inertia tensor about the centre of mass, object axes [kg m²]."""

    @abc.abstractmethod
    def closest(self, p) -> tuple[np.ndarray, np.ndarray]:
        """Surface point nearest ``p`` (object frame) [m] and the inward unit normal there."""

    @abc.abstractmethod
    def signed_distance(self, p) -> float:
        """Distance of ``p`` (object frame) from the surface [m]: negative inside."""

    def _closest_signed(self, p) -> tuple[np.ndarray, np.ndarray, float]:
        """(:meth:`closest`'s point and normal, :meth:`signed_distance`) of ``p`` at once.

        The searches' fits ask both of every pad in every iteration; a shape that computes
        them from one query (a sphere's norm, a mesh's nearest triangle) overrides this with
        the very same formulas, so the answers are those of the two calls.
        """
        point, normal = self.closest(p)
        return point, normal, self.signed_distance(p)

    def collision_geometry(self):
        """The object's coal shape (built once: the same object on every call)."""
        return self._collision

    @property
    def collision_signed(self) -> bool:
        """Whether coal's distance to :meth:`collision_geometry` is negative inside.

        True for the primitives and a convex mesh; False for a non-convex mesh, whose shape
        is the BVH of its triangles: a shape wholly inside reads as apart from them, so a
        check that needs the side asks :meth:`signed_distance` of a point of that shape
        (:func:`exohand.grasp.collisions.signed_gap`).
        """
        return True

    @functools.cached_property
    def _collision(self):
        return self._make_collision()

    def surface_mesh(self) -> tuple[np.ndarray, np.ndarray]:
        """A triangulation of the surface: vertices (n, 3) [m] and faces (k, 3), outward."""
        return self._surface

    @functools.cached_property
    def _surface(self):
        v, f = self._make_surface()
        v, f = np.asarray(v, dtype=float), np.asarray(f, dtype=np.int64)
        v.setflags(write=False)
        f.setflags(write=False)
        return v, f

    def urdf_geometry(self) -> str:
        """A URDF ``<geometry>`` element: the primitive, or a small placeholder sphere.

        URDF has no capsule, ellipsoid or in-memory mesh: :class:`~exohand.hand.hand_ik.HandIK`
        replaces the placeholder by :meth:`collision_geometry` once placo has loaded it.
        """
        return '<geometry><sphere radius="0.001"/></geometry>'

    def spec(self, *, friction: float) -> ObjectSpec:
        """The object as plain data for a physics plant (:class:`exohand.types.ObjectSpec`).

        Shape and MuJoCo-style size (radii and half lengths [m]), mass [kg], centre of mass
        [m] and inertia about it [kg m²], object frame; :func:`from_spec` inverts it.

        Parameters
        ----------
        friction : float
            Coulomb friction coefficient μ [-] of the object's surface.
        """
        shape, size, path = self._spec_shape()
        return ObjectSpec(shape, size, path, mass=self.mass, com=self.com, inertia=self.inertia,
                          friction=friction)

    def _spec_shape(self) -> tuple[str, tuple[float, ...], str | None]:
        """(shape, size, mesh_path) of :class:`~exohand.types.ObjectSpec` (each primitive's)."""
        raise ModelError(f"{type(self).__name__} has no ObjectSpec shape: override spec()")

    def in_hand(self, T_hand_object):
        """``surface(p)`` in the hand frame: a callable hand point → (point, inward normal).

        What :meth:`exohand.hand.hand_ik.HandIK.touch` slides the pads over.
        """
        T = rigid_transform(T_hand_object, "T_hand_object")
        R, t = T[:3, :3].copy(), T[:3, 3].copy()

        def surface(p):
            point, normal = self.closest(R.T @ (_point(p) - t))
            return R @ point + t, R @ normal

        return surface

    def _mass_props(self, mass, density) -> None:
        m, rho = _mass_from(mass, density, self.volume, type(self).__name__)
        object.__setattr__(self, "mass", m)
        object.__setattr__(self, "density", rho)


def _frozen_array(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class _Primitive(GraspObject):
    mass: float | None = field(default=None, kw_only=True)
    density: float | None = field(default=None, kw_only=True)

    def __post_init__(self):
        self._check()
        self._mass_props(self.mass, self.density)

    @abc.abstractmethod
    def _check(self) -> None:
        """Refuse dimensions outside their ranges (each primitive its own)."""

    def __eq__(self, other) -> bool:
        return type(other) is type(self) and all(
            getattr(self, f) == getattr(other, f) for f in self.__dataclass_fields__)

    __hash__ = None


@dataclass(frozen=True, eq=False)
class Sphere(_Primitive):
    """A sphere of ``radius`` [m], centred on its frame's origin."""

    radius: float = 0.03

    def _check(self):
        object.__setattr__(self, "radius", _positive(self.radius, "radius"))

    @property
    def volume(self) -> float:
        """[m³]."""
        return 4.0 / 3.0 * math.pi * self.radius ** 3

    def _spec_shape(self):
        return "sphere", (self.radius,), None

    @property
    def inertia(self) -> np.ndarray:
        """2/5 m r² on every axis [kg m²]."""
        return 0.4 * self.mass * self.radius ** 2 * np.eye(3)

    def closest(self, p):
        """Surface point nearest ``p`` (object frame) [m] and the inward normal there."""
        v = _point(p)
        n = _norm(v)
        u = v / n if n > 1e-12 else np.array([1.0, 0.0, 0.0])
        return self.radius * u, -u

    def signed_distance(self, p) -> float:
        """|p| − r [m]."""
        return _norm(_point(p)) - self.radius

    def _closest_signed(self, p):
        v = _point(p)
        n = _norm(v)
        u = v / n if n > 1e-12 else np.array([1.0, 0.0, 0.0])
        return self.radius * u, -u, n - self.radius

    def _make_collision(self):
        import coal

        return coal.Sphere(self.radius)

    def _make_surface(self):
        import trimesh

        m = trimesh.creation.icosphere(subdivisions=3, radius=self.radius)
        return m.vertices, m.faces

    def urdf_geometry(self) -> str:
        """The URDF ``<geometry>`` element."""
        return f'<geometry><sphere radius="{self.radius!r}"/></geometry>'


@dataclass(frozen=True, eq=False)
class Cylinder(_Primitive):
    """A cylinder of ``radius`` and ``length`` [m] along its frame's z, centred on the origin."""

    radius: float = 0.02
    length: float = 0.08

    def _check(self):
        object.__setattr__(self, "radius", _positive(self.radius, "radius"))
        object.__setattr__(self, "length", _positive(self.length, "length"))

    @property
    def volume(self) -> float:
        """[m³]."""
        return math.pi * self.radius ** 2 * self.length

    def _spec_shape(self):
        return "cylinder", (self.radius, 0.5 * self.length), None  # MuJoCo: half length

    @property
    def inertia(self) -> np.ndarray:
        """Inertia m (3r² + L²)/12 about x and y, m r²/2 about z [kg m²]."""
        side = self.mass * (3.0 * self.radius ** 2 + self.length ** 2) / 12.0
        return np.diag([side, side, 0.5 * self.mass * self.radius ** 2])

    def closest(self, p):
        """Surface point nearest ``p`` (object frame) [m] and the inward normal there."""
        v = _point(p)
        rho, h = math.hypot(v[0], v[1]), 0.5 * self.length
        radial = v[:2] / rho if rho > 1e-12 else np.array([1.0, 0.0])
        side = np.array([*(self.radius * radial), min(max(v[2], -h), h)])
        cap = np.array([*(min(rho, self.radius) * radial), math.copysign(h, v[2])])
        if _norm(side - v) <= _norm(cap - v):
            return side, -np.array([radial[0], radial[1], 0.0])
        return cap, np.array([0.0, 0.0, -math.copysign(1.0, v[2])])

    def signed_distance(self, p) -> float:
        """The exact distance to the finite cylinder [m], negative inside."""
        v = _point(p)
        d = np.array([math.hypot(v[0], v[1]) - self.radius, abs(v[2]) - 0.5 * self.length])
        return float(min(max(d[0], d[1]), 0.0) + _norm(np.maximum(d, 0.0)))

    def _make_collision(self):
        import coal

        return coal.Cylinder(self.radius, self.length)

    def _make_surface(self):
        import trimesh

        m = trimesh.creation.cylinder(radius=self.radius, height=self.length, sections=48)
        return m.vertices, m.faces

    def urdf_geometry(self) -> str:
        """The URDF ``<geometry>`` element (URDF cylinders run along z too)."""
        return (f'<geometry><cylinder radius="{self.radius!r}" length="{self.length!r}"/>'
                '</geometry>')


@dataclass(frozen=True, eq=False)
class Box(_Primitive):
    """A box with edge lengths ``size`` (x, y, z) [m], centred on its frame's origin."""

    size: tuple[float, float, float] = (0.05, 0.05, 0.05)

    def _check(self):
        s = as_vector(self.size, 3, "size", "m")
        if np.any(s <= 0.0) or np.any(s > MAX_SIZE):
            raise InvalidInputError(f"size must be 3 lengths in (0, {MAX_SIZE:g}] [m], got "
                                    f"{s.tolist()}")
        object.__setattr__(self, "size", tuple(float(v) for v in s))

    @property
    def volume(self) -> float:
        """[m³]."""
        return float(np.prod(self.size))

    def _spec_shape(self):
        return "box", tuple(0.5 * v for v in self.size), None  # MuJoCo: half edges

    @property
    def inertia(self) -> np.ndarray:
        """Inertia m (b² + c²)/12 about x, and so on [kg m²]."""
        a, b, c = (s ** 2 for s in self.size)
        return self.mass / 12.0 * np.diag([b + c, a + c, a + b])

    def closest(self, p):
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

    def signed_distance(self, p) -> float:
        """The exact distance to the box [m], negative inside."""
        q = np.abs(_point(p)) - 0.5 * np.asarray(self.size)
        return float(_norm(np.maximum(q, 0.0)) + min(float(np.max(q)), 0.0))

    def _make_collision(self):
        import coal

        return coal.Box(*self.size)

    def _make_surface(self):
        import trimesh

        m = trimesh.creation.box(extents=self.size)
        return m.vertices, m.faces

    def urdf_geometry(self) -> str:
        """The URDF ``<geometry>`` element."""
        x, y, z = self.size
        return f'<geometry><box size="{x!r} {y!r} {z!r}"/></geometry>'


@dataclass(frozen=True, eq=False)
class Ellipsoid(_Primitive):
    """An ellipsoid of semi-axes ``radii`` (a, b, c) [m] along its frame's x, y, z."""

    radii: tuple[float, float, float] = (0.02, 0.02, 0.03)

    def _check(self):
        r = as_vector(self.radii, 3, "radii", "m")
        if np.any(r <= 0.0) or np.any(r > MAX_SIZE):
            raise InvalidInputError(f"radii must be 3 lengths in (0, {MAX_SIZE:g}] [m], got "
                                    f"{r.tolist()}")
        object.__setattr__(self, "radii", tuple(float(v) for v in r))

    @property
    def volume(self) -> float:
        """4/3 π a b c [m³]."""
        return 4.0 / 3.0 * math.pi * float(np.prod(self.radii))

    def _spec_shape(self):
        return "ellipsoid", self.radii, None

    @property
    def inertia(self) -> np.ndarray:
        """Inertia m (b² + c²)/5 about x, and so on [kg m²]."""
        a, b, c = (r ** 2 for r in self.radii)
        return self.mass / 5.0 * np.diag([b + c, a + c, a + b])

    def closest(self, p):
        """Surface point nearest ``p`` [m] and the inward normal (−∇ of Σ(x/a)², normalised)."""
        v = _point(p)
        x = _ellipsoid_closest(np.asarray(self.radii), v)
        g = x / np.asarray(self.radii) ** 2
        return x, -g / _norm(g)

    def signed_distance(self, p) -> float:
        """The exact distance to the ellipsoid surface [m], negative inside."""
        v = _point(p)
        x = _ellipsoid_closest(np.asarray(self.radii), v)
        d = _norm(v - x)
        return -d if float(np.sum((v / np.asarray(self.radii)) ** 2)) < 1.0 else d

    def _make_collision(self):
        import coal

        return coal.Ellipsoid(*self.radii)

    def _make_surface(self):
        import trimesh

        m = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
        return m.vertices * np.asarray(self.radii), m.faces


@dataclass(frozen=True, eq=False)
class Capsule(_Primitive):
    """A capsule: a cylinder of ``radius`` and ``length`` [m] along z capped by hemispheres.

    ``length`` is the cylinder's (between the hemispheres' centres, as coal and MuJoCo take
    it): the capsule is ``length + 2 radius`` long overall, centred on the origin.
    """

    radius: float = 0.01
    length: float = 0.05

    def _check(self):
        object.__setattr__(self, "radius", _positive(self.radius, "radius"))
        object.__setattr__(self, "length", _positive(self.length, "length"))

    @property
    def volume(self) -> float:
        """π r² L + 4/3 π r³ [m³]."""
        return math.pi * self.radius ** 2 * self.length + 4.0 / 3.0 * math.pi * self.radius ** 3

    def _spec_shape(self):
        return "capsule", (self.radius, 0.5 * self.length), None  # of the cylindrical part

    @property
    def inertia(self) -> np.ndarray:
        """The cylinder's and the two hemispheres' (parallel axes) [kg m²]."""
        r, L = self.radius, self.length
        m_cyl = self.density * math.pi * r ** 2 * L
        m_caps = self.density * 4.0 / 3.0 * math.pi * r ** 3
        side = (m_cyl * (3.0 * r ** 2 + L ** 2) / 12.0
                + m_caps * (0.4 * r ** 2 + L ** 2 / 4.0 + 3.0 * L * r / 8.0))
        axial = 0.5 * m_cyl * r ** 2 + 0.4 * m_caps * r ** 2
        return np.diag([side, side, axial])

    def closest(self, p):
        """Surface point nearest ``p`` [m] and the inward normal (towards the axis)."""
        v = _point(p)
        c = np.array([0.0, 0.0, min(max(v[2], -0.5 * self.length), 0.5 * self.length)])
        d = v - c
        n = _norm(d)
        u = d / n if n > 1e-12 else np.array([1.0, 0.0, 0.0])
        return c + self.radius * u, -u

    def signed_distance(self, p) -> float:
        """Distance from the axis segment minus the radius [m]."""
        v = _point(p)
        c = np.array([0.0, 0.0, min(max(v[2], -0.5 * self.length), 0.5 * self.length)])
        return _norm(v - c) - self.radius

    def _make_collision(self):
        import coal

        return coal.Capsule(self.radius, self.length)

    def _make_surface(self):
        import trimesh

        m = trimesh.creation.capsule(height=self.length, radius=self.radius, count=[32, 16])
        hull = m.convex_hull  # trimesh's capsule repeats its poles: the hull is watertight
        return hull.vertices, hull.faces


class Mesh(GraspObject):
    """A closed triangle mesh (watertight, consistently wound, with volume) in its own frame.

    Parameters
    ----------
    vertices : array_like, shape (n, 3)
        [m], object frame.
    faces : array_like, shape (k, 3)
        Vertex indices of each triangle; outward winding (an inside-out mesh is turned).
    mass, density : float
        Exactly one: the mass [kg] or the uniform density [kg/m³].
    name : str, optional
        What to call it (a file's stem by default).

    Raises
    ------
    InvalidInputError
        A mesh that is not watertight, is wound inconsistently, has no volume, or has more
        than :data:`MAX_FACES` triangles; neither or both of mass and density.
    """

    def __init__(self, vertices, faces, *, mass: float | None = None,
                 density: float | None = None, name: str | None = None):
        import trimesh

        try:  # real numbers only: a string, complex or object array is refused, not cast
            v = np.array(as_array(vertices, "vertices", "m"), dtype=float)
        except InvalidInputError as exc:
            raise InvalidInputError(f"vertices must be a finite (n >= 4, 3) array [m]: "
                                    f"{exc}") from exc
        if v.ndim != 2 or v.shape[1] != 3 or v.shape[0] < 4:
            raise InvalidInputError(f"vertices must be a finite (n >= 4, 3) array [m], got "
                                    f"shape {v.shape}")
        if float(np.max(np.abs(v))) > MAX_SIZE:
            raise InvalidInputError(f"vertices must lie within ±{MAX_SIZE:g} m of the object "
                                    "frame")
        try:
            f = np.asarray(faces)
        except (TypeError, ValueError) as exc:
            raise InvalidInputError("faces must be a (k, 3) array of vertex indices") from exc
        if f.ndim != 2 or f.shape[1] != 3 or f.dtype.kind not in "iu":
            raise InvalidInputError(f"faces must be a (k, 3) integer array, got shape "
                                    f"{f.shape}, dtype {f.dtype}")
        if f.shape[0] > MAX_FACES:
            raise InvalidInputError(
                f"a mesh may have at most {MAX_FACES} faces (≈ 1 s to load at the bound; "
                f"closest-point queries slow down with them), got {f.shape[0]}: decimate it")
        if f.size and (f.min() < 0 or f.max() >= v.shape[0]):
            raise InvalidInputError("faces index vertices that do not exist")
        label = name or "mesh"
        self.name = label
        m = trimesh.Trimesh(v, f, process=True, validate=False)
        # triangles that repeat a vertex (after the merge) and repeated triangles (common in
        # STL exports) bound nothing: dropped, so that they are not counted as holes. A sliver
        # of three distinct vertices stays: it can close a T-junction
        fv = m.faces
        keep = ((fv[:, 0] != fv[:, 1]) & (fv[:, 1] != fv[:, 2]) & (fv[:, 0] != fv[:, 2])
                & m.unique_faces())
        if not keep.all():
            m.update_faces(keep)
            m.remove_unreferenced_vertices()
        if not m.is_watertight:
            open_edges = int(np.sum(np.bincount(m.edges_unique_inverse) != 2))
            raise InvalidInputError(
                f"{label} is not watertight: {open_edges} of its edges are not shared by "
                "exactly two faces (a grasped object must be a closed surface: close its "
                "holes)")
        if not m.is_winding_consistent:
            raise InvalidInputError(f"{label}: its faces are wound inconsistently (some "
                                    "normals point in, some out): fix the mesh")
        with np.errstate(invalid="ignore", divide="ignore"):  # a flat mesh's 0/0
            volume = float(m.volume)
        if not math.isfinite(volume) or abs(volume) <= _MIN_VOLUME:
            raise InvalidInputError(f"{label} has no volume ({volume:.3g} m³): a grasped "
                                    "object must enclose a solid")
        if volume < 0.0:  # closed but inside out: turn it
            m.invert()
        self._mesh = m
        self.vertices = _frozen_array(m.vertices)
        self.faces = np.array(m.faces, dtype=np.int64)
        self.faces.setflags(write=False)
        self._volume = float(m.volume)
        self._mass_props(mass, density)
        props = m.mass_properties  # at density 1: scale by ours
        self._com = _frozen_array(props.center_mass)
        self._inertia = _frozen_array(np.asarray(props.inertia) * self.density)
        self._bvh = _bvh(self.vertices, self.faces)
        self._prox = _Proximity(m, self._bvh)

    def __reduce__(self):
        # rebuilt from its (already processed) triangles: the trimesh, coal and proximity
        # caches do not pickle, and a process pool sends objects to its workers
        return (_mesh, (np.array(self.vertices), np.array(self.faces), self.mass, self.name),
                {"source": self.source, "_source_is_object": self._source_is_object})

    @classmethod
    def from_file(cls, path, *, scale: float = 1.0, mass: float | None = None,
                  density: float | None = None, pose=None) -> Mesh:
        """Load an OBJ, STL or PLY file with trimesh.

        Parameters
        ----------
        path : str or Path
            The file.
        scale : float
            Multiplies the file's coordinates (e.g. 1e-3 for a file in mm).
        mass, density : float
            Exactly one.
        pose : ndarray, shape (4, 4), optional
            The file-to-object transform (applied after ``scale``): the object frame's
            vertices are ``R (scale · v_file) + t``.
        """
        import trimesh

        if not isinstance(path, (str, os.PathLike)):
            raise InvalidInputError(f"path must be a file path, got {path!r}")
        p = Path(path)
        if p.suffix.lower() not in _FORMATS:
            raise InvalidInputError(f"{p}: mesh files must be one of {', '.join(_FORMATS)}, got "
                                    f"{p.suffix!r}")
        if not p.is_file():
            raise InvalidInputError(f"{p}: no such file")
        if p.stat().st_size > _MAX_FILE_BYTES:
            raise InvalidInputError(f"{p}: {p.stat().st_size} bytes; at most "
                                    f"{_MAX_FILE_BYTES} (about {MAX_FACES} faces)")
        s = as_float(scale, "scale", expect="a finite number > 0")
        if not 1e-6 <= s <= 1e3:
            raise InvalidInputError(f"scale must be in [1e-06, 1000], got {scale!r}")
        T = np.eye(4) if pose is None else rigid_transform(pose, "pose")
        try:
            loaded = trimesh.load(str(p), force="mesh", process=False)
        except Exception as exc:  # noqa: BLE001 - any parser error is a bad file
            raise InvalidInputError(f"{p}: not a readable mesh ({type(exc).__name__}: "
                                    f"{exc})") from exc
        if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
            raise InvalidInputError(f"{p}: holds no triangles")
        v = np.asarray(loaded.vertices, dtype=float) * s @ T[:3, :3].T + T[:3, 3]
        out = cls(v, np.asarray(loaded.faces), mass=mass, density=density, name=p.stem)
        out.source = str(p)
        # The file holds the object frame's vertices in metres only without scale or pose.
        out._source_is_object = s == 1.0 and np.array_equal(T, np.eye(4))
        return out

    source: str | None = None
    _source_is_object = False

    def spec(self, *, friction: float, mesh_path: str | os.PathLike | None = None
             ) -> ObjectSpec:
        """The mesh as plain data for a physics plant (:class:`exohand.types.ObjectSpec`).

        The spec's ``mesh_path`` must hold the object frame's vertices in metres: the file the
        mesh was read from when it was read without ``scale`` or ``pose``; otherwise give
        ``mesh_path``, and the mesh is written there (OBJ, STL or PLY by its suffix; OBJ keeps
        the vertices to 1e-17 m, STL and PLY round them to float32, ≈ 1e-8 relative).

        Parameters
        ----------
        friction : float
            Coulomb friction coefficient μ [-].
        mesh_path : str or Path, optional
            Where to write the object-frame mesh.

        Raises
        ------
        InvalidInputError
            If there is no such file and no ``mesh_path`` is given, or its suffix is not one
            of ``.obj``, ``.stl``, ``.ply``.
        """
        if mesh_path is None:
            if self.source is None or not self._source_is_object:
                why = ("was built from arrays" if self.source is None else
                       f"was read from {self.source} with a scale or pose")
                raise InvalidInputError(
                    f"{self.name} {why}: no file holds its object-frame vertices; pass "
                    "mesh_path= to write one")
            path = self.source
        else:
            if not isinstance(mesh_path, (str, os.PathLike)):
                raise InvalidInputError(f"mesh_path must be a file path, got {mesh_path!r}")
            path = str(mesh_path)
            if Path(path).suffix.lower() not in _FORMATS:
                raise InvalidInputError(f"{path}: mesh files must be one of "
                                        f"{', '.join(_FORMATS)}")
            # OBJ's default 8 decimals would move the vertices by up to 5e-9 m: write 17.
            self._mesh.export(path, **({"digits": 17} if path.lower().endswith(".obj") else {}))
        return ObjectSpec("mesh", (), path, mass=self.mass, com=self.com, inertia=self.inertia,
                          friction=friction)

    def __repr__(self) -> str:
        return (f"Mesh(name={self.name!r}, faces={len(self.faces)}, mass={self.mass:.6g} kg, "
                f"volume={self._volume:.6g} m³)")

    @property
    def volume(self) -> float:
        """[m³]."""
        return self._volume

    @property
    def com(self) -> np.ndarray:
        """Centre of mass (of the enclosed solid, uniform density) [m]."""
        return self._com

    @property
    def inertia(self) -> np.ndarray:
        """About the centre of mass, object axes [kg m²]."""
        return self._inertia

    def closest(self, p):
        """Surface point nearest ``p`` [m] and the inward normal there.

        Off the surface the normal is the distance's direction (p towards the point outside,
        the point towards p inside: smooth over edges and corners); on it, the nearest
        feature's pseudo-normal.
        """
        v = _point(p)
        q, d, sign, pseudo = self._prox.query(v)
        if d > 1e-9:
            return q, -sign * (v - q) / d
        return q, -pseudo

    def signed_distance(self, p) -> float:
        """Distance from the surface [m], negative inside (exact for a watertight mesh)."""
        _, d, sign, _ = self._prox.query(_point(p))
        return sign * d

    def _closest_signed(self, p):  # one query (≈ 20 µs) for both
        v = _point(p)
        q, d, sign, pseudo = self._prox.query(v)
        return q, (-sign * (v - q) / d if d > 1e-9 else -pseudo), sign * d

    @property
    def convex(self) -> bool:
        """Whether the mesh is convex (trimesh's test): it then collides as a polytope."""
        return bool(self._mesh.is_convex)

    @property
    def collision_signed(self) -> bool:
        """Whether coal's distance to the collision shape has a sign: a convex mesh's does."""
        return self.convex

    def convex_pieces(self) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
        """The solid as convex pieces, for a physics engine that collides convex shapes only.

        MuJoCo collides a mesh geom by its convex hull, which fills a mug's cavity and its
        handle's hole; the physics check (:mod:`exohand.grasp.physics`) collides these pieces
        instead, one mesh geom each. A convex mesh is its own one piece. A non-convex one is
        decomposed by CoACD (Wei et al. 2022, ``coacd``; :data:`DECOMPOSITION`): each piece
        the convex hull of a part of the surface, their union covering the solid and
        exceeding it only where a piece's hull bridges a concave stretch — for the shipped
        mug 48 pieces, at most 1.13 mm outside the mesh (99 % of their surface within
        0.55 mm; ``tests/test_grasp_objects.py`` bounds it). The planner and the IK do not use
        them: they collide the triangles themselves (exact, the sign from
        :meth:`signed_distance`).

        The decomposition takes seconds (the mug: 4.5–8 s with CoACD's threads on two cores,
        8.4 s on one); it is computed once per mesh and kept in
        memory and on disk (:func:`pieces_cache_dir`, 120 kB for the mug), keyed by the
        mesh's triangles, the settings and CoACD's version. The object set's meshes ship
        their pieces (:func:`write_shipped_pieces`), so ``load("mug")`` never waits for it.

        Returns
        -------
        tuple of (ndarray (n, 3), ndarray (k, 3))
            Each piece's vertices [m, object frame] and outward faces.
        """
        return self._pieces

    @functools.cached_property
    def _pieces(self):
        if self.convex:
            return ((self.vertices, self.faces),)
        return _decompose(self.vertices, self.faces)

    def _make_collision(self):
        # A convex mesh (the shipped egg) collides as coal's convex polytope of its own
        # vertices: GJK/EPA give a signed distance — the BVH's triangle soup has no inside, so
        # a link wholly inside it reads as a small positive gap — and a query is ≈ 6 µs
        # against the BVH's 50-70 µs (a capsule against the egg at 200 poses; where apart the
        # two agree to 4e-11 m). A non-convex mesh (the mug) collides as the BVH of its
        # triangles, exact where apart; its inside unsigned, which the checks correct
        # (collisions.signed_gap: the side of a link's point from signed_distance).
        if not self.convex:
            return self._bvh
        hull = _bvh(self.vertices, self.faces)
        hull.buildConvexHull(True, "Qt")  # qhull, triangulated; with vertex neighbours
        return hull.convex

    def _make_surface(self):
        return self.vertices, self.faces


# CoACD's settings for Mesh.convex_pieces, fixed on the mug's geometry before any physics
# check on a decomposed mesh (how far the pieces' union reaches outside the mesh, sampled on
# their surfaces): concavity 0.02 (CoACD's default 0.05: 24 pieces, 3.0 mm outside; 0.02: 48,
# 1.13 mm; 0.01: 165, 0.66 mm, 12 s); its tree search and the sampling resolution of its
# concavity measure lowered for time (CoACD's defaults at 0.02: 41 pieces, 1.20 mm, 9.5 s;
# these: 48, 1.13 mm, 6.2 s); a manifold mesh is not remeshed first ("auto"); seed 0, so that
# every run gets the same pieces (measured: bit-identical, on one thread or two).
DECOMPOSITION = MappingProxyType({"threshold": 0.02, "mcts_iterations": 50, "resolution": 1000,
                                  "preprocess_mode": "auto", "seed": 0})
_PIECES_FORMAT = 1  # the pieces files' layout (a change invalidates every cached file)


def pieces_cache_dir() -> Path:
    """Where convex decompositions are kept: ``$EXOHAND_CACHE_DIR`` or ``~/.cache/exohand``."""
    root = os.environ.get("EXOHAND_CACHE_DIR")
    return Path(root) if root else Path.home() / ".cache" / "exohand"


def _pieces_file(vertices, faces) -> str:
    """A mesh's pieces file name: the hash of its triangles, the settings and CoACD's version."""
    import hashlib
    from importlib.metadata import version

    V, F = np.ascontiguousarray(vertices, dtype=float), np.ascontiguousarray(faces, np.int64)
    head = repr((_PIECES_FORMAT, V.shape, F.shape, sorted(DECOMPOSITION.items()),
                 version("coacd"))).encode()
    return f"{hashlib.sha256(head + V.tobytes() + F.tobytes()).hexdigest()}.npz"


def _read_pieces(path: Path) -> list | None:
    """The pieces in ``path``, or None if there is no such file or it is not a good one."""
    try:
        if not path.is_file():
            return None
        with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as z:  # (closed on error)
            pieces = [(np.array(z[f"v{i}"]), np.array(z[f"f{i}"]))
                      for i in range(int(z["count"]))]
    except Exception:  # noqa: BLE001 - a damaged or foreign file (zip, npy, ...): decompose again
        return None
    for v, f in pieces:
        if not (v.ndim == 2 and v.shape[1] == 3 and len(v) >= 4 and v.dtype == np.float64
                and np.isfinite(v).all() and f.ndim == 2 and f.shape[1] == 3 and len(f) >= 4
                and f.dtype.kind == "i" and f.min() >= 0 and f.max() < len(v)):
            return None
    return pieces or None


def _write_pieces(path: Path, pieces) -> None:
    """Write ``pieces`` to ``path`` by way of a temporary file there (then renamed)."""
    import tempfile

    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".pieces-", suffix=".npz")
    try:
        with os.fdopen(fd, "wb") as out:
            np.savez(out, count=len(pieces), **{f"v{i}": v for i, (v, _) in enumerate(pieces)},
                     **{f"f{i}": f for i, (_, f) in enumerate(pieces)})
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _coacd(vertices, faces) -> list:
    """CoACD's convex pieces of a closed mesh (computed now)."""
    import coacd

    coacd.set_log_level("error")
    V, F = np.ascontiguousarray(vertices, dtype=float), np.ascontiguousarray(faces, np.int64)
    pieces = [(np.asarray(v, dtype=float), np.asarray(f, dtype=np.int64))
              for v, f in coacd.run_coacd(coacd.Mesh(V, F), **DECOMPOSITION)]
    if not pieces:
        raise ModelError("CoACD returned no convex pieces for this mesh")
    return pieces


def _decompose(vertices, faces) -> tuple:
    """CoACD's convex pieces of a closed mesh: shipped, cached, or computed (then cached).

    The object set's non-convex meshes ship theirs (``exohand/models/objects/pieces``,
    written by :func:`write_shipped_pieces`); any other mesh's are computed once and kept in
    :func:`pieces_cache_dir` (a damaged file there is computed again and replaced).
    """
    from ..models.objects import FOLDER

    name = _pieces_file(vertices, faces)
    pieces = _read_pieces(FOLDER / "pieces" / name)
    if pieces is None:
        pieces = _read_pieces(pieces_cache_dir() / "pieces" / name)
    if pieces is None:
        pieces = _coacd(vertices, faces)
        try:  # a cache that cannot be written costs time only
            _write_pieces(pieces_cache_dir() / "pieces" / name, pieces)
        except OSError:
            pass
    out = []
    for v, f in pieces:
        v, f = np.array(v, dtype=float), np.array(f, dtype=np.int64)
        v.setflags(write=False)
        f.setflags(write=False)
        out.append((v, f))
    return tuple(out)


def write_shipped_pieces(out_dir: str | os.PathLike | None = None) -> list[Path]:
    """Decompose the object set's non-convex meshes with CoACD; write and return the files.

    Into ``out_dir`` (default: the object set's ``pieces`` folder), each named by its mesh's
    hash (:meth:`Mesh.convex_pieces` finds it there); CoACD runs anew (no cache is read), and
    files of that folder that name no shipped mesh any more are removed. Run ``python -c
    "from exohand.grasp.objects import write_shipped_pieces; write_shipped_pieces()"`` after
    changing a mesh, :data:`DECOMPOSITION` or CoACD's version (a regeneration test checks).
    """
    from ..models.objects import FOLDER, OBJECTS

    if out_dir is not None and not isinstance(out_dir, (str, os.PathLike)):
        raise InvalidInputError(f"out_dir must be a folder path, got {out_dir!r}")
    out = Path(FOLDER / "pieces" if out_dir is None else out_dir).resolve()
    files = []
    for name, spec in OBJECTS.items():
        if "mesh" not in spec:
            continue
        mesh = load(name)
        if mesh.convex:
            continue
        path = out / _pieces_file(mesh.vertices, mesh.faces)
        _write_pieces(path, _coacd(mesh.vertices, mesh.faces))
        files.append(path)
    for stale in out.glob("*.npz"):
        if stale not in files:
            stale.unlink()
    return files


def _bvh(vertices, faces):
    """A triangle mesh as coal's BVH (the object frame)."""
    import coal

    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(len(faces), len(vertices))
    bvh.addVertices(np.array(vertices))
    bvh.addTriangles(np.array(faces))
    bvh.endModel()
    return bvh


def _mesh(vertices, faces, mass, name) -> Mesh:
    return Mesh(vertices, faces, mass=mass, name=name)


class _Proximity:
    """Nearest points on a closed triangle mesh (coal's BVH), and the sign from pseudo-normals.

    coal's distance between the mesh's BVH (a triangle soup: no inside) and a point gives the
    unsigned distance, the nearest point and its triangle, for points outside and inside
    alike (≈ 20 µs); the nearest feature of that triangle (face, edge or vertex: barycentric
    coordinates within 1e-9) names the pseudo-normal whose side gives the sign.
    """

    def __init__(self, m, bvh):
        import coal

        V, F = np.asarray(m.vertices), np.asarray(m.faces)
        self.A = V[F[:, 0]]
        AB, AC = V[F[:, 1]] - self.A, V[F[:, 2]] - self.A
        self.AB, self.AC = AB, AC
        self.d00 = np.einsum("ij,ij->i", AB, AB)
        self.d01 = np.einsum("ij,ij->i", AB, AC)
        self.d11 = np.einsum("ij,ij->i", AC, AC)
        self.denom = self.d00 * self.d11 - self.d01 ** 2
        N = np.asarray(m.face_normals)
        self.face_normal = N
        # Angle-weighted vertex normals and edge normals (the two faces' sum).
        vn = np.zeros_like(V)
        angles = np.asarray(m.face_angles)
        np.add.at(vn, F.ravel(), (N[:, None, :] * angles[:, :, None]).reshape(-1, 3))
        self.vertex_normal = vn / np.linalg.norm(vn, axis=1, keepdims=True)
        edges = np.asarray(m.faces_unique_edges)  # per face: edges (0-1, 1-2, 2-0)
        en = np.zeros((len(m.edges_unique), 3))
        np.add.at(en, edges.ravel(), np.repeat(N, 3, axis=0))
        self.edge_normal = en / np.linalg.norm(en, axis=1, keepdims=True)
        self.faces, self.face_edges = F, edges
        self._coal = coal
        # Both shapes kept alive here: ComputeDistance holds raw pointers to them.
        self._bvh, self._point = bvh, coal.Sphere(0.0)
        self._distance = coal.ComputeDistance(self._bvh, self._point)
        self._request, self._result = coal.DistanceRequest(), coal.DistanceResult()
        self._identity = coal.Transform3s()

    def query(self, p: np.ndarray):
        """(nearest point, distance, sign (+1 outside, −1 inside), outward pseudo-normal)."""
        T = self._coal.Transform3s()
        T.setTranslation(p)
        self._result.clear()
        d = float(self._distance(self._identity, T, self._request, self._result))
        q = np.array(self._result.getNearestPoint1())
        k = int(self._result.b1)
        r = q - self.A[k]
        d20, d21 = float(r @ self.AB[k]), float(r @ self.AC[k])
        v = (self.d11[k] * d20 - self.d01[k] * d21) / self.denom[k]
        w = (self.d00[k] * d21 - self.d01[k] * d20) / self.denom[k]
        zero = [abs(1.0 - v - w) < 1e-9, abs(v) < 1e-9, abs(w) < 1e-9]  # u, v, w ≈ 0
        if sum(zero) >= 2:  # a vertex: the one whose coordinate is 1
            corner = 0 if not zero[0] else (1 if not zero[1] else 2)
            pseudo = self.vertex_normal[self.faces[k, corner]]
        elif zero[0]:  # u = 0: edge BC
            pseudo = self.edge_normal[self.face_edges[k, 1]]
        elif zero[1]:  # v = 0: edge CA
            pseudo = self.edge_normal[self.face_edges[k, 2]]
        elif zero[2]:  # w = 0: edge AB
            pseudo = self.edge_normal[self.face_edges[k, 0]]
        else:
            pseudo = self.face_normal[k]
        s = float((p - q) @ pseudo)
        return q, d, (-1.0 if s < 0.0 else 1.0), pseudo


_CENTRE = 1e-6  # a point this near the centre (a fraction of each semi-axis) is the centre


def _ellipsoid_closest(e: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Nearest point of the ellipsoid Σ (x_i/e_i)² = 1 to y (Eberly's root bracketing).

    By symmetry in the first octant with the axes sorted (e0 ≥ e1 ≥ e2); the root of
    Σ (r_i z_i / (s + r_i))² = 1 in s (r_i = (e_i/e2)², z_i = y_i/e_i) is bracketed and
    bisected to the float's last bit (at most 2100 halvings). A point within :data:`_CENTRE`
    of every semi-axis of the centre takes the shortest axis's end (the bracket collapses in
    floats there: inf and NaN points before); it is within |y| (≤ 1e-6 of a semi-axis) of the
    exact nearest point.
    """
    if float(np.max(np.abs(y) / e)) < _CENTRE:
        # At the centre (to round-off) the root's bracket collapses (s + r_i → 0 in floats,
        # an inf or NaN point): the nearest surface point is the shortest axis's end, within
        # |y| of the exact one
        k = int(np.argmin(e))
        out = np.zeros(3)
        out[k] = e[k] if y[k] >= 0.0 else -e[k]
        return out
    order = np.argsort(-e)
    es, ys = e[order], np.abs(y[order])
    x = _ellipsoid_sorted(es, ys)
    out = np.empty(3)
    out[order] = x
    return np.copysign(out, np.where(y == 0.0, 1.0, y))


def _root(r: np.ndarray, z: np.ndarray, g: float) -> float:
    """The root s > −1 of Σ (r_i z_i / (s + r_i))² = 1 (r_last = 1), by bisection."""
    n = r * z
    s0 = z[-1] - 1.0
    s1 = 0.0 if g < 0.0 else float(np.linalg.norm(n)) - 1.0
    s = s0
    for _ in range(2100):  # every halving gains a bit: 2100 exhaust any double's range
        s = 0.5 * (s0 + s1)
        if s == s0 or s == s1:
            break
        g = float(np.sum((n / (s + r)) ** 2)) - 1.0
        if g > 0.0:
            s0 = s
        elif g < 0.0:
            s1 = s
        else:
            break
    return s


def _ellipse_sorted(e: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The 2-D case (e0 ≥ e1, y ≥ 0)."""
    if y[1] > 0.0:
        if y[0] > 0.0:
            z = y / e
            g = float(np.sum(z ** 2)) - 1.0
            if g == 0.0:
                return y.copy()
            r = np.array([(e[0] / e[1]) ** 2, 1.0])
            s = _root(r, z, g)
            return r * y / (s + r)
        return np.array([0.0, e[1]])
    numer, denom = e[0] * y[0], e[0] ** 2 - e[1] ** 2
    if numer < denom:
        xde = numer / denom
        return np.array([e[0] * xde, e[1] * math.sqrt(max(1.0 - xde ** 2, 0.0))])
    return np.array([e[0], 0.0])


def _ellipsoid_sorted(e: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The 3-D case (e0 ≥ e1 ≥ e2, y ≥ 0)."""
    if y[2] > 0.0:
        if y[1] > 0.0:
            if y[0] > 0.0:
                z = y / e
                g = float(np.sum(z ** 2)) - 1.0
                if g == 0.0:
                    return y.copy()
                r = np.array([(e[0] / e[2]) ** 2, (e[1] / e[2]) ** 2, 1.0])
                s = _root(r, z, g)
                return r * y / (s + r)
            x12 = _ellipse_sorted(e[1:], y[1:])
            return np.array([0.0, x12[0], x12[1]])
        if y[0] > 0.0:
            x02 = _ellipse_sorted(e[[0, 2]], y[[0, 2]])
            return np.array([x02[0], 0.0, x02[1]])
        return np.array([0.0, 0.0, e[2]])
    denom = e[:2] ** 2 - e[2] ** 2
    numer = e[:2] * y[:2]
    if numer[0] < denom[0] and numer[1] < denom[1]:
        xde = numer / denom
        discr = 1.0 - float(np.sum(xde ** 2))
        if discr > 0.0:
            return np.array([e[0] * xde[0], e[1] * xde[1], e[2] * math.sqrt(discr)])
    x01 = _ellipse_sorted(e[:2], y[:2])
    return np.array([x01[0], x01[1], 0.0])


# ---------------------------------------------------------------------- the shipped set
_SHAPES = {"sphere": Sphere, "cylinder": Cylinder, "box": Box, "ellipsoid": Ellipsoid,
           "capsule": Capsule}


def from_spec(spec: ObjectSpec) -> GraspObject:
    """The grasp object an :class:`~exohand.types.ObjectSpec` describes (inverse of ``spec``).

    A primitive from the spec's size (MuJoCo's half lengths doubled back) or the mesh read
    from ``mesh_path``, with the spec's mass at uniform density.

    Raises
    ------
    InvalidInputError
        If the spec's centre of mass or inertia is not that uniform-density shape's (a grasp
        object has uniform density: it cannot carry them), or the mesh file is unreadable.
    """
    instance(spec, ObjectSpec, "spec", "an exohand.types.ObjectSpec")
    size, m = spec.size, spec.mass
    if spec.shape == "sphere":
        obj = Sphere(radius=size[0], mass=m)
    elif spec.shape == "cylinder":
        obj = Cylinder(radius=size[0], length=2.0 * size[1], mass=m)
    elif spec.shape == "capsule":
        obj = Capsule(radius=size[0], length=2.0 * size[1], mass=m)
    elif spec.shape == "box":
        obj = Box(size=tuple(2.0 * v for v in size), mass=m)
    elif spec.shape == "ellipsoid":
        obj = Ellipsoid(radii=size, mass=m)
    else:
        obj = Mesh.from_file(spec.mesh_path, mass=m)
    # Rounding only (a re-read mesh file): far below any physical difference. STL and PLY
    # keep float32 vertices (≈ 6e-8 of a coordinate), so the centre of mass is compared to
    # 1e-6 of the largest coordinate (0.1 µm for a mesh 10 cm from its frame's origin).
    scale = float(np.max(np.abs(obj.inertia)))
    extent = float(np.max(np.abs(obj.surface_mesh()[0]))) if spec.shape == "mesh" else float(
        np.max(size))
    if (not np.allclose(obj.com, spec.com, rtol=0.0, atol=max(1e-9, 1e-6 * extent))
            or not np.allclose(obj.inertia, spec.inertia, rtol=0.0, atol=1e-6 * scale)):
        raise InvalidInputError(
            f"the spec's com {spec.com.tolist()} m and inertia {spec.inertia.tolist()} kg m² "
            f"are not those of a uniform {spec.shape} of its size and mass ({obj.com.tolist()} "
            f"m, {obj.inertia.tolist()} kg m²): a grasp object has uniform density")
    return obj


def names() -> tuple[str, ...]:
    """Names of the shipped everyday objects (:mod:`exohand.models.objects`)."""
    from ..models.objects import OBJECTS

    return tuple(OBJECTS)


def load(name: str, *, mass: float | None = None) -> GraspObject:
    """One of the shipped everyday objects, by name (e.g. ``"mug"``, ``"tennis_ball"``).

    Parameters
    ----------
    name : str
        One of :func:`names`.
    mass : float, optional
        Override the object's documented mass [kg].
    """
    from ..models.objects import OBJECTS, mesh_path

    check_name(name, tuple(OBJECTS), "object")
    spec = OBJECTS[name]
    m = spec["mass_kg"] if mass is None else mass
    if "mesh" in spec:
        return Mesh.from_file(mesh_path(name), mass=m)
    kwargs = {k.removesuffix("_m"): (tuple(v) if isinstance(v, list | tuple) else v)
              for k, v in spec["dimensions"].items()}
    return _SHAPES[spec["shape"]](**kwargs, mass=m)
