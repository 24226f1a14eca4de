"""Matplotlib figures of task results (optional: matplotlib is the ``plot`` extra).

Figures follow the seed's Figs. 4–8: desired quantities solid, simulated (forward models) dotted.
Degrees and millimetres appear only here, in axis labels that say so.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import ExohandError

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


def testbed_figures(runs, out_dir: Path) -> list[Path]:
    """Figures after the seed's Figs. 13, 14, 15, 17 and 2b from :func:`exohand.reproduce` runs."""
    plt = _pyplot()
    files = []
    by = {r.task.name: r for r in runs}
    if "exo_joint_tracking" in by:
        tr = by["exo_joint_tracking"].traces
        files.append(_joint_plot(plt, tr, ("exo_fb_rad", "FB (Eq. 11)"),
                                 ("exo_fb_bl_rad", "FB + backlash inverse (Eq. 12)"),
                                 ("exo MCP", "exo PIP"), "exo joint tracking (seed Fig. 13)",
                                 out_dir / "fig13_exo_tracking.png"))
        fig, ax = plt.subplots(figsize=(5, 4.2), dpi=110)
        ax.plot(np.degrees(tr["motor_fb_rad"][:, 1]), np.degrees(tr["true_exo_fb_rad"][:, 1]),
                lw=0.8)
        ax.set_xlabel("motor angle [deg]")
        ax.set_ylabel("exo PIP joint angle [deg]")
        ax.set_title("Bowden-cable backlash, FB run (seed Fig. 2b)", fontsize=10)
        ax.grid(alpha=0.3)
        files.append(_save(fig, out_dir / "fig2b_backlash.png"))
    if "finger_angle_tracking" in by:
        files.append(_joint_plot(plt, by["finger_angle_tracking"].traces,
                                 ("finger_linear_rad", "linear map + finger FB (Eq. 13)"),
                                 ("finger_mbc_rad", "model-based (Fig. 11)"),
                                 ("finger MCP", "finger PIP"),
                                 "finger angle tracking (seed Fig. 14)",
                                 out_dir / "fig14_finger_tracking.png"))
    paths = [by[n] for n in ("fingertip_line", "fingertip_circle") if n in by]
    if paths:
        fig, axes = plt.subplots(1, len(paths), figsize=(5 * len(paths), 4.5), dpi=110)
        for ax, run in zip(np.atleast_1d(axes), paths, strict=True):
            tr = run.traces
            ax.plot(1e3 * tr["desired_m"][:, 0], 1e3 * tr["desired_m"][:, 1], "k-", lw=2,
                    label="desired")
            ax.plot(1e3 * tr["tip_m"][:, 0], 1e3 * tr["tip_m"][:, 1], lw=0.8,
                    label="model-based (mocap)")
            ax.plot(1e3 * tr["tip_linear_m"][:, 0], 1e3 * tr["tip_linear_m"][:, 1], lw=0.8,
                    alpha=0.6, label="linear map")
            ax.set_aspect("equal")
            ax.set_xlabel("x [mm]")
            ax.set_ylabel("y [mm]")
            ax.set_title(run.task.name, fontsize=10)
            ax.legend(fontsize=7)
        fig.suptitle("fingertip position tracking (seed Fig. 15)")
        files.append(_save(fig, out_dir / "fig15_fingertip.png"))
    if "fingertip_force" in by:
        tr = by["fingertip_force"].traces
        fig, axes = plt.subplots(2, 1, figsize=(8, 5), dpi=110, sharex=True)
        for i, (ax, axis) in enumerate(zip(axes, "XY", strict=True)):
            ax.plot(tr["t_s"], tr["desired_N"][:, i], "k-", lw=2, label="desired")
            ax.plot(tr["t_s"], tr["force_N"][:, i], lw=0.8, label="with interaction model")
            ax.plot(tr["t_s"], tr["force_no_interaction_model_N"][:, i], lw=0.8, alpha=0.6,
                    label="without")
            ax.set_ylabel(f"F{axis} [N]")
            ax.grid(alpha=0.3)
        axes[0].legend(fontsize=7)
        axes[1].set_xlabel("time [s]")
        fig.suptitle("fingertip force tracking (seed Fig. 17)")
        files.append(_save(fig, out_dir / "fig17_force.png"))
    return files


def _joint_plot(plt, tr, first, second, joints, title, path) -> Path:
    fig, axes = plt.subplots(2, 1, figsize=(8, 5), dpi=110, sharex=True)
    for i, ax in enumerate(axes):
        ax.plot(tr["t_s"], np.degrees(tr["desired_rad"][:, i]), "k-", lw=2, label="desired")
        ax.plot(tr["t_s"], np.degrees(tr[first[0]][:, i]), lw=0.8, label=first[1])
        ax.plot(tr["t_s"], np.degrees(tr[second[0]][:, i]), lw=0.8, label=second[1])
        ax.set_ylabel(f"{joints[i]} [deg]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    axes[1].set_xlabel("time [s]")
    fig.suptitle(title)
    return _save(fig, path)
