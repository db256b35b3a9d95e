"""Meshcat views of a robot, its scene, the camera frustum, a target and planned paths.

:class:`Viewer` draws, in a meshcat window (a web page served on localhost, or a
Jupyter cell):

- the robot at a configuration, with Pinocchio's ``MeshcatVisualizer`` (its visual
  or its collision geometry);
- the scene's obstacles (any object with ``name``, ``kind``, ``size``, ``placement``,
  ``color``, and optionally ``geometry``, the coal shape the collision checker uses —
  when present it is drawn, so the picture shows what is checked);
- the camera frustum as a translucent pyramid with its edges, to a chosen depth along
  the optical axis, moving with the camera frame;
- the target as a sphere and the line of sight from the camera to it;
- a roadmap (the tool positions of its vertices, optionally its edges);
- a path, animated with meshcat's animation controls (play, pause, a time scrubber):
  the robot, the frustum and the sight line move together and the sight line turns
  red on a segment that failed the visibility check.

``viewer.save_html(path)`` writes a self-contained page (meshcat's JavaScript is
inlined) that opens offline; ``viewer.jupyter_cell()`` shows the live view in a notebook.

Nothing in the planning and checking modules imports this one: a viewer reads results,
it is not needed to produce them.

Meshcat's scene is in the robot's world frame (metres); the tree of nodes this module
writes is ``robot/...`` (Pinocchio's), ``scene/<obstacle>``, ``camera/frustum``,
``target``, ``sight/{ok,fail}``, ``roadmap/{vertices,edges}``.
"""

from __future__ import annotations

import html
import warnings
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from dvc_pin.errors import BadParameterError, BadTargetError, MissingPackageError
from dvc_pin.kinematics import Robot

__all__ = ["Viewer", "frustum_corners", "present"]

# Colours (r, g, b) in [0, 1]; chosen apart in hue so a picture (and the browser test)
# tells the objects apart: the IRB6600 is ABB orange, the bin whatever the scene says
# (blue in bin_picking), the frustum yellow, the target magenta.
FRUSTUM_COLOR = (1.0, 0.82, 0.0)  # yellow
FRUSTUM_OPACITY = 0.35
TARGET_COLOR = (0.85, 0.05, 0.85)  # magenta
SIGHT_OK_COLOR = (0.05, 0.75, 0.15)  # green
SIGHT_FAIL_COLOR = (0.95, 0.05, 0.05)  # red
ROADMAP_COLOR = (0.35, 0.25, 0.6)  # violet
COLLISION_COLOR = (1.0, 0.55, 0.1, 1.0)  # the robot's collision geometry, orange
MESH_COLOR = (0.68, 0.72, 0.78, 1.0)  # mesh links whose URDF gives no colour, steel grey
_PIN_DEFAULT_MESH_COLOR = (0.9, 0.9, 0.9, 1.0)  # what Pinocchio gives a link without colour
BACKGROUND_TOP = (0.97, 0.97, 0.98)
BACKGROUND_BOTTOM = (0.72, 0.73, 0.76)

_GEOMETRIES = ("visual", "collision")


def _hex(rgb: Sequence[float]) -> int:
    r, g, b = (int(round(255 * float(np.clip(c, 0.0, 1.0)))) for c in rgb[:3])
    return (r << 16) | (g << 8) | b


def _meshcat():
    try:
        with warnings.catch_warnings():  # meshcat's server module imports a deprecated zmq API
            warnings.simplefilter("ignore", DeprecationWarning)
            import meshcat
            import meshcat.geometry as mg
    except ImportError:  # pragma: no cover - a declared dependency
        raise MissingPackageError("meshcat", "to show the robot in a browser") from None
    return meshcat, mg


def _z_cylinder(length: float, radius: float):
    """A meshcat cylinder along z (meshcat's own is along y, as in three.js)."""
    _, mg = _meshcat()
    to_z = np.array([[1.0, 0, 0, 0], [0, 0, -1.0, 0], [0, 1.0, 0, 0], [0, 0, 0, 1.0]])
    cls = type("ZCylinder", (mg.Cylinder,), {"intrinsic_transform": lambda self: to_z})
    return cls(length, radius)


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


def _outward(vertices: np.ndarray, faces: list) -> np.ndarray:
    """The triangles of a convex polyhedron, each wound so its normal points outwards."""
    centre = vertices.mean(axis=0)
    out = []
    for a, b, c in faces:
        normal = np.cross(vertices[b] - vertices[a], vertices[c] - vertices[a])
        out.append([a, b, c] if normal @ (vertices[a] - centre) > 0 else [a, c, b])
    return np.asarray(out)


def _pose_x_towards(origin: np.ndarray, point: np.ndarray) -> tuple[np.ndarray, float]:
    """A homogeneous transform at ``origin`` whose x axis points to ``point``, and the distance."""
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
        if not isinstance(robot, Robot):
            raise BadParameterError(f"robot must be a dvc_pin Robot, not {type(robot).__name__}")
        if geometry not in _GEOMETRIES:
            raise BadParameterError(f"geometry must be one of {_GEOMETRIES}, got {geometry!r}")
        if camera is not None and not callable(getattr(camera, "corner_directions", None)):
            raise BadParameterError(
                "camera must have corner_directions() (e.g. a dvc_pin PinholeCamera), "
                f"got {type(camera).__name__}"
            )
        meshcat, _ = _meshcat()
        from pinocchio.visualize import MeshcatVisualizer

        self.robot = robot
        self.scene = scene
        self.camera = camera
        self.geometry = geometry
        if camera_frame is None:
            camera_frame = getattr(scene, "camera_frame", None)
        if camera_frame is None:
            camera_frame = "tool0" if "tool0" in robot.frame_names else robot.frame_names[-1]
        robot.frame_id(camera_frame)  # raises UnknownFrameError
        self.camera_frame = camera_frame
        if tool_frame is None:
            tool_frame = getattr(scene, "tool_frame", None) or camera_frame
        robot.frame_id(tool_frame)
        self.tool_frame = tool_frame

        self._model = robot.model
        self._data = robot.model.createData()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # meshcat's get_image notice
            self._vis = meshcat.Visualizer(zmq_url=zmq_url)
        self._viz = MeshcatVisualizer(robot.model, robot.collision_model, robot.visual_model)
        self._viz.initViewer(viewer=self._vis, open=False)
        self._viz.loadViewerModel(
            rootNodeName="robot",
            collision_color=list(COLLISION_COLOR) if geometry == "collision" else None,
        )
        self._replace_mesh_files()
        self._viz.displayCollisions(geometry == "collision")
        self._viz.displayVisuals(geometry == "visual")
        self._background()
        reach = float(np.linalg.norm(self._robot_points(self._neutral()), axis=1).max())
        self._floor_half = max(2.0, 2.5 * reach)
        self._floor_grid(self._floor_half)

        self.q = self._neutral()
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
        return self._vis.url()

    @property
    def visualizer(self):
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

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Viewer({self.robot.name!r}, geometry={self.geometry!r}, url={self.url!r})"

    def _background(self) -> None:
        self._vis["/Background"].set_property("top_color", list(BACKGROUND_TOP))
        self._vis["/Background"].set_property("bottom_color", list(BACKGROUND_BOTTOM))
        self._vis["/Axes"].set_property("visible", False)
        self._vis["/Grid"].set_property("visible", False)

    def _floor_grid(self, half_size: float, spacing: float = 0.5) -> None:
        """Grid lines on the world's z = 0 plane, ``half_size`` metres about the origin."""
        _, mg = _meshcat()
        n = int(np.ceil(half_size / spacing))
        ticks = spacing * np.arange(-n, n + 1)
        # each line cut into cell-long pieces: a segment reaching behind the browser's
        # camera is dropped whole by some WebGL implementations (SwiftShader)
        segments = []
        for t in ticks:
            for a, b in zip(ticks[:-1], ticks[1:], strict=True):
                segments += [[t, a, 0.0], [t, b, 0.0], [a, t, 0.0], [b, t, 0.0]]
        self._vis["floor"].set_object(
            mg.LineSegments(
                mg.PointsGeometry(np.asarray(segments, dtype=np.float32).T),
                mg.LineBasicMaterial(color=0x8A8D94),
            )
        )

    def _replace_mesh_files(self) -> None:
        """Draw mesh-file geometry from the triangles coal loaded, in one colour per link.

        Meshcat's Collada (.dae) loader drops the parts of multi-material files (the
        UR arms' joint housings, for one) and ignores a colour given for them; the
        triangles coal read from the same file (through assimp, node transforms
        applied) are what the collision check uses, and they draw whole. Geometry with
        a mesh scale other than 1 keeps Pinocchio's loader (coal's triangles are
        scaled already, the node transform would scale them twice).
        """
        import coal
        from pinocchio.visualize.meshcat_visualizer import loadMesh

        _, mg = _meshcat()
        models = (
            (self._viz.visual_model, pin.GeometryType.VISUAL, None),
            (self._viz.collision_model, pin.GeometryType.COLLISION, COLLISION_COLOR),
        )
        for gmodel, gtype, override in models:
            for gobj in gmodel.geometryObjects:
                if not isinstance(gobj.geometry, coal.BVHModelBase):
                    continue
                if not np.allclose(gobj.meshScale, 1.0):
                    continue
                color = np.asarray(override if override is not None else gobj.meshColor)
                if override is None and np.allclose(color, _PIN_DEFAULT_MESH_COLOR):
                    color = np.asarray(MESH_COLOR)
                material = mg.MeshLambertMaterial(
                    color=_hex(color), opacity=float(color[3]), transparent=float(color[3]) < 1.0
                )
                node = self._vis[self._viz.getViewerNodeName(gobj, gtype)]
                node.set_object(loadMesh(gobj.geometry), material)

    def _neutral(self) -> np.ndarray:
        return np.clip(np.zeros(self.robot.nq), self.robot.lower, self.robot.upper)

    def _camera_pose(self, q: np.ndarray) -> pin.SE3:
        pin.framesForwardKinematics(self._model, self._data, q)
        return pin.SE3(self._data.oMf[self._model.getFrameId(self.camera_frame)])

    # ------------------------------------------------------------- the robot
    def show(self, q: Any) -> None:
        """Put the robot at ``q``; the frustum and the sight line follow the camera."""
        q = self.robot.check_q(q)
        self.q = q
        self._viz.display(q)
        T_world_camera = self._camera_pose(q)
        self._vis["camera"].set_transform(T_world_camera.homogeneous)
        if self.target is not None:
            self._update_sight(T_world_camera.translation, failed=self._sight_failed)

    # ---------------------------------------------------------- the obstacles
    def show_obstacles(self, obstacles: Iterable[Any]) -> None:
        """Draw obstacles: objects with ``name``, ``kind``, ``size``, ``placement``, ``color``.

        The coal ``geometry`` is drawn when the object has one (the shape the collision
        checker uses); otherwise the shape is built from ``kind`` and ``size``. A
        halfspace is drawn as a square of its boundary plane as wide as the floor grid,
        unlit (its colour as given).
        """
        _, mg = _meshcat()
        for obstacle in obstacles:
            name = str(getattr(obstacle, "name", "obstacle"))
            color = tuple(getattr(obstacle, "color", None) or (0.6, 0.6, 0.6, 1.0))
            if len(color) == 3:
                color = (*color, 1.0)
            placement = getattr(obstacle, "placement", None)
            if placement is None:
                placement = pin.SE3.Identity()
            T = placement.homogeneous if isinstance(placement, pin.SE3) else np.asarray(placement)
            shape, T_shape = self._obstacle_shape(obstacle)
            flat = str(getattr(obstacle, "kind", "")) == "halfspace"
            material = (mg.MeshBasicMaterial if flat else mg.MeshLambertMaterial)(
                color=_hex(color), opacity=float(color[3]), transparent=float(color[3]) < 1.0
            )
            node = self._vis["scene"][name]
            node.set_object(shape, material)
            node.set_transform(T @ T_shape)

    def _obstacle_shape(self, obstacle: Any):
        """A meshcat geometry and its transform in the obstacle's frame."""
        _, mg = _meshcat()
        import coal

        geom = getattr(obstacle, "geometry", None)
        kind = str(getattr(obstacle, "kind", "")).lower()
        size = dict(getattr(obstacle, "size", None) or {})
        eye = np.eye(4)
        if isinstance(geom, coal.Halfspace) or kind == "halfspace":
            if isinstance(geom, coal.Halfspace):
                normal, offset = np.asarray(geom.n, float), float(geom.d)
            else:
                normal = np.asarray(size.get("normal", (0.0, 0.0, 1.0)), float)
                offset = float(size.get("offset", 0.0))
            length = float(np.linalg.norm(normal))
            if not length > 0:
                raise BadParameterError(f"halfspace {getattr(obstacle, 'name', '?')!r}: zero normal")
            normal, offset = normal / length, offset / length  # the plane normal·x = offset
            T, _ = _pose_x_towards(np.zeros(3), normal)
            T = T[:, [1, 2, 0, 3]]  # the plane's z along the normal
            # just below the boundary, so the robot's base and the grid stay visible
            T[:3, 3] = (offset - 0.003) * normal
            side = 2.0 * self._floor_half
            return mg.Box([side, side, 0.002]), T
        if isinstance(geom, coal.ShapeBase) and not isinstance(geom, coal.ConvexBase):
            gobj = pin.GeometryObject("obstacle", 0, pin.SE3.Identity(), geom)
            shape = self._viz.loadPrimitive(gobj)
            if shape is not None:
                return shape, eye
        if geom is not None and isinstance(geom, (coal.ConvexBase, coal.BVHModelBase)):
            from pinocchio.visualize.meshcat_visualizer import loadMesh

            return loadMesh(geom), eye
        return self._shape_from_size(kind, size, obstacle), eye

    @staticmethod
    def _shape_from_size(kind: str, size: dict, obstacle: Any):
        _, mg = _meshcat()

        def get(*names):
            for n in names:
                if n in size:
                    return size[n]
            raise BadParameterError(
                f"obstacle {getattr(obstacle, 'name', '?')!r} ({kind}) has size {size}; "
                f"expected one of the keys {names}"
            )

        if kind == "box":
            if all(k in size for k in ("x", "y", "z")):
                return mg.Box([float(size[k]) for k in ("x", "y", "z")])
            return mg.Box([float(v) for v in get("size", "lengths", "extents")])
        if kind == "sphere":
            return mg.Sphere(float(get("radius")))
        if kind in ("cylinder", "capsule"):
            radius = float(get("radius"))
            length = float(get("length", "height"))
            if kind == "capsule":
                from pinocchio.visualize.meshcat_visualizer import createCapsule

                return createCapsule(length, radius)
            return _z_cylinder(length, radius)
        raise BadParameterError(
            f"obstacle {getattr(obstacle, 'name', '?')!r}: cannot draw kind {kind!r} without "
            "a coal geometry; kinds drawn from size are box, sphere, cylinder, capsule, halfspace"
        )

    # ------------------------------------------------------ camera and target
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
        _, mg = _meshcat()
        if depth is None:
            depth = self._default_depth()
        corners = frustum_corners(self.camera, depth)
        vertices = np.vstack([np.zeros(3), corners])
        faces = _outward(
            vertices, [[0, 1 + i, 1 + (i + 1) % 4] for i in range(4)] + [[1, 2, 3], [1, 3, 4]]
        )
        node = self._vis["camera"]["frustum"]
        # only the far side of the pyramid is tinted (three.js BackSide = 1): what is
        # inside the frustum keeps its own colour, what is behind it turns yellow
        node["faces"].set_object(
            mg.TriangularMeshGeometry(vertices, faces),
            mg.MeshBasicMaterial(
                color=_hex(FRUSTUM_COLOR), opacity=FRUSTUM_OPACITY, transparent=True,
                depthWrite=False, side=1,
            ),
        )
        segments = []
        for i in range(4):
            segments += [vertices[0], corners[i], corners[i], corners[(i + 1) % 4]]
        node["edges"].set_object(
            mg.LineSegments(
                mg.PointsGeometry(np.asarray(segments, dtype=np.float32).T),
                mg.LineBasicMaterial(color=_hex(np.asarray(FRUSTUM_COLOR) * 0.6)),
            )
        )
        self._frustum_depth = float(depth)
        return float(depth)

    def _default_depth(self) -> float:
        far = getattr(self.camera, "far", None)
        far = float(far) if far is not None and np.isfinite(far) and far > 0 else None
        if self.target is not None:
            z = float(self._camera_pose(self.q).actInv(self.target)[2])
            if z > 0.05:
                depth = max(1.05 * z, z + 0.05)  # just past the target
                return min(depth, far) if far is not None else depth
        return far if far is not None else 1.0

    def show_target(self, p: Any, *, radius: float = 0.04) -> None:
        """Draw the target (a sphere at ``p``, world frame [m]) and the sight line to it."""
        _, mg = _meshcat()
        p = np.asarray(p, dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise BadTargetError(f"target must be a finite 3-vector in metres, got {p!r}")
        if not radius > 0:
            raise BadParameterError(f"radius must be > 0 [m], got {radius}")
        self.target = p
        target = self._vis["target"]
        target.set_object(mg.Sphere(radius), mg.MeshLambertMaterial(color=_hex(TARGET_COLOR)))
        target.set_transform(pin.SE3(np.eye(3), p).homogeneous)
        width = max(0.2 * radius, 0.004)
        for name, color in (("ok", SIGHT_OK_COLOR), ("fail", SIGHT_FAIL_COLOR)):
            # a unit bar along x, stretched to the target by the parent's scale
            bar = self._vis["sight"][name]["bar"]
            bar.set_object(mg.Box([1.0, width, width]), mg.MeshBasicMaterial(color=_hex(color)))
            bar.set_transform(pin.SE3(np.eye(3), np.array([0.5, 0.0, 0.0])).homogeneous)
        self._update_sight(self._camera_pose(self.q).translation, failed=self._sight_failed)
        self.frame_all()

    def show_sight_line(self, *, failed: bool = False) -> None:
        """Colour the sight line: green, or red when ``failed`` (the target left the view)."""
        self._sight_failed = bool(failed)
        if self.target is not None:
            self._update_sight(self._camera_pose(self.q).translation, failed=self._sight_failed)

    def _update_sight(self, camera_position: np.ndarray, *, failed: bool) -> None:
        T, length = _pose_x_towards(camera_position, self.target)
        self._vis["sight"].set_transform(T)
        for name, on in (("ok", not failed), ("fail", failed)):
            node = self._vis["sight"][name]
            node.set_property("scale", [max(length, 1e-6), 1.0, 1.0])
            node.set_property("visible", bool(on))

    # --------------------------------------------------------------- roadmap
    def tool_positions(self, configurations: np.ndarray) -> np.ndarray:
        """``(N, 3)`` positions of the tool frame at each configuration (world frame, m)."""
        configurations = np.atleast_2d(np.asarray(configurations, dtype=float))
        if configurations.shape[1] != self.robot.nq:
            raise BadParameterError(
                f"configurations must be (N, {self.robot.nq}), got {configurations.shape}"
            )
        frame = self._model.getFrameId(self.tool_frame)
        out = np.empty((len(configurations), 3))
        for i, q in enumerate(configurations):
            pin.framesForwardKinematics(self._model, self._data, q)
            out[i] = self._data.oMf[frame].translation
        return out

    def show_roadmap(
        self, roadmap: Any, *, edges: bool = False, max_edges: int = 20000, point_size: float = 0.03
    ) -> int:
        """Draw a roadmap: its vertices' tool positions, and optionally its edges.

        Args:
            roadmap: a :class:`~dvc_pin.planning.Roadmap` (``vertices`` (N, nq), and
                ``graph`` with vertex-index nodes, for edges), or an ``(N, nq)`` array.
            edges: also draw each edge as a straight segment between its end points'
                tool positions (the tool's real path along an edge is curved).
            max_edges: draw at most this many edges (the first ones of the graph).
            point_size: size of the points [m].

        Returns:
            The number of edges drawn.
        """
        _, mg = _meshcat()
        vertices = getattr(roadmap, "vertices", roadmap)
        positions = self.tool_positions(np.asarray(vertices, dtype=float))
        node = self._vis["roadmap"]
        # meshcat's PointsMaterial uses vertex colours: give every point the roadmap's
        colors = np.tile(np.asarray(ROADMAP_COLOR, np.float32), (len(positions), 1))
        node["vertices"].set_object(
            mg.Points(
                mg.PointsGeometry(positions.T.astype(np.float32), colors.T),
                mg.PointsMaterial(size=point_size),
            )
        )
        graph = getattr(roadmap, "graph", None)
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
                        mg.LineBasicMaterial(
                            color=_hex(ROADMAP_COLOR), opacity=0.25, transparent=True
                        ),
                    )
                )
        return drawn

    def set_visible(self, group: str, visible: bool = True) -> None:
        """Show or hide a group of drawn things.

        Args:
            group: ``"robot"``, ``"scene"``, ``"camera"`` (the frustum), ``"target"``,
                ``"sight"``, ``"roadmap"``, ``"path"`` or ``"floor"``.
            visible: show (True) or hide (False).
        """
        groups = ("robot", "scene", "camera", "target", "sight", "roadmap", "path", "floor")
        if group not in groups:
            raise BadParameterError(f"group must be one of {groups}, got {group!r}")
        self._vis[group].set_property("visible", bool(visible))

    def show_path_trace(self, waypoints: Any, *, samples_per_segment: int = 20) -> None:
        """Draw the tool's path through ``waypoints`` (joint-space straight segments)."""
        _, mg = _meshcat()
        qs = self._interpolate(self._check_waypoints(waypoints), samples_per_segment)[0]
        points = self.tool_positions(qs)
        self._vis["path"].set_object(
            mg.Line(
                mg.PointsGeometry(points.T.astype(np.float32)),
                mg.LineBasicMaterial(color=_hex(SIGHT_OK_COLOR)),
            )
        )

    # --------------------------------------------------------------- animation
    def _check_waypoints(self, waypoints: Any) -> np.ndarray:
        waypoints = np.asarray(waypoints, dtype=float)
        if waypoints.ndim != 2 or waypoints.shape[1] != self.robot.nq or len(waypoints) < 2:
            raise BadParameterError(
                f"waypoints must be an (M >= 2, {self.robot.nq}) array, got shape {waypoints.shape}"
            )
        for i, q in enumerate(waypoints):
            self.robot.check_q(q, name=f"waypoint {i}")
        return waypoints

    @staticmethod
    def _interpolate(waypoints: np.ndarray, samples_per_segment: int):
        """Configurations along the joint-space segments, and each one's segment index."""
        qs, segment = [], []
        for i in range(len(waypoints) - 1):
            s = np.linspace(0.0, 1.0, samples_per_segment, endpoint=False)
            qs.append(waypoints[i] + s[:, None] * (waypoints[i + 1] - waypoints[i]))
            segment += [i] * samples_per_segment
        qs.append(waypoints[-1:])
        segment.append(len(waypoints) - 2)
        return np.vstack(qs), np.asarray(segment)

    @staticmethod
    def _segment_failed(visibility: Any, n_segments: int) -> np.ndarray:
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

        Returns:
            The number of frames.
        """
        meshcat, _ = _meshcat()
        from meshcat.animation import Animation

        waypoints = self._check_waypoints(waypoints)
        fps = int(fps)
        if fps < 1 or not seconds_per_segment > 0:
            raise BadParameterError(
                f"fps must be >= 1 and seconds_per_segment > 0, got {fps}, {seconds_per_segment}"
            )
        if target is not None:
            self.show_target(target)
        failed = self._segment_failed(visibility, len(waypoints) - 1)
        per_segment = max(2, int(round(fps * seconds_per_segment)))
        qs, segment = self._interpolate(waypoints, per_segment)

        viz, model, data = self._viz, self._model, self._data
        if self.geometry == "visual":
            gmodel, gdata, gtype = viz.visual_model, viz.visual_data, pin.GeometryType.VISUAL
        else:
            gmodel, gdata, gtype = viz.collision_model, viz.collision_data, pin.GeometryType.COLLISION
        names = [viz.getViewerNodeName(g, gtype) for g in gmodel.geometryObjects]
        camera_id = model.getFrameId(self.camera_frame)

        animation = Animation(default_framerate=fps)
        for k, q in enumerate(qs):
            pin.forwardKinematics(model, data, q)
            pin.updateFramePlacements(model, data)
            pin.updateGeometryPlacements(model, data, gmodel, gdata)
            with animation.at_frame(self._vis, k) as frame:
                for i, name in enumerate(names):
                    frame[name].set_transform(gdata.oMg[i].homogeneous)
                T_world_camera = data.oMf[camera_id]
                frame["camera"].set_transform(T_world_camera.homogeneous)
                if self.target is not None:
                    T, length = _pose_x_towards(T_world_camera.translation, self.target)
                    frame["sight"].set_transform(T)
                    bad = bool(failed[segment[k]])
                    for name, on in (("ok", not bad), ("fail", bad)):
                        frame["sight"][name].set_property("scale", "vector3", [length, 1.0, 1.0])
                        frame["sight"][name].set_property("visible", "boolean", on)
        # the still scene is the first frame (what a page shows before play)
        self._sight_failed = bool(failed[0])
        self._path_configurations = qs[:: max(1, len(qs) // 40)]
        self.show(waypoints[0])
        self._vis.set_animation(animation, play=play, repetitions=int(repetitions))
        return len(qs)

    # ------------------------------------------------------------- the view
    def look_at(self, target: Any, position: Any) -> None:
        """Point meshcat's (the browser's) camera from ``position`` at ``target`` (world, m).

        Meshcat's orbit controls always turn about the page's origin, so the drawing
        (everything under ``/meshcat``, and the grid) is shifted by ``-target`` in the
        page; the robot's world coordinates of every node are unchanged.
        """
        target = np.asarray(target, dtype=float)
        position = np.asarray(position, dtype=float)
        offset = position - target
        shift = pin.SE3(np.eye(3), -target).homogeneous
        self._vis.set_transform(shift)
        self._vis["/Cameras/default"].set_transform(np.eye(4))
        # the camera node is rotated to three.js's y-up convention: (x, y, z) -> (x, z, -y)
        self._vis["/Cameras/default/rotated/<object>"].set_property(
            "position", [float(offset[0]), float(offset[2]), float(-offset[1])]
        )

    def frame_all(self, *, direction: Any = (0.55, -1.0, 0.5), margin: float = 1.1) -> None:
        """Point the browser's camera so the robot, obstacles, target and frustum fit.

        The robot is taken at its current configuration and along the last animated path.

        Args:
            direction: from the centre of the drawn things towards the viewpoint (world).
            margin: > 1 leaves a border around them.
        """
        points = [self._robot_points(q) for q in (self.q, *self._path_configurations)]
        if self.target is not None:
            points.append(self.target[None])
        if self._frustum_depth is not None and self.camera is not None:
            T = self._camera_pose(self.q)
            corners = frustum_corners(self.camera, self._frustum_depth)
            points.append((T.rotation @ corners.T).T + T.translation)
        for obstacle in getattr(self.scene, "obstacles", ()) or ():
            if str(getattr(obstacle, "kind", "")) == "halfspace":
                continue
            placement = getattr(obstacle, "placement", None)
            if isinstance(placement, pin.SE3):
                points.append(placement.translation[None])
        points = np.vstack(points)
        lo, hi = points.min(axis=0), points.max(axis=0)
        centre = 0.5 * (lo + hi)
        radius = max(0.5 * float(np.linalg.norm(hi - lo)), 0.3) + 0.1  # + link thickness
        direction = np.asarray(direction, dtype=float)
        direction = direction / np.linalg.norm(direction)
        half_fov = np.radians(75.0) / 2  # meshcat's default vertical field of view
        distance = margin * radius / np.sin(half_fov)
        self.look_at(centre, centre + distance * direction)

    def _robot_points(self, q: np.ndarray) -> np.ndarray:
        pin.framesForwardKinematics(self._model, self._data, q)
        return np.array([f.translation for f in self._data.oMf])

    # ----------------------------------------------------------- publishing
    def jupyter_cell(self, height: int = 500):
        """The live view as a Jupyter cell output (make it the cell's last expression)."""
        return self._vis.jupyter_cell(height=height)

    def static_cell(self, height: int = 500):
        """A snapshot of the scene (with its animation) embedded in a Jupyter cell.

        Unlike :meth:`jupyter_cell` it needs no running server to be seen later (e.g.
        in a saved notebook).
        """
        from IPython.display import HTML

        with warnings.catch_warnings():  # IPython suggests IFrame, which has no srcdoc
            warnings.simplefilter("ignore", UserWarning)
            return HTML(
                f'<iframe srcdoc="{html.escape(self._vis.static_html(), quote=True)}" '
                f'style="width: 100%; height: {int(height)}px; border: none"></iframe>'
            )

    def save_html(self, path: str | Path) -> Path:
        """Write the scene (and its animation) to a self-contained HTML page.

        The page inlines meshcat's JavaScript and every geometry, so it opens offline
        from disk (``file://``) in any WebGL browser.

        Returns:
            The path written.
        """
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(self._vis.static_html(), encoding="utf-8")
        return path


def present(viewer: Viewer, *, view: bool = False, html: str | Path | None = None) -> Path | None:
    """What the CLI's ``--view`` and ``--html`` do with a viewer.

    Args:
        viewer: the scene to present.
        view: open the live page in the system's web browser and keep the meshcat
            server running until Enter is pressed (or stdin closes).
        html: write the self-contained page there.

    Returns:
        The page written, or None.
    """
    import webbrowser

    path = None
    if html is not None:
        path = viewer.save_html(html)
        print(f"meshcat scene saved to {path} (a self-contained page: open it in a browser)")
    if view:
        print(f"meshcat viewer at {viewer.url} (Open Controls -> Animations to replay)")
        try:
            webbrowser.open(viewer.url, new=2)
        except Exception:  # noqa: BLE001 - no browser here: the URL is printed
            pass
        try:
            input("press Enter to stop the viewer ")
        except EOFError:
            pass
    return path
