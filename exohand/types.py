"""Import-free data types that the models and the plants both use.

The plant stands in for hardware and imports no model code, and the controllers never import
a plant; what passes between them is plain data defined here: a sensor reading
(:class:`Measurement`) and an object to put in a physics plant (:class:`ObjectSpec`, made by
:meth:`exohand.grasp.GraspObject.spec`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from ._validate import as_array, as_vector, check_name, nonnegative, positive
from .errors import InvalidInputError

__all__ = ["SHAPES", "Measurement", "ObjectSpec"]

# MuJoCo's geom sizes, by shape: radii and half lengths [m] (the mesh's are in its file).
SHAPES = {
    "sphere": ("radius",),
    "cylinder": ("radius", "half_length"),
    "capsule": ("radius", "half_length"),
    "box": ("half_x", "half_y", "half_z"),
    "ellipsoid": ("radius_x", "radius_y", "radius_z"),
    "mesh": (),
}


class Measurement(NamedTuple):
    """Sensor readings after one step (with the truth, for scoring only).

    Attributes
    ----------
    motor : ndarray, shape (2,)
        Motor encoders at the gearbox output [rad].
    exo, finger : ndarray, shape (2,)
        Exo and finger (MCP, PIP) joint sensors [rad].
    force : ndarray, shape (2,)
        Force sensor, x and y [N] (zero without contact).
    tip : ndarray, shape (2,)
        Motion capture of the pen tip, x and y [m]: in the finger base frame as far as the
        motion-capture plane lines up with the flexion plane (the plants' may not).
    true_motor, true_exo, true_finger : ndarray, shape (2,)
        The plant's angles [rad].
    true_tip : ndarray, shape (2,)
        The plant's pen tip, x and y in the finger base frame [m].
    true_force : ndarray, shape (2,)
        The force the pen tip exerts on the sensor [N].
    """

    motor: np.ndarray
    exo: np.ndarray
    finger: np.ndarray
    force: np.ndarray
    tip: np.ndarray
    true_motor: np.ndarray
    true_exo: np.ndarray
    true_finger: np.ndarray
    true_tip: np.ndarray
    true_force: np.ndarray


@dataclass(frozen=True, eq=False)
class ObjectSpec:
    """An object for a physics plant, as plain data (no grasp or model code needed to read it).

    In the object's own frame (SI); the shape is centred on the frame's origin, its axis (a
    cylinder's or capsule's) along z, as :mod:`exohand.grasp.objects` and MuJoCo take them.

    Attributes
    ----------
    shape : str
        ``"sphere"``, ``"cylinder"``, ``"capsule"``, ``"box"``, ``"ellipsoid"`` or ``"mesh"``.
    size : tuple of float
        MuJoCo's geom ``size`` convention — radii and *half* lengths [m]: sphere ``(r,)``;
        cylinder ``(r, half_length)`` (the cylinder is ``2 half_length`` long); capsule
        ``(r, half_length)`` of its cylindrical part (``2 (half_length + r)`` overall); box
        ``(half_x, half_y, half_z)`` (half its edge lengths); ellipsoid ``(rx, ry, rz)``; mesh
        ``()`` (its vertices are in ``mesh_path``). See :data:`SHAPES`.
    mesh_path : str or None
        The mesh file (OBJ, STL or PLY; vertices in the object frame [m]) for ``"mesh"``;
        ``None`` for the primitives.
    mass : float
        [kg], > 0.
    com : ndarray, shape (3,)
        Centre of mass in the object frame [m].
    inertia : ndarray, shape (3, 3)
        Inertia tensor about the centre of mass, object axes [kg m²]: symmetric, positive
        definite, its principal moments obeying the triangle inequality.
    friction : float
        Coulomb friction coefficient μ [-], >= 0.

    Raises
    ------
    InvalidInputError
        On construction, for any field outside the above (the message names it).
    """

    shape: str
    size: tuple[float, ...]
    mesh_path: str | None = None
    mass: float = field(kw_only=True)
    com: np.ndarray = field(kw_only=True)
    inertia: np.ndarray = field(kw_only=True)
    friction: float = field(kw_only=True)

    def __post_init__(self):
        shape = check_name(self.shape, SHAPES, "shape")
        names = SHAPES[shape]
        if isinstance(self.size, (str, bytes)):
            raise InvalidInputError(f"size must be a tuple of {len(names)} lengths [m], got "
                                    f"{self.size!r}")
        size = as_array(self.size, "size", "m")
        if size.shape != (len(names),):
            raise InvalidInputError(
                f"size of a {shape} must be ({', '.join(names)}) [m]"
                + (" (the mesh's size is its file's)" if not names else "")
                + f", got {size.size} values")
        for label, v in zip(names, size, strict=True):
            positive(v, f"size ({label})", "m")
        if shape == "mesh":
            if not isinstance(self.mesh_path, str) or not self.mesh_path:
                raise InvalidInputError(f"a mesh needs mesh_path (a file path), got "
                                        f"{self.mesh_path!r}")
        elif self.mesh_path is not None:
            raise InvalidInputError(f"mesh_path is for shape 'mesh' only, got "
                                    f"mesh_path={self.mesh_path!r} for a {shape}")
        mass = positive(self.mass, "mass", "kg")
        com = as_vector(self.com, 3, "com", "m").copy()
        inertia = np.array(as_array(self.inertia, "inertia", "kg m²"), dtype=float)
        if inertia.shape != (3, 3):
            raise InvalidInputError(f"inertia must have shape (3, 3) [kg m²], got shape "
                                    f"{inertia.shape}")
        scale = float(np.max(np.abs(inertia)))
        if not np.allclose(inertia, inertia.T, rtol=0.0, atol=1e-12 * scale):
            raise InvalidInputError(f"inertia must be symmetric [kg m²], got {inertia.tolist()}")
        inertia = 0.5 * (inertia + inertia.T)
        moments = np.linalg.eigvalsh(inertia)
        # Principal moments of a real body: positive, and each at most the sum of the other
        # two (MuJoCo refuses others); the slack is rounding in the eigenvalues.
        if not moments[0] > 0.0 or moments[2] > moments[0] + moments[1] + 1e-12 * scale:
            raise InvalidInputError(
                "inertia must be a rigid body's: principal moments > 0 with each at most the "
                f"sum of the other two, got {moments.tolist()} kg m²")
        friction = nonnegative(self.friction, "friction")
        com.setflags(write=False)
        inertia.setflags(write=False)
        for name, value in (("shape", shape), ("size", tuple(float(v) for v in size)),
                            ("mass", mass), ("com", com), ("inertia", inertia),
                            ("friction", friction)):
            object.__setattr__(self, name, value)

    def __eq__(self, other) -> bool:
        return (type(other) is ObjectSpec and self.shape == other.shape
                and self.size == other.size and self.mesh_path == other.mesh_path
                and self.mass == other.mass and self.friction == other.friction
                and np.array_equal(self.com, other.com)
                and np.array_equal(self.inertia, other.inertia))

    __hash__ = None  # holds arrays
