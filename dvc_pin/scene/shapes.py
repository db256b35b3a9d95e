"""Obstacles from their entries in a scene file: primitives, meshes and the bin shorthand.

Each shape key of an obstacle (``box``, ``cylinder``, ``capsule``, ``sphere``,
``halfspace``, ``mesh``, ``bin``) has a reader here that checks its parameters and
builds the coal geometry the collision checker uses.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

import coal
import numpy as np
import pinocchio as pin
import yaml

from dvc_pin.errors import BadParameterError, MissingPackageError, SceneError
from dvc_pin.meshes import file_triangles
from dvc_pin.scene._yaml import Reader
from dvc_pin.scene.model import DEFAULT_COLOR, KINDS, Obstacle

__all__ = ["SHAPE_KEYS", "bin_parts", "mesh_geometry", "read_obstacle"]

SHAPE_KEYS = (*KINDS, "bin")

Color = tuple[float, float, float, float]
ShapeReader = Callable[[Reader, yaml.Node, str, Path], tuple[dict[str, Any], Any]]


def mesh_geometry(path: Path, scale: np.ndarray, as_: str) -> Any:
    """The coal geometry of a mesh file: its convex hull (``as_="convex"``) or its triangles (``"bvh"``).

    The file is read with trimesh, part by part (:func:`dvc_pin.meshes.file_triangles`,
    cached by the file's content), never with coal's loader, whose triangles are wrong
    in Collada files with several meshes in a node.

    Args:
        path: the file (any format trimesh reads).
        scale: ``(3,)`` factors applied to the vertices.
        as_: ``"convex"`` or ``"bvh"``.

    Raises:
        SceneError: the file cannot be read or has no triangles.
    """
    import trimesh

    try:
        vertices, faces = (np.array(a) for a in file_triangles(path, scale))
    except (BadParameterError, MissingPackageError) as exc:
        raise SceneError(f"cannot read mesh {path}: {exc}") from None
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


def bin_parts(
    name: str, inner: np.ndarray, t: float, floor: bool, T: pin.SE3, color: Color
) -> list[Obstacle]:
    """Boxes ``<name>/floor`` and ``<name>/wall_{x,y}{-,+}`` of a bin whose outer bottom centre is at ``T``.

    Args:
        name: the bin's name.
        inner: ``(x, y, depth)`` the free inside [m].
        t: the walls' (and the floor slab's) thickness [m].
        floor: whether the bin has a floor slab.
        T: ``T_world_bin``, at the centre of the bin's outer bottom face.
        color: rgba of every part.
    """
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


def read_obstacle(reader: Reader, node: yaml.Node, index: int, base_dir: Path) -> list[Obstacle]:
    """The obstacle(s) of the ``index``-th entry of ``obstacles`` (a bin gives several).

    Args:
        reader: the file's reader.
        node: the entry's node.
        index: its position in the list (named in errors before its name is known).
        base_dir: the folder relative mesh files are found from.

    Raises:
        SceneError: a missing name, not exactly one shape key, an unknown key or a bad
            value (each message names the key and its line).
    """
    where = f"obstacles[{index}]"
    keys = reader.mapping(node, where)
    if "name" not in keys:
        raise reader.error(node, f"{where}: missing key 'name'")
    name = reader.string(keys["name"][1], f"{where}.name")
    where = f"obstacle {name!r}"
    keys = reader.mapping(node, where, optional=("name", *SHAPE_KEYS, "xyz", "rpy", "color"))
    shapes = [k for k in SHAPE_KEYS if k in keys]
    if len(shapes) != 1:
        raise reader.error(
            node,
            f"{where}: give exactly one shape key among {', '.join(SHAPE_KEYS)}"
            + (f" (found {', '.join(shapes)})" if shapes else ""),
        )
    kind = shapes[0]
    placement = reader.pose(keys, where)
    color: Color = DEFAULT_COLOR
    if "color" in keys:
        rgba = reader.vector(keys["color"][1], f"{where}.color", 4)
        if np.any(rgba < 0) or np.any(rgba > 1):
            raise reader.error(keys["color"][1], f"{where}.color: values must lie in [0, 1]")
        r, g, b, a = (float(c) for c in rgba)
        color = (r, g, b, a)
    shape_node = keys[kind][1]
    w = f"{where}.{kind}"
    if kind == "bin":
        return _read_bin(reader, shape_node, w, name, placement, color)
    size, geometry = _SHAPE_READERS[kind](reader, shape_node, w, base_dir)
    return [Obstacle(name, kind, size, placement, geometry, color)]


def _read_box(reader: Reader, node: yaml.Node, w: str, base_dir: Path) -> tuple[dict[str, Any], Any]:
    p = reader.mapping(node, w, required=("size",))
    size = reader.vector(p["size"][1], f"{w}.size", positive=True)
    return {"size": tuple(size)}, coal.Box(*size)


def _read_round(
    reader: Reader, node: yaml.Node, w: str, base_dir: Path, *, shape: Any
) -> tuple[dict[str, Any], Any]:
    """A cylinder or a capsule (``shape``): radius and length, along the local z."""
    p = reader.mapping(node, w, required=("radius", "length"))
    radius = reader.number(p["radius"][1], f"{w}.radius", positive=True)
    length = reader.number(p["length"][1], f"{w}.length", positive=True)
    return {"radius": radius, "length": length}, shape(radius, length)


def _read_sphere(reader: Reader, node: yaml.Node, w: str, base_dir: Path) -> tuple[dict[str, Any], Any]:
    p = reader.mapping(node, w, required=("radius",))
    radius = reader.number(p["radius"][1], f"{w}.radius", positive=True)
    return {"radius": radius}, coal.Sphere(radius)


def _read_halfspace(reader: Reader, node: yaml.Node, w: str, base_dir: Path) -> tuple[dict[str, Any], Any]:
    p = reader.mapping(node, w, optional=("normal", "offset"))
    normal = reader.vector(p["normal"][1], f"{w}.normal") if "normal" in p else np.array([0, 0, 1.0])
    if np.linalg.norm(normal) < 1e-9:
        raise reader.error(p["normal"][1], f"{w}.normal must not be zero")
    normal = normal / np.linalg.norm(normal)
    offset = reader.number(p["offset"][1], f"{w}.offset") if "offset" in p else 0.0
    return {"normal": tuple(normal), "offset": offset}, coal.Halfspace(normal, offset)


def _read_mesh(reader: Reader, node: yaml.Node, w: str, base_dir: Path) -> tuple[dict[str, Any], Any]:
    p = reader.mapping(node, w, required=("file",), optional=("scale", "as"))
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
        geometry = mesh_geometry(file, scale, as_)
    except SceneError as exc:
        raise reader.error(p["file"][1], str(exc)) from None
    return {"file": str(file), "scale": tuple(scale), "as": as_}, geometry


def _read_bin(
    reader: Reader, node: yaml.Node, w: str, name: str, placement: pin.SE3, color: Color
) -> list[Obstacle]:
    p = reader.mapping(node, w, required=("inner_size", "wall_thickness"), optional=("floor",))
    inner = reader.vector(p["inner_size"][1], f"{w}.inner_size", positive=True)
    thickness = reader.number(p["wall_thickness"][1], f"{w}.wall_thickness", positive=True)
    floor = reader.boolean(p["floor"][1], f"{w}.floor") if "floor" in p else True
    return bin_parts(name, inner, thickness, floor, placement, color)


_SHAPE_READERS: dict[str, ShapeReader] = {
    "box": _read_box,
    "cylinder": partial(_read_round, shape=coal.Cylinder),
    "capsule": partial(_read_round, shape=coal.Capsule),
    "sphere": _read_sphere,
    "halfspace": _read_halfspace,
    "mesh": _read_mesh,
}
