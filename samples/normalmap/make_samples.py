"""Regenerate samples/normalmap/: normal maps and the shape maps normal2shapemap makes.

    python samples/normalmap/make_samples.py

Inputs: the unit sphere's analytic normal map (docs/format.md §6) in the OpenGL and the
DirectX convention (8-bit PNG, flat (128, 128, 255) border), and an irregular
blob's normal map (16-bit RGBA PNG, alpha = silhouette), its normals interpolated
from the mesh's vertex normals by a trimesh ray cast (tests/_photo_scenes.py).
"""

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1] / "tests"))

import _photo_scenes as scenes  # noqa: E402

import shapemaps.render as render  # noqa: E402
from shapemaps.tools.normal2shapemap import main as normal2shapemap  # noqa: E402

N = 192


def codes(normals, bits):
    zero, unit = (128, 127) if bits == 8 else (32768, 32767)
    return np.clip(np.rint(zero + unit * normals), 0, 2**bits - 1) / np.float32(2**bits - 1)


def main():
    c = (np.arange(N) + 0.5) / N * 2 - 1
    u, v = np.meshgrid(c / 0.9, -c / 0.9)
    inside = u**2 + v**2 < 1
    sphere = np.where(inside[..., None], np.dstack([u, v, np.sqrt(np.clip(1 - u**2 - v**2, 0, 1))]),
                      [0.0, 0.0, 1.0])
    render.write_image(HERE / "sphere_opengl.png", codes(sphere, 8))
    directx = sphere * [1, -1, 1]
    render.write_image(HERE / "sphere_directx.png", codes(directx, 8))
    objects = [(scenes.placed(scenes.blob(), scale=0.8, rotate=0.7), 1.0)]
    mask, normals = scenes.truth(objects, shape=(N, N))
    normals[~mask] = (0, 0, 1)
    render.write_image(HERE / "blob_normal.png", np.dstack([codes(normals, 16), mask]), bits=16)
    runs = [
        ["sphere_opengl.png", "-o", "sphere_shape.png", "--preview", "sphere_preview.png"],
        ["sphere_directx.png", "--convention", "directx", "-o", "sphere_shape_from_directx.png"],
        ["blob_normal.png", "--thickness", "inflate", "-o", "blob_shape.png",
         "--preview", "blob_preview.png"],
    ]
    for args in runs:
        args = [str(HERE / a) if a.endswith(".png") else a for a in args]
        status = normal2shapemap([*args, "--quiet"])
        if status:
            raise SystemExit(f"normal2shapemap {' '.join(args)} failed ({status})")
        print("normal2shapemap", " ".join(Path(a).name if a.endswith(".png") else a for a in args))


if __name__ == "__main__":
    main()
