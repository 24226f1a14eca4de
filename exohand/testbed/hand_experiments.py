"""Hand-level experiments: the grasp controller through the exo on the hand plant.

``hand_pinch_force`` (issue 22): a thumb–index pinch on an instrumented object. The object is
held where the pinch was planned (grounded, as the seed's force sensor is on its breadboard)
and carries a load-cell plate at each planned contact (``HandPlant(force_sensor=...)``). The
fingers start 2° open (every flexion joint) from the planned pinch, close by pad impedance
(:class:`~exohand.control.grasp.HandGraspController`, 0.5 s, then a 0.2 s blend), and track
a pinch force along each contact normal

    f_d(t) = 1.25 N − 0.75 N · cos(2π t / 2 s),   0.5 … 2 N,

for :data:`PINCH_DURATION` after the blend. Scored from :data:`PINCH_SCORE_FROM` on: the RMSE
between each plate's normal force (the load cell, noisy) and f_d, the two fingers pooled.

The pinch is the plan of ``tasks/grasp_pinch.toml`` with a 16 mm sphere (``exohand run`` with
``radius_m = 0.016``: its best plan, rounded): :data:`PINCH_POSE`, :data:`PINCH_Q`,
:data:`PINCH_CONTACTS`. The middle finger holds its start posture (motors at their centres).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import NamedTuple

import numpy as np

from ..control.grasp import GraspContact, HandGraspController
from ..errors import InvalidInputError
from .hand_plant import HandPlant

__all__ = ["PINCH_VARIANTS", "hand_pinch_force", "pinch_setup"]

PINCH_FINGERS = ("thumb", "index")
PINCH_POSE = (0.1027, 0.0584, 0.0228)  # [m] object centre in the hand frame (axes the hand's)
PINCH_Q = {"thumb": (19.9, 20.0, 0.0, 25.1, -15.0), "index": (-9.9, 36.9, 40.5, 26.3)}  # [deg]
# Contact points [m] and normals into the object, object frame (the plan's, rounded).
PINCH_CONTACTS = {"thumb": ((-0.0055, -0.0043, 0.0144), (0.344, 0.268, -0.900)),
                  "index": ((0.0151, 0.0050, 0.0015), (-0.945, -0.313, -0.091))}
OPENING = math.radians(2.0)  # [rad] the start: every flexion joint this far open
FLEXION = {"thumb": (1, 3), "index": (1, 2, 3)}  # opened (the thumb IP sits at its stop)
PINCH_MEAN, PINCH_AMPLITUDE, PINCH_PERIOD = 1.25, 0.75, 2.0  # [N], [N], [s]: 0.5–2 N
PINCH_DURATION = 4.0  # [s] of force tracking after the blend (two periods)
PINCH_SCORE_FROM = 0.5  # [s] into the tracking: the blend's transient left out
CORE_HALF = 0.004  # [m] the object's core: a 8 mm cube inside the plates (touches no finger)
PINCH_VARIANTS = {  # name → HandGraspController options
    "chain": {"interaction": True, "force_sensor": False},
    "no_interaction": {"interaction": False, "force_sensor": False},
    "chain_sensor": {"interaction": True, "force_sensor": True},
    "no_interaction_sensor": {"interaction": False, "force_sensor": True},
}


class _Core(NamedTuple):
    """The instrumented object's core, as ObjectSpec-like plain data."""

    shape: str
    size: tuple
    mesh_path: None
    mass: float
    com: tuple
    inertia: np.ndarray
    friction: float


def pinch_setup(hand_exo, *, seed: int, subject: str = "testbed") -> tuple:
    """The pinch plant and its contacts (hand frame): ``(plant, contacts)``.

    ``contacts`` maps finger → :class:`GraspContact` with a zero force (the run sets it).
    """
    T = np.eye(4)
    T[:3, 3] = PINCH_POSE
    q0 = {}
    for f in PINCH_FINGERS:
        q = np.radians(PINCH_Q[f])
        q[list(FLEXION[f])] -= OPENING
        q0[f] = q
    exo = {f: hand_exo.modules[f].exo_angles(q0[f]) for f in PINCH_FINGERS}
    plates, contacts = {}, {}
    for f, (p, n) in PINCH_CONTACTS.items():
        p, n = np.array(p), np.array(n) / np.linalg.norm(n)
        plates[f] = (p, -n)  # the plate faces out of the object
        contacts[f] = GraspContact(T[:3, :3] @ p + T[:3, 3], T[:3, :3] @ n, np.zeros(3))
    mass = 0.02
    core = _Core("box", (CORE_HALF,) * 3, None, mass, (0.0, 0.0, 0.0),
                 np.eye(3) * mass * (2 * CORE_HALF) ** 2 / 6.0, 0.8)
    plant = HandPlant(seed=seed, subject=subject, mode="full", obj=core, obj_pose=T, exo=exo,
                      force_sensor=plates)
    return plant, contacts


def pinch_reference(t: float) -> float:
    """The commanded pinch force at tracking time ``t`` [s]: 0.5–2 N [N]."""
    return PINCH_MEAN - PINCH_AMPLITUDE * math.cos(2.0 * math.pi * t / PINCH_PERIOD)


def hand_pinch_force(*, seeds: Iterable[int] = (1, 2), subject: str = "testbed",
                     variants: Iterable[str] = tuple(PINCH_VARIANTS),
                     duration: float = PINCH_DURATION, hand_exo=None) -> dict[str, float]:
    """Run the pinch-force task per seed and variant; flat metrics, as in ``results.json``.

    Returns
    -------
    dict of str to float
        ``hand_pinch_force_rmse_<variant>`` [N] (mean over seeds) and
        ``hand_pinch_force_rmse_<variant>_seed<k>`` per seed; with ``..._bias_`` the mean
        error [N] the same way.
    """
    from ..exo.hand_exo import HandExo
    from ..hand.hand import Hand

    variants = tuple(variants)
    for v in variants:
        if v not in PINCH_VARIANTS:
            raise InvalidInputError(f"unknown pinch variant {v!r}; expected one of: "
                                    f"{', '.join(PINCH_VARIANTS)}")
    if not 0.5 < float(duration) <= 60.0:
        raise InvalidInputError(f"duration must be in (0.5, 60] s, got {duration!r}")
    hx = HandExo.maestro(Hand.default()) if hand_exo is None else hand_exo
    out: dict[str, float] = {}
    seeds = tuple(seeds)
    for v in variants:
        rmses, biases = [], []
        for seed in seeds:
            r = pinch_run(hx, seed=seed, subject=subject, variant=v, duration=duration)
            out[f"hand_pinch_force_rmse_{v}_seed{seed}"] = r["rmse"]
            out[f"hand_pinch_force_bias_{v}_seed{seed}"] = r["bias"]
            rmses.append(r["rmse"])
            biases.append(r["bias"])
        out[f"hand_pinch_force_rmse_{v}"] = float(np.mean(rmses))
        out[f"hand_pinch_force_bias_{v}"] = float(np.mean(biases))
    return out


def pinch_run(hand_exo, *, seed: int, subject: str = "testbed", variant: str = "chain",
              duration: float = PINCH_DURATION) -> dict:
    """One pinch run: RMSE and bias of the load cells' normal force against f_d [N], traces."""
    plant, contacts = pinch_setup(hand_exo, seed=seed, subject=subject)
    ctrl = HandGraspController(hand_exo, contacts, dt=plant.timestep, **PINCH_VARIANTS[variant])
    hold = plant.motor_centers()["middle"]
    start = ctrl.close_time + ctrl.blend_time
    n = int(round((start + duration) / plant.timestep))
    m = plant.measure()
    t_log, desired, measured = [], [], []
    for k in range(n):
        t = k * plant.timestep
        f = pinch_reference(max(0.0, t - start))
        forces = {c: f * contacts[c].normal for c in PINCH_FINGERS}
        cmd = ctrl.step(m, forces=forces)
        cmd["middle"] = hold
        m = plant.step(cmd)
        if t >= start + PINCH_SCORE_FROM:
            t_log.append(t)
            desired.append(f)
            # the normal force each finger presses its plate with (load cell) [N]
            measured.append([float(contacts[c].normal @ m.object_force[c])
                             for c in PINCH_FINGERS])
    d = np.array(desired)[:, None]
    y = np.array(measured)
    err = y - d
    return {"rmse": float(np.sqrt(np.mean(err ** 2))), "bias": float(np.mean(err)),
            "t": np.array(t_log), "desired": d[:, 0], "measured": y}
