"""Paint the shipped bottle twice, dark and bright, for painted shading (docs/format.md §8).

    python samples/make_shading.py

writes samples/bottle/dark.png, bright.png and regions.png (the alpha-control
image) from samples/bottle/shape.png and the label of samples/bottle/foreground.png:

- dark: the glass as if unlit: a cool, deep blue-green shell, darker and more
  opaque towards the rim, a dark amber liquid, the label in shadow;
- bright: the glass fully lit: a warm shell, a glowing amber liquid, the label
  in warm light, and a painted highlight band down the left of the body and the
  neck (it shows where a light falls on it, and fades where none does);
- regions: red = the glass shell, green = the label, blue = the liquid, so that
  ``alpha_rgb`` can make the shell more see-through than the label.

Everything is computed from the shape map (coverage, x, thickness); the same
script gives the same files.
"""

from pathlib import Path

import cv2
import numpy as np

import shapemaps.render as render

HERE = Path(__file__).resolve().parent
BOTTLE = HERE / "bottle"


def _smooth(mask, sigma=1.2):
    return cv2.GaussianBlur(mask.astype(np.float32), (0, 0), sigma)


def paint(shape, label):
    """(dark, bright, regions) float32 images of the bottle, RGBA, RGBA and RGB."""
    x, d, c = shape.x, shape.d, shape.c
    h, w = shape.shape
    rows = np.mgrid[0:h, 0:w][0]
    label_a = label[..., 3] * (label[..., 3] > 0.9)  # the paper label, not the foreground's glint
    liquid = _smooth((d > 0.25) & (c > 0.5), 1.0) * c * (1 - label_a)
    shell = np.clip(c - liquid - label_a, 0, 1)
    rim = np.clip(np.abs(x), 0, 1) ** 2  # 0 on the axis, 1 at the silhouette

    def layer(shell_rgb, shell_alpha, liquid_rgb, liquid_alpha, label_gain, label_tint):
        rgb = (shell[..., None] * shell_rgb + liquid[..., None] * liquid_rgb
               + label_a[..., None] * np.clip(label[..., :3] * label_gain * label_tint, 0, 1))
        alpha = shell * shell_alpha + liquid * liquid_alpha + label_a
        cover = np.maximum(shell + liquid + label_a, 1e-6)[..., None]
        return np.dstack([np.clip(rgb / cover, 0, 1), np.clip(alpha, 0, 1)]).astype(np.float32)

    cool = np.stack([0.03 + 0.02 * rim, 0.09 + 0.04 * rim, 0.12 + 0.05 * rim], -1)
    dark = layer(cool, 0.22 + 0.6 * rim, np.float32([0.12, 0.035, 0.02]), 0.72, 0.28, np.float32([0.8, 0.9, 1.1]))
    warm = np.stack([0.98 - 0.15 * rim, 0.86 - 0.2 * rim, 0.62 - 0.25 * rim], -1)
    bright = layer(warm, 0.3 + 0.5 * rim, np.float32([1.0, 0.62, 0.16]), 0.78, 1.05, np.float32([1.04, 1.0, 0.9]))
    # the highlight band: down the left of the body and the neck, soft-edged, over the glass only
    band = np.exp(-(((x + 0.5) / 0.09) ** 2)) * c * (1 - label_a)
    band *= _smooth(rows > h * 0.07, 2.0)
    bright[..., :3] = bright[..., :3] * (1 - band[..., None]) + band[..., None] * np.float32([1.0, 0.97, 0.9])
    bright[..., 3] = np.maximum(bright[..., 3], 0.95 * band)
    regions = np.dstack([shell, label_a, liquid]).astype(np.float32)
    return dark, bright, regions


def main():
    shape = render.read_shapemap(BOTTLE / "shape.png")
    label = render.read_image(BOTTLE / "foreground.png")
    dark, bright, regions = paint(shape, label)
    render.write_image(BOTTLE / "dark.png", dark, bits=8)
    render.write_image(BOTTLE / "bright.png", bright, bits=8)
    render.write_image(BOTTLE / "regions.png", regions, bits=8)
    print(f"wrote {BOTTLE / 'dark.png'}, bright.png, regions.png")


if __name__ == "__main__":
    main()
