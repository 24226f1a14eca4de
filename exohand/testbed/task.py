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

from .._io import EXPECTED, check, read_task_file, task_names, within
from ..errors import InvalidInputError

__all__ = ["MAX_DURATION", "MIN_DURATION", "PROTOCOLS", "TestbedTask", "min_duration",
           "parse_testbed_task", "testbed_tasks"]

# [s] A run's simulated time, checked before any work (issue 19): the plant steps at 1 kHz and
# a protocol costs 0.5–11 s of computing per simulated second here (2 cores; the surface
# task's five variants the most), so 120 s is at most ≈ 20 min. Below MIN_DURATION (100
# control steps) nothing can be scored.
MAX_DURATION = 120.0
MIN_DURATION = 0.1
_SCORE_DELAY = 0.3  # [s] the surface task scores from this long after its approach

PROTOCOLS = ("exo_joint_tracking", "finger_angle_tracking", "fingertip_path", "fingertip_force",
             "fingertip_impedance", "fingertip_surface", "model_evaluation", "motor_tracking",
             "hand_pinch_force", "hand_grasp_hold", "hand_disturbance")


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
    schema = _TESTBED_SCHEMA[protocol]
    ref = data["reference"]
    if not isinstance(ref, dict):
        raise InvalidInputError(f"{source}: [reference] must be a table")
    for key in ref:
        if key not in schema:
            raise InvalidInputError(
                f"{source}: unknown key 'reference.{key}' in [reference]; expected one of: "
                f"{', '.join(sorted(schema))}")
    reference = {}
    for key, (kind, lo, hi) in schema.items():
        if key not in ref:
            raise InvalidInputError(f"{source}: missing key 'reference.{key}' ({EXPECTED[kind]})")
        value = within(check(ref[key], kind, f"reference.{key}", source), lo, hi,
                       f"reference.{key}", source)
        name, scale = _si(key)
        reference[name] = (np.asarray(value) * scale).tolist() if isinstance(value, list) else (
            value * scale if isinstance(value, float) else value)
    paper = data.get("paper", {})
    if not isinstance(paper, dict):
        raise InvalidInputError(f"{source}: [paper] must be a table of metric = number")
    for key, value in paper.items():
        check(value, "number", f"paper.{key}", source)
    duration = within(check(data["duration_s"], "positive", "duration_s", source),
                      0.0, MAX_DURATION, "duration_s", source, "s")
    if protocol.startswith("hand_") and "gravity_direction" in data:
        # the hand tasks set the hand's orientation themselves (their protocols' orientations)
        raise InvalidInputError(f"{source}: key 'gravity_direction' is a single-finger task's; "
                                f"a {protocol} task sets the hand's orientations itself")
    gravity = within(check(data.get("gravity_direction", [0.0, 1.0, 0.0]), "unit",
                           "gravity_direction", source), -1e3, 1e3, "gravity_direction", source)
    if protocol == "fingertip_surface":
        _check_surface(reference, duration, source)
    if protocol == "hand_pinch_force":
        _check_pinch(reference, duration, source)
    task = TestbedTask(
        name=check(data["name"], "str", "name", source),
        description=check(data.get("description", ""), "str", "description", source),
        protocol=protocol, duration=duration,
        seed=check(data.get("seed", 0), "seed", "seed", source), reference=reference,
        paper={k: float(v) for k, v in paper.items()}, source=source,
        gravity=tuple(float(x) for x in gravity))
    shortest = min_duration(task)
    if duration < shortest:
        raise InvalidInputError(f"{source}: key 'duration_s' must be at least {shortest:.3g} s "
                                f"(shorter runs cannot be scored), got {duration!r}")
    return task


def min_duration(task: TestbedTask) -> float:
    """The shortest run of ``task`` that can be scored [s].

    :data:`MIN_DURATION` (100 control steps; the scores skip the first quarter); the surface
    task scores from :data:`_SCORE_DELAY` after its approach, which a shortened run scales
    with the rest: T − (T / duration) · approach_s must exceed that delay by MIN_DURATION.
    """
    if task.protocol != "fingertip_surface":
        return MIN_DURATION
    share = task.reference["approach_s"] / task.duration  # < 1, checked at load
    return (_SCORE_DELAY + MIN_DURATION) / (1.0 - share)


def _check_surface(ref: dict, duration: float, source: str) -> None:
    """The surface task's cross-checks: what experiments would find only mid-run."""
    n = np.asarray(ref["surface_normal"], dtype=float)
    n = n / np.linalg.norm(n)
    u = np.asarray(ref["slide_direction"], dtype=float)
    u = u - (u @ n) * n
    if not np.linalg.norm(u) > 1e-9:
        raise InvalidInputError(f"{source}: key 'reference.slide_direction' must not be along "
                                f"'reference.surface_normal', got {ref['slide_direction']}")
    k_n = float(n @ (np.asarray(ref["stiffness"]) * n))
    if not k_n > 0.0:
        raise InvalidInputError(f"{source}: key 'reference.stiffness' must be > 0 along the "
                                f"surface normal (it sets the target's depth F_n / K_n), got "
                                f"{k_n:g} N/m")
    if not ref["approach_s"] + _SCORE_DELAY + MIN_DURATION <= duration:
        raise InvalidInputError(
            f"{source}: key 'duration_s' must be at least approach_s + {_SCORE_DELAY:g} s + "
            f"{MIN_DURATION:g} s = {ref['approach_s'] + _SCORE_DELAY + MIN_DURATION:g} s (the "
            f"scores start {_SCORE_DELAY:g} s after the approach), got {duration!r}")


MAX_PAD_FORCE = 50.0  # [N] the grasp controller's largest pad force (control.grasp.MAX_FORCE)


def _check_pinch(ref: dict, duration: float, source: str) -> None:
    """The pinch task's cross-checks: a force that always presses, and something to score."""
    if not ref["mean"] - abs(ref["amplitude"]) > 0.0:
        raise InvalidInputError(
            f"{source}: the pinch force mean_N - |amplitude_N| must be > 0 N (the fingers only "
            f"press), got {ref['mean'] - abs(ref['amplitude']):g} N")
    if ref["mean"] + abs(ref["amplitude"]) > MAX_PAD_FORCE:
        raise InvalidInputError(
            f"{source}: the pinch force mean_N + |amplitude_N| must be at most "
            f"{MAX_PAD_FORCE:g} N (the grasp controller's largest pad force), got "
            f"{ref['mean'] + abs(ref['amplitude']):g} N")
    if not ref["score_from_s"] + MIN_DURATION <= duration:
        raise InvalidInputError(
            f"{source}: key 'duration_s' must be at least score_from_s + {MIN_DURATION:g} s = "
            f"{ref['score_from_s'] + MIN_DURATION:g} s, got {duration!r}")


def _si(key: str) -> tuple[str, float]:
    """Strip the unit from a key and give the factor to SI (degrees -> rad)."""
    for suffix, factor in (("_deg", math.pi / 180.0), ("_hz", 1.0), ("_m", 1.0), ("_N", 1.0)):
        if key.endswith(suffix):
            base = key[: -len(suffix)]
            return {"frequencies": "frequencies"}.get(base, base), factor
    return key, 1.0


# (kind, lower, upper) per reference key, in the file's units (degrees, Hz, m, N, s): far past
# any finger, below anything that would overflow or make a controller refuse its target.
_ANGLE = 360.0  # [deg]
_FREQ = 50.0  # [Hz] a tenth of the 1 kHz control rate
_SINES = {"offset_deg": ("pair", -_ANGLE, _ANGLE), "amplitude_deg": ("pair", -_ANGLE, _ANGLE),
          "frequency_hz": ("pair", 0.0, _FREQ), "phase_deg": ("pair", -_ANGLE, _ANGLE)}
_FORCE = 100.0  # [N]
_GAIN = 1e5  # [N/m, N·s/m] FingertipImpedance's own bound
_TIME = 3600.0  # [s] a phase of a protocol (the run itself is bounded by MAX_DURATION)


_TESTBED_SCHEMA = {
    "exo_joint_tracking": _SINES,
    "finger_angle_tracking": _SINES,
    "model_evaluation": _SINES,
    "fingertip_path": {"shape": ("shape", None, None), "center_m": ("pair", -1.0, 1.0),
                       "size_m": ("positive", 0.0, 1.0), "direction": ("unit2", -1e6, 1e6),
                       "frequency_hz": ("positive", 0.0, _FREQ)},
    "fingertip_force": {"contact_deg": ("pair", -_ANGLE, _ANGLE),
                        "offset_N": ("pair", -_FORCE, _FORCE),
                        "amplitude_N": ("pair", -_FORCE, _FORCE),
                        "frequency_hz": ("pair", 0.0, _FREQ),
                        "phase_deg": ("pair", -_ANGLE, _ANGLE)},
    "motor_tracking": {"offset_deg": ("number", -_ANGLE, _ANGLE),
                       "amplitude_deg": ("positive", 0.0, _ANGLE),
                       "frequencies_hz": ("positive_list", 0.0, _FREQ)},
    "fingertip_impedance": {"contact_deg": ("pair", -_ANGLE, _ANGLE),
                            "stiffness": ("positive", 0.0, _GAIN),
                            "damping": ("positive", 0.0, _GAIN),
                            "force_N": ("positive", 0.0, _FORCE)},
    "fingertip_surface": {"surface_point_m": ("pair", -1.0, 1.0),
                          "surface_normal": ("unit2", -1e6, 1e6),
                          "slide_direction": ("unit2", -1e6, 1e6),
                          "slide_length_m": ("positive", 0.0, 1.0),
                          "gap_m": ("positive", 0.0, 1.0),
                          "normal_force_N": ("positive", 0.0, _FORCE),
                          "stiffness": ("pair", 0.0, _GAIN), "damping": ("pair", 0.0, _GAIN),
                          "approach_s": ("positive", 0.0, _TIME),
                          "hold_s": ("positive", 0.0, _TIME),
                          "slide_s": ("positive", 0.0, _TIME)},
    "hand_pinch_force": {"mean_N": ("positive", 0.0, _FORCE),
                         "amplitude_N": ("number", -_FORCE, _FORCE),
                         "period_s": ("positive", 0.0, _TIME),
                         "score_from_s": ("number", 0.0, _TIME)},
    # the ball's mass, times the plan's capacity in each orientation (1: at the capacity)
    "hand_grasp_hold": {"mass_fraction": ("positive", 0.0, 10.0)},
    "hand_disturbance": {"mass_fraction": ("positive", 0.0, 10.0)},
}


def testbed_tasks() -> list[TestbedTask]:
    """Every ``kind = "testbed"`` task shipped in ``tasks/``."""
    out = []
    for name in task_names():
        data, path = read_task_file(name)
        if data.get("kind") == "testbed":
            out.append(parse_testbed_task(data, str(path)))
    return out
