"""Snell mode beside the artistic mode (issue 8: within 3x at 1080p).

    python benchmarks/bench_snell.py                 # 1080p
    python benchmarks/bench_snell.py --sizes 512 1080p --repeat 15
    python benchmarks/bench_snell.py --two-sided --repeat 15   # issue 18: within 1.5x of symmetric Snell

The layer is a shape map as large as the background holding a glass ball
whose diameter is 0.9 of the shorter side (true normals, so w = 1): the inputs
of ``bench_composite.py``, without the foreground. Every render is "warm": a
:class:`render.Compositor` that has rendered once, so blur pyramids and the
layout are cached. The artistic case drags `a` (the refraction is recomputed
every render); the Snell case drags the index of refraction (the whole ray
path is traced every render); "Snell, cached path" drags the foreground
opacity α_G instead, so the traced path comes from the cache (as it does
while an artist drags anything but η, L, D, w, back or the placement). Wall
time (median) and process CPU time (median, all threads) are printed: on a
shared machine the CPU time is the steadier figure. ``--lookup`` also times
:func:`render._snell.snell_lookup` alone for both crossing methods.

``--two-sided`` (issue 18) adds "Snell, two-sided": the same ball with a back
map (the mirrored front, ``render.back_map_from_shapemap``, so both modes trace
the same object; the two-sided path takes 10 lookups of the back's depth where
the symmetric one takes 7), dragging η, and prints its ratio to the symmetric
Snell mode beside the target (1.5x) and the load average.
"""

import os

import argparse
import itertools

import numpy as np
from _timing import interleaved
from bench_composite import make_inputs  # the same inputs (benchmarks/ is on sys.path when run)

import shapemaps.render as render

SIZES = {"512": (512, 512), "1080p": (1080, 1920), "4k": (2160, 3840)}
CASES = {
    "refraction + Fresnel": dict(gloss=0.0, translucency=0.0, adaptive_blur=0.0),
    "every effect": dict(gloss=3.0, translucency=2.0, adaptive_blur=0.1, alpha_g=0.8),
}
SNELL = dict(optics="snell", object_depth=1.0, bg_distance=2.0)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", nargs="+", default=["1080p"], choices=list(SIZES))
    ap.add_argument("--repeat", type=int, default=9)
    ap.add_argument("--lookup", action="store_true", help="also time snell_lookup alone per method")
    ap.add_argument("--two-sided", action="store_true", help="also Snell with a back map (issue 18)")
    args = ap.parse_args(argv)
    import cv2

    print(f"numpy {np.__version__}, OpenCV {cv2.__version__} ({cv2.getNumThreads()} threads)")
    print(f"{'size':>6} {'case':<22} {'mode':<20} {'wall ms':>8} {'cpu ms':>8} {'x artistic (wall, cpu)':>24}")
    for name in args.sizes:
        h, w = SIZES[name]
        sm, bg, env, _ = make_inputs(h, w)
        comp = render.Compositor(sm, bg, env)
        two = render.Compositor(sm, bg, env, back_map=render.back_map_from_shapemap(sm, object_depth=1.0))
        for case, params in CASES.items():
            base = dict(params, w=1.0)
            a_drag = itertools.cycle(0.6 + np.linspace(-0.05, 0.05, 7))
            eta_drag = itertools.cycle(1.5 + np.linspace(-0.05, 0.05, 7))
            alpha_drag = itertools.cycle(np.linspace(0.5, 1, 7))
            runs = {
                "artistic": lambda: comp.render(**base, a=float(next(a_drag))),
                "Snell": lambda: comp.render(**base, **SNELL, ior=float(next(eta_drag))),
                "Snell, cached path": lambda: comp.render(**{**base, "alpha_g": float(next(alpha_drag))}, **SNELL, ior=1.5),
            }
            if args.two_sided:
                eta_two = itertools.cycle(1.5 + np.linspace(-0.05, 0.05, 7))
                runs["Snell, two-sided"] = lambda: two.render(**base, **SNELL, ior=float(next(eta_two)))
            for fn in runs.values():
                fn()  # warm the pyramids, layout and caches
            times = interleaved(runs, args.repeat, scale=1e3)
            ref = times["artistic"]
            for mode, (wall, cpu) in times.items():
                print(f"{name:>6} {case:<22} {mode:<20} {wall:8.1f} {cpu:8.1f} "
                      f"{wall / ref[0]:11.2f}x {cpu / ref[1]:10.2f}x")
            if args.two_sided:
                (w2, c2), (w1, c1) = times["Snell, two-sided"], times["Snell"]
                print(f"{name:>6} {case:<22} two-sided / symmetric Snell: {w2 / w1:.2f}x wall, {c2 / c1:.2f}x CPU "
                      f"(target: within 1.5x); load average {os.getloadavg()[0]:.1f}")
        if args.lookup:
            from shapemaps.render._snell import snell_lookup

            x, y, d, c = (np.ascontiguousarray(sm[..., i]) for i in range(4))
            kw = dict(ior=1.5, object_depth=1.0, bg_distance=2.0, w=1.0)
            times = interleaved({m: (lambda m=m: snell_lookup(x, y, d, c, method=m, **kw))
                                 for m in ("fixed-point", "march")}, args.repeat, scale=1e3)
            for method, (wall, cpu) in times.items():
                print(f"{name:>6} {'snell_lookup alone':<22} {method:<20} {wall:8.1f} {cpu:8.1f}")


if __name__ == "__main__":
    main()
