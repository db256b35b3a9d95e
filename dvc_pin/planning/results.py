"""What planning returns: build statistics, per-edge verdicts and the query's result.

Frozen dataclasses, filled by :class:`~dvc_pin.planning.Roadmap` (``stats``) and by a
:class:`~dvc_pin.planning.Query` (:class:`PlanResult`, with an :class:`EdgeVerdict` per
edge checked and an :class:`EdgeCollision` per path edge).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["BuildStats", "EdgeCollision", "EdgeVerdict", "PlanResult"]


@dataclass(frozen=True)
class BuildStats:
    """What a roadmap build did and how long it took.

    Attributes:
        n_vertices: vertices kept.
        samples_drawn: candidate configurations drawn by the sampler.
        rejected_outside_volume: candidates whose tool missed the sampling volume
            (or, for the pose sampler, whose IK failed).
        rejected_in_collision: candidates in collision.
        edges_tried: candidate edges (unique undirected pairs of k-nearest neighbours).
        edges_kept: edges in the roadmap (certified, or unchecked when lazy).
        checks: Eq. (1) evaluations spent certifying edges.
        distance_queries: distance queries spent certifying edges.
        time_sampling_s, time_neighbours_s, time_edges_s, time_total_s: wall times [s].
        workers: processes (or threads) that checked edges.
        lazy: edges left unchecked for query time.
    """

    n_vertices: int
    samples_drawn: int
    rejected_outside_volume: int
    rejected_in_collision: int
    edges_tried: int
    edges_kept: int
    checks: int
    distance_queries: int
    time_sampling_s: float
    time_neighbours_s: float
    time_edges_s: float
    time_total_s: float
    workers: int
    lazy: bool

    @property
    def edges_per_second(self) -> float:
        """Edges certified per second of edge-certification wall time."""
        if self.lazy or self.time_edges_s <= 0:
            return float("nan")
        return self.edges_tried / self.time_edges_s

    def summary(self) -> str:
        """A few human-readable lines."""
        lines = [
            f"vertices {self.n_vertices} (drawn {self.samples_drawn}: "
            f"{self.rejected_outside_volume} outside the volume, "
            f"{self.rejected_in_collision} in collision)",
            f"edges kept {self.edges_kept} of {self.edges_tried} tried"
            + (" (lazy: unchecked)" if self.lazy else f", {self.checks} Eq. (1) checks, "
               f"{self.distance_queries} distance queries"),
            f"time {self.time_total_s:.2f} s: sampling {self.time_sampling_s:.2f} s, "
            f"neighbours {self.time_neighbours_s:.2f} s, edges {self.time_edges_s:.2f} s "
            f"on {self.workers} worker(s)"
            + ("" if self.lazy else f", {self.edges_per_second:.0f} edges/s"),
        ]
        return "\n".join(lines)


@dataclass(frozen=True)
class EdgeCollision:
    """The collision verdict of one path edge.

    Attributes:
        collision_free: certified collision-free.
        evaluations: Eq. (1) tests of its certificate.
        distance_queries: distance queries of its certificate.
        clearance_lower_bound: certified lower bound on the clearance along the edge [m]
            (nan if unknown).
        when: ``"query"`` when this query checked it (an edge joining the start or goal,
            or a lazy edge certified on first use), ``"build"`` when it was certified
            before the query (while building, or by an earlier query's
            :meth:`~dvc_pin.planning.Roadmap.commit_lazy_edges` on a lazy roadmap).
        result: the checker's full result when it was checked during this query, else None.
    """

    collision_free: bool
    evaluations: int
    distance_queries: int
    clearance_lower_bound: float
    when: str
    result: Any = None


@dataclass(frozen=True)
class EdgeVerdict:
    """One edge checked during a query, in the order checked.

    Attributes:
        u, v: roadmap vertex ids (``Roadmap.START``/``Roadmap.GOAL`` for the query's ends),
            in the direction travelled.
        kind: ``"visibility"``, ``"collision"`` (a lazy edge certified on use),
            ``"connect"`` (an edge joining the start or goal, certified collision-free
            when they are connected to an eager roadmap), or ``"shortcut-visibility"`` /
            ``"shortcut-collision"`` (a straight segment tried by shortcutting).
        passed: certified.
        evaluations: Eq. (1) tests spent.
        reason: the checker's reason when it failed, else ``""``.
    """

    u: int
    v: int
    kind: str
    passed: bool
    evaluations: int
    reason: str = ""


@dataclass(frozen=True, repr=False)
class PlanResult:
    """What :meth:`Roadmap.plan` found. Never None: on failure ``reason`` says why.

    Attributes:
        success: a path was found whose every edge is certified collision-free and
            keeps the target in view.
        waypoints: ``(M, nq)`` configurations from start to goal (empty on failure).
        nodes: vertex ids of the waypoints (``Roadmap.START``, roadmap ids, ``Roadmap.GOAL``).
        edge_visibility: the visibility checker's result of each path edge.
        edge_collision: the :class:`EdgeCollision` of each path edge.
        checked: every edge checked during the query, with its verdict.
        dijkstra_calls: graph searches run: Dijkstra for ``replan="paper"`` and
            ``"restart"`` (the paper's bin-picking run: 16), A* for ``"lazy"``.
        edges_rejected: edges hidden because they failed visibility or collision.
        timings: wall times [s]: ``connect``, ``dijkstra``, ``visibility``, ``collision``,
            ``total``.
        reason: why it failed (``""`` on success).
        replan: the replanning scheme used.
        expansions: vertices expanded by A* (``"lazy"`` only, else 0).
        seeing_vertices: roadmap vertices that see the target (``"lazy"`` only, else -1).
        dynamic_vertices: vertices added by dynamic sampling during the query.
        length_before_shortcut: the path's length before shortcutting [rad] (nan when
            not shortcut).
    """

    success: bool
    waypoints: np.ndarray
    nodes: tuple[int, ...]
    edge_visibility: tuple[Any, ...]
    edge_collision: tuple[EdgeCollision, ...]
    checked: tuple[EdgeVerdict, ...]
    dijkstra_calls: int
    edges_rejected: int
    timings: dict[str, float] = field(default_factory=dict)
    reason: str = ""
    replan: str = "paper"
    expansions: int = 0
    seeing_vertices: int = -1
    dynamic_vertices: int = 0
    length_before_shortcut: float = float("nan")

    @property
    def path_length(self) -> float:
        """The path's joint-space length ``Σ ‖q_{i+1} − q_i‖`` (0 on failure)."""
        if len(self.waypoints) < 2:
            return 0.0
        return float(np.linalg.norm(np.diff(self.waypoints, axis=0), axis=1).sum())

    def __repr__(self) -> str:
        what = (f"{len(self.waypoints)} waypoints, length {self.path_length:.3f}" if self.success
                else f"reason={self.reason!r}")
        return (f"PlanResult(success={self.success}, {what}, replan={self.replan!r}, "
                f"searches={self.dijkstra_calls}, rejected={self.edges_rejected}, "
                f"{self.timings.get('total', float('nan')) * 1e3:.1f} ms)")

    def summary(self) -> str:
        """A few human-readable lines; the full record stays in the attributes."""
        head = "success" if self.success else f"failed: {self.reason}"
        lines = [f"{head} (replan={self.replan!r})"]
        if self.success:
            length = f"path length {self.path_length:.4f} rad"
            if np.isfinite(self.length_before_shortcut):
                length += f" (before shortcutting {self.length_before_shortcut:.4f})"
            segments = f"{self.n_trajectories} segment{'s' if self.n_trajectories != 1 else ''}"
            lines.append(f"{len(self.waypoints)} waypoints, {segments}, {length}")
        search = "A*" if self.replan == "lazy" else "Dijkstra"
        calls = f"{self.dijkstra_calls} {search} call{'s' if self.dijkstra_calls != 1 else ''}"
        line = (f"{calls}, {len(self.checked)} edges checked, "
                f"{self.edges_rejected} rejected")
        if self.expansions:
            line += f", {self.expansions} expansions"
        if self.seeing_vertices >= 0:
            line += f", {self.seeing_vertices} roadmap vertices see the target"
        if self.dynamic_vertices:
            line += f", {self.dynamic_vertices} added by dynamic sampling"
        lines.append(line)
        lines.append("time " + ", ".join(f"{k} {v * 1e3:.1f} ms" for k, v in self.timings.items()))
        return "\n".join(lines)

    @property
    def n_trajectories(self) -> int:
        """Straight joint-space segments in the path (the paper's Fig. 9: 3)."""
        return max(len(self.waypoints) - 1, 0)

    def __bool__(self) -> bool:
        return self.success
