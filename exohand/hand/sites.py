"""A finger's contact sites, and a grasp's choice of one per finger.

A finger touches an object at one of its sites: ``"tip"`` (the centre of the fingertip's end
sphere: a point the IK places, not skin), ``"pad"`` (the pulp, the palmar skin of the distal
phalanx), the pulp's other sites ``"pad_distal"``, ``"pad_radial"`` and ``"pad_ulnar"``
(its skin tilted towards the tip or rolled towards either side,
:data:`~exohand.hand.anthropometry.PULP_SITES`: the pulp is a patch, and it touches where it
faces the surface) or ``"side"`` (the distal phalanx's radial skin, where a lateral pinch's
thumb presses; exohand's index and middle fingers). A grasp names one site for every finger or
one per finger (a lateral pinch: the thumb's pad, the index finger's side).
"""

from __future__ import annotations

from collections.abc import Mapping

from .._validate import check_name
from ..errors import InvalidInputError
from .anthropometry import PULP_SITES

__all__ = ["POINTS", "PULP", "point_of", "site_frame", "sites"]

PULP = ("pad", *PULP_SITES)  # the pulp's sites: the pad first
POINTS = ("tip", *PULP, "side")  # a finger's contact sites (``side``: index and middle only)


def point_of(point: str | Mapping[str, str], finger: str) -> str:
    """The contact site of ``finger`` in ``point``: one site for every finger, or one per finger.

    Parameters
    ----------
    point : str or mapping of str to str
        One of :data:`POINTS` for every finger, or a mapping finger name → one of them (a
        lateral pinch: the thumb's pad against the index finger's side).
    finger : str
        The finger asked about.
    """
    if isinstance(point, str):
        return point
    if isinstance(point, Mapping):
        if finger not in point:
            raise InvalidInputError(f"point names a contact site per finger but none for "
                                    f"{finger!r} (it names {sorted(map(repr, point))})")
        return point[finger]
    raise InvalidInputError(f"point must be one of {', '.join(POINTS)} or a mapping finger -> "
                            f"one of them, got {point!r}")


def sites(hand, point) -> str | dict[str, str]:
    """A grasp's contact site per finger of ``hand``, checked: ``point`` itself if it is one site.

    ``point``: one of :data:`POINTS` for every finger, or a mapping finger → site
    (the IK holds every finger of the hand: the ones the mapping does not name, which do not
    touch, take the pad). A site a finger does not have (the thumb's side) is a ModelError.
    """
    if isinstance(point, str):
        check_name(point, POINTS, "point")
        if point not in ("tip", "pad"):  # a site a finger may lack (a ModelError)
            for name in hand.finger_names:
                hand.finger(name)._point(point)
        return point
    if not isinstance(point, Mapping):
        raise InvalidInputError(f"point must be one of {', '.join(POINTS)} or a mapping "
                                f"finger -> one of them, got {point!r}")
    unknown = set(point) - set(hand.finger_names)
    if unknown:
        raise InvalidInputError(f"point names fingers the hand does not have: "
                                f"{sorted(map(repr, unknown))} (fingers: "
                                f"{', '.join(hand.finger_names)})")
    out = {}
    for name in hand.finger_names:
        out[name] = check_name(point.get(name, "pad"), POINTS, f"point[{name!r}]")
        hand.finger(name)._point(out[name])  # the finger has that site
    return out


def site_frame(finger, site: str) -> str:
    """The name of ``finger``'s frame for contact site ``site`` (one of :data:`POINTS`)."""
    return finger.model.frames[finger._point(site)[0]].name
