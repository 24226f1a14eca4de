import numpy as np
import pytest

import exohand as eh
from exohand.exo.statics import exo_to_fingertip, fingertip_to_exo


@pytest.fixture(scope="module")
def exo():
    return eh.FingerExo.maestro(eh.Hand.default().finger("index"))


def test_chain_round_trip(exo, rng):
    finger = exo.finger
    for q in finger.random_configurations(200, rng=rng):
        if np.linalg.cond(finger.jacobian(q)) > 1e3:
            continue  # near the straight finger the force is not determined by the torques
        p, phi = finger.fingertip(q), finger.distal_flexion(q)
        f = rng.normal(size=3)
        down = fingertip_to_exo(exo, p, distal_flexion=phi, force=f)
        np.testing.assert_allclose(down.tau_f, finger.jacobian(down.qf).T @ f, atol=1e-15)
        np.testing.assert_allclose(down.tau_exo, exo.exo_torques(down.qe, down.tau_f),
                                   atol=1e-15)
        up = exo_to_fingertip(exo, down.qe, down.tau_exo)
        assert np.linalg.norm(up.position - p) < 1e-9
        assert np.linalg.norm(up.force - f) < 1e-9
        assert up.unbalanced_torque < 1e-12


def test_unbalanced_torque_is_the_null_space_part(exo):
    """Adding finger torque along the null space of Jᵀ's left inverse changes no force."""
    finger = exo.finger
    qf = np.radians([5.0, 30.0, 40.0, 20.0])
    qe = exo.exo_angles(qf)
    J = finger.jacobian(qf)
    null = np.linalg.svd(J)[2][-1]  # τ direction with Jᵀf ⟂ it for every f
    tau_f = J.T @ np.array([0.1, 0.4, 0.0]) + 0.02 * null
    up = exo_to_fingertip(exo, qe, exo.exo_torques(qe, tau_f))
    np.testing.assert_allclose(up.force, [0.1, 0.4, 0.0], atol=1e-12)
    assert up.unbalanced_torque == pytest.approx(0.02, abs=1e-12)


def test_unreachable_target_is_strict_by_default(exo):
    with pytest.raises(eh.UnreachableTargetError):
        fingertip_to_exo(exo, [0.3, 0.0, 0.0], distal_flexion=0.0, force=[0, 0, 0])
    best = fingertip_to_exo(exo, [0.3, 0.0, 0.0], distal_flexion=0.0, force=[0, 0, 0],
                            strict=False)
    assert not best.ik.converged and np.all(np.isfinite(best.qe))


def test_thumb_chain_with_a_direction_target(rng):
    """The thumb: position + distal direction down to its four exo joints, and back."""
    thumb_exo = eh.ThumbExo.maestro(eh.Hand.default().finger("thumb"))
    thumb = thumb_exo.finger
    done = 0
    for q in thumb.random_configurations(60, rng=rng):
        q[2] = 0.0  # the brace
        if np.linalg.cond(thumb.jacobian(q)[:, [0, 1, 3, 4]]) > 1e3:
            continue
        try:
            thumb_exo.exo_angles(q)
        except eh.AssemblyError:
            continue
        p, d = thumb.fingertip(q), thumb.distal_direction(q)
        f = rng.normal(size=3)
        down = fingertip_to_exo(thumb_exo, p, distal_direction=d, force=f, q0=q)
        assert down.qf[2] == 0.0 and down.ik.converged
        assert np.linalg.norm(thumb.fingertip(down.qf) - p) < 1e-9
        up = exo_to_fingertip(thumb_exo, down.qe, down.tau_exo)
        np.testing.assert_allclose(up.force, f, atol=1e-9)
        assert up.unbalanced_torque < 1e-12
        done += 1
    assert done >= 20


def test_as_built_chain_in_the_flexion_plane(rng):
    index = eh.Hand.default().finger("index")
    built = eh.FingerExo.maestro(index, actuated=("mcp", "pip")).hand_module()
    q = np.array([0.0, 0.5, 0.8, 0.67 * 0.8])
    p = index.fingertip(q)
    f = np.array([0.3, 0.4, 0.25])
    down = fingertip_to_exo(built, p, force=f)
    np.testing.assert_allclose(down.qf, q, atol=1e-10)
    assert down.ik.method == "coupled" and down.qe.shape == (2,)
    up = exo_to_fingertip(built, down.qe, down.tau_exo)
    np.testing.assert_allclose(up.force[:2], f[:2], atol=1e-9)  # in-plane: x, y of the base
    assert abs(up.force[2]) < 1e-12
    with pytest.raises(eh.InvalidInputError, match="give no distal_flexion"):
        fingertip_to_exo(built, p, force=f, distal_flexion=1.0)
    with pytest.raises(eh.UnreachableTargetError, match="not reachable by the as-built module"):
        fingertip_to_exo(built, [0.2, 0.0, 0.0], force=f)
