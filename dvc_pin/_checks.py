"""Checks of user input shared by every module: numbers, flags, counts, arrays.

Each helper either returns the value in its canonical type or raises the
:class:`~dvc_pin.errors.DvcPinError` subclass the caller names, with a message that
says what was wrong and what is allowed. Python's own conversions raise ``TypeError``,
``ValueError`` or ``OverflowError`` (``float(10**400)``); none of those escapes from here.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from dvc_pin.errors import BadParameterError, DvcPinError

__all__ = ["as_array", "as_bool", "as_count", "as_number"]


def as_number(
    value: Any,
    name: str,
    *,
    positive: bool = False,
    nonnegative: bool = False,
    unit: str = "",
    error: type[DvcPinError] = BadParameterError,
) -> float:
    """``value`` as a finite float (``bool`` is refused: ``True`` is not a number).

    Raises:
        error: not a real number, not finite, or not positive / non-negative as asked.
    """
    kind = "positive" if positive else "non-negative" if nonnegative else "finite"
    what = f"{name} must be a {kind} number" + (f" [{unit}]" if unit else "")
    if isinstance(value, (bool, np.bool_)) or isinstance(value, (str, bytes)):
        raise error(f"{what}, got {value!r}")
    try:
        number = float(value)
    except (TypeError, ValueError, OverflowError):
        raise error(f"{what}, got {value!r}") from None
    if not math.isfinite(number) or (positive and number <= 0) or (nonnegative and number < 0):
        raise error(f"{what}, got {value!r}")
    return number


def as_bool(value: Any, name: str, *, error: type[DvcPinError] = BadParameterError) -> bool:
    """``value`` if it is a ``bool`` (or numpy bool); a truthy string like ``"no"`` is refused."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise error(f"{name} must be True or False, got {value!r}")


def as_count(
    value: Any, name: str, *, minimum: int = 0, error: type[DvcPinError] = BadParameterError
) -> int:
    """``value`` as an int ``>= minimum`` (integral floats such as ``100.0`` are accepted)."""
    if isinstance(value, (bool, np.bool_, str, bytes)):
        raise error(f"{name} must be an integer >= {minimum}, got {value!r}")
    if isinstance(value, (int, np.integer)):
        count = int(value)
    else:
        try:
            number = float(value)
        except (TypeError, ValueError, OverflowError):
            raise error(f"{name} must be an integer >= {minimum}, got {value!r}") from None
        if not (math.isfinite(number) and number == int(number)):
            raise error(f"{name} must be an integer >= {minimum}, got {value!r}")
        count = int(number)
    if count < minimum:
        raise error(f"{name} must be an integer >= {minimum}, got {value!r}")
    return count


def as_array(
    value: Any,
    name: str,
    *,
    shape: tuple[int | None, ...] | None = None,
    error: type[DvcPinError] = BadParameterError,
    what: str = "numbers",
) -> np.ndarray:
    """``value`` as a finite float array (of ``shape``; ``None`` in it matches any length).

    Ragged lists, strings, objects and integers beyond float range are refused, as are
    NaN and infinities.
    """
    if isinstance(value, (str, bytes)):
        raise error(f"{name} must be an array of {what}, got the string {value!r}")
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:
        raise error(f"{name} must be an array of {what}: {exc}") from None
    if shape is not None and (
        arr.ndim != len(shape)
        or any(n is not None and n != m for n, m in zip(shape, arr.shape, strict=True))
    ):
        dims = ", ".join("N" if n is None else str(n) for n in shape)
        wanted = f"({dims},)" if len(shape) == 1 else f"({dims})"
        raise error(f"{name} must have shape {wanted}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise error(f"{name} must be finite, got {np.array2string(arr, threshold=12)}")
    return arr
