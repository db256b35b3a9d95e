"""The scene loader (dvc_pin/scene/) and the bundled scenes."""

from __future__ import annotations

import pickle
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest
from _geometry import configurations_in_volume

from dvc_pin import CollisionChecker, known_scenes, load_scene
from dvc_pin.camera import PinholeCamera
from dvc_pin.errors import SceneError
from dvc_pin.scene import Scene

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="module")
def every_kind():
    return load_scene(DATA / "every_kind.yaml")


@pytest.fixture(scope="module")
def bin_scene():
    return load_scene("bin_picking")


# ------------------------------------------------------------------ primitives
def test_every_primitive_kind(every_kind):
    scene = every_kind
    kinds = {o.name: o.kind for o in scene.obstacles}
    assert kinds["floor"] == "halfspace"
    assert kinds["crate"] == "box"
    assert kinds["pole"] == "cylinder"
    assert kinds["rail"] == "capsule"
    assert kinds["ball"] == "sphere"
    assert kinds["part"] == "mesh" and kinds["part_surface"] == "mesh"
    crate = scene.obstacle("crate")
    assert isinstance(crate.geometry, coal.Box)
    np.testing.assert_allclose(2 * np.asarray(crate.geometry.halfSide), [0.4, 0.3, 0.2])
    np.testing.assert_allclose(crate.placement.translation, [1.0, 0.5, 0.1])
    np.testing.assert_allclose(crate.placement.rotation, pin.rpy.rpyToMatrix(0, 0, 0.3))
    assert crate.color == (0.6, 0.4, 0.2, 1.0)
    pole = scene.obstacle("pole")
    assert isinstance(pole.geometry, coal.Cylinder)
    assert pole.geometry.radius == pytest.approx(0.05) and pole.geometry.halfLength == pytest.approx(0.5)
    rail = scene.obstacle("rail")
    assert isinstance(rail.geometry, coal.Capsule) and rail.size == {"radius": 0.04, "length": 0.8}
    assert isinstance(scene.obstacle("ball").geometry, coal.Sphere)
    floor = scene.obstacle("floor")
    assert isinstance(floor.geometry, coal.Halfspace)
    np.testing.assert_allclose(floor.size["normal"], [0, 0, 1])  # normalised
    with pytest.raises(SceneError, match="no obstacle 'nothing'.*crate"):
        scene.obstacle("nothing")


def test_mesh_obstacle_as_hull_and_as_bvh(every_kind):
    import trimesh

    mesh = trimesh.load(DATA / "part.stl")
    hull = every_kind.obstacle("part")
    assert isinstance(hull.geometry, coal.ConvexBase)
    points = np.array(hull.geometry.points())
    # the hull of the doubled mesh: every scaled mesh vertex lies within its bounds
    np.testing.assert_allclose(points.min(0), 2 * mesh.vertices.min(0), atol=1e-9)
    np.testing.assert_allclose(points.max(0), 2 * mesh.vertices.max(0), atol=1e-9)
    surface = every_kind.obstacle("part_surface")
    assert isinstance(surface.geometry, coal.BVHModelBase)
    assert surface.size["as"] == "bvh" and surface.size["scale"] == (1.0, 1.0, 0.5)
    assert surface.geometry.num_tris == len(mesh.faces)
    # a sphere at the mesh centre is inside the hull but not touching the surface
    sphere = coal.Sphere(0.01)
    for obstacle, inside in ((hull, True), (surface, False)):
        centre = obstacle.placement.translation + np.array([0, 0, 0.05])
        request, result = coal.CollisionRequest(), coal.CollisionResult()
        coal.collide(
            sphere,
            coal.Transform3s(np.eye(3), centre),
            obstacle.geometry,
            coal.Transform3s(obstacle.placement.rotation, obstacle.placement.translation),
            request,
            result,
        )
        assert result.isCollision() == inside


def test_bin_shorthand_expands_to_floor_and_walls(every_kind):
    names = [o.name for o in every_kind.obstacles]
    assert [n for n in names if n.startswith("tray/")] == [
        "tray/floor",
        "tray/wall_x-",
        "tray/wall_x+",
        "tray/wall_y-",
        "tray/wall_y+",
    ]
    assert "frame/floor" not in names and "frame/wall_x+" in names
    t, (ix, iy, depth) = 0.02, (0.6, 0.4, 0.2)
    floor = every_kind.obstacle("tray/floor")
    np.testing.assert_allclose(2 * np.asarray(floor.geometry.halfSide), [ix + 2 * t, iy + 2 * t, t])
    np.testing.assert_allclose(floor.placement.translation, [1.8, -1.0, t / 2])
    wall = every_kind.obstacle("tray/wall_x+")
    half = np.asarray(wall.geometry.halfSide)
    # its inner face is at the inner size, its top at depth above the floor slab
    assert wall.placement.translation[0] - half[0] == pytest.approx(1.8 + ix / 2)
    assert wall.placement.translation[2] + half[2] == pytest.approx(depth + t)
    wall_y = every_kind.obstacle("tray/wall_y-")
    assert wall_y.placement.translation[1] + np.asarray(wall_y.geometry.halfSide)[1] == pytest.approx(
        -1.0 - iy / 2
    )


def test_base_placement_camera_tool_targets(every_kind):
    scene = every_kind
    robot = scene.robot
    T_world_base = pin.SE3(pin.rpy.rpyToMatrix(0, 0, 0.5), np.array([0.5, -0.25, 0.1]))
    assert scene.base_placement.isApprox(T_world_base)
    from dvc_pin import load_robot

    bare = load_robot("irb6600")
    q = np.array([0.3, 0.2, -0.4, 0.5, 0.6, -0.7])
    expected = T_world_base * bare.fk(q, "tool0")
    assert robot.fk(q, "tool0").isApprox(expected, 1e-10)
    assert scene.camera_frame == "eye" and scene.tool_frame == "gripper"
    eye = robot.fk(q, "eye")
    np.testing.assert_allclose(
        eye.translation, (expected * pin.SE3(np.eye(3), np.array([0, 0, 0.02]))).translation
    )
    # the tool's parent defaults to the camera
    gripper = robot.fk(q, "gripper")
    np.testing.assert_allclose(gripper.translation, eye.translation + 0.15 * eye.rotation[:, 2], atol=1e-12)
    np.testing.assert_allclose(scene.targets["mark"], [2.0, 0.0, 0.5])
    np.testing.assert_allclose(scene.configurations["zero"], np.zeros(6))
    volume = scene.sampling_volume
    assert volume.contains([1.5, 0, 1]) and not volume.contains([0, 0, 1])
    points = volume.sample(np.random.default_rng(0), 50)
    assert points.shape == (50, 3) and all(volume.contains(p) for p in points)
    # the base frame and geometry moved with the base
    assert robot.fk(q, "base_link").isApprox(T_world_base, 1e-12)
    base_geom = robot.collision_model.geometryObjects[0]
    assert base_geom.parentJoint == 0
    assert not np.allclose(base_geom.placement.translation, [-0.163, 0, 0.185])
    assert len(scene.checksum) == 64


# ------------------------------------------------------------------ bad files
@pytest.mark.parametrize(
    ("name", "pattern"),
    [
        ("bad_unknown_key.yaml", r"bad_unknown_key.yaml:6: obstacle 'crate': unknown key 'colour'; allowed"),
        ("bad_missing_size.yaml", r"bad_missing_size.yaml:6: obstacle 'crate'.box: missing key 'size'"),
        (
            "bad_negative_thickness.yaml",
            r"bad_negative_thickness.yaml:4: obstacle 'bin'.bin.wall_thickness must be positive, got -0.03",
        ),
        ("bad_unknown_robot.yaml", r"bad_unknown_robot.yaml:2: robot: unknown robot 'irb9999': known robots"),
    ],
)
def test_bad_files_name_the_key_and_line(name, pattern):
    with pytest.raises(SceneError, match=pattern):
        load_scene(DATA / name)


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        (
            "robot: irb6600\nobstacles:\n  - box: {size: [1, 1, 1]}\n",
            r":3: obstacles\[0\]: missing key 'name'",
        ),
        (
            "robot: irb6600\nobstacles:\n  - {name: a, box: {size: [1, 1]}}\n",
            r":3: obstacle 'a'.box.size must have 3",
        ),
        ("robot: irb6600\nobstacles:\n  - {name: a}\n", r"give exactly one shape key"),
        (
            "robot: irb6600\nobstacles:\n  - {name: a, sphere: {radius: 1}, box: {size: [1, 1, 1]}}\n",
            r"found box, sphere",
        ),
        ("robot: irb6600\nobstacles:\n  - {name: a, sphere: {radius: 0}}\n", r"radius must be positive"),
        ("robot: irb6600\nobstacles:\n  - {name: a, sphere: {radius: x}}\n", r"must be a finite number"),
        (
            "robot: irb6600\nobstacles:\n  - {name: a, sphere: {radius: 1}}\n"
            "  - {name: a, sphere: {radius: 1}}\n",
            r":4: obstacle name 'a' is used twice \(first on line 3\)",
        ),
        ("robot: irb6600\nobstacles:\n  - {name: m, mesh: {file: none.stl}}\n", r"none.stl does not exist"),
        ("robot: irb6600\ncamera: {parent: flange}\n", r":2: camera.parent: the robot has no frame 'flange'"),
        ("robot: irb6600\nconfigurations:\n  up: [0, 0, 0, 0, 0]\n", r":3: configurations.up must have 6"),
        ("robot: irb6600\nconfigurations:\n  up: [0, 3, 0, 0, 0, 0]\n", r"joint_2 = 3 is outside"),
        (
            "robot: irb6600\nsampling_volume: {lower: [0, 0, 1], upper: [1, 1, 0]}\n",
            r"lower .* must be <= upper",
        ),
        ("obstacles: []\n", r":1: scene: missing key 'robot'"),
        ("robot: irb6600\nrobots: 2\n", r":2: scene: unknown key 'robots'"),
        ("robot: [irb6600\n", r"not valid YAML"),
        ("", r"the file is empty"),
    ],
)
def test_bad_values(tmp_path, text, pattern):
    path = tmp_path / "scene.yaml"
    path.write_text(text)
    with pytest.raises(SceneError, match=pattern):
        load_scene(path)


def test_unknown_scene_lists_the_bundled_ones():
    with pytest.raises(SceneError, match="bundled scenes are .*bin_picking"):
        load_scene("no_such_scene")
    assert {"bin_picking", "ur5_boxes"} <= set(known_scenes())


# ------------------------------------------------------------------ bin picking
def test_bin_picking_is_the_paper_cell(bin_scene):
    scene = bin_scene
    robot = scene.robot
    assert robot.name == "irb6600" and scene.base_placement.isIdentity()
    q = scene.configurations["start"]
    # camera = tool0, tool 10 cm along the optical axis (+z)
    assert robot.fk(q, scene.camera_frame).isApprox(robot.fk(q, "tool0"))
    camera = robot.fk(q, scene.camera_frame)
    np.testing.assert_allclose(
        robot.fk(q, scene.tool_frame).translation,
        camera.translation + 0.1 * camera.rotation[:, 2],
        atol=1e-12,
    )
    # start: tool pointing down above the bin, and the pick point in the paper camera's image
    assert camera.rotation[:, 2] @ [0, 0, -1] > 0.999
    p_cam = camera.actInv(scene.targets["pick"])
    assert p_cam[2] > 0
    x_i, y_i = -500 * p_cam[0] / p_cam[2], -500 * p_cam[1] / p_cam[2]
    assert abs(x_i) < 320 and abs(y_i) < 240
    # the pick configuration solves the pick command: the tool's tip pick.approach (2 cm)
    # above the pick point, pointing down, inside the bin
    assert scene.pick_approach == 0.02
    pose = robot.fk(scene.configurations["pick"], scene.tool_frame)
    np.testing.assert_allclose(pose.translation, scene.targets["pick"] + [0, 0, 0.02], atol=1e-4)
    assert pose.isApprox(scene.pick_pose(scene.targets["pick"]), 1e-4)
    tip = pose.translation
    inner = scene.obstacle("bin/wall_x-").placement.translation[0]
    assert inner < tip[0]
    checker = CollisionChecker(robot, scene)  # self-collision on, with the tool and camera geometry
    assert checker.self_collision
    for name, q in scene.configurations.items():
        assert checker.is_valid(q), name
        assert checker.clearance(q)[0] > 0.05, name
    assert scene.sampling_volume.contains(robot.fk(q, scene.tool_frame).translation)


_ABOVE_BIN_SPREAD = np.array([0.6, 0.5, 0.6, 1.5, 0.8, 1.5])  # [rad] about 'approach'


def test_bin_walls_block_some_moves_above_the_bin(bin_scene):
    checker = CollisionChecker(bin_scene.robot, bin_scene)
    rng = np.random.default_rng(7)
    qs = configurations_in_volume(bin_scene, checker, rng, 200, _ABOVE_BIN_SPREAD)
    free = colliding = 0
    for q_a, q_b in zip(qs[::2], qs[1::2], strict=True):
        dense = any(checker.in_collision(q_a + s * (q_b - q_a)) for s in np.linspace(0, 1, 201))
        result = checker.check(q_a, q_b)
        free += result.collision_free
        colliding += dense
        if dense:
            assert any("bin/" in name for name in result.witness.pair) or result.witness.pair[1] == "floor"
    assert free >= 10 and colliding >= 2, (free, colliding)


def test_bin_moves_can_lose_the_pick_point(bin_scene):
    from dvc_pin import VisibilityChecker

    robot, target = bin_scene.robot, bin_scene.targets["pick"]
    visibility = VisibilityChecker(robot, PinholeCamera.paper(), frame=bin_scene.camera_frame)
    checker = CollisionChecker(robot, bin_scene)
    rng = np.random.default_rng(3)
    candidates = configurations_in_volume(bin_scene, checker, rng, 200, _ABOVE_BIN_SPREAD)
    qs = [q for q in candidates if visibility.is_visible(q, target)]
    assert len(qs) >= 20
    outcomes = [
        visibility.check(q_a, q_b, target).visible for q_a, q_b in zip(qs[:-1:2], qs[1::2], strict=True)
    ]
    assert any(outcomes) and not all(outcomes), outcomes


def test_scene_pickles_exactly_without_rereading_its_files(tmp_path):
    (tmp_path / "part.stl").write_bytes((DATA / "part.stl").read_bytes())
    text = (DATA / "every_kind.yaml").read_text()
    (tmp_path / "cell.yaml").write_text(text)
    scene = load_scene(tmp_path / "cell.yaml")
    blob = pickle.dumps(scene)
    (tmp_path / "cell.yaml").write_text(text.replace("name: crate", "name: crate2"))
    (tmp_path / "part.stl").unlink()  # the pickle does not need the files
    again = pickle.loads(blob)
    assert again.fingerprint() == scene.fingerprint() and len(scene.fingerprint()) == 64
    assert [o.name for o in again.obstacles] == [o.name for o in scene.obstacles]
    assert [o.digest() for o in again.obstacles] == [o.digest() for o in scene.obstacles]
    # a scene built in code pickles too
    in_code = Scene("in_code", None, scene.robot, scene.obstacles[:2])
    assert pickle.loads(pickle.dumps(in_code)).fingerprint() == in_code.fingerprint()


def test_ur5_boxes_scene():
    scene = load_scene("ur5_boxes")
    assert scene.robot.name == "ur5"
    assert [o.kind for o in scene.obstacles] == ["box", "box", "box"]
    checker = CollisionChecker(scene.robot, scene, self_collision=True)
    assert checker.is_valid(scene.configurations["home"])


@pytest.mark.parametrize("suffix", ["obj", "dae"])
def test_mesh_formats(tmp_path, suffix):
    import trimesh

    trimesh.creation.box((0.1, 0.2, 0.3)).export(tmp_path / f"box.{suffix}")
    (tmp_path / "scene.yaml").write_text(
        f"robot: irb6600\nobstacles:\n  - {{name: crate, mesh: {{file: box.{suffix}}}, xyz: [2, 0, 0]}}\n"
    )
    crate = load_scene(tmp_path / "scene.yaml").obstacle("crate")
    points = np.array(crate.geometry.points())
    np.testing.assert_allclose(points.max(0) - points.min(0), [0.1, 0.2, 0.3], atol=1e-9)


# ------------------------------------------------------- geometry that cannot be right
@pytest.mark.parametrize(
    ("geometry", "placement", "pattern"),
    [
        (None, pin.SE3.Identity(), "obstacle 'x' has no geometry"),
        (coal.Box(-1.0, 1.0, 1.0), pin.SE3.Identity(), r"obstacle 'x': the box's half sides must be"),
        (coal.Box(0.0, 1.0, 1.0), pin.SE3.Identity(), "must be positive"),
        (coal.Box(np.nan, 1.0, 1.0), pin.SE3.Identity(), "must be positive and finite"),
        (coal.Box(1.0, 1.0, 1.0), pin.SE3(100 * np.eye(3), np.zeros(3)), "not a rotation"),
        (coal.Box(1.0, 1.0, 1.0), pin.SE3(np.diag([1.0, 1.0, -1.0]), np.zeros(3)), "determinant"),
        (coal.Box(1.0, 1.0, 1.0), pin.SE3(np.eye(3), np.array([np.nan, 0, 0])), "not finite"),
        (coal.Sphere(1.0), pin.SE3.Identity(), "a box obstacle needs a coal box"),
    ],
    ids=["none", "negative", "zero", "nan", "scaled", "mirrored", "nan-pose", "wrong-kind"],
)
def test_obstacles_in_code_refuse_bad_geometry(geometry, placement, pattern):
    from dvc_pin.errors import GeometryError
    from dvc_pin.scene import Obstacle

    with pytest.raises(GeometryError, match=pattern):
        Obstacle("x", "box", {}, placement, geometry)


@pytest.mark.parametrize(
    ("kind", "geometry", "pattern"),
    [
        ("sphere", coal.Sphere(-0.1), "radius must be positive"),
        ("cylinder", coal.Cylinder(0.1, -1.0), "half length must be positive"),
        ("capsule", coal.Capsule(0.0, 1.0), "radius must be positive"),
    ],
)
def test_round_obstacles_in_code_refuse_non_positive_sizes(kind, geometry, pattern):
    from dvc_pin.errors import GeometryError
    from dvc_pin.scene import Obstacle

    with pytest.raises(GeometryError, match=pattern):
        Obstacle("x", kind, {}, pin.SE3.Identity(), geometry)


_FLAT = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n"
_TETRA = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv {x} 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"


@pytest.mark.parametrize(
    ("obj", "mesh", "pattern"),
    [
        (_FLAT, "{file: m.obj}", r":3: obstacle 'm'.mesh: mesh .*m.obj: its vertices lie on one plane.*bvh"),
        (_TETRA.format(x="nan"), "{file: m.obj, as: bvh}", r"obstacle 'm'.mesh: .*not finite"),
        (_TETRA.format(x="nan"), "{file: m.obj}", r"obstacle 'm'.mesh: .*not finite"),
        (_TETRA.format(x=0), "{file: m.obj, scale: 0}", r"scale must be positive"),
        (_TETRA.format(x=0), "{file: m.obj, scale: [1, 0, 1]}", r"scale\[1\] must be positive"),
        ("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n", "{file: m.obj, as: bvh}", r"zero area"),
    ],
    ids=["flat-as-convex", "nan-bvh", "nan-convex", "zero-scale", "zero-scale-axis", "no-area"],
)
def test_degenerate_mesh_files_are_refused(tmp_path, obj, mesh, pattern):
    (tmp_path / "m.obj").write_text(obj)
    path = tmp_path / "scene.yaml"
    path.write_text(f"robot: irb6600\nobstacles:\n  - {{name: m, mesh: {mesh}}}\n")
    with pytest.raises(SceneError, match=pattern):
        load_scene(path)


def test_a_flat_mesh_is_a_surface_as_bvh(tmp_path):
    (tmp_path / "m.obj").write_text(_FLAT)
    path = tmp_path / "scene.yaml"
    path.write_text("robot: irb6600\nobstacles:\n"
                    "  - {name: m, mesh: {file: m.obj, as: bvh}, xyz: [1.5, 0, 1]}\n")
    scene = load_scene(path)
    assert isinstance(scene.obstacle("m").geometry, coal.BVHModelBase)
    assert CollisionChecker(scene.robot, scene).clearance(np.zeros(6))[0] > 0


# ------------------------------------------------------------ the tool is the robot's
def test_bin_picking_tool_and_camera_have_geometry_on_their_frames(bin_scene):
    robot = bin_scene.robot
    names = [g.name for g in robot.collision_model.geometryObjects]
    assert "tool/shaft" in names and "camera/housing" in names
    q = bin_scene.configurations["corner"]
    data, gdata = robot.model.createData(), pin.GeometryData(robot.collision_model)
    pin.framesForwardKinematics(robot.model, data, q)
    pin.updateGeometryPlacements(robot.model, data, robot.collision_model, gdata)
    shaft = gdata.oMg[robot.collision_model.getGeometryId("tool/shaft")]
    expected = robot.fk(q, "tool") * pin.SE3(np.eye(3), np.array([0, 0, -0.05]))
    assert shaft.isApprox(expected, 1e-10)
    housing = gdata.oMg[robot.collision_model.getGeometryId("camera/housing")]
    assert housing.isApprox(robot.fk(q, "camera") * pin.SE3(np.eye(3), np.array([0, 0, 0.025])), 1e-10)
    shape = robot.collision_model.geometryObjects[names.index("tool/shaft")].geometry
    assert isinstance(shape, coal.Cylinder) and shape.radius == pytest.approx(0.015)
    assert bin_scene.allowed_contacts == {frozenset(("tool", "link_4")), frozenset(("camera", "link_4"))}


def test_the_tool_touching_the_bin_floor_is_a_collision(bin_scene):
    from dvc_pin import solve_ik

    robot = bin_scene.robot
    floor_top = bin_scene.obstacle("bin/floor").placement.translation[2] + 0.015  # 0.03 m
    tip = np.array([*bin_scene.targets["pick"][:2], floor_top - 0.01])  # 1 cm into the floor
    down = pin.SE3(bin_scene.pick_pose(tip).rotation, tip)
    q_down = solve_ik(robot, bin_scene.tool_frame, down, bin_scene.configurations["pick"],
                      restarts=10, seed=0).q
    checker = CollisionChecker(robot, bin_scene)
    assert checker.in_collision(q_down) and not checker.is_valid(q_down)
    distance, pair = checker.clearance(q_down)
    assert distance < 0 and pair == ("tool/shaft", "bin/floor")
    result = checker.check(bin_scene.configurations["pick"], q_down)
    assert not result.collision_free and result.witness.pair == ("tool/shaft", "bin/floor")
    # the scene's own pick motion, from above down to the pick configuration, is free
    configurations = bin_scene.configurations
    assert checker.check(configurations["approach"], configurations["pick"]).collision_free


@pytest.mark.parametrize(
    ("tool", "pattern"),
    [
        ("{geometry: [{halfspace: {normal: [0, 0, 1]}}]}", r"tool.geometry\[0\]: unknown key 'halfspace'"),
        ("{geometry: [{cylinder: {radius: -0.01, length: 0.1}}]}", r"radius must be positive"),
        ("{geometry: [{box: {size: [0.1, 0.1, 0.1]}, sphere: {radius: 1}}]}", r"exactly one shape key"),
        ("{geometry: {box: {size: [1, 1, 1]}}}", r"tool.geometry must be a list"),
        ("{touch_links: [link_9]}", r"tool.touch_links: the robot has no link 'link_9'"),
    ],
)
def test_bad_tool_geometry_is_refused(tmp_path, tool, pattern):
    path = tmp_path / "scene.yaml"
    path.write_text(f"robot: irb6600\ntool: {tool}\n")
    with pytest.raises(SceneError, match=pattern):
        load_scene(path)


def test_pick_approach_must_be_a_distance(tmp_path):
    path = tmp_path / "scene.yaml"
    path.write_text("robot: irb6600\npick: {approach: -0.02}\n")
    with pytest.raises(SceneError, match="pick.approach must not be negative"):
        load_scene(path)


def test_scene_in_code_refuses_a_scaled_base_and_a_negative_approach(bin_scene):
    from dvc_pin.errors import GeometryError
    from dvc_pin.scene import Scene

    with pytest.raises(GeometryError, match="base_placement T_world_base.*not a rotation"):
        Scene("s", None, bin_scene.robot, (), base_placement=pin.SE3(3 * np.eye(3), np.zeros(3)))
    with pytest.raises(SceneError, match="pick_approach must be a finite distance"):
        Scene("s", None, bin_scene.robot, (), pick_approach=-1.0)
    from dvc_pin import load_robot
    from dvc_pin.scene.loader import place_base

    with pytest.raises(GeometryError, match="base placement T_world_base.*not a rotation"):
        place_base(load_robot("irb6600"), pin.SE3(2 * np.eye(3), np.zeros(3)))
    scene = Scene("s", None, bin_scene.robot, (), pick_approach=0.05)
    np.testing.assert_allclose(scene.pick_pose([1, 2, 3]).translation, [1, 2, 3.05])


@pytest.mark.parametrize("name", known_scenes())
def test_every_bundled_configuration_is_free_with_self_collision(name):
    scene = load_scene(name)
    checker = CollisionChecker(scene.robot, scene)
    assert checker.self_collision and any(b not in {o.name for o in scene.obstacles}
                                          for _, b in checker.pair_names)
    for cname, q in scene.configurations.items():
        assert checker.is_valid(q), cname
