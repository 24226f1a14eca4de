import math

import numpy as np
import pytest

import exohand as eh
from exohand import rom
from exohand.exo import START_GEOMETRY, FingerExo


@pytest.fixture(scope="module")
def exo():
    return FingerExo.maestro(eh.Hand.default().finger("index"))


def _assembling(exo, rng, n):
    """Seeded random finger configurations inside the limits where the module assembles."""
    qf = exo.finger.random_configurations(4 * n, rng=rng)
    keep = []
    for q in qf:
        try:
            exo.exo_angles(q)
        except eh.AssemblyError:
            continue
        keep.append(q)
        if len(keep) == n:
            break
    assert len(keep) == n
    return np.array(keep)


def test_straight_finger_is_exo_zero(exo):
    np.testing.assert_allclose(exo.exo_angles(np.zeros(4)), 0.0, atol=1e-15)
    np.testing.assert_allclose(exo.finger_angles(np.zeros(4)), 0.0, atol=1e-15)


def test_round_trips(exo, rng):
    qf = _assembling(exo, rng, 1000)
    qe = exo.exo_angles(qf)
    np.testing.assert_allclose(exo.finger_angles(qe), qf, rtol=0, atol=1e-10)
    np.testing.assert_allclose(exo.exo_angles(exo.finger_angles(qe)), qe, rtol=0, atol=1e-10)
    # Single configurations agree with the batch.
    for i in range(0, 1000, 97):
        np.testing.assert_allclose(exo.exo_angles(qf[i]), qe[i], rtol=0, atol=1e-15)


def test_jacobian_matches_central_differences(exo, rng):
    qe = exo.exo_angles(_assembling(exo, rng, 300))
    J = exo.jacobian(qe)
    h = 1e-6
    for i in range(4):
        dq = np.zeros(4)
        dq[i] = h
        fd = (exo.finger_angles(qe + dq) - exo.finger_angles(qe - dq)) / (2 * h)
        scale = np.max(np.abs(J), axis=(1, 2))
        assert np.all(np.max(np.abs(J[:, :, i] - fd), axis=1) <= 1e-6 * scale)


def test_jacobian_structure_and_positive_diagonal(exo, rng):
    qe = exo.exo_angles(_assembling(exo, rng, 300))
    J = exo.jacobian(qe)
    assert np.all(np.diagonal(J, axis1=1, axis2=2) > 0.0)
    assert np.all(J[:, :2, 2:] == 0.0)  # the MCP loop ignores the exo PIP and DIP
    assert np.all(J[:, 3, :3] == 0.0)  # the DIP loop is driven by the exo DIP alone


def test_coupling_is_real(exo):
    """Moving only the exo MCP changes the finger PIP angle (the slide moves the PIP ground)."""
    qe = exo.exo_angles(np.radians([0.0, 30.0, 40.0, 20.0]))
    moved = qe + np.array([0.0, math.radians(5.0), 0.0, 0.0])
    before, after = exo.finger_angles(qe), exo.finger_angles(moved)
    assert abs(after[2] - before[2]) > math.radians(1.0)
    assert exo.slide(moved) != exo.slide(qe)


def test_virtual_power(exo, rng):
    """τ_exoᵀ δθ_exo = τ_fᵀ δθ_f for δθ_f = J δθ_exo."""
    qe = exo.exo_angles(_assembling(exo, rng, 200))
    tau_e = rng.normal(size=(200, 4)) * 0.1
    tau_f = exo.finger_torques(qe, tau_e, max_condition=1e6)
    de = rng.normal(size=(200, 4)) * 1e-3
    df = np.einsum("nij,nj->ni", exo.jacobian(qe), de)
    np.testing.assert_allclose(np.sum(tau_e * de, axis=1), np.sum(tau_f * df, axis=1),
                               rtol=1e-10, atol=1e-16)
    np.testing.assert_allclose(exo.exo_torques(qe, tau_f), tau_e, rtol=1e-9, atol=1e-13)


def test_transmission_angles_in_range_for_a_pinch_posture(exo):
    mu = np.degrees(exo.transmission_angles(np.radians([0.0, 30.0, 40.0, 20.0])))
    assert np.all((mu > 30.0) & (mu < 150.0))


def test_singularity_error_near_toggle(exo):
    qe = exo.exo_angles(np.radians([0.0, 30.0, 40.0, 20.0]))
    cond = exo.condition(qe)
    with pytest.raises(eh.SingularityError, match="finger_torques: the interaction Jacobian"):
        exo.finger_torques(qe, np.ones(4), max_condition=0.5 * cond)


def test_assembly_error_names_the_loop(exo):
    with pytest.raises(eh.AssemblyError, match="pip loop of 'index'"):
        exo.finger_angles(np.array([0.0, 0.0, 3.0, 0.0]))
    with pytest.raises(eh.AssemblyError, match="mcp loop of 'index': the crank tip is not distal"):
        exo.finger_angles(np.array([1.5, 0.0, 0.0, 0.0]))  # crank swung sideways past the MCP


def test_bad_input(exo):
    with pytest.raises(eh.InvalidInputError, match=r"qe must have shape \(4,\) or \(N, 4\)"):
        exo.finger_angles(np.zeros(3))
    with pytest.raises(eh.InvalidInputError, match="qf contains NaN"):
        exo.exo_angles([0.0, np.nan, 0.0, 0.0])
    with pytest.raises(eh.InvalidInputError, match="FingerExo needs a 4-DOF finger"):
        FingerExo.maestro(eh.Hand.default().finger("thumb"))


def test_fitted_geometry_covers_more_of_the_rom():
    index = eh.Hand.default().finger("index")
    grid = rom.finger_grid(index, (3, 7, 8, 5))
    fitted = rom.rom_coverage(FingerExo.maestro(index), grid)
    start = rom.rom_coverage(FingerExo(index, START_GEOMETRY), grid)
    assert fitted.coverage > start.coverage
    assert fitted.coverage >= 0.9
    assert np.all(np.isfinite(fitted.condition[fitted.covered]))
