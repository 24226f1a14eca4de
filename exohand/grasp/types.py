"""Grasp types from the human grasp taxonomy (Feix et al. 2016), as the planner uses them.

Feix, Romero, Schmiedmayer, Dollar and Kragic, "The GRASP Taxonomy of Human Grasp Types",
*IEEE Transactions on Human-Machine Systems* 46(1), 2016, classify 33 human grasps by
opposition type (pad, palm, side), the virtual fingers (VF) that oppose each other, thumb
position and power/precision. :data:`GRASP_TYPES` holds the ones a hand of thumb, index and
middle finger with pad (or side) contacts can make, keyed by the taxonomy's names in snake
case; each says which fingers touch, where (the pad, the tip or the side), with which contact
model, whether the palm is a contact surface, and its preshape.

A preshape is a box of postures per finger, between ``open`` and ``closed`` [rad] joint by
joint, in exohand's joint order (index/middle: MCP ab/ad, MCP, PIP, DIP; thumb: CMC ab/ad, CMC,
MCP ab/ad, MCP, IP); the planner draws its warm starts in it and keeps the best-opposed
(``exohand.grasp.search._Preshapes``). The boxes are estimates [E] for exohand's default hand,
from a search for opposition (below); a finger they do not fit (another hand) draws from the
middle half of its range. Users add their own types by building a :class:`GraspType`.

The fingertip's own end is not a contact site here: exohand's ``tip`` frame is the centre of
the fingertip's end sphere, inside the finger, so ``tip_pinch`` touches with the pad too, its
fingers curled so that the pads meet near the tips.

Side opposition (``lateral``, the key pinch) presses the thumb's pad against the index
finger's radial side: that finger touches with its ``side`` site (the distal phalanx's radial
skin, :data:`exohand.hand.anthropometry.SIDE_FINGERS`), named in :attr:`GraspType.sides`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .._validate import as_float, check_name
from ..errors import InvalidInputError
from .contacts import MAX_TORSION, MODELS

__all__ = ["GRASP_TYPES", "PALM", "GraspType"]

PALM = "palm"  # the contact "finger" of a palm-opposed grasp: the hand link itself
# Soft-finger torsional friction length γ [m]: |τ_n| ≤ γ f_n. A uniform-pressure contact disc
# of radius a twists at (2/3) μ a f_n; a fingertip pad's patch is 8-12 mm across at 1-2 N, so
# with μ ≈ 1, γ ≈ 3-4 mm [E].
PAD_TORSION = 0.0035
TIP_TORSION = 0.002  # [m] the same for the smaller patch near the fingertip (≈ 6 mm across) [E]


@dataclass(frozen=True)
class GraspType:
    """One grasp of the taxonomy: who touches, where, how, and the preshape.

    Parameters
    ----------
    name : str
        Snake-case taxonomy name.
    fingers : tuple of str
        Fingers whose pad (or tip) touches the object (two or more).
    point : str
        ``"pad"`` or ``"tip"``: which point of each finger touches (but the ``sides``).
    model : str
        Contact model of the finger contacts, ``"point"`` or ``"soft"``.
    torsion : float
        Soft-finger torsional friction length [m] (``model="soft"`` only).
    palm : bool
        The palm's palmar face is a contact surface too (palm opposition).
    open, closed : dict of str to tuple of float
        The preshape's two ends per finger [rad].
    feix : int
        Number of the grasp in Feix et al. 2016, Fig. 3.
    opposition : str
        ``"pad"``, ``"palm"`` or ``"side"`` (the taxonomy's opposition type).
    description : str
        One line for tables and the CLI.
    sides : tuple of str
        Fingers of ``fingers`` that touch with their radial side (the ``"side"`` site)
        instead of ``point``: the index finger of a lateral pinch.
    """

    name: str
    fingers: tuple[str, ...]
    point: str = "pad"
    model: str = "point"
    torsion: float = 0.0
    palm: bool = False
    open: dict = field(default_factory=dict)
    closed: dict = field(default_factory=dict)
    feix: int = 0
    opposition: str = "pad"
    description: str = ""
    sides: tuple[str, ...] = ()

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise InvalidInputError(f"a GraspType needs a name, got {self.name!r}")
        if (not isinstance(self.fingers, tuple) or len(set(self.fingers)) != len(self.fingers)
                or len(self.fingers) + int(bool(self.palm)) < 2
                or not all(isinstance(f, str) for f in self.fingers)):
            raise InvalidInputError(f"GraspType {self.name!r}: fingers must be a tuple of "
                                    f"distinct finger names, two or more with the palm, got "
                                    f"{self.fingers!r}")
        check_name(self.point, ("pad", "tip"), "contact point")
        check_name(self.model, MODELS, "contact model")
        as_float(self.torsion, "torsion", "m", lo=0.0, hi=MAX_TORSION)
        check_name(self.opposition, ("pad", "palm", "side"), "opposition type")
        if (not isinstance(self.sides, tuple) or not all(isinstance(f, str) for f in self.sides)
                or set(self.sides) - set(self.fingers)):
            raise InvalidInputError(f"GraspType {self.name!r}: sides must be a tuple of the "
                                    f"grasp's fingers ({', '.join(self.fingers)}), got "
                                    f"{self.sides!r}")
        for label, shape in (("open", self.open), ("closed", self.closed)):
            if not isinstance(shape, dict) or set(shape) - set(self.fingers):
                raise InvalidInputError(f"GraspType {self.name!r}: {label} must map fingers "
                                        f"of the grasp to joint angles [rad], got {shape!r}")
            for f, v in shape.items():
                if not all(isinstance(x, (int, float)) and math.isfinite(x) for x in v):
                    raise InvalidInputError(f"GraspType {self.name!r}: {label}[{f!r}] must be "
                                            f"finite angles [rad], got {v!r}")
        if set(self.open) != set(self.closed):
            raise InvalidInputError(f"GraspType {self.name!r}: open and closed must name the "
                                    "same fingers")

    @property
    def points(self) -> str | dict[str, str]:
        """Each finger's contact site: ``point`` itself if no finger touches with its side."""
        if not self.sides:
            return self.point
        return {f: self.site(f) for f in self.fingers}

    def site(self, finger: str) -> str:
        """The contact site of ``finger``: ``"side"`` for :attr:`sides`, else :attr:`point`."""
        return "side" if finger in self.sides else self.point

    @property
    def contacts(self) -> tuple[str, ...]:
        """The contact surfaces: the fingers, then :data:`PALM` for a palm-opposed grasp."""
        return self.fingers + ((PALM,) if self.palm else ())


# Thumb–index opposition on exohand's hand needs the index curled (MCP ≥ 1.3, PIP ≥ 1.3 rad) and
# the thumb's IP flexed (≈ 1 rad): a random search over both fingers' ranges for pads facing
# each other within 20° at 20-100 mm apart found them there (``python
# benchmarks/preshape_search.py``); the pinch and tripod boxes span that region.
_THUMB_OPEN = (-0.5, -0.3, 0.0, -0.15, 0.6)
_THUMB_CLOSED = (0.5, 0.6, 0.0, 0.6, 1.4)
GRASP_TYPES: dict[str, GraspType] = {
    "tip_pinch": GraspType(
        # soft: two point contacts are never in force closure (nothing resists a moment
        # about the line between them); the tips' patch is smaller than the pads'
        "tip_pinch", ("thumb", "index"), point="pad", model="soft", torsion=TIP_TORSION,
        feix=24,
        open={"index": (-0.3, 0.9, 1.2, 0.8), "thumb": _THUMB_OPEN},
        closed={"index": (0.6, 1.57, 1.92, 1.22), "thumb": _THUMB_CLOSED},
        description="thumb and index meet at their fingertips, both fingers curled (the pads "
                    "near the tips touch); soft fingers"),
    "palmar_pinch": GraspType(
        "palmar_pinch", ("thumb", "index"), point="pad", model="soft", torsion=PAD_TORSION,
        feix=9,
        open={"index": (-0.3, 0.9, 1.0, 0.2), "thumb": _THUMB_OPEN},
        closed={"index": (0.6, 1.57, 1.92, 0.8), "thumb": _THUMB_CLOSED},
        description="thumb and index pads oppose, the fingers nearly straight; soft fingers"),
    "tripod": GraspType(
        "tripod", ("thumb", "index", "middle"), point="pad", model="point", feix=14,
        open={"index": (-0.3, 0.6, 0.8, 0.4), "middle": (-0.3, 0.6, 0.8, 0.4),
              "thumb": _THUMB_OPEN},
        closed={"index": (0.5, 1.57, 1.92, 1.22), "middle": (0.5, 1.57, 1.92, 1.22),
                "thumb": _THUMB_CLOSED},
        description="thumb, index and middle pads around the object; point contacts"),
    "lateral": GraspType(
        # the box: each joint's 10th-90th percentile over the postures whose thumb pad and
        # index side face each other within 20° at 5-40 mm (``python
        # benchmarks/preshape_search.py --site side``, 40 000 drawn, seed 1) [E]
        "lateral", ("thumb", "index"), point="pad", model="soft", torsion=PAD_TORSION,
        sides=("index",), feix=16, opposition="side",
        open={"index": (-0.44, 0.52, 0.53, 0.17), "thumb": (0.28, -0.25, 0.0, -0.08, 0.05)},
        closed={"index": (0.24, 1.46, 1.85, 1.12), "thumb": (0.78, 0.32, 0.0, 0.74, 0.98)},
        description="key pinch: the thumb's pad presses the object against the index "
                    "finger's radial side (the distal phalanx's); soft fingers"),
    "medium_wrap": GraspType(
        "medium_wrap", ("thumb", "index", "middle"), point="pad", model="point", palm=True,
        feix=3, opposition="palm",
        open={"index": (0.0, 0.5, 0.6, 0.4), "middle": (0.0, 0.5, 0.6, 0.4),
              "thumb": (0.3, 0.2, 0.0, 0.2, 0.2)},
        closed={"index": (0.0, 1.4, 1.7, 1.0), "middle": (0.0, 1.4, 1.7, 1.0),
                "thumb": (0.5, 0.6, 0.0, 0.8, 0.9)},
        description="the palm against the object, the fingers' pads wrapped round its far "
                    "side, the thumb closing on it; point contacts"),
}
