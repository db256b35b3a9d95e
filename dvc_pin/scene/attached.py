"""Collision geometry attached to the robot's frames: the tool, the camera body.

The tool and the camera are part of the robot: a check that ignores a 10 cm tool
certifies motions that drive it through the bin's floor. A scene's ``tool`` and
``camera`` entries may therefore carry a ``geometry`` list, each item one primitive or
mesh placed relative to that frame::

    tool:
      name: tool
      parent: camera
      xyz: [0, 0, 0.10]
      geometry:
        - {name: shaft, cylinder: {radius: 0.015, length: 0.10}, xyz: [0, 0, -0.05]}

Each item becomes a ``GeometryObject`` of the robot's collision (and visual) model named
``<frame>/<name>`` (``<frame>/<index>`` without a name), on the frame's parent joint,
with the frame's placement composed: ``T_joint_geometry = T_joint_frame · T_frame_geometry``.
The collision checker then treats it as any other link geometry: paired with every
obstacle, and with the links that are neither on the same body nor adjacent to it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import yaml

from dvc_pin.errors import BadParameterError
from dvc_pin.kinematics import Robot
from dvc_pin.scene._yaml import Reader
from dvc_pin.scene.model import DEFAULT_COLOR
from dvc_pin.scene.shapes import read_shape
from dvc_pin.shapes import check_placement, check_shape

__all__ = ["ATTACHED_KINDS", "attach_geometry", "read_attached"]

ATTACHED_KINDS = ("box", "cylinder", "capsule", "sphere", "mesh")
"""The shapes a frame may carry (a half-space or a bin cannot ride on a robot)."""

Attached = tuple[str, pin.SE3, Any, tuple[float, float, float, float]]


def read_attached(reader: Reader, node: yaml.Node, key: str, base_dir: Path) -> list[Attached]:
    """The items of a frame's ``geometry`` list: ``(name, T_frame_geometry, shape, rgba)``.

    Args:
        reader: the file's reader.
        node: the ``geometry`` list.
        key: ``"tool"`` or ``"camera"`` (named in errors).
        base_dir: the folder relative mesh files are found from.

    Raises:
        SceneError: not a list, an item without exactly one shape key among
            :data:`ATTACHED_KINDS`, a name given twice, or a bad value (each message names
            the key and its line).
    """
    if not isinstance(node, yaml.SequenceNode):
        raise reader.error(node, f"{key}.geometry must be a list of shapes")
    out: list[Attached] = []
    for i, entry in enumerate(node.value):
        where = f"{key}.geometry[{i}]"
        keys = reader.mapping(entry, where, optional=("name", *ATTACHED_KINDS, "xyz", "rpy", "color"))
        shapes = [k for k in ATTACHED_KINDS if k in keys]
        if len(shapes) != 1:
            raise reader.error(entry, f"{where}: give exactly one shape key among "
                                      f"{', '.join(ATTACHED_KINDS)}"
                                      + (f" (found {', '.join(shapes)})" if shapes else ""))
        name = reader.string(keys["name"][1], f"{where}.name") if "name" in keys else str(i)
        if any(name == other for other, *_ in out):
            raise reader.error(entry, f"{where}: the name {name!r} is used twice in {key}.geometry")
        color = DEFAULT_COLOR
        if "color" in keys:
            rgba = reader.vector(keys["color"][1], f"{where}.color", 4)
            if np.any(rgba < 0) or np.any(rgba > 1):
                raise reader.error(keys["color"][1], f"{where}.color: values must lie in [0, 1]")
            color = (float(rgba[0]), float(rgba[1]), float(rgba[2]), float(rgba[3]))
        _, geometry = read_shape(reader, keys[shapes[0]][1], shapes[0], f"{where}.{shapes[0]}", base_dir)
        out.append((name, reader.pose(keys, where), geometry, color))
    return out


def attach_geometry(
    robot: Robot,
    frame: str,
    name: str,
    T_frame_geometry: pin.SE3,
    geometry: Any,
    color: tuple[float, float, float, float] = DEFAULT_COLOR,
) -> int:
    """Fix a shape to a frame of ``robot``, in its collision and its visual model.

    Args:
        robot: the robot (edited in place).
        frame: an existing frame (the tool's, the camera's).
        name: the geometry's name; must be new in the collision model.
        T_frame_geometry: the shape's placement in the frame (a rigid motion).
        geometry: a coal shape (positive sizes; a convex solid or a mesh).
        color: rgba of the visual copy.

    Returns:
        The index of the new collision geometry.

    Raises:
        UnknownFrameError: no such frame.
        GeometryError: a shape or placement that cannot give true distances.
        BadParameterError: the name exists already.
    """
    where = f"geometry {name!r} on frame {frame!r}"
    check_shape(geometry, where)
    check_placement(T_frame_geometry, where)
    frame_id = robot.frame_id(frame)
    if robot.collision_model.existGeometryName(name):
        raise BadParameterError(f"{where}: the robot has a collision geometry {name!r} already")
    parent = robot.model.frames[frame_id]
    placement = parent.placement * T_frame_geometry
    index = robot.collision_model.addGeometryObject(
        pin.GeometryObject(name, parent.parentJoint, frame_id, placement, geometry)
    )
    visual = pin.GeometryObject(name, parent.parentJoint, frame_id, placement, geometry.clone(),
                                "", np.ones(3), True, np.array(color, dtype=float))
    robot.visual_model.addGeometryObject(visual)
    return int(index)
