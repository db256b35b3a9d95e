"""The scene file format, and :func:`load_scene`, which reads it into a :class:`~dvc_pin.scene.Scene`.

A scene is a YAML file. :func:`load_scene` reads it, checks every key (an error names
the bad key and its line) and returns a :class:`Scene`. The file must be plain YAML data
of at most 1 MiB of UTF-8: no anchors or aliases, no tags, at most 24 levels of nesting
(:mod:`dvc_pin.scene._yaml` says why). Example, every key shown::

    name: bin_picking            # optional, defaults to the file's stem
    robot: irb6600               # a name load_robot knows, or a URDF path (relative to this file)
    base: {xyz: [0, 0, 0], rpy: [0, 0, 0]}      # T_world_base, optional (identity)
    camera: {name: camera, parent: tool0, xyz: [0, 0, 0], rpy: [0, 0, 0]}
    tool:                        # geometry: shapes fixed to the frame (also under camera)
      name: tool
      parent: camera
      xyz: [0, 0, 0.1]
      geometry:
        - {name: shaft, cylinder: {radius: 0.015, length: 0.1}, xyz: [0, 0, -0.05]}
      touch_links: [link_4]      # links its geometry may touch (self-collision pairs not checked)
    pick: {approach: 0.02}       # Scene.pick_pose stops the tool this far above a target [m]
    targets:                     # named points, world frame [m]
      pick: [1.8, 0.1, 0.15]
    sampling_volume: {lower: [1.1, -0.7, 0.2], upper: [2.5, 0.7, 1.6]}  # tool positions, world
    configurations:              # named joint configurations [rad]
      start: [0, 0.3, 0, 0, 1.2, 0]
    obstacles:
      - name: floor
        halfspace: {normal: [0, 0, 1], offset: 0}   # the points x with normal·x <= offset
      - name: crate
        box: {size: [0.4, 0.3, 0.2]}                # full side lengths, centred on the pose
        xyz: [1.0, 0.5, 0.1]
        rpy: [0, 0, 0.3]
        color: [0.6, 0.4, 0.2, 1.0]                 # optional rgba
      - {name: pole, cylinder: {radius: 0.05, length: 1.0}, xyz: [0, 1, 0.5]}  # axis = local z
      - {name: rail, capsule: {radius: 0.05, length: 1.0}, xyz: [0, -1, 0.5]}  # segment length
      - {name: ball, sphere: {radius: 0.1}, xyz: [1, 1, 1]}
      - name: part
        mesh: {file: meshes/part.stl, scale: 1.0, as: convex}  # as: convex (hull) or bvh
        xyz: [1, 0, 0]
      - name: bin                                  # shorthand: a floor slab and four walls
        bin: {inner_size: [1.0, 0.8, 0.5], wall_thickness: 0.03, floor: true}
        xyz: [1.8, 0, 0]                           # centre of the bin's outer bottom face

Conventions:

- The world frame is Pinocchio's world frame: the robot's base is placed at ``base``
  (the model's root joints, frames and base-attached geometry are moved by it), so
  every pose, target and configuration of the scene lives in one frame. In the
  bundled ``bin_picking`` the base is the world origin, as in the paper.
- ``xyz`` [m] and ``rpy`` [rad, roll-pitch-yaw about fixed x, y, z] give each
  obstacle's pose ``T_world_obstacle``; shapes are centred on it (a cylinder's and a
  capsule's axis is the local z).
- A ``bin`` expands to obstacles ``<name>/floor`` (when ``floor`` is true) and
  ``<name>/wall_x-``, ``<name>/wall_x+``, ``<name>/wall_y-``, ``<name>/wall_y+``
  (boxes). ``inner_size`` is the free inside (x, y, depth); walls rise from the
  bin's bottom face to ``depth + wall_thickness`` so the inside depth is ``depth``
  above the floor slab.
- A mesh is loaded with trimesh (STL, OBJ, DAE, …). ``as: convex`` (default) uses
  its convex hull: a solid that encloses the mesh, so checking against it is
  conservative and coal's GJK on it is fast. ``as: bvh`` keeps the triangles: a
  *surface*, which something wholly inside it does not touch.
- A ``geometry`` list under ``camera`` or ``tool`` fixes shapes (box, cylinder,
  capsule, sphere, mesh; ``xyz``/``rpy`` relative to that frame) to the robot: they
  become collision geometries ``<frame>/<name>`` on the frame's parent joint
  (:mod:`dvc_pin.scene.attached`), checked against the obstacles and, with
  self-collision, against the links that are not on the same or an adjacent body.
- ``touch_links`` under ``camera`` or ``tool``: links the frame's geometry may touch;
  those self-collision pairs are not checked (``Scene.allowed_contacts``, added to the
  robot's SRDF pairs by the collision checker, as MoveIt's touch links).
- ``pick.approach`` [m, >= 0, default 0]: :meth:`Scene.pick_pose` puts the tool frame
  this far above the target (along world +z), so a tool that has geometry stops short
  of the surface the target lies on instead of being driven into it.
- The camera and the tool become frames of ``scene.robot``. Without a ``camera`` key
  the camera frame is ``tool0`` itself (the paper's camera); without ``tool`` there is
  no tool frame (``tool_frame`` is the camera frame).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import yaml

from dvc_pin._resources import data_dir
from dvc_pin.errors import DvcPinError
from dvc_pin.kinematics import Robot, load_robot
from dvc_pin.scene._yaml import Reader, find_scene_file, read_scene_text
from dvc_pin.scene.attached import attach_geometry, read_attached
from dvc_pin.scene.model import Obstacle, SamplingVolume, Scene
from dvc_pin.scene.shapes import read_obstacle
from dvc_pin.shapes import check_placement

__all__ = ["known_scenes", "load_scene"]

_TOP_KEYS = (
    "name", "base", "camera", "tool", "pick", "targets", "sampling_volume", "configurations", "obstacles",
)


def known_scenes() -> list[str]:
    """Names of the bundled scenes :func:`load_scene` accepts."""
    return sorted(p.stem for p in data_dir("scenes").glob("*.yaml"))


def load_scene(name_or_path: str | Path) -> Scene:
    """Load a scene by bundled name (``"bin_picking"``) or from a YAML file.

    Raises:
        SceneError: a missing file, bad YAML, an unknown or missing key, a bad value,
            an unknown robot (each message names the key and its line).
    """
    path = _find(name_or_path)
    text = read_scene_text(path)
    reader = Reader(text, path)
    top = reader.mapping(reader.root, "scene", required=("robot",), optional=_TOP_KEYS)
    name = reader.string(top["name"][1], "name") if "name" in top else path.stem
    robot = _read_robot(reader, top["robot"][1], path.parent)
    base = pin.SE3.Identity()
    if "base" in top:
        base = reader.pose(reader.mapping(top["base"][1], "base", optional=("xyz", "rpy")), "base")
        place_base(robot, base)
    camera_frame = "tool0" if robot.model.existFrame("tool0") else robot.frame_names[-1]
    allowed: set[frozenset[str]] = set()  # touch_links of the camera's and the tool's geometry
    if "camera" in top:
        camera_frame = add_frame(reader, robot, top["camera"][1], "camera", "camera", camera_frame,
                                 path.parent, allowed)
    tool_frame = camera_frame
    if "tool" in top:
        tool_frame = add_frame(reader, robot, top["tool"][1], "tool", "tool", camera_frame,
                               path.parent, allowed)
    approach = 0.0
    if "pick" in top:
        pick = reader.mapping(top["pick"][1], "pick", required=("approach",))
        approach = reader.number(pick["approach"][1], "pick.approach", nonnegative=True)

    targets: dict[str, np.ndarray] = {}
    if "targets" in top:
        for tname, (_, vnode) in reader.mapping(top["targets"][1], "targets").items():
            targets[tname] = reader.vector(vnode, f"targets.{tname}")
    volume = _read_volume(reader, top["sampling_volume"][1]) if "sampling_volume" in top else None
    configurations: dict[str, np.ndarray] = {}
    if "configurations" in top:
        configurations = _read_configurations(reader, top["configurations"][1], robot)
    obstacles = _read_obstacles(reader, top["obstacles"][1], path.parent) if "obstacles" in top else []

    return Scene(
        name=name,
        path=path,
        robot=robot,
        obstacles=tuple(obstacles),
        targets=targets,
        camera_frame=camera_frame,
        tool_frame=tool_frame,
        sampling_volume=volume,
        configurations=configurations,
        base_placement=base,
        pick_approach=approach,
        allowed_contacts=frozenset(allowed),
    )


def _find(name_or_path: str | Path) -> Path:
    """The scene file: ``name_or_path`` if it is a file, else the bundled scene of that name."""
    return find_scene_file(name_or_path, data_dir("scenes"), known_scenes)


def _read_robot(reader: Reader, node: yaml.Node, base_dir: Path) -> Robot:
    """The robot named by ``robot:``: a name :func:`load_robot` knows, or a URDF relative to the file."""
    robot_name = reader.string(node, "robot")
    robot_ref: str | Path = robot_name
    if robot_name.endswith((".urdf", ".xml")):
        robot_ref = base_dir / robot_name
    try:
        return load_robot(robot_ref)
    except DvcPinError as exc:
        raise reader.error(node, f"robot: {exc}") from None


def place_base(robot: Robot, T_world_base: pin.SE3) -> None:
    """Move the robot's base to ``T_world_base``: root joints, base frames and geometry.

    Raises:
        GeometryError: ``T_world_base`` is not a rigid motion (a scaled or mirrored
            rotation, or not finite).
    """
    check_placement(T_world_base, f"{robot.name}'s base placement T_world_base")
    if T_world_base.isIdentity():
        return
    model = robot.model
    for j in range(1, model.njoints):
        if model.parents[j] == 0:
            model.jointPlacements[j] = T_world_base * model.jointPlacements[j]
    for frame in model.frames:
        if frame.parentJoint == 0 and frame.name != "universe":
            frame.placement = T_world_base * frame.placement
    for geometry_model in (robot.collision_model, robot.visual_model):
        for geometry in geometry_model.geometryObjects:
            if geometry.parentJoint == 0:
                geometry.placement = T_world_base * geometry.placement
    robot.data = model.createData()


def add_frame(
    reader: Reader,
    robot: Robot,
    node: yaml.Node,
    key: str,
    default_name: str,
    default_parent: str,
    base_dir: Path | None = None,
    allowed: set[frozenset[str]] | None = None,
) -> str:
    """Add the camera or tool frame and its geometry; naming an existing frame with no offset reuses it.

    Args:
        reader: the file's reader.
        robot: the robot to add the frame to.
        node: the ``camera`` or ``tool`` entry.
        key: ``"camera"`` or ``"tool"`` (named in errors).
        default_name: the frame's name when the entry gives none.
        default_parent: its parent frame when the entry gives none.
        base_dir: the folder relative mesh files of its ``geometry`` are found from
            (:mod:`dvc_pin.scene.attached`).
        allowed: receives ``{frame, link}`` for each link of its ``touch_links``.

    Returns:
        The frame's name.
    """
    keys = reader.mapping(node, key, optional=("name", "parent", "xyz", "rpy", "geometry", "touch_links"))
    name = reader.string(keys["name"][1], f"{key}.name") if "name" in keys else default_name
    parent = reader.string(keys["parent"][1], f"{key}.parent") if "parent" in keys else default_parent
    if not robot.model.existFrame(parent):
        raise reader.error(
            keys["parent"][1] if "parent" in keys else node,
            f"{key}.parent: the robot has no frame {parent!r}; it has {', '.join(robot.frame_names)}",
        )
    placement = reader.pose(keys, key)
    if robot.model.existFrame(name):
        if "xyz" in keys or "rpy" in keys or "parent" in keys:
            raise reader.error(node, f"{key}.name: the robot already has a frame {name!r}")
    else:
        robot.add_frame(name, parent, placement)
    if "geometry" in keys:
        items = read_attached(reader, keys["geometry"][1], key, base_dir or Path.cwd())
        for item_name, T_frame_geometry, geometry, color in items:
            try:
                attach_geometry(robot, name, f"{name}/{item_name}", T_frame_geometry, geometry, color)
            except DvcPinError as exc:
                raise reader.error(keys["geometry"][1], f"{key}.geometry: {exc}") from None
    if "touch_links" in keys:
        links_node = keys["touch_links"][1]
        if not isinstance(links_node, yaml.SequenceNode):
            raise reader.error(links_node, f"{key}.touch_links must be a list of link names")
        for i, link_node in enumerate(links_node.value):
            link = reader.string(link_node, f"{key}.touch_links[{i}]")
            if not robot.model.existFrame(link):
                raise reader.error(link_node, f"{key}.touch_links: the robot has no link {link!r}; "
                                              f"it has {', '.join(robot.frame_names)}")
            if allowed is not None:
                allowed.add(frozenset((name, link)))
    return name


def _read_volume(reader: Reader, node: yaml.Node) -> SamplingVolume:
    v = reader.mapping(node, "sampling_volume", required=("lower", "upper"))
    lower = reader.vector(v["lower"][1], "sampling_volume.lower")
    upper = reader.vector(v["upper"][1], "sampling_volume.upper")
    if np.any(lower > upper):
        raise reader.error(node, f"sampling_volume: lower {lower} must be <= upper {upper}")
    return SamplingVolume(lower, upper)


def _read_configurations(reader: Reader, node: yaml.Node, robot: Robot) -> dict[str, np.ndarray]:
    configurations: dict[str, np.ndarray] = {}
    for cname, (_, cnode) in reader.mapping(node, "configurations").items():
        q = reader.vector(cnode, f"configurations.{cname}", robot.nq)
        out = np.flatnonzero((q < robot.lower - 1e-9) | (q > robot.upper + 1e-9))
        if out.size:
            i = int(out[0])
            raise reader.error(
                cnode,
                f"configurations.{cname}: {robot.joint_names[i]} = {q[i]:.6g} is outside "
                f"[{robot.lower[i]:.6g}, {robot.upper[i]:.6g}]",
            )
        configurations[cname] = q
    return configurations


def _read_obstacles(reader: Reader, node: yaml.Node, base_dir: Path) -> list[Obstacle]:
    if not isinstance(node, yaml.SequenceNode):
        raise reader.error(node, "obstacles must be a list")
    obstacles: list[Obstacle] = []
    seen: dict[str, int] = {}
    for i, entry in enumerate(node.value):
        for obstacle in read_obstacle(reader, entry, i, base_dir):
            if obstacle.name in seen:
                raise reader.error(
                    entry,
                    f"obstacle name {obstacle.name!r} is used twice "
                    f"(first on line {seen[obstacle.name]})",
                )
            seen[obstacle.name] = entry.start_mark.line + 1
            obstacles.append(obstacle)
    return obstacles
