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
}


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
    if kind == "pair":
        if not isinstance(value, list) or len(value) != 2 or not all(map(finite_number, value)):
            raise bad()
        return [float(v) for v in value]
    if kind == "positive_list":
        if (not isinstance(value, list) or not value or not all(map(finite_number, value))
                or min(value) <= 0):
            raise bad()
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
