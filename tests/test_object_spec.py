"""ObjectSpec (exohand.types): a grasp object as plain data for a physics plant."""

import numpy as np
import pytest

import exohand as eh
from exohand import grasp
from exohand.grasp.objects import from_spec
from exohand.models.objects import mesh_path
from exohand.types import SHAPES, ObjectSpec

PRIMITIVES = [grasp.Sphere(radius=0.021, mass=0.05),
              grasp.Cylinder(radius=0.015, length=0.07, mass=0.08),
              grasp.Box(size=(0.04, 0.02, 0.06), mass=0.1),
              grasp.Ellipsoid(radii=(0.02, 0.03, 0.015), mass=0.04),
              grasp.Capsule(radius=0.012, length=0.05, mass=0.03)]


@pytest.mark.parametrize("obj", PRIMITIVES, ids=lambda o: type(o).__name__)
def test_every_primitive_round_trips(obj):
    spec = obj.spec(friction=0.7)
    assert spec.shape == type(obj).__name__.lower() and spec.mesh_path is None
    assert len(spec.size) == len(SHAPES[spec.shape]) and spec.friction == 0.7
    assert spec.mass == obj.mass
    np.testing.assert_array_equal(spec.com, obj.com)
    np.testing.assert_array_equal(spec.inertia, obj.inertia)
    assert from_spec(spec) == obj  # the same dimensions and mass, exactly
    assert from_spec(spec).spec(friction=0.7) == spec


@pytest.mark.parametrize("obj", PRIMITIVES, ids=lambda o: type(o).__name__)
def test_sizes_are_mujocos(obj):
    """A MuJoCo geom of the spec's type and size, with the spec's mass, has the spec's inertia:
    the sizes are MuJoCo's radii and half lengths (full lengths would give other moments)."""
    mujoco = pytest.importorskip("mujoco")
    spec = obj.spec(friction=0.5)
    ms = mujoco.MjSpec()
    body = ms.worldbody.add_body(name="object")
    body.add_freejoint()
    geom = body.add_geom(name="object")
    geom.type = getattr(mujoco.mjtGeom, f"mjGEOM_{spec.shape.upper()}")
    geom.size = [*spec.size, 0.0, 0.0][:3]
    geom.mass = spec.mass
    model = ms.compile()
    # MuJoCo keeps principal moments (the body frame on the principal axes).
    np.testing.assert_allclose(np.sort(model.body_inertia[1]), np.linalg.eigvalsh(spec.inertia),
                               rtol=1e-9)
    assert model.body_mass[1] == pytest.approx(spec.mass)


def test_a_mesh_read_as_is_round_trips_through_its_file():
    mesh = grasp.Mesh.from_file(mesh_path("egg"), mass=0.06)
    spec = mesh.spec(friction=0.4)
    assert spec.shape == "mesh" and spec.size == () and spec.mesh_path == str(mesh_path("egg"))
    back = from_spec(spec)
    np.testing.assert_array_equal(back.vertices, mesh.vertices)
    np.testing.assert_array_equal(back.faces, mesh.faces)
    assert back.mass == mesh.mass
    np.testing.assert_array_equal(back.com, mesh.com)
    np.testing.assert_array_equal(back.inertia, mesh.inertia)


@pytest.mark.parametrize(("ext", "rtol"), [("obj", 1e-12), ("ply", 1e-6)])  # PLY: float32
def test_a_scaled_mesh_is_written_in_the_object_frame(tmp_path, ext, rtol):
    """A mesh read with a scale has no object-frame file: spec() says so, and with mesh_path
    writes one, which reads back as the same solid."""
    mesh = grasp.Mesh.from_file(mesh_path("egg"), mass=0.06, scale=2.0)
    with pytest.raises(eh.InvalidInputError, match="with a scale or pose: no file holds"):
        mesh.spec(friction=0.4)
    spec = mesh.spec(friction=0.4, mesh_path=tmp_path / f"egg.{ext}")
    back = from_spec(spec)
    assert back.mass == mesh.mass
    np.testing.assert_allclose(back.vertices, mesh.vertices, rtol=0.0, atol=rtol * 0.06)
    np.testing.assert_allclose(back.volume, mesh.volume, rtol=rtol)
    np.testing.assert_allclose(back.inertia, mesh.inertia, rtol=0.0,
                               atol=rtol * float(np.max(mesh.inertia)))


@pytest.mark.parametrize("ext", ["stl", "ply"])
def test_a_mesh_away_from_its_frames_origin_round_trips_through_float32_files(tmp_path, ext):
    """STL and PLY keep float32 vertices: a box 5-10 cm from its frame's origin reads back
    with its centre of mass 1.7e-9 m off, which from_spec takes as rounding (it refused it
    against 1e-9 m before)."""
    box = grasp.Box(size=(0.05, 0.05, 0.08), mass=0.2)
    v, f = box.surface_mesh()
    mesh = grasp.Mesh(v + [0.05, 0.05, 0.05], f, mass=0.2)
    back = from_spec(mesh.spec(friction=0.5, mesh_path=tmp_path / f"box.{ext}"))
    np.testing.assert_allclose(back.com, mesh.com, rtol=0.0, atol=1e-8)
    # and a spec whose centre of mass is 1 µm off is still refused
    spec = mesh.spec(friction=0.5, mesh_path=tmp_path / f"box2.{ext}")
    moved = ObjectSpec("mesh", (), spec.mesh_path, mass=spec.mass,
                       com=np.asarray(spec.com) + [1e-6, 0.0, 0.0], inertia=spec.inertia,
                       friction=0.5)
    with pytest.raises(eh.InvalidInputError, match="uniform density"):
        from_spec(moved)


def test_a_mesh_from_arrays_needs_a_path(tmp_path):
    box = grasp.Mesh(*grasp.Box(size=(0.02, 0.03, 0.04), mass=0.1).surface_mesh(), mass=0.1)
    with pytest.raises(eh.InvalidInputError, match="was built from arrays"):
        box.spec(friction=0.5)
    with pytest.raises(eh.InvalidInputError, match="mesh files must be one of"):
        box.spec(friction=0.5, mesh_path=tmp_path / "box.dae")


def test_from_spec_refuses_what_a_grasp_object_cannot_carry():
    spec = grasp.Sphere(radius=0.02, mass=0.05).spec(friction=0.5)
    shifted = ObjectSpec("sphere", spec.size, mass=spec.mass, com=[0.0, 0.0, 0.01],
                         inertia=spec.inertia, friction=0.5)
    with pytest.raises(eh.InvalidInputError, match="a grasp object has uniform density"):
        from_spec(shifted)
    with pytest.raises(eh.InvalidInputError, match="spec must be an exohand.types.ObjectSpec"):
        from_spec({"shape": "sphere"})


GOOD = {"mass": 0.1, "com": np.zeros(3), "inertia": np.diag([1e-5, 1e-5, 1.5e-5]),
        "friction": 0.5}


@pytest.mark.parametrize(("args", "fields", "message"), [
    (("cone", (0.1,)), {}, "unknown shape 'cone'"),
    (("sphere", (0.1, 0.2)), {}, r"size of a sphere must be \(radius\) \[m\], got 2 values"),
    (("box", (0.1, 0.1, -0.1)), {}, r"size \(half_z\) must be a finite number > 0"),
    (("cylinder", (0.1, float("nan"))), {}, "size contains NaN or inf"),
    (("capsule", "ab"), {}, "size must be a tuple of 2 lengths"),
    (("mesh", ()), {}, "a mesh needs mesh_path"),
    (("mesh", (0.1,), "x.obj"), {}, "the mesh's size is its file's"),
    (("sphere", (0.1,), "x.obj"), {}, "mesh_path is for shape 'mesh' only"),
    (("sphere", (0.1,)), {"mass": 0.0}, "mass must be a finite number > 0"),
    (("sphere", (0.1,)), {"com": [0.0, 0.0]}, r"com must have shape \(3,\)"),
    (("sphere", (0.1,)), {"inertia": np.eye(2)}, r"inertia must have shape \(3, 3\)"),
    (("sphere", (0.1,)), {"inertia": [[1, 0.1, 0], [0, 1, 0], [0, 0, 1]]},
     "inertia must be symmetric"),
    (("sphere", (0.1,)), {"inertia": np.diag([1.0, 1.0, 3.0])},
     "each at most the sum of the other two"),
    (("sphere", (0.1,)), {"inertia": np.diag([1.0, 1.0, -1.0])}, "principal moments > 0"),
    (("sphere", (0.1,)), {"friction": -0.1}, "friction must be a finite number >= 0"),
])
def test_bad_specs_are_refused_with_the_field_named(args, fields, message):
    with pytest.raises(eh.InvalidInputError, match=message):
        ObjectSpec(*args, **(GOOD | fields))


def test_a_spec_is_frozen_plain_data():
    spec = ObjectSpec("box", (0.01, 0.02, 0.03), **GOOD)
    assert spec.size == (0.01, 0.02, 0.03) and isinstance(spec.size[0], float)
    with pytest.raises(AttributeError):
        spec.mass = 1.0
    with pytest.raises(ValueError, match="read-only"):
        spec.inertia[0, 0] = 1.0
    assert spec == ObjectSpec("box", [0.01, 0.02, 0.03], **GOOD)
    assert spec != ObjectSpec("box", (0.01, 0.02, 0.03), **(GOOD | {"friction": 0.6}))
