"""A small UR5 cell edited in code, shared by the parallel and storage tests.

The robot gets a camera body added to its collision model (a box beside the flange) and
the scene is built in code (no file): a plate above the base's reach and a post. Both edits
change which edges are collision-free, so a worker that dropped them would be caught.
"""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin

from dvc_pin import load_robot
from dvc_pin.scene import Obstacle, Scene


def with_camera_body(robot):
    """Add a 10 x 6 x 8 cm camera body beside ``tool0`` to the robot's collision geometry."""
    frame_id = robot.frame_id("tool0")
    tool0 = robot.model.frames[frame_id]
    placement = tool0.placement * pin.SE3(np.eye(3), np.array([0.0, 0.06, 0.04]))
    robot.collision_model.addGeometryObject(
        pin.GeometryObject("camera_body", tool0.parentJoint, frame_id, placement, coal.Box(0.1, 0.06, 0.08)))
    return robot


def plate(z: float = 0.2) -> Obstacle:
    """A 40 x 80 x 2 cm plate at height ``z`` [m] in front of the UR5 (x from 0.3 to 0.7 m)."""
    return Obstacle("plate", "box", {"size": (0.4, 0.8, 0.02)},
                    pin.SE3(np.eye(3), np.array([0.5, 0.0, z])), coal.Box(0.4, 0.8, 0.02))


def post() -> Obstacle:
    """A vertical cylinder behind the UR5."""
    return Obstacle("post", "cylinder", {"radius": 0.05, "length": 1.0},
                    pin.SE3(np.eye(3), np.array([-0.35, -0.35, 0.5])), coal.Cylinder(0.05, 1.0))


def edited_cell(*, camera_body: bool = True, obstacles=None) -> Scene:
    """A fresh UR5 (with the camera body) in a scene built in code (plate and post by default)."""
    robot = load_robot("ur5")
    if camera_body:
        with_camera_body(robot)
    obstacles = (plate(), post()) if obstacles is None else tuple(obstacles)
    return Scene("edited_in_code", None, robot, obstacles)
