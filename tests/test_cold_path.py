"""The cold path's cheaper steps give what the plain ones gave.

The input checks' fast paths (render/_dtype.py all_finite, in_bounds) answer as
the exact tests do. The oracle is numpy's elementwise test (``np.isfinite``, ``lo <= v <= hi``), one
value at a time; the fast paths sum in OpenCV or reduce in bands of rows, so bad
values go in every place those treat apart: the first and last value, a band's
edge, the tail after whole rows of 1024 pixels, each channel; and in arrays of at
most four values, which OpenCV would take for a scalar.
"""

import cv2
import numpy as np
import pytest

import shapemaps.render as render
from shapemaps.render import ShapemapError
from shapemaps.render import _composite, _pyramid
from shapemaps.render._dtype import all_finite, check_image, in_bounds

BAD = (np.nan, np.inf, -np.inf)
#: (H, W) of large arrays (the fast paths: at least 2^16 values) and tiny ones.
LARGE = ((256, 256), (257, 263))
TINY = ((1, 1), (1, 2), (2, 2), (1, 4), (4, 1), (3, 5))


def places(h, w, c):
    """Flat indices worth a bad value: the ends, the middle, a band's edge, each channel of a pixel."""
    n = h * w * c
    picks = {0, n - 1, n // 2, n // 2 - 1, (h // 2) * w * c, (h // 2) * w * c - 1}
    picks |= {c * (h * w // 2) + k for k in range(c)}
    return sorted(i for i in picks if 0 <= i < n)


def oracle_finite(values):
    return all(np.isfinite(v) for v in values.ravel().tolist())


def oracle_in_bounds(values, lo, hi):
    c = values.shape[-1]
    return all(lo[k] <= v <= hi[k] for px in values.reshape(-1, c).tolist() for k, v in enumerate(px))


@pytest.mark.parametrize("hw", LARGE + TINY)
@pytest.mark.parametrize("c", [1, 3, 4])
def test_all_finite_finds_every_bad_value(hw, c):
    rng = np.random.default_rng(c)
    good = rng.random((*hw, c), dtype=np.float32)
    assert all_finite(good) and oracle_finite(good)
    for i in places(*hw, c):
        for value in BAD:
            bad = good.copy()
            bad.reshape(-1)[i] = value
            assert not all_finite(bad), (i, value)


def test_all_finite_of_finite_values_whose_float32_sum_overflows():
    # 3e38 each: a float32 sum overflows to inf after two; the values are finite all the same
    big = np.full((256, 256, 3), 3e38, np.float32)
    big[::2] *= -1
    big[0, 0, 0] = np.finfo(np.float32).max
    assert all_finite(big) and all_finite(np.abs(big)) and oracle_finite(big[:4])


def test_all_finite_of_views_and_other_layouts():
    rng = np.random.default_rng(0)
    image = rng.random((300, 280, 4), dtype=np.float32)
    image[7, 9, 1] = np.nan
    for view in (image[:, ::2], image[::-1], np.asfortranarray(image), image[:, :, :3], image[..., 1:2],
                 image[5:, 8:], image[::2, 3:], image[:, :-5]):
        assert all_finite(view) == bool(np.isfinite(view).all())
    assert all_finite(image[100:]) and not all_finite(image[:, 9:10])
    assert all_finite(image[:, 10:]) and not all_finite(image[:, 9:])  # a crop: rows OpenCV sums in place
    unaligned = np.frombuffer(b"\0" + np.ones((256, 256, 3), np.float32).tobytes(), np.float32, offset=1)
    assert all_finite(unaligned.reshape(256, 256, 3))


@pytest.mark.parametrize("hw", LARGE + TINY)
def test_in_bounds_agrees_with_the_exact_test(hw):
    rng = np.random.default_rng(hw[0])
    lo, hi = (-1, -1, 0, 0), (1, 1, 1, 1)
    good = rng.uniform(-1, 1, (*hw, 4)).astype(np.float32)
    good[..., 2:] = np.abs(good[..., 2:])
    good.reshape(-1, 4)[0] = (-1, 1, 0, 1)  # the bounds themselves are inside
    good.reshape(-1, 4)[-1] = (1, -1, -0.0, 0)
    assert in_bounds(good, lo, hi) and oracle_in_bounds(good, lo, hi)
    for i in places(*hw, 4):
        outside = (-1.0000001, 1.0000001) if i % 4 < 2 else (-1e-38, 1.0000001)
        for value in BAD + outside:
            bad = good.copy()
            bad.reshape(-1)[i] = value
            assert not in_bounds(bad, lo, hi), (i, value)
            assert not oracle_in_bounds(bad[np.unravel_index(i, bad.shape)[:2]][None], lo, hi)


def test_in_bounds_of_no_values_and_of_other_channel_counts():
    assert in_bounds(np.zeros((0, 5, 4), np.float32), (0,) * 4, (1,) * 4)
    values = np.random.default_rng(1).random((300, 301, 2), dtype=np.float32)
    assert in_bounds(values, (0, 0), (1, 1)) and not in_bounds(values, (0, 0.5), (1, 1))


@pytest.mark.parametrize("hw", LARGE + TINY)
@pytest.mark.parametrize("c", [1, 3, 4])
def test_check_image_still_names_the_parameter(hw, c):
    image = np.full((*hw, c), 0.5, np.float32)
    assert check_image(image, name="background") is image
    for value in BAD:
        bad = image.copy()
        bad[-1, -1, -1] = value
        with pytest.raises(ShapemapError, match=r"^`background` contains NaN or infinite values$"):
            check_image(bad, name="background")
    wide = image.astype(np.float64)
    wide[0, 0, 0] = 1e39  # finite as a float64, infinite as the float32 it is checked as
    with np.errstate(over="ignore"), pytest.raises(ShapemapError, match="`environment` contains NaN"):
        check_image(wide, name="environment")
    with np.errstate(over="ignore"), pytest.raises(ShapemapError, match="`environment` contains NaN"):
        check_image(wide[:, :, 0], name="environment")  # (H, W): a channel axis first


@pytest.mark.parametrize("hw", LARGE + TINY)
def test_shape_map_check_as_before(hw):
    rng = np.random.default_rng(2)
    good = rng.uniform(-1, 1, (*hw, 4)).astype(np.float32)
    good[..., 2:] = np.abs(good[..., 2:])
    sm = render.ShapeMap(good)
    assert np.shares_memory(sm.data, good)  # in range: a view, not a copy
    for i in places(*hw, 4):
        for value in BAD:
            bad = good.copy()
            bad.reshape(-1)[i] = value
            with pytest.raises(ShapemapError, match=r"^the shape map contains NaN or infinite values$"):
                render.ShapeMap(bad)
        bad = good.copy()
        bad.reshape(-1)[i] = 1.5 if i % 2 else -1.5
        sm = render.ShapeMap(bad)  # out of range: a clipped copy
        assert not np.shares_memory(sm.data, bad)
        lo, hi = (-1, 0)[i % 4 >= 2], 1
        assert sm.data.reshape(-1)[i] == np.clip(bad.reshape(-1)[i], lo, hi)
    three = good[..., :3].copy()
    three[0, 0, 2] = np.nan
    with pytest.raises(ShapemapError, match="NaN or infinite"):
        render.ShapeMap(three)


def test_composite_rejects_bad_inputs_of_every_kind():
    sm = np.zeros((300, 300, 4), np.float32)
    sm[100:200, 100:200, 2:] = 1
    bg = np.full((320, 330, 3), 0.5, np.float32)
    fg = np.zeros((300, 300, 4), np.float32)
    for name, args in (("background", (sm, np.where(bg > 0.4, np.inf, 0).astype(np.float32))),
                       ("environment", (sm, bg, bg * np.float32(np.nan))),
                       ("foreground", (sm, bg, None, fg + np.float32(-np.inf)))):
        with pytest.raises(ShapemapError, match=f"`{name}` contains NaN or infinite values"):
            render.composite(*args)
    bad = sm.copy()
    bad[150, 150, 3] = np.nan
    with pytest.raises(ShapemapError, match="the shape map contains NaN"):
        render.composite(bad, bg)


@pytest.mark.parametrize("shape", [(256, 700, 3), (300, 620, 4), (40, 50, 3)])
@pytest.mark.parametrize("sigma", [1.0, 1.3463, 2.0, 5.0])
@pytest.mark.parametrize("border", [cv2.BORDER_REPLICATE, cv2.BORDER_REFLECT_101, cv2.BORDER_REFLECT])
def test_banded_gaussian_is_the_one_call_blur(shape, sigma, border):
    # (256, 700, 3) and (300, 620, 4) are cut into bands of rows; (40, 50, 3) is one call
    image = np.random.default_rng(3).random(shape, dtype=np.float32)
    one = cv2.GaussianBlur(image, (0, 0), sigma, borderType=border)
    assert np.array_equal(_pyramid._gaussian(image, sigma, border), one)
    assert np.array_equal(_pyramid._gaussian(image, sigma, border, bands=True), one)


@pytest.mark.parametrize("sigma", [1.0, 2.0])
def test_bands_of_a_level_opencv_blurs_on_its_threads_are_its_blur(sigma):
    # from 2^20 pixels the one call is OpenCV's own threaded blur: bands of it must match it too
    image = np.random.default_rng(6).random((1024, 1030, 3), dtype=np.float32)
    one = _pyramid._gaussian(image, sigma, cv2.BORDER_REPLICATE)
    assert np.array_equal(one, cv2.GaussianBlur(image, (0, 0), sigma, borderType=cv2.BORDER_REPLICATE))
    assert np.array_equal(_pyramid._gaussian(image, sigma, cv2.BORDER_REPLICATE, bands=True), one)


@pytest.mark.parametrize("tile", [False, True])
@pytest.mark.parametrize("at", [(0, 0), (-37, 21), (150, 260), (500, 500)])
def test_layout_boxes_and_fields_by_the_literal_definitions(at, tile):
    # the boxes are found in bands of rows (a window of 2^17 pixels or more), and so are
    # the fields and their pixel grid (a box of as many: at (0, 0) and tiled)
    rng = np.random.default_rng(4)
    h, w = 330, 460
    data = np.zeros((h, w, 4), np.float32)
    data[20:320, 10:450, 2:] = rng.random((300, 440, 2), dtype=np.float32)
    data[..., :2] = rng.uniform(-1, 1, (h, w, 2))
    data[100, 200, 3] = data[45, 50, 3] = 0
    alpha = np.zeros((h, w), np.float32)
    alpha[5:9, 450:458] = 0.5
    H, W = 420, 640
    lay = _composite._Layout(render.ShapeMap(data), (H, W), at, tile, alpha)
    x0, y0 = at
    rows = np.arange(H) if tile else np.arange(max(0, y0), min(H, y0 + h))
    cols = np.arange(W) if tile else np.arange(max(0, x0), min(W, x0 + w))
    if not len(rows) or not len(cols):
        assert lay.box is None and lay.fg_box is None
        return
    layer = np.ix_((rows - y0) % h, (cols - x0) % w)

    def bbox(mask):
        rr, cc = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
        if not len(rr):
            return None
        return (slice(rows[rr[0]], rows[rr[-1]] + 1), slice(cols[cc[0]], cols[cc[-1]] + 1))

    assert lay.box == bbox(data[..., 3][layer] > 0)
    assert lay.fg_box == bbox(alpha[layer] > 0)
    if lay.box is None:
        return
    g = lay.fields
    under = data[layer][lay.box[0].start - rows[0] : lay.box[0].stop - rows[0],
                        lay.box[1].start - cols[0] : lay.box[1].stop - cols[0]]
    x, y, d, c = np.moveaxis(under, -1, 0)
    for name, want in (("x", x), ("y", y), ("d", d), ("c", c), ("dx", d * x), ("dy", d * y),
                       ("length", np.sqrt(x * x + y * y)), ("dlen", d * np.sqrt(x * x + y * y))):
        assert np.array_equal(getattr(g, name), want), name
    assert g.uncovered.dtype == np.uint8 and np.array_equal(g.uncovered, (c <= 0).astype(np.uint8))
    assert g.fully_covered == bool((c >= 1).all())
    rr, cc = np.mgrid[lay.box[0], lay.box[1]]
    assert np.array_equal(g.rows, rr.astype(np.float32)) and np.array_equal(g.cols, cc.astype(np.float32))


@pytest.mark.parametrize("box", [(slice(0, 300), slice(0, 700)), (slice(10, 290), slice(20, 650)),
                                 (slice(250, 300), slice(0, 5)), (slice(0, 1), slice(699, 700))])
def test_copy_outside_copies_everything_but_the_box(box):
    image = np.random.default_rng(5).random((300, 700, 3), dtype=np.float32)
    out = _composite._copy_outside(image, box)
    outside = np.ones(image.shape[:2], bool)
    outside[box] = False
    assert out.flags.c_contiguous and np.array_equal(out[outside], image[outside])
