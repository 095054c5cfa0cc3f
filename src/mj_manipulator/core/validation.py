"""Argument checks for public entry points: each names the argument and what it expected.

Every check returns the value in the form the library works with (a float, an int, a
contiguous float64 array) or raises ``TypeError`` (wrong kind of value: a string, a bool
where a number is due, a complex array) or ``ValueError`` (right kind, wrong value: NaN,
out of range, wrong shape). Hot inner loops call these once at their entry, never per step.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from typing import Any

import numpy as np

_FLOAT64 = np.dtype(np.float64)

#: Field order of a twist: linear velocity, then angular velocity.
TWIST_LAYOUT = "[vx, vy, vz, wx, wy, wz]"


def _kind(value: Any) -> str:
    return type(value).__name__


def number(value: Any, name: str) -> float:
    """``value`` as a finite float; bools, strings, complex numbers and NaN/inf are refused."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number, got {_kind(value)}")
    out = float(value)
    if not math.isfinite(out):
        raise ValueError(f"{name} must be finite, got {out}")
    return out


def positive(value: Any, name: str) -> float:
    """``value`` as a finite float > 0."""
    out = number(value, name)
    if out <= 0.0:
        raise ValueError(f"{name} must be > 0, got {out}")
    return out


def non_negative(value: Any, name: str) -> float:
    """``value`` as a finite float >= 0."""
    out = number(value, name)
    if out < 0.0:
        raise ValueError(f"{name} must be >= 0, got {out}")
    return out


def in_range(value: Any, name: str, low: float, high: float) -> float:
    """``value`` as a finite float in the closed interval [low, high]."""
    out = number(value, name)
    if not low <= out <= high:
        raise ValueError(f"{name} must be in [{low}, {high}], got {out}")
    return out


def optional_positive(value: Any, name: str) -> float | None:
    """None, or ``value`` as a finite float > 0 (e.g. an optional timeout)."""
    return None if value is None else positive(value, name)


def integer(value: Any, name: str, *, minimum: int | None = None) -> int:
    """``value`` as an int (numpy integers accepted; bools and floats refused)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an integer, got {_kind(value)}")
    out = int(value)
    if minimum is not None and out < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {out}")
    return out


def seed(value: Any, name: str = "seed") -> int | np.random.Generator | None:
    """A seed: None, a non-negative int or a ``numpy.random.Generator``."""
    if value is None or isinstance(value, np.random.Generator):
        return value
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(
            f"{name} must be None, an int >= 0 or a numpy.random.Generator, got {_kind(value)}"
        )
    return integer(value, name, minimum=0)


def choice(value: Any, name: str, choices: Sequence[Any]) -> Any:
    """``value`` when it is one of ``choices``, else a ValueError listing them."""
    try:
        ok = bool(value in choices)
    except (TypeError, ValueError):  # unhashable against a set-like, or an array
        ok = False
    if not ok:
        raise ValueError(f"{name} must be one of {list(choices)}, got {value!r}")
    return value


def is_complex(value: Any, name: str) -> bool:
    """True for complex numbers or arrays; a TypeError naming ``name`` for ragged nesting."""
    try:
        return bool(np.iscomplexobj(value))
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be a numeric array: {exc}") from exc


def real_array(
    value: Any,
    name: str,
    *,
    shape: tuple[int, ...] | None = None,
    ndim: int | None = None,
    finite: bool = True,
) -> np.ndarray:
    """``value`` as a float64 array (a view when it already is one).

    Strings, None, object and complex arrays are refused rather than cast (a complex array
    would silently lose its imaginary part). ``shape`` fixes every dimension (-1 for any
    length), ``ndim`` only the number of dimensions.
    """
    if type(value) is np.ndarray and value.dtype == _FLOAT64:
        arr = value
    else:
        if value is None or isinstance(value, (str, bytes)):
            raise TypeError(f"{name} must be a numeric array, got {_kind(value)}")
        if is_complex(value, name):
            raise TypeError(f"{name} must be real, got a complex array")
        try:
            raw = np.asarray(value)
        except (TypeError, ValueError) as exc:
            raise TypeError(f"{name} must be a numeric array: {exc}") from exc
        if raw.dtype == object and any(np.iscomplexobj(item) for item in raw.flat):
            raise TypeError(f"{name} must be real, got a complex element")
        try:
            arr = raw.astype(float, copy=False)
        except (TypeError, ValueError) as exc:
            raise TypeError(f"{name} must be a numeric array: {exc}") from exc
    if (
        shape is not None
        and arr.shape != shape
        and (
            arr.ndim != len(shape)
            or any(s not in (-1, a) for s, a in zip(shape, arr.shape, strict=True))
        )
    ):
        want = str(tuple("N" if s == -1 else s for s in shape)).replace("'", "")
        raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
    if ndim is not None and arr.ndim != ndim:
        raise ValueError(f"{name} must be a {ndim}-D array, got shape {arr.shape}")
    if finite and not np.isfinite(arr).all():
        raise ValueError(f"{name} contains NaN or inf")
    return arr


def vector(value: Any, name: str, size: int | None = None) -> np.ndarray:
    """``value`` as a finite 1-D float array (of length ``size`` when given)."""
    return real_array(value, name, shape=(-1 if size is None else size,))


def positive_vector(value: Any, name: str, size: int | None = None) -> np.ndarray:
    """``value`` as a finite 1-D float array of numbers > 0 (of length ``size`` when given)."""
    arr = vector(value, name, size)
    if (arr <= 0.0).any():
        raise ValueError(f"{name} must hold numbers > 0, got {arr.tolist()}")
    return arr


#: Largest twist component accepted (m/s, rad/s): far past any arm, still safe to square.
MAX_TWIST_COMPONENT = 1e6


def twist(value: Any, name: str = "twist") -> np.ndarray:
    """``value`` as a finite 6-vector ordered linear then angular, each |component| <= 1e6."""
    if value is None or isinstance(value, (str, bytes)):
        raise TypeError(f"{name} must be an array of 6 numbers {TWIST_LAYOUT}, got {_kind(value)}")
    try:
        v = real_array(value, name, shape=(6,))
    except ValueError as exc:
        raise ValueError(f"{exc} (layout {TWIST_LAYOUT})") from None
    largest = float(np.max(np.abs(v)))
    if largest > MAX_TWIST_COMPONENT:
        raise ValueError(
            f"{name} has a component of magnitude {largest:.3g}; "
            f"at most {MAX_TWIST_COMPONENT:g} (m/s, rad/s) is accepted"
        )
    return v
