"""Why a hand pinch loses a plate: contact, force and motor limits per finger.

Per finger, the share of scored samples on its plate and its mean plate force; per exo joint,
the share of steps with its motor at a limit; and where the thumb touches its plate when the
force phase starts (MuJoCo's contact points in the plate's frame: y, z in its face, each
within ± the plate's half width, 10 mm — a contact at ±10 is on the plate's rim).

Run: python benchmarks/diagnose_pinch.py [SEED ...] [--no-feedforward] [--gravity-off]
(default: seeds 1-10, subject "testbed"; --no-feedforward: the controller not told the hand's
orientation, as before the links' weight was fed forward; --gravity-off: the plant without
gravity; both print each seed's RMSE over a 1.5 s tracking, the regression test's window).
The run is `hand_experiments.pinch_run`'s "chain" variant (the interaction model, the links'
weight fed forward), its commands logged; the same plant, controller and scoring window.
"""

from __future__ import annotations

import sys

import numpy as np

import exohand as eh
from exohand.control.grasp import HandGraspController
from exohand.testbed import hand_experiments as he


def _plate_contacts(plant, finger: str) -> list[tuple[float, float]]:
    """(y, z) [mm] of every contact on ``finger``'s plate, in the plate's frame."""
    geom, site = plant._layout.plates[finger]
    d = plant.data
    R, p = d.site_xmat[site].reshape(3, 3), d.site_xpos[site]
    out = []
    for i in range(d.ncon):
        c = d.contact[i]
        if geom in (c.geom1, c.geom2):
            y, z = (1e3 * (R.T @ (c.pos - p)))[1:].tolist()
            out.append((round(y, 1), round(z, 1)))
    return out


def weight_cases(hand_exo, posture, seeds, *, feedforward: bool, gravity: bool) -> None:
    """The pinch RMSE over 1.5 s with or without the weight's feed-forward / the plant's gravity."""
    from exohand.testbed import hand_plant

    init, controller = hand_plant.HandPlant.__init__, he.HandGraspController

    def plant_init(self, **kw):
        if not gravity:
            kw["gravity_hand"] = (0.0, 0.0, 0.0)
        init(self, **kw)

    def control(*args, **kw):
        if not feedforward:
            kw.pop("gravity_hand", None)
        return controller(*args, **kw)

    hand_plant.HandPlant.__init__, he.HandGraspController = plant_init, control
    try:
        for seed in seeds:
            r = he.pinch_run(hand_exo, seed=seed, variant="chain", duration=1.5,
                             posture=posture)
            print(f"seed {seed}: feed-forward {feedforward}, gravity {gravity}: RMSE "
                  f"{r['rmse']:.3f} N, in contact {r['contact']:.2f}")
    finally:
        hand_plant.HandPlant.__init__, he.HandGraspController = init, controller


def diagnose(hand_exo, posture, seed: int, subject: str = "testbed") -> dict:
    """One chain run: contact share and mean force per finger, motor-limit shares per joint."""
    plant, contacts, pp = he.pinch_setup(hand_exo, seed=seed, subject=subject, posture=posture)
    ctrl = HandGraspController(hand_exo, contacts, dt=plant.timestep, posture=pp.q,
                               gravity_hand=plant.gravity_hand)
    hold = plant.motor_centers()["middle"]
    m = plant.measure()
    lo, hi = he.MOTOR_LIMITS
    start = ctrl.close_time + ctrl.blend_time
    touch = {c: [] for c in he.PINCH_FINGERS}
    at_limit: dict[str, int] = {}
    n = 0
    first = None
    for k in range(int(round((start + he.PINCH_DURATION) / plant.timestep))):
        t = k * plant.timestep
        f = he.pinch_reference(max(0.0, t - start))
        cmd = ctrl.step(m, forces={c: f * contacts[c].normal for c in he.PINCH_FINGERS})
        cmd["middle"] = hold
        m = plant.step(cmd)
        if first is None and t >= start:
            first = _plate_contacts(plant, "thumb")
        if t < start + he.PINCH_SCORE_FROM:
            continue
        n += 1
        for c in he.PINCH_FINGERS:
            touch[c].append(float(contacts[c].normal @ m.object_force[c]))
            for name, x in zip(hand_exo.modules[c].joint_names, cmd[c], strict=True):
                if x <= lo or x >= hi:
                    key = f"{name} {'lower' if x <= lo else 'upper'}"
                    at_limit[key] = at_limit.get(key, 0) + 1
    return {"on_plate": {c: float(np.mean(np.array(v) > he.CONTACT_FORCE))
                         for c, v in touch.items()},
            "mean_force_N": {c: float(np.mean(v)) for c, v in touch.items()},
            "at_limit": {k: v / n for k, v in sorted(at_limit.items())},
            "thumb_contacts_mm": first}


def main() -> None:
    flags = {a for a in sys.argv[1:] if a.startswith("--")}
    seeds = [int(a) for a in sys.argv[1:] if not a.startswith("--")] or list(range(1, 11))
    hx = eh.HandExo.maestro(eh.Hand.default())
    posture = he.pinch_posture(hx)
    if flags:
        weight_cases(hx, posture, seeds, feedforward="--no-feedforward" not in flags,
                     gravity="--gravity-off" not in flags)
        return
    print("| seed | thumb on plate | index on plate | thumb / index mean force [N] | motors at a "
          "limit (share of steps) | thumb's contacts at the force phase, plate (y, z) [mm] |")
    print("| ---: | ---: | ---: | --- | --- | --- |")
    for seed in seeds:
        d = diagnose(hx, posture, seed)
        limits = ", ".join(f"{k} {v:.2f}" for k, v in d["at_limit"].items()) or "none"
        print(f"| {seed} | {d['on_plate']['thumb']:.2f} | {d['on_plate']['index']:.2f} | "
              f"{d['mean_force_N']['thumb']:.2f} / {d['mean_force_N']['index']:.2f} | {limits} | "
              f"{d['thumb_contacts_mm'] or 'none'} |")


if __name__ == "__main__":
    main()
