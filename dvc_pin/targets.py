"""What a visibility check can be asked to keep in view: a point, a ball, or a set of points.

A check accepts three kinds of target, all in the robot's base frame [m]:

- a point, 3 coordinates ``(x, y, z)``;
- a :class:`Sphere` ``(centre, radius)``: the *whole ball* must be in view;
- a set of points, a ``(k, 3)`` array (a marker's corners, a part's features): *every*
  point must be in view, each with channels of its own.

:func:`as_target` turns any of them into a :class:`TargetSet` (points and one radius),
the form the checker's providers use, and rejects anything else with a
:class:`~dvc_pin.errors.BadTargetError` that says what is allowed.

**A ball in the frustum.** The frustum is the intersection of half-spaces
``n̂_k · p >= c_k`` with unit normals; the ball ``B(p, ρ)`` lies in one iff
``n̂_k · p - c_k >= ρ``, so it lies in all of them iff the centre's clearance
``d(p) = min_k (n̂_k · p - c_k)`` is at least ``ρ``. The ball moves rigidly with its
centre in the camera frame, so ``d(p) - ρ`` is a clearance whose travel bound is the
centre's: the frustum channel of a ball is its centre's, shifted by ``ρ``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from dvc_pin._checks import as_array, as_number
from dvc_pin.errors import BadTargetError

__all__ = ["MAX_TARGET_DISTANCE", "Sphere", "TargetSet", "as_target", "check_point"]

MAX_TARGET_DISTANCE = 100.0  # [m] farther targets are refused as a likely unit mistake
MAX_POINTS = 10_000  # a point set larger than this is refused (each point is a channel)


def check_point(target: Any, name: str = "target") -> np.ndarray:
    """``target`` as a finite 3-vector within :data:`MAX_TARGET_DISTANCE` of the base.

    Raises:
        BadTargetError: not 3 finite numbers, or farther than 100 m (millimetres?).
    """
    P = as_array(target, name, shape=(3,), error=BadTargetError,
                 what="3 coordinates (x, y, z) in the base frame [m]")
    distance = float(np.linalg.norm(P))
    if distance > MAX_TARGET_DISTANCE:
        raise BadTargetError(
            f"{name} {P.tolist()} is {distance:.4g} m from the base (more than "
            f"{MAX_TARGET_DISTANCE:g} m): millimetres? dvc_pin works in metres"
        )
    return P


@dataclass(frozen=True)
class Sphere:
    """A ball target: the whole ball must stay in view (and, with occlusion, unhidden).

    Attributes:
        centre: ``(3,)`` its centre in the robot's base frame [m].
        radius: its radius [m], ``>= 0`` (0 is the point ``centre``).

    Raises:
        BadTargetError: a centre that is not 3 finite numbers within 100 m of the base,
            or a radius that is negative, not finite or not a number.
    """

    centre: np.ndarray
    radius: float

    def __post_init__(self) -> None:
        centre = check_point(self.centre, "Sphere centre")
        centre.flags.writeable = False
        radius = as_number(self.radius, "Sphere radius", nonnegative=True, unit="m",
                           error=BadTargetError)
        object.__setattr__(self, "centre", centre)
        object.__setattr__(self, "radius", radius)

    def __repr__(self) -> str:
        return f"Sphere(centre={self.centre.tolist()}, radius={self.radius:g})"


@dataclass(frozen=True)
class TargetSet:
    """A target in the form the providers use: ``k`` points sharing one radius.

    Attributes:
        points: ``(k, 3)`` the points (a ball's centre) in the base frame [m].
        radius: the radius around each point that must be in view too [m] (0: points).
        kind: ``"point"``, ``"sphere"`` or ``"points"`` (what the user gave).
    """

    points: np.ndarray
    radius: float
    kind: str

    @property
    def size(self) -> int:
        """How many points ``k``."""
        return int(self.points.shape[0])

    def describe(self, i: int) -> str:
        """How results name point ``i`` (empty for a single point or ball)."""
        return f"point {i}" if self.kind == "points" else ""


def as_target(target: Any) -> TargetSet:
    """Any accepted target as a :class:`TargetSet` (see the module).

    Raises:
        BadTargetError: not a 3-vector, a :class:`Sphere` or a ``(k, 3)`` array with
            ``1 <= k <= 10000`` of finite numbers (each within 100 m of the base).
    """
    if isinstance(target, Sphere):
        return TargetSet(target.centre.reshape(1, 3), target.radius, "sphere")
    if isinstance(target, TargetSet):
        return target
    if isinstance(target, (str, bytes)):
        raise BadTargetError(
            "target must be a point (3,), a Sphere or a (k, 3) array of points, got the "
            f"{'string' if isinstance(target, str) else 'bytes'} {target!r}"
        )
    try:
        arr = np.asarray(target, dtype=float)
    except (TypeError, ValueError, OverflowError):
        arr = None
    if arr is not None and arr.ndim == 2:
        if arr.shape[1] != 3 or not 1 <= arr.shape[0] <= MAX_POINTS:
            raise BadTargetError(
                f"a set of target points must have shape (k, 3) with 1 <= k <= {MAX_POINTS}, "
                f"got shape {arr.shape}"
            )
        points = np.array([check_point(p, f"target point {i}") for i, p in enumerate(arr)])
        return TargetSet(points, 0.0, "points")
    if arr is not None and arr.ndim not in (0, 1):
        raise BadTargetError(
            f"target must be a point (3,), a Sphere or a (k, 3) array of points, got shape {arr.shape}"
        )
    return TargetSet(check_point(target).reshape(1, 3), 0.0, "point")
