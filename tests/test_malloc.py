"""The default pool's workers keep the memory they free (dvc_pin/_malloc.py).

The pattern that made the build's workers fault: arrays of a few hundred kB to a few MB
made and dropped over and over. In a fresh interpreter it takes hundreds of thousands of
minor page faults with glibc's dynamic thresholds and a few thousand with
:func:`keep_freed_memory`; the pool of ``certify_edges`` runs it in every worker.
"""

from __future__ import annotations

import platform
import resource
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from dvc_pin import _malloc
from dvc_pin.planning import parallel

GLIBC = platform.system() == "Linux" and platform.libc_ver()[0] == "glibc"
SIZES = (300_000, 50_000, 400_000, 20_000, 600_000)  # float64 elements of the arrays made and dropped

_CHURN = f"""
import resource, sys
import numpy as np
from dvc_pin._malloc import keep_freed_memory
applied = keep_freed_memory() if sys.argv[1] == "keep" else False
start = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(60):
    arrays = [np.ones(n) for n in {SIZES}]
    del arrays
print(applied, resource.getrusage(resource.RUSAGE_SELF).ru_minflt - start)
"""


def _churn(mode: str) -> tuple[bool, int]:
    out = subprocess.run([sys.executable, "-c", _CHURN, mode], capture_output=True, text=True, check=True)
    applied, faults = out.stdout.split()
    return applied == "True", int(faults)


@pytest.mark.skipif(not GLIBC, reason="glibc's malloc thresholds")
def test_kept_memory_is_not_faulted_in_again():
    applied, kept = _churn("keep")
    assert applied
    _, dynamic = _churn("dynamic")
    assert dynamic > 20_000  # the premise: with glibc's dynamic thresholds the pages come again
    assert kept * 10 < dynamic


@pytest.mark.skipif(GLIBC, reason="only where the C library is not glibc")
def test_elsewhere_nothing_is_changed():
    assert _malloc.keep_freed_memory() is False


class _Churning:
    """A stand-in checker whose every check makes the churn and reports its faults as its evaluations."""

    def check(self, q_a, q_b):
        start = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
        for _ in range(20):
            arrays = [np.ones(n) for n in SIZES]
            del arrays
        faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt - start
        return SimpleNamespace(collision_free=True, evaluations=faults, distance_queries=0, certificate=None)


@pytest.mark.skipif(not GLIBC, reason="glibc's malloc thresholds")
def test_the_default_pool_sets_up_its_workers_with_it():
    vertices = np.zeros((9, 2))
    pairs = np.array([[i, i + 1] for i in range(8)])
    on_pool, workers = parallel.certify_edges(_Churning(), vertices, pairs, None, progress=False, workers=2)
    assert workers == 2 and on_pool[:, 0].all()
    # the eight checks are one chunk, run by one worker: after the first, the memory is its own
    assert np.median(on_pool[:, 1]) < 2_000
    for row in on_pool:
        assert row[1] < 20 * len(SIZES) * max(SIZES) * 8 / 4096 / 10  # a tenth of faulting every array in
