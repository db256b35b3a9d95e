"""A query on a roadmap, searched on an overlay so the roadmap's graph is only read.

A :class:`Query` holds everything one query learns: the edges joining its start and goal
to the roadmap, the collision verdicts it computed (those edges, and lazy edges
certified or refuted on first use), the visibility verdicts, and the edges it rejected.
Its Dijkstra search walks the roadmap's graph *through* that state: a vertex's
neighbours are its roadmap neighbours followed by the query's start and goal when it is
joined to them, and a rejected edge is hidden. The roadmap's graph is not changed while
the query runs (it holds the roadmap's read lock), so any number of queries may run on
one roadmap at once, in threads, each getting what it would get alone.

What a query learns about lazy edges is handed back to the roadmap by one explicit call,
:meth:`~dvc_pin.planning.Roadmap.commit_lazy_edges` (``Roadmap.plan`` makes it);
:attr:`Query.lazy_verdicts` is what it commits.

The search is Dijkstra's algorithm with a binary heap keyed by (distance, insertion
count), neighbours in adjacency order: the order networkx's ``dijkstra_path`` uses, so
paths (ties included) are those networkx finds on the same graph.
"""

from __future__ import annotations

import heapq
import itertools
import time
from collections.abc import Iterable
from typing import TYPE_CHECKING, Any

import networkx as nx
import numpy as np

from dvc_pin.planning.arguments import QueryArguments
from dvc_pin.planning.protocols import (
    ReportsClearance,
    SegmentCollision,
    SegmentVisibility,
    VisibilityChecking,
    clearance_lower_bound,
)
from dvc_pin.planning.results import EdgeCollision, EdgeVerdict, PlanResult

if TYPE_CHECKING:
    from dvc_pin.planning.roadmap import Roadmap

__all__ = ["EdgeKey", "GraphOverlay", "Query", "edge_key"]

START, GOAL = -1, -2  # as Roadmap.START, Roadmap.GOAL
EdgeKey = tuple[int, int]
EdgeData = dict[str, Any]


def edge_key(u: int, v: int) -> EdgeKey:
    """The undirected edge ``{u, v}`` as ``(min, max)``."""
    return (u, v) if u <= v else (v, u)


class GraphOverlay:
    """A roadmap's graph as one query sees it: its start and goal joined, rejected edges hidden.

    The roadmap's ``graph`` is read, never written. The start and goal (``START``,
    ``GOAL``) and their edges live here; a vertex's neighbours are its roadmap
    neighbours in the graph's order, then the query's ends it is joined to, in the
    order they were joined (where networkx would list them had they been added to the
    graph). ``rejected`` is the query's set of hidden edges, shared, not copied.
    """

    def __init__(self, graph: nx.Graph, rejected: set[EdgeKey]):
        self.graph = graph
        self.rejected = rejected
        self._end_edges: dict[int, dict[int, EdgeData]] = {START: {}, GOAL: {}}  # end -> {vertex: data}
        self._to_ends: dict[int, list[tuple[int, EdgeData]]] = {}  # vertex -> [(end, data)]
        self.extra: dict[int, dict[int, EdgeData]] = {}  # edges of vertices the query added
        self.log: list[tuple[int, int, float]] = []  # those edges (u, v, weight) in the order added

    def join(self, end: int, vertex: int, data: EdgeData) -> None:
        """Add the edge ``end``–``vertex`` (``end`` is ``START`` or ``GOAL``)."""
        self._end_edges[end][vertex] = data
        self._to_ends.setdefault(vertex, []).append((end, data))

    def neighbours(self, u: int) -> Iterable[tuple[int, EdgeData]]:
        """``u``'s neighbours with edge data: the roadmap's, then the query's ends."""
        if u < 0:
            return self._end_edges[u].items()
        extra = self.extra.get(u)
        base: Iterable[tuple[int, EdgeData]] = self.graph.adj[u].items() if u in self.graph else ()
        if extra:
            base = itertools.chain(base, extra.items())
        ends = self._to_ends.get(u)
        return itertools.chain(base, ends) if ends else base

    def add_edges(self, u: int, vs: Iterable[int], datas: Iterable[EdgeData]) -> None:
        """Add the edges ``u``–``v``, ``v`` in ``vs`` (data ``datas``), of vertices the query added."""
        mine, extra, log = self.extra.setdefault(u, {}), self.extra, self.log
        for v, data in zip(vs, datas, strict=True):
            mine[v] = data
            extra.setdefault(v, {})[u] = data
            log.append((u, v, data["weight"]))

    def edge(self, u: int, v: int) -> EdgeData:
        """The data of the edge ``u``–``v`` (read only)."""
        if u < 0:
            return self._end_edges[u][v]
        if v < 0:
            return self._end_edges[v][u]
        extra = self.extra.get(u)
        return extra[v] if extra is not None and v in extra else self.graph.adj[u][v]

    def shortest_path(self, source: int, blocked: set[int]) -> list[int] | None:
        """The shortest path from ``source`` to ``GOAL`` (None if there is none).

        Dijkstra on the edges' ``weight``; an edge is hidden (infinite weight) when it is
        rejected or one of its ends is in ``blocked``.
        """
        rejected = self.rejected
        dist: dict[int, float] = {}
        seen: dict[int, float] = {source: 0.0}
        pred: dict[int, int] = {}
        counter = itertools.count()
        fringe: list[tuple[float, int, int]] = [(0.0, next(counter), source)]
        while fringe:
            d_v, _, v = heapq.heappop(fringe)
            if v in dist:
                continue
            dist[v] = d_v
            if v == GOAL:
                break
            if v in blocked:
                continue  # every edge of a blocked vertex is hidden
            for u, data in self.neighbours(v):
                if u in dist or u in blocked or ((v, u) if v <= u else (u, v)) in rejected:
                    continue
                d_u = d_v + data["weight"]
                seen_u = seen.get(u)
                if seen_u is None or d_u < seen_u:
                    seen[u] = d_u
                    heapq.heappush(fringe, (d_u, next(counter), u))
                    pred[u] = v
        if GOAL not in dist:
            return None
        path = [GOAL]
        while path[-1] in pred:
            path.append(pred[path[-1]])
        path.reverse()
        return path


class Query:
    """One query: a path from ``q_start`` to ``q_goal`` keeping ``target`` in view.

    Build it (the arguments are checked at once), then :meth:`run` it; see
    :meth:`~dvc_pin.planning.Roadmap.plan` for the scheme and the arguments. Running a
    query never changes the roadmap; ``Roadmap.plan`` is ``Query(...).run()`` followed
    by ``roadmap.commit_lazy_edges(query.lazy_verdicts)``.

    The collision and visibility checkers are called freely: to plan from several
    threads at once they must be safe to share between threads, as
    :class:`~dvc_pin.collision.CollisionChecker` and
    :class:`~dvc_pin.visibility.VisibilityChecker` are (their per-check state lives in a
    provider made for each check, their Pinocchio scratch data is per thread). A query
    itself belongs to the thread that runs it: share the roadmap, not the query.

    Attributes:
        roadmap: the roadmap searched (read only).
        q_start, q_goal, target: the checked inputs.
        replan, k_connect: as given (``k_connect`` resolved to a number).
        checked: every edge checked so far, in order.
        collision: this query's collision verdicts by :func:`edge_key`.
        visibility: this query's visibility verdicts by :func:`edge_key`.
        rejected: the edges hidden from the search (failed visibility or collision).
        timings: wall times [s] (``connect``, ``dijkstra`` (the searches, A* included),
            ``visibility``, ``collision``, and ``total`` once run; ``replan="lazy"`` adds
            ``prune`` and, when used, ``dynamic`` and ``shortcut``).
        options: the :class:`~dvc_pin.planning.lazy.LazyOptions` (``replan="lazy"``).
        cache_hits: visibility verdicts read from the roadmap's cache (lazy).
        n_base, extra_vertices: the roadmap's vertex count when the query began, and the
            vertices dynamic sampling added (ids from ``n_base`` on).
        result: the :class:`~dvc_pin.planning.PlanResult` once run, else None.
    """

    def __init__(
        self,
        roadmap: Roadmap,
        q_start: Any,
        q_goal: Any,
        target: Any,
        visibility_checker: VisibilityChecking,
        *,
        replan: str = "lazy",
        k_connect: int | None = None,
        max_dijkstra_calls: int | None = None,
        **options: Any,
    ):
        robot = roadmap.robot
        self.q_start = robot.check_q(q_start, within_limits=True, name="q_start")
        self.q_goal = robot.check_q(q_goal, within_limits=True, name="q_goal")
        args = QueryArguments.check(
            target, visibility_checker, replan=replan, k_connect=k_connect,
            max_dijkstra_calls=max_dijkstra_calls,
            k_default=int(roadmap.params.get("k_neighbours", 10)),
        )
        from dvc_pin.planning.lazy import LazyOptions

        self.options = LazyOptions(**options)  # raises BadParameterError naming the option
        self.roadmap = roadmap
        self.target = args.target
        self.visibility_checker = visibility_checker
        self.replan = args.replan
        self.k_connect = args.k_connect
        max_dijkstra_calls = args.max_dijkstra_calls
        self._limit = np.inf if max_dijkstra_calls is None else int(max_dijkstra_calls)
        self.checked: list[EdgeVerdict] = []
        self.collision: dict[EdgeKey, SegmentCollision] = {}
        self.visibility: dict[EdgeKey, SegmentVisibility] = {}
        self.rejected: set[EdgeKey] = set()
        self.timings: dict[str, float] = {"connect": 0.0, "dijkstra": 0.0, "visibility": 0.0,
                                          "collision": 0.0}
        self.result: PlanResult | None = None
        self._calls = 0
        self._overlay = GraphOverlay(roadmap.graph, self.rejected)
        self.cache_hits = 0  # visibility verdicts read from the roadmap's cache (lazy)
        self.n_base = len(roadmap.vertices)  # ids >= n_base: vertices this query added
        self.extra_vertices: dict[int, np.ndarray] = {}  # dynamic sampling's, by id >= n_base
        self.steered: set[tuple[int, int]] = set()  # pairs dynamic sampling steered between
        self.dynamic_pool: object = None  # dynamic sampling's arrays of seeing vertices

    @property
    def lazy_verdicts(self) -> dict[EdgeKey, SegmentCollision]:
        """The collision verdicts of roadmap edges (not joining the start or goal) this query made.

        Only unchecked (lazy) edges are collision-checked by a query, so these are the
        lazy edges it certified (``collision_free``) or refuted, by :func:`edge_key`:
        what :meth:`~dvc_pin.planning.Roadmap.commit_lazy_edges` records. Empty on an
        eager roadmap.
        """
        n = self.n_base
        return {k: r for k, r in self.collision.items() if 0 <= k[0] < n and 0 <= k[1] < n}

    # ------------------------------------------------------------------ running
    def run(self) -> PlanResult:
        """Run the query (once; later calls return the same result).

        Returns:
            The :class:`~dvc_pin.planning.PlanResult`.
        """
        if self.result is None:
            t0 = time.perf_counter()
            with self.roadmap._locks.graph.reading():
                self.result = self._run(t0)
        return self.result

    def _run(self, t0: float) -> PlanResult:
        for name, q in (("start", self.q_start), ("goal", self.q_goal)):
            why = self._end_is_bad(name, q)
            if why:
                return self._fail(t0, why)
        if self.replan == "lazy":
            from dvc_pin.planning.lazy import lazy_search

            return lazy_search(self, t0)  # joins start and goal to the seeing vertices itself
        t = time.perf_counter()
        self._connect()
        self.timings["connect"] = time.perf_counter() - t
        return self._search(t0)

    def _end_is_bad(self, name: str, q: np.ndarray) -> str:
        """Why the start or goal cannot be used ("" when it can)."""
        checker = self.roadmap.collision_checker
        valid = checker.is_valid(q)
        detail = ""
        if not valid and isinstance(checker, ReportsClearance):
            try:
                distance, pair = checker.clearance(q)
                detail = f" ({' / '.join(map(str, pair or ()))}, distance {distance:.4g} m)"
            except Exception:  # noqa: BLE001 - the detail is optional
                detail = ""
        if not valid:
            return f"the {name} configuration is in collision{detail}"
        if not self.visibility_checker.is_visible(q, self.target):
            return (
                f"the target {np.round(self.target, 4).tolist()} is not visible at the {name} "
                "configuration (behind the camera or outside the image)"
            )
        return ""

    def _q(self, n: int) -> np.ndarray:
        if n == START:
            return self.q_start
        if n == GOAL:
            return self.q_goal
        extra = self.extra_vertices.get(n)
        return self.roadmap.vertices[n] if extra is None else extra

    def _certify_collision(self, u: int, v: int, kind: str = "collision") -> bool:
        t = time.perf_counter()
        result = self.roadmap.collision_checker.check(self._q(u), self._q(v))
        self.timings["collision"] += time.perf_counter() - t
        ok = bool(result.collision_free)
        self.collision[edge_key(u, v)] = result
        self.checked.append(EdgeVerdict(u, v, kind, ok, int(result.evaluations),
                                        "" if ok else str(result.reason)))
        return ok

    def _connect(self) -> None:
        """Join start and goal to their nearest vertices (certified now if the roadmap is eager)."""
        roadmap = self.roadmap
        k = min(self.k_connect, len(roadmap.vertices))
        for end in (START, GOAL):
            for n in roadmap.nearest(self._q(end), k):
                if roadmap.lazy:
                    ok, certified = True, False
                else:
                    ok, certified = self._certify_collision(end, n, "connect"), True
                if ok:
                    data: EdgeData = {
                        "weight": float(np.linalg.norm(self._q(end) - roadmap.vertices[n])),
                        "certified": certified, "evaluations": 0, "distance_queries": 0,
                        "clearance_lower_bound": float("nan"),
                    }
                    self._overlay.join(end, n, data)

    def _certified(self, u: int, v: int) -> bool:
        """Certified collision-free: at build time, by an earlier commit, or by this query."""
        if self._overlay.edge(u, v)["certified"]:
            return True
        result = self.collision.get(edge_key(u, v))
        return result is not None and bool(result.collision_free)

    # ------------------------------------------------------------------ the search
    def _first_failure(self, path: list[int]) -> int | None:
        """Check the path's edges in order; the first vertex of the first failing edge."""
        for u, v in zip(path[:-1], path[1:], strict=True):
            k = edge_key(u, v)
            if k not in self.visibility:
                t = time.perf_counter()
                result = self.visibility_checker.check(self._q(u), self._q(v), self.target)
                self.timings["visibility"] += time.perf_counter() - t
                self.visibility[k] = result
                self.checked.append(EdgeVerdict(u, v, "visibility", bool(result.visible),
                                                int(result.evaluations),
                                                "" if result.visible else str(result.reason)))
            ok = bool(self.visibility[k].visible)
            if ok and not self._certified(u, v):
                ok = self._certify_collision(u, v)
            if not ok:
                self.rejected.add(k)
                return u
        return None

    def _search(self, t0: float) -> PlanResult:
        # replan="paper": the certified prefix is kept, so the search from its last vertex
        # may not pass through the prefix's other vertices (the path stays simple).
        blocked: set[int] = set()
        prefix: list[int] = [START]
        current = START
        while True:
            if self._calls >= self._limit:
                return self._fail(t0, f"gave up after {self._calls} Dijkstra calls (max_dijkstra_calls)")
            t = time.perf_counter()
            self._calls += 1
            path = self._overlay.shortest_path(current, blocked)
            self.timings["dijkstra"] += time.perf_counter() - t
            if path is None:
                return self._fail(t0, self._no_path_reason(current))
            failed_at = self._first_failure(path)
            if failed_at is None:
                nodes = prefix[:-1] + path if self.replan == "paper" else path
                return self._success(t0, nodes)
            if self.replan == "paper":
                cut = path.index(failed_at)
                prefix = prefix[:-1] + path[: cut + 1]
                blocked = set(prefix[:-1])
                current = failed_at
            # restart: current stays START

    def _no_path_reason(self, current: int) -> str:
        n = len(self.rejected)
        if current == START:
            return (f"no path of the roadmap is collision-free and keeps the target in view "
                    f"({n} edges rejected)")
        return (f"dead end at roadmap vertex {current}: no path from it to the goal "
                f"avoids the {n} rejected edges (replan='paper' restarts "
                "from the failing edge's first vertex; replan='restart' is complete)")

    def _fail(self, t0: float, reason: str) -> PlanResult:
        self.timings["total"] = time.perf_counter() - t0
        return PlanResult(
            success=False, waypoints=np.empty((0, self.roadmap.robot.nq)), nodes=(),
            edge_visibility=(), edge_collision=(), checked=tuple(self.checked),
            dijkstra_calls=self._calls, edges_rejected=len(self.rejected), timings=self.timings,
            reason=reason, replan=self.replan,
        )

    def _success(self, t0: float, nodes: list[int]) -> PlanResult:
        edges = list(zip(nodes[:-1], nodes[1:], strict=True))
        edge_collision = []
        for u, v in edges:
            r = self.collision.get(edge_key(u, v))
            if r is not None:
                edge_collision.append(EdgeCollision(
                    True, int(r.evaluations), int(r.distance_queries), clearance_lower_bound(r), "query", r))
            else:
                d = self._overlay.edge(u, v)
                edge_collision.append(EdgeCollision(True, d["evaluations"], d["distance_queries"],
                                                    d["clearance_lower_bound"], "build"))
        self.timings["total"] = time.perf_counter() - t0
        return PlanResult(
            success=True,
            waypoints=np.array([self._q(n) for n in nodes]).reshape(-1, self.roadmap.robot.nq),
            nodes=tuple(int(n) for n in nodes),
            edge_visibility=tuple(self.visibility[edge_key(u, v)] for u, v in edges),
            edge_collision=tuple(edge_collision),
            checked=tuple(self.checked),
            dijkstra_calls=self._calls,
            edges_rejected=len(self.rejected),
            timings=self.timings,
            reason="",
            replan=self.replan,
        )
