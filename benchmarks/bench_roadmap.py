"""Roadmap figures in the bin-picking cell (paper §V-B), all measured in one run.

1. Eager build of the 1000-vertex, 100-neighbour roadmap (aim: <= 6 s on 2 cores, at the
   reference speed of :mod:`_host`, whose factor for this host is printed first and
   applied to the total as a guide): edges/s and the split between sampling, neighbour
   search and edge certification; then the same build with ``self_collision=False``, for
   the cost of the robot's self pairs (on by default).
2. Lazy build plus one bin-picking query (aim: <= 2 s).
3. The same query on the same lazy roadmap with every edge checked by dense discrete
   sampling instead (a step of at most 0.01 rad per joint; collision by coal's exact test
   and visibility by projecting the target at every sample). The baseline is *not*
   certified: it can miss a collision or an exit between two samples. Time ratio.

Run: ``python benchmarks/bench_roadmap.py [--vertices 1000 --neighbours 100 --workers N]``.
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import dataclass

import numpy as np
from _host import host_speed

from dvc_pin import solve_ik
from dvc_pin.camera import PinholeCamera
from dvc_pin.collision import CollisionChecker
from dvc_pin.planning import Roadmap
from dvc_pin.scene import load_scene
from dvc_pin.visibility import VisibilityChecker

STEP = 0.01  # rad, the discrete baseline's largest joint step


@dataclass(frozen=True)
class _Discrete:
    collision_free: bool = True
    visible: bool = True
    evaluations: int = 0
    distance_queries: int = 0
    reason: str = ""
    certificate: object = None  # not certified: no certificate


def _steps(q_a, q_b):
    n = max(int(np.ceil(np.max(np.abs(q_b - q_a)) / STEP)), 1)
    s = np.linspace(0.0, 1.0, n + 1)
    return q_a + s[:, None] * (q_b - q_a)


class DiscreteCollision:
    """Baseline: coal's collision test at every 0.01 rad sample (not certified)."""

    def __init__(self, checker: CollisionChecker):
        self.checker = checker
        self.samples = 0

    def is_valid(self, q):
        return self.checker.is_valid(q)

    def check(self, q_a, q_b):
        for q in _steps(q_a, q_b):
            self.samples += 1
            if not self.checker.is_valid(q):
                return _Discrete(collision_free=False, evaluations=self.samples, reason="collision")
        return _Discrete(evaluations=self.samples)


class DiscreteVisibility:
    """Baseline: the target projected at every 0.01 rad sample (not certified)."""

    def __init__(self, checker: VisibilityChecker):
        self.checker = checker
        self.samples = 0

    def is_visible(self, q, target):
        return self.checker.is_visible(q, target)

    def check(self, q_a, q_b, target):
        qs = _steps(q_a, q_b)
        self.samples += len(qs)
        p = self.checker.target_in_camera_batch(qs, target)
        inside = self.checker.camera.frustum.contains(p)
        ok = bool(np.all(inside))
        return _Discrete(visible=ok, evaluations=len(qs), reason="" if ok else "leaves the image")


def _query(roadmap, q_start, q_goal, target, visibility):
    t = time.perf_counter()
    result = roadmap.plan(q_start, q_goal, target, visibility)
    return result, time.perf_counter() - t


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--vertices", type=int, default=1000)
    parser.add_argument("--neighbours", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args()

    scene = load_scene("bin_picking")
    robot = scene.robot
    collision = CollisionChecker(robot, scene)
    visibility = VisibilityChecker(robot, PinholeCamera.paper(), frame=scene.camera_frame)
    target = np.asarray(scene.targets["pick"], float)
    q_start = np.asarray(scene.configurations["start"], float)
    pick = scene.pick_pose(target)
    q_goal = solve_ik(robot, scene.tool_frame, pick, scene.configurations["pick"], restarts=10).q
    size = f"{args.vertices} vertices x {args.neighbours} neighbours"
    print(f"bin_picking, {size}, seed {args.seed}, {os.cpu_count()} cores")
    speed = host_speed(collision, q_start)
    print(speed.describe())

    # 1. eager build
    eager = Roadmap.build(robot, scene, collision, n_vertices=args.vertices,
                          k_neighbours=args.neighbours, seed=args.seed, progress=False,
                          workers=args.workers)
    st = eager.stats
    print("\n[1] eager build, self-collision on (the default; aim <= 6 s on 2 cores)")
    print(f"  total {st.time_total_s:.2f} s: sampling {st.time_sampling_s:.2f} s "
          f"({st.samples_drawn} draws), neighbours {st.time_neighbours_s:.3f} s, "
          f"edge certification {st.time_edges_s:.2f} s on {st.workers} workers; "
          f"~{st.time_total_s / speed.factor:.1f} s at the reference speed")
    print(f"  edges: {st.edges_kept} kept of {st.edges_tried} tried, "
          f"{st.edges_per_second:.0f} edges/s, {st.checks / st.edges_tried:.1f} Eq. (1) tests "
          f"and {st.distance_queries / st.edges_tried:.1f} distance queries per edge")
    result, t_query = _query(eager, q_start, q_goal, target, visibility)
    print(f"  query on it: {t_query:.3f} s, success={result.success}, "
          f"{result.dijkstra_calls} Dijkstra calls, {result.n_trajectories} trajectories")
    no_self = CollisionChecker(robot, scene, self_collision=False)
    eager_ns = Roadmap.build(robot, scene, no_self, n_vertices=args.vertices,
                             k_neighbours=args.neighbours, seed=args.seed, progress=False,
                             workers=args.workers)
    sn = eager_ns.stats
    print(f"  the same build without self-collision ({no_self.n_channels} pairs against "
          f"{collision.n_channels}): total {sn.time_total_s:.2f} s, edge certification "
          f"{sn.time_edges_s:.2f} s, {sn.edges_kept} edges kept of {sn.edges_tried}; with "
          f"self-collision / without: {st.time_total_s / sn.time_total_s:.2f}")

    # 2. lazy build + one query
    t0 = time.perf_counter()
    lazy = Roadmap.build(robot, scene, collision, n_vertices=args.vertices,
                         k_neighbours=args.neighbours, seed=args.seed, lazy=True, progress=False)
    t_build = time.perf_counter() - t0
    result, t_query = _query(lazy, q_start, q_goal, target, visibility)
    total_certified = t_build + t_query
    tm = result.timings
    print("\n[2] lazy build + one query, certified checks (aim <= 2 s)")
    print(f"  total {total_certified:.3f} s: build {t_build:.3f} s "
          f"(sampling {lazy.stats.time_sampling_s:.3f} s), query {t_query:.3f} s "
          f"(collision {tm['collision']:.3f} s, visibility {tm['visibility']:.3f} s, "
          f"Dijkstra {tm['dijkstra']:.3f} s)")
    print(f"  success={result.success}, {result.dijkstra_calls} Dijkstra calls, "
          f"{result.edges_rejected} edges rejected, {result.n_trajectories} trajectories, "
          f"{sum(v.evaluations for v in result.checked)} Eq. (1) tests")

    # 3. the same query, discrete checks on a fresh copy of the same lazy roadmap
    t0 = time.perf_counter()
    baseline = Roadmap.build(robot, scene, DiscreteCollision(collision),
                             n_vertices=args.vertices, k_neighbours=args.neighbours,
                             seed=args.seed, lazy=True, progress=False)
    t_build_d = time.perf_counter() - t0
    assert np.array_equal(baseline.vertices, lazy.vertices)
    discrete_vis = DiscreteVisibility(visibility)
    result_d, t_query_d = _query(baseline, q_start, q_goal, target, discrete_vis)
    print(f"\n[3] the same query with discrete checks every {STEP} rad (not certified)")
    print(f"  total {t_build_d + t_query_d:.3f} s: build {t_build_d:.3f} s, query "
          f"{t_query_d:.3f} s; {baseline.collision_checker.samples} collision and "
          f"{discrete_vis.samples} visibility samples")
    print(f"  success={result_d.success}, {result_d.dijkstra_calls} Dijkstra calls, "
          f"{result_d.n_trajectories} trajectories, same path: {result_d.nodes == result.nodes}")
    print(f"  query time ratio discrete / certified: {t_query_d / t_query:.2f}")

    # 4. per-edge cost on 300 of the roadmap's candidate edges (steadier than one query)
    rng = np.random.default_rng(1)
    edges = np.array(sorted(lazy.graph.edges()))
    edges = edges[rng.choice(len(edges), size=min(300, len(edges)), replace=False)]
    V = lazy.vertices
    timings = {}
    for name, fn in (
        ("certified collision", lambda a, b: collision.check(a, b).collision_free),
        ("discrete collision", lambda a, b: DiscreteCollision(collision).check(a, b).collision_free),
        ("certified visibility", lambda a, b: visibility.check(a, b, target).visible),
        ("discrete visibility", lambda a, b: DiscreteVisibility(visibility).check(a, b, target).visible),
    ):
        t0 = time.perf_counter()
        verdicts = [fn(V[i], V[j]) for i, j in edges]
        timings[name] = (time.perf_counter() - t0, sum(verdicts))
    print(f"\n[4] per edge, {len(edges)} candidate edges of the roadmap "
          f"(mean |dq|_inf {np.mean(np.abs(V[edges[:, 0]] - V[edges[:, 1]]).max(axis=1)):.2f} rad)")
    for name, (t, ok) in timings.items():
        print(f"  {name:<21} {1e3 * t / len(edges):7.3f} ms/edge, {ok} pass")
    for kind in ("collision", "visibility"):
        ratio = timings[f"discrete {kind}"][0] / timings[f"certified {kind}"][0]
        print(f"  {kind}: discrete / certified time ratio {ratio:.2f}")


if __name__ == "__main__":
    main()
