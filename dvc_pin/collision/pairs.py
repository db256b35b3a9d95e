"""Which pairs of geometries a collision check looks at, as named predicates.

A checker's geometry model holds the robot's geometries first (indices
``0 … n_robot - 1``) and the scene's obstacles after them. Its channels are pairs
``(a, b)`` of those indices, composed by :func:`collision_pairs`:

- *obstacle pairs* ``(a, obstacle)`` for every robot geometry that :func:`moves`.
  Geometry attached to the universe (the IRB6600's base box standing on the floor) is
  never paired with obstacles: its clearance is a constant of the scene, and the base
  touching the floor is not a collision of the motion;
- with ``self_collision``, *self pairs* ``(a, b)``, ``a < b``, of robot geometries
  that are not on the :func:`same_body`, not on :func:`adjacent_bodies` (joined by one
  joint: they touch by design) and not disabled by the robot's SRDF
  (:func:`disabled_by_srdf`, its ``<disable_collisions>`` read by :func:`read_srdf`).

The channel order is the obstacle pairs (by robot geometry, then obstacle), then the
self pairs in lexicographic order.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Set
from dataclasses import dataclass
from pathlib import Path

import pinocchio as pin

from dvc_pin.errors import BadParameterError

__all__ = [
    "RobotGeometries",
    "adjacent_bodies",
    "collision_pairs",
    "disabled_by_srdf",
    "moves",
    "obstacle_pairs",
    "read_srdf",
    "same_body",
    "self_pairs",
    "srdf_disabled_pairs",
]


@dataclass(frozen=True)
class RobotGeometries:
    """What the pair predicates read of a robot's geometries.

    Attributes:
        joints: the parent joint of each robot geometry (0: the universe).
        links: the link (parent frame) name of each robot geometry.
        parents: the parent joint of each joint of the model.
    """

    joints: tuple[int, ...]
    links: tuple[str, ...]
    parents: tuple[int, ...]

    @classmethod
    def of(cls, model: pin.Model, geometry_model: pin.GeometryModel, n_robot: int) -> RobotGeometries:
        """The first ``n_robot`` geometries of ``geometry_model`` (the robot's) on ``model``."""
        robot = list(geometry_model.geometryObjects)[:n_robot]
        return cls(
            joints=tuple(int(g.parentJoint) for g in robot),
            links=tuple(model.frames[g.parentFrame].name for g in robot),
            parents=tuple(int(p) for p in model.parents),
        )

    @property
    def n_robot(self) -> int:
        """How many robot geometries there are."""
        return len(self.joints)


def moves(geometries: RobotGeometries, a: int) -> bool:
    """Robot geometry ``a`` is moved by a joint (not attached to the universe)."""
    return geometries.joints[a] != 0


def same_body(geometries: RobotGeometries, a: int, b: int) -> bool:
    """Robot geometries ``a`` and ``b`` are attached to the same joint's body."""
    return geometries.joints[a] == geometries.joints[b]


def adjacent_bodies(geometries: RobotGeometries, a: int, b: int) -> bool:
    """The bodies of ``a`` and ``b`` are joined by one joint (one is the other's parent)."""
    ja, jb = geometries.joints[a], geometries.joints[b]
    parents = geometries.parents
    return parents[ja] == jb or parents[jb] == ja


def disabled_by_srdf(geometries: RobotGeometries, a: int, b: int, disabled: Set[frozenset[str]]) -> bool:
    """The links of ``a`` and ``b`` are a pair of ``disabled`` (from :func:`read_srdf`)."""
    return frozenset((geometries.links[a], geometries.links[b])) in disabled


def read_srdf(path: str | Path) -> set[frozenset[str]]:
    """Pairs of link names an SRDF's ``<disable_collisions>`` lists.

    Raises:
        BadParameterError: the file cannot be read or parsed.
    """
    try:
        root = ET.parse(str(path)).getroot()
    except (ET.ParseError, OSError) as exc:
        raise BadParameterError(f"cannot read the SRDF {path}: {exc}") from None
    disabled = set()
    for element in root.iter("disable_collisions"):
        link1, link2 = element.get("link1"), element.get("link2")
        if link1 and link2:
            disabled.add(frozenset((link1, link2)))
    return disabled


def srdf_disabled_pairs(srdf: str | Path | bool | None, robot_srdf: str | Path | None) -> set[frozenset[str]]:
    """The link pairs to skip for a checker's ``srdf`` option.

    Args:
        srdf: an SRDF path; ``None`` or ``True`` for the robot's own; ``False`` for none.
        robot_srdf: the robot's own SRDF (``Robot.srdf_path``), or None.
    """
    if srdf is None or srdf is True:
        srdf = robot_srdf
    if not srdf:
        return set()
    return read_srdf(Path(srdf))


def obstacle_pairs(geometries: RobotGeometries, n_obstacles: int) -> list[tuple[int, int]]:
    """``(a, n_robot + k)`` for every robot geometry ``a`` that moves and obstacle ``k``."""
    n_robot = geometries.n_robot
    return [
        (a, n_robot + k)
        for a in range(n_robot)
        if moves(geometries, a)
        for k in range(n_obstacles)
    ]


def self_pairs(geometries: RobotGeometries, disabled: Set[frozenset[str]]) -> list[tuple[int, int]]:
    """``(a, b)``, ``a < b``: robot geometries on different, non-adjacent bodies, not disabled."""
    n_robot = geometries.n_robot
    return [
        (a, b)
        for a in range(n_robot)
        for b in range(a + 1, n_robot)
        if not (
            same_body(geometries, a, b)
            or adjacent_bodies(geometries, a, b)
            or disabled_by_srdf(geometries, a, b, disabled)
        )
    ]


def collision_pairs(
    geometries: RobotGeometries,
    n_obstacles: int,
    *,
    self_collision: bool,
    disabled: Set[frozenset[str]] = frozenset(),
) -> list[tuple[int, int]]:
    """Every checked pair, in channel order: the obstacle pairs, then the self pairs."""
    pairs = obstacle_pairs(geometries, n_obstacles)
    if self_collision:
        pairs += self_pairs(geometries, disabled)
    return pairs
