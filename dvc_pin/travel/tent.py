"""The tent integral: the largest integral of a Lipschitz function with known end values.

Both travel bounds of the package (the target in the camera frame, :mod:`.target`; robot
geometry relative to another body, :mod:`.body`) bound a quantity ``f(s)`` on ``[0, 1]``
of which they know the end values (or upper bounds of them) ``a``, ``b`` and a Lipschitz
constant ``L``. Then ``f(s) <= min(a + L s, b + L (1 - s))``, and

    ∫₀¹ f ds <= ∫₀¹ min(a + L s, b + L (1 - s)) ds = (a + b)/2 + (L² - h²) / (4L),   h = b - a,

the two lines meeting at ``s* = (h + L) / (2L)``. If rounding (or end values that are
upper bounds only) makes ``|h| > L``, ``h`` is clipped to ``[-L, L]``: that only makes
the value larger, since ``(a + b)/2 >= min(a, b) + L/2`` is then the integral's true
value or more. For ``L = 0`` the function is constant and ``max(a, b)`` bounds it.
"""

from __future__ import annotations

from typing import overload

import numpy as np

__all__ = ["tent_integral"]


@overload
def tent_integral(a: float, b: float, lipschitz: float) -> float: ...


@overload
def tent_integral(a: np.ndarray, b: np.ndarray, lipschitz: np.ndarray) -> np.ndarray: ...


def tent_integral(a, b, lipschitz):
    """``∫₀¹ min(a + L s, b + L (1 - s)) ds`` with ``L = lipschitz >= 0`` (see the module).

    Floats give a float (the fast path of the visibility bound, plain arithmetic);
    arrays are taken elementwise (the collision bound). Both paths use the same formula.
    """
    if isinstance(lipschitz, float) and isinstance(a, float) and isinstance(b, float):
        if lipschitz <= 0.0:
            return a if a > b else b
        h = b - a
        if h > lipschitz:
            h = lipschitz
        elif h < -lipschitz:
            h = -lipschitz
        return 0.5 * (a + b) + (lipschitz * lipschitz - h * h) / (4.0 * lipschitz)
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    t = np.asarray(lipschitz, dtype=float)
    positive = t > 0.0
    safe = np.where(positive, t, 1.0)
    h = np.minimum(np.maximum(b - a, -t), t)  # np.clip, without its overhead
    value = 0.5 * (a + b) + (t * t - h * h) / (4.0 * safe)
    return np.where(positive, value, np.maximum(a, b))
