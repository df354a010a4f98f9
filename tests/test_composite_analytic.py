"""render.composite against closed-form truths of docs/format.md §4 and §6.

- A constant field (x, y, d) moves the background by (Δcol, Δrow) = a·d·s·m·(−x, +y) px.
- On a ball that fills the layer a sample at offset p comes from p·(1 − 2·a·s·d).
- With f = 0 and no blur, a = 0 or d = 0 gives exactly α·FI + (1 − α)·BI.
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

import shapemaps.render as render

NO_BLUR = dict(gloss=0, translucency=0, adaptive_blur=0)


def checkerboard(n=64, cell=8):
    rows, cols = np.mgrid[:n, :n]
    chk = ((rows // cell + cols // cell) % 2).astype(np.float32)
    # three different channels, so that a swapped or mirrored axis shows
    return np.dstack([chk, 1 - chk, 0.25 + 0.5 * chk]).astype(np.float32)


def constant_map(n, x, y, d):
    return render.ShapeMap.from_channels(
        np.full((n, n), x, np.float32), np.full((n, n), y, np.float32),
        np.full((n, n), d, np.float32), np.ones((n, n), np.float32))


def shifted(bg, dcol, drow):
    """Bilinear samples of bg at (J + dcol, I + drow) for the pixels whose four neighbours are inside.

    Returns the rows R, columns C (index arrays) and the expected values there.
    """
    n = bg.shape[0]
    c0, r0 = int(np.floor(dcol)), int(np.floor(drow))
    fc, fr = dcol - c0, drow - r0
    rows = np.arange(max(0, -r0), min(n, n - r0 - 1))
    cols = np.arange(max(0, -c0), min(n, n - c0 - 1))
    R, C = np.meshgrid(rows, cols, indexing="ij")
    expected = ((1 - fr) * ((1 - fc) * bg[R + r0, C + c0] + fc * bg[R + r0, C + c0 + 1])
                + fr * ((1 - fc) * bg[R + r0 + 1, C + c0] + fc * bg[R + r0 + 1, C + c0 + 1]))
    return R, C, expected


@pytest.mark.parametrize(
    "x, y, d, a",
    [
        (0.5, 0.25, 1.0, 0.5),  # Δ = 8·(−0.5, 0.25) = (−4, +2) px: whole pixels
        (-0.40625, -0.3125, 1.0, 0.5),  # Δ = (+3.25, −2.5) px: sub-pixel, on the 1/32 grid
        (0.15625, 0.578125, 0.5, -0.5),  # Δ = −4·(−0.15625, 0.578125) = (+0.625, −2.3125) px
    ],
)
def test_constant_field_shifts_a_checkerboard_by_the_spec_amount(x, y, d, a):
    n, s = 64, 0.25
    bg = checkerboard(n)
    out = render.composite(constant_map(n, x, y, d), bg, a=a, scale=s, no_reflection=True, **NO_BLUR)
    dcol, drow = a * d * s * n * -x, a * d * s * n * y  # docs/format.md §4, m = n
    R, C, expected = shifted(bg, dcol, drow)
    # The shifts are multiples of 1/32 px, which OpenCV's remap represents exactly,
    # and the weights are then exact binary fractions: only float32 rounding is left.
    assert_allclose(out[R, C], expected, rtol=0, atol=1e-6)
    if dcol == int(dcol) and drow == int(drow):
        assert_array_equal(out[R, C], bg[R + int(drow), C + int(dcol)])


def test_constant_field_off_grid_shift():
    """A shift off the 1/32 grid: right to 1/64 px, i.e. |Δ value| ≤ (1 + 1)/64 on a 0/1 checkerboard."""
    n = 64
    x, y, d, a, s = 0.3, -0.45, 0.9, 0.7, 0.25
    bg = checkerboard(n)
    out = render.composite(constant_map(n, x, y, d), bg, a=a, scale=s, no_reflection=True, **NO_BLUR)
    dcol, drow = a * d * s * n * -x, a * d * s * n * y
    R, C, expected = shifted(bg, dcol, drow)
    assert_allclose(out[R, C], expected, rtol=0, atol=2 / 64 + 1e-6)
    # and the sample positions themselves, read back from a linear-ramp background
    # (bilinear is exact on a ramp), are the format document's to within the remap's 1/64 px
    ramp = ramp_background(n)
    out = render.composite(constant_map(n, x, y, d), ramp, a=a, scale=s, no_reflection=True, **NO_BLUR)
    col_s, row_s = positions(out, n)
    assert_allclose(col_s[R, C] - C, dcol, atol=1 / 64 + 1e-4)
    assert_allclose(row_s[R, C] - R, drow, atol=1 / 64 + 1e-4)


def ramp_background(n):
    """Channel 0 = 0.1 + 0.8·col/(n − 1), channel 1 = 0.1 + 0.8·row/(n − 1): bilinear is exact on it."""
    rows, cols = np.mgrid[:n, :n].astype(np.float64)
    return np.dstack([0.1 + 0.8 * cols / (n - 1), 0.1 + 0.8 * rows / (n - 1),
                      np.full((n, n), 0.5)]).astype(np.float32)


def positions(out, n):
    """(col, row) each output pixel sampled, read back from a ramp background."""
    return (out[..., 0] - 0.1) * (n - 1) / 0.8, (out[..., 1] - 0.1) * (n - 1) / 0.8


def ball(n):
    """docs/format.md §6 unit sphere filling an n×n layer: (x, y) = (u', v'), d = sqrt(1 − r²)."""
    i, j = np.mgrid[:n, :n].astype(np.float64)
    x = 2 * (j + 0.5) / n - 1
    y = 1 - 2 * (i + 0.5) / n
    r2 = x * x + y * y
    inside = r2 < 1
    d = np.sqrt(np.clip(1 - r2, 0, 1))
    return render.ShapeMap.from_channels(
        np.where(inside, x, 0), np.where(inside, y, 0), np.where(inside, d, 0),
        inside.astype(np.float32)), inside


@pytest.mark.parametrize(
    "a, s, kind",
    [(0.3, 0.25, "magnifies"), (1.0, 0.75, "inverts"), (-0.5, 0.5, "shrinks")],
)
def test_ball_samples_from_p_times_one_minus_2asd(a, s, kind):
    n, pad = 64, 16
    big = n + 2 * pad
    sm, inside = ball(n)
    out = render.composite(sm, ramp_background(big), a=a, scale=s, at=(pad, pad), no_reflection=True, **NO_BLUR)
    col_s, row_s = positions(out, big)
    col_s, row_s = col_s[pad:pad + n, pad:pad + n], row_s[pad:pad + n, pad:pad + n]
    centre = pad + n / 2 - 0.5  # the ball's centre in background pixel coordinates
    i, j = np.mgrid[:n, :n]
    p_col, p_row = j + 0.5 - n / 2, i + 0.5 - n / 2
    d = sm.d.astype(np.float64)
    factor = 1 - 2 * a * s * d
    # the remap puts samples on a 1/32 px grid (≤ 1/64 px off); 1e-4 px is float32 of the ramp values
    tol = 1 / 64 + 1e-4
    assert_allclose((col_s - centre)[inside], (p_col * factor)[inside], atol=tol)
    assert_allclose((row_s - centre)[inside], (p_row * factor)[inside], atol=tol)
    q_col, q_row = col_s - centre, row_s - centre
    rad, rad_s = np.hypot(p_col, p_row), np.hypot(q_col, q_row)
    core = inside & (rad > 2) & (d > 0.1)  # well clear of the 1/64 px remap error
    if kind == "magnifies":  # 0 < factor < 1: the pixel shows a spot nearer the centre
        assert (rad_s[core] < rad[core]).all() and (p_col * q_col + p_row * q_row)[core].min() > 0
    elif kind == "inverts":  # factor < 0 where 2·a·s·d > 1: the sample is across the centre
        flip = core & (2 * a * s * d > 1.05)
        assert flip.sum() > 0.5 * core.sum()
        assert ((p_col * q_col + p_row * q_row)[flip] < 0).all()
    else:  # factor > 1: the pixel shows a spot farther out
        assert (rad_s[core] > rad[core]).all()
    # outside the disk (c = 0) the background is untouched
    assert_array_equal(out[pad:pad + n, pad:pad + n][~inside], ramp_background(big)[pad:pad + n, pad:pad + n][~inside])


def random_inputs(seed, n_bg=(50, 60), n_layer=(30, 40)):
    rng = np.random.default_rng(seed)
    H, W = n_bg
    h, w = n_layer
    bg = rng.random((H, W, 3), np.float32)
    env = rng.random((20, 30, 3), np.float32)
    fg = rng.random((h, w, 4), np.float32)
    data = np.dstack([rng.uniform(-1, 1, (h, w, 2)), rng.random((h, w)), rng.random((h, w))]).astype(np.float32)
    return data, bg, env, fg


@pytest.mark.parametrize(
    "case, params",
    [
        ("a=0", dict(a=0.0, no_reflection=True, **NO_BLUR)),
        ("d=0", dict(a=0.7, no_reflection=True, **NO_BLUR)),
        ("a=0, f=0 by curves", dict(a=0.0, fresnel_lo="0:0,1:0", fresnel_hi="0:0,1:0", **NO_BLUR)),
        ("d=0, f=0 by curves, plane", dict(a=-0.6, reflection="plane", fresnel_lo="0:0,1:0",
                                           fresnel_hi="0:0,1:0", **NO_BLUR)),
        ("d=0, default adaptive blur", dict(a=0.7, no_reflection=True, gloss=0, translucency=0)),
    ],
)
@pytest.mark.parametrize("at", [(5, 7), (-6, 25)])
def test_no_refraction_no_reflection_is_plain_alpha_over(case, params, at):
    data, bg, env, fg = random_inputs(3)
    if case.startswith("d=0"):
        data[:, :, 2] = 0
    out = render.composite(data, bg, env, fg, alpha_g=0.7, at=at, **params)
    expected = bg.astype(np.float64).copy()
    h, w = data.shape[:2]
    x0, y0 = at
    # the part of the layer that lands on the background
    I0, I1 = max(0, y0), min(bg.shape[0], y0 + h)
    J0, J1 = max(0, x0), min(bg.shape[1], x0 + w)
    f = fg[I0 - y0:I1 - y0, J0 - x0:J1 - x0].astype(np.float64)
    alpha = 0.7 * f[:, :, 3:]
    expected[I0:I1, J0:J1] = alpha * f[:, :, :3] + (1 - alpha) * expected[I0:I1, J0:J1]
    # exact up to float32 rounding of the blend (a few ulps of values ≤ 1)
    assert_allclose(out, expected, rtol=0, atol=1e-6)
