"""The grasp the grasp benchmarks share: a tripod at the pads of a fixed posture."""

from __future__ import annotations

import numpy as np

import exohand as eh
from exohand import grasp

# [rad] the posture: index and middle MCP/PIP/DIP flexed, the thumb opposed (its MCP ab/ad braced)
POSTURE = {"index": np.radians([0.0, 40.0, 45.0, 25.0]),
           "middle": np.radians([0.0, 35.0, 50.0, 25.0]),
           "thumb": np.radians([30.0, 15.0, 0.0, 25.0, 20.0])}


def tripod(mu: float = 0.8) -> tuple:
    """The pads' tripod: ``(hand, hand_exo, q, T_hand_object, contacts)``.

    The object frame at the pads' centroid, each contact's normal towards it (μ ``mu``).
    """
    hand = eh.Hand.default()
    hx = eh.HandExo.maestro(hand)
    q = {f: v.copy() for f, v in POSTURE.items()}
    pads = hand.fingertips_in_hand(q, point="pad")
    centre = np.mean(list(pads.values()), axis=0)
    T = np.eye(4)
    T[:3, 3] = centre
    contacts = [grasp.Contact(p - centre, centre - p, mu=mu, finger=n) for n, p in pads.items()]
    return hand, hx, q, T, contacts


def tripod_variants(count: int = 64, mu: float = 0.8) -> tuple:
    """``(hand_exo, T_hand_object, [(q, contacts)] × count)``: the tripod, perturbed (seed 0).

    Postures within ±0.02 rad (the thumb's brace kept), pads moved ≈ 1 mm and normals turned
    ≈ 3°: grasps of the tripod's signature, a new one each call, as a planner or a controller
    gives them.
    """
    _, hx, q, T, contacts = tripod(mu)
    rng = np.random.default_rng(0)
    out = []
    for _ in range(count):
        qq = {f: v + rng.uniform(-0.02, 0.02, v.size) for f, v in q.items()}
        qq["thumb"][2] = 0.0  # the thumb module's brace
        cs = [grasp.Contact(c.point + rng.normal(0, 1e-3, 3), c.normal + rng.normal(0, 0.05, 3),
                            mu=mu, finger=c.finger) for c in contacts]
        out.append((qq, cs))
    return hx, T, out
