"""Scenes: a robot placed in a world of obstacles, with its camera, tool, targets.

A scene is a YAML file. :func:`load_scene` reads it, checks every key (an error names
the bad key and its line) and returns a :class:`Scene`. Example, every key shown::

    name: bin_picking            # optional, defaults to the file's stem
    robot: irb6600               # a name load_robot knows, or a URDF path (relative to this file)
    base: {xyz: [0, 0, 0], rpy: [0, 0, 0]}      # T_world_base, optional (identity)
    camera: {name: camera, parent: tool0, xyz: [0, 0, 0], rpy: [0, 0, 0]}
    tool: {name: tool, parent: camera, xyz: [0, 0, 0.1], rpy: [0, 0, 0]}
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
- The camera and the tool become frames of ``scene.robot``. Without a ``camera`` key
  the camera frame is ``tool0`` itself (the paper's camera); without ``tool`` there is
  no tool frame (``tool_frame`` is the camera frame).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import coal
import numpy as np
import pinocchio as pin
import yaml

from dvc_pin._resources import data_dir
from dvc_pin.errors import DvcPinError, SceneError
from dvc_pin.kinematics import Robot, load_robot

__all__ = ["Obstacle", "SamplingVolume", "Scene", "known_scenes", "load_scene"]

KINDS = ("box", "cylinder", "capsule", "sphere", "halfspace", "mesh")
_SHAPE_KEYS = (*KINDS, "bin")
_DEFAULT_COLOR = (0.55, 0.55, 0.6, 1.0)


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
    size: dict
    placement: pin.SE3
    geometry: Any
    color: tuple[float, float, float, float] = _DEFAULT_COLOR

    def __post_init__(self):
        if self.kind not in KINDS:
            raise SceneError(f"obstacle {self.name!r}: kind {self.kind!r} is not one of {KINDS}")


@dataclass(frozen=True)
class SamplingVolume:
    """An axis-aligned box of the world frame in which the tool may be sampled [m]."""

    lower: np.ndarray
    upper: np.ndarray

    def __post_init__(self):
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
    """A loaded scene (see the module docstring for the file format).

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

    def obstacle(self, name: str) -> Obstacle:
        """The obstacle called ``name``."""
        for obstacle in self.obstacles:
            if obstacle.name == name:
                return obstacle
        raise SceneError(
            f"scene {self.name!r} has no obstacle {name!r}; it has "
            f"{', '.join(o.name for o in self.obstacles) or 'none'}"
        )

    def __reduce__(self):  # coal geometries do not pickle; a file-backed scene reloads
        if self.path is None:
            raise SceneError(f"scene {self.name!r} was built in code and cannot be pickled")
        return (load_scene, (str(self.path),))

    def __repr__(self) -> str:
        return (
            f"Scene({self.name!r}, robot={self.robot.name!r}, "
            f"obstacles={[o.name for o in self.obstacles]}, targets={list(self.targets)})"
        )


# ------------------------------------------------------------------ YAML reading
class _Reader:
    """Walks PyYAML's node tree so that every error can name the line of the bad key."""

    def __init__(self, text: str, path: Path):
        self.path = path
        self._loader = yaml.SafeLoader(text)
        try:
            self.root = self._loader.get_single_node()
        except yaml.YAMLError as exc:
            raise SceneError(f"{path}: not valid YAML: {exc}") from None
        finally:
            self._loader.dispose()
        if self.root is None:
            raise SceneError(f"{path}: the file is empty")

    def error(self, node: yaml.Node, message: str) -> SceneError:
        line = node.start_mark.line + 1 if node is not None else "?"
        return SceneError(f"{self.path}:{line}: {message}")

    def value(self, node: yaml.Node) -> Any:
        return self._loader.construct_object(node, deep=True)

    def mapping(
        self,
        node: yaml.Node,
        where: str,
        *,
        required: tuple[str, ...] = (),
        optional: tuple[str, ...] = (),
    ) -> dict[str, tuple[yaml.Node, yaml.Node]]:
        if not isinstance(node, yaml.MappingNode):
            raise self.error(node, f"{where} must be a mapping (key: value)")
        out: dict[str, tuple[yaml.Node, yaml.Node]] = {}
        allowed = (*required, *optional)
        for key_node, value_node in node.value:
            key = self.value(key_node)
            if not isinstance(key, str):
                raise self.error(key_node, f"{where}: keys must be strings, got {key!r}")
            if key in out:
                raise self.error(key_node, f"{where}: key {key!r} is given twice")
            if allowed and key not in allowed:
                raise self.error(
                    key_node, f"{where}: unknown key {key!r}; allowed keys are {', '.join(allowed)}"
                )
            out[key] = (key_node, value_node)
        for key in required:
            if key not in out:
                raise self.error(node, f"{where}: missing key {key!r}")
        return out

    def number(self, node: yaml.Node, where: str, *, positive=False, nonnegative=False) -> float:
        value = self.value(node)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
            raise self.error(node, f"{where} must be a finite number, got {value!r}")
        if positive and value <= 0:
            raise self.error(node, f"{where} must be positive, got {value!r}")
        if nonnegative and value < 0:
            raise self.error(node, f"{where} must not be negative, got {value!r}")
        return float(value)

    def vector(self, node: yaml.Node, where: str, n: int | None = 3, *, positive=False) -> np.ndarray:
        if not isinstance(node, yaml.SequenceNode):
            raise self.error(node, f"{where} must be a list of {n or 'some'} numbers")
        if n is not None and len(node.value) != n:
            raise self.error(node, f"{where} must have {n} numbers, got {len(node.value)}")
        return np.array(
            [self.number(v, f"{where}[{i}]", positive=positive) for i, v in enumerate(node.value)]
        )

    def string(self, node: yaml.Node, where: str) -> str:
        value = self.value(node)
        if not isinstance(value, str) or not value:
            raise self.error(node, f"{where} must be a non-empty string, got {value!r}")
        return value

    def boolean(self, node: yaml.Node, where: str) -> bool:
        value = self.value(node)
        if not isinstance(value, bool):
            raise self.error(node, f"{where} must be true or false, got {value!r}")
        return value

    def pose(self, keys: dict, where: str) -> pin.SE3:
        xyz = self.vector(keys["xyz"][1], f"{where}.xyz") if "xyz" in keys else np.zeros(3)
        rpy = self.vector(keys["rpy"][1], f"{where}.rpy") if "rpy" in keys else np.zeros(3)
        return pin.SE3(pin.rpy.rpyToMatrix(*rpy), xyz)


# ---------------------------------------------------------------- shape building
def _mesh_geometry(path: Path, scale: np.ndarray, as_: str):
    import trimesh

    try:
        mesh = trimesh.load(str(path), force="mesh")
    except Exception as exc:  # trimesh raises many kinds on bad files
        raise SceneError(f"cannot read mesh {path}: {exc}") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise SceneError(f"mesh {path} has no triangles")
    vertices = np.asarray(mesh.vertices, dtype=float) * scale
    faces = np.asarray(mesh.faces, dtype=int)
    if as_ == "convex":
        hull = trimesh.Trimesh(vertices, faces, process=False).convex_hull
        vertices, faces = np.asarray(hull.vertices, dtype=float), np.asarray(hull.faces, dtype=int)
    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(len(faces), len(vertices))
    bvh.addVertices(vertices)
    bvh.addTriangles(faces)
    bvh.endModel()
    if as_ == "convex":
        bvh.buildConvexHull(True, "Qt")
        return bvh.convex
    return bvh


def _bin_parts(name: str, inner: np.ndarray, t: float, floor: bool, T: pin.SE3, color):
    """Boxes (name, size, T_world_box) of a bin whose outer bottom centre is at ``T``."""
    ix, iy, depth = inner
    height = depth + t
    ox, oy = ix + 2 * t, iy + 2 * t
    parts = []
    if floor:
        parts.append(("floor", (ox, oy, t), (0.0, 0.0, t / 2)))
    parts += [
        ("wall_x-", (t, oy, height), (-(ix + t) / 2, 0.0, height / 2)),
        ("wall_x+", (t, oy, height), ((ix + t) / 2, 0.0, height / 2)),
        ("wall_y-", (ix, t, height), (0.0, -(iy + t) / 2, height / 2)),
        ("wall_y+", (ix, t, height), (0.0, (iy + t) / 2, height / 2)),
    ]
    out = []
    for part, size, centre in parts:
        placement = T * pin.SE3(np.eye(3), np.array(centre))
        out.append(
            Obstacle(f"{name}/{part}", "box", {"size": tuple(size)}, placement, coal.Box(*size), color)
        )
    return out


def _read_obstacle(reader: _Reader, node: yaml.Node, index: int, base_dir: Path) -> list[Obstacle]:
    where = f"obstacles[{index}]"
    keys = reader.mapping(node, where)
    if "name" not in keys:
        raise reader.error(node, f"{where}: missing key 'name'")
    name = reader.string(keys["name"][1], f"{where}.name")
    where = f"obstacle {name!r}"
    keys = reader.mapping(node, where, optional=("name", *_SHAPE_KEYS, "xyz", "rpy", "color"))
    shapes = [k for k in _SHAPE_KEYS if k in keys]
    if len(shapes) != 1:
        raise reader.error(
            node,
            f"{where}: give exactly one shape key among {', '.join(_SHAPE_KEYS)}"
            + (f" (found {', '.join(shapes)})" if shapes else ""),
        )
    kind = shapes[0]
    placement = reader.pose(keys, where)
    color = _DEFAULT_COLOR
    if "color" in keys:
        rgba = reader.vector(keys["color"][1], f"{where}.color", 4)
        if np.any(rgba < 0) or np.any(rgba > 1):
            raise reader.error(keys["color"][1], f"{where}.color: values must lie in [0, 1]")
        color = tuple(float(c) for c in rgba)
    shape_node = keys[kind][1]
    w = f"{where}.{kind}"
    if kind == "box":
        p = reader.mapping(shape_node, w, required=("size",))
        size = reader.vector(p["size"][1], f"{w}.size", positive=True)
        return [Obstacle(name, kind, {"size": tuple(size)}, placement, coal.Box(*size), color)]
    if kind in ("cylinder", "capsule"):
        p = reader.mapping(shape_node, w, required=("radius", "length"))
        radius = reader.number(p["radius"][1], f"{w}.radius", positive=True)
        length = reader.number(p["length"][1], f"{w}.length", positive=True)
        geometry = (coal.Cylinder if kind == "cylinder" else coal.Capsule)(radius, length)
        return [Obstacle(name, kind, {"radius": radius, "length": length}, placement, geometry, color)]
    if kind == "sphere":
        p = reader.mapping(shape_node, w, required=("radius",))
        radius = reader.number(p["radius"][1], f"{w}.radius", positive=True)
        return [Obstacle(name, kind, {"radius": radius}, placement, coal.Sphere(radius), color)]
    if kind == "halfspace":
        p = reader.mapping(shape_node, w, optional=("normal", "offset"))
        normal = reader.vector(p["normal"][1], f"{w}.normal") if "normal" in p else np.array([0, 0, 1.0])
        if np.linalg.norm(normal) < 1e-9:
            raise reader.error(p["normal"][1], f"{w}.normal must not be zero")
        normal = normal / np.linalg.norm(normal)
        offset = reader.number(p["offset"][1], f"{w}.offset") if "offset" in p else 0.0
        geometry = coal.Halfspace(normal, offset)
        return [Obstacle(name, kind, {"normal": tuple(normal), "offset": offset}, placement, geometry, color)]
    if kind == "mesh":
        p = reader.mapping(shape_node, w, required=("file",), optional=("scale", "as"))
        file = base_dir / reader.string(p["file"][1], f"{w}.file")
        if not file.is_file():
            raise reader.error(p["file"][1], f"{w}.file: {file} does not exist")
        scale = np.ones(3)
        if "scale" in p:
            scale_node = p["scale"][1]
            if isinstance(scale_node, yaml.SequenceNode):
                scale = reader.vector(scale_node, f"{w}.scale", positive=True)
            else:
                scale = np.full(3, reader.number(scale_node, f"{w}.scale", positive=True))
        as_ = reader.string(p["as"][1], f"{w}.as") if "as" in p else "convex"
        if as_ not in ("convex", "bvh"):
            raise reader.error(p["as"][1], f"{w}.as must be 'convex' or 'bvh', got {as_!r}")
        try:
            geometry = _mesh_geometry(file, scale, as_)
        except SceneError as exc:
            raise reader.error(p["file"][1], str(exc)) from None
        size = {"file": str(file), "scale": tuple(scale), "as": as_}
        return [Obstacle(name, kind, size, placement, geometry, color)]
    # bin shorthand
    p = reader.mapping(shape_node, w, required=("inner_size", "wall_thickness"), optional=("floor",))
    inner = reader.vector(p["inner_size"][1], f"{w}.inner_size", positive=True)
    thickness = reader.number(p["wall_thickness"][1], f"{w}.wall_thickness", positive=True)
    floor = reader.boolean(p["floor"][1], f"{w}.floor") if "floor" in p else True
    return _bin_parts(name, inner, thickness, floor, placement, color)


def _place_base(robot: Robot, T_world_base: pin.SE3) -> None:
    """Move the robot's base to ``T_world_base``: root joints, base frames and geometry."""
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


def _add_frame(
    reader: _Reader, robot: Robot, node: yaml.Node, key: str, default_name: str, default_parent: str
) -> str:
    """Add the camera or tool frame; naming an existing frame with no offset reuses it."""
    keys = reader.mapping(node, key, optional=("name", "parent", "xyz", "rpy"))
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
        return name
    robot.add_frame(name, parent, placement)
    return name


def known_scenes() -> list[str]:
    """Names of the bundled scenes :func:`load_scene` accepts."""
    return sorted(p.stem for p in data_dir("scenes").glob("*.yaml"))


def load_scene(name_or_path: str | Path) -> Scene:
    """Load a scene by bundled name (``"bin_picking"``) or from a YAML file.

    Raises:
        SceneError: a missing file, bad YAML, an unknown or missing key, a bad value,
            an unknown robot (each message names the key and its line).
    """
    key = str(name_or_path)
    path = Path(name_or_path).expanduser()
    if not path.is_file():
        bundled = data_dir("scenes") / f"{key}.yaml"
        if isinstance(name_or_path, str) and bundled.is_file():
            path = bundled
        else:
            raise SceneError(
                f"no scene {key!r}: not a file, and the bundled scenes are {', '.join(known_scenes())}"
            )
    path = path.resolve()
    text = path.read_text()
    reader = _Reader(text, path)
    top = reader.mapping(
        reader.root,
        "scene",
        required=("robot",),
        optional=(
            "name",
            "base",
            "camera",
            "tool",
            "targets",
            "sampling_volume",
            "configurations",
            "obstacles",
        ),
    )
    name = reader.string(top["name"][1], "name") if "name" in top else path.stem
    robot_node = top["robot"][1]
    robot_name = reader.string(robot_node, "robot")
    robot_ref: str | Path = robot_name
    if robot_name.endswith((".urdf", ".xml")):
        robot_ref = path.parent / robot_name
    try:
        robot = load_robot(robot_ref)
    except DvcPinError as exc:
        raise reader.error(robot_node, f"robot: {exc}") from None
    base = pin.SE3.Identity()
    if "base" in top:
        base = reader.pose(reader.mapping(top["base"][1], "base", optional=("xyz", "rpy")), "base")
        _place_base(robot, base)
    camera_frame = "tool0" if robot.model.existFrame("tool0") else robot.frame_names[-1]
    if "camera" in top:
        camera_frame = _add_frame(reader, robot, top["camera"][1], "camera", "camera", camera_frame)
    tool_frame = camera_frame
    if "tool" in top:
        tool_frame = _add_frame(reader, robot, top["tool"][1], "tool", "tool", camera_frame)

    targets: dict[str, np.ndarray] = {}
    if "targets" in top:
        for tname, (_, vnode) in reader.mapping(top["targets"][1], "targets").items():
            targets[tname] = reader.vector(vnode, f"targets.{tname}")

    volume = None
    if "sampling_volume" in top:
        vnode = top["sampling_volume"][1]
        v = reader.mapping(vnode, "sampling_volume", required=("lower", "upper"))
        lower = reader.vector(v["lower"][1], "sampling_volume.lower")
        upper = reader.vector(v["upper"][1], "sampling_volume.upper")
        if np.any(lower > upper):
            raise reader.error(vnode, f"sampling_volume: lower {lower} must be <= upper {upper}")
        volume = SamplingVolume(lower, upper)

    configurations: dict[str, np.ndarray] = {}
    if "configurations" in top:
        for cname, (_, cnode) in reader.mapping(top["configurations"][1], "configurations").items():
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

    obstacles: list[Obstacle] = []
    if "obstacles" in top:
        onode = top["obstacles"][1]
        if not isinstance(onode, yaml.SequenceNode):
            raise reader.error(onode, "obstacles must be a list")
        seen: dict[str, int] = {}
        for i, node in enumerate(onode.value):
            for obstacle in _read_obstacle(reader, node, i, path.parent):
                if obstacle.name in seen:
                    raise reader.error(
                        node,
                        f"obstacle name {obstacle.name!r} is used twice "
                        f"(first on line {seen[obstacle.name]})",
                    )
                seen[obstacle.name] = node.start_mark.line + 1
                obstacles.append(obstacle)

    digest = hashlib.sha256(text.encode())
    if robot.urdf_path is not None and Path(robot.urdf_path).is_file():
        digest.update(Path(robot.urdf_path).read_bytes())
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
        checksum=digest.hexdigest(),
    )
