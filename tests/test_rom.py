"""ROM coverage on any module, reproducible fitted geometries, motor reach."""

import numpy as np
import pytest

import exohand as eh
from exohand.exo import drives, rom
from exohand.exo import modules as exo

SHIPPED = {"index": exo.INDEX_GEOMETRY, "middle": exo.MIDDLE_GEOMETRY,
           "thumb": exo.THUMB_GEOMETRY}
# What `exohand exo rom` reports for the shipped modules (README's coverage table): ROM
# coverage, and the part of the covered ROM where every motor reaches at zero torque.
COVERAGE = {"index": 0.986, "middle": 0.963, "thumb": 1.0}
REACH = {"index": 0.995, "middle": 0.958, "thumb": 1.0}


# The exact fit reruns take a minute: .ci/run runs them once, apart (pytest -m regeneration).
@pytest.mark.regeneration
@pytest.mark.parametrize("name", list(SHIPPED))
def test_shipped_geometry_regenerates_from_its_documented_start(name):
    """`exohand exo fit --finger NAME` reruns this: the same seed, start and settings."""
    finger = eh.Hand.default().finger(name)
    assert rom.regenerate(name, finger) == SHIPPED[name]


@pytest.mark.parametrize("name", list(SHIPPED))
def test_shipped_modules_cover_the_rom_within_motor_reach(name):
    finger = eh.Hand.default().finger(name)
    module = exo.maestro_module(finger)
    report = rom.rom_coverage(module)
    assert round(report.coverage, 3) == COVERAGE[name], report.reasons
    start = rom.rom_coverage(rom.module_for(finger, rom.FIT_SETTINGS[name]["start"]))
    assert report.coverage >= start.coverage
    assert np.nanmax(report.condition) < 50.0
    # The fit keeps each exo joint's travel within what its motor reaches at zero torque (on
    # its coarse grid; the fine grid finds the index PIP and middle MCP a fraction over).
    assert round(drives.reach_coverage(module), 3) == REACH[name]


def test_rom_reasons_count_failures():
    finger = eh.Hand.default().finger("index")
    grid = rom.finger_grid(finger, (2, 5, 5, 2))
    report = rom.rom_coverage(eh.FingerExo(finger, exo.START_GEOMETRY), grid)
    failed = int((~report.covered).sum())
    assert failed > 0 and sum(report.reasons.values()) >= failed
    assert np.all(np.isnan(report.condition) == ~report.covered)


def test_fit_is_seeded_and_improves_a_poor_start():
    finger = eh.Hand.default().finger("middle")
    grid = rom.finger_grid(finger, (2, 5, 5, 3))
    a = rom.fit_geometry(finger, candidates=20, seed=3, grid_shape=(2, 5, 5, 3))
    b = rom.fit_geometry(finger, candidates=20, seed=3, grid_shape=(2, 5, 5, 3))
    assert a == b
    assert (rom.rom_coverage(eh.FingerExo(finger, a), grid).coverage
            > rom.rom_coverage(eh.FingerExo(finger, exo.START_GEOMETRY), grid).coverage)


def test_grid_holds_the_brace_and_rejects_bad_shapes():
    thumb = eh.Hand.default().finger("thumb")
    grid = rom.finger_grid(thumb, (2, 2, 1, 2, 2), held={2: 0.1})
    assert grid.shape == (16, 5) and np.all(grid[:, 2] == 0.1)
    with pytest.raises(eh.InvalidInputError, match="joint thumb_mcp_abad is held"):
        rom.finger_grid(thumb, (2, 2, 2, 2, 2), held={2: 0.0})
    with pytest.raises(eh.InvalidInputError, match="shape must be 5 positive counts"):
        rom.finger_grid(thumb, (2, 2, 2, 2))
    with pytest.raises(eh.InvalidInputError, match="unknown module 'ring'"):
        rom.regenerate("ring", thumb)


def test_drive_rest_angles_centre_the_motor_range_on_the_rom():
    module = exo.maestro_module(eh.Hand.default().finger("index"))
    lo_m, hi_m = drives.MOTOR_LIMITS
    for drive in drives.maestro_drives(module):
        lo, hi = rom.exo_range(module)[drive.joint]
        m_lo = (lo - drive.sea.theta_j0) / drive.sea.alpha  # zero-torque motor angles
        m_hi = (hi - drive.sea.theta_j0) / drive.sea.alpha
        assert m_lo - lo_m == pytest.approx(hi_m - m_hi, abs=1e-12)  # centred
    thumb = exo.maestro_module(eh.Hand.default().finger("thumb"))
    for drive in drives.maestro_drives(thumb):  # the thumb's travel fits its motors everywhere
        lo, hi = rom.exo_range(thumb)[drive.joint]
        assert lo_m <= (lo - drive.sea.theta_j0) / drive.sea.alpha
        assert (hi - drive.sea.theta_j0) / drive.sea.alpha <= hi_m
