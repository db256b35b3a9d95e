"""Bad arguments to the public API give a typed DvcPinError naming what is allowed.

Never a bare TypeError/ValueError/OverflowError/AttributeError, networkx's NodeNotFound
or a zip library's exception: integers beyond float range, ragged and string arrays,
non-numeric options, truthy strings for flags, zero counts read as "the default", None
for a checker, folders for files, flipped bits in a roadmap file, and the CLI's
``--out`` on a file and its JSON inputs and outputs.
"""

from __future__ import annotations

import concurrent.futures as cf
import json
import re

import numpy as np
import pinocchio as pin
import pytest

from dvc_pin import (
    CollisionChecker,
    PinholeCamera,
    Roadmap,
    VisibilityChecker,
    load_scene,
    solve_ik,
)
from dvc_pin.cli import main
from dvc_pin.errors import (
    BadParameterError,
    BadTargetError,
    ConfigurationError,
    GeometryError,
    RoadmapFileError,
)
from dvc_pin.planning import SerialExecutor

HUGE = 10**400  # an int beyond float range: float(HUGE) raises OverflowError


@pytest.fixture(scope="module")
def cell():
    scene = load_scene("ur5_boxes")
    robot = scene.robot
    collision = CollisionChecker(robot, scene)
    visibility = VisibilityChecker(robot, PinholeCamera.paper(), frame=scene.camera_frame)
    roadmap = Roadmap.build(robot, scene, collision, n_vertices=12, k_neighbours=4, seed=0,
                            executor=SerialExecutor(), progress=False)
    home = scene.configurations["home"]
    target = robot.fk(home, scene.camera_frame).act(np.array([0.0, 0.0, 0.6]))
    return {"scene": scene, "robot": robot, "collision": collision, "visibility": visibility,
            "roadmap": roadmap, "home": home, "target": target}


# ------------------------------------------------------------------ checkers
@pytest.mark.parametrize(
    "kwargs, pattern",
    [
        ({"padding": "0.1"}, r"padding must be a non-negative number \[m\], got '0.1'"),
        ({"padding": HUGE}, r"padding .* an integer of about 400 digits \(beyond float range\)"),
        ({"padding": [0.1]}, r"padding must be a non-negative number"),
        ({"tolerance": None}, r"tolerance must be a positive number \[m\], got None"),
        ({"tolerance": float("nan")}, r"tolerance must be a positive number"),
        ({"max_evaluations": "many"}, r"max_evaluations must be an integer >= 1, got 'many'"),
        ({"max_evaluations": 0}, r"max_evaluations must be an integer >= 1, got 0"),
        ({"max_evaluations": 2.5}, r"max_evaluations must be an integer >= 1, got 2.5"),
        ({"try_tight": HUGE}, r"try_tight"),
        ({"try_tight": 1.5}, r"try_tight must be a number in \[0, 1\]"),
        ({"self_collision": "no"}, r"self_collision must be True or False, got 'no'"),
        ({"convex_hulls": 1}, r"convex_hulls must be True or False, got 1"),
        ({"bound": ["tight"]}, r"bound must be one of \('tight', 'exact', 'independent'\)"),
        ({"srdf": 3}, r"srdf must be None, False or the path of an SRDF file, got 3"),
    ],
)
def test_collision_checker_options(cell, kwargs, pattern):
    with pytest.raises(BadParameterError, match=pattern):
        CollisionChecker(cell["robot"], cell["scene"], **kwargs)


def test_collision_checker_robot_and_scene(cell):
    with pytest.raises(BadParameterError, match="robot must be a dvc_pin Robot .* not str"):
        CollisionChecker("ur5", cell["scene"])  # type: ignore[arg-type]
    with pytest.raises(BadParameterError, match="scene must be a dvc_pin Scene .* not object"):
        CollisionChecker(cell["robot"], object())


@pytest.mark.parametrize(
    "waypoints, error, pattern",
    [
        ([[0.0] * 6, [0.0] * 5], BadParameterError, r"waypoints must be an array of configurations"),
        ([["a"] * 6, [0.0] * 6], BadParameterError, r"waypoints must be an array of configurations"),
        ("0,0,0,0,0,0", BadParameterError, r"waypoints .* got the string"),
        ([[HUGE] * 6, [0.0] * 6], BadParameterError, r"waypoints must be an array"),
        ([[0.0] * 6], BadParameterError, r"M >= 2"),
        ([[np.nan] * 6, [0.0] * 6], BadParameterError, r"waypoints must be finite"),
        ([[0.0] * 6, [7.0] * 6], ConfigurationError, r"outside the joint limits.*degrees\? joint "
                                                     r"angles are in radians"),
    ],
)
def test_check_path_waypoints(cell, waypoints, error, pattern):
    with pytest.raises(error, match=pattern):
        cell["collision"].check_path(waypoints)
    if error is ConfigurationError or "M >= 2" in pattern:
        return
    with pytest.raises(ConfigurationError, match="waypoints"):  # the same on the visibility side
        cell["visibility"].check_path(waypoints, cell["target"])


@pytest.mark.parametrize(
    "q, pattern",
    [([HUGE] * 6, r"q_start must be a sequence of 6 numbers"), ("000000", r"q_start must be a sequence"),
     ([[0.0] * 6], r"q_start must have shape \(6,\)"), ([None] * 6, r"q_start is not finite")],
)
def test_configurations_beyond_float_range_or_of_strings(cell, q, pattern):
    with pytest.raises(ConfigurationError, match=pattern):
        cell["visibility"].check(q, cell["home"], cell["target"])


@pytest.mark.parametrize(
    "target, pattern",
    [([HUGE, 0, 0], r"target must be an array of 3 coordinates"), ("abc", r"got the string 'abc'"),
     ([1.0, 2.0], r"target must have shape \(3,\)"),
     ([300.0, 0.0, 0.0], r"300 m from the base .* millimetres\? dvc_pin works in metres")],
)
def test_targets(cell, target, pattern):
    with pytest.raises(BadTargetError, match=pattern):
        cell["visibility"].check(cell["home"], cell["home"], target)


@pytest.mark.parametrize(
    "kwargs, pattern",
    [({"derivative_test": "no"}, r"derivative_test must be True or False, got 'no'"),
     ({"tolerance": "1e-6"}, r"tolerance must be a positive number \[m\]"),
     ({"max_evaluations": "10"}, r"max_evaluations must be an integer"),
     ({"max_evaluations": 0.5}, r"max_evaluations must be an integer"),
     ({"bound": None}, r"bound must be one of")],
)
def test_visibility_checker_options(cell, kwargs, pattern):
    with pytest.raises(BadParameterError, match=pattern):
        VisibilityChecker(cell["robot"], PinholeCamera.paper(), frame=cell["scene"].camera_frame,
                          **kwargs)


@pytest.mark.parametrize(
    "kwargs, pattern",
    [
        ({"focal_length_mm": HUGE}, r"focal_length_mm must be a positive number \[mm\], got an integer"),
        ({"focal_length_mm": "5"}, r"focal_length_mm must be a positive number \[mm\], got '5'"),
        ({"focal_length_mm": 5, "near": HUGE}, r"near .* positive number \[m\]"),
        ({"focal_length_mm": 5, "far": "far"}, r"far .* positive number \[m\], got 'far'"),
        ({"focal_length_mm": 5, "x_range": (-HUGE, 1)}, r"x_range\[0\] must be a finite number"),
        ({"focal_length_mm": 5, "pixels_per_mm": "ab"}, r"pixels_per_mm must be a pair of numbers"),
        ({"focal_length_mm": 5, "principal_point": 3}, r"principal_point must be a pair of numbers"),
        ({"focal_length_mm": 5, "margin_px": [1]}, r"margin_px must be a non-negative number \[px\]"),
        ({"focal_length_mm": 1e-300}, r"give no finite frustum"),
        ({"focal_length_mm": 5, "x_range": (-1e308, 1e308)}, r"give no finite frustum"),
    ],
)
def test_camera_parameters(kwargs, pattern):
    with pytest.raises(BadParameterError, match=pattern):
        PinholeCamera(**kwargs)


@pytest.mark.parametrize(
    "kwargs, error, pattern",
    [
        ({"position_tolerance": HUGE}, BadParameterError, r"position_tolerance must be a positive"),
        ({"max_iterations": "200"}, BadParameterError, r"max_iterations must be an integer"),
        ({"restarts": 1.5}, BadParameterError, r"restarts must be an integer"),
        ({"seed": "zero"}, BadParameterError, r"seed \(None or an integer >= 0\)"),
        ({"seed": -1}, BadParameterError, r"seed"),
        ({"damping": None}, BadParameterError, r"damping must be a non-negative number"),
        ({"q_init": [HUGE] * 6}, ConfigurationError, r"q_init must be a sequence of 6 numbers"),
        ({"target_pose": pin.SE3(100 * np.eye(3), np.zeros(3))}, GeometryError,
         r"target_pose: the placement's rotation is not a rotation"),
        ({"target_pose": pin.SE3(np.eye(3), np.array([450.0, 0.0, 0.0]))}, BadParameterError,
         r"target_pose is 450 m from the base .* millimetres\? dvc_pin works in metres"),
    ],
)
def test_solve_ik_arguments(cell, kwargs, error, pattern):
    robot = cell["robot"]
    args = {"target_pose": robot.fk(cell["home"], "tool0"), "q_init": cell["home"], **kwargs}
    pose, q_init = args.pop("target_pose"), args.pop("q_init")
    with pytest.raises(error, match=pattern):
        solve_ik(robot, "tool0", pose, q_init, **args)


# ------------------------------------------------------------------ planning
@pytest.mark.parametrize(
    "kwargs, pattern",
    [
        ({"n_vertices": "10"}, r"n_vertices must be an integer in \[2, 10000000\], got '10'"),
        ({"n_vertices": HUGE}, r"n_vertices must be an integer in \[2, 10000000\]"),
        ({"k_neighbours": 0}, r"k_neighbours must be an integer >= 1, got 0"),
        ({"seed": -1}, r"seed must be an integer >= 0, got -1"),
        ({"seed": 1.5}, r"seed must be an integer >= 0"),
        ({"lazy": "no"}, r"lazy must be True or False, got 'no'"),
        ({"progress": None}, r"progress must be True or False, got None"),
        ({"executor": object()}, r"executor must be None \(a process pool\), a concurrent.futures"
                                 r".Executor .* not object"),
        ({"workers": 0}, r"workers must be an integer in \[1, 4096\], got 0"),
        ({"max_samples": -5}, r"max_samples must be an integer >= 1"),
        ({"sampler": 3}, r"sampler must be a name or a callable"),
        ({"sampler": lambda robot, scene, rng, n: "nonsense"},
         r"must return \(candidates, drawn\), got str"),
        ({"sampler": lambda robot, scene, rng, n: ([[0.0, 1.0]], n)},
         r"must return candidates of shape \(m, 6\), got shape \(1, 2\)"),
        ({"sampler": lambda robot, scene, rng, n: ([["a"] * 6], n)}, r"sampler's candidates must be"),
        ({"sampler": lambda robot, scene, rng, n: (np.zeros((3, 6)), "n")}, r"draw count"),
    ],
)
def test_roadmap_build_arguments(cell, kwargs, pattern):
    args = {"n_vertices": 4, "k_neighbours": 2, "progress": False, "executor": SerialExecutor(),
            **kwargs}
    with pytest.raises(BadParameterError, match=pattern):
        Roadmap.build(cell["robot"], cell["scene"], cell["collision"], **args)


def test_roadmap_build_robot_scene_and_checker(cell):
    robot, scene, collision = cell["robot"], cell["scene"], cell["collision"]
    with pytest.raises(BadParameterError, match="robot must be a dvc_pin Robot"):
        Roadmap.build(None, scene, collision, n_vertices=4)  # type: ignore[arg-type]
    with pytest.raises(BadParameterError, match="scene must be a dvc_pin Scene .* not str"):
        Roadmap.build(robot, "ur5_boxes", collision, n_vertices=4)  # type: ignore[arg-type]
    with pytest.raises(BadParameterError, match=r"collision_checker must be a CollisionChecker "
                                                 r"\(or an object with methods check, is_valid\), "
                                                 r"got NoneType"):
        Roadmap.build(robot, scene, None, n_vertices=4)  # type: ignore[arg-type]


def test_a_sampler_giving_nan_rows_loses_them_as_outside(cell):
    def half_nan(robot, scene, rng, n):  # a caller's sampler whose every other row is NaN
        q = np.tile(cell["home"], (n, 1)) + rng.normal(0.0, 0.02, size=(n, robot.nq))
        q[::2] = np.nan
        return q, n

    roadmap = Roadmap.build(cell["robot"], cell["scene"], cell["collision"], n_vertices=4,
                            k_neighbours=2, sampler=half_nan, lazy=True, progress=False)
    assert np.all(np.isfinite(roadmap.vertices))
    assert roadmap.stats.rejected_outside_volume >= roadmap.stats.samples_drawn // 2 - 4


@pytest.mark.parametrize(
    "kwargs, error, pattern",
    [
        ({"visibility_checker": None}, BadParameterError,
         r"visibility_checker must be a VisibilityChecker \(or an object with methods check, "
         r"is_visible\), got NoneType"),
        ({"visibility_checker": object()}, BadParameterError, r"got object without check, is_visible"),
        ({"k_connect": 0}, BadParameterError, r"k_connect must be an integer >= 1, got 0"),
        ({"k_connect": "3"}, BadParameterError, r"k_connect must be an integer >= 1, got '3'"),
        ({"max_dijkstra_calls": 0}, BadParameterError, r"max_dijkstra_calls must be an integer >= 1"),
        ({"replan": None}, BadParameterError, r"replan must be 'lazy', 'paper' or 'restart', got None"),
        ({"target": [HUGE, 0, 0]}, BadTargetError, r"target must be an array of 3 coordinates"),
        ({"target": "abc"}, BadTargetError, r"target must be an array .* got the string"),
        ({"q_start": [HUGE] * 6}, ConfigurationError, r"q_start must be a sequence of 6 numbers"),
    ],
)
def test_plan_arguments(cell, kwargs, error, pattern):
    args = {"q_start": cell["home"], "q_goal": cell["home"], "target": cell["target"],
            "visibility_checker": cell["visibility"], **kwargs}
    with pytest.raises(error, match=pattern):
        cell["roadmap"].plan(args.pop("q_start"), args.pop("q_goal"), args.pop("target"),
                             args.pop("visibility_checker"), **args)


def test_a_start_none_of_whose_connections_certify_is_a_failed_plan(cell):
    """Real checkers: a start in a pocket whose straight edges to its nearest vertices collide."""
    roadmap, robot, collision = cell["roadmap"], cell["robot"], cell["collision"]
    rng = np.random.default_rng(5)
    found = 0
    for _ in range(400):
        q = robot.random_configuration(rng)
        if not collision.is_valid(q):
            continue
        nearest = roadmap.nearest(q, 1)
        if collision.check(q, roadmap.vertices[nearest[0]]).collision_free:
            continue
        target = robot.fk(q, cell["scene"].camera_frame).act(np.array([0.0, 0.0, 0.6]))
        # the search that connects start and goal by edges first (lazy plans add vertices)
        result = roadmap.plan(q, roadmap.vertices[-1], target, cell["visibility"], k_connect=1,
                              replan="restart")
        assert not result.success and result.reason
        connect = [v for v in result.checked if v.kind == "connect" and v.u == Roadmap.START]
        if connect:  # the goal may not see the target: then nothing was connected
            assert not any(v.passed for v in connect)
            assert "no path" in result.reason
            found += 1
        if found == 2:
            break
    assert found >= 1


def test_save_to_a_folder_or_below_a_file(cell, tmp_path):
    with pytest.raises(RoadmapFileError, match=r"it is a folder; give a file name"):
        cell["roadmap"].save(tmp_path)
    (tmp_path / "file").write_text("x")
    with pytest.raises(RoadmapFileError, match=r"'.*file' is a file, not a folder"):
        cell["roadmap"].save(tmp_path / "file" / "r.npz")
    with pytest.raises(RoadmapFileError, match="a file path, not NoneType"):
        cell["roadmap"].save(None)  # type: ignore[arg-type]


def test_every_flipped_bit_of_the_zip_directory_is_a_roadmap_file_error(cell, tmp_path):
    roadmap, robot, scene = cell["roadmap"], cell["robot"], cell["scene"]
    path = roadmap.save(tmp_path / "r.npz")
    data = path.read_bytes()
    directory = data.find(b"PK\x01\x02")  # the central directory, from its first entry on
    assert 0 < directory < len(data)
    flipped = tmp_path / "flipped.npz"
    kinds = set()
    for i in range(directory, len(data)):
        for bit in (0, 7):
            damaged = bytearray(data)
            damaged[i] ^= 1 << bit
            flipped.write_bytes(bytes(damaged))
            try:
                Roadmap.load(flipped, robot, scene, collision_checker=cell["collision"])
            except RoadmapFileError as exc:
                kinds.add(str(exc).split("(")[-1].split(":")[0])
            # a flip the file survives (an unused field) loads the same roadmap
    assert len(kinds) > 1  # several of zipfile's and numpy's errors were met, all typed


# ------------------------------------------------------------------ the CLI
def test_cli_out_on_a_file_is_a_clean_error(tmp_path, capsys):
    a_file = tmp_path / "taken"
    a_file.write_text("x")
    assert main(["paper", "--out", str(a_file), "--repeat", "1"]) == 2
    assert f"--out {str(a_file)!r} is a file; give a folder" in capsys.readouterr().err
    assert main(["binpick", "--out", str(a_file / "below"), "--vertices", "2"]) == 2
    assert "lies below the file" in capsys.readouterr().err
    assert main(["binpick", "--roadmap", str(tmp_path), "--vertices", "2"]) == 2
    assert "--roadmap" in capsys.readouterr().err


@pytest.mark.parametrize(
    "q_a, pattern",
    [
        ("[0, 0, 0, 0, 0]", r"q_a must have shape \(6,\)"),
        ('["a", 0, 0, 0, 0, 0]', r"nor a list of 6 numbers"),
        ("[[0, 0], [0]]", r"nor a list of 6 numbers"),
        ("[1" + "0" * 400 + ", 0, 0, 0, 0, 0]", r"q_a must be an array of numbers"),
        ("[" * 100_000 + "]" * 100_000, r"nor a list of 6 numbers"),
        ("[NaN, 0, 0, 0, 0, 0]", r"q_a must be finite"),
        ("a,b", r"nor a list of 6 numbers"),
        ("{}", r"nor a list of 6 numbers"),
    ],
)
def test_cli_configurations_that_are_not_lists_of_numbers(q_a, pattern, capsys):
    assert main(["check-collision", "ur5_boxes", q_a, "home"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("dvc-pin check-collision: error:") and "Traceback" not in err
    assert re.search(pattern, err), err


def test_cli_json_is_strict(capsys):
    # a motion that collides: no certified clearance (NaN inside), printed as null
    code = main(["check-collision", "ur5_boxes", "home", "[0.8, -1.5708, 0, -1.5708, 0, 0]",
                 "--json"])
    out = capsys.readouterr().out
    assert code in (0, 1)
    assert "NaN" not in out and "Infinity" not in out
    data = json.loads(out, parse_constant=lambda c: pytest.fail(f"non-JSON constant {c}"))
    assert isinstance(data["collision_free"], bool)


def test_cli_nan_padding_is_refused(capsys):
    assert main(["check-collision", "ur5_boxes", "home", "home", "--padding", "nan"]) == 2
    assert "padding must be a non-negative number" in capsys.readouterr().err


def test_executor_of_another_kind_is_refused_before_work(cell):
    class Pretend:  # has submit, but is not an Executor
        def submit(self, fn, *args):
            raise AssertionError("never called")

    with pytest.raises(BadParameterError, match="not Pretend"):
        Roadmap.build(cell["robot"], cell["scene"], cell["collision"], n_vertices=4,
                      executor=Pretend(), progress=False)  # type: ignore[arg-type]
    with cf.ThreadPoolExecutor(1) as pool:  # a real one is accepted
        built = Roadmap.build(cell["robot"], cell["scene"], cell["collision"], n_vertices=4,
                              k_neighbours=2, executor=pool, progress=False)
    assert built.graph.number_of_nodes() == 4



def test_robot_and_roadmap_loading_arguments(cell, tmp_path):
    from dvc_pin import load_robot

    robot, scene = cell["robot"], cell["scene"]
    with pytest.raises(BadParameterError, match=r"a robot is a name \(.*irb6600.*\) or the path "
                                                 r"of a URDF file, not NoneType"):
        load_robot(None)  # type: ignore[arg-type]
    with pytest.raises(BadParameterError, match="package_dirs must be a list of folders"):
        load_robot("irb6600", package_dirs="/opt/ros")  # type: ignore[arg-type]
    copy = robot.copy()
    with pytest.raises(BadParameterError, match="a frame's name must be a non-empty string, got 3"):
        copy.add_frame(3, "tool0", pin.SE3.Identity())  # type: ignore[arg-type]
    with pytest.raises(BadParameterError, match=r"rng must be a numpy.random.Generator"):
        robot.random_configuration(0)  # type: ignore[arg-type]
    with pytest.raises(RoadmapFileError, match="loaded from a file path, not NoneType"):
        Roadmap.load(None, robot, scene)  # type: ignore[arg-type]
    path = cell["roadmap"].save(tmp_path / "r.npz")
    with pytest.raises(BadParameterError, match="robot must be a dvc_pin Robot"):
        Roadmap.load(path, "ur5", scene)  # type: ignore[arg-type]
    with pytest.raises(BadParameterError, match="collision_checker must be a CollisionChecker"):
        Roadmap.load(path, robot, scene, collision_checker=object())  # type: ignore[arg-type]
    assert Roadmap.load(path, robot, scene).graph.number_of_nodes() == cell["roadmap"].graph.number_of_nodes()
