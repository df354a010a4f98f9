"""mesh2shapemap speed: a 131k-face torus knot at 1024², 2x2 samples.

    python benchmarks/bench_mesh.py [--repeat N] [--size 1024] [--no-raster]
    python benchmarks/bench_mesh.py --two-sided [--repeat 5]   # issue 18: within 1.2x of one-sided

Prints the end-to-end time (read the mesh file, trace, shade, write a 16-bit
PNG) per backend, median of N, and the ray rates of Embree and of trimesh's
pure-Python engine side by side; the pure-Python engine is timed on a slice of
the same rays and its full-job time extrapolated from its rate.

``--two-sided`` times instead the Embree run end to end with and without the
back map (``two_sided=True``, writing ``map.png`` and ``map_back.png``), in
turn (one-sided, two-sided, one-sided, ...) so that load changes hit both
alike, and prints the ratio beside the issue's target (1.2x), with the CPU
time and the load average.
"""

import os

import argparse
import statistics
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

import shapemaps.render as render
from shapemaps.authoring.mesh import image_extent, mesh_to_shapemap, view_rotation
from shapemaps.authoring.mesh._rays import RAY_ENGINES
from shapemaps.authoring.mesh._shapes import torus_knot
from shapemaps.authoring.mesh._view import sample_grid


def timed(fn, repeat):
    walls, cpus, out = [], [], None
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        out = fn()
        walls.append(time.perf_counter() - t)
        cpus.append(time.process_time() - c)
    return statistics.median(walls), statistics.median(cpus), out


def view_rays(mesh, size, samples):
    R = view_rotation()
    window = image_extent(mesh.vertices @ R.T, (size, size))
    xs, ys = sample_grid((size, size), window, samples)
    X, Y = np.meshgrid(xs, ys)
    z0 = float(mesh.vertices[:, 2].max()) + 1.0
    origins = np.stack([X.ravel(), Y.ravel(), np.full(X.size, z0)], axis=1)
    return origins, np.array([0.0, 0.0, -1.0])


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--size", type=int, default=1024)
    p.add_argument("--samples", type=int, default=2)
    p.add_argument("--no-raster", action="store_true")
    p.add_argument("--two-sided", action="store_true", help="one-sided vs --two-sided, in turn (issue 18)")
    args = p.parse_args(argv)
    warnings.simplefilter("ignore")  # a few grazing rays are counted, not news here
    if args.two_sided:
        return two_sided(args)

    mesh = torus_knot(segments=2048, sides=32)
    S, N = args.size, args.samples
    print(f"mesh: torus knot, {len(mesh.faces)} faces; image {S}x{S}, {N}x{N} samples; "
          f"median of {args.repeat} (machine shared with other developers)")
    with tempfile.TemporaryDirectory() as tmp:
        src, out = Path(tmp) / "knot.ply", Path(tmp) / "map.png"
        mesh.export(src)
        backends = ["embree"] + ([] if args.no_raster else ["raster"])
        for backend in backends:
            def job():
                sm, rep = mesh_to_shapemap(src, size=S, samples=N, backend=backend, return_report=True)
                render.write_shapemap(out, sm)
                return rep
            wall, cpu, rep = timed(job, args.repeat)
            print(f"end to end {backend:8s}: {wall:6.2f} s wall, {cpu:6.2f} s CPU "
                  f"({rep.rays} first-hit rays, {rep.thickness_rays} thickness rays)")

    origins, direction = view_rays(mesh, S, N)
    emb = RAY_ENGINES["embree"](mesh, eps=1e-5 * float(mesh.scale))
    tri = RAY_ENGINES["triangle"](mesh, eps=1e-5 * float(mesh.scale))
    centres, _ = view_rays(mesh, S, 1)
    thick = centres[emb.first(centres, direction) >= 0]  # the thickness pass: covered pixel centres
    w_first, _, _ = timed(lambda: emb.first(origins, direction), args.repeat)
    w_all, _, _ = timed(lambda: emb.all(thick, direction), args.repeat)
    rng = np.random.default_rng(0)
    few = origins[rng.choice(len(origins), 20000, replace=False)]
    t_first, _, _ = timed(lambda: tri.first(few, direction), 1)
    few_thick = thick[rng.choice(len(thick), 10000, replace=False)]
    t_all, _, _ = timed(lambda: tri.all(few_thick, direction), 1)
    r = {"embree first": len(origins) / w_first, "embree all": len(thick) / w_all,
         "triangle first": len(few) / t_first, "triangle all": 10000 / t_all}
    print(f"{'rays/s':14s} {'first hit':>12s} {'all hits':>12s}")
    print(f"{'embree':14s} {r['embree first']:12.3g} {r['embree all']:12.3g}   "
          f"({len(origins)} and {len(thick)} rays)")
    print(f"{'trimesh (py)':14s} {r['triangle first']:12.3g} {r['triangle all']:12.3g}   "
          f"(20000 and 10000 rays, extrapolated)")
    print(f"{'gain':14s} {r['embree first'] / r['triangle first']:11.0f}x "
          f"{r['embree all'] / r['triangle all']:11.0f}x")
    est = len(origins) / r["triangle first"] + len(thick) / r["triangle all"]
    print(f"the same rays with trimesh's pure-Python engine: about {est:.0f} s "
          f"(Embree: {len(origins) / r['embree first'] + len(thick) / r['embree all']:.2f} s)")


def two_sided(args):
    mesh = torus_knot(segments=2048, sides=32)
    S, N = args.size, args.samples
    print(f"mesh: torus knot, {len(mesh.faces)} faces; image {S}x{S}, {N}x{N} samples; embree; "
          f"{args.repeat} runs of each, in turn; load average {os.getloadavg()[0]:.1f}")
    with tempfile.TemporaryDirectory() as tmp:
        src, out = Path(tmp) / "knot.ply", Path(tmp) / "map.png"
        mesh.export(src)

        def one():
            render.write_shapemap(out, mesh_to_shapemap(src, size=S, samples=N))

        def two():
            sm, back = mesh_to_shapemap(src, size=S, samples=N, two_sided=True)
            render.write_back_map(render.back_map_path(out), back)
            render.write_shapemap(out, sm)

        times = {"one-sided": ([], []), "two-sided": ([], [])}
        one(), two()  # warm
        for _ in range(args.repeat):
            for name, fn in (("one-sided", one), ("two-sided", two)):
                t, c = time.perf_counter(), time.process_time()
                fn()
                times[name][0].append(time.perf_counter() - t)
                times[name][1].append(time.process_time() - c)
    med = {k: (statistics.median(w), statistics.median(c)) for k, (w, c) in times.items()}
    for name, (w, c) in med.items():
        print(f"{name:10s}: {w:6.2f} s wall, {c:6.2f} s CPU (median)")
    print(f"two-sided / one-sided: {med['two-sided'][0] / med['one-sided'][0]:.2f}x wall, "
          f"{med['two-sided'][1] / med['one-sided'][1]:.2f}x CPU (target: within 1.2x); "
          f"load average now {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
