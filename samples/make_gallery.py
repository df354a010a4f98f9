"""Render the README's gallery from the shipped samples.

    python samples/make_gallery.py          # writes docs/gallery/*.png

Each picture is what the ``shapecomp`` command printed under it in the
README gives (the same library call), so the gallery cannot drift from the code.
"""

from pathlib import Path

import numpy as np

import shapemaps.render as render

HERE = Path(__file__).parent
OUT = HERE.parent / "docs" / "gallery"

def _sm(name):
    return render.read_shapemap(HERE / name / "shape.png")


def _strip(images, gap=4):
    h = max(im.shape[0] for im in images)
    parts = []
    for im in images:
        pad = np.ones((h - im.shape[0],) + im.shape[1:], np.float32)
        parts += [np.vstack([im, pad]), np.ones((h, gap, 3), np.float32)]
    return np.hstack(parts[:-1])


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    bg, env = render.default_background(), render.default_environment()
    astronaut = render.read_image(HERE / "backgrounds" / "astronaut.png")
    chelsea = render.read_image(HERE / "backgrounds" / "chelsea.png")
    bottle, fg = _sm("bottle"), render.read_image(HERE / "bottle" / "foreground.png")
    shots = {
        # shapecomp samples/bottle/shape.png -f samples/bottle/foreground.png -o bottle.png
        "bottle": render.composite(bottle, bg, env, fg),
        # shapecomp samples/bottle/shape.png --gloss 6 --translucency 3 -o frosted.png
        "bottle_frosted": render.composite(bottle, bg, env, gloss=6, translucency=3),
        # the Fresnel term alone: black background, white environment (the paper's Fig. 1g)
        "bottle_fresnel": render.composite(bottle, np.zeros_like(bg), np.ones_like(env), a=0.5),
    }
    # shapecomp samples/sphere/shape.png -b samples/backgrounds/astronaut.png --no-reflection --a A --at 128,128
    sphere = _sm("sphere")
    shots["sphere_a"] = _strip([
        render.composite(sphere, astronaut, no_reflection=True, a=a, scale=0.5, at=(128, 128))[96:416, 96:416]
        for a in (-0.6, 0.3, 1.0)
    ])
    # shapecomp samples/impossible/shape.png -b samples/backgrounds/chelsea.png --at 97,22 --gloss 2
    shots["impossible"] = render.composite(_sm("impossible"), chelsea, env, at=(97, 22), gloss=2, scale=0.35)
    # shapecomp samples/tile/shape.png -b samples/backgrounds/astronaut.png --tile --no-reflection --a 0.8
    shots["shower_door"] = render.composite(_sm("tile"), astronaut, no_reflection=True, tile=True, a=0.8)
    for name, image in shots.items():
        render.write_image(OUT / f"{name}.png", image)
        print(OUT / f"{name}.png")


if __name__ == "__main__":
    main()
