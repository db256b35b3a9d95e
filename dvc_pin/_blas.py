"""Products of a tall array by a small matrix on one BLAS thread (:func:`thin_matmul`), and :func:`row_min`.

The batched kinematics and the planner's frustum tests multiply tall arrays (``N`` rows
of 3) by a 3-vector or a 3 × 3 matrix. OpenBLAS runs such a product on several threads
once it is large (a matrix-vector product from ``m · n ≥ 9216`` elements, a matrix
product from ``m · n · k ≥ 262144``); for these thin shapes the threads' start-up and
synchronisation cost more than the arithmetic they share, and on a loaded 2-core
machine much more (a lazy query's median time on the bin-picking cell: 78 ms with
threads, 44 ms with ``OPENBLAS_NUM_THREADS=1``). :func:`thin_matmul` cuts the rows into
chunks below those sizes, so each call stays on the calling thread whatever the BLAS
settings. Each output row depends only on its input row and the matrix, so the chunks
give the product ``X @ M`` to rounding (a chunk of a few rows may be summed by another
kernel than a long one, a last-bit difference; tested).
"""

from __future__ import annotations

import numpy as np

__all__ = ["row_min", "thin_matmul"]

GEMV_ELEMENTS = 8192  # elements of X per matrix-vector call (OpenBLAS threads from 9216)
GEMM_WORK = 131_072  # m · n · k per matrix-matrix call (OpenBLAS threads from 262144)


def thin_matmul(X: np.ndarray, M: np.ndarray) -> np.ndarray:
    """``X @ M`` for ``X`` of shape ``(rows, k)`` and ``M`` of shape ``(k,)`` or ``(k, n)``, in row chunks.

    Chunks of at most :data:`GEMV_ELEMENTS` elements of ``X`` (``M`` a vector) or
    :data:`GEMM_WORK` multiply-adds (``M`` a matrix), each below the size from which
    OpenBLAS would use more than one thread.
    """
    X, M = np.asarray(X), np.asarray(M)
    k = max(1, X.shape[1])
    rows = GEMV_ELEMENTS // k if M.ndim == 1 else GEMM_WORK // (k * max(1, M.shape[1]))
    rows = max(1, rows)
    if len(X) <= rows:
        return X @ M
    out = np.empty((len(X), *M.shape[1:]), dtype=np.result_type(X, M))
    for i in range(0, len(X), rows):
        np.matmul(X[i:i + rows], M, out=out[i:i + rows])
    return out


def row_min(d: np.ndarray) -> np.ndarray:
    """``d.min(axis=-1)`` for a short last axis (a frustum's faces), one ``np.minimum`` per column.

    numpy's reduction over a last axis of 4 costs about fifteen times the elementwise
    minimum of its columns on the planner's arrays; the minimum is exact, so the result
    is the same (NaN propagates in both).
    """
    d = np.asarray(d)
    if d.shape[-1] == 0:
        return d.min(axis=-1)  # numpy's error for an empty axis
    out = d[..., 0].copy()
    for k in range(1, d.shape[-1]):
        np.minimum(out, d[..., k], out=out)
    return out
