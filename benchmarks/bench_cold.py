"""The cold path's fixed costs at 1080p, stage by stage, interleaved with another checkout.

    python benchmarks/bench_cold.py --against /tmp/old            # CHECKOUT: git archive main | tar -x -C /tmp/old
    python benchmarks/bench_cold.py --repeat 31                   # this checkout alone
    python benchmarks/bench_cold.py --gaussians --repeat 31       # one GaussianBlur against bands, per size

A cold :func:`render.composite` first checks its inputs, lays the layer out and
copies the background outside the layer's box; only then does it blur and look
up. Those first steps cost the same with or without blur, so they weigh most in
the sharp render. Each stage runs here on bench_composite.py's 1080p inputs, as
the renderer calls it: *shape map* (``as_shapemap``: finiteness and range),
*images* (the background's, environment's and foreground's checks), *layout*
(the coverage and foreground boxes and the fields over the box), *copy
outside*; then *gaussians*, the pyramid's blurs at the sizes a cold
refraction + reflection + Fresnel render asks for, and both whole cold renders
(sharp, and with the default adaptive blur: issue 14's target, ≤ 60 ms).

With ``--against`` each stage of the other checkout runs right after this
one's, on the same inputs (A, B, A, B, ...), and the outputs are checked equal.
Figures are medians and ranges of wall time, CPU time (all threads) in
brackets, ms; the load average is printed beside them.
"""

import argparse
import os
import statistics
import sys

import cv2
import numpy as np

import shapemaps.render as render
from _timing import interleaved
from bench_composite import CASES, load_checkout, make_inputs

#: Level sizes and σ of the background pyramid's blurs in a cold 1080p
#: refraction + reflection + Fresnel render (the environment's gloss is wrapped).
GAUSSIANS = [((1208, 1408, 3), 1.0), ((1208, 1408, 3), 1.0), ((1208, 1408, 3), 2 ** 0.5), ((1208, 1408, 3), 2.0),
             ((604, 704, 3), 1.3463), ((604, 704, 3), 2.0), ((302, 352, 3), 1.3463), ((302, 352, 3), 2.0)]
TARGET = 60  # ms, cold 1080p refraction + reflection + Fresnel (issue 14)


def stages(r, sm, bg, env, fg, blur_inputs):
    """name -> (function returning what to compare) for the package `r` (a render module)."""
    fmt, comp, pyr = sys.modules[r.__name__ + "._format"], sys.modules[r.__name__ + "._composite"], \
        sys.modules[r.__name__ + "._pyramid"]
    shape = fmt.as_shapemap(sm)
    lay = comp._Layout(shape, bg.shape[:2], (0, 0), False, fg[:, :, 3])
    region = lay.region(lay.fg_box)

    def layout():
        g = comp._Layout(shape, bg.shape[:2], (0, 0), False, fg[:, :, 3])
        return [g.box, g.fg_box] + [getattr(g.fields, n) for n in ("x", "y", "d", "c", "dx", "dy", "length",
                                                                    "dlen", "cols", "rows", "uncovered")]

    def outside():
        out = comp._copy_outside(bg, region)
        out[region] = 0
        return out

    sharp, blurred = CASES["refr+refl+Fresnel, sharp"], CASES["refr+refl+Fresnel"]
    return {
        "shape map": lambda: fmt.as_shapemap(sm).data,
        "images": lambda: [comp._load(a, n) for a, n in ((bg, "background"), (env, "environment"),
                                                          (fg, "foreground"))],
        "layout": layout,
        "copy outside": outside,
        "gaussians": lambda: [pyr._gaussian(img, s, cv2.BORDER_REPLICATE) for img, s in blur_inputs],
        "cold, sharp": lambda: r.composite(sm, bg, env, fg, **sharp),
        "cold, r+r+F": lambda: r.composite(sm, bg, env, fg, **blurred),
    }


def gaussians(repeat):
    """One cv2.GaussianBlur against bands of rows on the worker threads, per level size, interleaved."""
    from shapemaps.render import _pyramid

    print(f"_gaussian at the pyramid's level sizes: one call against bands, interleaved; ms wall (CPU), "
          f"medians of {repeat}; the renderer takes bands below {_pyramid._OWN_THREADS} pixels")
    rng = np.random.default_rng(0)
    for shape, s in sorted(set(GAUSSIANS)) + [((536, 792, 3), 3.0)]:
        image = rng.random(shape, np.float32)
        border = cv2.BORDER_REPLICATE
        fns = {"one call": lambda: _pyramid._gaussian(image, s, border, bands=False),
               "bands": lambda: _pyramid._gaussian(image, s, border, bands=True)}
        assert np.array_equal(fns["one call"](), fns["bands"]()), (shape, s)
        l0 = os.getloadavg()[0]
        times = interleaved(fns, repeat, scale=1e3)
        print(f"  {str(shape):<15} σ {s:<6.4g} " + "  ".join(f"{k} {w:6.2f} ({c:6.2f})" for k, (w, c) in times.items())
              + f"  same: yes  load {l0:.1f}-{os.getloadavg()[0]:.1f}", flush=True)


def same(a, b):
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray):
        return a.shape == b.shape and a.dtype == b.dtype and np.array_equal(a, b)
    return a == b


def fmt_ms(walls, cpus):
    return (f"{statistics.median(walls) * 1e3:6.2f} ({statistics.median(cpus) * 1e3:6.2f}) "
            f"[{min(walls) * 1e3:.1f}-{max(walls) * 1e3:.1f}]")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", metavar="CHECKOUT", help="also time this other checkout, interleaved")
    ap.add_argument("--repeat", type=int, default=21)
    ap.add_argument("--stages", nargs="+", help="only these stages (default: all)")
    ap.add_argument("--gaussians", action="store_true",
                    help="instead: one GaussianBlur against bands at each level size (this checkout)")
    args = ap.parse_args(argv)
    if args.gaussians:
        gaussians(args.repeat)
        return 0
    sm, bg, env, fg = make_inputs(1080, 1920)
    rng = np.random.default_rng(0)
    blur_inputs = [(rng.random(shape, np.float32), s) for shape, s in GAUSSIANS]
    renderers = {"this": render}
    if args.against:
        renderers["other"] = load_checkout(args.against)
    table = {k: stages(r, sm, bg, env, fg, blur_inputs) for k, r in renderers.items()}
    names = args.stages or list(table["this"])
    print(f"numpy {np.__version__}, OpenCV {cv2.__version__} ({cv2.getNumThreads()} threads), {os.cpu_count()} CPUs; "
          f"1080p; ms wall (CPU, all threads) [range], medians of {args.repeat}"
          + (f"; other = {args.against}" if args.against else ""))
    print(f"{'stage':<14} " + " ".join(f"{k:>30}" for k in renderers) + f" {'same':>5} {'load':>11}")
    for name in names:
        fns = {k: t[name] for k, t in table.items()}
        outs = {k: fn() for k, fn in fns.items()}  # warm up; compare
        equal = same(outs["this"], outs["other"]) if "other" in outs else None
        del outs
        l0 = os.getloadavg()[0]
        times = interleaved(fns, args.repeat, samples=True)
        note = f"  target ≤ {TARGET}" if name == "cold, r+r+F" else ""
        print(f"{name:<14} " + " ".join(f"{fmt_ms(*times[k]):>30}" for k in fns)
              + f" {'-' if equal is None else 'yes' if equal else 'NO':>5} {l0:5.1f}-{os.getloadavg()[0]:<5.1f}{note}",
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
