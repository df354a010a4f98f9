"""Make docs/images/shading_views.png: what painted shading is made of, on the shipped bottle.

    python docs/images/shading_views.py

Columns (cropped to the bottle): the dark painting D and the bright painting B
over a grey checkerboard (samples/make_shading.py paints them), the bright
weight T of one point light at the bottle's upper left (``--lights-only``), the
shaded painting S = D·(1 − T) + B·T over the checkerboard (the ``diffuse``
pass, with its alpha), and the composite.
"""

from pathlib import Path

import numpy as np

import shapemaps.render as render

ROOT = Path(__file__).resolve().parents[2]
BOTTLE = ROOT / "samples" / "bottle"
CROP = (slice(15, 420), slice(200, 440))
PARAMS = dict(lights=["point:200,110,0.4"], w=1.0, specular=True, env_follows_light=0.25)


def _over_checks(rgb, alpha):
    h, w = alpha.shape
    checks = np.where((np.add.outer(np.arange(h) // 12, np.arange(w) // 12) % 2) == 0, 0.75, 0.55)
    return rgb * alpha[..., None] + checks[..., None].astype(np.float32) * (1 - alpha[..., None])


def main():
    comp = render.Compositor(BOTTLE / "shape.png", render.default_background(), render.default_environment(),
                             dark=BOTTLE / "dark.png", bright=BOTTLE / "bright.png")
    passes = comp.render_passes(**PARAMS)
    lights_only = comp.render(lights_only=True, **PARAMS)
    dark, bright = (render.read_image(BOTTLE / f"{n}.png") for n in ("dark", "bright"))
    columns = [_over_checks(dark[..., :3], dark[..., 3]), _over_checks(bright[..., :3], bright[..., 3]),
               lights_only, _over_checks(passes["diffuse"], passes["alpha"]), passes["composite"]]
    gap = np.ones((CROP[0].stop - CROP[0].start, 4, 3), np.float32)
    strip = np.hstack([part for col in columns for part in (col[CROP], gap)][:-1])
    render.write_image(Path(__file__).with_suffix(".png"), np.clip(strip, 0, 1), bits=8)


if __name__ == "__main__":
    main()
