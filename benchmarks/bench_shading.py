"""Painted shading speed (docs/format.md §8, docs/shading.md): a light dragged over a 1080p layer.

    python benchmarks/bench_shading.py                  # 1080p, best of 7
    python benchmarks/bench_shading.py --size 512 --repeat 15
    python benchmarks/bench_shading.py --compare main     # and main's render/, interleaved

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

With ``--compare REV`` the same cases also run on ``render/`` of git revision
REV (benchmarks/_revision.py), step by step in turn with the working tree's,
on the same inputs; each such row gives the ratio to the working tree's warm
shading (over 1: the working tree is faster) and the largest difference of
its warm renders from the working tree's.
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
TARGET_CASE = "four point lights + specular"


def make_inputs(h, w):
    sm, bg, env, _ = composite_inputs(h, w)  # the same ball and background as bench_composite.py
    dark = np.dstack([np.full((h, w, 3), 0.1, np.float32), np.full((h, w), 0.6, np.float32)])
    bright = np.dstack([np.full((h, w, 3), 0.9, np.float32), np.full((h, w), 0.9, np.float32)])
    return sm, bg, env, dark, bright


def lights_at(templates, step):
    x = 200 + 37 * step
    return [t.format(x=x, dx=-1 + 0.05 * step) for t in templates]


class Case:
    """One case on one implementation of ``render`` (the working one, or another revision's)."""

    def __init__(self, module, inputs, templates, specular):
        self.module, self.templates = module, templates
        sm, bg, env, dark, bright = inputs
        self.params = dict(specular=specular, w=1.0, gloss=2.0, env_follows_light=0.0)
        t0 = time.perf_counter()
        self.comp = module.Compositor(sm, bg, env, dark=dark, bright=bright)
        self.comp.render(lights=lights_at(templates, 0), **self.params)
        self.cold = time.perf_counter() - t0
        self.render_times, self.shading_times, self.shading_cpu, self.full = [], [], [], []
        self.spent, self.cpu = [], []
        original = self.comp._shading

        def timed(*args, **kwargs):
            s, c = time.perf_counter(), time.process_time()
            out = original(*args, **kwargs)
            self.spent.append(time.perf_counter() - s)
            self.cpu.append(time.process_time() - c)
            return out

        self.original, self.timed = original, timed

    def warm(self, step):
        """Light 0 moved to its `step`-th place: the whole render, and the shading in it."""
        self.spent.clear()
        self.cpu.clear()
        self.comp._shading = self.timed
        try:
            s = time.perf_counter()
            out = self.comp.render(lights=lights_at(self.templates, step), **self.params)
            self.render_times.append(time.perf_counter() - s)
        finally:
            del self.comp._shading
        self.shading_times.append(sum(self.spent))
        self.shading_cpu.append(sum(self.cpu))
        return out

    def all_lights(self):
        """The whole shading from scratch: every light's terms, T, S, α_FI and the highlight."""
        comp = self.comp
        lay = comp._layout((0, 0), False)
        p = self.module.resolve_params(dict(lights=lights_at(self.templates, 99), **self.params))
        for kind in [k for k in comp._cache if k == "shading" or k.startswith("light")]:
            comp._cache.pop(kind)
        s = time.perf_counter()
        comp._shading(lay, p)
        self.full.append(time.perf_counter() - s)

    def row(self, name):
        return (f"{name:38s} {self.cold * 1e3:7.1f}ms {min(self.render_times) * 1e3:10.1f}ms "
                f"{min(self.shading_times) * 1e3:11.1f}ms {min(self.shading_cpu) * 1e3:10.1f}ms "
                f"{min(self.full) * 1e3:9.1f}ms")


def run_case(implementations, inputs, templates, specular, repeat):
    """The case on each implementation, interleaved step by step (A, B, A, B, ...).

    Returns the cases and the largest difference of each warm render from the first implementation's.
    """
    cases = [Case(module, inputs, templates, specular) for module in implementations]
    diff = [0.0] * len(cases)
    for step in range(1, repeat + 1):
        outs = [case.warm(step) for case in cases]
        diff = [max(d, float(np.abs(o - outs[0]).max())) for d, o in zip(diff, outs)]
    for _ in range(repeat):
        for case in cases:
            case.all_lights()
    return cases, diff


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", choices=SIZES, default="1080p")
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--compare", metavar="REV", action="append", default=[],
                    help="also time render/ of this git revision (e.g. main), interleaved with the working "
                         "one (repeatable)")
    args = ap.parse_args()
    h, w = SIZES[args.size]
    inputs = make_inputs(h, w)
    implementations = [render]
    if args.compare:
        from _revision import render_at

        implementations += [render_at(rev) for rev in args.compare]
    print(f"painted shading, {w}x{h} layer, best of {args.repeat}; load average {os.getloadavg()}, "
          f"{os.cpu_count()} CPUs")
    print(f"{'case':38s} {'cold':>9s} {'warm render':>12s} {'warm shading':>13s} {'(CPU time)':>12s} "
          f"{'all lights':>11s}")
    for name, (templates, specular) in CASES.items():
        cases, diff = run_case(implementations, inputs, templates, specular, args.repeat)
        target = "   target <= 30 ms (issue 11)" if name == TARGET_CASE else ""
        print(cases[0].row(name) + target)
        for case, d in zip(cases[1:], diff[1:]):
            ratio = min(case.shading_times) / min(cases[0].shading_times)
            cpu_ratio = min(case.shading_cpu) / min(cases[0].shading_cpu)
            print(case.row(f"  {case.module.REVISION}") + f"   x{ratio:.2f} wall, x{cpu_ratio:.2f} CPU; "
                  f"max |diff| {d:.1e}")
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
