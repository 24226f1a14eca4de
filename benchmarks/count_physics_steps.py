"""How many MuJoCo steps `exohand reproduce` makes, and what they cost: the physics floor.

Run: python benchmarks/count_physics_steps.py [--quick]
Runs one seed's testbed block in this process (every job, its calibration and holding map;
with --quick the smoke run's caps, which run seeds 1-2) with `Plant._advance` wrapped to count
and time the physics steps inside the runs (the `mj_step` calls with their finiteness check).
Prints the steps, their time, and the floor that physics alone sets for the whole run (both
finger blocks, on two cores).
"""

from __future__ import annotations

import argparse
import concurrent.futures
import time

from exohand.testbed import experiments as ex
from exohand.testbed import plant as pl


class _Serial(concurrent.futures.Executor):
    def submit(self, fn, /, *args, **kwargs):
        future: concurrent.futures.Future = concurrent.futures.Future()
        future.set_result(fn(*args, **kwargs))
        return future


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    quick = parser.parse_args().quick
    count, spent = [0], [0.0]
    advance = pl.Plant._advance

    def counted(self):
        count[0] += self.substeps
        t0 = time.perf_counter()
        try:
            return advance(self)
        finally:
            spent[0] += time.perf_counter() - t0

    pl.Plant._advance = counted
    start = time.process_time()
    ex.reproduce(seeds=[1], quick=quick, executor=_Serial())
    cpu = time.process_time() - start
    pl.Plant._advance = advance
    per_step = spent[0] / count[0]
    seed_blocks = (len(ex.QUICK_SEEDS) if quick else len(ex.DEFAULT_SEEDS)) * 2
    runs = len(ex.QUICK_SEEDS) if quick else 1  # (--quick always runs its two seeds)
    steps = count[0] / runs
    print(f"{'--quick' if quick else 'full'}: {steps:,.0f} MuJoCo steps a seed's testbed block "
          f"({cpu / runs:.1f} CPU-s a seed in all), {per_step * 1e6:.1f} µs each in the runs: "
          f"physics {steps * per_step:.1f} CPU-s a seed-block; the whole run "
          f"({seed_blocks} seed-blocks) {seed_blocks * steps * per_step:.0f} CPU-s = "
          f"{seed_blocks * steps * per_step / 2:.0f} s on two cores before any Python")


if __name__ == "__main__":
    main()
