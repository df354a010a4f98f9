"""Write the sample sketches of samples/sketch/ and the shape maps made from them.

    python samples/sketch/make_samples.py

Every input here is drawn by this script (the SVG is hand-written text below),
so all are ours to ship (MIT, like the project). The shape maps and previews
are then made with the sketch2shapemap CLI exactly as the commands printed.
"""

from pathlib import Path

import cv2
import numpy as np

import shapemaps.render as render
from shapemaps.tools.sketch2shapemap import main

HERE = Path(__file__).resolve().parent

ICON_SVG = """\
<svg xmlns="http://www.w3.org/2000/svg" width="320" height="160" viewBox="0 0 640 320">
  <!-- a ring: one path, two circles, even-odd fill -->
  <path fill-rule="evenodd" fill="#222"
        d="M 40 160 A 120 120 0 1 0 280 160 A 120 120 0 1 0 40 160 Z
           M 100 160 A 60 60 0 1 0 220 160 A 60 60 0 1 0 100 160 Z"/>
  <!-- the letter A: outer outline and its counter wound the other way (non-zero) -->
  <g transform="translate(330 20) scale(1.1)">
    <path fill="#222" d="M 0 260 L 95 0 L 155 0 L 250 260 L 190 260 L 168 196 L 82 196 L 60 260 Z
                         M 100 146 L 150 146 L 125 72 Z"/>
  </g>
</svg>
"""


def coverage(fn, h, w, ss=8):
    """Area coverage of the region fn(x, y) < 0 (pixel units) by ss×ss supersampling."""
    o = (np.arange(ss) + 0.5) / ss
    rows = (np.arange(h)[:, None] + o[None, :]).ravel()
    cols = (np.arange(w)[:, None] + o[None, :]).ravel()
    inside = fn(cols[None, :], rows[:, None]) < 0
    return inside.reshape(h, ss, w, ss).mean(axis=(1, 3)).astype(np.float32)


def drop_silhouette(size=256):
    """A water drop: a disk with a pointed cap, alpha-only on transparent."""
    cx, cy, r = size * 0.5, size * 0.6, size * 0.3

    tip = size * 0.08
    dist = cy - tip
    half = np.arcsin(r / dist)  # half-angle of the cone from the tip tangent to the disk
    join = tip + np.sqrt(dist**2 - r**2) * np.cos(half)  # height of the tangent points

    def fn(x, y):
        disk = np.hypot(x - cx, y - cy) - r
        ang = np.arctan2(np.abs(x - cx), y - tip)
        cone = np.where((y > tip) & (y <= join), ang - half, 1.0)
        return np.minimum(disk, cone)

    a = coverage(fn, size, size)
    rgba = np.zeros((size, size, 4), np.float32)
    rgba[:, :, :3] = (0.15, 0.35, 0.8)
    rgba[:, :, 3] = a
    return rgba


def fish_lines(w=320, h=200):
    """A fish as a line drawing: the body and the tail are two closed regions."""
    img = np.full((h, w), 255, np.uint8)
    k = 1 << 4  # OpenCV sub-pixel coordinates with 4 fractional bits
    cv2.ellipse(img, (int(150 * k), int(100 * k)), (int(105 * k), int(62 * k)), 0, 0, 360, 0, 3,
                cv2.LINE_AA, 4)
    tail = np.array([[250, 100], [305, 45], [300, 155]], np.float64)
    cv2.polylines(img, [np.round(tail * k).astype(np.int32)], True, 0, 3, cv2.LINE_AA, 4)
    return img


def fish_creases(w=320, h=200):
    """A gill line on the fish's body (dark on white, same size as the drawing)."""
    img = np.full((h, w), 255, np.uint8)
    k = 1 << 4
    cv2.ellipse(img, (int(120 * k), int(100 * k)), (int(35 * k), int(48 * k)), 0, -60, 60, 0, 2,
                cv2.LINE_AA, 4)
    return img


def run(argv):
    print("sketch2shapemap " + " ".join(argv))
    assert main(argv) == 0


def write_all():
    render.write_image(HERE / "drop.png", drop_silhouette())
    cv2.imwrite(str(HERE / "fish_lines.png"), fish_lines())
    cv2.imwrite(str(HERE / "fish_creases.png"), fish_creases())
    (HERE / "icon.svg").write_text(ICON_SVG)

    def rel(name):
        path = HERE / name
        return str(path.relative_to(Path.cwd())) if path.is_relative_to(Path.cwd()) else str(path)

    run([rel("drop.png"), "-o", rel("drop_map.png"), "--preview", rel("drop_preview.png"), "-q"])
    run([rel("fish_lines.png"), "-o", rel("fish_map.png"), "--creases", rel("fish_creases.png"),
         "--crease-sign", "0.6", "--preview", rel("fish_preview.png"), "-q"])
    run([rel("icon.svg"), "-o", rel("icon_map.png"), "--size", "480", "--margin", "8",
         "--preview", rel("icon_preview.png"), "-q"])


if __name__ == "__main__":
    write_all()
