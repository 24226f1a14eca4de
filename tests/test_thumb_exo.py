"""The thumb module: closed forms, Jacobian, torques, brace, ROM (issue: the whole hand)."""

import math

import numpy as np
import pytest

import exohand as eh
from exohand.exo import rom
from exohand.exo.modules import THUMB_START_GEOMETRY, ThumbExo


@pytest.fixture(scope="module")
def thumb_exo():
    return ThumbExo.maestro(eh.Hand.default().finger("thumb"))


def _assembling(exo, rng, n):
    """Seeded thumb postures inside the limits (brace held) where every loop closes."""
    finger = exo.finger
    q = finger.random_configurations(4 * n, rng=rng)
    q[:, 2] = exo.brace
    scan = exo.scan(q)
    keep = q[scan.failed == ""][:n]
    assert keep.shape[0] == n
    return keep


def test_joint_names_and_shapes(thumb_exo):
    assert thumb_exo.joint_names == ("thumb_exo_cmc_abad", "thumb_exo_cmc", "thumb_exo_mcp",
                                     "thumb_exo_ip")
    assert thumb_exo.finger_joint_names == eh.Hand.default().finger("thumb").joint_names
    assert thumb_exo.loops == ("cmc", "mcp", "ip")
    assert thumb_exo.held == {"thumb_mcp_abad": 0.0}
    q = np.radians([20.0, 10.0, 0.0, 30.0, 20.0])
    assert thumb_exo.exo_angles(q).shape == (4,)
    assert thumb_exo.jacobian(thumb_exo.exo_angles(q)).shape == (5, 4)


def test_straight_thumb_is_exo_zero(thumb_exo):
    np.testing.assert_allclose(thumb_exo.exo_angles(np.zeros(5)), 0.0, atol=1e-14)
    np.testing.assert_allclose(thumb_exo.finger_angles(np.zeros(4)), 0.0, atol=1e-14)


def test_round_trips(thumb_exo, rng):
    qf = _assembling(thumb_exo, rng, 1000)
    qe = thumb_exo.exo_angles(qf)
    np.testing.assert_allclose(thumb_exo.finger_angles(qe), qf, rtol=0, atol=1e-10)
    np.testing.assert_allclose(thumb_exo.exo_angles(thumb_exo.finger_angles(qe)), qe,
                               rtol=0, atol=1e-10)
    back = thumb_exo.finger_angles(qe)
    for i in range(0, 1000, 97):  # single configurations (math path) equal the batch
        np.testing.assert_allclose(thumb_exo.exo_angles(qf[i]), qe[i], rtol=0, atol=1e-15)
        np.testing.assert_allclose(thumb_exo.finger_angles(qe[i]), back[i], rtol=0, atol=1e-15)


def test_jacobian_matches_central_differences(thumb_exo, rng):
    qe = thumb_exo.exo_angles(_assembling(thumb_exo, rng, 300))
    J = thumb_exo.jacobian(qe)
    h = 1e-6
    for i in range(4):
        dq = np.zeros(4)
        dq[i] = h
        fd = (thumb_exo.finger_angles(qe + dq) - thumb_exo.finger_angles(qe - dq)) / (2 * h)
        scale = np.max(np.abs(J), axis=(1, 2))
        # Central differences with h = 1e-6: truncation ~1e-12, rounding ~1e-10 relative.
        assert np.all(np.max(np.abs(J[:, :, i] - fd), axis=1) <= 1e-8 * scale)
    assert np.all(J[:, 2, :] == 0.0)  # the braced MCP ab/ad never moves
    driven = J[:, [0, 1, 3, 4], :]
    assert np.all(np.diagonal(driven, axis1=1, axis2=2) > 0.0)  # exo positive flexes
    assert np.all(J[:, 3, :2] == 0.0) and np.all(J[:, 4, :3] == 0.0)  # fixed-ground loops


def test_virtual_power_with_finite_difference_velocities(thumb_exo, rng):
    """τ_exoᵀ δθ_exo = τ_fᵀ δθ_f with δθ_f from finite differences of finger_angles."""
    qe = thumb_exo.exo_angles(_assembling(thumb_exo, rng, 200))
    tau_exo = rng.normal(size=qe.shape) * 0.1
    tau_f = thumb_exo.finger_torques(qe, tau_exo)
    assert np.all(tau_f[:, 2] == 0.0)  # the brace carries its own torque
    de = rng.normal(size=qe.shape) * 1e-6
    df = (thumb_exo.finger_angles(qe + de) - thumb_exo.finger_angles(qe - de)) / 2.0
    lhs, rhs = np.sum(tau_exo * de, axis=1), np.sum(tau_f * df, axis=1)
    np.testing.assert_allclose(lhs, rhs, rtol=1e-6, atol=1e-14)
    np.testing.assert_allclose(thumb_exo.exo_torques(qe, tau_f), tau_exo, rtol=1e-10,
                               atol=1e-14)


def test_brace_is_enforced_and_moves_the_thumb():
    thumb = eh.Hand.default().finger("thumb")
    braced = ThumbExo.maestro(thumb, brace=math.radians(10.0))
    q = np.radians([20.0, 10.0, 0.0, 30.0, 20.0])
    with pytest.raises(eh.InvalidInputError,
                       match=r"thumb_mcp_abad = 0 rad is held by the 'thumb' module at 0.174533"):
        braced.exo_angles(q)
    q[2] = math.radians(10.0)
    qe = braced.exo_angles(q)
    np.testing.assert_allclose(braced.finger_angles(qe), q, atol=1e-12)
    # The MCP four-bar sits on the braced segment: the maps do not depend on the brace ...
    plain = ThumbExo.maestro(thumb)
    q0 = q.copy()
    q0[2] = 0.0
    np.testing.assert_allclose(plain.exo_angles(q0), qe, atol=1e-15)
    # ... but the fingertip does.
    assert np.linalg.norm(thumb.fingertip(q) - thumb.fingertip(q0)) > 1e-3
    with pytest.raises(eh.InvalidInputError, match=r"brace = 0.7 rad is outside thumb_mcp_abad"):
        ThumbExo.maestro(thumb, brace=0.7)
    with pytest.raises(eh.InvalidInputError, match="brace must be a finite number"):
        ThumbExo.maestro(thumb, brace=float("nan"))


def test_assembly_error_names_the_thumb_loop(thumb_exo):
    with pytest.raises(eh.AssemblyError, match="mcp loop of 'thumb': cannot assemble"):
        thumb_exo.finger_angles(np.array([0.0, 0.0, 2.0, 0.0]))
    with pytest.raises(eh.AssemblyError, match="ip loop of 'thumb': cannot assemble"):
        thumb_exo.finger_angles(np.array([0.0, 0.0, 0.0, -1.75]))
    start = ThumbExo(thumb_exo.finger, THUMB_START_GEOMETRY)
    with pytest.raises(eh.AssemblyError, match="cmc loop of 'thumb': the crank tip is not distal"):
        start.finger_angles(np.array([1.6, 0.0, 0.0, 0.0]))


def test_transmission_angles_and_torque_limits_of_the_thumb(thumb_exo):
    q = np.radians([20.0, 10.0, 0.0, 30.0, 20.0])
    mu = np.degrees(thumb_exo.transmission_angles(q))
    assert mu.shape == (3,) and np.all((mu > 30.0) & (mu < 150.0))
    qe = thumb_exo.exo_angles(q)
    with pytest.raises(eh.SingularityError, match="interaction Jacobian of 'thumb'"):
        thumb_exo.finger_torques(qe, np.ones(4), max_condition=0.5 * thumb_exo.condition(qe))


def test_thumb_rom_coverage_at_least_95_percent(thumb_exo):
    report = rom.rom_coverage(thumb_exo)
    assert report.grid.shape == (12 * 8 * 8 * 12, 5) and np.all(report.grid[:, 2] == 0.0)
    assert report.coverage >= 0.95, report.reasons
    start = rom.rom_coverage(ThumbExo(thumb_exo.finger, THUMB_START_GEOMETRY))
    assert start.coverage >= 0.95  # the documented start already covers it; the fit lowers gains


def test_scan_agrees_with_the_raising_closed_form():
    """The vectorised masked scan fails exactly where the closed form raises AssemblyError."""
    for name, start in (("middle", eh.exo.START_GEOMETRY), ("thumb", THUMB_START_GEOMETRY)):
        finger = eh.Hand.default().finger(name)
        module = rom.module_for(finger, start)
        grid = rom.finger_grid(finger, (3, 6, 6, 4) if name == "middle" else (4, 4, 1, 4, 5),
                               held={2: 0.0} if name == "thumb" else None)
        scan = module.scan(grid)
        for q, failed, qe in zip(grid, scan.failed, scan.qe, strict=True):
            try:
                exact = module.exo_angles(q)
            except eh.AssemblyError as exc:
                assert failed != "" and str(exc).startswith(f"{failed} loop of '{name}'")
                continue
            assert failed == ""
            np.testing.assert_allclose(qe, exact, rtol=0, atol=1e-15)
