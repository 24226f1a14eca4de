import numpy as np

from exohand import viz


def test_viewer_shows_model_and_stops_its_server():
    with viz.Viewer("index") as viewer:
        proc = viewer.server_proc
        assert proc is not None and proc.poll() is None
        assert viewer.url.startswith("http://127.0.0.1:")
        for q in viz.flexion_sweep(viewer.model, 5):
            viewer.display(q)
    assert proc.poll() is not None  # the server is gone once the block ends


def test_view_runs_for_a_bounded_time(capsys):
    url = viz.view("hand", seconds=0.2, fps=50.0)
    assert url in capsys.readouterr().out


def test_flexion_sweep_stays_in_limits_and_keeps_abad_zero():
    import pinocchio as pin

    from exohand import assets

    model = pin.buildModelFromUrdf(str(assets.urdf_path("hand")))
    frames = np.array(list(viz.flexion_sweep(model, 40)))
    assert np.all(frames <= model.upperPositionLimit + 1e-15)
    assert np.all(frames >= np.minimum(0.0, model.lowerPositionLimit))
    abad = [i - 1 for i in range(1, model.njoints) if model.names[i].endswith("_abad")]
    assert np.all(frames[:, abad] == 0.0)
    assert frames[:, 1].max() > 0.5 * model.upperPositionLimit[1]


def test_exo_sweep_closes_every_loop_in_every_frame():
    from exohand import assets
    from exohand.exo.loops import ClosedLoopModel

    for name in ("index_exo", "middle_exo", "thumb_exo", "hand_exo"):
        clm = ClosedLoopModel.from_urdf(assets.urdf_path(name))
        frames = list(viz.sweep_frames(clm.model, 24))
        assert len(frames) == 24
        assert max(float(np.max(np.abs(clm.residual(q)))) for q in frames) < 1e-12
        assert np.ptp(np.array(frames), axis=0).max() > 0.5  # it moves


def test_view_exo_model(capsys):
    url = viz.view("index_exo", seconds=0.2, fps=50.0)
    assert url in capsys.readouterr().out


def test_view_hand_exo_model(capsys):
    url = viz.view("hand_exo", seconds=0.2, fps=50.0)
    assert url in capsys.readouterr().out


def test_task_scene_draws_and_animates_a_task():
    from exohand import tasks
    from exohand.exo.loops import ClosedLoopModel

    result = tasks.run(tasks.load("touchscreen_circle").with_samples(8))
    with viz.Viewer("index_exo") as viewer:
        scene = viz.TaskScene(viewer, result)
        assert len(scene.frames) == 8
        for k in range(3):
            scene.show(k)
    clm = ClosedLoopModel(viewer.model)
    assert max(float(np.max(np.abs(clm.residual(q)))) for q in scene.frames) < 1e-12


def test_hand_run_scene_replays_a_recorded_pinch():
    """A pinch run recorded for its replay (the frames `exohand run hand_pinch_force --view`
    shows) draws on hand_exo: every frame displays, the block's geoms and the force arrows are
    in the scene; a run without frames is refused by name."""
    import pytest

    import exohand as eh
    from exohand.errors import InvalidInputError
    from exohand.testbed import hand_experiments as he

    hx = eh.HandExo.maestro(eh.Hand.default())
    for bad in (0.0, -1.0, float("nan"), "30"):
        with pytest.raises(InvalidInputError, match="frames"):
            he.pinch_run(hx, seed=1, frames=bad)
    r = he.pinch_run(hx, seed=1, duration=0.05, score_from=0.0, frames=30.0)
    frames = r["frames"]
    n = int(round((0.5 + 0.2 + 0.05) * 30.0))  # close, blend, tracking: 30 frames a second
    assert abs(len(frames["frames_t_s"]) - n) <= 1
    assert list(frames["frames_object_kind"]) == ["box", "box", "box"]  # core, two plates
    with viz.Viewer("hand_exo") as viewer:
        scene = viz.HandRunScene(viewer, frames)
        assert len(scene.frames) == len(frames["frames_t_s"])
        for k in range(len(scene.frames)):
            scene.show(k)
        with pytest.raises(InvalidInputError, match="no replay frames"):
            viz.HandRunScene(viewer, {"t_s": np.zeros(3)})
        with pytest.raises(InvalidInputError, match="do not fit"):
            viz.HandRunScene(viewer, dict(frames, frames_joints=np.array(["index_pip"])))
