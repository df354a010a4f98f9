"""Paint the shipped default environment: a photographer's studio made for glass.

A dark backdrop, two soft rectangular windows (softboxes) and a warm glow
from the floor, painted on a torus so that the image tiles without seams
(the renderer wraps the environment). Glass reads as glass when it reflects
a few bright, clean shapes against darkness; a photograph's busy detail
reads as plastic. Writes ``render/data/environment.png`` (400×600, 8-bit);
the output is the same on every run.

    python samples/make_environment.py
"""

from pathlib import Path

import numpy as np
from scipy import ndimage

import shapemaps.render as render

H, W = 400, 600
OUT = Path(__file__).resolve().parents[1] / "render" / "data" / "environment.png"


def _soft_box(u, v, u0, u1, v0, v1, soft):
    """1 inside the rectangle [u0, u1]×[v0, v1] (unit torus), falling off over `soft`."""
    def band(t, a, b):
        centre, half = (a + b) / 2, (b - a) / 2
        dist = np.abs((t - centre + 0.5) % 1.0 - 0.5)  # periodic distance to the centre
        return np.clip((half + soft - dist) / (2 * soft), 0, 1)
    box = band(u, u0, u1) * band(v, v0, v1)
    return box * box * (3 - 2 * box)  # smoothstep: no visible kink at the edge


def studio_environment(height=H, width=W):
    """The studio environment as a float32 (height, width, 3) image in [0, 1], tileable.

    Examples
    --------
    >>> env = studio_environment(40, 60)
    >>> env.shape, env.dtype
    ((40, 60, 3), dtype('float32'))
    >>> bool(np.abs(env[0] - env[-1]).max() < 0.05 and np.abs(env[:, 0] - env[:, -1]).max() < 0.05)
    True
    """
    v, u = np.mgrid[0:height, 0:width].astype(np.float32)
    u, v = (u + 0.5) / width, (v + 0.5) / height  # v grows downwards here: row 0 is the top
    # backdrop: a cool dark grey, darkest at the floor line, periodic in v
    backdrop = 0.075 + 0.045 * np.cos(2 * np.pi * (v - 0.25))
    img = np.stack([backdrop * 0.92, backdrop * 0.97, backdrop * 1.08], axis=-1)
    # two softboxes high up, slightly cool white, and a small strip light
    lights = np.zeros((height, width), np.float32)
    for (u0, u1, v0, v1, soft, level) in ((0.12, 0.27, 0.10, 0.55, 0.025, 0.97),
                                          (0.58, 0.86, 0.12, 0.30, 0.025, 0.90),
                                          (0.42, 0.47, 0.20, 0.40, 0.015, 0.55)):
        box = _soft_box(u, v, u0, u1, v0, v1, soft)
        # brightest in the middle, as a diffuser is
        centre = 1 - 0.12 * ((2 * (u - (u0 + u1) / 2) / (u1 - u0)) ** 2)
        lights = np.maximum(lights, box * level * np.clip(centre, 0.85, 1))
    halo = ndimage.gaussian_filter(lights, 0.04 * height, mode="wrap") * 0.35  # light spilling on the backdrop
    img = img + halo[..., None] * np.array([0.9, 0.95, 1.0], np.float32)
    box = lights[..., None]
    img = img * (1 - box) + box * np.array([0.93, 0.96, 1.0], np.float32)
    # a warm glow from the floor, in a wide band near the bottom
    glow = np.exp(-(((v - 0.86 + 0.5) % 1.0 - 0.5) / 0.07) ** 2)[..., None]
    img = img + glow * np.array([0.30, 0.21, 0.12], np.float32)
    img = ndimage.gaussian_filter(img.astype(np.float32), (1.2, 1.2, 0), mode="wrap")  # OpenCV has no wrap blur
    return np.clip(img, 0, 1).astype(np.float32)


if __name__ == "__main__":
    render.write_image(OUT, studio_environment(), bits=8)
    print(f"wrote {OUT}")
