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
