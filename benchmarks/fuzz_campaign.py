"""Issue 19's fuzz campaign: every target of tests/fuzz_targets.py, each call in a worker process.

Run: python benchmarks/fuzz_campaign.py [--scale 1.0] [--workers 2] [--base 1000000]
(from the checkout, with the worktree's interpreter). About 22 000 calls at --scale 1 (≈ 2 min
on 2 cores), on seeds from --base up, disjoint from the suite's (which draws 0–2³¹ through
hypothesis, and 1000+ for its native calls); every target has its own stream of calls.
The ``cli`` target runs ``exohand`` command lines in-process: ``ok`` there means exit 0, or
exit 2 with one ``exohand: error:`` line (anything else, a traceback included, is untyped).

Each call runs in one of ``--workers`` long-lived worker processes (warnings are errors there,
as in the suite). The parent sorts every outcome:

* untyped — the call raised something other than an ExohandError;
* non-finite — it returned a NaN or inf;
* hang — it took longer than 20 s (the worker is killed and replaced);
* crash — the worker died during the call (an abort inside C++; replaced);
* state — the call raised, but changed its controller, ForceQP or HandIK;

and prints a table per module with the ok and typed-error counts, then the first failures.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import selectors
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

# Calls per target at --scale 1: cheap targets get many, the ones that plan, simulate or run a
# task few (their cost per call in ms, measured here, in the comments).
COUNTS = {
    "grasp": {"Contact": 1200, "Contact.moved": 800, "grasp_matrix": 800, "cones": 800,
              "friction_margin": 800, "objects": 800, "Mesh": 800, "objects.load": 200,
              "gravity_wrench": 600, "distribute_forces": 600,
              "distribute_forces (exo)": 800, "ForceQP.solve": 1200,
              "capacity": 400,
              "force_closure": 800, "ferrari_canny": 600, "quality": 800,
              "hand_manipulability": 600, "plan_grasps": 200,  # 100
              "check_grasp": 150},  # 40
    "exo.hand_exo": {"HandExo": 600, "HandExo.maestro": 80,  # 120
                     "maps": 800, "force chain": 800},
    "exo.drives": {"JointDrive": 800, "maestro_drives/reach": 200},  # 46
    "hand.hand_ik": {"HandIK.solve": 800, "HandIK.touch": 600, "HandIK": 200},
    "hand.Finger.from_model": {"from_model": 600},
    "control": {"step": 800, "constructors": 800, "MotorLimits": 600, "holding": 600,
                "calibration": 300},  # 30
    "tasks": {"run": 150},  # 450
    "cli": {"main": 600},  # 15
}
CATEGORIES = ("ok", "typed", "untyped", "nonfinite", "hang", "crash", "state")
FAILURES = ("untyped", "nonfinite", "hang", "crash", "state")


def worker() -> None:
    """Read (module, target, seed) lines; answer (category, detail, seconds) lines."""
    import warnings

    warnings.simplefilter("error")
    warnings.filterwarnings("ignore", category=DeprecationWarning)
    from tests import fuzz_targets as FT

    print(json.dumps(["ready"]), flush=True)
    for line in sys.stdin:
        module, name, seed = json.loads(line)
        start = time.monotonic()
        if module == "self-test":  # --self-test: the harness sees an abort and a hang
            if name == "abort":
                os.abort()
            time.sleep(3600.0)
        try:
            call = FT.draw(module, name, seed)
            category, detail = FT.run_call(call)
            if category not in ("ok", "typed"):
                detail = f"{detail} | {FT.describe(call)}"
        except Exception as exc:  # noqa: BLE001 - a target that cannot draw is a bug too
            category, detail = "untyped", f"drawing the call: {type(exc).__name__}: {exc}"
        print(json.dumps([category, detail[:500], time.monotonic() - start]), flush=True)


class _Worker:
    def __init__(self, selector):
        self.selector = selector
        self.proc = subprocess.Popen(
            [sys.executable, __file__, "--worker"], cwd=ROOT, stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, bufsize=1,
            env=dict(os.environ, PYTHONPATH=str(ROOT)))
        self.job = None
        self.started = 0.0
        assert json.loads(self.proc.stdout.readline()) == ["ready"]
        selector.register(self.proc.stdout, selectors.EVENT_READ, self)

    def send(self, job) -> None:
        self.job, self.started = job, time.monotonic()
        self.proc.stdin.write(json.dumps(job) + "\n")
        self.proc.stdin.flush()

    def close(self) -> None:
        self.selector.unregister(self.proc.stdout)
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait()


def campaign(jobs, workers: int, timeout: float):
    """Run every job; yield (job, category, detail, seconds)."""
    selector = selectors.DefaultSelector()
    pool = [_Worker(selector) for _ in range(min(workers, len(jobs)))]
    todo = list(jobs)
    for w in pool:
        if todo:
            w.send(todo.pop())
    running = sum(w.job is not None for w in pool)
    while running:
        events = selector.select(timeout=1.0)
        now = time.monotonic()
        for key, _ in events:
            w = key.data
            line = w.proc.stdout.readline()
            job = w.job
            if line:
                category, detail, seconds = json.loads(line)
                yield job, category, detail, seconds
                w.job = None
            else:  # EOF: the worker died during the call
                yield job, "crash", f"worker exit status {w.proc.wait()}", now - w.started
                pool.remove(w)
                w.close()
                w = _Worker(selector)
                pool.append(w)
            if todo:
                w.send(todo.pop())
            else:
                w.job = None
        for w in list(pool):
            if w.job is not None and now - w.started > timeout:
                yield w.job, "hang", f"no answer after {timeout:g} s", now - w.started
                pool.remove(w)
                w.close()
                w = _Worker(selector)
                pool.append(w)
                if todo:
                    w.send(todo.pop())
        running = sum(w.job is not None for w in pool)
    for w in pool:
        w.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scale", type=float, default=1.0, help="calls per target × this")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--base", type=int, default=1_000_000, help="first seed")
    parser.add_argument("--timeout", type=float, default=20.0, help="a hang [s]")
    parser.add_argument("--self-test", action="store_true",
                        help="check that the harness reports a crash and a hang, then stop")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker()
        return
    if args.self_test:
        jobs = [("grasp", "Contact", 0), ("self-test", "abort", 0), ("self-test", "hang", 0),
                ("grasp", "Contact", 1)]
        got = sorted((j[1], c) for j, c, _, _ in campaign(jobs, 2, 3.0))
        kinds = {name: c for name, c in got if name != "Contact"}
        assert kinds == {"abort": "crash", "hang": "hang"}, got
        assert all(c in ("ok", "typed") for name, c in got if name == "Contact"), got
        print("self-test: an abort is a crash, a sleep a hang; the other calls go on:", got)
        return
    jobs = [(m, n, args.base + i) for m, targets in COUNTS.items() for n, k in targets.items()
            for i in range(max(1, round(k * args.scale)))]
    jobs.reverse()  # popped from the end: in COUNTS order
    start = time.monotonic()
    table = collections.defaultdict(collections.Counter)
    seconds = collections.Counter()
    failures = []
    done = 0
    for (module, name, seed), category, detail, dt in campaign(jobs, args.workers, args.timeout):
        table[module][category] += 1
        seconds[module] += dt
        if category in FAILURES:
            failures.append((module, name, seed, category, detail))
        done += 1
        if done % 1000 == 0:
            print(f"  {done}/{len(jobs)} calls, {time.monotonic() - start:.0f} s",
                  file=sys.stderr, flush=True)
    print(f"fuzz campaign: {done} calls, seeds from {args.base}, {args.workers} workers, "
          f"{time.monotonic() - start:.0f} s\n")
    header = ["module", "calls", *CATEGORIES, "s in calls"]
    rows = [[m, str(sum(c.values())), *(str(c[k]) for k in CATEGORIES), f"{seconds[m]:.0f}"]
            for m, c in table.items()]
    total = collections.Counter()
    for c in table.values():
        total.update(c)
    rows.append(["all", str(sum(total.values())), *(str(total[k]) for k in CATEGORIES),
                 f"{sum(seconds.values()):.0f}"])
    print("| " + " | ".join(header) + " |")
    print("| " + " | ".join(["---"] + ["---:"] * (len(header) - 1)) + " |")
    for r in rows:
        print("| " + " | ".join(r) + " |")
    if failures:
        print(f"\n{len(failures)} failures; the first 20:")
        for f in failures[:20]:
            print("  ", *f)
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
