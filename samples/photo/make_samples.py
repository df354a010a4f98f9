"""Regenerate samples/photo/: rendered photos and the shape maps photo2shapemap makes.

    PYOPENGL_PLATFORM=egl python samples/photo/make_samples.py

The photos are rendered by pyrender (tests/_photo_scenes.py): a sphere (albedo
0.85) and an irregular blob (albedo 0.45, 0.35, 0.6) lit by a red half-space
source on the right and a green one above, over scikit-image's `astronaut`, and
over a flat blue backdrop; saved sRGB-encoded with 1 code of sensor noise.
"""

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1] / "tests"))

import _photo_scenes as scenes  # noqa: E402

import shapemaps.render as render  # noqa: E402
from shapemaps.tools.photo2shapemap import main as photo2shapemap  # noqa: E402

SHAPE = (192, 256)


def main():
    objects = scenes.default_objects()
    photo = scenes.render_scene(objects, shape=SHAPE, background="astronaut")
    plate = scenes.render_scene(objects, shape=SHAPE, background="astronaut", with_objects=False,
                                seed=1)
    blue = scenes.render_scene(objects, shape=SHAPE, background=(40, 60, 200))
    for name, img in (("photo.png", photo), ("clean_plate.png", plate), ("bluescreen.png", blue)):
        render.write_image(HERE / name, img / np.float32(255))
    runs = [
        ["photo.png", "-o", "shape_auto.png", "--preview", "preview_auto.png"],
        ["photo.png", "--clean-plate", "clean_plate.png", "--thickness", "dome",
         "-o", "shape_plate_dome.png", "--save-mask", "mask_plate.png"],
        ["bluescreen.png", "--outside", "neutral", "-o", "shape_bluescreen.png"],
    ]
    for args in runs:
        args = [str(HERE / a) if a.endswith(".png") else a for a in args]
        status = photo2shapemap([*args, "--quiet"])
        if status:
            raise SystemExit(f"photo2shapemap {' '.join(args)} failed ({status})")
        print("photo2shapemap", " ".join(Path(a).name if a.endswith(".png") else a for a in args))


if __name__ == "__main__":
    main()
