"""Paths in meshcat: joint-space segments sampled into frames of a meshcat animation.

:func:`interpolate` and :func:`segment_failed` are plain numpy (testable without
meshcat); :func:`path_animation` writes the frames, in which the robot's geometry,
the camera node (carrying the frustum) and the sight line move together.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from dvc_pin.errors import BadParameterError
from dvc_pin.kinematics import Robot
from dvc_pin.viz._meshcat import meshcat_modules
from dvc_pin.viz.geometry import pose_x_towards
from dvc_pin.viz.robot import RobotDrawing

__all__ = ["check_waypoints", "frames_per_segment", "interpolate", "path_animation", "segment_failed"]


def check_waypoints(robot: Robot, waypoints: Any) -> np.ndarray:
    """``waypoints`` as an ``(M >= 2, nq)`` array of configurations within the robot's limits.

    Raises:
        BadParameterError: not such an array.
        ConfigurationError: a waypoint is not a valid configuration of ``robot``.
    """
    waypoints = np.asarray(waypoints, dtype=float)
    if waypoints.ndim != 2 or waypoints.shape[1] != robot.nq or len(waypoints) < 2:
        raise BadParameterError(
            f"waypoints must be an (M >= 2, {robot.nq}) array, got shape {waypoints.shape}"
        )
    for i, q in enumerate(waypoints):
        robot.check_q(q, name=f"waypoint {i}")
    return waypoints


def frames_per_segment(fps: Any, seconds_per_segment: float) -> tuple[int, int]:
    """``(fps, frames per segment)``: ``fps`` as an int, and at least 2 frames a segment.

    Raises:
        BadParameterError: ``fps < 1`` or ``seconds_per_segment <= 0``.
    """
    fps = int(fps)
    if fps < 1 or not seconds_per_segment > 0:
        raise BadParameterError(
            f"fps must be >= 1 and seconds_per_segment > 0, got {fps}, {seconds_per_segment}"
        )
    return fps, max(2, int(round(fps * seconds_per_segment)))


def interpolate(waypoints: np.ndarray, samples_per_segment: int) -> tuple[np.ndarray, np.ndarray]:
    """Configurations along the joint-space segments, and each one's segment index.

    Each segment ``q_i → q_{i+1}`` gives ``samples_per_segment`` configurations
    ``q_i + s (q_{i+1} - q_i)`` at ``s = k / samples_per_segment``; the last waypoint
    closes the list (counted in the last segment).

    Returns:
        ``(qs, segment)``: ``((M - 1) samples_per_segment + 1, nq)`` configurations and
        the index of the segment of each.
    """
    qs, segment = [], []
    for i in range(len(waypoints) - 1):
        s = np.linspace(0.0, 1.0, samples_per_segment, endpoint=False)
        qs.append(waypoints[i] + s[:, None] * (waypoints[i + 1] - waypoints[i]))
        segment += [i] * samples_per_segment
    qs.append(waypoints[-1:])
    segment.append(len(waypoints) - 2)
    return np.vstack(qs), np.asarray(segment)


def segment_failed(visibility: Any, n_segments: int) -> np.ndarray:
    """Which segments failed the visibility check, from verdicts in any of their forms.

    Args:
        visibility: None (none failed), bools, objects with ``visible``
            (VisibilityResult), a PathVisibilityResult (``segments``) or a PlanResult
            (``edge_visibility``).
        n_segments: the number of segments of the path.

    Returns:
        ``(n_segments,)`` bools, True where the segment failed.

    Raises:
        BadParameterError: not one verdict per segment.
    """
    if visibility is None:
        return np.zeros(n_segments, dtype=bool)
    if hasattr(visibility, "edge_visibility"):  # a PlanResult
        visibility = visibility.edge_visibility
    if hasattr(visibility, "segments"):  # a PathVisibilityResult
        visibility = visibility.segments
    flags = []
    for item in visibility:
        ok = getattr(item, "visible", item)
        flags.append(not bool(ok))
    if len(flags) != n_segments:
        raise BadParameterError(
            f"visibility must give one verdict per segment ({n_segments}), got {len(flags)}"
        )
    return np.asarray(flags, dtype=bool)


def path_animation(
    vis: Any,
    drawing: RobotDrawing,
    qs: np.ndarray,
    segment: np.ndarray,
    failed: np.ndarray,
    *,
    camera_frame: str,
    target: np.ndarray | None,
    fps: int,
    blocked: np.ndarray | None = None,
) -> Any:
    """A meshcat ``Animation`` with one frame per configuration of ``qs``.

    Each frame places the shown geometry of the robot, the ``camera`` node at
    ``T_world_camera`` and, with a target, the sight line from the camera to it: green,
    or red on a segment that ``failed`` (with ``blocked``: on a frame where it is blocked).

    Args:
        vis: the ``meshcat.Visualizer``.
        drawing: the robot drawn in ``vis``.
        qs: ``(K, nq)`` configurations, one per frame.
        segment: ``(K,)`` the segment of each configuration.
        failed: per segment, whether it failed the visibility check.
        camera_frame: the frame carrying the camera.
        target: the target (world frame) [m], or None (no sight line).
        fps: frames per second.
        blocked: ``(K,)`` per frame, whether the line of sight is blocked there
            (:func:`dvc_pin.viz.sight.sight_blocked`): the sight line is red on those
            frames too, not only on a failed segment.
    """
    meshcat_modules()
    from meshcat.animation import Animation

    animation = Animation(default_framerate=fps)
    poses = drawing.poses_along(qs, camera_frame)
    for k, (nodes, T_world_camera) in enumerate(poses):
        with animation.at_frame(vis, k) as frame:
            for name, T in nodes:
                frame[name].set_transform(T)
            frame["camera"].set_transform(T_world_camera.homogeneous)
            if target is not None:
                T, length = pose_x_towards(T_world_camera.translation, target)
                frame["sight"].set_transform(T)
                bad = bool(blocked[k]) if blocked is not None else bool(failed[segment[k]])
                for name, on in (("ok", not bad), ("fail", bad)):
                    frame["sight"][name].set_property("scale", "vector3", [length, 1.0, 1.0])
                    frame["sight"][name].set_property("visible", "boolean", on)
    return animation
