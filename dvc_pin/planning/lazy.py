"""``replan="lazy"`` (the default): A* on the seeing subgraph, edges checked lazily, within budgets.

One query, as :func:`lazy_search` runs it:

1. *Prune.* The roadmap vertices that see the target (:func:`~dvc_pin.planning.search.seeing_mask`,
   cached per target and camera) are the only ones the search may enter: an edge can be
   certified visible only if both its ends see the target (the necessary condition of
   :mod:`dvc_pin.planning.search`).
2. *Search.* A shortest path of the seeing subgraph that avoids the rejected edges:
   compiled Dijkstra on the subgraph's arrays (:class:`~dvc_pin.planning.search.SubgraphArrays`,
   A* with ``h = 0``, the reason it is written so in :mod:`~dvc_pin.planning.search`),
   rebuilt only when dynamic sampling adds vertices; the results still count "A* calls".
3. *Check lazily.* Its edges are checked in order, visibility first (a verdict cached for
   this target and camera is reused) then collision if not yet certified. The first
   failing edge is rejected and the search runs again (LazyPRM's scheme): each search
   costs only the seeing subgraph, in compiled code, never a Dijkstra over the whole
   roadmap.
4. *Grow.* When the seeing subgraph holds no path, dynamic sampling
   (:mod:`~dvc_pin.planning.dynamic`) adds vertices that see the target: chains steered in
   the seeing set (:mod:`~dvc_pin.planning.steer`) from the start to the goal and between
   the closest pairs of what each reaches, then vertices drawn between them; the search
   goes on.
5. *Shortcut* (option): :mod:`~dvc_pin.planning.shortcut` straightens the path.

The seeing subgraph's roadmap edges whose inner points lose the target are left out of
it before the first search (:class:`~dvc_pin.planning.edge_poses.EdgePoses`: the camera
poses at :data:`~dvc_pin.planning.edge_poses.EDGE_SAMPLES` inner points of each edge are
kept, so the test is a product per target, no FK): edges the visibility checker would
refuse. Before the checkers run on a path's edges, those failing the same test on
:data:`~dvc_pin.planning.search.INTERIOR_SAMPLES` inner points
(:func:`~dvc_pin.planning.search.interior_sees`, one batched FK) are rejected at once.
After :data:`BULK_AFTER` searches, the edges of the start, the goal and the added
vertices get the first test too, and again after each round of dynamic sampling.

Completeness over the roadmap: an edge is rejected only when a checker refused it (or
would: the sampled test above), so
the search fails (without dynamic sampling) only if no path of the seeing subgraph has
every edge certified. It solves every query ``"restart"`` solves: the start and goal are
joined to their ``k_connect`` nearest *seeing* vertices, and every seeing vertex among
restart's ``k_connect`` nearest vertices is among those; the roadmap edges are the same;
so every path restart can return (all its vertices see the target) is a path of the
graph searched here, with the same verdicts on its edges. The budgets ``max_time`` [s]
and ``max_expansions`` (vertices settled over all searches) end a query that cannot
succeed, with a ``reason`` naming the budget.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from dvc_pin.errors import BadParameterError
from dvc_pin.planning.results import EdgeVerdict, PlanResult
from dvc_pin.planning.search import GOAL, SubgraphArrays, interior_sees, seeing_mask

if TYPE_CHECKING:
    from dvc_pin.planning.query import Query

__all__ = ["LazyOptions", "check_edge", "check_visibility", "lazy_search"]

START = -1
BULK_AFTER = 8  # searches after which every edge of the subgraph gets the inner-point test
SWEEP_SAMPLES = 4  # inner points per edge of that test (a path's edges get INTERIOR_SAMPLES)


@dataclass(frozen=True)
class LazyOptions:
    """Options of ``replan="lazy"`` (ignored by ``"paper"`` and ``"restart"``).

    Attributes:
        max_time: wall-time budget of the query [s] (None: none). 10 s by default: on the
            bin-picking cell the hardest queries solved take about 2 s (ends in another
            IK branch, joined by dynamic sampling) and more on a loaded machine; 2 s
            loses some of them (``benchmarks/bench_planning.py`` gives the figures).
        max_expansions: vertices settled over all the query's searches (None: none).
        dynamic: add seeing vertices when the seeing subgraph holds no path.
        dynamic_samples: vertices added per round of dynamic sampling.
        dynamic_rounds: rounds of dynamic sampling at most.
        dynamic_spread: standard deviation of the joint perturbation of round 2 [rad];
            round ``r`` uses ``2^(r − 2)`` times it (:func:`~dvc_pin.planning.dynamic.spread`).
        dynamic_uniform: vertices drawn uniformly over the seeing, collision-free set in
            round 1 of dynamic sampling, doubled each round after
            (:func:`~dvc_pin.planning.dynamic.uniform_count`; 0: none), for detours far
            from the straight line between start and goal.
        steer: begin each round of dynamic sampling with steered chains between what the
            start and the goal reach (:func:`~dvc_pin.planning.dynamic.steer_between`).
        shortcut: straighten the path found (:mod:`~dvc_pin.planning.shortcut`).
        batch_collision: certify the collision of a candidate path's unchecked edges
            (those before its first edge refused visibility) in one ``check_many`` call
            when the checker has one (:mod:`~dvc_pin.planning.batched`: the same verdicts).
        seed: seed of the query's random draws (dynamic sampling).
    """

    max_time: float | None = 10.0
    max_expansions: int | None = 200_000
    dynamic: bool = True
    dynamic_samples: int = 24
    dynamic_rounds: int = 6
    dynamic_spread: float = 0.2
    dynamic_uniform: int = 100
    steer: bool = True
    shortcut: bool = False
    batch_collision: bool = True
    seed: int = 0

    def __post_init__(self) -> None:
        if self.max_time is not None and not (np.isfinite(self.max_time) and self.max_time > 0):
            raise BadParameterError(f"max_time must be None or a positive time [s], got {self.max_time!r}")
        if self.max_expansions is not None and not int(self.max_expansions) >= 1:
            raise BadParameterError(f"max_expansions must be None or >= 1, got {self.max_expansions!r}")
        for name in ("dynamic_samples", "dynamic_rounds", "dynamic_uniform"):
            if int(getattr(self, name)) < 0:
                raise BadParameterError(f"{name} must be >= 0, got {getattr(self, name)!r}")
        if not (np.isfinite(self.dynamic_spread) and self.dynamic_spread > 0):
            raise BadParameterError(
                f"dynamic_spread must be a positive angle [rad], got {self.dynamic_spread!r}")


def check_edge(query: Query, u: int, v: int, key: tuple[object, ...]) -> bool:
    """Visibility (cached per target and camera), then collision if not yet certified.

    The verdicts go to the query's ``visibility`` and ``collision``; a failing edge is
    added to ``rejected``.
    """
    from dvc_pin.planning.query import edge_key

    ok = check_visibility(query, u, v, key)
    if ok and not query._certified(u, v):
        ok = query._certify_collision(u, v)
    if not ok:
        query.rejected.add(edge_key(u, v))
    return ok


def check_visibility(query: Query, u: int, v: int, key: tuple[object, ...]) -> bool:
    """The visibility part of :func:`check_edge` (verdict recorded, nothing rejected)."""
    from dvc_pin.planning.query import edge_key

    k = edge_key(u, v)
    cache = query.roadmap.visibility_cache
    base = k[0] >= 0 and k[1] < query.n_base
    if k not in query.visibility:
        result = cache.get(key, k) if base else None
        if result is None:
            t = time.perf_counter()
            result = query.visibility_checker.check(query._q(u), query._q(v), query.target)
            query.timings["visibility"] += time.perf_counter() - t
            query.checked.append(EdgeVerdict(u, v, "visibility", bool(result.visible),
                                             int(result.evaluations),
                                             "" if result.visible else str(result.reason)))
            if base:
                cache.put(key, k, result)
        else:
            query.cache_hits += 1
        query.visibility[k] = result
    return bool(query.visibility[k].visible)


def lazy_search(query: Query, t0: float) -> PlanResult:
    """Run ``replan="lazy"`` on a query whose start and goal are already joined."""
    from dvc_pin.planning.batched import certify_collisions
    from dvc_pin.planning.dynamic import grow
    from dvc_pin.planning.shortcut import shortcut

    opts = query.options
    roadmap, target = query.roadmap, query.target
    cache = roadmap.visibility_cache
    key = cache.key(query.visibility_checker, target)
    n = query.n_base
    V = roadmap.vertices[:n]
    t = time.perf_counter()
    mask = cache.mask(key, lambda start: roadmap.edge_poses.vertex_sees(query.visibility_checker, V,
                                                                          target)[start:], n)
    query.timings["prune"] = time.perf_counter() - t
    for name, q in (("start", query.q_start), ("goal", query.q_goal)):
        if not seeing_mask(query.visibility_checker, q[None], target)[0]:
            return query._fail(t0, f"the target is within the checker's tolerance of the image border "
                                   f"at the {name} configuration: no edge from it can be certified")
    t = time.perf_counter()
    _connect(query, np.flatnonzero(mask))
    query.timings["connect"] = time.perf_counter() - t
    extra = query.extra_vertices
    deadline = t0 + (np.inf if opts.max_time is None else float(opts.max_time))
    max_expansions = np.inf if opts.max_expansions is None else int(opts.max_expansions)
    expansions = rounds = 0
    rng = np.random.default_rng(opts.seed)

    arrays: SubgraphArrays | None = None
    seeing_edges = _seeing_edges(query, mask)
    arrays_extra = 0
    logged: list[np.ndarray] = []  # the overlay's logged edges as (u, v, w) arrays, in order
    swept = False
    passed = np.empty(0, dtype=np.int64)

    def finish(result: PlanResult, before: float = float("nan")) -> PlanResult:
        return dataclasses.replace(result, expansions=expansions, seeing_vertices=int(mask.sum()),
                                   dynamic_vertices=len(extra), length_before_shortcut=before)

    while True:
        if time.perf_counter() >= deadline:
            return finish(query._fail(t0, f"gave up: the time budget max_time={opts.max_time} s ran out "
                                          f"after {query._calls} A* calls"))
        t = time.perf_counter()
        query._calls += 1
        if arrays is None or len(extra) != arrays_extra:  # dynamic sampling changed the graph
            arrays_extra = len(extra)
            arrays = _subgraph(query, mask, seeing_edges, logged)
            swept = False
        if not swept and query._calls > BULK_AFTER:  # many rejections: test every edge at once
            passed = _sweep(query, arrays, passed)
            swept = True
        path, spent = arrays.shortest_path(START, GOAL, query.rejected)
        if spent > max_expansions - expansions:  # a search stopping at its budget finds nothing
            path, spent = None, int(max_expansions - expansions)
        expansions += spent
        query.timings["dijkstra"] += time.perf_counter() - t
        if path is None:
            if expansions >= max_expansions:
                return finish(query._fail(t0, f"gave up: the expansion budget max_expansions="
                                              f"{opts.max_expansions} ran out after {query._calls} A* calls"))
            grows = opts.dynamic_samples > 0 or opts.dynamic_uniform > 0
            if opts.dynamic and rounds < opts.dynamic_rounds and grows:
                t = time.perf_counter()
                reach = None
                if opts.steer:
                    reach = (arrays.reachable(START, query.rejected), arrays.reachable(GOAL, query.rejected))
                grow(query, rng, rounds, deadline, reach)
                query.timings["dynamic"] = query.timings.get("dynamic", 0.0) + time.perf_counter() - t
                rounds += 1
                continue
            sides = [len(arrays.reachable(end, query.rejected)) - 1 for end in (START, GOAL)]
            return finish(query._fail(t0, (
                f"no path of the seeing subgraph is collision-free and keeps the target in view "
                f"({int(mask.sum())} of {n} roadmap vertices see it, {len(query.rejected)} edges "
                f"rejected, {len(extra)} vertices added by dynamic sampling in {rounds} rounds; "
                f"over the edges not rejected the start reaches {sides[0]} vertices, the goal "
                f"{sides[1]}, none shared)")))
        if _refuse_unseen(query, list(zip(path[:-1], path[1:], strict=True))):
            continue  # edges whose inner points lose the target: rejected, search again
        if opts.batch_collision:  # the visible prefix's unchecked edges in one call
            prefix = []
            for u, v in zip(path[:-1], path[1:], strict=True):
                if time.perf_counter() >= deadline or not check_visibility(query, u, v, key):
                    break
                prefix.append((u, v))
            certify_collisions(query, prefix)
        for u, v in zip(path[:-1], path[1:], strict=True):
            if time.perf_counter() >= deadline or not check_edge(query, u, v, key):
                break  # a rejected edge: search again; the deadline: reported at the top
        else:
            before = float("nan")
            if opts.shortcut:
                t = time.perf_counter()
                before = _length(query, path)
                path = shortcut(query, path, deadline)
                query.timings["shortcut"] = time.perf_counter() - t
            return finish(query._success(t0, path), before)


def _refuse_unseen(query: Query, candidates: list[tuple[int, int]]) -> int:
    """Reject the unchecked edges failing :func:`~dvc_pin.planning.search.interior_sees`; how many."""
    from dvc_pin.planning.query import edge_key

    t = time.perf_counter()
    edges = [(u, v) for u, v in candidates
             if edge_key(u, v) not in query.visibility and edge_key(u, v) not in query.rejected]
    if not edges:
        return 0
    q_a = np.array([query._q(u) for u, _ in edges])
    q_b = np.array([query._q(v) for _, v in edges])
    sees = interior_sees(query.visibility_checker, q_a, q_b, query.target)
    for (u, v), ok in zip(edges, sees, strict=True):
        if not ok:
            query.rejected.add(edge_key(u, v))
    query.timings["prefilter"] = query.timings.get("prefilter", 0.0) + time.perf_counter() - t
    return int(len(edges) - sees.sum())


def _sweep(query: Query, arrays: SubgraphArrays, passed: np.ndarray) -> np.ndarray:
    """:func:`~dvc_pin.planning.search.interior_sees` on the subgraph's edges not in ``passed``.

    Rejects the failing ones; returns ``passed`` with the edges that passed added (codes
    ``(min + 2) · 2³² + (max + 2)`` of their ids, so a later sweep skips them).
    """
    from dvc_pin.planning.query import edge_key

    t = time.perf_counter()
    i, j = arrays.edges()
    a, b = arrays.nodes[i], arrays.nodes[j]
    codes = (np.minimum(a, b) + 2) * 2**32 + (np.maximum(a, b) + 2)
    n = query.n_base
    new = ~np.isin(codes, passed) & ((np.minimum(a, b) < 0) | (np.maximum(a, b) >= n))
    positions = np.unique(np.concatenate([i[new], j[new]]))
    coords = np.zeros((len(arrays.nodes), query.roadmap.robot.nq))
    for p in positions.tolist():
        coords[p] = query._q(int(arrays.nodes[p]))
    sees = interior_sees(query.visibility_checker, coords[i[new]], coords[j[new]], query.target,
                         SWEEP_SAMPLES)
    for u, v in zip(a[new][~sees].tolist(), b[new][~sees].tolist(), strict=True):
        query.rejected.add(edge_key(u, v))
    query.timings["prefilter"] = query.timings.get("prefilter", 0.0) + time.perf_counter() - t
    return np.concatenate([passed, codes[new][sees]])


def _connect(query: Query, seeing: np.ndarray) -> None:
    """Join start and goal to their ``k_connect`` nearest seeing vertices, edges unchecked.

    Only seeing vertices can carry a visible edge from an end (the necessary condition),
    so the others are not joined; the edges are certified on first use, like a lazy
    roadmap's, so a query pays only for the connections its paths use. Those failing
    the inner-point test (:func:`~dvc_pin.planning.search.interior_sees`, one batched FK
    for all of them) are rejected at once: the checker would refuse them.
    """
    from dvc_pin.planning.query import edge_key

    if len(seeing) == 0:
        return
    k = min(int(query.k_connect), len(seeing))
    V = query.roadmap.vertices[seeing]
    for end in (START, GOAL):
        q = query._q(end)
        d = np.linalg.norm(V - q, axis=1)
        nearest = np.argsort(d, kind="stable")[:k]
        sees = interior_sees(query.visibility_checker, np.broadcast_to(q, V[nearest].shape), V[nearest],
                             query.target, SWEEP_SAMPLES)
        for i, ok in zip(nearest.tolist(), sees.tolist(), strict=True):
            query._overlay.join(end, int(seeing[i]), {
                "weight": float(d[i]), "certified": False, "evaluations": 0,
                "distance_queries": 0, "clearance_lower_bound": float("nan")})
            if not ok:
                query.rejected.add(edge_key(end, int(seeing[i])))


def _seeing_edges(query: Query, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The roadmap's edges between seeing vertices that pass the inner-point test, as ``(u, v, w)``.

    One array selection, then :class:`~dvc_pin.planning.edge_poses.EdgePoses` on all of
    them at once (kept poses, no FK): the others would be refused by the checker. The
    roadmap's graph is only read while the query runs, so a query computes this once.
    """
    from dvc_pin.planning.graph import weighted_edges

    roadmap = query.roadmap
    u, v, w = weighted_edges(roadmap.graph)
    n = len(mask)
    base = (u < n) & (v < n)
    base[base] = mask[u[base]] & mask[v[base]]
    t = time.perf_counter()
    seeing = np.flatnonzero(base)
    sees = roadmap.edge_poses.sees(query.visibility_checker, roadmap.vertices, u, v, seeing, query.target)
    base[seeing[~sees]] = False
    query.timings["prefilter"] = query.timings.get("prefilter", 0.0) + time.perf_counter() - t
    return u[base], v[base], w[base]


def _subgraph(query: Query, mask: np.ndarray, seeing_edges: tuple[np.ndarray, np.ndarray, np.ndarray],
              logged: list[np.ndarray]) -> SubgraphArrays:
    """The seeing subgraph with the query's ends and added vertices, as arrays.

    ``seeing_edges`` (:func:`_seeing_edges`), then the edges of the start, the goal and
    the vertices dynamic sampling added (the overlay's log; ``logged`` holds the part of
    it converted by earlier calls, and gets the rest appended, so each is converted once).
    """
    rows = [(a, b, data["weight"]) for a in (START, GOAL) for b, data in query._overlay.neighbours(a)]
    log = query._overlay.log
    done = sum(len(x) for x in logged)
    if len(log) > done:
        logged.append(np.array(log[done:], dtype=float).reshape(-1, 3))
    more = np.concatenate([np.array(rows, dtype=float).reshape(-1, 3), *logged])
    u, v, w = seeing_edges
    nodes = [START, GOAL, *np.flatnonzero(mask).tolist(), *query.extra_vertices]
    return SubgraphArrays(nodes, np.concatenate([u, more[:, 0].astype(np.int64)]),
                          np.concatenate([v, more[:, 1].astype(np.int64)]),
                          np.concatenate([w, more[:, 2]]))


def _length(query: Query, nodes: list[int]) -> float:
    qs = np.array([query._q(u) for u in nodes])
    return float(np.linalg.norm(np.diff(qs, axis=0), axis=1).sum())
