"""The ideal (quasi-static) plant: kept for wiring tests only; no reported result uses it."""

import numpy as np
import pytest

import exohand as eh
from exohand.control.controllers import ExoFeedback
from exohand.control.nominal import nominal_models
from exohand.testbed.ideal import IdealPlant, PlantParameters


def _run(seed, steps=300):
    tb = IdealPlant(seed=seed, start=np.radians([8.0, 13.0]))
    ctrl = ExoFeedback(tb.model, tb.params.dt)
    meas = tb.measure()
    out = []
    for k in range(steps):
        target = np.radians([8.0 + 2.0 * np.sin(k * 0.01), 13.0])
        meas = tb.step(ctrl.step(target, np.zeros(2), meas))
        out.append(np.concatenate([meas.exo, meas.finger, meas.motor, meas.true_exo]))
    return np.array(out)


def test_deterministic_for_a_seed():
    np.testing.assert_array_equal(_run(3), _run(3))
    assert not np.array_equal(_run(3), _run(4))


def test_the_ideal_plant_is_the_model_up_to_jitter():
    tb = IdealPlant(seed=1)
    model_g = nominal_models().exo.full.geometry
    assert tb.plant_exo.full.geometry != model_g
    exact = IdealPlant(PlantParameters().scaled(mismatch=0.0), seed=1)
    assert exact.plant_exo.full.geometry == model_g


def test_torque_balance_holds_each_step():
    """k (θ_cable − θ_exo) = J_feᵀ τ_f at the solved equilibrium, with contact."""
    tb = IdealPlant(seed=2, contact=np.radians([35.0, 45.0]), start=np.radians([9.0, 12.0]))
    for cmd in (np.radians([9.5, 12.5]), np.radians([10.0, 11.0])):
        tb.step(cmd)
        assert np.max(np.abs(tb._residual(tb._exo))) < 1e-10


def test_bad_command():
    tb = IdealPlant(seed=0)
    with pytest.raises(eh.InvalidInputError, match="motor_command must be finite"):
        tb.step(np.array([np.nan, 0.0]))
