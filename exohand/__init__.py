"""exohand: human finger, hand-exoskeleton and closed-loop linkage models.

Map between what a controller needs — finger and exoskeleton joint angles, fingertip position,
joint torques and fingertip force — for a human finger wearing a Maestro-style exoskeleton.
SI units throughout (m, rad, N, N·m, s).
"""

from . import anthropometry, assets, errors, urdf
from .errors import (
    AssemblyError,
    ExohandError,
    InvalidInputError,
    JointLimitError,
    ModelError,
    SingularityError,
    UnreachableTargetError,
)
from .finger import Finger
from .hand import Hand

__version__ = "0.1.0"

__all__ = [
    "AssemblyError",
    "ExohandError",
    "Finger",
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
    "urdf",
]
