"""Grasp tasks as data (``tasks/*.toml`` with ``kind = "grasp"``): load, plan, evaluate, save.

A grasp task names the fingers of the grasp, the object (one of the shipped everyday objects,
a primitive, or a mesh file; its mass and friction), its pose in the hand frame
(``T_hand_object``), optionally a box of object positions to search, the planner's settings,
and a set of hand orientations (gravity in the hand frame [m/s²]). Running it
(:func:`exohand.tasks.grasp.run_grasp_task`) plans grasps at every searched object pose
(:func:`~exohand.grasp.plan_grasps`, ranked under the first orientation), then evaluates the
best ``keep`` plans in **every** orientation: the contact forces that hold the object there
under each disturbance (:func:`~exohand.grasp.distribute_forces`, with the finger and exo
links' weight in that orientation) and the grasp's capacity (:func:`~exohand.grasp.capacity`).
The format is in ``tasks/README.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InvalidInputError
from .forces import DEFAULT_BUDGET

__all__ = ["CONTACT_MODELS", "EXO_MODES", "MAX_ORIENTATIONS", "MAX_POSES", "SHAPES", "GraspTask",
           "Orientation", "parse_grasp_task"]

EXO_MODES = ("full", "built", "none")
SHAPES = ("sphere", "cylinder", "box", "ellipsoid", "capsule")
CONTACT_MODELS = ("point", "soft")
# Sizes that set a run's cost, checked when the file is loaded (issue 19): poses × samples
# warm starts (the planner's MAX_SAMPLES in all), the best ``keep`` plans each evaluated in
# every orientation (the forces under 7 disturbances and a capacity, ≈ 15 conic programs).
MAX_POSES = 100
MAX_KEEP = 100
MAX_ORIENTATIONS = 16


@dataclass(frozen=True)
class Orientation:
    """A hand orientation: a name and gravity in the hand frame [m/s²]."""

    name: str
    gravity: tuple[float, float, float]


@dataclass(frozen=True)
class GraspTask:
    """A grasp to plan and evaluate (SI; positions in the hand frame).

    Attributes
    ----------
    name, description : str
        Identification.
    fingers : tuple of str
        Fingers of the grasp (two or more).
    exo : str
        ``"full"`` or ``"built"`` (the hand wears the exoskeleton in that mode), ``"none"``.
    obj : GraspObject
        The object, in its own frame (its mass, centre of mass and shape).
    T_hand_object : ndarray, shape (4, 4)
        Its nominal pose in the hand frame.
    mass : float
        Object mass [kg] (``obj.mass``).
    mu : float
        Friction coefficient of every contact.
    contact_model : str
        ``"point"`` or ``"soft"``.
    torsion : float
        Soft-finger torsional friction length [m].
    search_half_extent : ndarray, shape (3,)
        Half-sizes of the box of object positions searched around the nominal one [m].
    search_poses : int
        Object poses tried: the nominal one, then seeded samples in the box.
    samples, seed, keep : int
        Planner warm starts per pose, its seed, and how many best plans are evaluated.
    cone : float
        Largest pad-to-normal angle [rad].
    human_budget : float or DEFAULT_BUDGET
        Human torque budget at joints no motor drives [N·m] (absent from the file: the
        default, 0 with an exo and :data:`~exohand.grasp.forces.HUMAN_BUDGET` without).
    orientations : tuple of Orientation
        The hand orientations; the first ranks the plans.
    source : str
        The file it came from.
    """

    name: str
    description: str
    fingers: tuple[str, ...]
    exo: str
    obj: Any
    T_hand_object: np.ndarray
    mass: float
    mu: float
    contact_model: str
    torsion: float
    search_half_extent: np.ndarray
    search_poses: int
    samples: int
    seed: int
    keep: int
    cone: float
    human_budget: Any
    orientations: tuple[Orientation, ...]
    source: str = ""

    def object_poses(self) -> list[np.ndarray]:
        """The object poses searched (hand frame): nominal first, then seeded in the box."""
        T0 = self.T_hand_object
        poses = [np.array(T0)]
        rng = np.random.default_rng(self.seed)
        for _ in range(self.search_poses - 1):
            T = np.array(T0)
            T[:3, 3] += self.search_half_extent * rng.uniform(-1.0, 1.0, 3)
            poses.append(T)
        return poses


# ---------------------------------------------------------------------- parsing
_TOP = {"name": "str", "description": "str", "kind": "str", "fingers": "fingers",
        "exo": "exo", "object": None, "pose": None, "search": None, "planner": None,
        "orientation": None}
_OBJECT = {"name": "str", "shape": "shape", "mesh": "str", "scale": "positive",
           "radius_m": "positive", "length_m": "positive", "size_m": "lengths",
           "radii_m": "lengths", "mass_kg": "positive", "density_kgpm3": "positive",
           "friction_coefficient": "nonnegative", "contact_model": "contact_model",
           "torsion_m": "nonnegative"}
_SHAPE_KEYS = {"sphere": ("radius_m",), "cylinder": ("radius_m", "length_m"),
               "box": ("size_m",), "ellipsoid": ("radii_m",),
               "capsule": ("radius_m", "length_m")}
_POSE = {"position_m": "vector", "rotation_deg": "vector"}
_SEARCH = {"half_extent_m": "lengths0", "poses": "count1"}
# Ranges (the file's units) checked after the kinds: the grasp code's own bounds.
_RANGES = {"object.radius_m": (0.0, 10.0), "object.length_m": (0.0, 10.0),
           "object.size_m": (0.0, 10.0), "object.radii_m": (0.0, 10.0),
           "object.scale": (1e-6, 1e3), "pose.position_m": (-1.0, 1.0),
           "pose.rotation_deg": (-360.0, 360.0), "object.mass_kg": (0.0, 1e4),
           "object.density_kgpm3": (0.0, 1e5),
           "object.friction_coefficient": (0.0, 10.0), "object.torsion_m": (0.0, 1.0),
           "search.half_extent_m": (0.0, 1.0), "search.poses": (1, MAX_POSES),
           "planner.samples": (1, 2000), "planner.keep": (1, MAX_KEEP),
           "planner.human_budget_Nm": (0.0, 1e6)}
_PLANNER = {"samples": "count1", "seed": "seed", "keep": "count1", "cone_deg": "angle",
            "human_budget_Nm": "nonnegative"}
_ORIENTATION = {"name": "str", "gravity_mps2": "gravity"}
_EXPECTED = {
    "str": "a string", "fingers": "a list of two or more distinct finger names",
    "exo": "one of: " + ", ".join(EXO_MODES), "shape": "one of: " + ", ".join(SHAPES),
    "positive": "a number > 0", "nonnegative": "a number >= 0",
    "lengths": "a list of 3 numbers > 0", "lengths0": "a list of 3 numbers >= 0",
    "vector": "a list of 3 numbers",
    "gravity": "gravity in the hand frame, a list of 3 numbers [m/s²] with |g| in [1, 30] "
               "(9.81 on Earth)",
    "contact_model": "one of: " + ", ".join(CONTACT_MODELS), "count1": "an integer >= 1",
    "seed": "an integer >= 0", "angle": "a number in (0, 90]",
}


def parse_grasp_task(data: dict, source: str, finger_names: tuple[str, ...]) -> GraspTask:
    """Check a grasp task's TOML table and build the :class:`GraspTask`.

    Raises
    ------
    InvalidInputError
        Unknown, missing or badly formed key; the message names the file, the key and the
        expected form.
    """
    top = _table(data, _TOP, "", source,
                 required=("name", "fingers", "object", "pose", "orientation"))
    fingers = tuple(top["fingers"])
    for f in fingers:
        if f not in finger_names:
            raise InvalidInputError(f"{source}: key 'fingers' names an unknown finger {f!r}; "
                                    f"expected some of: {', '.join(finger_names)}")
    obj = _table(data["object"], _OBJECT, "object", source,
                 required=("friction_coefficient",))
    grasped = _object(obj, source)
    pose = _table(data["pose"], _POSE, "pose", source, required=("position_m",))
    T = np.eye(4)
    T[:3, :3] = _rotation(np.radians(pose.get("rotation_deg", [0.0, 0.0, 0.0])))
    T[:3, 3] = pose["position_m"]
    search = _table(data.get("search", {}), _SEARCH, "search", source)
    planner = _table(data.get("planner", {}), _PLANNER, "planner", source)
    poses, samples = search.get("poses", 1), planner.get("samples", 24)
    if poses * samples > 2000:
        raise InvalidInputError(
            f"{source}: search.poses × planner.samples = {poses * samples} warm starts; at "
            "most 2000 (≈ 0.5 s each: ≈ 17 min at the bound)")
    entries = data["orientation"]
    if not isinstance(entries, list) or not entries:
        raise InvalidInputError(f"{source}: [[orientation]] must be one or more tables with "
                                "'name' and 'gravity_mps2' (gravity in the hand frame [m/s²])")
    if len(entries) > MAX_ORIENTATIONS:
        raise InvalidInputError(f"{source}: at most {MAX_ORIENTATIONS} [[orientation]] tables "
                                f"(each one evaluates every kept plan), got {len(entries)}")
    orientations = []
    for k, entry in enumerate(entries):
        o = _table(entry, _ORIENTATION, f"orientation[{k}]", source,
                   required=("name", "gravity_mps2"))
        orientations.append(Orientation(o["name"], tuple(o["gravity_mps2"])))
    if len({o.name for o in orientations}) != len(orientations):
        raise InvalidInputError(f"{source}: orientation names must be distinct")
    T.setflags(write=False)
    return GraspTask(
        name=top["name"], description=top.get("description", ""), fingers=fingers,
        exo=top.get("exo", "full"), obj=grasped, T_hand_object=T, mass=grasped.mass,
        mu=obj["friction_coefficient"], contact_model=obj.get("contact_model", "point"),
        torsion=obj.get("torsion_m", 0.0),
        search_half_extent=np.asarray(search.get("half_extent_m", [0.0, 0.0, 0.0])),
        search_poses=search.get("poses", 1), samples=planner.get("samples", 24),
        seed=planner.get("seed", 0), keep=planner.get("keep", 3),
        cone=math.radians(planner.get("cone_deg", 35.0)),
        human_budget=planner.get("human_budget_Nm", DEFAULT_BUDGET),
        orientations=tuple(orientations), source=source)


def _object(obj: dict, source: str):
    """The grasped object of an [object] table: a shipped one, a primitive or a mesh file."""
    from .objects import Box, Capsule, Cylinder, Ellipsoid, Mesh, Sphere, load, names

    kinds = [k for k in ("name", "shape", "mesh") if k in obj]
    if len(kinds) != 1:
        raise InvalidInputError(
            f"{source}: [object] needs exactly one of 'name' (a shipped object: "
            f"{', '.join(names())}), 'shape' ({', '.join(SHAPES)}) or 'mesh' (a file), got "
            f"{', '.join(kinds) or 'none'}")
    kind = kinds[0]
    dims = {"radius_m", "length_m", "size_m", "radii_m"}
    given = dims & set(obj)
    mass, density = obj.get("mass_kg"), obj.get("density_kgpm3")
    if kind != "shape" and given:
        raise InvalidInputError(f"{source}: 'object.{sorted(given)[0]}' applies to a 'shape' "
                                "only")
    if "scale" in obj and kind != "mesh":
        raise InvalidInputError(f"{source}: 'object.scale' applies to a 'mesh' only")
    if kind == "name":
        if density is not None:
            raise InvalidInputError(f"{source}: a shipped object has its own mass: give "
                                    "'object.mass_kg' to override it, not a density")
        if obj["name"] not in names():
            raise InvalidInputError(f"{source}: key 'object.name' must be one of: "
                                    f"{', '.join(names())}, got {obj['name']!r}")
        return load(obj["name"], mass=mass)
    if (mass is None) == (density is None):
        raise InvalidInputError(f"{source}: [object] needs exactly one of 'mass_kg' or "
                                "'density_kgpm3'")
    if kind == "mesh":
        path = Path(obj["mesh"])
        if not path.is_absolute():  # relative to the task file
            path = Path(source).resolve().parent / path
        try:
            return Mesh.from_file(path, scale=obj.get("scale", 1.0), mass=mass,
                                  density=density)
        except InvalidInputError as exc:
            raise InvalidInputError(f"{source}: object.mesh: {exc}") from exc
    shape = obj["shape"]
    for key in _SHAPE_KEYS[shape]:
        if key not in obj:
            raise InvalidInputError(f"{source}: a {shape} needs 'object.{key}'")
    for key in dims - set(_SHAPE_KEYS[shape]):
        if key in obj:
            raise InvalidInputError(f"{source}: 'object.{key}' does not apply to a {shape}")
    kw = {"mass": mass, "density": density}
    try:
        return {"sphere": lambda: Sphere(radius=obj["radius_m"], **kw),
                "cylinder": lambda: Cylinder(radius=obj["radius_m"], length=obj["length_m"],
                                             **kw),
                "box": lambda: Box(size=tuple(obj["size_m"]), **kw),
                "ellipsoid": lambda: Ellipsoid(radii=tuple(obj["radii_m"]), **kw),
                "capsule": lambda: Capsule(radius=obj["radius_m"], length=obj["length_m"],
                                           **kw)}[shape]()
    except InvalidInputError as exc:
        raise InvalidInputError(f"{source}: [object]: {exc}") from exc


def _table(table: Any, schema: dict, section: str, source: str, *,
           required: tuple[str, ...] = ()) -> dict:
    where = f"[{section}]" if section else "the top level"
    if not isinstance(table, dict):
        raise InvalidInputError(f"{source}: {where} must be a table")
    for key in table:
        if key not in schema:
            raise InvalidInputError(
                f"{source}: unknown key '{_dotted(section, key)}' in {where}; expected one of: "
                f"{', '.join(sorted(schema))}")
    for key in required:
        if key not in table:
            kind = schema[key]
            form = f" ({_EXPECTED[kind]})" if kind else ""
            raise InvalidInputError(f"{source}: missing key '{_dotted(section, key)}'{form}")
    out = {key: value if schema[key] is None else _check(value, schema[key],
                                                         _dotted(section, key), source)
           for key, value in table.items()}
    from .._io import within

    for key, value in out.items():
        dotted = _dotted(section, key)
        if dotted in _RANGES:
            within(value, *_RANGES[dotted], dotted, source)
    return out


def _check(value: Any, kind: str, key: str, source: str) -> Any:
    from .._io import finite_number

    def bad() -> InvalidInputError:
        return InvalidInputError(f"{source}: key '{key}' must be {_EXPECTED[kind]}, "
                                 f"got {value!r}")

    if kind == "str":
        if not isinstance(value, str):
            raise bad()
        return value
    if kind in ("exo", "shape", "contact_model"):
        allowed = {"exo": EXO_MODES, "shape": SHAPES, "contact_model": CONTACT_MODELS}[kind]
        if value not in allowed:
            raise bad()
        return value
    if kind == "fingers":
        if (not isinstance(value, list) or len(value) < 2
                or not all(isinstance(v, str) for v in value) or len(set(value)) != len(value)):
            raise bad()
        return value
    if kind in ("positive", "nonnegative", "angle"):
        if not finite_number(value) or (kind == "positive" and value <= 0) or (
                kind == "nonnegative" and value < 0) or (
                kind == "angle" and not 0 < value <= 90):
            raise bad()
        return float(value)
    if kind in ("count1", "seed"):
        if not isinstance(value, int) or isinstance(value, bool) or value < (
                1 if kind == "count1" else 0):
            raise bad()
        return value
    if kind in ("vector", "gravity", "lengths", "lengths0"):
        if not isinstance(value, list) or len(value) != 3 or not all(map(finite_number, value)):
            raise bad()
        norm = math.hypot(*value)
        if kind == "gravity" and (not 1.0 <= norm <= 30.0 or abs(norm - 1.0) <= 1e-9):
            raise InvalidInputError(
                f"{source}: key '{key}' must be {_EXPECTED[kind]}, got {value!r} (|g| = "
                f"{norm:.6g}; a unit direction, the old 'gravity' key's form, is refused: "
                "give m/s²)")
        if (kind == "lengths" and min(value) <= 0) or (kind == "lengths0" and min(value) < 0):
            raise bad()
        return [float(v) for v in value]
    raise AssertionError(kind)  # pragma: no cover - the schemas only name the kinds above


def _dotted(section: str, key: str) -> str:
    return f"{section}.{key}" if section else key


def _rotation(rpy: np.ndarray) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) for ``rotation_deg = [roll, pitch, yaw]`` (URDF's rpy)."""
    import pinocchio as pin

    return pin.rpy.rpyToMatrix(*rpy)









