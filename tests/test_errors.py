import numpy as np
import pinocchio as pin
import pytest

import exohand as eh


def test_hierarchy():
    for cls in (eh.InvalidInputError, eh.JointLimitError, eh.AssemblyError,
                eh.UnreachableTargetError):
        assert issubclass(cls, eh.ExohandError) and issubclass(cls, ValueError)
    for cls in (eh.SingularityError, eh.ModelError):
        assert issubclass(cls, eh.ExohandError)


@pytest.mark.parametrize("method", ["fingertip", "jacobian", "distal_direction", "within_limits"])
def test_wrong_shape(index, method):
    with pytest.raises(eh.InvalidInputError) as info:
        getattr(index, method)(np.zeros(3))
    assert str(info.value) == "q must have shape (4,) or (N, 4) [rad], got shape (3,)"
    with pytest.raises(eh.InvalidInputError, match=r"got shape \(2, 2, 4\)"):
        getattr(index, method)(np.zeros((2, 2, 4)))


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite(index, bad):
    q = np.zeros(4)
    q[2] = bad
    with pytest.raises(eh.InvalidInputError) as info:
        index.fingertip(q)
    assert str(info.value) == (
        "q contains NaN or inf (first at index [0, 2]); every value must be finite")


def test_non_numeric(index):
    with pytest.raises(eh.InvalidInputError, match="q must be an array of numbers, got 'abc'"):
        index.fingertip("abc")


def test_force_inputs(index):
    q = np.radians([5, 30, 40, 20])
    with pytest.raises(eh.InvalidInputError,
                       match=r"f must have shape \(3,\) \[N\], got shape \(4,\)"):
        index.joint_torques(q, np.zeros(4))
    with pytest.raises(eh.InvalidInputError,
                       match=r"tau must have shape \(4,\) \[N·m\], got shape \(3,\)"):
        index.fingertip_force(q, np.zeros(3))
    with pytest.raises(eh.InvalidInputError, match=r"tau must have shape \(2, 4\) to match q"):
        index.fingertip_force(np.vstack([q, q]), np.zeros((3, 4)))
    with pytest.raises(eh.InvalidInputError, match=r"tau contains NaN"):
        index.fingertip_force(q, [0.0, np.nan, 0.0, 0.0])


def test_unknown_frame(index):
    with pytest.raises(eh.InvalidInputError, match="unknown frame 'index_nail' of finger 'index'"):
        index.pose(np.zeros(4), "index_nail")


def test_unknown_model_asset():
    with pytest.raises(eh.InvalidInputError, match="unknown model 'pinky'; expected one of: hand"):
        eh.assets.urdf_path("pinky")


def test_model_without_frames_is_rejected():
    text = """<robot name="x"><link name="index_base"/>
      <joint name="index_mcp" type="revolute"><parent link="index_base"/><child link="a"/>
      <axis xyz="0 0 1"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint>
      <link name="a"/></robot>"""
    with pytest.raises(eh.ModelError, match="lacks the frame 'index_distal'"):
        eh.Finger.from_urdf_string(text, name="index")


def test_model_of_another_finger_is_rejected():
    model = pin.buildModelFromUrdf(str(eh.assets.urdf_path("middle")))
    with pytest.raises(eh.ModelError, match="joint 'middle_mcp_abad' does not belong to finger"):
        eh.Finger(model, name="index")


def test_hand_model_is_not_a_finger():
    model = pin.buildModelFromUrdf(str(eh.assets.urdf_path("hand")))
    with pytest.raises(eh.ModelError):
        eh.Finger(model, name="index")


def test_malformed_urdf():
    with pytest.raises(eh.ModelError, match="cannot build a Pinocchio model"):
        eh.Finger.from_urdf_string("<robot", name="index")


def test_missing_urdf_file(tmp_path):
    with pytest.raises(eh.InvalidInputError, match="URDF file not found"):
        eh.Finger.from_urdf(tmp_path / "nope.urdf")
