"""The public API of DESIGN.md, as a user types it."""

import numpy as np

import exohand as eh


def test_design_public_api():
    hand = eh.Hand.default()
    index = hand.finger("index")
    q = np.radians([5.0, 30.0, 40.0, 20.0])
    p = index.fingertip(q)
    J = index.jacobian(q)
    f = index.fingertip_force(q, index.joint_torques(q, [0.1, 0.4, 0.0]))
    np.testing.assert_allclose(f, [0.1, 0.4, 0.0], atol=1e-12)
    sol = index.ik(p, distal_flexion=index.distal_flexion(q), weights=(1, 1, 1, 1e-3))
    assert isinstance(sol, eh.IKResult) and sol.converged and J.shape == (3, 4)
    exo = eh.FingerExo.maestro(index)
    exo2 = eh.FingerExo.maestro(index, actuated=("mcp", "pip"))
    assert isinstance(exo2, eh.ReducedFingerExo)
    qe = exo.exo_angles(q)
    np.testing.assert_allclose(exo.finger_angles(qe), q, atol=1e-12)
    assert exo.jacobian(qe).shape == (4, 4)
    assert exo.finger_torques(qe, [0.0, 0.05, 0.03, 0.01]).shape == (4,)
    loops = eh.exo.loops.ClosedLoopModel.from_urdf(eh.assets.urdf_path("index_exo"))
    start = loops.configuration(dict(zip(exo.joint_names, qe, strict=True)))
    res = loops.close(start, fixed=exo.joint_names)
    assert res.converged
    sea, bl = eh.SEA.maestro_mcp(), eh.Backlash(1.1, 0.02, -0.02)
    inv = eh.SmoothBacklashInverse(1.1, 0.02, -0.02)
    assert np.isfinite(sea.torque(0.1, 0.05)) and np.isfinite(bl.step(0.1))
    assert np.isfinite(inv.command(0.1, 0.0))
    task = eh.tasks.load("touchscreen_circle")
    result = eh.tasks.run(task.with_samples(5))
    assert result.metrics["max_position_error_m"] < 1e-9
    for name in eh.__all__:
        assert hasattr(eh, name), name
