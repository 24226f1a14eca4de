"""The seed's experiments as task files (``kind = "testbed"``): :class:`TestbedTask` and its parser.

A testbed task names a protocol of :mod:`exohand.testbed.experiments` (seed §IV.B), its
reference (units in the key names, converted to SI here), the run's duration and seed, and the
seed's reported values to compare with.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._io import EXPECTED, check, read_task_file, task_names
from ..errors import InvalidInputError

__all__ = ["PROTOCOLS", "TestbedTask", "parse_testbed_task", "testbed_tasks"]

PROTOCOLS = ("exo_joint_tracking", "finger_angle_tracking", "fingertip_path", "fingertip_force",
             "fingertip_impedance", "fingertip_surface", "model_evaluation", "motor_tracking")


@dataclass(frozen=True)
class TestbedTask:
    """One experiment of seed §IV.B, as loaded from ``tasks/<name>.toml``.

    Attributes
    ----------
    name, description, protocol : str
        Identification; ``protocol`` is one of :data:`PROTOCOLS`.
    duration : float
        [s].
    seed : int
        Seeds the plant's errors and noise.
    reference : dict
        Protocol parameters (SI: angles in rad, lengths in m, forces in N, frequencies in Hz).
    paper : dict of str to float
        The seed's reported values, by metric name.
    source : str
        The file it came from.
    gravity : tuple of float
        Direction of gravity in the finger base frame (the hand's orientation; default palm
        down: +y, palmar, points down).
    """

    __test__ = False  # not a pytest test class, despite the name

    name: str
    description: str
    protocol: str
    duration: float
    seed: int
    reference: dict[str, Any]
    paper: dict[str, float]
    source: str = ""
    gravity: tuple[float, float, float] = (0.0, 1.0, 0.0)



def parse_testbed_task(data: dict, source: str) -> TestbedTask:
    """A testbed experiment (seed §IV.B) from its TOML table (``source`` names the file)."""
    top = {"name": "str", "description": "str", "kind": "kind", "protocol": "protocol",
           "duration_s": "positive", "seed": "seed", "reference": None, "paper": None,
           "gravity_direction": "unit"}
    for key in data:
        if key not in top:
            raise InvalidInputError(f"{source}: unknown key '{key}' in the top level; expected "
                                    f"one of: {', '.join(sorted(top))}")
    for key in ("name", "kind", "protocol", "duration_s", "reference"):
        if key not in data:
            raise InvalidInputError(f"{source}: missing key '{key}'")
    protocol = data["protocol"]
    if protocol not in PROTOCOLS:
        raise InvalidInputError(f"{source}: key 'protocol' must be one of: "
                                f"{', '.join(PROTOCOLS)}, got {protocol!r}")
    schema = _TESTBED_SCHEMA["fingertip_path" if protocol == "fingertip_path" else protocol]
    ref = data["reference"]
    if not isinstance(ref, dict):
        raise InvalidInputError(f"{source}: [reference] must be a table")
    for key in ref:
        if key not in schema:
            raise InvalidInputError(
                f"{source}: unknown key 'reference.{key}' in [reference]; expected one of: "
                f"{', '.join(sorted(schema))}")
    reference = {}
    for key, kind in schema.items():
        if key not in ref:
            raise InvalidInputError(f"{source}: missing key 'reference.{key}' ({EXPECTED[kind]})")
        value = check(ref[key], kind, f"reference.{key}", source)
        name, scale = _si(key)
        reference[name] = (np.asarray(value) * scale).tolist() if isinstance(value, list) else (
            value * scale if isinstance(value, float) else value)
    paper = data.get("paper", {})
    if not isinstance(paper, dict):
        raise InvalidInputError(f"{source}: [paper] must be a table of metric = number")
    for key, value in paper.items():
        check(value, "number", f"paper.{key}", source)
    return TestbedTask(
        name=check(data["name"], "str", "name", source),
        description=check(data.get("description", ""), "str", "description", source),
        protocol=protocol, duration=check(data["duration_s"], "positive", "duration_s", source),
        seed=check(data.get("seed", 0), "seed", "seed", source), reference=reference,
        paper={k: float(v) for k, v in paper.items()}, source=source,
        gravity=tuple(float(x) for x in check(data.get("gravity_direction", [0.0, 1.0, 0.0]),
                                               "unit", "gravity_direction", source)))


def _si(key: str) -> tuple[str, float]:
    """Strip the unit from a key and give the factor to SI (degrees -> rad)."""
    for suffix, factor in (("_deg", math.pi / 180.0), ("_hz", 1.0), ("_m", 1.0), ("_N", 1.0)):
        if key.endswith(suffix):
            base = key[: -len(suffix)]
            return {"frequencies": "frequencies"}.get(base, base), factor
    return key, 1.0


_SINES = {"offset_deg": "pair", "amplitude_deg": "pair", "frequency_hz": "pair",
          "phase_deg": "pair"}


_TESTBED_SCHEMA = {
    "exo_joint_tracking": _SINES,
    "finger_angle_tracking": _SINES,
    "model_evaluation": _SINES,
    "fingertip_path": {"shape": "shape", "center_m": "pair", "size_m": "positive",
                       "direction": "pair", "frequency_hz": "positive"},
    "fingertip_force": {"contact_deg": "pair", "offset_N": "pair", "amplitude_N": "pair",
                        "frequency_hz": "pair", "phase_deg": "pair"},
    "motor_tracking": {"offset_deg": "number", "amplitude_deg": "positive",
                       "frequencies_hz": "positive_list"},
    "fingertip_impedance": {"contact_deg": "pair", "stiffness": "positive",
                            "damping": "positive", "force_N": "positive"},
    "fingertip_surface": {"surface_point_m": "pair", "surface_normal": "pair",
                          "slide_direction": "pair", "slide_length_m": "positive",
                          "gap_m": "positive", "normal_force_N": "positive",
                          "stiffness": "pair", "damping": "pair", "approach_s": "positive",
                          "hold_s": "positive", "slide_s": "positive"},
}


def testbed_tasks() -> list[TestbedTask]:
    """Every ``kind = "testbed"`` task shipped in ``tasks/``."""
    out = []
    for name in task_names():
        data, path = read_task_file(name)
        if data.get("kind") == "testbed":
            out.append(parse_testbed_task(data, str(path)))
    return out
