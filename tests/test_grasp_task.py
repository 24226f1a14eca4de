"""Grasp tasks as data: the TOML format, its errors, the pose search and the CLI around it."""

from __future__ import annotations

import math

import numpy as np
import pytest

import exohand as eh
from exohand import grasp, tasks
from exohand.cli import main
from exohand.grasp.task import GraspTask

TRIPOD = eh.assets.task_path("grasp_tripod").read_text(encoding="utf-8")


def _write(tmp_path, text: str):
    path = tmp_path / "task.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_shipped_grasp_tasks_load_in_si():
    pinch, tripod = tasks.load("grasp_pinch"), tasks.load("grasp_tripod")
    assert isinstance(pinch, GraspTask) and isinstance(tripod, GraspTask)
    assert pinch.fingers == ("thumb", "index") and pinch.contact_model == "soft"
    assert tripod.fingers == ("thumb", "index", "middle") and tripod.exo == "full"
    assert tripod.obj.radius == 0.025 and tripod.mass == 0.05 == tripod.obj.mass
    assert tripod.cone == pytest.approx(math.radians(35.0), abs=1e-15)
    assert [o.name for o in tripod.orientations] == ["palm up", "palm sideways", "palm down"]
    for o in tripod.orientations:  # gravity [m/s²] in the hand frame
        assert np.linalg.norm(o.gravity) == pytest.approx(9.81, abs=1e-12)
    np.testing.assert_array_equal(tripod.T_hand_object[:3, 3], [0.09, 0.06, 0.01])


def test_object_rotation_is_urdf_rpy(tmp_path):
    text = TRIPOD.replace('shape = "sphere"\nradius_m = 0.025',
                          'shape = "cylinder"\nradius_m = 0.01\nlength_m = 0.06').replace(
        "position_m = [0.09, 0.06, 0.01]",
        "position_m = [0.09, 0.06, 0.01]\nrotation_deg = [90.0, 0.0, 0.0]")
    task = tasks.load(_write(tmp_path, text))
    # roll 90°: the cylinder's axis (its frame's z) along the hand's −y
    np.testing.assert_allclose(task.T_hand_object[:3, 2], [0.0, -1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(task.T_hand_object[:3, 3], [0.09, 0.06, 0.01], atol=0)


def test_objects_by_name_by_shape_and_from_a_mesh_file(tmp_path):
    """[object] takes a shipped object by name (its mass, or mass_kg), any primitive, or a
    mesh file (relative to the task file)."""
    from exohand import grasp

    base = TRIPOD.replace('shape = "sphere"\nradius_m = 0.025\nmass_kg = 0.05\n', "")
    task = tasks.load(_write(tmp_path, base.replace("[object]\n", '[object]\nname = "egg"\n')))
    assert isinstance(task.obj, grasp.Mesh) and task.mass == pytest.approx(0.0567, rel=1e-3)
    task = tasks.load(_write(tmp_path, base.replace(
        "[object]\n", '[object]\nshape = "capsule"\nradius_m = 0.01\nlength_m = 0.03\n'
        'density_kgpm3 = 1000.0\n')))
    assert isinstance(task.obj, grasp.Capsule)
    from exohand.models.objects import mesh_path

    (tmp_path / "mug.stl").write_bytes(mesh_path("mug").read_bytes())
    task = tasks.load(_write(tmp_path, base.replace(
        "[object]\n", '[object]\nmesh = "mug.stl"\nmass_kg = 0.3\n')))
    assert isinstance(task.obj, grasp.Mesh) and task.obj.mass == 0.3
    with pytest.raises(eh.InvalidInputError, match="needs exactly one of 'name'"):
        tasks.load(_write(tmp_path, base))


def test_object_poses_are_seeded_inside_the_search_box():
    task = tasks.load("grasp_tripod")
    poses = task.object_poses()
    assert len(poses) == task.search_poses == 4
    np.testing.assert_array_equal(poses[0], task.T_hand_object)  # the nominal pose first
    offsets = np.array([T[:3, 3] - task.T_hand_object[:3, 3] for T in poses[1:]])
    assert np.all(np.abs(offsets) <= task.search_half_extent)
    assert np.all(np.abs(offsets) > 0)  # they do move
    for T in poses:
        np.testing.assert_array_equal(T[:3, :3], task.T_hand_object[:3, :3])
    again = task.object_poses()
    for a, b in zip(poses, again, strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize(("edit", "message"), [
    (("exo = \"full\"", "exo = \"half\""), "key 'exo' must be one of: full, built, none"),
    (('fingers = ["thumb", "index", "middle"]', 'fingers = ["thumb", "ring"]'),
     "key 'fingers' names an unknown finger 'ring'; expected some of: index, middle, thumb"),
    (('fingers = ["thumb", "index", "middle"]', 'fingers = ["thumb"]'),
     "key 'fingers' must be a list of two or more distinct finger names"),
    (('fingers = ["thumb", "index", "middle"]', 'fingers = ["thumb", "thumb"]'),
     "key 'fingers' must be a list of two or more distinct finger names"),
    (("radius_m = 0.025\n", ""), "a sphere needs 'object.radius_m'"),
    (("radius_m = 0.025\n", "radius_m = 0.025\nsize_m = [0.01, 0.01, 0.01]\n"),
     "'object.size_m' does not apply to a sphere"),
    (("radius_m = 0.025", "radius_m = -0.025"), "key 'object.radius_m' must be a number > 0"),
    (("mass_kg = 0.05", "mass_kg = nan"), "key 'object.mass_kg' must be a number > 0"),
    (("friction_coefficient = 0.8", "friction_coefficient = -1"),
     "key 'object.friction_coefficient' must be a number >= 0"),
    (("poses = 4", "poses = 0"), "key 'search.poses' must be an integer >= 1"),
    (("cone_deg = 35", "cone_deg = 120"), "key 'planner.cone_deg' must be a number in (0, 90]"),
    (("seed = 0", "sed = 0"), "unknown key 'planner.sed' in [planner]; expected one of: "
                              "cone_deg, human_budget_Nm, keep, samples, seed"),
    (("gravity_mps2 = [0.0, 9.81, 0.0]", "gravity_mps2 = [0.0, 0.0, 0.0]"),
     "key 'orientation[2].gravity_mps2' must be gravity in the hand frame"),
    (("gravity_mps2 = [0.0, 9.81, 0.0]", "gravity_mps2 = [0.0, 1.0, 0.0]"),
     "key 'orientation[2].gravity_mps2' must be gravity in the hand frame"),
    (("gravity_mps2 = [0.0, 9.81, 0.0]", "gravity_mps2 = [0.0, 31.0, 0.0]"),
     "key 'orientation[2].gravity_mps2' must be gravity in the hand frame"),
    (("gravity_mps2 = [0.0, 9.81, 0.0]", "gravity = [0.0, 1.0, 0.0]"),
     "unknown key 'orientation[2].gravity' in [orientation[2]]; expected one of: "
     "gravity_mps2, name"),
    (("friction_coefficient = 0.8", "friction_coefficient = 10.5"),
     "key 'object.friction_coefficient' must lie in [0, 10]"),
    (('name = "palm down"', 'name = "palm up"'), "orientation names must be distinct"),
    (("position_m = [0.09, 0.06, 0.01]", "position_m = [0.09, 0.06]"),
     "key 'pose.position_m' must be a list of 3 numbers"),
])
def test_bad_grasp_tasks_name_the_key_and_the_allowed_form(tmp_path, edit, message):
    old, new = edit
    assert old in TRIPOD
    path = _write(tmp_path, TRIPOD.replace(old, new, 1))
    with pytest.raises(eh.InvalidInputError) as info:
        tasks.load(path)
    assert str(info.value).startswith(f"{path}: {message}")  # then ", got <value>" if any


def test_missing_orientations_and_object_are_named(tmp_path):
    no_orientation = TRIPOD.split("[[orientation]]")[0]
    with pytest.raises(eh.InvalidInputError, match="missing key 'orientation'"):
        tasks.load(_write(tmp_path, no_orientation))
    no_object = TRIPOD.replace("[object]", "[objet]")
    with pytest.raises(eh.InvalidInputError, match="unknown key 'objet' in the top level"):
        tasks.load(_write(tmp_path, no_object))


def test_cli_grasp_rejects_other_kinds_and_duration(tmp_path, capsys):
    assert main(["grasp", "touchscreen_circle", "--out", str(tmp_path / "a")]) == 2
    err = capsys.readouterr().err
    assert "'touchscreen_circle' is not a grasp task" in err and "grasp_tripod" in err
    assert main(["run", "grasp_pinch", "--duration", "1", "--out", str(tmp_path / "b")]) == 2
    assert "--duration applies to timed tasks; 'grasp_pinch' is a grasp task" in \
        capsys.readouterr().err
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_cli_grasp_plans_a_mesh_file_with_its_mass_or_density(tmp_path, capsys):
    """A mesh path plans with --mass or --density (and --scale for a file in mm); without
    either, or with both, it is refused; an unknown name lists the objects too."""
    trimesh = pytest.importorskip("trimesh")
    path = tmp_path / "ball_mm.stl"
    trimesh.creation.icosphere(subdivisions=2, radius=20.0).export(path)  # a 40 mm ball in mm
    for extra in (["--mass", "0.02"], ["--density", "500"]):
        code = main(["grasp", str(path), "--scale", "0.001", "--samples", "1", "--exo", "none",
                     "--grasp", "palmar_pinch", *extra])
        out = capsys.readouterr().out
        assert code in (0, 1) and "planning palmar_pinch on ball_mm.stl" in out
    # the density's mass: the file's volume in m³ (read in mm, scaled) × 500 kg/m³
    mass = grasp.Mesh.from_file(path, scale=0.001, density=500.0).mass
    assert f"({1e3 * mass:g} g, μ = 0.8)" in out and 0.015 < mass < 0.0168
    for extra in ([], ["--mass", "0.02", "--density", "500"]):
        assert main(["grasp", str(path), "--samples", "1", *extra]) == 2
        assert "needs its mass (--mass [kg]) or its density" in capsys.readouterr().err
    assert main(["grasp", "banana"]) == 2
    assert "or a shipped object: tennis_ball" in capsys.readouterr().err
    assert main(["grasp", "mug", "--out", str(tmp_path / "x")]) == 2
    assert "an object's plans are printed" in capsys.readouterr().err


@pytest.fixture(scope="module")
def tripod_result():
    """The shipped tripod task, shortened: the nominal pose, 4 warm starts, 1 plan evaluated."""
    import dataclasses

    from exohand.tasks.grasp import run_grasp_task

    task = dataclasses.replace(tasks.load("grasp_tripod"), search_poses=1, keep=1)
    return run_grasp_task(task, samples=4)


def test_grasp_task_evaluates_every_orientation_with_its_own_gravity(tripod_result):
    """Each orientation's forces balance *that* orientation's loads (G f = −w to 1e-9 N, per
    disturbance), lie in the exact cones, and its capacity is where feasibility ends (±1 %)."""
    from exohand import grasp

    r = tripod_result
    assert len(r.plans) >= 1, r.plans.why
    plan, evaluation = r.plans[0], r.evaluations[0]
    R = plan.T_hand_object[:3, :3]
    G = grasp.grasp_matrix(plan.contacts)
    forces = {}
    for o in r.task.orientations:
        e = evaluation[o.name]
        gravity = e["forces"]["gravity"]
        w = grasp.gravity_wrench(r.task.mass, R.T @ np.asarray(o.gravity))
        if gravity.feasible:
            np.testing.assert_allclose(G @ gravity.forces.ravel(), -w, atol=1e-9)
            for c, f in zip(plan.contacts, gravity.forces, strict=True):
                assert grasp.in_cone(c, f)
            forces[o.name] = gravity.forces
        options = {"hand_exo": r.hand_exo, "q": plan.q, "T_hand_object": plan.T_hand_object,
                   "gravity": np.asarray(o.gravity)}
        cap = e["capacity"]
        assert cap.mass > 0
        below = grasp.distribute_forces(plan.contacts, mass=0.99 * cap.mass, **options)
        above = grasp.distribute_forces(plan.contacts, mass=1.01 * cap.mass, **options)
        assert below.feasible and not above[cap.direction].feasible
        assert cap.binding and above[cap.direction].binding[0] in cap.binding
        assert e["forces"].feasible == (r.task.mass <= cap.mass)
    assert len(forces) >= 2  # at least two orientations hold it, with different forces
    a, b = list(forces.values())[:2]
    assert np.max(np.abs(a - b)) > 1e-3


def test_grasp_task_saves_json_csv_and_figures(tripod_result, tmp_path):
    import csv
    import json

    files = tripod_result.save(tmp_path)
    assert sorted(f.name for f in files) == ["actuator_torques.png", "best_grasp.png",
                                             "grasps.csv", "grasps.json"]
    data = json.loads((tmp_path / "grasps.json").read_text(encoding="utf-8"))
    with (tmp_path / "grasps.csv").open(encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert data["kept"] == len(data["plans"]) == len(rows) == len(tripod_result.plans)
    assert [int(row["rank"]) for row in rows] == list(range(1, len(rows) + 1))
    scores = [float(row["score"]) for row in rows]
    assert scores == sorted(scores, reverse=True)
    best = data["plans"][0]
    assert set(best["orientations"]) == {"palm up", "palm sideways", "palm down"}
    plan = tripod_result.plans[0]
    for f, q in plan.q.items():
        np.testing.assert_array_equal(best["q_rad"][f], q)  # repr round trip: exact
    up = best["orientations"]["palm up"]
    cap = tripod_result.evaluations[0]["palm up"]["capacity"]
    assert up["capacity"]["mass_kg"] == cap.mass and up["capacity"]["direction"] == cap.direction
    assert set(up["disturbances"]) == {"gravity", "+x", "-x", "+y", "-y", "+z", "-z"}
    assert float(rows[0]["palm_up_capacity_g"]) == pytest.approx(1e3 * cap.mass, rel=1e-12)
    assert "rank" in rows[0] and "epsilon_l1" in rows[0]
    for name in ("best_grasp.png", "actuator_torques.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(tmp_path.glob(".*.tmp"))


def test_grasp_scene_closes_every_exo_loop(tripod_result):
    from exohand import viz
    from exohand.exo.loops import ClosedLoopModel

    with viz.Viewer("hand_exo") as viewer:
        scene = viz.GraspScene(viewer, tripod_result)
    clm = ClosedLoopModel(viewer.model)
    assert float(np.max(np.abs(clm.residual(scene.q)))) < 1e-12
    with pytest.raises(eh.InvalidInputError, match=r"rank must be an integer in \[0, "):
        viz.view_grasp(tripod_result, rank=len(tripod_result.plans))
