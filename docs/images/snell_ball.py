"""Make docs/images/snell_ball.png: a glass ball over the shipped photograph, three ways.

    python docs/images/snell_ball.py

Columns: the artistic mode at the a that suggest_a gives (s = 0.25), the Snell
mode, and the exact answer (rays through a true sphere, as tests/test_snell.py
computes it). Rows: D = 1 and D = 3 ball diameters behind; η = 1.5, no
reflection, no blur. The background is render/data/background.png (scikit-image
`rocket`, public domain).
"""

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests"))

import shapemaps.render as render  # noqa: E402
from shapemaps.render._sample import sample  # noqa: E402
from shapemaps.render._snell import suggest_a  # noqa: E402
from test_snell import ball_exact, ball_map  # noqa: E402


def main():
    n, eta = 256, 1.5
    x, y, d, inside, *_ = ball_map(n)
    sm = np.dstack([x, y, d, inside]).astype(np.float32)
    bg = render.default_background()
    H, W = bg.shape[:2]
    at = ((W - n) // 2, (H - n) // 2)
    win = (slice(at[1], at[1] + n), slice(at[0], at[0] + n))
    clear = dict(no_reflection=True, adaptive_blur=0, w=1.0, at=at)
    rows = []
    for D in (1.0, 3.0):
        a = suggest_a(sm, ior=eta, object_depth=1, bg_distance=D, w=1.0)
        artistic = render.composite(sm, bg, a=a, allow_extreme=True, **clear)[win]
        snell = render.composite(sm, bg, optics="snell", ior=eta, object_depth=1, bg_distance=D, **clear)[win]
        ec, er = ball_exact(n, eta, D)
        grid_r, grid_c = np.mgrid[0:n, 0:n]
        with np.errstate(invalid="ignore"):
            exact = sample(bg, (grid_c + at[0] + np.nan_to_num(ec)).astype(np.float32),
                           (grid_r + at[1] + np.nan_to_num(er)).astype(np.float32))
        exact = np.where(inside[..., None], exact, bg[win])
        rows.append(np.hstack([artistic, snell, exact]))
    render.write_image(Path(__file__).with_suffix(".png"), np.vstack(rows))


if __name__ == "__main__":
    main()
