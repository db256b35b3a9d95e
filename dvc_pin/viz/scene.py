"""The world around the robot in meshcat: obstacles, the camera frustum, the target, the sight line.

Nodes written: ``scene/<obstacle>``, ``camera/frustum/{faces,edges}`` (under the node
that moves with the camera frame), ``target``, and ``sight/{ok,fail}/bar`` (a unit bar
along x that :func:`place_sight` turns and stretches from the camera to the target).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

import numpy as np
import pinocchio as pin

from dvc_pin.errors import BadParameterError, BadTargetError
from dvc_pin.viz._meshcat import meshcat_modules, z_cylinder
from dvc_pin.viz.geometry import frustum_pyramid, halfspace_square_pose, pose_x_towards
from dvc_pin.viz.style import (
    FRUSTUM_COLOR,
    FRUSTUM_OPACITY,
    OBSTACLE_COLOR,
    SIGHT_FAIL_COLOR,
    SIGHT_OK_COLOR,
    TARGET_COLOR,
    hex_color,
)

__all__ = [
    "draw_frustum",
    "draw_obstacles",
    "draw_target",
    "obstacle_points",
    "obstacle_shape",
    "place_sight",
]

PrimitiveLoader = Callable[[Any], Any]


# ------------------------------------------------------------------ obstacles
def draw_obstacles(
    node: Any, obstacles: Iterable[Any], *, floor_half_size: float, load_primitive: PrimitiveLoader
) -> None:
    """Draw obstacles under ``node``: objects with ``name``, ``kind``, ``size``, ``placement``, ``color``.

    Args:
        node: the meshcat node of the scene (``vis["scene"]``).
        obstacles: the obstacles; see :func:`obstacle_shape` for the shape drawn.
        floor_half_size: half the side of the square drawn for a halfspace [m].
        load_primitive: Pinocchio's shape for a coal primitive's ``GeometryObject``.
    """
    _, mg = meshcat_modules()
    for obstacle in obstacles:
        name = str(getattr(obstacle, "name", "obstacle"))
        color = tuple(getattr(obstacle, "color", None) or OBSTACLE_COLOR)
        if len(color) == 3:
            color = (*color, 1.0)
        placement = getattr(obstacle, "placement", None)
        if placement is None:
            placement = pin.SE3.Identity()
        T = placement.homogeneous if isinstance(placement, pin.SE3) else np.asarray(placement)
        shape, T_shape = obstacle_shape(
            obstacle, floor_half_size=floor_half_size, load_primitive=load_primitive
        )
        flat = str(getattr(obstacle, "kind", "")) == "halfspace"
        material = (mg.MeshBasicMaterial if flat else mg.MeshLambertMaterial)(
            color=hex_color(color), opacity=float(color[3]), transparent=float(color[3]) < 1.0
        )
        child = node[name]
        child.set_object(shape, material)
        child.set_transform(T @ T_shape)


def obstacle_shape(
    obstacle: Any, *, floor_half_size: float, load_primitive: PrimitiveLoader | None = None
) -> tuple[Any, np.ndarray]:
    """A meshcat geometry for an obstacle, and its transform in the obstacle's frame.

    The coal ``geometry`` is drawn when the obstacle has one (the shape the collision
    checker uses); otherwise the shape is built from ``kind`` and ``size``. A
    halfspace is a square of its boundary plane, ``2 floor_half_size`` wide.

    Args:
        obstacle: an object with ``name``, ``kind``, ``size`` and optionally ``geometry``.
        floor_half_size: half the side of the square drawn for a halfspace [m].
        load_primitive: Pinocchio's shape for a coal primitive's ``GeometryObject``
            (None: primitives are drawn from ``kind`` and ``size``, meshes from coal).

    Raises:
        BadParameterError: a halfspace with a zero normal, or a kind that cannot be
            drawn without a coal geometry, or a size without the kind's keys.
    """
    _, mg = meshcat_modules()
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
        if not float(np.linalg.norm(normal)) > 0:
            raise BadParameterError(f"halfspace {getattr(obstacle, 'name', '?')!r}: zero normal")
        side = 2.0 * floor_half_size
        return mg.Box([side, side, 0.002]), halfspace_square_pose(normal, offset)
    primitive = isinstance(geom, coal.ShapeBase) and not isinstance(geom, coal.ConvexBase)
    if primitive and load_primitive is not None:
        gobj = pin.GeometryObject("obstacle", 0, pin.SE3.Identity(), geom)
        shape = load_primitive(gobj)
        if shape is not None:
            return shape, eye
    if geom is not None and isinstance(geom, (coal.ConvexBase, coal.BVHModelBase)):
        from pinocchio.visualize.meshcat_visualizer import loadMesh

        return loadMesh(geom), eye
    return _shape_from_size(kind, size, obstacle), eye


def _shape_from_size(kind: str, size: dict[str, Any], obstacle: Any) -> Any:
    """The meshcat shape of a box, sphere, cylinder or capsule from its ``size`` keys."""
    _, mg = meshcat_modules()

    def get(*names: str) -> Any:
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
        return z_cylinder(length, radius)
    raise BadParameterError(
        f"obstacle {getattr(obstacle, 'name', '?')!r}: cannot draw kind {kind!r} without "
        "a coal geometry; kinds drawn from size are box, sphere, cylinder, capsule, halfspace"
    )


def obstacle_points(obstacles: Iterable[Any]) -> list[np.ndarray]:
    """The origins ``(1, 3)`` of the obstacles placed by a ``pin.SE3``, halfspaces left out."""
    points = []
    for obstacle in obstacles:
        if str(getattr(obstacle, "kind", "")) == "halfspace":
            continue
        placement = getattr(obstacle, "placement", None)
        if isinstance(placement, pin.SE3):
            points.append(placement.translation[None])
    return points


# ---------------------------------------------------------- frustum and target
def draw_frustum(node: Any, corners: np.ndarray) -> None:
    """Draw the frustum pyramid to the far face ``corners`` (camera frame) under ``node``.

    Only the far side of the pyramid is tinted (three.js ``BackSide`` = 1): what is
    inside the frustum keeps its own colour, what is behind it turns yellow.
    """
    _, mg = meshcat_modules()
    vertices, faces, edges = frustum_pyramid(corners)
    node["faces"].set_object(
        mg.TriangularMeshGeometry(vertices, faces),
        mg.MeshBasicMaterial(
            color=hex_color(FRUSTUM_COLOR), opacity=FRUSTUM_OPACITY, transparent=True,
            depthWrite=False, side=1,
        ),
    )
    node["edges"].set_object(
        mg.LineSegments(
            mg.PointsGeometry(np.asarray(edges, dtype=np.float32).T),
            mg.LineBasicMaterial(color=hex_color(np.asarray(FRUSTUM_COLOR) * 0.6)),
        )
    )


def draw_target(vis: Any, p: Any, radius: float) -> np.ndarray:
    """Draw the target (a sphere at ``p``, world frame [m]) and the two sight-line bars.

    Returns:
        The target as a ``(3,)`` array.

    Raises:
        BadTargetError: ``p`` is not a finite 3-vector.
        BadParameterError: ``radius`` is not positive.
    """
    p = np.asarray(p, dtype=float)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise BadTargetError(f"target must be a finite 3-vector in metres, got {p!r}")
    if not radius > 0:
        raise BadParameterError(f"radius must be > 0 [m], got {radius}")
    _, mg = meshcat_modules()
    target = vis["target"]
    target.set_object(mg.Sphere(radius), mg.MeshLambertMaterial(color=hex_color(TARGET_COLOR)))
    target.set_transform(pin.SE3(np.eye(3), p).homogeneous)
    width = max(0.2 * radius, 0.004)
    for name, color in (("ok", SIGHT_OK_COLOR), ("fail", SIGHT_FAIL_COLOR)):
        # a unit bar along x, stretched to the target by the parent's scale
        bar = vis["sight"][name]["bar"]
        bar.set_object(mg.Box([1.0, width, width]), mg.MeshBasicMaterial(color=hex_color(color)))
        bar.set_transform(pin.SE3(np.eye(3), np.array([0.5, 0.0, 0.0])).homogeneous)
    return p


def place_sight(node: Any, camera_position: np.ndarray, target: np.ndarray, *, failed: bool) -> None:
    """Stretch the sight line (``node`` = ``vis["sight"]``) from the camera to the target.

    The green bar shows, or the red one when ``failed``.
    """
    T, length = pose_x_towards(camera_position, target)
    node.set_transform(T)
    for name, on in (("ok", not failed), ("fail", failed)):
        child = node[name]
        child.set_property("scale", [max(length, 1e-6), 1.0, 1.0])
        child.set_property("visible", bool(on))
