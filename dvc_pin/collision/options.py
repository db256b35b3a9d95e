"""The collision checker's arguments, checked before any geometry is built.

Every option of :class:`~dvc_pin.collision.CollisionChecker` and the waypoints of
``check_path`` are checked here and returned in their canonical types, or refused with
a :class:`~dvc_pin.errors.DvcPinError` subclass saying what is allowed: a string
``padding``, an integer beyond float range, ``self_collision="no"`` (a truthy string),
a ragged waypoint list never reach numpy or coal.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from dvc_pin._checks import as_array, as_bool, as_count, as_number, shown
from dvc_pin.collision.bounds import PROVIDERS
from dvc_pin.errors import BadParameterError

__all__ = ["BOUNDS", "check_options", "check_waypoints"]

BOUNDS = tuple(PROVIDERS)  # the bound options: "tight", "exact", "independent"


def check_options(
    robot: Any,
    scene: Any,
    *,
    bound: Any,
    padding: Any,
    tolerance: Any,
    max_evaluations: Any,
    try_tight: Any,
    srdf: Any,
    flags: dict[str, Any],
) -> tuple[float, float, int, float]:
    """Check the checker's inputs; return ``(padding, tolerance, max_evaluations, try_tight)``.

    Args:
        robot: must be a :class:`~dvc_pin.kinematics.Robot`.
        scene: None, a :class:`~dvc_pin.scene.Scene`, or an object with ``obstacles``.
        bound: one of :data:`BOUNDS`.
        padding: [m] >= 0.
        tolerance: [m] > 0.
        max_evaluations: an integer >= 1.
        try_tight: a number in [0, 1].
        srdf: None, False, or a path.
        flags: options that must be ``True`` or ``False``, by name.

    Raises:
        BadParameterError: naming the option and what it may be.
    """
    from dvc_pin.kinematics.robot import Robot
    from dvc_pin.scene.model import Scene

    if not isinstance(robot, Robot):
        raise BadParameterError(
            f"robot must be a dvc_pin Robot (load_robot or scene.robot), not {type(robot).__name__}"
        )
    if scene is not None and not isinstance(scene, Scene):
        obstacles = getattr(scene, "obstacles", None)
        if isinstance(obstacles, (str, bytes)) or not hasattr(obstacles, "__iter__"):
            raise BadParameterError(
                "scene must be a dvc_pin Scene (load_scene), an object with obstacles, or None; "
                f"not {type(scene).__name__}"
            )
    if not isinstance(bound, str) or bound not in BOUNDS:
        raise BadParameterError(f"bound must be one of {BOUNDS}, got {shown(bound)}")
    for name, value in flags.items():
        as_bool(value, name)
    if not (srdf is None or srdf is False or isinstance(srdf, (str, os.PathLike))):
        raise BadParameterError(f"srdf must be None, False or the path of an SRDF file, got {shown(srdf)}")
    padding_ = as_number(padding, "padding", nonnegative=True, unit="m")
    tolerance_ = as_number(tolerance, "tolerance", positive=True, unit="m")
    evaluations = as_count(max_evaluations, "max_evaluations", minimum=1)
    tight = as_number(try_tight, "try_tight", nonnegative=True)
    if tight > 1:
        raise BadParameterError(f"try_tight must be a number in [0, 1], got {shown(try_tight)}")
    return padding_, tolerance_, evaluations, tight


def check_waypoints(waypoints: Any, nq: int) -> np.ndarray:
    """``waypoints`` as an ``(M, nq)`` finite array with ``M >= 2``.

    Raises:
        BadParameterError: ragged, not numbers, not finite, or of the wrong shape (each
            waypoint is then checked as a configuration, ``ConfigurationError``).
    """
    wp = as_array(waypoints, "waypoints", shape=(None, nq), what="configurations")
    if wp.shape[0] < 2:
        raise BadParameterError(f"waypoints must have shape (M, {nq}) with M >= 2, got {wp.shape}")
    return wp
