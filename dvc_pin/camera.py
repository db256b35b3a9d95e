"""The pinhole camera of the paper (Eq. 2–3) and its frustum (§III-A).

Camera frame convention (the paper's, Fig. 1): the optical axis is the camera frame's
+z; a point ``p_cam = (X, Y, Z)`` with ``Z > 0`` is in front of the camera and lands at

    x_i = -f s_x X / Z + o_x,        y_i = -f s_y Y / Z + o_y          (Eq. 2–3)

pixels, with ``f`` in millimetres, ``(s_x, s_y)`` in *pixels per millimetre* and
``(o_x, o_y)`` the principal point in pixels. The minus signs are the paper's: the
image is the one on the sensor behind the pinhole, so a point to the camera's +x lands
at negative ``x_i``.

The frustum is the set of points whose image lies inside the image rectangle
(optionally shrunk by a margin, optionally cut by near/far planes). It is an
intersection of half-spaces ``n̂_k · p >= c_k`` (``c_k = 0`` for the four side faces,
which pass through the pinhole), so for a point inside it the distance to its
boundary is exactly ``d(p) = min_k (n̂_k · p - c_k)``: the ball of that radius lies in
every half-space, hence in the frustum, and touches the nearest plane at a point of
the frustum. Outside, ``d(p) <= 0``. This ``d`` is the clearance of Eq. (1).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from dvc_pin._blas import row_min, thin_matmul
from dvc_pin._checks import as_array, as_number, shown
from dvc_pin.errors import BadParameterError, BadTargetError

__all__ = ["Frustum", "PinholeCamera"]


def _pair(value: Any, name: str) -> tuple[float, float]:
    if isinstance(value, (str, bytes)):
        raise BadParameterError(f"{name} must be a pair of numbers, got {shown(value)}")
    try:
        a, b = value
    except (TypeError, ValueError):
        raise BadParameterError(f"{name} must be a pair of numbers, got {shown(value)}") from None
    return as_number(a, f"{name}[0]"), as_number(b, f"{name}[1]")


def _points(p_cam: Any, *, finite: bool = True) -> np.ndarray:
    """``p_cam`` as a ``(3,)`` or ``(N, 3)`` float array (finite unless ``finite`` is False)."""
    p = as_array(p_cam, "p_cam", error=BadTargetError, what="points (x, y, z) [m]", finite=finite)
    if p.shape[-1:] != (3,) or p.ndim > 2:
        raise BadTargetError(f"p_cam must have shape (3,) or (N, 3), got {p.shape}")
    return p


@dataclass(frozen=True)
class Frustum:
    """The camera's field of view as an intersection of half-spaces, in the camera frame.

    Attributes:
        normals: ``(K, 3)`` inward unit normals ``n̂_k`` (K = 4, plus one for each of
            the near and far planes when set).
        offsets: ``(K,)`` the planes are ``n̂_k · p = offsets[k]`` (0 for the side faces).
        names: ``(K,)`` which image border or plane each face is.
    """

    normals: np.ndarray
    offsets: np.ndarray
    names: tuple[str, ...]

    def clearance(self, p_cam: Any) -> float | np.ndarray:
        """Signed distance ``d(p) = min_k (n̂_k · p - offsets_k)`` [m].

        Positive inside (and then equal to the distance to the frustum's boundary),
        ``<= 0`` outside. Accepts one point ``(3,)`` or a batch ``(N, 3)``.
        """
        p = _points(p_cam)
        if p.ndim == 1:
            return float((p @ self.normals.T - self.offsets).min())
        return row_min(thin_matmul(p, self.normals.T) - self.offsets)

    def face_distances(self, p_cam: Any) -> np.ndarray:
        """The signed distance to each face, ``(K,)`` or ``(N, K)`` [m]."""
        return _points(p_cam) @ self.normals.T - self.offsets

    def contains(self, p_cam: Any) -> bool | np.ndarray:
        """True where the point is strictly inside (clearance > 0)."""
        d = self.clearance(p_cam)
        return d > 0.0


@dataclass(frozen=True)
class PinholeCamera:
    """A pinhole camera (paper Eq. 2–3) with image bounds, margin and depth range.

    Args:
        focal_length_mm: ``f`` [mm], > 0.
        pixels_per_mm: ``(s_x, s_y)`` pixel density [px/mm], > 0 each.
        principal_point: ``(o_x, o_y)`` [px].
        x_range: ``(x_min, x_max)`` of the image [px], ``x_min < x_max``.
        y_range: ``(y_min, y_max)`` of the image [px], ``y_min < y_max``.
        margin_px: the target must stay this far inside every image border [px], >= 0
            (off by default). It shrinks the image rectangle, so the frustum is still a
            convex cone and ``d`` still a true distance.
        near: if set, the target must stay at depth ``Z >= near`` [m] (> 0).
        far: if set, the target must stay at depth ``Z <= far`` [m] (> near).

    The image rectangle must not contain the whole half-plane: a finite field of view
    is what makes the four side faces a pointed cone in front of the camera.
    """

    focal_length_mm: float
    pixels_per_mm: tuple[float, float] = (100.0, 100.0)
    principal_point: tuple[float, float] = (0.0, 0.0)
    x_range: tuple[float, float] = (-320.0, 320.0)
    y_range: tuple[float, float] = (-240.0, 240.0)
    margin_px: float = 0.0
    near: float | None = None
    far: float | None = None

    def __post_init__(self) -> None:
        f = as_number(self.focal_length_mm, "focal_length_mm", positive=True, unit="mm")
        sx, sy = _pair(self.pixels_per_mm, "pixels_per_mm")
        if sx <= 0 or sy <= 0:
            raise BadParameterError(
                f"pixels_per_mm must be positive [px/mm], got {self.pixels_per_mm!r}"
            )
        ox, oy = _pair(self.principal_point, "principal_point")
        x0, x1 = _pair(self.x_range, "x_range")
        y0, y1 = _pair(self.y_range, "y_range")
        m = as_number(self.margin_px, "margin_px", nonnegative=True, unit="px")
        if not (x1 - x0 > 2 * m and y1 - y0 > 2 * m):
            raise BadParameterError(
                f"the image x_range={self.x_range}, y_range={self.y_range} minus a margin of "
                f"{m} px on each side is empty; need x_min + margin < x_max - margin (and y)"
            )
        near, far = (None if v is None else as_number(v, f"{k} (None or a depth)", positive=True, unit="m")
                     for k, v in (("near", self.near), ("far", self.far)))
        if near is not None and far is not None and not far > near:
            raise BadParameterError(f"far ({far}) must be greater than near ({near})")
        object.__setattr__(self, "near", near)
        object.__setattr__(self, "far", far)
        object.__setattr__(self, "pixels_per_mm", (sx, sy))
        object.__setattr__(self, "principal_point", (ox, oy))
        object.__setattr__(self, "x_range", (x0, x1))
        object.__setattr__(self, "y_range", (y0, y1))
        object.__setattr__(self, "focal_length_mm", float(f))
        object.__setattr__(self, "margin_px", float(m))
        with np.errstate(all="ignore"):  # extreme intrinsics overflow: refused just below
            frustum = self.frustum
            unit = np.abs(np.linalg.norm(frustum.normals, axis=1) - 1.0) < 1e-9
        if not (np.all(unit) and np.all(np.isfinite(frustum.offsets))):
            raise BadParameterError(
                f"focal_length_mm={f:g}, pixels_per_mm={self.pixels_per_mm} and the image "
                f"x_range={self.x_range}, y_range={self.y_range} give no finite frustum "
                "(a field of view too close to 0 or 180 degrees)"
            )

    @classmethod
    def paper(cls, **overrides: Any) -> PinholeCamera:
        """The camera of the paper's Table I and §V: a 640×480 image, f = 5 mm.

        Table I gives ``f = 5 mm``, ``(o_x, o_y) = (0, 0)`` and ``(s_x, s_y) = (100,
        100)``. Eq. (2)–(3) call ``s`` "the width and height of each pixel in
        millimetres", but 100 mm pixels would give a focal length of 0.05 px and a
        useless 1.4e-4 rad field of view. Read as 100 *pixels per millimetre* (10 µm
        pixels, a 500 px focal length) the 640×480 image spans ±32.6° × ±25.6°, and
        Experiment 2's target at q = 0 lands at x_i = -319.5 px, exactly the value the
        paper reports — the only consistent reading. The image is x ∈ [-320, 320],
        y ∈ [-240, 240] about the principal point.

        Keyword overrides (e.g. ``margin_px=5``) replace the matching fields.
        """
        params: dict[str, Any] = dict(
            focal_length_mm=5.0,
            pixels_per_mm=(100.0, 100.0),
            principal_point=(0.0, 0.0),
            x_range=(-320.0, 320.0),
            y_range=(-240.0, 240.0),
        )
        params.update(overrides)
        return cls(**params)

    # ------------------------------------------------------------ intrinsics
    @property
    def focal_px(self) -> tuple[float, float]:
        """``(f s_x, f s_y)``: the focal length in pixels along x and y."""
        return (self.focal_length_mm * self.pixels_per_mm[0], self.focal_length_mm * self.pixels_per_mm[1])

    @property
    def image_bounds(self) -> tuple[float, float, float, float]:
        """``(x_min, x_max, y_min, y_max)`` the target must stay within (margin applied) [px]."""
        m = self.margin_px
        return (self.x_range[0] + m, self.x_range[1] - m, self.y_range[0] + m, self.y_range[1] - m)

    def project(self, p_cam: Any) -> np.ndarray:
        """Image coordinates ``(x_i, y_i)`` [px] of points in the camera frame (Eq. 2–3).

        Accepts ``(3,)`` (returns ``(2,)``) or ``(N, 3)`` (returns ``(N, 2)``). Points
        at or behind the pinhole (``Z <= 0``) have no image: their row is NaN.
        """
        p = _points(p_cam, finite=False)
        fx, fy = self.focal_px
        ox, oy = self.principal_point
        z = p[..., 2]
        with np.errstate(all="ignore"):  # NaN and infinite points give NaN or ±inf pixels
            inv = np.where(z > 0, 1.0 / np.where(z > 0, z, 1.0), np.nan)
            out = np.empty(p.shape[:-1] + (2,))
            out[..., 0] = -fx * p[..., 0] * inv + ox
            out[..., 1] = -fy * p[..., 1] * inv + oy
        return out

    def ray(self, x_i: float, y_i: float) -> np.ndarray:
        """The point ``(X/Z, Y/Z, 1)`` of the ray through pixel ``(x_i, y_i)`` (inverse of Eq. 2–3)."""
        x_i, y_i = as_number(x_i, "x_i", unit="px"), as_number(y_i, "y_i", unit="px")
        fx, fy = self.focal_px
        ox, oy = self.principal_point
        return np.array([-(x_i - ox) / fx, -(y_i - oy) / fy, 1.0])

    def corner_directions(self) -> np.ndarray:
        """``(4, 3)`` unit rays through the image corners (margin applied), in the camera frame.

        In order (x_max, y_min), (x_max, y_max), (x_min, y_max), (x_min, y_min): the
        paper's order, so consecutive rows span the faces π_1 … π_4.
        """
        x0, x1, y0, y1 = self.image_bounds
        rays = np.array([self.ray(x1, y0), self.ray(x1, y1), self.ray(x0, y1), self.ray(x0, y0)])
        return rays / np.linalg.norm(rays, axis=1, keepdims=True)

    @cached_property
    def frustum(self) -> Frustum:
        """The frustum: the paper's four side faces (+ near/far planes when set).

        The side normals are the paper's cross products of consecutive corner rays
        ``[X, Y, 1]`` (π_1: x_max edge, π_2: y_max, π_3: x_min, π_4: y_min), normalised.
        The sign of a cross product depends on the order of its factors and on the
        orientation of the image axes (Eq. 2–3 flip both), so each normal is checked
        against the ray through the image centre, which is inside, and flipped if it
        points outward.
        """
        x0, x1, y0, y1 = self.image_bounds
        corners = [self.ray(x1, y0), self.ray(x1, y1), self.ray(x0, y1), self.ray(x0, y0)]
        inside = self.ray(0.5 * (x0 + x1), 0.5 * (y0 + y1))
        normals = []
        for k in range(4):
            n = np.cross(corners[k], corners[(k + 1) % 4])
            n /= np.linalg.norm(n)
            if n @ inside < 0:
                n = -n
            normals.append(n)
        offsets = [0.0, 0.0, 0.0, 0.0]
        names = [f"x_max ({x1:g} px)", f"y_max ({y1:g} px)", f"x_min ({x0:g} px)", f"y_min ({y0:g} px)"]
        if self.near is not None:
            normals.append(np.array([0.0, 0.0, 1.0]))
            offsets.append(float(self.near))
            names.append(f"near ({self.near:g} m)")
        if self.far is not None:
            normals.append(np.array([0.0, 0.0, -1.0]))
            offsets.append(-float(self.far))
            names.append(f"far ({self.far:g} m)")
        normals_arr = np.array(normals)
        normals_arr.setflags(write=False)
        offsets_arr = np.array(offsets)
        offsets_arr.setflags(write=False)
        return Frustum(normals_arr, offsets_arr, tuple(names))
