"""The free-space holding map (exohand.control.holding): its fit, the motors' zeros it finds on the
MuJoCo plant, and the passive-torque compensation it gives the impedance loop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from exohand import control
from exohand.control.holding import N_TERMS, _features, fit_holding, holding_deflections
from exohand.errors import InvalidInputError
from exohand.testbed import experiments
from exohand.testbed.plant import Plant

NOMINAL = experiments._nominal()
ALPHA = np.array([s.alpha for s in NOMINAL.sea])


def test_fit_recovers_a_known_quadratic_and_rejects_bad_logs():
    rng = np.random.default_rng(5)
    exo = rng.uniform(0.05, 0.6, size=(30, 2))
    truth = np.array([[0.01, 0.2, -0.1, 0.05, 0.02, -0.03], [-0.02, 0.1, 0.3, 0.0, -0.04, 0.06]])
    f = np.stack([np.ones(30), exo[:, 0], exo[:, 1], exo[:, 0] ** 2, exo[:, 0] * exo[:, 1],
                  exo[:, 1] ** 2], axis=1)
    y = f @ truth.T
    theta0 = np.array([s.theta_j0 for s in NOMINAL.sea])
    motor = (y + exo - theta0) / ALPHA  # the motor readings that give deflections y
    np.testing.assert_allclose(holding_deflections(NOMINAL, exo, motor), y, atol=1e-15)
    h = fit_holding(NOMINAL, exo, motor)
    np.testing.assert_allclose(h.coef, truth, atol=1e-11)
    assert np.all(h.residual_rms < 1e-12)
    e = exo[3]
    assert h.deflection(*e) == pytest.approx(tuple(f[3] @ truth.T), abs=1e-12)
    # Outside the logged box the map holds its boundary value (no extrapolation).
    assert h.deflection(5.0, e[1]) == h.deflection(h.hi[0], e[1])
    with pytest.raises(InvalidInputError, match="at least"):
        fit_holding(NOMINAL, exo[: 2 * N_TERMS - 1], motor[: 2 * N_TERMS - 1])
    with pytest.raises(InvalidInputError, match="span"):
        fit_holding(NOMINAL, np.column_stack([exo[:, 0], np.full(30, 0.3)]), motor)
    with pytest.raises(InvalidInputError, match=r"\(N, 2\)"):
        fit_holding(NOMINAL, exo, motor[:, :1])
    with pytest.raises(InvalidInputError):
        fit_holding(NOMINAL, np.where(exo > 0.5, np.nan, exo), motor)


def test_holding_map_finds_the_unhomed_motor_zeros_on_the_plant():
    """No load (no gravity, no passive finger stiffness): the holding deflection is the cable's
    dead-band centre, α × the motor's zero offset — set here, not the seed's draw.

    Without load the joint rests anywhere in the dead band (and the sheath's friction past
    it), so the holds scatter over about ±α c (c the plant's backlash; the residual is
    asserted to be of that size). The bound on the centre is three standard errors of the
    fit's prediction there, from its own residual and design: it can fail, and it shrinks
    with more holds.
    """
    # The plant's rest angles and pulleys set to the nominal ones: the map then sees the motor
    # zeros alone (with the seed's draw it sees their sum with the rest-angle mismatch).
    values = {"finger_stiffness_mcp": 0.0, "finger_stiffness_pip": 0.0, "finger_friction": 0.0,
              "sea_rest_mcp": math.radians(15.0), "sea_rest_pip": math.radians(25.0),
              "pulley_motor": 13.83e-3, "pulley_mcp": 12.5e-3, "pulley_pip": 11.7e-3,
              "backlash_asymmetry": 0.0, "motor_offset_mcp": 0.04, "motor_offset_pip": -0.03,
              "exo_sensor_offset_mcp": 0.0, "exo_sensor_offset_pip": 0.0,
              "joint_sensor_nonlinearity": 0.0}
    exo, motor = experiments.holding_run(3, gravity=(0.0, 0.0, 0.0), values=values)
    h = fit_holding(NOMINAL, exo, motor)
    mid = [(a + b) / 2 for a, b in zip(h.lo, h.hi, strict=True)]
    err = np.array(h.deflection(*mid)) - ALPHA * np.array([0.04, -0.03])
    A = np.array([_features(a, b) for a, b in exo])
    f = np.array(_features(*mid))
    se = np.sqrt(np.sum((A @ h.coef.T - holding_deflections(NOMINAL, exo, motor)) ** 2, axis=0)
                 / (len(A) - N_TERMS)) * math.sqrt(f @ np.linalg.solve(A.T @ A, f))
    assert np.all(np.abs(err) < 3.0 * se), (err, se)
    band = ALPHA * np.array([Plant(seed=3, values=values, settle=0.0).values[k]
                             for k in ("backlash_mcp", "backlash_pip")])
    assert np.all(h.residual_rms < 1.5 * band) and np.all(h.residual_rms > 0.2 * band)


@pytest.mark.parametrize("scale", [0.0, 1.5, float("nan"), "half"])
def test_a_holding_run_refuses_a_scale_outside_its_range(scale):
    with pytest.raises(InvalidInputError, match="scale"):
        experiments.holding_run(1, scale=scale)


def _settle_error(holding, offset, seed=1):
    # Away from the finger's resting posture, where its passive torque is large.
    plant = Plant(seed=seed, subject="human", finger=np.radians([60.0, 75.0]))
    ctrl = control.FingertipImpedance(NOMINAL, 1e-3, stiffness=(50.0, 50.0),
                                      damping=(0.5, 0.5), holding=holding)
    meas = plant.measure()
    p0 = np.array(ctrl.tip_estimate(tuple(meas.exo.tolist())))
    t0 = meas.true_tip.copy()
    for k in range(1500):
        target = p0 + min(1.0, k / 400) * np.asarray(offset)
        meas = plant.step(ctrl.step(target, np.zeros(2), meas))
    return float(np.linalg.norm(meas.true_tip - t0 - np.asarray(offset)))


def test_holding_map_compensates_the_passive_torque_in_free_space():
    """Impedance K = 50 N/m in free space, targets 10 mm away in ±x, ±y: with the holding map
    the pen (motion capture) settles nearer every target than with the first-step zero, whose
    error is the finger's passive torque and weight change over K. Not to zero: the sheath's
    Coulomb friction over K leaves a dead zone (it is not compensable by a map). On the human
    finger: the testbed finger has no passive torque for a map to compensate."""
    holding = experiments._nominal_holding_map(1, "mujoco_human", (0.0, 1.0, 0.0))
    with_map, without = [], []
    for d in ((0.01, 0.0), (-0.01, 0.0), (0.0, 0.01), (0.0, -0.01)):
        with_map.append(_settle_error(holding, d))
        without.append(_settle_error(None, d))
    assert all(a < b for a, b in zip(with_map, without, strict=True))
    assert np.mean(with_map) < 0.7 * np.mean(without)


def test_controllers_reject_a_holding_that_is_not_a_map():
    with pytest.raises(InvalidInputError, match="HoldingMap"):
        control.FingertipForce(NOMINAL, 1e-3, holding={"coef": 1})
    with pytest.raises(InvalidInputError, match="HoldingMap"):
        control.FingertipImpedance(NOMINAL, 1e-3, holding=np.zeros((2, 6)))
