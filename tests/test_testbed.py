import numpy as np
import pytest

import exohand as eh
from exohand.control import ExoFeedback
from exohand.testbed import PlantParameters, Testbed


def _run(seed, steps=300):
    tb = Testbed(seed=seed, start=np.radians([8.0, 13.0]))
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


def test_plant_differs_from_the_model():
    tb = Testbed(seed=1)
    model_g = tb.model.exo.full.geometry
    plant_g = tb.plant_exo.full.geometry
    assert model_g != plant_g
    assert abs(plant_g.crank - model_g.crank) < 5e-3  # about a millimetre
    exact = Testbed(PlantParameters().scaled(mismatch=0.0), seed=1)
    assert exact.plant_exo.full.geometry == model_g


def test_torque_balance_holds_each_step():
    """k (θ_cable − θ_exo) = J_feᵀ τ_f at the solved equilibrium, with contact."""
    tb = Testbed(seed=2, contact=np.radians([35.0, 45.0]), start=np.radians([9.0, 12.0]))
    for cmd in (np.radians([9.5, 12.5]), np.radians([10.0, 11.0])):
        tb.step(cmd)
        assert np.max(np.abs(tb._residual(tb._exo))) < 1e-10


def test_sensors_quantise_and_saturate():
    p = PlantParameters()
    tb = Testbed(p.scaled(noise=0.0, mismatch=0.0), seed=0)
    meas = tb.step(np.array([10.0, -10.0]))  # far beyond the motor limits
    steps = meas.motor / p.motor_encoder_step
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-9)
    for _ in range(300):
        meas = tb.step(np.array([10.0, -10.0]))
    lo, hi = p.motor_limits
    assert lo - 1e-3 <= meas.motor.min() and meas.motor.max() <= hi + 1e-3


def test_bad_command():
    tb = Testbed(seed=0)
    with pytest.raises(eh.InvalidInputError, match="motor_command must be finite"):
        tb.step(np.array([np.nan, 0.0]))
