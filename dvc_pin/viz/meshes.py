"""The triangles of a mesh file, part by part, for drawing: numpy out, no meshcat.

A visual mesh file holds several parts (a Collada file has one per material: the UR
arms' joint housings and their caps, for one), each with its own vertex buffer and a
node transform. :func:`mesh_parts` reads them with trimesh and keeps them apart: each
part comes back with its own vertices (node transform and the file's unit applied) and
faces indexing those vertices only, so no index of one part can point into another's
vertices.

Why not the triangles coal loaded for the collision check: coal 3.0's assimp loader
numbers the triangles of every mesh after the first in a node from the node's first
vertex, not from that mesh's own first vertex. Its vertices are right, but the faces
of those meshes join vertices of the wrong part — the "shattered" triangles drawn at
the UR5's base and wrist. A single-part file (an STL, or a Collada file with one mesh
per node) is read correctly by both.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from dvc_pin.errors import BadParameterError, MissingPackageError

__all__ = ["MeshPart", "mesh_parts"]

MeshPart = tuple[np.ndarray, np.ndarray]  # ((V, 3) float32 vertices [m], (F, 3) int32 faces)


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
    import trimesh

    path = Path(path)
    try:
        scene: Any = trimesh.load(str(path), force="scene")
    except (ImportError, ModuleNotFoundError) as exc:
        raise MissingPackageError("pycollada", f"to read the mesh {path.name} ({exc})") from None
    except Exception as exc:  # trimesh raises many kinds on bad files
        raise BadParameterError(f"cannot read the mesh file {path}: {exc}") from None
    parts: list[MeshPart] = []
    for node in scene.graph.nodes_geometry:
        T_file_node, name = scene.graph[node]
        mesh = scene.geometry.get(name)
        if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
            continue
        vertices = np.asarray(mesh.vertices, dtype=float) @ T_file_node[:3, :3].T + T_file_node[:3, 3]
        parts.append((vertices.astype(np.float32), np.asarray(mesh.faces, dtype=np.int32)))
    if not parts:
        raise BadParameterError(f"the mesh file {path} has no triangles")
    return parts
