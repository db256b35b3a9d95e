"""What a scene is: its obstacles, the volume the tool is sampled in, and the scene itself.

These are plain frozen values; :func:`dvc_pin.scene.load_scene` builds them from a
file (the format is documented in :mod:`dvc_pin.scene.loader`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from dvc_pin.errors import SceneError
from dvc_pin.kinematics import Robot
from dvc_pin.scene.items import NamedItems

__all__ = ["DEFAULT_COLOR", "KINDS", "Obstacle", "SamplingVolume", "Scene"]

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
        if self.kind not in KINDS:
            raise SceneError(f"obstacle {self.name!r}: kind {self.kind!r} is not one of {KINDS}")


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
        checksum: sha256 of the file's content and the robot's URDF.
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
    checksum: str = ""

    def __post_init__(self) -> None:
        # a missing name raises UnknownSceneItemError listing the names the scene has
        for kind, attr in (("target", "targets"), ("configuration", "configurations")):
            items = getattr(self, attr)
            if not isinstance(items, Mapping):
                raise SceneError(f"scene {self.name!r}: {attr} must be a mapping of names, "
                                 f"not {type(items).__name__}")
            object.__setattr__(self, attr, NamedItems(items, kind=kind, scene=str(self.name)))

    def pick_pose(self, target: Any) -> pin.SE3:
        """The pick command for ``target``: the tool frame on the point, pointing straight down.

        ``T_world_tool`` with the tool's z (the camera's optical axis, in the bundled cell)
        along world -z and its x along world -x, as in the scene's ``start``; solve it for
        the joints with :func:`~dvc_pin.kinematics.solve_ik` on :attr:`tool_frame`.
        """
        point = np.asarray(target, dtype=float).reshape(3)
        return pin.SE3(np.diag([-1.0, 1.0, -1.0]), point)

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

    def __reduce__(self) -> tuple[Any, tuple[str]]:
        # coal geometries do not pickle; a file-backed scene reloads
        if self.path is None:
            raise SceneError(f"scene {self.name!r} was built in code and cannot be pickled")
        from dvc_pin.scene.loader import load_scene

        return (load_scene, (str(self.path),))

    def __repr__(self) -> str:
        return (
            f"Scene({self.name!r}, robot={self.robot.name!r}, "
            f"obstacles={[o.name for o in self.obstacles]}, targets={list(self.targets)})"
        )
