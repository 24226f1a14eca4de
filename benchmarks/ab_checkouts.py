"""Two checkouts timed against each other under the same load: alternating turns, two workers.

This machine's speed drifts by up to 2× within minutes, so two runs one after the other do not
compare. Here one worker process per checkout (its ``exohand`` imported from that checkout)
gets the same work in turns, the order flipped every round, and the script prints each side's
times and whether the answers agree:

* ``--what plan``: the next of 36 ``plan_grasps`` jobs a turn (the tennis ball, mug, can, egg,
  50 mm box and pen × tripod, lateral and palmar pinch × exo and bare; the pose searched,
  8 candidates, seed 0, μ = 0.8, 30 g); the answer compared: each job's plan count and best
  capacity, to the last digit;
* ``--what capacity``: 25 ``grasp.capacity`` calls a turn, each on the next of 64 perturbed
  tripods through the exo (``_grasps.tripod_variants``); every call's capacity compared.

    python benchmarks/ab_checkouts.py CHECKOUT_A CHECKOUT_B [--what plan] [--rounds 36]

(``git worktree add /tmp/a <commit>`` makes a checkout of an older commit.)
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
CALLS = 25  # capacity calls per turn


def _plan_jobs():
    import exohand as eh
    from exohand import grasp
    from exohand.grasp import sweep as sw

    hand = eh.Hand.default()
    hx = eh.HandExo.maestro(hand)
    objects = sw.sweep_objects()
    jobs = [(n, k, h) for n in ("tennis_ball", "mug", "can", "egg", "box_50mm", "pen")
            for k in ("tripod", "lateral", "palmar_pinch") for h in (hx, None)]
    # warm: the preshape libraries and imports, not timed
    grasp.plan_grasps(hand, objects["golf_ball"], grasp="tripod", hand_exo=hx, mass=0.03,
                      mu=0.8, samples=2, seed=0)

    def turn(i: int) -> tuple[float, str]:
        name, kind, h = jobs[i % len(jobs)]
        t0 = time.perf_counter()
        plans = grasp.plan_grasps(hand, objects[name], grasp=kind, hand_exo=h, mass=0.03,
                                  mu=0.8, samples=8, seed=0)
        dt = time.perf_counter() - t0
        return dt, f"{len(plans)}:{plans[0].capacity.mass if len(plans) else 0.0!r}"
    return turn


def _capacity_calls():
    from _grasps import tripod_variants

    from exohand import grasp

    hx, T, cases = tripod_variants()
    g = np.array([0.0, -9.81, 0.0])
    for q, cs in cases:  # warm
        grasp.capacity(cs, gravity=g, hand_exo=hx, q=q, T_hand_object=T)
    k = [0]

    def turn(_: int) -> tuple[float, str]:
        total, answers = 0.0, []
        for _ in range(CALLS):
            q, cs = cases[k[0] % len(cases)]
            k[0] += 1
            t0 = time.perf_counter()
            cap = grasp.capacity(cs, gravity=g, hand_exo=hx, q=q, T_hand_object=T)
            total += time.perf_counter() - t0
            answers.append(repr(cap.mass))
        return total / CALLS, ",".join(answers)
    return turn


def worker(what: str) -> None:
    """Serve turns on stdin (one line each): print the time [s] and the answers."""
    turn = _plan_jobs() if what == "plan" else _capacity_calls()
    print("ready", flush=True)
    for i, _ in enumerate(sys.stdin):
        dt, answer = turn(i)
        print(f"{dt!r} {answer}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkouts", nargs=2, help="two checkouts' root folders")
    parser.add_argument("--what", choices=("plan", "capacity"), default="plan")
    parser.add_argument("--rounds", type=int, default=36, help="turns per checkout")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    roots = [str(Path(c).resolve()) for c in args.checkouts]
    procs = {}
    for root in roots:
        env = dict(os.environ, PYTHONPATH=os.pathsep.join([root, str(HERE)]))
        procs[root] = subprocess.Popen(
            [sys.executable, str(HERE / "ab_checkouts.py"), *roots, "--what", args.what,
             "--worker"], cwd=root, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
            text=True)
    for p in procs.values():
        line = p.stdout.readline().strip()
        if line != "ready":
            sys.exit(f"a worker did not start: {line!r}")
    times = {r: [] for r in roots}
    answers = {r: [] for r in roots}
    for i in range(args.rounds):
        for root in (roots if i % 2 == 0 else roots[::-1]):
            p = procs[root]
            p.stdin.write("go\n")
            p.stdin.flush()
            dt, answer = p.stdout.readline().split(" ", 1)
            times[root].append(float(dt))
            answers[root].append(answer.strip())
    for p in procs.values():
        p.stdin.close()
        p.wait()
    for root in roots:
        v = np.array(times[root])
        if args.what == "plan":
            print(f"{root}: {v.sum():.1f} s for {len(v)} jobs, median {np.median(v):.2f} s a job")
        else:
            print(f"{root}: median of the turns' means {1e6 * np.median(v):.0f} µs a call")
    ratio = np.array(times[roots[1]]) / np.array(times[roots[0]])
    print(f"B / A per turn: median ×{np.median(ratio):.3f} (×{ratio.min():.3f}–×{ratio.max():.3f})")
    same = answers[roots[0]] == answers[roots[1]]
    print("answers: the same on every turn" if same else "answers: they differ")


if __name__ == "__main__":
    if "--worker" in sys.argv:
        worker(sys.argv[sys.argv.index("--what") + 1] if "--what" in sys.argv else "plan")
    else:
        main()
