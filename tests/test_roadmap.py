"""Roadmap: build, certified query with replanning, determinism, save/load, bad input.

The bin-scene tests use the real CollisionChecker and VisibilityChecker and re-check
every returned edge by dense sampling (an oracle independent of the certifier). The
only test doubles are in the pure graph-logic tests (dead-end construction), marked
as such: there, hand-built verdicts are the point of the test.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import networkx as nx
import numpy as np
import pytest
from _threads import race

from dvc_pin.errors import (
    BadParameterError,
    BadTargetError,
    ConfigurationError,
    RoadmapFileError,
)
from dvc_pin.planning import BuildStats, PlanResult, Roadmap
from dvc_pin.planning.storage import checker_settings


# ----------------------------------------------------------- candidate edges and the graph
@pytest.mark.parametrize("n, k", [(2, 5), (40, 3), (300, 12)])
def test_candidate_pairs_are_the_unique_nearest_neighbour_pairs_in_order(n, k):
    """Every (i < j) with j among i's k nearest (or i among j's), once, lexicographically."""
    from dvc_pin.planning.graph import candidate_pairs

    V = np.random.default_rng(n).normal(size=(n, 6))
    D = np.linalg.norm(V[:, None] - V[None], axis=2)
    near = np.argsort(D, axis=1, kind="stable")[:, 1:min(k, n - 1) + 1]
    expected = sorted({(min(i, int(j)), max(i, int(j))) for i in range(n) for j in near[i]})
    pairs = candidate_pairs(V, k)
    assert pairs.shape == (len(expected), 2) and pairs.dtype.kind == "i"
    assert [tuple(p) for p in pairs.tolist()] == expected


def test_edge_graph_keeps_the_kept_rows_with_plain_python_figures():
    from dvc_pin.planning.graph import edge_graph

    pairs = np.array([[0, 1], [0, 2], [1, 3], [2, 3]])
    verdicts = np.array([[1, 5, 20, 0.25], [0, 3, 9, np.nan], [1, 7, 30, 0.5], [1, 1, 8, 0.125]], dtype=float)
    graph = edge_graph(5, pairs, np.array([1.0, 2.0, 3.0, 4.0]), verdicts, certified=True)
    assert sorted(graph.nodes) == [0, 1, 2, 3, 4]
    assert sorted(graph.edges(data=True)) == [
        (0, 1, {"weight": 1.0, "certified": True, "evaluations": 5, "distance_queries": 20,
                "clearance_lower_bound": 0.25}),
        (1, 3, {"weight": 3.0, "certified": True, "evaluations": 7, "distance_queries": 30,
                "clearance_lower_bound": 0.5}),
        (2, 3, {"weight": 4.0, "certified": True, "evaluations": 1, "distance_queries": 8,
                "clearance_lower_bound": 0.125}),
    ]
    figures = [v for *_, d in graph.edges(data=True) for v in d.values()]
    assert {type(v) for v in figures} == {float, bool, int}


# ----------------------------------------------------------- pure graph logic (doubles)
@dataclass(frozen=True)
class _Verdict:
    collision_free: bool = True
    visible: bool = True
    evaluations: int = 1
    distance_queries: int = 1
    reason: str = ""
    certificate: object = None  # no certificate: the roadmap stores its clearance as nan


class _FreeSpace:
    """Test double: a collision checker for an empty world (every segment is free)."""

    def check(self, q_a, q_b):
        return _Verdict()

    def is_valid(self, q):
        return True


class _Blindfold:
    """Test double: a visibility checker that fails exactly the segments given."""

    def __init__(self, vertices, bad_pairs):
        self.bad = [(np.asarray(a, float), np.asarray(b, float)) for a, b in bad_pairs]
        self.calls = 0

    def check(self, q_a, q_b, target):
        self.calls += 1
        for a, b in self.bad:
            if (np.allclose(q_a, a) and np.allclose(q_b, b)) or (
                np.allclose(q_a, b) and np.allclose(q_b, a)
            ):
                return _Verdict(visible=False, reason="leaves the image")
        return _Verdict()

    def is_visible(self, q, target):
        return True


def _hand_built(robot, vertices, edges):
    vertices = np.asarray(vertices, float)
    graph = nx.Graph()
    graph.add_nodes_from(range(len(vertices)))
    for i, j in edges:
        graph.add_edge(i, j, weight=float(np.linalg.norm(vertices[i] - vertices[j])),
                       certified=True, evaluations=0, distance_queries=0, clearance_lower_bound=1.0)
    stats = BuildStats(len(vertices), len(vertices), 0, 0, len(edges), len(edges), 0, 0,
                       0.0, 0.0, 0.0, 0.0, 0, False)
    params = {"n_vertices": len(vertices), "k_neighbours": 2, "lazy": False,
              "checker": checker_settings(_FreeSpace())}
    return Roadmap(robot, None, _FreeSpace(), vertices, graph, stats, params)


def _dead_end_case(irb6600):
    # Start S and goal G on a line; A lies between them (S-A-G is shortest), B off to the
    # side. Edges: S-A, A-G, S-B, B-G (start/goal joined to both A and B, k_connect=2).
    e = np.eye(6)
    q_s, q_g = np.zeros(6), 1.0 * e[0]
    q_a, q_b = 0.5 * e[0], 0.5 * e[0] + 0.6 * e[1]
    roadmap = _hand_built(irb6600, [q_a, q_b], [])
    return roadmap, q_s, q_g, q_a, q_b


def test_paper_scheme_dead_ends_where_restart_succeeds(irb6600):
    roadmap, q_s, q_g, q_a, q_b = _dead_end_case(irb6600)
    target = np.array([3.0, 0.0, 1.5])
    # A-G loses the target: the paper's scheme replans from A, whose only other edge
    # leads back into the certified part (S): a dead end.
    paper = roadmap.plan(q_s, q_g, target, _Blindfold(roadmap.vertices, [(q_a, q_g)]),
                         replan="paper", k_connect=2)
    assert isinstance(paper, PlanResult) and not paper.success
    assert "dead end" in paper.reason
    assert paper.dijkstra_calls == 2 and paper.edges_rejected == 1
    restart = roadmap.plan(q_s, q_g, target, _Blindfold(roadmap.vertices, [(q_a, q_g)]),
                           replan="restart", k_connect=2)
    assert restart.success, restart.reason
    assert restart.nodes == (Roadmap.START, 1, Roadmap.GOAL)
    np.testing.assert_allclose(restart.waypoints, [q_s, q_b, q_g])
    assert restart.dijkstra_calls == 2 and restart.edges_rejected == 1
    # four connection edges certified collision-free, then S-A, A-G (fails), S-B, B-G
    assert [v.kind for v in restart.checked] == ["connect"] * 4 + ["visibility"] * 4
    assert [v.passed for v in restart.checked][4:] == [True, False, True, True]
    # the temporary start/goal vertices are gone again
    assert set(roadmap.graph.nodes) == {0, 1}


def test_both_schemes_report_no_visible_path(irb6600):
    roadmap, q_s, q_g, q_a, q_b = _dead_end_case(irb6600)
    target = np.array([3.0, 0.0, 1.5])
    blind = [(q_a, q_g), (q_b, q_g)]
    for replan in ("paper", "restart"):
        result = roadmap.plan(q_s, q_g, target, _Blindfold(roadmap.vertices, blind),
                              replan=replan, k_connect=2)
        assert not result.success and result.reason
        assert result.waypoints.shape == (0, 6)
    restart = roadmap.plan(q_s, q_g, target, _Blindfold(roadmap.vertices, blind),
                           replan="restart", k_connect=2)
    assert "no path" in restart.reason and restart.edges_rejected == 2


def test_paper_scheme_appends_the_replanned_path(irb6600):
    # S-A-G fails on A-G; from A the detour A-C-G is taken: S, A, C, G.
    e = np.eye(6)
    q_s, q_g = np.zeros(6), 1.0 * e[0]
    q_a = 0.3 * e[0]
    q_c = 0.6 * e[0] + 0.3 * e[2]
    q_far = -0.9 * e[0] + 1.5 * e[1]  # a vertex far from both ends, never used
    roadmap = _hand_built(irb6600, [q_a, q_c, q_far], [(0, 1)])
    result = roadmap.plan(q_s, q_g, np.array([3.0, 0.0, 1.5]),
                          _Blindfold(roadmap.vertices, [(q_a, q_g)]), replan="paper", k_connect=2)
    assert result.success, result.reason
    assert result.dijkstra_calls == 2
    assert result.nodes == (Roadmap.START, 0, 1, Roadmap.GOAL)
    assert result.n_trajectories == 3


def test_a_query_reads_the_roadmap_and_commit_settles_only_unchecked_edges(irb6600):
    from dvc_pin.planning import Query

    # the detour of the test above, with its edge A-C left unchecked (lazy)
    e = np.eye(6)
    q_s, q_g = np.zeros(6), 1.0 * e[0]
    q_a, q_c = 0.3 * e[0], 0.6 * e[0] + 0.3 * e[2]
    roadmap = _hand_built(irb6600, [q_a, q_c, -0.9 * e[0] + 1.5 * e[1]], [(0, 1)])
    roadmap.graph.edges[0, 1]["certified"] = False
    roadmap.graph.edges[0, 1]["clearance_lower_bound"] = float("nan")
    before = sorted(roadmap.graph.edges(data=True))
    query = Query(roadmap, q_s, q_g, np.array([3.0, 0.0, 1.5]),
                  _Blindfold(roadmap.vertices, [(q_a, q_g)]), replan="paper", k_connect=2)
    result = query.run()
    assert result.success and result.nodes == (Roadmap.START, 0, 1, Roadmap.GOAL)
    assert query.run() is result  # a query runs once
    assert [v.kind for v in result.checked].count("collision") == 1  # A-C, on first use
    assert set(roadmap.graph.nodes) == {0, 1, 2}
    assert repr(sorted(roadmap.graph.edges(data=True))) == repr(before)  # read only
    assert set(query.lazy_verdicts) == {(0, 1)}
    roadmap.commit_lazy_edges(query.lazy_verdicts)
    edge = roadmap.graph.edges[0, 1]
    assert edge["certified"] and edge["evaluations"] == 1 and edge["distance_queries"] == 1
    # a commit never changes a verdict: a certified edge stays, a missing one stays out
    roadmap.commit_lazy_edges({(0, 1): _Verdict(collision_free=False), (0, 2): _Verdict()})
    assert roadmap.graph.edges[0, 1]["certified"] and not roadmap.graph.has_edge(0, 2)
    # an unchecked edge refuted by a verdict leaves the roadmap (LazyPRM)
    roadmap.graph.add_edge(1, 2, weight=1.0, certified=False, evaluations=0,
                           distance_queries=0, clearance_lower_bound=float("nan"))
    roadmap.commit_lazy_edges({(1, 2): _Verdict(collision_free=False)})
    assert not roadmap.graph.has_edge(1, 2)


def test_the_remembered_edge_arrays_stay_those_of_the_graph_across_commits(irb6600):
    from dvc_pin.planning.graph import weighted_edges

    e = np.eye(6)
    roadmap = _hand_built(irb6600, [0.3 * e[0], 0.6 * e[0] + 0.3 * e[2], -0.9 * e[0] + 1.5 * e[1]],
                          [(0, 1), (1, 2), (0, 2)])
    for a, b in ((0, 1), (1, 2)):
        roadmap.graph.edges[a, b]["certified"] = False

    def fresh():  # the graph's edges as they are, in its order (no remembered arrays)
        return [(u, v, d["weight"]) for u, v, d in roadmap.graph.edges(data=True)]

    def remembered():
        u, v, w = weighted_edges(roadmap.graph)
        return list(zip(u.tolist(), v.tolist(), w.tolist(), strict=True))

    first, arrays = remembered(), weighted_edges(roadmap.graph)
    assert first == fresh()
    roadmap.commit_lazy_edges({(0, 1): _Verdict()})  # certified: the same ends and weights, kept
    assert roadmap.graph.edges[0, 1]["certified"] and remembered() == first == fresh()
    assert weighted_edges(roadmap.graph)[0] is arrays[0]
    roadmap.commit_lazy_edges({(1, 2): _Verdict(collision_free=False)})  # removed: recomputed
    assert not roadmap.graph.has_edge(1, 2) and remembered() == fresh() and len(fresh()) == 2


def test_a_commit_waits_for_the_queries_running(irb6600):
    import threading

    roadmap, q_s, q_g, *_ = _dead_end_case(irb6600)
    roadmap.graph.add_edge(0, 1, weight=0.6, certified=False, evaluations=0,
                           distance_queries=0, clearance_lower_bound=float("nan"))
    inside, release = threading.Event(), threading.Event()

    class _Slow(_Blindfold):  # a visibility double that holds the query inside its search
        def check(self, q_a, q_b, target):
            inside.set()
            release.wait(10)
            return super().check(q_a, q_b, target)

    results = []
    planner = threading.Thread(target=lambda: results.append(roadmap.plan(
        q_s, q_g, np.array([3.0, 0.0, 1.5]), _Slow(roadmap.vertices, []), k_connect=2)))
    planner.start()
    assert inside.wait(10)
    committer = threading.Thread(target=roadmap.commit_lazy_edges,
                                 args=({(0, 1): _Verdict(collision_free=False)},))
    committer.start()
    committer.join(0.3)
    assert committer.is_alive() and roadmap.graph.has_edge(0, 1)  # waits for the query
    release.set()
    planner.join(10)
    committer.join(10)
    assert results[0].success and not roadmap.graph.has_edge(0, 1)


def test_a_roadmap_pickles_and_plans_again(irb6600):
    import pickle

    roadmap, q_s, q_g, *_ = _dead_end_case(irb6600)
    again = pickle.loads(pickle.dumps(roadmap))
    target = np.array([3.0, 0.0, 1.5])
    a = roadmap.plan(q_s, q_g, target, _Blindfold(roadmap.vertices, []), k_connect=2)
    b = again.plan(q_s, q_g, target, _Blindfold(again.vertices, []), k_connect=2)
    assert a.success and a.nodes == b.nodes and a.checked == b.checked


def test_a_start_joined_to_no_vertex_is_a_failure_not_an_exception(irb6600):
    roadmap, q_s, q_g, *_ = _dead_end_case(irb6600)

    class _Walled(_FreeSpace):  # test double: every segment leaving the start collides
        def check(self, q_a, q_b):
            blocked = np.allclose(q_a, q_s) or np.allclose(q_b, q_s)
            return _Verdict(collision_free=not blocked, reason="collision" if blocked else "")

    roadmap.collision_checker = _Walled()
    result = roadmap.plan(q_s, q_g, np.array([3.0, 0.0, 1.5]), _Blindfold(roadmap.vertices, []),
                          k_connect=2, replan="paper")
    assert not result.success and "no path" in result.reason
    assert [v.passed for v in result.checked] == [False, False, True, True]


def test_plan_rejects_bad_arguments(irb6600):
    roadmap, q_s, q_g, *_ = _dead_end_case(irb6600)
    vis = _Blindfold(roadmap.vertices, [])
    target = np.array([3.0, 0.0, 1.5])
    with pytest.raises(ConfigurationError, match="q_goal"):
        roadmap.plan(q_s, np.full(6, 10.0), target, vis)
    with pytest.raises(ConfigurationError, match="q_start"):
        roadmap.plan(np.zeros(5), q_g, target, vis)
    with pytest.raises(BadTargetError):
        roadmap.plan(q_s, q_g, [1.0, np.nan, 0.0], vis)
    with pytest.raises(BadParameterError, match="replan"):
        roadmap.plan(q_s, q_g, target, vis, replan="greedy")


def test_truncated_or_corrupt_files_are_reported(irb6600, tmp_path):
    roadmap, *_ = _dead_end_case(irb6600)
    path = roadmap.save(tmp_path / "r.npz")
    again = Roadmap.load(path, irb6600, None, collision_checker=_FreeSpace())
    np.testing.assert_array_equal(again.vertices, roadmap.vertices)
    data = path.read_bytes()
    (tmp_path / "short.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(RoadmapFileError, match="truncated or corrupt"):
        Roadmap.load(tmp_path / "short.npz", irb6600, None, collision_checker=_FreeSpace())
    flipped = bytearray(data)
    flipped[len(data) // 3] ^= 0xFF
    (tmp_path / "flipped.npz").write_bytes(bytes(flipped))
    with pytest.raises(RoadmapFileError, match="corrupt"):
        Roadmap.load(tmp_path / "flipped.npz", irb6600, None, collision_checker=_FreeSpace())
    with pytest.raises(RoadmapFileError, match="does not exist"):
        Roadmap.load(tmp_path / "none.npz", irb6600, None, collision_checker=_FreeSpace())


def test_interrupted_save_keeps_the_previous_file(irb6600, tmp_path, monkeypatch):
    roadmap, *_ = _dead_end_case(irb6600)
    path = roadmap.save(tmp_path / "r.npz")
    before = path.read_bytes()

    def crash(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("dvc_pin.planning.storage.os.replace", crash)
    roadmap.graph.add_edge(0, 1, weight=1.0, certified=True, evaluations=0,
                           distance_queries=0, clearance_lower_bound=1.0)
    with pytest.raises(KeyboardInterrupt):
        roadmap.save(path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.npz"]  # no temporary left


# ------------------------------------------------- the bin scene, real certified checkers
DENSE = 2000  # steps of the independent dense-sampling oracle, per edge


@pytest.fixture(scope="module")
def cell():

    from dvc_pin import solve_ik
    from dvc_pin.camera import PinholeCamera
    from dvc_pin.collision import CollisionChecker
    from dvc_pin.scene import load_scene
    from dvc_pin.visibility import VisibilityChecker

    scene = load_scene("bin_picking")
    robot = scene.robot
    collision = CollisionChecker(robot, scene)
    visibility = VisibilityChecker(robot, PinholeCamera.paper(), frame=scene.camera_frame)
    target = np.asarray(scene.targets["pick"], float)
    q_start = np.asarray(scene.configurations["start"], float)
    # the pick command: the 10 cm tool's tip pick.approach above the target, pointing down, by IK
    pick = scene.pick_pose(target)
    q_goal = solve_ik(robot, scene.tool_frame, pick, scene.configurations["pick"], restarts=10).q
    return {"scene": scene, "robot": robot, "collision": collision, "visibility": visibility,
            "target": target, "q_start": q_start, "q_goal": q_goal}


@pytest.fixture(scope="module")
def eager(cell):
    from dvc_pin.planning import SerialExecutor

    return Roadmap.build(cell["robot"], cell["scene"], cell["collision"], n_vertices=150,
                         k_neighbours=15, seed=0, executor=SerialExecutor(), progress=False)


def _dense_visible(cell, q_a, q_b):
    """Oracle: the target's image at DENSE + 1 configurations, by FK and Eq. (2)-(3).

    Paper camera (Table I): f / s = 500 px, principal point (0, 0), 640 x 480 image.
    Returns a boolean per sample: in front of the camera and strictly inside the image.
    """
    robot, target = cell["robot"], cell["target"]
    frame = cell["scene"].camera_frame
    s = np.linspace(0.0, 1.0, DENSE + 1)
    out = np.empty(s.size, dtype=bool)
    for i, si in enumerate(s):
        pose = robot.fk(q_a + si * (q_b - q_a), frame)
        X, Y, Z = pose.rotation.T @ (target - pose.translation)
        if Z <= 0:
            out[i] = False
            continue
        x, y = -500.0 * X / Z, -500.0 * Y / Z
        out[i] = (-320.0 < x < 320.0) and (-240.0 < y < 240.0)
    return out


def _dense_free(cell, q_a, q_b):
    """Oracle: the collision clearance at DENSE + 1 configurations is positive everywhere."""
    collision = cell["collision"]
    s = np.linspace(0.0, 1.0, DENSE + 1)
    return np.array([collision.clearance(q_a + si * (q_b - q_a))[0] > 0.0 for si in s])


def test_build_statistics_and_structure(eager, cell):
    stats = eager.stats
    assert stats.n_vertices == 150 and eager.vertices.shape == (150, 6)
    assert stats.edges_tried >= stats.edges_kept == eager.graph.number_of_edges() > 150
    assert stats.rejected_outside_volume > 0 and stats.checks > 0 and stats.distance_queries > 0
    volume = cell["scene"].sampling_volume
    for q in eager.vertices:
        assert np.all(q >= cell["robot"].lower) and np.all(q <= cell["robot"].upper)
        assert volume.contains(cell["robot"].fk(q, cell["scene"].tool_frame).translation)
    # brute force: every edge joins a vertex to one of its 15 nearest neighbours
    V = eager.vertices
    dist = np.linalg.norm(V[:, None, :] - V[None, :, :], axis=2)
    np.fill_diagonal(dist, np.inf)
    nearest = np.argsort(dist, axis=1)[:, :15]
    for u, v, d in eager.graph.edges(data=True):
        assert v in nearest[u] or u in nearest[v]
        assert d["certified"]
        assert d["weight"] == pytest.approx(np.linalg.norm(eager.vertices[u] - eager.vertices[v]))


@pytest.mark.parametrize("lazy", [False, True], ids=["eager", "lazy"])
def test_planned_path_survives_dense_rechecks(lazy, eager, cell):
    if lazy:
        roadmap = Roadmap.build(cell["robot"], cell["scene"], cell["collision"], n_vertices=150,
                                k_neighbours=15, seed=0, lazy=True, progress=False)
        assert roadmap.stats.checks == 0
    else:
        roadmap = eager
    result = roadmap.plan(cell["q_start"], cell["q_goal"], cell["target"], cell["visibility"])
    assert result.success, result.reason
    assert result.n_trajectories >= 2 and len(result.edge_visibility) == result.n_trajectories
    np.testing.assert_allclose(result.waypoints[0], cell["q_start"])
    np.testing.assert_allclose(result.waypoints[-1], cell["q_goal"])
    for i in range(result.n_trajectories):
        q_a, q_b = result.waypoints[i], result.waypoints[i + 1]
        assert result.edge_visibility[i].visible and result.edge_collision[i].collision_free
        assert _dense_visible(cell, q_a, q_b).all(), f"edge {i} loses the target"
        assert _dense_free(cell, q_a, q_b).all(), f"edge {i} collides"
    if lazy:
        assert all(c.when == "query" for c in result.edge_collision)


def test_replanning_happens_and_the_rejected_edge_really_loses_the_target(eager, cell):
    result = eager.plan(cell["q_start"], cell["q_goal"], cell["target"], cell["visibility"],
                        replan="paper")
    assert result.success and result.dijkstra_calls > 1 and result.edges_rejected >= 1
    rejected = [v for v in result.checked if v.kind == "visibility" and not v.passed]
    assert len(rejected) == result.dijkstra_calls - 1
    # the first Dijkstra path is the unconstrained shortest one: its failing edge was
    # rejected, and dense sampling confirms that the target leaves the image on it
    q = {Roadmap.START: cell["q_start"], Roadmap.GOAL: cell["q_goal"]}
    first = rejected[0]
    q_a = q.get(first.u, eager.vertices[first.u] if first.u >= 0 else None)
    q_b = q.get(first.v, eager.vertices[first.v] if first.v >= 0 else None)
    assert not _dense_visible(cell, q_a, q_b).all()
    # the returned path does not use any rejected edge
    used = {frozenset(e) for e in zip(result.nodes[:-1], result.nodes[1:], strict=True)}
    assert not used & {frozenset((v.u, v.v)) for v in rejected}


def test_restart_scheme_also_plans_in_the_bin(eager, cell):
    result = eager.plan(cell["q_start"], cell["q_goal"], cell["target"], cell["visibility"],
                        replan="restart")
    assert result.success, result.reason
    for vis in result.edge_visibility:
        assert vis.visible


def test_same_seed_same_roadmap_serial_and_process_pool(cell):
    from concurrent.futures import ProcessPoolExecutor

    from dvc_pin.planning import SerialExecutor

    args = (cell["robot"], cell["scene"], cell["collision"])
    kw = {"n_vertices": 60, "k_neighbours": 8, "seed": 5, "progress": False}
    serial = Roadmap.build(*args, executor=SerialExecutor(), **kw)
    pooled = Roadmap.build(*args, workers=2, **kw)  # the default pool, checker per worker
    with ProcessPoolExecutor(max_workers=2) as executor:  # a caller's executor
        given = Roadmap.build(*args, executor=executor, **kw)
    other = Roadmap.build(*args, executor=SerialExecutor(), **{**kw, "seed": 6})
    def exact(roadmap):  # everything but the clearances, which coal's warm-started GJK
        # reproduces only to the last bits when the queries come in another order
        return sorted((u, v, d["weight"], d["certified"], d["evaluations"], d["distance_queries"])
                      for u, v, d in roadmap.graph.edges(data=True))

    def clearances(roadmap):
        return np.array([d["clearance_lower_bound"] for *_, d in sorted(roadmap.graph.edges(data=True))])

    for roadmap in (pooled, given):
        np.testing.assert_array_equal(roadmap.vertices, serial.vertices)
        assert exact(roadmap) == exact(serial)
        np.testing.assert_allclose(clearances(roadmap), clearances(serial), rtol=0, atol=1e-9)
        assert roadmap.checksum == serial.checksum
    assert pooled.stats.workers == 2
    assert not np.array_equal(other.vertices, serial.vertices)


def test_save_load_round_trip_and_refusals(eager, cell, tmp_path):
    from dvc_pin import load_robot
    from dvc_pin.scene import load_scene

    path = eager.save(tmp_path / "bin.npz")
    loaded = Roadmap.load(path, cell["robot"], cell["scene"])  # builds its own checker
    np.testing.assert_array_equal(loaded.vertices, eager.vertices)
    assert sorted(loaded.graph.edges(data=True)) == sorted(eager.graph.edges(data=True))
    assert loaded.checksum == eager.checksum and loaded.stats == eager.stats
    a = eager.plan(cell["q_start"], cell["q_goal"], cell["target"], cell["visibility"])
    b = loaded.plan(cell["q_start"], cell["q_goal"], cell["target"], cell["visibility"])
    assert a.nodes == b.nodes and a.dijkstra_calls == b.dijkstra_calls

    # the same cell with the bin moved 10 cm: another scene, refused
    text = cell["scene"].path.read_text().replace("xyz: [1.80, 0.0, 0.0]", "xyz: [1.90, 0.0, 0.0]")
    assert "1.90, 0.0, 0.0" in text
    moved = tmp_path / "moved_bin.yaml"
    moved.write_text(text)
    other_scene = load_scene(moved)
    with pytest.raises(RoadmapFileError, match="scene"):
        Roadmap.load(path, other_scene.robot, other_scene)
    with pytest.raises(RoadmapFileError, match="robot"):
        Roadmap.load(path, load_robot("ur5"), cell["scene"])


def test_bad_start_goal_and_target(eager, cell):
    robot, collision, visibility = cell["robot"], cell["collision"], cell["visibility"]
    q_start, q_goal, target = cell["q_start"], cell["q_goal"], cell["target"]
    # start in collision: the arm reaching down through the bin's wall
    rng = np.random.default_rng(0)
    q_bad = next(q for q in (robot.random_configuration(rng) for _ in range(10_000))
                 if not collision.is_valid(q))
    result = eager.plan(q_bad, q_goal, target, visibility)
    assert not result.success and "start configuration is in collision" in result.reason
    assert result.dijkstra_calls == 0 and result.waypoints.shape == (0, 6)
    # goal outside the joint limits: an error naming the joint
    q_out = q_goal.copy()
    q_out[1] = robot.upper[1] + 0.1
    with pytest.raises(ConfigurationError, match="joint_2"):
        eager.plan(q_start, q_out, target, visibility)
    # target behind the camera at the start
    pose = robot.fk(q_start, cell["scene"].camera_frame)
    behind = pose.translation - 0.5 * pose.rotation[:, 2]
    result = eager.plan(q_start, q_goal, behind, visibility)
    assert not result.success and "not visible at the start" in result.reason


def test_binpick_command_writes_the_figure_and_the_path(tmp_path, capsys):
    import json

    from dvc_pin.cli import main

    out = tmp_path / "binpick"
    roadmap_file = tmp_path / "rm.npz"
    argv = ["binpick", "--vertices", "80", "--neighbours", "10", "--seed", "0", "--workers", "1",
            "--no-progress", "--out", str(out), "--roadmap", str(roadmap_file)]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert re.search(r"\b\d+ Dijkstra calls? \(paper: 16\)", text), text
    assert re.search(r"\b(1 trajectory|\d+ trajectories) \(paper: 3\)", text), text
    assert "roadmap saved" in text
    path = json.loads((out / "path.json").read_text())
    assert path["success"] and path["trajectories"] == len(path["waypoints"]) - 1 >= 1
    assert all(e["visible"] and e["collision_free"] for e in path["edges"])
    png = (out / "image_trajectory.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    assert main(argv) == 0  # the second run loads the roadmap it saved
    assert "roadmap loaded" in capsys.readouterr().out
    assert main(["binpick", "--start", "nowhere", "--out", str(out)]) == 2
    assert "no configuration 'nowhere'" in capsys.readouterr().err


def test_other_samplers_and_bad_build_arguments(cell):
    robot, scene, collision = cell["robot"], cell["scene"], cell["collision"]
    poses = Roadmap.build(robot, scene, collision, n_vertices=12, k_neighbours=4, seed=1,
                          sampler="poses", lazy=True, progress=False)
    for q in poses.vertices:
        assert np.all(q >= robot.lower) and np.all(q <= robot.upper) and collision.is_valid(q)
        assert scene.sampling_volume.contains(robot.fk(q, scene.tool_frame).translation)

    def home_cloud(robot, scene, rng, n):  # a caller's sampler: near the scene's start
        q = cell["q_start"] + rng.normal(0.0, 0.05, size=(n, robot.nq))
        return q, n

    mine = Roadmap.build(robot, scene, collision, n_vertices=10, k_neighbours=3, seed=0,
                         sampler=home_cloud, lazy=True, progress=False)
    assert np.abs(mine.vertices - cell["q_start"]).max() < 0.5
    assert mine.params["sampler"].endswith("home_cloud")
    with pytest.raises(BadParameterError, match="sampler"):
        Roadmap.build(robot, scene, collision, n_vertices=10, sampler="grid")
    with pytest.raises(BadParameterError, match="n_vertices"):
        Roadmap.build(robot, scene, collision, n_vertices=1)
    with pytest.raises(BadParameterError, match="k_neighbours"):
        Roadmap.build(robot, scene, collision, n_vertices=10, k_neighbours=0)
    with pytest.raises(BadParameterError, match="valid vertices"):
        Roadmap.build(robot, scene, collision, n_vertices=10, max_samples=50, progress=False)


# ----------------------------------------------------------- queries from several threads
def _queries(roadmap, cell):
    """The bin query both ways, and two pairs of vertices that see the target; both schemes."""
    seeing = [q for q in roadmap.vertices if cell["visibility"].is_visible(q, cell["target"])]
    ends = [(cell["q_start"], cell["q_goal"]), (cell["q_goal"], cell["q_start"]),
            (seeing[0], seeing[-1]), (seeing[1], cell["q_goal"])]
    return [(a, b, replan) for a, b in ends for replan in ("paper", "restart")]


def _outcome(result):
    """Everything a result says, but timings and the checkers' full result objects."""
    return (result.success, result.nodes, result.dijkstra_calls, result.edges_rejected,
            result.checked, result.reason, result.waypoints.tobytes(),
            tuple((c.collision_free, c.evaluations, c.distance_queries, c.when)
                  for c in result.edge_collision),
            tuple((v.visible, v.evaluations, v.reason) for v in result.edge_visibility))


def _edges(roadmap):
    return sorted(roadmap.graph.edges(data=True))


def test_threads_planning_on_one_eager_roadmap_get_the_serial_results(eager, cell):
    from concurrent.futures import ThreadPoolExecutor

    queries = _queries(eager, cell)
    before = _edges(eager)

    def plan(query):
        q_a, q_b, replan = query
        return eager.plan(q_a, q_b, cell["target"], cell["visibility"], replan=replan)

    serial = [_outcome(plan(query)) for query in queries]
    assert any(outcome[0] for outcome in serial) and not all(outcome[0] for outcome in serial)
    with ThreadPoolExecutor(max_workers=4) as pool:
        threaded = [_outcome(r) for r in pool.map(plan, queries * 2)]
    assert threaded == serial * 2
    assert _edges(eager) == before  # a query on an eager roadmap changes nothing
    assert set(eager.graph.nodes) == set(range(len(eager.vertices)))


def test_threads_planning_on_one_lazy_roadmap_return_only_certified_edges(cell):
    roadmap = Roadmap.build(cell["robot"], cell["scene"], cell["collision"], n_vertices=150,
                            k_neighbours=15, seed=0, lazy=True, progress=False)
    queries = _queries(roadmap, cell)
    before = {frozenset((u, v)) for u, v in roadmap.graph.edges()}
    results = []

    def worker(i):
        for q_a, q_b, replan in queries[i::4] + queries[(i + 1) % 4::4]:
            results.append(roadmap.plan(q_a, q_b, cell["target"], cell["visibility"], replan=replan))

    race(worker)
    assert len(results) == 2 * len(queries) and any(r.success for r in results)
    after = {frozenset((u, v)) for u, v in roadmap.graph.edges()}
    assert after <= before and set(roadmap.graph.nodes) == set(range(len(roadmap.vertices)))
    for result in results:
        for i, (u, v) in enumerate(zip(result.nodes[:-1], result.nodes[1:], strict=True)):
            assert result.edge_visibility[i].visible and result.edge_collision[i].collision_free
            if u >= 0 and v >= 0:  # a roadmap edge: certified, and recorded as such
                assert roadmap.graph.edges[u, v]["certified"]
    # every lazy edge a query checked is settled: certified and kept, or removed
    for result in results:
        for verdict in result.checked:
            if verdict.kind == "collision" and verdict.u >= 0 and verdict.v >= 0:
                kept = roadmap.graph.has_edge(verdict.u, verdict.v)
                assert kept == verdict.passed
                assert not kept or roadmap.graph.edges[verdict.u, verdict.v]["certified"]


def test_the_overlay_search_finds_networkx_paths_ties_included():
    # oracle: networkx's Dijkstra with the ends added to the graph itself (so adjacency
    # orders are the graph's) and hidden edges weighted None; small integer weights make
    # ties common
    from dvc_pin.planning.query import GraphOverlay, edge_key

    rng = np.random.default_rng(0)
    START, GOAL = Roadmap.START, Roadmap.GOAL
    for trial in range(300):
        graph = nx.gnm_random_graph(12, int(rng.integers(10, 40)), seed=trial)
        for u, v in graph.edges():
            graph.edges[u, v]["weight"] = float(rng.integers(1, 4))
        rejected = {edge_key(int(u), int(v)) for u, v in graph.edges() if rng.random() < 0.2}
        overlay = GraphOverlay(graph, rejected)
        ends = [(end, int(n), float(rng.integers(1, 4))) for end in (START, GOAL)
                for n in rng.choice(12, size=3, replace=False)]
        for end, n, w in ends:
            overlay.join(end, n, {"weight": w})
        source = START if trial % 2 else int(rng.integers(12))
        blocked = {int(n) for n in rng.choice(12, size=2)} - {source}
        before = sorted(graph.edges(data=True))
        found = overlay.shortest_path(source, blocked)
        assert sorted(graph.edges(data=True)) == before  # the overlay never writes the graph

        def weight(u, v, d, blocked=blocked, rejected=rejected):
            return None if edge_key(u, v) in rejected or u in blocked or v in blocked else d["weight"]

        for end, n, w in ends:
            graph.add_edge(end, n, weight=w)
        try:
            expected = nx.dijkstra_path(graph, source, GOAL, weight=weight)
        except nx.NetworkXNoPath:
            expected = None
        assert found == expected, trial
