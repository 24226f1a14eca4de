"""The issue-11 controllers on the MuJoCo plant: fingertip calibration, the fast fingertip path,
the force loop, fingertip impedance, motor limits.

Every check here runs against :mod:`exohand.testbed.plant` (MuJoCo; shares no model code) or against
the models' own closed forms — never a plant that is the model.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from exohand import control, tasks
from exohand.control.calibration import FINGERTIP_PARAMETERS, calibrate_fingertip
from exohand.errors import InvalidInputError
from exohand.testbed import experiments
from exohand.testbed.plant import Plant

NOMINAL = experiments._nominal()
URDF_PROXIMAL, URDF_MIDDLE = 0.04655, 0.02717  # [m] the nominal pen finger's phalanges


def test_tabulated_exo_maps_match_the_closed_form():
    """Bilinear tables vs the closed forms on seeded points across the finger's range."""
    maps = control.ExoMaps.of(NOMINAL)
    rng = np.random.default_rng(11)
    lo, hi = NOMINAL.finger.lower, NOMINAL.finger.upper
    qf = lo + (hi - lo) * rng.uniform(0.02, 0.98, size=(300, 2))
    qe = NOMINAL.exo.exo_angles(qf)
    tab = np.array([maps.inverse(*q) for q in qf])
    assert np.max(np.abs(tab[:, :2] - qe)) < 1e-4  # [rad]; the exo sensor step is 1.5e-3
    J = NOMINAL.exo.jacobian(qe).reshape(-1, 4)
    assert np.max(np.abs(tab[:, 2:] - J)) < 5e-3 * np.max(np.abs(J))
    fwd = np.array([maps.forward(*e) for e in qe])
    assert np.max(np.abs(fwd[:, :2] - qf)) < 1e-4


def test_analytic_ik_is_exact_inside_and_projects_outside():
    ctrl = control.FingertipPosition(NOMINAL, 1e-3)
    rng = np.random.default_rng(3)
    lo, hi = NOMINAL.finger.lower, NOMINAL.finger.upper
    for q in lo + (hi - lo) * rng.uniform(0.01, 0.99, size=(50, 2)):
        p = NOMINAL.finger.fingertip(q)[:2]
        np.testing.assert_allclose(ctrl.finger_target(p), q, atol=1e-9)
    # Off the workspace: the Eq. 10 projection, checked against a brute-force grid of the box.
    g1 = np.linspace(lo[0], hi[0], 801)
    g2 = np.linspace(lo[1], hi[1], 801)
    G1, G2 = np.meshgrid(g1, g2, indexing="ij")
    L1, L2 = NOMINAL.finger.segment_lengths
    tips = np.stack([L1 * np.cos(G1) + L2 * np.cos(G1 + G2),
                     L1 * np.sin(G1) + L2 * np.sin(G1 + G2)], axis=-1)
    for far in ([0.2, 0.05], [0.0, -0.08], [-0.02, 0.01], [0.01, 0.002], [0.03, -0.06]):
        far = np.array(far)  # [m]
        q = ctrl.finger_target(far)
        d = np.linalg.norm(NOMINAL.finger.fingertip(q)[:2] - far)
        d_grid = np.min(np.linalg.norm(tips - far, axis=-1))
        assert d <= d_grid + 1e-9 and d > d_grid - 2e-4, (far, d, d_grid)


def test_fingertip_calibration_recovers_the_plants_phalanges():
    """Lengths the test sets (outside the sampled ranges) recovered to ≤ 0.1 mm, with what the
    planar fit cannot represent switched off (the motion-capture plane's tilt, the pen's offset
    out of the flexion plane, the joint sensors' harmonic error): its model family then holds
    the plant's finger, so the lengths must come back."""
    d1, d2 = 1.3e-3, -1.1e-3  # [m]
    qe, qf, tips = experiments.fingertip_calibration_run(
        4, values={"proximal_error": d1, "middle_error": d2, "mocap_tilt_x": 0.0,
                   "mocap_tilt_y": 0.0, "pen_offset_z": 0.0, "joint_sensor_nonlinearity": 0.0})
    fit = calibrate_fingertip(NOMINAL, qf, tips)
    truth = np.array([URDF_PROXIMAL + d1, URDF_MIDDLE + d2])
    assert np.max(np.abs(fit.lengths - truth)) <= 1e-4
    # The nominal lengths are 1.1–1.3 mm off: the fit moved them, and its residual is the
    # motion capture's 0.2 mm noise (per axis), not the model error it started with.
    assert fit.rms_before > 2.0 * fit.rms_after
    assert fit.rms_after < 0.25e-3
    # Its standard errors say what the error is: a few hundredths of a millimetre.
    assert fit.standard_errors["proximal"] < 5e-5 and fit.standard_errors["middle"] < 5e-5


def test_fingertip_identifiability_names_the_exact_trade_off():
    """A frame rotation and the MCP sensor zero move the tip identically: unidentifiable (no
    standard error), unfitted."""
    _, qf, tips = experiments.fingertip_calibration_run(2)
    fit = calibrate_fingertip(NOMINAL, qf, tips)
    ident = fit.identifiability
    assert ident.names == FINGERTIP_PARAMETERS
    assert ident.standard_errors[-1] is None and ident.rank < len(FINGERTIP_PARAMETERS)
    assert ident.identifiable[-1] is False and "unidentifiable" in ident.describe(-1)
    v = ident.directions[-1]
    i, j = FINGERTIP_PARAMETERS.index("mocap_rotation"), FINGERTIP_PARAMETERS.index(
        "finger_offset_mcp")
    # The tip depends on φ − o_MCP only: the null direction moves both alike ...
    assert abs(abs(v[i]) - math.sqrt(0.5)) < 1e-6 and abs(v[i] - v[j]) < 1e-6
    # ... and the fit leaves it alone: their sum stays at its nominal zero.
    assert abs(fit.parameters["mocap_rotation"] + fit.parameters["finger_offset_mcp"]) < 1e-12
    with pytest.raises(InvalidInputError):
        calibrate_fingertip(NOMINAL, qf[:10], tips[:10])


FORCE = tasks.load("fingertip_force")


@pytest.fixture(scope="module")
def force_runs():
    return {(v, s): experiments.run_job(experiments.Job(FORCE, v, s)).metrics
            for v in ("feedback", "feedback_no_model") for s in (1, 2)}


def test_force_loop_tracks_both_axes(force_runs):
    """Slow sinusoids in X and Y (0.1 Hz): correlation with the desired force > 0.95."""
    for s in (1, 2):
        m = force_runs["feedback", s]
        assert m["force_corr_pct_x_feedback"] > 95.0 and m["force_corr_pct_y_feedback"] > 95.0
        assert m["force_rmse_n_feedback"] < 0.142  # the seed's 0.142 N


def test_force_loop_beats_the_same_loop_without_the_interaction_model(force_runs):
    for s in (1, 2):
        assert (force_runs["feedback", s]["force_rmse_n_feedback"]
                < force_runs["feedback_no_model", s]["force_rmse_n_feedback_no_model"])


def _tangential_stiffness(seed: int, k: float, force: float = 0.3,
                          subject: str = "human") -> float:
    """Push the pen tip ±``force`` [N] along the MCP's tangent; stiffness from the travel."""
    plant = Plant(seed=seed, subject=subject, finger=np.radians([35.0, 45.0]))
    ctrl = control.FingertipImpedance(NOMINAL, plant.dt, stiffness=(k, k), damping=(0.5, 0.5))
    meas = plant.measure()
    p_d = np.array(ctrl.tip_estimate(tuple(meas.exo.tolist())))
    tip = meas.true_tip
    u = np.array([-tip[1], tip[0]]) / np.linalg.norm(tip)

    def hold(seconds):
        nonlocal meas
        tips = []
        for _ in range(int(seconds / plant.dt)):
            meas = plant.step(ctrl.step(p_d, np.zeros(2), meas))
            tips.append(meas.true_tip)
        return float(np.mean(tips[-300:], axis=0) @ u)

    hold(1.0)
    x = []
    for sign in (1.0, -1.0):
        plant.apply_tip_force(np.array([*(sign * force * u), 0.0]))
        x.append(hold(1.5))
    return 2.0 * force / (x[0] - x[1])


def test_impedance_stiffness_matches_the_command_within_the_plants_own():
    """Along the MCP's tangent the tip's stiffness is the commanded K plus what the plant has.

    The controller does not cancel the finger's passive stiffness and the exo's weight (it works
    from the loaded start): they act in parallel. Measured with K = 0 here, that is the
    tolerance. (Radially the PIP's sheath friction holds the tip: not checked there.) On the
    human finger, where the passive stiffness is: on the testbed finger the measured stiffness
    overshoots K by more than the plant's own (reported on the results page, an open question).
    """
    for seed in (1,):
        own = _tangential_stiffness(seed, 0.0)
        assert 3.0 < own < 20.0
        measured = _tangential_stiffness(seed, 50.0)
        assert abs(measured - 50.0) <= own, (measured, own)


def test_every_command_is_inside_the_motor_limits_and_saturation_is_reported():
    plant = Plant(seed=1)
    meas = plant.measure()
    ctrl = control.ExoFeedback(NOMINAL, plant.dt)
    cmd = ctrl.step(np.array([3.0, 3.0]), np.zeros(2), meas)  # far past the exo's range
    lo, hi = control.MOTOR_LIMITS
    assert np.all(cmd <= hi) and ctrl.limiter.saturated and ctrl.limiter.count == 1
    integral = ctrl.pi._integral.copy()
    ctrl.step(np.array([3.0, 3.0]), np.zeros(2), meas)
    np.testing.assert_array_equal(ctrl.pi._integral, integral)  # no wind-up while clipped
    cmd = ctrl.step(meas.exo, np.zeros(2), meas)
    assert not ctrl.limiter.saturated and np.all((cmd > lo) & (cmd < hi))
    force = control.FingertipForce(NOMINAL, plant.dt)
    with pytest.raises(InvalidInputError, match="f_d"):
        force.step(np.array([np.nan, 0.0]), None, meas)
    with pytest.raises(InvalidInputError, match="meas.exo"):
        force.step(np.zeros(2), None, meas._replace(exo=np.array([0.1, np.nan])))


def test_surface_task_touches_and_the_force_loop_delivers_the_impedance_force():
    """The task's own approach, then a hold (no slide within the run), seed 2: the pen lands on
    the plate and stays, and with the force-sensor loop the plate's normal force is the
    impedance law's (K (p_d − p̂))·(−n) to 0.03 N RMS — three times the sensor's noise σ, the
    floor a loop on that sensor can reach (measured 0.012 N) — and at most half the chain's
    error without the loop. On the human finger, where the claim was measured; the testbed
    finger's chain error with the loop is larger (reported on the results page)."""
    from dataclasses import replace

    task = tasks.load("fingertip_surface")
    hold = replace(task, duration=2.8, reference={**task.reference, "hold_s": 5.0,
                                                  "slide_s": 1.0})
    chain = {}
    for variant in ("impedance_holding_feedback", "impedance_holding"):
        m = experiments.run_job(experiments.Job(hold, variant, 2, "mujoco_human")).metrics
        assert m[f"surface_contact_pct_{variant}"] == 100.0
        chain[variant] = m[f"surface_chain_rmse_n_{variant}"]
    assert chain["impedance_holding_feedback"] < 0.03
    assert chain["impedance_holding_feedback"] < 0.5 * chain["impedance_holding"]


def test_impedance_rejects_a_bad_force_reading_before_any_state_changes():
    from exohand.testbed.ideal import IdealPlant

    plant = IdealPlant(seed=1, start=np.radians([8.0, 13.0]))
    ctrl = control.FingertipImpedance(NOMINAL, 1e-3, force_feedback=10.0)
    meas = plant.measure()
    target = np.array([0.036, 0.05])
    for _ in range(3):
        meas = plant.step(ctrl.step(target, np.zeros(2), meas))
    state = (ctrl._p, ctrl._v, ctrl.F, tuple(ctrl.force._integral), ctrl.force._guess)
    for bad in (np.array([np.nan, 0.0]), np.zeros(3), "force"):
        with pytest.raises(InvalidInputError, match="meas.force"):
            ctrl.step(target, np.zeros(2), meas._replace(force=bad))
        assert (ctrl._p, ctrl._v, ctrl.F, tuple(ctrl.force._integral),
                ctrl.force._guess) == state
