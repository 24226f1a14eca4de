"""Contacts, the grasp matrix and friction cones (linearised and exact).

A contact's force f is the force the finger applies to the object, in the object frame. Its
normal component f_n = f·n (n the inward normal) must be ≥ 0 and its tangential part within
the Coulomb cone ‖f_t‖ ≤ μ f_n; a soft finger adds a moment τ_n about n with
|τ_n| ≤ torsion · f_n (torsion [m], the soft-finger coefficient γ).

The linearised cone is the pyramid **inscribed** in the exact cone: its m edges are
n + μ (cos θ_j t₁ + sin θ_j t₂), θ_j = 2πj/m, so every force inside it is inside the exact
cone (the QP's answers are never outside the true friction limits).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from .._validate import (
    MAX_EFFORT,
    as_array,
    as_vector,
    bounded_int,
    check_name,
    instance,
    nonnegative,
    unit_vector,
)
from ..errors import InvalidInputError

__all__ = ["MAX_CONTACTS", "MAX_FACETS", "MAX_MU", "MODELS", "Contact", "cone_inequalities",
           "default_tangent", "friction_cone_edges", "friction_margin", "grasp_matrix",
           "in_cone"]

MODELS = ("point", "soft")
# Bounds on what a caller may ask for (checked before any work; issue 19). μ: skin on any
# surface is below 2; 10 leaves room for adhesive pads, and keeps the cones' rows (μ-scaled)
# well conditioned for the LPs. Contact points within ±100 m of the object frame and a torsion
# length up to 1 m: past them G and the torques lose every digit to the forces' scale.
MAX_MU = 10.0
MAX_POINT = 100.0  # [m]
MAX_TORSION = 1.0  # [m]
# Edges of a linearised cone: 256 is a 0.008 % inscribed-cone error; the cost of the hulls and
# the QP grows with it (see exohand.grasp.quality and exohand.grasp.forces for their own bounds).
MAX_FACETS = 256
MAX_CONTACTS = 32  # contacts in one grasp (a hand has five fingers; 32 leaves room for patches)


@dataclass(frozen=True, init=False)
class Contact:
    """One contact between a finger and the object.

    Parameters
    ----------
    point : array_like, shape (3,)
        Contact point in the object frame [m].
    normal : array_like, shape (3,)
        Contact normal in the object frame, pointing into the object (normalised here).
    mu : float
        Coulomb friction coefficient [-], ≥ 0.
    model : str
        ``"point"`` (point contact with friction) or ``"soft"`` (soft finger: adds torsional
        friction about the normal).
    torsion : float
        Soft finger only: |τ_n| ≤ torsion · f_n [m].
    finger : str, optional
        The finger that makes the contact.
    tangent : array_like, shape (3,), optional
        First tangent direction t₁ of the cone's linearisation (projected perpendicular to
        the normal); default :func:`default_tangent` of the normal, smooth in it but at one
        seam. :meth:`moved` carries it along.
    """

    point: np.ndarray
    normal: np.ndarray
    mu: float
    model: str = "point"
    torsion: float = 0.0
    finger: str | None = None
    tangents: np.ndarray = field(default=None, repr=False)

    def __init__(self, point, normal, *, mu: float, model: str = "point", torsion: float = 0.0,
                 finger: str | None = None, tangent=None):
        p = as_vector(point, 3, "point", "m")
        if float(np.max(np.abs(p))) > MAX_POINT:
            raise InvalidInputError(f"point must lie within ±{MAX_POINT:g} m of the object "
                                    f"frame, got {p.tolist()}")
        raw = as_vector(normal, 3, "normal")
        try:  # overflow-safe: (1e300, 1e300, 1e300) → (1, 1, 1)/√3, not (0, 0, 0)
            n = unit_vector(raw, 3, "normal")
        except InvalidInputError:
            raise InvalidInputError(
                f"normal must be a non-zero vector, got {raw.tolist()}") from None
        mu = nonnegative(mu, "mu")
        if mu > MAX_MU:
            raise InvalidInputError(f"mu must be in [0, {MAX_MU:g}], got {mu!r}")
        torsion = nonnegative(torsion, "torsion", "m")
        if torsion > MAX_TORSION:
            raise InvalidInputError(f"torsion must be in [0, {MAX_TORSION:g}] [m], got {torsion!r}")
        check_name(model, MODELS, "contact model")
        if finger is not None and not isinstance(finger, str):
            raise InvalidInputError(f"finger must be a finger name or None, got {finger!r}")
        if tangent is None:
            t1 = default_tangent(n)
        else:
            t = as_vector(tangent, 3, "tangent")
            big = float(np.max(np.abs(t)))
            if big > 1e150:  # only its direction matters: rescaled, its norm cannot overflow
                t = t / big
            t1 = t - n * float(t @ n)
            if np.linalg.norm(t1) < 1e-9:
                raise InvalidInputError("tangent must not be parallel to the normal")
        t1 = t1 / np.linalg.norm(t1)
        t2 = np.cross(n, t1)
        for name, value in (("point", p), ("normal", n), ("tangents", np.stack([t1, t2]))):
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "mu", float(mu))
        object.__setattr__(self, "model", model)
        object.__setattr__(self, "torsion", float(torsion))
        object.__setattr__(self, "finger", finger)

    @property
    def size(self) -> int:
        """Number of force variables: 3 (point) or 4 (soft)."""
        return 4 if self.model == "soft" else 3

    def moved(self, R: np.ndarray, t: np.ndarray | None = None) -> Contact:
        """The contact rotated by R (and translated by t): point, normal and tangent together."""
        R = as_array(R, "R", ndim=2)
        if R.shape != (3, 3) or not np.allclose(R @ R.T, np.eye(3), atol=1e-9) or np.linalg.det(
                R) < 0:
            raise InvalidInputError(f"R must be a 3x3 rotation matrix, got {R.tolist()}")
        t = np.zeros(3) if t is None else as_vector(t, 3, "t", "m")
        return Contact(R @ self.point + t, R @ self.normal, mu=self.mu, model=self.model,
                       torsion=self.torsion, finger=self.finger, tangent=R @ self.tangents[0])

    def __eq__(self, other) -> bool:
        return (isinstance(other, Contact) and np.array_equal(self.point, other.point)
                and np.array_equal(self.normal, other.normal) and self.mu == other.mu
                and self.model == other.model and self.torsion == other.torsion
                and self.finger == other.finger)

    __hash__ = None


def default_tangent(n: np.ndarray) -> np.ndarray:
    """A Contact's default first tangent t₁ for the unit normal n: smooth but at one seam.

    t₁ is e_x carried to the tangent plane of n by the smallest rotation taking e_z to n:
    t₁ = (1 − n_x²/(1 + n_z), −n_x n_y/(1 + n_z), −n_x), a smooth (analytic) function of n on
    the whole sphere except its one seam, n = (0, 0, −1) (the object frame's −z), where the
    limit depends on the side it is approached from; there t₁ = (1, 0, 0). (The old choice
    switched its helper axis at |n_x| = 0.9: a 2e-6 rad turn of the normal turned the
    pyramid by up to 45° and changed ε by up to 17 %.)
    """
    x, y, z = (float(v) for v in n)
    if 1.0 + z < 1e-12:  # the seam
        t1 = np.array([1.0, 0.0, 0.0])
    else:
        a = 1.0 / (1.0 + z)
        t1 = np.array([1.0 - x * x * a, -x * y * a, -x])
    t1 = t1 - n * float(t1 @ n)  # exact tangency despite rounding near the seam
    return t1 / np.linalg.norm(t1)


def _contacts(contacts) -> list[Contact]:
    """A non-empty list of at most :data:`MAX_CONTACTS` Contacts.

    Read lazily: a huge iterable is refused after MAX_CONTACTS + 1 items, never listed whole.
    """
    if isinstance(contacts, (Contact, str, bytes, dict)) or contacts is None:
        cs = []
    else:
        try:
            cs = list(itertools.islice(contacts, MAX_CONTACTS + 1))
        except TypeError:
            cs = []
    if len(cs) > MAX_CONTACTS:
        raise InvalidInputError(f"contacts must hold at most {MAX_CONTACTS} Contacts (the QP "
                                "and the hulls grow with their number), got more")
    if not cs or not all(isinstance(c, Contact) for c in cs):
        raise InvalidInputError(
            f"contacts must be a non-empty sequence of Contact, got {_short(contacts)}")
    return cs


def _contact(contact) -> Contact:
    return instance(contact, Contact, "contact", "an exohand.grasp.Contact")


def _short(x) -> str:
    from .._validate import _show

    return f"{_show(x)} (type {type(x).__name__})"


def grasp_matrix(contacts, *, com=(0.0, 0.0, 0.0)) -> np.ndarray:
    """The grasp matrix G (6 × Σ size): object wrench (force [N], torque [N·m] about ``com``).

    Columns of contact i: the identity and [p_i − com]× for its force, and (0, n_i) for a soft
    finger's moment about its normal. ``com`` [m] is the torque reference (the centre of mass:
    there the weight and inertial loads have no torque); default the object frame's origin.
    """
    cs = _contacts(contacts)
    c0 = reference_point(com)
    G = np.zeros((6, sum(c.size for c in cs)))
    col = 0
    for c in cs:
        G[:3, col:col + 3] = np.eye(3)
        G[3:, col:col + 3] = _skew(c.point - c0)
        if c.model == "soft":
            G[3:, col + 3] = c.normal
        col += c.size
    return G


def reference_point(com) -> np.ndarray:
    """``com`` checked: a point within ±:data:`MAX_POINT` of the object frame [m]."""
    c = as_vector(com, 3, "com", "m")
    if float(np.max(np.abs(c))) > MAX_POINT:
        raise InvalidInputError(f"com must lie within ±{MAX_POINT:g} m of the object frame, got "
                                f"{c.tolist()}")
    return c


def friction_cone_edges(contact: Contact, facets: int = 8) -> np.ndarray:
    """Edges of the inscribed pyramid, unit normal component each, (facets, 3) [N per N]."""
    contact = _contact(contact)
    m = _facets(facets)
    theta = 2.0 * np.pi * np.arange(m) / m
    t1, t2 = contact.tangents
    return (contact.normal[None] + contact.mu * (np.cos(theta)[:, None] * t1
                                                 + np.sin(theta)[:, None] * t2))


def cone_inequalities(contact: Contact, facets: int = 8) -> np.ndarray:
    """Rows A with A f ≤ 0 ⇔ f (and τ_n) inside the inscribed pyramid, (facets [+2], size).

    Face j of the pyramid between edges j and j+1 has outward tangential normal
    u = cos(θ_j + π/m) t₁ + sin(θ_j + π/m) t₂: f_t·u ≤ μ cos(π/m) f_n. A soft finger adds
    ±τ_n ≤ torsion · f_n.
    """
    contact = _contact(contact)
    m = _facets(facets)
    phi = 2.0 * np.pi * (np.arange(m) + 0.5) / m
    t1, t2 = contact.tangents
    u = np.cos(phi)[:, None] * t1 + np.sin(phi)[:, None] * t2
    A = u - contact.mu * math.cos(math.pi / m) * contact.normal[None]
    if contact.model == "soft":
        A = np.hstack([A, np.zeros((m, 1))])
        tors = np.zeros((2, 4))
        tors[:, :3] = -contact.torsion * contact.normal
        tors[:, 3] = (1.0, -1.0)
        A = np.vstack([A, tors])
    return A


def in_cone(contact: Contact, f: np.ndarray, *, tol: float = 1e-12) -> bool:
    """Whether a contact force (and soft moment) lies inside the **exact** friction cone."""
    tol = nonnegative(tol, "tol", "N")
    return friction_margin(contact, f) >= -tol


def friction_margin(contact: Contact, f: np.ndarray) -> float:
    """Distance from the exact cone's boundary [N]; negative outside the cone.

    μ f_n − ‖f_t‖, and for a soft finger the smaller of that and f_n − |τ_n| / torsion.
    """
    contact = _contact(contact)
    v = as_vector(f, contact.size, "f", "N")
    if float(np.max(np.abs(v))) > MAX_EFFORT:  # past it the products overflow
        raise InvalidInputError(f"f must lie within ±{MAX_EFFORT:g} [N, N·m], got {v.tolist()}")
    fn = float(v[:3] @ contact.normal)
    ft = v[:3] - fn * contact.normal
    margin = contact.mu * fn - float(np.linalg.norm(ft))
    if fn < 0.0:
        margin = min(margin, fn)
    if contact.model == "soft":
        if contact.torsion > 0.0:
            margin = min(margin, fn - abs(float(v[3])) / contact.torsion)
        else:
            margin = min(margin, -abs(float(v[3])))
    return margin


def _facets(facets) -> int:
    if isinstance(facets, (bool, np.bool_)) or not isinstance(facets, (int, np.integer)) or (
            facets < 3):
        raise InvalidInputError(f"facets must be an integer >= 3, got {facets!r}")
    return bounded_int(facets, "facets", lo=3, hi=MAX_FACETS,
                       cost=f"{MAX_FACETS} edges approximate the cone to 0.008 %")


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
