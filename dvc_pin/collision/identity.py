"""What a collision checker's verdicts depend on: its fingerprint, and its compact pickle.

A checker shipped to a pool worker (any start method, a dask cluster) travels as its
robot, its scene's obstacles and its settings, with its fingerprint; the copy rebuilt
there must have the same fingerprint, or unpickling raises
:class:`~dvc_pin.errors.ModelMismatchError`: workers check exactly the caller's model.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from typing import TYPE_CHECKING, Any

import pinocchio as pin

from dvc_pin.errors import ModelMismatchError
from dvc_pin.kinematics import Robot
from dvc_pin.scene.model import Scene
from dvc_pin.shapes import geometry_objects_digest

if TYPE_CHECKING:
    from dvc_pin.collision.checker import CollisionChecker

__all__ = ["checker_fingerprint", "checker_pickle"]


def checker_fingerprint(checker: CollisionChecker) -> str:
    """sha256 (hex) of everything the checker's verdicts depend on.

    The robot's :meth:`~dvc_pin.kinematics.Robot.fingerprint` (joints, limits, frames,
    collision geometry, SRDF), every geometry the checker actually checks (the robot's
    meshes or hulls and each obstacle: name, placement and shape, :mod:`dvc_pin.shapes`' digests),
    the checked pairs, and the settings. Two checkers with equal fingerprints give the
    same verdicts; a copy unpickled in a pool worker must have its original's.
    """
    h = hashlib.sha256(b"dvc_pin.collision/1")
    h.update(checker.robot.fingerprint().encode())
    geometry_objects_digest(h, checker.geometry_model.geometryObjects)
    h.update(json.dumps([list(p) for p in checker.pair_names]).encode())
    h.update(json.dumps({k: v if isinstance(v, (bool, int, float)) or v is None else str(v)
                         for k, v in checker._options().items()}, sort_keys=True).encode())
    return h.hexdigest()


def checker_pickle(checker: CollisionChecker) -> tuple[Any, tuple[Any, ...]]:
    """Pickle compactly and exactly: the robot, the obstacles as shape specs, the settings.

    The robot travels as its compact pickle (:class:`~dvc_pin.kinematics.Robot`: model,
    collision meshes as arrays; its visual geometry, which no verdict needs, is left
    out), with every edit made in code (added geometry, a moved base); the scene as its
    values and obstacles (:mod:`dvc_pin.scene.model`), nothing re-read from its file.
    A UR5 checker with self-collision pickles to about 0.2 MB. The copy is rebuilt
    from these and must have the checker's fingerprint, shipped with it, or
    unpickling raises :class:`~dvc_pin.errors.ModelMismatchError` (e.g. the robot
    was edited after this checker was built, or its SRDF file changed).
    """
    robot = _without_visuals(checker.robot)
    scene = checker.scene
    if isinstance(scene, Scene):
        scene = dataclasses.replace(
            scene, robot=robot if scene.robot is checker.robot else _without_visuals(scene.robot))
    return (_rebuild_checker, (robot, scene, checker._options(), checker_fingerprint(checker)))


def _without_visuals(robot: Robot) -> Robot:
    """The robot with no visual geometry (sharing its model and collision geometry), to pickle."""
    return Robot(robot.name, robot.model, robot.collision_model, pin.GeometryModel(),
                 urdf_path=robot.urdf_path, srdf_path=robot.srdf_path, package_dirs=robot.package_dirs)


def _rebuild_checker(robot: Robot, scene: Any, options: dict[str, Any], fingerprint: str) -> CollisionChecker:
    """Unpickle a checker; refuse one that would not check the model it was pickled from."""
    from dvc_pin.collision.checker import CollisionChecker

    checker = CollisionChecker(robot, scene, **options)
    mine = checker_fingerprint(checker)
    if mine != fingerprint:
        raise ModelMismatchError(
            f"the collision checker rebuilt from its pickle ({robot.name!r}, "
            f"{checker.geometry_model.ngeoms - checker.n_robot_geometries} obstacles, "
            f"{checker.n_channels} pairs) has fingerprint {mine[:12]}, not the original's "
            f"{fingerprint[:12]}: it would check another model (the robot was edited after the "
            "checker was built, or an SRDF file it reads changed); build the checker again"
        )
    return checker
