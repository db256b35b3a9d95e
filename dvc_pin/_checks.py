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

__all__ = ["as_array", "as_bool", "as_count", "as_number", "shown"]


def shown(value: Any, limit: int = 80) -> str:
    """``repr(value)`` for a message, cut to ``limit`` characters.

    An ``int`` beyond float range is named, not printed: its repr can run to thousands
    of digits (and Python refuses to print more than 4300).
    """
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10**30:
        return f"an integer of about {value.bit_length() * 0.30103:.0f} digits (beyond float range)"
    try:
        text = repr(value)
    except Exception:  # noqa: BLE001 - a value whose repr fails is still named by its type
        text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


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
        raise error(f"{what}, got {shown(value)}")
    try:
        number = float(value)
    except (TypeError, ValueError, OverflowError):
        raise error(f"{what}, got {shown(value)}") from None
    if not math.isfinite(number) or (positive and number <= 0) or (nonnegative and number < 0):
        raise error(f"{what}, got {shown(value)}")
    return number


def as_bool(value: Any, name: str, *, error: type[DvcPinError] = BadParameterError) -> bool:
    """``value`` if it is a ``bool`` (or numpy bool); a truthy string like ``"no"`` is refused."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise error(f"{name} must be True or False, got {shown(value)}")


def as_count(
    value: Any,
    name: str,
    *,
    minimum: int = 0,
    maximum: int | None = None,
    error: type[DvcPinError] = BadParameterError,
) -> int:
    """``value`` as an int ``>= minimum`` (and ``<= maximum`` when given).

    Integral floats such as ``100.0`` are accepted; bools, strings and fractions are not.
    """
    allowed = f">= {minimum}" if maximum is None else f"in [{minimum}, {maximum}]"
    message = f"{name} must be an integer {allowed}, got {shown(value)}"
    if isinstance(value, (bool, np.bool_, str, bytes)):
        raise error(message)
    if isinstance(value, (int, np.integer)):
        count = int(value)
    else:
        try:
            number = float(value)
        except (TypeError, ValueError, OverflowError):
            raise error(message) from None
        if not (math.isfinite(number) and number == int(number)):
            raise error(message)
        count = int(number)
    if count < minimum or (maximum is not None and count > maximum):
        raise error(message)
    return count


def as_array(
    value: Any,
    name: str,
    *,
    shape: tuple[int | None, ...] | None = None,
    error: type[DvcPinError] = BadParameterError,
    what: str = "numbers",
    finite: bool = True,
) -> np.ndarray:
    """``value`` as a finite float array (of ``shape``; ``None`` in it matches any length).

    Ragged lists, strings, objects and integers beyond float range are refused, as are
    NaN and infinities (unless ``finite`` is False).
    """
    if isinstance(value, (str, bytes)):
        raise error(f"{name} must be an array of {what}, got the string {shown(value)}")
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
    if finite and not np.all(np.isfinite(arr)):
        raise error(f"{name} must be finite, got {np.array2string(arr, threshold=12)}")
    return arr
