"""The one interleaved timer of the benchmarks: old and new (or case after case) run in turn.

The machine is shared, so the functions are called A, B, A, B, ... rather than
each in a block of its own: a change in load then hits all of them alike.
"""

import statistics
import time


def interleaved(fns, repeat, *, scale=1.0):
    """Median wall and CPU time of each of `fns`, called in turn `repeat` times.

    `fns` is a dict of name -> function or a sequence of functions, called with
    no argument. Returns the same kind (dict or list) of (wall, CPU) pairs, in
    seconds times `scale` (``scale=1e3``: milliseconds).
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
    out = {k: (statistics.median(wall[k]) * scale, statistics.median(cpu[k]) * scale) for k, _ in items}
    return out if isinstance(fns, dict) else [out[k] for k, _ in items]
