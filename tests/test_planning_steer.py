"""Steering in the seeing set and the kept camera poses of edges (planning/steer.py, edge_poses.py).

Oracles independent of the code under test: the target's image by Pinocchio FK and
Eq. (2)-(3), dense re-checks of returned edges (DENSE + 1 configurations per edge), and
:func:`~dvc_pin.planning.search.interior_sees` (batched FK per call) for the kept poses.
"""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from dvc_pin.planning import Query, Roadmap, SerialExecutor
from dvc_pin.planning.edge_poses import EDGE_SAMPLES, EdgePoses
from dvc_pin.planning.graph import weighted_edges
from dvc_pin.planning.search import SLACK, interior_sees, seeing_mask
from dvc_pin.planning.steer import project, steer, steer_many

DENSE = 2000


@pytest.fixture(scope="module")
def cell():
    from dvc_pin.camera import PinholeCamera
    from dvc_pin.collision import CollisionChecker
    from dvc_pin.scene import load_scene
    from dvc_pin.visibility import VisibilityChecker

    scene = load_scene("bin_picking")
    robot = scene.robot
    return {"scene": scene, "robot": robot, "collision": CollisionChecker(robot, scene),
            "visibility": VisibilityChecker(robot, PinholeCamera.paper(), frame=scene.camera_frame),
            "target": np.asarray(scene.targets["pick"], float)}


def _image(robot, frame, q, target):
    """Oracle: the paper camera's pixel of ``target`` at ``q`` (Pinocchio FK), or None behind."""
    pose = robot.fk(q, frame)
    X, Y, Z = pose.rotation.T @ (target - pose.translation)
    return None if Z <= 0 else np.array([-500.0 * X / Z, -500.0 * Y / Z])


def _in_image(robot, frame, q, target):
    p = _image(robot, frame, q, target)
    return p is not None and abs(p[0]) < 320.0 and abs(p[1]) < 240.0


def _seeing_ends(cell, seed, k=2):
    """``k`` collision-free configurations that see the target, IK from random starts (any branch)."""
    from dvc_pin.planning.view_sampler import sample_views

    rng = np.random.default_rng(seed)
    target = cell["target"]
    found = []
    while len(found) < k:
        qs, _ = sample_views(cell["robot"], cell["scene"], rng, 4, region=(target, target))
        found += [q for q in qs if seeing_mask(cell["visibility"], q[None], target)[0]
                  and cell["collision"].is_valid(q)]
    return found[:k]


def _assert_dense(cell, result):
    robot, frame, target = cell["robot"], cell["scene"].camera_frame, cell["target"]
    assert result.success, result.reason
    for i in range(result.n_trajectories):
        q_a, q_b = result.waypoints[i], result.waypoints[i + 1]
        assert result.edge_visibility[i].visible and result.edge_collision[i].collision_free
        for s in np.linspace(0.0, 1.0, DENSE + 1):
            q = q_a + s * (q_b - q_a)
            assert _in_image(robot, frame, q, target), f"edge {i} loses the target at s={s}"
            assert cell["collision"].clearance(q)[0] > 0.0, f"edge {i} collides at s={s}"


# ------------------------------------------------------------------ projection and steering
@pytest.mark.parametrize("robot_name", ["irb6600", "ur5"])
def test_projection_puts_the_target_on_the_asked_ray_within_limits(robot_name, request):
    from dvc_pin.camera import PinholeCamera
    from dvc_pin.visibility import VisibilityChecker

    robot = request.getfixturevalue(robot_name)
    frame = "tool0"
    vis = VisibilityChecker(robot, PinholeCamera.paper(), frame=frame)
    rng = np.random.default_rng(3)
    q0 = rng.uniform(robot.lower, robot.upper, size=(30, robot.nq)) * 0.5
    target = robot.fk(q0[0], frame).act(np.array([0.1, -0.05, 0.8]))  # seen from q0[0]
    xy = rng.uniform(-0.4, 0.4, size=(len(q0), 2))
    rays = np.hstack([xy, np.ones((len(q0), 1))])
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    q, ok = project(vis, q0, rays, target)
    assert ok.sum() >= len(q0) // 2
    assert np.all(q >= robot.lower - 1e-12) and np.all(q <= robot.upper + 1e-12)
    for row, ray in zip(q[ok], rays[ok], strict=True):
        pose = robot.fk(row, frame)
        p = pose.rotation.T @ (target - pose.translation)
        np.testing.assert_allclose(p / np.linalg.norm(p), ray, atol=2e-3)


def test_steered_chains_run_from_end_to_end_and_see_the_target(cell):
    q_a, q_b = _seeing_ends(cell, seed=11)
    chains = steer(cell["visibility"], q_a, q_b, cell["target"], 0.15)
    assert chains
    np.testing.assert_array_equal(chains[0][0], q_a)
    np.testing.assert_array_equal(chains[-1][-1], q_b)
    waypoints = np.vstack(chains)
    robot, frame = cell["robot"], cell["scene"].camera_frame
    seen = [_in_image(robot, frame, q, cell["target"]) for q in waypoints]
    assert np.mean(seen) >= 0.9
    for chain in chains:  # consecutive waypoints close: the chain is cut where they are not
        assert np.all(np.linalg.norm(np.diff(chain, axis=0), axis=1) <= 3.0 * 0.15 + 1e-12)


def test_steering_many_pairs_at_once_gives_each_pair_its_own_chains(cell):
    ends = _seeing_ends(cell, seed=11, k=4)
    behind = ends[0].copy()  # a pair with an end behind whose camera the target is: no chain
    pairs = [(ends[0], ends[1]), (ends[2], ends[3]), (ends[1], ends[2])]
    target = cell["target"]
    many = steer_many(cell["visibility"], pairs, target, 0.15)
    assert len(many) == len(pairs)
    for (q_a, q_b), chains in zip(pairs, many, strict=True):
        alone = steer(cell["visibility"], q_a, q_b, target, 0.15)
        assert len(chains) == len(alone) and chains
        for got, want in zip(chains, alone, strict=True):
            np.testing.assert_allclose(got, want, atol=1e-9)
    camera = cell["robot"].fk(behind, cell["scene"].camera_frame)
    at_back = camera.translation - 0.5 * camera.rotation[:, 2]  # behind the camera at ``behind``
    assert steer_many(cell["visibility"], [(behind, ends[1])], at_back, 0.15) == [[]]
    assert steer_many(cell["visibility"], [], target, 0.15) == []


# ------------------------------------------------------------------ kept edge poses
@pytest.mark.parametrize("robot_name", ["irb6600", "panda"])
def test_kept_edge_poses_give_the_inner_point_test_exactly(robot_name, request):
    from dvc_pin.camera import PinholeCamera
    from dvc_pin.visibility import VisibilityChecker

    robot = request.getfixturevalue(robot_name)
    frame = robot.model.frames[-1].name
    vis = VisibilityChecker(robot, PinholeCamera.paper(), frame=frame)
    rng = np.random.default_rng(4)
    centre = (robot.lower + robot.upper) / 2
    V = np.clip(centre + rng.normal(0.0, 0.25, size=(40, robot.nq)), robot.lower, robot.upper)
    u, v = rng.integers(0, 40, 300), rng.integers(0, 40, 300)
    poses = EdgePoses()
    for target in (robot.fk(V[0], frame).act(np.array([0.0, 0.0, 1.0])),
                   robot.fk(V[1], frame).act(np.array([0.2, 0.1, 0.6]))):
        rows = rng.choice(300, 120, replace=False)
        got = poses.sees(vis, V, u, v, rows, target)
        want = interior_sees(vis, V[u[rows]], V[v[rows]], target, EDGE_SAMPLES)
        np.testing.assert_array_equal(got, want)
        assert 0 < got.sum() < len(got)
        all_rows = np.arange(300)  # the kept rows and the new ones together
        np.testing.assert_array_equal(poses.sees(vis, V, u, v, all_rows, target),
                                      interior_sees(vis, V[u], V[v], target, EDGE_SAMPLES))
    grown_u, grown_v = np.concatenate([u, [0, 1]]), np.concatenate([v, [2, 3]])  # appended edges
    np.testing.assert_array_equal(poses.sees(vis, V, grown_u, grown_v, np.arange(302), target),
                                  interior_sees(vis, V[grown_u], V[grown_v], target, EDGE_SAMPLES))
    other_u = u[::-1].copy()  # other arrays: start over, still exact
    np.testing.assert_array_equal(poses.sees(vis, V, other_u, v, np.arange(300), target),
                                  interior_sees(vis, V[other_u], V[v], target, EDGE_SAMPLES))
    assert len(pickle.loads(pickle.dumps(poses))._u) == 0  # a copy starts empty
    seen_from_2 = robot.fk(V[2], frame).act(np.array([0.1, 0.0, 0.9]))
    assert poses.vertex_sees(vis, V, seen_from_2)[2]
    for target in (seen_from_2, np.array([0.5, 0.5, 0.5])):
        d = vis.camera.frustum.clearance(vis.target_in_camera_batch(V, target))
        clear = np.abs(d - vis.tolerance) > 10 * SLACK  # rounding aside, the endpoint test exactly
        for rows in (V[:25], V):  # kept poses for the first rows, new ones appended
            got = poses.vertex_sees(vis, rows, target)
            np.testing.assert_array_equal(got[clear[: len(rows)]],
                                          seeing_mask(vis, rows, target)[clear[: len(rows)]])


# ------------------------------------------------------------------ a query steering solves
@pytest.fixture(scope="module")
def tiny(cell):
    return Roadmap.build(cell["robot"], cell["scene"], cell["collision"], n_vertices=12,
                         k_neighbours=4, seed=2, executor=SerialExecutor(), progress=False)


def test_steering_turns_a_failure_into_a_success_that_survives_save_load(cell, tiny, tmp_path):
    q_a, q_b = _seeing_ends(cell, seed=11)  # ends in IK branches the 12 vertices do not cover
    args = (q_a, q_b, cell["target"], cell["visibility"])
    roadmap = pickle.loads(pickle.dumps(tiny))
    before = Query(roadmap, *args, steer=False, dynamic_uniform=0, max_time=30.0).run()
    assert not before.success and "no path" in before.reason
    n0 = len(roadmap.vertices)
    result = roadmap.plan(*args, max_time=30.0)
    _assert_dense(cell, result)
    on_path = [u for u in result.nodes if u >= n0]  # the added vertices the path uses are kept
    assert result.dynamic_vertices > 0 and on_path and len(roadmap.vertices) == n0 + len(on_path)
    at = [result.nodes.index(u) for u in sorted(on_path)]  # appended in the order of their ids
    np.testing.assert_array_equal(roadmap.vertices[n0:], result.waypoints[at])
    loaded = Roadmap.load(roadmap.save(tmp_path / "steered.npz"), cell["robot"], cell["scene"],
                          collision_checker=cell["collision"])
    np.testing.assert_array_equal(loaded.vertices, roadmap.vertices)
    assert sorted(loaded.graph.edges) == sorted(roadmap.graph.edges)
    u, v, _ = weighted_edges(loaded.graph)
    assert len(u) == loaded.graph.number_of_edges()
    again = loaded.plan(*args, dynamic=False)  # the vertices kept serve the same query
    _assert_dense(cell, again)


def test_a_steering_query_respects_its_time_budget_with_a_reason(cell, tiny):
    q_a, q_b = _seeing_ends(cell, seed=7)
    roadmap = pickle.loads(pickle.dumps(tiny))
    for budget in (1e-6, 0.3):  # this pair needs more than 0.3 s (or has no path at all)
        result = Query(roadmap, q_a, q_b, cell["target"], cell["visibility"], max_time=budget).run()
        assert not result.success and "max_time" in result.reason
        assert result.timings["total"] < budget + 1.0


# ------------------------------------------------------------------ uniform draws over the seeing set
def test_uniform_draws_turn_a_failure_into_a_success_with_certified_edges(cell, tiny):
    q_a, q_b = _seeing_ends(cell, seed=7)  # ends the targeted draws and steering do not join
    args = (q_a, q_b, cell["target"], cell["visibility"])
    before = Query(pickle.loads(pickle.dumps(tiny)), *args, dynamic_uniform=0, max_time=30.0).run()
    assert not before.success and "no path" in before.reason
    only = Query(pickle.loads(pickle.dumps(tiny)), *args, steer=False, dynamic_samples=0,
                 dynamic_uniform=100, max_time=30.0).run()  # uniform draws alone
    _assert_dense(cell, only)
    assert only.dynamic_vertices > 0


class _SeesNothing:
    """A visibility checker from whose camera the target is never in view."""

    def is_visible(self, q, target):
        return False

    def check(self, q_a, q_b, target):
        raise AssertionError("no edge should be checked")


def test_uniform_draws_are_seeing_collision_free_and_joined_near(cell, tiny):
    from dvc_pin.planning.dynamic import (
        UNIFORM_DRAWS_PER_VERTEX,
        UNIFORM_NEIGHBOURS,
        _draw_uniform,
        uniform_count,
    )

    robot, target = cell["robot"], cell["target"]
    q_a, q_b = _seeing_ends(cell, seed=3)
    query = Query(tiny, q_a, q_b, target, cell["visibility"])
    n0 = tiny.vertices.shape[0]
    added = _draw_uniform(query, np.random.default_rng(0), 12, deadline=np.inf)
    assert added == len(query.extra_vertices) == 12
    Q = np.array(list(query.extra_vertices.values()))
    assert np.all((Q >= robot.lower) & (Q <= robot.upper))
    assert seeing_mask(cell["visibility"], Q, target).all()
    assert all(cell["collision"].is_valid(q) for q in Q)
    assert all(_in_image(robot, cell["scene"].camera_frame, q, target) for q in Q)
    for i, u in enumerate(query.extra_vertices):  # joined to its nearest (and later ones' edges)
        assert len(query._overlay.extra[u]) >= min(UNIFORM_NEIGHBOURS, tiny.vertices.shape[0] + i) // 4
    for end in (-1, -2):  # an end only when as near as the vertex's neighbours
        for u, _ in query._overlay.neighbours(end):
            if u >= n0:
                q = query.extra_vertices[u]
                others = [query._q(v) for v in query._overlay.extra[u] if v >= 0]
                assert np.linalg.norm(q - query._q(end)) <= max(
                    np.linalg.norm(q - o) for o in others) + 1e-12
    blind = Query(tiny, q_a, q_b, target, _SeesNothing())  # rejection sampling stops at its cap
    assert _draw_uniform(blind, np.random.default_rng(0), 2, deadline=np.inf) == 0
    assert not blind.extra_vertices and 2 * UNIFORM_DRAWS_PER_VERTEX < 10**4
    assert [uniform_count(100, r) for r in range(4)] == [0, 100, 200, 400]  # none in round 0, then doubling


def test_added_vertices_join_their_nearest_seeing_vertices_as_a_brute_force_finds_them(cell, tiny):
    from dvc_pin.planning.added import _add_vertex

    q_a, q_b = _seeing_ends(cell, seed=3)
    query = Query(tiny, q_a, q_b, cell["target"], cell["visibility"])
    n0 = tiny.vertices.shape[0]
    seeing = np.flatnonzero(seeing_mask(cell["visibility"], tiny.vertices, cell["target"]))
    rng = np.random.default_rng(5)
    for i in range(140):  # more than the pool's first capacity, so it grows
        q = np.clip(q_a + rng.normal(0.0, 0.3, size=q_a.shape), cell["robot"].lower, cell["robot"].upper)
        k = 1 + i % 6
        new = _add_vertex(query, q, k, join_ends=False)
        assert new == n0 + i
        ids = np.concatenate([seeing, np.arange(n0, new)])  # brute force over what existed before it
        points = np.vstack([tiny.vertices[seeing], *[query.extra_vertices[u][None] for u in range(n0, new)]])
        d = np.linalg.norm(points - q, axis=1)
        want = set(ids[np.argsort(d, kind="stable")[:min(k, len(ids))]].tolist())
        joined = {v for v in query._overlay.extra[new] if v < new}
        assert joined == want
        for v in joined:
            np.testing.assert_allclose(query._overlay.edge(new, v)["weight"],
                                       np.linalg.norm(q - query._q(v)), rtol=1e-12)


# ------------------------------------------------------------------ a path's edges certified in one call
def test_batched_collision_verdicts_are_those_of_check_one_by_one(cell):
    from dvc_pin.planning.batched import BatchVerdict, certify_collisions
    from dvc_pin.planning.protocols import clearance_lower_bound

    lazy = Roadmap.build(cell["robot"], cell["scene"], cell["collision"], n_vertices=30, k_neighbours=6,
                         seed=5, lazy=True, executor=SerialExecutor(), progress=False)
    q_a, q_b = _seeing_ends(cell, seed=3)
    query = Query(lazy, q_a, q_b, cell["target"], cell["visibility"])
    edges = [(int(u), int(v)) for u, v in lazy.graph.edges]  # unchecked (lazy)
    lazy.graph.edges[edges[0]]["certified"] = True  # as if certified before: not checked again
    certified = certify_collisions(query, edges)
    free = 0
    for u, v in edges:
        verdict = query.collision.get((min(u, v), max(u, v)))
        if (u, v) == edges[0]:
            assert verdict is None
            continue
        one = cell["collision"].check(query._q(u), query._q(v))
        if not one.collision_free:
            assert verdict is None  # left for check (its witness and reason)
            continue
        free += 1
        assert isinstance(verdict, BatchVerdict) and verdict.collision_free
        # on a large batch, cheap primitive bounds stand in for coal at midpoints
        # (collision/primitive_bounds.py): a bisection tree holding check's, and another
        # certified clearance lower bound: positive, and below what check's samples saw
        assert verdict.evaluations >= one.evaluations
        low = clearance_lower_bound(verdict)
        assert 0.0 < low <= one.min_sampled_clearance + 1e-12
    assert certified == free and 0 < free < len(edges) - 1  # both kinds present
    assert certify_collisions(query, edges) == 0  # nothing twice


def test_a_query_batching_its_collision_checks_returns_the_same_certified_path(cell, tiny):
    q_a, q_b = _seeing_ends(cell, seed=11)  # dynamic sampling and steering needed
    args = (q_a, q_b, cell["target"], cell["visibility"])
    batched = Query(pickle.loads(pickle.dumps(tiny)), *args, max_time=60.0).run()
    one_by_one = Query(pickle.loads(pickle.dumps(tiny)), *args, max_time=60.0, batch_collision=False).run()
    _assert_dense(cell, batched)
    assert batched.nodes == one_by_one.nodes and batched.dijkstra_calls == one_by_one.dijkstra_calls
    # the same verdicts; on a large batch cheap primitive bounds stand in for coal at
    # midpoints, so no fewer Eq. (1) tests and another certified clearance bound
    for mine, theirs in zip(batched.edge_collision, one_by_one.edge_collision, strict=True):
        assert (mine.collision_free, mine.when) == (theirs.collision_free, theirs.when)
        assert mine.evaluations >= theirs.evaluations
        assert mine.clearance_lower_bound > 0.0
        if theirs.result is not None:  # checked during the query: what check's samples saw
            assert mine.clearance_lower_bound <= theirs.result.min_sampled_clearance + 1e-12


def test_vertices_added_as_a_batch_get_the_edges_of_adding_them_one_by_one(cell, tiny):
    from dvc_pin.planning.added import _add_vertex, _add_vertices

    q_a, q_b = _seeing_ends(cell, seed=3)
    rng = np.random.default_rng(8)
    Q = np.clip(q_a + rng.normal(0.0, 0.4, size=(40, len(q_a))), cell["robot"].lower, cell["robot"].upper)
    for join_ends, near_ends in ((False, True), (True, False)):
        one, batch = (Query(tiny, q_a, q_b, cell["target"], cell["visibility"]) for _ in range(2))
        _add_vertex(one, Q[0], 5, join_ends, near_ends)  # the pool made, then a batch after it
        _add_vertex(batch, Q[0], 5, join_ends, near_ends)
        ids = [_add_vertex(one, q, 5, join_ends, near_ends) for q in Q[1:]]
        assert _add_vertices(batch, Q[1:], 5, join_ends, near_ends) == ids
        def edges(query, u):  # (neighbour, weight) in the overlay's order
            return [(v, d["weight"], d["certified"]) for v, d in query._overlay.neighbours(u)]

        for u in [*ids, -1, -2]:
            assert edges(one, u) == edges(batch, u)


def test_joins_from_the_k_d_tree_are_the_brute_force_ones(cell, tiny, monkeypatch):
    from dvc_pin.planning import added
    from dvc_pin.planning.added import _add_vertex, _add_vertices

    q_a, q_b = _seeing_ends(cell, seed=5)
    rng = np.random.default_rng(9)
    Q = np.clip(q_a + rng.normal(0.0, 0.5, size=(90, len(q_a))), cell["robot"].lower, cell["robot"].upper)

    def grown(tail):  # a tree rebuilt past `tail` new points; 10**9: never built (brute force)
        monkeypatch.setattr(added, "TREE_TAIL", tail)
        query = Query(tiny, q_a, q_b, cell["target"], cell["visibility"])
        ids = [_add_vertex(query, q, 6, False, True) for q in Q[:20]]
        ids += _add_vertices(query, Q[20:70], 6, False, True) + _add_vertices(query, Q[70:], 40, True)
        assert tail > 100 or query.dynamic_pool.tree is not None
        return {u: [(v, d["weight"]) for v, d in query._overlay.neighbours(u)] for u in [*ids, -1, -2]}

    brute = grown(10**9)
    assert all(len(brute[u]) >= 6 for u in brute if u >= 0)
    for tail in (0, 3, 17):
        assert grown(tail) == brute
