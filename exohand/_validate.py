"""The one input-validation layer: every public entry point checks its inputs here.

What a check guarantees, so the models never see anything else:

* numbers are *real* and *finite*: complex values, strings (numeric strings included), bytes,
  booleans where a number is meant, ``None`` and object arrays are rejected, as are NaN and inf;
* arrays have the expected shape;
* a quantity that physics needs positive is positive, an ordered range is ordered, an integer
  (a seed, a count) is an integer in its range, a name is one of the allowed names;
* an object argument (a hand, a model, a contact, a plan) is of the expected type, and ``None``
  only where it is optional;
* a size or a duration that sets the cost of a call lies under an upper bound, checked before
  any work starts (the message gives the bound and the time it takes);
* a direction is normalised without overflow (``unit_vector``: a norm past the float range is
  rescaled first, not divided into zero);
* every failure is an :class:`~exohand.errors.InvalidInputError` (an ``ExohandError``, a
  ``ValueError`` and a ``TypeError``) whose message names the argument, the value given and
  what is allowed.

Third-party errors (placo, Pinocchio, numpy) are translated where they are called, with
:func:`wrap_external`, so none reaches a caller raw.

The vector checks sit in the 1 kHz control loop: on the happy path (a float64 array of the
right shape) they cost a few hundred nanoseconds — a type test, a shape test and one finiteness
test on a Python list.
"""

from __future__ import annotations

import math
import reprlib
from collections.abc import Callable, Iterable
from typing import Any, TypeVar

import numpy as np

from .errors import ExohandError, InvalidInputError, ModelError

_F64 = np.dtype(np.float64)
_MAX_FLOAT = float(np.finfo(np.float64).max)  # the default bound of as_real: excludes only inf
_REPR = reprlib.Repr()
_REPR.maxstring, _REPR.maxother, _REPR.maxlist, _REPR.maxtuple = 40, 60, 6, 6
T = TypeVar("T")


# ---------------------------------------------------------------------- arrays
def as_vector(x: object, n: int, name: str, unit: str = "") -> np.ndarray:
    """Return ``x`` as a finite float array of shape ``(n,)``.

    Raises
    ------
    InvalidInputError
        Wrong shape, non-real values (complex, strings, booleans, objects), NaN or inf.
    """
    a = x if (type(x) is np.ndarray and x.dtype is _F64) else _as_float(x, name, unit)
    if a.shape != (n,):
        raise InvalidInputError(
            f"{name} must have shape ({n},){_unit(unit)}, got shape {a.shape}"
        )
    _check_finite(a, name)
    return a


def as_batch(x: object, n: int, name: str, unit: str = "", *,
             bound: float | None = None) -> tuple[np.ndarray, bool]:
    """Return ``x`` as a finite float array of shape ``(N, n)`` and whether it was a single row.

    Accepts ``(n,)`` (one configuration) or ``(N, n)`` (a batch). With ``bound``, every value
    must also lie within ±bound (torques and forces: keeps the maps from overflowing).
    """
    a = x if (type(x) is np.ndarray and x.dtype is _F64) else _as_float(x, name, unit)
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
    if bound is not None and a.size and float(np.max(np.abs(a))) > bound:
        raise InvalidInputError(
            f"{name} must lie within ±{bound:g}{_unit(unit)}, got values up to "
            f"{float(np.max(np.abs(a))):.6g}")
    return a, single


MAX_EFFORT = 1e6  # [N·m or N] largest torque or force accepted: no map overflows below it


def as_array(x: object, name: str, unit: str = "", *, ndim: int | None = None,
             min_size: int = 0) -> np.ndarray:
    """Return ``x`` as a finite float array of any shape (or exactly ``ndim`` dimensions)."""
    a = _as_float(x, name, unit)
    if ndim is not None and a.ndim != ndim:
        raise InvalidInputError(
            f"{name} must be a {ndim}-D array{_unit(unit)}, got shape {a.shape}")
    if a.size < min_size:
        raise InvalidInputError(
            f"{name} must hold at least {min_size} values{_unit(unit)}, got shape {a.shape}")
    _check_finite(a, name)
    return a


def is_scalar(x: object) -> bool:
    """Whether ``x`` is a real number given as a scalar (float, int, numpy number; not bool)."""
    return (type(x) is float or (isinstance(x, (int, float, np.integer, np.floating))
                                 and not isinstance(x, (bool, np.bool_))))


def as_real(x: object, name: str, unit: str = "", *, bound: float = _MAX_FLOAT):
    """A real scalar as a finite float, anything else as a finite float array; |x| <= bound.

    The entry check of the closed forms that take "a float or an array" (linkage,
    transmission): a float costs two comparisons.
    """
    if type(x) is float:
        if -bound <= x <= bound:  # also false for NaN
            return x
        if x - x == 0.0:
            raise InvalidInputError(
                f"{name} must be in [-{bound:g}, {bound:g}]{_unit(unit)}, got {x!r}")
        raise InvalidInputError(f"{name} must be finite{_unit(unit)}, got {x!r}")
    if is_scalar(x):
        return as_real(as_float(x, name, unit), name, unit, bound=bound)
    a = as_array(x, name, unit)
    if bound < _MAX_FLOAT and a.size and float(np.max(np.abs(a))) > bound:
        raise InvalidInputError(
            f"{name} must be in [-{bound:g}, {bound:g}]{_unit(unit)}, got values up to "
            f"{float(np.max(np.abs(a))):.6g}")
    return a


# ---------------------------------------------------------------------- scalars
def as_float(x: object, name: str, unit: str = "", *, lo: float | None = None,
             hi: float | None = None, expect: str | None = None) -> float:
    """Return ``x`` as a finite Python float, optionally inside ``[lo, hi]``.

    Accepts floats, ints and numpy real scalars (or 0-d arrays); rejects booleans, strings,
    complex numbers and anything else. ``expect`` (e.g. ``"a finite number > 0"``) replaces
    the generic wording of the messages.
    """
    if type(x) is float:
        v = x
    elif is_scalar(x) or (isinstance(x, np.ndarray) and x.ndim == 0
                          and x.dtype.kind in "fiu"):
        try:
            v = float(x)
        except OverflowError:  # an int beyond the float range
            raise InvalidInputError(
                f"{name} must be a finite number{_unit(unit)}, got {_show(x)}") from None
    else:
        raise InvalidInputError(
            f"{name} must be {expect or 'a real number'}{_unit(unit)}, got {_show(x)}"
            f"{_type_note(x)}")
    if not math.isfinite(v):
        raise InvalidInputError(
            f"{name} must be {expect or 'finite'}{_unit(unit)}, got {_show(x)}")
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise InvalidInputError(
            f"{name} must be in [{_fmt(lo, '-inf')}, {_fmt(hi, 'inf')}]{_unit(unit)}, "
            f"got {v!r}")
    return v


def positive(x: object, name: str, unit: str = "") -> float:
    """A finite number > 0 (a length, a stiffness, a time step, a condition-number cap)."""
    v = as_float(x, name, unit, expect="a finite number > 0")
    if not v > 0.0:
        raise InvalidInputError(f"{name} must be a finite number > 0{_unit(unit)}, got {v!r}")
    return v


def nonnegative(x: object, name: str, unit: str = "") -> float:
    """A finite number >= 0 (a noise level, a weight, a friction coefficient)."""
    v = as_float(x, name, unit, expect="a finite number >= 0")
    if not v >= 0.0:
        raise InvalidInputError(f"{name} must be a finite number >= 0{_unit(unit)}, got {v!r}")
    return v


def as_int(x: object, name: str, *, lo: int | None = None, hi: int | None = None) -> int:
    """An integer (Python or numpy, not bool, not a float) inside ``[lo, hi]``."""
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, (int, np.integer)):
        raise InvalidInputError(f"{name} must be an integer, got {_show(x)}{_type_note(x)}")
    v = int(x)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        where = (f">= {lo}" if hi is None else f"<= {hi}" if lo is None
                 else f"in [{lo}, {hi}]")
        raise InvalidInputError(f"{name} must be an integer {where}, got {v}")
    return v


def as_seed(x: object, name: str = "seed") -> int:
    """A random seed: an integer >= 0 (numpy's generators refuse negative seeds)."""
    return as_int(x, name, lo=0)


def ordered_pair(x: object, name: str, unit: str = "", *,
                 strict: bool = True) -> tuple[float, float]:
    """Two finite numbers ``(lo, hi)`` with ``lo < hi`` (``lo <= hi`` if not ``strict``)."""
    a = _as_float(x, name, unit)
    if a.shape != (2,):
        raise InvalidInputError(
            f"{name} must be a pair (lower, upper){_unit(unit)}, got shape {a.shape}")
    _check_finite(a, name)
    lo, hi = float(a[0]), float(a[1])
    if (lo >= hi) if strict else (lo > hi):
        rel = "<" if strict else "<="
        raise InvalidInputError(
            f"{name} must be ordered, lower {rel} upper{_unit(unit)}, got ({lo!r}, {hi!r})")
    return lo, hi


def instance(x: object, types: type | tuple[type, ...], name: str, expected: str) -> Any:
    """Return ``x`` if it is an instance of ``types``; otherwise raise naming ``expected``.

    ``expected`` reads as the type wanted (e.g. ``"an exohand.Hand"``); the message adds the
    type that was given, so ``None`` and a wrong object are told apart from a bad value.
    """
    if not isinstance(x, types):
        raise InvalidInputError(
            f"{name} must be {expected}, got {_show(x)} (type {type(x).__name__})")
    return x


def as_bool(x: object, name: str) -> bool:
    """``True`` or ``False`` (numpy booleans too); anything else is an error, not truthiness."""
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    raise InvalidInputError(f"{name} must be True or False, got {_show(x)}{_type_note(x)}")


def bounded_int(x: object, name: str, *, lo: int, hi: int, cost: str = "") -> int:
    """An integer in ``[lo, hi]`` where ``hi`` bounds the work a call does.

    ``cost`` says what the bound costs (e.g. ``"≈ 2 s at the bound"``) and goes into the
    message, so that a caller asking for more knows why it is refused and what it would take.
    """
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, (int, np.integer)):
        raise InvalidInputError(f"{name} must be an integer, got {_show(x)}{_type_note(x)}")
    v = int(x)
    if v < lo:
        raise InvalidInputError(f"{name} must be an integer >= {lo}, got {v}")
    if v > hi:
        note = f" ({cost})" if cost else ""
        raise InvalidInputError(f"{name} must be an integer <= {hi}{note}, got {_show(v)}")
    return v


def unit_vector(x: object, n: int, name: str, *, tiny: float = 1e-12) -> np.ndarray:
    """``x`` (shape ``(n,)``, finite) as a unit vector; a norm below ``tiny`` is an error.

    Overflow-safe: a vector whose norm overflows (components near 1e300) is divided by its
    largest component first, so it normalises instead of dividing into zero. A vector with a
    finite norm is divided by it directly (the plain formula, bit for bit).
    """
    v = as_vector(x, n, name)
    with np.errstate(over="ignore", under="ignore"):
        norm = float(np.linalg.norm(v))
    if 0.0 < norm < math.inf and norm >= tiny:
        return v / norm
    # |v|² overflowed (components near 1e300) or underflowed: divide by the largest first.
    scale = float(np.max(np.abs(v))) if v.size else 0.0
    w = v / scale if scale > 0.0 else v
    norm_w = float(np.linalg.norm(w))
    with np.errstate(over="ignore"):
        true_norm = scale * norm_w
    if not (scale > 0.0 and true_norm >= tiny):
        raise InvalidInputError(
            f"{name} must be a non-zero direction (norm >= {tiny:g}), got {v.tolist()}")
    return w / norm_w


def check_name(name: object, allowed: Iterable[str], what: str) -> str:
    """Return ``name`` if it is one of ``allowed``; otherwise raise ``InvalidInputError``."""
    allowed = tuple(allowed)
    if not isinstance(name, str) or name not in allowed:
        shown = repr(name) if isinstance(name, str) else _show(name)
        raise InvalidInputError(
            f"unknown {what} {shown}; expected one of: {', '.join(map(str, allowed))}"
        )
    return name


def check_names(names: Iterable[object], allowed: Iterable[str], what: str) -> None:
    """Check every name of ``names`` (e.g. the keys of a mapping) with :func:`check_name`."""
    allowed = tuple(allowed)
    for name in names:
        check_name(name, allowed, what)


def rigid_transform(x: object, name: str, *, tol: float = 1e-9) -> np.ndarray:
    """A 4x4 homogeneous rigid transform: orthonormal rotation (det +1), last row (0, 0, 0, 1)."""
    T = _as_float(x, name, "")
    if T.shape != (4, 4):
        raise InvalidInputError(f"{name} must be a finite 4x4 pose, got shape {T.shape}")
    _check_finite(T, name)
    R = T[:3, :3]
    with np.errstate(over="ignore", invalid="ignore"):  # entries near 1e300: err is inf
        err = float(np.max(np.abs(R.T @ R - np.eye(3))))
        det = float(np.linalg.det(R))
    if not err <= tol or det < 0.0 or np.any(np.abs(T[3] - (0, 0, 0, 1)) > tol):
        raise InvalidInputError(
            f"{name} must be a rigid transform (rotation part orthonormal with det +1, last row "
            f"0 0 0 1), got rotation error |RᵀR − I| = {err:.3g}, det R = "
            f"{det:.6g}, last row {T[3].tolist()}")
    return T


def check_dataclass(obj: Any, *, positive_fields: Iterable[str] = (),
                    nonnegative_fields: Iterable[str] = (),
                    ordered_fields: Iterable[str] = (),
                    sizes: dict[str, int] | None = None) -> None:
    """Check a frozen dataclass of numbers in ``__post_init__``.

    Every field must be a finite real number or a tuple of them; fields named in
    ``positive_fields`` / ``nonnegative_fields`` must be > 0 / >= 0 (every element of a
    tuple); ``ordered_fields`` are ``(lower, upper)`` pairs with lower < upper; ``sizes``
    gives the length of each tuple field. Messages name the class and the field.
    """
    cls = type(obj).__name__
    sizes = sizes or {}
    for f in obj.__dataclass_fields__:
        value = getattr(obj, f)
        label = f"{cls}.{f}"
        if f in sizes and not (isinstance(value, tuple) and len(value) == sizes[f]):
            raise InvalidInputError(
                f"{label} must be a tuple of {sizes[f]} numbers, got {_show(value)}")
        items = value if isinstance(value, tuple) else (value,)
        for v in items:
            as_float(v, label)
        if f in positive_fields and not all(float(v) > 0.0 for v in items):
            raise InvalidInputError(f"{label} must be > 0, got {value!r}")
        if f in nonnegative_fields and not all(float(v) >= 0.0 for v in items):
            raise InvalidInputError(f"{label} must be >= 0, got {value!r}")
    for f in ordered_fields:
        ordered_pair(getattr(obj, f), f"{cls}.{f}")


def check_model_limits(model: Any, what: str) -> None:
    """Raise :class:`ModelError` if a Pinocchio model has a joint with lower > upper limit."""
    lo = np.asarray(model.lowerPositionLimit, dtype=float)
    hi = np.asarray(model.upperPositionLimit, dtype=float)
    bad = np.flatnonzero(lo > hi)
    if bad.size:
        i = int(bad[0])
        joint = next((model.names[j] for j in range(1, model.njoints)
                      if model.idx_qs[j] <= i < model.idx_qs[j] + model.nqs[j]), f"#{i}")
        raise ModelError(
            f"{what}: joint '{joint}' has lower limit {lo[i]:.6g} > upper limit {hi[i]:.6g}; "
            "a joint range must be ordered")


# ---------------------------------------------------------------------- third-party errors
def wrap_external(call: Callable[[], T], what: str, *,
                  error: type[ExohandError] = ModelError) -> T:
    """Run ``call()`` and turn any non-exohand exception into ``error`` naming ``what``."""
    try:
        return call()
    except ExohandError:
        raise
    except Exception as exc:  # noqa: BLE001 - the point: nothing third-party leaks
        raise error(f"{what} failed: {type(exc).__name__}: {_oneline(exc)}") from exc


# ---------------------------------------------------------------------- internals
def _as_float(x: object, name: str, unit: str = "") -> np.ndarray:
    if isinstance(x, np.ndarray):
        a = x
    else:
        if isinstance(x, (str, bytes)):
            raise InvalidInputError(f"{name} must be an array of numbers, got {_show(x)}")
        try:
            a = np.asarray(x)
        except (TypeError, ValueError, OverflowError) as exc:  # ragged nesting, huge ints
            raise InvalidInputError(
                f"{name} must be an array of numbers, got {_show(x)}") from exc
    kind = a.dtype.kind
    if kind == "f":
        return a if a.dtype is _F64 else a.astype(np.float64)
    if kind in "iu":
        return a.astype(np.float64)
    if kind in "US":
        raise InvalidInputError(f"{name} must be an array of numbers, got {_show(x)}")
    raise InvalidInputError(
        f"{name} must be an array of real numbers{_unit(unit)}, got {_show(x)} "
        f"(dtype {a.dtype})")


def _check_finite(a: np.ndarray, name: str) -> None:
    # A sum is the cheapest finiteness test (one pass, no temporary array; for a short array
    # over a Python list); it can overflow to inf for finite values near 1e308, so confirm
    # with the exact test before raising.
    if a.size <= 16:
        if math.isfinite(sum(a.ravel().tolist())) or np.isfinite(a).all():
            return
    elif math.isfinite(float(a.sum())) or np.isfinite(a).all():
        return
    bad = np.argwhere(~np.isfinite(a))[0]
    where = ", ".join(str(i) for i in bad)
    raise InvalidInputError(
        f"{name} contains NaN or inf (first at index [{where}]); every value must be finite"
    )


def _unit(unit: str) -> str:
    return f" [{unit}]" if unit else ""


def _fmt(v: float | None, default: str) -> str:
    return default if v is None else f"{v:.6g}"


def _show(x: object) -> str:
    return _REPR.repr(x)


def _type_note(x: object) -> str:
    if isinstance(x, (bool, np.bool_)):
        return " (a bool, not a number)"
    if isinstance(x, (str, bytes)):
        return " (a string, not a number)"
    if isinstance(x, (complex, np.complexfloating)):
        return " (complex)"
    return f" (type {type(x).__name__})"


def _oneline(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or "(no message)"
