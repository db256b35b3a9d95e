"""A probabilistic roadmap of certified collision-free edges, queried for target visibility.

This is the planner of the paper's §IV: a PRM whose edges are certified collision-free by
dynamic collision checking, searched with Dijkstra's algorithm; each edge of the path
found is checked with dynamic visibility checking for the target, a failing edge gets an
infinite weight and Dijkstra runs again from that edge's first vertex (``replan="paper"``,
greedy: it can dead-end); ``replan="restart"`` searches again from the start, and the
default ``replan="lazy"`` runs A* on the vertices that see the target: both complete.

Vertices come from a sampler (:mod:`dvc_pin.planning.samplers`): by default uniform in
the joint box, kept where the tool frame lands in the scene's sampling volume and the
arm is collision-free (that module says why joints rather than tool poses).

Edges. Each vertex is joined to its ``k_neighbours`` nearest vertices in joint space
(a ``scipy.spatial.cKDTree`` query, O(N k log N)); the undirected candidate edges are
sorted, and each kept only if the collision checker certifies the straight segment.
Weights are ``‖v_i − v_j‖`` (the paper). Checks run on an executor in fixed-size chunks
(:mod:`dvc_pin.planning.parallel`), their results put back in edge order: the roadmap
depends on the seed only, never on the executor or the workers.
``lazy=True`` adds the candidate edges unchecked and certifies them on first use at query
time (LazyPRM), which makes a build a matter of sampling and one k-d tree query.

Queries (:mod:`dvc_pin.planning.query`) read the graph and never change it; what a
query on a lazy roadmap learns is recorded by the one call :meth:`Roadmap.commit_lazy_edges`.
"""

from __future__ import annotations

import concurrent.futures as cf
import os
import time
from collections.abc import Mapping
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Any

import networkx as nx
import numpy as np
from scipy.spatial import cKDTree

from dvc_pin.errors import RoadmapFileError
from dvc_pin.planning import storage
from dvc_pin.planning.arguments import BuildArguments, check_load_arguments, check_save_path
from dvc_pin.planning.edge_poses import EdgePoses
from dvc_pin.planning.graph import (
    candidate_pairs,
    edge_graph,
    graph_from_arrays,
    graph_to_arrays,
    settle_lazy_edges,
    unchecked_verdicts,
)
from dvc_pin.planning.parallel import SerialExecutor, certify_edges
from dvc_pin.planning.protocols import CollisionChecking, Sampler, SegmentCollision, VisibilityChecking
from dvc_pin.planning.query import EdgeKey, Query
from dvc_pin.planning.results import BuildStats, PlanResult
from dvc_pin.planning.samplers import draw_vertices, resolve_sampler, tool_frame_of
from dvc_pin.planning.search import VerdictCache
from dvc_pin.planning.sync import RoadmapLocks

if TYPE_CHECKING:
    from dvc_pin.kinematics.robot import Robot
    from dvc_pin.scene.loader import Scene

__all__ = ["Roadmap", "SerialExecutor"]


def _build_stats(
    n_vertices: int,
    counts: dict[str, int],
    pairs: np.ndarray,
    graph: nx.Graph,
    verdicts: np.ndarray,
    times: tuple[float, float, float, float],
    workers: int,
    *,
    lazy: bool,
) -> BuildStats:
    """The :class:`BuildStats` of a build; ``times`` at its start and after each phase."""
    t0, t1, t2, t3 = times
    return BuildStats(
        n_vertices=n_vertices,
        samples_drawn=counts["drawn"],
        rejected_outside_volume=counts["outside"],
        rejected_in_collision=counts["in_collision"],
        edges_tried=int(len(pairs)),
        edges_kept=int(graph.number_of_edges()),
        checks=int(verdicts[:, 1].sum()) if not lazy else 0,
        distance_queries=int(verdicts[:, 2].sum()) if not lazy else 0,
        time_sampling_s=t1 - t0,
        time_neighbours_s=t2 - t1,
        time_edges_s=t3 - t2,
        time_total_s=time.perf_counter() - t0,
        workers=workers,
        lazy=lazy,
    )


class Roadmap:
    """A PRM on networkx: ``graph`` nodes are vertex ids ``0..N-1`` (rows of ``vertices``).

    Each edge has ``weight`` (‖v_i − v_j‖), ``certified`` (False only for a lazy edge not
    yet checked), ``evaluations``, ``distance_queries`` and ``clearance_lower_bound`` of its
    collision certificate. Build with :meth:`build` or :meth:`load`; query with :meth:`plan`.

    Queries only read the graph (see :class:`~dvc_pin.planning.Query`); the one call that
    changes it on their behalf is :meth:`commit_lazy_edges`. Several threads may plan on
    one roadmap at once: queries share a read lock on the graph, a commit takes it
    exclusively, and the collision checker is called by one query at a time.
    """

    START = -1
    GOAL = -2

    def __init__(
        self,
        robot: Robot,
        scene: Scene | None,
        collision_checker: CollisionChecking,
        vertices: np.ndarray,
        graph: nx.Graph,
        stats: BuildStats,
        params: dict[str, Any],
        checksum: str | None = None,
    ):
        if checksum is None:
            checksum = storage.checksum(
                storage.robot_fingerprint(robot), storage.scene_fingerprint(scene), params
            )
        self.robot = robot
        self.scene = scene
        self.collision_checker = collision_checker
        self.vertices = vertices
        self.graph = graph
        self.stats = stats
        self.params = params
        self.checksum = checksum
        self._tree = cKDTree(vertices) if len(vertices) else None
        self._locks = RoadmapLocks()
        self.visibility_cache = VerdictCache()  # visibility verdicts per target and camera
        self.edge_poses = EdgePoses()  # camera poses at the edges' inner points, on first use

    def __repr__(self) -> str:
        scene = self.scene.name if self.scene is not None else "?"
        return (
            f"Roadmap({self.robot.name!r} in {scene!r}: "
            f"{self.graph.number_of_nodes()} vertices, {self.graph.number_of_edges()} edges"
            f"{', lazy' if self.params.get('lazy') else ''})"
        )

    @property
    def lazy(self) -> bool:
        """True if the edges were added unchecked (certified on first use)."""
        return bool(self.params.get("lazy"))

    def nearest(self, q: np.ndarray, k: int) -> list[int]:
        """The ids of the ``k`` vertices nearest to ``q`` in joint space, nearest first."""
        if self._tree is None:
            return []
        _, idx = self._tree.query(q, k=k)
        return [int(n) for n in np.atleast_1d(idx)]

    # ---------------------------------------------------------------- build
    @classmethod
    def build(
        cls,
        robot: Robot,
        scene: Scene | None,
        collision_checker: CollisionChecking,
        *,
        n_vertices: int = 1000,
        k_neighbours: int = 100,
        seed: int = 0,
        sampler: str | Sampler = "joints",
        lazy: bool = False,
        executor: cf.Executor | None = None,
        progress: bool = True,
        max_samples: int | None = None,
        workers: int | None = None,
    ) -> Roadmap:
        """Sample vertices, connect k nearest neighbours, certify edges.

        Args:
            robot: the robot (the scene's, with its tool frame).
            scene: a :class:`~dvc_pin.scene.Scene` (``sampling_volume``, ``tool_frame``,
                ``checksum``).
            collision_checker: a :class:`~dvc_pin.collision.CollisionChecker`, or any
                :class:`~dvc_pin.planning.protocols.CollisionChecking`; picklable for a
                process pool.
            n_vertices: vertices to keep.
            k_neighbours: nearest neighbours each vertex is joined to (at most).
            seed: seed of ``numpy.random.default_rng``; the roadmap depends on it only.
            sampler: ``"joints"`` (default), ``"poses"`` (see
                :mod:`~dvc_pin.planning.samplers`), or a callable
                ``(robot, scene, rng, n) -> (candidates (m, nq), drawn)``
                (a :class:`~dvc_pin.planning.protocols.Sampler`).
            lazy: add edges unchecked, certified on first use by :meth:`plan`.
            executor: where edge checks run (:mod:`~dvc_pin.planning.parallel`); default
                a process pool of ``workers`` processes. Any ``concurrent.futures.Executor``
                works (e.g. a dask client's ``get_executor()``): the checker is pickled
                once, shipped with each chunk as bytes and unpickled once per worker
                process (and thread). :class:`SerialExecutor` checks in this process.
            progress: show a tqdm progress bar while checking edges.
            max_samples: give up after drawing this many candidates (default
                ``max(1000 * n_vertices, 10**6)``).
            workers: processes of the default pool (default ``os.cpu_count()``; 1 checks
                in this process). Ignored when ``executor`` is given.

        Returns:
            The roadmap.

        Raises:
            BadParameterError: bad counts, flags, executor or sampler (see
                :mod:`~dvc_pin.planning.arguments`), or a volume the sampler cannot fill.
        """
        t0 = time.perf_counter()
        args = BuildArguments.check(
            robot, scene, collision_checker, n_vertices=n_vertices, k_neighbours=k_neighbours, seed=seed,
            lazy=lazy, executor=executor, progress=progress, max_samples=max_samples,
            workers=workers,
        )
        n_vertices, k_neighbours, seed, lazy = args.n_vertices, args.k_neighbours, args.seed, args.lazy
        workers, max_samples, progress = args.workers, args.max_samples, args.progress
        sampler_name, sample = resolve_sampler(sampler)
        rng = np.random.default_rng(seed)

        # 1. vertices
        V, counts = draw_vertices(robot, scene, collision_checker, sample, rng, n_vertices,
                                  max_samples=max_samples, name=sampler_name)
        t1 = time.perf_counter()
        # 2. neighbours: unique undirected pairs, sorted
        pairs = candidate_pairs(V, k_neighbours)
        t2 = time.perf_counter()
        # 3. edges
        weights = np.linalg.norm(V[pairs[:, 0]] - V[pairs[:, 1]], axis=1)
        if lazy:
            verdicts, n_workers = unchecked_verdicts(len(pairs)), 0
        else:
            verdicts, n_workers = certify_edges(
                collision_checker, V, pairs, executor, progress=progress, workers=workers
            )
        t3 = time.perf_counter()
        graph = edge_graph(n_vertices, pairs, weights, verdicts, certified=not lazy)
        stats = _build_stats(n_vertices, counts, pairs, graph, verdicts, (t0, t1, t2, t3),
                             n_workers, lazy=bool(lazy))
        params = {
            "n_vertices": n_vertices,
            "k_neighbours": k_neighbours,
            "seed": int(seed),
            "sampler": sampler_name,
            "lazy": bool(lazy),
            "tool_frame": tool_frame_of(scene),
            "checker": storage.checker_settings(collision_checker),
        }
        return cls(robot, scene, collision_checker, V, graph, stats, params)

    # -------------------------------------------------------------- save/load
    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the roadmap to ``path`` (a ``.npz`` file), atomically.

        Returns:
            The path written.

        Raises:
            RoadmapFileError: ``path`` is a folder, lies below a file, or cannot be written.
        """
        path = check_save_path(path)
        with self._locks.graph.reading():
            arrays = graph_to_arrays(self.vertices, self.graph)
        meta = {"format": storage.FORMAT, "checksum": self.checksum,
                **storage.model_meta(self.robot, self.scene, self.collision_checker),
                "params": self.params, "stats": asdict(self.stats)}
        return storage.write_roadmap_file(path, arrays, meta)

    @classmethod
    def load(
        cls,
        path: str | os.PathLike[str],
        robot: Robot,
        scene: Scene | None,
        collision_checker: CollisionChecking | None = None,
        *,
        verify: bool | int | float | str | None = None,
        verify_seed: int = 0,
    ) -> Roadmap:
        """Read a roadmap written by :meth:`save`, for this robot and scene only.

        The file's fingerprints of the model its edges were certified on (robot, scene,
        collision checker: :mod:`~dvc_pin.planning.storage`) must be those of ``robot``,
        ``scene`` and the checker: content, not file names, so an in-code edit, a moved
        base, an added obstacle or a changed mesh file is refused, naming what differs.

        The file's sha256 detects corruption (truncation, flipped bits), not tampering:
        whoever can write the file can write a matching hash. ``verify`` re-certifies
        stored edges with the collision checker, which a tampered file cannot pass.

        Args:
            path: the file.
            robot: the robot it must have been built for.
            scene: the scene it must have been built for.
            collision_checker: the checker for start/goal connections and lazy edges;
                default ``CollisionChecker(robot, scene)`` with the settings it was built
                with. Its settings (and fingerprint) must match those stored.
            verify: None or False (default): no edge is re-checked; True or ``"all"``:
                every certified edge is certified again; an int ``n``: a sample of ``n``
                of them; a float in (0, 1]: that fraction (rounded up).
            verify_seed: seed of the sample ``verify`` draws.

        Raises:
            RoadmapFileError: missing, truncated or corrupt file, a file of the older format
                2 (rebuild it); built for another robot, scene, or collision checker; or a
                re-certified edge that is not collision-free.
            BadParameterError: a ``verify`` of another kind.
        """
        path = check_load_arguments(path, robot, scene, collision_checker)
        arrays, meta = storage.read_roadmap_file(path)
        storage.check_built_for(meta, path, robot, scene)
        params = meta["params"]
        collision_checker = storage.checker_for_file(path, meta, robot, scene, collision_checker)
        expected = storage.checksum(
            storage.robot_fingerprint(robot), storage.scene_fingerprint(scene), params
        )
        if expected != meta["checksum"]:
            raise RoadmapFileError(f"roadmap file {str(path)!r} has an inconsistent checksum")
        storage.verify_edges(path, arrays, collision_checker, verify, verify_seed)
        graph = graph_from_arrays(arrays)
        stats = BuildStats(**meta["stats"])
        return cls(robot, scene, collision_checker, arrays["vertices"], graph, stats, params,
                   meta["checksum"])

    # ------------------------------------------------------------------ query
    def plan(
        self,
        q_start: Any,
        q_goal: Any,
        target: Any,
        visibility_checker: VisibilityChecking,
        *,
        replan: str = "lazy",
        k_connect: int | None = None,
        max_dijkstra_calls: int | None = None,
        **options: Any,
    ) -> PlanResult:
        """A path from ``q_start`` to ``q_goal`` that is collision-free and keeps ``target`` in view.

        Start and goal are joined to their ``k_connect`` nearest vertices by edges
        certified collision-free (at once for an eager roadmap, on first use for a lazy
        one). Then Dijkstra on the weights; each edge of the path, in order, is checked
        with ``visibility_checker.check(q_u, q_v, target)`` (and, if not yet certified,
        with the collision checker). A failing edge is hidden (infinite weight) and:

        - ``replan="paper"``: Dijkstra runs again from the failing edge's first vertex,
          appended to the certified part (the paper's §IV); it may not revisit that
          part, so it is greedy and can dead-end (:class:`~dvc_pin.planning.Query`).
        - ``replan="restart"``: Dijkstra again from the start (complete over the roadmap).
        - ``replan="lazy"`` (default): A* on the vertices that see the target, lazy edge
          checks, dynamic sampling, budgets (:mod:`~dvc_pin.planning.lazy`); complete.

        Args:
            q_start: the start configuration, within the joint limits.
            q_goal: the goal configuration, within the joint limits.
            target: the 3D point to keep in view, world frame [m].
            visibility_checker: a :class:`~dvc_pin.visibility.VisibilityChecker` (or any
                :class:`~dvc_pin.planning.protocols.VisibilityChecking`).
            replan: ``"lazy"``, ``"paper"`` or ``"restart"``.
            k_connect: neighbours start and goal are joined to (default ``k_neighbours``).
            max_dijkstra_calls: give up after this many searches (default: no limit).
            **options: ``replan="lazy"``'s :class:`~dvc_pin.planning.lazy.LazyOptions`
                (``max_time``, ``max_expansions``, ``dynamic``, ``shortcut``, ...).

        The query runs as a :class:`~dvc_pin.planning.Query`, which only reads the
        roadmap; then :meth:`commit_lazy_edges` and dynamic sampling's commit record what
        it learnt (the added vertices on the path returned, with their edges).
        ``Query(self, ...).run()`` plans without that step.

        Returns:
            A :class:`PlanResult`; when no path exists, or the start or goal is in
            collision or does not see the target, ``success`` is False with a ``reason``.

        Raises:
            ConfigurationError: a start or goal of the wrong shape, not finite, or outside
                the joint limits.
            BadTargetError: a target that is not a finite 3-vector.
            BadParameterError: an unknown ``replan`` or a bad count.
        """
        from dvc_pin.planning.dynamic import commit_vertices

        query = Query(self, q_start, q_goal, target, visibility_checker, replan=replan,
                      k_connect=k_connect, max_dijkstra_calls=max_dijkstra_calls, **options)
        result = query.run()
        self.commit_lazy_edges(query.lazy_verdicts)
        commit_vertices(self, query, keep=result.nodes if result.success else ())
        return result

    def commit_lazy_edges(self, verdicts: Mapping[EdgeKey, SegmentCollision]) -> None:
        """Record collision verdicts a query found for lazy edges (LazyPRM's bookkeeping).

        The one call through which a query changes the roadmap (:meth:`plan` makes it
        with :attr:`Query.lazy_verdicts <dvc_pin.planning.Query.lazy_verdicts>` once the
        query has run). For each edge ``(u, v)`` of the graph that is still unchecked
        (``certified`` False):

        - a ``collision_free`` verdict marks it ``certified`` and stores the verdict's
          ``evaluations``, ``distance_queries`` and certificate ``clearance_lower_bound``, so
          later queries use it without checking it again;
        - any other verdict removes the edge from the graph.

        Nothing else changes: an edge already certified keeps its certificate, an edge
        not in the graph is not added, vertices and weights stay. So a commit never
        changes a verdict, it only settles edges that had none. The verdicts must be
        this roadmap's collision checker's on the edges' segments (as a query's are).
        The graph's write lock is held meanwhile: running queries finish first.

        Args:
            verdicts: ``(u, v) -> verdict`` with roadmap vertex ids (no start or goal).
        """
        if verdicts:
            with self._locks.graph.writing():
                settle_lazy_edges(self.graph, verdicts)
