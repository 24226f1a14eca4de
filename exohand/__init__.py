"""exohand: human finger, hand-exoskeleton and closed-loop linkage models.

Map between what a controller needs — finger and exoskeleton joint angles, fingertip position,
joint torques and fingertip force — for a human finger wearing a Maestro-style exoskeleton.
SI units throughout (m, rad, N, N·m, s).
"""

from . import anthropometry, assets, errors, linkage, rom, urdf
from .errors import (
    AssemblyError,
    ExohandError,
    InvalidInputError,
    JointLimitError,
    ModelError,
    SingularityError,
    UnreachableTargetError,
)
from .exo import ExoGeometry, FingerExo
from .finger import Finger
from .hand import Hand

__version__ = "0.1.0"

__all__ = [
    "AssemblyError",
    "ExoGeometry",
    "ExohandError",
    "Finger",
    "FingerExo",
    "Hand",
    "InvalidInputError",
    "JointLimitError",
    "ModelError",
    "SingularityError",
    "UnreachableTargetError",
    "__version__",
    "anthropometry",
    "assets",
    "errors",
    "linkage",
    "rom",
    "urdf",
]
