"""Roadmap files (dvc_pin/planning/storage.py): content fingerprints, refusals, re-certification.

A roadmap's edges are certified for the model they were checked on. Each case here is a
way the model can differ from the one a file was built for — an obstacle added to a scene
built in code, a moved base, a changed mesh file, geometry added to the robot in code, a
checker on other obstacles — and each must be refused, naming what differs. The file's
hash catches corruption but not tampering; ``verify`` catches tampering.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from _cells import edited_cell, plate, post, with_camera_body

from dvc_pin import CollisionChecker, load_robot, load_scene
from dvc_pin.errors import BadParameterError, RoadmapFileError
from dvc_pin.planning import Roadmap, SerialExecutor, storage
from dvc_pin.planning.graph import candidate_pairs

DATA = Path(__file__).parent / "data"
BUILD = {"n_vertices": 25, "k_neighbours": 5, "seed": 3, "executor": SerialExecutor(), "progress": False}


def _build(scene, **kw):
    checker = CollisionChecker(scene.robot, scene, self_collision=True)
    return Roadmap.build(scene.robot, scene, checker, **{**BUILD, **kw})


# ------------------------------------------------------------------ fingerprints
def test_scenes_built_in_code_have_content_fingerprints():
    empty = edited_cell(camera_body=False, obstacles=())
    fp = empty.fingerprint()
    assert len(fp) == 64 and empty.checksum == fp
    with_plate = dataclasses.replace(empty, obstacles=(plate(),))
    assert with_plate.fingerprint() != fp
    assert dataclasses.replace(empty, obstacles=(plate(),)).fingerprint() == with_plate.fingerprint()
    assert dataclasses.replace(empty, obstacles=(plate(z=0.26),)).fingerprint() != with_plate.fingerprint()
    # what no verdict depends on does not count: colours, targets
    recoloured = dataclasses.replace(plate(), color=(1.0, 0.0, 0.0, 1.0))
    assert dataclasses.replace(empty, obstacles=(recoloured,)).fingerprint() == with_plate.fingerprint()
    targeted = dataclasses.replace(with_plate, targets={"t": np.array([0.5, 0.0, 0.5])})
    assert targeted.fingerprint() == with_plate.fingerprint()
    # the robot as edited in code counts
    assert dataclasses.replace(empty, robot=with_camera_body(load_robot("ur5"))).fingerprint() != fp


def test_the_roadmap_checksum_of_an_in_code_scene_is_its_content():
    empty = _build(edited_cell(camera_body=False, obstacles=()), lazy=True)
    walled = _build(edited_cell(camera_body=False, obstacles=(plate(),)), lazy=True)
    assert empty.checksum and walled.checksum and empty.checksum != walled.checksum


# ------------------------------------------------------------------ refusals
def test_a_roadmap_for_an_empty_scene_is_refused_in_a_scene_with_a_plate(tmp_path):
    empty = edited_cell(camera_body=False, obstacles=())
    path = _build(empty).save(tmp_path / "empty.npz")
    Roadmap.load(path, empty.robot, empty)  # the same cell: accepted
    walled = dataclasses.replace(empty, obstacles=(plate(),))
    with pytest.raises(RoadmapFileError, match="obstacles added 'plate'"):
        Roadmap.load(path, walled.robot, walled)
    moved = dataclasses.replace(empty, obstacles=(dataclasses.replace(plate(), name="p"),))
    with pytest.raises(RoadmapFileError, match="added 'p'"):
        Roadmap.load(path, moved.robot, moved)
    with pytest.raises(RoadmapFileError, match="built in scene 'edited_in_code' and is loaded without"):
        Roadmap.load(path, empty.robot, None)


def test_an_obstacle_moved_or_removed_is_named(tmp_path):
    scene = edited_cell(camera_body=False)
    path = _build(scene, lazy=True).save(tmp_path / "r.npz")
    lowered = dataclasses.replace(scene, obstacles=(plate(z=0.15), post()))
    with pytest.raises(RoadmapFileError, match=r"changed \(shape or placement\) 'plate'"):
        Roadmap.load(path, lowered.robot, lowered)
    fewer = dataclasses.replace(scene, obstacles=(post(),))
    with pytest.raises(RoadmapFileError, match="removed 'plate'"):
        Roadmap.load(path, fewer.robot, fewer)


def test_geometry_added_to_the_robot_in_code_is_refused(tmp_path):
    scene = edited_cell(camera_body=False)
    path = _build(scene, lazy=True).save(tmp_path / "r.npz")
    bodied = dataclasses.replace(scene, robot=with_camera_body(load_robot("ur5")))
    with pytest.raises(RoadmapFileError, match="collision geometry"):
        Roadmap.load(path, bodied.robot, bodied)


def test_a_moved_base_is_refused(tmp_path):
    text = (Path(load_scene("ur5_boxes").path)).read_text()
    (tmp_path / "a.yaml").write_text(text)
    moved = text.replace("base: {xyz: [0, 0, 0]", "base: {xyz: [0, 0, 0.05]")
    assert moved != text
    (tmp_path / "b.yaml").write_text(moved)
    scene = load_scene(tmp_path / "a.yaml")
    path = _build(scene, lazy=True).save(tmp_path / "r.npz")
    Roadmap.load(path, scene.robot, scene)
    other = load_scene(tmp_path / "b.yaml")
    with pytest.raises(RoadmapFileError, match="moved base"):
        Roadmap.load(path, other.robot, other)


def test_a_changed_mesh_file_is_refused(tmp_path):
    import trimesh

    mesh = trimesh.load(DATA / "part.stl")
    mesh.export(tmp_path / "part.stl")
    (tmp_path / "cell.yaml").write_text(
        "robot: ur5\nobstacles:\n"
        "  - {name: part, mesh: {file: part.stl, scale: 1.0}, xyz: [0.4, 0.3, 0.2]}\n")
    scene = load_scene(tmp_path / "cell.yaml")
    path = _build(scene, lazy=True).save(tmp_path / "r.npz")
    Roadmap.load(path, scene.robot, scene)
    grown = mesh.copy()
    grown.vertices[np.argmax(grown.vertices[:, 0])] *= 1.5  # the hull's outermost point moves
    grown.export(tmp_path / "part.stl")
    again = load_scene(tmp_path / "cell.yaml")
    with pytest.raises(RoadmapFileError, match=r"changed \(shape or placement\) 'part'"):
        Roadmap.load(path, again.robot, again)


def test_a_checker_on_other_obstacles_is_refused(tmp_path):
    scene = edited_cell(camera_body=False)
    path = _build(scene, lazy=True).save(tmp_path / "r.npz")
    elsewhere = dataclasses.replace(scene, obstacles=(plate(),))
    stray = CollisionChecker(scene.robot, elsewhere, self_collision=True)
    with pytest.raises(RoadmapFileError, match="fingerprint"):
        Roadmap.load(path, scene.robot, scene, collision_checker=stray)
    with pytest.raises(RoadmapFileError, match="settings"):
        padded = CollisionChecker(scene.robot, scene, self_collision=True, padding=0.01)
        Roadmap.load(path, scene.robot, scene, collision_checker=padded)


def test_files_of_format_2_are_refused_with_a_rebuild_hint(tmp_path):
    scene = edited_cell(camera_body=False, obstacles=())
    path = _build(scene, lazy=True).save(tmp_path / "r.npz")
    arrays, meta = storage.read_roadmap_file(path)
    storage.write_roadmap_file(path, arrays, {**meta, "format": "dvc_pin.planning/2"})
    with pytest.raises(RoadmapFileError, match="older format 'dvc_pin.planning/2'.*rebuild it"):
        Roadmap.load(path, scene.robot, scene)


# ------------------------------------------------------------------ verify
@pytest.fixture(scope="module")
def tampered(tmp_path_factory):
    """A plate cell's roadmap, and a copy with a colliding candidate edge stored as certified.

    The copy is written with a matching payload hash: tampering that the hash cannot see.
    """
    scene = edited_cell(camera_body=False, obstacles=(plate(),))
    roadmap = _build(scene)
    folder = tmp_path_factory.mktemp("verify")
    honest = roadmap.save(folder / "honest.npz")
    arrays, meta = storage.read_roadmap_file(honest)
    kept = {tuple(e) for e in arrays["edges"].tolist()}
    checker = roadmap.collision_checker
    bad = next((int(i), int(j)) for i, j in candidate_pairs(roadmap.vertices, 5)
               if (int(i), int(j)) not in kept
               and not checker.check(roadmap.vertices[i], roadmap.vertices[j]).collision_free)
    forged = dict(arrays)
    forged["edges"] = np.vstack([arrays["edges"], [bad]]).astype("<i8")
    forged["weights"] = np.append(arrays["weights"], 1.0)
    forged["certified"] = np.append(arrays["certified"], True)
    forged["evaluations"] = np.append(arrays["evaluations"], 1).astype("<i8")
    forged["distance_queries"] = np.append(arrays["distance_queries"], 1).astype("<i8")
    forged["clearance_lower_bound"] = np.append(arrays["clearance_lower_bound"], 0.1)
    path = storage.write_roadmap_file(folder / "forged.npz", forged, meta)
    return scene, honest, path, bad, len(forged["edges"])


def test_verify_recertifies_the_edges_and_catches_a_forged_one(tampered):
    scene, honest, forged, bad, n_edges = tampered
    assert Roadmap.load(forged, scene.robot, scene).graph.has_edge(*bad)  # the hash cannot tell
    for verify in (True, "all", 1.0, n_edges, 10 * n_edges):
        with pytest.raises(RoadmapFileError, match=f"not collision-free \\(first: {bad[0]}-{bad[1]}\\)"):
            Roadmap.load(forged, scene.robot, scene, verify=verify)
    loaded = Roadmap.load(honest, scene.robot, scene, verify=True)  # an honest file passes
    assert loaded.graph.number_of_edges() == n_edges - 1


@pytest.mark.parametrize(("verify", "expected"), [(None, 0), (False, 0), (0, 0), (3, 3), (0.25, None)])
def test_verify_samples_as_many_edges_as_asked(tampered, verify, expected):
    scene, honest, *_, n_edges = tampered
    checker = CollisionChecker(scene.robot, scene, self_collision=True)
    calls = []
    check = checker.check
    checker.check = lambda q_a, q_b: calls.append(1) or check(q_a, q_b)  # counts, same verdicts
    Roadmap.load(honest, scene.robot, scene, collision_checker=checker, verify=verify, verify_seed=1)
    assert len(calls) == (int(np.ceil(0.25 * (n_edges - 1))) if expected is None else expected)


@pytest.mark.parametrize("verify", [-1, 0.0, 1.5, "some", np.nan, [1]])
def test_bad_verify_values_are_refused(tampered, verify):
    scene, honest, *_ = tampered
    with pytest.raises(BadParameterError, match="verify"):
        Roadmap.load(honest, scene.robot, scene, verify=verify)


def test_an_unchanged_file_loads_with_the_same_checksum_and_plans(tampered, tmp_path):
    scene, honest, *_ = tampered
    loaded = Roadmap.load(honest, scene.robot, scene)
    again = loaded.save(tmp_path / "again.npz")
    arrays_a, meta_a = storage.read_roadmap_file(honest)
    arrays_b, meta_b = storage.read_roadmap_file(again)
    assert meta_a["checksum"] == meta_b["checksum"]
    assert meta_a["robot_fingerprint"] == scene.robot.fingerprint()
    assert meta_a["scene_fingerprint"] == scene.fingerprint()
    assert meta_a["checker_fingerprint"] == loaded.collision_checker.fingerprint()
