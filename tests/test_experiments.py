import concurrent.futures
import math

import numpy as np
import pytest

import exohand as eh
from exohand import tasks
from exohand.control.controllers import project_planar_ik
from exohand.control.nominal import nominal_models
from exohand.testbed.experiments import (
    RESULT_METRICS,
    VARIANTS,
    Job,
    markdown,
    pct_rmse,
    reproduce,
    run_job,
)


def test_pct_rmse_definition():
    desired = np.stack([np.linspace(0, 2, 5), np.linspace(0, 4, 5)], axis=1)
    measured = desired + np.array([0.1, -0.2])
    assert pct_rmse(measured, desired) == pytest.approx(0.5 * (0.1 / 2 + 0.2 / 4) * 100)


@pytest.mark.parametrize("name", ["exo_joint_tracking", "finger_angle_tracking",
                                  "fingertip_line", "fingertip_force", "model_evaluation",
                                  "fingertip_impedance"])
def test_every_variant_runs_on_the_mujoco_plant_and_is_deterministic(name):
    task = tasks.load(name)
    variant = VARIANTS[task.protocol][0]
    a = run_job(Job(task, variant, 1, "mujoco", 2.5))
    b = run_job(Job(task, variant, 1, "mujoco", 2.5))
    c = run_job(Job(task, variant, 2, "mujoco", 2.5))
    assert a.metrics == b.metrics
    assert a.metrics != c.metrics
    assert all(math.isfinite(v) and (v > 0.0 or "corr" in k or ("saturated" in k and v == 0.0))
               for k, v in a.metrics.items())


def test_motor_tracking_rises_with_speed():
    from dataclasses import replace

    task = tasks.load("motor_tracking")
    fast = replace(task, reference={**task.reference, "frequencies": [0.25, 1.0, 2.0]})
    m = run_job(Job(fast, "servo", 1, "mujoco", 3.0)).metrics
    speeds = [m[f"motor_rmse_pct_{f}hz"] for f in ("0.25", "1", "2")]
    assert speeds == sorted(speeds)


def test_reproduce_maps_jobs_over_any_executor_and_reports_every_seed():
    picked = [tasks.load("exo_joint_tracking")]
    with concurrent.futures.ThreadPoolExecutor(max_workers=2) as ex:
        results, runs = reproduce(seeds=(1, 2), executor=ex, tasks=picked, duration=1.5)
    assert len(runs) == 4  # 2 variants × 2 seeds
    for name in ("exo_rmse_pct_fb", "exo_rmse_pct_fb_bl"):
        r = results[name]
        assert set(r) == {"exohand", "sd", "seeds", "paper", "unit"}
        assert len(r["seeds"]) == 2 and r["unit"] == "%" and r["paper"] > 0
        assert r["exohand"] == pytest.approx(np.mean(r["seeds"]))
        assert r["sd"] == pytest.approx(np.std(r["seeds"], ddof=1))
        by_seed = {j.seed: j.metrics[name] for j in runs if name in j.metrics}
        assert r["seeds"] == [by_seed[1], by_seed[2]]


def _fake(values_by_metric):
    return {m: {"exohand": float(np.mean(v)), "sd": float(np.std(v, ddof=1)),
                "seeds": list(map(float, v)), "paper": None, "unit": "%"}
            for m, v in values_by_metric.items()}


def test_markdown_reports_comparisons_as_measured_whichever_way_they_go():
    vals = {m: [1.0, 2.0, 3.0] for m in RESULT_METRICS}
    vals["exo_rmse_pct_fb_bl"] = [2.0, 1.0, 4.0]  # lower than FB in one seed of three
    text = markdown(_fake(vals))
    assert ("`exo_rmse_pct_fb_bl` is lower than `exo_rmse_pct_fb` in 1 of 3 seeds "
            "(difference 0.333 ± 1.15 %).") in text
    for m in RESULT_METRICS:
        assert f"| `{m}` |" in text


def test_markdown_calls_round_off_differences_ties_not_wins():
    """Two variants that differ by round-off (1e-15 of the value: its sign changes between
    CPUs) are reported as equal, not as lower in k of n seeds; a real difference still counts."""
    vals = {m: [1.0, 2.0, 3.0] for m in RESULT_METRICS}
    vals["exo_rmse_pct_fb_bl"] = [1.0 + 2e-16, 2.0 - 4e-16, 3.0]
    text = markdown(_fake(vals))
    assert ("`exo_rmse_pct_fb_bl` equals `exo_rmse_pct_fb` in all 3 seeds to round-off "
            "(relative difference ≤ 1e-09).") in text
    vals["exo_rmse_pct_fb_bl"] = [1.0 - 2e-16, 1.5, 3.0 + 1e-6]  # one tie, one lower, one higher
    text = markdown(_fake(vals))
    assert ("`exo_rmse_pct_fb_bl` is lower than `exo_rmse_pct_fb` in 1 of 3 seeds, equal to "
            "round-off in 1 (difference -0.167 ± 0.289 %).") in text


def test_projected_ik_is_exact_inside_and_the_nearest_point_outside():
    finger = nominal_models().finger
    q = np.radians([25.0, 60.0])
    p = finger.fingertip(q)[:2]
    np.testing.assert_allclose(project_planar_ik(finger, p, q0=np.radians([30.0, 40.0])), q,
                               atol=1e-8)
    L = finger.fingertip(np.zeros(2))[0]  # full reach (PIP straight)
    far = 1.05 * L * np.array([math.cos(0.4), math.sin(0.4)])
    q_far = project_planar_ik(finger, far, q0=np.radians([30.0, 40.0]))
    # The nearest reachable point: the finger straight (PIP at its limit) pointing at it.
    np.testing.assert_allclose(q_far, [0.4, 0.0], atol=1e-6)
    below = project_planar_ik(finger, np.array([0.02, -0.06]), q0=np.radians([0.0, 10.0]))
    assert below[0] == pytest.approx(finger.lower[0])  # MCP at its extension limit


def test_unknown_variant():
    with pytest.raises(eh.InvalidInputError, match="variant must be one of: fb, fb_bl"):
        run_job(Job(tasks.load("exo_joint_tracking"), "mbc", 1))


def test_every_result_metric_has_a_task_or_is_a_variant_of_one():
    papers = {}
    for name in tasks.names():
        papers.update(getattr(tasks.load(name), "paper", {}))
    for m in ("exo_rmse_pct_fb", "exo_rmse_pct_fb_bl", "finger_rmse_pct_linear",
              "finger_rmse_pct_mbc", "fingertip_line_rmse_mm", "fingertip_circle_rmse_mm",
              "force_rmse_n", "finger_model_rmse_pct", "exo_model_rmse_pct", "motor_rmse_pct"):
        assert m in papers and m in RESULT_METRICS


def test_testbed_task_errors(tmp_path):
    from pathlib import Path

    text = Path(tasks.load("exo_joint_tracking").source).read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("offset_deg = [15.0, 25.0]", "offset_deg = [8.0]"))
    with pytest.raises(eh.InvalidInputError,
                       match="'reference.offset_deg' must be a list of 2 numbers"):
        tasks.load(bad)
    bad.write_text(text.replace('protocol = "exo_joint_tracking"', 'protocol = "juggle"'))
    with pytest.raises(eh.InvalidInputError, match="key 'protocol' must be one of"):
        tasks.load(bad)


def test_model_based_target_in_sensor_or_true_finger_angles():
    from exohand.control.controllers import ModelBased

    m = nominal_models()._replace(exo_offset=(0.01, -0.02), finger_offset=(0.03, 0.04))
    q = np.radians([30.0, 45.0])
    sensor = ModelBased(m, 1e-3).exo_target(q)
    true = ModelBased(m, 1e-3, sensor_target=False).exo_target(q)
    np.testing.assert_allclose(sensor, m.exo.exo_angles(q - [0.03, 0.04]) + [0.01, -0.02])
    np.testing.assert_allclose(true, m.exo.exo_angles(q) + [0.01, -0.02])


def test_a_task_sets_the_hand_orientation(tmp_path):
    from pathlib import Path

    text = Path(tasks.load("exo_joint_tracking").source).read_text()
    assert tasks.load("exo_joint_tracking").gravity == (0.0, 1.0, 0.0)  # palm down
    path = tmp_path / "side.toml"
    path.write_text(text.replace('kind = "testbed"', 'kind = "testbed"\ngravity_direction = '
                                 '[0.0, 0.0, -1.0]'))
    task = tasks.load(path)
    assert task.gravity == (0.0, 0.0, -1.0)
    down = run_job(Job(tasks.load("exo_joint_tracking"), "fb", 1, "mujoco", 1.2))
    side = run_job(Job(task, "fb", 1, "mujoco", 1.2))
    assert down.metrics != side.metrics
    path.write_text(text.replace('kind = "testbed"', 'kind = "testbed"\ngravity_direction = 3'))
    with pytest.raises(eh.InvalidInputError, match="gravity_direction"):
        tasks.load(path)


def test_the_impedance_swing_tells_a_limit_cycle_from_a_settled_tip(monkeypatch):
    """On the testbed finger (bearing damping 1e-4-5e-4 N m s/rad) the pushed tip swings
    tens of mm where the stiffness is read (measured on seeds 1-10: 33-46 mm); with the
    human finger's joint damping (3e-3) on the same plant it settles (0.1 mm)."""
    from exohand.testbed import experiments

    task = next(t for t in experiments.testbed_tasks() if t.name == "fingertip_impedance")
    job = experiments.Job(task, "impedance", 1, "mujoco", None)
    swing = experiments.run_job(job).metrics["fingertip_swing_mm_impedance"]
    plant = experiments._mujoco
    monkeypatch.setattr(experiments, "_mujoco", lambda kind, seed, **o: plant(
        kind, seed, values={"finger_damping": 3e-3}, **o))
    damped = experiments.run_job(job).metrics["fingertip_swing_mm_impedance"]
    assert swing > 10.0 and damped < 1.0, (swing, damped)


def test_the_model_evaluation_is_scored_on_the_finger_tracking_run_it_repeats():
    """reproduce() merges model_evaluation into finger_angle_tracking/mbc (the same run):
    the same numbers as its own job, and a task whose run differs is not merged."""
    import dataclasses

    from exohand.testbed import experiments

    named = {t.name: t for t in experiments.testbed_tasks()}
    evaluation, tracking = named["model_evaluation"], named["finger_angle_tracking"]
    todo = experiments.jobs(seeds=[1], duration=0.5, tasks=[evaluation, tracking])
    merged = experiments._merged(todo)
    assert len(merged) == len(todo) - 1
    (job,) = [j for j in merged if j.evaluate is not None]
    assert job.variant == "mbc" and job.evaluate is evaluation
    alone = experiments.run_job(experiments.Job(evaluation, "nominal", 1, "mujoco", 0.5))
    scored = experiments.run_job(job).metrics
    assert all(scored[k] == v for k, v in alone.metrics.items())
    other = dataclasses.replace(evaluation, gravity=(0.0, 0.0, -1.0))
    assert len(experiments._merged(experiments.jobs(seeds=[1], duration=0.5,
                                                    tasks=[other, tracking]))) == len(todo)
    with pytest.raises(eh.InvalidInputError, match="evaluate"):
        experiments.run_job(job._replace(variant="linear"))
