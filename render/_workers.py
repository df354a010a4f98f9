"""The renderer's worker threads and its recycled arrays, shared by its modules.

OpenCV runs most per-pixel arithmetic on one core and releases the GIL, so
bands of rows on a few Python threads use the others. Fresh memory is zeroed
by the kernel page by page on its first write, which at a frame's size costs
more than the arithmetic written into it; so frame-sized temporaries come from
:func:`empty`, which hands back arrays nothing references any more.
"""

import os
import sys
import threading
from concurrent import futures
from concurrent.futures import ThreadPoolExecutor

import cv2
import numpy as np

_POOL = None
_POOL_LOCK = threading.Lock()


def threads():
    """How many bands to cut work into: OpenCV's threads, at most the cores, at most 4."""
    return max(1, min(cv2.getNumThreads(), os.cpu_count() or 1, 4))


def pool():
    """The renderer's thread pool (made on first use; at most 4 workers)."""
    global _POOL
    with _POOL_LOCK:
        if _POOL is None:
            _POOL = ThreadPoolExecutor(max_workers=max(1, min(4, os.cpu_count() or 1)),
                                       thread_name_prefix="shapemaps")
    return _POOL


def bands(height, n=None):
    """Row cuts [(r0, r1), ...] of `height` rows into `n` (default :func:`threads`) bands."""
    n = threads() if n is None else n
    cuts = [height * i // n for i in range(n + 1)]
    return [(a, b) for a, b in zip(cuts[:-1], cuts[1:]) if b > a]


def run(work, cuts):
    """[work(cut) for cut in cuts] (say from :func:`bands`), on the pool but for the first,
    which runs in this thread (one cut: no thread at all). Returns when every one has
    ended, even when one raised (the bands of a compiled pass read arrays that must
    outlive them), then raises the first band's error."""
    cuts = list(cuts)
    rest = [pool().submit(work, cut) for cut in cuts[1:]]
    try:
        first = [work(cuts[0])] if cuts else []
    finally:
        futures.wait(rest)
    return first + [job.result() for job in rest]


class Recycler:
    """Hands out arrays, reusing those that nothing references any more.

    An array is reused when the recycler holds its only reference
    (``sys.getrefcount``; a view keeps its base referenced), so no array that
    a cache, a caller or a view still holds is ever handed out again. At most
    :data:`IDLE` unreferenced arrays are kept, of at most :data:`IDLE_BYTES` in
    all; arrays beyond :data:`LARGEST` bytes (an 8K frame's) are not kept at all,
    and asking for one lets every idle array go: there memory counts more than
    the page faults.

    Examples
    --------
    >>> r = Recycler()
    >>> a = r.empty((4, 5)); address = a.ctypes.data
    >>> del a                      # nothing holds it: the next one of its shape is it
    >>> r.empty((4, 5)).ctypes.data == address
    True
    >>> b = r.empty((4, 5)); r.empty((4, 5)) is b   # b is held: a new one
    False
    """

    IDLE = 12
    IDLE_BYTES = 96 << 20
    LARGEST = 32 << 20

    def __init__(self, *, idle=IDLE, idle_bytes=IDLE_BYTES, largest=LARGEST):
        self.IDLE, self.IDLE_BYTES, self.LARGEST = idle, idle_bytes, largest
        self._arrays = []
        self._lock = threading.Lock()

    def empty(self, shape, dtype=np.float32):
        shape = tuple(int(n) for n in shape)
        dtype = np.dtype(dtype)
        large = np.prod(shape) * dtype.itemsize > self.LARGEST
        with self._lock:
            if large:  # an 8K frame's arrays: give the idle ones back first, keep none
                self._arrays = [a for a in self._arrays if sys.getrefcount(a) > 3]  # list, a, argument
                return np.empty(shape, dtype)
            idle = []  # indices of unreferenced arrays, oldest first
            for i in range(len(self._arrays)):  # no loop variable: it would hold a reference
                if sys.getrefcount(self._arrays[i]) == 2:  # the list and getrefcount's argument
                    if self._arrays[i].shape == shape and self._arrays[i].dtype == dtype:
                        return self._arrays[i]
                    idle.append(i)
            out = np.empty(shape, dtype)
            idle_bytes = sum(self._arrays[i].nbytes for i in idle)
            drop = set()
            for i in idle:  # let the oldest unreferenced arrays go, down to the limits
                if len(idle) - len(drop) < self.IDLE and idle_bytes + out.nbytes <= self.IDLE_BYTES:
                    break
                drop.add(i)
                idle_bytes -= self._arrays[i].nbytes
            self._arrays = [a for i, a in enumerate(self._arrays) if i not in drop] + [out]
            return out


_RECYCLER = Recycler()
#: A float32 (or `dtype`) array of `shape` with undefined contents, recycled if one is free.
empty = _RECYCLER.empty
