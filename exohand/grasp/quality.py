"""Grasp quality: force closure, Ferrari–Canny ε (L1, L∞), G's singular values, manipulability.

Conventions. Torques are divided by a characteristic length L [m] — by default the largest
distance from the object frame's origin (the reference point) to a contact — so wrenches are
(f [N], τ/L [N]). A contact's *primitive wrenches* are the edges of its inscribed friction
pyramid (``facets`` of them) with unit normal force, and for a soft finger each edge with a
moment ±torsion about the normal. Ferrari & Canny (1992):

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
from .contacts import _contacts, _facets, friction_cone_edges, grasp_matrix

__all__ = ["MAX_HULL_POINTS", "characteristic_length", "ferrari_canny", "force_closure",
           "grasp_isotropy", "hand_manipulability", "min_singular_value", "primitive_wrenches"]

NORMS = ("L1", "Linf")
# Points of the 6-D hull ε is read from, checked before qhull starts (issue 19): its cost grows
# steeply with them. Measured here (2 cores): L1 192 points 2 s, 384 points 26 s; L∞ (the
# Minkowski sum, mostly interior points) 2197–2401 points 2–3.5 s, and 33³ points never ended.
MAX_HULL_POINTS = {"L1": 200, "Linf": 2500}
_LENGTH_RANGE = (1e-6, 1e3)  # [m] a characteristic length the caller gives


def characteristic_length(contacts) -> float:
    """Largest distance from the object frame's origin to a contact [m]."""
    cs = _contacts(contacts)
    length = max(float(np.linalg.norm(c.point)) for c in cs)
    if length <= 0.0:
        raise InvalidInputError("every contact is at the reference point: give length=")
    return length


def primitive_wrenches(contacts, *, facets: int = 8, length: float | None = None,
                       ) -> list[np.ndarray]:
    """Per contact, its primitive wrenches (f, τ/L), each an (m or 2m, 6) array [N]."""
    cs = _contacts(contacts)
    L = characteristic_length(cs) if length is None else _positive_length(length)
    out = []
    for c in cs:
        edges = friction_cone_edges(c, facets)
        torques = np.cross(c.point, edges) / L
        if c.model == "soft":
            spin = c.torsion * c.normal / L
            w = np.vstack([np.hstack([edges, torques + spin]), np.hstack([edges, torques - spin])])
        else:
            w = np.hstack([edges, torques])
        out.append(w)
    return out


def force_closure(contacts, *, facets: int = 8) -> bool:
    """Whether the contacts can resist any object wrench (the linearised cones, an LP test).

    The inscribed pyramids make the test conservative: a grasp in force closure with them is
    in force closure with the exact cones.
    """
    from scipy.optimize import linprog

    W = np.vstack(primitive_wrenches(contacts, facets=facets)).T  # (6, P)
    if np.linalg.matrix_rank(W, tol=1e-9) < 6:
        return False
    res = linprog(np.zeros(W.shape[1]), A_eq=W, b_eq=np.zeros(6),
                  bounds=[(1.0, None)] * W.shape[1], method="highs")
    return bool(res.status == 0)


def ferrari_canny(contacts, *, norm: str = "L1", facets: int = 8,
                  length: float | None = None) -> float:
    """The Ferrari–Canny ε [N per unit normal force]: 0 when not in force closure.

    Parameters
    ----------
    contacts : sequence of Contact
        The grasp (object frame).
    norm : str
        ``"L1"`` (hull of the union of primitive wrenches) or ``"Linf"`` (hull of their
        Minkowski sum, each contact's normal force in [0, 1]).
    facets : int
        Edges of each linearised cone.
    length : float, optional
        Characteristic length for the torques [m] (default :func:`characteristic_length`).
    """
    from scipy.spatial import ConvexHull, QhullError

    check_name(norm, NORMS, "norm")
    cs = _contacts(contacts)
    m = _facets(facets)
    sizes = [2 * m if c.model == "soft" else m for c in cs]  # primitive wrenches per contact
    points = sum(sizes) if norm == "L1" else math.prod(k + 1 for k in sizes)
    if points > MAX_HULL_POINTS[norm]:
        raise InvalidInputError(
            f"ferrari_canny(norm={norm!r}) would hull {points} points in 6-D ({len(cs)} "
            f"contacts, {m} facets); at most {MAX_HULL_POINTS[norm]} (≈ 3 s at the bound, "
            "qhull's time grows steeply past it): use fewer facets or contacts")
    per_contact = primitive_wrenches(cs, facets=m, length=length)
    if not force_closure(contacts, facets=facets):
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


def min_singular_value(contacts, *, length: float | None = None) -> float:
    """Smallest singular value of G with torques over L (0: some wrench cannot be applied)."""
    return float(_scaled_g_svd(contacts, length)[-1])


def grasp_isotropy(contacts, *, length: float | None = None) -> float:
    """σ_min(G) / σ_max(G) with torques over L, in [0, 1] (1: all directions alike)."""
    s = _scaled_g_svd(contacts, length)
    return float(s[-1] / s[0])


def hand_manipulability(hand, q: dict[str, np.ndarray], *, point: str = "pad") -> float:
    """√det(J_h J_hᵀ) of the hand Jacobian at the grasp [m^(3k)/rad^(3k)].

    J_h stacks the contact-point (finger pad) Jacobians of the fingers in ``q`` in the hand
    frame (:meth:`exohand.Hand.stacked_jacobian`); 0 at a singular posture.
    """
    instance(hand, Hand, "hand", "an exohand.Hand")
    J = hand.stacked_jacobian(q, point=point)
    return float(np.sqrt(max(np.linalg.det(J @ J.T), 0.0)))


def _scaled_g_svd(contacts, length) -> np.ndarray:
    cs = _contacts(contacts)
    L = characteristic_length(cs) if length is None else _positive_length(length)
    G = grasp_matrix(cs)
    G[3:] /= L
    return np.linalg.svd(G, compute_uv=False)


def _positive_length(length) -> float:
    lo, hi = _LENGTH_RANGE
    v = as_float(length, "length", "m", expect="a finite number > 0")
    if not lo <= v <= hi:  # past them the torques over L overflow or vanish in the hulls
        raise InvalidInputError(f"length must be in [{lo:g}, {hi:g}] [m], got {v!r}")
    return v
