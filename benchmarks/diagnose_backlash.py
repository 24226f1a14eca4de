"""Why the backlash inverse (FB-BL, Eq. 12) loses to plain feedback (FB, Eq. 11) on exo tracking.

Run: python benchmarks/diagnose_backlash.py [--seeds 101 102 103 104] [--duration 12]
On held-out plant seeds (the testbed finger), the exo_joint_tracking task under FB and FB-BL,
each in four conditions, so that the cause shows as the condition that closes the gap:

* ``as shipped`` — the task as reproduce runs it;
* ``true backlash`` — the controllers' backlash (c_r, c_l) set to the plant's own draw for the
  seed (the inverse's model exact);
* ``no gravity`` — the links' weight off (nothing holds the cable on one side of its slack);
* ``no sheath friction`` — the cable's friction in its sheath off.

For each it prints the %RMSE (mean over the seeds) and, for FB-BL, the share of its squared
error within 0.1 s of a reversal of the desired motion (where the inverse jumps across the
dead band) against that window's share of the time.
"""

import argparse

import numpy as np

from exohand.control.controllers import ExoFeedback, ExoFeedbackBacklash
from exohand.control.nominal import nominal_models
from exohand.testbed import experiments as ex
from exohand.testbed.plant import Plant, sample_parameters
from exohand.testbed.task import testbed_tasks

CONDITIONS = {
    "as shipped": {},
    "true backlash": {},
    "no gravity": {"gravity": 0.0},
    "no sheath friction": {"cable_pretension": 0.0},
}


def run(seed: int, condition: str, backlash_inverse: bool, duration: float):
    task = next(t for t in testbed_tasks() if t.name == "exo_joint_tracking")
    ref = ex._sines(task.reference)
    models = nominal_models()
    if condition == "true backlash":
        v = sample_parameters(seed)
        a = v["backlash_asymmetry"]
        models = models._replace(backlash=tuple(
            (v[f"backlash_{j}"] * (1 + a), -v[f"backlash_{j}"] * (1 - a)) for j in ("mcp", "pip")))
    plant = Plant(seed=seed, exo=ref(0.0), gravity=tuple(task.gravity),
                  values=CONDITIONS[condition] or None)
    ctrl = (ExoFeedbackBacklash if backlash_inverse else ExoFeedback)(models, ex.DT)
    rec = ex._simulate(plant, ctrl, ref, duration)
    s = ex._scored(len(rec["t"]))
    err = rec["exo"][s] - rec["desired"][s]
    # Reversals of the desired motion: sign changes of its rate, per joint.
    rate = np.gradient(rec["desired"][s], axis=0)
    near = np.zeros(err.shape, dtype=bool)
    window = int(round(0.1 / ex.DT))
    for j in range(2):
        for k in np.flatnonzero(np.diff(np.sign(rate[:, j])) != 0):
            near[max(0, k - window):k + window, j] = True
    share = float(np.sum(err[near] ** 2) / np.sum(err ** 2))
    return ex.pct_rmse(rec["exo"][s], rec["desired"][s]), share, float(near.mean())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[101, 102, 103, 104])
    parser.add_argument("--duration", type=float, default=12.0)
    args = parser.parse_args()
    print(f"exo tracking %RMSE, mean over seeds {args.seeds} ({args.duration:g} s runs)")
    print(f"{'condition':<20} {'FB':>7} {'FB-BL':>7}  FB-BL error near reversals (time share)")
    for condition in CONDITIONS:
        fb = [run(s, condition, False, args.duration)[0] for s in args.seeds]
        bl = [run(s, condition, True, args.duration) for s in args.seeds]
        near, time = (100 * np.mean([b[k] for b in bl]) for k in (1, 2))
        print(f"{condition:<20} {np.mean(fb):7.3f} {np.mean([b[0] for b in bl]):7.3f}  "
              f"{near:5.1f} % ({time:.1f} % of the time)")


if __name__ == "__main__":
    main()
