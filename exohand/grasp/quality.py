"""Grasp quality: force closure, Ferrari–Canny ε (L1, L∞), G's singular values, manipulability.

Conventions. Torques are taken about ``com`` (the centre of mass; default the object frame's
origin) and divided by a characteristic length L [m] — by default the largest distance from
``com`` to a contact — so wrenches are (f [N], τ/L [N]) and ε does not depend on where the
object frame is: rotating it and moving its origin, with the contacts (and ``com``) moved
along (:meth:`~exohand.grasp.Contact.moved`, tangents carried), gives the same ε. A
contact's *primitive wrenches* are the edges of its inscribed friction pyramid (``facets``
of them, about the contact's tangents t₁, t₂) with unit normal force, and for a soft finger
each edge with a moment ±torsion about the normal. Ferrari & Canny (1992):

* ε_L1 — the radius of the largest ball about the origin inside the convex hull of the union
  of every contact's primitive wrenches (the contacts' normal forces summing to 1);
* ε_L∞ — the same for the Minkowski sum of the contacts' wrench sets, each contact's normal
  force in [0, 1]; the L1 hull lies inside the L∞ one, so ε_L∞ ≥ ε_L1.

Both are 0 when the grasp is not in force closure. Hulls through scipy's qhull; the force
closure test is an LP (HiGHS): the primitive wrenches positively span the wrench space, i.e.
rank 6 and W α = 0 for some α ≥ 1.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from .._validate import as_float, check_name, instance
from ..errors import InvalidInputError
from ..hand.hand import Hand
from .contacts import _contacts, _facets, friction_cone_edges, grasp_matrix, reference_point

__all__ = ["MAX_HULL_POINTS", "characteristic_length", "ferrari_canny", "force_closure",
           "grasp_isotropy", "hand_manipulability", "min_singular_value", "primitive_wrenches"]

NORMS = ("L1", "Linf")
# Points of the 6-D hull ε is read from, checked before qhull starts (issue 19): its cost grows
# steeply with them. Measured here (2 cores): L1 192 points 2 s, 384 points 26 s; L∞ (the
# Minkowski sum of the contacts' sets, (m + 1)^k points) 729 points 0.7 s, 2197 points 3.5 s,
# 4096 points 5.2 s, 9⁵ = 59 049 points (5 contacts, m = 8) 47 s: at least ≈ 0.8 ms a point.
MAX_HULL_POINTS = {"L1": 200, "Linf": 2500}
_SECONDS_PER_POINT = {"L1": 0.01, "Linf": 8e-4}  # lower bounds of the measured times
_LENGTH_RANGE = (1e-6, 1e3)  # [m] a characteristic length the caller gives


def characteristic_length(contacts, *, com=(0.0, 0.0, 0.0)) -> float:
    """Largest distance from ``com`` (the torque reference) to a contact [m]."""
    cs = _contacts(contacts)
    c0 = reference_point(com)
    length = max(float(np.linalg.norm(c.point - c0)) for c in cs)
    if length <= 0.0:
        raise InvalidInputError("every contact is at the reference point: give length=")
    return length


def primitive_wrenches(contacts, *, facets: int = 8, length: float | None = None,
                       com=(0.0, 0.0, 0.0)) -> list[np.ndarray]:
    """Per contact, its primitive wrenches (f, τ/L about ``com``), each (m or 2m, 6) [N]."""
    cs = _contacts(contacts)
    c0 = reference_point(com)
    L = characteristic_length(cs, com=c0) if length is None else _positive_length(length)
    out = []
    for c in cs:
        edges = friction_cone_edges(c, facets)
        torques = np.cross(c.point - c0, edges) / L
        if c.model == "soft":
            spin = c.torsion * c.normal / L
            w = np.vstack([np.hstack([edges, torques + spin]), np.hstack([edges, torques - spin])])
        else:
            w = np.hstack([edges, torques])
        out.append(w)
    return out


def force_closure(contacts, *, facets: int = 8, com=(0.0, 0.0, 0.0)) -> bool:
    """Whether the contacts can resist any object wrench (the linearised cones, an LP test).

    The inscribed pyramids make the test conservative: a grasp in force closure with them is
    in force closure with the exact cones. (Force closure does not depend on the torque
    reference ``com``; it is taken for the conditioning of the test.)
    """
    from scipy.optimize import linprog

    W = np.vstack(primitive_wrenches(contacts, facets=facets, com=com)).T  # (6, P)
    if np.linalg.matrix_rank(W, tol=1e-9) < 6:
        return False
    res = linprog(np.zeros(W.shape[1]), A_eq=W, b_eq=np.zeros(6),
                  bounds=[(1.0, None)] * W.shape[1], method="highs")
    return bool(res.status == 0)


def ferrari_canny(contacts, *, norm: str = "L1", facets: int = 8,
                  length: float | None = None, com=(0.0, 0.0, 0.0)) -> float:
    """The Ferrari–Canny ε [N per unit normal force]: 0 when not in force closure.

    Parameters
    ----------
    contacts : sequence of Contact
        The grasp (object frame).
    norm : str
        ``"L1"`` (hull of the union of primitive wrenches) or ``"Linf"`` (hull of their
        Minkowski sum, each contact's normal force in [0, 1]).
    facets : int
        Edges of each linearised cone (the inscribed pyramids: ε of the exact cones is
        approached from below).
    length : float, optional
        Characteristic length for the torques [m] (default :func:`characteristic_length`).
    com : array_like, shape (3,)
        The torque reference, object frame [m]: the centre of mass (default the origin).

    Raises
    ------
    InvalidInputError
        A hull of more than :data:`MAX_HULL_POINTS` points (L∞: (m + 1)^k; the message gives
        the time it would take).
    """
    from scipy.spatial import ConvexHull, QhullError

    check_name(norm, NORMS, "norm")
    cs = _contacts(contacts)
    m = _facets(facets)
    sizes = [2 * m if c.model == "soft" else m for c in cs]  # primitive wrenches per contact
    points = sum(sizes) if norm == "L1" else math.prod(k + 1 for k in sizes)
    if points > MAX_HULL_POINTS[norm]:
        expect = _SECONDS_PER_POINT[norm] * points
        what = "; (m + 1)^k for the Minkowski sum" if norm == "Linf" else ""
        other = " or norm='L1'" if norm == "Linf" else ""
        raise InvalidInputError(
            f"ferrari_canny(norm={norm!r}) would hull {points} points in 6-D ({len(cs)} "
            f"contacts, {m} facets{what}): expect ≈ {expect:.0f} s or more; at most "
            f"{MAX_HULL_POINTS[norm]} points (≈ 3 s): use fewer facets or contacts{other}")
    per_contact = primitive_wrenches(cs, facets=m, length=length, com=com)
    if not force_closure(cs, facets=facets, com=com):
        return 0.0
    if norm == "L1":
        points = np.vstack(per_contact)
    else:
        sets = [np.vstack([np.zeros(6), w]) for w in per_contact]
        points = np.array([np.sum(combo, axis=0) for combo in itertools.product(*sets)])
    try:
        hull = ConvexHull(points)
    except QhullError as exc:
        raise InvalidInputError(
            f"qhull could not build the grasp wrench space ({len(points)} points): {exc}; "
            "use fewer facets") from exc
    offsets = hull.equations[:, -1]  # n·x + d ≤ 0 inside, with unit n: distance −d
    return float(max(0.0, -offsets.max()))


def min_singular_value(contacts, *, length: float | None = None,
                       com=(0.0, 0.0, 0.0)) -> float:
    """Smallest singular value of G, torques about ``com`` over L (0: a wrench it cannot make)."""
    return float(_scaled_g_svd(contacts, length, com)[-1])


def grasp_isotropy(contacts, *, length: float | None = None, com=(0.0, 0.0, 0.0)) -> float:
    """σ_min(G) / σ_max(G) with torques about ``com`` over L, in [0, 1] (1: all alike)."""
    s = _scaled_g_svd(contacts, length, com)
    return float(s[-1] / s[0])


def hand_manipulability(hand, q: dict[str, np.ndarray], *, point="pad") -> float:
    """√det(J_h J_hᵀ) of the hand Jacobian at the grasp [m^(3k)/rad^(3k)].

    J_h stacks the contact-point Jacobians (at ``point``: the pad, or a site per finger) of
    the fingers in ``q`` in the hand frame (:meth:`exohand.Hand.stacked_jacobian`); 0 at a
    singular posture.
    """
    instance(hand, Hand, "hand", "an exohand.Hand")
    J = hand.stacked_jacobian(q, point=point)
    return float(np.sqrt(max(np.linalg.det(J @ J.T), 0.0)))


def _scaled_g_svd(contacts, length, com) -> np.ndarray:
    cs = _contacts(contacts)
    L = characteristic_length(cs, com=com) if length is None else _positive_length(length)
    G = grasp_matrix(cs, com=com)
    G[3:] /= L
    return np.linalg.svd(G, compute_uv=False)


def _positive_length(length) -> float:
    lo, hi = _LENGTH_RANGE
    v = as_float(length, "length", "m", expect="a finite number > 0")
    if not lo <= v <= hi:  # past them the torques over L overflow or vanish in the hulls
        raise InvalidInputError(f"length must be in [{lo:g}, {hi:g}] [m], got {v!r}")
    return v
