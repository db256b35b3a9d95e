"""The :class:`Viewer`: one object to draw a robot, its scene, the camera's view and paths.

It keeps what is shown (the configuration, the target, the frustum's depth, the last
path) and hands the drawing to the modules beside it: :mod:`~dvc_pin.viz.robot`,
:mod:`~dvc_pin.viz.scene` (obstacles, frustum, target, sight line),
:mod:`~dvc_pin.viz.roadmap`, :mod:`~dvc_pin.viz.animation` and
:mod:`~dvc_pin.viz.page`; the numbers come from :mod:`~dvc_pin.viz.geometry`.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from dvc_pin.errors import BadParameterError
from dvc_pin.kinematics import Robot
from dvc_pin.viz import animation, page
from dvc_pin.viz import scene as world
from dvc_pin.viz._meshcat import meshcat_modules
from dvc_pin.viz.geometry import frustum_corners, frustum_depth, viewpoint
from dvc_pin.viz.roadmap import draw_path_trace, draw_roadmap
from dvc_pin.viz.robot import GEOMETRIES, RobotDrawing
from dvc_pin.viz.sight import mark_occluders, sight_blocked
from dvc_pin.viz.style import ROADMAP_OPACITY, ROADMAP_POINT_SIZE

__all__ = ["GROUPS", "Viewer"]

GROUPS = ("robot", "scene", "camera", "target", "sight", "occluders", "roadmap", "path", "floor")


class Viewer:
    """A meshcat view of a robot with its scene, camera frustum, target, roadmap and paths.

    Args:
        robot: the :class:`~dvc_pin.kinematics.Robot` to draw (for a scene, ``scene.robot``).
        scene: a :class:`~dvc_pin.scene.Scene` (or any object with ``obstacles``, and
            optionally ``camera_frame``, ``tool_frame``), drawn when given.
        camera: the camera model (``corner_directions()``) for :meth:`show_frustum`.
        geometry: ``"visual"`` or ``"collision"``: which of the robot's geometries to draw.
        zmq_url: the zmq address of a running ``meshcat-server``; None starts a new one
            (a subprocess, stopped by :meth:`close` or at exit).
        open: open the page in the system's web browser.
        camera_frame: the frame the camera is attached to (default: the scene's
            ``camera_frame``, else ``"tool0"`` if the robot has it, else its last frame).
        tool_frame: the frame whose positions :meth:`show_roadmap` draws (default: the
            scene's ``tool_frame``, else the camera frame).

    Example:
        >>> viewer = Viewer(scene.robot, scene, PinholeCamera.paper())  # doctest: +SKIP
        >>> viewer.show(q); viewer.show_target(p); viewer.show_frustum()  # doctest: +SKIP
        >>> viewer.save_html("cell.html")  # doctest: +SKIP
    """

    def __init__(
        self,
        robot: Robot,
        scene: Any = None,
        camera: Any = None,
        *,
        geometry: str = "visual",
        zmq_url: str | None = None,
        open: bool = False,  # noqa: A002 - the contract's name
        camera_frame: str | None = None,
        tool_frame: str | None = None,
    ):
        _check_arguments(robot, geometry, camera)
        meshcat, _ = meshcat_modules()
        self.robot, self.scene, self.camera, self.geometry = robot, scene, camera, geometry
        self.camera_frame, self.tool_frame = _frames(robot, scene, camera_frame, tool_frame)

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # meshcat's get_image notice
            self._vis = meshcat.Visualizer(zmq_url=zmq_url)
        self._robot = RobotDrawing(self._vis, robot, geometry)
        page.set_background(self._vis)
        reach = float(np.linalg.norm(self._robot.frame_origins(self._robot.neutral()), axis=1).max())
        self._floor_half_size = max(2.0, 2.5 * reach)  # [m]
        page.draw_floor(self._vis, self._floor_half_size)

        self.q = self._robot.neutral()
        self.target: np.ndarray | None = None
        self._frustum_depth: float | None = None
        self._sight_failed = False
        self._path_configurations = np.empty((0, robot.nq))
        if scene is not None:
            self.show_obstacles(getattr(scene, "obstacles", ()))
            start = getattr(scene, "configurations", {}).get("start")
            if start is not None:
                self.q = robot.check_q(start, name="scene start")
        self.show(self.q)
        self.frame_all()
        if open:
            self._vis.open()

    # ----------------------------------------------------------------- basics
    @property
    def url(self) -> str:
        """The address of the live page (open it in a browser)."""
        return str(self._vis.url())

    @property
    def visualizer(self) -> Any:
        """The underlying ``meshcat.Visualizer`` (to draw more things)."""
        return self._vis

    def close(self) -> None:
        """Stop the meshcat server this viewer started (nothing if it used ``zmq_url``)."""
        proc = getattr(self._vis.window, "server_proc", None)
        if proc is not None and proc.poll() is None:
            proc.kill()
            proc.wait()

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Viewer({self.robot.name!r}, geometry={self.geometry!r}, url={self.url!r})"

    def _camera_pose(self, q: np.ndarray) -> pin.SE3:
        return self._robot.frame_pose(q, self.camera_frame)

    # --------------------------------------------------------- what is drawn
    def show(self, q: Any) -> None:
        """Put the robot at ``q``; the frustum and the sight line follow the camera."""
        q = self.robot.check_q(q)
        self.q = q
        self._robot.display(q)
        T_world_camera = self._camera_pose(q)
        self._vis["camera"].set_transform(T_world_camera.homogeneous)
        if self.target is not None:
            world.place_sight(self._vis["sight"], T_world_camera.translation, self.target,
                              failed=self._sight_failed)

    def show_obstacles(self, obstacles: Iterable[Any]) -> None:
        """Draw obstacles: objects with ``name``, ``kind``, ``size``, ``placement``, ``color``.

        The coal ``geometry`` is drawn when the object has one (the shape the collision
        checker uses); otherwise the shape is built from ``kind`` and ``size``. A
        halfspace is drawn as a square of its boundary plane as wide as the floor grid,
        unlit (its colour as given).
        """
        world.draw_obstacles(self._vis["scene"], obstacles, floor_half_size=self._floor_half_size,
                             load_primitive=self._robot.load_primitive)

    def show_frustum(self, depth: float | None = None) -> float:
        """Draw the camera frustum to ``depth`` metres along the optical axis.

        Args:
            depth: [m]; None draws to just past the target (5 % beyond its depth in
                front of the camera, at most the camera's ``far``) when a target is
                shown and in front, else to ``far``, else 1 m.

        Returns:
            The depth drawn [m].
        """
        if self.camera is None:
            raise BadParameterError("this Viewer has no camera: pass camera= to Viewer(...)")
        if depth is None:
            z = None if self.target is None else float(self._camera_pose(self.q).actInv(self.target)[2])
            depth = frustum_depth(z, getattr(self.camera, "far", None))
        world.draw_frustum(self._vis["camera"]["frustum"], frustum_corners(self.camera, depth))
        self._frustum_depth = float(depth)
        return float(depth)

    def show_target(self, p: Any, *, radius: float = 0.04) -> None:
        """Draw the target (a sphere at ``p``, world frame [m]) and the sight line to it."""
        self.target = world.draw_target(self._vis, p, radius)
        self.show_sight_line(failed=self._sight_failed)
        self.frame_all()

    def show_sight_line(self, *, failed: bool = False) -> None:
        """Colour the sight line: green, or red when ``failed`` (the target left the view)."""
        self._sight_failed = bool(failed)
        if self.target is not None:
            world.place_sight(self._vis["sight"], self._camera_pose(self.q).translation, self.target,
                              failed=self._sight_failed)

    def tool_positions(self, configurations: np.ndarray) -> np.ndarray:
        """``(N, 3)`` positions of the tool frame at each configuration (world frame, m)."""
        configurations = np.atleast_2d(np.asarray(configurations, dtype=float))
        if configurations.shape[1] != self.robot.nq:
            raise BadParameterError(
                f"configurations must be (N, {self.robot.nq}), got {configurations.shape}"
            )
        return self._robot.frame_positions(configurations, self.tool_frame)

    def show_roadmap(
        self,
        roadmap: Any,
        *,
        visible: bool = False,
        edges: bool = False,
        max_edges: int = 20000,
        point_size: float = ROADMAP_POINT_SIZE,
        opacity: float = ROADMAP_OPACITY,
    ) -> int:
        """Draw a roadmap: its vertices' tool positions, and optionally its edges.

        Hidden by default (a thousand points hide the bin and the target): shown with
        ``visible=True``, ``set_visible("roadmap")`` or meshcat's controls.

        Args:
            roadmap: a :class:`~dvc_pin.planning.Roadmap` (``vertices`` (N, nq), and
                ``graph`` with vertex-index nodes, for edges), or an ``(N, nq)`` array.
            visible: show it now (True) or leave it hidden (False).
            edges: also draw each edge as a straight segment between its end points'
                tool positions (the tool's real path along an edge is curved).
            max_edges: draw at most this many edges (the first ones of the graph).
            point_size: size of the points [m].
            opacity: of the points and the edges, in (0, 1].

        Returns:
            The number of edges drawn.
        """
        positions = self.tool_positions(np.asarray(getattr(roadmap, "vertices", roadmap), dtype=float))
        return draw_roadmap(self._vis["roadmap"], positions, getattr(roadmap, "graph", None),
                            edges=edges, max_edges=max_edges, point_size=point_size,
                            opacity=opacity, visible=visible)

    def set_visible(self, group: str, visible: bool = True) -> None:
        """Show or hide a group of drawn things.

        Args:
            group: ``"robot"``, ``"scene"``, ``"camera"`` (the frustum), ``"target"``,
                ``"sight"``, ``"roadmap"``, ``"path"`` or ``"floor"``.
            visible: show (True) or hide (False).
        """
        if group not in GROUPS:
            raise BadParameterError(f"group must be one of {GROUPS}, got {group!r}")
        self._vis[group].set_property("visible", bool(visible))

    # ------------------------------------------------------------------ paths
    def show_path_trace(self, waypoints: Any, *, samples_per_segment: int = 20) -> None:
        """Draw the tool's path through ``waypoints`` (joint-space straight segments)."""
        waypoints = animation.check_waypoints(self.robot, waypoints)
        qs = animation.interpolate(waypoints, samples_per_segment)[0]
        draw_path_trace(self._vis["path"], self.tool_positions(qs))

    def animate_path(
        self,
        waypoints: Any,
        target: Any = None,
        visibility: Any = None,
        fps: int = 30,
        *,
        seconds_per_segment: float = 2.0,
        play: bool = True,
        repetitions: int = 1,
        sight: Any = None,
    ) -> int:
        """Animate the robot along joint-space straight segments through ``waypoints``.

        The camera frame carries the frustum, and the sight line follows it to the
        target; on a segment whose visibility verdict is False it is red. The animation
        is played with meshcat's controls ("Open Controls" → Animations: play, pause,
        reset, time) and is kept by :meth:`save_html`.

        Args:
            waypoints: ``(M, nq)`` configurations; the robot moves linearly in joint
                space between consecutive ones (the motions the checks certify).
            target: the target to show (world frame, m); None keeps the current one.
            visibility: one verdict per segment: bools, objects with ``visible``
                (VisibilityResult), a PathVisibilityResult (``segments``) or a
                PlanResult (``edge_visibility``); None draws every segment green.
            fps: frames per second of the clip.
            seconds_per_segment: how long each segment lasts [s].
            play: start playing at once.
            repetitions: how many times the clip plays.
            sight: an occlusion-aware ``VisibilityChecker``: the sight line is red on
                the frames where it is blocked, and the obstacles blocking it are marked
                red (:mod:`~dvc_pin.viz.sight`, ``occluders/<name>``).

        Returns:
            The number of frames.
        """
        waypoints = animation.check_waypoints(self.robot, waypoints)
        fps, per_segment = animation.frames_per_segment(fps, seconds_per_segment)
        if target is not None:
            self.show_target(target)
        failed = animation.segment_failed(visibility, len(waypoints) - 1)
        qs, segment = animation.interpolate(waypoints, per_segment)
        blocked = None
        if sight is not None and self.target is not None:
            blocked, names = sight_blocked(sight, qs, self.target)
            mark_occluders(self._vis["occluders"], getattr(self.scene, "obstacles", ()), names,
                           floor_half_size=self._floor_half_size, load_primitive=self._robot.load_primitive)
        clip = animation.path_animation(self._vis, self._robot, qs, segment, failed, blocked=blocked,
                                        camera_frame=self.camera_frame, target=self.target, fps=fps)
        # the still scene is the first frame (what a page shows before play)
        self._sight_failed = bool(failed[0] if blocked is None else blocked[0])
        self._path_configurations = qs[:: max(1, len(qs) // 40)]
        self.show(waypoints[0])
        self._vis.set_animation(clip, play=play, repetitions=int(repetitions))
        return len(qs)

    # ------------------------------------------------------------- the view
    def look_at(self, target: Any, position: Any) -> None:
        """Point meshcat's (the browser's) camera from ``position`` at ``target`` (world, m).

        Meshcat's orbit controls always turn about the page's origin, so the drawing
        (everything under ``/meshcat``, and the grid) is shifted by ``-target`` in the
        page; the robot's world coordinates of every node are unchanged.
        """
        page.look_at(self._vis, target, position)

    def frame_all(self, *, direction: Any = (0.55, -1.0, 0.5), margin: float = 1.1) -> None:
        """Point the browser's camera so the robot, obstacles, target and frustum fit.

        The robot is taken at its current configuration and along the last animated path.

        Args:
            direction: from the centre of the drawn things towards the viewpoint (world).
            margin: > 1 leaves a border around them.
        """
        points = [self._robot.frame_origins(q) for q in (self.q, *self._path_configurations)]
        if self.target is not None:
            points.append(self.target[None])
        if self._frustum_depth is not None and self.camera is not None:
            T = self._camera_pose(self.q)
            corners = frustum_corners(self.camera, self._frustum_depth)
            points.append((T.rotation @ corners.T).T + T.translation)
        points += world.obstacle_points(getattr(self.scene, "obstacles", ()) or ())
        centre, position = viewpoint(np.vstack(points), np.asarray(direction, dtype=float), margin)
        self.look_at(centre, position)

    # ----------------------------------------------------------- publishing
    def jupyter_cell(self, height: int = 500) -> Any:
        """The live view in a Jupyter cell: an iframe to the server (empty once it stops)."""
        return self._vis.jupyter_cell(height=height)

    def static_html(self) -> str:
        """The scene as it is now (and its animation): a page with meshcat's JavaScript inlined."""
        return str(self._vis.static_html())

    def static_cell(self, height: int = 500) -> Any:
        """The scene as it is now in a Jupyter cell: an iframe whose ``srcdoc`` is :meth:`static_html`.

        The output holds the whole page (about 1 MB plus the geometry), so a saved or
        exported notebook still shows the 3D view, with no server. Each call is a
        snapshot of the scene at that moment.
        """
        return page.static_cell(self.static_html(), height)

    def save_html(self, path: str | Path) -> Path:
        """Write :meth:`static_html` to ``path`` (it opens offline, from disk); returns the path."""
        return page.save_html(self._vis, path)


def _check_arguments(robot: Any, geometry: str, camera: Any) -> None:
    """Raise :class:`BadParameterError` for a robot, geometry or camera the viewer cannot draw."""
    if not isinstance(robot, Robot):
        raise BadParameterError(f"robot must be a dvc_pin Robot, not {type(robot).__name__}")
    if geometry not in GEOMETRIES:
        raise BadParameterError(f"geometry must be one of {GEOMETRIES}, got {geometry!r}")
    if camera is not None and not callable(getattr(camera, "corner_directions", None)):
        raise BadParameterError(
            "camera must have corner_directions() (e.g. a dvc_pin PinholeCamera), "
            f"got {type(camera).__name__}"
        )


def _frames(robot: Robot, scene: Any, camera_frame: str | None, tool_frame: str | None) -> tuple[str, str]:
    """The camera and tool frames: as given, else the scene's, else ``tool0`` or the last frame.

    Raises:
        UnknownFrameError: the robot has no such frame.
    """
    if camera_frame is None:
        camera_frame = getattr(scene, "camera_frame", None)
    if camera_frame is None:
        camera_frame = "tool0" if "tool0" in robot.frame_names else robot.frame_names[-1]
    robot.frame_id(camera_frame)
    if tool_frame is None:
        tool_frame = getattr(scene, "tool_frame", None) or camera_frame
    robot.frame_id(tool_frame)
    return camera_frame, tool_frame
