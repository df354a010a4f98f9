"""Benchmark sketch2shapemap: a silhouette at 1024² and 2048², end to end.

    python benchmarks/bench_sketch.py [--repeat 3] [--sizes 1024,2048] [--no-spsolve]

Prints the median wall time (time.perf_counter) of N runs of

* ``cli``: ``sketch2shapemap in.png -o out.png -q`` in-process (read the PNG,
  detect, outline, solve x, y and h, write the 16-bit RGBA PNG);
* ``library``: ``sketch_to_shapemap(coverage)`` on the array alone;

and, at 1024², the Poisson system −Δh = 1 of the same silhouette solved three
ways: ``scipy.sparse.linalg.spsolve`` (sparse LU), pyamg Ruge–Stüben AMG on the
fine matrix (setup + one solve, residual 1e-8), and the geometric multigrid the
tool uses (coarse grids rediscretised, cascade first guess, RS at the bottom).
The load average is printed too: the machine is shared, and timings grow
with the load.
"""

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import shapemaps.render as render
from shapemaps.tools.sketch2shapemap import main
from shapemaps.authoring.sketch import sketch_to_shapemap
from shapemaps.authoring.sketch._outline import Outline
from shapemaps.authoring.sketch._fields import solve_fields
from shapemaps.authoring.sketch._solve import DirichletSystem

# A blob of four overlapping disks, (centre row, centre col, radius) in units of the size.
DISKS = ((0.56, 0.5, 0.36), (0.26, 0.3, 0.2), (0.24, 0.72, 0.18), (0.8, 0.82, 0.14))


def silhouette(n):
    """Antialiased coverage of the blob: clip(1/2 + signed distance), float32."""
    rows = np.arange(n, dtype=np.float32)[:, None] + 0.5
    cols = np.arange(n, dtype=np.float32)[None, :] + 0.5
    sd = np.full((n, n), -np.inf, np.float32)
    for cr, cc, r in DISKS:
        np.maximum(sd, r * n - np.hypot(rows - cr * n, cols - cc * n), out=sd)
    return np.clip(0.5 + sd, 0, 1)


def median_time(fn, repeat):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), times


def load():
    return "load %.1f %.1f %.1f" % os.getloadavg()


def bench_size(n, repeat, tmp):
    cov = silhouette(n)
    src = Path(tmp) / f"blob{n}.png"
    out = Path(tmp) / f"blob{n}_map.png"
    render.write_image(src, cov)
    sketch_to_shapemap(cov[: n // 4, : n // 4])  # warm imports (pyamg, cv2) outside the timing
    med, runs = median_time(lambda: main([str(src), "-o", str(out), "-q"]), repeat)
    print(f"{n}x{n} cli      median {med:6.2f} s  runs {', '.join(f'{t:.2f}' for t in runs)}  ({load()})")
    med, runs = median_time(lambda: sketch_to_shapemap(cov), repeat)
    print(f"{n}x{n} library  median {med:6.2f} s  runs {', '.join(f'{t:.2f}' for t in runs)}  ({load()})")


def bench_solvers(n, spsolve):
    import pyamg
    from scipy.sparse.linalg import spsolve as sparse_lu

    outline = Outline.from_coverage(silhouette(n))
    system = DirichletSystem(outline.labels, outline.phi)
    b = np.ones(system.n)
    print(f"{n}x{n} Poisson system: {system.n} unknowns, {system.matrix.nnz} non-zeros")
    if spsolve:
        t = time.perf_counter()
        ref = sparse_lu(system.matrix.tocsc(), b)
        print(f"  scipy spsolve (sparse LU)      {time.perf_counter() - t:6.2f} s  ({load()})")
    else:
        ref = None
    t = time.perf_counter()
    ml = pyamg.ruge_stuben_solver(system.matrix)
    setup = time.perf_counter() - t
    u = ml.solve(b, tol=1e-8, maxiter=100)
    total = time.perf_counter() - t
    err = "" if ref is None else f", max rel. error {np.abs(u - ref).max() / ref.max():.1e}"
    print(f"  pyamg RS, fine matrix          {total:6.2f} s  (setup {setup:.2f}{err})  ({load()})")
    t = time.perf_counter()
    _, h, _, _ = solve_fields(outline, solver="amg")
    total = time.perf_counter() - t
    if ref is not None:
        err = f", max rel. error of h {np.abs(h[system.inside] - ref).max() / ref.max():.1e}"
    print(f"  geometric MG, x + y + h        {total:6.2f} s  (all three fields, assembly included{err})"
          f"  ({load()})")


def run(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--sizes", default="1024,2048")
    p.add_argument("--no-spsolve", action="store_true", help="skip the slow sparse LU")
    args = p.parse_args(argv)
    print(f"python {sys.version.split()[0]}, numpy {np.__version__}, {os.cpu_count()} CPUs")
    with tempfile.TemporaryDirectory() as tmp:
        for n in (int(s) for s in args.sizes.split(",")):
            bench_size(n, args.repeat, tmp)
    bench_solvers(1024, not args.no_spsolve)


if __name__ == "__main__":
    run()
