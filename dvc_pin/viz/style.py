"""Colours of the drawn objects, and their conversion to three.js's integer colours.

Colours are (r, g, b) or (r, g, b, a) in [0, 1], chosen apart in hue so a picture (and
the browser test) tells the objects apart: the IRB6600 is ABB orange, the bin whatever
the scene says (blue in bin_picking), the frustum yellow, the target magenta.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = [
    "BACKGROUND_BOTTOM",
    "BACKGROUND_TOP",
    "COLLISION_COLOR",
    "FLOOR_COLOR",
    "FRUSTUM_COLOR",
    "FRUSTUM_OPACITY",
    "MESH_COLOR",
    "OBSTACLE_COLOR",
    "OCCLUDER_COLOR",
    "OCCLUDER_OPACITY",
    "PIN_DEFAULT_MESH_COLOR",
    "ROADMAP_COLOR",
    "ROADMAP_OPACITY",
    "ROADMAP_POINT_SIZE",
    "SIGHT_FAIL_COLOR",
    "SIGHT_OK_COLOR",
    "TARGET_COLOR",
    "hex_color",
]

FRUSTUM_COLOR = (1.0, 0.82, 0.0)  # yellow
FRUSTUM_OPACITY = 0.35
TARGET_COLOR = (0.85, 0.05, 0.85)  # magenta
SIGHT_OK_COLOR = (0.05, 0.75, 0.15)  # green
SIGHT_FAIL_COLOR = (0.95, 0.05, 0.05)  # red
OCCLUDER_COLOR = (0.95, 0.1, 0.1)  # an obstacle hiding the target, drawn over it
OCCLUDER_OPACITY = 0.6
ROADMAP_COLOR = (0.35, 0.25, 0.6)  # violet
ROADMAP_POINT_SIZE = 0.018  # [m], small beside the 4 cm target
ROADMAP_OPACITY = 0.5  # the bin and the target show through the points
COLLISION_COLOR = (1.0, 0.55, 0.1, 1.0)  # the robot's collision geometry, orange
MESH_COLOR = (0.68, 0.72, 0.78, 1.0)  # mesh links whose URDF gives no colour, steel grey
PIN_DEFAULT_MESH_COLOR = (0.9, 0.9, 0.9, 1.0)  # what Pinocchio gives a link without colour
OBSTACLE_COLOR = (0.6, 0.6, 0.6, 1.0)  # an obstacle that gives no colour
FLOOR_COLOR = 0x8A8D94  # the floor grid's lines
BACKGROUND_TOP = (0.97, 0.97, 0.98)
BACKGROUND_BOTTOM = (0.72, 0.73, 0.76)


def hex_color(rgb: Sequence[float] | np.ndarray[Any, Any]) -> int:
    """The integer ``0xRRGGBB`` of a colour's first three components (clipped to [0, 1])."""
    r, g, b = (int(round(255 * float(np.clip(c, 0.0, 1.0)))) for c in rgb[:3])
    return (r << 16) | (g << 8) | b
