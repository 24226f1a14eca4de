"""The SEA drive calibration (issue 22's calibrated variant): fit_drives on logs of known drives."""

import numpy as np
import pytest

import exohand as eh
from exohand.control.drive_calibration import MIN_SAMPLES, fit_drives
from exohand.control.grasp import GraspContact, HandGraspController
from exohand.errors import InvalidInputError


class _Meas:
    def __init__(self, motor, exo):
        self.motor, self.exo = motor, exo


@pytest.fixture(scope="module")
def hx():
    return eh.HandExo.maestro(eh.Hand.default())


def _log(hx, finger, rates, edges, rng, n=400, noise=0.0):
    """Stretches and the torques drives of these rates [N·m/m] and edges [m] carry there."""
    drives = hx.drives[finger]
    x = np.empty((n, len(drives)))
    tau = np.empty_like(x)
    for i, (K, e) in enumerate(zip(rates, edges, strict=True)):
        sign = 1.0 if e >= 0.0 else -1.0
        # a grasp's load: 5-80 mN·m on that side, both ramps
        load = sign * rng.uniform(0.005, 0.08, n)
        x[:, i] = e + load / K
        tau[:, i] = load + rng.normal(0.0, noise, n)
    return x, tau


def test_known_rates_and_edges_are_recovered_and_used_by_the_controller(hx):
    rng = np.random.default_rng(3)
    nominal = hx.drives["index"]
    rates = [0.8 * 2 * d.sea.k * d.sea.r_j for d in nominal]
    edges = [1.5 * d.sea.r_m * d.backlash[0] for d in nominal[:3]] + [
        1.3 * nominal[3].sea.r_m * nominal[3].backlash[1]]  # the DIP loaded the other way
    x, tau = _log(hx, "index", rates, edges, rng)
    cal, fits = fit_drives(hx, {"index": x}, {"index": tau})
    for r, K, e in zip(fits["index"], rates, edges, strict=True):
        assert r.fitted, r.reason
        assert r.side == ("r" if e > 0 else "l")
        np.testing.assert_allclose([r.rate, r.edge], [K, e], rtol=1e-9)
        assert r.rms < 1e-12
    # the controller on the calibrated HandExo reads those torques back from the stretches
    contacts = {"index": GraspContact(np.zeros(3), np.array([1.0, 0.0, 0.0]), np.zeros(3))}
    ctrl = HandGraspController(cal, contacts)
    for k in range(0, 400, 37):
        # motor angles whose stretch is x[k] at exo angles 0 (the zero not yet read: z = 0)
        qe = np.zeros(4)
        motor = np.array([(xi + d.sea.r_j * (0.0 - d.sea.theta_j0)) / d.sea.r_m
                          for xi, d in zip(x[k], cal.drives["index"], strict=True)])
        np.testing.assert_allclose(ctrl.sea_torques("index", motor, qe), tau[k], atol=1e-12)
    # the nominal HandExo reads them wrong (the fit changed something)
    nominal_ctrl = HandGraspController(hx, contacts)
    motor = np.array([(xi + d.sea.r_j * (0.0 - d.sea.theta_j0)) / d.sea.r_m
                      for xi, d in zip(x[0], hx.drives["index"], strict=True)])
    assert np.max(np.abs(nominal_ctrl.sea_torques("index", motor, np.zeros(4)) - tau[0])) > 1e-3
    # the fingers not logged keep their own drives
    assert cal.drives["thumb"] == hx.drives["thumb"]


def test_noisy_logs_fit_within_their_noise(hx):
    rng = np.random.default_rng(4)
    nominal = hx.drives["thumb"]
    rates = [1.1 * 2 * d.sea.k * d.sea.r_j for d in nominal]
    edges = [0.7 * d.sea.r_m * d.backlash[0] for d in nominal]
    x, tau = _log(hx, "thumb", rates, edges, rng, n=4000, noise=1e-3)  # 1 mN·m noise
    _, fits = fit_drives(hx, {"thumb": x}, {"thumb": tau})
    for r, K, e in zip(fits["thumb"], rates, edges, strict=True):
        assert r.fitted
        # 4000 samples over a 75 mN·m span, 1 mN·m noise: the slope to ≈ 0.1 %, measured
        assert abs(r.rate / K - 1.0) < 0.01
        assert abs(r.edge - e) < 0.01 * abs(e) + 2e-7  # 0.2 µm of cable
        assert 0.9e-3 < r.rms < 1.1e-3


def test_drives_the_log_does_not_determine_keep_their_nominal_values(hx):
    rng = np.random.default_rng(5)
    nominal = hx.drives["middle"]
    n = 400
    x = rng.normal(0.0, 1e-4, (n, 4))
    tau = np.zeros((n, 4))
    tau[:, 0] = 1e-3  # never engaged
    tau[:, 1] = 0.01 + rng.uniform(0.0, 0.005, n)  # engaged, but a 5 mN·m span
    tau[: MIN_SAMPLES - 1, 2] = np.linspace(0.01, 0.08, MIN_SAMPLES - 1)  # too few
    K = 2 * nominal[3].sea.k * nominal[3].sea.r_j
    tau[:, 3] = np.linspace(0.01, 0.08, n)
    x[:, 3] = -1e-4 + tau[:, 3] / K  # a positive-side edge below zero: not a c_r
    cal, fits = fit_drives(hx, {"middle": x}, {"middle": tau})
    reasons = [r.reason for r in fits["middle"]]
    assert not any(r.fitted for r in fits["middle"])
    assert "no sample loaded" in reasons[0]
    assert "span" in reasons[1]
    assert "engaged samples" in reasons[2]
    assert "wrong side" in reasons[3]
    assert cal.drives["middle"] == nominal


def test_a_rate_far_from_the_nominal_one_is_refused(hx):
    rng = np.random.default_rng(6)
    d = hx.drives["index"]
    rates = [10.0 * 2 * dd.sea.k * dd.sea.r_j for dd in d]
    x, tau = _log(hx, "index", rates, [dd.sea.r_m * dd.backlash[0] for dd in d], rng)
    _, fits = fit_drives(hx, {"index": x}, {"index": tau})
    assert all(not r.fitted and "outside" in r.reason for r in fits["index"])


def test_a_dead_band_wider_than_half_the_motors_travel_is_refused(hx):
    """A log whose torque starts 0.6 rad of motor out (a band no drive could work across:
    the motor's travel is 1.15 rad) keeps the nominal drive; one at 1.5× nominal (the plants'
    widest) or 5× (what the human hand's straps read as slack) is fitted."""
    rng = np.random.default_rng(7)
    d = hx.drives["index"]
    rates = [2 * dd.sea.k * dd.sea.r_j for dd in d]
    for edges, fitted in (([0.6 * dd.sea.r_m for dd in d], False),
                          ([1.5 * dd.sea.r_m * dd.backlash[0] for dd in d], True),
                          ([5.0 * dd.sea.r_m * dd.backlash[0] for dd in d], True)):
        x, tau = _log(hx, "index", rates, edges, rng)
        _, fits = fit_drives(hx, {"index": x}, {"index": tau})
        assert all(r.fitted == fitted for r in fits["index"]), [r.reason for r in fits["index"]]
        if not fitted:
            assert all("beyond half the motor's travel" in r.reason for r in fits["index"])


@pytest.mark.parametrize("stretch, torque, match", [
    ({"ring": np.zeros((5, 4))}, {"ring": np.zeros((5, 4))}, "unknown finger"),
    ({"index": np.zeros((5, 4))}, {"thumb": np.zeros((5, 4))}, "same fingers"),
    ({"index": np.zeros((5, 3))}, {"index": np.zeros((5, 3))}, r"\(samples, 4\)"),
    ({"index": np.zeros((5, 4))}, {"index": np.zeros((6, 4))}, "same shape"),
    ({"index": np.full((5, 4), np.nan)}, {"index": np.zeros((5, 4))}, "finite"),
    ({"index": "x"}, {"index": np.zeros((5, 4))}, "array"),
    ({}, {}, "non-empty"),
])
def test_bad_logs_raise_typed_errors(hx, stretch, torque, match):
    with pytest.raises(InvalidInputError, match=match):
        fit_drives(hx, stretch, torque)


def test_bad_thresholds_raise_typed_errors(hx):
    log = {"index": np.zeros((5, 4))}
    for kwargs, match in (({"min_torque": -1.0}, "min_torque"), ({"min_span": np.nan},
                                                                 "min_span"),
                          ({"min_samples": 1}, "min_samples"), ({"min_samples": 2.5},
                                                                "min_samples")):
        with pytest.raises(InvalidInputError, match=match):
            fit_drives(hx, log, log, **kwargs)
    with pytest.raises(InvalidInputError, match="HandExo"):
        fit_drives("hx", log, log)


def _controller(hx, hand, q):
    p = hand.fingertip_in_hand("index", q, point="pad")
    contacts = {"index": GraspContact(p, np.array([0.0, 1.0, 0.0]), np.zeros(3))}
    return HandGraspController(hx, contacts, posture={"index": q}, close_time=0.0,
                               blend_time=0.0, gravity_hand=np.array([0.0, -9.81, 0.0]))


def test_load_torques_are_the_steps_chain_bit_for_bit(hx):
    """At the first step the posture term is exactly zero (set-point = reading, no velocity)
    and the blend complete, so the demand is the chain alone: what load_torques gives."""
    hand = hx.hand
    q = np.radians([5.0, 40.0, 45.0, 25.0])
    qe = hx.modules["index"].exo_angles(q)
    force = np.array([0.2, -0.9, 0.1])
    ctrl = _controller(hx, hand, q)
    ctrl.step(_Meas({"index": np.zeros(4)}, {"index": qe}), forces={"index": force})
    tau = ctrl.load_torques("index", qe, force)
    assert np.array_equal(ctrl.tau_d["index"], tau)
    assert np.max(np.abs(tau)) > 1e-3  # a real load (the force and the links' weight)


def test_the_motor_zeros_do_not_depend_on_the_fitted_drives_and_the_fit_reads_back(hx):
    rng = np.random.default_rng(7)
    nominal = hx.drives["index"]
    rates = [1.3 * 2 * d.sea.k * d.sea.r_j for d in nominal]
    edges = [0.6 * d.sea.r_m * d.backlash[0] for d in nominal]
    x, tau = _log(hx, "index", rates, edges, rng)
    cal, fits = fit_drives(hx, {"index": x}, {"index": tau})
    assert all(r.fitted for r in fits["index"])
    hand = hx.hand
    q = np.radians([5.0, 40.0, 45.0, 25.0])
    qe = hx.modules["index"].exo_angles(q)
    first = _Meas({"index": np.array([0.01, -0.02, 0.03, 0.005])}, {"index": qe})
    a, b = _controller(hx, hand, q), _controller(cal, hand, q)
    a.step(first, forces={"index": np.zeros(3)})
    b.step(first, forces={"index": np.zeros(3)})
    assert np.array_equal(a._zero["index"], b._zero["index"])
    # after the zero: the calibrated controller reads K (x − e) on the fitted side
    motor = first.motor["index"] + np.array([0.05, 0.04, 0.06, 0.05])
    stretch = b.sea_stretch("index", motor, qe)
    assert np.all(stretch > np.array(edges))  # beyond each fitted edge: engaged
    np.testing.assert_allclose(b.sea_torques("index", motor, qe),
                               np.array(rates) * (stretch - np.array(edges)), rtol=1e-12)


def test_the_pinchs_delivered_force_reads_a_known_press_back(hx):
    """hand_experiments._delivered (the pinch's error split): springs that read exactly the
    torques a press of 1.5 N along the normal and the links' weight need give 1.5 N; the
    weight's torques alone 0 N; a reading off the normal's span (a torque no normal force
    makes, orthogonal to it) adds nothing: least squares keeps the normal part. The demand
    (tau_d) is read the same way."""
    from exohand.testbed.hand_experiments import _delivered

    hand = hx.hand
    q = np.radians([5.0, 40.0, 45.0, 25.0])
    qe = hx.modules["index"].exo_angles(q)
    n = np.array([0.0, 1.0, 0.0])
    ctrl = _controller(hx, hand, q)
    weight = ctrl.load_torques("index", qe, np.zeros(3))
    unit = ctrl.load_torques("index", qe, n) - weight
    assert np.max(np.abs(weight)) > 1e-4  # the links' weight is in the springs' load
    off = np.random.default_rng(3).normal(size=unit.size)
    off -= (off @ unit) / (unit @ unit) * unit  # orthogonal to the normal's torques
    for press, demand in ((1.5, 0.0), (0.0, 2.0)):
        ctrl.tau_measured["index"] = ctrl.load_torques("index", qe, press * n) + 0.01 * off
        ctrl.tau_d["index"] = ctrl.load_torques("index", qe, demand * n)
        got = _delivered(ctrl, "index", qe, n)
        assert got == pytest.approx((press, demand), abs=1e-9)


def test_the_pinchs_split_leaves_the_run_as_it_was(monkeypatch):
    """Reading the split (two load_torques calls a finger every 10th step) changes nothing in
    the run: the same run with it stubbed out scores the same, bit for bit."""
    from exohand.testbed import hand_experiments as he

    hx = eh.HandExo.maestro(eh.Hand.default())
    pp = he.pinch_posture(hx)
    a = he.pinch_run(hx, seed=1, duration=0.2, score_from=0.0, posture=pp)
    monkeypatch.setattr(he, "_delivered", lambda *args: (0.0, 0.0))
    b = he.pinch_run(hx, seed=1, duration=0.2, score_from=0.0, posture=pp)
    for key in ("rmse", "bias", "contact", "saturation"):
        assert a[key] == b[key]
    assert np.array_equal(a["measured"], b["measured"])
    assert a["loop_rmse"] != b["loop_rmse"]  # the stub did replace the split
