import numpy as np
import pytest

import exohand as eh
from exohand import tasks
from exohand.experiments import RESULT_METRICS, pct_rmse, run_protocol
from exohand.testbed import PlantParameters


def test_pct_rmse_definition():
    desired = np.stack([np.linspace(0, 2, 5), np.linspace(0, 4, 5)], axis=1)
    measured = desired + np.array([0.1, -0.2])
    assert pct_rmse(measured, desired) == pytest.approx(0.5 * (0.1 / 2 + 0.2 / 4) * 100)


def test_backlash_inverse_beats_plain_feedback_on_exo_tracking():
    m = run_protocol(tasks.load("exo_joint_tracking"), duration=6.0).metrics
    assert m["exo_rmse_pct_fb_bl"] < 0.8 * m["exo_rmse_pct_fb"]


EXACT = PlantParameters().scaled(mismatch=0.0)  # the controllers' model is the plant's


def test_fingertip_line_below_two_millimetres():
    m = run_protocol(tasks.load("fingertip_line"), duration=6.0).metrics
    assert m["fingertip_line_rmse_mm"] < 2.0


def test_fingertip_circle_with_an_exact_model_and_the_linear_map_does_worse():
    """At the nominal ~1 mm model mismatch the circle misses 2 mm (README); with the model
    exact it stays below, and the same tracking without the exo model is measurably worse."""
    m = run_protocol(tasks.load("fingertip_circle"), params=EXACT).metrics  # two periods
    assert m["fingertip_circle_rmse_mm"] < 2.0
    assert m["fingertip_circle_rmse_mm_linear"] > 1.05 * m["fingertip_circle_rmse_mm"]


def test_model_based_beats_the_linear_map_when_the_model_is_accurate():
    """With an exact model the model-based %RMSE is at most 60 % of the linear map's; the
    advantage shrinks as the plant departs from the model (at 1 mm it is lost: README)."""
    task = tasks.load("finger_angle_tracking")
    exact = run_protocol(task, params=EXACT, duration=6.0).metrics
    assert exact["finger_rmse_pct_mbc"] <= 0.6 * exact["finger_rmse_pct_linear"]
    off = run_protocol(task, params=PlantParameters().scaled(mismatch=1.0), duration=6.0).metrics
    assert off["finger_rmse_pct_mbc"] > exact["finger_rmse_pct_mbc"]
    assert off["finger_rmse_pct_linear"] == pytest.approx(exact["finger_rmse_pct_linear"],
                                                          rel=0.2)


def test_force_tracking_below_0_3_newton():
    m = run_protocol(tasks.load("fingertip_force"), duration=8.0).metrics
    assert m["force_rmse_n"] < 0.3


def test_motor_tracking_rises_with_speed():
    from dataclasses import replace

    task = tasks.load("motor_tracking")
    fast = replace(task, reference={**task.reference, "frequencies": [0.5, 1.0, 2.0]})
    m = run_protocol(fast, duration=3.0).metrics
    speeds = [m[f"motor_rmse_pct_{f}hz"] for f in ("0.5", "1", "2")]
    assert speeds == sorted(speeds) and m["motor_rmse_pct"] < 5.0


def test_model_evaluation_reports_both_models():
    m = run_protocol(tasks.load("model_evaluation"), duration=4.0).metrics
    assert 0.0 < m["finger_model_rmse_pct"] < 10.0 and 0.0 < m["exo_model_rmse_pct"] < 20.0


def test_every_result_metric_has_a_task_with_the_papers_value():
    papers = {}
    for name in tasks.names():
        task = tasks.load(name)
        papers.update(getattr(task, "paper", {}))
    assert set(RESULT_METRICS) <= set(papers)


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


def test_calibrated_model_based_beats_the_linear_map_at_the_nominal_plant():
    """Seed §VI's remedy: calibrate the model on a logged sweep, then MBC wins again."""
    m = run_protocol(tasks.load("finger_angle_tracking"), duration=8.0).metrics
    assert m["finger_rmse_pct_mbc_calibrated"] <= 0.6 * m["finger_rmse_pct_linear"]
    assert m["finger_rmse_pct_mbc_calibrated"] < m["finger_rmse_pct_mbc"]
