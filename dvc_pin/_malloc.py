"""Pool workers that keep the memory they free: glibc's malloc thresholds, fixed (:func:`keep_freed_memory`).

The level-by-level batch (:mod:`dvc_pin.collision.batch`) makes and drops numpy arrays
of a few hundred kB to a few MB at every level of every chunk. glibc's malloc serves a
block above its *mmap threshold* by a fresh mapping and gives a mapping back when the
block is freed, and it returns the free memory at the top of its heap to the system
once that exceeds its *trim threshold*; both thresholds move with the sizes freed
(glibc's dynamic thresholds). On the batch's pattern the memory keeps going back and
coming again, and each page that comes again costs a minor page fault (the kernel
zeroes it). The eager 1000/100 bin builds on two workers, back to back in one run:

- ``sampler="view"``, seed 7: ~480,000 minor faults and 0.8 s of system time (8 % of
  the workers' CPU time), 6.1 s; with both thresholds fixed (32 MiB and 128 MiB here)
  the workers keep what they free and reuse it: ~34,000 faults, 0.1 s, 5.8 s;
- the defaults (``sampler="joints"``, seed 0), on a busier hour: 0.8–1.0 million
  faults, 1.4–2.0 s of system time, 8.2–8.4 s; fixed: 22,000–34,000 faults, 0.1 s,
  7.4 s.

Only the processes dvc_pin starts for itself call it (the default pool of
:func:`~dvc_pin.planning.parallel.certify_edges`, as its initializer): a worker lives for
one build, and what it keeps it gives back when it exits. The calling process is never
changed (a caller checking in its own process can start it with glibc's
``MALLOC_MMAP_THRESHOLD_=33554432 MALLOC_TRIM_THRESHOLD_=134217728`` for the same effect:
the serial view build, ``workers=1``, took 9.4 s instead of 10.1 s). The cost is memory: a
worker keeps up to :data:`TRIM_THRESHOLD` of freed heap.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import platform

__all__ = ["MMAP_THRESHOLD", "TRIM_THRESHOLD", "keep_freed_memory"]

MMAP_THRESHOLD = 32 << 20  # [bytes] blocks up to this come from the heap, not from a mapping each
TRIM_THRESHOLD = 128 << 20  # [bytes] free memory kept at the top of the heap before any goes back

_M_TRIM_THRESHOLD = -1  # glibc's mallopt parameters (malloc.h)
_M_MMAP_THRESHOLD = -3


def keep_freed_memory(mmap_threshold: int = MMAP_THRESHOLD, trim_threshold: int = TRIM_THRESHOLD) -> bool:
    """Fix glibc's mmap and trim thresholds in this process; True when both were set.

    A no-op returning False where the C library is not glibc (macOS, Windows, musl):
    their allocators have no such thresholds, and nothing else is changed.
    """
    if platform.system() != "Linux" or platform.libc_ver()[0] != "glibc":
        return False
    try:
        mallopt = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6").mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
    mmap_set = mallopt(_M_MMAP_THRESHOLD, int(mmap_threshold))
    return bool(mmap_set and mallopt(_M_TRIM_THRESHOLD, int(trim_threshold)))
