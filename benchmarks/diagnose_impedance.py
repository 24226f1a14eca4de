"""Why the testbed finger's impedance stiffness reads 135 %: the tip's swing, by plant change.

Run: python benchmarks/diagnose_impedance.py [--seeds 10]
The fingertip_impedance task's stiffness probe (experiments._stiffness_probe, the commanded K)
on seeds 1..N of the testbed finger, with one plant value changed per row (the human finger's
joint damping; no dry friction; no sheath friction; no backlash; the controllers' nominal rest
angles and pulleys), and on the human finger: measured / commanded stiffness [%] and the tip's
sd where it is read [mm] (fingertip_swing_mm_impedance), mean ± sd over the seeds. Prints a
Markdown table (docs/guides/testbed.md quotes it).
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from exohand.testbed import experiments as ex

ROWS = {
    "testbed finger as sampled": {},
    "joint damping 3e-3 N·m·s/rad (the human finger's)": {"finger_damping": 3e-3},
    "no dry friction in the finger joints": {"finger_friction": 0.0},
    "no sheath friction": {"sheath_mu": 0.0},
    "no backlash": {"backlash_mcp": 0.0, "backlash_pip": 0.0},
    "rest angles and pulleys at the controllers' values": {
        "sea_rest_mcp": math.radians(15.0), "sea_rest_pip": math.radians(25.0),
        "pulley_motor": 13.83e-3, "pulley_mcp": 12.5e-3, "pulley_pip": 11.7e-3},
}


def probe(seed: int, plant: str, values: dict) -> tuple[float, float]:
    """(stiffness % of K, swing mm) of one seed with these plant values."""
    task = next(t for t in ex.testbed_tasks() if t.name == "fingertip_impedance")
    ref = task.reference
    original = ex._mujoco
    ex._mujoco = lambda kind, s, **o: original(kind, s, values={**(o.pop("values", None) or {}),
                                                                **values}, **o)
    try:
        k, traces = ex._stiffness_probe(seed, plant, ref, ref["stiffness"], ref["damping"],
                                        ref["force"], task.duration, task.gravity)
    finally:
        ex._mujoco = original
    x, n = traces["tangent_m"], len(traces["tangent_m"]) // 5
    swing = max(float(np.std(x[i * n:(i + 1) * n][-max(n * 3 // 10, 1):])) for i in range(1, 5))
    return 100.0 * k / ref["stiffness"], 1e3 * swing


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    seeds = range(1, parser.parse_args().seeds + 1)
    print("| plant | stiffness [% of K] | swing [mm] |")
    print("| --- | ---: | ---: |")
    rows = [(name, "mujoco", values) for name, values in ROWS.items()]
    rows.append(("human finger as sampled", "mujoco_human", {}))
    for name, plant, values in rows:
        k, s = np.array([probe(seed, plant, values) for seed in seeds]).T
        print(f"| {name} | {k.mean():.1f} ± {k.std(ddof=1):.1f} | {s.mean():.2f} ± "
              f"{s.std(ddof=1):.2f} |", flush=True)


if __name__ == "__main__":
    main()
