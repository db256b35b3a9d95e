"""Shortcutting a certified path: straight joint segments that keep both guarantees.

:func:`shortcut` walks the path's waypoints ``w_0 … w_M``; from ``w_i`` it tries the
farthest ``w_j`` first (``j = M, M−1, …, i+2``) and replaces ``w_i … w_j`` by the
straight segment ``w_i → w_j`` as soon as that segment is certified both to keep the
target in view (the visibility checker) and collision-free (the collision checker):
the same two certificates every edge of a returned path has, so the guarantee stands.
When no segment from ``w_i`` is certified, the path's own edge ``w_i → w_{i+1}`` (already
certified) is kept. The result is a subsequence of the waypoints.

It never lengthens the path: a straight segment is no longer than any path between its
ends (the triangle inequality for the Euclidean norm, ``‖w_j − w_i‖ ≤ Σ_{k=i}^{j−1}
‖w_{k+1} − w_k‖``), so each replacement can only shorten it. Checks stop at the query's
deadline, leaving the rest of the path as it was.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

from dvc_pin.planning.results import EdgeVerdict

if TYPE_CHECKING:
    from dvc_pin.planning.query import Query

__all__ = ["shortcut"]


def _certified_segment(query: Query, u: int, v: int) -> bool:
    """Check ``u → v`` for visibility then collision; the verdicts go to the query's records."""
    from dvc_pin.planning.query import edge_key

    k = edge_key(u, v)
    t = time.perf_counter()
    vis = query.visibility_checker.check(query._q(u), query._q(v), query.target)
    query.timings["visibility"] += time.perf_counter() - t
    query.checked.append(EdgeVerdict(u, v, "shortcut-visibility", bool(vis.visible), int(vis.evaluations),
                                     "" if vis.visible else str(vis.reason)))
    if not vis.visible:
        return False
    if not query._certify_collision(u, v, "shortcut-collision"):
        return False
    query.visibility[k] = vis  # only a segment certified both ways is recorded for the path
    return True


def shortcut(query: Query, nodes: list[int], deadline: float) -> list[int]:
    """The path ``nodes`` with sub-paths replaced by certified straight segments (never longer)."""
    out = [nodes[0]]
    i = 0
    while i < len(nodes) - 1:
        nxt = i + 1
        for j in range(len(nodes) - 1, i + 1, -1):
            if time.perf_counter() >= deadline:
                break
            if _certified_segment(query, nodes[i], nodes[j]):
                nxt = j
                break
        out.append(nodes[nxt])
        i = nxt
    return out
