"""Pure geometry behind the drawings: numpy in, numpy out, no meshcat and no robot.

Each function here computes what a drawing needs (the frustum's corners and faces, a
pose pointing at a point, the floor's grid lines, where the browser's camera goes) so
that it can be tested on its own; the drawing modules hand the results to meshcat.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from dvc_pin.errors import BadParameterError

__all__ = [
    "floor_grid_segments",
    "frustum_corners",
    "frustum_depth",
    "frustum_pyramid",
    "halfspace_square_pose",
    "outward_faces",
    "pose_x_towards",
    "viewpoint",
]

MESHCAT_FOV_DEG = 75.0  # meshcat's default vertical field of view [deg]


def frustum_corners(camera: Any, depth: float) -> np.ndarray:
    """The four corners of the frustum's far face, in the camera frame [m].

    Each of ``camera.corner_directions()`` (unit rays through the image corners) is
    scaled so its point lies ``depth`` metres along the optical axis (camera z). The
    corners come back ordered around the axis (by angle in the image plane), so
    consecutive ones share a side face.

    Args:
        camera: anything with ``corner_directions() -> (4, 3)``, e.g. a
            :class:`dvc_pin.camera.PinholeCamera`.
        depth: distance of the far face along the optical axis [m], > 0.

    Returns:
        ``(4, 3)`` corner points in the camera frame.

    Raises:
        BadParameterError: ``depth`` is not a positive number, or the camera's rays
            are not 4 finite rays in front of it.
    """
    depth = float(depth)
    if not (np.isfinite(depth) and depth > 0):
        raise BadParameterError(f"frustum depth must be a positive number of metres, got {depth}")
    rays = np.asarray(camera.corner_directions(), dtype=float)
    if rays.shape != (4, 3) or not np.all(np.isfinite(rays)) or np.any(rays[:, 2] <= 0):
        raise BadParameterError(
            "camera.corner_directions() must give 4 finite rays with positive z "
            f"(in front of the camera), got {rays!r}"
        )
    corners = rays * (depth / rays[:, 2])[:, None]
    order = np.argsort(np.arctan2(corners[:, 1], corners[:, 0]))
    return corners[order]


def outward_faces(vertices: np.ndarray, faces: list[list[int]]) -> np.ndarray:
    """The triangles of a convex polyhedron, each wound so its normal points outwards.

    A triangle ``(a, b, c)`` keeps its order when ``(v_b - v_a) × (v_c - v_a)`` points
    away from the centroid of the vertices (which lies inside a convex polyhedron), and
    is flipped to ``(a, c, b)`` otherwise.

    Args:
        vertices: ``(N, 3)`` points.
        faces: triangles as triples of indices into ``vertices``.

    Returns:
        ``(F, 3)`` vertex indices.
    """
    centre = vertices.mean(axis=0)
    out = []
    for a, b, c in faces:
        normal = np.cross(vertices[b] - vertices[a], vertices[c] - vertices[a])
        out.append([a, b, c] if normal @ (vertices[a] - centre) > 0 else [a, c, b])
    return np.asarray(out)


def frustum_pyramid(corners: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The frustum as a pyramid from the camera's centre to the far face's corners.

    Args:
        corners: ``(4, 3)`` corners of the far face, ordered around the optical axis
            (as :func:`frustum_corners` gives them), in the camera frame [m].

    Returns:
        ``(vertices, faces, edges)``: the ``(5, 3)`` vertices (the apex, at the
        camera's origin, first), the ``(6, 3)`` outward-wound triangles (four sides
        and the far face in two), and the ``(16, 3)`` end points of its eight edges,
        two by two.
    """
    vertices = np.vstack([np.zeros(3), corners])
    faces = outward_faces(
        vertices, [[0, 1 + i, 1 + (i + 1) % 4] for i in range(4)] + [[1, 2, 3], [1, 3, 4]]
    )
    edges = []
    for i in range(4):
        edges += [vertices[0], corners[i], corners[i], corners[(i + 1) % 4]]
    return vertices, faces, np.asarray(edges)


def pose_x_towards(origin: np.ndarray, point: np.ndarray) -> tuple[np.ndarray, float]:
    """A homogeneous transform at ``origin`` whose x axis points to ``point``, and the distance.

    The y axis is perpendicular to x and to world z (to world x when x is within
    about 25° of z), and z completes a right-handed frame. When the two points
    coincide the rotation is the identity and the distance 0.

    Args:
        origin: ``(3,)`` the transform's translation.
        point: ``(3,)`` the point its x axis points to.

    Returns:
        ``(T, distance)``: the ``(4, 4)`` transform and ``|point - origin|``.
    """
    direction = np.asarray(point, float) - np.asarray(origin, float)
    length = float(np.linalg.norm(direction))
    T = np.eye(4)
    T[:3, 3] = origin
    if length < 1e-12:
        return T, 0.0
    x = direction / length
    helper = np.array([0.0, 0.0, 1.0]) if abs(x[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    y = np.cross(helper, x)
    y /= np.linalg.norm(y)
    z = np.cross(x, y)
    T[:3, :3] = np.column_stack([x, y, z])
    return T, length


def halfspace_square_pose(normal: np.ndarray, offset: float, *, below: float = 0.003) -> np.ndarray:
    """The pose of a flat square drawn on the boundary of the halfspace ``normal·x <= offset``.

    The square's z axis is the unit normal, and it lies ``below`` metres inside the
    halfspace, so that the robot's base and the floor grid drawn on the plane stay
    visible.

    Args:
        normal: ``(3,)`` the halfspace's normal, not zero (any length: it and
            ``offset`` are divided by its norm).
        offset: the plane's offset along ``normal``.
        below: how far below the plane the square is drawn [m].

    Returns:
        The ``(4, 4)`` transform of the square in the halfspace's frame.
    """
    normal = np.asarray(normal, float)
    length = float(np.linalg.norm(normal))
    normal, offset = normal / length, float(offset) / length  # the plane normal·x = offset
    T, _ = pose_x_towards(np.zeros(3), normal)
    T = T[:, [1, 2, 0, 3]]  # the plane's z along the normal
    T[:3, 3] = (offset - below) * normal
    return T


def floor_grid_segments(half_size: float, spacing: float = 0.5) -> np.ndarray:
    """End points of grid lines on the plane z = 0, ``half_size`` metres about the origin.

    Each line is cut into cell-long pieces: a segment reaching behind the browser's
    camera is dropped whole by some WebGL implementations (SwiftShader).

    Args:
        half_size: the grid spans at least ``[-half_size, half_size]`` in x and y [m].
        spacing: distance between neighbouring lines [m].

    Returns:
        ``(2 S, 3)`` points, two by two the ends of the ``S`` pieces.
    """
    n = int(np.ceil(half_size / spacing))
    ticks = spacing * np.arange(-n, n + 1)
    segments = []
    for t in ticks:
        for a, b in zip(ticks[:-1], ticks[1:], strict=True):
            segments += [[t, a, 0.0], [t, b, 0.0], [a, t, 0.0], [b, t, 0.0]]
    return np.asarray(segments, dtype=float)


def frustum_depth(target_z: float | None, far: float | None) -> float:
    """How deep to draw the frustum when no depth is asked for [m].

    Just past the target (5 % beyond its depth in front of the camera, and at least
    5 cm beyond, at most ``far``) when it lies more than 5 cm in front of the camera,
    else ``far``, else 1 m.

    Args:
        target_z: the target's depth along the optical axis [m], or None (no target).
        far: the camera's far limit [m]; None, or not a positive finite number, for none.
    """
    far = float(far) if far is not None and np.isfinite(far) and far > 0 else None
    if target_z is not None and target_z > 0.05:
        depth = max(1.05 * target_z, target_z + 0.05)  # just past the target
        return min(depth, far) if far is not None else depth
    return far if far is not None else 1.0


def viewpoint(
    points: np.ndarray, direction: np.ndarray, margin: float, *, fov_deg: float = MESHCAT_FOV_DEG
) -> tuple[np.ndarray, np.ndarray]:
    """Where a camera with a ``fov_deg`` field of view sees all of ``points``.

    The points' bounding box has its centre ``c`` and a radius ``r`` (half its diagonal,
    at least 0.3 m, plus 0.1 m for the thickness of links); a sphere of radius ``r``
    fits the view from ``margin · r / sin(fov / 2)`` away from ``c``.

    Args:
        points: ``(N, 3)`` points to see (world frame) [m].
        direction: from the centre towards the viewpoint (any length).
        margin: > 1 leaves a border around the points.
        fov_deg: the camera's vertical field of view [deg].

    Returns:
        ``(centre, position)``: the point to look at and the camera's position.
    """
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre = 0.5 * (lo + hi)
    radius = max(0.5 * float(np.linalg.norm(hi - lo)), 0.3) + 0.1  # + link thickness
    direction = np.asarray(direction, dtype=float)
    direction = direction / np.linalg.norm(direction)
    half_fov = np.radians(fov_deg) / 2
    distance = margin * radius / np.sin(half_fov)
    return centre, centre + distance * direction
