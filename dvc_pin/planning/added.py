"""The vertices dynamic sampling adds to a query, joined to their nearest seeing vertices.

:func:`_add_vertices` joins each new vertex to its ``k`` nearest among the roadmap's
vertices that see the target and the vertices the query added before it (and to the
start and the goal, see :func:`_add_vertex`), by edges left unchecked: they are
certified on first use like a lazy roadmap's. The candidates live in a :class:`_Pool`
of growing arrays made once per query, and a batch of new vertices gets its distances
in one array operation, each row masked to the vertices before it, so the graph is the
one adding them one by one gives. The pool's candidates come from a k-d tree over all
but its last few points (:meth:`_Pool.candidates`: the ``k`` nearest in the tree, and
every point past it), so a join costs ``O(k + TREE_TAIL)`` distances, not one per pool
point: the ``k`` nearest of the whole pool are among those candidates, so the
neighbours are the same.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial import cKDTree

from dvc_pin.planning.search import seeing_mask

if TYPE_CHECKING:
    from dvc_pin.planning.query import Query

START, GOAL = -1, -2
TREE_TAIL = 256  # pool points appended past the k-d tree before it is rebuilt over the whole pool


def _edge_data(weight: float) -> dict[str, object]:
    """An unchecked edge's data, of length ``weight`` [rad] (certified on first use)."""
    return {"weight": weight, "certified": False, "evaluations": 0,
            "distance_queries": 0, "clearance_lower_bound": float("nan")}


class _Pool:
    """The seeing roadmap vertices and the query's added ones, as growing arrays (ids, points).

    Built once per query and appended to as vertices are added, so the ``k`` nearest of a
    new vertex cost one vectorised distance, not a rebuild of the arrays per vertex.
    """

    def __init__(self, ids: np.ndarray, points: np.ndarray, extra: int):
        self.size = len(ids)
        self.extra = extra  # how many of them the query added (the last ones)
        capacity = max(64, 2 * self.size)
        self.ids = np.empty(capacity, dtype=np.int64)
        self.points = np.empty((capacity, points.shape[1]))
        self.ids[:self.size], self.points[:self.size] = ids, points
        self.tree: cKDTree | None = None  # over points[:treed] (those never change)
        self.treed = 0

    def candidates(self, Q: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Pool positions ``(B, m)`` holding each row of ``Q``'s ``k`` nearest pool points, and distances.

        The ``k`` nearest among the points in the k-d tree (an exact search) and every
        point past it (at most :data:`TREE_TAIL`; more, and the tree is rebuilt over the
        whole pool first): a point among a row's ``k`` nearest of the pool is among its
        ``k`` nearest of the part it lies in, so it is a candidate. The distances are
        ``‖p − q‖`` computed as the brute-force join computes them (bit for bit).
        """
        B = len(Q)
        if self.size - self.treed > TREE_TAIL:
            self.tree, self.treed = cKDTree(self.points[:self.size]), self.size
        kk = min(int(k), self.treed)
        near = np.zeros((B, 0), dtype=np.int64)
        if kk and self.tree is not None:
            near = np.asarray(self.tree.query(Q, k=kk)[1], dtype=np.int64).reshape(B, kk)
        tail = np.broadcast_to(np.arange(self.treed, self.size), (B, self.size - self.treed))
        positions = np.hstack([near, tail])
        return positions, np.linalg.norm(self.points[positions] - Q[:, None, :], axis=2)

    def append(self, vertex: int, q: np.ndarray) -> None:
        if self.size == len(self.ids):
            self.ids = np.concatenate([self.ids, np.empty_like(self.ids)])
            self.points = np.vstack([self.points, np.empty_like(self.points)])
        self.ids[self.size], self.points[self.size] = vertex, q
        self.size += 1
        self.extra += 1


def _pool(query: Query) -> _Pool:
    """The query's :class:`_Pool` (made on first use, or anew if vertices came another way)."""
    n = query.n_base
    extra = query.extra_vertices
    pool = query.dynamic_pool
    if isinstance(pool, _Pool) and pool.extra == len(extra):
        return pool
    cache = query.roadmap.visibility_cache
    key = cache.key(query.visibility_checker, query.target)
    mask = cache.mask(key, lambda start: seeing_mask(query.visibility_checker,
                                                     query.roadmap.vertices[start:n], query.target), n)
    seeing = np.flatnonzero(mask)
    ids = np.concatenate([seeing, np.fromiter(extra, dtype=np.int64, count=len(extra))])
    points = query.roadmap.vertices[seeing]
    if extra:
        points = np.vstack([points, np.array(list(extra.values()))])
    query.dynamic_pool = pool = _Pool(ids, points.reshape(-1, query.roadmap.robot.nq), len(extra))
    return pool


def _add_vertex(query: Query, q: np.ndarray, k: int, join_ends: bool, near_ends: bool = False) -> int:
    """Add ``q`` to the query, joined to its ``k`` nearest seeing vertices (and to start and goal).

    ``join_ends``: joined to the start and the goal whatever their distance; ``near_ends``:
    to those of them no further than the farthest of the ``k`` (an end counts among its
    nearest, as its seeing vertices do).
    """
    return _add_vertices(query, np.asarray(q, float)[None], k, join_ends, near_ends)[0]


def _add_vertices(query: Query, Q: np.ndarray, k: int, join_ends: bool, near_ends: bool = False) -> list[int]:
    """:func:`_add_vertex` for each row of ``Q`` in turn, the distances in one array operation.

    Row ``i``'s candidates are the pool (seeing and earlier added vertices) and rows
    ``j < i`` (those added before it); the others are masked with an infinite distance,
    so each row gets the neighbours, in the order, that adding the rows one by one gives.
    """
    pool = _pool(query)
    extra = query.extra_vertices
    B = len(Q)
    size = pool.size
    first = query.n_base + len(extra)
    positions, d_pool = pool.candidates(Q, k)  # (B, m): each row's k nearest of the pool among them
    d_rows = np.linalg.norm(Q[None, :, :] - Q[:, None, :], axis=2)  # (B, B), row i to row j
    d_rows[np.triu_indices(B)] = np.inf  # only rows added before
    D = np.hstack([d_pool, d_rows])
    ids = np.hstack([pool.ids[positions], np.broadcast_to(first + np.arange(B), (B, B))])
    m = np.minimum(k, size + np.arange(B))  # row i: the k nearest, or all it has
    width = min(k, D.shape[1])
    near = np.zeros((B, 0), dtype=np.int64)
    if width:  # every row's k smallest, then sorted (a row with fewer has inf past its m)
        near = np.argpartition(D, width - 1, axis=1)[:, :width]
        near = np.take_along_axis(near, np.argsort(np.take_along_axis(D, near, 1), axis=1, kind="stable"), 1)
    d_near = np.take_along_axis(D, near, 1)
    ids = np.take_along_axis(ids, near, 1)
    radius = np.where(m > 0, d_near[np.arange(B), np.maximum(m, 1) - 1] if width else np.inf, np.inf)
    d_ends = {end: np.linalg.norm(Q - query._q(end), axis=1) for end in (START, GOAL)}
    new_ids: list[int] = []
    for i, q in enumerate(Q):
        new_id = first + i
        weights = d_near[i, :m[i]].tolist()
        query._overlay.add_edges(new_id, ids[i, :m[i]].tolist(), [_edge_data(d) for d in weights])
        extra[new_id] = q
        pool.append(new_id, q)
        for end in (START, GOAL):
            if join_ends or (near_ends and d_ends[end][i] <= radius[i]):
                query._overlay.join(end, new_id, _edge_data(float(d_ends[end][i])))
        new_ids.append(new_id)
    return new_ids
