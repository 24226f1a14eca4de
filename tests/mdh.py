"""An independent modified Denavit–Hartenberg model (Craig's convention), for the tests only.

T_{i-1,i} = RotX(alpha_{i-1}) · TransX(a_{i-1}) · RotZ(theta_i) · TransZ(d_i)
"""

import math

import numpy as np

from exohand.hand.anthropometry import FingerGeometry


def rot_x(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def trans_x(a):
    T = np.eye(4)
    T[0, 3] = a
    return T


def mdh_params(g: FingerGeometry):
    """(alpha_{i-1}, a_{i-1}) per joint and the tip offset, from the finger's lengths."""
    s = 1.0 if g.side == "right" else -1.0
    h = math.pi / 2
    L = g.segment_lengths
    if g.name == "thumb":
        rows = [(s * h, 0.0), (-s * h, 0.0), (s * h, L[0]), (-s * h, 0.0), (0.0, L[1])]
    else:
        rows = [(s * h, 0.0), (-s * h, 0.0), (0.0, L[0]), (0.0, L[1])]
    return rows, L[-1]


def fingertip(g: FingerGeometry, q):
    rows, tip = mdh_params(g)
    T = np.eye(4)
    for (alpha, a), theta in zip(rows, q, strict=True):
        T = T @ rot_x(alpha) @ trans_x(a) @ rot_z(theta)
    return (T @ trans_x(tip))[:3, 3]
