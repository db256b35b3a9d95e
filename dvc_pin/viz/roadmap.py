"""A roadmap and a path's trace in meshcat: tool positions as points, edges as lines.

Nodes written: ``roadmap/vertices``, ``roadmap/edges`` and ``path``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from dvc_pin.viz._meshcat import meshcat_modules
from dvc_pin.viz.style import ROADMAP_COLOR, SIGHT_OK_COLOR, hex_color

__all__ = ["draw_path_trace", "draw_roadmap"]


def draw_roadmap(
    node: Any,
    positions: np.ndarray,
    graph: Any = None,
    *,
    edges: bool = False,
    max_edges: int = 20000,
    point_size: float = 0.03,
) -> int:
    """Draw a roadmap's vertices at ``positions`` and, with ``edges``, its first edges.

    Args:
        node: the meshcat node of the roadmap (``vis["roadmap"]``).
        positions: ``(N, 3)`` the tool position of each vertex (world frame) [m].
        graph: a graph whose ``edges()`` are pairs of vertex indices, or None.
        edges: also draw each edge as a straight segment between its end points'
            positions (the tool's real path along an edge is curved).
        max_edges: draw at most this many edges (the first ones of the graph).
        point_size: size of the points [m].

    Returns:
        The number of edges drawn.
    """
    _, mg = meshcat_modules()
    # meshcat's PointsMaterial uses vertex colours: give every point the roadmap's
    colors = np.tile(np.asarray(ROADMAP_COLOR, np.float32), (len(positions), 1))
    node["vertices"].set_object(
        mg.Points(
            mg.PointsGeometry(positions.T.astype(np.float32), colors.T),
            mg.PointsMaterial(size=point_size),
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
                    mg.LineBasicMaterial(color=hex_color(ROADMAP_COLOR), opacity=0.25, transparent=True),
                )
            )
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
