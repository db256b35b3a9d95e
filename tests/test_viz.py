"""The meshcat viewer: geometry it draws, what it accepts, what it refuses.

These tests start meshcat servers (one subprocess per Viewer, on localhost) but no
browser; tests/test_browser.py looks at the pages in headless Chromium.
"""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import dataclass
from typing import Any

import coal
import numpy as np
import pinocchio as pin
import pytest

from dvc_pin.camera import PinholeCamera
from dvc_pin.errors import BadParameterError, BadTargetError, ConfigurationError, UnknownFrameError
from dvc_pin.viz import Viewer, frustum_corners
from dvc_pin.viz.animation import interpolate, segment_failed
from dvc_pin.viz.geometry import (
    floor_grid_segments,
    frustum_depth,
    frustum_pyramid,
    halfspace_square_pose,
    outward_faces,
    pose_x_towards,
    viewpoint,
)
from dvc_pin.viz.scene import obstacle_shape


@dataclass(frozen=True)
class Box:
    """An obstacle in the shape the viewer accepts (the Scene's Obstacle has these fields)."""

    name: str
    kind: str
    size: dict
    placement: pin.SE3
    geometry: Any = None
    color: tuple = (0.25, 0.45, 0.75, 1.0)


def _scene_tree(viewer: Viewer) -> str:
    """The page the server would serve as a static file: every command, inlined."""
    return viewer.visualizer.static_html()


@pytest.fixture
def irb_viewer(irb6600):
    viewer = Viewer(irb6600, camera=PinholeCamera.paper())
    yield viewer
    viewer.close()


# ------------------------------------------------------------------ geometry
def test_frustum_corners_lie_on_the_image_corners_at_the_depth():
    camera = PinholeCamera.paper()
    corners = frustum_corners(camera, 2.0)
    np.testing.assert_allclose(corners[:, 2], 2.0)
    pixels = np.array([camera.project(c) for c in corners])
    x0, x1, y0, y1 = camera.image_bounds
    assert {tuple(np.round(p, 6)) for p in pixels} == {(x, y) for x in (x0, x1) for y in (y0, y1)}
    # ordered around the optical axis: consecutive corners differ in one image coordinate
    for a, b in zip(pixels, np.roll(pixels, -1, axis=0), strict=True):
        assert np.sum(~np.isclose(a, b)) == 1


def test_frustum_corners_are_on_the_frustum_boundary():
    camera = PinholeCamera.paper(margin_px=10.0)
    for corner in frustum_corners(camera, 0.7):
        assert abs(camera.frustum.clearance(corner)) < 1e-9
        assert camera.frustum.clearance(0.5 * corner + 0.5 * np.array([0, 0, 0.7])) > 0


def test_frustum_depth_must_be_positive():
    with pytest.raises(BadParameterError, match="depth"):
        frustum_corners(PinholeCamera.paper(), 0.0)


def test_outward_winding_of_a_tetrahedron():
    vertices = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    faces = outward_faces(vertices, [[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 2, 3]])
    centre = vertices.mean(axis=0)
    for a, b, c in faces:
        normal = np.cross(vertices[b] - vertices[a], vertices[c] - vertices[a])
        assert normal @ (vertices[a] - centre) > 0


def test_frustum_pyramid_is_closed_and_wound_outwards():
    corners = frustum_corners(PinholeCamera.paper(), 1.5)
    vertices, faces, edges = frustum_pyramid(corners)
    np.testing.assert_allclose(vertices[0], 0.0)
    assert faces.shape == (6, 3) and edges.shape == (16, 3)
    centre = vertices.mean(axis=0)
    for a, b, c in faces:
        assert np.cross(vertices[b] - vertices[a], vertices[c] - vertices[a]) @ (vertices[a] - centre) > 0
    # every edge of the closed surface is shared by exactly two triangles
    sides = [tuple(sorted(e)) for f in faces for e in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0]))]
    assert all(sides.count(e) == 2 for e in sides)


@pytest.mark.parametrize("point", [(1.0, 2.0, 3.0), (0.0, 0.0, -2.0), (0.1, 0.0, 5.0), (-3.0, 0.2, 0.0)])
def test_pose_x_towards_points_its_x_axis_at_the_point(point):
    origin = np.array([0.3, -0.2, 0.5])
    T, length = pose_x_towards(origin, np.asarray(point))
    R = T[:3, :3]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    assert length == pytest.approx(np.linalg.norm(np.asarray(point) - origin))
    np.testing.assert_allclose(T[:3, 3] + length * R[:, 0], point, atol=1e-12)
    T0, zero = pose_x_towards(origin, origin)
    assert zero == 0.0 and np.allclose(T0[:3, :3], np.eye(3))


def test_halfspace_square_lies_just_inside_the_plane():
    normal, offset = np.array([1.0, -2.0, 2.0]), 1.5  # |n| = 3: the plane n·x/3 = 0.5
    T = halfspace_square_pose(normal, offset, below=0.01)
    np.testing.assert_allclose(T[:3, 2], normal / 3.0, atol=1e-12)
    assert (normal / 3.0) @ T[:3, 3] == pytest.approx(0.5 - 0.01)
    np.testing.assert_allclose(T[:3, :3].T @ T[:3, :3], np.eye(3), atol=1e-12)


def test_floor_grid_is_cut_into_cells_on_z_zero():
    points = floor_grid_segments(1.2, 0.5)  # rounded out to [-1.5, 1.5]: 7 lines each way
    assert points.shape == (2 * 2 * 7 * 6, 3)
    np.testing.assert_allclose(points[:, 2], 0.0)
    assert np.abs(points[:, :2]).max() == pytest.approx(1.5)
    np.testing.assert_allclose(np.linalg.norm(points[1::2] - points[::2], axis=1), 0.5)


def test_frustum_depth_reaches_just_past_the_target():
    assert frustum_depth(2.0, None) == pytest.approx(2.1)
    assert frustum_depth(0.5, None) == pytest.approx(0.55)
    assert frustum_depth(2.0, 2.05) == pytest.approx(2.05)
    assert frustum_depth(None, 3.0) == 3.0 and frustum_depth(-1.0, 3.0) == 3.0
    assert frustum_depth(None, None) == 1.0 and frustum_depth(None, float("inf")) == 1.0


def test_viewpoint_sees_every_point_within_the_field_of_view():
    points = np.random.default_rng(4).uniform(-1.0, 2.0, size=(50, 3))
    centre, position = viewpoint(points, np.array([0.55, -1.0, 0.5]), 1.1, fov_deg=75.0)
    axis = (centre - position) / np.linalg.norm(centre - position)
    rays = points - position
    angles = np.arccos(np.clip(rays @ axis / np.linalg.norm(rays, axis=1), -1.0, 1.0))
    assert np.degrees(angles).max() < 75.0 / 2


def test_interpolate_samples_each_segment_and_ends_on_the_last_waypoint():
    waypoints = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 2.0]])
    qs, segment = interpolate(waypoints, 4)
    assert qs.shape == (9, 2) and segment.tolist() == [0, 0, 0, 0, 1, 1, 1, 1, 1]
    np.testing.assert_allclose(qs[[0, 4, 8]], waypoints)
    np.testing.assert_allclose(qs[2], [0.5, 0.0])


def test_pure_helpers_load_no_meshcat():
    code = (
        "import json, sys\n"
        "import dvc_pin.viz.geometry, dvc_pin.viz.animation\n"
        "print(json.dumps([m for m in sys.modules if m.startswith('meshcat')]))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert json.loads(out.stdout.strip().splitlines()[-1]) == []


# ---------------------------------------------------------------- the viewer
def test_viewer_draws_robot_frustum_target_and_sight_line(irb_viewer, irb6600):
    q = np.array([0.0, 0.3, 0.2, 0.0, 0.9, 0.0])
    irb_viewer.show(q)
    irb_viewer.show_target([1.9, 0.1, 0.2])
    depth = irb_viewer.show_frustum()
    # default depth: just past the target along the optical axis
    z = irb6600.fk(q, "tool0").actInv(np.array([1.9, 0.1, 0.2]))[2]
    assert z < depth < 1.1 * z + 0.06
    page = _scene_tree(irb_viewer)
    assert "MeshCat.Viewer" in page and "handle_command" in page
    assert irb_viewer.url.startswith("http://127.0.0.1:")


def test_viewer_draws_obstacles_from_coal_geometry_or_from_size(irb6600):
    obstacles = [
        Box("bin/floor", "box", {"size": (1.0, 0.8, 0.03)}, pin.SE3(np.eye(3), np.array([1.8, 0, 0.015])),
            coal.Box(1.0, 0.8, 0.03)),
        Box("post", "cylinder", {"radius": 0.1, "length": 1.0}, pin.SE3.Identity()),
        Box("ball", "sphere", {"radius": 0.1}, pin.SE3.Identity()),
        Box("pill", "capsule", {"radius": 0.1, "length": 0.4}, pin.SE3.Identity()),
        Box("floor", "halfspace", {"normal": (0, 0, 1), "offset": 0.0}, pin.SE3.Identity(),
            coal.Halfspace(np.array([0.0, 0, 1]), 0.0), (0.8, 0.8, 0.8, 1.0)),
    ]

    class Scene:
        pass

    scene = Scene()
    scene.obstacles = obstacles
    with Viewer(irb6600, scene) as viewer:
        viewer.show_obstacles([Box("lid", "box", {"size": (0.3, 0.3, 0.01)}, pin.SE3.Identity())])
        with pytest.raises(BadParameterError, match="kind"):
            viewer.show_obstacles([Box("blob", "mesh", {}, pin.SE3.Identity())])


def test_viewer_with_the_bin_picking_scene():
    from dvc_pin.scene import load_scene

    scene = load_scene("bin_picking")
    with Viewer(scene.robot, scene, PinholeCamera.paper()) as viewer:
        assert viewer.camera_frame == scene.camera_frame
        np.testing.assert_allclose(viewer.q, scene.configurations["start"])
        viewer.show_target(scene.targets["pick"])
        viewer.show_frustum()


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_viewer_works_for_example_robot_data_arms(request, name):
    robot = request.getfixturevalue(name)
    for geometry in ("visual", "collision"):
        with Viewer(robot, camera=PinholeCamera.paper(), geometry=geometry) as viewer:
            q = robot.random_configuration(np.random.default_rng(0))
            viewer.show(q)
            p = robot.fk(q, viewer.camera_frame).act(np.array([0.0, 0.0, 0.5]))
            viewer.show_target(p)
            assert viewer.show_frustum() == pytest.approx(0.55)
            frames = viewer.animate_path(np.vstack([q, robot.random_configuration(
                np.random.default_rng(1))]), fps=10, seconds_per_segment=0.5)
            assert frames == 6


def test_animate_path_marks_failed_segments(irb_viewer, irb6600, tmp_path):
    waypoints = np.array([[0, 0, 0, 0, 0, 0], [0.2, 0.3, 0, 0, 0.5, 0], [0.4, 0.3, -0.2, 0, 0.5, 0.2]])
    frames = irb_viewer.animate_path(
        waypoints, target=[3.0, 0.0, 1.5], visibility=[True, False], fps=10, seconds_per_segment=1.0
    )
    assert frames == 2 * 10 + 1
    page = irb_viewer.save_html(tmp_path / "sub" / "path.html").read_text()
    # one command per drawn node, and the animation (msgpack-encoded, so count commands)
    assert page.count("handle_command_bytearray") > 10
    with pytest.raises(BadParameterError, match="one verdict per segment"):
        irb_viewer.animate_path(waypoints, visibility=[True])


def test_animate_path_accepts_result_objects(irb_viewer):
    @dataclass
    class Result:
        visible: bool

    @dataclass
    class Path:
        segments: tuple

    waypoints = np.zeros((3, 6))
    waypoints[1, 0] = waypoints[2, 0] = 0.1
    waypoints[2, 1] = 0.1
    failed = segment_failed(Path((Result(True), Result(False))), 2)
    assert failed.tolist() == [False, True]
    irb_viewer.animate_path(waypoints, [3, 0, 1.5], [Result(True), Result(True)], fps=5)


def test_roadmap_points_are_tool_positions(irb_viewer, irb6600):
    import networkx as nx

    rng = np.random.default_rng(3)
    vertices = np.array([irb6600.random_configuration(rng) for _ in range(20)])

    class Roadmap:
        pass

    roadmap = Roadmap()
    roadmap.vertices = vertices
    roadmap.graph = nx.path_graph(20)
    sent = []
    send = irb_viewer.visualizer.window.send
    irb_viewer.visualizer.window.send = lambda command: sent.append(command.lower()) or send(command)
    assert irb_viewer.show_roadmap(roadmap, edges=True) == 19
    assert irb_viewer.show_roadmap(vertices, visible=True) == 0
    visible = [c["value"] for c in sent if c["type"] == "set_property" and c["path"].endswith("/roadmap")]
    assert visible == [False, True]  # hidden unless asked for
    points = [c["object"]["materials"][0] for c in sent if c["path"].endswith("/roadmap/vertices")]
    assert all(m["transparent"] and m["opacity"] < 1 and m["size"] < 0.03 for m in points), points
    with pytest.raises(BadParameterError, match="opacity"):
        irb_viewer.show_roadmap(vertices, opacity=0.0)
    positions = irb_viewer.tool_positions(vertices)
    for q, p in zip(vertices, positions, strict=True):
        np.testing.assert_allclose(p, irb6600.fk(q, "tool0").translation, atol=1e-12)


def test_viewer_refuses_bad_input(irb_viewer, irb6600):
    with pytest.raises(BadTargetError):
        irb_viewer.show_target([1.0, 2.0])
    with pytest.raises(ConfigurationError):
        irb_viewer.show(np.zeros(5))
    with pytest.raises(BadParameterError, match="waypoints"):
        irb_viewer.animate_path(np.zeros((1, 6)))
    with pytest.raises(BadParameterError, match="geometry"):
        Viewer(irb6600, geometry="wireframe")
    with pytest.raises(UnknownFrameError):
        Viewer(irb6600, camera_frame="no_such_frame")
    with pytest.raises(BadParameterError, match="corner_directions"):
        Viewer(irb6600, camera=object())


def test_frustum_needs_a_camera(irb6600):
    with Viewer(irb6600) as viewer, pytest.raises(BadParameterError, match="camera"):
        viewer.show_frustum()


def test_jupyter_cells(irb_viewer):
    assert irb_viewer.url in irb_viewer.jupyter_cell().data
    assert "srcdoc" in irb_viewer.static_cell().data


def test_close_stops_the_server(irb6600):
    viewer = Viewer(irb6600)
    proc = viewer.visualizer.window.server_proc
    viewer.close()
    assert proc.poll() is not None


# ----------------------------------------------------------------- coupling
def test_planning_and_checking_never_import_the_viewer():
    """Importing dvc_pin, every module but viz, and the CLI loads neither viz nor meshcat."""
    code = (
        "import importlib, json, pkgutil, sys, dvc_pin, dvc_pin.cli\n"
        "names = [m.name for m in pkgutil.iter_modules(dvc_pin.__path__)\n"
        "         if m.name not in ('viz', '__main__')]\n"
        "for name in names: importlib.import_module('dvc_pin.' + name)\n"
        "dvc_pin.cli.build_parser()\n"
        "print(json.dumps([m for m in sys.modules if m.startswith('meshcat') or m == 'dvc_pin.viz']))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert json.loads(out.stdout.strip().splitlines()[-1]) == []


# ----------------------------------------------------------------------- CLI
def test_paper_html_writes_the_animated_experiment(tmp_path, capsys):
    from dvc_pin.cli import main

    page = tmp_path / "paper.html"
    assert main(["paper", "--no-figures", "--repeat", "1", "--html", str(page)]) == 0
    assert page.is_file() and "MeshCat.Viewer" in page.read_text()
    assert "Experiment 3: left the view" in capsys.readouterr().out


@pytest.mark.parametrize("flags, shown", [((), False), (("--show-roadmap",), True)])
def test_binpick_html_writes_the_cell_and_path(tmp_path, capsys, monkeypatch, flags, shown):
    from dvc_pin.cli import main

    calls = []
    draw = Viewer.show_roadmap
    monkeypatch.setattr(Viewer, "show_roadmap", lambda self, *a, **k: calls.append(k) or draw(self, *a, **k))
    page = tmp_path / "binpick.html"
    code = main(["binpick", "--vertices", "60", "--neighbours", "8", "--workers", "1",
                 "--no-progress", "--out", str(tmp_path / "out"), "--html", str(page), *flags])
    assert [k.get("visible", False) for k in calls] == [shown]  # the roadmap is hidden by default
    assert code in (0, 1)  # a small roadmap may find no path; the page is written either way
    assert page.is_file() and "MeshCat.Viewer" in page.read_text()
    assert "meshcat scene saved to" in capsys.readouterr().out


def test_view_opens_the_page_and_waits_for_enter(irb_viewer, monkeypatch, capsys):
    import webbrowser

    from dvc_pin.cli._present import present

    opened = []
    monkeypatch.setattr(webbrowser, "open", lambda url, new=0: opened.append(url))
    monkeypatch.setattr("builtins.input", lambda prompt="": "")
    assert present(irb_viewer, view=True) is None
    assert opened == [irb_viewer.url]
    assert irb_viewer.url in capsys.readouterr().out


def test_viewer_draws_a_scene_with_every_obstacle_kind():
    from pathlib import Path

    from dvc_pin.scene import load_scene

    scene = load_scene(Path(__file__).parent / "data" / "every_kind.yaml")
    with Viewer(scene.robot, scene) as viewer:
        assert viewer.camera_frame == "eye" and viewer.tool_frame == "gripper"
        page = viewer.visualizer.static_html()
    assert page.count("handle_command_bytearray") > len(scene.obstacles)


def test_halfspace_drawn_on_its_plane_for_a_non_unit_normal():
    shape, T = obstacle_shape(
        Box("slab", "halfspace", {"normal": (0.0, 0.0, 2.0), "offset": 1.0}, pin.SE3.Identity()),
        floor_half_size=2.0,
    )
    np.testing.assert_allclose(T[:3, 2], [0, 0, 1], atol=1e-12)  # the square's normal
    assert T[2, 3] == pytest.approx(0.5 - 0.003)  # 2 z <= 1: the plane z = 0.5, drawn just below
