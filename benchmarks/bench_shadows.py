"""Shadows, ambient occlusion and heights from the field (issue 13).

    python benchmarks/bench_shadows.py                # 1080p layer, 1024² heights
    python benchmarks/bench_shadows.py --repeat 9
    python benchmarks/bench_shadows.py --compare main   # and main's render/, case by case in turn

The layer is 1920x1080, a glass ball of diameter 0.9 of the shorter side on a
covered plane (its relief d·L·m/2 with L = 1 is a 486 px dome). Each case times
the function alone on that height (median wall time and process CPU time over
--repeat runs, in turn, so load changes hit all alike): hard and soft shadows
from a directional light (sweep), from a point light above the layer (polar
sweep, at half resolution over 1 Mpx), AO (8 directions x 4 samples, half
resolution for radii over 16 px), and height_from_field on a 1024² sphere.
"A drag of a with shadows" is a warm Compositor rendering with a light, cast
shadows, AO and the background shadow on, changing only `a`: the shadows come
from the cache; "one of 3 lights dragged" moves a point light among three with shadows
on (its visibility and terms alone are recomputed). Targets (issue 13): hard directional <= 30 ms, point <= 120 ms,
soft <= 2x hard, AO <= 150 ms, height_from_field <= 1.5 s. The machine is
shared: the load average is printed beside the figures.
"""

import argparse
import os

import numpy as np

import shapemaps.render as render
from _timing import interleaved


def ball(h, w, frac=0.9):
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    R = frac * min(h, w) / 2
    u, v = (xx + 0.5 - w / 2) / R, (h / 2 - yy - 0.5) / R
    r2 = u * u + v * v
    inside = r2 < 1
    sm = np.zeros((h, w, 4), np.float32)
    sm[..., 3] = 1
    sm[inside, 0], sm[inside, 1] = u[inside], v[inside]
    sm[..., 2] = np.sqrt(np.maximum(0, 1 - r2))
    return sm


def cases_for(module, h, w, repeat):
    """The timed cases on one implementation of ``render`` (the working one, or another revision's)."""
    S = module._shadows
    sm = ball(h, w)
    height = module.relief_height(sm[..., 2], sm[..., 3], object_depth=1.0, m=h)
    direction = (1.0, 0.6, 0.8)
    light_px = (1500.0, 200.0, 1.2 * h)
    cases = {
        "directional, hard": lambda: S.directional_visibility(height, direction),
        "directional, soft (radius 0.05)": lambda: S.directional_visibility(height, direction, radius=0.05),
        "point, hard": lambda: S.point_visibility(height, light_px),
        "point, soft (radius 0.05 m)": lambda: S.point_visibility(height, light_px, radius=0.05 * h),
        "AO, radius 0.05 m (54 px)": lambda: S.ambient_occlusion(height, radius=0.05 * h),
        "AO, radius 12 px": lambda: S.ambient_occlusion(height, radius=12),
    }
    bg = np.full((h, w, 3), 0.5, np.float32)
    dark = np.dstack([np.full((h, w, 3), 0.1, np.float32), np.ones((h, w), np.float32)])
    bright = np.ones((h, w, 4), np.float32)
    Light = module.Light
    comp = module.Compositor(sm, bg, dark=dark, bright=bright)
    params = dict(lights=[Light(kind="directional", direction=direction)], shadows=True, ao=0.5, bg_shadow=0.4,
                  no_reflection=True)
    comp.render(a=0.1, **params)
    a_values = iter(np.linspace(-0.5, 0.5, 10 * repeat + 10))
    cases["a drag with shadows, AO, bg shadow (warm)"] = lambda: comp.render(a=float(next(a_values)), **params)
    base = module.Compositor(sm, bg, dark=dark, bright=bright)
    base.render(a=0.1, lights=params["lights"], no_reflection=True)
    b_values = iter(np.linspace(-0.5, 0.5, 10 * repeat + 10))
    cases["a drag, no shadows (warm)"] = lambda: base.render(a=float(next(b_values)), lights=params["lights"],
                                                             no_reflection=True)
    # one of three lights dragged with shadows on: that light's visibility and terms alone
    three = module.Compositor(sm, bg, dark=dark, bright=bright)
    fixed = [Light(kind="directional", direction=direction), Light(at=(300.0, 900.0), height=0.8)]
    drag = dict(shadows=True, no_reflection=True, specular=True)
    three.render(lights=fixed + [Light(at=(1500.0, 200.0), height=1.2)], **drag)
    xs = iter(np.linspace(1500, 1000, 10 * repeat + 10))
    cases["one of 3 lights dragged, shadows (warm)"] = lambda: three.render(
        lights=fixed + [Light(at=(float(next(xs)), 200.0), height=1.2)], **drag)
    return cases


def sphere_1024():
    sphere = ball(1024, 1024, frac=1.0)
    sphere[..., 3] = sphere[..., 2] > 0
    sphere[sphere[..., 3] == 0, :2] = 0
    return sphere


TARGETS = {"directional, hard": "<= 30 ms", "directional, soft (radius 0.05)": "<= 2x hard",
           "point, hard": "<= 120 ms", "AO, radius 0.05 m (54 px)": "<= 150 ms", "AO, radius 12 px": "<= 150 ms"}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--no-heights", action="store_true", help="skip height_from_field (the slow one)")
    ap.add_argument("--compare", metavar="REV",
                    help="also time render/ of this git revision (e.g. main), interleaved with the working one")
    args = ap.parse_args()
    h, w = 1080, 1920
    modules = [render]
    if args.compare:
        from _revision import render_at

        modules.append(render_at(args.compare))
    labels = ["", f" [{modules[-1].REVISION}]"] if args.compare else [""]
    fns = {}
    for module, label in zip(modules, labels):
        for name, fn in cases_for(module, h, w, args.repeat).items():
            fns[name + label] = fn
    print(f"load average {os.getloadavg()}, {os.cpu_count()} cores; 1080p layer; median of {args.repeat}"
          + (", each case on both revisions in turn" if args.compare else ""))
    results = interleaved(fns, args.repeat, scale=1e3)
    hard = {label: results["directional, hard" + label] for label in labels}
    for name, (wall, cpu) in results.items():
        label = next(lb for lb in reversed(labels) if name.endswith(lb))
        base = name[:len(name) - len(label)] if label else name
        note = TARGETS.get(base, "")
        if base == "directional, soft (radius 0.05)":
            note += f" (x{wall / hard[label][0]:.2f} wall, x{cpu / hard[label][1]:.2f} CPU)"
        print(f"  {name:60s} {wall:8.1f} ms wall {cpu:8.1f} ms CPU   {note}")
    if not args.no_heights:
        sphere = sphere_1024()
        runs = {f"height_from_field, 1024² sphere{label}": (lambda m=module: m.height_from_field(sphere))
                for module, label in zip(modules, labels)}
        results = interleaved(runs, max(1, args.repeat // 2), scale=1e3)
        outs = [module.height_from_field(sphere)[0] for module in modules]
        n = int(sphere[..., 3].sum())
        for (name, (wall, cpu)), out in zip(results.items(), outs):
            d = float(np.abs(out - outs[-1]).max()) if args.compare else 0.0
            print(f"  {name + ' (' + str(n) + ' px)':60s} {wall:8.1f} ms wall {cpu:8.1f} ms CPU   <= 1500 ms"
                  + (f"; max |height diff| {d:.1e} px" if args.compare else ""))
    print(f"load average {os.getloadavg()}")


if __name__ == "__main__":
    main()
