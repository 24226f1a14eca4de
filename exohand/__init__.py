"""exohand: human finger, hand-exoskeleton and closed-loop linkage models.

Map between what a controller needs — finger and exoskeleton joint angles, fingertip position,
joint torques and fingertip force — for a human finger wearing a Maestro-style exoskeleton.
SI units throughout (m, rad, N, N·m, s).
"""

from . import (
    anthropometry,
    assets,
    calibration,
    control,
    drives,
    errors,
    experiments,
    holding,
    ik,
    linkage,
    loops,
    models,
    rom,
    statics,
    tasks,
    testbed,
    transmission,
    urdf,
)
from .errors import (
    ActuatorLimitError,
    AssemblyError,
    ExohandError,
    InvalidInputError,
    JointLimitError,
    ModelError,
    SingularityError,
    UnreachableTargetError,
)
from .exo import (
    BuiltFingerExo,
    ExoGeometry,
    ExoModule,
    FingerExo,
    ReducedFingerExo,
    ThumbExo,
    ThumbExoGeometry,
)
from .finger import Finger
from .hand import Hand
from .hand_exo import HandExo
from .ik import IKResult
from .transmission import SEA, Backlash, SmoothBacklashInverse, identify_backlash

__version__ = "0.1.0"

__all__ = [
    "SEA",
    "ActuatorLimitError",
    "AssemblyError",
    "Backlash",
    "BuiltFingerExo",
    "ExoGeometry",
    "ExoModule",
    "ExohandError",
    "Finger",
    "FingerExo",
    "Hand",
    "HandExo",
    "IKResult",
    "InvalidInputError",
    "JointLimitError",
    "ModelError",
    "ReducedFingerExo",
    "SingularityError",
    "SmoothBacklashInverse",
    "ThumbExo",
    "ThumbExoGeometry",
    "UnreachableTargetError",
    "__version__",
    "anthropometry",
    "assets",
    "calibration",
    "control",
    "drives",
    "errors",
    "experiments",
    "holding",
    "identify_backlash",
    "ik",
    "linkage",
    "loops",
    "models",
    "rom",
    "statics",
    "tasks",
    "testbed",
    "transmission",
    "urdf",
]
