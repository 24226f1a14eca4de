"""Closed-form planar mechanisms: the four-bar and the offset inverted slider-crank.

Written by hand — no kinematics library solves linkage loops in closed form. Angles are
absolute, in the plane of the loop, counter-clockwise positive [rad]; lengths [m]. Every
function takes scalars (a fast path in plain :mod:`math`) or arrays (a vectorised numpy path,
broadcast together); both give the same numbers.

Transmission angle, defined the same way for every loop: the angle μ between the line of the
force the driving link can apply to the driven link and the radius from the driven link's
pivot to the point where that force acts. 90° is ideal (the force does all its work); at 0° or
180° the mechanism is at a toggle and cannot drive the output. For a four-bar the force acts
along the coupler on the output link (the classical coupler–follower angle); for the
slider-crank it is normal to the rail and acts on the rail link, which turns about its pivot.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .._validate import as_array, as_float, as_real, is_scalar, positive
from ..errors import AssemblyError, InvalidInputError

__all__ = ["BRANCHES", "FourBar", "FourBarPose", "SliderCrank", "SliderCrankPose", "wrap_angle"]

BRANCHES = ("open", "crossed")
MAX_LENGTH = 1e3  # [m] longest link or ground side accepted (beyond it squares overflow)


class FourBarPose(NamedTuple):
    """Solution of a four-bar for one input (scalars or arrays).

    Attributes
    ----------
    input : float or ndarray
        Input link angle θ₂ [rad].
    coupler : float or ndarray
        Coupler angle θ₃ (from the input tip to the output tip) [rad].
    output : float or ndarray
        Output link angle θ₄ [rad].
    transmission : float or ndarray
        Transmission angle μ [rad], in [0, π].
    """

    input: float | np.ndarray
    coupler: float | np.ndarray
    output: float | np.ndarray
    transmission: float | np.ndarray


class FourBar:
    """A planar four-bar: input link a (pivot O₂), coupler b, output link c (pivot O₄).

    The ground side O₂→O₄ (length d, direction γ) is passed per call, because in the exo the
    PIP loop's ground side changes with the MCP slide. Solved with Freudenstein's equation in
    Norton's half-angle form.

    Parameters
    ----------
    a, b, c : float
        Input, coupler and output link lengths [m], positive.
    branch : str
        Assembly for the forward map: the sign of the signed angle from the coupler to the
        output link (sin(θ₄ − θ₃)): ``"open"`` positive, ``"crossed"`` negative. For the usual
        drawing — ground along +x, input and output links above it, convex — it is ``"open"``.
    inverse_branch : str, optional
        Assembly for the inverse map: the sign of sin(θ₂ − θ₃), ``"open"`` positive (again
        the convex drawing). Defaults to ``branch``. The pair labels a configuration.
    name : str
        Loop name used in error messages.
    """

    def __init__(self, a: float, b: float, c: float, *, branch: str = "open",
                 inverse_branch: str | None = None, name: str = "four-bar"):
        if not isinstance(name, str):
            raise InvalidInputError(f"name must be a string, got {name!r}")
        for label, v in (("a", a), ("b", b), ("c", c)):
            if not (is_scalar(v) and math.isfinite(v) and 0.0 < v <= MAX_LENGTH):
                raise InvalidInputError(
                    f"{name}: link length {label} must be > 0 and <= {MAX_LENGTH:g} [m], got "
                    f"{v!r}")
        inverse_branch = branch if inverse_branch is None else inverse_branch
        for label, br in (("branch", branch), ("inverse_branch", inverse_branch)):
            if br not in BRANCHES:
                raise InvalidInputError(
                    f"{name}: unknown {label} {br!r}; expected one of: {', '.join(BRANCHES)}")
        self.a, self.b, self.c = float(a), float(b), float(c)
        self.branch, self.inverse_branch, self.name = branch, inverse_branch, name
        self._sigma = 1.0 if branch == "open" else -1.0
        self._sigma_in = 1.0 if inverse_branch == "open" else -1.0

    def __repr__(self) -> str:
        return (f"FourBar(a={self.a:.6g}, b={self.b:.6g}, c={self.c:.6g}, "
                f"branch={self.branch!r}, inverse_branch={self.inverse_branch!r}, "
                f"name={self.name!r})")

    def output(self, theta2, *, d, gamma=0.0) -> FourBarPose:
        """Output and coupler angles for input angle ``theta2`` (all absolute) [rad].

        Parameters
        ----------
        theta2 : float or array_like
            Input link angle [rad].
        d : float or array_like
            Ground length |O₂O₄| [m].
        gamma : float or array_like
            Direction of O₂→O₄ [rad].

        Raises
        ------
        AssemblyError
            Where the loop cannot close; names the loop and the first failing input.
        """
        theta2, d, gamma = (_real(theta2, "theta2", "rad"), _length(d, "d"),
                            _real(gamma, "gamma", "rad"))
        return _solve(self.a, self.b, self.c, self._sigma, theta2, d, gamma, self.name)

    def input(self, theta4, *, d, gamma=0.0) -> FourBarPose:
        """Input angle that puts the output link at ``theta4`` (the inverse map) [rad].

        Seen from O₄ (ground reversed, input and output swapped) the loop closes with the input
        tip E on the side given by :attr:`inverse_branch`. The configuration found must also
        lie on :attr:`branch`; otherwise the output angle is not reachable on this assembly.
        """
        theta4, d, gamma = (_real(theta4, "theta4", "rad"), _length(d, "d"),
                            _real(gamma, "gamma", "rad"))
        scalar = _is_scalar(theta4) and _is_scalar(d) and _is_scalar(gamma)
        rev = _solve(self.c, self.b, self.a, -self._sigma_in, theta4, d, gamma + math.pi,
                     self.name)
        fwd = _solve(self.a, self.b, self.c, self._sigma, rev.output, d, gamma, self.name)
        if scalar:  # plain floats: no numpy on the fast path
            if abs(_wrap(fwd.output - theta4)) > 1e-9:
                self._unreachable(theta4)
            return fwd
        err = np.abs(_wrap(fwd.output - theta4))
        if np.any(err > 1e-9):
            i = int(np.flatnonzero(np.broadcast_to(err, np.shape(err)) > 1e-9)[0])
            self._unreachable(float(np.broadcast_to(theta4, np.shape(err)).flat[i]))
        return fwd

    def _input_float(self, theta4: float, d: float, gamma: float) -> FourBarPose:
        """:meth:`input` on plain floats already checked (the exo's closed forms, one posture).

        The same two closures and the same reachability test, without the entry checks.
        """
        rev = _solve_float(self.c, self.b, self.a, -self._sigma_in, theta4, d,
                           gamma + math.pi, self.name)
        fwd = _solve_float(self.a, self.b, self.c, self._sigma, rev.output, d, gamma, self.name)
        if abs(_wrap_float(fwd.output - theta4)) > 1e-9:
            self._unreachable(theta4)
        return fwd

    def _input_output_float(self, theta4: float, d: float, gamma: float) -> tuple[float, float]:
        """(input, output) of :meth:`_input_float`: the same numbers, without the coupler."""
        rev = _output_float(self.c, self.b, self.a, -self._sigma_in, theta4, d,
                            gamma + math.pi, self.name)
        t2 = _wrap_float(rev)
        out = _wrap_float(_output_float(self.a, self.b, self.c, self._sigma, t2, d, gamma,
                                        self.name))
        if abs(_wrap_float(out - theta4)) > 1e-9:
            self._unreachable(theta4)
        return _wrap_float(t2), out

    def _output_masked(self, theta2, *, d, gamma=0.0) -> FourBarPose:
        """:meth:`output` on arrays, NaN where the loop cannot close (ROM scans, no raising)."""
        return _solve_arrays(self.a, self.b, self.c, self._sigma, theta2, d, gamma)[0]

    def _input_masked(self, theta4, *, d, gamma=0.0) -> FourBarPose:
        """:meth:`input` on arrays, NaN where the output angle is not reachable."""
        rev = _solve_arrays(self.c, self.b, self.a, -self._sigma_in, theta4, d,
                            np.asarray(gamma) + math.pi)[0]
        fwd = _solve_arrays(self.a, self.b, self.c, self._sigma, rev.output, d, gamma)[0]
        with np.errstate(invalid="ignore"):
            off = ~(np.abs(_wrap(fwd.output - np.asarray(theta4, dtype=float))) <= 1e-9)
        return FourBarPose(*(np.where(off, np.nan, x) for x in fwd))

    def _unreachable(self, value: float) -> None:
        raise AssemblyError(
            f"{self.name}: output angle {value:.6g} rad is not reachable on the "
            f"{self.branch}/{self.inverse_branch} assembly")


class SliderCrankPose(NamedTuple):
    """Solution of the offset inverted slider-crank.

    Attributes
    ----------
    crank : float or ndarray
        Crank angle ψ at pivot B [rad].
    rail : float or ndarray
        Rail link angle θ at pivot A [rad].
    slide : float or ndarray
        Slider position along the rail, from the foot of A's perpendicular [m].
    transmission : float or ndarray
        Transmission angle μ [rad], in [0, π].
    """

    crank: float | np.ndarray
    rail: float | np.ndarray
    slide: float | np.ndarray
    transmission: float | np.ndarray


class SliderCrank:
    """Offset inverted slider-crank: a crank turns about B; its tip C slides on a rail.

    The rail is fixed to a link that turns about A (the origin); it runs along the link's +x at
    perpendicular offset ``offset`` towards the link's −y (the dorsal side in the exo), so
    C = s·x̂_rail − offset·ŷ_rail. In the exo, A is the finger MCP and the rail link is the
    proximal phalanx.

    Parameters
    ----------
    pivot : tuple of float
        Crank pivot B relative to A [m].
    crank : float
        Crank length |BC| [m].
    offset : float
        Rail offset from A [m] (signed; positive is towards the rail link's −y).
    branch : str
        ``"distal"`` (slide s > 0; for the inverse, the intersection of crank circle and rail
        farther along the rail) or ``"proximal"``.
    name : str
        Loop name used in error messages.
    """

    BRANCHES = ("distal", "proximal")

    def __init__(self, pivot: tuple[float, float], crank: float, offset: float, *,
                 branch: str = "distal", name: str = "slider-crank"):
        if not isinstance(name, str):
            raise InvalidInputError(f"name must be a string, got {name!r}")
        if not (is_scalar(crank) and math.isfinite(crank) and 0.0 < crank <= MAX_LENGTH):
            raise InvalidInputError(
                f"{name}: crank length must be > 0 and <= {MAX_LENGTH:g} [m], got {crank!r}")
        if branch not in self.BRANCHES:
            raise InvalidInputError(
                f"{name}: unknown branch {branch!r}; expected one of: distal, proximal")
        pivot = as_array(pivot, f"{name}: pivot", "m")
        if pivot.shape != (2,):
            raise InvalidInputError(f"{name}: pivot must be (x, y) [m], got shape {pivot.shape}")
        if np.max(np.abs(pivot)) > MAX_LENGTH:
            raise InvalidInputError(
                f"{name}: pivot must lie within {MAX_LENGTH:g} m, got {pivot.tolist()}")
        self.pivot = (float(pivot[0]), float(pivot[1]))
        self.crank = float(crank)
        self.offset = as_float(offset, f"{name}: offset", "m", lo=-MAX_LENGTH, hi=MAX_LENGTH)
        self.branch, self.name = branch, name
        self._sign = 1.0 if branch == "distal" else -1.0

    def __repr__(self) -> str:
        return (f"SliderCrank(pivot={self.pivot}, crank={self.crank:.6g}, "
                f"offset={self.offset:.6g}, branch={self.branch!r}, name={self.name!r})")

    def output(self, psi) -> SliderCrankPose:
        """Rail angle and slide for crank angle ``psi`` [rad]."""
        bx, by = self.pivot
        psi = _real(psi, "psi", "rad")
        if _is_scalar(psi):
            cx, cy = bx + self.crank * math.cos(psi), by + self.crank * math.sin(psi)
        else:
            psi = np.asarray(psi, dtype=float)
            cx, cy = bx + self.crank * np.cos(psi), by + self.crank * np.sin(psi)
        rail, slide, mu = self.rail_from_point(cx, cy)
        return SliderCrankPose(_wrap(psi), rail, slide, mu)

    def rail_from_point(self, cx, cy):
        """Rail angle [rad], slide [m] and transmission angle [rad] for a crank tip at (cx, cy)."""
        c = self.offset
        cx, cy = _real(cx, "cx", "m"), _real(cy, "cy", "m")
        if _is_scalar(cx) and _is_scalar(cy):
            r2 = cx * cx + cy * cy - c * c
            if r2 < 0.0:
                raise AssemblyError(
                    f"{self.name}: the crank tip is {math.sqrt(cx * cx + cy * cy):.6g} m from "
                    f"the rail pivot, inside the rail offset {abs(c):.6g} m: the rail cannot "
                    "reach it")
            s = self._sign * math.sqrt(r2)
            h = math.hypot(s, c)
            if h == 0.0:  # (an offset-free rail through the crank tip's own point)
                raise AssemblyError(f"{self.name}: the crank tip is on the rail pivot: the rail "
                                    "has no direction there")
            rail = _wrap(math.atan2(cy, cx) - math.atan2(-c, s))
            mu = math.acos(max(-1.0, min(1.0, -c / h)))
            return rail, s, mu
        cx, cy = np.broadcast_arrays(np.asarray(cx, float), np.asarray(cy, float))
        r2 = cx * cx + cy * cy - c * c
        if np.any(r2 < 0.0):
            i = int(np.flatnonzero(r2 < 0.0)[0])
            raise AssemblyError(
                f"{self.name}: the crank tip lies inside the rail offset {abs(c):.6g} m "
                f"(first at element {i}): the rail cannot reach it")
        s = self._sign * np.sqrt(r2)
        h = np.hypot(s, c)
        if np.any(h == 0.0):
            raise AssemblyError(f"{self.name}: the crank tip is on the rail pivot (first at "
                                f"element {int(np.flatnonzero(h == 0.0)[0])}): the rail has no "
                                "direction there")
        rail = _wrap(np.arctan2(cy, cx) - np.arctan2(-c, s))
        mu = np.arccos(np.clip(-c / h, -1.0, 1.0))
        return rail, s, mu

    def _rail_from_point_masked(self, cx, cy):
        """:meth:`rail_from_point` on arrays, NaN where the rail cannot reach the point."""
        c = self.offset
        cx, cy = np.broadcast_arrays(np.asarray(cx, float), np.asarray(cy, float))
        r2 = cx * cx + cy * cy - c * c
        s = self._sign * np.sqrt(np.where(r2 < 0.0, np.nan, r2))
        rail = _wrap(np.arctan2(cy, cx) - np.arctan2(-c, s))
        h = np.hypot(s, c)
        with np.errstate(divide="ignore", invalid="ignore"):  # NaN where h = 0: no rail
            mu = np.arccos(np.clip(-c / np.where(h == 0.0, np.nan, h), -1.0, 1.0))
        return rail, s, mu

    def input(self, theta) -> SliderCrankPose:
        """Crank angle that puts the rail link at ``theta`` (the inverse map) [rad].

        Raises
        ------
        AssemblyError
            If the crank circle misses the rail line at this rail angle.
        """
        bx, by, b, c = *self.pivot, self.crank, self.offset
        theta = _real(theta, "theta", "rad")
        scalar = _is_scalar(theta)
        m = math if scalar else np
        th = theta if scalar else np.asarray(theta, dtype=float)
        ux, uy = m.cos(th), m.sin(th)  # rail direction
        nx, ny = -uy, ux  # rail normal (+y of the rail link)
        h = -c - (nx * bx + ny * by)  # normal distance from B to the rail line
        disc = b * b - h * h
        if (disc < 0.0) if scalar else np.any(disc < 0.0):
            where = f"{theta:.6g} rad" if scalar else (
                f"{float(th.flat[int(np.flatnonzero(disc < 0.0)[0])]):.6g} rad")
            raise AssemblyError(
                f"{self.name}: the crank (length {b:.6g} m) cannot reach the rail at rail "
                f"angle {where}")
        s = (ux * bx + uy * by) + self._sign * m.sqrt(disc)
        cx, cy = s * ux - c * nx, s * uy - c * ny
        psi = m.atan2(cy - by, cx - bx) if scalar else np.arctan2(cy - by, cx - bx)
        hyp = math.hypot(s, c) if scalar else np.hypot(s, c)
        if (hyp == 0.0) if scalar else np.any(hyp == 0.0):  # the tip on the rail pivot
            raise AssemblyError(f"{self.name}: the crank tip is on the rail pivot at rail angle "
                                f"{theta if scalar else th.flat[0]:.6g} rad: no transmission "
                                "angle there")
        mu = (math.acos(max(-1.0, min(1.0, -c / hyp))) if scalar
              else np.arccos(np.clip(-c / hyp, -1.0, 1.0)))
        return SliderCrankPose(psi, _wrap(th), s, mu)


def _solve(a, b, c, sigma, theta2, d, gamma, name) -> FourBarPose:
    """Close a·e^{iθ₂} + b·e^{iθ₃} = d·e^{iγ} + c·e^{iθ₄} for θ₄ (then θ₃).

    With E = a·e^{iθ₂} the input tip, O₄ = d·e^{iγ} and w = O₄ − E, the coupler condition
    |w + c·e^{iθ₄}| = b gives w·e^{iθ₄} = (b² − |w|² − c²) / 2c, so
    θ₄ = arg w + σ·acos(k / |w|): σ = +1 puts the output tip F to the left of the line E→O₄.
    """
    if _is_scalar(theta2) and _is_scalar(d) and _is_scalar(gamma):
        return _solve_float(a, b, c, sigma, theta2, d, gamma, name)
    pose, bad = _solve_arrays(a, b, c, sigma, theta2, d, gamma)
    if np.any(bad):
        i = int(np.flatnonzero(bad)[0])
        theta2, d = np.broadcast_arrays(np.asarray(theta2, float), np.asarray(d, float))[:2]
        raise AssemblyError(
            f"{name}: cannot assemble at input angle {float(theta2.flat[i]):.6g} rad "
            f"(element {i}; ground {float(d.flat[i]):.6g} m, links {a:.6g}/{b:.6g}/{c:.6g} m)")
    return pose


def _output_float(a: float, b: float, c: float, sigma: float, theta2: float, d: float,
                  gamma: float, name: str) -> float:
    """θ₄ of :func:`_solve` on plain floats, not wrapped (no type tests, no coupler)."""
    wx = d * math.cos(gamma) - a * math.cos(theta2)
    wy = d * math.sin(gamma) - a * math.sin(theta2)
    w = math.hypot(wx, wy)
    k = (b * b - w * w - c * c) / (2.0 * c)
    if w == 0.0 or abs(k) > w:
        raise AssemblyError(
            f"{name}: cannot assemble at input angle {theta2:.6g} rad (ground {d:.6g} m, "
            f"links {a:.6g}/{b:.6g}/{c:.6g} m)")
    return math.atan2(wy, wx) + sigma * math.acos(k / w)


def _solve_float(a: float, b: float, c: float, sigma: float, theta2: float, d: float,
                 gamma: float, name: str) -> FourBarPose:
    """The plain-float path of :func:`_solve` (no type tests: the exo's closed forms)."""
    ex, ey = a * math.cos(theta2), a * math.sin(theta2)
    t4 = _output_float(a, b, c, sigma, theta2, d, gamma, name)
    fx, fy = d * math.cos(gamma) + c * math.cos(t4), d * math.sin(gamma) + c * math.sin(t4)
    out, cpl = _wrap_float(t4), math.atan2(fy - ey, fx - ex)
    return FourBarPose(_wrap_float(theta2), cpl, out,
                       math.acos(max(-1.0, min(1.0, math.cos(cpl - out)))))  # _transmission


def _solve_arrays(a, b, c, sigma, theta2, d, gamma) -> tuple[FourBarPose, np.ndarray]:
    """The numpy path of :func:`_solve`: the pose (NaN where it cannot close) and that mask."""
    try:
        theta2, d, gamma = np.broadcast_arrays(
            *(np.asarray(x, dtype=float) for x in (theta2, d, gamma)))
    except ValueError:
        raise InvalidInputError(
            f"the input angle, d and gamma must have compatible shapes, got {np.shape(theta2)}, "
            f"{np.shape(d)} and {np.shape(gamma)}") from None
    ex, ey = a * np.cos(theta2), a * np.sin(theta2)
    ox, oy = d * np.cos(gamma), d * np.sin(gamma)
    wx, wy = ox - ex, oy - ey
    w = np.hypot(wx, wy)
    k = (b * b - w * w - c * c) / (2.0 * c)
    bad = (w == 0.0) | (np.abs(k) > w)
    ratio = np.where(bad, np.nan, k / np.where(w == 0.0, 1.0, w))
    t4 = np.arctan2(wy, wx) + sigma * np.arccos(ratio)
    fx, fy = ox + c * np.cos(t4), oy + c * np.sin(t4)
    out, cpl = _wrap(t4), np.arctan2(fy - ey, fx - ex)
    return FourBarPose(_wrap(theta2), cpl, out, _transmission(cpl, out)), bad


def _transmission(coupler, output):
    """Angle between the coupler (force line) and the output link (radius), in [0, π]."""
    if _is_scalar(coupler) and _is_scalar(output):
        return math.acos(max(-1.0, min(1.0, math.cos(coupler - output))))
    return np.arccos(np.clip(np.cos(np.asarray(coupler) - np.asarray(output)), -1.0, 1.0))


def wrap_angle(x):
    """Wrap an angle (float or array) into (−π, π] [rad]."""
    return _wrap(_real(x, "x", "rad"))


def _wrap(x):
    """:func:`wrap_angle` without the entry check, for values inside the closed forms.

    They are checked where they enter; NaN marks a loop that cannot close in the masked scans.
    """
    if _is_scalar(x):
        return _wrap_float(x)
    y = np.remainder(np.asarray(x) + np.pi, 2.0 * np.pi) - np.pi
    return np.where(y == -np.pi, np.pi, y)


def _wrap_float(x: float) -> float:
    """:func:`_wrap` of a plain float."""
    y = math.remainder(x, 2.0 * math.pi)
    return math.pi if y == -math.pi else y


def _is_scalar(x) -> bool:
    return isinstance(x, (int, float))


# A finite float for a real scalar, a finite float array otherwise (the public entry check;
# bound directly, no wrapper: it runs three times per loop in the exo's closed forms).
_real = as_real


def _length(x, name: str):
    """A ground length: finite and > 0 [m] (scalar or array)."""
    v = _real(x, name, "m")
    if (0.0 < v <= MAX_LENGTH) if type(v) is float else (
            v.size == 0 or (float(v.min()) > 0.0 and float(v.max()) <= MAX_LENGTH)):
        return v
    if type(v) is float:
        positive(v, name, "m")
        raise InvalidInputError(f"{name} must be <= {MAX_LENGTH:g} [m], got {v!r}")
    raise InvalidInputError(
        f"{name} must be in (0, {MAX_LENGTH:g}] [m] everywhere, got values in "
        f"[{float(np.min(v))!r}, {float(np.max(v))!r}]")
