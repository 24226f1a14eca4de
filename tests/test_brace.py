"""The thumb's brace is in the model: with the exo joints held, hand_exo.urdf's loops determine
every finger joint (issue 22, "Models first").

The closure here is written in the test — Gauss–Newton on the closing-frame pairs' Pinocchio
placements, a central-difference Jacobian — and shares nothing with exohand's closure code
(:mod:`exohand.exo.loops`); the reference is each module's closed-form exo → finger map.
"""

import math
import re
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

import exohand as eh
from exohand import assets
from exohand.cli import main
from exohand.exo.urdf import worn_hand_urdf

FINGERS = ("index", "middle", "thumb")
N_CONFIGURATIONS = 30


class Closure:
    """One finger's loops of a cut-open URDF, closed by Gauss–Newton over its unheld joints."""

    def __init__(self, model: pin.Model, finger: str, held: tuple[str, ...]):
        self.model, self.data = model, model.createData()
        names = [model.names[i] for i in range(1, model.njoints)]
        # The unknowns: this finger's joints and its module's passive joints (not the exo's).
        self.free = [model.idx_qs[model.getJointId(n)] for n in names
                     if n.startswith(f"{finger}_") and n not in held]
        self.free_names = [n for n in names if n.startswith(f"{finger}_") and n not in held]
        loops = sorted({m[1] for f in model.frames
                        if (m := re.fullmatch(rf"closing_({finger}_[a-z]+)_[12]", f.name))})
        self.pairs = [(model.getFrameId(f"closing_{lp}_1"), model.getFrameId(f"closing_{lp}_2"))
                      for lp in loops]
        assert len(self.pairs) == 3

    def residual(self, q: np.ndarray) -> np.ndarray:
        """Frame 2's position in frame 1, every loop, all three components [m]."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return np.concatenate([self.data.oMf[a].actInv(self.data.oMf[b]).translation
                               for a, b in self.pairs])

    def jacobian(self, q: np.ndarray, h: float = 1e-7) -> np.ndarray:
        """∂residual/∂(unheld joints), central differences."""
        cols = []
        for i in self.free:
            dq = np.zeros_like(q)
            dq[i] = h
            cols.append((self.residual(q + dq) - self.residual(q - dq)) / (2.0 * h))
        return np.stack(cols, axis=1)

    def solve(self, q0: np.ndarray, *, tol: float = 1e-14, iterations: int = 30) -> np.ndarray:
        q = q0.copy()
        for _ in range(iterations):
            r = self.residual(q)
            if np.max(np.abs(r)) < tol:
                return q
            q[self.free] += np.linalg.lstsq(self.jacobian(q), -r, rcond=None)[0]
        raise AssertionError(f"no closure: residual {np.max(np.abs(self.residual(q))):.3g} m")


def _exo_configurations(module, model, rng, n):
    """Exo angles inside the URDF's exo joint limits (the exo ROM) where the module assembles,
    the finger is inside its limits and every transmission angle is in [30°, 150°] (away from
    a toggle, where a start off the solution may land on the loop's other assembly)."""
    idx = [model.idx_qs[model.getJointId(j)] for j in module.joint_names]
    lo, hi = model.lowerPositionLimit[idx], model.upperPositionLimit[idx]
    out = []
    while len(out) < n:
        qe = rng.uniform(lo, hi)
        try:
            state = module.state(qe)
        except eh.AssemblyError:
            continue
        mu = np.degrees(state.transmission)
        if module.finger.within_limits(state.qf) and np.all((mu >= 30.0) & (mu <= 150.0)):
            out.append(qe)
    return out


def _braced_angle(model, data, axis) -> float:
    """The thumb's MCP ab/ad read off the closed model: the metacarpal → MCP-link rotation,
    as an angle about the bare thumb's revolute axis [rad]."""
    R = (data.oMf[model.getFrameId("thumb_metacarpal")].rotation.T
         @ data.oMf[model.getFrameId("thumb_mcp_link")].rotation)
    w = pin.log3(R)
    assert np.linalg.norm(np.cross(w, axis)) < 1e-12  # a rotation about that axis only
    return float(w @ axis)


def _mcp_abad_axis() -> np.ndarray:
    """The axis of the bare thumb's revolute thumb_mcp_abad (thumb.urdf)."""
    root = ET.parse(assets.urdf_path("thumb")).getroot()
    joint = next(j for j in root.iter("joint") if j.get("name") == "thumb_mcp_abad")
    assert joint.get("type") == "revolute"
    return np.array([float(x) for x in joint.find("axis").get("xyz").split()])


def _check_closure(model, hx, finger, rng, n):
    """Close ``finger``'s loops from perturbed starts at ``n`` exo configurations; return the
    largest finger-joint difference from the module's closed form [rad]."""
    module = hx.modules[finger]
    closure = Closure(model, finger, module.joint_names)
    axis = _mcp_abad_axis()
    worst = 0.0
    for qe in _exo_configurations(module, model, rng, n):
        q0 = pin.neutral(model)
        for name, v in module.urdf_configuration(qe).items():
            q0[model.idx_qs[model.getJointId(name)]] = v
        for i, name in zip(closure.free, closure.free_names, strict=True):  # start off it
            q0[i] += rng.uniform(-0.002, 0.002) if name.endswith("_slide") else \
                rng.uniform(-0.05, 0.05)
        q = closure.solve(q0)
        expected = module.finger_angles(qe)
        got = []
        for name in module.finger_joint_names:
            if model.existJointName(name):
                got.append(q[model.idx_qs[model.getJointId(name)]])
            else:  # the brace: a fixed joint, its angle read off the kinematics
                got.append(_braced_angle(model, closure.data, axis))
        worst = max(worst, float(np.max(np.abs(np.array(got) - expected))))
    return worst


@pytest.fixture(scope="module")
def hand_exo_model():
    return pin.buildModelFromUrdf(str(assets.urdf_path("hand_exo")))


@pytest.mark.parametrize("finger", FINGERS)
def test_closure_of_hand_exo_urdf_is_the_modules_map(hand, hand_exo_model, finger, rng):
    """Exo joints held, finger and passive joints started off the solution: Gauss–Newton on
    the URDF lands on the module's finger_angles, every finger joint to 1e-9 rad."""
    worst = _check_closure(hand_exo_model, eh.HandExo.maestro(hand), finger, rng,
                           N_CONFIGURATIONS)
    assert worst < 1e-9


@pytest.mark.parametrize("finger", FINGERS)
def test_with_the_exo_joints_held_the_closure_is_unique(hand, hand_exo_model, finger, rng):
    """The closure's Jacobian w.r.t. the unheld joints has full column rank at every sampled
    solution: no finger joint is left free. (With thumb_mcp_abad a revolute joint, as before
    issue 22, the thumb has 8 unknowns for 7 loop equations: rank 7.)"""
    module = eh.HandExo.maestro(hand).modules[finger]
    model = hand_exo_model
    closure = Closure(model, finger, module.joint_names)
    for qe in _exo_configurations(module, model, rng, 5):
        q = pin.neutral(model)
        for name, v in module.urdf_configuration(qe).items():
            q[model.idx_qs[model.getJointId(name)]] = v
        assert np.max(np.abs(closure.residual(q))) < 1e-9
        s = np.linalg.svd(closure.jacobian(q), compute_uv=False)
        assert s.size == len(closure.free) == 7
        assert s[-1] > 1e-6 * s[0], (finger, closure.free_names, s)


def test_the_brace_is_fixed_only_in_the_exo_urdfs():
    for model_name, kind in (("thumb", "revolute"), ("hand", "revolute"),
                             ("thumb_exo", "fixed"), ("hand_exo", "fixed")):
        root = ET.parse(assets.urdf_path(model_name)).getroot()
        joint = next(j for j in root.iter("joint") if j.get("name") == "thumb_mcp_abad")
        assert joint.get("type") == kind, model_name


@pytest.fixture(scope="module")
def rebraced(tmp_path_factory):
    """The URDFs regenerated by the command line for a brace of -12°."""
    out = tmp_path_factory.mktemp("brace")
    assert main(["urdf", "--out", str(out), "--brace-deg", "-12"]) == 0
    return out, math.radians(-12.0)


def test_brace_option_writes_a_fixed_joint_rotated_by_the_brace(rebraced):
    out, b = rebraced
    axis = _mcp_abad_axis()
    for name in ("thumb_exo", "hand_exo"):
        model = pin.buildModelFromUrdf(str(out / f"{name}.urdf"))
        frame = model.frames[model.getFrameId("thumb_mcp_abad")]
        assert frame.type == pin.FrameType.FIXED_JOINT
        np.testing.assert_allclose(frame.placement.rotation, pin.exp3(b * axis), atol=1e-15)
        np.testing.assert_allclose(frame.placement.translation,
                                   [0.04769, 0.0, 0.0], atol=1e-15)  # the joint's origin
    # The bare hand is the same as shipped; only the exo models and the README change.
    for name in ("index", "middle", "thumb", "hand", "index_exo", "middle_exo"):
        assert (out / f"{name}.urdf").read_text() == assets.urdf_path(name).read_text()
    assert "--brace-deg -12" in (out / "README.md").read_text()


def test_rebraced_urdf_closes_on_the_module_with_that_brace(hand, rebraced, rng):
    out, b = rebraced
    model = pin.buildModelFromUrdf(str(out / "hand_exo.urdf"))
    hx = eh.HandExo.maestro(hand, brace=b)
    assert _check_closure(model, hx, "thumb", rng, 10) < 1e-9
    # ... and not on the module braced at 0 (the check can fail).
    assert _check_closure(model, eh.HandExo.maestro(hand), "thumb", rng, 3) > 0.1


def test_the_worn_hand_carries_the_hand_exos_brace(hand, rebraced):
    """worn_hand_urdf (the planner's collision model) of a HandExo braced at b is the
    regenerated hand_exo.urdf for that brace: same joints and placements."""
    out, b = rebraced
    text = worn_hand_urdf(eh.HandExo.maestro(hand, brace=b))
    worn = pin.buildModelFromXML(text)
    written = pin.buildModelFromUrdf(str(out / "hand_exo.urdf"))
    assert list(worn.names) == list(written.names)
    for x, y in zip(worn.jointPlacements, written.jointPlacements, strict=True):
        np.testing.assert_array_equal(x.homogeneous, y.homogeneous)


def test_a_brace_outside_the_joint_range_is_refused_before_writing(tmp_path, capsys):
    assert main(["urdf", "--out", str(tmp_path / "x"), "--brace-deg", "25"]) == 2
    assert "--brace-deg: 25° is outside thumb_mcp_abad's range [-20, 20]°" in \
        capsys.readouterr().err
    assert not (tmp_path / "x").exists()
    with pytest.raises(eh.InvalidInputError, match="brace = 0.5 rad is outside thumb_mcp_abad"):
        eh.models.write_urdfs(tmp_path / "y", brace=0.5)
    assert not (tmp_path / "y").exists()


def test_finger_angles_from_urdf_fills_the_brace(hand):
    thumb = eh.HandExo.maestro(hand, brace=0.1).modules["thumb"]
    qe = thumb.exo_angles(np.array([0.3, 0.2, 0.1, 0.4, 0.3]))
    values = thumb.urdf_configuration(qe)
    assert "thumb_mcp_abad" not in values
    np.testing.assert_allclose(thumb.finger_angles_from_urdf(values), [0.3, 0.2, 0.1, 0.4, 0.3],
                               atol=1e-12)
    batch = thumb.urdf_configuration(np.stack([qe, qe]))
    assert thumb.finger_angles_from_urdf(batch).shape == (2, 5)
    with pytest.raises(eh.InvalidInputError, match=r"values lacks finger joints \['thumb_ip'\]"):
        thumb.finger_angles_from_urdf({k: v for k, v in values.items() if k != "thumb_ip"})


def test_a_finger_from_an_exo_urdf_is_refused_at_the_brace(hand_exo_model):
    """A thumb needs its five joints; the exo URDF has four (the brace is fixed): refused,
    with where to build it from."""
    joints = ["thumb_cmc_abad", "thumb_cmc", "thumb_mcp_abad", "thumb_mcp", "thumb_ip"]
    with pytest.raises(eh.InvalidInputError,
                       match="joint 'thumb_mcp_abad' is a fixed joint of this model"):
        eh.Finger.from_model(hand_exo_model, joints=joints, base_frame="thumb_base",
                             tip_frame="thumb_tip")
