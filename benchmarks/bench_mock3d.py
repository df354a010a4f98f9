"""Time the mock3d profile: a cold render, a light drag (light 1 and light 0), a slider on logIOR.

    python benchmarks/bench_mock3d.py

The scene is the shipped ball's images resized to each canvas (the bubble's
689×571, and 1920×1080), with the page's defaults and three lights.
"""

import os
import time

import cv2
import numpy as np

import shapemaps.render as render
from shapemaps.render._mock3d import _rgba

SAMPLE = os.path.join(os.path.dirname(__file__), "..", "samples", "mock3d")
LIGHTS = [{"mouseXY": [-0.2, -0.25]}, {"mouseXY": [0.3, 0.2], "decay": 0.3}, {"mouseXY": [0.0, 0.4]}]


def best(fn, n=3):
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main():
    files = render.load_scene(os.path.join(SAMPLE, "ball.toml")).images
    raw = {k: render.read_image(v) for k, v in files.items()}
    for w, h in ((689, 571), (1920, 1080)):
        size = lambda img: cv2.resize(img, (w, h), interpolation=cv2.INTER_LINEAR)  # noqa: E731
        shape = _rgba(size(raw["shape"]))
        args = (shape, size(raw["dark"]), size(raw["bright"]), raw["reflection"], raw["refraction"],
                size(raw["alpha"]))
        u = {"lights": LIGHTS}
        cold = best(lambda: render.mock3d_compositor(*args).render(profile="mock3d", mock3d=u), 2)
        comp = render.mock3d_compositor(*args)
        comp.render(profile="mock3d", mock3d=u)
        k = iter(range(10 ** 6))

        def drag(index):
            lights = [dict(li) for li in LIGHTS]
            lights[index]["mouseXY"] = [0.01 * next(k) % 0.5, 0.1]
            comp.render(profile="mock3d", mock3d={"lights": lights})

        drag1, drag0 = best(lambda: drag(1)), best(lambda: drag(0))
        slider = best(lambda: comp.render(profile="mock3d", mock3d={**u, "logIOR": 0.001 * next(k) % 1}))
        print(f"{w}x{h}: cold {cold * 1e3:.0f} ms, drag light 1 {drag1 * 1e3:.0f} ms, drag light 0 "
              f"{drag0 * 1e3:.0f} ms, logIOR slider {slider * 1e3:.0f} ms   (load {os.getloadavg()[0]:.1f})")


if __name__ == "__main__":
    main()
