"""meshcat visualisation of the shipped models (optional; meshcat is imported lazily).

No module-level state: a :class:`Viewer` starts its own meshcat server and shuts it down when it
leaves its ``with`` block, so nothing keeps running after the code that started it. The server
listens on 127.0.0.1 only (unless another ``host`` is asked for), the camera is framed on the
model (a 10 cm finger fills the view), the URL is printed once, and SIGTERM ends a viewing
session like Ctrl-C does: the server is released either way.
"""

from __future__ import annotations

import contextlib
import io
import math
import signal
import subprocess
import sys
import threading
import time
import warnings
from collections.abc import Iterator
from types import TracebackType

import numpy as np
import pinocchio as pin

from .. import assets
from .._validate import nonnegative, positive
from ..errors import ModelError

__all__ = ["GraspScene", "HandRunScene", "TaskScene", "Viewer", "exo_sweep", "flexion_sweep",
           "sweep_frames", "view", "view_grasp", "view_hand_run", "view_task"]


class Viewer:
    """A meshcat window showing one shipped model (``"hand"``, ``"index"``, ``"thumb"``, ...).

    Use as a context manager; the meshcat server process lives exactly as long as the block.

    Parameters
    ----------
    model : str
        Name of a URDF in ``urdf/`` (see :func:`exohand.assets.urdfs`).
    open_browser : bool
        Also open the page in the default web browser.
    host : str
        Address the meshcat server listens on (default 127.0.0.1: this machine only).
    """

    def __init__(self, model: str, *, open_browser: bool = False, host: str = "127.0.0.1"):
        self._path = assets.urdf_path(model)
        self._open_browser = open_browser
        if not isinstance(host, str) or not host:
            raise ModelError(f"host must be an address such as '127.0.0.1', got {host!r}")
        self._host = host
        self.model, self.collision_model, self.visual_model = pin.buildModelsFromUrdf(
            str(self._path)
        )
        self._viz = None
        self._window = None
        self.server_proc = None

    def __enter__(self) -> Viewer:
        try:
            with warnings.catch_warnings():
                # meshcat 0.3 imports zmq.eventloop.ioloop, which pyzmq flags as deprecated.
                warnings.simplefilter("ignore", DeprecationWarning)
                import meshcat  # lazy: meshcat pulls in zmq and tornado
            from pinocchio.visualize import MeshcatVisualizer
        except ImportError as exc:  # pragma: no cover - meshcat is a dependency
            raise ModelError("meshcat is not installed: pip install meshcat") from exc
        self.server_proc, zmq_url, web_url = _start_server(self._host)
        try:
            with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints its URL: we do
                # A window on our server, built without meshcat's constructor (which would
                # start its own server, or open a socket it never closes, and print the URL).
                window = meshcat.visualizer.ViewerWindow.__new__(meshcat.visualizer.ViewerWindow)
                window.server_proc, window.zmq_url, window.web_url = None, zmq_url, web_url
                window.connect_zmq()
                self._window = window
                vis = meshcat.Visualizer(window=window)
                self._viz = MeshcatVisualizer(self.model, self.collision_model,
                                              self.visual_model)
                self._viz.initViewer(viewer=vis, open=self._open_browser)
                self._viz.loadViewerModel(rootNodeName=self.model.name)
            self.display(pin.neutral(self.model))
            self.frame_camera()
        except BaseException:
            self._shutdown()
            raise
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self._shutdown()

    @property
    def scene(self):
        """The meshcat ``Visualizer`` (for extra objects: surfaces, paths, arrows)."""
        return self._viz.viewer

    @property
    def url(self) -> str:
        """Address of the meshcat page."""
        return self._viz.viewer.url()

    def display(self, q: np.ndarray) -> None:
        """Show the model at joint angles ``q`` [rad] (Pinocchio order)."""
        self._viz.display(np.asarray(q, dtype=float))

    def bounds(self, configurations: list[np.ndarray] | None = None) -> tuple[np.ndarray,
                                                                             np.ndarray]:
        """Axis-aligned box around every frame origin of the model [m], (lower, upper).

        Over ``configurations`` (default: the neutral pose and the sweep :func:`view` shows).
        """
        qs = configurations or [pin.neutral(self.model),
                                *sweep_frames(self.model, 24)]
        data = self.model.createData()
        points = []
        for q in qs:
            pin.framesForwardKinematics(self.model, data, np.asarray(q, dtype=float))
            points.extend(f.translation.copy() for f in data.oMf)
        pts = np.array(points)
        return pts.min(axis=0), pts.max(axis=0)

    def frame_camera(self, configurations: list[np.ndarray] | None = None, *,
                     margin: float = 1.15) -> tuple[np.ndarray, np.ndarray]:
        """Aim meshcat's camera at the model's bounding box so that the model fills the view.

        The box centre is put at the orbit target (meshcat's scene origin: the model is shifted
        there, the grid stays); the camera sits on a fixed oblique direction
        (from the radial, palmar-distal side) at the distance where the box's bounding sphere
        just fits meshcat's 75° field of view, times ``margin``.

        Returns
        -------
        tuple of ndarray
            Camera position and target in the model's frame [m].
        """
        lo, hi = self.bounds(configurations)
        center = 0.5 * (lo + hi)
        radius = max(0.5 * float(np.linalg.norm(hi - lo)), 0.01)
        distance = margin * radius / math.sin(math.radians(75.0 / 2.0))
        direction = np.array([0.35, -0.45, 0.82])
        offset = distance * direction / np.linalg.norm(direction)
        vis = self._viz.viewer
        # meshcat 0.3 has no command to move the orbit target, which stays at the scene origin:
        # shift the model (everything under /meshcat) so that the box centre sits there, and
        # put the camera at the offset. The camera node lives in meshcat's y-up "rotated"
        # frame (a +90° turn about x): world (x, y, z) is (x, z, −y) there.
        T = np.eye(4)
        T[:3, 3] = -center
        vis["/meshcat"].set_transform(T)
        vis["/Cameras/default"].set_transform(np.eye(4))
        vis["/Cameras/default/rotated/<object>"].set_property(
            "position", [float(offset[0]), float(offset[2]), float(-offset[1])])
        return center + offset, center

    def _shutdown(self) -> None:
        # meshcat 0.3's Visualizer.close() calls a method its window lacks: close the zmq
        # socket and stop the server process (ours, see _start_server) ourselves.
        if self._window is not None:
            self._window.zmq_socket.close(linger=0)
            self._window = None
        if self.server_proc is not None and self.server_proc.poll() is None:
            self.server_proc.terminate()
            try:
                self.server_proc.wait(timeout=5)
            except Exception:  # noqa: BLE001 - escalate whatever made terminate() slow
                self.server_proc.kill()
                self.server_proc.wait(timeout=5)


def _start_server(host: str) -> tuple[subprocess.Popen, str, str]:
    """Start meshcat's server bound to ``host``; return the process, its ZeroMQ and web URLs."""
    proc = subprocess.Popen([sys.executable, "-u", "-m", "exohand.viz._meshcat_server", host],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    urls: dict[str, str] = {}
    while len(urls) < 2:
        line = proc.stdout.readline().decode("utf-8", "replace").strip()
        if not line and proc.poll() is not None:
            raise ModelError(f"the meshcat server exited at start (status {proc.returncode})")
        key, _, value = line.partition("=")
        if key in ("zmq_url", "web_url"):
            urls[key] = value
    proc.stdout.close()  # nothing more is read; the server prints nothing else to stdout
    return proc, urls["zmq_url"], urls["web_url"]


@contextlib.contextmanager
def _sigterm_as_interrupt():
    """Inside the block SIGTERM raises KeyboardInterrupt, so it ends a session like Ctrl-C."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def flexion_sweep(
    model: pin.Model, n_frames: int, *, fraction: float = 0.7
) -> Iterator[np.ndarray]:
    """Configurations that flex every joint from 0 to ``fraction`` of its upper limit and back.

    Ab/ad joints stay at zero so the sweep reads as a grasp.
    """
    upper = np.array(model.upperPositionLimit, dtype=float)
    is_abad = np.array([model.names[i].endswith("_abad") for i in range(1, model.njoints)])
    target = np.where(is_abad, 0.0, fraction * upper)
    for k in range(n_frames):
        s = 0.5 - 0.5 * np.cos(2.0 * np.pi * k / max(n_frames, 1))
        yield s * target


def exo_sweep(model: pin.Model, n_frames: int, *, fraction: float = 0.7) -> Iterator[np.ndarray]:
    """Configurations of an exo model (``<finger>_exo`` or ``hand_exo``) along a flexion sweep.

    Each finger flexes from straight to ``fraction`` of its limits (with a little ab/ad); the
    exo angles, slides and couplers come from the closed forms, so every frame closes every
    loop.
    """
    from ..exo.modules import maestro_module
    from ..hand.hand import Hand

    hand = Hand.default()
    if model.name.startswith("hand_exo"):
        fingers = hand.finger_names
    else:
        fingers = (model.name.removesuffix("_exo"),)
    modules = [maestro_module(hand.finger(f)) for f in fingers]
    names = [model.names[i] for i in range(1, model.njoints)]
    index = {name: model.idx_qs[model.getJointId(name)] for name in names}
    for k in range(n_frames):
        s = 0.5 - 0.5 * np.cos(2.0 * np.pi * k / max(n_frames, 1))
        q = pin.neutral(model)
        for module in modules:
            finger = module.finger
            scale = np.where([n.endswith("_abad") for n in finger.joint_names], 0.3, 1.0)
            qf = s * fraction * finger.upper * scale
            for joint, value in module.held.items():
                qf[finger.joint_names.index(joint)] = value
            for name, value in module.urdf_configuration(module.exo_angles(qf)).items():
                q[index[name]] = value
        yield q


def sweep_frames(model: pin.Model, n_frames: int) -> Iterator[np.ndarray]:
    """The sweep :func:`view` animates: :func:`exo_sweep` for exo models, else a flexion sweep."""
    if model.name.endswith("_exo") or model.name.startswith("hand_exo"):
        return exo_sweep(model, n_frames)
    return flexion_sweep(model, n_frames)


def view(model: str, *, seconds: float | None = None, sweep: bool = True,
         period: float = 4.0, fps: float = 30.0, open_browser: bool = False,
         host: str = "127.0.0.1") -> str:
    """Open ``model`` in meshcat and optionally animate a flexion sweep.

    Parameters
    ----------
    model : str
        Name of a shipped URDF.
    seconds : float, optional
        How long to keep the viewer open [s]; ``None`` runs until Ctrl-C.
    sweep : bool
        Animate a flexion sweep of every joint (otherwise show the neutral pose).
    period : float
        Duration of one sweep [s].
    fps : float
        Frames per second of the animation.
    open_browser : bool
        Open the page in a web browser.
    host : str
        Address the server listens on (default 127.0.0.1).

    Returns
    -------
    str
        The meshcat URL that was served.
    """
    seconds = None if seconds is None else nonnegative(seconds, "seconds", "s")
    period, fps = positive(period, "period", "s"), positive(fps, "fps", "1/s")
    with _sigterm_as_interrupt(), Viewer(model, open_browser=open_browser, host=host) as viewer:
        frames = list(sweep_frames(viewer.model, max(int(period * fps), 1)))
        viewer.frame_camera([pin.neutral(viewer.model), *frames])
        print(f"meshcat: {viewer.url}  (Ctrl-C to quit)", flush=True)
        if sweep:
            _animate(lambda k: viewer.display(frames[k % len(frames)]), seconds, fps)
        else:
            _animate(lambda k: None, seconds, fps)
        return viewer.url


class TaskScene:
    """A task drawn in a :class:`Viewer`: surface, path, and finger + exo at each sample.

    Parameters
    ----------
    viewer : Viewer
        Showing ``<finger>_exo`` (see :func:`view_task`).
    result : exohand.tasks.TaskResult
        A run of a fingertip-path task.
    force_scale : float
        Length of the force arrow per newton [m/N].
    """

    def __init__(self, viewer: Viewer, result, *, force_scale: float = 0.04):
        import meshcat.geometry as g

        from ..exo.modules import FingerExo
        from ..hand.hand import Hand

        task = result.task
        exo = FingerExo.maestro(Hand.default().finger(task.finger))
        qe = np.stack([result.traces[f"{j}_rad"] for j in exo.joint_names], axis=1)
        values = exo.urdf_configuration(qe)
        model = viewer.model
        index = {n: model.idx_qs[model.getJointId(n)] for n in values}
        self.frames = []
        for k in range(qe.shape[0]):
            q = pin.neutral(model)
            for name, v in values.items():
                q[index[name]] = v[k]
            self.frames.append(q)
        self._viewer, self._g, self._scale = viewer, g, force_scale
        self._tips = np.stack([result.traces[f"{a}_sim_m"] for a in "xyz"], axis=1)
        self._forces = np.stack([result.traces[f"f{a}_sim_N"] for a in "xyz"], axis=1)
        scene = viewer.scene
        # The surface: a thin box whose z is the plane normal, centred on the path.
        n, u = task.plane_normal, task.direction
        T = np.eye(4)
        T[:3, :3] = np.column_stack([u, np.cross(n, u), n])
        T[:3, 3] = task.center - 0.001 * n
        scene["task/surface"].set_object(
            g.Box([0.05, 0.05, 0.002]),
            g.MeshLambertMaterial(color=0x2244AA, opacity=0.35, transparent=True))
        scene["task/surface"].set_transform(T)
        pos, _ = task.path()
        scene["task/path"].set_object(g.Line(g.PointsGeometry(pos.T.astype(np.float32)),
                                             g.LineBasicMaterial(color=0xFF3300)))

    def show(self, k: int) -> None:
        """Show sample ``k`` (modulo the number of samples), with its force arrow."""
        import meshcat.transformations as tf

        g, scene = self._g, self._viewer.scene
        i = k % len(self.frames)
        self._viewer.display(self.frames[i])
        seg = np.stack([self._tips[i], self._tips[i] + self._scale * self._forces[i]]).T
        scene["task/force"].set_object(g.Line(g.PointsGeometry(seg.astype(np.float32)),
                                              g.LineBasicMaterial(color=0x00AA00)))
        scene["task/force_tip"].set_object(g.Sphere(0.0015),
                                           g.MeshLambertMaterial(color=0x00AA00))
        scene["task/force_tip"].set_transform(tf.translation_matrix(seg[:, 1]))


def view_task(result, *, seconds: float | None = None, fps: float = 30.0,
              open_browser: bool = False, host: str = "127.0.0.1") -> str:
    """Animate finger and exo along a task's path with its surface, path and force arrow.

    Parameters
    ----------
    result : exohand.tasks.TaskResult
        A run of a fingertip-path task.
    seconds : float, optional
        How long to keep the viewer open [s]; ``None`` runs until Ctrl-C.
    fps : float
        Frames per second.
    open_browser : bool
        Open the page in a web browser.

    Returns
    -------
    str
        The meshcat URL that was served.
    """
    return _play(f"{result.task.finger}_exo", lambda viewer: TaskScene(viewer, result),
                 seconds=seconds, fps=fps, open_browser=open_browser, host=host)


class GraspScene:
    """A planned grasp drawn in a :class:`Viewer` of ``hand`` or ``hand_exo``.

    The hand (and exo, loops closed) at the plan's posture, the object, each contact with its
    linearised friction cone (8 edges, 8 mm) and the force its finger applies to the object
    (``force_scale`` [m/N]), for the plan ``rank`` (0: the best).
    """

    def __init__(self, viewer: Viewer, result, *, rank: int = 0, force_scale: float = 0.02):
        import meshcat.geometry as g
        import meshcat.transformations as tf

        from ..grasp.collisions import urdf_configuration
        from ..grasp.contacts import friction_cone_edges

        plan, task = result.plans[rank], result.task
        self.q = urdf_configuration(viewer.model, result.hand, result.hand.neutral() | plan.q,
                                    result.hand_exo)
        viewer.display(self.q)
        scene = viewer.scene["grasp"]
        obj = task.obj
        kind = type(obj).__name__
        if kind in ("Sphere", "Cylinder", "Box"):
            shape = {"Sphere": lambda: g.Sphere(obj.radius),
                     "Cylinder": lambda: g.Cylinder(obj.length, obj.radius),
                     "Box": lambda: g.Box(list(obj.size))}[kind]()
        else:  # any other object: its triangulated surface
            V, F = obj.surface_mesh()
            shape = g.TriangularMeshGeometry(np.asarray(V, dtype=np.float32),
                                             np.asarray(F, dtype=np.uint32))
        T = np.array(plan.T_hand_object)
        if type(obj).__name__ == "Cylinder":  # meshcat's cylinder runs along its y, ours z
            T = T @ tf.rotation_matrix(math.pi / 2, [1.0, 0.0, 0.0])
        scene["object"].set_object(shape, g.MeshLambertMaterial(color=0x3366CC, opacity=0.4,
                                                                transparent=True))
        scene["object"].set_transform(T)
        R, c = plan.T_hand_object[:3, :3], plan.T_hand_object[:3, 3]
        ev = result.evaluations[rank][task.orientations[0].name] if rank < len(
            result.evaluations) else None
        for i, contact in enumerate(plan.contacts):
            p = c + R @ contact.point
            node = scene[f"contact_{contact.finger}"]
            node["point"].set_object(g.Sphere(0.0015), g.MeshLambertMaterial(color=0xCC2222))
            node["point"].set_transform(tf.translation_matrix(p))
            edges = [R @ e / np.linalg.norm(e) for e in friction_cone_edges(contact)]
            cone = np.concatenate([np.stack([p - 0.008 * e, p]) for e in edges]).T
            node["cone"].set_object(g.LineSegments(g.PointsGeometry(cone.astype(np.float32)),
                                                   g.LineBasicMaterial(color=0xFF8800)))
            if ev is not None:
                f = R @ np.asarray(ev["forces"]["gravity"].forces[i][:3])
                seg = np.stack([p, p + force_scale * f]).T
                node["force"].set_object(g.Line(g.PointsGeometry(seg.astype(np.float32)),
                                                g.LineBasicMaterial(color=0x00AA00)))


def view_grasp(result, *, rank: int = 0, seconds: float | None = None,
               open_browser: bool = False, host: str = "127.0.0.1") -> str:
    """Show a planned grasp in meshcat: hand, exo, object, contacts, cones and forces.

    Parameters
    ----------
    result : exohand.grasp.task.GraspTaskResult
        A run of a grasp task with at least one plan.
    rank : int
        Which plan (0: the best).
    seconds : float, optional
        How long to keep the viewer open [s]; ``None`` runs until Ctrl-C.

    Returns
    -------
    str
        The meshcat URL that was served.
    """
    from ..errors import InvalidInputError

    if not result.plans:
        raise InvalidInputError(f"no grasp to view: {result.plans.why}")
    if isinstance(rank, bool) or not isinstance(rank, int) or not 0 <= rank < len(result.plans):
        raise InvalidInputError(f"rank must be an integer in [0, {len(result.plans) - 1}], "
                                f"got {rank!r}")
    seconds = None if seconds is None else nonnegative(seconds, "seconds", "s")
    model = "hand" if result.hand_exo is None else "hand_exo"
    with _sigterm_as_interrupt(), Viewer(model, open_browser=open_browser, host=host) as viewer:
        scene = GraspScene(viewer, result, rank=rank)
        viewer.frame_camera([scene.q])
        print(f"meshcat: {viewer.url}  (Ctrl-C to quit)", flush=True)
        _animate(lambda k: None, seconds, 10.0)
        return viewer.url


class HandRunScene:
    """A recorded hand-plant run drawn in a :class:`Viewer` of ``hand_exo``, frame by frame.

    The hand and exo at the plant's joint positions, on ``urdf/hand_exo.urdf``'s nominal
    dimensions: a seeded plant's segments are up to 0.9 mm longer or shorter and its exo
    mounts up to 1.5 mm off (on the human hand its straps give too), so the drawn pads can
    sit up to a millimetre from where MuJoCo had them and the drawn exo loops look open by up
    to ~2 mm. The object's geoms at MuJoCo's poses (a capsule drawn as its cylinder: meshcat
    0.3 has none; meshes as their triangles), and each distal segment's contact force on the
    object (MuJoCo's contacts) as an arrow from its pad, ``force_scale`` [m/N] long. A plant
    in mode ``"full"`` only: the as-built one lacks joints of ``hand_exo``'s (refused).

    Parameters
    ----------
    viewer : Viewer
        Showing ``hand_exo``.
    traces : mapping
        The recording (``frames_*`` keys: :func:`exohand.testbed.hand_experiments.stack_frames`),
        with or without a ``<variant>/`` prefix (``prefix``).
    prefix : str
        The keys' prefix, e.g. ``"chain/"``.
    force_scale : float
        Arrow length per newton [m/N].
    """

    COLORS = {"index": 0x00AA00, "middle": 0x0077CC, "thumb": 0xCC6600}

    def __init__(self, viewer: Viewer, traces, *, prefix: str = "", force_scale: float = 0.02):
        with warnings.catch_warnings():  # meshcat 0.3's zmq import (see Viewer.__enter__)
            warnings.simplefilter("ignore", DeprecationWarning)
            import meshcat.geometry as g
            import meshcat.transformations as tf

        from ..errors import InvalidInputError

        def get(key):
            try:
                return np.asarray(traces[prefix + key])
            except KeyError:
                raise InvalidInputError(f"the run has no replay frames ({prefix + key!r} "
                                        "missing): record it with frames=") from None

        names = [str(n) for n in get("frames_joints")]
        Q = get("frames_q")
        model = viewer.model
        missing = [n for n in names if not model.existJointName(n)]
        if (missing or Q.ndim != 2 or Q.shape[1] != len(names) or not len(Q)
                or not np.issubdtype(Q.dtype, np.number)):
            raise InvalidInputError(f"the replay frames do not fit {model.name}: joints "
                                    f"{missing[:3]} unknown, or q of shape {Q.shape}")
        # every joint of the model recorded: a plant without some (mode "built" has no DIP
        # drives, its finger ab/ad held) would be drawn with those links at their zero
        absent = [model.names[j] for j in range(1, model.njoints)
                  if model.names[j] not in set(names)]
        if absent:
            raise InvalidInputError(f"the replay frames leave out {len(absent)} joints of "
                                    f"{model.name} ({', '.join(absent[:3])}, ...): only a plant "
                                    "in mode 'full' is replayed on it")
        index = [model.idx_qs[model.getJointId(n)] for n in names]
        self.frames = []
        for row in Q:
            q = pin.neutral(model)
            q[index] = row
            self.frames.append(q)
        self.times = get("frames_t_s")
        self._objects = get("frames_object_T")
        self._pads, self._forces = get("frames_pads_m"), get("frames_pad_forces_N")
        self._fingers = [str(f) for f in get("frames_fingers")]
        kinds = [str(k) for k in get("frames_object_kind")]
        sizes = get("frames_object_size_m")
        vertices, vcuts = get("frames_object_vertices_m"), get("frames_object_vertex_cuts")
        faces, fcuts = get("frames_object_faces"), get("frames_object_face_cuts")
        k, ng, nf = len(Q), len(kinds), len(self._fingers)
        shapes = {"frames_t_s": (self.times, (k,)), "frames_object_T": (self._objects,
                                                                        (k, ng, 4, 4)),
                  "frames_object_size_m": (sizes, (ng, 3)),
                  "frames_pads_m": (self._pads, (k, nf, 3)),
                  "frames_pad_forces_N": (self._forces, (k, nf, 3)),
                  "frames_object_vertex_cuts": (vcuts, (ng + 1,)),
                  "frames_object_face_cuts": (fcuts, (ng + 1,))}
        for key, (a, shape) in shapes.items():
            if a.shape != shape or not np.issubdtype(a.dtype, np.number) or not np.all(
                    np.isfinite(a)):
                raise InvalidInputError(f"replay frames: {prefix + key} must be finite numbers "
                                        f"of shape {shape}, got {a.dtype} {a.shape}")
        if (np.any(np.diff(vcuts) < 0) or vcuts[-1] > len(vertices) or np.any(np.diff(fcuts) < 0)
                or fcuts[-1] > len(faces) or not set(kinds) <= set(_SHAPES)):
            raise InvalidInputError("replay frames: the object's kinds (one of "
                                    f"{', '.join(_SHAPES)}) or its mesh rows do not fit")
        if not np.all(np.isfinite(Q)):
            raise InvalidInputError(f"replay frames: {prefix}frames_q must be finite")
        # the rate the frames were recorded at [1/s] (what view_hand_run plays them at)
        self.fps = (float((len(self.times) - 1) / (self.times[-1] - self.times[0]))
                    if len(self.times) > 1 and self.times[-1] > self.times[0] else 30.0)
        self._viewer, self._g, self._tf, self._scale = viewer, g, tf, force_scale
        scene = viewer.scene["run"]
        # meshcat's cylinders run along their y, MuJoCo's along z
        turn = tf.rotation_matrix(math.pi / 2, [1.0, 0.0, 0.0])
        self._turn = [turn if k in ("cylinder", "capsule") else np.eye(4) for k in kinds]
        for i, (kind, size) in enumerate(zip(kinds, sizes, strict=True)):
            if kind == "mesh":  # its triangles, recorded once in the geom's frame
                shape = g.TriangularMeshGeometry(
                    np.asarray(vertices[vcuts[i]:vcuts[i + 1]], dtype=np.float32),
                    np.asarray(faces[fcuts[i]:fcuts[i + 1]], dtype=np.uint32))
            else:
                shape = _scene_shape(g, kind, [float(x) for x in size])
            scene[f"object_{i}"].set_object(shape, g.MeshLambertMaterial(
                color=0x3366CC, opacity=0.5, transparent=True))

    def show(self, k: int) -> None:
        """Show frame ``k`` (modulo the number of frames), with the contact-force arrows."""
        g, scene = self._g, self._viewer.scene["run"]
        i = k % len(self.frames)
        self._viewer.display(self.frames[i])
        for j, T in enumerate(self._objects[i]):
            scene[f"object_{j}"].set_transform(T @ self._turn[j])
        for f, p, force in zip(self._fingers, self._pads[i], self._forces[i], strict=True):
            seg = np.stack([p, p + self._scale * force]).T
            scene[f"force_{f}"].set_object(g.Line(g.PointsGeometry(seg.astype(np.float32)),
                                                  g.LineBasicMaterial(
                                                      color=self.COLORS.get(f, 0x00AA00))))


_SHAPES = ("box", "sphere", "ellipsoid", "cylinder", "capsule", "mesh")  # SceneGeom kinds


def _scene_shape(g, kind: str, size: list[float]):
    """The meshcat shape of a MuJoCo primitive's kind and size (half sizes, radii)."""
    r, h = size[0], size[1]
    if kind == "box":
        return g.Box([2.0 * x for x in size])
    if kind == "sphere":
        return g.Sphere(r)
    if kind == "ellipsoid":
        return g.Ellipsoid(size)
    # cylinder, or a capsule drawn as its cylinder (meshcat 0.3 has no capsule: the ends'
    # hemispheres are left out)
    return g.Cylinder(2.0 * h, r)


def view_hand_run(traces, *, prefix: str = "", seconds: float | None = None,
                  fps: float | None = None, open_browser: bool = False,
                  host: str = "127.0.0.1") -> str:
    """Replay a recorded hand-plant run in meshcat: hand, exo, object and contact forces.

    Parameters
    ----------
    traces : mapping
        A run's traces with its replay frames (``exohand run hand_pinch_force`` records them;
        :class:`HandRunScene`).
    prefix : str
        The frames' key prefix (a protocol run's ``"<variant>/"``).
    seconds : float, optional
        How long to keep the viewer open [s]; ``None`` runs until Ctrl-C.
    fps : float, optional
        Frames per second shown (default: the rate they were recorded at, real time).

    Returns
    -------
    str
        The meshcat URL that was served.
    """
    return _play("hand_exo", lambda viewer: HandRunScene(viewer, traces, prefix=prefix),
                 seconds=seconds, fps=fps, open_browser=open_browser, host=host)


def _play(model: str, make_scene, *, seconds, fps, open_browser: bool, host: str) -> str:
    """Serve ``model``, draw ``make_scene(viewer)`` and animate its frames; the URL served.

    ``fps`` None: the scene's own ``fps``.
    """
    seconds = None if seconds is None else nonnegative(seconds, "seconds", "s")
    fps = None if fps is None else positive(fps, "fps", "1/s")
    with _sigterm_as_interrupt(), Viewer(model, open_browser=open_browser, host=host) as viewer:
        scene = make_scene(viewer)
        fps = scene.fps if fps is None else fps
        viewer.frame_camera(scene.frames[:: max(len(scene.frames) // 24, 1)])
        print(f"meshcat: {viewer.url}  (Ctrl-C to quit)", flush=True)
        _animate(scene.show, seconds, fps)
        return viewer.url


def _animate(show, seconds: float | None, fps: float) -> None:
    """Call ``show(k)`` at ``fps`` for ``seconds`` (None: until Ctrl-C)."""
    start, k = time.monotonic(), 0
    try:
        while seconds is None or time.monotonic() - start < seconds:
            show(k)
            k += 1
            time.sleep(1.0 / fps)
    except KeyboardInterrupt:
        return  # Ctrl-C ends the animation, and the caller's viewer shuts down
