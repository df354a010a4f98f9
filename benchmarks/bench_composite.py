"""Composite speed and memory, beside a straightforward scipy implementation.

    python benchmarks/bench_composite.py            # all sizes
    python benchmarks/bench_composite.py --sizes 1080p --repeat 15

For each size the layer is a shape map as large as the background holding a
glass ball whose diameter is 0.9 of the shorter side, with an RGBA foreground.
"warm" is a render with a :class:`render.Compositor` that has rendered once,
with `a` changing from one render to the next (an artist dragging a slider); "cold" is the one-shot :func:`render.composite`,
which builds its blur pyramids. The baseline is the obvious way to write the
same equation: ``scipy.ndimage.map_coordinates(order=1)`` per channel for each
lookup, ``scipy.ndimage.gaussian_filter`` for each blur, numpy for the rest.
Peak memory is the resident set of a fresh process rendering that size once.
"""

import argparse
import itertools
import json
import math
import statistics
import subprocess
import sys
import time

import numpy as np
from scipy import ndimage as ndi

import shapemaps.render as render
from shapemaps.render._fresnel import blend_curves
from shapemaps.render._pyramid import level_of_sigma, sigma_of_level

SIZES = {"512": (512, 512), "1080p": (1080, 1920), "4k": (2160, 3840)}
EVERY_EFFECT = dict(a=0.6, scale=0.25, gloss=3.0, translucency=2.0, adaptive_blur=0.1, alpha_g=0.8)
REFR_REFL_FRESNEL = dict(a=0.6, scale=0.25, gloss=0.0, translucency=0.0, adaptive_blur=0.0)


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


def baseline(sm, bg, env, fg, *, a, scale, gloss, translucency, adaptive_blur, alpha_g=1.0):
    """The same equation, written the obvious way with scipy.ndimage."""
    h, w = sm.shape[:2]
    x, y, d, c = (sm[..., i] for i in range(4))
    m = min(h, w)
    rows, cols = np.mgrid[0:h, 0:w].astype(np.float32)
    k = a * scale * m
    rr, cc = rows + k * d * y, cols - k * d * x

    def lookup(img, r_, c_, mode):
        return np.dstack([ndi.map_coordinates(img[..., ch], [r_, c_], order=1, mode=mode) for ch in range(3)])

    sigma = translucency + adaptive_blur * abs(k) * d * np.hypot(x, y)
    lam = level_of_sigma(sigma)
    bt = np.zeros_like(bg)
    for lev in range(int(math.ceil(lam.max())) + 1):
        wgt = np.maximum(0, 1 - np.abs(lam - lev))
        if wgt.any():
            s = sigma_of_level(lev)
            blurred = ndi.gaussian_filter(bg, (s, s, 0), mode="nearest") if s else bg
            bt += wgt[..., None] * lookup(blurred, rr, cc, "nearest")
    he, we = env.shape[:2]
    genv = ndi.gaussian_filter(env, (gloss, gloss, 0), mode="wrap") if gloss else env
    e = lookup(genv, (0.5 - 0.5 * y) * he - 0.5, (0.5 * x + 0.5) * we - 0.5, "grid-wrap")
    curve = blend_curves(render.FRESNEL_LO, render.FRESNEL_HI, a)
    f = np.interp(np.minimum(1, np.hypot(x, y)), curve[:, 0], curve[:, 1]).astype(np.float32)[..., None]
    inner = c[..., None] * (f * e + (1 - f) * bt) + (1 - c[..., None]) * bg
    alpha = alpha_g * fg[..., 3:]
    return alpha * fg[..., :3] + (1 - alpha) * inner


def median_time(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def peak_rss(size):
    """Peak resident memory (MB) of a fresh process doing one cold composite at `size`.

    Linux keeps ru_maxrss across fork and exec (a child would report this
    parent's size), so the child resets its high-water mark through
    /proc/self/clear_refs and reads VmHWM: (peak with inputs, peak above them).
    """
    code = (
        "import sys; sys.path.insert(0, 'benchmarks'); import bench_composite as b, render;"
        "hwm = lambda: int([l for l in open('/proc/self/status') if l.startswith('VmHWM')][0].split()[1]);"
        "open('/proc/self/clear_refs', 'w').write('5');"
        f"h, w = b.SIZES[{size!r}]; sm, bg, env, fg = b.make_inputs(h, w);"
        "import gc; gc.collect(); open('/proc/self/clear_refs', 'w').write('5'); base = hwm();"
        "render.composite(sm, bg, env, fg, **b.EVERY_EFFECT);"
        "print(base, hwm())"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    return int(out[1]) / 1024, (int(out[1]) - int(out[0])) / 1024


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", nargs="+", default=list(SIZES), choices=list(SIZES))
    ap.add_argument("--repeat", type=int, default=9)
    ap.add_argument("--baseline-repeat", type=int, default=3)
    ap.add_argument("--json", help="also write the figures to this file")
    args = ap.parse_args(argv)
    import cv2

    print(f"numpy {np.__version__}, OpenCV {cv2.__version__} ({cv2.getNumThreads()} threads)")
    print(f"{'size':>9} {'case':<22} {'warm ms':>8} {'cold ms':>8} {'scipy ms':>9} {'speed-up':>8}")
    rows = []
    for name in args.sizes:
        h, w = SIZES[name]
        sm, bg, env, fg = make_inputs(h, w)
        comp = render.Compositor(sm, bg, env, fg)
        for case, params in (("every effect", EVERY_EFFECT), ("refr+refl+Fresnel", REFR_REFL_FRESNEL),
                             ("every effect, linear", {**EVERY_EFFECT, "linear": True})):
            comp.render(**params)
            # a slider drag: `a` changes every render, so the refraction and Fresnel are recomputed
            drag = itertools.cycle(params["a"] + np.linspace(-0.05, 0.05, 7))
            warm = median_time(lambda: comp.render(**{**params, "a": float(next(drag))}), args.repeat)
            cold = median_time(lambda: render.composite(sm, bg, env, fg, **params), max(3, args.repeat // 3))
            base = None
            if "linear" not in params:
                bp = {k: params[k] for k in ("a", "scale", "gloss", "translucency", "adaptive_blur")}
                bp["alpha_g"] = params.get("alpha_g", 1.0)
                base = median_time(lambda: baseline(sm, bg, env, fg, **bp), args.baseline_repeat)
            speed = f"{base / warm:7.1f}x" if base else "       -"
            print(f"{name:>9} {case:<22} {warm * 1e3:8.1f} {cold * 1e3:8.1f} "
                  f"{(base or float('nan')) * 1e3:9.1f} {speed}")
            rows.append(dict(size=name, case=case, warm_ms=warm * 1e3, cold_ms=cold * 1e3,
                             scipy_ms=None if base is None else base * 1e3))
        peak, delta = peak_rss(name)
        print(f"{name:>9} peak memory of a cold 'every effect' render: {peak:.0f} MB, "
              f"of which {delta:.0f} MB above the process with its inputs loaded")
        rows.append(dict(size=name, peak_mb=peak, render_mb=delta))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
