"""Input checks shared by the models: shapes, finiteness, names.

Kept tiny and allocation-free on the happy path because it sits in the 1 kHz control loop.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from .errors import InvalidInputError


def as_vector(x: object, n: int, name: str, unit: str = "") -> np.ndarray:
    """Return ``x`` as a finite float array of shape ``(n,)``.

    Raises
    ------
    InvalidInputError
        Wrong shape, non-numeric values, NaN or inf.
    """
    a = _as_float(x, name)
    if a.shape != (n,):
        raise InvalidInputError(
            f"{name} must have shape ({n},){_unit(unit)}, got shape {a.shape}"
        )
    _check_finite(a, name)
    return a


def as_batch(x: object, n: int, name: str, unit: str = "") -> tuple[np.ndarray, bool]:
    """Return ``x`` as a finite float array of shape ``(N, n)`` and whether it was a single row.

    Accepts ``(n,)`` (one configuration) or ``(N, n)`` (a batch).
    """
    a = _as_float(x, name)
    if a.ndim == 1 and a.shape[0] == n:
        single = True
        a = a[None, :]
    elif a.ndim == 2 and a.shape[1] == n:
        single = False
    else:
        raise InvalidInputError(
            f"{name} must have shape ({n},) or (N, {n}){_unit(unit)}, got shape {a.shape}"
        )
    _check_finite(a, name)
    return a, single


def check_name(name: object, allowed: Iterable[str], what: str) -> str:
    """Return ``name`` if it is one of ``allowed``; otherwise raise ``InvalidInputError``."""
    allowed = tuple(allowed)
    if not isinstance(name, str) or name not in allowed:
        raise InvalidInputError(
            f"unknown {what} {name!r}; expected one of: {', '.join(allowed)}"
        )
    return name


def _as_float(x: object, name: str) -> np.ndarray:
    try:
        return np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name} must be an array of numbers, got {x!r}") from exc


def _check_finite(a: np.ndarray, name: str) -> None:
    if not np.isfinite(a).all():
        bad = np.argwhere(~np.isfinite(a))[0]
        where = ", ".join(str(i) for i in bad)
        raise InvalidInputError(
            f"{name} contains NaN or inf (first at index [{where}]); every value must be finite"
        )


def _unit(unit: str) -> str:
    return f" [{unit}]" if unit else ""
