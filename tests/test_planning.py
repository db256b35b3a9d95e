"""Lazy planning (the default): pruning, the verdict cache, A*, budgets, the view sampler,
dynamic sampling and shortcutting.

Every returned edge is re-checked by an oracle independent of the certifier: the target's
image by Pinocchio FK and Eq. (2)-(3) at DENSE + 1 configurations, and the collision
clearance at as many. The only test doubles are in the budget test (a goal walled off),
marked as such.
"""

from __future__ import annotations

import pickle
import re
from dataclasses import dataclass

import networkx as nx
import numpy as np
import pytest

from dvc_pin.planning import BuildStats, Query, Roadmap, SerialExecutor
from dvc_pin.planning.search import SLACK, VerdictCache, seeing_mask
from dvc_pin.planning.storage import checker_settings

DENSE = 2000  # steps of the dense oracle, per edge


@pytest.fixture(scope="module")
def cell():
    from dvc_pin import solve_ik
    from dvc_pin.camera import PinholeCamera
    from dvc_pin.collision import CollisionChecker
    from dvc_pin.scene import load_scene
    from dvc_pin.visibility import VisibilityChecker

    scene = load_scene("bin_picking")
    robot = scene.robot
    target = np.asarray(scene.targets["pick"], float)
    q_goal = solve_ik(robot, scene.tool_frame, scene.pick_pose(target), scene.configurations["pick"],
                      restarts=10).q
    return {"scene": scene, "robot": robot, "collision": CollisionChecker(robot, scene),
            "visibility": VisibilityChecker(robot, PinholeCamera.paper(), frame=scene.camera_frame),
            "target": target, "q_start": np.asarray(scene.configurations["start"], float),
            "q_goal": q_goal}


@pytest.fixture(scope="module")
def eager(cell):
    return Roadmap.build(cell["robot"], cell["scene"], cell["collision"], n_vertices=150,
                         k_neighbours=15, seed=0, executor=SerialExecutor(), progress=False)


def _copy(roadmap):
    """An independent copy (queries with dynamic sampling add vertices to the roadmap)."""
    return pickle.loads(pickle.dumps(roadmap))


def _in_image(cell, q, target):
    """Oracle: the paper camera (500 px focal length, 640 x 480) sees ``target`` at ``q``."""
    pose = cell["robot"].fk(q, cell["scene"].camera_frame)
    X, Y, Z = pose.rotation.T @ (target - pose.translation)
    return bool(Z > 0 and -320.0 < -500.0 * X / Z < 320.0 and -240.0 < -500.0 * Y / Z < 240.0)


def _dense_visible(cell, q_a, q_b, target):
    """Oracle: the target is in the image at DENSE + 1 evenly spaced samples of the segment."""
    return all(_in_image(cell, q_a + s * (q_b - q_a), target) for s in np.linspace(0.0, 1.0, DENSE + 1))


def _dense_free(cell, q_a, q_b):
    collision = cell["collision"]
    return all(collision.clearance(q_a + s * (q_b - q_a))[0] > 0.0
               for s in np.linspace(0.0, 1.0, DENSE + 1))


def _assert_path_dense(cell, result, target):
    assert result.success, result.reason
    for i in range(result.n_trajectories):
        q_a, q_b = result.waypoints[i], result.waypoints[i + 1]
        assert result.edge_visibility[i].visible and result.edge_collision[i].collision_free
        assert _dense_visible(cell, q_a, q_b, target), f"edge {i} loses the target"
        assert _dense_free(cell, q_a, q_b), f"edge {i} collides"


def _seeing_pairs(cell, roadmap, n_pairs, seed):
    mask = seeing_mask(cell["visibility"], roadmap.vertices, cell["target"])
    ids = np.flatnonzero(mask)
    rng = np.random.default_rng(seed)
    return [tuple(roadmap.vertices[i] for i in rng.choice(ids, 2, replace=False)) for _ in range(n_pairs)]


# ------------------------------------------------------------------ completeness, dense re-check
def test_lazy_solves_every_pair_restart_solves_and_its_edges_survive_dense_rechecks(cell, eager):
    pairs = _seeing_pairs(cell, eager, 3, seed=3)
    pairs.append((cell["q_start"], cell["q_goal"]))
    restart_map, lazy_map = _copy(eager), _copy(eager)
    solved = 0
    for q_a, q_b in pairs:
        restart = restart_map.plan(q_a, q_b, cell["target"], cell["visibility"], replan="restart",
                                   max_dijkstra_calls=200)
        lazy = lazy_map.plan(q_a, q_b, cell["target"], cell["visibility"])
        assert lazy.replan == "lazy" and lazy.seeing_vertices >= 2
        if restart.success:
            solved += 1
            assert lazy.success, lazy.reason
        if lazy.success:
            np.testing.assert_allclose(lazy.waypoints[0], q_a)
            np.testing.assert_allclose(lazy.waypoints[-1], q_b)
            _assert_path_dense(cell, lazy, cell["target"])
            assert re.search(r"\b\d+ A\* calls?,", lazy.summary()) and "success=True" in repr(lazy)
    assert solved >= 1


# ------------------------------------------------------------------ pruning and the cache
def test_pruning_keeps_exactly_the_vertices_passing_the_endpoint_test(cell, eager):
    vis, target = cell["visibility"], cell["target"]
    mask = seeing_mask(vis, eager.vertices, target)
    assert 0 < mask.sum() < len(mask)
    d = np.array([vis.clearance(q, target) for q in eager.vertices])  # Pinocchio FK, one at a time
    clear = np.abs(d - vis.tolerance) > 10 * SLACK
    np.testing.assert_array_equal(mask[clear], (d > vis.tolerance)[clear])
    # the necessary condition: an edge with an end that does not see the target is never visible
    cut = [(u, v) for u, v in eager.graph.edges if not (mask[u] and mask[v])][:25]
    assert cut
    for u, v in cut:
        assert not vis.check(eager.vertices[u], eager.vertices[v], target).visible


def test_the_cache_never_changes_a_verdict_and_is_per_target_and_camera(cell, eager):
    from dvc_pin.camera import PinholeCamera
    from dvc_pin.visibility import VisibilityChecker

    roadmap = _copy(eager)
    vis, target = cell["visibility"], cell["target"]
    for q_a, q_b in _seeing_pairs(cell, roadmap, 10, seed=5):  # a pair whose path uses roadmap edges
        first = Query(roadmap, q_a, q_b, target, vis, dynamic=False)
        a = first.run()
        if any(k[0] >= 0 for k in first.visibility):
            break
    second = Query(roadmap, q_a, q_b, target, vis, dynamic=False)
    b = second.run()
    assert a.success == b.success and a.nodes == b.nodes
    assert first.cache_hits == 0 and second.cache_hits > 0
    key = VerdictCache.key(vis, target)
    for (u, v), verdict in second.visibility.items():
        if u < 0 or v >= second.n_base:
            continue  # an edge of the start or goal, or of a vertex added by this query
        assert roadmap.visibility_cache.get(key, (u, v)) is not None
        # a segment's verdict holds for both directions (the set of configurations is one)
        fresh = [vis.check(roadmap.vertices[a], roadmap.vertices[b], target) for a, b in ((u, v), (v, u))]
        assert verdict.visible == fresh[0].visible == fresh[1].visible
        assert verdict.evaluations in (fresh[0].evaluations, fresh[1].evaluations)
    # another target, another camera: other keys, nothing read from the first entry
    other_target = target + np.array([0.05, -0.05, 0.0])
    other_camera = VisibilityChecker(cell["robot"], PinholeCamera.paper(margin_px=5.0),
                                     frame=cell["scene"].camera_frame)
    assert VerdictCache.key(vis, other_target) != key
    assert VerdictCache.key(other_camera, target) != key
    for checker, point in ((vis, other_target), (other_camera, target)):
        query = Query(roadmap, cell["q_start"], cell["q_goal"], point, checker)
        result = query.run()
        assert query.cache_hits == 0
        if result.success:
            _assert_path_dense(cell, result, point)


# ------------------------------------------------------------------ budgets
@dataclass(frozen=True)
class _Verdict:
    collision_free: bool = True
    visible: bool = True
    evaluations: int = 1
    distance_queries: int = 1
    reason: str = ""
    certificate: object = None


class _GoalWalled:
    """Test double: an empty world except that every segment reaching ``q_goal`` collides."""

    def __init__(self, q_goal):
        self.q_goal = q_goal

    def check(self, q_a, q_b):
        blocked = np.allclose(q_a, self.q_goal) or np.allclose(q_b, self.q_goal)
        return _Verdict(collision_free=not blocked, reason="collision" if blocked else "")

    def is_valid(self, q):
        return True


class _SeesAll:
    """Test double: every segment keeps the target in view."""

    def check(self, q_a, q_b, target):
        return _Verdict()

    def is_visible(self, q, target):
        return True


def test_an_impossible_query_ends_within_its_budgets_with_a_reason(irb6600):
    rng = np.random.default_rng(0)
    q_s, q_g = rng.uniform(irb6600.lower, irb6600.upper, size=(2, 6)) * 0.3
    V = rng.uniform(irb6600.lower, irb6600.upper, size=(60, 6)) * 0.3
    graph = nx.Graph()
    graph.add_nodes_from(range(len(V)))
    for i in range(len(V)):
        for j in np.argsort(np.linalg.norm(V - V[i], axis=1))[1:6]:
            graph.add_edge(i, int(j), weight=float(np.linalg.norm(V[i] - V[j])), certified=True,
                           evaluations=0, distance_queries=0, clearance_lower_bound=1.0)
    stats = BuildStats(len(V), len(V), 0, 0, 0, graph.number_of_edges(), 0, 0, 0.0, 0.0, 0.0, 0.0, 0, False)
    walled = _GoalWalled(q_g)
    params = {"n_vertices": len(V), "k_neighbours": 5, "lazy": False, "checker": checker_settings(walled)}
    roadmap = Roadmap(irb6600, None, walled, V, graph, stats, params)
    target = np.array([3.0, 0.0, 1.5])
    result = roadmap.plan(q_s, q_g, target, _SeesAll(), max_time=5.0)
    assert not result.success and "no path" in result.reason and "dynamic sampling" in result.reason
    assert "the goal 0," in result.reason  # walled off: it reaches nothing
    assert result.timings["total"] < 5.0 + 1.0 and result.dynamic_vertices > 0
    tiny = roadmap.plan(q_s, q_g, target, _SeesAll(), max_expansions=1, dynamic=False)
    assert not tiny.success and "max_expansions" in tiny.reason and tiny.expansions <= 1
    late = roadmap.plan(q_s, q_g, target, _SeesAll(), max_time=1e-9)
    assert not late.success and "max_time" in late.reason


def test_a_target_behind_the_camera_everywhere_fails_at_once(cell, eager):
    behind = cell["robot"].fk(cell["q_start"], cell["scene"].camera_frame).act(np.array([0.0, 0.0, -1.0]))
    result = _copy(eager).plan(cell["q_start"], cell["q_goal"], behind, cell["visibility"], max_time=2.0)
    assert not result.success and "not visible" in result.reason


def test_bad_lazy_options_are_refused(cell, eager):
    from dvc_pin.errors import BadParameterError

    for bad in ({"max_time": -1.0}, {"max_expansions": 0}, {"dynamic_spread": 0.0}, {"dynamic_uniform": -1},
                {"bogus": 1}):
        with pytest.raises((BadParameterError, TypeError)):
            eager.plan(cell["q_start"], cell["q_goal"], cell["target"], cell["visibility"], **bad)


# ------------------------------------------------------------------ the view sampler
def test_view_sampler_points_are_seen_within_limits(cell):
    from dvc_pin.planning.view_sampler import region_of_interest, sample_views

    robot = cell["robot"]
    qs, points = sample_views(robot, cell["scene"], np.random.default_rng(1), 40)
    assert len(qs) >= 15 and qs.shape[1] == robot.nq
    assert np.all(qs >= robot.lower) and np.all(qs <= robot.upper)
    lower, upper = region_of_interest(cell["scene"])
    assert np.all(points >= lower) and np.all(points <= upper)
    seen = [_in_image(cell, q, p) for q, p in zip(qs, points, strict=True)]
    assert np.mean(seen) >= 0.8


def test_view_roadmaps_are_collision_free_deterministic_serial_and_parallel(cell):
    args = (cell["robot"], cell["scene"], cell["collision"])
    kw = {"n_vertices": 30, "k_neighbours": 5, "seed": 4, "sampler": "view", "progress": False}
    serial = Roadmap.build(*args, executor=SerialExecutor(), **kw)
    pooled = Roadmap.build(*args, workers=2, **kw)
    np.testing.assert_array_equal(serial.vertices, pooled.vertices)
    assert sorted(serial.graph.edges) == sorted(pooled.graph.edges)
    assert serial.params["sampler"] == "view"
    robot = cell["robot"]
    assert np.all(serial.vertices >= robot.lower) and np.all(serial.vertices <= robot.upper)
    assert all(cell["collision"].is_valid(q) for q in serial.vertices)
    joints = Roadmap.build(*args, executor=SerialExecutor(), lazy=True,
                           **{**kw, "sampler": "joints"})
    seeing = seeing_mask(cell["visibility"], serial.vertices, cell["target"]).mean()
    assert seeing > seeing_mask(cell["visibility"], joints.vertices, cell["target"]).mean()


# ------------------------------------------------------------------ dynamic sampling
def test_dynamic_sampling_turns_a_failure_into_a_success_and_survives_save_load(cell, tmp_path):
    roadmap = Roadmap.build(cell["robot"], cell["scene"], cell["collision"], n_vertices=12,
                            k_neighbours=4, seed=2, executor=SerialExecutor(), progress=False)
    args = (cell["q_start"], cell["q_goal"], cell["target"], cell["visibility"])
    without = _copy(roadmap).plan(*args, dynamic=False)
    assert not without.success and "no path" in without.reason
    n0 = len(roadmap.vertices)
    result = roadmap.plan(*args, max_time=60.0)
    _assert_path_dense(cell, result, cell["target"])
    on_path = [u for u in result.nodes if u >= n0]  # the added vertices the path uses are kept
    assert result.dynamic_vertices > 0 and on_path and len(roadmap.vertices) == n0 + len(on_path)
    at = [result.nodes.index(u) for u in sorted(on_path)]  # appended in the order of their ids
    np.testing.assert_array_equal(roadmap.vertices[n0:], result.waypoints[at])
    assert roadmap.graph.number_of_nodes() == len(roadmap.vertices)
    from dvc_pin.planning.graph import weighted_edges

    u, v, w = weighted_edges(roadmap.graph)  # the searched arrays, extended by the commit
    fresh = {(min(a, b), max(a, b)): d["weight"] for a, b, d in roadmap.graph.edges(data=True)}
    assert len(u) == len(fresh)
    kept = zip(u.tolist(), v.tolist(), w.tolist(), strict=True)
    assert {(min(a, b), max(a, b)): x for a, b, x in kept} == fresh
    loaded = Roadmap.load(roadmap.save(tmp_path / "grown.npz"), cell["robot"], cell["scene"],
                          collision_checker=cell["collision"])
    np.testing.assert_array_equal(loaded.vertices, roadmap.vertices)
    assert sorted(loaded.graph.edges) == sorted(roadmap.graph.edges)
    again = loaded.plan(*args, dynamic=False)  # the grown roadmap needs no new vertices
    _assert_path_dense(cell, again, cell["target"])


# ------------------------------------------------------------------ shortcutting
def test_shortcutting_never_lengthens_and_survives_dense_rechecks(cell, eager):
    pairs = [(cell["q_start"], cell["q_goal"]), *_seeing_pairs(cell, eager, 3, seed=8)]
    for q_a, q_b in pairs:
        plain = _copy(eager).plan(q_a, q_b, cell["target"], cell["visibility"])
        short = _copy(eager).plan(q_a, q_b, cell["target"], cell["visibility"], shortcut=True)
        assert plain.success == short.success
        if not short.success:
            continue
        assert short.length_before_shortcut == pytest.approx(plain.path_length)
        assert short.path_length <= short.length_before_shortcut + 1e-12
        assert set(short.nodes) <= set(plain.nodes) and short.nodes[0] == plain.nodes[0]
        _assert_path_dense(cell, short, cell["target"])


def test_inner_point_test_never_refuses_a_certified_edge(cell):
    from dvc_pin.planning.search import interior_sees

    rng = np.random.default_rng(5)
    vis, target = cell["visibility"], cell["target"]
    q_a = cell["q_start"] + rng.normal(0.0, 0.3, size=(40, cell["robot"].nq))
    q_b = q_a + rng.normal(0.0, 0.3, size=q_a.shape)
    q_a, q_b = (np.clip(q, cell["robot"].lower, cell["robot"].upper) for q in (q_a, q_b))
    sees = interior_sees(vis, q_a, q_b, target)
    certified = np.array([vis.check(a, b, target).visible for a, b in zip(q_a, q_b, strict=True)])
    assert certified.any() and not sees.all()  # both kinds occur among these segments
    assert np.all(sees[certified])  # the necessary condition: a certified edge always passes
    for a, b in zip(q_a[~sees], q_b[~sees], strict=True):  # and a refused one is outside somewhere
        s = np.linspace(0.0, 1.0, 2001)
        d = vis.camera.frustum.clearance(vis.target_in_camera_batch(a + s[:, None] * (b - a), target))
        assert d.min() < 0.0
