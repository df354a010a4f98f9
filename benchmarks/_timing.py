"""The one interleaved timer of the benchmarks: old and new (or case after case) run in turn.

The machine is shared, so the functions are called A, B, A, B, ... rather than
each in a block of its own: a change in load then hits all of them alike.
"""

import multiprocessing
import statistics
import time


def interleaved(fns, repeat, *, scale=1.0, samples=False):
    """Median wall and CPU time of each of `fns`, called in turn `repeat` times.

    `fns` is a dict of name -> function or a sequence of functions, called with
    no argument. Returns the same kind (dict or list) of (wall, CPU) pairs, in
    seconds times `scale` (``scale=1e3``: milliseconds); with `samples`, each pair
    holds the lists of all `repeat` times instead of their medians.
    """
    items = list(fns.items()) if isinstance(fns, dict) else list(enumerate(fns))
    wall = {k: [] for k, _ in items}
    cpu = {k: [] for k, _ in items}
    for _ in range(repeat):
        for k, fn in items:
            t0, c0 = time.perf_counter(), time.process_time()
            fn()
            wall[k].append(time.perf_counter() - t0)
            cpu[k].append(time.process_time() - c0)
    if samples:
        out = {k: ([t * scale for t in wall[k]], [t * scale for t in cpu[k]]) for k, _ in items}
    else:
        out = {k: (statistics.median(wall[k]) * scale, statistics.median(cpu[k]) * scale) for k, _ in items}
    return out if isinstance(fns, dict) else [out[k] for k, _ in items]


def _burn():
    t0 = time.perf_counter()
    x = 0
    for i in range(3_000_000):
        x += i
    return time.perf_counter() - t0


def _burn_when(go, out):
    go.wait()
    out.put(_burn())


def cores_free(n=2):
    """How many cores this process is getting now, about: n busy processes at once against
    one alone (a virtual machine may lend its second core only some minutes). Printed
    beside the figures, so that a wall time from a one-core minute is read as one.

    Examples
    --------
    >>> 0.5 < cores_free() < 4  # doctest: +SKIP
    True
    """
    ctx = multiprocessing.get_context("spawn")  # (no fork of a process with threads)
    go, out = ctx.Event(), ctx.Queue()
    procs = [ctx.Process(target=_burn_when, args=(go, out)) for _ in range(n)]
    for p in procs:
        p.start()
    time.sleep(0.5)  # they start up and wait
    alone = _burn()
    go.set()
    together = max(out.get() for _ in procs)
    for p in procs:
        p.join()
    return min(n * alone / together, float(n))
