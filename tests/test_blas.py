"""thin_matmul: the product ``X @ M`` to rounding, in chunks whatever their size."""

from __future__ import annotations

import numpy as np
import pytest

from dvc_pin import _blas
from dvc_pin._blas import thin_matmul


@pytest.mark.parametrize("rows", [0, 1, 7, 2730, 2731, 5000, 50_000])
@pytest.mark.parametrize("shape", [(3,), (3, 3), (3, 1), (6, 4)])
def test_thin_matmul_is_the_product(rows, shape):
    rng = np.random.default_rng(rows)
    X = rng.normal(size=(rows, shape[0])) * 10.0 ** rng.integers(-3, 4, size=(rows, 1))
    M = rng.normal(size=shape)
    got = thin_matmul(X, M)
    assert got.shape == (X @ M).shape and got.dtype == (X @ M).dtype
    _assert_product(got, X, M)
    np.testing.assert_array_equal(thin_matmul(X, M), got)  # the same bits each time


def _assert_product(got, X, M):
    want = np.einsum("nk,k...->n...", X, M)  # no BLAS
    scale = np.abs(X).sum(axis=1).reshape((-1,) + (1,) * (M.ndim - 1)) * np.abs(M).max()
    assert np.all(np.abs(got - want) <= 8 * np.finfo(float).eps * scale)


@pytest.mark.parametrize("limit", [1, 5, 64])
def test_chunks_of_any_size_give_the_same_rows(monkeypatch, limit):
    rng = np.random.default_rng(limit)
    X, v, M = rng.normal(size=(1000, 3)), rng.normal(size=3), rng.normal(size=(3, 3))
    monkeypatch.setattr(_blas, "GEMV_ELEMENTS", limit)
    monkeypatch.setattr(_blas, "GEMM_WORK", limit)
    _assert_product(thin_matmul(X, v), X, v)
    _assert_product(thin_matmul(X, M), X, M)
    _assert_product(thin_matmul(X[::2], M), X[::2], M)  # a strided view
