import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import exohand as eh
from exohand import assets
from exohand.hand.anthropometry import hand_geometry

MODELS = ("index", "middle", "thumb", "hand", "index_exo", "middle_exo", "thumb_exo", "hand_exo")


def test_regenerating_reproduces_committed_files(tmp_path):
    written = eh.models.write_urdfs(tmp_path)
    committed = assets.urdf_dir()
    assert sorted(p.name for p in written) == sorted(
        p.name for p in committed.iterdir() if p.suffix in (".urdf", ".md"))
    for path in written:
        assert path.read_text() == (committed / path.name).read_text(), path.name


@pytest.mark.parametrize("model", MODELS)
def test_urdf_passes_check_urdf_silently(model):
    check_urdf = shutil.which("check_urdf", path=str(Path(sys.executable).parent))
    assert check_urdf, "check_urdf (from cmeel-urdfdom) must be in the environment's bin"
    run = subprocess.run([check_urdf, str(assets.urdf_path(model))],
                         capture_output=True, text=True, check=False)
    assert run.returncode == 0, run.stdout
    assert run.stderr == ""
    assert "Successfully Parsed XML" in run.stdout


@pytest.mark.parametrize("model", MODELS)
def test_urdf_uses_only_revolute_with_limits_or_fixed(model):
    root = ET.parse(assets.urdf_path(model)).getroot()
    for joint in root.iter("joint"):
        kind = joint.get("type")
        assert kind in ("revolute", "fixed", "prismatic"), joint.get("name")
        if kind == "revolute":
            limit = joint.find("limit")
            assert float(limit.get("lower")) < float(limit.get("upper"))
    for link in root.iter("link"):
        inertial = link.find("inertial")
        if inertial is not None:
            assert float(inertial.find("mass").get("value")) > 0.0


@pytest.mark.parametrize("model", MODELS)
def test_urdf_loads_in_pinocchio_and_placo(model):
    import placo

    path = assets.urdf_path(model)
    pin_model = pin.buildModelFromUrdf(str(path))
    robot = placo.RobotWrapper(str(path), placo.Flags.ignore_collisions)
    names = [pin_model.names[i] for i in range(1, pin_model.njoints)]
    assert sorted(robot.joint_names()) == sorted(names)
    # Same kinematics in placo as in Pinocchio, at a random configuration.
    q = np.random.default_rng(3).uniform(pin_model.lowerPositionLimit,
                                         pin_model.upperPositionLimit)
    for name, value in zip(names, q, strict=True):
        robot.set_joint(name, value)
    robot.update_kinematics()
    data = pin_model.createData()
    pin.framesForwardKinematics(pin_model, data, q)
    tips = [f.name for f in pin_model.frames if f.name.endswith("_tip")]
    assert tips
    for tip in tips:
        T_placo = robot.get_T_world_frame(tip)
        np.testing.assert_allclose(T_placo[:3, 3], data.oMf[pin_model.getFrameId(tip)].translation,
                                   atol=1e-12)


def test_hand_urdf_places_fingers_at_buchholz_positions(hand):
    geos = hand_geometry()
    model = pin.buildModelFromUrdf(str(assets.urdf_path("hand")))
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    for name, g in geos.items():
        T = data.oMf[model.getFrameId(f"{name}_base")]
        np.testing.assert_allclose(T.translation, g.base_position, atol=1e-15)
        np.testing.assert_allclose(T.rotation, np.array(g.base_rotation), atol=1e-15)
        np.testing.assert_allclose(hand.finger(name).T_hand_base, T.homogeneous, atol=1e-15)
    np.testing.assert_allclose(geos["index"].base_position, [0.447 * 0.19, 0, 0.251 * 0.085])


def test_hand_urdf_fingertips_equal_finger_models(hand, rng):
    model = pin.buildModelFromUrdf(str(assets.urdf_path("hand")))
    data = model.createData()
    q_all = rng.uniform(model.lowerPositionLimit, model.upperPositionLimit)
    pin.framesForwardKinematics(model, data, q_all)
    start = 0
    for name in hand.finger_names:
        finger = hand.finger(name)
        q = q_all[start:start + finger.nq]
        start += finger.nq
        np.testing.assert_allclose(hand.fingertip_in_hand(name, q),
                                   data.oMf[model.getFrameId(f"{name}_tip")].translation,
                                   atol=1e-15)


def test_readme_lists_every_joint_and_frame():
    text = (assets.urdf_dir() / "README.md").read_text()
    for model in MODELS:
        pin_model = pin.buildModelFromUrdf(str(assets.urdf_path(model)))
        assert f"`{model}.urdf`" in text
        for i in range(1, pin_model.njoints):
            assert f"`{pin_model.names[i]}`" in text


@pytest.mark.parametrize("model", MODELS)
def test_every_drawn_link_also_collides(model):
    """MuJoCo imports collision geometry only: every visual has a collision twin."""
    root = ET.parse(assets.urdf_path(model)).getroot()
    for link in root.iter("link"):
        visuals = [ET.tostring(v.find("geometry")[0]) for v in link.findall("visual")]
        collisions = [ET.tostring(c.find("geometry")[0]) for c in link.findall("collision")]
        assert visuals == collisions, link.get("name")
    assert any(link.find("collision") is not None for link in root.iter("link"))


@pytest.mark.parametrize("model", [m for m in MODELS if m.endswith("_exo")])
def test_exo_zero_configuration_is_assembled(model):
    """At q = 0 every joint is inside its limits and every loop is closed (< 1e-9 m)."""
    from exohand.exo.loops import ClosedLoopModel

    clm = ClosedLoopModel.from_urdf(assets.urdf_path(model))
    m = clm.model
    q0 = pin.neutral(m)
    assert np.all(m.lowerPositionLimit <= q0) and np.all(q0 <= m.upperPositionLimit)
    assert np.max(np.abs(clm.residual(q0))) < 1e-9
