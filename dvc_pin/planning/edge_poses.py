"""Camera poses at the roadmap edges' inner points: the inner-point test for every edge at once.

:func:`~dvc_pin.planning.search.interior_sees` refuses a segment when the target is
outside the frustum at one of its evenly spaced inner points ``s_i = i / (S + 1)``: a
necessary condition of a certified visible edge (the checker is sound, so an edge it
certifies keeps the target in the frustum at every ``s``). Its cost is one batched FK per
inner point, and the FK does not depend on the target: the camera pose at
``q_u + s_i (q_v − q_u)`` is a property of the edge. :class:`EdgePoses` computes those
poses once per roadmap edge (on first use, only for the edges a query asks about) and
keeps them, as the rows ``n̂_kᵀ Rᵀ`` and numbers ``n̂_kᵀ Rᵀ c + offset_k`` of the frustum's
faces ``k`` in the world frame, so a query's test of its seeing subgraph's edges is
``d_k = n̂_kᵀ Rᵀ target − (n̂_kᵀ Rᵀ c + offset_k)``, the frustum clearance ``min_k d_k`` of
``p = Rᵀ (target − c)`` (:meth:`~dvc_pin.camera.Frustum.clearance`) per inner point, no FK: the test a query
can afford on all of them before its first search, instead of discovering the same
edges one failed path at a time.

The answer is the one :func:`~dvc_pin.planning.search.interior_sees` gives with
``samples = S`` (the same ``s_i``, the same batched FK, the same ``−SLACK``), so it
refuses only edges the checker would refuse and loses no path.
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np

from dvc_pin._blas import row_min, thin_matmul
from dvc_pin.planning.search import SLACK

__all__ = ["EDGE_SAMPLES", "EdgePoses"]

EDGE_SAMPLES = 4  # inner points per edge whose camera poses are kept


class EdgePoses:
    """Camera poses at :data:`EDGE_SAMPLES` inner points of a roadmap's edges, by edge position.

    Edge positions are those of :func:`~dvc_pin.planning.graph.weighted_edges`' arrays.
    When those arrays grow by appended edges (dynamic sampling's commit) the poses kept
    stay valid and the new rows start uncomputed; arrays that changed otherwise (edges
    removed) start over, as do another chain (robot and camera frame) or another frustum.
    The arrays keep room for a quarter more edges, so appending a few copies nothing.
    Thread-safe.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._u = np.empty(0, dtype=np.int64)
        self._v = np.empty(0, dtype=np.int64)
        self._A = np.empty((0, EDGE_SAMPLES, 0, 3))  # n̂_kᵀ Rᵀ per inner point and frustum face
        self._b = np.empty((0, EDGE_SAMPLES, 0))  # n̂_kᵀ Rᵀ c + offset_k
        self._done = np.zeros(0, dtype=bool)
        self._model: tuple[Any, ...] = ()
        self._vertex_faces: tuple[tuple[Any, ...], np.ndarray, np.ndarray] | None = None

    def _align(self, model: tuple[Any, ...], faces: int, u: np.ndarray, v: np.ndarray) -> None:
        m = len(self._u)
        same = (model == self._model and len(u) >= m and np.array_equal(u[:m], self._u)
                and np.array_equal(v[:m], self._v))
        if not same:
            m = 0
            self._A, self._b = np.empty((0, EDGE_SAMPLES, faces, 3)), np.empty((0, EDGE_SAMPLES, faces))
            self._done = self._done[:0]
            self._model = model
        self._u, self._v = u.copy(), v.copy()
        if len(u) > len(self._done):  # room for the new rows (a quarter more), the kept rows copied once
            capacity = max(len(u), len(self._done) + len(self._done) // 4)
            A, b = np.zeros((capacity, EDGE_SAMPLES, faces, 3)), np.zeros((capacity, EDGE_SAMPLES, faces))
            done = np.zeros(capacity, dtype=bool)
            A[:m], b[:m], done[:m] = self._A[:m], self._b[:m], self._done[:m]
            self._A, self._b, self._done = A, b, done
        self._done[m:] = False  # rows past the kept ones start uncomputed

    def sees(self, checker: Any, vertices: np.ndarray, u: np.ndarray, v: np.ndarray,
             rows: np.ndarray, target: np.ndarray) -> np.ndarray:
        """``(len(rows),)`` bool: the inner-point test of the edges ``u[rows]``–``v[rows]``.

        ``u``, ``v``: all edges (the graph's arrays), ``vertices`` the roadmap's. A
        checker without the batched interface (``chain``, ``camera``) passes every edge.
        """
        chain = getattr(checker, "chain", None)
        camera = getattr(checker, "camera", None)
        rows = np.asarray(rows, dtype=np.int64)
        if chain is None or camera is None or not hasattr(chain, "poses"):
            return np.ones(len(rows), dtype=bool)
        frustum = camera.frustum
        normals, offsets = np.asarray(frustum.normals, float), np.asarray(frustum.offsets, float)
        model = (id(chain), normals.tobytes(), offsets.tobytes())
        with self._lock:
            if (model != self._model or len(u) != len(self._u)
                    or not (np.array_equal(u, self._u) and np.array_equal(v, self._v))):
                self._align(model, len(offsets), u, v)
            todo = rows[~self._done[rows]]
            if len(todo):
                s = np.arange(1, EDGE_SAMPLES + 1) / (EDGE_SAMPLES + 1)
                a, b = vertices[u[todo]], vertices[v[todo]]
                qs = (a[:, None, :] + s[None, :, None] * (b - a)[:, None, :]).reshape(-1, a.shape[1])
                R, c = chain.poses(qs)
                NRt = np.einsum("ki,nji->nkj", normals, R)  # row k: n̂_kᵀ Rᵀ
                self._A[todo] = NRt.reshape(len(todo), EDGE_SAMPLES, len(offsets), 3)
                self._b[todo] = (np.einsum("nkj,nj->nk", NRt, c) + offsets).reshape(
                    len(todo), EDGE_SAMPLES, len(offsets))
                self._done[todo] = True
            A, b_ = self._A[rows], self._b[rows]
        # d_k = n̂_k · Rᵀ (target − c) − offset_k, the frustum's clearance face by face
        d = thin_matmul(A.reshape(-1, 3), np.asarray(target, float)).reshape(b_.shape) - b_
        inside = row_min(d) >= -SLACK  # (rows, samples)
        return row_min(inside) if inside.shape[1] else np.ones(len(rows), dtype=bool)

    def vertex_sees(self, checker: Any, vertices: np.ndarray, target: np.ndarray) -> np.ndarray:
        """``(N,)`` bool: :func:`~dvc_pin.planning.search.seeing_mask` of ``vertices`` from kept poses.

        The same faces as :meth:`sees` at the vertices themselves (kept for the rows seen
        before, computed for new ones), kept where ``min_k d_k > tolerance − SLACK``. A
        checker without the batched interface gets :func:`~dvc_pin.planning.search.seeing_mask`.
        """
        from dvc_pin.planning.search import seeing_mask

        chain = getattr(checker, "chain", None)
        camera = getattr(checker, "camera", None)
        if chain is None or camera is None or not (hasattr(chain, "poses") and hasattr(checker, "tolerance")):
            return seeing_mask(checker, vertices, target)
        normals = np.asarray(camera.frustum.normals, float)
        offsets = np.asarray(camera.frustum.offsets, float)
        model = (id(chain), normals.tobytes(), offsets.tobytes())
        with self._lock:
            have = self._vertex_faces
            if have is None or have[0] != model or len(have[1]) > len(vertices):
                have = (model, np.empty((0, len(offsets), 3)), np.empty((0, len(offsets))))
            m = len(have[1])
            if m < len(vertices):
                R, c = chain.poses(np.asarray(vertices[m:], float))
                NRt = np.einsum("ki,nji->nkj", normals, R)
                have = (model, np.concatenate([have[1], NRt]),
                        np.concatenate([have[2], np.einsum("nkj,nj->nk", NRt, c) + offsets]))
            self._vertex_faces = have
        A, b = have[1][: len(vertices)], have[2][: len(vertices)]
        d = thin_matmul(A.reshape(-1, 3), np.asarray(target, float)).reshape(b.shape) - b
        return np.asarray(row_min(d) > float(checker.tolerance) - SLACK)

    def __reduce__(self) -> tuple[type[EdgePoses], tuple[()]]:
        return (EdgePoses, ())  # a copy starts empty (the lock cannot be pickled)
