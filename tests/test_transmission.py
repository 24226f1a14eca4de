import math

import numpy as np
import pytest

import exohand as eh
from exohand.exo.transmission import SEA, Backlash, SmoothBacklashInverse, identify_backlash


def test_backlash_dead_band_and_branches():
    bl = Backlash(1.2, 0.03, -0.02, output0=0.0)
    # Moving up from rest: held until the right branch engages at θ_m = c_r, then α(θ_m − c_r).
    up = bl.run(np.linspace(0.0, 0.2, 201))
    engaged = np.linspace(0.0, 0.2, 201) > 0.03
    np.testing.assert_allclose(up[~engaged], 0.0, atol=0)
    np.testing.assert_allclose(up[engaged], 1.2 * (np.linspace(0.0, 0.2, 201)[engaged] - 0.03),
                               atol=1e-15)
    top = up[-1]
    # Reversing: held while the input crosses the band of width c_r − c_l ...
    down = bl.run(np.linspace(0.2, 0.2 - 0.05 + 1e-9, 50))
    np.testing.assert_allclose(down, top, atol=0)
    # ... then the left branch α(θ_m − c_l).
    lower = bl.run(np.array([0.1, 0.05]))
    np.testing.assert_allclose(lower, 1.2 * (np.array([0.1, 0.05]) + 0.02), atol=1e-15)


def test_backlash_step_equals_run(rng):
    signal = np.cumsum(rng.normal(scale=0.01, size=2000))
    a, b = Backlash(1.1, 0.02, -0.03), Backlash(1.1, 0.02, -0.03)
    np.testing.assert_array_equal(a.run(signal), [b.step(v) for v in signal])
    assert a.output == b.output


def test_smooth_inverse_compensates_backlash():
    """SBL⁻¹ ∘ BL tracks a slow sine far better than the uncompensated map."""
    alpha, cr, cl = 1.18, 0.035, -0.035
    t = np.arange(0.0, 8.0, 1e-3)
    desired = 0.2 * np.sin(2 * np.pi * 0.25 * t)
    velocity = np.gradient(desired, t)
    inverse = SmoothBacklashInverse(alpha, cr, cl, rho=200.0)
    compensated = Backlash(alpha, cr, cl, output0=0.0).run(inverse(desired, velocity))
    plain = Backlash(alpha, cr, cl, output0=0.0).run(desired / alpha)
    err_c = np.sqrt(np.mean((compensated - desired)[1000:] ** 2))
    err_p = np.sqrt(np.mean((plain - desired)[1000:] ** 2))
    assert err_c < 0.2 * err_p
    assert inverse.command(0.1, 0.5) == pytest.approx(float(inverse(0.1, 0.5)), abs=1e-15)


def test_identify_backlash_recovers_parameters(rng):
    true = (1.106, 0.021, -0.034)
    t = np.arange(0.0, 20.0, 1e-3)
    motor = 0.3 * np.sin(2 * np.pi * 0.2 * t) + 0.1 * np.sin(2 * np.pi * 0.53 * t)
    joint = Backlash(*true, output0=0.0).run(motor)
    fit = identify_backlash(motor, joint)
    np.testing.assert_allclose(fit, true, rtol=0, atol=1e-9)
    noisy = identify_backlash(motor, joint + rng.normal(scale=1e-5, size=joint.size),
                              min_step=1e-4)
    np.testing.assert_allclose(noisy, true, atol=2e-3)


def test_sea_round_trip_and_sign():
    sea = SEA.maestro_mcp()
    assert sea.stiffness == pytest.approx(2 * 1689.0 * 0.0125**2)
    assert sea.alpha == pytest.approx(0.01383 / 0.0125)
    for tau in (-0.2, 0.0, 0.15):
        for theta_j in (-0.1, 0.3):
            theta_m = sea.motor_angle(tau, theta_j)
            assert sea.torque(theta_m, theta_j) == pytest.approx(tau, abs=1e-15)
    # Positive motor angle beyond the joint's pushes the joint positive: the exo convention
    # (positive exo torque flexes the finger, see FingerExo.exo_torques).
    assert sea.torque(0.2, 0.0) > 0
    assert sea.ideal_motor_angle(0.3) == pytest.approx(0.3 / sea.alpha)
    exo = eh.FingerExo.maestro(eh.Hand.default().finger("index"))
    qe = exo.exo_angles(np.radians([0, 30, 40, 20]))
    assert np.all(np.diag(exo.jacobian(qe)) > 0)


def test_bad_parameters():
    with pytest.raises(eh.InvalidInputError, match="c_l <= 0 <= c_r"):
        Backlash(1.0, -0.01, 0.02)
    with pytest.raises(eh.InvalidInputError, match="alpha must be a finite number > 0"):
        Backlash(0.0, 0.01, -0.01)
    with pytest.raises(eh.InvalidInputError, match="k must be a finite number > 0"):
        SEA(k=-1.0, r_j=0.01, r_m=0.01)
    with pytest.raises(eh.InvalidInputError, match="both ways"):
        identify_backlash(np.linspace(0, 1, 50), np.linspace(0, 1, 50))
    assert math.isfinite(SmoothBacklashInverse(1.0, 0.01, -0.01).gamma(1e9))
