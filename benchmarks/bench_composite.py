"""Composite speed and memory, cold and warm, each beside a like-for-like scipy baseline.

    python benchmarks/bench_composite.py                       # 512², 1080p, 4K; memory up to 8K
    python benchmarks/bench_composite.py --sizes 1080p --repeat 15 --memory 8k
    python benchmarks/bench_composite.py --sizes 1080p --against /path/to/checkout --no-baseline --memory

For each size the layer is a shape map as large as the background holding a
glass ball whose diameter is 0.9 of the shorter side, with an RGBA foreground.

*cold* is one :func:`render.composite` call on fresh inputs: it builds every
cache (blur pyramids, layout, reflection). *warm* is a :class:`render.Compositor`
that has rendered before, with `a` changing from one render to the next (an
artist dragging a slider), so the refraction, its blur levels and the Fresnel
weight are recomputed but the pyramids and the reflection are reused.

The baseline is the obvious way to write the same equation with scipy, doing
the same work: ``scipy.ndimage.map_coordinates(order=1)`` per channel for each
lookup and ``scipy.ndimage.gaussian_filter`` for each blur, over the same
coverage box (the bounding box of c > 0), blurring only the pyramid levels some
pixel uses, each over the part of the background its lookups reach (plus 4σ),
and looking each level up only at the pixels that use it. Cold, it computes
everything; warm, it keeps what the renderer keeps (the blurred images, the
reflection, Fresnel's t). Its output is compared with the renderer's and the
largest difference printed (the renderer blurs by a mip pyramid and places
samples on OpenCV's 1/32-pixel grid; the baseline blurs exactly).

Figures are medians, wall time and CPU time (all threads) side by side. The
machine may be shared: the load average is printed beside them, and a CPU time
well below the wall time means the process waited for a core.

``--against CHECKOUT`` times another checkout of the repository (say a ``git
archive`` of main) in the same process, interleaved render for render with this
one (cold A, cold B, A, B, ...; then warm likewise), on the same inputs, and
prints the largest difference between the two outputs. The targets of issue 14
are printed beside the figures.
"""

import argparse
import itertools
import json
import math
import os
import statistics
import subprocess
import sys
import time

import numpy as np
from scipy import ndimage as ndi

import shapemaps.render as render
from _timing import cores_free, interleaved
from shapemaps.render._fresnel import blend_curves
from shapemaps.render._pyramid import level_of_sigma, sigma_of_level

SIZES = {"512": (512, 512), "1080p": (1080, 1920), "4k": (2160, 3840), "8k": (4320, 7680)}
#: Issue 14's targets at 1080p, ms: (cold, warm).
TARGETS = {"every effect": (150, 40), "refr+refl+Fresnel": (60, 20), "refr+refl+Fresnel, sharp": (None, None)}
EVERY_EFFECT = dict(a=0.6, scale=0.25, gloss=3.0, translucency=2.0, adaptive_blur=0.1, alpha_g=0.8)
CASES = {
    "every effect": EVERY_EFFECT,
    "refr+refl+Fresnel": dict(a=0.6, scale=0.25, gloss=0.0, translucency=0.0, adaptive_blur=0.1),
    "refr+refl+Fresnel, sharp": dict(a=0.6, scale=0.25, gloss=0.0, translucency=0.0, adaptive_blur=0.0),
}


def make_inputs(h, w, seed=0):
    rng = np.random.default_rng(seed)
    r, c = np.mgrid[0:h, 0:w].astype(np.float32)
    radius = 0.45 * min(h, w)
    u = (c + 0.5 - w / 2) / radius
    v = (h / 2 - r - 0.5) / radius
    r2 = u * u + v * v
    inside = (r2 < 1).astype(np.float32)
    sm = np.dstack([u * inside, v * inside, np.sqrt(np.clip(1 - r2, 0, 1)), inside]).astype(np.float32)
    bg = ndi.zoom(rng.random((h // 16 + 1, w // 16 + 1, 3), np.float32), (16, 16, 1), order=1)[:h, :w]
    env = ndi.zoom(rng.random((64, 96, 3), np.float32), (8, 8, 1), order=1)
    fg = np.zeros((h, w, 4), np.float32)
    fg[..., :3] = 1
    fg[..., 3] = np.clip(0.4 - 2 * np.abs(u + 0.4), 0, 1) * inside  # a soft highlight stripe
    return sm, bg, env, fg


def _lookup(img, r, c, mode):
    return np.stack([ndi.map_coordinates(img[..., ch], [r, c], order=1, mode=mode) for ch in range(3)], -1)


class Baseline:
    """docs/format.md §4 with scipy.ndimage over the coverage box; `keep` caches as a warm Compositor does."""

    def __init__(self, sm, bg, env, fg, *, keep=False):
        rows = np.flatnonzero((sm[..., 3] > 0).any(axis=1))
        cols = np.flatnonzero((sm[..., 3] > 0).any(axis=0))
        self.box = (slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1))
        painted = fg[..., 3] > 0
        assert painted.sum() == painted[self.box].sum(), "the foreground must lie in the coverage box"
        self.sm, self.bg, self.env, self.fg, self.keep = sm, bg, env, fg, keep
        self.m = min(sm.shape[:2])
        self.kept = {}

    def _keep(self, key, build):
        if not self.keep:
            return build()
        if key not in self.kept:
            self.kept[key] = build()
        return self.kept[key]

    def _blurred(self, s, rr, cc):
        """The background blurred by σ = s over the window the lookups (rr, cc) reach: (image, r0, c0)."""
        H, W = self.bg.shape[:2]
        if s == 0:
            return self.bg, 0, 0
        if self.keep:  # warm: each level once, over the whole image
            return self._keep(("level", s), lambda: ndi.gaussian_filter(self.bg, (s, s, 0), mode="nearest")), 0, 0
        m = int(math.ceil(4 * s)) + 2
        r0, r1 = max(0, int(rr.min()) - m), min(H, int(math.ceil(rr.max())) + m + 1)
        c0, c1 = max(0, int(cc.min()) - m), min(W, int(math.ceil(cc.max())) + m + 1)
        return ndi.gaussian_filter(self.bg[r0:r1, c0:c1], (s, s, 0), mode="nearest"), r0, c0

    def render(self, *, a, scale, gloss, translucency, adaptive_blur, alpha_g=1.0):
        box = self.box
        x, y, d, c = (self.sm[box][..., i] for i in range(4))
        rows, cols = np.mgrid[box].astype(np.float32)
        k = a * scale * self.m
        rr, cc = rows + k * d * y, cols - k * d * x
        sigma = translucency + adaptive_blur * abs(k) * d * np.hypot(x, y)
        lam = level_of_sigma(sigma)
        bt = np.zeros(x.shape + (3,), np.float32)
        for lev in range(int(math.ceil(lam.max())) + 1):
            wgt = np.maximum(0, 1 - np.abs(lam - lev))
            hit = wgt > 0
            if hit.any():
                img, r0, c0 = self._blurred(sigma_of_level(lev), rr[hit], cc[hit])
                bt[hit] += wgt[hit][:, None] * _lookup(img, rr[hit] - r0, cc[hit] - c0, "nearest")

        def reflection():
            he, we = self.env.shape[:2]
            genv = ndi.gaussian_filter(self.env, (gloss, gloss, 0), mode="wrap") if gloss else self.env
            return _lookup(genv, (0.5 - 0.5 * y) * he - 0.5, (0.5 * x + 0.5) * we - 0.5, "grid-wrap")

        e = self._keep(("reflection", gloss), reflection)
        t = self._keep("t", lambda: np.minimum(1, np.hypot(x, y)))
        curve = blend_curves(render.FRESNEL_LO, render.FRESNEL_HI, a)
        f = np.interp(t, curve[:, 0], curve[:, 1]).astype(np.float32)[..., None]
        inner = c[..., None] * (f * e + (1 - f) * bt) + (1 - c[..., None]) * self.bg[box]
        alpha = alpha_g * self.fg[box][..., 3:]
        out = self.bg.copy()
        out[box] = np.clip(alpha * self.fg[box][..., :3] + (1 - alpha) * inner, 0, 1)
        return out


def timed(fn, repeat):
    """Median wall and CPU seconds of `repeat` calls of fn(i)."""
    walls, cpus = [], []
    for i in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        fn(i)
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return statistics.median(walls), statistics.median(cpus)


def peak_rss(size):
    """Peak resident memory (MB) of a fresh process doing one cold every-effect composite at `size`.

    Linux keeps ru_maxrss across fork and exec (a child would report this
    parent's size), so the child resets its high-water mark through
    /proc/self/clear_refs and reads VmHWM: (peak with inputs, peak above them).
    """
    here = os.path.dirname(os.path.abspath(__file__))
    code = (
        f"import sys; sys.path.insert(0, {here!r}); import bench_composite as b; import shapemaps.render as render;"
        "hwm = lambda: int([l for l in open('/proc/self/status') if l.startswith('VmHWM')][0].split()[1]);"
        f"h, w = b.SIZES[{size!r}]; sm, bg, env, fg = b.make_inputs(h, w);"
        "import gc; gc.collect(); open('/proc/self/clear_refs', 'w').write('5'); base = hwm();"
        "render.composite(sm, bg, env, fg, **b.EVERY_EFFECT);"
        "print(base, hwm())"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    return int(out[1]) / 1024, (int(out[1]) - int(out[0])) / 1024


def load_checkout(root):
    """`render` of another checkout of the repository, imported as the package `shapemaps_ref`."""
    import importlib

    from _checkout import checkout_tree

    sys.path.insert(0, str(checkout_tree(root, "shapemaps_ref")))
    return importlib.import_module("shapemaps_ref.render")


def against(ref, args):
    """This renderer and `ref`'s, cold and warm, interleaved; outputs compared."""
    print(f"this renderer against {args.against} (interleaved, same inputs; ms wall (CPU), medians)")
    print(f"{'size':>6} {'case':<25} {'cold':>16} {'cold, other':>17} {'target':>6}  "
          f"{'warm':>16} {'warm, other':>17} {'target':>6} {'max diff':>9} {'load':>11}")
    for name in args.sizes:
        h, w = SIZES[name]
        sm, bg, env, fg = make_inputs(h, w)
        for case in args.cases:
            params = CASES[case]
            l0 = os.getloadavg()[0]
            ours, theirs = render.composite(sm, bg, env, fg, **params), ref.composite(sm, bg, env, fg, **params)
            diff = float(np.abs(ours - theirs).max())
            cold = interleaved([lambda: render.composite(sm, bg, env, fg, **params),
                                lambda: ref.composite(sm, bg, env, fg, **params)], max(3, args.repeat))
            drag = list(params["a"] + np.linspace(-0.05, 0.05, 7))
            comps = [render.Compositor(sm, bg, env, fg), ref.Compositor(sm, bg, env, fg)]
            for comp in comps:
                for a in drag:
                    comp.render(**{**params, "a": float(a)})
            # each renderer steps through the same drag values, one per round
            warm = interleaved([lambda c=c, a=itertools.cycle(drag): c.render(**{**params, "a": float(next(a))})
                                for c in comps], args.repeat)
            tc, tw = (t if name == "1080p" else None for t in TARGETS[case])
            print(f"{name:>6} {case:<25} {ms(cold[0])} {ms(cold[1]):>17} {str(tc or '-'):>6}  "
                  f"{ms(warm[0])} {ms(warm[1]):>17} {str(tw or '-'):>6} {diff:9.2g} {l0:5.1f}-{os.getloadavg()[0]:<5.1f}"
                  f" cores free {cores_free():.2f}", flush=True)


def ms(wall_cpu):
    return f"{wall_cpu[0] * 1e3:7.1f} ({wall_cpu[1] * 1e3:6.1f})"


def ratio(base, ours):
    return f"{base[0] / ours[0]:4.1f}x ({base[1] / ours[1]:4.1f}x)"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", nargs="+", default=["512", "1080p", "4k"], choices=list(SIZES))
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--repeat", type=int, default=9, help="renders per warm figure (cold: a third, at least 3)")
    ap.add_argument("--baseline-repeat", type=int, default=3)
    ap.add_argument("--memory", nargs="*", default=["1080p", "4k", "8k"], choices=list(SIZES),
                    help="sizes whose peak memory is measured in a fresh process")
    ap.add_argument("--json", help="also write the figures to this file")
    ap.add_argument("--against", metavar="CHECKOUT", help="also time this other checkout, interleaved")
    ap.add_argument("--no-baseline", action="store_true", help="skip the scipy baseline table")
    args = ap.parse_args(argv)
    import cv2

    print(f"numpy {np.__version__}, OpenCV {cv2.__version__} ({cv2.getNumThreads()} threads), "
          f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} {os.getloadavg()[2]:.2f}, "
          f"cores free {cores_free():.2f} (docs/speed.md: the second core comes and goes)")
    if args.against:
        against(load_checkout(args.against), args)
    if args.no_baseline:
        args.sizes = []
    else:
        print("medians, ms wall (CPU); ratio = baseline / render, of wall times (of CPU times)")
        print(f"{'size':>6} {'case':<25} {'cold':>16} {'baseline':>17} {'ratio':>12}  "
              f"{'warm':>16} {'baseline':>17} {'ratio':>12} {'max diff':>9} {'load':>5}")
    rows = []
    for name in args.sizes:
        h, w = SIZES[name]
        sm, bg, env, fg = make_inputs(h, w)
        for case in args.cases:
            params = CASES[case]
            bp = {k: params[k] for k in ("a", "scale", "gloss", "translucency", "adaptive_blur")}
            bp["alpha_g"] = params.get("alpha_g", 1.0)
            out = render.composite(sm, bg, env, fg, **params)
            diff = float(np.abs(out - Baseline(sm, bg, env, fg).render(**bp)).max())
            cold = timed(lambda i: render.composite(sm, bg, env, fg, **params), max(3, args.repeat // 3))
            cold_base = timed(lambda i: Baseline(sm, bg, env, fg).render(**bp), args.baseline_repeat)
            # a slider drag: `a` changes every render, so the refraction and Fresnel are recomputed
            drag = list(params["a"] + np.linspace(-0.05, 0.05, 7))
            comp = render.Compositor(sm, bg, env, fg)
            warm_base_obj = Baseline(sm, bg, env, fg, keep=True)
            for a in drag:  # warm up both over the whole drag
                comp.render(**{**params, "a": float(a)})
            warm_base_obj.render(**bp)
            cyc = itertools.cycle(drag)
            warm = timed(lambda i: comp.render(**{**params, "a": float(next(cyc))}), args.repeat)
            cyc = itertools.cycle(drag)
            warm_base = timed(lambda i: warm_base_obj.render(**{**bp, "a": float(next(cyc))}), args.baseline_repeat)
            load = os.getloadavg()[0]
            tc, tw = (t if name == "1080p" else None for t in TARGETS[case])
            print(f"{name:>6} {case:<25} {ms(cold)} {ms(cold_base):>17} {ratio(cold_base, cold)}  "
                  f"{ms(warm)} {ms(warm_base):>17} {ratio(warm_base, warm)} {diff:9.2g} {load:5.1f}"
                  f"  target cold <= {tc or '-'}, warm <= {tw or '-'} ms")
            rows.append(dict(size=name, case=case, cold_ms=cold[0] * 1e3, cold_cpu_ms=cold[1] * 1e3,
                             cold_baseline_ms=cold_base[0] * 1e3, warm_ms=warm[0] * 1e3, warm_cpu_ms=warm[1] * 1e3,
                             warm_baseline_ms=warm_base[0] * 1e3, max_diff=diff, load=load))
    for name in args.memory:
        peak, delta = peak_rss(name)
        h, w = SIZES[name]
        print(f"{w}x{h}: peak memory of a fresh process rendering 'every effect' once: {peak:.0f} MB, "
              f"of which {delta:.0f} MB above the process with its inputs loaded")
        rows.append(dict(size=name, peak_mb=peak, render_mb=delta))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
