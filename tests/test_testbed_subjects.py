"""Issue 18: the testbed finger (the seed's rigid instrumented finger) and the human finger,
motors as the hardware has them, and no number shared exactly with the controllers' models."""

import math

import numpy as np
import pytest

from exohand.control.calibration import calibrate
from exohand.control.nominal import BACKLASH, SEA_REST_ANGLE, nominal_models
from exohand.testbed import experiments
from exohand.testbed import plant as pl

NO_GRAVITY = (0.0, 0.0, 0.0)


def test_an_unknown_subject_is_refused():
    with pytest.raises(pl.InvalidInputError, match="subject must be one of"):
        pl.parameter_table("robot")


def test_the_testbed_finger_is_rigid_and_stiffness_free_the_human_finger_is_neither():
    testbed, human = pl.Plant(seed=1, settle=0.0), pl.Plant(seed=1, subject="human", settle=0.0)
    for plant, passive in ((testbed, False), (human, True)):
        m = plant.model
        stiffness = [m.jnt_stiffness[m.joint(n).id] for n in pl.FINGER_JOINTS]
        assert (min(stiffness) > 0.0) == passive
        assert (min(stiffness) == 0.0) == (not passive)
    # Straps: the human plant's loops are softened to the strap stiffness (a positive solref
    # time constant would be a rigid pin; a negative one is a stiffness), the testbed's are not.
    assert np.all(testbed.model.eq_solref[:, 0] > 0.0)
    assert np.all(human.model.eq_solref[:, 0] < 0.0)
    assert "strap_stiffness" in human.values and "strap_stiffness" not in testbed.values
    # Measured: the same tip push opens the human loops by ~0.1 mm, the testbed's by < 5 µm.
    gaps = []
    for subject in ("testbed", "human"):
        plant = pl.Plant(seed=1, subject=subject, gravity=NO_GRAVITY, settle=0.1)
        plant.apply_tip_force(np.array([0.0, 1.0, 0.0]))
        plant.settle(0.5)
        gaps.append(max(plant.closure_residuals().values()))
    assert gaps[0] < 5e-6 < 5e-5 < gaps[1]


def test_the_servo_holds_a_clipped_command_under_a_spring_load():
    """The drive's integral acts past the clipped command: no sag under ≈0.1 N·m (issue 18)."""
    plant = pl.Plant(seed=2, settle=0.1)
    upper = plant.values["motor_upper"]
    plant.apply_tip_force(np.array([0.0, 1.5, 0.0]))  # loads the PIP spring
    for _ in range(1500):
        r = plant.step(np.array([upper, upper]))
    v = plant.values
    length = plant.tendon_lengths()
    lo, hi = length["sea_pip_deadband"]
    deflection = max(length["sea_pip"] - hi, lo - length["sea_pip"], 0.0)
    load = 2.0 * v["spring_pip"] * deflection * v["pulley_motor"]  # [N·m] at the motor
    assert load > 0.05
    assert np.max(np.abs(r.true_motor - upper)) < math.radians(0.1)


def test_motor_limits_read_as_a_deflection_clamp_limit_the_torque_not_the_angle():
    start = np.radians([20.0, 30.0])
    for reading in pl.MOTOR_LIMIT_READINGS:
        plant = pl.Plant(seed=3, finger=start, gravity=NO_GRAVITY, settle=0.1,
                         motor_limits=reading)
        for _ in range(800):
            r = plant.step(np.array([2.0, 2.0]))  # far past both limits
        v = plant.values
        if reading == "position":
            # The servo settles on its clamped command (measured 1e-11 rad after 0.8 s).
            np.testing.assert_allclose(r.true_motor, v["motor_upper"], atol=1e-8)
        else:
            center = (np.array([v["pulley_mcp"], v["pulley_pip"]]) / v["pulley_motor"]
                      * (r.true_exo - [v["sea_rest_mcp"], v["sea_rest_pip"]])
                      + [v["motor_offset_mcp"], v["motor_offset_pip"]])
            np.testing.assert_allclose(r.true_motor - center, v["motor_upper"], atol=1e-8)
    with pytest.raises(pl.InvalidInputError, match="motor_limits must be one of"):
        pl.Plant(seed=1, motor_limits="torque", settle=0.0)


def test_no_plant_shares_the_controllers_rest_angles_or_pulley_radii():
    nominal = nominal_models()
    for subject in pl.SUBJECTS:
        for seed in range(1, 11):
            v = pl.sample_parameters(seed, subject=subject)
            for i, joint in enumerate(("mcp", "pip")):
                assert v[f"sea_rest_{joint}"] != SEA_REST_ANGLE[i]
                assert v[f"pulley_{joint}"] != nominal.sea[i].r_j
                assert v[f"backlash_{joint}"] != BACKLASH[i][0]
            assert v["pulley_motor"] != nominal.sea[0].r_m
    for name in ("sea_rest_mcp", "sea_rest_pip", "pulley_motor", "pulley_mcp", "pulley_pip"):
        assert pl.PARAMETERS[name].low < pl.PARAMETERS[name].high


@pytest.mark.parametrize(("kind", "floor_deg"), [("mujoco", 0.01), ("mujoco_human", 0.05)])
def test_the_calibration_fits_a_best_model_not_the_plant(kind, floor_deg):
    """Noise and quantisation off: a model family that contained the plant would fit it to
    numerical precision (≈ 1e-9 rad). Measured (seeds 4-7, 4 s sweeps): 0.017-0.037° on the
    testbed finger — its sensors' harmonic error over a ±10° sweep is nearly linear, so the fit
    absorbs most of it — and 0.44-3.7° on the human finger (straps, passive stiffness). Floors:
    the issue's 0.05° on the human finger; 0.01° (10^5 × numerical precision, about half the
    smallest value measured) on the testbed finger, which does not reach 0.05° — the plant was
    not changed to make it."""
    quiet = {"joint_sensor_noise": 0.0, "joint_sensor_step": 1e-12, "mocap_noise": 0.0,
             "motor_encoder_step": 1e-12}
    models, qe, qf = experiments.calibration_run(4, plant=kind, values=quiet, duration=4.0)
    cal = calibrate(models, qe, qf)
    assert cal.rms_after < cal.rms_before
    assert cal.rms_after > math.radians(floor_deg)


@pytest.mark.parametrize("kind", ["mujoco", "mujoco_human"])
def test_both_fingers_run_every_seed_task(kind):
    for task in experiments.testbed_tasks():
        variant = experiments.VARIANTS[task.protocol][0]
        if "calibrated" in variant or "holding" in variant:
            continue  # they need a calibration or holding run first (covered in reproduce)
        # The surface task scores from 0.3 s after its (scaled) approach: give it 1 s.
        T = 1.0 if task.protocol == "fingertip_surface" else 0.4
        r = experiments.run_job(experiments.Job(task, variant, 1, kind, T))
        assert r.metrics and all(np.isfinite(v) for v in r.metrics.values()), task.name


@pytest.mark.parametrize(("options", "message"), [
    ({"seed": -1}, "seed must be"),
    ({"settle": 1e9}, "settle must be"),
    ({"values": {"timestep": 1e-300}}, "timestep"),
    ({"values": {"timestep": 0.0}}, "timestep"),
    ({"finger": [0.45, float("nan")]}, "finger must be 2 finite angles"),
    ({"exo": [1.0, 2.0, 3.0]}, "exo must be 2 finite angles"),
    ({"values": {"spring_mcp": float("nan")}}, "spring_mcp"),
    ({"values": [("timestep", 1e-4)]}, "values must be a dict"),
])
def test_the_plant_refuses_bad_input_before_any_work(options, message):
    """Issue 19's plant cases: typed errors, the bound in the message, nothing simulated."""
    with pytest.raises(pl.InvalidInputError, match=message):
        pl.Plant(**options)
