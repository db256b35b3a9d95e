"""The endpoint cache: all-pair distances (and radii) of recent segment ends.

A roadmap vertex ends many edges, so the checker remembers, per configuration that
was a segment end, the distances of every pair there and, once computed, the radii
``D`` of :mod:`dvc_pin.travel.body`. The geometry never changes and distances do not
depend on the order of the checks (GJK is not warm-started), so a remembered value
*is* the value: the cache changes how much is computed, never a verdict or a count
of the certificate.

Threads share one cache. Insertion and eviction hold a lock; a lookup is one
``dict.get`` (atomic in CPython), and filling in an entry's radii is one attribute
store. Two threads missing the same end both compute it and store equal values: a race
costs recomputation only.
"""

from __future__ import annotations

import threading

import numpy as np

from dvc_pin.errors import BadParameterError

__all__ = ["CACHE_SIZE", "EndpointCache", "EndpointEntry"]

CACHE_SIZE = 4096  # segment ends remembered


class EndpointEntry:
    """One remembered segment end: every pair's distance, and the radii ``D`` (or None)."""

    __slots__ = ("distances", "radii")

    def __init__(self, distances: np.ndarray):
        self.distances = distances
        self.radii: np.ndarray | None = None


class EndpointCache:
    """The last ``size`` segment ends, keyed by the configuration's bytes (oldest evicted first).

    Args:
        size: how many ends to remember, at least 1.
    """

    def __init__(self, size: int = CACHE_SIZE):
        if int(size) < 1:
            raise BadParameterError(f"size must be at least 1, got {size!r}")
        self.size = int(size)
        self._entries: dict[bytes, EndpointEntry] = {}
        self._lock = threading.Lock()
        self.get = self._entries.get  # the hot path: one dict lookup, no lock

    def add(self, key: bytes, distances: np.ndarray) -> EndpointEntry:
        """Remember a copy of ``distances`` under ``key``; the oldest end goes when full.

        If another thread stored ``key`` meanwhile, its (equal) entry is kept and returned.
        """
        entry = EndpointEntry(distances.copy())
        with self._lock:
            entries = self._entries
            existing = entries.get(key)
            if existing is not None:
                return existing
            if len(entries) >= self.size:
                del entries[next(iter(entries))]
            entries[key] = entry
        return entry

    def clear(self) -> None:
        """Forget every end."""
        with self._lock:
            self._entries.clear()

    def __len__(self) -> int:
        return len(self._entries)
