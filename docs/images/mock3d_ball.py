"""The pictures of docs/mock3d.md: the shipped Mock3D scene's six inputs and its renders.

    python docs/images/mock3d_ball.py

Writes mock3d_inputs.png (the six images), mock3d_views.png (the page's
picture, its lights-only and check-Fresnel views, and the nearest native
scene when the renderer has the native painted shading of docs/format.md §8).
"""

import sys
from pathlib import Path

import cv2
import numpy as np

import shapemaps.render as render

HERE = Path(__file__).parent
SAMPLE = HERE.parents[1] / "samples" / "mock3d"
TILE = (320, 240)


def _tile(image, label):
    image = np.asarray(image, np.float32)
    if image.ndim == 2:
        image = image[..., None]
    if image.shape[2] == 4:  # over a checkerboard
        check = ((np.indices(image.shape[:2]).sum(0) // 8) % 2 * 0.25 + 0.5)[..., None]
        image = image[..., :3] * image[..., 3:] + check * (1 - image[..., 3:])
    image = cv2.resize(np.ascontiguousarray(image[..., :3]), TILE, interpolation=cv2.INTER_AREA)
    codes = np.ascontiguousarray((np.clip(image, 0, 1) * 255).round().astype(np.uint8))
    cv2.rectangle(codes, (0, 0), (8 + 8 * len(label), 20), (0, 0, 0), -1)
    cv2.putText(codes, label, (4, 15), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
    return codes


def main():
    toml = SAMPLE / "ball.toml"
    if not toml.exists():
        sys.exit("run samples/mock3d/make_mock3d.py first")
    scene = render.load_scene(toml)
    files = scene.images
    names = (("dark", "dark"), ("bright", "bright"), ("shape", "shape"), ("alpha", "alpha control"),
             ("reflection", "reflection 512x256"), ("refraction", "refraction 480x360"))
    tiles = [_tile(render.read_image(files[k]), label) for k, label in names]
    sheet = np.vstack([np.hstack(tiles[:3]), np.hstack(tiles[3:])])
    render.write_image(HERE / "mock3d_inputs.png", sheet.astype(np.float32) / 255)

    comp = scene.compositor()
    u = scene.settings.as_dict()
    views = [(comp.render(profile="mock3d", mock3d=u), "mock3d profile"),
             (comp.render(profile="mock3d", mock3d={**u, "lightsOnly": True}), "lightsOnly"),
             (comp.render(profile="mock3d", mock3d={**u, "checkFresnel": True}), "checkFresnel")]
    native = SAMPLE / "ball_native.toml"
    if "dark" in render.Layer.__dataclass_fields__ and native.exists():  # the native painted shading (docs/format.md §8) is there
        views.append((render.render_scene(native), "nearest native (--to-native)"))
    tiles = [_tile(v, label) for v, label in views]
    while len(tiles) % 2:
        tiles.append(np.zeros_like(tiles[0]))
    half = len(tiles) // 2
    sheet = np.vstack([np.hstack(tiles[:half]), np.hstack(tiles[half:])])
    render.write_image(HERE / "mock3d_views.png", sheet.astype(np.float32) / 255)


if __name__ == "__main__":
    main()
