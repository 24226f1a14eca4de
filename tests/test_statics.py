import numpy as np
import pytest

import exohand as eh
from exohand.statics import exo_to_fingertip, fingertip_to_exo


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
