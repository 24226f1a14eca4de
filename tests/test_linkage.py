import math

import numpy as np
import pytest

import exohand as eh
from exohand.exo.linkage import FourBar, SliderCrank


def _random_fourbars(rng, n):
    """Random four-bars and inputs that assemble, with the branch pair of each configuration."""
    out = []
    while len(out) < n:
        a, b, c, d = rng.uniform(0.01, 0.05, 4)
        t2, gam = rng.uniform(-math.pi, math.pi), rng.uniform(-1.0, 1.0)
        branch = ("open", "crossed")[int(rng.integers(2))]
        try:
            pose = FourBar(a, b, c, branch=branch).output(t2, d=d, gamma=gam)
        except eh.AssemblyError:
            continue
        inv = "open" if math.sin(pose.input - pose.coupler) > 0 else "crossed"
        out.append((FourBar(a, b, c, branch=branch, inverse_branch=inv), t2, d, gam, pose))
    return out


def test_fourbar_closes_the_loop(rng):
    for fb, t2, d, gam, pose in _random_fourbars(rng, 500):
        E = fb.a * np.array([math.cos(t2), math.sin(t2)])
        F = d * np.array([math.cos(gam), math.sin(gam)]) + fb.c * np.array(
            [math.cos(pose.output), math.sin(pose.output)])
        assert abs(np.linalg.norm(F - E) - fb.b) < 1e-15
        assert abs(math.atan2(*(F - E)[::-1]) - pose.coupler) < 1e-12
        # The branch is the sign of the coupler-to-output angle.
        assert math.copysign(1, math.sin(pose.output - pose.coupler)) == (
            1 if fb.branch == "open" else -1)


def test_fourbar_inverse_round_trip(rng):
    for fb, t2, d, gam, pose in _random_fourbars(rng, 500):
        back = fb.input(pose.output, d=d, gamma=gam)
        assert abs(math.remainder(back.input - t2, 2 * math.pi)) < 1e-10
        assert back.transmission == pytest.approx(pose.transmission, abs=1e-10)


def test_fourbar_scalar_and_vector_paths_agree(rng):
    cases = _random_fourbars(rng, 200)
    for fb, t2, d, gam, pose in cases[:50]:
        vec = fb.output(np.array([t2, t2]), d=np.array([d, d]), gamma=gam)
        for field in range(4):
            assert np.allclose(vec[field], pose[field], rtol=0, atol=1e-15)
        inv = fb.input(np.array([pose.output]), d=d, gamma=gam)
        assert inv.input[0] == pytest.approx(fb.input(pose.output, d=d, gamma=gam).input,
                                             abs=1e-15)


def test_fourbar_parallelogram_and_transmission():
    """A parallelogram (a = c, b = d) copies the input angle; μ = |θ₂ − 0| with coupler along x."""
    fb = FourBar(0.02, 0.05, 0.02, branch="open", inverse_branch="open")  # convex: open
    for t2 in np.radians([20.0, 60.0, 100.0, 150.0]):
        pose = fb.output(float(t2), d=0.05, gamma=0.0)
        assert pose.output == pytest.approx(t2, abs=1e-12)
        assert pose.coupler == pytest.approx(0.0, abs=1e-12)
        assert pose.transmission == pytest.approx(t2, abs=1e-12)


def test_fourbar_assembly_error_names_loop():
    fb = FourBar(0.01, 0.01, 0.01, name="pip loop")
    with pytest.raises(eh.AssemblyError, match=r"pip loop: cannot assemble at input angle 0\.5"):
        fb.output(0.5, d=0.2)
    with pytest.raises(eh.AssemblyError, match=r"pip loop: cannot assemble .*\(element 1;"):
        fb.output(np.array([0.5, 0.5]), d=np.array([0.02, 0.2]))


def test_fourbar_bad_parameters():
    with pytest.raises(eh.InvalidInputError, match="link length b must be > 0"):
        FourBar(0.01, -1.0, 0.01)
    with pytest.raises(eh.InvalidInputError, match="unknown branch 'up'"):
        FourBar(0.01, 0.01, 0.01, branch="up")


def test_slider_crank_round_trip_and_geometry(rng):
    sc = SliderCrank((-0.02, -0.03), 0.058, 0.0126, name="mcp loop")
    psi = rng.uniform(0.0, 0.8, 300)
    pose = sc.output(psi)
    # The crank tip lies on the rail at the slide: C = s·x̂ − c·ŷ in the rail frame.
    C = np.stack([-0.02 + 0.058 * np.cos(psi), -0.03 + 0.058 * np.sin(psi)], axis=1)
    xr = np.stack([np.cos(pose.rail), np.sin(pose.rail)], axis=1)
    yr = np.stack([-np.sin(pose.rail), np.cos(pose.rail)], axis=1)
    np.testing.assert_allclose(C, pose.slide[:, None] * xr - 0.0126 * yr, atol=1e-15)
    back = sc.input(pose.rail)
    np.testing.assert_allclose(np.remainder(back.crank - psi + np.pi, 2 * np.pi) - np.pi, 0,
                               atol=1e-12)
    np.testing.assert_allclose(back.slide, pose.slide, atol=1e-15)
    # Scalar path gives the same numbers.
    one = sc.output(float(psi[0]))
    assert one.rail == pytest.approx(pose.rail[0], abs=1e-15)
    assert sc.input(one.rail).crank == pytest.approx(back.crank[0], abs=1e-15)
    # Transmission: angle between the rail normal and the radius A→C.
    radius = C / np.linalg.norm(C, axis=1)[:, None]
    np.testing.assert_allclose(np.cos(pose.transmission), np.sum(yr * radius, axis=1),
                               atol=1e-14)


def test_slider_crank_cannot_reach():
    sc = SliderCrank((0.0, -0.1), 0.01, 0.0126, name="mcp loop")
    with pytest.raises(eh.AssemblyError, match=r"mcp loop: the crank \(length 0.01 m\)"):
        sc.input(0.0)
