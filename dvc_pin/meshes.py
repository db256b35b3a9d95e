"""Mesh files read with trimesh, part by part, and the check of the triangles coal read.

A mesh file holds several parts (a Collada file has one per material: the UR arms'
joint housings and their caps, for one), each with its own vertex buffer and a node
transform. :func:`mesh_parts` reads them with trimesh and keeps them apart: each part
comes back with its own vertices (node transform and the file's unit applied) and
faces indexing those vertices only, so no index of one part can point into another's
vertices. The viewer draws these parts; the collision check uses them where coal's
reading is wrong.

coal 3.0's assimp loader numbers the triangles of every mesh after the first in a node
from the node's first vertex, not from that mesh's own first vertex. Its vertices are
right, but the faces of those meshes join vertices of the wrong part (the UR5's visual
``base.dae`` and ``wrist*.dae``: only 76–93 % of coal's triangles are triangles of the
file). A single-part file (an STL, or a Collada file with one mesh per node) is read
correctly by both. :func:`checked_mesh` compares coal's triangles of a file with
trimesh's and, where they differ, rebuilds the mesh from trimesh's triangles, so that a
certified distance is a distance to the geometry the file describes.
"""

from __future__ import annotations

import hashlib
from functools import lru_cache
from pathlib import Path
from typing import Any

import coal
import numpy as np

from dvc_pin.errors import BadParameterError, GeometryError, MissingPackageError
from dvc_pin.shapes import mesh_arrays

__all__ = ["MeshPart", "checked_mesh", "file_triangles", "mesh_parts", "same_triangles"]

MeshPart = tuple[np.ndarray, np.ndarray]  # ((V, 3) float32 vertices [m], (F, 3) int32 faces)

_MATCH_TOL = 1e-6  # vertices closer than this fraction of the mesh's size are one corner


def mesh_parts(path: str | Path) -> list[MeshPart]:
    """The parts of the mesh file at ``path``, each with its own vertex buffer.

    Args:
        path: a mesh file trimesh reads (DAE, STL, OBJ, PLY, glTF, ...).

    Returns:
        One ``(vertices, faces)`` per part with at least one triangle, in the file's
        frame (node transforms applied, in metres as the file's unit says); faces
        index that part's vertices, ``0 <= faces < len(vertices)``.

    Raises:
        MissingPackageError: the file is Collada and pycollada (trimesh's reader for
            it) is missing.
        BadParameterError: the file cannot be read or has no triangles.
    """
    return [(v.astype(np.float32), f) for v, f in _read_parts(Path(path))]


def _read_parts(path: Path) -> list[tuple[np.ndarray, np.ndarray]]:
    """:func:`mesh_parts` in float64."""
    import trimesh

    try:
        scene: Any = trimesh.load(str(path), force="scene")
    except (ImportError, ModuleNotFoundError) as exc:
        raise MissingPackageError("pycollada", f"to read the mesh {path.name} ({exc})") from None
    except Exception as exc:  # trimesh raises many kinds on bad files
        raise BadParameterError(f"cannot read the mesh file {path}: {exc}") from None
    parts = []
    for node in scene.graph.nodes_geometry:
        T_file_node, name = scene.graph[node]
        mesh = scene.geometry.get(name)
        if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
            continue
        vertices = np.asarray(mesh.vertices, dtype=float) @ T_file_node[:3, :3].T + T_file_node[:3, 3]
        parts.append((vertices, np.asarray(mesh.faces, dtype=np.int32)))
    if not parts:
        raise BadParameterError(f"the mesh file {path} has no triangles")
    return parts


def file_triangles(path: str | Path, scale: Any = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """All triangles of a mesh file as trimesh reads it: ``(vertices (N, 3), faces (M, 3))``.

    The parts of :func:`mesh_parts` one after the other (each part's faces shifted by
    the vertices before it), in float64, vertices multiplied by ``scale`` (a number or
    ``(3,)`` factors). Read once per file content and scale (the result is cached by
    the sha256 of the file's bytes), and returned as read-only arrays.

    Raises:
        MissingPackageError, BadParameterError: as :func:`mesh_parts`.
    """
    path = Path(path)
    return _file_triangles(_digest(path), _scale(scale), str(path))


def _digest(path: Path) -> str:
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError as exc:
        raise BadParameterError(f"cannot read the mesh file {path}: {exc}") from None


def _scale(scale: Any) -> tuple[float, float, float]:
    x, y, z = np.broadcast_to(np.asarray(scale, dtype=float), (3,))
    return float(x), float(y), float(z)


@lru_cache(maxsize=256)
def _file_triangles(digest: str, scale: tuple[float, float, float], path: str):
    parts = _read_parts(Path(path))
    offsets = np.cumsum([0] + [len(v) for v, _ in parts[:-1]])
    vertices = np.vstack([v for v, _ in parts]) * np.asarray(scale)
    faces = np.vstack([f.astype(np.int64) + o for (_, f), o in zip(parts, offsets, strict=True)])
    vertices.flags.writeable = False
    faces.flags.writeable = False
    return vertices, faces


def _corner_ids(reference: np.ndarray, points: np.ndarray, tol: float) -> np.ndarray | None:
    """For each point, the smallest index of a ``reference`` vertex within ``tol``; None if one has none."""
    from scipy.spatial import cKDTree

    tree = cKDTree(reference)
    canonical = np.array([min(hits) for hits in tree.query_ball_point(reference, tol)], dtype=np.int64)
    distance, nearest = tree.query(points)
    if len(points) and float(np.max(distance)) > tol:
        return None
    return canonical[nearest]


def _triangle_keys(ids: np.ndarray) -> set[tuple[int, int, int]]:
    """Triangles (rows of corner ids) as sorted triples, the degenerate ones (a repeated corner) left out."""
    tri = np.sort(ids, axis=1)
    keep = (tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2])
    return set(map(tuple, tri[keep].tolist()))


def same_triangles(vertices_a: np.ndarray, faces_a: np.ndarray,
                   vertices_b: np.ndarray, faces_b: np.ndarray) -> bool:
    """Whether two meshes have the same triangles, compared as triples of corner positions.

    Vertex numbering, duplicated vertices, the order of the triangles and of their
    corners, repeated triangles and degenerate ones (two corners at one position) do not
    count. Two corners are one position when closer than ``1e-6`` times the size of
    ``a``'s bounding box (float32 files read by two parsers differ by about 1e-7).
    """
    va = np.asarray(vertices_a, dtype=float).reshape(-1, 3)
    vb = np.asarray(vertices_b, dtype=float).reshape(-1, 3)
    if len(va) == 0 or len(vb) == 0:
        return len(va) == len(vb)
    tol = _MATCH_TOL * max(float(np.linalg.norm(np.ptp(va, axis=0))), 1e-6)
    ids_a = _corner_ids(va, va, tol)
    ids_b = _corner_ids(va, vb, tol)
    if ids_a is None or ids_b is None:
        return False
    # every vertex of a must be a vertex of b too (ids of a's corners map a onto itself)
    if _corner_ids(vb, va, tol) is None:
        return False
    return _triangle_keys(ids_a[np.asarray(faces_a)]) == _triangle_keys(ids_b[np.asarray(faces_b)])


def _bvh(vertices: np.ndarray, faces: np.ndarray) -> Any:
    mesh = coal.BVHModelOBBRSS()
    mesh.beginModel(len(faces), len(vertices))
    mesh.addVertices(np.asarray(vertices, dtype=float))
    mesh.addTriangles(np.asarray(faces, dtype=np.int64))
    mesh.endModel()
    return mesh


def checked_mesh(geometry: Any, path: str | Path, scale: Any, where: str) -> tuple[Any, bool]:
    """Coal's mesh of a file if its triangles are the file's, else the mesh rebuilt from the file.

    The file is read again with trimesh (:func:`file_triangles`, ``scale`` applied as
    Pinocchio applies the URDF's mesh scale) and its triangles compared with coal's
    (:func:`same_triangles`). Where they differ (coal's multi-mesh Collada numbering,
    see the module docs), a ``BVHModelOBBRSS`` of trimesh's triangles replaces coal's.
    Both have the same vertices, so a convex hull of either is the same hull; only the
    exact (BVH) distances change, to distances to the file's real surface.

    Args:
        geometry: the coal BVH mesh loaded from ``path``.
        path: the mesh file.
        scale: the mesh scale (a number or ``(3,)`` factors).
        where: what the mesh is, for the error (``"the collision mesh x.dae of link y"``).

    Returns:
        ``(geometry, rebuilt)``: the mesh to use and whether it was rebuilt.

    Raises:
        GeometryError: trimesh cannot read the file, so coal's triangles cannot be
            confirmed.
    """
    coal_vertices = np.array(geometry.vertices(), dtype=float).reshape(-1, 3)
    try:
        key = (_digest(Path(path)), _scale(scale), int(geometry.num_tris),
               hashlib.sha256(coal_vertices.tobytes()).hexdigest())
        if key not in _VERDICTS:
            vertices, faces = file_triangles(path, scale)
            _VERDICTS[key] = same_triangles(vertices, faces, coal_vertices, mesh_arrays(geometry)[1])
    except (BadParameterError, MissingPackageError) as exc:
        raise GeometryError(f"{where}: its triangles cannot be checked, trimesh cannot read "
                            f"{path} ({exc})") from None
    if _VERDICTS[key]:
        return geometry, False
    return _bvh(*file_triangles(path, scale)), True


# Whether coal's mesh of a file is the file's, by (file sha256, scale, coal's triangle
# count, sha256 of coal's vertices): coal reads a given file the same way every time.
_VERDICTS: dict[tuple[str, tuple[float, float, float], int, str], bool] = {}
