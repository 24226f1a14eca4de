"""What limits the force loop without the force sensor: the SEA springs' dead band, measured.

Run: python benchmarks/diagnose_force.py [--seeds 10]
For each plant seed it reads the plant's own SEA tendons (``Plant.tendon_lengths``: length and
dead band; the spring torque is 2k·r_j × the length past the band, with the plant's k and r_j —
the truth, used here for diagnosis only, never by a controller) in two runs:

* the fingertip_force task with the interaction model and no force sensor (``force_rmse_n``):
  the share of scored steps each spring sits inside its dead band (carries no torque) while
  the controller asks it for more than 2 mN·m;
* a free-space sweep of the finger over MCP 5–55°, PIP 5–65° (model-based control): the range
  of each spring's torque. A dead-band edge the spring never reaches off contact cannot be
  identified off contact.

Prints a Markdown table.
"""

from __future__ import annotations

import argparse

import numpy as np

from exohand import tasks
from exohand.control.controllers import FingertipForce, ModelBased
from exohand.testbed import experiments as ex
from exohand.testbed.plant import Plant


def spring_torques(plant: Plant) -> np.ndarray:
    """The plant's SEA spring torques now (MCP, PIP) [N·m] (diagnosis only)."""
    v, t = plant.values, plant.tendon_lengths()
    out = []
    for loop in ("mcp", "pip"):
        lo, hi = t[f"sea_{loop}_deadband"]
        length = t[f"sea_{loop}"]
        past = length - hi if length > hi else (length - lo if length < lo else 0.0)
        out.append(2.0 * v[f"spring_{loop}"] * v[f"pulley_{loop}"] * past)
    return np.array(out)


class _Probe:
    def __init__(self, ctrl, plant):
        self.ctrl, self.plant, self.rows = ctrl, plant, []

    def step(self, target, velocity, meas):
        self.rows.append((*spring_torques(self.plant), *getattr(self.ctrl, "tau_d", (0, 0))))
        return self.ctrl.step(target, velocity, meas)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    args = parser.parse_args()
    task = tasks.load("fingertip_force")
    print("| seed | in band, asked > 2 mN·m: MCP | PIP | free space τ_MCP [N·m] | "
          "τ_PIP [N·m] |")
    print("| --- | ---: | ---: | --- | --- |")
    for seed in range(1, args.seeds + 1):
        plant = ex._plant("mujoco", seed, finger=np.asarray(task.reference["contact"]),
                          force_sensor=True)
        probe = _Probe(FingertipForce(ex._nominal(), ex.DT), plant)
        ex._simulate(plant, probe, ex._sines(task.reference), task.duration)
        r = np.array(probe.rows)[ex._scored(len(probe.rows))]
        asked = np.abs(r[:, 2:]) > 2e-3
        idle = (r[:, :2] == 0.0) & asked
        share = 100.0 * idle.sum(axis=0) / np.maximum(asked.sum(axis=0), 1)
        sweep = ex._sines({"offset": np.radians([30.0, 35.0]),
                           "amplitude": np.radians([25.0, 30.0]),
                           "frequency": np.array([0.11, 0.17]), "phase": np.array([0.0, 1.0])})
        free = Plant(seed=seed, finger=sweep(0.0))
        probe = _Probe(ModelBased(ex._nominal(), ex.DT), free)
        ex._simulate(free, probe, sweep, 10.0)
        f = np.array(probe.rows)[500:, :2]
        print(f"| {seed} | {share[0]:.0f} % | {share[1]:.0f} % | "
              f"{f[:, 0].min():+.4f} … {f[:, 0].max():+.4f} | "
              f"{f[:, 1].min():+.4f} … {f[:, 1].max():+.4f} |")


if __name__ == "__main__":
    main()
