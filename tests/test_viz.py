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


def test_hand_run_scene_replays_a_recorded_hold():
    """A hold run's frames (`exohand run hand_grasp_hold --view`: the ball, a sphere geom) draw
    on hand_exo: one frame per 1/30 s of the close, blend, settle and the hold until the drop."""
    from exohand.testbed import hand_hold as hh

    hx, plan, T = hh.hold_plan()
    r = hh.hold_run(hx, plan, T, seed=1, gravity=hh.HOLD_ORIENTATIONS["palm_up"], mass=0.02,
                    hold=0.2, frames=30.0)
    frames = r["frames"]
    assert list(frames["frames_object_kind"]) == ["sphere"]
    n = (0.5 + 0.2 + 0.1 + r["held_s"]) * 30.0  # the run stops once the ball has left
    assert abs(len(frames["frames_t_s"]) - n) <= 1.5
    with viz.Viewer("hand_exo") as viewer:
        scene = viz.HandRunScene(viewer, frames)
        for k in range(len(scene.frames)):
            scene.show(k)


def test_hand_run_scene_puts_each_geom_and_arrow_where_the_frames_say():
    """show(k) without a server: a stand-in viewer records what the scene sends — the model at
    the frame's joint positions, each object geom at its recorded pose (a cylinder turned from
    MuJoCo's z onto meshcat's y), each finger's force arrow from its pad along its force."""
    import pinocchio as pin

    from exohand import assets

    class Node:
        def __init__(self, log, path):
            self.log, self.path = log, path

        def __getitem__(self, name):
            return Node(self.log, f"{self.path}/{name}")

        def set_object(self, geometry, material=None):
            self.log[self.path + ":object"] = geometry

        def set_transform(self, T):
            self.log[self.path + ":T"] = np.array(T)

    class Stand:
        def __init__(self):
            self.model = pin.buildModelFromUrdf(str(assets.urdf_path("hand_exo")))
            self.log, self.shown = {}, []
            self.scene = Node(self.log, "")

        def display(self, q):
            self.shown.append(np.array(q))

    viewer = Stand()
    model = viewer.model
    names = [model.names[j] for j in range(1, model.njoints)]
    rng = np.random.default_rng(3)
    k, T = 4, np.tile(np.eye(4), (4, 2, 1, 1))
    T[:, :, :3, 3] = rng.normal(size=(4, 2, 3))
    frames = {"frames_t_s": np.arange(k) / 30.0, "frames_q": rng.normal(size=(k, len(names))),
              "frames_joints": np.array(names), "frames_object_T": T,
              "frames_object_kind": np.array(["box", "cylinder"]),
              "frames_object_size_m": np.array([[0.01, 0.02, 0.03], [0.005, 0.01, 0.0]]),
              "frames_object_vertices_m": np.zeros((0, 3)),
              "frames_object_vertex_cuts": np.zeros(3, dtype=int),
              "frames_object_faces": np.zeros((0, 3), dtype=int),
              "frames_object_face_cuts": np.zeros(3, dtype=int),
              "frames_pads_m": rng.normal(size=(k, 3, 3)),
              "frames_pad_forces_N": rng.normal(size=(k, 3, 3)),
              "frames_fingers": np.array(["index", "middle", "thumb"])}
    scene = viz.HandRunScene(viewer, {f"chain/{key}": v for key, v in frames.items()},
                             prefix="chain/", force_scale=0.02)
    assert scene.fps == 30.0
    scene.show(6)  # modulo the frames: frame 2
    i = 2
    q = viewer.shown[-1]
    for name, value in zip(names, frames["frames_q"][i], strict=True):
        assert q[model.idx_qs[model.getJointId(name)]] == value
    assert viewer.log["/run/object_0:object"].lengths == [0.02, 0.04, 0.06]  # of half sizes
    np.testing.assert_array_equal(viewer.log["/run/object_0:T"], T[i, 0])
    turned = viewer.log["/run/object_1:T"]
    np.testing.assert_allclose(turned[:3, 3], T[i, 1, :3, 3])
    np.testing.assert_allclose(turned[:3, 1], T[i, 1, :3, 2], atol=1e-15)  # its y: MuJoCo's z
    for j, f in enumerate(("index", "middle", "thumb")):
        line = viewer.log[f"/run/force_{f}:object"].geometry.position
        p, F = frames["frames_pads_m"][i, j], frames["frames_pad_forces_N"][i, j]
        np.testing.assert_allclose(line[:, 0], p, rtol=1e-6)
        np.testing.assert_allclose(line[:, 1], p + 0.02 * F, rtol=1e-6, atol=1e-7)
    # a plant without some of hand_exo's joints (the as-built mode) is refused, not misdrawn
    short = dict(frames, frames_joints=np.array(names[:-2]), frames_q=frames["frames_q"][:, :-2])
    import pytest

    from exohand.errors import InvalidInputError
    with pytest.raises(InvalidInputError, match="leave out 2 joints"):
        viz.HandRunScene(viewer, short)
    # malformed recordings: a typed error naming the key, never a raw numpy one
    for key, bad, match in (("frames_object_T", T[:, :1], "frames_object_T"),
                            ("frames_pads_m", np.full((k, 3, 3), np.nan), "frames_pads_m"),
                            ("frames_t_s", np.array(["a"] * k), "frames_t_s"),
                            ("frames_object_kind", np.array(["box", "torus"]), "kinds"),
                            ("frames_object_vertex_cuts", np.array([0, 5, 9]), "mesh rows"),
                            ("frames_q", np.full((k, len(names)), np.inf), "frames_q")):
        with pytest.raises(InvalidInputError, match=match):
            viz.HandRunScene(viewer, dict(frames, **{key: bad}))
