"""Issue 19: the same inputs give byte-identical outputs in fresh processes, whatever the hash seed.

Run: python benchmarks/determinism.py [--no-reproduce] [--block all|testbed|human] [--keep DIR]
(from the checkout, with the worktree's interpreter). Two fresh interpreters with different
``PYTHONHASHSEED`` (and environments) each

* plan tripods (``plan_grasps(seed=3, samples=4)``, with the exoskeleton) and hash every plan's
  angles, forces and motor commands under every disturbance, quality and capacity
  (tests/test_reliability.py does this in the suite);
* run ``python -m exohand.cli reproduce --quick --no-figures`` (one worker each, the two side
  by side: ≈ 5 min on 2 cores) and keep its results.json;

then compare the two byte for byte (results.json without its "timing_s", the wall times).
Exit status 0 when everything matches.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ENVIRONMENTS = ({"PYTHONHASHSEED": "1"}, {"PYTHONHASHSEED": "4242", "EXOHAND_PAD": "x" * 13})
PLAN = """
    import hashlib, numpy as np, exohand as eh
    from exohand.grasp import Sphere, plan_grasps
    hand = eh.Hand.default()
    T = np.eye(4); T[:3, 3] = [0.09, 0.06, 0.01]
    plans = plan_grasps(hand, Sphere(radius=0.025, mass=0.05), T_hand_object=T,
                        hand_exo=eh.HandExo.maestro(hand), mu=0.8, seed=3, samples=4, keep=1)
    h = hashlib.sha256()
    for p in plans:
        for f in sorted(p.q):
            h.update(p.q[f].tobytes())
        for name, d in p.forces.items():  # every disturbance's forces and motor commands
            h.update(name.encode())
            h.update(np.ascontiguousarray(d.forces).tobytes())
            for cmds in d.commands.values():
                h.update(np.array([c.motor for c in cmds]).tobytes())
        cap = p.capacity
        h.update(np.array([p.score, *p.quality.values(), *((cap.mass, *(cap.range or ()))
                                                           if cap else ())]).tobytes())
        if cap:
            h.update(repr((cap.binding, cap.direction)).encode())
    print(len(plans), h.hexdigest())
"""


def _env(extra: dict) -> dict:
    return dict(os.environ, PYTHONPATH=str(ROOT), **extra)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-reproduce", action="store_true",
                        help="only the grasp plans (a few seconds)")
    parser.add_argument("--block", choices=("all", "testbed", "human"), default="all",
                        help="reproduce's --block (default: %(default)s)")
    parser.add_argument("--keep", type=Path, default=None,
                        help="folder for the two reproduce outputs (default: a temporary one)")
    args = parser.parse_args()
    ok = True
    procs = [subprocess.Popen([sys.executable, "-c", textwrap.dedent(PLAN)], cwd=ROOT,
                              env=_env(e), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True) for e in ENVIRONMENTS]
    outs = [p.communicate() for p in procs]
    same = all(p.returncode == 0 for p in procs) and outs[0][0] == outs[1][0]
    ok &= same
    print(f"plan_grasps(seed=3, samples=4): {'identical' if same else 'DIFFERENT'} "
          f"({outs[0][0].strip()} / {outs[1][0].strip()})")
    if args.no_reproduce:
        return 0 if ok else 1
    folder = args.keep or Path(tempfile.mkdtemp(prefix="exohand-determinism-"))
    start = time.monotonic()
    runs = [subprocess.Popen([sys.executable, "-m", "exohand.cli", "reproduce", "--quick",
                              "--no-figures", "--workers", "1", "--block", args.block,
                              "--out", str(folder / f"run{i}")],
                             cwd=ROOT, env=_env(e), stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE, text=True)
            for i, e in enumerate(ENVIRONMENTS)]
    errors = [r.communicate()[1] for r in runs]
    if any(r.returncode != 0 for r in runs):
        print("reproduce --quick failed:", *(e[-500:] for e in errors), sep="\n")
        return 1
    a, b = folder / "run0" / "results.json", folder / "run1" / "results.json"
    # Everything but the wall times (results.json's "timing_s" differ by nature).
    texts = [json.loads(p.read_text(encoding="utf-8")) for p in (a, b)]
    for t in texts:
        t.pop("timing_s", None)
    same = json.dumps(texts[0]) == json.dumps(texts[1])
    ok &= same
    print(f"reproduce --quick results.json ({a.stat().st_size} bytes, "
          f"{time.monotonic() - start:.0f} s): {'identical' if same else 'DIFFERENT'} "
          f"({a} vs {b})")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
