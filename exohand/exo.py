"""The Maestro-style finger exoskeleton and its closed loops with the finger (seed §II.B).

Three loops couple four exo joints to the four finger joints:

* **MCP** — an offset inverted slider-crank made spatial: the exo crank turns about its f/e
  axis (parallel to the finger base z) at pivot B on the hand, then about its ab/ad axis
  (proximal f/e, distal ab/ad, as in the Maestro); its tip C is a spherical joint on a slider
  that runs along a rail on the proximal phalanx, parallel to it at dorsal offset c₁. The finger
  ab/ad angle is the one that puts C into the finger's flexion plane (the seed's coplanarity,
  Eq. 4, made exact); in that plane the loop is the planar slider-crank of
  :class:`exohand.linkage.SliderCrank`.
* **PIP** — a four-bar whose ground side runs from C (on the slider) to the finger PIP joint,
  so it changes length with the slide: the finger PIP angle depends on the exo MCP *and* PIP
  angles.
* **DIP** — a four-bar from an exo DIP joint on the middle-phalanx attachment to a link fixed
  to the distal phalanx.

Exo angles are zero when the finger is straight (all finger angles zero) and positive in the
direction that flexes (or abducts) the finger, so ∂θ_f/∂θ_exo has a positive diagonal. All
maps are closed forms written by hand (no library solves these loops) and accept ``(4,)`` or
``(N, 4)``. Angle vectors are ordered (ab/ad, MCP, PIP, DIP) for both finger and exo.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ._validate import as_batch
from .errors import AssemblyError, InvalidInputError, SingularityError
from .finger import Finger
from .linkage import FourBar, SliderCrank

__all__ = ["DEFAULT_MAX_CONDITION", "START_GEOMETRY", "ExoGeometry", "FingerExo"]

# Above this condition number of the interaction Jacobian the torque maps raise instead of
# returning torques amplified by the near-toggle linkage.
DEFAULT_MAX_CONDITION = 1e3


@dataclass(frozen=True)
class ExoGeometry:
    """Dimensions of one finger module [m, rad], in the finger's flexion plane.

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

    # Defaults: fitted to the default index finger by exohand.rom.fit_geometry(seed=0,
    # candidates=150) from START_GEOMETRY, rounded to 0.1 mm and 0.1°.
    mcp_pivot: tuple[float, float] = (-0.0219, -0.0305)
    crank: float = 0.0585
    rail_offset: float = 0.0126
    pip_links: tuple[float, float, float] = (0.0216, 0.0285, 0.0105)
    pip_attachment: float = math.radians(-82.7)
    dip_pivot: tuple[float, float] = (0.0076, -0.0166)
    dip_links: tuple[float, float, float] = (0.0091, 0.0249, 0.0094)
    dip_attachment: float = math.radians(-106.7)
    slide_range: tuple[float, float] = (0.005, 0.060)


# Where the fit started: the Maestro research code's crank (≈60-75 mm) and rail offset (15 mm)
# with the pivot moved to where the slider stays on a 46.6 mm proximal phalanx, and PIP/DIP
# four-bars sized to the default finger. (The published set, a1 = 37.75 mm, b1 = 75 mm, puts the
# slider 49-98 mm along the phalanx, off its end, so it cannot be used as it is.)
START_GEOMETRY_KW = dict(
    mcp_pivot=(-0.018, -0.030), crank=0.060, rail_offset=0.015,
    pip_links=(0.018, 0.020, 0.014), pip_attachment=math.radians(-80.0),
    dip_pivot=(0.008, -0.012), dip_links=(0.012, 0.020, 0.010),
    dip_attachment=math.radians(-80.0),
)


@dataclass(frozen=True)
class _Loops:
    """Derived constants: zero offsets and signs that make exo zero = straight finger."""

    psi0: float
    pip_zero: float
    pip_sign: float
    dip_zero: float
    dip_sign: float
    pip: FourBar = field(repr=False)
    dip: FourBar = field(repr=False)


class FingerExo:
    """A finger wearing the exoskeleton module: exo ↔ finger angles, Jacobian, torques.

    Parameters
    ----------
    finger : Finger
        A 4-DOF finger (ab/ad, MCP, PIP, DIP) with planar flexion.
    geometry : ExoGeometry
        Module dimensions.

    Notes
    -----
    Use :meth:`maestro` to build the seed's general 4-DOF design for a finger.
    """

    def __init__(self, finger: Finger, geometry: ExoGeometry, *, name: str | None = None):
        if finger.nq != 4 or not finger.has_planar_flexion:
            raise InvalidInputError(
                f"FingerExo needs a 4-DOF finger with planar flexion, got {finger!r}")
        self._finger = finger
        self._g = geometry
        self._name = name or finger.name
        L = finger.segment_lengths
        self._L1, self._L2 = float(L[0]), float(L[1])
        self._rail = SliderCrank(geometry.mcp_pivot, geometry.crank, geometry.rail_offset,
                                 name=f"mcp loop of '{self._name}'")
        self._loops = self._derive()

    @classmethod
    def maestro(cls, finger: Finger, *, geometry: ExoGeometry | None = None) -> FingerExo:
        """The seed's general design: all four exo joints actuated."""
        return cls(finger, geometry or ExoGeometry())

    # ------------------------------------------------------------------ properties
    @property
    def finger(self) -> Finger:
        """The finger this module is strapped to."""
        return self._finger

    @property
    def geometry(self) -> ExoGeometry:
        """Module dimensions."""
        return self._g

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Exo joint names, ordered like the finger's (ab/ad, MCP, PIP, DIP)."""
        f = self._finger.name
        return (f"{f}_exo_mcp_abad", f"{f}_exo_mcp", f"{f}_exo_pip", f"{f}_exo_dip")

    def __repr__(self) -> str:
        return f"FingerExo(finger={self._finger.name!r}, geometry={self._g!r})"

    # ------------------------------------------------------------------ maps
    def finger_angles(self, qe: np.ndarray) -> np.ndarray:
        """Finger angles for exo angles (the forward loop closure), (4,) or (N, 4) [rad].

        Raises
        ------
        AssemblyError
            Where a loop cannot close; the message names the loop.
        """
        qb, single = as_batch(qe, 4, "qe", "rad")
        out = self._forward(qb)[0]
        return out[0] if single else out

    def exo_angles(self, qf: np.ndarray) -> np.ndarray:
        """Exo angles that hold the finger at ``qf`` (the inverse loop closure) [rad]."""
        qb, single = as_batch(qf, 4, "qf", "rad")
        out = self._inverse(qb)
        return out[0] if single else out

    def slide(self, qe: np.ndarray) -> float | np.ndarray:
        """Slider position along the rail [m] for exo angles ``qe``."""
        qb, single = as_batch(qe, 4, "qe", "rad")
        s = self._forward(qb)[1]["slide"]
        return float(s[0]) if single else s

    def transmission_angles(self, qf: np.ndarray) -> np.ndarray:
        """Transmission angles of the MCP, PIP and DIP loops at finger angles ``qf`` [rad].

        Returns (3,) or (N, 3); 90° is ideal (see :mod:`exohand.linkage`).
        """
        qb, single = as_batch(qf, 4, "qf", "rad")
        qe = self._inverse(qb)
        aux = self._forward(qe)[1]
        mu = np.stack([aux["mu_mcp"], aux["mu_pip"], aux["mu_dip"]], axis=1)
        return mu[0] if single else mu

    def jacobian(self, qe: np.ndarray) -> np.ndarray:
        """Interaction Jacobian ∂θ_f/∂θ_exo (seed Eq. 5), (4, 4) or (N, 4, 4).

        Analytic, by implicit differentiation of the three loop equations.
        """
        qb, single = as_batch(qe, 4, "qe", "rad")
        J = self._jacobian(qb)
        return J[0] if single else J

    def condition(self, qe: np.ndarray) -> float | np.ndarray:
        """Condition number of the interaction Jacobian."""
        J = self.jacobian(qe)
        return float(np.linalg.cond(J)) if J.ndim == 2 else np.linalg.cond(J)

    def finger_torques(self, qe: np.ndarray, tau_exo: np.ndarray, *,
                       max_condition: float = DEFAULT_MAX_CONDITION) -> np.ndarray:
        """Finger joint torques produced by exo joint torques, τ_f = J⁻ᵀ τ_exo (seed Eq. 6).

        Raises
        ------
        SingularityError
            If the interaction Jacobian's condition number exceeds ``max_condition`` (a loop
            near toggle would turn small exo torques into huge finger torques).
        """
        qb, single = as_batch(qe, 4, "qe", "rad")
        tb, _ = as_batch(tau_exo, 4, "tau_exo", "N·m")
        self._match(qb, tb, "tau_exo")
        J = self._jacobian(qb)
        self._check_condition(J, max_condition, "finger_torques")
        tau = np.linalg.solve(np.swapaxes(J, 1, 2), tb[..., None])[..., 0]
        return tau[0] if single else tau

    def exo_torques(self, qe: np.ndarray, tau_f: np.ndarray) -> np.ndarray:
        """Exo joint torques that produce finger torques ``tau_f``, τ_exo = Jᵀ τ_f [N·m]."""
        qb, single = as_batch(qe, 4, "qe", "rad")
        tb, _ = as_batch(tau_f, 4, "tau_f", "N·m")
        self._match(qb, tb, "tau_f")
        J = self._jacobian(qb)
        tau = np.einsum("nij,ni->nj", J, tb)
        return tau[0] if single else tau

    # ------------------------------------------------------------------ closed forms
    def _forward(self, qe: np.ndarray):
        g, lp = self._g, self._loops
        bx, by = g.mcp_pivot
        beta, psi = qe[:, 0], lp.psi0 + qe[:, 1]
        # Crank tip C in the finger base frame (3D).
        cb = np.cos(beta)
        cx = bx + g.crank * cb * np.cos(psi)
        cy = by + g.crank * cb * np.sin(psi)
        cz = g.crank * np.sin(beta)
        if np.any(cx <= 0.0):
            i = int(np.flatnonzero(cx <= 0.0)[0])
            raise AssemblyError(
                f"mcp loop of '{self._name}': the crank tip is not distal of the finger MCP at "
                f"exo angles {qe[i].tolist()} rad, so no finger ab/ad puts it in the flexion plane")
        abad = np.arctan2(cz, cx)
        # In the flexion plane the loop is the planar offset inverted slider-crank.
        mcp, s, mu_mcp = self._rail.rail_from_point(np.hypot(cx, cz), cy)
        c1 = g.rail_offset
        # PIP four-bar in the proximal-phalanx frame: ground from C = (s, -c1) to (L1, 0).
        d_pip, gam_pip = np.hypot(self._L1 - s, c1), np.arctan2(c1, self._L1 - s)
        pip_pose = lp.pip.output(lp.pip_zero + lp.pip_sign * qe[:, 2], d=d_pip, gamma=gam_pip)
        pip = _wrap(pip_pose.output - g.pip_attachment)
        # DIP four-bar in the middle-phalanx frame: ground from G to (L2, 0).
        d_dip, gam_dip = self._dip_ground()
        dip_pose = lp.dip.output(lp.dip_zero + lp.dip_sign * qe[:, 3], d=d_dip, gamma=gam_dip)
        dip = _wrap(dip_pose.output - g.dip_attachment)
        qf = np.stack([abad, mcp, pip, dip], axis=1)
        aux = {"slide": s, "c": np.stack([cx, cy, cz], axis=1), "beta": beta, "psi": psi,
               "pip": pip_pose, "dip": dip_pose, "d_pip": d_pip, "gam_pip": gam_pip,
               "mu_mcp": mu_mcp, "mu_pip": pip_pose.transmission,
               "mu_dip": dip_pose.transmission}
        return qf, aux

    def _inverse(self, qf: np.ndarray) -> np.ndarray:
        g, lp = self._g, self._loops
        psi, beta, s = self._mcp_inverse(qf[:, 0], qf[:, 1])
        c1 = g.rail_offset
        d_pip, gam_pip = np.hypot(self._L1 - s, c1), np.arctan2(c1, self._L1 - s)
        phi2 = lp.pip.input(g.pip_attachment + qf[:, 2], d=d_pip, gamma=gam_pip).input
        d_dip, gam_dip = self._dip_ground()
        phi2d = lp.dip.input(g.dip_attachment + qf[:, 3], d=d_dip, gamma=gam_dip).input
        return np.stack([
            beta,
            _wrap(psi - lp.psi0),
            lp.pip_sign * _wrap(phi2 - lp.pip_zero),
            lp.dip_sign * _wrap(phi2d - lp.dip_zero),
        ], axis=1)

    def _mcp_inverse(self, abad, mcp):
        """Crank angles (ψ, β) and slide s that put the rail at finger angles (abad, mcp)."""
        g = self._g
        bx, by = g.mcp_pivot
        ca, sa, cm, sm = np.cos(abad), np.sin(abad), np.cos(mcp), np.sin(mcp)
        # Rail direction x_p and palmar normal y_p of the proximal phalanx, in the base frame.
        xp = np.stack([ca * cm, sm, sa * cm], axis=1)
        yp = np.stack([-ca * sm, cm, -sa * sm], axis=1)
        w = g.rail_offset * yp + np.array([bx, by, 0.0])
        xw = np.sum(xp * w, axis=1)
        disc = xw * xw - np.sum(w * w, axis=1) + g.crank**2
        if np.any(disc < 0.0):
            i = int(np.flatnonzero(disc < 0.0)[0])
            raise AssemblyError(
                f"mcp loop of '{self._name}': the crank cannot reach the rail at finger angles "
                f"ab/ad {abad[i]:.6g} rad, MCP {mcp[i]:.6g} rad")
        s = xw + np.sqrt(disc)  # the distal intersection of the crank sphere with the rail
        c = s[:, None] * xp - g.rail_offset * yp
        v = (c - np.array([bx, by, 0.0])) / g.crank
        beta = np.arcsin(np.clip(v[:, 2], -1.0, 1.0))
        psi = np.arctan2(v[:, 1], v[:, 0])
        return psi, beta, s

    def _jacobian(self, qe: np.ndarray) -> np.ndarray:
        g, lp = self._g, self._loops
        qf, aux = self._forward(qe)
        n = qe.shape[0]
        abad, mcp, s = qf[:, 0], qf[:, 1], aux["slide"]
        beta, psi, c = aux["beta"], aux["psi"], aux["c"]
        c1 = g.rail_offset
        # MCP: C_finger(abad, mcp, s) = C_exo(beta, psi); differentiate both sides.
        ca, sa, cm, sm = np.cos(abad), np.sin(abad), np.cos(mcp), np.sin(mcp)
        xp = np.stack([ca * cm, sm, sa * cm], axis=1)
        w_abad = np.broadcast_to([0.0, -1.0, 0.0], (n, 3))
        w_flex = np.stack([-sa, np.zeros(n), ca], axis=1)  # flexion axis after ab/ad
        Gx = np.stack([np.cross(w_abad, c), np.cross(w_flex, c), xp], axis=2)
        u = np.stack([np.cos(psi), np.sin(psi), np.zeros(n)], axis=1)
        up = np.stack([-np.sin(psi), np.cos(psi), np.zeros(n)], axis=1)
        z = np.broadcast_to([0.0, 0.0, 1.0], (n, 3))
        dC_dbeta = g.crank * (-np.sin(beta)[:, None] * u + np.cos(beta)[:, None] * z)
        dC_dpsi = g.crank * np.cos(beta)[:, None] * up
        Ge = np.stack([dC_dbeta, dC_dpsi], axis=2)
        dx = np.linalg.solve(Gx, Ge)  # rows: abad, mcp, s; columns: exo abad, exo mcp
        # PIP: |P + c u4 - C - a u2|^2 = b^2 with C = (s, -c1), P = (L1, 0).
        a, _, cc = g.pip_links
        pp = aux["pip"]
        u2, u2p = _u(pp.input), _up(pp.input)
        u4, u4p = _u(pp.output), _up(pp.output)
        e = np.stack([s, -c1 * np.ones(n)], axis=1) + a * u2
        f = np.stack([self._L1 * np.ones(n), np.zeros(n)], axis=1) + cc * u4
        v = f - e
        g4 = np.sum(v * cc * u4p, axis=1)
        g2 = -np.sum(v * a * u2p, axis=1)
        gs = -v[:, 0]
        dphi4_dphi2, dphi4_ds = -g2 / g4, -gs / g4
        # DIP: fixed ground.
        ad, _, cd = g.dip_links
        dp = aux["dip"]
        gx0, gy0 = g.dip_pivot
        e = np.array([gx0, gy0]) + ad * _u(dp.input)
        f = np.array([self._L2, 0.0]) + cd * _u(dp.output)
        v = f - e
        ddip = np.sum(v * ad * _up(dp.input), axis=1) / np.sum(v * cd * _up(dp.output), axis=1)
        J = np.zeros((n, 4, 4))
        J[:, 0, :2] = dx[:, 0, :]
        J[:, 1, :2] = dx[:, 1, :]
        J[:, 2, :2] = dphi4_ds[:, None] * dx[:, 2, :]
        J[:, 2, 2] = dphi4_dphi2 * lp.pip_sign
        J[:, 3, 3] = ddip * lp.dip_sign
        return J

    # ------------------------------------------------------------------ helpers
    def _dip_ground(self):
        gx0, gy0 = self._g.dip_pivot
        return math.hypot(self._L2 - gx0, -gy0), math.atan2(-gy0, self._L2 - gx0)

    def _derive(self) -> _Loops:
        """Zero offsets (exo zero = straight finger) and signs (positive exo flexes)."""
        g = self._g
        zero = np.zeros((1, 4))
        psi, _, s = self._mcp_inverse(zero[:, 0], zero[:, 1])
        # Branches from the design pose: the input link leaves its pivot dorsally.
        c1 = g.rail_offset
        pip, pip_zero = _design_fourbar(g.pip_links, (s[0], -c1), (self._L1, 0.0),
                                        g.pip_attachment, f"pip loop of '{self._name}'")
        dip, dip_zero = _design_fourbar(g.dip_links, g.dip_pivot, (self._L2, 0.0),
                                        g.dip_attachment, f"dip loop of '{self._name}'")
        loops = _Loops(float(psi[0]), pip_zero, 1.0, dip_zero, 1.0, pip, dip)
        self._loops = loops  # the Jacobian below needs the branches, not yet the signs
        J = self._jacobian(zero)[0]
        return replace(loops, pip_sign=math.copysign(1.0, J[2, 2]),
                       dip_sign=math.copysign(1.0, J[3, 3]))

    def _check_condition(self, J: np.ndarray, max_condition: float, what: str) -> None:
        cond = np.linalg.cond(J)
        worst = int(np.argmax(cond))
        if not cond[worst] <= max_condition:
            raise SingularityError(
                f"{what}: the interaction Jacobian of '{self._name}' has condition number "
                f"{cond[worst]:.3g} > max_condition = {max_condition:.3g}"
                + (f" at row {worst}" if J.shape[0] > 1 else "")
                + "; a loop is near a toggle position")

    @staticmethod
    def _match(qb: np.ndarray, tb: np.ndarray, name: str) -> None:
        if tb.shape[0] != qb.shape[0]:
            raise InvalidInputError(
                f"{name} must have shape ({qb.shape[0]}, 4) to match qe, got {tb.shape}")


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




def _u(t):
    return np.stack([np.cos(t), np.sin(t)], axis=-1)


def _up(t):
    return np.stack([-np.sin(t), np.cos(t)], axis=-1)


def _wrap(x):
    return np.remainder(np.asarray(x) + np.pi, 2.0 * np.pi) - np.pi


START_GEOMETRY = ExoGeometry(**START_GEOMETRY_KW)
