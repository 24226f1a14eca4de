import math

import numpy as np
import pytest

import exohand as eh
from exohand.exo import rom
from exohand.exo.modules import START_GEOMETRY, FingerExo, ReducedFingerExo


@pytest.fixture(scope="module")
def exo():
    return FingerExo.maestro(eh.Hand.default().finger("index"))


@pytest.fixture(scope="module", params=["index", "middle"])
def any_exo(request):
    return FingerExo.maestro(eh.Hand.default().finger(request.param))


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


def test_straight_finger_is_exo_zero(any_exo):
    np.testing.assert_allclose(any_exo.exo_angles(np.zeros(4)), 0.0, atol=1e-14)
    np.testing.assert_allclose(any_exo.finger_angles(np.zeros(4)), 0.0, atol=1e-14)


def test_round_trips(any_exo, rng):
    qf = _assembling(any_exo, rng, 1000)
    qe = any_exo.exo_angles(qf)
    np.testing.assert_allclose(any_exo.finger_angles(qe), qf, rtol=0, atol=1e-10)
    back = any_exo.exo_angles(any_exo.finger_angles(qe))
    np.testing.assert_allclose(back, qe, rtol=0, atol=1e-10)
    # Single configurations agree with the batch.
    for i in range(0, 1000, 97):
        np.testing.assert_allclose(any_exo.exo_angles(qf[i]), qe[i], rtol=0, atol=1e-15)


def test_jacobian_matches_central_differences(any_exo, rng):
    qe = any_exo.exo_angles(_assembling(any_exo, rng, 300))
    J = any_exo.jacobian(qe)
    h = 1e-6
    for i in range(4):
        dq = np.zeros(4)
        dq[i] = h
        fd = (any_exo.finger_angles(qe + dq) - any_exo.finger_angles(qe - dq)) / (2 * h)
        scale = np.max(np.abs(J), axis=(1, 2))
        assert np.all(np.max(np.abs(J[:, :, i] - fd), axis=1) <= 1e-6 * scale)


def test_jacobian_structure_and_positive_diagonal(any_exo, rng):
    qe = any_exo.exo_angles(_assembling(any_exo, rng, 300))
    J = any_exo.jacobian(qe)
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


def test_virtual_power(any_exo, rng):
    """τ_exoᵀ δθ_exo = τ_fᵀ δθ_f for δθ_f = J δθ_exo."""
    qe = any_exo.exo_angles(_assembling(any_exo, rng, 200))
    tau_e = rng.normal(size=(200, 4)) * 0.1
    tau_f = any_exo.finger_torques(qe, tau_e, max_condition=1e6)
    de = rng.normal(size=(200, 4)) * 1e-3
    df = np.einsum("nij,nj->ni", any_exo.jacobian(qe), de)
    np.testing.assert_allclose(np.sum(tau_e * de, axis=1), np.sum(tau_f * df, axis=1),
                               rtol=1e-10, atol=1e-16)
    np.testing.assert_allclose(any_exo.exo_torques(qe, tau_f), tau_e, rtol=1e-9, atol=1e-13)


def test_transmission_angles_in_range_for_a_pinch_posture(exo):
    mu = np.degrees(exo.transmission_angles(np.radians([0.0, 30.0, 40.0, 20.0])))
    assert np.all((mu > 30.0) & (mu < 150.0))


def test_singularity_error_near_toggle(exo):
    qe = exo.exo_angles(np.radians([0.0, 30.0, 40.0, 20.0]))
    cond = exo.condition(qe)
    with pytest.raises(eh.SingularityError, match="finger_torques: the interaction Jacobian"):
        exo.finger_torques(qe, np.ones(4), max_condition=0.5 * cond)


def test_assembly_error_names_the_loop(exo):
    middle = eh.Hand.default().finger("middle")
    start = FingerExo(middle, START_GEOMETRY)  # its PIP and DIP loops fail over part of the ROM
    grid = rom.default_grid(start)
    scan = start.scan(grid)
    for loop in ("pip", "dip"):
        q = grid[np.flatnonzero(scan.failed == loop)[0]]
        with pytest.raises(eh.AssemblyError, match=f"{loop} loop of 'middle': "):
            start.exo_angles(q)
    with pytest.raises(eh.AssemblyError, match="dip loop of 'index': cannot assemble"):
        exo.finger_angles(np.array([0.0, 0.0, 0.0, 2.0]))
    with pytest.raises(eh.AssemblyError, match="mcp loop of 'index': the crank tip is not distal"):
        exo.finger_angles(np.array([1.5, 0.0, 0.0, 0.0]))  # crank swung sideways past the MCP


def test_bad_input(exo):
    with pytest.raises(eh.InvalidInputError, match=r"qe must have shape \(4,\) or \(N, 4\)"):
        exo.finger_angles(np.zeros(3))
    with pytest.raises(eh.InvalidInputError, match="qf contains NaN"):
        exo.exo_angles([0.0, np.nan, 0.0, 0.0])
    with pytest.raises(eh.InvalidInputError, match="FingerExo needs a finger with 4 joints"):
        FingerExo(eh.Hand.default().finger("thumb"), START_GEOMETRY)
    with pytest.raises(eh.InvalidInputError, match="no fitted ExoGeometry for finger 'thumb'"):
        FingerExo.maestro(eh.Hand.default().finger("thumb"))


def test_rom_reasons_count_failures():
    finger = eh.Hand.default().finger("index")
    grid = rom.finger_grid(finger, (2, 5, 5, 2))
    report = rom.rom_coverage(FingerExo(finger, START_GEOMETRY), grid)
    failed = int((~report.covered).sum())
    assert failed > 0 and sum(report.reasons.values()) >= failed
    assert np.all(np.isnan(report.condition) | report.covered | (report.condition > 0))


def test_fit_geometry_improves_a_poor_start():
    finger = eh.Hand.default().finger("index")
    grid = rom.finger_grid(finger, (2, 5, 5, 3))
    fitted = rom.fit_geometry(finger, start=START_GEOMETRY, candidates=15, seed=3,
                              grid_shape=(2, 5, 5, 3))
    assert (rom.rom_coverage(FingerExo(finger, fitted), grid).coverage
            > rom.rom_coverage(FingerExo(finger, START_GEOMETRY), grid).coverage)
    again = rom.fit_geometry(finger, start=START_GEOMETRY, candidates=15, seed=3,
                             grid_shape=(2, 5, 5, 3))
    assert again == fitted  # seeded: deterministic


# ---------------------------------------------------------------- the Maestro as built
@pytest.fixture(scope="module")
def reduced():
    index = eh.Hand.default().finger("index")
    return FingerExo.maestro(index, actuated=("mcp", "pip"), abad=0.1, dip_coupling=0.67)


def _pinch_grid():
    mcp, pip = np.meshgrid(np.radians(np.linspace(-20, 85, 12)),
                           np.radians(np.linspace(0, 105, 12)))
    return np.stack([mcp.ravel(), pip.ravel()], axis=1)


def test_reduced_round_trip_holds_abad_and_dip_law(reduced):
    assert isinstance(reduced, ReducedFingerExo)
    qf2 = _pinch_grid()
    qe2 = reduced.exo_angles(qf2)
    np.testing.assert_allclose(reduced.finger_angles(qe2), qf2, rtol=0, atol=1e-10)
    full = reduced.full_finger_angles(qe2)
    np.testing.assert_allclose(full[:, 0], 0.1, atol=1e-12)  # ab/ad held by the testbed
    np.testing.assert_allclose(full[:, 3], 0.67 * full[:, 2], atol=1e-12)
    # The passive exo ab/ad is what holds the finger ab/ad: it is not zero.
    assert np.all(np.abs(reduced.full_exo_angles(qe2)[:, 0]) > 1e-3)


def test_reduced_jacobian_matches_central_differences(reduced):
    qe2 = reduced.exo_angles(_pinch_grid()[::7])
    J = reduced.jacobian(qe2)
    assert J.shape == (qe2.shape[0], 2, 2)
    h = 1e-6
    for i in range(2):
        dq = np.zeros(2)
        dq[i] = h
        fd = (reduced.finger_angles(qe2 + dq) - reduced.finger_angles(qe2 - dq)) / (2 * h)
        assert np.max(np.abs(J[:, :, i] - fd)) <= 1e-6 * np.max(np.abs(J))
    assert np.all(J[:, 1, 0] != 0.0)  # the MCP-PIP coupling survives the reduction


def test_reduced_virtual_power(reduced, rng):
    qe2 = reduced.exo_angles(_pinch_grid()[::5])
    tau_e = rng.normal(size=qe2.shape) * 0.1
    tau_f = reduced.finger_torques(qe2, tau_e)
    np.testing.assert_allclose(reduced.exo_torques(qe2, tau_f), tau_e, rtol=1e-10, atol=1e-14)
    de = rng.normal(size=qe2.shape) * 1e-3
    df = np.einsum("nij,nj->ni", reduced.jacobian(qe2), de)
    np.testing.assert_allclose(np.sum(tau_e * de, axis=1), np.sum(tau_f * df, axis=1),
                               rtol=1e-10, atol=1e-16)


def test_maestro_modes_and_errors():
    index = eh.Hand.default().finger("index")
    assert isinstance(FingerExo.maestro(index, actuated=("abad", "mcp", "pip", "dip")), FingerExo)
    with pytest.raises(eh.InvalidInputError, match=r"actuated must be None"):
        FingerExo.maestro(index, actuated=("pip",))
    with pytest.raises(eh.InvalidInputError, match="abad must be a finite number"):
        FingerExo.maestro(index, actuated=("mcp", "pip"), abad=float("nan"))
    with pytest.raises(eh.InvalidInputError, match=r"qe must have shape \(2,\)"):
        FingerExo.maestro(index, actuated=("mcp", "pip")).finger_angles(np.zeros(4))


def test_exo_angles_and_jacobian_in_one_pass(any_exo, rng):
    for qf in _assembling(any_exo, rng, 50):
        qe, J = any_exo.exo_angles_and_jacobian(qf)
        np.testing.assert_allclose(qe, any_exo.exo_angles(qf), rtol=0, atol=1e-15)
        np.testing.assert_allclose(J, any_exo.jacobian(qe), rtol=0, atol=1e-12)
    with pytest.raises(eh.InvalidInputError, match=r"qf must have shape \(4,\)"):
        any_exo.exo_angles_and_jacobian(np.zeros((2, 4)))


@pytest.mark.parametrize("name", ["index", "middle", "thumb"])
def test_fused_float_path_is_the_closed_forms_bit_for_bit(name, rng):
    # exo_angles_and_jacobian runs a fused plain-float copy of _inverse and _jacobian_raw (the
    # grasp's torque rows): the same numbers and the same errors as the generic formulas, on
    # postures across (and beyond) the limits, some of which do not assemble
    from exohand.exo.modules import _MATH

    module = eh.HandExo.maestro(eh.Hand.default()).modules[name]
    held = module._held
    failed = 0
    for qf in rng.uniform(-0.5, 2.0, size=(400, module.finger.nq)):
        for i, v in held.items():
            qf[i] = v
        try:
            qe0, raw = module._inverse(qf.tolist(), _MATH)
            J0 = module._jacobian_matrix(module._jacobian_raw(raw, _MATH))
        except eh.AssemblyError as exc:
            failed += 1
            with pytest.raises(eh.AssemblyError) as info:
                module.exo_angles_and_jacobian(qf)
            assert str(info.value) == str(exc)
            continue
        qe, J = module.exo_angles_and_jacobian(qf)
        np.testing.assert_array_equal(qe, np.array(qe0))
        np.testing.assert_array_equal(J, J0)
    assert failed < 400
    if held:  # a held joint off its value is refused, as before
        qf = np.zeros(module.finger.nq)
        i = next(iter(held))
        qf[i] = held[i] + 1e-6
        with pytest.raises(eh.InvalidInputError, match="is held by"):
            module.exo_angles_and_jacobian(qf)
