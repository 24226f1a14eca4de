"""Hand-level exo maps (index, middle and thumb modules) per call and batched.

Run: python benchmarks/bench_hand_exo.py [--calls 2000] [--batch 100000]
Prints a Markdown table (paste it into benchmarks/README.md). A hand-level call is three module
calls (time O(fingers)); the batched closed forms are O(N) in time and memory (a few dozen
(N,) temporaries per module), and the ROM scan of a module is one batched inverse + forward.
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np
from _timing import per_call_us  # benchmarks/ is on sys.path when run as a script

import exohand as eh
from exohand.exo import rom


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=2000)
    parser.add_argument("--batch", type=int, default=100_000)
    args = parser.parse_args()

    hand = eh.Hand.default()
    hx = eh.HandExo.maestro(hand)
    built = eh.HandExo.maestro(hand, mode="built")
    qf = {"index": np.radians([5.0, 30.0, 40.0, 20.0]),
          "middle": np.radians([3.0, 35.0, 45.0, 20.0]),
          "thumb": np.radians([20.0, 10.0, 0.0, 30.0, 20.0])}
    qf_built = {"index": np.radians([0.0, 30.0, 40.0, 0.67 * 40.0]),
                "middle": np.radians([0.0, 35.0, 45.0, 0.67 * 45.0]), "thumb": qf["thumb"]}
    forces = {n: np.array([0.2, 0.8, -0.1]) for n in qf}
    qe = hx.exo_angles(qf)
    cmd = hx.forces_to_motors(qf, forces)
    motors = {n: c.motor for n, c in cmd.items()}
    tau_exo = {n: c.tau_exo for n, c in cmd.items()}
    rows = [
        ("exo_angles(qf)  (3 modules)", per_call_us(lambda: hx.exo_angles(qf), args.calls)),
        ("finger_angles(qe)", per_call_us(lambda: hx.finger_angles(qe), args.calls)),
        ("jacobian(qe)  (13 × 12 block)", per_call_us(lambda: hx.jacobian(qe), args.calls)),
        ("exo_torques(qe, tau_f)", per_call_us(
            lambda: hx.exo_torques(qe, {n: c.tau_finger for n, c in cmd.items()}), args.calls)),
        ("forces_to_motors(qf, f)  (full chain down)", per_call_us(
            lambda: hx.forces_to_motors(qf, forces), args.calls)),
        ("motors_to_forces(qe, motors)  (full chain up)", per_call_us(
            lambda: hx.motors_to_forces(qe, motors), args.calls)),
        ("exo_torques_to_forces(qe, tau_exo)", per_call_us(
            lambda: hx.exo_torques_to_forces(qe, tau_exo), args.calls)),
        ("as built: forces_to_motors(qf, f)", per_call_us(
            lambda: built.forces_to_motors(qf_built, forces), args.calls)),
    ]
    print(f"default right hand, {platform.machine()}, Python {platform.python_version()}, "
          f"numpy {np.__version__}\n")
    print("| call (hand level) | median per call [µs] |\n| --- | ---: |")
    for name, us in rows:
        print(f"| `{name}` | {us:.1f} |")

    rng = np.random.default_rng(0)
    print(f"\n| batched, N = {args.batch:,} per module | inverse [ms] | forward [ms] | "
          "configurations/s | max round-trip error [rad] |\n| --- | ---: | ---: | ---: | ---: |")
    for name, module in hx.modules.items():
        finger = hand.finger(name)
        grid = rom.default_grid(module)
        covered = rom.rom_coverage(module, grid).covered
        # Random postures inside the covered ROM: jitter covered grid points by a tenth of a step.
        base = grid[covered][rng.integers(0, covered.sum(), args.batch)]
        q = base + rng.uniform(-0.01, 0.01, size=base.shape) * (finger.upper - finger.lower)
        for joint, value in module.held.items():
            q[:, finger.joint_names.index(joint)] = value
        q = np.clip(q, finger.lower, finger.upper)
        q = q[module.scan(q).failed == ""]
        t0 = time.perf_counter()
        e = module.exo_angles(q)
        t_inv = time.perf_counter() - t0
        t0 = time.perf_counter()
        back = module.finger_angles(e)
        t_fwd = time.perf_counter() - t0
        err = float(np.max(np.abs(back - q)))
        rate = q.shape[0] / max(t_inv, t_fwd)
        print(f"| {name} ({q.shape[0]:,}) | {1e3 * t_inv:.1f} | {1e3 * t_fwd:.1f} | "
              f"{rate:.2e} | {err:.1e} |")
    t0 = time.perf_counter()
    for module in hx.modules.values():
        rom.rom_coverage(module)
    print(f"\nROM coverage of all three modules on their default grids (31 056 postures): "
          f"{1e3 * (time.perf_counter() - t0):.0f} ms")


if __name__ == "__main__":
    main()
