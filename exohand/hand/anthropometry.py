"""Human finger and thumb dimensions from hand length and breadth.

Segment lengths and joint-centre positions follow Buchholz, Armstrong & Goldstein (1992,
*Ergonomics* 35(3)): each is a fixed ratio of hand length HL (axial) or hand breadth HB
(radial). Joint limits of the index and middle fingers are the seed's Table I (captioned
"index (middle)"); the thumb's are the ranges collected in REFERENCE §5.

The objects here are plain geometry: the URDF writer (:mod:`exohand.hand.urdf`) turns them into
models, so a new subject is one call to :func:`hand_geometry`.

Frames (DESIGN.md): hand and finger base frames are x distal, y palmar, z radial for a right
hand. A left hand is the mirror image through the hand's XY plane (z -> -z): positions mirror,
flexion axes stay +z, ab/ad axes flip so that positive ab/ad is still radial deviation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._validate import as_float, check_name
from ..errors import InvalidInputError

__all__ = [
    "DEFAULT_HAND_BREADTH",
    "DEFAULT_HAND_LENGTH",
    "FINGERS",
    "FingerGeometry",
    "JointSpec",
    "LinkSpec",
    "finger_geometry",
    "hand_geometry",
]

DEFAULT_HAND_LENGTH = 0.19  # [m], wrist crease to middle fingertip
DEFAULT_HAND_BREADTH = 0.085  # [m], across the metacarpal heads
FINGERS = ("index", "middle", "thumb")
SIDES = ("right", "left")

# Buchholz et al. 1992: segment length / HL, proximal to distal.
_SEGMENT_RATIOS = {
    "index": (0.245, 0.143, 0.097),
    "middle": (0.266, 0.170, 0.108),
    "thumb": (0.251, 0.196, 0.158),  # metacarpal, proximal, distal
}
# Joint centre of the MCP (fingers) or CMC (thumb): (axial / HL, radial / HB), from the distal
# wrist crease on the 3rd-metacarpal axis.
_BASE_RATIOS = {"index": (0.447, 0.251), "middle": (0.446, 0.0), "thumb": (0.073, 0.196)}
# Segment radii / HB for visuals and inertia: an estimate [E], about 9-7 mm for HB = 85 mm.
_RADIUS_RATIOS = {
    "index": (0.110, 0.100, 0.090),
    "middle": (0.115, 0.105, 0.095),
    "thumb": (0.150, 0.125, 0.110),
}
# Rest abduction of the finger base in the hand (radial deviation) [deg], Buchholz.
_REST_ABDUCTION_DEG = {"index": 15.0, "middle": 6.0}
# Thumb base orientation (our modelling choice, REFERENCE gives none): 40° radial abduction in
# the palm plane, then 60° pronation about the thumb's own axis, so that thumb flexion moves
# its tip distally, palmarly and ulnarly — towards the fingertips (opposition).
_THUMB_ABDUCTION_DEG = 40.0
_THUMB_PRONATION_DEG = 60.0

# Joint limits [deg]: (lower, upper); negative is extension (or ulnar deviation).
_FINGER_LIMITS_DEG = {  # seed Table I, index (middle)
    "mcp_abad": (-35.0, 35.0),
    "mcp": (-30.0, 90.0),
    "pip": (0.0, 110.0),
    "dip": (0.0, 70.0),
}
_THUMB_LIMITS_DEG = {  # REFERENCE §5 [M]; MCP ab/ad: the middle of the ±10…30° spread
    "cmc_abad": (-30.0, 60.0),
    "cmc": (-25.0, 35.0),
    "mcp_abad": (-20.0, 20.0),
    "mcp": (-10.0, 55.0),
    "ip": (-15.0, 80.0),
}
_DENSITY = 1100.0  # [kg/m^3], soft tissue and bone together [E]
# The finger pad (pulp) where a finger touches things: on the palmar skin of the distal
# phalanx, this far along it [E] (the pulp's centre lies past the middle of the phalanx).
PAD_FRACTION = 0.6
# The radial side of the distal phalanx, where a lateral (key) pinch's thumb presses: at the
# pad's distance along the phalanx, on its radial skin surface [E]. The key-pinch protocol of
# strength testing (Mathiowetz et al. 1984) names the middle phalanx's side; exohand's contact
# sites all hang from the distal phalanx (the vectorised chain and the IK's soft-tissue cores
# take a contact on the last link), so the side site is its distal neighbour.
SIDE_FINGERS = ("index", "middle")  # the thumb's side opposes nothing in the taxonomy
# The pulp is a patch of skin, not a point: a pad touches a surface where its skin faces it.
# Three more sites on it, each on the distal phalanx's skin surface with its own facing
# [E]: ``pad_distal`` turned PAD_PITCH_DEG from the palmar side towards the tip (on the
# fingertip's end sphere: flat faces and cylinders pinched with the fingertip tilted onto
# them), ``pad_radial`` / ``pad_ulnar`` rolled PAD_ROLL_DEG about the phalanx towards its
# radial / ulnar side, as far along it as the pad. The grasp search draws one per candidate.
PAD_PITCH_DEG = 30.0
PAD_ROLL_DEG = 25.0
PULP_SITES = ("pad_distal", "pad_radial", "pad_ulnar")


@dataclass(frozen=True)
class JointSpec:
    """One revolute joint of a finger chain.

    Attributes
    ----------
    name : str
        Joint name, e.g. ``"index_pip"``.
    origin : tuple of float
        Joint position in the parent link frame [m].
    axis : tuple of float
        Unit rotation axis in the joint frame (which is parallel to the parent link frame).
    lower, upper : float
        Range of motion [rad].
    kind : str
        ``"abad"`` (ab/adduction) or ``"flexion"``.
    """

    name: str
    origin: tuple[float, float, float]
    axis: tuple[float, float, float]
    lower: float
    upper: float
    kind: str


@dataclass(frozen=True)
class LinkSpec:
    """The rigid segment a joint moves: a phalanx (length > 0) or a knuckle between two axes.

    Attributes
    ----------
    name : str
        Link name, e.g. ``"index_proximal"``.
    length : float
        Extent along the link's +x [m] (0 for a knuckle).
    radius : float
        Radius of the segment's cylinder [m] (visuals, inertia).
    """

    name: str
    length: float
    radius: float

    @property
    def mass(self) -> float:
        """Mass of a solid cylinder (a sphere for a knuckle) of tissue density [kg]."""
        if self.length == 0.0:
            return _DENSITY * 4.0 / 3.0 * math.pi * self.radius**3
        return _DENSITY * math.pi * self.radius**2 * self.length


@dataclass(frozen=True)
class FingerGeometry:
    """Geometry of one finger (or the thumb) of one hand.

    Attributes
    ----------
    name : str
        ``"index"``, ``"middle"`` or ``"thumb"``.
    side : str
        ``"right"`` or ``"left"``.
    joints : tuple of JointSpec
        Proximal to distal, in the DOF order of DESIGN.md.
    links : tuple of LinkSpec
        ``links[i]`` is the child link of ``joints[i]``.
    tip_length : float
        Distance from the last joint to the fingertip along the distal link's +x [m].
    base_position : tuple of float
        MCP (or CMC) centre in the hand frame [m].
    base_rotation : tuple of tuple of float
        Rotation of the finger base frame in the hand frame (3x3, row-major).
    """

    name: str
    side: str
    joints: tuple[JointSpec, ...]
    links: tuple[LinkSpec, ...]
    tip_length: float
    base_position: tuple[float, float, float]
    base_rotation: tuple[tuple[float, float, float], ...]

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names, proximal to distal."""
        return tuple(j.name for j in self.joints)

    @property
    def segment_lengths(self) -> tuple[float, ...]:
        """Lengths of the phalanges (metacarpal, proximal, distal for the thumb) [m]."""
        return tuple(link.length for link in self.links if link.length > 0.0)

    @property
    def total_length(self) -> float:
        """Sum of the segment lengths [m]: the fingertip distance at zero angles."""
        return float(sum(self.segment_lengths))

    @property
    def pad_position(self) -> tuple[float, float, float]:
        """The finger pad in the distal link frame [m]: on its palmar (+y) skin surface."""
        distal = self.links[-1]
        return (PAD_FRACTION * distal.length, distal.radius, 0.0)

    @property
    def side_position(self) -> tuple[float, float, float] | None:
        """The radial side of the distal phalanx in its link frame [m] (None for the thumb).

        On the skin surface towards the thumb (+z for a right hand, −z for a left one), as far
        along the phalanx as the pad.
        """
        if self.name not in SIDE_FINGERS:
            return None
        distal = self.links[-1]
        radial = 1.0 if self.side == "right" else -1.0
        return (PAD_FRACTION * distal.length, 0.0, radial * distal.radius)

    @property
    def pulp_positions(self) -> dict[str, tuple[float, float, float]]:
        """The pulp's other contact sites in the distal link frame [m] (:data:`PULP_SITES`).

        On the skin surface: ``pad_distal`` on the end sphere (radius the phalanx's, centred
        at its end), :data:`PAD_PITCH_DEG` from the palmar side towards the tip; ``pad_radial``
        and ``pad_ulnar`` on the cylinder at the pad's distance, :data:`PAD_ROLL_DEG` about
        the axis towards the radial side (+z for a right hand, −z for a left one) and away.
        """
        distal = self.links[-1]
        r, x = distal.radius, PAD_FRACTION * distal.length
        pitch, roll = math.radians(PAD_PITCH_DEG), math.radians(PAD_ROLL_DEG)
        radial = 1.0 if self.side == "right" else -1.0
        return {
            "pad_distal": (distal.length + r * math.sin(pitch), r * math.cos(pitch), 0.0),
            "pad_radial": (x, r * math.cos(roll), radial * r * math.sin(roll)),
            "pad_ulnar": (x, r * math.cos(roll), -radial * r * math.sin(roll)),
        }

    @property
    def lower(self) -> np.ndarray:
        """Lower joint limits [rad]."""
        return np.array([j.lower for j in self.joints])

    @property
    def upper(self) -> np.ndarray:
        """Upper joint limits [rad]."""
        return np.array([j.upper for j in self.joints])


def finger_geometry(
    name: str,
    *,
    hand_length: float = DEFAULT_HAND_LENGTH,
    hand_breadth: float = DEFAULT_HAND_BREADTH,
    side: str = "right",
) -> FingerGeometry:
    """Geometry of one finger from hand length and breadth (Buchholz ratios).

    Parameters
    ----------
    name : str
        ``"index"``, ``"middle"`` or ``"thumb"``.
    hand_length : float
        Wrist crease to middle fingertip [m]; 0.12 to 0.26 m.
    hand_breadth : float
        Breadth across the metacarpal heads [m]; 0.05 to 0.13 m.
    side : str
        ``"right"`` or ``"left"`` (the mirror image).

    Returns
    -------
    FingerGeometry
    """
    check_name(name, FINGERS, "finger")
    check_name(side, SIDES, "side")
    _check_dimension("hand_length", hand_length, 0.12, 0.26)
    _check_dimension("hand_breadth", hand_breadth, 0.05, 0.13)
    s = 1.0 if side == "right" else -1.0
    abad_axis = (0.0, -s, 0.0)  # rotation about -y (right hand) moves the tip towards +z
    flex_axis = (0.0, 0.0, 1.0)  # rotation about +z curls the finger towards +y (palmar)
    lengths = tuple(r * hand_length for r in _SEGMENT_RATIOS[name])
    radii = tuple(r * hand_breadth for r in _RADIUS_RATIOS[name])
    if name == "thumb":
        spec = (
            ("cmc_abad", (0.0, 0.0, 0.0), abad_axis, "abad", ("cmc_link", 0.0, radii[0])),
            ("cmc", (0.0, 0.0, 0.0), flex_axis, "flexion", ("metacarpal", lengths[0], radii[0])),
            ("mcp_abad", (lengths[0], 0.0, 0.0), abad_axis, "abad", ("mcp_link", 0.0, radii[1])),
            ("mcp", (0.0, 0.0, 0.0), flex_axis, "flexion", ("proximal", lengths[1], radii[1])),
            ("ip", (lengths[1], 0.0, 0.0), flex_axis, "flexion", ("distal", lengths[2], radii[2])),
        )
        limits = _THUMB_LIMITS_DEG
    else:
        spec = (
            ("mcp_abad", (0.0, 0.0, 0.0), abad_axis, "abad", ("knuckle", 0.0, radii[0])),
            ("mcp", (0.0, 0.0, 0.0), flex_axis, "flexion", ("proximal", lengths[0], radii[0])),
            ("pip", (lengths[0], 0.0, 0.0), flex_axis, "flexion",
             ("intermediate", lengths[1], radii[1])),
            ("dip", (lengths[1], 0.0, 0.0), flex_axis, "flexion", ("distal", lengths[2], radii[2])),
        )
        limits = _FINGER_LIMITS_DEG
    joints, links = [], []
    for short, origin, axis, kind, (link, length, radius) in spec:
        lo, hi = limits[short]
        joints.append(
            JointSpec(f"{name}_{short}", origin, axis, math.radians(lo), math.radians(hi), kind)
        )
        links.append(LinkSpec(f"{name}_{link}", length, radius))

    axial, radial = _BASE_RATIOS[name]
    base_position = (axial * hand_length, 0.0, s * radial * hand_breadth)
    if name == "thumb":
        rot = _rot_abduction(math.radians(_THUMB_ABDUCTION_DEG)) @ _rot_x(
            -math.radians(_THUMB_PRONATION_DEG)
        )
    else:
        rot = _rot_abduction(math.radians(_REST_ABDUCTION_DEG[name]))
    if s < 0:
        mirror = np.diag([1.0, 1.0, -1.0])
        rot = mirror @ rot @ mirror  # the mirror image of a rotation is a rotation
    return FingerGeometry(
        name=name,
        side=side,
        joints=tuple(joints),
        links=tuple(links),
        tip_length=lengths[-1],
        base_position=base_position,
        base_rotation=tuple(tuple(float(v) for v in row) for row in rot),
    )


def hand_geometry(
    *,
    hand_length: float = DEFAULT_HAND_LENGTH,
    hand_breadth: float = DEFAULT_HAND_BREADTH,
    side: str = "right",
    fingers: tuple[str, ...] = FINGERS,
) -> dict[str, FingerGeometry]:
    """Geometry of every finger of one hand, by name (see :func:`finger_geometry`)."""
    return {
        f: finger_geometry(f, hand_length=hand_length, hand_breadth=hand_breadth, side=side)
        for f in fingers
    }


def _check_dimension(name: str, value: float, lo: float, hi: float) -> None:
    v = float(value) if isinstance(value, (float, np.floating)) else as_float(value, name, "m")
    if not (lo <= v <= hi):  # also rejects NaN and inf  # also rejects NaN
        raise InvalidInputError(
            f"{name} = {value!r} m is outside the anthropometric range [{lo}, {hi}] m"
        )


def _rot_abduction(angle: float) -> np.ndarray:
    """Rotation about -y by ``angle``: radial deviation of +x towards +z."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])


def _rot_x(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
