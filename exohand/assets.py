"""Find the data exohand ships: URDFs, tasks, and (optionally) example-robot-data models.

The one registry for model files, so that no code depends on the current directory. From a
checkout the top-level ``urdf/`` and ``tasks/`` folders are used; an installed wheel carries
them inside the package as ``exohand/_data/``.
"""

from __future__ import annotations

import importlib.metadata
from pathlib import Path

from ._validate import check_name
from .errors import InvalidInputError, ModelError

__all__ = ["example_robot_data_dir", "task_path", "tasks_dir", "urdf_dir", "urdf_path", "urdfs"]

_PACKAGE = Path(__file__).resolve().parent


def _data_dir(name: str) -> Path:
    packaged = _PACKAGE / "_data" / name
    if packaged.is_dir():
        return packaged
    checkout = _PACKAGE.parent / name
    if checkout.is_dir():
        return checkout
    raise ModelError(
        f"exohand's '{name}' folder is missing: looked in {packaged} (wheel) and {checkout} "
        "(checkout); reinstall the package"
    )


def urdf_dir() -> Path:
    """Folder holding the shipped URDFs."""
    return _data_dir("urdf")


def tasks_dir() -> Path:
    """Folder holding the shipped manipulation tasks (``*.toml``)."""
    return _data_dir("tasks")


def urdfs() -> tuple[str, ...]:
    """Names of the shipped URDF models (file stems), sorted."""
    return tuple(sorted(p.stem for p in urdf_dir().glob("*.urdf")))


def urdf_path(model: str) -> Path:
    """Path of a shipped URDF by model name, e.g. ``"index"`` or ``"hand"``.

    Raises
    ------
    InvalidInputError
        If no such model is shipped (the message lists the ones that are).
    """
    check_name(model, urdfs(), "model")
    return urdf_dir() / f"{model}.urdf"


def task_path(task: str) -> Path:
    """Path of a shipped task file by task name (file stem)."""
    names = tuple(sorted(p.stem for p in tasks_dir().glob("*.toml")))
    if task not in names:
        raise InvalidInputError(
            f"unknown task {task!r}; expected one of: {', '.join(names) or '(none shipped)'}"
        )
    return tasks_dir() / f"{task}.toml"


def example_robot_data_dir() -> Path:
    """The ``share`` folder of the ``example-robot-data`` models (extra ``robots``).

    Pass it as ``package_dirs`` to ``pinocchio.buildModelsFromUrdf``.
    """
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as exc:
        raise ModelError(
            "example-robot-data is not installed; install the extra: pip install 'exohand[robots]'"
        ) from exc
    share = Path(str(dist.locate_file("cmeel.prefix/share")))
    if not share.is_dir():
        raise ModelError(f"example-robot-data is installed but {share} is missing")
    return share
