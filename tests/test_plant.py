"""The MuJoCo plant: built from the URDF and its own parameter table, checked against physics."""

import math

import numpy as np
import pytest

import exohand as eh
from exohand.control.nominal import nominal_models
from exohand.errors import InvalidInputError

mujoco = pytest.importorskip("mujoco")
from exohand.testbed import plant as pl  # noqa: E402

# The plant as worn without placement errors: the geometry of the shipped URDF.
AS_DRAWN = {k: 0.0 for k in ("proximal_error", "middle_error", "mount_dx", "mount_dy", "rail_dy",
                             "cuff_dx", "cuff_dy")}
UNLOADED = {**AS_DRAWN, "finger_stiffness_mcp": 0.0, "finger_stiffness_pip": 0.0}
NO_GRAVITY = (0.0, 0.0, 0.0)


def test_every_parameter_is_sourced_or_estimated_and_sampled_within_its_range():
    for subject in pl.SUBJECTS:
        table = pl.parameter_table(subject)
        for name, p in table.items():
            assert p.source.startswith(("[R]", "[E]")), name
            assert p.low <= p.high, name
        for seed in range(5):
            v = pl.sample_parameters(seed, subject=subject)
            for name, p in table.items():
                assert p.low <= v[name] <= p.high, name


def test_deterministic_per_seed_and_different_seeds_differ():
    def run(seed):
        plant = pl.Plant(seed=seed, settle=0.05)
        out = []
        for k in range(200):
            r = plant.step(plant.measure().true_motor * 0 + 0.05 * math.sin(0.02 * k))
            out.append(np.concatenate([r.exo, r.finger, r.motor, r.tip, r.true_exo]))
        return np.array(out)

    np.testing.assert_array_equal(run(3), run(3))
    assert pl.sample_parameters(3) != pl.sample_parameters(4)
    assert np.max(np.abs(run(3) - run(4))) > 1e-3


def test_loops_close_at_rest_without_load():
    """No gravity, no finger stiffness, springs in their dead band: nothing loads the straps."""
    for seed in (1, 2):
        plant = pl.Plant(seed=seed, values=UNLOADED, gravity=NO_GRAVITY,
                         finger=np.radians([30.0, 50.0]), settle=0.5)
        assert max(plant.closure_residuals().values()) < 1e-6


def _strap_rows(plant):
    d = plant.data
    eq = d.efc_type[:d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY
    return d.efc_force[:d.nefc][eq].reshape(2, 3), d.efc_pos[:d.nefc][eq].reshape(2, 3)


def test_strap_deflection_is_the_cited_strap_stiffness():
    """Under load (gravity, finger stiffness) each loop gaps by |strap force| / K_strap."""
    plant = pl.Plant(seed=2, subject="human", finger=np.radians([30.0, 50.0]), settle=1.0)
    mujoco.mj_forward(plant.model, plant.data)
    force, _ = _strap_rows(plant)
    K = plant.values["strap_stiffness"]
    for i, loop in enumerate(pl.LOOPS):
        gap = plant.closure_residuals()[loop]
        assert gap > 1e-5  # loaded: the straps do give
        assert gap == pytest.approx(np.linalg.norm(force[i]) / K, rel=0.02)


def test_closed_form_model_agrees_with_the_plant_up_to_strap_compliance():
    """Unloaded, the URDF in MuJoCo and the closed-form exo model agree on the finger angles;
    loaded by gravity and the finger's passive stiffness, they differ by an amount that scales
    with the strap compliance (10x stiffer straps: 10x smaller, within 15 %)."""
    model = nominal_models()
    # Near the straight finger, away from its resting posture: the passive springs load the
    # straps (at the resting posture they carry only the links' weight).
    qf0 = np.radians([5.0, 10.0])
    plant = pl.Plant(seed=1, subject="human", values=UNLOADED, gravity=NO_GRAVITY, finger=qf0,
                     settle=0.5)
    r = plant.measure()
    np.testing.assert_allclose(model.exo.finger_angles(r.true_exo), r.true_finger, atol=1e-6)
    errors = []
    for scale in (1.0, 10.0):
        K = scale * pl.SUBJECT_PARAMETERS["human"]["strap_stiffness"].low
        plant = pl.Plant(seed=1, subject="human", values={**AS_DRAWN, "strap_stiffness": K},
                         finger=qf0, settle=1.0)
        r = plant.measure()
        errors.append(model.exo.finger_angles(r.true_exo) - r.true_finger)
    assert np.max(np.abs(errors[0])) > np.radians(0.5)  # the compliance matters at the cited K
    # The error's size (dominated by the PIP, 3.7° here) scales as 1/K; a component 100× smaller
    # (the MCP's, 0.4°) carries second-order terms at the soft end, so compare the norms.
    ratio = np.linalg.norm(errors[0]) / np.linalg.norm(errors[1])
    assert ratio == pytest.approx(10.0, rel=0.15)


def test_tip_force_gives_jt_f_on_the_finger_and_eq6_on_the_exo():
    """A known force at the pen tip: the finger joints carry Jᵀf (closed-form finger model) and
    the SEA springs carry J_feᵀ of the strap torques (closed-form exo model, Eq. 6), at the
    plant's static equilibrium — an independent check of the force chain in a physics engine.
    The straps gap under load, so the loops are those of a slightly deformed linkage: the Eq. 6
    error is a few % at strap stiffness K and ten times smaller at 10 K."""
    model = nominal_models()
    f = np.array([0.3, -0.4, 0.0])
    errors = []
    for K in (3e3, 3e4):
        plant = pl.Plant(seed=3, subject="human", values={**AS_DRAWN, "cable_pretension": 0.0,
                                                          "strap_stiffness": K},
                         gravity=NO_GRAVITY, finger=np.radians([30.0, 50.0]), settle=0.2)
        plant.apply_tip_force(f)
        r = plant.settle(1.5)
        d, dof = plant.data, plant._ids.dof
        fcols = [dof[n] for n in pl.FINGER_JOINTS]
        ecols = [dof[n] for n in pl.EXO_JOINTS]
        assert np.max(np.abs(d.qvel)) < 1e-6  # static
        J = model.finger.planar_jacobian(r.true_finger)
        tau_straps = d.qfrc_constraint[fcols]
        tau_finger = d.qfrc_passive[fcols]  # the finger's own stiffness
        np.testing.assert_allclose(-(tau_straps + tau_finger), J.T @ f[:2], rtol=1e-6)
        _, Jfe = model.exo.finger_angles_and_jacobian(r.true_exo)
        expected = Jfe.T @ tau_straps
        errors.append((d.qfrc_passive[ecols] - expected) / expected)
    assert np.max(np.abs(errors[0])) < 0.06
    np.testing.assert_allclose(errors[0] / errors[1], 10.0, rtol=0.2)


def test_backlash_dead_band_is_visible_in_motor_vs_joint_logs():
    """Slow motor triangle on one joint, (almost) no load: the joint stands still while the
    motor crosses the dead band, so the motor-vs-joint loop is as wide as the plant's dead band
    (the springs deflect only by the small damping load of the motion: < 5 %)."""
    values = {**UNLOADED, "cable_pretension": 0.0, "finger_damping": 2e-4,
              "finger_friction": 0.0}
    for i, loop in enumerate(pl.LOOPS):
        plant = pl.Plant(seed=5, values=values, gravity=NO_GRAVITY, settle=0.2)
        v = plant.values
        m0 = plant.measure().true_motor.copy()
        amp, period = 0.08, 8.0
        n = int(2 * period / plant.dt)
        t = np.arange(n) * plant.dt
        tri = amp * (2.0 / np.pi) * np.arcsin(np.sin(2.0 * np.pi * t / period))
        motor, joint = np.zeros(n), np.zeros(n)
        for k in range(n):
            cmd = m0.copy()
            cmd[i] += tri[k]
            r = plant.step(cmd)
            motor[k], joint[k] = r.true_motor[i], r.true_exo[i]
        s = slice(n // 2, n)  # second period
        width = 2.0 * v[f"backlash_{loop}"]  # c_r − c_l at the motor [rad]
        # Loop width: motor angle on the rising and on the falling branch at the same joint
        # angle (mid travel, where the motion is steady).
        m, q = motor[s], joint[s]
        rising = np.gradient(m) > 0
        mid = 0.5 * (q.min() + q.max())
        up, down = (np.interp(mid, *_monotone(q[b], m[b])) for b in (rising, ~rising))
        assert abs(up - down) == pytest.approx(width, rel=0.05), loop


def _monotone(x, y):
    order = np.argsort(x)
    return x[order], y[order]


def test_force_sensor_sees_the_pen_contact():
    """Pushing into the socket: the force sensor reads the springs' deflection × stiffness."""
    plant = pl.Plant(seed=4, finger=np.radians([35.0, 45.0]), force_sensor=True)
    assert np.max(np.abs(plant.measure().true_force)) < 1e-3  # tared at the start
    m0 = plant.measure().true_motor
    r = plant.step(m0)
    for _ in range(500):
        r = plant.step(m0 + np.array([0.04, 0.04]))
    assert np.linalg.norm(r.true_force) > 0.1
    k = plant.values["force_springs"]
    x = plant.joint_positions(("force_x", "force_y"))
    x0 = plant._spring_rest
    np.testing.assert_allclose(r.true_force, k * (x - x0), rtol=0.02, atol=2e-3)
    free = pl.Plant(seed=4, finger=np.radians([35.0, 45.0]))
    assert np.all(free.measure().force == 0.0)


def test_motor_commands_saturate_and_encoders_quantise():
    plant = pl.Plant(seed=0, settle=0.05)
    for _ in range(400):
        r = plant.step(np.array([10.0, -10.0]))
    v = plant.values
    assert v["motor_lower"] - 1e-3 <= r.true_motor.min()
    assert r.true_motor.max() <= v["motor_upper"] + 1e-3
    steps = r.motor / v["motor_encoder_step"]
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-9)
    with pytest.raises(eh.InvalidInputError, match="motor_command must be 2 finite numbers"):
        plant.step(np.array([np.nan, 0.0]))


def test_repr_and_unknown_parameter():
    assert "Plant(seed=0" in repr(pl.Plant(seed=0, settle=0.0))
    with pytest.raises(eh.InvalidInputError, match="unknown plant parameter 'nope'"):
        pl.Plant(values={"nope": 1.0})


def test_import_exohand_does_not_load_mujoco():
    import subprocess
    import sys

    code = "import sys, exohand; print('mujoco' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def _plate_plant(seed=4, **kw):
    probe = pl.Plant(seed=seed, finger=np.radians([35.0, 45.0]), **kw)
    tip = probe.measure().true_tip
    # The plate's face 1 mm below the settled pen (palmar side), facing the finger: the same
    # seed settles the same way, so the plant's pen settles 1 mm above it.
    face = (float(tip[0]), float(tip[1]) + pl.PEN_RADIUS + 1e-3)
    return pl.Plant(seed=seed, finger=np.radians([35.0, 45.0]), surface=(face, (0.0, -1.0)),
                    **kw), face


def test_touch_surface_force_sensor_carries_an_added_push():
    """A blocked pen: a push added at the tip goes into the plate, and the sensor reads it.

    With the motors holding, the pen pressed onto the rigid plate cannot move, so the finger's
    joint torques barely change: an extra (0, +1 N) at the tip must appear in the plate's
    sensor. Tolerance 5 %: the soft contact (2 ms time constant) lets the pen sink further
    (asserted < 0.1 mm), and that travel loads the finger's compliant chain (straps, SEA
    springs), which then carries ≈ 4 % of the added push (measured 0.962 N of 1 N, seed 4).
    """
    plant, face = _plate_plant()
    assert np.max(np.abs(plant.measure().true_force)) < 1e-9  # tared, off the plate
    hold = plant.measure().true_motor

    def press(f):
        plant.apply_tip_force(np.array([0.1, f, 0.0]))
        for _ in range(400):
            r = plant.step(hold)
        return r

    a, b = press(1.0), press(2.0)
    assert a.true_tip[1] + pl.PEN_RADIUS == pytest.approx(face[1], abs=2e-4)  # on the plate
    assert 0.0 < b.true_tip[1] - a.true_tip[1] < 1e-4
    np.testing.assert_allclose(b.true_force - a.true_force, [0.0, 1.0], atol=0.05)
    assert a.true_force[1] > 0.3  # it carries the push (the pen's force on the plate: +y)


def test_touch_surface_rejects_bad_placements():
    with pytest.raises(InvalidInputError, match="not both"):
        pl.Plant(seed=1, force_sensor=True, surface=((0.04, 0.05), (0.0, -1.0)))
    with pytest.raises(InvalidInputError, match="inside the plate"):
        pl.Plant(seed=1, finger=np.radians([35.0, 45.0]), surface=((0.04, 0.02), (0.0, -1.0)))
    for bad in (((0.04, 0.05), (0.0, 0.0)), ((0.04, np.nan), (0.0, -1.0)), ((0.04,), (0, 1)),
                "plate", ((5.0, 0.0), (0.0, -1.0))):
        with pytest.raises(InvalidInputError, match="surface"):
            pl.Plant(seed=1, surface=bad)


def test_pushes_settles_and_commands_are_checked_and_a_reset_raises():
    """apply_tip_force, settle and step refuse what is not a number of the right shape and
    range (a NaN force had frozen the plant at its start through MuJoCo's auto-reset); a step
    MuJoCo had to reset raises."""
    plant = pl.Plant(seed=1)
    for bad, match in (([np.nan, 0.0, 0.0], "finite"), ([1.0, 2.0], "shape"),
                       ("ab", "array of numbers"), ([1e6, 0.0, 0.0], "within ±100 N")):
        with pytest.raises(eh.InvalidInputError, match=match):
            plant.apply_tip_force(bad)
    assert plant._tip_force is None  # refused: nothing pushes
    for call, match in ((lambda: plant.settle(float("nan")), "finite"),
                        (lambda: plant.settle("1"), "real number"),
                        (lambda: plant.step("ab"), "2 finite numbers"),
                        (lambda: pl.Plant(seed=1, gravity=(np.nan, 0.0, 0.0)), "gravity")):
        with pytest.raises(eh.InvalidInputError, match=match):
            call()
    plant.step([0.0, 0.0])
    plant.data.qpos[0] = 1e11  # a state MuJoCo cannot step: it resets to the start
    with pytest.raises(eh.errors.ExohandError, match="diverged"):
        plant.step([0.0, 0.0])
