"""Maestro-style exo modules and their closed loops with the finger (seed §II.B).

Every module — index, middle and thumb — is the same mechanism family, built from two kinds of
loop (:mod:`exohand.exo.linkage`), and differs only in which finger joints its loops drive:

* a **rail loop** — an offset inverted slider-crank made spatial: the exo crank turns about its
  f/e axis (parallel to the finger base z) at pivot B, then about its ab/ad axis (proximal f/e,
  distal ab/ad, as in the Maestro); its tip C is a spherical joint on a slider that runs along
  a rail on the first segment, parallel to it at dorsal offset c₁. The finger ab/ad angle is
  the one that puts C into the finger's flexion plane (the seed's coplanarity, Eq. 4, made
  exact); in that plane the loop is the planar :class:`~exohand.exo.linkage.SliderCrank`. It drives
  the first two finger joints (MCP ab/ad and f/e of a finger, CMC ab/ad and f/e of the thumb).
* **four-bars**, one per further joint, in the plane of that joint's flexion. Their ground side
  runs either from C (on the slider) to the driven joint — so it changes length with the slide
  and the finger joint depends on two exo joints (the index PIP: MCP–PIP coupling) — or from a
  fixed pivot on the segment before the joint (the finger DIP; the thumb MCP and IP).

:class:`FingerExo` (index, middle: rail → MCP, slider four-bar → PIP, fixed four-bar → DIP) and
:class:`ThumbExo` (rail → CMC, fixed four-bars → MCP and IP, MCP ab/ad braced) are two layouts
of one engine, :class:`ExoModule`. The maps are closed forms written by hand (no library solves
these loops), written once, component by component, and evaluated either with :mod:`math` (one
configuration, the fast path) or with numpy (``(N, n)`` batches).

Conventions (DESIGN.md): exo angles are zero when the finger is straight and positive in the
direction that flexes (or abducts) the finger, so ∂θ_f/∂θ_exo has a positive diagonal on the
joints a loop drives. Finger vectors hold every joint of the finger (``hand.urdf`` order);
joints a module does not drive are *held* (the thumb's braced MCP ab/ad: its value must equal
the brace). A mirrored (left) hand has the same angle maps; only positions mirror.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from types import SimpleNamespace
from typing import NamedTuple

import numpy as np

from .._validate import as_batch, as_vector, check_dataclass, positive
from ..errors import AssemblyError, InvalidInputError, SingularityError
from ..hand.finger import Finger
from .linkage import FourBar, SliderCrank, _wrap_float
from .linkage import _wrap as wrap_angle  # unchecked: internal values (NaN in masked scans)

__all__ = [
    "DEFAULT_MAX_CONDITION",
    "INDEX_GEOMETRY",
    "MIDDLE_GEOMETRY",
    "START_GEOMETRY",
    "THUMB_GEOMETRY",
    "THUMB_START_GEOMETRY",
    "BuiltFingerExo",
    "ExoGeometry",
    "ExoModule",
    "ExoState",
    "FingerExo",
    "ScanResult",
    "ReducedFingerExo",
    "ThumbExo",
    "ThumbExoGeometry",
    "maestro_module",
]

# Above this condition number of the interaction Jacobian the torque maps raise instead of
# returning torques amplified by a loop near toggle. Over the fitted modules' covered ROM the
# condition number stays below 50 (see `exohand exo rom`).
DEFAULT_MAX_CONDITION = 1e3


def _length(default):
    return field(default=default, metadata={"fit": "length"})


def _angle(default):
    return field(default=default, metadata={"fit": "angle"})


@dataclass(frozen=True)
class ExoGeometry:
    """Dimensions of an index or middle finger module [m, rad], in the finger's flexion plane.

    Coordinates: the MCP loop in the finger base frame at zero ab/ad (A, the finger MCP, at
    the origin; x distal, y palmar — the exo is dorsal, at negative y); the PIP loop in the
    proximal-phalanx frame (PIP joint at (L₁, 0)); the DIP loop in the middle-phalanx frame
    (DIP joint at (L₂, 0)).

    Attributes
    ----------
    mcp_pivot : tuple of float
        Exo MCP pivot B relative to the finger MCP [m].
    crank : float
        Crank length |BC| [m].
    rail_offset : float
        Dorsal offset c₁ of the slider rail from the proximal phalanx axis [m].
    pip_links : tuple of float
        PIP four-bar: exo input link (on the slider, from C), coupler, output link (on the
        middle phalanx, from the PIP joint) [m].
    pip_attachment : float
        Angle of the PIP output link in the middle-phalanx frame [rad].
    dip_pivot : tuple of float
        Exo DIP joint G in the middle-phalanx frame [m].
    dip_links : tuple of float
        DIP four-bar: exo input link (from G), coupler, output link (on the distal phalanx,
        from the DIP joint) [m].
    dip_attachment : float
        Angle of the DIP output link in the distal-phalanx frame [rad].
    slide_range : tuple of float
        Travel of the slider along the rail [m].
    """

    mcp_pivot: tuple[float, float] = _length((-0.018, -0.030))
    crank: float = _length(0.060)
    rail_offset: float = _length(0.015)
    pip_links: tuple[float, float, float] = _length((0.018, 0.020, 0.014))
    pip_attachment: float = _angle(math.radians(-80.0))
    dip_pivot: tuple[float, float] = _length((0.008, -0.012))
    dip_links: tuple[float, float, float] = _length((0.012, 0.020, 0.010))
    dip_attachment: float = _angle(math.radians(-80.0))
    slide_range: tuple[float, float] = (0.005, 0.060)

    def __post_init__(self):
        check_dataclass(self, positive_fields=("crank", "pip_links", "dip_links"),
                        ordered_fields=("slide_range",),
                        sizes={"mcp_pivot": 2, "pip_links": 3, "dip_pivot": 2, "dip_links": 3,
                               "slide_range": 2})

    def _layout(self) -> _Layout:
        return _Layout(
            rail=_Rail("mcp", (0, 1), (0, 1), self.mcp_pivot, self.crank, self.rail_offset,
                       self.slide_range),
            quads=(_Quad("pip", 2, 2, self.pip_links, self.pip_attachment, None),
                   _Quad("dip", 3, 3, self.dip_links, self.dip_attachment, self.dip_pivot)),
            held=())


@dataclass(frozen=True)
class ThumbExoGeometry:
    """Dimensions of the thumb module [m, rad] (our design, [M]; see :class:`ThumbExo`).

    Coordinates: the CMC loop in the thumb base frame at zero CMC ab/ad (the CMC at the
    origin, x along the metacarpal, y palmar; the exo dorsal, at negative y); the MCP loop in
    the frame of the braced MCP knuckle (MCP joint at the origin); the IP loop in the
    proximal-phalanx frame (IP joint at (L_proximal, 0)).

    Attributes
    ----------
    cmc_pivot : tuple of float
        Exo CMC pivot B relative to the CMC [m].
    crank : float
        Crank length |BC| [m].
    rail_offset : float
        Dorsal offset of the slider rail from the metacarpal axis [m].
    mcp_pivot : tuple of float
        Exo MCP joint G in the braced knuckle frame [m] (on a bracket of the braced segment).
    mcp_links : tuple of float
        MCP four-bar: exo input link, coupler, output link (on the proximal phalanx) [m].
    mcp_attachment : float
        Angle of the MCP output link in the proximal-phalanx frame [rad].
    ip_pivot : tuple of float
        Exo IP joint in the proximal-phalanx frame [m].
    ip_links : tuple of float
        IP four-bar: exo input link, coupler, output link (on the distal phalanx) [m].
    ip_attachment : float
        Angle of the IP output link in the distal-phalanx frame [rad].
    slide_range : tuple of float
        Travel of the slider along the metacarpal rail [m].
    """

    cmc_pivot: tuple[float, float] = _length((-0.020, -0.030))
    crank: float = _length(0.060)
    rail_offset: float = _length(0.016)
    mcp_pivot: tuple[float, float] = _length((-0.012, -0.014))
    mcp_links: tuple[float, float, float] = _length((0.014, 0.022, 0.012))
    mcp_attachment: float = _angle(math.radians(-80.0))
    ip_pivot: tuple[float, float] = _length((0.026, -0.014))
    ip_links: tuple[float, float, float] = _length((0.013, 0.022, 0.011))
    ip_attachment: float = _angle(math.radians(-80.0))
    slide_range: tuple[float, float] = (0.005, 0.065)

    def __post_init__(self):
        check_dataclass(self, positive_fields=("crank", "mcp_links", "ip_links"),
                        ordered_fields=("slide_range",),
                        sizes={"cmc_pivot": 2, "mcp_pivot": 2, "mcp_links": 3, "ip_pivot": 2,
                               "ip_links": 3, "slide_range": 2})

    def _layout(self) -> _Layout:
        return _Layout(
            rail=_Rail("cmc", (0, 1), (0, 1), self.cmc_pivot, self.crank, self.rail_offset,
                       self.slide_range),
            quads=(_Quad("mcp", 3, 2, self.mcp_links, self.mcp_attachment, self.mcp_pivot),
                   _Quad("ip", 4, 3, self.ip_links, self.ip_attachment, self.ip_pivot)),
            held=(2,))


# Where every fit starts, documented so that `exohand exo fit` regenerates the shipped
# geometries (tests/test_rom.py does): the Maestro research code's crank (≈60-75 mm) and rail
# offset (15 mm) with the pivot moved to where the slider stays on a 46.6 mm proximal phalanx,
# and PIP/DIP four-bars sized to the default finger. (The published set, a1 = 37.75 mm,
# b1 = 75 mm, puts the slider 49-98 mm along the phalanx, off its end, so it cannot be used as
# it is.) The thumb start is the same family sized to the thumb (our design).
START_GEOMETRY = ExoGeometry()
THUMB_START_GEOMETRY = ThumbExoGeometry()

# The shipped defaults: exohand.exo.rom.regenerate(name, finger) — fit_geometry(finger of the
# default hand, **exohand.exo.rom.FIT_SETTINGS[name]) from the start above, rounded to 0.1 mm and
# 0.1°. ROM coverage 98.6 % (index), 96.3 % (middle), 100 % (thumb); the motors reach the
# covered ROM at zero torque over 99.5 %, 95.8 % and 100 % of it (the fit penalises exo travel
# past the motors' reach on its coarse grid); the exo-to-finger angle gains are near 1.1-2.2
# (a module fitted on coverage alone reached gains of 4, which multiply every exo angle error
# at the finger). `exohand exo fit --finger NAME` reruns it.
INDEX_GEOMETRY = ExoGeometry(
    mcp_pivot=(-0.0234, -0.0189), crank=0.0582, rail_offset=0.0143,
    pip_links=(0.0244, 0.0289, 0.0105), pip_attachment=math.radians(-59.7),
    dip_pivot=(0.008, -0.0114), dip_links=(0.0104, 0.0271, 0.0097),
    dip_attachment=math.radians(-76.4))
MIDDLE_GEOMETRY = ExoGeometry(
    mcp_pivot=(-0.0184, -0.0211), crank=0.0534, rail_offset=0.0138,
    pip_links=(0.0237, 0.029, 0.0095), pip_attachment=math.radians(-70.6),
    dip_pivot=(0.0089, -0.0106), dip_links=(0.017, 0.018, 0.0089),
    dip_attachment=math.radians(-83.5))
THUMB_GEOMETRY = ThumbExoGeometry(
    cmc_pivot=(-0.018, -0.0237), crank=0.0658, rail_offset=0.0151,
    mcp_pivot=(-0.0139, -0.0153), mcp_links=(0.0128, 0.0236, 0.0113),
    mcp_attachment=math.radians(-61.7), ip_pivot=(0.0192, -0.0144),
    ip_links=(0.0114, 0.0224, 0.0106), ip_attachment=math.radians(-82.0))
_GEOMETRIES: dict[str, ExoGeometry | ThumbExoGeometry] = {
    "index": INDEX_GEOMETRY, "middle": MIDDLE_GEOMETRY, "thumb": THUMB_GEOMETRY}


class _Rail(NamedTuple):
    """The spatial slider-crank: its loop name, finger and exo indices (ab/ad, f/e), sizes."""

    loop: str
    joints: tuple[int, int]
    exo: tuple[int, int]
    pivot: tuple[float, float]
    crank: float
    offset: float
    slide_range: tuple[float, float]


class _Quad(NamedTuple):
    """A four-bar driving finger joint ``joint`` from exo joint ``exo``.

    ``pivot`` is the exo input joint in the frame of the segment before the driven joint, or
    None when it rides on the rail's slider (the ground side then changes with the slide).
    """

    loop: str
    joint: int
    exo: int
    links: tuple[float, float, float]
    attachment: float
    pivot: tuple[float, float] | None


class _Layout(NamedTuple):
    rail: _Rail
    quads: tuple[_Quad, ...]
    held: tuple[int, ...]


@dataclass(frozen=True)
class _QuadConstants:
    """Derived constants of one four-bar: assembly, zero offsets and sign."""

    fourbar: FourBar = field(repr=False)
    joint_x: float  # the driven joint's x in the ground frame [m]
    ground: tuple[float, float] | None  # fixed (d, gamma), or None on the slider
    zero: float  # input link angle at exo zero [rad]
    coupler_zero: float  # coupler angle relative to the input link at exo zero [rad]
    sign: float  # +1 or -1: exo positive flexes the finger


@dataclass(frozen=True)
class _Constants:
    psi0: float  # crank angle at exo zero [rad]
    slide0: float  # slide at exo zero [m] (the URDF slide joint's zero)
    quads: tuple[_QuadConstants, ...]


class ExoState(NamedTuple):
    """Every angle and length of the closed loops at one exo configuration (or a batch).

    Attributes
    ----------
    qf : ndarray, shape (n,) or (N, n)
        Finger angles [rad] (every joint of the finger).
    qe : ndarray, shape (m,) or (N, m)
        Exo angles [rad].
    slide : float or ndarray
        Slider position along the rail [m].
    couplers : ndarray, shape (k,) or (N, k)
        Coupler joint angles of the four-bars, zero at the straight finger [rad] (the passive
        joints ``<finger>_exo_<loop>_coupler``).
    transmission : ndarray, shape (k + 1,) or (N, k + 1)
        Transmission angles of the rail loop and the four-bars [rad], in :attr:`ExoModule.loops`
        order.
    crank_tip : ndarray, shape (3,) or (N, 3)
        Crank tip C in the finger base frame of a right hand [m].
    """

    qf: np.ndarray
    qe: np.ndarray
    slide: float | np.ndarray
    couplers: np.ndarray
    transmission: np.ndarray
    crank_tip: np.ndarray


class ScanResult(NamedTuple):
    """Result of :meth:`ExoModule.scan` over N finger postures.

    Attributes
    ----------
    qe : ndarray, shape (N, m)
        Exo angles [rad]; NaN where a loop cannot close.
    failed : ndarray of str, shape (N,)
        The first loop that cannot close at each posture ("" where all close).
    transmission : ndarray, shape (N, k)
        Transmission angles [rad] in :attr:`ExoModule.loops` order (NaN where not closed).
    slide : ndarray, shape (N,)
        Slider position [m].
    """

    qe: np.ndarray
    failed: np.ndarray
    transmission: np.ndarray
    slide: np.ndarray


class _Raw(NamedTuple):
    """Component-wise loop solution (floats, or (N,) arrays)."""

    qf: list
    slide: object
    cx: object
    cy: object
    cz: object
    beta: object
    psi: object
    mu_rail: object
    poses: list


def _first(mask) -> int | None:
    """Index of the first True in a bool or a bool array (None if none)."""
    if isinstance(mask, (bool, np.bool_)):
        return 0 if mask else None
    hits = np.flatnonzero(mask)
    return int(hits[0]) if hits.size else None


# The same formulas run on floats (math: a few µs) or on (N,) arrays (numpy).
_MATH = SimpleNamespace(cos=math.cos, sin=math.sin, atan2=math.atan2, hypot=math.hypot,
                        sqrt=math.sqrt, asin=lambda x: math.asin(max(-1.0, min(1.0, x))))
_NUMPY = SimpleNamespace(cos=np.cos, sin=np.sin, atan2=np.arctan2, hypot=np.hypot,
                         sqrt=np.sqrt, asin=lambda x: np.arcsin(np.clip(x, -1.0, 1.0)))


class ExoModule:
    """A finger (or the thumb) wearing an exo module: exo ↔ finger angles, Jacobian, torques.

    The common engine of :class:`FingerExo` and :class:`ThumbExo`; build modules through those
    (or :func:`maestro_module`).

    Parameters
    ----------
    finger : Finger
        The finger wearing the module, in its own base frame.
    geometry : ExoGeometry or ThumbExoGeometry
        Module dimensions.
    held : dict of int to float, optional
        Values of finger joints the module holds (the thumb's brace) [rad]; in the module's
        URDF (:mod:`exohand.exo.urdf`) each is a ``fixed`` joint at that value.
    name : str, optional
        Name used in messages (default the finger's).
    """

    def __init__(self, finger: Finger, geometry, *, held: dict[int, float] | None = None,
                 name: str | None = None):
        if not isinstance(finger, Finger):
            raise InvalidInputError(f"finger must be an exohand.Finger, got {finger!r}")
        self._finger = finger
        self._g = geometry
        self._name = name or finger.name
        layout = geometry._layout()
        self._layout = layout
        self._rail = layout.rail
        self._quads = layout.quads
        self._nf, self._ne = finger.nq, 2 + len(layout.quads)
        held = dict(held or {})
        if set(held) != set(layout.held):
            raise InvalidInputError(
                f"{type(self).__name__} holds finger joints {layout.held}, got {sorted(held)}")
        self._held = {i: float(held[i]) for i in layout.held}
        _check_structure(finger, layout, type(self).__name__)
        # The finger joints the exo drives, in exo order (square block of the Jacobian).
        self._driven = (*layout.rail.joints, *(q.joint for q in layout.quads))
        self._coupling = np.zeros((self._nf, self._ne))
        for e, i in enumerate(self._driven):
            self._coupling[i, e] = 1.0
        t = finger._chain.t
        r = layout.rail
        self._slider_crank = SliderCrank(r.pivot, r.crank, r.offset,
                                         name=f"{r.loop} loop of '{self._name}'")
        self._k = self._derive(t)

    # ------------------------------------------------------------------ properties
    @property
    def finger(self) -> Finger:
        """The finger this module is strapped to."""
        return self._finger

    @property
    def geometry(self):
        """Module dimensions."""
        return self._g

    @property
    def name(self) -> str:
        """Name used in error messages (the finger's)."""
        return self._name

    @property
    def loops(self) -> tuple[str, ...]:
        """Loop names: the rail loop, then the four-bars (``("mcp", "pip", "dip")``)."""
        return (self._rail.loop, *(q.loop for q in self._quads))

    @property
    def finger_joint_names(self) -> tuple[str, ...]:
        """Every joint of the finger, in ``hand.urdf`` order (the finger vector)."""
        return self._finger.joint_names

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Exo joint names, ordered like the exo vector (each after the finger joint it drives)."""
        f = self._finger.name
        names = self._finger.joint_names
        return tuple(f"{f}_exo_" + names[i].removeprefix(f"{f}_") for i in self._driven)

    @property
    def passive_joint_names(self) -> tuple[str, ...]:
        """The module's passive joints: the slide and the four-bar couplers."""
        f = self._finger.name
        return (f"{f}_exo_{self._rail.loop}_slide",
                *(f"{f}_exo_{q.loop}_coupler" for q in self._quads))

    @property
    def held(self) -> dict[str, float]:
        """Finger joints the module holds and their values [rad] (the thumb's brace)."""
        names = self._finger.joint_names
        return {names[i]: v for i, v in self._held.items()}

    @property
    def driven(self) -> tuple[int, ...]:
        """Indices (in the finger vector) of the finger joints the exo joints drive."""
        return self._driven

    @property
    def coupling(self) -> np.ndarray:
        """C (n_finger × n_exo): δθ_f = C δθ_driven (held joints do not move) [-]."""
        return self._coupling.copy()

    @property
    def layout(self) -> _Layout:
        """The loops as data: the rail loop, the four-bars and the held joints."""
        return self._layout

    @property
    def loop_constants(self) -> _Constants:
        """Zero offsets, signs and four-bars derived from the geometry (for the URDF writer)."""
        return self._k

    def __repr__(self) -> str:
        held = f", held={self.held}" if self._held else ""
        return f"{type(self).__name__}(finger={self._finger.name!r}{held}, geometry={self._g!r})"

    # ------------------------------------------------------------------ maps
    def finger_angles(self, qe: np.ndarray) -> np.ndarray:
        """Finger angles for exo angles (the forward loop closure), (n,) or (N, n) [rad].

        Raises
        ------
        AssemblyError
            Where a loop cannot close; the message names the finger and the loop.
        """
        qb, single = as_batch(qe, self._ne, "qe", "rad")
        if single:
            return np.array(self._forward(qb[0].tolist(), _MATH).qf)
        return np.stack(self._forward(list(qb.T), _NUMPY).qf, axis=1)

    def exo_angles(self, qf: np.ndarray) -> np.ndarray:
        """Exo angles that hold the finger at ``qf`` (the inverse loop closure) [rad].

        Raises
        ------
        AssemblyError
            Where a loop cannot close at these finger angles; the message names the loop.
        InvalidInputError
            If a held joint (the thumb's brace) is not at its held value.
        """
        qb, single = as_batch(qf, self._nf, "qf", "rad")
        self._check_held(qb)
        if single:
            return np.array(self._inverse(qb[0].tolist(), _MATH)[0])
        return np.stack(self._inverse(list(qb.T), _NUMPY)[0], axis=1)

    def finger_angles_and_jacobian(self, qe: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Finger angles (n,) and ∂θ_f/∂θ_exo (n, m) for one exo configuration, in one pass."""
        qv = as_vector(qe, self._ne, "qe", "rad")
        raw = self._forward(qv.tolist(), _MATH)
        return np.array(raw.qf), self._jacobian_matrix(self._jacobian_raw(raw, _MATH))

    def exo_angles_and_jacobian(self, qf: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Exo angles for one finger posture and the interaction Jacobian there, in one pass.

        Parameters
        ----------
        qf : array_like, shape (n,)
            Finger angles [rad].

        Returns
        -------
        tuple of ndarray
            Exo angles (m,) [rad] and ∂θ_f/∂θ_exo (n, m), as :meth:`exo_angles` and
            :meth:`jacobian` give them, without solving the loops twice.
        """
        qv = as_vector(qf, self._nf, "qf", "rad")
        ql = qv.tolist()
        for i, v in self._held.items():  # (the batch check below gives the message)
            if abs(ql[i] - v) > 1e-12:
                self._check_held(qv[None])
        qe, flat = self._inverse_jacobian_float(ql)
        return np.array(qe), np.array(flat).reshape(self._nf, self._ne)

    def state(self, qe: np.ndarray) -> ExoState:
        """Every loop variable at exo angles ``qe`` (finger angles, slide, couplers, μ)."""
        qb, single = as_batch(qe, self._ne, "qe", "rad")
        ops = _MATH if single else _NUMPY
        r = self._forward(qb[0].tolist() if single else list(qb.T), ops)
        couplers = [wrap_angle(p.coupler - p.input - k.coupler_zero)
                    for p, k in zip(r.poses, self._k.quads, strict=True)]
        mu = [r.mu_rail, *(p.transmission for p in r.poses)]
        if single:  # plain floats: the arrays built directly (the same values, 10× faster)
            return ExoState(np.array(r.qf, dtype=float), qb[0].copy(), float(r.slide),
                            np.array(couplers, dtype=float), np.array(mu, dtype=float),
                            np.array([r.cx, r.cy, r.cz], dtype=float))
        n = qb.shape[0]

        def cols(values):
            return np.stack([np.broadcast_to(np.asarray(v, dtype=float), (n,)) for v in values],
                            axis=1)

        qf, cpl, tr = cols(r.qf), cols(couplers), cols(mu)
        tip = cols([r.cx, r.cy, r.cz])
        return ExoState(qf, qb.copy(), np.asarray(r.slide, dtype=float), cpl, tr, tip)

    def urdf_configuration(self, qe: np.ndarray) -> dict[str, float | np.ndarray]:
        """Positions of every joint of the module's URDF at exo angles ``qe``, by name.

        Finger joints, the exo joints, the slide [m, from its zero at the straight finger]
        and the couplers: the closed-form solution, at which the URDF's closing frames meet.
        A joint the module holds (:attr:`held`: the thumb's brace) is a ``fixed`` joint of the
        URDF, so it is not among them; :meth:`finger_angles_from_urdf` maps back.
        """
        st = self.state(qe)
        values = {name: v for name, v in zip(self.finger_joint_names,
                                             np.moveaxis(st.qf, -1, 0), strict=True)
                  if name not in self.held}
        values.update(zip(self.joint_names, np.moveaxis(st.qe, -1, 0), strict=True))
        slide, *couplers = self.passive_joint_names
        values[slide] = st.slide - self._k.slide0
        values.update(zip(couplers, np.moveaxis(st.couplers, -1, 0), strict=True))
        return {k: (float(v) if np.ndim(v) == 0 else v) for k, v in values.items()}

    @property
    def urdf_joint_names(self) -> tuple[str, ...]:
        """The joints :meth:`urdf_configuration` gives, in :meth:`urdf_values`' order."""
        slide, *couplers = self.passive_joint_names
        return (tuple(n for n in self.finger_joint_names if n not in self.held)
                + tuple(self.joint_names) + (slide, *couplers))

    def urdf_values(self, qe) -> list[float]:
        """:meth:`urdf_configuration` of one exo vector, as plain floats in a fixed order.

        In :attr:`urdf_joint_names` order: the forward closed form once, no loop-state record.
        The same formulas as :meth:`urdf_configuration`'s single path (a test compares them),
        for callers that evaluate many single configurations (central differences:
        ``control.grasp.ExoLinksWeight``).

        Parameters
        ----------
        qe : array_like, shape (m,)
            Exo angles [rad].
        """
        ql = as_vector(qe, self._ne, "qe", "rad").tolist()
        r = self._forward(ql, _MATH)
        out = [v for i, v in enumerate(r.qf) if i not in self._held]
        out += ql
        out.append(float(r.slide) - self._k.slide0)
        out += [_wrap_float(p.coupler - p.input - kq.coupler_zero)
                for p, kq in zip(r.poses, self._k.quads, strict=True)]
        return out

    def finger_angles_from_urdf(self, values) -> np.ndarray:
        """The finger vector from the module's URDF joint values by name [rad].

        The way back from a URDF configuration (e.g. :meth:`ClosedLoopModel.values
        <exohand.exo.loops.ClosedLoopModel.values>` after a closure): every finger joint in
        ``hand.urdf`` order, a held joint — ``fixed`` in the exo URDF, so absent from
        ``values`` — at its held value (the thumb's brace).

        Parameters
        ----------
        values : mapping of str to float or ndarray
            Joint values by name (other joints of the URDF are ignored).

        Returns
        -------
        numpy.ndarray, shape (n,) or (N, n)
            Finger angles [rad].

        Raises
        ------
        InvalidInputError
            If a finger joint the module does not hold is missing from ``values``.
        """
        if not isinstance(values, Mapping):
            raise InvalidInputError(f"values must be a mapping of joint name to value, got "
                                    f"{type(values).__name__}")
        missing = [n for n in self.finger_joint_names if n not in values and n not in self.held]
        if missing:
            raise InvalidInputError(f"values lacks finger joints {missing} of '{self._name}'")
        held = self.held
        cols = [np.asarray(held[n] if n in held else values[n], dtype=float)
                for n in self.finger_joint_names]
        shape = np.broadcast_shapes(*(c.shape for c in cols))
        return np.stack([np.broadcast_to(c, shape) for c in cols], axis=-1).copy()

    def slide(self, qe: np.ndarray) -> float | np.ndarray:
        """Slider position along the rail [m] for exo angles ``qe``."""
        return self.state(qe).slide

    def transmission_angles(self, qf: np.ndarray) -> np.ndarray:
        """Transmission angles of the loops at finger angles ``qf`` [rad], in :attr:`loops` order.

        Returns (k,) or (N, k); 90° is ideal (see :mod:`exohand.exo.linkage`).
        """
        return self.state(self.exo_angles(qf)).transmission

    def jacobian(self, qe: np.ndarray) -> np.ndarray:
        """Interaction Jacobian ∂θ_f/∂θ_exo (seed Eq. 5), (n, m) or (N, n, m).

        Analytic, by implicit differentiation of the loop equations; rows of held joints are 0.
        """
        qb, single = as_batch(qe, self._ne, "qe", "rad")
        if single:
            raw = self._forward(qb[0].tolist(), _MATH)
            return self._jacobian_matrix(self._jacobian_raw(raw, _MATH))
        raw = self._forward(list(qb.T), _NUMPY)
        return self._jacobian_matrix(self._jacobian_raw(raw, _NUMPY), n=qb.shape[0])

    def condition(self, qe: np.ndarray) -> float | np.ndarray:
        """Condition number (2-norm) of the square block that the exo joints drive."""
        J = self.jacobian(qe)
        block = J[..., list(self._driven), :]
        return float(np.linalg.cond(block)) if J.ndim == 2 else np.linalg.cond(block)

    def finger_torques(self, qe: np.ndarray, tau_exo: np.ndarray, *,
                       max_condition: float = DEFAULT_MAX_CONDITION) -> np.ndarray:
        """Finger joint torques produced by exo joint torques, τ_f = J⁻ᵀ τ_exo (seed Eq. 6).

        The exo's torque reaches the driven joints only; a held joint (the thumb's brace)
        gets 0 here — the brace reacts whatever torque the finger puts on it.

        Parameters
        ----------
        qe : array_like, shape (m,) or (N, m)
            Exo angles [rad].
        tau_exo : array_like, shape (m,) or (N, m)
            Exo joint torques [N·m], positive in the exo angles' positive direction.
        max_condition : float
            Largest allowed condition number of the driven block of the Jacobian.

        Returns
        -------
        numpy.ndarray, shape (n,) or (N, n)
            Finger joint torques [N·m].

        Raises
        ------
        SingularityError
            If the Jacobian's condition number exceeds ``max_condition`` (a loop near toggle
            would turn small exo torques into huge finger torques).
        """
        max_condition = positive(max_condition, "max_condition")
        J = self.jacobian(qe)
        tau = _map_torques(J[..., list(self._driven), :], tau_exo, "tau_exo", owner=self._name,
                           max_condition=max_condition)
        out = np.zeros((*tau.shape[:-1], self._nf))
        out[..., list(self._driven)] = tau
        return out

    def exo_torques(self, qe: np.ndarray, tau_f: np.ndarray) -> np.ndarray:
        """Exo joint torques that produce finger torques ``tau_f``, τ_exo = Jᵀ τ_f [N·m].

        A held joint's torque (row 0 of J) is carried by the brace, not by the exo joints.
        """
        return _map_torques(self.jacobian(qe), tau_f, "tau_f", owner=self._name)

    def scan(self, qf: np.ndarray) -> ScanResult:
        """Where over a batch of finger postures the module works, without raising.

        For ROM coverage and geometry fits over thousands of postures: the inverse and the
        forward closed forms run once on the whole batch, NaN marking where a loop cannot
        close.

        Parameters
        ----------
        qf : array_like, shape (N, n)
            Finger angles [rad] (held joints at their held values).

        Returns
        -------
        ScanResult
        """
        qb, _ = as_batch(qf, self._nf, "qf", "rad")
        self._check_held(qb)
        with np.errstate(invalid="ignore"):
            qe_list, _ = self._inverse(list(qb.T), _NUMPY, masked=True)
            qe = np.stack([np.broadcast_to(v, (qb.shape[0],)) for v in qe_list], axis=1)
            r = self._forward(list(qe.T), _NUMPY, masked=True)
        failed = np.full(qb.shape[0], "", dtype=object)
        order = [(self._rail.loop, list(self._rail.exo))] + [(q.loop, [q.exo])
                                                            for q in self._quads]
        for loop, cols in order:
            bad = ~np.isfinite(qe[:, cols]).all(axis=1) & (failed == "")
            failed[bad] = loop
        mu = np.stack([np.broadcast_to(np.asarray(m, float), (qb.shape[0],))
                       for m in (r.mu_rail, *(p.transmission for p in r.poses))], axis=1)
        slide = np.broadcast_to(np.asarray(r.slide, float), (qb.shape[0],))
        return ScanResult(qe, failed.astype(str), mu, slide.copy())

    # ------------------------------------------------------------------ closed forms
    def _forward(self, qe: list, ops, *, masked: bool = False) -> _Raw:
        rail, k = self._rail, self._k
        beta = qe[rail.exo[0]]
        psi = k.psi0 + qe[rail.exo[1]]
        bx, by = rail.pivot
        # Crank tip C in the finger base frame (3D).
        cb = ops.cos(beta)
        cx = bx + rail.crank * cb * ops.cos(psi)
        cy = by + rail.crank * cb * ops.sin(psi)
        cz = rail.crank * ops.sin(beta)
        if masked:
            cx = np.where(cx > 0.0, cx, np.nan)
        bad = None if masked else _first(cx <= 0.0)
        if bad is not None:
            raise AssemblyError(
                f"{rail.loop} loop of '{self._name}': the crank tip is not distal of the finger's "
                f"{rail.loop.upper()} at exo ab/ad {_at(beta, bad):.6g} rad, exo "
                f"{rail.loop.upper()} {_at(qe[rail.exo[1]], bad):.6g} rad, so no finger ab/ad "
                "puts it in the flexion plane")
        qf: list = [None] * self._nf
        qf[rail.joints[0]] = ops.atan2(cz, cx)
        # In the flexion plane the loop is the planar offset inverted slider-crank.
        sc = self._slider_crank
        rail_from_point = sc._rail_from_point_masked if masked else sc.rail_from_point
        qf[rail.joints[1]], s, mu = rail_from_point(ops.hypot(cx, cz), cy)
        poses = []
        for quad, kq in zip(self._quads, k.quads, strict=True):
            d, gam = self._ground(kq, s, ops)
            solve = kq.fourbar._output_masked if masked else kq.fourbar.output
            pose = solve(kq.zero + kq.sign * qe[quad.exo], d=d, gamma=gam)
            qf[quad.joint] = wrap_angle(pose.output - quad.attachment)
            poses.append(pose)
        for i, v in self._held.items():
            qf[i] = v if ops is _MATH else np.full(np.shape(cx), v)
        return _Raw(qf, s, cx, cy, cz, beta, psi, mu, poses)

    def _inverse(self, qf: list, ops, *, masked: bool = False) -> tuple[list, _Raw]:
        """Exo angles for finger angles, and the loop state there (for the Jacobian).

        ``masked`` (numpy only): NaN where a loop cannot close instead of raising.
        """
        rail, k = self._rail, self._k
        psi, beta, s = self._rail_inverse(qf[rail.joints[0]], qf[rail.joints[1]], ops,
                                          masked=masked)
        qe: list = [None] * self._ne
        qe[rail.exo[0]] = beta
        qe[rail.exo[1]] = wrap_angle(psi - k.psi0)
        poses = []
        for quad, kq in zip(self._quads, k.quads, strict=True):
            d, gam = self._ground(kq, s, ops)
            theta = quad.attachment + qf[quad.joint]
            if ops is _MATH:  # floats from checked angles: no entry checks per loop
                pose = kq.fourbar._input_float(theta, d, gam)
            else:
                solve = kq.fourbar._input_masked if masked else kq.fourbar.input
                pose = solve(theta, d=d, gamma=gam)
            qe[quad.exo] = kq.sign * wrap_angle(pose.input - kq.zero)
            poses.append(pose)
        bx, by = rail.pivot
        cb = ops.cos(beta)
        cx = bx + rail.crank * cb * ops.cos(psi)
        cy = by + rail.crank * cb * ops.sin(psi)
        cz = rail.crank * ops.sin(beta)
        return qe, _Raw(list(qf), s, cx, cy, cz, beta, psi, None, poses)

    def _inverse_jacobian_float(self, qf: list) -> tuple[list, list]:
        """:meth:`_inverse` then :meth:`_jacobian_raw` for one posture of plain floats.

        The same formulas in the same order (the same numbers, bit for bit: a test compares
        them), fused for the single posture the grasp's torque rows need: no ops table, no
        loop-state record, the Jacobian as a flat row-major list (n × m). The same errors.
        """
        cos, sin, atan2 = math.cos, math.sin, math.atan2
        rail, k, ne = self._rail, self._k, self._ne
        ia, im = rail.joints
        ea, em = rail.exo
        # the rail loop (_rail_inverse)
        bx, by = rail.pivot
        c1, b1 = rail.offset, rail.crank
        abad, flex = qf[ia], qf[im]
        ca, sa, cm, sm = cos(abad), sin(abad), cos(flex), sin(flex)
        xpx, xpy, xpz = ca * cm, sm, sa * cm
        ypx, ypy, ypz = -ca * sm, cm, -sa * sm
        wx, wy, wz = c1 * ypx + bx, c1 * ypy + by, c1 * ypz
        xw = xpx * wx + xpy * wy + xpz * wz
        disc = xw * xw - (wx * wx + wy * wy + wz * wz) + b1 * b1
        if disc < 0.0:
            raise AssemblyError(
                f"{rail.loop} loop of '{self._name}': the crank cannot reach the rail at finger "
                f"ab/ad {abad:.6g} rad, {rail.loop.upper()} {flex:.6g} rad")
        s = xw + math.sqrt(disc)
        vx = (s * xpx - c1 * ypx - bx) / b1
        vy = (s * xpy - c1 * ypy - by) / b1
        vz = (s * xpz - c1 * ypz) / b1
        psi, beta = atan2(vy, vx), math.asin(max(-1.0, min(1.0, vz)))
        qe = [0.0] * ne
        qe[ea] = beta
        qe[em] = _wrap_float(psi - k.psi0)
        poses = []
        for quad, kq in zip(self._quads, k.quads, strict=True):
            if kq.ground is not None:
                d, gam = kq.ground
            else:  # on the slider (_ground)
                d, gam = math.hypot(kq.joint_x - s, c1), atan2(c1, kq.joint_x - s)
            pose = kq.fourbar._input_output_float(quad.attachment + qf[quad.joint], d, gam)
            qe[quad.exo] = kq.sign * _wrap_float(pose[0] - kq.zero)
            poses.append(pose)
        cb = cos(beta)
        sp, cp = sin(psi), cos(psi)
        cx = bx + b1 * cb * cp
        cy = by + b1 * cb * sp
        cz = b1 * sin(beta)
        # the Jacobian (_jacobian_raw): the rail, then the four-bars
        col_a = (-cz, 0.0 * cx, cx)
        col_m = (-ca * cy, ca * cx + sa * cz, -sa * cy)
        col_s = (ca * cm, sm, sa * cm)
        sb = sin(beta)
        rhs_beta = (-b1 * sb * cp, -b1 * sb * sp, b1 * cb)
        rhs_psi = (-b1 * cb * sp, b1 * cb * cp, 0.0 * cp)
        da_b, dm_b, ds_b = _solve3(col_a, col_m, col_s, rhs_beta)
        da_p, dm_p, ds_p = _solve3(col_a, col_m, col_s, rhs_psi)
        J = [0.0] * (self._nf * ne)
        J[ia * ne + ea], J[ia * ne + em], J[im * ne + ea], J[im * ne + em] = (da_b, da_p,
                                                                              dm_b, dm_p)
        for quad, kq, pose in zip(self._quads, k.quads, poses, strict=True):
            a, _, c = quad.links
            ox, oy = (s, -c1) if quad.pivot is None else quad.pivot
            s2, c2 = sin(pose[0]), cos(pose[0])
            s4, c4 = sin(pose[1]), cos(pose[1])
            vx = kq.joint_x + c * c4 - ox - a * c2
            vy = c * s4 - oy - a * s2
            g4 = c * (-vx * s4 + vy * c4)
            g2 = -a * (-vx * s2 + vy * c2)
            row = quad.joint * ne
            J[row + quad.exo] = -g2 / g4 * kq.sign
            if quad.pivot is None:  # the ground side moves with the slide
                dth_ds = vx / g4
                J[row + ea] = dth_ds * ds_b
                J[row + em] = dth_ds * ds_p
        return qe, J

    def _ground(self, kq: _QuadConstants, s, ops):
        """Ground side (length, direction) of a four-bar: fixed, or from the slider."""
        if kq.ground is not None:
            return kq.ground
        c1 = self._rail.offset
        return ops.hypot(kq.joint_x - s, c1), ops.atan2(c1, kq.joint_x - s)

    def _rail_inverse(self, abad, flex, ops, *, masked: bool = False):
        """Crank angles (ψ, β) and slide s that put the rail at finger angles (abad, flex)."""
        rail = self._rail
        bx, by = rail.pivot
        c1, b1 = rail.offset, rail.crank
        ca, sa, cm, sm = ops.cos(abad), ops.sin(abad), ops.cos(flex), ops.sin(flex)
        # Rail direction x_p and palmar normal y_p of the first segment, in the base frame.
        xpx, xpy, xpz = ca * cm, sm, sa * cm
        ypx, ypy, ypz = -ca * sm, cm, -sa * sm
        wx, wy, wz = c1 * ypx + bx, c1 * ypy + by, c1 * ypz
        xw = xpx * wx + xpy * wy + xpz * wz
        disc = xw * xw - (wx * wx + wy * wy + wz * wz) + b1 * b1
        if masked:
            disc = np.where(disc < 0.0, np.nan, disc)
        bad = None if masked else _first(disc < 0.0)
        if bad is not None:
            raise AssemblyError(
                f"{rail.loop} loop of '{self._name}': the crank cannot reach the rail at finger "
                f"ab/ad {_at(abad, bad):.6g} rad, {rail.loop.upper()} {_at(flex, bad):.6g} rad")
        s = xw + ops.sqrt(disc)  # the distal intersection of the crank sphere with the rail
        vx = (s * xpx - c1 * ypx - bx) / b1
        vy = (s * xpy - c1 * ypy - by) / b1
        vz = (s * xpz - c1 * ypz) / b1
        return ops.atan2(vy, vx), ops.asin(vz), s

    def _jacobian_raw(self, r: _Raw, ops) -> dict[tuple[int, int], object]:
        """Non-zero entries (finger index, exo index) of ∂θ_f/∂θ_exo from a solved state."""
        rail = self._rail
        b1 = rail.crank
        ia, im = rail.joints
        ea, em = rail.exo
        # Rail: C_finger(abad, flex, s) = C_exo(beta, psi). Columns of ∂C_finger/∂(abad,
        # flex, s): ω_abad × C with ω_abad = -y; ω_flex × C with ω_flex = (-sin abad, 0,
        # cos abad); x_p.
        abad, flex = r.qf[ia], r.qf[im]
        ca, sa, cm, sm = ops.cos(abad), ops.sin(abad), ops.cos(flex), ops.sin(flex)
        cx, cy, cz = r.cx, r.cy, r.cz
        col_a = (-cz, 0.0 * cx, cx)
        col_m = (-ca * cy, ca * cx + sa * cz, -sa * cy)
        col_s = (ca * cm, sm, sa * cm)
        sb, cbt, sp, cp = ops.sin(r.beta), ops.cos(r.beta), ops.sin(r.psi), ops.cos(r.psi)
        rhs_beta = (-b1 * sb * cp, -b1 * sb * sp, b1 * cbt)
        rhs_psi = (-b1 * cbt * sp, b1 * cbt * cp, 0.0 * cp)
        da_b, dm_b, ds_b = _solve3(col_a, col_m, col_s, rhs_beta)
        da_p, dm_p, ds_p = _solve3(col_a, col_m, col_s, rhs_psi)
        out = {(ia, ea): da_b, (ia, em): da_p, (im, ea): dm_b, (im, em): dm_p}
        # Four-bars: |O4 + c u4 − O2 − a u2|² = b², O4 = (x_joint, 0), O2 the input pivot.
        for quad, kq, pose in zip(self._quads, self._k.quads, r.poses, strict=True):
            a, _, c = quad.links
            ox, oy = (r.slide, -rail.offset) if quad.pivot is None else quad.pivot
            s2, c2 = ops.sin(pose.input), ops.cos(pose.input)
            s4, c4 = ops.sin(pose.output), ops.cos(pose.output)
            vx = kq.joint_x + c * c4 - ox - a * c2
            vy = c * s4 - oy - a * s2
            g4 = c * (-vx * s4 + vy * c4)
            g2 = -a * (-vx * s2 + vy * c2)
            out[(quad.joint, quad.exo)] = -g2 / g4 * kq.sign
            if quad.pivot is None:  # the ground side moves with the slide
                dth_ds = vx / g4
                out[(quad.joint, ea)] = dth_ds * ds_b
                out[(quad.joint, em)] = dth_ds * ds_p
        return out

    def _jacobian_matrix(self, entries: dict, n: int | None = None) -> np.ndarray:
        if n is None:  # floats: fill a flat list (no numpy item writes), then one array
            ne = self._ne
            flat = [0.0] * (self._nf * ne)
            for (i, j), v in entries.items():
                flat[i * ne + j] = v
            return np.array(flat).reshape(self._nf, ne)
        J = np.zeros((n, self._nf, self._ne))
        for (i, j), v in entries.items():
            J[:, i, j] = v
        return J

    def _check_held(self, qb: np.ndarray) -> None:
        for i, v in self._held.items():
            off = np.abs(qb[:, i] - v)
            if np.any(off > 1e-12):
                row = int(np.argmax(off))
                raise InvalidInputError(
                    f"{self._finger.joint_names[i]} = {qb[row, i]:.6g} rad is held by the "
                    f"'{self._name}' module at {v:.6g} rad (its brace); qf must carry that value")

    # ------------------------------------------------------------------ helpers
    def _derive(self, t: np.ndarray) -> _Constants:
        """Zero offsets (exo zero = straight finger) and signs (positive exo flexes)."""
        rail = self._rail
        zero_f = [0.0] * self._nf
        for i, v in self._held.items():
            zero_f[i] = v
        psi0, _, s0 = self._rail_inverse(0.0, 0.0, _MATH)
        quads = []
        for quad in self._quads:
            joint_x = float(t[quad.joint][0])
            name = f"{quad.loop} loop of '{self._name}'"
            pivot2 = (s0, -rail.offset) if quad.pivot is None else quad.pivot
            fb, zero = _design_fourbar(quad.links, pivot2, (joint_x, 0.0), quad.attachment, name)
            ground = None if quad.pivot is None else (
                math.hypot(joint_x - quad.pivot[0], -quad.pivot[1]),
                math.atan2(-quad.pivot[1], joint_x - quad.pivot[0]))
            quads.append(_QuadConstants(fb, joint_x, ground, zero, 0.0, 1.0))
        self._k = _Constants(psi0, s0, tuple(quads))
        r = self._forward([0.0] * self._ne, _MATH)
        J = self._jacobian_raw(r, _MATH)
        quads = [replace(kq, coupler_zero=pose.coupler - pose.input,
                         sign=math.copysign(1.0, J[(quad.joint, quad.exo)]))
                 for quad, kq, pose in zip(self._quads, quads, r.poses, strict=True)]
        return _Constants(psi0, s0, tuple(quads))


class FingerExo(ExoModule):
    """An index or middle finger wearing its Maestro-style module (4 exo joints).

    Loops: MCP (spatial slider-crank on the proximal phalanx), PIP (four-bar on the slider:
    MCP–PIP coupling), DIP (four-bar from the middle phalanx).

    Parameters
    ----------
    finger : Finger
        A 4-DOF finger (ab/ad, MCP, PIP, DIP) with planar flexion.
    geometry : ExoGeometry
        Module dimensions.
    """

    def __init__(self, finger: Finger, geometry: ExoGeometry, *, name: str | None = None):
        if not isinstance(geometry, ExoGeometry):
            raise InvalidInputError(f"geometry must be an ExoGeometry, got {geometry!r}")
        super().__init__(finger, geometry, name=name)

    @classmethod
    def maestro(cls, finger: Finger, *, geometry: ExoGeometry | None = None,
                actuated: tuple[str, ...] | None = None, abad: float = 0.0,
                dip_coupling: float = 0.67, dip_offset: float = 0.0,
                ) -> FingerExo | ReducedFingerExo:
        """A Maestro-style module fitted to ``finger`` (index or middle; else pass ``geometry``).

        Parameters
        ----------
        finger : Finger
            The finger wearing the module.
        geometry : ExoGeometry, optional
            Dimensions; by default the ones fitted to the default index or middle finger.
        actuated : tuple of str, optional
            ``None`` (or all four) for the seed's general design with all four exo joints
            actuated; ``("mcp", "pip")`` for the Maestro as built, a
            :class:`ReducedFingerExo`.
        abad, dip_coupling, dip_offset : float
            Reduced mode only: the finger ab/ad angle held by the testbed [rad], and the DIP
            law θ_dip = dip_offset + dip_coupling · θ_pip (the lab's code uses 0.67; 0 holds
            the DIP at ``dip_offset``).
        """
        if geometry is None:
            geometry = _default_geometry(finger, ExoGeometry)
        full = cls(finger, geometry)
        if actuated is None or tuple(actuated) == ("abad", "mcp", "pip", "dip"):
            return full
        if tuple(actuated) != ("mcp", "pip"):
            raise InvalidInputError(
                f"actuated must be None, ('abad', 'mcp', 'pip', 'dip') or ('mcp', 'pip'), "
                f"got {actuated!r}")
        return ReducedFingerExo(full, abad=abad, dip_coupling=dip_coupling,
                                dip_offset=dip_offset)


class ThumbExo(ExoModule):
    """The thumb wearing its module: four actuated exo joints, the MCP ab/ad braced [M].

    The Maestro actuates four thumb DOF — CMC ab/ad, CMC f/e, MCP f/e and IP — over a 5-DOF
    thumb. Our modelling choice (marked [M] in the README): the thumb's MCP ab/ad is braced by
    the module at ``brace`` (default 0), and the MCP four-bar's ground link sits on the braced
    segment, so that loop stays planar whatever the brace and the maps are square (4 × 4 over
    the driven joints). The CMC drive is the rail loop of the finger modules at the CMC — exo
    f/e then ab/ad joints at a pivot on the thenar shell whose crank tip is a spherical joint
    on a slider along the metacarpal — so no remote-centre linkage is needed and the CMC's two
    axes need not be matched by exo axes (the slider absorbs the misalignment); the IP is a
    four-bar from the proximal phalanx. Where this departs from the Maestro, whose thumb
    drive is not published in enough detail to model: the CMC mechanism, the brace and all
    dimensions are ours, fitted to the thumb's range by :func:`exohand.exo.rom.fit_geometry`.

    Parameters
    ----------
    finger : Finger
        The 5-DOF thumb (CMC ab/ad, CMC f/e, MCP ab/ad, MCP f/e, IP) in its base frame.
    geometry : ThumbExoGeometry
        Module dimensions.
    brace : float
        MCP ab/ad angle the module holds [rad], inside the thumb's MCP ab/ad limits.
    """

    def __init__(self, finger: Finger, geometry: ThumbExoGeometry, *, brace: float = 0.0,
                 name: str | None = None):
        if not isinstance(geometry, ThumbExoGeometry):
            raise InvalidInputError(f"geometry must be a ThumbExoGeometry, got {geometry!r}")
        b = _finite_number(brace, "brace", "rad")
        if finger.nq == 5:
            lo, hi = float(finger.lower[2]), float(finger.upper[2])
            if not lo <= b <= hi:
                raise InvalidInputError(
                    f"brace = {b:.6g} rad is outside {finger.joint_names[2]}'s range "
                    f"[{lo:.6g}, {hi:.6g}] rad")
        super().__init__(finger, geometry, held={2: b}, name=name)

    @classmethod
    def maestro(cls, thumb: Finger, *, geometry: ThumbExoGeometry | None = None,
                brace: float = 0.0) -> ThumbExo:
        """The thumb module fitted to the default thumb (or with ``geometry``)."""
        if geometry is None:
            geometry = _default_geometry(thumb, ThumbExoGeometry)
        return cls(thumb, geometry, brace=brace)

    @property
    def brace(self) -> float:
        """The braced MCP ab/ad angle [rad]."""
        return self._held[2]


def maestro_module(finger: Finger, **options) -> ExoModule | ReducedFingerExo:
    """The default module for a finger by its structure: :class:`ThumbExo` or :class:`FingerExo`."""
    if finger.nq == 5:
        return ThumbExo.maestro(finger, **options)
    return FingerExo.maestro(finger, **options)


def _default_geometry(finger: Finger, kind):
    name = finger.name
    geometry = _GEOMETRIES.get(name)
    if not isinstance(geometry, kind):
        fitted = [n for n, g in _GEOMETRIES.items() if isinstance(g, kind)]
        raise InvalidInputError(
            f"no fitted {kind.__name__} for finger '{name}' (fitted: {', '.join(fitted)}); pass "
            "geometry=exohand.exo.rom.fit_geometry(finger)")
    return geometry


class ReducedFingerExo:
    """The Maestro as built (seed §IV.A): exo MCP and PIP actuated, finger ab/ad held.

    The testbed finger holds its ab/ad at ``abad`` (the exo ab/ad joint follows passively) and
    its DIP follows θ_dip = dip_offset + dip_coupling · θ_pip; the maps are 2×2 between
    (exo MCP, exo PIP) and (finger MCP, finger PIP). :meth:`hand_module` gives the same module
    with full finger vectors, as :class:`exohand.HandExo` uses it.

    Parameters
    ----------
    exo : FingerExo
        The full module.
    abad : float
        Finger ab/ad angle held by the testbed [rad].
    dip_coupling, dip_offset : float
        DIP law [-, rad].
    """

    held = ("abad", "dip")
    actuated = ("mcp", "pip")

    def __init__(self, exo: FingerExo, *, abad: float = 0.0, dip_coupling: float = 0.67,
                 dip_offset: float = 0.0):
        for label, v in (("abad", abad), ("dip_coupling", dip_coupling),
                         ("dip_offset", dip_offset)):
            _finite_number(v, label, "rad" if label != "dip_coupling" else "-")
        self._exo = exo
        self._abad, self._k, self._dip0 = float(abad), float(dip_coupling), float(dip_offset)
        self._tan = math.tan(self._abad)

    @property
    def full(self) -> FingerExo:
        """The 4-DOF module underneath."""
        return self._exo

    @property
    def finger(self) -> Finger:
        """The finger."""
        return self._exo.finger

    @property
    def dip_law(self) -> tuple[float, float]:
        """(dip_offset [rad], dip_coupling [-]) of θ_dip = dip_offset + dip_coupling · θ_pip."""
        return self._dip0, self._k

    @property
    def abad(self) -> float:
        """The held finger ab/ad angle [rad]."""
        return self._abad

    def __repr__(self) -> str:
        return (f"ReducedFingerExo(finger={self._exo.finger.name!r}, actuated=('mcp', 'pip'), "
                f"abad={self._abad:.6g}, dip_coupling={self._k:.6g}, "
                f"dip_offset={self._dip0:.6g})")

    def hand_module(self) -> BuiltFingerExo:
        """The same module with full (4-joint) finger vectors, for hand-level maps."""
        return BuiltFingerExo(self)

    def finger_angles_and_jacobian(self, qe2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Finger (MCP, PIP) and the 2×2 Jacobian for one exo (MCP, PIP), in one pass [rad].

        The scalar fast path (plain :mod:`math`) the testbed and the controllers step with.
        """
        e_mcp, e_pip = as_vector(qe2, 2, "qe", "rad").tolist()
        full = self._exo
        r = full._forward([self._beta(e_mcp), e_mcp, e_pip, 0.0], _MATH)
        J = full._jacobian_raw(r, _MATH)
        return np.array([r.qf[1], r.qf[2]]), self._reduce(J)

    def exo_angles_and_jacobian(self, qf2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Exo (MCP, PIP) for one finger (MCP, PIP) and the 2×2 Jacobian there, in one pass."""
        mcp, pip = as_vector(qf2, 2, "qf", "rad").tolist()
        qe, raw = self._exo._inverse([self._abad, mcp, pip, self._dip0 + self._k * pip], _MATH)
        return np.array(qe[1:3]), self._reduce(self._exo._jacobian_raw(raw, _MATH))

    @staticmethod
    def _reduce(J: dict) -> np.ndarray:
        """The 2×2 map with dθ_abad = 0: the passive exo ab/ad moves by δβ = −(J₀₁/J₀₀) δψ."""
        k = -J[(0, 1)] / J[(0, 0)]
        return np.array([[J[(1, 1)] + J[(1, 0)] * k, 0.0], [J[(2, 1)] + J[(2, 0)] * k, J[(2, 2)]]])

    def _beta(self, e_mcp):
        """Passive exo ab/ad that holds the finger ab/ad at ``abad`` (floats or arrays).

        Finger ab/ad = atan2(C_z, C_x) = abad  <=>  sin β − t cos ψ cos β = t b_x / b₁.
        """
        rail, k = self._exo._rail, self._exo.loop_constants
        if isinstance(e_mcp, float):
            tc = self._tan * math.cos(k.psi0 + e_mcp)
            rhs = self._tan * rail.pivot[0] / rail.crank / math.sqrt(1.0 + tc * tc)
            return math.atan2(tc, 1.0) + math.asin(max(-1.0, min(1.0, rhs)))
        tc = self._tan * np.cos(k.psi0 + e_mcp)
        rhs = self._tan * rail.pivot[0] / rail.crank / np.sqrt(1.0 + tc * tc)
        return np.arctan2(tc, 1.0) + np.arcsin(np.clip(rhs, -1.0, 1.0))

    def full_exo_angles(self, qe2: np.ndarray) -> np.ndarray:
        """All four exo angles (the passive exo ab/ad solved so the finger ab/ad is held) [rad].

        The exo DIP angle is the one that puts the finger DIP on its law.
        """
        qb, single = as_batch(qe2, 2, "qe", "rad")
        beta = self._beta(qb[:, 0])
        partial = np.stack([beta, qb[:, 0], qb[:, 1], np.zeros_like(beta)], axis=1)
        qf = self._exo.finger_angles(partial)
        dip = self._dip0 + self._k * qf[:, 2]
        qe = self._exo.exo_angles(np.stack([qf[:, 0], qf[:, 1], qf[:, 2], dip], axis=1))
        return qe[0] if single else qe

    def full_finger_angles(self, qe2: np.ndarray) -> np.ndarray:
        """All four finger angles (ab/ad held, DIP on its law) for (exo MCP, exo PIP) [rad]."""
        qe = self.full_exo_angles(qe2)
        return self._exo.finger_angles(qe)

    def finger_angles(self, qe2: np.ndarray) -> np.ndarray:
        """Finger (MCP, PIP) for exo (MCP, PIP), (2,) or (N, 2) [rad]."""
        qf = self.full_finger_angles(qe2)
        return qf[..., 1:3]

    def exo_angles(self, qf2: np.ndarray) -> np.ndarray:
        """Exo (MCP, PIP) that hold the finger at (MCP, PIP), (2,) or (N, 2) [rad]."""
        qb, single = as_batch(qf2, 2, "qf", "rad")
        if single:  # the control loop's path: the full module's scalar closed form
            mcp, pip = qb[0].tolist()
            qe, _ = self._exo._inverse([self._abad, mcp, pip, self._dip0 + self._k * pip],
                                       _MATH)
            return np.array(qe[1:3])
        full = np.stack([np.full(qb.shape[0], self._abad), qb[:, 0], qb[:, 1],
                         self._dip0 + self._k * qb[:, 1]], axis=1)
        return self._exo.exo_angles(full)[:, 1:3]

    def jacobian(self, qe2: np.ndarray) -> np.ndarray:
        """2×2 ∂(finger MCP, PIP)/∂(exo MCP, PIP) with the finger ab/ad held, or (N, 2, 2).

        From the 4×4 map with dθ_abad = 0 imposed: the passive exo ab/ad moves by
        δβ = −(J₀₁/J₀₀) δψ.
        """
        qe = self.full_exo_angles(qe2)
        J = self._exo.jacobian(qe)
        Jb = J[None] if J.ndim == 2 else J
        k = -Jb[:, 0, 1] / Jb[:, 0, 0]
        R = np.zeros((Jb.shape[0], 2, 2))
        R[:, 0, 0] = Jb[:, 1, 1] + Jb[:, 1, 0] * k
        R[:, 1, 0] = Jb[:, 2, 1] + Jb[:, 2, 0] * k
        R[:, 1, 1] = Jb[:, 2, 2]
        return R[0] if J.ndim == 2 else R

    def finger_torques(self, qe2: np.ndarray, tau_exo: np.ndarray, *,
                       max_condition: float = DEFAULT_MAX_CONDITION) -> np.ndarray:
        """Finger (MCP, PIP) torques from exo (MCP, PIP) torques, J⁻ᵀ τ [N·m].

        The held ab/ad and the DIP carry whatever reaction the testbed provides.
        """
        max_condition = positive(max_condition, "max_condition")
        return _map_torques(self.jacobian(qe2), tau_exo, "tau_exo", owner=self._exo.name,
                            max_condition=max_condition)

    def exo_torques(self, qe2: np.ndarray, tau_f: np.ndarray) -> np.ndarray:
        """Exo (MCP, PIP) torques that produce finger (MCP, PIP) torques, Jᵀ τ_f [N·m]."""
        return _map_torques(self.jacobian(qe2), tau_f, "tau_f", owner=self._exo.name)


class BuiltFingerExo:
    """The Maestro as built, with the module API of :class:`ExoModule` (full finger vectors).

    Exo vector (exo MCP, exo PIP); finger vector every joint of the finger, with the ab/ad
    held and the DIP on its law θ_dip = dip_offset + dip_coupling·θ_pip (a kinematic
    constraint, so the DIP's torque acts through the PIP coordinate: the generalized torque
    of the PIP coordinate is τ_pip + dip_coupling·τ_dip). The human (or the testbed) holds
    the ab/ad and supplies its torque.

    Parameters
    ----------
    reduced : ReducedFingerExo
        The as-built module.
    """

    def __init__(self, reduced: ReducedFingerExo):
        self._r = reduced
        self._full = reduced.full
        dip0, k = reduced.dip_law
        self._coupling = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.0, k]])
        self._dip0, self._k = dip0, k

    finger = property(lambda self: self._full.finger, doc="The finger.")
    name = property(lambda self: self._full.name, doc="Name used in messages.")
    geometry = property(lambda self: self._full.geometry, doc="Module dimensions.")
    loops = property(lambda self: self._full.loops, doc="Loop names.")
    reduced = property(lambda self: self._r, doc="The 2×2 :class:`ReducedFingerExo` view.")

    @property
    def finger_joint_names(self) -> tuple[str, ...]:
        """Every joint of the finger (the finger vector)."""
        return self._full.finger_joint_names

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The actuated exo joints (exo MCP, exo PIP)."""
        return self._full.joint_names[1:3]

    @property
    def held(self) -> dict[str, float]:
        """The held finger ab/ad [rad]."""
        return {self._full.finger_joint_names[0]: self._r.abad}

    @property
    def driven(self) -> tuple[int, ...]:
        """Finger-vector indices of the joints the exo joints drive (MCP, PIP)."""
        return (1, 2)

    @property
    def coupling(self) -> np.ndarray:
        """C (4 × 2): δθ_f = C δ(θ_mcp, θ_pip) (ab/ad held, DIP on its law) [-]."""
        return self._coupling.copy()

    def __repr__(self) -> str:
        return f"BuiltFingerExo({self._r!r})"

    def _check(self, qb: np.ndarray) -> None:
        names = self._full.finger_joint_names
        law = self._dip0 + self._k * qb[:, 2]
        for i, want, what in ((0, np.full(qb.shape[0], self._r.abad), "held at"),
                              (3, law, "on its law dip_offset + dip_coupling·pip =")):
            off = np.abs(qb[:, i] - want)
            if np.any(off > 1e-12):
                row = int(np.argmax(off))
                raise InvalidInputError(
                    f"{names[i]} = {qb[row, i]:.6g} rad: the as-built '{self.name}' module has it "
                    f"{what} {want[row]:.6g} rad")

    def finger_angles(self, qe: np.ndarray) -> np.ndarray:
        """Every finger angle for exo (MCP, PIP), (4,) or (N, 4) [rad]."""
        return self._r.full_finger_angles(qe)

    def exo_angles(self, qf: np.ndarray) -> np.ndarray:
        """Exo (MCP, PIP) for a finger posture with ab/ad held and the DIP on its law [rad]."""
        qb, single = as_batch(qf, 4, "qf", "rad")
        self._check(qb)
        qe = self._r.exo_angles(qb[:, 1:3])
        return qe[0] if single else qe

    def jacobian(self, qe: np.ndarray) -> np.ndarray:
        """∂θ_f/∂θ_exo = C · J₂ₓ₂, (4, 2) or (N, 4, 2)."""
        return self._coupling @ self._r.jacobian(qe)

    def finger_angles_and_jacobian(self, qe: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Finger angles (4,) and ∂θ_f/∂θ_exo (4, 2) for one exo configuration."""
        return self.finger_angles(qe), self.jacobian(qe)

    def exo_angles_and_jacobian(self, qf: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Exo angles (2,) and ∂θ_f/∂θ_exo (4, 2) for one finger posture."""
        qv = as_vector(qf, 4, "qf", "rad")
        self._check(qv[None])
        qe, J2 = self._r.exo_angles_and_jacobian(qv[1:3])
        return qe, self._coupling @ J2

    def condition(self, qe: np.ndarray) -> float | np.ndarray:
        """Condition number of the 2×2 map."""
        J = self._r.jacobian(qe)
        return float(np.linalg.cond(J)) if J.ndim == 2 else np.linalg.cond(J)

    def transmission_angles(self, qf: np.ndarray) -> np.ndarray:
        """Transmission angles of the MCP and PIP loops [rad] (the DIP loop is not built)."""
        qb, single = as_batch(qf, 4, "qf", "rad")
        self._check(qb)
        mu = self._full.transmission_angles(qb)[:, :2]
        return mu[0] if single else mu

    def finger_torques(self, qe: np.ndarray, tau_exo: np.ndarray, *,
                       max_condition: float = DEFAULT_MAX_CONDITION) -> np.ndarray:
        """Generalized finger torques on (MCP, PIP) from exo torques, placed in a 4-vector."""
        tau = self._r.finger_torques(qe, tau_exo, max_condition=max_condition)
        out = np.zeros((*tau.shape[:-1], 4))
        out[..., 1:3] = tau
        return out

    def exo_torques(self, qe: np.ndarray, tau_f: np.ndarray) -> np.ndarray:
        """Exo torques Jᵀ τ_f = J₂ₓ₂ᵀ Cᵀ τ_f for finger torques on every joint [N·m]."""
        J = self.jacobian(qe)
        return _map_torques(J, tau_f, "tau_f", owner=self.name)

    def applied_map(self, qe: np.ndarray) -> np.ndarray:
        """A (4 × 2): the torques the exo applies at every finger joint, τ = A τ_exo [-].

        Through the full module with its exo ab/ad passive and no DIP drive:
        τ_f = J₄ₓ₄⁻ᵀ (0, τ_mcp, τ_pip, 0). At a held ab/ad other than 0 the exo's MCP drive
        also pushes on the finger ab/ad; what the held joint needs beyond that is the human's.
        """
        qv = as_vector(qe, 2, "qe", "rad")
        J4 = self._full.jacobian(self._r.full_exo_angles(qv))
        return np.linalg.inv(J4.T)[:, 1:3]


def _map_torques(J: np.ndarray, tau: np.ndarray, name: str, *, owner: str,
                 max_condition: float | None = None) -> np.ndarray:
    """Jᵀ τ (exo torques from finger torques), or J⁻ᵀ τ when ``max_condition`` is given.

    ``J`` is (n, m) or (N, n, m) (square for the inverse); virtual power
    τ_exoᵀ δθ_exo = τ_fᵀ δθ_f makes the torque map the transpose of the velocity map.
    """
    single = J.ndim == 2
    Jb = J[None] if single else J
    n = Jb.shape[-2] if max_condition is None else Jb.shape[-1]
    tb, _ = as_batch(tau, n, name, "N·m", bound=1e6)
    if tb.shape[0] != Jb.shape[0]:
        raise InvalidInputError(
            f"{name} must have shape ({Jb.shape[0]}, {n}) to match qe, got {tb.shape}")
    if max_condition is None:
        out = np.einsum("nij,ni->nj", Jb, tb)
    else:
        _check_condition(Jb, max_condition, "finger_torques", owner)
        out = np.linalg.solve(np.swapaxes(Jb, 1, 2), tb[..., None])[..., 0]
    return out[0] if single else out


def _check_structure(finger: Finger, layout: _Layout, what: str) -> None:
    """The finger must match the layout: planar joints after the rail, lengths along x."""
    n_needed = 2 + len(layout.quads) + len(layout.held)
    if finger.nq != n_needed:
        raise InvalidInputError(
            f"{what} needs a finger with {n_needed} joints, got {finger!r}")
    chain = finger._chain
    axes, t = chain.axes_at_zero, chain.t
    ia, im = layout.rail.joints
    if (np.any(np.abs(t[ia]) > 1e-12) or np.any(np.abs(t[im]) > 1e-12)
            or abs(abs(axes[ia][1]) - 1.0) > 1e-12 or not np.allclose(axes[im], [0, 0, 1])):
        raise InvalidInputError(
            f"{what}: '{finger.name}' must start with intersecting ab/ad (about ∓y) and "
            "flexion (about +z) axes at its base")
    for quad in layout.quads:
        if np.any(np.abs(t[quad.joint][1:]) > 1e-12) or not np.allclose(
                chain.a[quad.joint], [0, 0, 1]):
            raise InvalidInputError(
                f"{what}: joint '{finger.joint_names[quad.joint]}' of '{finger.name}' must be a "
                "flexion joint on its segment's axis")


def _finite_number(v, name: str, unit: str) -> float:
    if (isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating))
            or not math.isfinite(v)):
        raise InvalidInputError(f"{name} must be a finite number [{unit}], got {v!r}")
    return float(v)


def _det3(a, b, c):
    """The determinant of [a b c], 3-vectors given by components."""
    return (a[0] * (b[1] * c[2] - b[2] * c[1]) - b[0] * (a[1] * c[2] - a[2] * c[1])
            + c[0] * (a[1] * b[2] - a[2] * b[1]))


def _solve3(c0, c1, c2, rhs):
    """Solve [c0 c1 c2] x = rhs for 3-vectors given by components (Cramer's rule)."""
    d = _det3(c0, c1, c2)
    return _det3(rhs, c1, c2) / d, _det3(c0, rhs, c2) / d, _det3(c0, c1, rhs) / d


def _at(x, i: int) -> float:
    return float(x) if np.ndim(x) == 0 else float(np.asarray(x)[i])


def _check_condition(J: np.ndarray, max_condition: float, what: str, name: str) -> None:
    cond = np.linalg.cond(J)
    worst = int(np.argmax(cond))
    if not cond[worst] <= max_condition:
        raise SingularityError(
            f"{what}: the interaction Jacobian of '{name}' has condition number "
            f"{cond[worst]:.3g} > max_condition = {max_condition:.3g}"
            + (f" at row {worst}" if J.shape[0] > 1 else "")
            + "; a loop is near a toggle position")


def _design_fourbar(links, pivot2, pivot4, attachment, name):
    """Choose the assembly of a four-bar from its design pose (straight finger).

    At the design pose the output link sits at ``attachment``; of the two input-link angles
    that close the loop, take the one whose input link points dorsally (negative y), where
    the exo lives.
    """
    a, b, c = links
    ox, oy = pivot4[0] - pivot2[0], pivot4[1] - pivot2[1]
    d, gam = math.hypot(ox, oy), math.atan2(oy, ox)
    best = None
    for inv in ("open", "crossed"):
        for fwd in ("open", "crossed"):
            fb = FourBar(a, b, c, branch=fwd, inverse_branch=inv, name=name)
            try:
                pose = fb.input(attachment, d=d, gamma=gam)
            except AssemblyError:
                continue
            score = -math.sin(pose.input)  # dorsal input link preferred
            if best is None or score > best[0]:
                best = (score, fb, pose.input)
    if best is None:
        raise AssemblyError(f"{name}: the four-bar cannot assemble with the finger straight")
    return best[1], best[2]
