"""Task files in and result files out: reading and checking TOML values, atomic writes.

The bottom layer that every task kind's parser uses (:mod:`exohand.tasks`,
:mod:`exohand.testbed.task`, :mod:`exohand.grasp.task`), so that none of them imports another.
"""

from __future__ import annotations

import math
import os
import tomllib
from pathlib import Path
from typing import Any

from . import assets
from .errors import InvalidInputError

KINDS = ("fingertip_path", "testbed", "grasp")


SHAPES = ("circle", "line")


def atomic_text(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file and an atomic rename; return ``path``.

    An interrupted write never leaves a truncated file.
    """
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)
    return path


EXPECTED = {
    "str": "a string", "kind": "one of: " + ", ".join(KINDS),
    "finger": "one of: index, middle", "positive": "a number > 0",
    "nonnegative": "a number >= 0", "number": "a number", "count": "an integer >= 2",
    "shape": "one of: " + ", ".join(SHAPES), "vector": "a list of 3 numbers",
    "unit": "a list of 3 numbers, not all zero", "weights": "a list of 4 numbers >= 0",
    "protocol": "a protocol name", "seed": "an integer >= 0", "pair": "a list of 2 numbers",
    "positive_list": "a non-empty list of numbers > 0",
    "unit2": "a list of 2 numbers, not both zero",
}
MAX_LIST = 64  # entries of a list value (frequencies): each one is a run of its own


def finite_number(v: Any) -> bool:
    """Whether a TOML value is a finite real number (not a bool)."""
    if not isinstance(v, (int, float)) or isinstance(v, bool):
        return False
    try:
        return math.isfinite(v)
    except OverflowError:  # a TOML integer beyond the float range
        return False


def check(value: Any, kind: str, key: str, source: str) -> Any:
    def bad() -> InvalidInputError:
        return InvalidInputError(
            f"{source}: key '{key}' must be {EXPECTED[kind]}, got {value!r}")

    if kind == "str":
        if not isinstance(value, str):
            raise bad()
        return value
    if kind in ("kind", "finger", "shape"):
        allowed = {"kind": KINDS, "finger": ("index", "middle"), "shape": SHAPES}[kind]
        if value not in allowed:
            raise bad()
        return value
    if kind in ("positive", "nonnegative", "number"):
        if not finite_number(value) or (kind == "positive" and value <= 0) or (
                kind == "nonnegative" and value < 0):
            raise bad()
        return float(value)
    if kind in ("count", "seed"):
        low = 2 if kind == "count" else 0
        if not isinstance(value, int) or isinstance(value, bool) or value < low:
            raise bad()
        return value
    if kind in ("pair", "unit2"):
        if not isinstance(value, list) or len(value) != 2 or not all(map(finite_number, value)):
            raise bad()
        if kind == "unit2" and math.hypot(*value) < 1e-12:
            raise bad()
        return [float(v) for v in value]
    if kind == "positive_list":
        if (not isinstance(value, list) or not value or not all(map(finite_number, value))
                or min(value) <= 0):
            raise bad()
        if len(value) > MAX_LIST:
            raise InvalidInputError(f"{source}: key '{key}' holds {len(value)} values; at most "
                                    f"{MAX_LIST}")
        return [float(v) for v in value]
    if kind in ("vector", "unit", "weights"):
        n = 4 if kind == "weights" else 3
        if not isinstance(value, list) or len(value) != n or not all(map(finite_number, value)):
            raise bad()
        if kind == "unit" and math.hypot(*value) < 1e-12:
            raise bad()
        if kind == "weights" and (min(value) < 0 or max(value[:3]) <= 0):
            raise bad()
        return [float(v) for v in value]
    raise AssertionError(kind)  # pragma: no cover - the schema only names the kinds above


def out_folder(out_dir: Any, figures: Any) -> tuple[Path, bool]:
    """A results folder (created) and the figures flag of a ``save``, both checked."""
    if not isinstance(out_dir, (str, os.PathLike)) or not str(out_dir).strip():
        raise InvalidInputError(f"out_dir must be a folder path, got {out_dir!r}")
    if not isinstance(figures, bool):
        raise InvalidInputError(f"figures must be True or False, got {figures!r}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return out, figures


def within(value: Any, lo: float | None, hi: float | None, key: str, source: str,
           unit: str = "") -> Any:
    """A checked number, or list of numbers, every one of them in ``[lo, hi]``.

    The task files' ranges: a value past them would reach the models or the plant far outside
    anything they describe (an overflow, a controller that refuses its target mid-run), so it
    is refused when the file is loaded, before any work.
    """
    if lo is None:  # not a number (a name)
        return value
    values = value if isinstance(value, list) else [value]
    for v in values:
        if not lo <= v <= hi:
            u = f" {unit}" if unit else ""
            raise InvalidInputError(f"{source}: key '{key}' must lie in [{lo:g}, {hi:g}]{u}, "
                                    f"got {value!r}")
    return value


def json_text(data: Any, what: str) -> str:
    """``data`` as indented JSON text; a NaN or inf anywhere is an error naming where.

    Results files never hold NaN (``json.dumps`` would write the non-standard ``NaN``): a
    value that is not finite means a run that could not be scored.
    """
    import json

    bad = _non_finite(data, "")
    if bad is not None:
        raise InvalidInputError(f"{what}: the value at '{bad}' is not finite (NaN or inf): "
                                "nothing written (a run too short to score?)")
    return json.dumps(data, indent=2, allow_nan=False) + "\n"


def _non_finite(data: Any, where: str) -> str | None:
    if isinstance(data, float):
        return None if math.isfinite(data) else (where or "(top)")
    if isinstance(data, dict):
        for k, v in data.items():
            found = _non_finite(v, f"{where}.{k}" if where else str(k))
            if found is not None:
                return found
    elif isinstance(data, (list, tuple)):
        for i, v in enumerate(data):
            found = _non_finite(v, f"{where}[{i}]")
            if found is not None:
                return found
    return None


def dotted(section: str, key: str) -> str:
    return f"{section}.{key}" if section else key


def task_names() -> tuple[str, ...]:
    """Names of the shipped tasks (the ``tasks/*.toml`` files)."""
    return tuple(sorted(p.stem for p in assets.tasks_dir().glob("*.toml")))


def read_task_file(name_or_path: str | os.PathLike) -> tuple[dict, Path]:
    """The TOML table of a task given by name (from ``tasks/``) or by a ``.toml`` path.

    Raises
    ------
    InvalidInputError
        Not a name or path, no such file, not UTF-8, not TOML; the message names the file.
    """
    if not isinstance(name_or_path, (str, os.PathLike)):
        raise InvalidInputError(
            f"task must be a task name or a .toml path, got {name_or_path!r}")
    path = Path(name_or_path)
    if path.suffix != ".toml":
        path = assets.task_path(str(name_or_path))
    if not path.is_file():
        raise InvalidInputError(f"task file not found: {path}")
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InvalidInputError(
            f"{path}: not UTF-8 text (invalid byte at offset {exc.start}); TOML files must be "
            "UTF-8") from exc
    except OSError as exc:
        raise InvalidInputError(f"{path}: cannot read the task file: {exc.strerror or exc}") \
            from exc
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InvalidInputError(f"{path}: not valid TOML: {exc}") from exc
    return data, path
