"""The hand in the exoskeleton: HandExo maps, hand_exo.urdf, the force chain to the motors."""

import math

import numpy as np
import pinocchio as pin
import pytest

import exohand as eh
from exohand import assets
from exohand.exo.loops import ClosedLoopModel, PlacoClosure


@pytest.fixture(scope="module")
def hx(hand):
    return eh.HandExo.maestro(hand)


@pytest.fixture(scope="module")
def built(hand):
    return eh.HandExo.maestro(hand, mode="built")


@pytest.fixture(scope="module")
def clm():
    return ClosedLoopModel.from_urdf(assets.urdf_path("hand_exo"))


def _postures(hx, rng, n, *, max_cond=1e3):
    """Seeded hand postures inside the limits where every module works and every fingertip
    Jacobian is well conditioned (Eq. 3 is then determined)."""
    out = []
    while len(out) < n:
        qf = {}
        for name, module in hx.modules.items():
            finger = hx.hand.finger(name)
            q = finger.random_configurations(1, rng=rng)[0]
            for joint, value in module.held.items():
                q[finger.joint_names.index(joint)] = value
            if hx.mode == "built" and finger.nq == 4:
                q[3] = 0.67 * q[2]
            qf[name] = q
        if not all(hx.hand.finger(n).within_limits(q) for n, q in qf.items()):
            continue  # the DIP law can carry the DIP past its limit
        try:
            qe = hx.exo_angles(qf)
            states = {n: hx.modules[n].transmission_angles(q) for n, q in qf.items()}
        except eh.AssemblyError:
            continue
        mu_ok = all(np.all((s > math.radians(30)) & (s < math.radians(150)))
                    for s in states.values())
        conds = [np.linalg.cond(hx.hand.finger(n).jacobian(q) @ hx.modules[n].coupling)
                 for n, q in qf.items()]
        if mu_ok and max(conds) < max_cond:
            out.append((qf, qe))
    return out


def test_modules_and_names(hx, built):
    assert set(hx.modules) == {"index", "middle", "thumb"} and hx.mode == "full"
    assert hx.modules["index"].joint_names == ("index_exo_mcp_abad", "index_exo_mcp",
                                               "index_exo_pip", "index_exo_dip")
    assert built.modules["index"].joint_names == ("index_exo_mcp", "index_exo_pip")
    assert built.modules["thumb"].joint_names == hx.modules["thumb"].joint_names  # 4 actuated
    model = pin.buildModelFromUrdf(str(assets.urdf_path("hand_exo")))
    names = {model.names[i] for i in range(1, model.njoints)}
    assert set(hx.exo_joint_names) <= names
    # Every finger joint is a URDF joint but the thumb's brace, which is a fixed joint there.
    assert set(hx.finger_joint_names) - names == {"thumb_mcp_abad"}
    brace = model.frames[model.getFrameId("thumb_mcp_abad")]
    assert brace.type == pin.FrameType.FIXED_JOINT
    hand_model = pin.buildModelFromUrdf(str(assets.urdf_path("hand")))
    assert list(hx.finger_joint_names) == [hand_model.names[i]
                                           for i in range(1, hand_model.njoints)]


def test_block_jacobian(hx, rng):
    qf, qe = _postures(hx, rng, 1)[0]
    J = hx.jacobian(qe)
    assert J.shape == (13, 12)
    r = c = 0
    for name, module in hx.modules.items():
        block = module.jacobian(qe[name])
        np.testing.assert_array_equal(J[r:r + block.shape[0], c:c + block.shape[1]], block)
        r, c = r + block.shape[0], c + block.shape[1]
    assert np.count_nonzero(J) == sum(np.count_nonzero(m.jacobian(qe[n]))
                                      for n, m in hx.modules.items())


def test_hand_exo_urdf_closes_all_loops_at_once_on_the_closed_forms(hx, clm, rng):
    """Gauss–Newton on all nine loops, exo joints held, lands on every module's closed form,
    and the fingertips of the closed URDF are the Hand's, in the hand frame."""
    assert len(clm.loops) == 9
    held = list(hx.exo_joint_names)  # the thumb's brace is a fixed joint of the URDF
    model, data = clm.model, clm.model.createData()
    worst_angle = worst_tip = 0.0
    for qf, qe in _postures(hx, rng, 40, max_cond=np.inf):
        values = {}
        for name, module in hx.modules.items():
            values.update(module.urdf_configuration(qe[name]))
        q0 = clm.configuration(values)
        for j, name in enumerate(clm.joint_names):  # start every passive joint off the solution
            if name not in held:
                q0[j] += rng.uniform(-0.03, 0.03) * (0.05 if name.endswith("_slide") else 1.0)
        res = clm.close(q0, fixed=held)
        assert res.converged, res
        closed = clm.values(res.q)
        got = {name: hx.modules[name].finger_angles_from_urdf(closed) for name in qf}
        for name, q in qf.items():
            worst_angle = max(worst_angle, float(np.max(np.abs(got[name] - q))))
        pin.framesForwardKinematics(model, data, res.q)
        for name in qf:
            tip = data.oMf[model.getFrameId(f"{name}_tip")].translation
            worst_tip = max(worst_tip, float(np.max(np.abs(
                tip - hx.hand.fingertip_in_hand(name, got[name])))))
    assert worst_angle < 1e-9
    assert worst_tip < 1e-12


def test_placo_closes_the_hand_exo_urdf(hx, clm, rng):
    held = list(hx.exo_joint_names)
    closure = PlacoClosure(assets.urdf_path("hand_exo"), fixed=held)
    worst = 0.0
    for qf, qe in _postures(hx, rng, 10, max_cond=np.inf):
        values = {}
        for name, module in hx.modules.items():
            values.update(module.urdf_configuration(qe[name]))
        start = {k: v + (0.02 if k not in held and not k.endswith("_slide") else 0.0)
                 for k, v in values.items()}
        res = closure.close(start)
        assert res.converged
        closed = clm.values(res.q)
        for name, q in qf.items():
            got = hx.modules[name].finger_angles_from_urdf(closed)
            worst = max(worst, float(np.max(np.abs(got - q))))
    assert worst < 1e-8


def test_force_chain_round_trip_full_mode(hx, rng):
    """Fingertip forces → motor commands → the torques those commands produce → forces."""
    for qf, _ in _postures(hx, rng, 60):
        forces = {n: rng.normal(size=3) * 0.3 for n in qf}
        down = hx.forces_to_motors(qf, forces, branch="up")
        qe = {n: c.qe for n, c in down.items()}
        up = hx.motors_to_forces(qe, {n: c.motor for n, c in down.items()}, branch="up")
        for n in qf:
            np.testing.assert_allclose(up[n], forces[n], rtol=0, atol=1e-9)


def test_force_chain_round_trip_as_built_is_the_in_plane_force(built, rng):
    for qf, _ in _postures(built, rng, 40):
        forces = {n: rng.normal(size=3) * 0.3 for n in qf}
        down = built.forces_to_motors(qf, forces, branch="down")
        up = built.motors_to_forces({n: c.qe for n, c in down.items()},
                                    {n: c.motor for n, c in down.items()}, branch="down")
        for n in qf:
            R = built.hand.finger(n).T_hand_base[:3, :3]
            f_in, f_out = R.T @ forces[n], R.T @ up[n]  # in the finger base frame
            if n == "thumb":  # fully actuated: the whole force
                np.testing.assert_allclose(f_out, f_in, rtol=0, atol=1e-9)
            else:  # x, y: the flexion plane (ab/ad held, the human carries the rest)
                np.testing.assert_allclose(f_out[:2], f_in[:2], rtol=0, atol=1e-9)
                assert abs(f_out[2]) < 1e-12
                assert down[n].tau_held[f"{n}_mcp_abad"] != 0.0


def test_virtual_power_from_fingertip_force_to_exo_torques(hx, rng):
    """fᵀ δp = τ_exoᵀ δθ_exo with δp and δθ_f from finite differences (not the Jacobians)."""
    h = 1e-6
    for qf, qe in _postures(hx, rng, 20):
        forces = {n: rng.normal(size=3) for n in qf}
        down = hx.forces_to_motors(qf, forces)
        for n, module in hx.modules.items():
            de = rng.normal(size=len(module.joint_names)) * h
            qf_p, qf_m = module.finger_angles(qe[n] + de), module.finger_angles(qe[n] - de)
            dp = (hx.hand.fingertip_in_hand(n, qf_p) - hx.hand.fingertip_in_hand(n, qf_m)) / 2
            power_tip = float(forces[n] @ dp)
            power_exo = float(down[n].tau_exo @ de)
            assert power_exo == pytest.approx(power_tip, rel=1e-6, abs=1e-15)


def test_sea_follows_its_static_spring_law_on_the_given_branch(hx, rng):
    qf, _ = _postures(hx, rng, 1)[0]
    forces = {n: np.array([0.2, 0.6, -0.1]) for n in qf}
    for branch in ("up", "down"):
        for n, cmd in hx.forces_to_motors(qf, forces, branch=branch).items():
            for d, c, theta in zip(hx.drives[n], cmd.drives, cmd.qe, strict=True):
                sea = d.sea
                offset = d.backlash[0] if branch == "up" else d.backlash[1]
                tau = 2 * sea.k * sea.r_j * (sea.r_m * (c.motor - offset)
                                             - sea.r_j * (theta - sea.theta_j0))
                assert tau == pytest.approx(c.torque, abs=1e-12)
                assert c.deflection == pytest.approx(c.torque / (2 * sea.k * sea.r_j), abs=1e-15)
    up = hx.forces_to_motors(qf, forces, branch="up")["index"].motor
    down = hx.forces_to_motors(qf, forces, branch="down")["index"].motor
    np.testing.assert_allclose(up - down, [2 * d.backlash[0] for d in hx.drives["index"]])


def test_saturation_is_reported_or_raised_never_clipped(hx, rng):
    qf, _ = _postures(hx, rng, 1)[0]
    big = {n: np.array([0.0, 40.0, 0.0]) for n in qf}  # 40 N: far past the SEAs' range
    cmd = hx.forces_to_motors(qf, big)
    for n, c in cmd.items():
        assert c.saturated, n
        for d, mc in zip(hx.drives[n], c.drives, strict=True):
            lo, hi = d.motor_limits
            assert mc.saturated == (not lo <= mc.motor <= hi)
            assert mc.saturated == (mc.margin < 0)
    with pytest.raises(eh.ActuatorLimitError, match=r"past the motor's limits \[-0.523599, "
                                                     r"0.628319\] rad \(deliverable here"):
        hx.forces_to_motors(qf, big, strict=True)
    small = hx.forces_to_motors(qf, {n: np.array([0.0, 0.05, 0.0]) for n in qf})
    assert not any(c.saturated for c in small.values())


def test_motor_command_through_the_backlash_operator_gives_the_torque(hx):
    """The branch offsets agree with Eq. 8's play operator (exohand.exo.transmission.Backlash):
    approaching a command from below (up) or above (down), the cable output the spring sees
    is the one that makes the springs carry the requested torque."""
    from exohand.exo.transmission import Backlash

    qf = {"index": np.radians([5.0, 40.0, 45.0, 25.0])}
    for branch, start in (("up", -0.3), ("down", 0.3)):
        cmd = hx.forces_to_motors(qf, {"index": np.array([0.1, 0.5, 0.0])}, branch=branch)
        for d, c, theta in zip(hx.drives["index"], cmd["index"].drives, cmd["index"].qe,
                               strict=True):
            sea = d.sea
            bl = Backlash(sea.alpha, d.backlash[0], d.backlash[1], output0=sea.alpha * start)
            out = float(bl.run(np.linspace(start, c.motor, 200))[-1])  # cable, joint side
            tau = 2 * sea.k * sea.r_j * sea.r_j * (out - (theta - sea.theta_j0))
            assert tau == pytest.approx(c.torque, abs=1e-12)


def test_torque_range_is_the_spring_law_at_the_motor_limits(hx):
    d = hx.drives["index"][1]
    lo, hi = d.torque_range(0.3)
    assert lo == pytest.approx(d.sea.torque(d.motor_limits[0] - d.backlash[0], 0.3))
    assert hi == pytest.approx(d.sea.torque(d.motor_limits[1] - d.backlash[0], 0.3))
    assert lo < 0.0 < hi


def test_left_hand_has_the_same_angle_maps(hx, rng):
    left = eh.HandExo.maestro(eh.Hand.from_dimensions(side="left"))
    for qf, qe in _postures(hx, rng, 5):
        for n, q in left.exo_angles(qf).items():
            np.testing.assert_allclose(q, qe[n], atol=1e-14)
        tips_r = hx.hand.fingertips_in_hand(qf)
        tips_l = left.hand.fingertips_in_hand(qf)
        for n in qf:
            np.testing.assert_allclose(tips_l[n], tips_r[n] * [1, 1, -1], atol=1e-15)


def test_bad_input(hx, built, rng):
    qf, qe = _postures(hx, rng, 1)[0]
    with pytest.raises(eh.InvalidInputError, match="unknown finger 'ring'"):
        hx.exo_angles({"ring": np.zeros(4)})
    with pytest.raises(eh.InvalidInputError, match=r"qf must have shape \(5,\) or \(N, 5\)"):
        hx.exo_angles({"thumb": np.zeros(4)})
    with pytest.raises(eh.InvalidInputError, match=r"forces\['index'\] contains NaN"):
        hx.forces_to_motors(qf, {**{n: np.zeros(3) for n in qf}, "index": [np.nan, 0, 0]})
    with pytest.raises(eh.InvalidInputError, match="forces must have the fingers of the angles"):
        hx.forces_to_motors(qf, {"index": np.zeros(3)})
    with pytest.raises(eh.InvalidInputError, match="unknown backlash branch 'sideways'"):
        hx.forces_to_motors(qf, {n: np.zeros(3) for n in qf}, branch="sideways")
    with pytest.raises(eh.InvalidInputError, match="unknown mode 'half'"):
        eh.HandExo.maestro(hx.hand, mode="half")
    with pytest.raises(eh.AssemblyError, match="dip loop of 'index'"):
        hx.finger_angles({"index": np.array([0.0, 0.0, 0.0, 2.0])})
    with pytest.raises(eh.InvalidInputError, match="index_dip = 0.5 rad: the as-built 'index'"):
        built.exo_angles({"index": np.array([0.0, 0.5, 0.5, 0.5])})
    straight = {n: np.zeros(hx.hand.finger(n).nq) for n in qf}
    zero_qe = hx.exo_angles(straight)
    with pytest.raises(eh.SingularityError, match="fingertip force of 'index'"):
        hx.exo_torques_to_forces(zero_qe, {n: np.ones(4) * 0.01 for n in qf})


def test_upward_chain_checks_the_interaction_jacobian_near_toggle(hx):
    """Near a DIP toggle the exo torques would map to huge finger torques: SingularityError."""
    m = hx.modules["index"]
    base = m.exo_angles(np.radians([0.0, 40.0, 45.0, 25.0]))
    worst = None
    for v in np.linspace(-2.5, 2.5, 2001):
        qe = base.copy()
        qe[3] = v
        try:
            c = m.condition(qe)
        except eh.AssemblyError:
            continue
        if worst is None or c > worst[0]:
            worst = (c, qe)
    assert worst[0] > 1e3
    with pytest.raises(eh.SingularityError, match="interaction Jacobian of 'index' has condition"):
        hx.exo_torques_to_forces({"index": worst[1]}, {"index": np.array([0, 0, 0, 0.01])})


def test_as_built_held_torque_is_what_the_exo_does_not_apply(hand, rng):
    """At a held ab/ad of 0.2 rad the exo's MCP drive pushes on the finger ab/ad too; the
    human's share is the rest — checked with the full module's Jacobian from finite
    differences of its finger_angles (not the maps under test)."""
    built = eh.HandExo.maestro(hand, mode="built", abad=0.2)
    module = built.modules["index"]
    full = module.reduced.full
    h = 1e-6
    for _ in range(5):
        mcp, pip = rng.uniform(0.3, 0.9), rng.uniform(0.4, 1.0)
        qf = {"index": np.array([0.2, mcp, pip, 0.67 * pip])}
        f = rng.normal(size=3) * 0.3
        cmd = built.forces_to_motors(qf, {"index": f})["index"]
        qe4 = module.reduced.full_exo_angles(cmd.qe)
        J = np.stack([(full.finger_angles(qe4 + h * e) - full.finger_angles(qe4 - h * e)) / (2 * h)
                      for e in np.eye(4)], axis=1)
        applied = np.linalg.solve(J.T, np.array([0.0, *cmd.tau_exo, 0.0]))
        human = cmd.tau_finger[0] - applied[0]
        assert abs(applied[0]) > 1e-4  # the exo does push on the held ab/ad here
        assert cmd.tau_held["index_mcp_abad"] == pytest.approx(human, rel=1e-6, abs=1e-12)
