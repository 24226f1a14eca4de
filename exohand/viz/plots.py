"""Matplotlib figures of task results (optional: matplotlib is the ``plot`` extra).

Figures follow the seed's Figs. 4–8: desired quantities solid, simulated (forward models) dotted.
Degrees and millimetres appear only here, in axis labels that say so.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import ExohandError

__all__ = ["task_figures"]


def _pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg")  # files only: no display needed
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover - matplotlib is in the dev and plot extras
        raise ExohandError("figures need matplotlib: pip install 'exohand[plot]'") from exc
    return plt


def task_figures(result, out_dir: str | Path) -> list[Path]:
    """Write the seed's Figs. 4–8 for a fingertip-path task result; return the files."""
    plt = _pyplot()
    out = Path(out_dir)
    tr, t = result.traces, result.traces["t_s"]
    joints, exo_joints = result.joint_names, result.exo_joint_names
    files = []

    fig = plt.figure(figsize=(11, 4.2), dpi=110)
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    des = np.stack([tr[f"{a}_des_m"] for a in "xyz"], axis=1) * 1e3
    sim = np.stack([tr[f"{a}_sim_m"] for a in "xyz"], axis=1) * 1e3
    ax3.plot(*des.T, "-", lw=2, label="desired")
    ax3.plot(*sim[::4].T, ":", marker=".", label="simulated (forward models)")
    ax3.set_xlabel("x [mm]")
    ax3.set_ylabel("y [mm]")
    ax3.set_zlabel("z [mm]")
    ax3.legend(loc="upper left", fontsize=8)
    ax = fig.add_subplot(1, 2, 2)
    for i, a in enumerate("xyz"):
        line, = ax.plot(t, des[:, i], "-", label=f"{a} desired")
        ax.plot(t, sim[:, i], ":", lw=3, color=line.get_color(), label=f"{a} simulated")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("fingertip position in index_base [mm]")
    ax.legend(fontsize=7, ncol=3)
    fig.suptitle(f"{result.task.name}: fingertip path (seed Fig. 4)")
    files.append(_save(fig, out / "fig4_fingertip.png"))

    files.append(_time_plot(
        plt, t, [(f"{j} IK", np.degrees(tr[f"{j}_ik_rad"]), f"{j} forward",
                  np.degrees(tr[f"{j}_sim_rad"])) for j in joints],
        "finger joint angle [deg]", f"{result.task.name}: finger angles, IK vs forward "
        "simulation (seed Fig. 5)", out / "fig5_finger_angles.png"))
    files.append(_time_plot(
        plt, t, [(j, np.degrees(tr[f"{j}_rad"]), None, None) for j in exo_joints],
        "exo joint angle [deg]", f"{result.task.name}: exo angles from inverse kinematics "
        "(seed Fig. 6)", out / "fig6_exo_angles.png"))
    files.append(_time_plot(
        plt, t, [(f"{j} desired", 1e3 * tr[f"tau_{j}_des_Nm"], f"{j} simulated",
                  1e3 * tr[f"tau_{j}_sim_Nm"]) for j in joints],
        "finger joint torque [N·mm]", f"{result.task.name}: finger torques (seed Fig. 7)",
        out / "fig7_finger_torques.png"))
    files.append(_time_plot(
        plt, t, [(j, 1e3 * tr[f"tau_{j}_Nm"], None, None) for j in exo_joints],
        "exo joint torque [N·mm]", f"{result.task.name}: exo torques (seed Fig. 8)",
        out / "fig8_exo_torques.png"))
    return files


def _time_plot(plt, t, series, ylabel, title, path) -> Path:
    fig, ax = plt.subplots(figsize=(8, 4.2), dpi=110)
    for label, y, label2, y2 in series:
        line, = ax.plot(t, y, "-", label=label)
        if y2 is not None:
            ax.plot(t, y2, ":", lw=3, color=line.get_color(), label=label2)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=7, ncol=2)
    ax.grid(alpha=0.3)
    return _save(fig, path)


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path


def testbed_figures(job_results, out_dir: Path) -> list[Path]:
    """Figures after the seed's Figs. 13–15, 17 and 2b from :func:`exohand.reproduce` jobs.

    Every variant is drawn as its mean over the plant seeds with a band from the lowest to the
    highest seed (paths: every seed); the desired signal in black.
    """
    plt = _pyplot()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    by: dict[str, dict[str, list]] = {}
    for r in job_results:
        by.setdefault(r.task, {}).setdefault(r.variant, []).append(r.traces)
    files = []
    labels = {"fb": "FB (Eq. 11)", "fb_bl": "FB + backlash inverse (Eq. 12)",
              "linear": "linear map + finger FB (Eq. 13)", "mbc": "model-based, nominal",
              "mbc_nominal": "model-based, nominal", "mbc_calibrated": "model-based, calibrated",
              "mbc_calibrated_ff": "calibrated + velocity feed-forward",
              "model": "with interaction model", "no_model": "without",
              "feedback": "with model + force-sensor loop",
              "feedback_no_model": "force-sensor loop, no model",
              "chain": "force chain (interaction model)", "no_interaction": "no interaction model",
              "chain_sensor": "chain + load-cell loop",
              "no_interaction_sensor": "no interaction model + load-cell loop",
              "chain_calibrated": "chain, drives calibrated"}
    for task, key, joints, title, name in (
            ("exo_joint_tracking", "exo_rad", ("exo MCP", "exo PIP"),
             "exo joint tracking (seed Fig. 13)", "fig13_exo_tracking.png"),
            ("finger_angle_tracking", "finger_rad", ("finger MCP", "finger PIP"),
             "finger angle tracking (seed Fig. 14)", "fig14_finger_tracking.png"),
            ("fingertip_force", "force_N", ("FX [N]", "FY [N]"),
             "fingertip force tracking (seed Fig. 17)", "fig17_force.png"),
            ("hand_pinch_force", "force_N", ("thumb plate [N]", "index plate [N]"),
             "thumb–index pinch through the exo (hand plant)", "fig_hand_pinch.png")):
        if task not in by:
            continue
        scale = 1.0 if key == "force_N" else 180.0 / np.pi
        fig, axes = plt.subplots(2, 1, figsize=(8, 5), dpi=110, sharex=True)
        first = next(iter(by[task].values()))[0]
        for i, ax in enumerate(axes):
            desired = first["desired_N" if key == "force_N" else "desired_rad"][:, i]
            ax.plot(first["t_s"], scale * desired, "k-", lw=2, label="desired")
            for variant, runs in by[task].items():
                y = scale * np.stack([tr[key][:, i] for tr in runs])
                line, = ax.plot(first["t_s"], y.mean(axis=0), lw=0.8,
                                label=f"{labels.get(variant, variant)} (n={len(runs)})")
                ax.fill_between(first["t_s"], y.min(axis=0), y.max(axis=0), alpha=0.2,
                                color=line.get_color(), lw=0)
            ax.set_ylabel(joints[i] if key == "force_N" else f"{joints[i]} [deg]")
            ax.grid(alpha=0.3)
        axes[0].legend(fontsize=7)
        axes[1].set_xlabel("time [s]")
        fig.suptitle(title + ": mean over seeds, band min–max")
        files.append(_save(fig, out_dir / name))
    if "fb" in by.get("exo_joint_tracking", {}):
        fig, ax = plt.subplots(figsize=(5, 4.2), dpi=110)
        for tr in by["exo_joint_tracking"]["fb"]:
            ax.plot(np.degrees(tr["true_motor_rad"][:, 1]), np.degrees(tr["true_exo_rad"][:, 1]),
                    lw=0.6, alpha=0.7)
        ax.set_xlabel("motor angle [deg]")
        ax.set_ylabel("exo PIP joint angle [deg]")
        ax.set_title("Bowden-cable backlash, FB runs, every seed (seed Fig. 2b)", fontsize=9)
        ax.grid(alpha=0.3)
        files.append(_save(fig, out_dir / "fig2b_backlash.png"))
    runs = by.get("fingertip_impedance", {}).get("impedance", [])
    if runs:
        fig, ax = plt.subplots(figsize=(7, 4), dpi=110)
        k = float(runs[0]["stiffness_N_per_m"][0])
        for j, tr in enumerate(runs):
            ax.plot(tr["t_s"], 1e3 * tr["tangent_m"], lw=0.6, alpha=0.7, color="C0",
                    label=f"pen tip, every seed (n={len(runs)})" if j == 0 else None)
        tr = runs[0]
        ax.plot(tr["t_s"], 1e3 * tr["force_N"] / k, "k--", lw=1.5,
                label=f"F / K, commanded K = {k:g} N/m")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("travel along the MCP's tangent [mm]")
        ax.set_title("fingertip impedance: known ±F at the pen tip (motion capture)", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        files.append(_save(fig, out_dir / "fig_impedance.png"))
    surface = by.get("fingertip_surface", {})
    if surface:
        order = [v for v in ("impedance", "impedance_holding", "impedance_feedback",
                             "impedance_holding_feedback",
                             "impedance_calibrated_holding_feedback") if v in surface]
        order += sorted(v for v in surface if v not in order)
        fig, axes = plt.subplots(2, len(order), figsize=(3.2 * len(order), 5.5), dpi=110,
                                 sharex=True, sharey="row", squeeze=False)
        for c, variant in enumerate(order):
            runs = surface[variant]
            for tr in runs:
                axes[0, c].plot(tr["t_s"], tr["normal_force_N"], lw=0.5, alpha=0.6, color="C0")
                axes[1, c].plot(tr["t_s"], 1e3 * (tr["along_m"] - tr["desired_along_m"][0]),
                                lw=0.5, alpha=0.6, color="C0")
            tr = runs[0]
            axes[0, c].axhline(float(tr["target_force_N"][0]), color="k", ls="--", lw=1.0)
            axes[1, c].plot(tr["t_s"], 1e3 * (tr["desired_along_m"] - tr["desired_along_m"][0]),
                            "k--", lw=1.0)
            axes[0, c].set_title(f"{variant.replace('impedance_', '+ ')} (n={len(runs)})",
                                 fontsize=7)
            axes[1, c].set_xlabel("time [s]")
            for ax in axes[:, c]:
                ax.grid(alpha=0.3)
        # The touch's impact peaks (tens of N for a few ms) would hide the hold: clipped.
        axes[0, 0].set_ylim(-0.1, 1.6)
        axes[0, 0].set_ylabel("normal force on the plate [N]\n(dashed: the task's 0.5 N; "
                              "impact peaks clipped)")
        axes[1, 0].set_ylabel("pen tip along the slide [mm]\n(dashed: the target)")
        fig.suptitle("touch, hold 0.5 N, slide 15 mm: fingertip impedance, every seed "
                     "(force sensor, motion capture)", fontsize=9)
        files.append(_save(fig, out_dir / "fig_surface.png"))
    paths = [n for n in ("fingertip_line", "fingertip_circle") if n in by]
    if paths:
        fig, axes = plt.subplots(1, len(paths), figsize=(5 * len(paths), 4.5), dpi=110)
        for ax, task in zip(np.atleast_1d(axes), paths, strict=True):
            first = next(iter(by[task].values()))[0]
            ax.plot(1e3 * first["desired_m"][:, 0], 1e3 * first["desired_m"][:, 1], "k-", lw=2,
                    label="desired")
            for variant, runs in by[task].items():
                color = None
                for j, tr in enumerate(runs):
                    line, = ax.plot(1e3 * tr["tip_m"][:, 0], 1e3 * tr["tip_m"][:, 1], lw=0.5,
                                    alpha=0.5, color=color,
                                    label=(f"{labels.get(variant, variant)} (n={len(runs)})"
                                           if j == 0 else None))
                    color = line.get_color()
            ax.set_aspect("equal")
            ax.set_xlabel("x [mm]")
            ax.set_ylabel("y [mm]")
            ax.set_title(f"{task} (motion capture, every seed)", fontsize=10)
            ax.legend(fontsize=7)
        fig.suptitle("fingertip position tracking (seed Fig. 15)")
        files.append(_save(fig, out_dir / "fig15_fingertip.png"))
    return files


def _hand_skeleton(hand, q: dict) -> list[np.ndarray]:
    """Line segments (2, 3) [m] of the hand's kinematic tree at ``q``, in the hand frame.

    Read from the hand's own URDF (the one the planner's collision checks use), so the drawing
    is the model's, not a second description of it; each distal segment ends at the fingertip.
    A hand without a URDF (:meth:`Hand.from_model`) is drawn as its fingertips only.
    """
    import pinocchio as pin

    if hand.urdf_text is None:
        tips = hand.fingertips_in_hand(q)
        return [np.stack([p, p]) for p in tips.values()]
    model = pin.buildModelFromXML(hand.urdf_text)
    data = model.createData()
    qv = pin.neutral(model)
    for f, qf in q.items():
        for name, v in zip(hand.finger(f).joint_names, qf, strict=True):
            qv[model.idx_qs[model.getJointId(name)]] = v
    pin.framesForwardKinematics(model, data, qv)
    segments = [np.stack([data.oMi[model.parents[j]].translation, data.oMi[j].translation])
                for j in range(2, model.njoints)]
    for f in q:
        tip = data.oMf[model.getFrameId(hand.finger(f).tip_frame)].translation
        last = model.getJointId(hand.finger(f).joint_names[-1])
        segments.append(np.stack([data.oMi[last].translation, tip]))
    return segments


def _object_wire(obj, T) -> list[np.ndarray]:
    """Polylines (n, 3) [m] outlining an object at pose ``T``, in the hand frame."""
    t = np.linspace(0.0, 2.0 * np.pi, 49)
    R, c = np.asarray(T)[:3, :3], np.asarray(T)[:3, 3]
    lines = []
    kind = type(obj).__name__
    if kind == "Sphere":
        r = obj.radius
        for lat in np.linspace(-60, 60, 5):
            z, rho = r * np.sin(np.radians(lat)), r * np.cos(np.radians(lat))
            lines.append(np.stack([rho * np.cos(t), rho * np.sin(t), np.full_like(t, z)], 1))
        for lon in np.linspace(0, 180, 4, endpoint=False):
            a = np.radians(lon)
            lines.append(np.stack([r * np.cos(t) * np.cos(a), r * np.cos(t) * np.sin(a),
                                   r * np.sin(t)], 1))
    elif kind == "Cylinder":
        r, h = obj.radius, 0.5 * obj.length
        for z in (-h, 0.0, h):
            lines.append(np.stack([r * np.cos(t), r * np.sin(t), np.full_like(t, z)], 1))
        for a in np.linspace(0, 2 * np.pi, 8, endpoint=False):
            lines.append(np.array([[r * np.cos(a), r * np.sin(a), -h],
                                   [r * np.cos(a), r * np.sin(a), h]]))
    elif kind == "Box":
        half = 0.5 * np.asarray(obj.size)
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        for i in range(8):
            for j in range(i + 1, 8):
                if np.sum(corners[i] != corners[j]) == 1:
                    lines.append(np.stack([corners[i], corners[j]]) * half)
    else:  # any other shape: its surface's sections by a few planes of constant z
        V, F = obj.surface_mesh()
        z = V[:, 2]
        for level in np.linspace(z.min(), z.max(), 7)[1:-1]:
            pts = []
            for tri in V[F]:
                s = tri[:, 2] - level
                for a, b in ((0, 1), (1, 2), (2, 0)):
                    if s[a] * s[b] < 0.0:
                        pts.append(tri[a] + (tri[b] - tri[a]) * s[a] / (s[a] - s[b]))
            if pts:
                pts = np.array(pts)
                centre = pts.mean(axis=0)
                order = np.argsort(np.arctan2(pts[:, 1] - centre[1], pts[:, 0] - centre[0]))
                lines.append(pts[order])
    return [c + line @ R.T for line in lines]


def grasp_figures(result, out_dir: str | Path, *, force_scale: float = 0.02) -> list[Path]:
    """The best grasp (hand, object, contacts, friction cones, forces) and its actuator torques.

    ``best_grasp.png``: the hand's links at the planned posture, the object, each contact with
    its linearised friction cone (8 edges, drawn 8 mm long) and the force each finger applies
    to the object in the first orientation (``force_scale`` [m/N]), with gravity's direction.
    ``actuator_torques.png`` (with an exo): each exo joint's torque in every orientation
    against the torque range its SEA drive delivers there (motor at its limits).
    """
    from ..grasp.contacts import friction_cone_edges

    plt = _pyplot()
    out = Path(out_dir)
    plan, task = result.best, result.task
    first = task.orientations[0].name
    evaluation = result.evaluations[0][first] if result.evaluations else None
    R, c = plan.T_hand_object[:3, :3], plan.T_hand_object[:3, 3]
    files = []

    fig = plt.figure(figsize=(7.5, 6.5), dpi=110)
    ax = fig.add_subplot(projection="3d")
    for seg in _hand_skeleton(result.hand, result.hand.neutral() | plan.q):
        ax.plot(*(1e3 * seg.T), color="0.35", lw=2.5)
    for line in _object_wire(task.obj, plan.T_hand_object):
        ax.plot(*(1e3 * line.T), color="tab:blue", lw=0.6, alpha=0.6)
    for i, contact in enumerate(plan.contacts):
        p = c + R @ contact.point
        ax.scatter(*(1e3 * p), color="tab:red", s=25)
        ax.text(*(1e3 * p), f" {contact.finger}", fontsize=8)
        for edge in friction_cone_edges(contact):
            e = R @ edge / np.linalg.norm(edge)
            ax.plot(*(1e3 * np.stack([p - 0.008 * e, p]).T), color="tab:orange", lw=0.6)
        if evaluation is not None:
            f = R @ np.asarray(evaluation["forces"]["gravity"].forces[i][:3])
            ax.quiver(*(1e3 * p), *(1e3 * force_scale * f), color="tab:green", lw=1.5)
    g = np.asarray(task.orientations[0].gravity) / np.linalg.norm(task.orientations[0].gravity)
    ax.quiver(*(1e3 * c), *(15.0 * g), color="k", lw=1.0)
    ax.text(*(1e3 * c + 15.0 * g), " g", fontsize=8)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")
    ax.set_aspect("equal")
    mass = f"{1e3 * task.mass:g} g"
    ax.set_title(f"{task.name}: best of {len(result.plans)} plans, ε_L1 = "
                 f"{plan.quality['epsilon_l1']:.3f}\nforces [green, {1e3 * force_scale:g} mm/N] "
                 f"holding {mass} {first}", fontsize=9)
    files.append(_save(fig, out / "best_grasp.png"))

    if result.hand_exo is not None and result.evaluations:
        hx = result.hand_exo
        labels, lows, highs, values = [], [], [], {o.name: [] for o in task.orientations}
        for f in plan.q:
            if f not in hx.modules or f not in task.fingers:
                continue
            module = hx.modules[f]
            qe = module.exo_angles(plan.q[f])
            for j, (name, drive) in enumerate(zip(module.joint_names, hx.drives[f],
                                                  strict=True)):
                lo, hi = drive.torque_range(float(qe[j]))
                labels.append(name.replace("_exo_", " "))
                lows.append(lo)
                highs.append(hi)
                for o in task.orientations:
                    values[o.name].append(float(result.evaluations[0][o.name]["forces"]
                                                ["gravity"].tau_exo[f][j]))
        fig, ax = plt.subplots(figsize=(max(6.0, 0.6 * len(labels)), 4.0), dpi=110)
        x = np.arange(len(labels))
        ax.bar(x, np.subtract(highs, lows), bottom=lows, width=0.7, color="0.9",
               edgecolor="0.6", label="SEA torque range")
        width = 0.6 / max(len(values), 1)
        for k, (name, v) in enumerate(values.items()):
            ax.scatter(x - 0.3 + width * (k + 0.5), v, marker="_", s=250, lw=2.5,
                       label=f"{name}: {mass}")
        ax.axhline(0.0, color="0.5", lw=0.5)
        ax.set_xticks(x, labels, rotation=45, ha="right", fontsize=8)
        ax.set_ylabel("exo joint torque [N·m]")
        ax.set_title(f"{task.name}: actuator torques of the best grasp", fontsize=9)
        ax.legend(fontsize=7)
        files.append(_save(fig, out / "actuator_torques.png"))
    return files
