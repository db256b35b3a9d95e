"""The meshcat page around the drawing: background, floor grid, the browser's camera, and publishing.

Publishing: :func:`static_cell` (a snapshot in a Jupyter cell) and :func:`save_html`
(a self-contained page). Nothing here prints or waits for a person; the command line
does that (``dvc_pin.cli``).
"""

from __future__ import annotations

import html
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from dvc_pin.errors import BadParameterError
from dvc_pin.viz._meshcat import meshcat_modules
from dvc_pin.viz.geometry import floor_grid_segments
from dvc_pin.viz.style import BACKGROUND_BOTTOM, BACKGROUND_TOP, FLOOR_COLOR

__all__ = ["draw_floor", "look_at", "save_html", "set_background", "static_cell"]


def set_background(vis: Any) -> None:
    """A light grey gradient behind the scene; meshcat's own axes and grid hidden."""
    vis["/Background"].set_property("top_color", list(BACKGROUND_TOP))
    vis["/Background"].set_property("bottom_color", list(BACKGROUND_BOTTOM))
    vis["/Axes"].set_property("visible", False)
    vis["/Grid"].set_property("visible", False)


def draw_floor(vis: Any, half_size: float, spacing: float = 0.5) -> None:
    """Grid lines on the world's z = 0 plane, ``half_size`` metres about the origin (node ``floor``)."""
    _, mg = meshcat_modules()
    segments = floor_grid_segments(half_size, spacing)
    vis["floor"].set_object(
        mg.LineSegments(
            mg.PointsGeometry(np.asarray(segments, dtype=np.float32).T),
            mg.LineBasicMaterial(color=FLOOR_COLOR),
        )
    )


def look_at(vis: Any, target: Any, position: Any) -> None:
    """Point meshcat's (the browser's) camera from ``position`` at ``target`` (world, m).

    Meshcat's orbit controls always turn about the page's origin, so the drawing
    (everything under ``/meshcat``, and the grid) is shifted by ``-target`` in the
    page; the robot's world coordinates of every node are unchanged.
    """
    target = np.asarray(target, dtype=float)
    position = np.asarray(position, dtype=float)
    offset = position - target
    shift = pin.SE3(np.eye(3), -target).homogeneous
    vis.set_transform(shift)
    vis["/Cameras/default"].set_transform(np.eye(4))
    # the camera node is rotated to three.js's y-up convention: (x, y, z) -> (x, z, -y)
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [float(offset[0]), float(offset[2]), float(-offset[1])]
    )


def static_cell(page_html: str, height: int = 500) -> Any:
    """An IPython ``HTML`` output showing ``page_html`` in an ``iframe``'s ``srcdoc``.

    The page is escaped into the attribute, so the output holds it whole and needs
    no server (an ``src`` would point to one). ``IPython.display.IFrame`` has no
    ``srcdoc``, hence the ``HTML`` object.
    """
    from IPython.display import HTML

    height = int(height)
    if height <= 0:
        raise BadParameterError(f"height must be a positive number of pixels, got {height}")
    with warnings.catch_warnings():  # IPython suggests IFrame, which has no srcdoc
        warnings.simplefilter("ignore", UserWarning)
        return HTML(
            f'<iframe srcdoc="{html.escape(page_html, quote=True)}" '
            f'style="width: 100%; height: {height}px; border: none"></iframe>'
        )


def save_html(vis: Any, path: str | Path) -> Path:
    """Write the scene (and its animation) to a self-contained page at ``path``; returns it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(vis.static_html(), encoding="utf-8")
    return path
