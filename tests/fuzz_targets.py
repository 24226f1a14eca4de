"""Fuzz targets of issue 19: the newer modules' public entry points, for the suite and the campaign.

Each target draws one call from a seeded ``numpy.random.Generator`` — plausible values (the
models' ranges, valid objects) mixed with what a caller passes by mistake (NaN, ±inf, 1e308,
complex numbers, strings, booleans, ``None``, wrong objects, wrong shapes, huge sizes) — and
returns a :class:`Call`. :func:`run_call` makes it and sorts the outcome:

* ``ok`` — returned, every number in the output finite;
* ``typed`` — raised an :class:`~exohand.errors.ExohandError`, and the call's stateful object
  (a controller, a ForceQP, a HandIK) is exactly as it was before;
* ``untyped`` — raised anything else;
* ``nonfinite`` — returned a NaN or inf;
* ``state`` — raised, but changed the stateful object;
* ``hang`` — took longer than :data:`HANG_SECONDS` (measured; the campaign also kills it).

Crashes (the interpreter aborting inside C++) are seen from outside: ``tests/test_fuzz.py`` runs
the C++-heavy targets in a subprocess, ``benchmarks/fuzz_campaign.py`` every call in worker
processes. The same seed draws the same call in any process (no hash-ordered iteration).
"""

from __future__ import annotations

import concurrent.futures
import copy
import functools
import math
import time
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

import exohand as eh
from exohand import control, grasp

HANG_SECONDS = 20.0
NAN, INF = float("nan"), float("inf")


class Call(NamedTuple):
    fn: Callable
    args: tuple = ()
    kwargs: dict = {}
    state: Any = None  # the object whose state must survive an error


# ---------------------------------------------------------------------- shared objects (lazy)
@functools.cache
def hand() -> eh.Hand:
    return eh.Hand.default()


@functools.cache
def hand_exo() -> eh.HandExo:
    return eh.HandExo.maestro(hand())


@functools.cache
def models() -> control.ModelSet:
    return control.nominal_models()


@functools.cache
def holding_map():
    from exohand.control.holding import fit_holding

    a, b = np.meshgrid(np.linspace(0.0, 0.6, 4), np.linspace(0.1, 0.7, 4))
    exo = np.column_stack([a.ravel(), b.ravel()])
    return fit_holding(models(), exo, 0.5 * exo + 0.01 * exo ** 2)


TRIPOD_Q = {"index": np.radians([0.0, 40.0, 45.0, 25.0]),
            "middle": np.radians([0.0, 35.0, 50.0, 25.0]),
            "thumb": np.radians([30.0, 15.0, 0.0, 25.0, 20.0])}


@functools.cache
def tripod():
    """A three-pad grasp of the default hand (benchmarks/bench_grasp.py's): contacts, T."""
    pads = hand().fingertips_in_hand(TRIPOD_Q, point="pad")
    centre = np.mean(list(pads.values()), axis=0)
    T = np.eye(4)
    T[:3, 3] = centre
    contacts = [grasp.Contact(p - centre, centre - p, mu=0.8, finger=n) for n, p in pads.items()]
    return contacts, T


@functools.cache
def force_qp() -> grasp.ForceQP:
    return grasp.ForceQP(tripod()[0], hand_exo=hand_exo())


@functools.cache
def hand_ik():
    from exohand.hand.hand_ik import HandIK

    return HandIK(hand())


SPHERE_T = np.eye(4)
SPHERE_T[:3, 3] = [0.09, 0.06, 0.01]
PALM_UP = np.array([0.0, -9.81, 0.0])  # [m/s²] gravity in the hand frame


def ball() -> grasp.Sphere:
    """The tripod's ball (placed in the hand at ``SPHERE_T``)."""
    return grasp.Sphere(radius=0.025, mass=0.05)


@functools.cache
def plan():
    """A tripod plan with the exo whose forces under gravity are feasible (for check_grasp)."""
    obj = ball()
    plans = grasp.plan_grasps(hand(), obj, T_hand_object=SPHERE_T, hand_exo=hand_exo(), mu=0.8,
                              samples=2, keep=1)
    return next(p for p in plans if p.forces.gravity.feasible), obj


@functools.cache
def finger_model():
    import pinocchio as pin

    return pin.buildModelFromUrdf(str(eh.assets.urdf_path("index")))


@functools.cache
def logs():
    """(N, 2) exo and finger angles the nominal models give, a little noise."""
    qe = np.column_stack([np.linspace(0.1, 0.5, 40), np.linspace(0.2, 0.7, 40)])
    qf = models().exo.finger_angles(qe) + 1e-3 * np.sin(np.arange(80)).reshape(40, 2)
    return qe, qf


# ---------------------------------------------------------------------- values
def _junk(rng):
    options = [NAN, INF, -INF, 1e308, -1e308, "1.0", "abc", b"1", None, True, 1 + 2j, [],
               [[0.1]], {"a": 1}, object(), -1, 0, 10 ** 9, np.float64(NAN)]
    return options[int(rng.integers(len(options)))]


def num(rng, lo: float, hi: float, good: float = 0.75):
    """A number in [lo, hi] mostly; sometimes an int, an edge, NaN/inf or junk."""
    r = rng.random()
    if r < good:
        return float(rng.uniform(lo, hi))
    if r < good + 0.06:
        return int(rng.integers(-3, 4))
    if r < good + 0.14:
        return float(rng.choice([NAN, INF, -INF, 0.0, -0.0, 1e-300, 1e300, -1e300, 1e6, -1.0]))
    return _junk(rng)


def vec(rng, n: int, lo: float, hi: float, good: float = 0.7):
    """An (n,) float array in [lo, hi] mostly; else the shapes and types callers get wrong."""
    r = rng.random()
    x = rng.uniform(lo, hi, n)
    if r < good:
        return x
    k = int(rng.integers(12))
    if k == 0:
        return x.tolist()
    if k == 1:
        return rng.uniform(lo, hi, (int(rng.integers(2, 4)), n))
    if k == 2:
        return rng.uniform(lo, hi, int(rng.integers(0, n + 3)))
    if k == 3:
        x[int(rng.integers(n))] = float(rng.choice([NAN, INF, -INF]))
        return x
    if k == 4:
        return x * 1e300
    if k == 5:
        return x + 0j
    if k == 6:
        return rng.integers(-3, 4, n)
    if k == 7:
        return np.ones(n, dtype=bool)
    if k == 8:
        return np.array(["0.1"] * n)
    if k == 9:
        return np.array([0.1] * n, dtype=object)
    if k == 10:
        return np.zeros(n)
    return _junk(rng)


def pick(rng, *options):
    return options[int(rng.integers(len(options)))]


def maybe(rng, value, p: float = 0.85):
    """``value`` mostly, else junk."""
    return value if rng.random() < p else _junk(rng)


def variant(rng, good: dict, bad: dict, p_good: float = 0.4) -> dict:
    """``good`` arguments, or (mostly) with one of them swapped for a bad value of ``bad``.

    One bad argument at a time reaches each check with everything else valid (a draw of
    several independent junk values stops at the first check).
    """
    out = dict(good)
    if rng.random() >= p_good:
        key = list(bad)[int(rng.integers(len(bad)))]
        out[key] = pick(rng, *bad[key]) if bad[key] else _junk(rng)
    return out


def rotation(rng) -> np.ndarray:
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def pose(rng, spread: float = 0.05):
    r = rng.random()
    T = np.eye(4)
    T[:3, :3] = rotation(rng)
    T[:3, 3] = rng.uniform(-spread, spread, 3)
    if r < 0.75:
        return T
    return pick(rng, None, 2.0 * np.eye(4), T[:3], T * NAN, "T", np.eye(4) * 1e300)


def gravity(rng, good: float = 0.8):
    """Gravity's acceleration [m/s²], |g| in [1, 30] mostly; else what the checks refuse (a
    unit direction — the old convention —, zero, too weak or strong, NaN, junk)."""
    if rng.random() < good:
        g = rng.normal(size=3)
        return g / np.linalg.norm(g) * float(rng.uniform(1.0, 30.0))
    return pick(rng, np.zeros(3), [0.0, -1.0, 0.0], rotation(rng)[0], [0.0, -0.5, 0.0],
                [0.0, -31.0, 0.0], [NAN, 0.0, 9.81], [1e300] * 3, "g", [0.0, -9.81],
                vec(rng, 3, -10, 10, 0.0))


def mass_kwargs(rng, good: float = 0.85) -> dict:
    """``mass=`` [kg] or ``density=`` [kg/m³] (the objects' constructors take exactly one)."""
    r = rng.random()
    if r < good / 2:
        return {"mass": num(rng, 0.001, 2.0)}
    if r < good:
        return {"density": num(rng, 100.0, 2000.0)}
    return pick(rng, {}, {"mass": 0.1, "density": 1000.0}, {"mass": 1e5}, {"density": 1e6},
                {"mass": None, "density": None}, {"mass": "0.1"}, {"density": -1.0})


def contact(rng, p: float = 0.9) -> Any:
    if rng.random() > p:
        return _junk(rng)
    point = rng.normal(size=3)
    point = 0.03 * point / np.linalg.norm(point)
    model = "soft" if rng.random() < 0.3 else "point"
    return grasp.Contact(point, -point + 0.3 * rng.normal(size=3), mu=float(rng.uniform(0, 1.2)),
                         model=model, torsion=0.005 if model == "soft" else 0.0)


def contacts(rng, k_max: int = 5) -> Any:
    r = rng.random()
    if r < 0.8:
        return [contact(rng, p=1.0) for _ in range(int(rng.integers(1, k_max + 1)))]
    return pick(rng, [], [None], "abc", contact(rng, 1.0), (contact(rng, 1.0) for _ in range(3)),
                range(40), [contact(rng, 1.0)] * 40, None, {"a": contact(rng, 1.0)})


def facets(rng, lo: int = 3, hi: int = 16):
    r = rng.random()
    if r < 0.8:
        return int(rng.integers(lo, hi + 1))
    return pick(rng, 2, 0, -1, 10 ** 5, 10 ** 9, 257, np.int64(8), 8.0, "8", None, True)


def finger_dict(rng, what: str, lo: float, hi: float, names=None, sizes=None) -> Any:
    """A dict of finger name → (n,) values, sometimes with a wrong key or a missing finger."""
    names = names or ("index", "middle", "thumb")
    sizes = sizes or {"index": 4, "middle": 4, "thumb": 5}
    chosen = [n for n in names if rng.random() < 0.8] or [names[0]]
    d = {n: vec(rng, sizes[n], lo, hi, good=0.85) for n in chosen}
    r = rng.random()
    if r < 0.08:
        d[pick(rng, "ring", 3, None, ("index",))] = np.zeros(4)
    elif r < 0.12:
        return _junk(rng)
    return d


# ---------------------------------------------------------------------- grasp
def t_contact(rng):
    return Call(grasp.Contact, (vec(rng, 3, -0.05, 0.05), vec(rng, 3, -1, 1)),
                {"mu": num(rng, 0, 1.5), "model": pick(rng, "point", "soft", "soft", "sticky", 3),
                 "torsion": num(rng, 0, 0.01), "finger": pick(rng, None, "index", 3),
                 "tangent": pick(rng, None, None, vec(rng, 3, -1, 1))})


def t_contact_moved(rng):
    R = pick(rng, rotation(rng), rotation(rng), 2 * np.eye(3), vec(rng, 3, -1, 1), None)
    return Call(contact(rng, 1.0).moved, (R,), {"t": pick(rng, None, vec(rng, 3, -0.1, 0.1))})


def t_grasp_matrix(rng):
    return Call(grasp.grasp_matrix, (contacts(rng),))


def t_cone(rng):
    fn = pick(rng, grasp.friction_cone_edges, grasp.contacts.cone_inequalities)
    return Call(fn, (contact(rng), facets(rng, 3, 300)))


def t_margin(rng):
    c = contact(rng)
    size = c.size if isinstance(c, grasp.Contact) else 3
    if rng.random() < 0.5:
        return Call(grasp.friction_margin, (c, vec(rng, size, -2, 2)))
    return Call(grasp.in_cone, (c, vec(rng, size, -2, 2)), {"tol": num(rng, 0, 1e-3)})


_PRIMITIVES = ("Sphere", "Cylinder", "Box", "Ellipsoid", "Capsule")


def _primitive_args(rng, kind: str) -> tuple:
    if kind in ("Sphere",):
        return (num(rng, 0.005, 0.05),)
    if kind in ("Cylinder", "Capsule"):
        return (num(rng, 0.005, 0.05), num(rng, 0.01, 0.1))
    return (vec(rng, 3, 0.005, 0.08),)


def t_objects(rng):
    """The primitives: the mass=/density= constructor (what ``.mass(density)`` checked), and
    each object's queries in its own frame and in the hand (``in_hand(T_hand_object)``)."""
    kind = pick(rng, *_PRIMITIVES)
    cls = getattr(grasp, kind)
    args, kw = _primitive_args(rng, kind), mass_kwargs(rng)
    try:
        obj = cls(*args, **kw)
    except Exception:  # noqa: BLE001 - the refused construction is itself the call
        return Call(cls, args, kw)
    which = int(rng.integers(5))
    if which == 0:  # the same shape with other mass arguments
        return Call(cls, args, mass_kwargs(rng, 0.5))
    if which == 1:
        return Call(obj.closest, (vec(rng, 3, -0.2, 0.2),))
    if which == 2:
        return Call(obj.signed_distance, (vec(rng, 3, -0.2, 0.2),))
    if which == 3:
        return Call(_in_hand, (obj, pose(rng, 0.2), vec(rng, 3, -0.3, 0.3)))
    return Call(_properties, (obj,))


def _in_hand(obj, T, p):
    return obj.in_hand(T)(p)


def _properties(obj):
    """Every mass property and the shared geometry (built once, the same object again)."""
    geometry = obj.collision_geometry()
    assert obj.collision_geometry() is geometry
    V, F = obj.surface_mesh()
    return obj.mass, obj.density, obj.volume, obj.com, obj.inertia, V, F


CUBE_V = 0.02 * np.array([[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1],
                          [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], dtype=float)
CUBE_F = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
                   [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]])


def _obj_text(V, F) -> str:
    return "".join(f"v {x!r} {y!r} {z!r}\n" for x, y, z in V) + "".join(
        f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in F)


@functools.cache
def mesh_files() -> dict[str, str]:
    """Small generated mesh files (and broken ones) in a scratch folder, by name."""
    import os

    import trimesh

    folder = _scratch()
    ico = trimesh.creation.icosphere(subdivisions=1, radius=0.02)
    flipped = CUBE_F.copy()
    flipped[0] = flipped[0, ::-1]
    texts = {"cube.obj": _obj_text(CUBE_V, CUBE_F),
             "open.obj": _obj_text(CUBE_V, CUBE_F[:-1]),  # not watertight
             "flipped.obj": _obj_text(CUBE_V, flipped),  # wound inconsistently
             "inside_out.obj": _obj_text(CUBE_V, CUBE_F[:, ::-1]),  # closed, turned
             "flat.obj": _obj_text(CUBE_V * [1, 1, 0], CUBE_F),  # no volume
             "bad_index.obj": _obj_text(CUBE_V, CUBE_F) + "f 1 2 99\n",
             "junk.obj": "v a b c\nf x y z\n", "empty.stl": "", "cube.txt": "v 0 0 0\n"}
    out = {}
    for name, text in texts.items():
        out[name] = os.path.join(folder, name)
        with open(out[name], "w", encoding="utf-8") as fh:
            fh.write(text)
    for name in ("ico.stl", "ico.ply"):
        out[name] = os.path.join(folder, name)
        ico.export(out[name])
    with open(os.path.join(folder, "bytes.ply"), "wb") as fh:
        fh.write(b"ply\nformat binary_little_endian 1.0\nelement vertex 99999999\n\xff\xfe")
    out["bytes.ply"] = os.path.join(folder, "bytes.ply")
    out["missing.obj"] = os.path.join(folder, "missing.obj")
    out["folder.obj"] = folder + os.sep + "."
    return out


@functools.cache
def cube_mesh() -> grasp.Mesh:
    return grasp.Mesh(CUBE_V, CUBE_F, mass=0.05)


@functools.cache
def l_mesh() -> grasp.Mesh:
    from tests._solids import l_prism

    return grasp.Mesh(*l_prism(0.03), mass=0.1)


def t_mesh(rng):
    """Watertight meshes: Mesh.from_file on generated files (good and broken), the constructor
    on arrays, the nearest-point queries (coal's BVH), a convex mesh's pieces (itself), and
    the collision checks' signed gap against a non-convex one."""
    which = int(rng.integers(5))
    if which == 0:
        files = mesh_files()
        path = files[pick(rng, *sorted(files))] if rng.random() < 0.9 else _junk(rng)
        good = {"scale": pick(rng, 1.0, float(rng.uniform(0.5, 2.0))),
                "pose": pick(rng, None, pose(rng, 0.02)), **mass_kwargs(rng, 1.0)}
        bad = {"scale": [0.0, -1.0, NAN, 1e9, "1"], "pose": [2 * np.eye(4), "T", np.eye(3)],
               "mass": [NAN, -1.0, 1e5, "m"], "density": [NAN, 0.0, 1e9]}
        kw = variant(rng, good, bad, 0.6)
        if "mass" in kw and "density" in kw and rng.random() < 0.8:
            kw.pop(pick(rng, "mass", "density"))
        return Call(grasp.Mesh.from_file, (path,), kw)
    if which == 1:
        big = np.zeros((grasp.objects.MAX_FACES + 1, 3), dtype=np.int64)
        good = {"vertices": CUBE_V * float(rng.uniform(0.5, 2.0)), "faces": CUBE_F,
                **mass_kwargs(rng, 1.0)}
        bad = {"vertices": [CUBE_V * NAN, CUBE_V[:3], CUBE_V * 1e3, "v", CUBE_V[:, :2],
                            CUBE_V * 0.0, CUBE_V + 0j],
               "faces": [CUBE_F[:-1], CUBE_F[:, ::-1], CUBE_F.astype(float), CUBE_F + 100,
                         -CUBE_F, CUBE_F[:1], big, "f", [[0, 1]]],
               "mass": [NAN, -1.0, 0.0, 1e5], "name": [3, None]}
        kw = variant(rng, good, bad, 0.3)
        return Call(grasp.Mesh, (kw.pop("vertices"), kw.pop("faces")), kw)
    mesh = cube_mesh()
    if which == 2 and rng.random() < 0.3:  # its convex pieces (a convex mesh: itself)
        return Call(mesh.convex_pieces, ())
    if which == 2:  # the side of a shape that coal's distance gives unsigned
        from exohand.grasp.collisions import signed_gap

        good = {"obj": pick(rng, l_mesh(), l_mesh(), mesh), "T": pose(rng, 0.03),
                "distance": num(rng, -0.01, 0.05), "centre": vec(rng, 3, -0.02, 0.1),
                "radius": num(rng, 0.0, 0.02)}
        bad = {"obj": ["mug", None], "T": [2 * np.eye(4), "T", np.eye(3)],
               "distance": [NAN, "d", 1e9], "centre": [[0, 0], "p", [1e4, 0, 0]],
               "radius": [-1.0, NAN, "r"]}
        return Call(signed_gap, (), variant(rng, good, bad, 0.6))
    p = vec(rng, 3, -0.05, 0.05) if rng.random() < 0.9 else pick(rng, [1e4, 0, 0], CUBE_V[0],
                                                                  np.zeros(3))
    return Call(pick(rng, mesh.closest, mesh.signed_distance), (p,))


def t_object_spec(rng):
    """Objects as plain data for a plant: ObjectSpec's checks, spec() and from_spec()."""
    from exohand.types import ObjectSpec

    which = int(rng.integers(3))
    if which == 0:  # a primitive's spec, back to a grasp object
        kind = pick(rng, *_PRIMITIVES)
        try:
            obj = getattr(grasp, kind)(*_primitive_args(rng, kind), mass=0.05)
        except Exception:  # noqa: BLE001 - a refused primitive: try the spec of a good one
            obj = grasp.Sphere(0.02, mass=0.05)
        mu = pick(rng, 0.5, float(rng.uniform(0.0, 2.0)), NAN, -1.0, 11.0, "mu")
        if rng.random() < 0.5:
            return Call(obj.spec, (), {"friction": mu})
        return Call(_spec_round_trip, (obj, mu))
    if which == 1:  # a mesh: from arrays (no file: refused unless mesh_path=) or from a file
        mesh = cube_mesh() if rng.random() < 0.3 else grasp.Mesh.from_file(
            mesh_files()["cube.obj"], mass=0.05)
        return Call(_spec_round_trip, (mesh, 0.5))
    good = {"shape": "box", "size": (0.01, 0.02, 0.03), "mesh_path": None, "mass": 0.05,
            "com": np.zeros(3), "inertia": 1e-6 * np.eye(3), "friction": 0.5}
    bad = {"shape": ["cube", 3, None, "mesh"], "size": [(0.01,), (-0.01, 0.02, 0.03),
                                                        (NAN, 0.1, 0.1), "s", (1e6, 1, 1)],
           "mesh_path": [3, mesh_files()["open.obj"], mesh_files()["missing.obj"]],
           "mass": [0.0, -1.0, NAN, INF, "m"], "com": [np.full(3, NAN), np.zeros(2), "c"],
           "inertia": [np.diag([1e-6, 1e-6, 1e-5]), -np.eye(3), np.ones((3, 3)), np.eye(2),
                       np.full((3, 3), NAN)],
           "friction": [-0.1, NAN, 1e3, "mu"]}
    kw = variant(rng, good, bad, 0.3)
    spec = Call(ObjectSpec, (kw.pop("shape"), kw.pop("size"), kw.pop("mesh_path")), kw)
    return spec if rng.random() < 0.5 else Call(_from_spec_of, (spec,))


def _spec_round_trip(obj, mu):
    return grasp.from_spec(obj.spec(friction=mu))


def _from_spec_of(spec: Call):
    return grasp.from_spec(spec.fn(*spec.args, **spec.kwargs))


def t_load(rng):
    names = grasp.objects.names()
    return Call(grasp.objects.load, (pick(rng, *names, *names, "nope", "", 3, None, "mug.stl"),),
                {"mass": pick(rng, None, None, num(rng, 0.01, 1.0))})


def t_gravity_wrench(rng):
    return Call(grasp.gravity_wrench, (num(rng, 0, 1), gravity(rng)),
                {"com": vec(rng, 3, -0.05, 0.05)})


def _disturbances(rng):
    return pick(rng, True, True, False, rng.uniform(-10.0, 10.0, (int(rng.integers(1, 4)), 3)))


BAD_DISTURBANCES = ["yes", np.zeros((33, 3)), [[NAN, 0.0, 0.0]], np.ones((2, 3)) * 1e9,
                    np.zeros(3), np.zeros((0, 3)), None]


def t_distribute(rng):
    good = {"contacts": contacts(rng, 4) if rng.random() < 0.3 else
            [contact(rng, 1.0) for _ in range(int(rng.integers(2, 5)))],
            "mass": float(rng.uniform(0, 0.3)), "gravity": gravity(rng, 1.0),
            "com": rng.uniform(-0.005, 0.005, 3), "disturbances": _disturbances(rng),
            "min_normal": float(rng.uniform(0, 0.5)),
            "friction_margin": float(rng.uniform(0, 0.1)),
            "torque_margin": float(rng.uniform(0, 0.3)), "objective": "force",
            "human_budget": float(rng.uniform(0, 0.1)),
            "point": pick(rng, "pad", "tip", "pad_distal", "pad_radial", "pad_ulnar"),
            "branch": pick(rng, "up", "down"), "friction_reserve": float(rng.uniform(0, 3))}
    bad = {"mass": [NAN, -1.0, 1e300, "0.1", None], "gravity": [gravity(rng, 0.0)],
           "com": [[NAN] * 3, [1e9] * 3, "c"], "disturbances": BAD_DISTURBANCES,
           "min_normal": [NAN, -1.0, 1e9], "friction_margin": [NAN, -0.1, 1e9],
           "torque_margin": [NAN, -0.1, 0.5, 2.0], "objective": ["effort", "x"],
           "human_budget": [NAN, -0.1], "point": [3, "x", "pad_middle"], "branch": ["sideways"],
           "T_hand_object": [2 * np.eye(4), "T"], "friction_reserve": [NAN, -0.5, 1e9, "1"]}
    kw = variant(rng, good, bad)
    return Call(grasp.distribute_forces, (kw.pop("contacts"),), kw)


def _tripod_inputs(rng):
    cs, T = tripod()
    q = {f: (v + rng.uniform(-0.05, 0.05, v.size) if rng.random() < 0.9 else vec(rng, v.size,
                                                                               -1, 1))
         for f, v in TRIPOD_Q.items() if rng.random() < 0.95}
    if "thumb" in q and isinstance(q["thumb"], np.ndarray) and q["thumb"].shape == (5,):
        q["thumb"][2] = 0.0  # the thumb module's brace
    T2 = T if rng.random() < 0.85 else pose(rng)
    return cs, maybe(rng, q, 0.95), T2


def t_distribute_exo(rng):
    cs, q, T = _tripod_inputs(rng)
    return Call(grasp.distribute_forces, (cs,),
                {"mass": num(rng, 0, 0.3, 0.9), "gravity": gravity(rng, 0.9),
                 "com": pick(rng, np.zeros(3), rng.uniform(-0.005, 0.005, 3)),
                 "hand_exo": pick(rng, hand_exo(), hand_exo(), hand(), "exo"), "q": q,
                 "T_hand_object": T, "objective": pick(rng, "force", "effort"),
                 "human_budget": pick(rng, num(rng, 0, 0.1), None),
                 "disturbances": pick(rng, _disturbances(rng), _disturbances(rng),
                                      *BAD_DISTURBANCES[:2])})


def t_force_qp(rng):
    qp = force_qp()
    _, q, T = _tripod_inputs(rng)
    w = (grasp.gravity_wrench(float(rng.uniform(0, 0.3)), gravity(rng, 1.0))
         if rng.random() < 0.85 else vec(rng, 6, -5, 5))
    return Call(qp.solve, (w,), {"q": q, "T_hand_object": T,
                                 "gravity": pick(rng, None, gravity(rng))},
                state=qp)


def t_capacity(rng):
    """The grasp's capacity (what heaviest_object was): the largest mass held under gravity
    and the disturbances, with the exo, a bare hand or neither."""
    cs, T = tripod()
    q = {f: v + rng.uniform(-0.03, 0.03, v.size) for f, v in TRIPOD_Q.items()}
    q["thumb"][2] = 0.0  # the thumb module's brace
    good = {"com": rng.uniform(-0.005, 0.005, 3), "gravity": gravity(rng, 1.0),
            "hand_exo": pick(rng, hand_exo(), hand_exo(), hand(), None), "q": q,
            "T_hand_object": T, "disturbances": _disturbances(rng),
            "min_normal": float(rng.uniform(0.0, 0.3)),
            "point": pick(rng, "pad", "tip", "pad_distal", "pad_radial", "pad_ulnar"),
            "branch": pick(rng, "up", "down")}
    if rng.random() < 0.5:
        good["human_budget"] = pick(rng, 0.0, float(rng.uniform(0.0, 1.0)), None)
    bad = {"gravity": [gravity(rng, 0.0)], "com": [[NAN] * 3, [1e9] * 3, "c"],
           "disturbances": BAD_DISTURBANCES, "hand_exo": ["exo", hand_exo().modules],
           "q": [{"index": q["index"]}, None, "q", {**q, "index": [NAN] * 4}],
           "T_hand_object": [2 * np.eye(4), "T", np.eye(4) * 1e300],
           "human_budget": [NAN, -1.0, "b", 1e300], "min_normal": [NAN, -1.0, 1e9],
           "point": ["x", 3], "branch": ["sideways"]}
    kw = variant(rng, good, bad)
    return Call(grasp.capacity, (cs,), kw)


def t_closure(rng):
    return Call(grasp.force_closure, (contacts(rng),), {"facets": facets(rng, 3, 64)})


def t_ferrari(rng):
    f = facets(rng, 3, 8) if rng.random() < 0.9 else pick(rng, 16, 32, 64, 300)
    return Call(grasp.ferrari_canny, (contacts(rng, 3),),
                {"norm": pick(rng, "L1", "L1", "Linf", "L2"), "facets": f,
                 "length": pick(rng, None, None, num(rng, 0.001, 0.1))})


def t_quality(rng):
    fn = pick(rng, grasp.min_singular_value, grasp.grasp_isotropy,
              grasp.quality.characteristic_length, grasp.quality.primitive_wrenches)
    cs = contacts(rng)
    if fn is grasp.quality.characteristic_length:
        return Call(fn, (cs,))
    kwargs = {"length": pick(rng, None, num(rng, 0.001, 0.1))}
    if fn is grasp.quality.primitive_wrenches:
        kwargs["facets"] = facets(rng)
    return Call(fn, (cs,), kwargs)


def t_manipulability(rng):
    q = finger_dict(rng, "q", 0.0, 0.8)
    return Call(grasp.hand_manipulability, (maybe(rng, hand(), 0.9), q),
                {"point": pick(rng, "pad", "tip", "x")})


def t_plan(rng):
    good = {"hand": hand(), "obj": pick(rng, ball(), ball(), grasp.Sphere(0.025, density=800.0),
                                        grasp.Ellipsoid((0.025, 0.022, 0.02), mass=0.04)),
            "T_hand_object": SPHERE_T,
            "fingers": pick(rng, ("thumb", "index", "middle"), ("thumb", "index")),
            "hand_exo": pick(rng, None, hand_exo(), hand_exo()),
            "mu": float(rng.uniform(0.3, 1.0)), "gravity": pick(rng, PALM_UP, gravity(rng, 1.0)),
            "samples": 1, "seed": int(rng.integers(0, 100)),
            "spread": float(rng.uniform(0, 0.5)), "cone": float(rng.uniform(0.3, 1.2)),
            "facing": pick(rng, None, 0.05),
            "preshape": pick(rng, None, {"index": [0.0, 0.7, 0.8, 0.5]}),
            "keep": pick(rng, 1, 2), "model": pick(rng, "point", "soft"),
            "torsion": pick(rng, 0.0, 0.004), "human_budget": pick(rng, 0.0, 0.02)}
    moved = SPHERE_T.copy()
    moved[:3, 3] = [2.0, 0.0, 0.0]
    bad = {"hand": [None, "hand", hand_exo()], "obj": [None, "sphere", grasp.Sphere],
           "T_hand_object": [None, np.eye(4), 2 * np.eye(4), "T", moved, SPHERE_T[:3]],
           "fingers": [("index",), "thumb", ("thumb", "thumb"), [3, 4], ("ring", "index")],
           "hand_exo": ["exo", hand()], "mu": [NAN, -1.0, 1e300, "0.5"],
           "gravity": [gravity(rng, 0.0)],
           "samples": [0, -1, 10 ** 6, "2", None, 1.0], "seed": [None, -1, 1.5, "0"],
           "spread": [NAN, -0.1, 2.0], "cone": [NAN, 0.0, 4.0], "facing": [NAN, 3.0],
           "preshape": ["x", {"index": [0.1]}, {"ring": [0.0] * 4}],
           "keep": [0, -1, 10 ** 9], "model": ["sticky"], "torsion": [NAN, 5.0],
           "human_budget": [NAN, -1.0]}
    if rng.random() < 0.2:  # a grasp type at the given pose (lateral: the index's side)
        good["grasp"] = pick(rng, "lateral", "palmar_pinch")
        bad["grasp"] = ["key", 3]
    kw = variant(rng, good, bad, 0.3)
    return Call(grasp.plan_grasps, (kw.pop("hand"), kw.pop("obj")), kw)


class _Serial(concurrent.futures.Executor):
    """Runs each job at once, in this process (a sweep's jobs without a pool)."""

    def submit(self, fn, /, *args, **kwargs):
        future: concurrent.futures.Future = concurrent.futures.Future()
        future.set_result(fn(*args, **kwargs))
        return future


def t_plan_sweep(rng):
    """grasp.sweep.plan_sweep: one object, one type, one hand, one candidate (a serial run)."""
    from exohand.grasp import sweep as sw

    good = {"objects": {"ball": pick(rng, ball(), grasp.Box((0.03, 0.03, 0.03), mass=0.05))},
            "hand": hand(), "grasps": pick(rng, ("palmar_pinch",), ("tip_pinch",)),
            # (the bare hand only: through the exo a one-candidate job takes ≈ 3-8 s, over the
            # fuzz's hang limit on a loaded machine; the sweep's CI run covers it)
            "hands": ("bare",), "mass": float(rng.uniform(0.0, 0.2)),
            "mu": float(rng.uniform(0.3, 1.0)), "samples": 1, "seed": int(rng.integers(0, 99)),
            "executor": _Serial(), "agreement": False}  # (True: MuJoCo, the sweep test's)
    bad = {"objects": [{}, {"b": "ball"}, {3: ball()}, "ball", [ball()]],
           "hand": ["hand", hand_exo()], "grasps": [("fist",), (), "tripod", (3,)],
           "hands": [("glove",), (), "exo", ("exo", "glove")], "mass": [NAN, -1.0, 1e9, "0.1"],
           "mu": [NAN, -0.5, 1e300], "samples": [0, -1, 10 ** 6, 1.5, None],
           "seed": [None, -1, "0"], "executor": ["pool"], "agreement": ["yes", None, 2]}
    kw = variant(rng, good, bad, 0.3)
    return Call(sw.plan_sweep, (kw.pop("objects"),), kw)


def t_check_grasp(rng):
    p, obj = plan()
    good = {"plan": p, "obj": obj, "hand": hand(), "feedforward": pick(rng, True, False),
            "disturbances": False, "duration": float(rng.uniform(0.01, 0.03)),
            "mass": pick(rng, None, float(rng.uniform(0.01, 0.2)))}
    bad = {"plan": [None, "plan", p.forces, p.forces.gravity],
           "obj": [None, grasp.Box((0.03, 0.03, 0.03), mass=0.05), "obj"],
           "hand": [None, hand_exo()], "hand_exo": ["exo", hand()],
           "feedforward": ["yes", None], "disturbances": ["all", 1, None],
           "duration": [20.0, NAN, 0.0, True, "1"], "mass": [NAN, -1.0, 0.0, 1e3, "1"]}
    kw = variant(rng, good, bad, 0.3)
    return Call(grasp.check_grasp, (kw.pop("plan"), kw.pop("obj")), kw)


def t_hand_exo_init(rng):
    hx = hand_exo()
    good = {"hand": hand(), "modules": hx.modules, "mode": "full", "drives": hx.drives}
    bad = {"hand": [None, "hand", hx], "modules": [{"index": hx.modules["middle"]},
                                                    {"ring": hx.modules["index"]}, {}, "m",
                                                    {3: hx.modules["index"]}],
           "mode": ["x", "built", 3], "drives": [{"index": "d"}, 5, {"index": ("d",)}]}
    kw = variant(rng, good, bad, 0.3)
    return Call(eh.HandExo, (kw.pop("hand"), kw.pop("modules")), kw)


def t_hand_exo_maestro(rng):
    return Call(eh.HandExo.maestro, (maybe(rng, hand(), 0.9),),
                {"mode": pick(rng, "full", "built", "x"), "brace": num(rng, -0.05, 0.05),
                 "abad": num(rng, -0.05, 0.05), "dip_coupling": num(rng, 0, 1)})


def _qe_dict(rng):
    return finger_dict(rng, "qe", -0.2, 0.6, sizes={"index": 4, "middle": 4, "thumb": 4})


def t_hand_exo_maps(rng):
    hx = hand_exo()
    which = int(rng.integers(5))
    if which == 0:
        return Call(hx.exo_angles, (finger_dict(rng, "qf", 0.0, 0.8),))
    if which == 1:
        return Call(hx.finger_angles, (_qe_dict(rng),))
    if which == 2:
        return Call(hx.jacobian, (_qe_dict(rng),))
    qe = _qe_dict(rng)
    tau = ({k: vec(rng, 4, -0.2, 0.2) for k in qe} if isinstance(qe, dict) and rng.random() < 0.9
           else _qe_dict(rng))
    return Call(hx.finger_torques if which == 3 else hx.exo_torques, (qe, tau))


def t_force_chain(rng):
    hx = hand_exo()
    which = int(rng.integers(3))
    fingers = [f for f in TRIPOD_Q if rng.random() < 0.7] or ["index"]
    if which == 0:
        qf = {f: TRIPOD_Q[f] + rng.uniform(-0.05, 0.05, TRIPOD_Q[f].size) for f in fingers}
        good = {"qf": qf, "forces": {f: rng.uniform(-2, 2, 3) for f in fingers},
                "point": pick(rng, "tip", "pad", {"index": "side", "middle": "side",
                                                  "thumb": "pad"}),
                "branch": pick(rng, "up", "down"), "strict": pick(rng, False, True)}
        bad = {"qf": [finger_dict(rng, "qf", -0.5, 1.5), {"ring": np.zeros(4)}, None],
               "forces": [{3: [0.0, 0.0, 1.0]}, {"ring": [0, 0, 1]}, None,
                          {f: vec(rng, 3, -2, 2, 0.0) for f in fingers}],
               "point": ["x", 3, {"thumb": "side"}, {"index": "knuckle"}, {}],
               "branch": [2, "sideways"], "strict": ["yes", None]}
        kw = variant(rng, good, bad)
        return Call(hx.forces_to_motors, (kw.pop("qf"), kw.pop("forces")), kw)
    qe = {f: hx.exo_angles({f: TRIPOD_Q[f]})[f] + rng.uniform(-0.02, 0.02, 4) for f in fingers}
    good = {"qe": qe, "other": {f: rng.uniform(-0.3, 0.3, 4) for f in fingers},
            "point": pick(rng, "tip", "pad"), "max_condition": float(rng.uniform(10, 1e7))}
    bad = {"qe": [_qe_dict(rng), {"ring": np.zeros(4)}, None],
           "other": [_qe_dict(rng), {f: vec(rng, 4, -0.3, 0.3, 0.0) for f in fingers}],
           "point": ["x"], "max_condition": [NAN, -1.0, 0.0, "1e6"]}
    if which == 1:
        good["branch"], bad["branch"] = pick(rng, "up", "down"), [2, "x"]
    kw = variant(rng, good, bad)
    fn = hx.motors_to_forces if which == 1 else hx.exo_torques_to_forces
    return Call(fn, (kw.pop("qe"), kw.pop("other")), kw)


def t_drive(rng):
    from exohand.exo.drives import MOTOR_LIMITS, JointDrive

    d = hand_exo().drives[pick(rng, "index", "middle", "thumb")][int(rng.integers(4))]
    which = int(rng.integers(5))
    branch = pick(rng, "up", "down", "x", None)
    if which == 0:
        return Call(d.torque_range, (pick(rng, num(rng, -0.5, 1.0), vec(rng, 3, -0.5, 1.0)),),
                    {"branch": branch})
    if which == 1:
        return Call(d.command, (num(rng, -0.5, 0.5), num(rng, -0.5, 1.0)), {"branch": branch})
    if which == 2:
        return Call(d.torque, (num(rng, -0.6, 0.7), num(rng, -0.5, 1.0)), {"branch": branch})
    if which == 3:
        return Call(d.deflection, (num(rng, -1, 1),))
    return Call(JointDrive, (pick(rng, "j", 3, ""), pick(rng, d.sea, d.sea, None),
                             pick(rng, (0.01, -0.01), (-0.01, 0.01), (NAN, 0.0), "b")),
                {"motor_limits": pick(rng, MOTOR_LIMITS, (0.6, -0.5), (0.0, INF), None)})


def t_drives(rng):
    from exohand.exo import drives

    module = hand_exo().modules[pick(rng, "index", "middle", "thumb")]
    which = int(rng.integers(3))
    if which == 0:
        rest = pick(rng, None, {module.joint_names[0]: num(rng, -0.5, 0.5)}, {"x": 0.0},
                    "rest")
        return Call(drives.maestro_drives, (maybe(rng, module, 0.85),), {"rest": rest})
    if which == 1:
        return Call(drives.reach, (maybe(rng, module, 0.85),))
    return Call(drives.reach_coverage, (maybe(rng, module, 0.85),),
                {"drives": pick(rng, None, hand_exo().drives[module.finger.name], ("d",))})


# ---------------------------------------------------------------------- hand
def _pads(rng):
    h = hand()
    return {f: h.fingertip_in_hand(f, TRIPOD_Q[f], point="pad") + rng.uniform(-0.02, 0.02, 3)
            for f in h.finger_names if rng.random() < 0.7}


def t_hand_ik_solve(rng):
    ik = hand_ik()
    targets = _pads(rng) or {"index": hand().fingertip_in_hand("index", TRIPOD_Q["index"],
                                                               point="pad")}
    names = list(targets)
    good = {"targets": targets, "cone": float(rng.uniform(0.2, 1.0)),
            "max_iterations": int(rng.integers(1, 40)),
            "q0": pick(rng, None, {n: TRIPOD_Q[n] for n in names}),
            "held": pick(rng, None, {"thumb_mcp_abad": float(rng.uniform(-0.1, 0.1))}),
            "normals": pick(rng, None, {n: rng.normal(size=3) for n in names[:2]}),
            "directions": pick(rng, None, None, {names[0]: rng.normal(size=3)})}
    bad = {"targets": [{}, {"ring": np.zeros(3)}, {names[0]: vec(rng, 3, -1, 1, 0.0)}, None],
           "cone": [NAN, 0.0, 4.0, "1"], "max_iterations": [0, 10 ** 6, 2.5, None],
           "q0": [{names[0]: "x"}, {"ring": np.zeros(4)}, 3, {names[0]: [NAN] * 5}],
           "held": [{"nope": 0.0}, {"thumb_mcp_abad": NAN}, {"thumb_mcp_abad": 9.0}, "h"],
           "normals": [{names[0]: np.zeros(3)}, {"ring": np.ones(3)}, "n",
                       {names[0]: [1e300] * 3}],
           "directions": [{names[0]: [NAN, 0, 1]}, 5]}
    kw = variant(rng, good, bad)
    return Call(ik.solve, (kw.pop("targets"),), kw, state=ik)


def t_hand_ik_touch(rng):
    ik = hand_ik()
    good = {"surface": ball().in_hand(SPHERE_T), "fingers": pick(rng, ("thumb", "index"),
                                                               ("index",)),
            "cone": float(rng.uniform(0.3, 1.0)), "facing": float(rng.uniform(0.0, 0.2)),
            "max_iterations": int(rng.integers(1, 30)),
            "q0": pick(rng, None, {"index": TRIPOD_Q["index"]}),
            "held": pick(rng, None, {"thumb_mcp_abad": 0.0})}
    bad = {"surface": [lambda p: (p, np.zeros(3)), lambda p: "no", lambda p: (p, [NAN, 0, 1]),
                       lambda p: ([NAN] * 3, [0, 0, 1]), 3],
           "fingers": [(), "index", ("ring",), None], "cone": [NAN, -1.0],
           "facing": [NAN, 2.0, -0.1], "max_iterations": [0, 2.0, 10 ** 7],
           "q0": [{"index": "x"}, {"index": [1e300] * 4}], "held": [{"index_mcp": NAN}, 4]}
    kw = variant(rng, good, bad)
    return Call(ik.touch, (kw.pop("surface"), kw.pop("fingers")), kw, state=ik)


def t_hand_ik_init(rng):
    from exohand.hand.hand_ik import HandIK

    return Call(HandIK, (pick(rng, hand(), hand(), None, "hand"),),
                {"point": pick(rng, "pad", "tip", "x", "side", {"index": "side"},
                               {"thumb": "side"}, {"ring": "pad"}),
                 "obstacle": pick(rng, None, None, grasp.Sphere(0.02, mass=0.03), cube_mesh(),
                                  "ball"),
                 "obstacle_pose": pick(rng, None, SPHERE_T, SPHERE_T, pose(rng, 0.1)),
                 "avoid_collisions": pick(rng, False, True), "margin": num(rng, 0, 0.02)})


def t_from_model(rng):
    import pinocchio as pin

    model = finger_model()
    joints = ["index_mcp_abad", "index_mcp", "index_pip", "index_dip"]
    good = {"model": model, "joints": pick(rng, joints, joints[1:]),
            "base_frame": "index_base", "tip_frame": pick(rng, "index_tip", "index_pad"),
            "pad_frame": pick(rng, None, "index_pad"), "name": pick(rng, None, "f"),
            "q_ref": pick(rng, None, rng.uniform(-0.3, 0.3, model.nq)),
            "T_hand_base": pick(rng, None, np.eye(4))}
    bad = {"model": [pin.Model(), None, "model"],
           "joints": [joints[::-1], "index_mcp", [3], [], joints + joints[:1], None],
           "base_frame": ["index_tip", "nope", 3], "tip_frame": ["index_distal", "nope", None],
           "pad_frame": ["nope", 3], "name": [3, "", b"f"],
           "q_ref": [vec(rng, model.nq, -0.5, 0.5, 0.0), "q"],
           "T_hand_base": [2 * np.eye(4), "T", np.eye(4) * NAN]}
    kw = variant(rng, good, bad)
    return Call(eh.Finger.from_model, (kw.pop("model"),), kw)


def _controllers():
    hm = holding_map()
    return [control.ExoFeedback, control.ExoFeedbackBacklash, control.LinearFingerFeedback,
            control.ModelBased, control.FingertipPosition, control.FingertipForce,
            control.FingertipImpedance,
            functools.partial(control.FingertipPosition, feedforward=True),
            functools.partial(control.FingertipPosition, linear=True),
            functools.partial(control.FingertipForce, force_feedback=10.0),
            functools.partial(control.FingertipForce, holding=hm),
            functools.partial(control.FingertipImpedance, holding=hm, force_feedback=10.0)]


def _measurement(rng):
    from exohand.types import Measurement

    def reading(lo, hi):
        r = rng.random()
        if r < 0.1:  # off the exo's range: the maps' closed forms cannot assemble
            return np.array([3.0, 3.0])
        return vec(rng, 2, lo, hi, 0.85)

    good = np.array([0.3, 0.5])
    fields = {f: good.copy() for f in Measurement._fields}
    fields.update(exo=reading(-0.2, 0.6), motor=vec(rng, 2, -0.5, 0.6, 0.9),
                  finger=reading(-0.1, 1.2), force=vec(rng, 2, -2, 2, 0.9))
    if rng.random() < 0.05:
        return pick(rng, None, "meas", (0.1, 0.2))
    return Measurement(**fields)


def t_controller_step(rng):
    kinds = _controllers()
    ctrl = kinds[int(rng.integers(len(kinds)))](models(), 1e-3)
    from exohand.types import Measurement

    good = Measurement(**{f: np.array([0.3, 0.5]) for f in Measurement._fields})
    target = np.array([0.04, 0.05]) if isinstance(ctrl, (control.FingertipPosition,
                                                         control.FingertipImpedance)) \
        else np.array([0.3, 0.5])
    ctrl.step(target, np.zeros(2), good)  # one good step first: there is state to keep
    return Call(ctrl.step, (vec(rng, 2, -0.1, 0.8, 0.85), pick(rng, None, vec(rng, 2, -1, 1)),
                            _measurement(rng)), state=ctrl)


def t_controller_init(rng):
    kinds = [control.ExoFeedback, control.ExoFeedbackBacklash, control.LinearFingerFeedback,
             control.ModelBased, control.FingertipPosition, control.FingertipForce,
             control.FingertipImpedance]
    cls = kinds[int(rng.integers(len(kinds)))]
    kwargs = {}
    if cls in (control.ExoFeedback, control.ExoFeedbackBacklash, control.LinearFingerFeedback,
               control.ModelBased, control.FingertipPosition):
        kwargs = {"kp": num(rng, 0, 2), "ki": num(rng, 0, 20)}
    if cls is control.ModelBased:
        kwargs["sensor_target"] = pick(rng, True, False, "yes", 1)
    if cls is control.FingertipPosition:
        kwargs.update(linear=pick(rng, False, True, "no"), feedforward=pick(rng, False, True, 0))
    if cls is control.FingertipForce:
        kwargs = {"force_feedback": num(rng, 0, 20), "branch_width": num(rng, 1e-4, 1e-2),
                  "dead_band": pick(rng, True, False, None),
                  "holding": pick(rng, None, holding_map(), "map"),
                  "interaction_model": pick(rng, True, False, 2)}
    if cls is control.FingertipImpedance:
        kwargs = {"stiffness": vec(rng, 2, 0, 500), "damping": vec(rng, 2, 0, 5),
                  "force": vec(rng, 2, -1, 1), "velocity_cutoff": num(rng, 1, 50),
                  "force_feedback": num(rng, 0, 20)}
    return Call(cls, (pick(rng, models(), models(), models(), None, hand()),
                      num(rng, 1e-4, 1e-2, 0.85)), kwargs)


@functools.cache
def pinch():
    """A thumb–index grasp of the default hand's pads, its posture, and one good reading."""
    from types import SimpleNamespace

    from exohand.control.grasp import GraspContact

    hx = hand_exo()
    q = {"index": np.radians([0.0, 40.0, 45.0, 25.0]),
         "thumb": np.radians([30.0, 15.0, 0.0, 25.0, 20.0])}
    pads = hx.hand.fingertips_in_hand(q, point="pad")
    centre = 0.5 * (pads["index"] + pads["thumb"])
    contacts = {}
    for f, p in pads.items():
        n = (centre - p) / np.linalg.norm(centre - p)
        contacts[f] = GraspContact(p, n, 0.5 * n)
    meas = SimpleNamespace(
        motor={f: np.zeros(len(hx.modules[f].joint_names)) for f in q},
        exo={f: hx.modules[f].exo_angles(q[f]) for f in q},
        object_force={f: np.zeros(3) for f in q})
    return contacts, q, meas


def t_grasp_controller(rng):
    """HandGraspController: its constructor's checks, then steps from a kept state."""
    from types import SimpleNamespace

    from exohand.control.grasp import HandGraspController

    contacts, q, good = pinch()
    if rng.random() < 0.5:
        kwargs = {"gravity_hand": pick(rng, None, (0.0, 9.81, 0.0), vec(rng, 3, -20, 20, 0.6)),
                  "posture": pick(rng, None, q, {"index": q["index"]}, {"ring": q["index"]},
                                  {"index": vec(rng, 4, -0.5, 1.5)}, "q"),
                  "joint_stiffness": num(rng, 0.0, 1.0), "speed": num(rng, 0.01, 2.0),
                  "close_time": num(rng, 0.0, 2.0), "force_sensor": pick(rng, False, True, 1),
                  "interaction": pick(rng, True, False, "no"), "dt": num(rng, 1e-4, 1e-2),
                  "tangential_stiffness": num(rng, 0.0, 200.0)}
        bad_contact = dict(contacts, index=contacts["index"]._replace(
            normal=vec(rng, 3, -1, 1, 0.3)))
        return Call(HandGraspController,
                    (pick(rng, hand_exo(), hand_exo(), None, hand()),
                     pick(rng, contacts, contacts, contacts, {}, bad_contact,
                          {"ring": contacts["index"]}, "c")), kwargs)
    ctrl = HandGraspController(hand_exo(), contacts, posture=q, gravity_hand=(0.0, 9.81, 0.0),
                               force_sensor=bool(rng.random() < 0.5))
    ctrl.step(good)  # one good step first: there is state to keep
    meas = SimpleNamespace(motor=dict(good.motor), exo=dict(good.exo),
                           object_force=dict(good.object_force))
    f = pick(rng, "index", "thumb")
    field = pick(rng, "motor", "exo", "object_force")
    n = 3 if field == "object_force" else len(hand_exo().modules[f].joint_names)
    getattr(meas, field)[f] = vec(rng, n, -0.5, 0.8, 0.6)
    if rng.random() < 0.1:
        del getattr(meas, field)[f]
    forces = pick(rng, None, None, {"index": vec(rng, 3, -5, 5, 0.6)}, {"ring": np.zeros(3)},
                  {"thumb": np.full(3, 100.0)}, "forces")
    return Call(ctrl.step, (maybe(rng, meas, 0.9),), {"forces": forces}, state=ctrl)


def t_hand_fingers(rng):
    """Hand.from_dimensions(fingers=): some fingers of a scaled hand."""
    fingers = pick(rng, None, ("index",), ("index", "thumb"), (), ("ring",), "index",
                   ("index", 3), [None])
    return Call(eh.Hand.from_dimensions, (), {"hand_length": num(rng, 0.15, 0.22, 0.9),
                                              "fingers": fingers})


def t_motor_limits(rng):
    if rng.random() < 0.4:
        return Call(control.MotorLimits, (pick(rng, (-0.5, 0.6), (0.6, -0.5), (0.0, 0.0),
                                               (NAN, 1.0), "lim", (1e9, 2e9), [-0.1, 0.1]),))
    limits = control.MotorLimits()
    return Call(limits.apply, (vec(rng, 2, -1, 1, 0.8),), {"pi": pick(rng, None, None, "pi")},
                state=limits)


def t_holding(rng):
    from exohand.control.holding import fit_holding, holding_deflections

    which = int(rng.integers(3))
    n = int(rng.integers(0, 20))
    good = np.column_stack([np.linspace(0, 0.6, n), np.linspace(0.1, 0.7, n) ** 2])
    exo = good if rng.random() < 0.7 else vec(rng, 2, -1, 1)
    motor = 0.5 * good if rng.random() < 0.8 else vec(rng, 2, -1, 1)
    if which == 0:
        return Call(fit_holding, (maybe(rng, models(), 0.9), exo, motor))
    if which == 1:
        return Call(holding_deflections, (maybe(rng, models(), 0.9), exo, motor))
    return Call(holding_map().deflection, (num(rng, -0.5, 1.0), num(rng, -0.5, 1.0)))


def t_calibration(rng):
    from exohand.control import calibration as cal

    qe, qf = logs()
    which = int(rng.integers(4))
    a = qe if rng.random() < 0.85 else vec(rng, 2, -1, 1)
    b = qf if rng.random() < 0.85 else pick(rng, qf[:5], qf[:, :1], qf * NAN, "x")
    m = maybe(rng, models(), 0.9)
    if which == 0:
        return Call(cal.identifiability, (m, a, b),
                    {"hand_length": num(rng, 0.17, 0.21, 0.9),
                     "noise": pick(rng, None, num(rng, 0, 0.01)),
                     "max_standard_error": num(rng, 0.01, 1.0, 0.9)})
    if which == 1:  # the full fit is slow: mostly what it refuses
        return Call(cal.calibrate, (m, a, b),
                    {"max_iterations": pick(rng, 0, -1, 10 ** 6, "3", 1),
                     "lengths": pick(rng, None, (0.04, 0.03), (NAN, 0.03), "l")})
    L = models().finger.segment_lengths
    tips = cal._tip_model(np.array([L[0], L[1], 0.0, 0.0, 0.0, 0.0, 0.0]), qf)
    if which == 2:
        return Call(cal.calibrate_fingertip, (m, b, tips if rng.random() < 0.85 else a),
                    {"max_standard_error": num(rng, 0.01, 0.5, 0.9)})
    fit = cal.calibrate_fingertip(models(), qf, tips)
    return Call(cal.fingertip_models, (m, maybe(rng, fit, 0.8)))


# ---------------------------------------------------------------------- task runners
def t_task_run(rng):
    from exohand import tasks
    from exohand.tasks.grasp import run_grasp_task

    which = int(rng.integers(4))
    if which == 0:  # a fingertip path, a few samples
        task = tasks.load("touchscreen_circle").with_samples(int(rng.integers(2, 6)))
        return Call(tasks.run, (task,), {"duration": pick(rng, None, num(rng, 0.5, 5)),
                                         "hand": pick(rng, None, hand(), "hand")})
    if which == 1:  # a testbed protocol: short runs of the cheap ones, any duration
        name = pick(rng, "motor_tracking", "exo_joint_tracking", "fingertip_surface")
        duration = pick(rng, 0.1, num(rng, 0.1, 0.2), 1e-9, 0.0, 1e9, 200.0, NAN, "1")
        if name == "fingertip_surface" and isinstance(duration, float) and duration < 0.4:
            duration = pick(rng, 1e-9, 0.3, 0.45)  # refused: too short to score
        return Call(tasks.run, (name,), {"duration": duration})
    if which == 2:
        return Call(run_grasp_task, (pick(rng, tasks.load("grasp_pinch"), "grasp_pinch", None),),
                    {"samples": pick(rng, 0, -1, 10 ** 6, "2", 2.0), "hand": pick(rng, None,
                                                                                   "h")})
    if rng.random() < 0.3:  # a grasp task takes no duration (its full run is minutes: not here)
        return Call(tasks.run, (tasks.load("grasp_pinch"),), {"duration": 1.0})
    return Call(tasks.run, (pick(rng, 5, None, b"x", "nope", 2.5),),
                {"duration": pick(rng, None, 1.0)})


# ---------------------------------------------------------------------- the command line
@functools.cache
def _scratch() -> str:
    import tempfile

    return tempfile.mkdtemp(prefix="exohand-fuzz-")


def cli_main(argv: list[str]) -> int:
    """``exohand`` on ``argv`` in-process: its exit status; a traceback or a second line of
    error output fails the call (the CLI's promise: exit 2 and one ``exohand: error:`` line)."""
    import contextlib
    import io

    from exohand.cli import main

    err, out = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse's own exits (usage errors, --help)
            code = exc.code
    lines = err.getvalue().strip().splitlines()
    if code == 2 and (len(lines) != 1 or not lines[0].startswith("exohand: error: ")):
        raise AssertionError(f"exit 2 without one error line: {lines[:5]}")
    if code not in (0, 2):
        raise AssertionError(f"exit status {code!r}: {lines[-3:]}")
    return int(code)


def t_cli(rng):
    """A command line; ``reproduce`` and ``view`` always carry a bad option (they would run for
    minutes, or serve until stopped), the others run only tiny valid work."""
    import os

    out = os.path.join(_scratch(), f"out{int(rng.integers(4))}")
    bad_file = os.path.join(_scratch(), "bad.json")
    with open(bad_file, "wb") as fh:
        fh.write(pick(rng, b"{", b"\xff\xfe", b"[]", b'{"a": {}}'))
    value = lambda *good: pick(rng, *good, "nan", "-1", "0", "1e9", "abc", "", "1e-9", "inf")  # noqa: E731
    which = int(rng.integers(8))
    if which == 0:
        argv = ["demo", "--out", out, "--q-deg", *(value("5", "30", "95") for _ in range(4)),
                "--tau", *(value("0", "0.1") for _ in range(4))]
    elif which == 1:
        argv = ["urdf", "--out", pick(rng, out, "", "/proc/x"), "--hand-length",
                value("0.19", "0.2"), "--side", pick(rng, "right", "left", "up")]
    elif which == 2:
        argv = ["exo", "rom", "--finger", pick(rng, "index", "thumb", "ring"), "--grid",
                *(value("2", "3", "1000") for _ in range(int(rng.integers(3, 6)))),
                "--out", out]
    elif which == 3:
        argv = ["exo", "fit", "--finger", pick(rng, "index", "middle"), "--candidates",
                value("1", "2"), "--rounds", value("1"), "--seed", value("0", "3"),
                "--out", out]
    elif which == 4:
        task = pick(rng, "motor_tracking", "exo_joint_tracking", "fingertip_surface",
                    "touchscreen_circle", "nope", bad_file, "grasp_pinch")
        argv = ["run", task, "--out", pick(rng, out, ""), "--no-figures"]
        if task == "touchscreen_circle":
            argv += ["--samples", value("2", "3")]
        elif task == "grasp_pinch":
            argv += ["--samples", pick(rng, "0", "-1", "1000000", "abc", "501")]
        else:
            argv += ["--duration", value("0.1", "0.12", "0.3")]
    elif which == 5:
        argv = ["grasp", pick(rng, "grasp_pinch", "grasp_tripod", "motor_tracking", "x"),
                "--samples", pick(rng, "0", "-5", "2001", "abc"), "--out", out]
    elif which == 6:  # never a valid reproduce: at least one bad or conflicting option
        bad = pick(rng, ["--workers", "0"], ["--workers", "-3"], ["--seeds", "0"],
                   ["--seeds", "1000000000"], ["--quick", "--seeds", "3"], ["--headline"],
                   ["--results", bad_file], ["--markdown", "--results", bad_file],
                   ["--markdown", "--seeds", "1"], ["--out", ""],
                   ["--markdown", "--results", bad_file, "--seeds", "2"])
        argv = ["reproduce", *bad, *pick(rng, [], ["--quick"], ["--no-figures"]),
                *pick(rng, [], ["--out", out])]
        if "--quick" in argv and "--seeds" not in argv and bad[0] in ("--out",):
            argv.remove("--quick")  # (--quick --out '' is still refused: the empty path)
    else:  # never a valid view: it would serve until stopped
        argv = ["view", pick(rng, "pinky", "", "hand"), "--seconds", pick(rng, "-1", "nan",
                                                                           "abc")]
    if rng.random() < 0.1:
        argv.insert(int(rng.integers(len(argv) + 1)), pick(rng, "--bogus", "-", "--out", "--"))
    return Call(cli_main, (argv,))


TARGETS: dict[str, dict[str, Callable]] = {
    "grasp": {"Contact": t_contact, "Contact.moved": t_contact_moved,
              "grasp_matrix": t_grasp_matrix, "cones": t_cone, "friction_margin": t_margin,
              "objects": t_objects, "Mesh": t_mesh, "objects.load": t_load,
              "ObjectSpec": t_object_spec,
              "gravity_wrench": t_gravity_wrench,
              "distribute_forces": t_distribute, "distribute_forces (exo)": t_distribute_exo,
              "ForceQP.solve": t_force_qp, "capacity": t_capacity,
              "force_closure": t_closure, "ferrari_canny": t_ferrari, "quality": t_quality,
              "hand_manipulability": t_manipulability, "plan_grasps": t_plan,
              "plan_sweep": t_plan_sweep, "check_grasp": t_check_grasp},
    "exo.hand_exo": {"HandExo": t_hand_exo_init, "HandExo.maestro": t_hand_exo_maestro,
                     "maps": t_hand_exo_maps, "force chain": t_force_chain},
    "exo.drives": {"JointDrive": t_drive, "maestro_drives/reach": t_drives},
    "hand.hand_ik": {"HandIK.solve": t_hand_ik_solve, "HandIK.touch": t_hand_ik_touch,
                     "HandIK": t_hand_ik_init},
    "hand.Finger.from_model": {"from_model": t_from_model},
    "control": {"step": t_controller_step, "constructors": t_controller_init,
                "MotorLimits": t_motor_limits, "holding": t_holding,
                "calibration": t_calibration, "grasp controller": t_grasp_controller},
    "hand.Hand": {"from_dimensions(fingers=)": t_hand_fingers},
    "tasks": {"run": t_task_run},
    "cli": {"main": t_cli},
}

# Calls that reach C++ solvers with caller-sized problems (Clarabel, qhull, HiGHS, coal,
# placo, MuJoCo): the suite runs these in a subprocess, where an abort is a return code.
NATIVE = ("distribute_forces", "distribute_forces (exo)", "ForceQP.solve", "force_closure",
          "ferrari_canny", "cones", "capacity", "Mesh", "HandIK.solve", "check_grasp")


# ---------------------------------------------------------------------- running one call
def finite(value) -> bool:
    """Whether every number in ``value`` (nested tuples, dicts, NamedTuples, arrays) is finite.

    One documented exception: a :class:`~exohand.grasp.Capacity` of ``inf`` kg, which is the
    answer when nothing bounds the mass (no exo, an unbounded human budget) — then its range
    ends at ``inf`` too; never NaN, never −inf, and a finite lower end.
    """
    if value is None or isinstance(value, (str, bytes, bool, np.bool_)):
        return True
    if isinstance(value, grasp.Capacity):
        m, r = value.mass, value.range
        if math.isnan(m) or m < 0.0 or (r is None and m != 0.0):
            return False
        if r is not None and not (math.isfinite(r[0]) and 0.0 <= r[0] <= r[1]
                                  and (math.isfinite(r[1]) or m == math.inf)):
            return False
        return math.isfinite(m) or (r is not None and r[1] == math.inf)
    if isinstance(value, (int, float, np.number)):
        return math.isfinite(float(value))
    if isinstance(value, np.ndarray):
        return value.dtype.kind not in "fc" or bool(np.isfinite(value).all())
    if isinstance(value, dict):
        return all(finite(v) for v in value.values())
    if isinstance(value, (tuple, list)):
        return all(finite(v) for v in value)
    metrics = getattr(value, "metrics", None)  # task results
    if isinstance(metrics, dict):
        return finite(metrics)
    return True  # models, contacts and other objects


def snapshot(obj, depth: int = 0) -> Any:
    """The numeric state of a stateful object (controllers, ForceQP, HandIK, MotorLimits)."""
    from exohand.hand.hand_ik import HandIK

    if isinstance(obj, HandIK):
        return {"q": np.array(obj._robot.state.q, dtype=float)}
    if isinstance(obj, grasp.ForceQP):
        # the kept maps of the last posture (and their key), and what each kept Clarabel
        # solver was last given: an error must leave the next solve where the last one was
        maps = obj._maps
        out = {"key": obj._maps_key,
               "maps": None if maps is None else {k: np.array(v, dtype=float) for k, v in
                                                  zip(("M", "c", "lo", "hi"), maps[:4],
                                                      strict=True)}}
        for name in ("_least", "_max_t", "_scale"):
            program = getattr(obj, name)
            out[name] = None if program is None else {
                "P": None if program.P_last is None else np.array(program.P_last),
                "q": None if program.q_last is None else np.array(program.q_last),
                "solver": program.solver is not None}
        return out
    out = {}
    for key, value in vars(obj).items():
        if isinstance(value, (control.ExoMaps, control.controllers._Table)):
            continue  # shared tables (and ExoMaps' one-entry memo of a pure function)
        if type(value).__module__ == "exohand.control.controllers" and depth < 3:
            out[key] = snapshot(value, depth + 1)
        elif isinstance(value, (float, int, tuple, list, np.ndarray)) or value is None:
            out[key] = copy.deepcopy(value)
    return out


def same(a, b) -> bool:
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if a is None or b is None or isinstance(a, bytes):
        return a == b
    try:
        return np.array_equal(np.asarray(a, dtype=float), np.asarray(b, dtype=float),
                              equal_nan=True)
    except (TypeError, ValueError):
        return repr(a) == repr(b)


def draw(module: str, name: str, seed: int) -> Call:
    """The call target ``name`` of ``module`` draws for ``seed`` (the same in any process)."""
    return TARGETS[module][name](np.random.default_rng([seed, _key(module, name)]))


def _key(module: str, name: str) -> int:
    # A stable number per target (str hashes change with PYTHONHASHSEED).
    return int.from_bytes(f"{module}/{name}".encode(), "little") % (2 ** 63)


def run_call(call: Call) -> tuple[str, str]:
    """Make the call; return its category (see the module notes) and a detail for failures."""
    before = None if call.state is None else snapshot(call.state)
    start = time.monotonic()
    try:
        out = call.fn(*call.args, **call.kwargs)
    except eh.ExohandError as exc:
        if time.monotonic() - start > HANG_SECONDS:
            return "hang", f"{time.monotonic() - start:.0f} s, then {exc}"
        if before is not None and not same(before, snapshot(call.state)):
            return "state", f"{type(exc).__name__}: {exc}"
        return "typed", ""
    except Exception as exc:  # noqa: BLE001 - sorting every outcome is the point
        return "untyped", f"{type(exc).__name__}: {exc}"
    if time.monotonic() - start > HANG_SECONDS:
        return "hang", f"{time.monotonic() - start:.0f} s"
    if not finite(out):
        return "nonfinite", repr(out)[:300]
    return "ok", ""


def describe(call: Call) -> str:
    name = getattr(call.fn, "__qualname__", repr(call.fn))
    return f"{name}(*{_short(call.args)}, **{_short(call.kwargs)})"


def _short(x) -> str:
    import reprlib

    r = reprlib.Repr()
    r.maxstring, r.maxother, r.maxlist, r.maxdict = 40, 60, 6, 8
    return r.repr(x)
