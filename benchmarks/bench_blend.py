"""What a blend mode costs (issue 19): a warm 1080p render in each mode, interleaved with normal.

    python benchmarks/bench_blend.py                  # 1080p, 15 rounds
    python benchmarks/bench_blend.py --size 512 --repeat 9

The inputs are bench_composite.py's: a glass ball filling 0.9 of the shorter side with an
RGBA foreground, every effect on (a = 0.6, translucency 2, adaptive blur 0.1, gloss 3,
α_G = 0.8). A :class:`render.Compositor` renders once per mode to warm up, then each round
renders every mode once, in turn (normal, then the others: like with like under the same
load), with `a` changing at every render as in a slider drag. It prints the median wall and
CPU time (process_time: all threads) of each mode and its extra cost over normal, and checks
that ``blend="normal"`` gives the very bits of a render with no blend key.

Issue 19 sets no speed target; the figure to read is the extra cost of a non-normal mode
over normal, warm: one pass of array arithmetic over the layer's region.
"""

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_composite import EVERY_EFFECT, SIZES, make_inputs  # noqa: E402

import shapemaps.render as render  # noqa: E402

MODES = [dict(), dict(blend="multiply"), dict(blend="soft-light"), dict(reflection_blend="multiply"),
         dict(blend="overlay", reflection_blend="screen")]


def label(mode):
    return ", ".join(f"{k}={v}" for k, v in mode.items()) or "normal (no key)"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", choices=sorted(SIZES), default="1080p")
    ap.add_argument("--repeat", type=int, default=15)
    args = ap.parse_args(argv)
    h, w = SIZES[args.size]
    sm, bg, env, fg = make_inputs(h, w)
    comp = render.Compositor(sm, bg, env, fg)
    params = dict(EVERY_EFFECT)
    plain = comp.render(**params)
    assert np.array_equal(comp.render(**params, blend="normal", reflection_blend="normal"), plain), "normal moved"
    for mode in MODES:
        comp.render(**params, **mode)  # warm
    times = {i: [] for i in range(len(MODES))}
    load0 = os.getloadavg()
    n = 0
    for k in range(args.repeat):
        for i, mode in enumerate(MODES):
            n += 1  # `a` changes every render (a slider drag): the refraction, Fresnel and blend are redone
            t0, c0 = time.perf_counter(), time.process_time()
            comp.render(**{**params, "a": 0.55 + 0.0001 * n}, **mode)
            times[i].append((time.perf_counter() - t0, time.process_time() - c0))
    load1 = os.getloadavg()
    med = {i: (statistics.median(t[0] for t in v) * 1e3, statistics.median(t[1] for t in v) * 1e3)
           for i, v in times.items()}
    print(f"{args.size} ({w}x{h}) warm, every effect, median of {args.repeat} interleaved rounds; "
          f"load average {load0[0]:.1f} -> {load1[0]:.1f}")
    print("issue 19 target: none set; the figure is a mode's extra cost over normal (wall, CPU of all threads)")
    print("normal with blend='normal': the same bits as no key (checked)")
    base_wall, base_cpu = med[0]
    for i, mode in enumerate(MODES):
        wall, cpu = med[i]
        extra = "" if i == 0 else f"   extra {wall - base_wall:+6.1f} ms ({cpu - base_cpu:+6.1f} ms CPU)"
        print(f"  {label(mode):<40} {wall:7.1f} ms ({cpu:6.1f} ms CPU){extra}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
