"""mesh2shapemap speed: a 131k-face torus knot at 1024², 2x2 samples.

    python benchmarks/bench_mesh.py [--repeat N] [--size 1024] [--no-raster]

Prints the end-to-end time (read the mesh file, trace, shade, write a 16-bit
PNG) per backend, median of N, and the ray rates of Embree and of trimesh's
pure-Python engine side by side; the pure-Python engine is timed on a slice of
the same rays and its full-job time extrapolated from its rate.
"""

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
    args = p.parse_args(argv)
    warnings.simplefilter("ignore")  # a few grazing rays are counted, not news here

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


if __name__ == "__main__":
    main()
