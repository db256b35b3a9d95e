"""The locks of a roadmap: queries read its graph together, a commit writes alone."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["ReadWriteLock", "RoadmapLocks"]


class ReadWriteLock:
    """Many readers at once, or one writer.

    Readers take precedence: a reader waits only while a writer holds the lock, never
    for one that is waiting, so a thread that reads may read again without deadlock. A
    writer waits until no one reads; overlapping readers can delay it, which the roadmap
    accepts: its one writer records what a query learnt about lazy edges once that
    query's reading has ended, and a thread that plans is either reading or committing.
    """

    def __init__(self) -> None:
        self._condition = threading.Condition(threading.Lock())
        self._readers = 0
        self._writing = False

    @contextmanager
    def reading(self) -> Iterator[None]:
        """Hold the lock shared for the ``with`` block."""
        with self._condition:
            while self._writing:
                self._condition.wait()
            self._readers += 1
        try:
            yield
        finally:
            with self._condition:
                self._readers -= 1
                if self._readers == 0:
                    self._condition.notify_all()

    @contextmanager
    def writing(self) -> Iterator[None]:
        """Hold the lock exclusively for the ``with`` block."""
        with self._condition:
            while self._writing or self._readers:
                self._condition.wait()
            self._writing = True
        try:
            yield
        finally:
            with self._condition:
                self._writing = False
                self._condition.notify_all()


class RoadmapLocks:
    """A roadmap's lock; a copy or an unpickled roadmap gets a fresh one.

    Attributes:
        graph: a :class:`ReadWriteLock` on the graph: queries read under it,
            :meth:`~dvc_pin.planning.Roadmap.commit_lazy_edges` writes under it.
    """

    def __init__(self) -> None:
        self.graph = ReadWriteLock()

    def __reduce__(self) -> tuple[type[RoadmapLocks], tuple[()]]:
        return (RoadmapLocks, ())
