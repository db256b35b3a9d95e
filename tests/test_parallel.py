"""Edge certification on workers (dvc_pin/planning/parallel.py), and checkers shared by threads.

Workers must check exactly the model the caller holds. The cell here is edited in code —
a camera body added to the UR5's collision model, a scene with no file (a plate and a
post) — and each edit changes which edges are free, so a worker that rebuilt the checker
from a file, or dropped an edit, would keep other edges. Builds on a serial executor, the
default process pool, a ``spawn`` pool (macOS, Windows, Python >= 3.14 on Linux) and a
dask cluster must give the serial build's edges and certified clearances exactly.

Threads: one collision and one visibility checker used from four threads at once give
the serial verdicts and counts, and four threads planning on one roadmap get the serial
plans, with the start and goal never entering the shared graph.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import pickle

import coal
import numpy as np
import pinocchio as pin
import pytest
from _cells import edited_cell, plate
from _threads import race

from dvc_pin import CollisionChecker, load_robot, load_scene
from dvc_pin.camera import PinholeCamera
from dvc_pin.errors import ModelMismatchError
from dvc_pin.planning import Roadmap, SerialExecutor, parallel
from dvc_pin.planning.graph import candidate_pairs
from dvc_pin.planning.parallel import certify_edges
from dvc_pin.visibility import VisibilityChecker

BUILD = {"n_vertices": 30, "k_neighbours": 6, "seed": 1, "progress": False}


@pytest.fixture(scope="module")
def cell():
    scene = edited_cell()
    checker = CollisionChecker(scene.robot, scene, self_collision=True)
    serial = Roadmap.build(scene.robot, scene, checker, executor=SerialExecutor(), **BUILD)
    return scene, checker, serial


def _edges(roadmap):
    """Every edge with every figure of its certificate, clearance bound included."""
    return sorted((u, v, d["weight"], d["certified"], d["evaluations"], d["distance_queries"],
                   d["clearance_lower_bound"]) for u, v, d in roadmap.graph.edges(data=True))


def test_the_edits_in_code_change_the_edges(cell):
    """The regression's premise: a worker that dropped an edit would keep other edges."""
    scene, checker, serial = cell
    V = serial.vertices
    pairs = [tuple(p) for p in candidate_pairs(V, BUILD["k_neighbours"])]
    kept = {(u, v) for u, v, *_ in _edges(serial)}
    plain_robot = load_robot("ur5")  # no camera body, and no scene: what a file would give
    for robot, obstacles in ((plain_robot, scene.obstacles), (scene.robot, ())):
        other = CollisionChecker(robot, scene.__class__("other", None, robot, tuple(obstacles)),
                                 self_collision=True)
        free = {(int(i), int(j)) for i, j in pairs if other.check(V[i], V[j]).collision_free}
        assert kept < free  # strictly more edges without one of the edits


def _build_on(kind, scene, checker):
    if kind == "pool":
        return Roadmap.build(scene.robot, scene, checker, workers=2, **BUILD)
    if kind == "spawn":
        context = multiprocessing.get_context("spawn")
        with cf.ProcessPoolExecutor(max_workers=2, mp_context=context) as executor:
            return Roadmap.build(scene.robot, scene, checker, executor=executor, **BUILD)
    if kind == "threads":
        with cf.ThreadPoolExecutor(max_workers=2) as executor:
            return Roadmap.build(scene.robot, scene, checker, executor=executor, **BUILD)
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        return Roadmap.build(scene.robot, scene, checker, executor=client.get_executor(), **BUILD)


@pytest.mark.parametrize("kind", ["pool", "spawn", "threads", "dask"])
def test_every_executor_gives_the_serial_edges_on_a_cell_edited_in_code(cell, kind, monkeypatch):
    scene, checker, serial = cell
    # several chunks per worker here, one chunk in the serial build: the edges must not
    # depend on how they were cut
    monkeypatch.setattr(parallel, "CHUNK", 16)
    built = _build_on(kind, scene, checker)
    np.testing.assert_array_equal(built.vertices, serial.vertices)
    got, want = _edges(built), _edges(serial)
    # the same edges with the same verdicts and counts; the certified clearance bounds
    # agree to 1e-9 m (a process that rebuilt the model from its pickle, spawn or dask,
    # can differ in coal's last digits: seen 3e-12 m on the cascade's mesh bound)
    assert [e[:6] for e in got] == [e[:6] for e in want]
    np.testing.assert_allclose([e[6] for e in got], [e[6] for e in want], rtol=0, atol=1e-9)
    assert built.checksum == serial.checksum
    for u, v, *_ in _edges(built)[:5]:  # and the caller's own checker agrees
        assert checker.check(built.vertices[u], built.vertices[v]).collision_free


# ------------------------------------------------------------------ pickles
def test_a_ur5_checker_pickles_compactly_and_exactly():
    scene = load_scene("ur5_boxes")
    checker = CollisionChecker(scene.robot, scene, self_collision=True)
    blob = pickle.dumps(checker)
    assert len(blob) < 2_000_000  # Pinocchio's serialisation of the meshes' trees: 186 MB
    again = pickle.loads(blob)
    assert again.fingerprint() == checker.fingerprint()
    assert again.pair_names == checker.pair_names
    rng = np.random.default_rng(4)
    for _ in range(4):
        q_a, q_b = (scene.robot.random_configuration(rng) for _ in range(2))
        a, b = checker.check(q_a, q_b), again.check(q_a, q_b)
        assert (a.collision_free, a.evaluations, a.clearance_lower_bound) == \
            (b.collision_free, b.evaluations, b.clearance_lower_bound)


def test_a_pickled_checker_keeps_the_edits_made_in_code(cell):
    scene, checker, _ = cell
    again = pickle.loads(pickle.dumps(checker))
    names = {name for pair in again.pair_names for name in pair}
    assert {"camera_body", "plate", "post"} <= names
    assert again.scene.path is None and [o.name for o in again.scene.obstacles] == ["plate", "post"]
    assert again.robot.visual_model.ngeoms == 0  # no verdict needs it; it is not shipped
    assert again.fingerprint() == checker.fingerprint()


def test_a_tampered_fingerprint_is_refused(cell):
    _, checker, _ = cell
    blob = pickle.dumps(checker)
    fingerprint = checker.fingerprint().encode()
    assert blob.count(fingerprint) == 1
    forged = blob.replace(fingerprint, b"0" * len(fingerprint))
    with pytest.raises(ModelMismatchError, match="fingerprint"):
        pickle.loads(forged)


def test_a_robot_edited_after_its_checker_was_built_is_refused_on_workers():
    scene = edited_cell(camera_body=False)
    checker = CollisionChecker(scene.robot, scene, self_collision=True)
    frame_id = scene.robot.frame_id("tool0")
    scene.robot.collision_model.addGeometryObject(pin.GeometryObject(
        "late_body", scene.robot.model.frames[frame_id].parentJoint, frame_id,
        pin.SE3.Identity(), coal.Sphere(0.05)))  # the checker does not have it; a rebuild would
    with pytest.raises(ModelMismatchError, match="build the checker again"):
        pickle.loads(pickle.dumps(checker))
    V = np.array([np.zeros(6), np.full(6, 0.1)])
    with cf.ThreadPoolExecutor(max_workers=1) as executor:  # unpickled in the worker
        with pytest.raises(ModelMismatchError):
            certify_edges(checker, V, np.array([[0, 1]]), executor, progress=False)


def test_collision_fingerprints_see_robot_obstacles_and_settings(cell):
    scene, checker, _ = cell
    fp = checker.fingerprint()
    assert CollisionChecker(scene.robot, scene, self_collision=True).fingerprint() == fp
    assert CollisionChecker(scene.robot, scene, self_collision=True, padding=0.01).fingerprint() != fp
    assert CollisionChecker(scene.robot, scene, self_collision=False).fingerprint() != fp
    lowered = scene.__class__("lowered", None, scene.robot, (plate(z=0.15), scene.obstacles[1]))
    assert CollisionChecker(scene.robot, lowered, self_collision=True).fingerprint() != fp
    plain = edited_cell(camera_body=False)
    assert CollisionChecker(plain.robot, plain, self_collision=True).fingerprint() != fp


def _camera_and_target(robot):
    home = np.array([0.0, -1.5708, 1.2, -1.2, -1.5708, 0.0])
    pose = robot.fk(home, "tool0")
    return home, pose.translation + 0.35 * pose.rotation[:, 2]  # 35 cm along the optical axis


def test_visibility_fingerprints_and_pickles(cell):
    scene, *_ = cell
    camera = PinholeCamera.paper()
    checker = VisibilityChecker(scene.robot, camera, frame="tool0")
    fp = checker.fingerprint()
    assert VisibilityChecker(scene.robot, camera, frame="tool0").fingerprint() == fp
    assert VisibilityChecker(scene.robot, PinholeCamera.paper(margin_px=5), frame="tool0").fingerprint() != fp
    assert VisibilityChecker(scene.robot, camera, frame="wrist_3_link").fingerprint() != fp
    assert VisibilityChecker(scene.robot, camera, frame="tool0", tolerance=1e-4).fingerprint() != fp
    assert VisibilityChecker(scene.robot, camera, frame="tool0", bound="paper").fingerprint() != fp
    blob = pickle.dumps(checker)
    again = pickle.loads(blob)
    assert again.fingerprint() == fp
    home, target = _camera_and_target(scene.robot)
    a, b = checker.check(home, home + 0.2, target), again.check(home, home + 0.2, target)
    assert (a.visible, a.evaluations) == (b.visible, b.evaluations)
    assert blob.count(fp.encode()) == 1
    with pytest.raises(ModelMismatchError):
        pickle.loads(blob.replace(fp.encode(), b"f" * len(fp)))


# ------------------------------------------------------------------ threads
def _segments(robot, home, n, rng):
    lower, upper = robot.lower, robot.upper
    out = []
    for _ in range(n):
        q_a = np.clip(home + rng.normal(0.0, 0.1, 6), lower, upper)
        q_b = np.clip(home + rng.normal(0.0, 0.35, 6), lower, upper)
        out.append((q_a, q_b))
    return out


def _collision_summary(r):
    return (r.collision_free, r.evaluations, r.distance_queries, r.clearance_lower_bound, r.reason,
            None if r.witness is None else (r.witness.s, r.witness.pair))


def _visibility_summary(r):
    return (r.visible, r.evaluations, r.kinematics_calls, r.min_sampled_clearance, r.reason, r.face)


def test_one_collision_and_one_visibility_checker_shared_by_four_threads(cell):
    """Four threads, each running every segment (in its own order) on both shared checkers."""
    scene, *_ = cell
    home, target = _camera_and_target(scene.robot)
    segments = _segments(scene.robot, home, 16, np.random.default_rng(8))
    camera = PinholeCamera.paper()

    def fresh():
        return (CollisionChecker(scene.robot, scene, self_collision=True),
                VisibilityChecker(scene.robot, camera, frame="tool0"))

    collision, visibility = fresh()
    serial = [(_collision_summary(collision.check(a, b)), _visibility_summary(visibility.check(a, b, target)))
              for a, b in segments]
    assert len({s[0][0] for s in serial}) == 2 and len({s[1][0] for s in serial}) == 2  # both verdicts
    collision, visibility = fresh()  # shared by the threads, cold caches
    results = [[None] * len(segments) for _ in range(4)]

    def work(k):
        order = np.random.default_rng(k).permutation(len(segments))
        for i in order:
            a, b = segments[i]
            results[k][i] = (_collision_summary(collision.check(a, b)),
                             _visibility_summary(visibility.check(a, b, target)))

    race(work)
    for k in range(4):
        assert results[k] == serial


def _near_home(home):
    def sample(robot, scene, rng, n):
        q = np.clip(home + rng.normal(0.0, 0.5, size=(n, robot.nq)), robot.lower, robot.upper)
        return q, n
    return sample


def _outcome(result):
    return (result.success, result.nodes, result.dijkstra_calls, result.edges_rejected, result.checked,
            result.reason, result.waypoints.tobytes(),
            tuple((c.collision_free, c.evaluations, c.distance_queries, c.when)
                  for c in result.edge_collision),
            tuple((v.visible, v.evaluations, v.reason) for v in result.edge_visibility))


@pytest.mark.parametrize("lazy", [False, True])
def test_four_threads_planning_on_one_roadmap_get_the_serial_plans(cell, lazy):
    scene, checker, _ = cell
    home, target = _camera_and_target(scene.robot)
    visibility = VisibilityChecker(scene.robot, PinholeCamera.paper(), frame="tool0")

    def build():
        return Roadmap.build(scene.robot, scene, checker, n_vertices=40, k_neighbours=8, seed=3,
                             sampler=_near_home(home), lazy=lazy, executor=SerialExecutor(), progress=False)

    roadmap = build()
    seeing = [q for q in roadmap.vertices if visibility.is_visible(q, target)]
    blind = next(q for q in roadmap.vertices if not visibility.is_visible(q, target))
    ends = [(seeing[i], seeing[-1 - i]) for i in range(4)] + [(home, seeing[2]), (seeing[3], home),
                                                              (seeing[0], blind)]  # one must fail
    queries = [(a, b, replan) for a, b in ends for replan in ("paper", "restart")]

    def plan(on, query):
        q_a, q_b, replan = query
        return on.plan(q_a, q_b, target, visibility, replan=replan, k_connect=6)

    if lazy:  # threads on a fresh lazy roadmap: their commits race, their paths must not
        fresh = build()
        before = {frozenset(e) for e in fresh.graph.edges()}
        with cf.ThreadPoolExecutor(max_workers=4) as pool:
            raced = list(pool.map(lambda query: plan(fresh, query), queries * 2))
        assert set(fresh.graph.nodes) == set(range(len(fresh.vertices)))
        assert {frozenset(e) for e in fresh.graph.edges()} <= before
        for result in raced:
            for q_a, q_b in zip(result.waypoints[:-1], result.waypoints[1:], strict=True):
                assert checker.check(q_a, q_b).collision_free
                assert visibility.check(q_a, q_b, target).visible
        assert any(r.success for r in raced)
    serial = [_outcome(plan(roadmap, query)) for query in queries]
    # paths found and not found, edges rejected (replanning)
    assert any(o[0] for o in serial) and not all(o[0] for o in serial) and any(o[3] for o in serial)
    if lazy:  # a lazy roadmap's commits change it: compare once the queries have settled it
        serial = [_outcome(plan(roadmap, query)) for query in queries]
    nodes_before = set(roadmap.graph.nodes)
    edges_before = sorted(roadmap.graph.edges(data=True))
    with cf.ThreadPoolExecutor(max_workers=4) as pool:
        threaded = list(pool.map(lambda query: _outcome(plan(roadmap, query)), queries * 2))
    assert threaded == serial * 2
    assert set(roadmap.graph.nodes) == nodes_before  # START and GOAL never enter the graph
    assert sorted(roadmap.graph.edges(data=True)) == edges_before
