"""Painted shading speed (docs/format.md §8, docs/shading.md): a light dragged over a 1080p layer.

    python benchmarks/bench_shading.py                  # 1080p, best of 7
    python benchmarks/bench_shading.py --size 512 --repeat 15

The layer is a shape map as large as the background (1920×1080) holding a glass
ball whose diameter is 0.9 of the shorter side, with dark and bright paintings
that cover the whole frame (so the shading is evaluated on every pixel).

- cold: a new :class:`render.Compositor` and its first render (pyramids, crops,
  normals, the shading);
- warm: the same compositor after one render, with light 0 moved between two
  renders (an artist dragging a light: only the shading, plus the specular
  highlight, is recomputed; refraction and reflection come from the cache);
  "warm render" is the whole frame, "warm shading" the shading in it (light 0's
  terms, the sum over the lights, S and α_FI: the other lights' terms are cached);
  "(CPU time)" is that shading's processor time summed over the threads: on a shared,
  loaded machine it is the steadier figure (on two idle cores the wall time is about half);
- all lights: the whole shading from scratch (every light's terms).

Target (issue 11): warm, four point lights with specular, ≤ 30 ms at 1080p on
the project's 2-core machine. The load average is printed beside the figures.
"""

import argparse
import os
import time

import numpy as np

import shapemaps.render as render
from bench_composite import make_inputs as composite_inputs  # benchmarks/ is on sys.path when run

SIZES = {"512": (512, 512), "1080p": (1080, 1920)}
CASES = {
    "one point light": (["point:{x},300,0.5"], False),
    "four point lights": (["point:{x},300,0.5", "point:1500,200,0.8:colour=1,0.8,0.6",
                           "point:300,900,0.4:i=0.5:decay=1", "point:1700,1000,0.6:colour=0.5,0.6,1"], False),
    "four point lights + specular": (["point:{x},300,0.5", "point:1500,200,0.8:colour=1,0.8,0.6",
                                      "point:300,900,0.4:i=0.5:decay=1", "point:1700,1000,0.6:colour=0.5,0.6,1"],
                                     True),
    "one directional + specular": (["dir:{dx},0.5,1"], True),
}


def make_inputs(h, w):
    sm, bg, env, _ = composite_inputs(h, w)  # the same ball and background as bench_composite.py
    dark = np.dstack([np.full((h, w, 3), 0.1, np.float32), np.full((h, w), 0.6, np.float32)])
    bright = np.dstack([np.full((h, w, 3), 0.9, np.float32), np.full((h, w), 0.9, np.float32)])
    return sm, bg, env, dark, bright


def lights_at(templates, step):
    x = 200 + 37 * step
    return [t.format(x=x, dx=-1 + 0.05 * step) for t in templates]


def time_case(inputs, templates, specular, repeat):
    sm, bg, env, dark, bright = inputs
    params = dict(specular=specular, w=1.0, gloss=2.0, env_follows_light=0.0)
    t0 = time.perf_counter()
    comp = render.Compositor(sm, bg, env, dark=dark, bright=bright)
    comp.render(lights=lights_at(templates, 0), **params)
    cold = time.perf_counter() - t0
    shading_times, render_times, shading_cpu = [], [], []
    original = comp._shading
    spent = []

    cpu = []

    def timed(*args, **kwargs):
        s, c = time.perf_counter(), time.process_time()
        out = original(*args, **kwargs)
        spent.append(time.perf_counter() - s)
        cpu.append(time.process_time() - c)
        return out

    comp._shading = timed
    try:
        for step in range(1, repeat + 1):
            spent.clear()
            cpu.clear()
            s = time.perf_counter()
            comp.render(lights=lights_at(templates, step), **params)
            render_times.append(time.perf_counter() - s)
            shading_times.append(sum(spent))
            shading_cpu.append(sum(cpu))
    finally:
        del comp._shading
    # the whole shading from scratch: every light's terms, T, S, α_FI and the highlight
    lay = comp._layout((0, 0), False)
    p = render.resolve_params(dict(lights=lights_at(templates, 99), **params))
    full = []
    for _ in range(repeat):
        for kind in [k for k in comp._cache if k == "shading" or k.startswith("light")]:
            comp._cache.pop(kind)
        s = time.perf_counter()
        comp._shading(lay, p)
        full.append(time.perf_counter() - s)
    return cold, min(render_times), min(shading_times), min(shading_cpu), min(full)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", choices=SIZES, default="1080p")
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    h, w = SIZES[args.size]
    inputs = make_inputs(h, w)
    print(f"painted shading, {w}x{h} layer, best of {args.repeat}; load average {os.getloadavg()}, "
          f"{os.cpu_count()} CPUs")
    print(f"{'case':32s} {'cold':>9s} {'warm render':>12s} {'warm shading':>13s} {'(CPU time)':>12s} "
          f"{'all lights':>11s}")
    for name, (templates, specular) in CASES.items():
        cold, warm, weight, weight_cpu, shading = time_case(inputs, templates, specular, args.repeat)
        print(f"{name:32s} {cold * 1e3:7.1f}ms {warm * 1e3:10.1f}ms {weight * 1e3:11.1f}ms "
              f"{weight_cpu * 1e3:10.1f}ms {shading * 1e3:9.1f}ms")
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
