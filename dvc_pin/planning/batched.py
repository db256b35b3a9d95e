"""A path's unchecked edges certified for collision in one call, before the edge-by-edge checks.

:func:`~dvc_pin.planning.lazy.lazy_search` checks a candidate path's edges in order,
visibility then collision, and rejects the first that fails. When the collision
checker certifies many segments at once (:class:`~dvc_pin.planning.protocols.ChecksMany`,
e.g. :meth:`CollisionChecker.check_many <dvc_pin.collision.CollisionChecker.check_many>`,
level by level, several times cheaper per edge than ``check`` one by one),
:func:`certify_collisions` first hands it every edge of the path's visible prefix not
yet certified, in one call. Its rows are, for each segment it certifies, the numbers
``check`` reports (verdict, Eq. (1) tests, distance queries, clearance lower bound; on a
batch of :data:`~dvc_pin.collision.batch.SKIP_FROM` segments or more, more tests, fewer
queries and another certified bound), so a certified row is recorded as the query's
verdict (a :class:`BatchVerdict`) as ``check``'s would be. A row not certified is not
recorded: the edge-by-edge loop then calls ``check`` on the first such edge, whose
verdict, witness and reason are the ones used. So the verdicts, and which edge is
rejected, are those of the edge-by-edge checks; only edges after a failing one may be
certified sooner (their verdicts are kept, as a later path may use them).
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from dvc_pin.planning.protocols import ChecksMany
from dvc_pin.planning.results import EdgeVerdict

if TYPE_CHECKING:
    from dvc_pin.planning.query import Query

__all__ = ["BatchCertificate", "BatchVerdict", "certify_collisions"]


@dataclass(frozen=True)
class BatchCertificate:
    """What a batched certification tells of a certified segment's clearance [m]."""

    clearance_lower_bound: float


@dataclass(frozen=True)
class BatchVerdict:
    """A segment ``check_many`` certified collision-free: the numbers ``check`` reports for it.

    Attributes:
        collision_free: always True (rows not certified are not made verdicts).
        evaluations: Eq. (1) tests.
        distance_queries: distance queries.
        reason: ``"collision-free"``.
        certificate: its :class:`BatchCertificate` (the certified clearance lower bound).
        witness: None (a certified segment has none).
    """

    collision_free: bool
    evaluations: int
    distance_queries: int
    reason: str
    certificate: BatchCertificate
    witness: None = None


def certify_collisions(query: Query, edges: Iterable[tuple[int, int]]) -> int:
    """Certify ``edges`` not yet certified in one ``check_many`` call; how many it certified.

    Nothing is done with fewer than two such edges or a checker without ``check_many``
    (the edge-by-edge checks then call ``check``).
    """
    from dvc_pin.planning.query import edge_key

    checker = query.roadmap.collision_checker
    todo = list(dict.fromkeys((u, v) for u, v in edges
                              if edge_key(u, v) not in query.collision and not query._certified(u, v)))
    if len(todo) < 2 or not isinstance(checker, ChecksMany):
        return 0
    t = time.perf_counter()
    q_a = np.array([query._q(u) for u, _ in todo])
    q_b = np.array([query._q(v) for _, v in todo])
    rows = np.asarray(checker.check_many(q_a, q_b), dtype=float).reshape(len(todo), 4)
    certified = 0
    for (u, v), (free, evaluations, distance_queries, clearance) in zip(todo, rows.tolist(), strict=True):
        if not free:
            continue  # check on first use gives its verdict with the witness
        query.collision[edge_key(u, v)] = BatchVerdict(True, int(evaluations), int(distance_queries),
                                                       "collision-free", BatchCertificate(float(clearance)))
        query.checked.append(EdgeVerdict(u, v, "collision", True, int(evaluations), ""))
        certified += 1
    query.timings["collision"] += time.perf_counter() - t
    return certified
