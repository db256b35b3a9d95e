"""Certifying a roadmap's candidate edges, in this process or on a pool of workers.

The candidate edges are cut into chunks of a fixed size (:data:`CHUNK`, never derived
from the number of workers) and each chunk is certified by one task; the verdicts are
written back at the chunk's rows, so the result is in edge order whatever the order the
tasks finish in: the roadmap depends on its seed only.

Where the tasks run:

- :class:`SerialExecutor`: in the calling process, with the caller's checker;
- the default process pool (``workers > 1``; its workers keep the memory they free,
  :mod:`dvc_pin._malloc`) or any caller's
  ``concurrent.futures.Executor`` (a process pool under any start method, a thread pool,
  a dask client's ``get_executor()``): the checker is pickled once, its bytes shipped
  with every chunk and unpickled once per worker process and thread.

Workers check exactly the caller's model. A :class:`~dvc_pin.collision.CollisionChecker`
pickles as its robot (compactly: the model and the collision meshes as arrays, with every
edit made in code, e.g. a camera body added or a moved base), its scene's obstacles as
shape specs and its settings — nothing is re-read from a scene or mesh file, which may
have changed since it was loaded — together with its
:meth:`~dvc_pin.collision.CollisionChecker.fingerprint`. The unpickled copy recomputes
its fingerprint and raises :class:`~dvc_pin.errors.ModelMismatchError` if it differs, so
a chunk is never certified on another model. A UR5 checker with self-collision is about
0.2 MB (Pinocchio's own serialisation of its meshes' bounding-volume trees was 186 MB).

The one piece of module state is that worker-side cache (:data:`_WORKER_CHECKERS`):
for each worker thread, the last checker it unpickled, under the hash of its bytes. A
thread reads and writes its own entry only, so the cache holds one checker per worker
thread at most and no checker is ever shared between threads.
"""

from __future__ import annotations

import concurrent.futures as cf
import hashlib
import os
import pickle
import threading
from collections.abc import Callable
from typing import Any

import numpy as np

from dvc_pin._malloc import keep_freed_memory
from dvc_pin.planning.protocols import ChecksMany, CollisionChecking, clearance_lower_bound

__all__ = ["CHUNK", "SerialExecutor", "certify_edges", "check_segments"]

CHUNK = 512  # edges per task (one check_many call): fixed, so chunking never depends on the worker count
# (512: the eager 1000/100 bin build's edges took 17.8 s on 2 workers, against 24.9 s at 64,
# 18.9 s at 1024 and 22.0 s at 2048)


class SerialExecutor(cf.Executor):
    """An Executor that runs every task at once in the calling process (no pool)."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> cf.Future[Any]:  # noqa: D102
        future: cf.Future[Any] = cf.Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # noqa: BLE001 - handed back through the future
            future.set_exception(exc)
        return future


def check_segments(checker: CollisionChecking, q_a: np.ndarray, q_b: np.ndarray) -> np.ndarray:
    """Certify segments ``q_a[i] → q_b[i]``.

    A checker that can certify many segments in one call (:class:`ChecksMany`, e.g. a
    :class:`~dvc_pin.collision.CollisionChecker`, level by level:
    :mod:`dvc_pin.collision.batch`) gets the whole chunk at once; any other is called
    per segment.

    Returns:
        One row per segment: (collision_free as 0/1, evaluations, distance queries,
        certified clearance lower bound [m] or nan).
    """
    if isinstance(checker, ChecksMany):
        return np.asarray(checker.check_many(q_a, q_b), dtype=float).reshape(len(q_a), 4)
    out = np.empty((len(q_a), 4))
    for i in range(len(q_a)):
        result = checker.check(q_a[i], q_b[i])
        out[i] = (
            bool(result.collision_free),
            result.evaluations,
            result.distance_queries,
            clearance_lower_bound(result),
        )
    return out


# worker side: thread id -> (hash of the pickled checker, the checker unpickled from it)
_WORKER_CHECKERS: dict[int, tuple[str, CollisionChecking]] = {}


def _check_chunk_in_worker(token: str, blob: bytes, q_a: np.ndarray, q_b: np.ndarray) -> np.ndarray:
    """A task on a pool: unpickle the checker once per worker process and thread, then check."""
    key = threading.get_ident()
    cached = _WORKER_CHECKERS.get(key)
    if cached is None or cached[0] != token:
        cached = _WORKER_CHECKERS[key] = (token, pickle.loads(blob))
    return check_segments(cached[1], q_a, q_b)


def _executor_workers(executor: cf.Executor) -> int:
    """How many workers a caller's executor has (1 when it does not say)."""
    # ProcessPoolExecutor and ThreadPoolExecutor keep it in a private attribute only
    return int(getattr(executor, "_max_workers", 1) or 1)


def certify_edges(
    checker: CollisionChecking,
    vertices: np.ndarray,
    pairs: np.ndarray,
    executor: cf.Executor | None,
    *,
    progress: bool,
    workers: int | None = None,
) -> tuple[np.ndarray, int]:
    """Certify every candidate edge ``vertices[i] → vertices[j]`` for ``(i, j)`` in ``pairs``.

    Args:
        checker: the collision checker (picklable unless ``executor`` is a
            :class:`SerialExecutor` or ``workers`` is 1).
        vertices: ``(N, nq)`` configurations.
        pairs: ``(E, 2)`` vertex indices.
        executor: where the chunks run; None: a process pool of ``workers`` processes
            made and shut down here (or this process when ``workers`` is 1), whose
            workers keep the memory they free (:func:`~dvc_pin._malloc.keep_freed_memory`).
        progress: show a tqdm progress bar.
        workers: processes of the default pool (default ``os.cpu_count()``); ignored
            when ``executor`` is given.

    Returns:
        The ``(E, 4)`` verdicts in edge order (rows as :func:`check_segments`) and the
        number of workers that checked them (0 when there was no edge).
    """
    n = len(pairs)
    verdicts = np.zeros((n, 4))
    if n == 0:
        return verdicts, 0
    own_pool = executor is None
    if executor is None:
        workers = int(workers or os.cpu_count() or 1)
        executor = (cf.ProcessPoolExecutor(max_workers=workers, initializer=keep_freed_memory) if workers > 1
                    else SerialExecutor())
    else:
        workers = _executor_workers(executor)
    from tqdm.auto import tqdm

    serial = isinstance(executor, SerialExecutor)
    blob = b"" if serial else pickle.dumps(checker, protocol=pickle.HIGHEST_PROTOCOL)
    token = hashlib.sha256(blob).hexdigest()[:16]
    try:
        futures = {}
        for s in range(0, n, CHUNK):
            e = min(s + CHUNK, n)
            q_a, q_b = vertices[pairs[s:e, 0]], vertices[pairs[s:e, 1]]
            if serial:
                future = executor.submit(check_segments, checker, q_a, q_b)
            else:  # ship the pickled checker, unpickled once per worker
                future = executor.submit(_check_chunk_in_worker, token, blob, q_a, q_b)
            futures[future] = (s, e)
        with tqdm(total=n, desc="certifying edges", unit="edge", disable=not progress,
                  leave=False) as bar:
            for future in cf.as_completed(futures):
                s, e = futures[future]
                verdicts[s:e] = future.result()
                bar.update(e - s)
    finally:
        if own_pool:
            executor.shutdown(wait=True, cancel_futures=True)
    return verdicts, int(workers)
