"""Run one function in several threads at once, switching between them as often as possible."""

from __future__ import annotations

import sys
import threading
from collections.abc import Callable


def race(work: Callable[[int], None], n_threads: int = 4) -> None:
    """Call ``work(k)`` for ``k = 0 .. n_threads - 1``, each in its own thread, all released together.

    The interpreter switches threads every 10 µs meanwhile, so the threads interleave
    inside the calls under test, not only between them. An exception raised in a
    thread is raised here, in the test's thread.
    """
    barrier = threading.Barrier(n_threads)
    errors: list[BaseException] = []

    def run(k: int) -> None:
        try:
            barrier.wait()
            work(k)
        except BaseException as exc:  # noqa: BLE001 - re-raised below, in the test's thread
            errors.append(exc)

    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-5)
    try:
        threads = [threading.Thread(target=run, args=(k,)) for k in range(n_threads)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    finally:
        sys.setswitchinterval(interval)
    if errors:
        raise errors[0]
