import numpy as np
import pytest

import exohand as eh
from exohand.control.calibration import SCALES, calibrate, identifiability
from exohand.control.nominal import nominal_models
from exohand.testbed.experiments import calibration_run


@pytest.fixture(scope="module")
def logs():
    """Two different sweeps logged on the same MuJoCo plant (seed 2)."""
    nominal, qe, qf = calibration_run(2)
    _, qe_b, qf_b = calibration_run(2, sweep=1)
    return nominal, (qe, qf), (qe_b, qf_b)


def test_identifiability_finds_the_undetermined_combinations(logs):
    nominal, (qe, qf), _ = logs
    ident = identifiability(nominal, qe, qf)
    s = ident.singular_values
    # some combinations are not determined at all (condition None: s_min numerically 0) ...
    assert ident.condition is None or ident.condition > 1e8
    assert s[-1] < 1e-8 * s[0] and s[-2] < 1e-8 * s[0]  # two exactly (structural)
    assert ident.noise == pytest.approx(calibrate(nominal, qe, qf).rms_before)
    ident = calibrate(nominal, qe, qf).identifiability  # σ_r: the fit's residual
    assert 3 <= ident.rank <= 9  # ... and only a few are fixed to 10 % of their prior
    np.testing.assert_array_less(ident.standard_errors[:ident.rank], 0.1)
    assert all(se is None or se >= 0.1 for se in ident.standard_errors[ident.rank:])
    np.testing.assert_allclose(ident.directions @ ident.directions.T, np.eye(12), atol=1e-9)


def test_calibration_on_the_mujoco_plant_predicts_held_out_data(logs):
    """Fitted on one sweep, the calibrated model maps a different sweep's exo readings to its
    finger readings at least 3x better than the nominal model does."""
    nominal, (qe, qf), (qe_b, qf_b) = logs
    cal = calibrate(nominal, qe, qf)
    assert cal.rms_after < 0.3 * cal.rms_before
    def rms(models):
        pred = models.exo.finger_angles(qe_b - np.asarray(models.exo_offset)) + np.asarray(
            models.finger_offset)
        return float(np.sqrt(np.mean((pred - qf_b) ** 2)))

    assert rms(cal.models) < 0.33 * rms(nominal)
    # Only the identifiable combinations moved: the rest of the step is zero.
    x0 = np.array([0.19, *nominal.exo.full.geometry.mcp_pivot, nominal.exo.full.geometry.crank,
                   nominal.exo.full.geometry.rail_offset, *nominal.exo.full.geometry.pip_links,
                   0.0, 0.0, 0.0, 0.0])
    x = np.array(list(cal.parameters.values()))
    z = cal.identifiability.directions @ ((x - x0) / SCALES)
    np.testing.assert_allclose(z[cal.identifiability.rank:], 0.0, atol=1e-9)


def test_calibration_recovers_identifiable_combinations_of_a_known_model():
    """Data from the closed-form model with known parameters (plus sensor noise): the fit
    recovers each combination it fits to within 3 standard errors."""
    nominal = nominal_models()
    rng = np.random.default_rng(0)
    t = np.linspace(0.0, 8.0, 800)[:, None]
    qe = np.radians([15.0, 27.0]) + np.radians([10.0, 12.0]) * np.sin(
        2 * np.pi * np.array([0.23, 0.37]) * t)
    ident = identifiability(nominal, qe, nominal.exo.finger_angles(qe), noise=1e-3)
    k = ident.rank
    true_z = np.zeros(12)
    # A fifth of the prior (where the model is close to linear), identifiable part only.
    true_z[:k] = rng.uniform(-0.2, 0.2, size=k)
    from exohand.control.calibration import _models, _nominal_vector

    x_true = _nominal_vector(nominal, 0.19) + SCALES * (ident.directions.T @ true_z)
    truth = _models(nominal, x_true)
    qf = (truth.exo.finger_angles(qe - np.asarray(truth.exo_offset))
          + np.asarray(truth.finger_offset) + 1e-3 * rng.normal(size=qe.shape))
    cal = calibrate(nominal, qe, qf)
    x = np.array(list(cal.parameters.values()))
    z = cal.identifiability.directions @ ((x - _nominal_vector(nominal, 0.19)) / SCALES)
    kk = cal.identifiability.rank
    assert 3 <= kk <= k
    se = np.array(cal.identifiability.standard_errors[:kk])
    np.testing.assert_array_less(np.abs(z[:kk] - true_z[:kk]), 3.0 * se)


def test_calibration_input_errors(logs):
    nominal, (qe, qf), _ = logs
    with pytest.raises(eh.InvalidInputError, match="N >= 20"):
        calibrate(nominal, qe[:5], qf[:5])
    with pytest.raises(eh.InvalidInputError, match=r"exo_angles must have shape"):
        calibrate(nominal, qe[:, :1], qf)
