"""Fuzzing the public API: whatever the arguments, only a DvcPinError (or an answer) comes out.

Each test starts from arguments that are valid and spoils a few of them at a time (NaN,
infinities, integers beyond float range, negative and zero counts, strings, None, wrong
shapes, ragged lists, objects), so a call gets past the first checks and reaches the
code below them. Any other exception (``TypeError``, ``ValueError``, ``OverflowError``,
``KeyError``, a networkx or YAML error) fails the test; so would a crash of the
interpreter. Hypothesis runs derandomized (a fixed seed) with a bounded number of
examples, so the file runs the same cases every time, in well under a minute
(``DVC_PIN_FUZZ_EXAMPLES=1000`` explores further).

When an answer comes back, it is checked for what it must say: a result object of the
right kind, ``visible``/``collision_free`` a bool, a plan either a path with
waypoints or a failure with a reason.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import functools
import io
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dvc_pin import (
    CollisionChecker,
    PinholeCamera,
    Roadmap,
    VisibilityChecker,
    load_scene,
    solve_ik,
)
from dvc_pin.errors import DvcPinError
from dvc_pin.planning import SerialExecutor

EXAMPLES = int(os.environ.get("DVC_PIN_FUZZ_EXAMPLES", "60"))  # per test; more to explore
FUZZ = settings(
    derandomize=True,
    deadline=None,
    max_examples=EXAMPLES,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

# Values that are wrong for almost every argument.
BAD_SCALARS: tuple[Any, ...] = (
    math.nan, math.inf, -math.inf, 10**400, -(10**400), -1, 0, 1e308, -1e-300, 2**63,
    "abc", "", "1.0", "no", None, True, b"x", 1j, [], [1.0, 2.0], {"a": 1}, object(),
)
bad_scalar = st.sampled_from(BAD_SCALARS)


def _spoiled_array(valid: np.ndarray) -> st.SearchStrategy[Any]:
    """Ways to break an array that was valid: an element, the shape, the type."""
    n = valid.shape[-1] if valid.ndim else 1
    element = st.tuples(st.integers(0, valid.size - 1), bad_scalar).map(
        lambda iv: _with_element(valid, *iv))
    return st.one_of(
        element,
        st.just(valid[..., :-1].tolist()),  # one number short
        st.just(np.concatenate([valid, valid[..., :1]], axis=-1).tolist()),  # one too many
        st.just([valid.tolist(), valid[..., :-1].tolist()]),  # ragged
        st.just(valid.reshape(1, -1).tolist() if valid.ndim == 1 else valid[0].tolist()),
        st.just((valid * 57.29578).tolist()),  # degrees instead of radians
        st.just((valid * 1000.0).tolist()),  # millimetres instead of metres
        st.just(",".join(map(str, valid.reshape(-1)))),  # a string
        st.just([str(v) for v in valid.reshape(-1)]),  # strings
        st.just([10**400] * n),
        bad_scalar,
    )


def _with_element(valid: np.ndarray, i: int, value: Any) -> list[Any]:
    flat: list[Any] = valid.reshape(-1).tolist()
    flat[i] = value
    if valid.ndim == 2:
        width = valid.shape[1]
        return [flat[r * width:(r + 1) * width] for r in range(valid.shape[0])]
    return flat


def _maybe_spoil(data: st.DataObject, valid: dict[str, Any],
                 spoilers: dict[str, st.SearchStrategy[Any]]) -> dict[str, Any]:
    """``valid`` with zero to two of its entries replaced by a spoiled value."""
    names = sorted(spoilers)
    chosen = data.draw(st.lists(st.sampled_from(names), max_size=2, unique=True), label="spoiled")
    out = dict(valid)
    for name in chosen:
        out[name] = data.draw(spoilers[name], label=name)
    return out


def _answer_or_dvc_pin_error(fn, *args, **kwargs) -> Any:
    """``fn(...)``, or None if it raised a DvcPinError; anything else fails the test."""
    try:
        return fn(*args, **kwargs)
    except DvcPinError as exc:
        assert str(exc), f"{type(exc).__name__} without a message"
        return None


# -------------------------------------------------------------- the cells
@functools.cache
def _cell() -> dict[str, Any]:
    scene = load_scene("bin_picking")
    robot = scene.robot
    camera = PinholeCamera.paper()
    collision = CollisionChecker(robot, scene, max_evaluations=3000)
    visibility = VisibilityChecker(robot, camera, frame=scene.camera_frame, max_evaluations=3000)
    roadmap = Roadmap.build(robot, scene, collision, n_vertices=8, k_neighbours=3, seed=0,
                            lazy=True, progress=False)
    return {"scene": scene, "robot": robot, "camera": camera, "collision": collision,
            "visibility": visibility, "roadmap": roadmap}


def _q(data: st.DataObject, robot, label: str) -> np.ndarray:
    u = data.draw(st.lists(st.floats(0.0, 1.0), min_size=robot.nq, max_size=robot.nq), label=label)
    return robot.lower + np.asarray(u) * (robot.upper - robot.lower)


def _near(data: st.DataObject, q: np.ndarray, label: str) -> np.ndarray:
    """A configuration a short way from ``q`` (short segments keep the checks cheap)."""
    robot = _cell()["robot"]
    step = data.draw(st.lists(st.floats(-0.2, 0.2), min_size=robot.nq, max_size=robot.nq),
                     label=label)
    return np.clip(q + np.asarray(step), robot.lower, robot.upper)


def _target_in_view(data: st.DataObject, q: np.ndarray) -> np.ndarray:
    cell = _cell()
    xyz = data.draw(st.tuples(st.floats(-0.2, 0.2), st.floats(-0.2, 0.2), st.floats(0.1, 2.0)),
                    label="target_in_camera")
    return cell["robot"].fk(q, cell["scene"].camera_frame).act(np.array(xyz))


# ------------------------------------------------------------ checkers
@FUZZ
@given(st.data())
def test_fuzz_visibility_checker(data):
    cell = _cell()
    robot = cell["robot"]
    q_a = _q(data, robot, "q_a")
    q_b = _near(data, q_a, "q_b")
    valid = {"frame": cell["scene"].camera_frame, "bound": "tight", "tolerance": 1e-6,
             "max_evaluations": 2000, "derivative_test": False, "q_a": q_a, "q_b": q_b,
             "target": _target_in_view(data, q_a), "record": False}
    spoilers = {
        "frame": st.one_of(bad_scalar, st.just("no_such_frame")),
        "bound": st.one_of(bad_scalar, st.just("paper")),
        "tolerance": bad_scalar, "max_evaluations": bad_scalar,
        "derivative_test": st.one_of(bad_scalar, st.just(True)),
        "q_a": _spoiled_array(q_a), "q_b": _spoiled_array(q_b),
        "target": _spoiled_array(valid["target"]), "record": bad_scalar,
    }
    a = _maybe_spoil(data, valid, spoilers)
    checker = _answer_or_dvc_pin_error(
        VisibilityChecker, robot, cell["camera"], frame=a["frame"], bound=a["bound"],
        tolerance=a["tolerance"], max_evaluations=a["max_evaluations"],
        derivative_test=a["derivative_test"])
    if checker is None:
        return
    result = _answer_or_dvc_pin_error(checker.check, a["q_a"], a["q_b"], a["target"],
                                      record=a["record"])
    if result is not None:
        assert isinstance(result.visible, bool) and result.evaluations >= 0
        assert result.visible or result.reason
    path = _answer_or_dvc_pin_error(checker.check_path, [a["q_a"], a["q_b"], q_a], a["target"])
    if path is not None:
        assert isinstance(path.visible, bool) and (path.visible or path.failed_segment is not None)
    for method in (checker.clearance, checker.is_visible, checker.image_point):
        _answer_or_dvc_pin_error(method, a["q_a"], a["target"])
    _answer_or_dvc_pin_error(checker.image_trajectory, a["q_a"], a["q_b"], a["target"],
                             n=data.draw(st.one_of(st.integers(2, 20), bad_scalar), label="n"))


@FUZZ
@given(st.data())
def test_fuzz_collision_checker(data):
    cell = _cell()
    robot, scene = cell["robot"], cell["scene"]
    q_a = _q(data, robot, "q_a")
    q_b = _near(data, q_a, "q_b")
    valid = {"padding": 0.0, "tolerance": 1e-6, "max_evaluations": 3000, "bound": "tight",
             "try_tight": 0.0, "self_collision": False, "srdf": None, "convex_hulls": True,
             "q_a": q_a, "q_b": q_b, "record": False}
    spoilers = {
        "record": st.one_of(bad_scalar, st.just(True)),
        "padding": st.one_of(bad_scalar, st.just(0.05)), "tolerance": bad_scalar,
        "max_evaluations": bad_scalar, "bound": st.one_of(bad_scalar, st.just("independent")),
        "try_tight": bad_scalar, "self_collision": bad_scalar, "srdf": bad_scalar,
        "convex_hulls": bad_scalar, "q_a": _spoiled_array(q_a), "q_b": _spoiled_array(q_b),
    }
    a = _maybe_spoil(data, valid, spoilers)
    options = {k: a[k] for k in ("padding", "tolerance", "max_evaluations", "bound", "try_tight",
                                 "self_collision", "srdf", "convex_hulls")}
    if options == {k: valid[k] for k in options}:
        checker = cell["collision"]  # built once: building is the slow part
    else:
        checker = _answer_or_dvc_pin_error(CollisionChecker, robot, scene, **options)
    if checker is None:
        return
    result = _answer_or_dvc_pin_error(checker.check, a["q_a"], a["q_b"], record=a["record"])
    if result is not None:
        assert isinstance(result.collision_free, bool)
        assert result.collision_free or result.reason
    path = _answer_or_dvc_pin_error(checker.check_path, [a["q_a"], a["q_b"]])
    if path is not None:
        assert all(isinstance(r.collision_free, bool) for r in path)
    for method in (checker.is_valid, checker.in_collision, checker.clearance, checker.distances):
        _answer_or_dvc_pin_error(method, a["q_a"])


# --------------------------------------------------------------- camera, IK
@FUZZ
@given(st.data())
def test_fuzz_camera(data):
    valid = {"focal_length_mm": data.draw(st.floats(0.5, 50.0), label="f"),
             "pixels_per_mm": (100.0, 100.0), "principal_point": (0.0, 0.0),
             "x_range": (-320.0, 320.0), "y_range": (-240.0, 240.0), "margin_px": 0.0,
             "near": None, "far": None}
    pair = st.one_of(bad_scalar, st.tuples(bad_scalar, st.floats(-1e3, 1e3)),
                     st.tuples(st.floats(allow_nan=True), st.floats(allow_nan=True)),
                     st.just((1.0, 2.0, 3.0)), st.just("ab"))
    spoilers = {
        "focal_length_mm": st.one_of(bad_scalar, st.floats()),
        "pixels_per_mm": pair, "principal_point": pair, "x_range": pair, "y_range": pair,
        "margin_px": st.one_of(bad_scalar, st.floats(0, 1000)),
        "near": st.one_of(bad_scalar, st.floats(0.01, 5.0)),
        "far": st.one_of(bad_scalar, st.floats(0.01, 5.0)),
    }
    a = _maybe_spoil(data, valid, spoilers)
    camera = _answer_or_dvc_pin_error(PinholeCamera, **a)
    if camera is None:
        return
    assert np.all(np.isfinite(camera.frustum.normals))
    point = data.draw(st.one_of(
        st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 3)).map(list),
        _spoiled_array(np.array([0.1, 0.0, 1.0]))), label="p_cam")
    for method in (camera.frustum.clearance, camera.frustum.contains,
                   camera.frustum.face_distances, camera.project):
        _answer_or_dvc_pin_error(method, point)
    _answer_or_dvc_pin_error(camera.ray, *data.draw(st.tuples(st.one_of(st.floats(), bad_scalar),
                                                              st.floats(-500, 500)), label="px"))


@FUZZ
@given(st.data())
def test_fuzz_solve_ik(data):
    cell = _cell()
    robot = cell["robot"]
    q_goal = _q(data, robot, "q_goal")
    pose = robot.fk(q_goal, "tool0")
    valid = {"frame": "tool0", "target_pose": pose, "q_init": _near(data, q_goal, "q_init"),
             "position_tolerance": 1e-6, "rotation_tolerance": 1e-6, "max_iterations": 30,
             "damping": 1e-10, "max_step": 0.5, "restarts": 0, "seed": 0}
    spoilers = {
        "frame": st.one_of(bad_scalar, st.just("no_such_frame")),
        "target_pose": st.one_of(
            bad_scalar, st.just(np.eye(4)),
            st.just(pin.SE3(100.0 * np.eye(3), np.zeros(3))),
            st.just(pin.SE3(np.eye(3), np.array([1e308, 0.0, 0.0])))),
        "q_init": _spoiled_array(valid["q_init"]),
        "position_tolerance": bad_scalar, "rotation_tolerance": bad_scalar,
        "max_iterations": bad_scalar, "damping": bad_scalar, "max_step": bad_scalar,
        "restarts": st.one_of(bad_scalar, st.just(2)), "seed": bad_scalar,
    }
    a = _maybe_spoil(data, valid, spoilers)
    frame, pose, q_init = a.pop("frame"), a.pop("target_pose"), a.pop("q_init")
    result = _answer_or_dvc_pin_error(solve_ik, robot, frame, pose, q_init, **a)
    if result is not None:
        assert result.position_error <= a["position_tolerance"]
        assert np.all(result.q >= robot.lower) and np.all(result.q <= robot.upper)


# ------------------------------------------------------------- scene files
GOOD_SCENE: dict[str, Any] = {
    "name": "fuzz",
    "robot": "irb6600",
    "base": {"xyz": [0.0, 0.0, 0.0], "rpy": [0.0, 0.0, 0.0]},
    "camera": {"name": "camera", "parent": "tool0", "xyz": [0.0, 0.0, 0.0]},
    "tool": {"name": "tool", "parent": "camera", "xyz": [0.0, 0.0, 0.1]},
    "targets": {"pick": [1.8, 0.1, 0.15]},
    "sampling_volume": {"lower": [1.1, -0.7, 0.2], "upper": [2.5, 0.7, 1.6]},
    "configurations": {"start": [0.0, 0.3, 0.0, 0.0, 1.2, 0.0]},
    "obstacles": [
        {"name": "floor", "halfspace": {"normal": [0, 0, 1], "offset": 0}},
        {"name": "crate", "box": {"size": [0.4, 0.3, 0.2]}, "xyz": [1.0, 0.5, 0.1]},
        {"name": "pole", "cylinder": {"radius": 0.05, "length": 1.0}, "xyz": [0, 1, 0.5]},
        {"name": "ball", "sphere": {"radius": 0.1}, "xyz": [1, 1, 1]},
        {"name": "bin", "bin": {"inner_size": [1.0, 0.8, 0.5], "wall_thickness": 0.03}},
        {"name": "part", "mesh": {"file": str(Path(__file__).parent / "data" / "part.stl"),
                                  "scale": 1.0, "as": "convex"}, "xyz": [1.0, 0.0, 1.0]},
    ],
}
# YAML snippets for a value: wrong types, tags, anchors, special floats, huge numbers
BAD_YAML_VALUES = (
    ".nan", ".inf", "-.inf", "1" + "0" * 400, "-1", "0", "abc", "''", "~", "true", "[]", "{}",
    "[1, 2]", "[[1, 2], [3]]", "!foo 1", "!!python/object:os.system ls", "!!binary aGk=",
    "&a 1", "*a", "2001-01-01", "!!int abc", "[.nan, 0, 0]", "[1e400, 0, 0]", "[a, b, c]",
    "{<<: {a: 1}}", "[" * 40 + "]" * 40, "'\\x00'", "\"\\u0000\"",
)


def _paths(node: Any, prefix: tuple = ()) -> list[tuple]:
    """Every key path of a nested dict/list, leaves and inner nodes."""
    out = [prefix] if prefix else []
    if isinstance(node, dict):
        for k, v in node.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += _paths(v, (*prefix, i))
    return out


SCENE_PATHS = _paths(GOOD_SCENE)
_MARK = "__FUZZ_VALUE__"


def _scene_text(data: st.DataObject) -> str:
    """The good scene with a few values replaced by bad YAML snippets, or its text mangled."""
    import copy

    scene = copy.deepcopy(GOOD_SCENE)
    chosen = data.draw(st.lists(st.sampled_from(SCENE_PATHS), max_size=2, unique=True),
                       label="paths")
    snippets = []
    for path in chosen:
        parent: Any = scene
        try:
            for key in path[:-1]:
                parent = parent[key]
            parent[path[-1]] = f"{_MARK}{len(snippets)}"
        except (KeyError, IndexError, TypeError):
            continue  # an earlier replacement removed this path
        snippets.append(data.draw(st.sampled_from(BAD_YAML_VALUES), label=str(path)))
    text = yaml.safe_dump(scene, sort_keys=False, default_flow_style=True, width=10**6)
    for i, snippet in enumerate(snippets):
        text = text.replace(f"'{_MARK}{i}'", snippet).replace(f"{_MARK}{i}", snippet)
    if data.draw(st.booleans(), label="mangle"):
        position = data.draw(st.integers(0, len(text)), label="at")
        junk = data.draw(st.sampled_from(["\x00", "\xff", ":", "- ", "{", "]", "\t", "&x ", "*x",
                                          "!t ", "\n  - ", "#", "\"", "'", "%YAML 1.1\n---\n"]),
                         label="junk")
        text = text[:position] + junk + text[position:]
    return text


@FUZZ
@given(st.data())
def test_fuzz_load_scene(data):
    text = _scene_text(data)
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "scene.yaml"
        if data.draw(st.booleans(), label="bytes"):
            path.write_bytes(text.encode("utf-8", "surrogateescape"))
        else:
            path.write_bytes(text.encode("latin-1", "replace"))
        scene = _answer_or_dvc_pin_error(load_scene, path)
    if scene is not None:
        assert scene.robot.name == "irb6600"
        for name in scene.targets:
            assert np.asarray(scene.targets[name]).shape == (3,)
        with pytest.raises(DvcPinError):
            scene.targets["__missing__"]


@FUZZ
@given(st.one_of(bad_scalar, st.text(max_size=30), st.binary(max_size=10)))
def test_fuzz_load_scene_names(name):
    if isinstance(name, str) and name in ("bin_picking", "ur5_boxes"):
        return
    _answer_or_dvc_pin_error(load_scene, name)


# ------------------------------------------------------------------ planning
@settings(FUZZ, max_examples=max(1, 2 * EXAMPLES // 3))
@given(st.data())
def test_fuzz_roadmap_build(data):
    cell = _cell()
    robot, scene = cell["robot"], cell["scene"]
    valid = {"n_vertices": data.draw(st.integers(2, 6), label="n"),
             "k_neighbours": data.draw(st.integers(1, 3), label="k"), "seed": 0,
             "sampler": "joints", "lazy": True, "executor": SerialExecutor(), "progress": False,
             "max_samples": None, "workers": None}
    spoilers = {
        "n_vertices": bad_scalar, "k_neighbours": bad_scalar, "seed": bad_scalar,
        "sampler": st.one_of(bad_scalar, st.just(lambda r, s, g, n: (np.full((n, 6), np.nan), n)),
                             st.just(lambda r, s, g, n: (np.zeros((n, 5)), n)),
                             st.just(lambda r, s, g, n: None)),
        "lazy": st.one_of(bad_scalar, st.just(False)),
        "executor": st.one_of(bad_scalar, st.just(cf.ThreadPoolExecutor)),  # the class
        "progress": bad_scalar, "max_samples": st.one_of(bad_scalar, st.just(3)),
        "workers": bad_scalar,
    }
    a = _maybe_spoil(data, valid, spoilers)
    roadmap = _answer_or_dvc_pin_error(Roadmap.build, robot, scene, cell["collision"], **a)
    if roadmap is not None:
        assert len(roadmap.vertices) == a["n_vertices"]
        assert np.all(np.isfinite(roadmap.vertices))


@settings(FUZZ, max_examples=max(1, 2 * EXAMPLES // 3))
@given(st.data())
def test_fuzz_plan(data):
    cell = _cell()
    robot, roadmap = cell["robot"], cell["roadmap"]
    q_start = roadmap.vertices[data.draw(st.integers(0, len(roadmap.vertices) - 1), label="s")]
    q_goal = _near(data, q_start, "q_goal")
    valid = {"q_start": q_start, "q_goal": q_goal, "target": _target_in_view(data, q_start),
             "visibility_checker": cell["visibility"], "replan": "paper", "k_connect": 2,
             "max_dijkstra_calls": 20}
    spoilers = {
        "q_start": _spoiled_array(q_start), "q_goal": st.one_of(_spoiled_array(q_goal),
                                                                st.just(_q(data, robot, "far"))),
        "target": _spoiled_array(valid["target"]),
        "visibility_checker": st.one_of(bad_scalar, st.just(cell["collision"])),
        "replan": st.one_of(bad_scalar, st.just("restart")),
        "k_connect": st.one_of(bad_scalar, st.just(None), st.just(100)),
        "max_dijkstra_calls": st.one_of(bad_scalar, st.just(1)),
    }
    a = _maybe_spoil(data, valid, spoilers)
    result = _answer_or_dvc_pin_error(roadmap.plan, a.pop("q_start"), a.pop("q_goal"),
                                      a.pop("target"), a.pop("visibility_checker"), **a)
    if result is not None:
        assert isinstance(result.success, bool)
        if result.success:
            assert len(result.waypoints) >= 2 and not result.reason
        else:
            assert result.reason and len(result.waypoints) == 0


@settings(FUZZ, max_examples=max(1, EXAMPLES // 3))
@given(st.one_of(bad_scalar, st.just("folder"), st.just("below_a_file")))
def test_fuzz_roadmap_save(where):
    roadmap = _cell()["roadmap"]
    with tempfile.TemporaryDirectory() as folder:
        (Path(folder) / "a_file").write_text("x")
        path: Any = where
        if where == "folder":
            path = folder
        elif where == "below_a_file":
            path = Path(folder) / "a_file" / "r.npz"
        elif isinstance(where, str):
            path = Path(folder) / where  # never beside the tests
        written = _answer_or_dvc_pin_error(roadmap.save, path)
        if written is not None:
            assert Path(written).is_file()


@settings(FUZZ, max_examples=max(1, EXAMPLES // 3))
@given(st.data())
def test_fuzz_roadmap_load(data):
    cell = _cell()
    with tempfile.TemporaryDirectory() as folder:
        path = cell["roadmap"].save(Path(folder) / "r.npz")
        valid = {"path": path, "robot": cell["robot"], "scene": cell["scene"],
                 "collision_checker": None}
        spoilers = {"path": st.one_of(bad_scalar, st.just(folder), st.just(Path(folder) / "no")),
                    "robot": bad_scalar, "scene": bad_scalar,
                    "collision_checker": st.one_of(bad_scalar, st.just(cell["visibility"]))}
        a = _maybe_spoil(data, valid, spoilers)
        if isinstance(a["path"], str) and a["path"] != folder:
            a["path"] = Path(folder) / a["path"]
        if data.draw(st.booleans(), label="damage"):
            raw = bytearray(path.read_bytes())
            at = data.draw(st.integers(0, len(raw) - 1), label="byte")
            raw[at] ^= 1 << data.draw(st.integers(0, 7), label="bit")
            path.write_bytes(bytes(raw))
        loaded = _answer_or_dvc_pin_error(Roadmap.load, a["path"], a["robot"], a["scene"],
                                          collision_checker=a["collision_checker"])
    if loaded is not None:
        assert loaded.graph.number_of_nodes() == len(cell["roadmap"].vertices)


# ------------------------------------------------------------------ the CLI
CLI_TEXTS = ("start", "pick", "missing", "[0, 0.3, 0, 0, 1.2, 0]", "0,0.3,0,0,1.2,0", "[NaN, 0, 0, 0, 0, 0]",
             "[1e999, 0, 0, 0, 0, 0]", "[" * 50 + "]" * 50, '["a"]', "{}", "[[0], [1, 2]]", "",
             ",", "[0, 0, 0, 0, 0, 0, 0]", "[1" + "0" * 400 + ", 0, 0, 0, 0, 0]", "[true, 0, 0, 0, 0, 0]",
             "[null, 0, 0, 0, 0, 0]", "[57, 0, 0, 0, 0, 0]")


@settings(FUZZ, max_examples=max(1, EXAMPLES // 3))
@given(st.sampled_from(CLI_TEXTS), st.sampled_from(CLI_TEXTS),
       st.lists(st.sampled_from(["--json", "--padding=nan", "--padding=-1", "--padding=0.01",
                                 "--tolerance=0", "--tolerance=inf", "--bound=exact",
                                 "--self-collision"]), max_size=3, unique=True))
def test_fuzz_cli_check_collision(q_a, q_b, options):
    from dvc_pin.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["check-collision", "bin_picking", q_a, q_b, *options])
    assert code in (0, 1, 2)
    if code == 2:
        assert err.getvalue().startswith("dvc-pin check-collision: error:")
    elif "--json" in options:
        assert "NaN" not in out.getvalue() and "Infinity" not in out.getvalue()
        assert isinstance(json.loads(out.getvalue())["collision_free"], bool)
