"""The Maestro-style exoskeleton: linkage closed forms, finger modules, the hand's exo, drives.

:mod:`.linkage` holds the slider-crank and four-bar closed forms; :mod:`.modules` the finger
modules built on them (angles both ways, the interaction Jacobian, Eq. 6 torques);
:mod:`.hand_exo` the three modules of a hand; :mod:`.transmission` the series-elastic Bowden
cable, its backlash and the smooth backlash inverse; :mod:`.drives` each exo joint's SEA and
motor; :mod:`.rom` range-of-motion coverage and the geometry fit; :mod:`.loops` the numerical
loop closure of closed-loop URDFs; :mod:`.statics` the quasi-static chain; :mod:`.urdf` the
exo URDF writer.
"""

from . import (
    drive_specs,
    drives,
    hand_exo,
    linkage,
    loops,
    modules,
    rom,
    statics,
    transmission,
    urdf,
)
from .hand_exo import HandExo
from .modules import *  # noqa: F403 - the package re-exports its engine module's public names
from .transmission import SEA, Backlash, SmoothBacklashInverse, identify_backlash

__all__ = [*modules.__all__, "HandExo", "SEA", "Backlash", "SmoothBacklashInverse",
           "drive_specs", "drives", "hand_exo", "identify_backlash", "linkage", "loops", "modules",
           "rom", "statics", "transmission", "urdf"]
