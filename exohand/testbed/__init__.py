"""The virtual testbed: the MuJoCo plant, the ideal plant for wiring tests, the experiments.

:mod:`.plant` is the physics plant that stands in for the hardware (the seed's finger), and
:mod:`.hand_plant` its whole-hand sibling (index, middle and thumb wearing the exo, holding
an object); neither imports model code (the import contract in ``pyproject.toml`` checks
it). :mod:`.ideal` is a model-based plant for wiring tests only. :mod:`.experiments` runs the
seed's protocols and ``reproduce``; :mod:`.task` reads their task files. ``Plant``,
``HandPlant`` and their parameter tables are loaded on first use, so that ``import exohand``
does not import MuJoCo.
"""

import importlib
from typing import Any

from . import experiments, ideal, task
from .ideal import IdealPlant
from .task import TestbedTask

_PLANT_NAMES = ("PARAMETERS", "Parameter", "Plant", "sample_parameters")
_HAND_PLANT_NAMES = ("HandMeasurement", "HandPlant", "hand_parameter_table",
                     "sample_hand_parameters")

__all__ = ["IdealPlant", "TestbedTask", "experiments", "hand_plant", "ideal", "plant", "task",
           *_PLANT_NAMES, *_HAND_PLANT_NAMES]


def __getattr__(name: str) -> Any:
    if name == "plant" or name in _PLANT_NAMES:
        plant = importlib.import_module(f"{__name__}.plant")
        return plant if name == "plant" else getattr(plant, name)
    if name == "hand_plant" or name in _HAND_PLANT_NAMES:
        module = importlib.import_module(f"{__name__}.hand_plant")
        return module if name == "hand_plant" else getattr(module, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
