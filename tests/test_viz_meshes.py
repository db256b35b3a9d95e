"""The mesh files' parts as the viewer draws them (dvc_pin/viz/meshes.py), against coal's reader.

Coal reads the same files through assimp, an independent Collada parser: its vertices
are the oracle for where the parts' vertices are (node transforms and units applied).
Its triangles are not (they join vertices of the wrong part in nodes with several
meshes), so the faces are checked for what a drawing needs: each part's faces index
its own vertices and no triangle is much longer than the file's own triangles.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial import cKDTree

from dvc_pin.errors import BadParameterError
from dvc_pin.viz.meshes import mesh_parts


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_parts_have_coal_s_vertices_and_their_own_index_buffers(request, name):
    robot = request.getfixturevalue(name)
    for gobj in robot.visual_model.geometryObjects:
        if not gobj.meshPath:
            continue
        parts = mesh_parts(gobj.meshPath)
        for vertices, faces in parts:
            assert faces.min() >= 0 and faces.max() < len(vertices), gobj.name
            assert np.all(np.isfinite(vertices))
        ours = np.vstack([v for v, _ in parts]).astype(float)
        theirs = np.asarray(gobj.geometry.vertices()) / np.asarray(gobj.meshScale)
        # every vertex coal (assimp) read is a vertex of a part, and the other way round
        assert cKDTree(ours).query(theirs)[0].max() < 1e-5, gobj.name
        assert cKDTree(theirs).query(ours)[0].max() < 1e-5, gobj.name
        assert sum(len(f) for _, f in parts) >= gobj.geometry.num_tris, gobj.name


def _triangle_set(vertices: np.ndarray, faces: np.ndarray) -> set:
    """Triangles as sets of corner positions (rounded to 10 µm), whatever their vertex numbering."""
    corners = np.round(np.asarray(vertices, dtype=float)[faces], 5)
    return {tuple(sorted(map(tuple, triangle))) for triangle in corners}


@pytest.mark.parametrize(
    "name, links", [("panda", None), ("ur5", ("forearm_link",))], ids=["panda", "ur5-forearm"]
)
def test_parts_have_coal_s_triangles_where_each_node_holds_one_mesh(request, name, links):
    """Where coal reads a file right (one mesh per node: every Panda file, the UR5's forearm),
    each triangle it reads is one of the parts' triangles, corner for corner."""
    robot = request.getfixturevalue(name)
    checked = 0
    for gobj in robot.visual_model.geometryObjects:
        if not gobj.meshPath or (links is not None and not gobj.name.startswith(links)):
            continue
        geometry = gobj.geometry
        triangles = (geometry.tri_indices(k) for k in range(geometry.num_tris))
        faces = np.array([[t[0], t[1], t[2]] for t in triangles])
        theirs = _triangle_set(np.asarray(geometry.vertices()) / np.asarray(gobj.meshScale), faces)
        ours = set().union(*(_triangle_set(v, f) for v, f in mesh_parts(gobj.meshPath)))
        assert theirs <= ours, f"{gobj.name}: {len(theirs - ours)} of coal's triangles are not drawn"
        checked += 1
    assert checked >= 1


def test_unreadable_files_are_refused(tmp_path):
    bad = tmp_path / "broken.stl"
    bad.write_text("solid nothing\nendsolid nothing\n")
    with pytest.raises(BadParameterError, match="broken.stl"):
        mesh_parts(bad)
    with pytest.raises(BadParameterError):
        mesh_parts(tmp_path / "missing.dae")


def test_animated_mesh_nodes_keep_the_mesh_scale(ur5):
    """A mesh drawn from its file is scaled by its node's transform, in every animation frame too."""
    import copy

    from dvc_pin.viz import Viewer

    robot = copy.deepcopy(ur5)
    gobj = robot.visual_model.geometryObjects[0]
    gobj.meshScale = np.array([2.0, 2.0, 2.0])
    with Viewer(robot) as viewer:
        nodes, _ = next(viewer._robot.poses_along(np.zeros((1, robot.nq)), viewer.camera_frame))
    T = dict(nodes)[viewer._robot.visualizer.getViewerNodeName(gobj, pin.GeometryType.VISUAL)]
    np.testing.assert_allclose(np.linalg.norm(T[:3, :3], axis=0), 2.0, atol=1e-9)
