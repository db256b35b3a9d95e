"""Pruning, a verdict cache and A*: the parts of a query that make it fast and decisive.

The necessary condition the search is pruned by. The visibility checker certifies a
segment ``q_a → q_b`` only if the clearance ``d`` of the target to the frustum is
``> tolerance`` at *both* endpoints (the certifier's endpoint test, its first step; see
:func:`dvc_pin.certifier.certify`): a segment one of whose ends does not see the target
is refused before any bisection. So an edge of the roadmap can be certified visible
only if both of its vertices see the target, and a path keeping the target in view can
only pass through vertices that see it. :func:`seeing_mask` computes, for one target and
all vertices at once (batched FK, :meth:`~dvc_pin.kinematics.CameraChain.poses`), which
vertices pass that endpoint test, and the search is run on the *seeing subgraph* only.
Pruning removes only edges the checker would refuse, so it never changes a verdict and
never loses a path; a small slack (:data:`SLACK`) keeps a vertex whose clearance equals the
tolerance to rounding (batched FK agrees with Pinocchio's to rounding, not bit for bit):
keeping one too many is harmless, the checker still decides.

The verdict cache (:class:`VerdictCache`) remembers certified visibility verdicts of
roadmap edges per (target, visibility-checker fingerprint): the fingerprint holds the
robot's, the camera's intrinsics, frame, bound, tolerance, evaluation cap and options,
so another target or camera never reads a verdict made for a different one. A cached
verdict is the checker's own result on the same segment (vertex ids are stable: vertices
are only ever appended), so a cache hit returns what a new check would return.

:func:`astar` is A* on the seeing subgraph with the heuristic ``h(n) = ‖q_n − q_goal‖``.
Every edge's weight is the Euclidean joint-space length of its segment, ``‖q_u − q_v‖``,
so by the triangle inequality ``h(u) <= w(u, v) + h(v)``: ``h`` is consistent (hence
admissible), and A* with a closed set returns a shortest path of the subgraph, the path
Dijkstra would find, while expanding only the vertices whose ``g + h`` is below its length.

:class:`SubgraphArrays` is the same search's fast form, the one a query runs: the seeing
subgraph (with the query's start, goal and added vertices) copied once into arrays,
each undirected edge once, and each search a compiled Dijkstra
(``scipy.sparse.csgraph.dijkstra``) on the edges not rejected. Dijkstra is A* with
``h = 0``; both return a shortest path of the same graph (ties aside), so the choice
changes the speed, not what can be found; in C, settling every vertex of a subgraph of
a few hundred vertices costs less than a Python A* expanding a few of them.
"""

from __future__ import annotations

import heapq
import itertools
import threading
from collections import OrderedDict
from collections.abc import Callable, Iterable, Mapping
from typing import Any

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from dvc_pin._blas import row_min

__all__ = ["INTERIOR_SAMPLES", "SLACK", "SubgraphArrays", "VerdictCache", "astar", "checker_fingerprint",
           "interior_sees", "seeing_mask"]

SLACK = 1e-9  # [m] a vertex is kept when its clearance exceeds tolerance - SLACK
INTERIOR_SAMPLES = 16  # evenly spaced inner points of a segment :func:`interior_sees` looks at
GOAL = -2
_CHUNK = 1024  # edges per batched FK of interior_sees
_MAX_KEYS = 16  # (target, checker) entries the cache keeps, least recently used dropped


def seeing_mask(checker: Any, qs: np.ndarray, target: np.ndarray) -> np.ndarray:
    """``(N,)`` bool: which rows of ``qs`` pass the visibility checker's endpoint test for ``target``.

    With a :class:`~dvc_pin.visibility.VisibilityChecker` (anything with
    ``target_in_camera_batch``, ``camera.frustum`` and ``tolerance``): one batched FK
    over the rows, ``d = frustum.clearance(p)``, kept where ``d > tolerance - SLACK``
    (the certifier refuses an endpoint with ``d <= tolerance``). Any other checker:
    its own ``is_visible`` per row.
    """
    qs = np.asarray(qs, dtype=float)
    if len(qs) == 0:
        return np.zeros(0, dtype=bool)
    batch = getattr(checker, "target_in_camera_batch", None)
    camera = getattr(checker, "camera", None)
    if batch is None or camera is None or not hasattr(checker, "tolerance"):
        return np.array([bool(checker.is_visible(q, target)) for q in qs])
    d = camera.frustum.clearance(batch(qs, target))
    return np.asarray(d > float(checker.tolerance) - SLACK)


def interior_sees(checker: Any, q_a: np.ndarray, q_b: np.ndarray, target: np.ndarray,
                  samples: int = INTERIOR_SAMPLES) -> np.ndarray:
    """``(E,)`` bool: False where the target is outside the frustum at an inner point of ``q_a[e] → q_b[e]``.

    A necessary condition of a certified edge, checked before the checker runs. The
    checker is sound: a segment it certifies visible keeps the target inside the frustum
    (clearance ``d > 0``) at every ``s``, in particular at ``s_i = i / (samples + 1)``,
    ``i = 1..samples``. So an edge with ``d(s_i) < −SLACK`` at one of them (one batched
    FK over all edges and samples; :data:`SLACK` covers FK rounding) is one the checker
    would refuse, and refusing it at once loses no path. Finding several such edges of
    a path at once saves a search per edge. A middle point is looked at first and the
    others only on the edges it passes (the same answer: an edge fails if one point
    does; most failing edges fail there). A checker without the batched interface
    (see :func:`seeing_mask`) gives all True: nothing is refused here.
    """
    q_a, q_b = np.asarray(q_a, float), np.asarray(q_b, float)
    batch = getattr(checker, "target_in_camera_batch", None)
    camera = getattr(checker, "camera", None)
    if len(q_a) == 0 or batch is None or camera is None:
        return np.ones(len(q_a), dtype=bool)
    s = np.arange(1, samples + 1) / (samples + 1)
    middle = (samples - 1) // 2
    stages = (s[[middle]], np.delete(s, middle)) if samples > 1 else (s,)
    out = np.empty(len(q_a), dtype=bool)
    for i in range(0, len(q_a), _CHUNK):  # chunks: the batched FK's arrays stay small
        a, b = q_a[i:i + _CHUNK], q_b[i:i + _CHUNK]
        alive = np.ones(len(a), dtype=bool)
        for stage in stages:  # a middle point first: the others only for the edges passing it
            rows = np.flatnonzero(alive)
            if len(rows) == 0:
                break
            qs = (a[rows, None, :] + stage[None, :, None] * (b - a)[rows, None, :]).reshape(-1, q_a.shape[1])
            d = camera.frustum.clearance(batch(qs, target)).reshape(len(rows), len(stage))
            alive[rows] = row_min(d >= -SLACK)  # every point of the stage inside
        out[i:i + _CHUNK] = alive
    return out


def checker_fingerprint(checker: Any) -> tuple[Any, ...]:
    """What a visibility verdict depends on besides the segment and the target.

    The robot's fingerprint, the camera (its dataclass ``repr`` lists every intrinsic,
    the margin and the depth range), the frame, the bound, the tolerance, the evaluation
    cap and the derivative test. A checker without these attributes (a test double) is
    identified by its ``id``: its verdicts are shared only with itself.
    """
    robot = getattr(checker, "robot", None)
    camera = getattr(checker, "camera", None)
    if robot is None or camera is None or not hasattr(robot, "fingerprint"):
        return ("object", id(checker))
    cached = getattr(checker, "_dvc_fingerprint", None)
    key = (type(checker).__qualname__, repr(camera), getattr(checker, "frame", None),
           getattr(checker, "bound", None), getattr(checker, "tolerance", None),
           getattr(checker, "max_evaluations", None), getattr(checker, "derivative_test", None))
    if cached is not None and cached[0] == key:
        return cached[1]
    fingerprint = (robot.fingerprint(), *key)
    try:
        checker._dvc_fingerprint = (key, fingerprint)
    except AttributeError:  # a checker with __slots__: recompute next time
        pass
    return fingerprint


class VerdictCache:
    """Visibility verdicts of roadmap edges and seeing masks, per (target, checker fingerprint).

    Thread-safe (one lock). Entries for at most ``_MAX_KEYS`` (target, checker) pairs
    are kept, the least recently used dropped first. It never changes a verdict: it
    returns only what the same checker said on the same segment for the same target.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._entries: OrderedDict[tuple[Any, ...], dict[str, Any]] = OrderedDict()

    @staticmethod
    def key(checker: Any, target: np.ndarray) -> tuple[Any, ...]:
        """The entry's key: the target's coordinates (exact) and the checker's fingerprint."""
        return (tuple(float(x) for x in np.asarray(target, float)), checker_fingerprint(checker))

    def _entry(self, key: tuple[Any, ...]) -> dict[str, Any]:
        entry = self._entries.get(key)
        if entry is None:
            entry = self._entries[key] = {"verdicts": {}, "mask": np.zeros(0, dtype=bool)}
            while len(self._entries) > _MAX_KEYS:
                self._entries.popitem(last=False)
        self._entries.move_to_end(key)
        return entry

    def mask(self, key: tuple[Any, ...], compute: Callable[[int], np.ndarray], n: int) -> np.ndarray:
        """The seeing mask of vertices ``0..n-1``; ``compute(start)`` gives rows ``start..n-1``."""
        with self._lock:
            have = self._entry(key)["mask"]
        if len(have) < n:
            have = np.concatenate([have[: len(have)], compute(len(have))])
            with self._lock:
                self._entry(key)["mask"] = have
        return have[:n]

    def get(self, key: tuple[Any, ...], edge: tuple[int, int]) -> Any:
        """The cached verdict of ``edge`` (``u < v``, roadmap ids), or None."""
        with self._lock:
            entry = self._entries.get(key)
            return None if entry is None else entry["verdicts"].get(edge)

    def put(self, key: tuple[Any, ...], edge: tuple[int, int], verdict: Any) -> None:
        """Remember the checker's verdict on a roadmap edge (both ends ``>= 0``)."""
        if edge[0] < 0 or edge[1] < 0:
            return
        with self._lock:
            self._entry(key)["verdicts"][edge] = verdict

    def __reduce__(self) -> tuple[type[VerdictCache], tuple[()]]:
        return (VerdictCache, ())  # a copy starts empty (the lock cannot be pickled)

    def __len__(self) -> int:
        with self._lock:
            return sum(len(e["verdicts"]) for e in self._entries.values())


def astar(
    neighbours: Callable[[int], Iterable[tuple[int, Mapping[str, Any]]]],
    source: int,
    heuristic: Callable[[int], float],
    allowed: Callable[[int], bool],
    rejected: set[tuple[int, int]],
    max_expansions: float,
) -> tuple[list[int] | None, int]:
    """A shortest path from ``source`` to ``GOAL`` on the allowed vertices, and the expansions made.

    Args:
        neighbours: ``u -> (v, edge data with "weight")``.
        source: where to start.
        heuristic: ``h(n)``, consistent (see the module's docstring); ``h(GOAL) = 0``.
        allowed: whether a vertex may be entered (the seeing subgraph).
        rejected: edges ``(min, max)`` hidden from the search.
        max_expansions: stop after this many expansions (the path is then None).

    Returns:
        ``(path or None, expansions)``. The heap is keyed by ``(g + h, insertion count)``.
    """
    g: dict[int, float] = {source: 0.0}
    pred: dict[int, int] = {}
    closed: set[int] = set()
    counter = itertools.count()
    fringe: list[tuple[float, int, int]] = [(heuristic(source), next(counter), source)]
    expansions = 0
    while fringe:
        _, _, v = heapq.heappop(fringe)
        if v in closed:
            continue
        if v == GOAL:
            path = [GOAL]
            while path[-1] in pred:
                path.append(pred[path[-1]])
            return path[::-1], expansions
        if expansions >= max_expansions:
            return None, expansions
        closed.add(v)
        expansions += 1
        g_v = g[v]
        for u, data in neighbours(v):
            if u in closed or ((v, u) if v <= u else (u, v)) in rejected or not allowed(u):
                continue
            g_u = g_v + data["weight"]
            if g_u < g.get(u, np.inf):
                g[u] = g_u
                pred[u] = v
                heapq.heappush(fringe, (g_u + heuristic(u), next(counter), u))
    return None, expansions


def _codes(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """One int64 per edge ``(lo, hi)`` (ids ``>= -2``, below ``2³⁰``): ``(lo + 2) · 2³² + hi + 2``."""
    return (np.asarray(lo, np.int64) + 2) * 2**32 + (np.asarray(hi, np.int64) + 2)


class SubgraphArrays:
    """A subgraph as arrays for scipy's Dijkstra: ``nodes`` and each undirected edge once.

    Args:
        nodes: the vertex ids the search may enter (e.g. ``START``, ``GOAL``, the seeing
            vertices and the query's added ones), distinct.
        u, v, weights: the candidate edges; those with an end outside ``nodes`` are left
            out, and of an edge given twice the lighter copy is kept.
    """

    def __init__(self, nodes: Iterable[int], u: np.ndarray, v: np.ndarray, weights: np.ndarray):
        self.nodes = np.array(list(nodes), dtype=np.int64)
        self.index = {int(x): i for i, x in enumerate(self.nodes)}
        lo = int(self.nodes.min()) if len(self.nodes) else 0
        span = (int(self.nodes.max()) - lo + 1) if len(self.nodes) else 0
        local = np.full(span, -1, dtype=np.int64)
        local[self.nodes - lo] = np.arange(len(self.nodes))
        u, v = np.asarray(u, np.int64), np.asarray(v, np.int64)
        weights = np.asarray(weights, float)
        inside = (u >= lo) & (u < lo + span) & (v >= lo) & (v < lo + span)
        i, j, w = local[u[inside] - lo], local[v[inside] - lo], weights[inside]
        keep = (i >= 0) & (j >= 0) & (i != j)
        i, j, w = np.minimum(i[keep], j[keep]), np.maximum(i[keep], j[keep]), w[keep]
        order = np.lexsort((w, j, i))  # per pair, the lightest first
        i, j, w = i[order], j[order], w[order]
        first = np.ones(len(i), dtype=bool)
        first[1:] = (i[1:] != i[:-1]) | (j[1:] != j[:-1])
        self._rows, self._cols = i[first], j[first]
        # a zero weight would be dropped as "no edge"; the smallest positive float keeps it
        self._weights = np.maximum(w[first], np.finfo(float).tiny)
        n = len(self.nodes)  # rows sorted, then columns: the CSR order, entry p is edge p
        indptr = np.searchsorted(self._rows, np.arange(n + 1))
        self._graph = csr_matrix((self._weights.copy(), self._cols.copy(), indptr), shape=(n, n))
        a, b = self.nodes[self._rows], self.nodes[self._cols]
        codes = _codes(np.minimum(a, b), np.maximum(a, b))  # edge p's code, for the rejected ones
        self._order = np.argsort(codes, kind="stable")
        self._sorted_codes = codes[self._order]

    def edges(self) -> tuple[np.ndarray, np.ndarray]:
        """The edges' ends ``(i, j)`` as positions in ``nodes``, each undirected edge once."""
        return self._rows, self._cols

    def reachable(self, source: int, rejected: Iterable[tuple[int, int]]) -> np.ndarray:
        """The vertex ids reachable from ``source`` by edges not ``rejected`` (``source`` first)."""
        if source not in self.index:
            return np.empty(0, dtype=np.int64)
        self._hide(rejected)
        dist = dijkstra(self._graph, directed=False, indices=self.index[source])
        order = np.argsort(dist, kind="stable")
        return self.nodes[order[np.isfinite(dist[order])]]

    def _hide(self, rejected: Iterable[tuple[int, int]]) -> None:
        """Give the ``rejected`` edges an infinite weight (Dijkstra never relaxes them), the rest theirs."""
        data = self._graph.data
        data[:] = self._weights
        keys = np.array(list(rejected), dtype=np.int64).reshape(-1, 2)
        if len(keys) and len(self._sorted_codes):
            codes = _codes(keys[:, 0], keys[:, 1])
            at = np.minimum(np.searchsorted(self._sorted_codes, codes), len(self._sorted_codes) - 1)
            hit = self._sorted_codes[at] == codes
            data[self._order[at[hit]]] = np.inf

    def shortest_path(self, source: int, goal: int,
                      rejected: Iterable[tuple[int, int]]) -> tuple[list[int] | None, int]:
        """A shortest ``source`` → ``goal`` path avoiding ``rejected`` edges, and the vertices settled.

        Returns:
            ``(path of vertex ids or None, vertices settled)``: with a path, those a
            Dijkstra stopping at ``goal`` settles (distance below the goal's, and the
            goal); without, every vertex reachable from ``source``.
        """
        if source not in self.index or goal not in self.index:
            return None, 0
        self._hide(rejected)
        graph = self._graph
        dist, pred = dijkstra(graph, directed=False, indices=self.index[source], return_predecessors=True)
        g = self.index[goal]
        if not np.isfinite(dist[g]):
            return None, int(np.isfinite(dist).sum())
        settled = int(np.count_nonzero(dist < dist[g])) + 1  # what a search stopping at the goal settles
        path = [g]
        while path[-1] != self.index[source]:
            path.append(int(pred[path[-1]]))
        return [int(self.nodes[i]) for i in path[::-1]], settled
