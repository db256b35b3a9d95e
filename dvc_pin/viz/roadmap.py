"""A roadmap and a path's trace in meshcat: tool positions as points, edges as lines.

Nodes written: ``roadmap/vertices``, ``roadmap/edges`` and ``path``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from dvc_pin.errors import BadParameterError
from dvc_pin.viz._meshcat import meshcat_modules, translucent_points_material
from dvc_pin.viz.style import (
    ROADMAP_COLOR,
    ROADMAP_OPACITY,
    ROADMAP_POINT_SIZE,
    SIGHT_OK_COLOR,
    hex_color,
)

__all__ = ["draw_path_trace", "draw_roadmap"]


def draw_roadmap(
    node: Any,
    positions: np.ndarray,
    graph: Any = None,
    *,
    edges: bool = False,
    max_edges: int = 20000,
    point_size: float = ROADMAP_POINT_SIZE,
    opacity: float = ROADMAP_OPACITY,
    visible: bool = True,
) -> int:
    """Draw a roadmap's vertices at ``positions`` and, with ``edges``, its first edges.

    The points are small and translucent by default, so the bin, the target and the
    path stay visible through a thousand of them.

    Args:
        node: the meshcat node of the roadmap (``vis["roadmap"]``).
        positions: ``(N, 3)`` the tool position of each vertex (world frame) [m].
        graph: a graph whose ``edges()`` are pairs of vertex indices, or None.
        edges: also draw each edge as a straight segment between its end points'
            positions (the tool's real path along an edge is curved).
        max_edges: draw at most this many edges (the first ones of the graph).
        point_size: size of the points [m], > 0.
        opacity: of the points and edges, in (0, 1].
        visible: False draws them hidden (meshcat's controls, or
            ``node.set_property("visible", True)``, show them).

    Returns:
        The number of edges drawn.

    Raises:
        BadParameterError: ``point_size`` or ``opacity`` out of range.
    """
    point_size, opacity = float(point_size), float(opacity)
    if not (np.isfinite(point_size) and point_size > 0):
        raise BadParameterError(f"point_size must be a positive number of metres, got {point_size}")
    if not (0.0 < opacity <= 1.0):
        raise BadParameterError(f"opacity must be in (0, 1], got {opacity}")
    _, mg = meshcat_modules()
    # meshcat's PointsMaterial uses vertex colours: give every point the roadmap's
    colors = np.tile(np.asarray(ROADMAP_COLOR, np.float32), (len(positions), 1))
    node["vertices"].set_object(
        mg.Points(
            mg.PointsGeometry(positions.T.astype(np.float32), colors.T),
            translucent_points_material(point_size, opacity),
        )
    )
    drawn = 0
    if edges and graph is not None:
        segments = []
        for u, v in graph.edges():
            if drawn >= max_edges:
                break
            segments += [positions[int(u)], positions[int(v)]]
            drawn += 1
        if segments:
            node["edges"].set_object(
                mg.LineSegments(
                    mg.PointsGeometry(np.asarray(segments, dtype=np.float32).T),
                    mg.LineBasicMaterial(color=hex_color(ROADMAP_COLOR), opacity=0.7 * opacity,
                                        transparent=True),
                )
            )
    node.set_property("visible", bool(visible))
    return drawn


def draw_path_trace(node: Any, points: np.ndarray) -> None:
    """Draw a polyline through ``(N, 3)`` points (world frame) [m] at ``node``."""
    _, mg = meshcat_modules()
    node.set_object(
        mg.Line(
            mg.PointsGeometry(points.T.astype(np.float32)),
            mg.LineBasicMaterial(color=hex_color(SIGHT_OK_COLOR)),
        )
    )
