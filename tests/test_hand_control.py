"""The grasp controller through the exo (issue 22 point 3) and the hand_pinch_force run."""

from types import SimpleNamespace

import numpy as np
import pytest

import exohand as eh
from exohand.control.grasp import GraspContact, HandGraspController
from exohand.errors import InvalidInputError

pytest.importorskip("mujoco")
from exohand.testbed import hand_experiments as he  # noqa: E402

HX = eh.HandExo.maestro(eh.Hand.default())
Q = {"thumb": np.radians(he.PINCH_Q["thumb"]), "index": np.radians(he.PINCH_Q["index"])}


def contacts(force=(0.0, 0.0, 0.0)):
    return {f: GraspContact(np.array([0.1, 0.06, 0.02]), np.array([1.0, 0.0, 0.0]),
                            np.array(force)) for f in ("thumb", "index")}


def reading(motor, qe=None):
    qe = {f: HX.modules[f].exo_angles(Q[f]) for f in Q} if qe is None else qe
    return SimpleNamespace(motor=motor, exo=qe)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"model": "calibrated"}, "unknown model"),
    ({"interaction": 1}, "interaction"),
    ({"dt": 0.0}, "dt"),
    ({"stiffness": -1.0}, "stiffness"),
    ({"contacts": {"ring": None}}, "unknown finger"),
    ({"contacts": {"index": (1, 2, 3)}}, "GraspContact"),
    ({"contacts": {"index": GraspContact(np.zeros(3), np.array([2.0, 0, 0]), np.zeros(3))}},
     "unit vector"),
])
def test_bad_options_raise_typed_errors(kwargs, match):
    args = {"contacts": contacts(), **kwargs}
    with pytest.raises(InvalidInputError, match=match):
        HandGraspController(HX, args.pop("contacts"), **args)


def test_bad_readings_raise_and_leave_the_state_unchanged():
    ctrl = HandGraspController(HX, contacts())
    zero = {f: np.zeros(4) for f in Q}
    for meas, match in ((SimpleNamespace(motor=zero), "'exo'"),
                        (reading({"thumb": np.zeros(4)}), "finger 'index'"),
                        (reading({"thumb": np.zeros(4), "index": [0, 0, np.nan, 0]}), "finite"),
                        (reading({"thumb": np.zeros(3), "index": np.zeros(4)}), "thumb")):
        with pytest.raises(InvalidInputError, match=match):
            ctrl.step(meas)
    assert ctrl.time == 0.0 and ctrl._zero is None
    with pytest.raises(InvalidInputError, match="object_force"):
        HandGraspController(HX, contacts(), force_sensor=True).step(reading(zero))
    with pytest.raises(InvalidInputError, match="within"):
        ctrl.step(reading(zero), forces={"index": [100.0, 0.0, 0.0]})


def test_the_force_chain_commands_equal_forces_to_motors_in_a_static_case():
    # Forces the chain carries with positive (flexing) torques: the dead band's c_r side.
    f = {"thumb": np.array([0.5, 0.6, -1.2]), "index": np.array([-1.5, -0.3, 0.1])}
    ref = HX.forces_to_motors(Q, f, point="pad")
    qe = {k: c.qe for k, c in ref.items()}
    # unloaded start: motors at the model's zero-torque angles (so the zeros are the model's)
    rest = {k: np.array([float(d.sea.motor_angle(0.0, e)) for d, e in
                         zip(HX.drives[k], qe[k], strict=True)]) for k in Q}
    ctrl = HandGraspController(HX, {k: GraspContact(np.zeros(3), np.array([1.0, 0, 0]), f[k])
                                    for k in Q}, close_time=0.0, blend_time=0.0,
                               branch_width=1e-9, ki=0.0)  # no integral left from step 1
    first = ctrl.step(reading(rest, qe))
    # the springs now carry what the chain asked: no torque error, no correction
    loaded = {k: ref[k].motor for k in Q}
    second = ctrl.step(reading(loaded, qe))
    for k in Q:
        big = ref[k].tau_exo > 1e-6  # forces_to_motors(branch="up"): the c_r side
        np.testing.assert_allclose(ctrl.tau_d[k], ref[k].tau_exo, atol=1e-12)
        np.testing.assert_allclose(ctrl.tau_measured[k][big], ref[k].tau_exo[big], rtol=1e-9)
        np.testing.assert_allclose(np.clip(ref[k].motor, -np.pi / 6, np.pi / 5)[big],
                                   second[k][big], atol=1e-9)
        assert not np.allclose(first[k], second[k])  # the first step's PI saw the full error


def test_without_the_interaction_model_exo_torques_are_the_driven_finger_torques():
    f = np.array([-1.5, -0.3, 0.1])
    ctrl = HandGraspController(HX, contacts(), interaction=False)
    fi = HX.modules["index"].finger
    tau_f = fi.jacobian(Q["index"], point="pad").T @ (fi.T_hand_base[:3, :3].T @ f)
    np.testing.assert_allclose(ctrl.exo_torques("index", Q["index"], f), tau_f)
    with_model = HandGraspController(HX, contacts()).exo_torques("index", Q["index"], f)
    assert not np.allclose(with_model, tau_f)


@pytest.mark.xfail(strict=True, reason="the pinch does not close on the plates yet: the pads "
                   "slide past them (docs/guides/hand_plant.md, 'The grasp controller')")
def test_pinch_force_rmse_through_the_chain_on_seeds_1_and_2():
    rmse = {}
    for v in ("chain", "no_interaction"):
        for seed in (1, 2):
            rmse[v, seed] = he.pinch_run(HX, seed=seed, variant=v, duration=1.0)["rmse"]
    print({k: round(x, 3) for k, x in rmse.items()})
    assert rmse["chain", 1] <= 0.5 and rmse["chain", 2] <= 0.5
