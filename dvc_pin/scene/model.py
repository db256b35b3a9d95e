"""What a scene is: its obstacles, the volume the tool is sampled in, and the scene itself.

These are plain frozen values; :func:`dvc_pin.scene.load_scene` builds them from a
file (the format is documented in :mod:`dvc_pin.scene.loader`), or build them in code.

They pickle compactly and exactly, whether loaded or built in code: an obstacle as its
shape's spec (:func:`dvc_pin.shapes.shape_spec`: a mesh as its vertex and triangle
arrays, a convex hull as its points), a scene as its values and its robot's compact
pickle. Nothing is re-read from a file, so an unpickled scene is the scene that was
pickled, with the same :meth:`Scene.fingerprint`, even if its files changed meanwhile.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from dvc_pin.errors import GeometryError, SceneError
from dvc_pin.kinematics import Robot
from dvc_pin.scene.items import NamedItems
from dvc_pin.shapes import (
    check_placement,
    check_shape,
    placement_digest,
    shape_digest,
    shape_from_spec,
    shape_spec,
)

__all__ = [
    "DEFAULT_COLOR", "KINDS", "Obstacle", "SamplingVolume", "Scene", "check_obstacle_geometry",
    "checked_obstacles",
]

KINDS = ("box", "cylinder", "capsule", "sphere", "halfspace", "mesh")
DEFAULT_COLOR = (0.55, 0.55, 0.6, 1.0)


@dataclass(frozen=True)
class Obstacle:
    """One obstacle of a scene.

    Attributes:
        name: unique within the scene (``bin/wall_x+`` for parts of a bin).
        kind: one of box, cylinder, capsule, sphere, halfspace, mesh.
        size: the shape's parameters as given (``{"size": (x, y, z)}``,
            ``{"radius": r, "length": l}``, ``{"normal": n, "offset": d}``,
            ``{"file": path, "scale": (sx, sy, sz), "as": "convex"}``) [m].
        placement: ``T_world_obstacle``.
        geometry: the coal ``CollisionGeometry``, in the obstacle's frame.
        color: rgba in [0, 1].
    """

    name: str
    kind: str
    size: dict[str, Any]
    placement: pin.SE3
    geometry: Any
    color: tuple[float, float, float, float] = DEFAULT_COLOR

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise SceneError(f"an obstacle's name must be a non-empty string, got {self.name!r}")
        if self.kind not in KINDS:
            raise SceneError(f"obstacle {self.name!r}: kind {self.kind!r} is not one of {KINDS}")
        check_obstacle_geometry(self.name, self.kind, self.geometry, self.placement)

    def digest(self) -> str:
        """sha256 (hex) of the obstacle's name, placement and shape as loaded.

        The shape's every number a distance depends on (:func:`dvc_pin.shapes.shape_digest`:
        a mesh's vertices and triangles, so a changed mesh file changes it once reloaded);
        not its colour, nor the name of the file it came from.
        """
        h = hashlib.sha256(b"dvc_pin.obstacle/1")
        h.update(self.name.encode())
        h.update(placement_digest(self.placement))
        h.update(shape_digest(self.geometry))
        return h.hexdigest()

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        """Pickle as plain data: the shape as its spec (a mesh as arrays, not a BVH tree)."""
        return (
            _rebuild_obstacle,
            (self.name, self.kind, self.size, np.array(self.placement.homogeneous),
             shape_spec(self.geometry), self.color),
        )


# The coal shape kinds (dvc_pin.shapes.shape_kind) each obstacle kind may hold.
_SHAPES_OF_KIND = {
    "box": ("box",), "cylinder": ("cylinder",), "capsule": ("capsule",), "sphere": ("sphere",),
    "halfspace": ("halfspace",), "mesh": ("convex", "mesh"),
}


def check_obstacle_geometry(name: str, kind: str, geometry: Any, placement: Any) -> None:
    """Refuse an obstacle whose shape or pose cannot give true distances.

    The shape must be a coal geometry of the obstacle's kind with positive, finite sizes
    (a convex polytope spanning 3D, a mesh with finite vertices), and the placement a
    rigid motion (:func:`dvc_pin.shapes.check_shape`, :func:`dvc_pin.shapes.check_placement`).

    Raises:
        GeometryError: naming the obstacle and what is allowed.
    """
    where = f"obstacle {name!r}"
    found = check_shape(geometry, where)
    if found not in _SHAPES_OF_KIND[kind]:
        raise GeometryError(
            f"{where}: a {kind} obstacle needs a coal {' or '.join(_SHAPES_OF_KIND[kind])} "
            f"shape, got a {found} ({type(geometry).__name__})"
        )
    check_placement(placement, f"{where}: its placement T_world_obstacle")


def _rebuild_obstacle(name: str, kind: str, size: dict[str, Any], homogeneous: np.ndarray,
                      spec: dict[str, Any], color: tuple[float, float, float, float]) -> Obstacle:
    return Obstacle(name, kind, size, pin.SE3(homogeneous), shape_from_spec(spec), color)


def checked_obstacles(scene: Any) -> tuple[Any, ...]:
    """The scene's obstacles, each shape and placement checked again.

    A coal shape can be edited after an :class:`~dvc_pin.scene.Obstacle` checked it.

    Raises:
        GeometryError: an obstacle without a name, geometry or placement, or one whose
            shape or placement cannot give true distances.
    """
    obstacles = tuple(scene.obstacles) if scene is not None else ()
    for obstacle in obstacles:
        name = getattr(obstacle, "name", None)
        if not (isinstance(name, str) and hasattr(obstacle, "geometry") and hasattr(obstacle, "placement")):
            raise GeometryError(f"a scene obstacle needs a name, a geometry and a placement (an "
                                f"Obstacle), got {type(obstacle).__name__}")
        if isinstance(obstacle, Obstacle):
            check_obstacle_geometry(name, obstacle.kind, obstacle.geometry, obstacle.placement)
        else:  # duck-typed: its shape and pose all the same
            check_shape(obstacle.geometry, f"obstacle {name!r}")
            check_placement(obstacle.placement, f"obstacle {name!r}")
    return obstacles


@dataclass(frozen=True)
class SamplingVolume:
    """An axis-aligned box of the world frame in which the tool may be sampled [m]."""

    lower: np.ndarray
    upper: np.ndarray

    def __post_init__(self) -> None:
        lower = np.asarray(self.lower, dtype=float)
        upper = np.asarray(self.upper, dtype=float)
        if lower.shape != (3,) or upper.shape != (3,):
            raise SceneError("sampling_volume: lower and upper must be 3-vectors [m]")
        if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper)) and np.all(lower <= upper)):
            raise SceneError(f"sampling_volume: need finite lower <= upper, got lower={lower}, upper={upper}")
        object.__setattr__(self, "lower", lower)
        object.__setattr__(self, "upper", upper)

    def contains(self, p: Any) -> bool:
        """Whether the point ``p`` (world frame) lies in the box (borders included)."""
        p = np.asarray(p, dtype=float)
        return bool(np.all(p >= self.lower) and np.all(p <= self.upper))

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``(n, 3)`` points drawn uniformly in the box."""
        return rng.uniform(self.lower, self.upper, size=(int(n), 3))


@dataclass(frozen=True, eq=False)
class Scene:
    """A loaded scene (the file format is documented in :mod:`dvc_pin.scene.loader`).

    Attributes:
        name: the scene's name.
        path: the file it came from (None when built in code).
        robot: the :class:`~dvc_pin.kinematics.Robot`, base placed, with the camera and tool
            frames added.
        obstacles: tuple of :class:`Obstacle`.
        targets: name -> point (3,) in the world frame [m].
        camera_frame: the camera's frame of ``robot``.
        tool_frame: the tool's frame of ``robot``.
        sampling_volume: a :class:`SamplingVolume`, or None.
        configurations: name -> joint configuration (nq,).
        base_placement: ``T_world_base``.
        pick_approach: how far above a target :meth:`pick_pose` stops the tool [m] (the
            file's ``pick.approach``).
        allowed_contacts: pairs ``{frame, link}`` of names whose self-collision is not
            checked (the ``touch_links`` of the camera's and the tool's geometry), on top
            of the robot's SRDF.

    :meth:`fingerprint` (also :attr:`checksum`) says whether two scenes give the same
    collision verdicts; it is computed from the content, so a scene built in code has
    one too.
    """

    name: str
    path: Path | None
    robot: Robot
    obstacles: tuple[Obstacle, ...]
    targets: dict[str, np.ndarray] = field(default_factory=dict)
    camera_frame: str = "tool0"
    tool_frame: str = "tool0"
    sampling_volume: SamplingVolume | None = None
    configurations: dict[str, np.ndarray] = field(default_factory=dict)
    base_placement: pin.SE3 = field(default_factory=pin.SE3.Identity)
    pick_approach: float = 0.0
    allowed_contacts: frozenset[frozenset[str]] = frozenset()

    def __post_init__(self) -> None:
        approach = self.pick_approach
        if isinstance(approach, bool) or not isinstance(approach, (int, float)) or not (
            np.isfinite(approach) and approach >= 0.0
        ):
            raise SceneError(f"pick_approach must be a finite distance >= 0 [m], got {approach!r}")
        object.__setattr__(self, "pick_approach", float(approach))
        check_placement(self.base_placement, f"scene {self.name!r}: base_placement T_world_base")
        pairs = frozenset(frozenset(p) for p in self.allowed_contacts)
        if any(len(p) != 2 or not all(isinstance(n, str) for n in p) for p in pairs):
            raise SceneError("allowed_contacts must be pairs of two different frame or link names")
        object.__setattr__(self, "allowed_contacts", pairs)
        self._named_items()

    def fingerprint(self) -> str:
        """sha256 (hex) of everything about the scene that a collision verdict depends on.

        The robot as it is now (:meth:`~dvc_pin.kinematics.Robot.fingerprint`: its
        collision geometry as loaded or edited in code, its joints and frames, so a moved
        base counts), the base placement, and every obstacle's name, placement and shape
        (:meth:`Obstacle.digest`: mesh vertices as loaded, so a changed mesh file counts
        once the scene is reloaded), in order, and the contacts it allows (which
        self-collision pairs go unchecked). Targets, named configurations, the
        sampling volume, colours and file names do not count: a roadmap's edges stay
        certified whatever they are.
        """
        h = hashlib.sha256(b"dvc_pin.scene/1")
        h.update(self.robot.fingerprint().encode())
        h.update(placement_digest(self.base_placement))
        for obstacle in self.obstacles:
            h.update(bytes.fromhex(obstacle.digest()))
        h.update(repr(sorted(sorted(pair) for pair in self.allowed_contacts)).encode())
        return h.hexdigest()

    @property
    def checksum(self) -> str:
        """The scene's :meth:`fingerprint` (never empty, built in code or loaded)."""
        return self.fingerprint()

    def _named_items(self) -> None:
        # a missing name raises UnknownSceneItemError listing the names the scene has
        for kind, attr in (("target", "targets"), ("configuration", "configurations")):
            items = getattr(self, attr)
            if not isinstance(items, Mapping):
                raise SceneError(f"scene {self.name!r}: {attr} must be a mapping of names, "
                                 f"not {type(items).__name__}")
            object.__setattr__(self, attr, NamedItems(items, kind=kind, scene=str(self.name)))

    def pick_pose(self, target: Any) -> pin.SE3:
        """The pick command for ``target``: the tool frame above the point, pointing straight down.

        ``T_world_tool`` with the tool's z (the camera's optical axis, in the bundled cell)
        along world -z and its x along world -x, as in the scene's ``start``, its origin
        :attr:`pick_approach` above the target (``target + approach · ẑ_world``): the tool's
        tip stops short of the surface by that distance, where a gripper or a suction cup
        would close the gap. Solve it for the joints with
        :func:`~dvc_pin.kinematics.solve_ik` on :attr:`tool_frame`.
        """
        point = np.asarray(target, dtype=float).reshape(3)
        return pin.SE3(np.diag([-1.0, 1.0, -1.0]), point + np.array([0.0, 0.0, self.pick_approach]))

    def obstacle(self, name: str) -> Obstacle:
        """The obstacle called ``name``.

        Raises:
            SceneError: the scene has no such obstacle (the message lists those it has).
        """
        for obstacle in self.obstacles:
            if obstacle.name == name:
                return obstacle
        raise SceneError(
            f"scene {self.name!r} has no obstacle {name!r}; it has "
            f"{', '.join(o.name for o in self.obstacles) or 'none'}"
        )

    def __repr__(self) -> str:
        return (
            f"Scene({self.name!r}, robot={self.robot.name!r}, "
            f"obstacles={[o.name for o in self.obstacles]}, targets={list(self.targets)})"
        )
