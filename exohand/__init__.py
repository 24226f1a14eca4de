"""exohand: human finger, hand-exoskeleton and closed-loop linkage models.

Map between what a controller needs — finger and exoskeleton joint angles, fingertip position,
joint torques and fingertip force — for a hand wearing a Maestro-style exoskeleton. SI units
throughout (m, rad, N, N·m, s).

The package's layers, each a folder, import downwards only (``pyproject.toml``'s import
contract): ``cli`` > ``tasks`` > ``testbed`` > ``viz`` > ``grasp``, ``control`` > ``models`` >
``exo`` > ``hand`` > ``types``, ``assets``, ``_validate``, ``errors``. The hand and exo models
load with ``import exohand``; the other layers on first use (so that importing exohand does not
import MuJoCo or matplotlib).
"""

import importlib
from typing import Any

from . import errors, exo, hand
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
    SEA,
    Backlash,
    BuiltFingerExo,
    ExoGeometry,
    ExoModule,
    FingerExo,
    HandExo,
    ReducedFingerExo,
    SmoothBacklashInverse,
    ThumbExo,
    ThumbExoGeometry,
    identify_backlash,
)
from .hand import Finger, Hand, IKResult

__version__ = "0.1.0"

_LAZY = ("assets", "control", "grasp", "models", "tasks", "testbed", "types", "viz")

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
    "errors",
    "exo",
    "hand",
    "identify_backlash",
    *_LAZY,
]


def __getattr__(name: str) -> Any:
    # The upper layers load on first use: `eh.grasp`, `eh.testbed.Plant`, ...
    if name in _LAZY:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
