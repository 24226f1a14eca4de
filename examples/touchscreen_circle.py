"""Drawing a circle on a touchscreen (seed §III): fingertip targets down to exo torques and back.

Run: python examples/touchscreen_circle.py
"""

import numpy as np

from exohand import tasks


def main() -> None:
    task = tasks.load("touchscreen_circle")
    result = tasks.run(task.with_samples(60))
    m = result.metrics
    print(f"{task.name}: {task.description}")
    print(f"forward models vs desired: fingertip {m['max_position_error_m']:.1e} m, "
          f"force {m['max_force_error_N']:.1e} N")
    tau = np.stack([result.traces[f"tau_{j}_Nm"] for j in result.exo_joint_names], axis=1)
    for name, lo, hi in zip(result.exo_joint_names, tau.min(0), tau.max(0), strict=True):
        print(f"  {name}: {1e3 * lo:+.1f} … {1e3 * hi:+.1f} N·mm")


if __name__ == "__main__":
    main()
