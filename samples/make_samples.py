"""Regenerate the renderer's samples: analytic shape maps and the photographs.

    python samples/make_samples.py

Every shape map here is computed from a formula (no hand painting), at 4×
resolution and area-averaged, so edges are antialiased and coverage is the
covered share of each pixel. Photographs come from scikit-image's bundled
data (see samples/README.md for their licences).
"""

from pathlib import Path

import cv2
import numpy as np

import shapemaps.render as render

HERE = Path(__file__).parent
SS = 4  # supersampling factor per axis


def _grid(h, w):
    """Supersampled pixel-centre coordinates (rows down, y up), in pixels."""
    r, c = np.mgrid[0 : h * SS, 0 : w * SS].astype(np.float64)
    return (c + 0.5) / SS, (r + 0.5) / SS


def _downsample(x, y, d, inside):
    """Area-average supersampled fields; x, y, d weighted by coverage."""
    h, w = inside.shape[0] // SS, inside.shape[1] // SS
    cov = cv2.resize(inside.astype(np.float32), (w, h), interpolation=cv2.INTER_AREA)
    out = [cov]
    for f in (x, y, d):
        s = cv2.resize((f * inside).astype(np.float32), (w, h), interpolation=cv2.INTER_AREA)
        out.append(np.where(cov > 0, s / np.maximum(cov, 1e-6), 0).astype(np.float32))
    cov, x, y, d = out
    return render.ShapeMap.from_channels(x, y, d, cov)


def _disk(size):
    """Supersampled unit-disk coordinates (u', v') in [−1, 1] (v up), the sphere's
    thickness sqrt(1 − r²) and the inside mask."""
    cx, cy = _grid(size, size)
    u = cx / size * 2 - 1
    v = 1 - cy / size * 2
    r2 = u * u + v * v
    return u, v, np.sqrt(np.clip(1 - r2, 0, 1)), r2 < 1


def sphere(size=256):
    """The unit sphere of docs/format.md §6: (x, y) = (u', v'), d = sqrt(1 − r²)."""
    u, v, d, inside = _disk(size)
    return _downsample(u, v, d, inside)


def impossible(size=256):
    """A rotating field (x, y) = (v', −u') on a disk: no height field has it."""
    u, v, d, inside = _disk(size)
    return _downsample(v, -u, d, inside)


def _bottle_profile(t):
    """Outer radius R (in units of the body radius) and dR/dt along height t ∈ [0, 1] (up)."""
    body, neck = 1.0, 0.28
    # body up to 0.55, a smooth shoulder to 0.72, a neck to 0.97, a lip at the top
    s = np.clip((t - 0.55) / 0.17, 0, 1)
    shoulder = body + (neck - body) * (3 * s**2 - 2 * s**3)
    ds = np.where((t > 0.55) & (t < 0.72), (neck - body) * (6 * s - 6 * s**2) / 0.17, 0)
    base = np.clip(t / 0.04, 0, 1)  # rounded foot
    foot = np.sqrt(base * (2 - base))
    r = shoulder * foot
    dr = ds * foot + np.where(t < 0.04, shoulder * (1 - base) / np.maximum(foot, 1e-3) / 0.04, 0)
    lip = (t > 0.93) & (t < 0.97)
    r = np.where(lip, r * 1.18, r)
    return r, dr


def bottle(height=400, width=640, canvas_h=427):
    """A half-full glass bottle: thin shell, thick liquid body, thin neck.

    The outer surface is a surface of revolution x² + z² = R(y)², whose
    normal is (x, −R·R', z) / (R·sqrt(1 + R'²)). Thickness is the length
    of the view ray inside glass or liquid: the outer chord minus the
    empty inner chord above the liquid line; normalised by the body's chord.
    """
    cx, cy = _grid(canvas_h, width)
    top = (canvas_h - height) / 2
    t = 1 - (cy - top) / height  # height along the bottle, up
    body_px = height * 0.22  # body radius in pixels
    q = (cx - width / 2) / body_px  # offset from the axis in body radii
    valid = (t >= 0) & (t <= 0.97)
    R, dR = _bottle_profile(np.clip(t, 0, 1))
    dR = dR * body_px / height  # dR/dy, both in body radii
    inside = valid & (np.abs(q) < R)
    z = np.sqrt(np.clip(R * R - q * q, 0, None))
    norm = R * np.sqrt(1 + dR**2)
    nx = np.where(inside, q / np.maximum(norm, 1e-6), 0)
    ny = np.where(inside, -R * dR / np.maximum(norm, 1e-6), 0)
    shell = 0.06
    ri = np.clip(R - shell, 0, None)
    inner = 2 * np.sqrt(np.clip(ri * ri - q * q, 0, None))
    liquid = t < 0.42
    d = 2 * z - np.where(liquid, 0, inner)
    d = d / 2.0
    return _downsample(nx, ny, np.clip(d, 0, 1), inside)


def bottle_foreground(sm):
    """A paper label on the body and a soft highlight, RGBA float32."""
    h, w = sm.shape
    fg = np.zeros((h, w, 4), np.float32)
    rows, cols = np.mgrid[0:h, 0:w]
    label = (rows > h * 0.55) & (rows < h * 0.72) & (np.abs(sm.x) < 0.85) & (sm.c > 0.99)
    fg[label] = (0.93, 0.89, 0.78, 1.0)
    band = label & (rows > h * 0.6) & (rows < h * 0.635)
    fg[band] = (0.62, 0.08, 0.1, 1.0)
    glint = (sm.c > 0.99) & (np.abs(sm.x + 0.55) < 0.07) & (rows < h * 0.5)
    fg[glint] = (1.0, 1.0, 1.0, 0.55)
    fg[..., 3] = cv2.GaussianBlur(fg[..., 3], (0, 0), 1.0)
    return fg


def shower_door(size=64):
    """A painterly tile: a reeded glass whose ridges wobble (the paper's "shower door")."""
    r, c = np.mgrid[0:size, 0:size].astype(np.float64)
    u, v = (c + 0.5) / size, 1 - (r + 0.5) / size
    x = 0.8 * np.sin(2 * np.pi * (2 * u + 0.15 * np.sin(2 * np.pi * v)))
    y = 0.35 * np.sin(2 * np.pi * v)
    d = np.full_like(x, 0.5)
    return render.ShapeMap.from_channels(x, y, d, np.ones_like(x))


def photographs():
    import skimage.data as data

    out = HERE / "backgrounds"
    out.mkdir(exist_ok=True)
    for name in ("astronaut", "chelsea"):
        render.write_image(out / f"{name}.png", render.as_float32(getattr(data, name)()))


def main():
    maps = {
        "sphere": sphere(),
        "impossible": impossible(),
        "bottle": bottle(),
        "tile": shower_door(),
    }
    for name, sm in maps.items():
        (HERE / name).mkdir(exist_ok=True)
        render.write_shapemap(HERE / name / "shape.png", sm)
    render.write_image(HERE / "bottle" / "foreground.png", bottle_foreground(maps["bottle"]), bits=8)
    photographs()


if __name__ == "__main__":
    main()
