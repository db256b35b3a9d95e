"""Mesh files read with trimesh (dvc_pin/meshes.py), and the collision meshes checked against them.

Coal reads the same files through assimp, an independent Collada parser: its vertices
are the oracle for where the parts' vertices are (node transforms and units applied).
Its triangles are not (they join vertices of the wrong part in nodes with several
meshes), so the faces are checked for what a drawing needs: each part's faces index
its own vertices. Where coal's triangles are wrong, the robot loaded by dvc_pin must
carry the file's triangles (trimesh's ``force="mesh"`` reading is the oracle) and the
exact collision check must give the verdicts of the file's surface.
"""

from __future__ import annotations

import json
import subprocess
import sys

import coal
import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial import cKDTree

from dvc_pin import CollisionChecker, load_robot
from dvc_pin._resources import example_robot_data_share
from dvc_pin.errors import BadParameterError, BadUrdfError
from dvc_pin.meshes import mesh_parts, same_triangles
from dvc_pin.shapes import mesh_arrays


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


# ------------------------------------------------- collision meshes checked against the file
def _ur5_visual(name: str):
    share = example_robot_data_share() / "example-robot-data" / "robots"
    return share / "ur_description" / "meshes" / "ur5" / "visual" / name


def _one_link_urdf(tmp_path, mesh, scale=1.0):
    """A URDF whose one moving link has ``mesh`` as its collision (and visual) geometry."""
    geometry = f'<geometry><mesh filename="{mesh}" scale="{scale} {scale} {scale}"/></geometry>'
    text = f"""<?xml version="1.0"?>
<robot name="one_mesh">
  <link name="base"/>
  <link name="part"><collision>{geometry}</collision><visual>{geometry}</visual></link>
  <joint name="j" type="revolute">
    <parent link="base"/><child link="part"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
</robot>
"""
    path = tmp_path / "one_mesh.urdf"
    path.write_text(text)
    return path


def _file_mesh(path, scale):
    """The file's triangles as trimesh concatenates them (its own reader, not dvc_pin's)."""
    import trimesh

    mesh = trimesh.load(str(path), force="mesh")
    return np.asarray(mesh.vertices, dtype=float) * scale, np.asarray(mesh.faces)


def _scene(*spheres):
    """A duck-typed scene of spheres ``(name, centre, radius)``."""

    class _Obstacle:
        def __init__(self, name, centre, radius):
            self.name = name
            self.placement = pin.SE3(np.eye(3), np.asarray(centre, dtype=float))
            self.geometry = coal.Sphere(radius)

    class _Scene:
        obstacles = tuple(_Obstacle(*s) for s in spheres)

    return _Scene()


def _coal_distance(mesh, point):
    request, result = coal.DistanceRequest(), coal.DistanceResult()
    return coal.distance(mesh, coal.Transform3s(), coal.Sphere(1e-9),
                         coal.Transform3s(np.eye(3), np.asarray(point, dtype=float)), request, result)


@pytest.mark.parametrize("name", ["wrist3.dae", "base.dae"])
def test_multi_mesh_collada_collision_mesh_gets_the_file_s_triangles(tmp_path, name):
    scale = 1.5
    urdf = _one_link_urdf(tmp_path, _ur5_visual(name), scale)
    _, raw_model, _ = pin.buildModelsFromUrdf(str(urdf))
    raw = raw_model.geometryObjects[0].geometry
    file_vertices, file_faces = _file_mesh(_ur5_visual(name), scale)
    truth = _triangle_set(file_vertices, file_faces)
    raw_set = _triangle_set(*mesh_arrays(raw))
    assert len(raw_set & truth) < 0.95 * len(raw_set), "coal reads this file right: nothing to test"

    robot = load_robot(urdf)
    loaded = robot.collision_model.geometryObjects[0].geometry
    assert isinstance(loaded, coal.BVHModelOBBRSS)
    assert _triangle_set(*mesh_arrays(loaded)) == truth
    # the visual model is left as Pinocchio loaded it (the viewer reads the file itself)
    assert robot.visual_model.geometryObjects[0].geometry.num_tris == raw.num_tris
    # same vertices, so the same convex hull
    raw.buildConvexHull(True, "Qt")
    loaded.buildConvexHull(True, "Qt")
    raw_hull, hull = (np.asarray(h.convex.points()) for h in (raw, loaded))
    assert cKDTree(hull).query(raw_hull)[0].max() < 1e-6
    assert cKDTree(raw_hull).query(hull)[0].max() < 1e-6


def test_exact_check_sees_the_file_s_surface_not_coal_s_wrong_triangles(tmp_path):
    """Spheres where a wrong triangle of coal's lies, and where a true one coal lost lies.

    The first touches coal's mesh and not the part (dvc_pin: free, at the file's
    distance); the second touches the part and not coal's mesh (dvc_pin: collision,
    where coal's mesh would call it free — the unsound case).
    """
    import trimesh

    urdf = _one_link_urdf(tmp_path, _ur5_visual("wrist3.dae"))
    _, raw_model, _ = pin.buildModelsFromUrdf(str(urdf))
    raw = raw_model.geometryObjects[0].geometry
    raw_vertices, raw_faces = mesh_arrays(raw)
    file_vertices, file_faces = _file_mesh(_ur5_visual("wrist3.dae"), 1.0)
    surface = trimesh.Trimesh(file_vertices, file_faces, process=False)
    truth = _triangle_set(file_vertices, file_faces)

    wrong = np.array([c.mean(axis=0) for c in raw_vertices[raw_faces]
                      if tuple(sorted(map(tuple, np.round(c, 5)))) not in truth])
    _, to_file, _ = trimesh.proximity.closest_point(surface, wrong)
    on_wrong = wrong[np.argmax(to_file)]
    d_wrong = float(np.max(to_file))
    lost = file_vertices[file_faces].mean(axis=1)
    to_raw = np.array([_coal_distance(raw, c) for c in lost])
    on_lost = lost[np.argmax(to_raw)]
    d_lost = float(np.max(to_raw))
    assert d_wrong > 5e-3 and d_lost > 5e-3, (d_wrong, d_lost)

    q = np.zeros(1)
    robot = load_robot(urdf)
    near_wrong = _scene(("on_wrong", on_wrong, d_wrong / 2))
    near_lost = _scene(("on_lost", on_lost, d_lost / 2))
    free = CollisionChecker(robot, near_wrong, convex_hulls=False)
    assert not free.in_collision(q)
    # a certified lower bound of the file's distance (the cascade may stop before the exact one)
    assert 0.0 < free.clearance(q)[0] <= d_wrong / 2 + 1e-6
    assert CollisionChecker(robot, near_lost, convex_hulls=False).in_collision(q)

    # the same checks on coal's own triangles give the opposite verdicts
    coal_robot = robot.copy()
    coal_robot.collision_model.geometryObjects[0].geometry = raw
    assert CollisionChecker(coal_robot, near_wrong, convex_hulls=False).in_collision(q)
    assert not CollisionChecker(coal_robot, near_lost, convex_hulls=False).in_collision(q)


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_meshes_coal_reads_right_are_kept(request, name):
    """Their STL collision meshes: coal's triangles are the file's, so nothing is rebuilt."""
    robot = request.getfixturevalue(name)
    _, raw_model, _ = pin.buildModelsFromUrdf(str(robot.urdf_path), package_dirs=list(robot.package_dirs))
    checked = 0
    for gobj, raw in zip(robot.collision_model.geometryObjects, raw_model.geometryObjects, strict=True):
        if isinstance(raw.geometry, coal.BVHModelBase):
            np.testing.assert_array_equal(mesh_arrays(gobj.geometry)[1], mesh_arrays(raw.geometry)[1])
            checked += 1
    assert checked >= 7


def test_same_triangles_ignores_numbering_and_sees_a_moved_corner():
    rng = np.random.default_rng(3)
    vertices = rng.normal(size=(30, 3))
    faces = rng.integers(0, 30, size=(40, 3))
    faces = faces[(faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])]
    perm = rng.permutation(30)
    renumbered = np.empty(30, dtype=int)
    renumbered[perm] = np.arange(30)
    shuffled = renumbered[faces][rng.permutation(len(faces))][:, ::-1]
    assert same_triangles(vertices, faces, vertices[perm], shuffled)
    doubled = np.vstack([vertices, vertices])
    assert same_triangles(vertices, faces, doubled, np.vstack([faces, faces + 30]))
    assert not same_triangles(vertices, faces, vertices, faces[1:])
    swapped = faces.copy()
    swapped[0, 0] = next(i for i in range(30) if i not in faces[0])
    assert not same_triangles(vertices, faces, vertices, swapped)


def test_a_collision_mesh_trimesh_cannot_read_is_refused(tmp_path, monkeypatch):
    import dvc_pin.meshes

    def unreadable(path):
        raise BadParameterError(f"cannot read the mesh file {path}: no reader")

    monkeypatch.setattr(dvc_pin.meshes, "_read_parts", unreadable)
    monkeypatch.setattr(dvc_pin.meshes, "_VERDICTS", {})
    dvc_pin.meshes._file_triangles.cache_clear()
    urdf = _one_link_urdf(tmp_path, _ur5_visual("wrist3.dae"))
    with pytest.raises(BadUrdfError, match=r"wrist3\.dae.*link 'part'"):
        load_robot(urdf)
    dvc_pin.meshes._file_triangles.cache_clear()


def test_scene_mesh_obstacles_have_the_file_s_triangles():
    from dvc_pin.scene.shapes import mesh_geometry

    bvh = mesh_geometry(_ur5_visual("wrist3.dae"), np.full(3, 2.0), "bvh")
    assert _triangle_set(*mesh_arrays(bvh)) == _triangle_set(*_file_mesh(_ur5_visual("wrist3.dae"), 2.0))


def test_checking_meshes_loads_no_viewer():
    code = (
        "import json, sys\n"
        "import dvc_pin.meshes, dvc_pin.kinematics, dvc_pin.scene\n"
        "print(json.dumps([m for m in sys.modules if m.startswith(('meshcat', 'dvc_pin.viz'))]))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert json.loads(out.stdout.strip().splitlines()[-1]) == []
