"""thin_matmul: the product ``X @ M`` to rounding, in chunks whatever their size."""

from __future__ import annotations

import numpy as np
import pytest

from dvc_pin import _blas
from dvc_pin._blas import row_min, thin_matmul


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


@pytest.mark.parametrize("shape", [(0, 4), (5, 1), (100, 4), (30, 4, 6), (7, 3, 2)])
def test_row_min_is_the_minimum_over_the_last_axis(shape):
    rng = np.random.default_rng(sum(shape))
    d = rng.normal(size=shape)
    if d.size:
        d.flat[0] = np.nan  # propagates, as numpy's min does
    np.testing.assert_array_equal(row_min(d), d.min(axis=-1))
    inside = d > 0.0
    np.testing.assert_array_equal(row_min(inside), np.all(inside, axis=-1))
    assert row_min(d).shape == shape[:-1]
