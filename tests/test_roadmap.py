"""Roadmap: build, certified query with replanning, determinism, save/load, bad input.

The bin-scene tests use the real CollisionChecker and VisibilityChecker and re-check
every returned edge by dense sampling (an oracle independent of the certifier). The
only test doubles are in the pure graph-logic tests (dead-end construction), marked
as such: there, hand-built verdicts are the point of the test.
"""

from __future__ import annotations

from dataclasses import dataclass

import networkx as nx
import numpy as np
import pytest

from dvc_pin.errors import (
    BadParameterError,
    BadTargetError,
    ConfigurationError,
    RoadmapFileError,
)
from dvc_pin.roadmap import BuildStats, PlanResult, Roadmap, _checker_settings


# ----------------------------------------------------------- pure graph logic (doubles)
@dataclass(frozen=True)
class _Verdict:
    collision_free: bool = True
    visible: bool = True
    evaluations: int = 1
    distance_queries: int = 1
    reason: str = ""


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
                       certified=True, evaluations=0, distance_queries=0, min_clearance=1.0)
    stats = BuildStats(len(vertices), len(vertices), 0, 0, len(edges), len(edges), 0, 0,
                       0.0, 0.0, 0.0, 0.0, 0, False)
    params = {"n_vertices": len(vertices), "k_neighbours": 2, "lazy": False,
              "checker": _checker_settings(_FreeSpace())}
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

    monkeypatch.setattr("dvc_pin.roadmap.os.replace", crash)
    roadmap.graph.add_edge(0, 1, weight=1.0, certified=True, evaluations=0,
                           distance_queries=0, min_clearance=1.0)
    with pytest.raises(KeyboardInterrupt):
        roadmap.save(path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.npz"]  # no temporary left
