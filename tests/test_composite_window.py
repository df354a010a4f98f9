"""The renderer builds only what a render needs (issue 14): blur levels up to the
largest σ asked for, over the window of the background the lookups reach. None
of that may change a pixel: a cold render equals a warm one, a window-limited
pyramid equals one built over the whole image, and the oracle of docs/format.md §4
(reference_composite.py) still holds where the window is clamped at the
image's edges and the levels are capped.
"""

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter

import shapemaps.render as render
from shapemaps.render._pyramid import level_of_sigma
from reference_composite import reference_composite
from test_composite_reference import ENV, FG, SHAPE, smooth

EDGES = ["clamp", "reflect", "wrap"]
NDIMAGE_MODE = {"clamp": "nearest", "reflect": "reflect", "wrap": "wrap"}

rng = np.random.default_rng(11)
BIG = smooth(rng, (160, 224, 3), 7, 0.05, 0.95)  # a background much larger than the 40x56 layer
BLUR = dict(a=0.7, scale=0.5, translucency=1.5, adaptive_blur=0.2, gloss=2.0)


def _built(comp, which="background"):
    """(window box, top level) of a Compositor's pyramid (white box: what was built)."""
    (pyr,) = comp._cache["pyramid-" + which].values()
    return pyr._built.box, pyr._built.top


@pytest.mark.parametrize("edge", EDGES)
@pytest.mark.parametrize("at", [(90, 60), (-20, 130), (190, -15)], ids=["inside", "left-bottom-out", "right-top-out"])
def test_cold_render_equals_warm(edge, at):
    """A Compositor that rendered a wider, blurrier frame first (window and levels
    grown) gives what a fresh composite gives."""
    params = dict(BLUR, at=at, edge=edge)
    comp = render.Compositor(SHAPE, BIG, ENV, FG)
    first = comp.render(**params)
    comp.render(**{**params, "a": -1.0, "scale": 1.0, "translucency": 6.0, "gloss": 5.0})
    comp.render(**{**params, "a": 0.2, "scale": 0.1, "translucency": 0.5, "gloss": 0.0})
    warm = comp.render(**params)
    cold = render.composite(SHAPE, BIG, ENV, FG, **params)
    assert np.abs(warm - cold).max() <= 1e-6  # measured 0 (bit for bit)
    assert np.abs(first - cold).max() <= 1e-6


@pytest.mark.parametrize("params", [dict(tile=True, at=(7, -3)), dict(linear=True, at=(90, 60))],
                         ids=["tile", "linear"])
def test_cold_render_equals_warm_tiled_and_linear(params):
    p = dict(BLUR, **params)
    comp = render.Compositor(SHAPE, BIG, ENV, FG)
    comp.render(**{**p, "a": -1.0, "scale": 1.0, "translucency": 6.0})
    assert np.abs(comp.render(**p) - render.composite(SHAPE, BIG, ENV, FG, **p)).max() <= 1e-6


@pytest.mark.parametrize("edge", EDGES)
@pytest.mark.parametrize("smax", [0.8, 3.0, 12.0, 40.0])
@pytest.mark.parametrize("where", ["middle", "corner", "outside"])
def test_window_changes_nothing(edge, smax, where):
    """Lookups through a pyramid built over their window only (and up to their level)
    equal those through one built over the whole image, for per-pixel and constant σ."""
    r0, c0, off = {"middle": (60, 90, 0.0), "corner": (4, 6, -12.0), "outside": (140, 200, 30.0)}[where]
    rr, cc = np.mgrid[r0:r0 + 24, c0:c0 + 30].astype(np.float32)
    cols = cc + off + rng.random(cc.shape, np.float32) * 6 - 3
    rows = rr + off + rng.random(cc.shape, np.float32) * 6 - 3
    sigma = (rng.random(cc.shape) * smax).astype(np.float32)
    window = render.BlurPyramid(BIG, edge=edge)
    whole = render.BlurPyramid(BIG, edge=edge)
    whole.level(whole.TOP)  # every level over the whole padded image
    assert np.array_equal(window.sample(cols, rows, sigma), whole.sample(cols, rows, sigma))
    assert np.array_equal(window.sample(cols, rows, smax), whole.sample(cols, rows, smax))
    box, top = window._built.box, window._built.top
    assert top < whole.TOP
    if where == "middle" and smax <= 3 and edge == "clamp":  # the window is a small part of the image
        assert (box[1] - box[0]) * (box[3] - box[2]) < 0.5 * (BIG.shape[0] + 128) * (BIG.shape[1] + 128)


# Constant translucency T against the oracle fed the exactly blurred background, with
# the layer small beside the background (the window a part of it) and off its edges
# (the window clamped there). Measured max |render − oracle| over the nine cases of
# each σ (15 Dec 2026): T=1.5: 1.9e-5 .. 1.3e-4, T=4: 6.6e-4 .. 1.2e-3 (the
# pyramid's approximation of the Gaussian); the bounds are ~1.5x the largest.
WINDOW_BOUND = {1.5: 2e-4, 4.0: 1.8e-3}


@pytest.mark.parametrize("edge", EDGES)
@pytest.mark.parametrize("sigma", [1.5, 4.0])
@pytest.mark.parametrize("at", [(90, 60), (-20, 130), (190, -15)], ids=["inside", "left-bottom-out", "right-top-out"])
def test_window_and_level_cap_against_the_oracle(edge, sigma, at, monkeypatch):
    import shapemaps.render._pyramid as pyramid

    monkeypatch.setattr(pyramid, "_DIRECT_PIXELS", 0)  # the pyramid, not the exact blur of a small image
    blurred = gaussian_filter(BIG.astype(np.float64), sigma=(sigma, sigma, 0), mode=NDIMAGE_MODE[edge])
    kw = dict(no_reflection=True, a=0.8, scale=1.0, at=at, edge=edge)
    comp = render.Compositor(SHAPE, BIG, ENV, FG)
    out = comp.render(**kw, translucency=sigma, adaptive_blur=0, gloss=0)
    ref = reference_composite(SHAPE, BIG, ENV, FG, **kw, refraction_image=blurred)
    err = np.abs(out - ref)
    worst = np.unravel_index(err.argmax(), err.shape)
    assert err.max() <= WINDOW_BOUND[sigma], f"error {err.max():.3g} at (row, col, ch) {worst}"
    box, top = _built(comp)
    assert top == int(np.ceil(float(level_of_sigma(sigma))))  # σ 1.5: level 3, σ 4: level 5 (of 15)
    full = (BIG.shape[0] + 128, BIG.shape[1] + 128)
    if edge == "clamp":  # clamp never needs the far side: the window is part of the image
        assert (box[1] - box[0]) < full[0] or (box[3] - box[2]) < full[1]


@pytest.mark.parametrize("edge", EDGES)
def test_lookups_in_bands_change_nothing(edge, monkeypatch):
    """Many lookups (8K) are made a band of rows at a time, and large levels blurred
    in place: the same values."""
    import shapemaps.render._pyramid as pyramid

    rr, cc = np.mgrid[0:40, 0:50].astype(np.float32)
    cols, rows = cc * 4 + rng.random(cc.shape, np.float32) * 9, rr * 3 - 20
    sigma = (rng.random(cc.shape) * 10).astype(np.float32)
    whole = [render.BlurPyramid(BIG, edge=edge).sample(cols, rows, s) for s in (sigma, 2.5, 0.0)]
    monkeypatch.setattr(pyramid, "_BAND_PIXELS", 7 * 50)  # bands of 7 rows
    monkeypatch.setattr(pyramid, "_IN_PLACE_VALUES", 1000)  # every level in place
    banded = [render.BlurPyramid(BIG, edge=edge).sample(cols, rows, s) for s in (sigma, 2.5, 0.0)]
    for a, b in zip(whole, banded):
        assert np.array_equal(a, b)


def test_shapemap_range_check_in_one_pass():
    """ShapeMap keeps an in-range map as a view and clips one out of range on any
    channel's either bound; NaN and infinity are refused (the check is one cv2.inRange)."""
    from shapemaps.render import ShapemapError

    good = np.dstack([np.full((6, 7, 2), -1.0), np.zeros((6, 7, 1)), np.ones((6, 7, 1))]).astype(np.float32)
    assert np.shares_memory(render.ShapeMap(good).data, good)
    for ch, value in [(0, -1.01), (1, 1.5), (2, -0.2), (3, 1.2)]:
        bad = good.copy()
        bad[2, 3, ch] = value
        sm = render.ShapeMap(bad)
        assert not np.shares_memory(sm.data, bad)
        assert sm.data[2, 3, ch] == np.clip(value, -1 if ch < 2 else 0, 1)
    for value in (np.nan, np.inf):
        bad = good.copy()
        bad[1, 1, 2] = value
        with pytest.raises(ShapemapError, match="NaN or infinite"):
            render.ShapeMap(bad)


@pytest.mark.parametrize("edge", EDGES)
@pytest.mark.parametrize("at", [(90, 60), (-20, 130)], ids=["inside", "left-bottom-out"])
def test_a_reused_atlas_is_read_only_where_stored(edge, at, monkeypatch):
    """Atlases are reused uncleared (a batch's next frame): lookups must read only
    what their window stored. Hand every pyramid an atlas full of garbage: same pixels."""
    import shapemaps.render._pyramid as pyramid

    params = dict(BLUR, at=at, edge=edge)
    clean = render.composite(SHAPE, BIG, ENV, FG, **params)
    comp = render.Compositor(SHAPE, BIG, ENV, FG)
    warm = [comp.render(**{**params, "a": a}) for a in (0.7, -0.9, 0.7)]
    monkeypatch.setattr(pyramid._Spare, "take", lambda self, shape: np.full(shape, 54321, np.uint16))
    assert np.array_equal(render.composite(SHAPE, BIG, ENV, FG, **params), clean)
    comp = render.Compositor(SHAPE, BIG, ENV, FG)
    for a, expected in zip((0.7, -0.9, 0.7), warm):  # the second render re-stores as RGBA
        assert np.array_equal(comp.render(**{**params, "a": a}), expected)


@pytest.mark.parametrize("edge", ["reflect", "wrap"])
@pytest.mark.parametrize("sigma", [1.5, 4.0])
def test_one_sigma_over_a_small_image_is_the_exact_gaussian(edge, sigma):
    """One σ everywhere over a small image with reflect or wrap (an environment's gloss)
    is the image blurred exactly, not the pyramid: measured 9.5e-8 .. 1.8e-7 against
    the oracle fed scipy's Gaussian, off the edges too; the caller's image is untouched."""
    blurred = gaussian_filter(BIG.astype(np.float64), sigma=(sigma, sigma, 0), mode=NDIMAGE_MODE[edge])
    before = BIG.copy()
    for at in [(90, 60), (-20, 130), (190, -15)]:
        kw = dict(no_reflection=True, a=0.8, scale=1.0, at=at, edge=edge)
        comp = render.Compositor(SHAPE, BIG, ENV, FG)
        out = comp.render(**kw, translucency=sigma, adaptive_blur=0, gloss=0)
        ref = reference_composite(SHAPE, BIG, ENV, FG, **kw, refraction_image=blurred)
        assert np.abs(out - ref).max() <= 1e-6
        (pyr,) = comp._cache["pyramid-background"].values()
        assert pyr._built is None  # no level was built
    assert np.array_equal(BIG, before)


@pytest.mark.parametrize("at", [(31, 31), (31, 28)], ids=["1x1", "4x1"])
def test_a_box_of_one_or_four_pixels(at):
    """A layer almost off the background leaves a coverage box of 1x1 or 4x1 pixels, which
    OpenCV takes for a scalar beside a number: the per-pixel blur (adaptive, σ ≈ 0.04 here)
    is then about the unblurred lookup (measured 1.7e-4 and 5.3e-4 off), and a warm render
    the cold one (before the fix: 0.1 off, and the blur level 255)."""
    sm = np.zeros((8, 8, 4), np.float32)
    sm[..., 0], sm[..., 2], sm[..., 3] = 0.4, 1, 1
    bg = np.random.default_rng(1).random((32, 32, 3)).astype(np.float32)
    cold = render.composite(sm, bg, at=at, no_reflection=True)
    sharp = render.composite(sm, bg, at=at, no_reflection=True, adaptive_blur=0)
    assert np.abs(cold - sharp).max() <= 2e-3
    comp = render.Compositor(sm, bg)
    comp.render(at=at, no_reflection=True, translucency=2)
    assert np.abs(comp.render(at=at, no_reflection=True) - cold).max() <= 1e-6
    pyr = render.BlurPyramid(bg[:6, :6, :1])  # one channel, one lookup: a float, not stale memory
    got = pyr.sample(np.full((1, 1), 2.3, np.float32), np.full((1, 1), 3.1, np.float32), 2.0)
    ref = gaussian_filter(bg[:6, :6, 0].astype(np.float64), 2.0, mode="nearest")
    assert abs(float(got[0, 0, 0]) - 0.7 * (0.9 * ref[3, 2] + 0.1 * ref[4, 2]) - 0.3 * (0.9 * ref[3, 3] + 0.1 * ref[4, 3])) < 0.02
