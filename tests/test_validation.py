"""Issue 12: every defect it lists, pinned with the exact message text."""

import math

import numpy as np
import pytest

import exohand as eh
from exohand import tasks
from exohand.control.controllers import (
    ExoFeedback,
    ExoFeedbackBacklash,
    FingertipForce,
    FingertipPosition,
    LinearFingerFeedback,
    ModelBased,
)
from exohand.exo import linkage
from exohand.exo.loops import PlacoClosure
from exohand.testbed import experiments
from exohand.testbed.ideal import IdealPlant as Testbed
from exohand.testbed.ideal import PlantParameters

Q = np.radians([5.0, 30.0, 40.0, 20.0])


def _message(call) -> str:
    with pytest.raises(eh.ExohandError) as info:
        call()
    return str(info.value)


# ---------------------------------------------------------------------- arrays and numbers
def test_complex_arrays_are_rejected(index):
    with pytest.raises(eh.InvalidInputError) as info:
        index.fingertip(Q + 0j)
    assert str(info.value).startswith("q must be an array of real numbers [rad], got array(")
    assert str(info.value).endswith("(dtype complex128)")


def test_numeric_strings_are_not_angles(index):
    assert _message(lambda: index.fingertip(["0", "0.1", "0.2", "0.3"])) == (
        "q must be an array of numbers, got ['0', '0.1', '0.2', '0.3']")
    assert _message(lambda: index.fingertip("0.1")) == "q must be an array of numbers, got '0.1'"


def test_bools_and_objects_are_not_numbers(index):
    assert _message(lambda: index.fingertip(np.array([True, False, True, False]))) == (
        "q must be an array of real numbers [rad], got array([ True, False,  True, False]) "
        "(dtype bool)")
    msg = _message(lambda: index.fingertip(np.array([0.0, 0.1, None, 0.2], dtype=object)))
    assert msg.endswith("(dtype object)")
    assert _message(lambda: eh.SEA(k=True, r_j=0.0125, r_m=0.01383)) == (
        "SEA.k must be a finite number > 0 [N/m], got True (a bool, not a number)")


def test_fingertip_force_max_condition_nan(index):
    assert _message(lambda: index.fingertip_force(Q, np.zeros(4), max_condition=float("nan"))) \
        == "max_condition must be a finite number > 0, got nan"
    assert _message(lambda: index.fingertip_force(Q, np.zeros(4), max_condition=-1.0)) == (
        "max_condition must be a finite number > 0, got -1.0")


def test_pose_frame_must_be_a_name(index):
    assert _message(lambda: index.pose(Q, frame=5)) == (
        "frame must be a frame name (a string), got 5")


def test_hand_base_must_be_rigid(index):
    assert _message(lambda: eh.Finger(index.model, name="index", T_hand_base=2 * np.eye(4))) == (
        "T_hand_base must be a rigid transform (rotation part orthonormal with det +1, last "
        "row 0 0 0 1), got rotation error |RᵀR − I| = 3, det R = 8, last row "
        "[0.0, 0.0, 0.0, 2.0]")


def test_urdf_with_upper_below_lower_limit():
    text = """<robot name="x"><link name="index_base"/>
      <joint name="index_mcp" type="revolute"><parent link="index_base"/><child link="a"/>
      <axis xyz="0 0 1"/><limit lower="1" upper="-1" effort="1" velocity="1"/></joint>
      <link name="a"/></robot>"""
    assert _message(lambda: eh.Finger.from_urdf_string(text, name="index")) == (
        "the model of finger 'index': joint 'index_mcp' has lower limit 1 > upper limit -1; a "
        "joint range must be ordered")


# ---------------------------------------------------------------------- linkage, transmission
def test_linkage_nan_inputs():
    fb = linkage.FourBar(0.03, 0.04, 0.02)
    assert _message(lambda: fb.output(float("nan"), d=0.04)) == (
        "theta2 must be finite [rad], got nan")
    assert _message(lambda: fb.output(0.5, d=float("nan"))) == "d must be finite [m], got nan"
    assert _message(lambda: fb.input(np.array([0.1, np.nan]), d=0.04)) == (
        "theta4 contains NaN or inf (first at index [1]); every value must be finite")
    assert _message(lambda: fb.output("0.5", d=0.04)) == (
        "theta2 must be an array of numbers, got '0.5'")
    sc = linkage.SliderCrank((-0.02, -0.02), 0.06, 0.006)
    assert _message(lambda: sc.output(float("nan"))) == "psi must be finite [rad], got nan"
    assert _message(lambda: sc.input(math.inf)) == "theta must be finite [rad], got inf"
    assert _message(lambda: linkage.FourBar(0.03, True, 0.02)) == (
        "four-bar: link length b must be > 0 and <= 1000 [m], got True")


def test_transmission_nan_inputs():
    sea = eh.SEA.maestro_mcp()
    assert _message(lambda: sea.torque(float("nan"), 0.0)) == (
        "theta_m must be finite [rad], got nan")
    assert _message(lambda: sea.motor_angle(0.1, [0.0, np.nan])) == (
        "theta_j contains NaN or inf (first at index [1]); every value must be finite")
    inv = eh.SmoothBacklashInverse(1.1, 0.01, -0.01)
    assert _message(lambda: inv.command(0.1, float("nan"))) == (
        "velocity must be finite [rad/s], got nan")


def test_backlash_step_nan_raises_and_keeps_its_state():
    bl = eh.Backlash(1.1, 0.01, -0.01)
    bl.step(0.2)
    before = bl.output
    assert _message(lambda: bl.step(float("nan"))) == "theta_m must be finite [rad], got nan"
    assert bl.output == before
    assert _message(lambda: bl.run([0.1, np.inf])) == (
        "theta_m contains NaN or inf (first at index [1]); every value must be finite")


def test_exo_geometry_is_checked():
    assert _message(lambda: eh.ExoGeometry(crank=float("nan"))) == (
        "ExoGeometry.crank must be finite, got nan")
    assert _message(lambda: eh.ExoGeometry(slide_range=(0.06, 0.005))) == (
        "ExoGeometry.slide_range must be ordered, lower < upper, got (0.06, 0.005)")
    assert _message(lambda: eh.ExoGeometry(pip_links=(0.03, -0.03, 0.01))) == (
        "ExoGeometry.pip_links must be > 0, got (0.03, -0.03, 0.01)")
    assert _message(lambda: eh.ExoGeometry(mcp_pivot=(0.0, 0.0, 0.0))) == (
        "ExoGeometry.mcp_pivot must be a tuple of 2 numbers, got (0.0, 0.0, 0.0)")


def test_plant_parameters_are_checked():
    assert _message(lambda: PlantParameters(dt=float("nan"))) == (
        "PlantParameters.dt must be finite, got nan")
    assert _message(lambda: PlantParameters(dt=0.0)) == "PlantParameters.dt must be > 0, got 0.0"
    assert _message(lambda: PlantParameters(motor_limits=(1.0, -1.0))) == (
        "PlantParameters.motor_limits must be ordered, lower < upper, got (1.0, -1.0)")
    assert _message(lambda: PlantParameters(joint_sensor_noise=-0.1)) == (
        "PlantParameters.joint_sensor_noise must be >= 0, got -0.1")
    assert _message(lambda: PlantParameters(backlash_pip=(-0.01, 0.01))) == (
        "PlantParameters.backlash_pip must be (c_r, c_l) with c_l <= 0 <= c_r [rad], got "
        "(-0.01, 0.01)")
    assert _message(lambda: PlantParameters().scaled(noise=float("nan"))) == (
        "PlantParameters.noise_scale must be finite, got nan")


# ---------------------------------------------------------------------- IK
def test_ik_weights_scale_invariance(index):
    p = index.fingertip(Q) + np.array([0.004, -0.003, 0.002])
    scaled = index.ik(p, distal_flexion=1.0, weights=(1e6, 1e6, 1e6, 3.3e3))
    plain = index.ik(p, distal_flexion=1.0, weights=(1.0, 1.0, 1.0, 3.3e-3))
    np.testing.assert_allclose(scaled.q, plain.q, atol=1e-9)
    tiny = index.ik(p, distal_flexion=1.0, weights=(1e-6, 1e-6, 1e-6, 3.3e-9))
    np.testing.assert_allclose(tiny.q, plain.q, atol=1e-9)
    for target in ([0.05, 0.02, 0.0], [0.06, 0.03, 0.01], [0.2, 0.0, 0.0]):
        res = index.ik(np.array(target), distal_flexion=1.0, weights=(1e6, 1e6, 1e6, 3.3e3))
        assert np.isfinite(res.q).all()


def test_ik_distal_flexion_range(index):
    p = index.fingertip(Q)
    assert _message(lambda: index.ik(p, distal_flexion=1e155)) == (
        "distal_flexion must be in [-6.28319, 6.28319] [rad], got 1e+155")
    assert _message(lambda: index.ik(p, distal_flexion=-7.0)) == (
        "distal_flexion must be in [-6.28319, 6.28319] [rad], got -7.0")
    assert _message(lambda: index.ik(p, distal_flexion="1.0")) == (
        "distal_flexion must be a real number [rad], got '1.0' (a string, not a number)")


@pytest.mark.parametrize("distance", [1e3, 1e9, 1e12])
def test_ik_huge_targets_give_the_straight_finger(index, distance):
    res = index.ik(np.array([distance, 0.0, 0.0]), distal_flexion=0.0)
    assert not res.converged
    np.testing.assert_allclose(res.q, 0.0, atol=1e-5)
    reach = float(np.linalg.norm(index.fingertip(np.zeros(4))))
    assert res.position_error == pytest.approx(distance - reach, rel=1e-12)


def test_ik_straight_finger_beats_local_optimum(index):
    # The case: [0.2, 0, 0] m, where placo alone stalled on a bent local optimum.
    res = index.ik(np.array([0.2, 0.0, 0.0]))
    reach = float(np.linalg.norm(index.fingertip(np.zeros(4))))
    assert res.position_error == pytest.approx(0.2 - reach, rel=1e-9)


def test_unreachable_error_carries_the_distance(index):
    reach = float(np.linalg.norm(index.fingertip(np.zeros(4))))
    with pytest.raises(eh.UnreachableTargetError) as info:
        index.ik(np.array([0.2, 0.0, 0.0]), distal_flexion=1.0, strict=True)
    assert info.value.distance == pytest.approx(0.2 - reach, rel=1e-9)
    assert f"{info.value.distance:.6g} m from the workspace" in str(info.value)
    assert info.value.result is not None and not info.value.result.converged


def test_ik_other_options(index):
    p = index.fingertip(Q)
    assert _message(lambda: index.ik(p, max_iterations=0)) == (
        "max_iterations must be an integer >= 1, got 0")
    assert _message(lambda: index.ik(p, strict="yes")) == (
        "strict must be True or False, got 'yes'")
    assert _message(lambda: index.ik(p, method=3)) == (
        "unknown method 3; expected one of: auto, analytic, placo")


# ---------------------------------------------------------------------- loops
@pytest.fixture(scope="module")
def closure():
    exo_joints = ("index_exo_mcp_abad", "index_exo_mcp", "index_exo_pip", "index_exo_dip")
    return PlacoClosure(eh.assets.urdf_path("index_exo"), fixed=exo_joints)


def test_placo_closure_from_its_default_start(closure):
    res = closure.close({})  # every joint at zero, the documented default start
    assert res.converged and res.residual < 1e-12
    res = closure.close({"index_exo_mcp": 0.3})
    assert res.converged and res.residual < 1e-12
    res = closure.close({})  # and the hard tasks are back for the next call
    assert res.converged


def test_placo_closure_unknown_joint(closure):
    assert _message(lambda: closure.close({"index_exo_mcpp": 0.1})).startswith(
        "unknown joint 'index_exo_mcpp'; expected one of: index_exo_mcp, ")
    assert _message(lambda: closure.close({"index_exo_mcp": "0.1"})) == (
        "values['index_exo_mcp'] must be a real number [rad or m], got '0.1' (a string, not a "
        "number)")


# ---------------------------------------------------------------------- tasks, seeds, shapes
def test_task_file_not_utf8(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_bytes(b'name = "caf\xe9"\n')
    assert _message(lambda: tasks.load(path)) == (
        f"{path}: not UTF-8 text (invalid byte at offset 11); TOML files must be UTF-8")


def test_task_load_needs_a_name_or_path():
    assert _message(lambda: tasks.load(5)) == "task must be a task name or a .toml path, got 5"


def test_task_huge_integer(tmp_path):
    text = (eh.assets.task_path("fingertip_line").read_text(encoding="utf-8")
            .replace("samples = ", "samples_old = "))
    path = tmp_path / "t.toml"
    path.write_text(text.replace("duration_s = ", f"duration_s = {10**400}\nold_d = "),
                    encoding="utf-8")
    assert "duration_s" in _message(lambda: tasks.load(path))


def test_negative_seeds():
    assert _message(lambda: Testbed(seed=-1)) == "seed must be an integer >= 0, got -1"
    finger = eh.Hand.default().finger("index")
    assert _message(lambda: eh.exo.rom.fit_geometry(finger, seed=-1)) == (
        "seed must be an integer >= 0, got -1")
    assert _message(lambda: Testbed(seed=1.5)) == (
        "seed must be an integer, got 1.5 (type float)")


def test_shape_errors():
    tb = Testbed(seed=0)
    assert _message(lambda: tb.step(np.zeros(3))) == (
        "motor_command must have shape (2,) [rad], got shape (3,)")
    assert _message(lambda: experiments.pct_rmse(np.zeros(5), np.zeros(4))) == (
        "pct_rmse needs measured and desired of the same shape (N,) or (N, k) with N >= 2, got "
        "(5,) and (4,)")
    c = ExoFeedback(tb.model, 1e-3)
    assert _message(lambda: c.step(np.zeros(3), np.zeros(2), tb.measure())) == (
        "theta_d must have shape (2,) [rad], got shape (3,)")


# ---------------------------------------------------------------------- controllers
@pytest.fixture(scope="module")
def bench():
    return Testbed(seed=0)


CONTROLLERS = [ExoFeedback, ExoFeedbackBacklash, LinearFingerFeedback, ModelBased,
               FingertipPosition, FingertipForce]


def _target(cls, bench):
    if cls is FingertipPosition:
        return bench.measure().true_tip.copy()
    if cls is FingertipForce:
        return np.array([0.0, 0.2])
    return np.radians([20.0, 30.0])


@pytest.mark.parametrize("cls", CONTROLLERS)
def test_controller_nan_target_raises(cls, bench):
    ctrl = cls(bench.model, 1e-3)
    meas = bench.measure()
    target = _target(cls, bench)
    first = ctrl.step(target, np.zeros(2), meas)
    bad = target.copy()
    bad[1] = np.nan
    with pytest.raises(eh.InvalidInputError, match=r"contains NaN or inf \(first at index \[1\]\)"):
        ctrl.step(bad, np.zeros(2), meas)
    # The bad sample left no trace: a fresh controller fed the same good samples agrees.
    again = ctrl.step(target, np.zeros(2), meas)
    fresh = cls(bench.model, 1e-3)
    fresh.step(target, np.zeros(2), meas)
    np.testing.assert_array_equal(again, fresh.step(target, np.zeros(2), meas))
    assert np.isfinite(first).all()


@pytest.mark.parametrize("cls", CONTROLLERS)
def test_controller_nan_sensor_raises(cls, bench):
    ctrl = cls(bench.model, 1e-3)
    meas = bench.measure()
    field = "finger" if cls is LinearFingerFeedback else "exo"
    broken = meas._replace(**{field: np.array([np.nan, 0.0])})
    assert _message(lambda: ctrl.step(_target(cls, bench), np.zeros(2), broken)) == (
        f"meas.{field} contains NaN or inf (first at index [0]); every value must be finite")


@pytest.mark.parametrize("cls", CONTROLLERS)
def test_controller_dt_nan_raises(cls, bench):
    assert _message(lambda: cls(bench.model, float("nan"))) == (
        "dt must be a finite number > 0 [s], got nan")


def test_controller_velocity_nan_raises(bench):
    ctrl = ExoFeedbackBacklash(bench.model, 1e-3)
    assert _message(lambda: ctrl.step(np.zeros(2), np.array([0.0, np.nan]), bench.measure())) \
        == "velocity contains NaN or inf (first at index [1]); every value must be finite"


def test_third_party_errors_are_wrapped(tmp_path):
    path = tmp_path / "broken.urdf"
    path.write_text("<robot name='x'><link name='a'/><joint name='j' type='revolute'>"
                    "</joint></robot>", encoding="utf-8")
    with pytest.raises(eh.ModelError, match=r"^cannot build a Pinocchio model from "):
        eh.Finger.from_urdf(path)
    bad = tmp_path / "latin1.urdf"
    bad.write_bytes(b"<robot name='\xe9'/>")
    assert _message(lambda: eh.Finger.from_urdf(bad)) == (
        f"{bad}: not UTF-8 text (byte 13: invalid continuation byte)")


@pytest.mark.parametrize("call, message", [
    (lambda h, i: eh.exo.rom.finger_grid(i, (1, "a", 2, 2)),
     "shape must be 4 positive counts, got (1, 'a', 2, 2)"),
    (lambda h, i: eh.exo.rom.rom_coverage(eh.FingerExo.maestro(i), "abc"),
     "grid must be an array of numbers, got 'abc'"),
    (lambda h, i: experiments.run_protocol(tasks.load("motor_tracking"), duration=-1.0),
     "duration must be a finite number > 0 [s], got -1.0"),
    (lambda h, i: experiments.run_protocol("motor_tracking"),
     "task must be a TestbedTask (exohand.tasks.load of a testbed task), got 'motor_tracking'"),
    (lambda h, i: eh.models.write_urdfs(5), "out_dir must be a folder path, got 5"),
    (lambda h, i: h.fingertips_in_hand([1, 2]),
     "q must be a dict of finger name to joint angles, got [1, 2]"),
    (lambda h, i: eh.Hand({"index": 5}), "fingers['index'] must be a Finger, got 5"),
    (lambda h, i: eh.Hand.from_urdf_dir(5), "folder must be a folder path, got 5"),
    (lambda h, i: eh.FingerExo(5, eh.ExoGeometry()), "finger must be an exohand.Finger, got 5"),
    (lambda h, i: eh.FingerExo(i, None), "geometry must be an ExoGeometry, got None"),
    (lambda h, i: i.random_configurations(-1, rng=np.random.default_rng(0)),
     "n must be an integer >= 0, got -1"),
    (lambda h, i: i.reduced(held={"index_dip": float("nan")}),
     "held['index_dip'] must be finite [rad], got nan"),
    (lambda h, i: tasks.load("touchscreen_circle").with_samples("10"),
     "samples must be an integer, got '10' (a string, not a number)"),
    (lambda h, i: tasks.run(5), "task must be a task, a task name or a .toml path, got 5"),
    (lambda h, i: eh.viz.view("index", seconds=-1),
     "seconds must be a finite number >= 0 [s], got -1.0"),
])
def test_other_entry_points(call, message, hand, index):
    from exohand import viz  # noqa: F401 - eh.viz for the table above

    assert _message(lambda: call(hand, index)) == message


def test_huge_integer_dimension():
    assert _message(lambda: eh.Hand.from_dimensions(hand_length=10**400)) == (
        "hand_length must be a finite number [m], got 100000000000000000...0000000000000000000")
