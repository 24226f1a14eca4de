import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

import exohand as eh
from exohand import tasks

ROOT = Path(__file__).resolve().parents[1]
GOOD = (ROOT / "tasks" / "touchscreen_circle.toml").read_text()


def test_touchscreen_task_is_the_seeds():
    task = tasks.load("touchscreen_circle")
    assert task.shape == "circle" and task.size == pytest.approx(0.014)
    assert task.normal_force == 0.5 and task.friction_coefficient == 0.0
    # The screen plane makes 45° with the finger's XZ plane (normal +y).
    angle = math.degrees(math.acos(abs(task.plane_normal @ np.array([0.0, 1.0, 0.0]))))
    assert angle == pytest.approx(45.0, abs=1e-6)
    # Its centre is the tip of the relaxed posture the file names.
    index = eh.Hand.default().finger("index")
    tip = index.fingertip(np.radians([0.0, 30.0, 30.0, 15.0]))
    np.testing.assert_allclose(task.center, tip, atol=1e-6)
    assert task.distal_flexion == pytest.approx(math.radians(75.0))


def test_short_run_meets_the_validation_figures():
    task = tasks.load("touchscreen_circle").with_samples(40)
    result = tasks.run(task)
    m = result.metrics
    assert m["ik_converged_fraction"] == 1.0
    assert m["max_position_error_m"] < 1e-9
    assert m["max_force_error_N"] < 1e-9
    assert m["max_plane_error_m"] < 1e-9 and m["max_path_error_m"] < 1e-9
    assert m["max_unbalanced_torque_Nm"] < 1e-9
    tr = result.traces
    f = np.stack([tr[f"f{a}_sim_N"] for a in "xyz"], axis=1)
    np.testing.assert_allclose(f @ task.plane_normal, -0.5, atol=1e-9)  # 0.5 N into the screen
    # The path really is traced: the simulated points span the circle's diameter.
    p = np.stack([tr[f"{a}_sim_m"] for a in "xyz"], axis=1)
    assert np.ptp(p @ task.direction) == pytest.approx(0.014, rel=1e-2)


def test_friction_adds_a_tangential_force():
    task = tasks.load("touchscreen_circle").with_samples(12)
    from dataclasses import replace

    rough = replace(task, friction_coefficient=0.3)
    f = rough.forces()
    tangential = f - np.outer(f @ task.plane_normal, task.plane_normal)
    np.testing.assert_allclose(np.linalg.norm(tangential, axis=1), 0.15, atol=1e-12)
    assert tasks.run(rough).metrics["max_force_error_N"] < 1e-9


def test_save_writes_traces_metrics_and_figures(tmp_path):
    result = tasks.run(tasks.load("touchscreen_circle").with_samples(10))
    result.save(tmp_path)
    with open(tmp_path / "traces.csv") as fh:
        rows = list(csv.reader(fh))
    header = rows[0]
    assert header[0] == "t_s" and "x_des_m" in header and "tau_index_exo_pip_Nm" in header
    assert "index_pip_ik_rad" in header and "fy_sim_N" in header
    assert len(rows) == 11
    assert json.loads((tmp_path / "metrics.json").read_text())["samples"] == 10
    for n in range(4, 9):
        assert len(list(tmp_path.glob(f"fig{n}_*.png"))) == 1


def _write(tmp_path, text):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    return path


def test_unknown_key_is_rejected(tmp_path):
    path = _write(tmp_path, GOOD.replace("size_m = 0.014", "size_m = 0.014\ncolour = 'red'"))
    with pytest.raises(eh.InvalidInputError) as info:
        tasks.load(path)
    assert str(info.value).startswith(f"{path}: unknown key 'path.colour' in [path]")


def test_wrong_type_is_rejected(tmp_path):
    path = _write(tmp_path, GOOD.replace("size_m = 0.014", "size_m = 'big'"))
    with pytest.raises(eh.InvalidInputError) as info:
        tasks.load(path)
    assert str(info.value) == f"{path}: key 'path.size_m' must be a number > 0, got 'big'"
    path = _write(tmp_path, GOOD.replace("samples = 200", "samples = 1"))
    with pytest.raises(eh.InvalidInputError, match="key 'samples' must be an integer >= 2"):
        tasks.load(path)
    path = _write(tmp_path, GOOD.replace("center_m = [0.058669, 0.064607, 0.0]",
                                         "center_m = [0.05, 0.06]"))
    with pytest.raises(eh.InvalidInputError, match="'path.center_m' must be a list of 3 numbers"):
        tasks.load(path)


def test_missing_field_is_rejected(tmp_path):
    path = _write(tmp_path, GOOD.replace("normal_N = 0.5", ""))
    with pytest.raises(eh.InvalidInputError) as info:
        tasks.load(path)
    assert str(info.value) == f"{path}: missing key 'force.normal_N' (a number >= 0)"
    text = GOOD.split("[orientation]")[0] + GOOD.split("[force]")[1].join(["[force]", ""])
    path = _write(tmp_path, text)
    with pytest.raises(eh.InvalidInputError, match=r"missing table \[orientation\]"):
        tasks.load(path)


def test_bad_toml_and_unknown_task(tmp_path):
    with pytest.raises(eh.InvalidInputError, match="not valid TOML"):
        tasks.load(_write(tmp_path, "name = ["))
    with pytest.raises(eh.InvalidInputError, match="unknown task 'juggling'"):
        tasks.load("juggling")


def test_readme_table_lists_every_task():
    from exohand.testbed.task import TestbedTask

    text = (ROOT / "tasks" / "README.md").read_text()
    for name in tasks.names():
        task = tasks.load(name)
        if isinstance(task, TestbedTask):
            assert f"| `{name}` | {task.protocol} | {task.description} |" in text
        elif type(task).__name__ == "GraspTask":
            assert f"| `{name}` | {'+'.join(task.fingers)} | {task.description} |" in text
        else:
            assert f"| `{name}` | {task.finger} | {task.description} |" in text


def test_testbed_paths_lie_inside_every_sampled_plants_workspace_with_3_sigma_margin():
    """Every sample of the shipped fingertip paths: reachable within the finger's joint limits
    by every sampled plant finger and by the nominal finger with its phalanges 3σ longer or
    shorter (σ the plant's phalanx-length variation), and its exo angles (nominal model)
    inside what the motors reach for every sampled plant's worst backlash and motor zero."""
    from exohand.control.nominal import nominal_models
    from exohand.testbed import plant as pl
    from exohand.testbed.experiments import path_reference

    model = nominal_models()
    L1, L2 = model.finger.segment_lengths[:2]
    lo, hi = model.finger.lower, model.finger.upper
    sigma = max(pl.SUBJECT_PARAMETERS[s]["length_sigma"].high for s in pl.SUBJECTS)
    fingers = [(L1 + a * 3 * sigma, L2 + b * 3 * sigma) for a in (-1, 1) for b in (-1, 1)]
    for subject in pl.SUBJECTS:
        for seed in range(50):
            v = pl.sample_parameters(seed, subject=subject)
            fingers.append((L1 + v["proximal_error"], L2 + v["middle_error"]))
    margin = math.radians(2.0)  # [rad] a joint must stay this far from its limit
    for name in ("fingertip_line", "fingertip_circle"):
        task = tasks.load(name)
        ref = path_reference(task.reference)
        p = np.array([ref(t) for t in np.linspace(0.0, 1.0 / task.reference["frequency"], 400)])
        r2 = np.sum(p * p, axis=1)
        for a, b in fingers:
            c = (r2 - a * a - b * b) / (2 * a * b)
            assert np.all(np.abs(c) < 1.0), name  # inside the annulus the lengths reach
            pip = np.arccos(c)
            mcp = np.arctan2(p[:, 1], p[:, 0]) - np.arctan2(b * np.sin(pip), a + b * np.cos(pip))
            for q, i in ((mcp, 0), (pip, 1)):
                assert q.min() > lo[i] + margin and q.max() < hi[i] - margin, (name, i)
        qe = model.exo.exo_angles(np.array([project_ik(model, x) for x in p]))
        P = pl.PARAMETERS
        for i, joint in enumerate(("mcp", "pip")):
            alpha = P["pulley_motor"].high / P[f"pulley_{joint}"].high
            slack = P[f"backlash_{joint}"].high * (1 + P["backlash_asymmetry"].high)
            off = P[f"motor_offset_{joint}"].high
            rest = P[f"sea_rest_{joint}"]  # the worst end of its spread for each side
            reach = (rest.high + alpha * (P["motor_lower"].high + off + slack),
                     rest.low + alpha * (P["motor_upper"].high - off - slack))
            load_margin = math.radians(5.0)  # spring deflection that holds the finger [E]
            assert qe[:, i].min() > reach[0] + load_margin, (name, joint)
            assert qe[:, i].max() < reach[1] - load_margin, (name, joint)


def project_ik(model, p):
    from exohand.control.controllers import project_planar_ik

    return project_planar_ik(model.finger, p, q0=np.radians([30.0, 60.0]))


def test_a_hand_task_refuses_gravity_direction_and_an_overlarge_pinch(tmp_path):
    """A hand task sets its orientations itself (gravity_direction was read and ignored), and a
    pinch reference beyond the controller's 50 N pad force is refused at load time."""
    from exohand import assets

    text = assets.task_path("hand_pinch_force").read_text()
    with pytest.raises(eh.InvalidInputError, match="'gravity_direction' is a single-finger"):
        tasks.load(_write(tmp_path, text.replace(
            "seed = 1", "seed = 1\ngravity_direction = [0, -1, 0]")))
    with pytest.raises(eh.InvalidInputError, match="must be at most 50 N"):
        tasks.load(_write(tmp_path, text.replace("mean_N = 1.25", "mean_N = 49.5")))
    ok = tasks.load(_write(tmp_path, text.replace("amplitude_N = 0.75", "amplitude_N = -0.75")))
    assert ok.reference["amplitude"] == pytest.approx(-0.75)
