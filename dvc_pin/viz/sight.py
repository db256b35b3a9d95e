"""The line of sight along a drawn path: where it is blocked, and by what.

:func:`sight_blocked` samples an occlusion-aware
:class:`~dvc_pin.visibility.VisibilityChecker`'s sight model at each frame of an
animation (a picture, not a certificate: the verdicts come from ``check``), and
:func:`mark_occluders` draws the obstacles that block it in red over the scene, under
``occluders/<name>``.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np

from dvc_pin.errors import BadParameterError
from dvc_pin.viz._meshcat import meshcat_modules
from dvc_pin.viz.scene import obstacle_shape
from dvc_pin.viz.style import OCCLUDER_COLOR, OCCLUDER_OPACITY, hex_color

__all__ = ["mark_occluders", "sight_blocked", "sight_profile"]


def sight_profile(
    checker: Any, waypoints: Any, target: Any, *, samples_per_segment: int = 100
) -> tuple[np.ndarray, np.ndarray, list[str | None]]:
    """The sight segment's clearance along joint-space straight segments through ``waypoints``.

    Args:
        checker: a ``VisibilityChecker`` built with ``occlusion=True``.
        waypoints: ``(M, nq)`` configurations, ``M >= 2``.
        target: the target point (world frame) [m].
        samples_per_segment: configurations per segment (both ends included).

    Returns:
        ``s`` (segment ``i`` spans ``[i, i + 1]``), the nearest occluder's distance at
        each [m] (``<= 0``: blocked), and its name where blocked (else None).
    """
    waypoints = np.atleast_2d(np.asarray(waypoints, dtype=float))
    if len(waypoints) < 2 or int(samples_per_segment) < 2:
        raise BadParameterError("sight_profile needs >= 2 waypoints and >= 2 samples per segment, got "
                                f"{len(waypoints)} and {samples_per_segment}")
    t = np.linspace(0.0, 1.0, int(samples_per_segment))
    s = np.concatenate([i + t for i in range(len(waypoints) - 1)])
    pairs = zip(waypoints[:-1], waypoints[1:], strict=True)
    qs = np.concatenate([a + t[:, None] * (b - a) for a, b in pairs])
    d, names = _clearances(checker, qs, target)
    return s, d, names


def sight_blocked(checker: Any, qs: np.ndarray, target: Any) -> tuple[np.ndarray, list[str | None]]:
    """Per configuration of ``qs``: whether the sight segment to ``target`` is blocked.

    The sight segment is the checker's (camera centre to the target, less the last
    ``sight_clearance``); it is blocked where some occluder's distance to it is
    ``<= 0``, and that occluder (the nearest) is named.

    Args:
        checker: a ``VisibilityChecker`` built with ``occlusion=True``.
        qs: ``(K, nq)`` configurations.
        target: the target point (world frame) [m].

    Returns:
        ``(K,)`` bools, and per configuration the blocking occluder's name or None.

    Raises:
        BadParameterError: the checker does not check the line of sight.
    """
    d, names = _clearances(checker, qs, target)
    return d <= 0.0, names


def _clearances(checker: Any, qs: np.ndarray, target: Any) -> tuple[np.ndarray, list[str | None]]:
    sight = getattr(checker, "sight", None)
    if sight is None:
        raise BadParameterError("the checker does not check the line of sight: build it with "
                                "scene=... and occlusion=True")
    P = np.asarray(target, dtype=float).reshape(3)
    data, geometry_data = checker._sight_data()
    occluders = list(range(sight.n_occluders))
    nearest, names = [], []
    for q in np.atleast_2d(np.asarray(qs, dtype=float)):
        d = np.asarray(sight.distances(sight.sample(q, data, geometry_data), P, 0.0, occluders))
        j = int(np.argmin(d))
        nearest.append(float(d[j]))
        names.append(sight.names[j] if d[j] <= 0.0 else None)
    return np.asarray(nearest), names


def mark_occluders(
    node: Any, obstacles: Iterable[Any], names: Iterable[str | None], *, floor_half_size: float,
    load_primitive: Any,
) -> list[str]:
    """Draw the obstacles named in ``names`` in translucent red under ``node``.

    Args:
        node: the meshcat node for the marks (``vis["occluders"]``); it is cleared first.
        obstacles: the scene's obstacles (drawn as :func:`~dvc_pin.viz.scene.draw_obstacles` does).
        names: occluder names (robot links and None are skipped: only obstacles are marked).
        floor_half_size: half the side of the square drawn for a halfspace [m].
        load_primitive: Pinocchio's shape for a coal primitive's ``GeometryObject``.

    Returns:
        The names of the obstacles marked.
    """
    _, mg = meshcat_modules()
    node.delete()
    wanted = {n for n in names if n is not None}
    marked = []
    for obstacle in obstacles:
        name = str(getattr(obstacle, "name", ""))
        if name not in wanted:
            continue
        shape, T_shape = obstacle_shape(obstacle, floor_half_size=floor_half_size,
                                        load_primitive=load_primitive)
        material = mg.MeshLambertMaterial(color=hex_color(OCCLUDER_COLOR), opacity=OCCLUDER_OPACITY,
                                          transparent=True)
        node[name].set_object(shape, material)
        node[name].set_transform(obstacle.placement.homogeneous @ T_shape)
        marked.append(name)
    return marked
