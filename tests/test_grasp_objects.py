"""Grasped objects of any shape (issue 20): mass properties, meshes, distances, the object set."""

import math

import numpy as np
import pytest
import trimesh

import exohand as eh
from exohand import grasp
from exohand.grasp import objects
from exohand.models.objects import OBJECTS
from tests._solids import l_prism

RHO = 1200.0  # [kg/m³]


def closed_forms(obj):
    """(volume [m³], inertia diagonal about the com [kg m²]) written out here, independently."""
    name = type(obj).__name__
    if name == "Sphere":
        r = obj.radius
        V = 4 / 3 * math.pi * r ** 3
        return V, [0.4 * RHO * V * r ** 2] * 3
    if name == "Cylinder":
        r, L = obj.radius, obj.length
        V = math.pi * r ** 2 * L
        m = RHO * V
        return V, [m * (3 * r ** 2 + L ** 2) / 12] * 2 + [m * r ** 2 / 2]
    if name == "Box":
        a, b, c = obj.size
        m = RHO * a * b * c
        return a * b * c, [m * (b * b + c * c) / 12, m * (a * a + c * c) / 12,
                           m * (a * a + b * b) / 12]
    if name == "Ellipsoid":
        a, b, c = obj.radii
        V = 4 / 3 * math.pi * a * b * c
        m = RHO * V
        return V, [m * (b * b + c * c) / 5, m * (a * a + c * c) / 5, m * (a * a + b * b) / 5]
    r, L = obj.radius, obj.length  # capsule: a cylinder and two hemispheres (parallel axes)
    mc, ms = RHO * math.pi * r ** 2 * L, RHO * 4 / 3 * math.pi * r ** 3
    hemi = ms / 2
    d = L / 2 + 3 * r / 8  # a hemisphere's com from the centre
    side = mc * (3 * r ** 2 + L ** 2) / 12 + 2 * (hemi * 83 / 320 * r ** 2 + hemi * d ** 2)
    return math.pi * r ** 2 * L + 4 / 3 * math.pi * r ** 3, [side, side,
                                                               mc * r ** 2 / 2 + 0.4 * ms * r ** 2]


PRIMITIVES = [grasp.Sphere(radius=0.021, density=RHO),
              grasp.Cylinder(radius=0.015, length=0.07, density=RHO),
              grasp.Box(size=(0.04, 0.02, 0.06), density=RHO),
              grasp.Ellipsoid(radii=(0.02, 0.03, 0.015), density=RHO),
              grasp.Capsule(radius=0.012, length=0.05, density=RHO)]


@pytest.mark.parametrize("obj", PRIMITIVES, ids=lambda o: type(o).__name__)
def test_primitive_mass_properties_are_the_closed_forms(obj):
    V, diag = closed_forms(obj)
    assert obj.volume == pytest.approx(V, rel=1e-12)
    assert obj.mass == pytest.approx(RHO * V, rel=1e-12)
    np.testing.assert_allclose(obj.inertia, np.diag(diag), rtol=1e-12, atol=0)
    np.testing.assert_array_equal(obj.com, np.zeros(3))
    # and a fine triangulation of its surface, integrated by trimesh, agrees to 1e-3
    if type(obj).__name__ in ("Sphere", "Ellipsoid"):
        m = trimesh.creation.icosphere(subdivisions=5, radius=1.0)
        m.apply_scale(obj.radii if hasattr(obj, "radii") else obj.radius)
    elif type(obj).__name__ == "Cylinder":
        m = trimesh.creation.cylinder(radius=obj.radius, height=obj.length, sections=256)
    elif type(obj).__name__ == "Box":
        m = trimesh.creation.box(extents=obj.size)
    else:
        m = trimesh.creation.capsule(height=obj.length, radius=obj.radius,
                                     count=[128, 128]).convex_hull  # (its poles repeat)
    mesh = grasp.Mesh(m.vertices, m.faces, density=RHO)
    assert mesh.mass == pytest.approx(obj.mass, rel=1e-3)
    np.testing.assert_allclose(np.diag(mesh.inertia), diag, rtol=1e-3)
    assert np.max(np.abs(mesh.com)) < 1e-9


def test_a_triangulated_sphere_has_the_sphere_s_mass_properties():
    r = 0.03
    m = trimesh.creation.icosphere(subdivisions=5, radius=r)
    shift = np.array([0.01, -0.02, 0.005])
    mesh = grasp.Mesh(m.vertices + shift, m.faces, density=RHO)
    sphere = grasp.Sphere(radius=r, density=RHO)
    assert mesh.mass == pytest.approx(sphere.mass, rel=1e-3)
    np.testing.assert_allclose(mesh.com, shift, atol=1e-3 * r)
    np.testing.assert_allclose(mesh.inertia, sphere.inertia, rtol=1e-3,
                               atol=1e-3 * sphere.inertia[0, 0])
    given = grasp.Mesh(m.vertices, m.faces, mass=0.2)
    assert given.mass == 0.2 and given.density == pytest.approx(0.2 / given.volume)
    np.testing.assert_allclose(given.inertia, 0.4 * 0.2 * r ** 2 * np.eye(3), rtol=1e-3,
                               atol=1e-9)


def test_meshes_that_are_not_solids_are_refused(tmp_path):
    m = trimesh.creation.icosphere(subdivisions=2, radius=0.02)
    with pytest.raises(eh.InvalidInputError, match="is not watertight"):
        grasp.Mesh(m.vertices, m.faces[1:], density=RHO)
    flipped = np.array(m.faces)
    flipped[0] = flipped[0][::-1]
    with pytest.raises(eh.InvalidInputError, match="wound inconsistently"):
        grasp.Mesh(m.vertices, flipped, density=RHO)
    flat = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.3, 0.3, 0.0]]) * 0.01
    faces = np.array([[0, 1, 2], [0, 2, 3], [2, 1, 3], [1, 0, 3]])
    with pytest.raises(eh.InvalidInputError, match="has no volume"):
        grasp.Mesh(flat, faces, density=RHO)
    inside_out = grasp.Mesh(m.vertices, m.faces[:, ::-1], density=RHO)  # turned, not refused
    assert inside_out.volume > 0 and inside_out.signed_distance([0, 0, 0]) < 0
    with pytest.raises(eh.InvalidInputError, match="exactly one of mass="):
        grasp.Mesh(m.vertices, m.faces)
    with pytest.raises(eh.InvalidInputError, match="exactly one of mass="):
        grasp.Sphere(radius=0.02, mass=0.1, density=RHO)
    with pytest.raises(eh.InvalidInputError, match="exactly one of mass="):
        grasp.Sphere(radius=0.02)
    path = tmp_path / "open.stl"
    trimesh.Trimesh(m.vertices, m.faces[1:]).export(path)
    with pytest.raises(eh.InvalidInputError, match="open: .*not watertight|is not watertight"):
        grasp.Mesh.from_file(path, density=RHO)
    with pytest.raises(eh.InvalidInputError, match="mesh files must be one of"):
        grasp.Mesh.from_file(tmp_path / "x.dae", density=RHO)


@pytest.mark.parametrize("ext", ["obj", "stl", "ply"])
def test_from_file_reads_every_format_with_scale_and_pose(tmp_path, ext):
    m = trimesh.creation.box(extents=(40.0, 20.0, 10.0))  # in mm
    path = tmp_path / f"box.{ext}"
    m.export(path)
    pose = np.eye(4)
    pose[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]  # 90° about z
    pose[:3, 3] = [0.01, 0.0, 0.0]
    mesh = grasp.Mesh.from_file(path, scale=1e-3, mass=0.05, pose=pose)
    assert mesh.volume == pytest.approx(8e-6, rel=1e-9)
    np.testing.assert_allclose(mesh.com, [0.01, 0.0, 0.0], atol=1e-12)
    box = grasp.Box(size=(0.02, 0.04, 0.01), mass=0.05)  # the box turned by the pose
    np.testing.assert_allclose(mesh.inertia, box.inertia, rtol=1e-9, atol=1e-15)
    assert mesh.name == "box" and mesh.source == str(path)


def test_closest_points_and_signed_distances(rng):
    """Every object: the nearest point is on the surface (a step along the inward normal goes
    in, one against it out), and the signed distance is |p − point| with the right sign."""
    shapes = PRIMITIVES + [objects.load("mug"), objects.load("egg")]
    for obj in shapes:
        for p in rng.normal(size=(60, 3)) * 0.04:
            point, normal = obj.closest(p)
            assert abs(np.linalg.norm(normal) - 1.0) < 1e-12
            d = obj.signed_distance(p)
            assert abs(abs(d) - np.linalg.norm(p - point)) < 1e-9
            assert obj.signed_distance(point + 1e-5 * normal) < 0 < obj.signed_distance(
                point - 1e-5 * normal) or type(obj).__name__ in ("Box", "Cylinder")
    # a mesh of a sphere against the sphere: distances within the triangulation's sag
    m = trimesh.creation.icosphere(subdivisions=4, radius=0.03)
    mesh, sphere = grasp.Mesh(m.vertices, m.faces, density=RHO), grasp.Sphere(radius=0.03,
                                                                             density=RHO)
    for p in rng.normal(size=(200, 3)) * 0.03:
        assert abs(mesh.signed_distance(p) - sphere.signed_distance(p)) < 1e-4
    mug = objects.load("mug")
    assert mug.signed_distance([0.0, 0.0, 0.05]) == pytest.approx(0.036, abs=1e-4)  # the cavity
    assert mug.signed_distance([0.038, 0.0, 0.05]) == pytest.approx(-0.002, abs=1e-6)  # wall


def test_the_object_set():
    """At least 10 everyday objects made from documented dimensions, 2 of them mesh files;
    every number has a source, [R] or [E]; each loads through grasp.objects.load."""
    assert len(OBJECTS) >= 10
    meshes = [n for n, o in OBJECTS.items() if "mesh" in o]
    assert len(meshes) >= 2
    for name, spec in OBJECTS.items():
        obj = grasp.objects.load(name)
        assert isinstance(obj, grasp.GraspObject)
        assert obj.mass == pytest.approx(spec["mass_kg"], rel=1e-12)
        keys = set(spec["sources"])
        assert "mass" in keys and keys - {"mass"}, name
        for text in spec["sources"].values():
            assert text.startswith(("[R]", "[E]")), (name, text)
        assert 50.0 < obj.density < 20000.0, (name, obj.density)  # hollow balls to metal
    mug = grasp.objects.load("mug")
    assert isinstance(mug, grasp.Mesh) and mug.com[2] > 0.03  # the handle and walls: up, +x
    assert grasp.objects.load("mug", mass=0.4).mass == 0.4
    with pytest.raises(eh.InvalidInputError, match="unknown object 'cup'"):
        grasp.objects.load("cup")
    for name in meshes:  # small files
        from exohand.models.objects import mesh_path

        assert mesh_path(name).stat().st_size < 200_000


@pytest.mark.regeneration
def test_the_mesh_files_are_what_their_script_writes(tmp_path):
    pytest.importorskip("manifold3d")
    from exohand.models.objects import FOLDER
    from exohand.models.objects.meshes import write_meshes

    for path in write_meshes(tmp_path):
        assert path.read_bytes() == (FOLDER / path.name).read_bytes(), path.name


def test_one_collision_geometry_shared_by_planner_and_ik(hand):
    """The object's coal shape is built once; the IK's placo obstacle is that same object."""
    from exohand.hand.hand_ik import OBSTACLE, HandIK

    egg = objects.load("egg")
    assert egg.collision_geometry() is egg.collision_geometry()
    T = np.eye(4)
    T[:3, 3] = [0.09, 0.06, 0.01]
    ik = HandIK(hand, obstacle=egg, obstacle_pose=T)
    geoms = [g for g in ik._robot.collision_model.geometryObjects
             if g.name.startswith(f"{OBSTACLE}_")]
    # the egg is convex: its own vertices as coal's polytope
    assert len(geoms) == 1 and geoms[0].geometry.num_points == len(egg.vertices)
    # the mesh's distance query keeps its coal shapes alive (it once held a collected point
    # sphere: garbage in its swept-sphere radius, "Swept-sphere radius not yet supported")
    import gc

    gc.collect()
    for p in np.random.default_rng(0).normal(size=(200, 3)) * 0.04:
        egg.closest(p)


def test_a_convex_mesh_collides_as_a_signed_polytope_a_concave_one_as_its_triangles():
    """The egg's coal shape gives the triangles' distance where apart (to GJK's tolerance) and
    a negative one inside, where the triangle soup's is unsigned; the mug keeps its BVH."""
    import coal

    from exohand.grasp.objects import _bvh

    egg, mug = objects.load("egg"), objects.load("mug")
    assert egg.convex and not mug.convex
    assert isinstance(mug.collision_geometry(), coal.BVHModelOBBRSS)
    soup = _bvh(egg.vertices, egg.faces)
    ball = coal.Sphere(0.002)
    rng = np.random.default_rng(3)
    apart = inside = 0
    for p in rng.uniform(-0.04, 0.04, size=(300, 3)):
        T = coal.Transform3s(np.eye(3), p)
        d = [coal.distance(ball, T, shape, coal.Transform3s(), coal.DistanceRequest(),
                           coal.DistanceResult()) for shape in (egg.collision_geometry(), soup)]
        sd = egg.signed_distance(p) - 0.002  # the ball's own gap, from the exact point query
        if sd > 1e-4:
            apart += 1
            assert abs(d[1] - sd) < 1e-12  # the BVH: the point query's own triangles
            # the polytope: GJK stops within its tolerance (coal's gjk_tolerance, 1e-6;
            # 2e-9 m measured at most here)
            assert abs(d[0] - d[1]) < coal.DistanceRequest().gjk_tolerance
        elif sd < -0.004:  # wholly inside, 2 mm deeper than its radius
            inside += 1
            assert d[0] < -0.002 and d[1] > 0.0
    assert apart > 50 and inside > 20


def test_an_ellipsoids_nearest_point_to_its_centre_is_finite_and_on_it():
    """At and about the centre (round-off sized offsets) the nearest point is the shortest
    axis's end, finite and on the surface (it was inf and NaN at 1e-21 m, 0.8 mm off at
    1e-15 m); further out the root finder's answer stays on the surface to 1e-6."""
    radii = np.array([0.03, 0.02, 0.01])
    e = grasp.Ellipsoid(radii=tuple(radii), mass=0.1)
    rng = np.random.default_rng(2)
    for d in (0.0, 1e-21, 1e-15, 1e-10, 1e-7, 1e-5):
        for _ in range(20):
            u = rng.normal(size=3)
            p, n = e.closest(d * u / np.linalg.norm(u))
            assert np.all(np.isfinite(p)) and np.all(np.isfinite(n))
            assert abs(float(np.sum((p / radii) ** 2)) - 1.0) < 1e-6, d
            assert np.linalg.norm(p) == pytest.approx(0.01, abs=2e-8), d  # the shortest axis


def test_zero_area_and_repeated_triangles_are_not_holes():
    """A closed mesh with a degenerate triangle and a repeated one (as STL exports have)
    is the same solid as without them (it was refused as "not watertight")."""
    trimesh = pytest.importorskip("trimesh")
    ico = trimesh.creation.icosphere(subdivisions=2, radius=0.02)
    clean = grasp.Mesh(ico.vertices, ico.faces, mass=0.1)
    faces = np.vstack([ico.faces, [[0, 0, 1]], ico.faces[:1]])
    dirty = grasp.Mesh(ico.vertices, faces, mass=0.1)
    np.testing.assert_array_equal(dirty.faces, clean.faces)
    np.testing.assert_array_equal(dirty.inertia, clean.inertia)
    with pytest.raises(eh.InvalidInputError, match="not watertight"):  # a real hole still is
        grasp.Mesh(ico.vertices, ico.faces[1:], mass=0.1)


def _inside_convex(V, F, p, tol=1e-9) -> bool:
    """Whether ``p`` is inside the convex polyhedron (V, F, outward faces): every face's plane."""
    A, B, C = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    n = np.cross(B - A, C - A)
    keep = np.linalg.norm(n, axis=1) > 1e-14  # (a degenerate triangle has no plane)
    return bool((np.einsum("ij,ij->i", n[keep], p - A[keep]) <= tol).all())


def test_a_non_convex_mesh_goes_to_mujoco_as_convex_pieces_that_keep_its_holes():
    """The mug's CoACD pieces: convex, covering the solid, off it by at most 1.2 mm, and not
    filling the cavity or the handle's hole (its hull, MuJoCo's own choice, fills both)."""
    from exohand.grasp.physics import _spec

    mug, egg = objects.load("mug"), objects.load("egg")
    ((V, F),) = egg.convex_pieces()  # a convex mesh: itself
    assert V is egg.vertices and F is egg.faces
    pieces = mug.convex_pieces()
    assert 2 <= len(pieces) <= 100
    for V, F in pieces:
        m = trimesh.Trimesh(V, F, process=False)
        assert m.is_watertight and m.volume > 0.0
        assert m.convex_hull.volume == pytest.approx(m.volume, rel=1e-6)  # convex
    rng = np.random.default_rng(0)
    lo, hi = mug.vertices.min(axis=0), mug.vertices.max(axis=0)
    inside = [p for p in rng.uniform(lo, hi, size=(3000, 3)) if mug.signed_distance(p) < -1e-4]
    assert len(inside) > 300
    for p in inside:  # the union covers the solid
        assert any(_inside_convex(V, F, p) for V, F in pieces)
    worst = max(mug.signed_distance(p) for V, F in pieces
                for p in trimesh.sample.sample_surface(trimesh.Trimesh(V, F), 300, seed=1)[0])
    assert 0.0 < worst < 1.2e-3  # outside the mesh only where a piece bridges a concavity
    hull = mug._mesh.convex_hull
    d = OBJECTS["mug"]["dimensions"]
    holes = [(0.0, 0.0, 0.5 * d["height_m"]),  # the cavity
             (d["radius_m"] + d["handle_radius_m"] - d["handle_thickness_m"], 0.0,
              0.5 * d["height_m"])]  # the handle's hole (its torus's centre)
    for p in holes:
        assert mug.signed_distance(p) > 0.004  # outside the solid, well clear of it
        assert _inside_convex(np.asarray(hull.vertices), np.asarray(hull.faces), p)
        assert not any(_inside_convex(V, F, p) for V, F in pieces)
    # the physics check's model: one mesh geom per piece on the object's body
    hand = eh.Hand.default()
    model = _spec(hand, mug, [0.0, 0.0, -9.81], [grasp.Contact([0, 0, 0], [0, 0, 1], mu=0.5)]
                  ).compile()
    body = model.body("object").id
    geoms = np.flatnonzero(model.geom_bodyid == body)
    assert len(geoms) == len(pieces)
    for field in ("geom_contype", "geom_conaffinity", "geom_condim", "geom_friction",
                  "geom_solref", "geom_solimp", "geom_margin", "geom_priority"):
        values = getattr(model, field)[geoms]
        assert (values == values[0]).all(), field  # every piece collides as the first
    assert model.body_mass[body] == pytest.approx(mug.mass, rel=1e-12)  # the object's own
    assert np.allclose(model.body_ipos[body], mug.com, atol=1e-12)
    assert np.allclose(np.sort(model.body_inertia[body]), np.sort(np.linalg.eigvalsh(
        mug.inertia)), rtol=1e-9)


def test_convex_pieces_are_kept_on_disk(tmp_path, monkeypatch):
    """A damaged cache file is decomposed again and replaced; a second Mesh of the same
    triangles then reads its pieces back instead of decomposing."""
    import coacd

    monkeypatch.setenv("EXOHAND_CACHE_DIR", str(tmp_path))
    V, F = l_prism(0.05)
    path = tmp_path / "pieces" / objects._pieces_file(*_processed(V, F))
    path.parent.mkdir()
    path.write_bytes(b"PK\x03\x04 not a whole zip")  # (a cut-off write, say)
    first = grasp.Mesh(V, F, mass=0.1).convex_pieces()
    assert len(first) >= 2 and [p.name for p in (tmp_path / "pieces").iterdir()] == [path.name]

    def refuse(*args, **kwargs):
        raise AssertionError("decomposed again")

    monkeypatch.setattr(coacd, "run_coacd", refuse)
    again = grasp.Mesh(V, F, mass=0.1).convex_pieces()
    assert len(again) == len(first)
    for (a, b), (c, d) in zip(first, again, strict=True):
        assert np.array_equal(a, c) and np.array_equal(b, d)


def _processed(V, F):
    """The triangles a Mesh keeps of (V, F) (what its pieces' file is named by)."""
    m = grasp.Mesh(V, F, mass=0.1)
    return m.vertices, m.faces


def test_the_mug_ships_its_pieces(tmp_path, monkeypatch):
    """load("mug") reads its convex pieces from the object set, CoACD never run."""
    import coacd

    from exohand.models.objects import FOLDER

    monkeypatch.setenv("EXOHAND_CACHE_DIR", str(tmp_path))  # an empty cache

    def refuse(*args, **kwargs):
        raise AssertionError("decomposed")

    monkeypatch.setattr(coacd, "run_coacd", refuse)
    mug = objects.load("mug")
    pieces = mug.convex_pieces()
    assert len(pieces) == 48
    assert (FOLDER / "pieces" / objects._pieces_file(mug.vertices, mug.faces)).is_file()
    assert not list(tmp_path.iterdir())  # nothing computed, nothing cached


@pytest.mark.regeneration
def test_the_shipped_pieces_are_what_coacd_gives(tmp_path, monkeypatch):
    """write_shipped_pieces reruns CoACD (seeded): the same pieces as the shipped files."""
    from exohand.models.objects import FOLDER

    monkeypatch.setenv("EXOHAND_CACHE_DIR", str(tmp_path / "cache"))
    written = objects.write_shipped_pieces(tmp_path / "pieces")  # (CoACD run anew)
    assert sorted(p.name for p in written) == sorted(
        p.name for p in (FOLDER / "pieces").glob("*.npz"))  # one file per mesh, none stale
    for path in written:
        with np.load(path) as new, np.load(FOLDER / "pieces" / path.name) as shipped:
            assert sorted(new.files) == sorted(shipped.files)
            for key in new.files:
                assert np.array_equal(new[key], shipped[key]), key


def test_the_objects_norm_is_numpys_bit_for_bit():
    """objects._norm (the distance queries' ‖v‖) equals np.linalg.norm exactly, strided views
    included: the searches' answers do not move with it."""
    from exohand.grasp.objects import _norm

    rng = np.random.default_rng(3)
    for n in (2, 3):
        V = rng.normal(size=(2000, n)) * 10.0 ** rng.uniform(-6, 2, (2000, 1))
        assert all(_norm(v) == float(np.linalg.norm(v)) for v in V)
        assert all(_norm(V[:8, j]) == float(np.linalg.norm(V[:8, j])) for j in range(n))


def test_closest_signed_is_closest_and_signed_distance_exactly():
    """The fits' one-query _closest_signed equals closest() and signed_distance() bit for bit
    on every primitive and a mesh (inside, outside, on the surface)."""
    rng = np.random.default_rng(4)
    shapes = [grasp.Sphere(radius=0.02, mass=0.05), grasp.Cylinder(radius=0.015, length=0.06,
              mass=0.05), grasp.Box(size=(0.03, 0.02, 0.05), mass=0.05),
              grasp.Ellipsoid(radii=(0.02, 0.025, 0.03), mass=0.05),
              grasp.Capsule(radius=0.01, length=0.04, mass=0.05), grasp.objects.load("egg")]
    for obj in shapes:
        points = rng.normal(size=(60, 3)) * 0.03
        points[:10] = [obj.closest(p)[0] for p in points[:10]]  # on the surface
        for p in points:
            point, normal, sd = obj._closest_signed(p)
            ref_point, ref_normal = obj.closest(p)
            assert np.array_equal(point, ref_point) and np.array_equal(normal, ref_normal)
            assert sd == obj.signed_distance(p)
