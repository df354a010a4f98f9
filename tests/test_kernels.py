"""The compiled passes (render/_kernels.c) against numpy, and the renderer with them
against the renderer with its OpenCV passes (render/_compiled.py: AVAILABLE False).

The two methods differ in float32 rounding only: the level blend is (1 − t)·a + t·b
where OpenCV's blendLinear divides by the weights' sum, a position is folded alone
where NumPy folds a whole array, and a refraction's positions are C + k·D in the
kernel where OpenCV's scaleAdd may round differently. That last bit can move a
position onto the neighbouring 1/32-pixel step of remap's grid, so a few pixels may
differ by up to a step's worth of the image's slope (two lookups: twice
reference_composite.remap_error_bound); all others agree within 1e-6. Measured here:
1-2 pixels of 2688 beyond 1e-6, at most 9.1e-6 (the bound is 4.1e-3); at 1080p
(benchmarks/bench_composite.py's inputs) at most 3.6e-5.
"""

import numpy as np
import pytest

import shapemaps.render as render
from reference_composite import remap_error_bound
from test_composite_reference import smooth as smooth_noise
from shapemaps.render import _compiled, _pyramid

pytestmark = pytest.mark.compiled

ALMOST_ALL = 1e-6  # all but a few pixels (at most 0.5 %)


def assert_two_methods_agree(got, other, bg, edge):
    diff = np.abs(got - other).max(axis=2)
    assert (diff > ALMOST_ALL).mean() <= 0.005
    assert diff.max() <= 2 * remap_error_bound(bg[..., :3], edge)


def smooth(rng, shape, lo, hi):
    return smooth_noise(rng, shape, 4, lo, hi)


def inputs(seed=0, h=48, w=56, H=60, W=72, bg_channels=3):
    rng = np.random.default_rng(seed)
    xy = smooth(rng, (h, w, 2), -0.95, 0.95)
    d = smooth(rng, (h, w), 0.0, 1.0)
    c = np.clip(smooth(rng, (h, w), -0.6, 1.6), 0, 1)  # zeros, ones and partial coverage
    shape = np.dstack([xy, d, c]).astype(np.float32)
    bg = smooth(rng, (H, W, bg_channels), 0.05, 0.95)
    env = smooth(rng, (40, 64, 3), 0.05, 0.95)
    fg = np.dstack([smooth(rng, (h, w, 3), 0, 1), smooth(rng, (h, w), -1, 1).clip(0, 1)])
    return shape, bg, env, fg


def both(monkeypatch, *args, **params):
    """The composite with the compiled passes and with the OpenCV ones, cold and warm."""
    got = render.composite(*args, **params)
    comp = render.Compositor(*args)
    comp.render(**params)
    warm = comp.render(**params)
    with monkeypatch.context() as m:
        m.setattr(_compiled, "AVAILABLE", False)
        other = render.composite(*args, **params)
    return got, warm, other


@pytest.mark.parametrize("edge", ["clamp", "reflect", "wrap"])
@pytest.mark.parametrize("at", [(6, 8), (-20, 30)])  # inside; partly off the top-left
def test_the_compiled_passes_give_the_opencv_passes_values(monkeypatch, edge, at):
    shape, bg, env, fg = inputs()
    params = dict(a=0.9, scale=1.0, at=at, edge=edge, adaptive_blur=0.4, translucency=0.5, gloss=2)
    got, warm, other = both(monkeypatch, shape, bg, env, fg, **params)
    assert_two_methods_agree(got, other, bg, edge)
    np.testing.assert_array_equal(got, warm)  # cold and warm: the same passes
    # the lookups really crossed the border and used several levels
    sigma = 0.5 + 0.4 * 0.9 * 1.0 * 48 * shape[..., 2] * np.hypot(shape[..., 0], shape[..., 1])
    assert sigma.max() > 8 and np.abs(got - bg[..., :3]).max() > 0.05


def test_an_rgba_background_and_a_tiled_layer(monkeypatch):
    shape, bg, env, fg = inputs(seed=3, bg_channels=4)  # the RGB of RGBA: pixel stride 4
    params = dict(a=-0.8, tile=True, adaptive_blur=0.3, reflection="plane")
    got, warm, other = both(monkeypatch, shape, bg, env, None, **params)
    assert_two_methods_agree(got, other, bg, "clamp")
    np.testing.assert_array_equal(got, warm)


def test_trilinear_maps_are_the_levels_and_positions_of_numpy():
    rng = np.random.default_rng(1)
    h, w, n_rows, n_cols = 7, 9, 20, 30
    cols = rng.uniform(-40, 70, (h, w)).astype(np.float32)
    rows = rng.uniform(-25, 45, (h, w)).astype(np.float32)
    sigma = rng.uniform(0, 6, (h, w)).astype(np.float32)
    sigma[0, :3] = (0, 1, 2 ** 0.5)  # on levels
    tables = [rng.uniform(0.1, 3, 256).astype(np.float32) for _ in range(3)]
    for mode, fold in enumerate((lambda x, n: np.clip(x, 0, n - 1),
                                 lambda x, n: (lambda t: np.minimum(t, 2 * n - t))(np.mod(x + 0.5, 2 * n)) - 0.5,
                                 lambda x, n: np.mod(x + 0.5, n) - 0.5)):
        ac0, ar0, ac1, ar1, frac = _compiled.trilinear_maps(tables, cols, rows, sigma, s2max=16.0, small=True,
                                                            size=(n_rows, n_cols), mode=mode)
        lam = _pyramid.level_of_sigma(np.minimum(sigma, 4.0))  # variance clamped to 16
        lo = np.rint(lam - frac).astype(int)  # σ = √2 in float32 may be level 1 at weight 1 - 1e-7
        np.testing.assert_allclose(lo + frac, lam, atol=2e-6)
        assert (frac >= 0).all() and (frac < 1).all()
        inside = (cols >= -0.5) & (cols < n_cols - 0.5) if mode else np.ones(cols.shape, bool)
        fc = np.where(inside, cols, fold(cols, n_cols)) if mode else fold(cols, n_cols)
        fr = np.where((rows >= -0.5) & (rows < n_rows - 0.5), rows, fold(rows, n_rows)) if mode else fold(rows, n_rows)
        scale, bx, by = tables
        np.testing.assert_allclose(ac0, bx[lo] + fc * scale[lo], rtol=1e-6, atol=1e-5)
        np.testing.assert_allclose(ar0, by[lo] + fr * scale[lo], rtol=1e-6, atol=1e-5)
        np.testing.assert_allclose(ac1, bx[lo + 1] + fc * scale[lo + 1], rtol=1e-6, atol=1e-5)
        np.testing.assert_allclose(ar1, by[lo + 1] + fr * scale[lo + 1], rtol=1e-6, atol=1e-5)
        assert 0 <= fc.min() + 0.5 and fc.max() < n_cols  # folded into the image


def test_blend_levels_and_mix_layer_are_their_formulas():
    rng = np.random.default_rng(2)
    h, w = 5, 6
    lower, upper = (rng.integers(0, 65536, (h, w, 4)).astype(np.uint16) for _ in range(2))
    frac = rng.random((h, w)).astype(np.float32)
    frame = np.zeros((h + 2, w + 3, 3), np.float32)
    out = _compiled.blend_levels(lower, upper, frac, frame[1:-1, 2:-1])  # a box of a frame
    want = ((1 - frac[..., None]) * lower[..., :3] + frac[..., None] * upper[..., :3]) / 65535
    np.testing.assert_allclose(out, want, rtol=1e-6, atol=1e-7)
    assert not frame[0].any() and not frame[:, :2].any()  # nothing written outside the box

    E, T = rng.random((h, w, 3), np.float32), rng.random((h, w, 3), np.float32)
    B = rng.random((h, w, 4), np.float32)[..., :3]  # a view: pixel stride 4
    f, c = rng.random((h, w), np.float32), rng.random((h, w), np.float32)
    c[0, 0], c[1, 1] = 0, 1
    out = _compiled.mix_layer(E, T, f, c, B, np.empty((h, w, 3), np.float32))
    want = c[..., None] * (f[..., None] * E + (1 - f[..., None]) * T) + (1 - c[..., None]) * B
    np.testing.assert_allclose(out, want, rtol=1e-6, atol=1e-7)
    assert (out[0, 0] == B[0, 0]).all()  # c = 0: exactly the background
    np.testing.assert_allclose(out[1, 1], f[1, 1] * E[1, 1] + (1 - f[1, 1]) * T[1, 1], rtol=1e-7)


def test_mix_layer_reads_two_levels_and_fresnel_tables_as_their_values():
    rng = np.random.default_rng(4)
    h, w = 6, 7
    E, B = rng.random((h, w, 3), np.float32), rng.random((h, w, 3), np.float32)
    c = rng.random((h, w), np.float32)
    lower, upper = (rng.integers(0, 65536, (h, w, 4)).astype(np.uint16) for _ in range(2))
    frac = rng.random((h, w)).astype(np.float32)
    T = _compiled.blend_levels(lower, upper, frac, np.empty((h, w, 3), np.float32))
    t_code = rng.integers(0, 65536, (h, w)).astype(np.uint16)
    lo, hi = rng.random(65536).astype(np.float32), rng.random(65536).astype(np.float32)
    f = (np.float32(0.3) * lo[t_code] + np.float32(0.7) * hi[t_code]).astype(np.float32)
    want = _compiled.mix_layer(E, T, f, c, B, np.empty((h, w, 3), np.float32))
    got = _compiled.mix_layer(E, (lower, upper, frac), (t_code, lo, 0.3, hi, 0.7), c, B,
                              np.empty((h, w, 3), np.float32))
    np.testing.assert_array_equal(got, want)  # the same arithmetic, in the same order
    one = _compiled.mix_layer(E, T, (t_code, lo, 1.0, None, 0.0), c, B, np.empty((h, w, 3), np.float32))
    np.testing.assert_array_equal(one, _compiled.mix_layer(E, T, lo[t_code], c, B, np.empty((h, w, 3), np.float32)))


@pytest.mark.parametrize("small", [True, False])
def test_the_levels_are_those_of_levels_of_variance_to_the_bit(small):
    """The compiled level of σ² (its exponent and mantissa fields, summed once) is
    _levels_of_variance's (the bit pattern·2⁻²³ − 126 in double, rounded once), for
    2·10⁵ σ spread over the pyramid's range, on levels and between them."""
    rng = np.random.default_rng(6)
    sigma = np.concatenate([np.exp(rng.uniform(np.log(1e-3), np.log(128), 200_000)),
                            [_pyramid.sigma_of_level(k) for k in range(16)], [0.0, 1e-20]]).astype(np.float32)
    if not small:
        sigma = np.maximum(sigma, 1)
    sigma = sigma.reshape(1, -1)
    cols = rows = np.zeros_like(sigma)
    tables = [np.arange(256, dtype=np.float32), np.zeros(256, np.float32), np.zeros(256, np.float32)]
    # the weights, then (bx[k] = k, scale 0) the lower level k as ac0
    _, _, _, _, frac = _compiled.trilinear_maps(tables, cols, rows, sigma, s2max=2.0 ** 14, small=small,
                                                size=(1, sigma.size), mode=0)
    lower, _, _, _, _ = _compiled.trilinear_maps([np.zeros(256, np.float32), np.arange(256, dtype=np.float32),
                                                  np.zeros(256, np.float32)], cols, rows, sigma, s2max=2.0 ** 14,
                                                 small=small, size=(1, sigma.size), mode=0)
    lo, weight = _pyramid._levels_of_variance(np.minimum(sigma * sigma, np.float32(2.0 ** 14)), small=small)
    np.testing.assert_array_equal(frac, weight)
    np.testing.assert_array_equal(lower, lo.astype(np.float32))


def test_moved_maps_four_at_a_time_equal_one_at_a_time():
    """moved_maps takes four pixels at a time (SSE2) where the fields are packed and the
    positions need no folding, one at a time elsewhere: the same values either way."""
    rng = np.random.default_rng(7)
    h, w = 9, 23  # rows of 5 fours and a rest of 3
    dcols, drows, field = (rng.uniform(-1, 1, (h, w)).astype(np.float32) for _ in range(3))
    field = np.abs(field) * 3
    tables = [rng.uniform(0.1, 2, 256).astype(np.float32) for _ in range(3)]
    for mode in (0, 1, 2):
        kw = dict(move=(-7.5, 6.25), blur=(0.25, 1.5), s2max=64.0, small=True, size=(15, 30), mode=mode)
        packed, b1 = _compiled.moved_maps(tables, (2, 3), dcols, drows, field, **kw)
        strided = [np.repeat(a, 2, axis=1)[:, ::2] for a in (dcols, drows, field)]  # pixel stride 2: one at a time
        assert strided[0].strides[1] == 8
        single, b2 = _compiled.moved_maps(tables, (2, 3), *strided, **kw)
        for a, b in zip(packed, single):
            np.testing.assert_array_equal(a, b)
        assert b1 == b2


@pytest.mark.parametrize("two_tables", [False, True])
def test_mix_layer_a_pixel_at_a_time_equals_its_vector_row(two_tables):
    """mix_layer takes a pixel's channels as one SSE2 vector for its common inputs (two
    levels stored as RGBA, Fresnel from tables, packed RGB) and a channel at a time
    otherwise (here: a coverage of pixel stride 2): the same values, the foreground's
    box and its last column (blended a channel at a time) and the clip included."""
    rng = np.random.default_rng(8)
    h, w = 7, 13
    E = rng.uniform(-0.5, 1.5, (h, w, 3)).astype(np.float32)  # beyond [0, 1]: the clip counts
    B = rng.random((h, w, 3), np.float32)
    c = rng.random((h, w)).astype(np.float32)
    c[0, :3] = (0, 1, 0.5)
    lower, upper = (rng.integers(0, 65536, (h, w, 4)).astype(np.uint16) for _ in range(2))
    frac = rng.random((h, w)).astype(np.float32)
    t_code = rng.integers(0, 65536, (h, w)).astype(np.uint16)
    lo, hi = rng.random(65536).astype(np.float32), rng.random(65536).astype(np.float32)
    table = (t_code, lo, 0.25, hi, 0.75) if two_tables else (t_code, lo, 1.0, None, 0.0)
    fg = rng.random((4, 6, 3)).astype(np.float32)  # over rows 2:6 and columns 7:13, the last one
    alpha = rng.random((4, 6)).astype(np.float32)
    strided_c = np.repeat(c, 2, axis=1)[:, ::2]
    got = {}
    for clip in (False, True):
        kw = dict(foreground=(fg, alpha, 0.8, (2, 6, 7, 13)), clip=clip)
        frame = np.full((h + 2, w + 2, 3), 7.0, np.float32)
        vector = _compiled.mix_layer(E, (lower, upper, frac), table, c, B, frame[1:-1, 1:-1], **kw)
        one = _compiled.mix_layer(E, (lower, upper, frac), table, strided_c, B, np.empty((h, w, 3), np.float32), **kw)
        np.testing.assert_array_equal(vector, one)
        assert (frame[[0, -1]] == 7).all() and (frame[:, [0, -1]] == 7).all()  # nothing beyond the box
        got[clip] = vector
    assert got[False].min() < 0 and got[False].max() > 1
    np.testing.assert_array_equal(got[True], np.clip(got[False], 0, 1))


@pytest.mark.parametrize("layout", ["planar", "fortran", "reversed"])
def test_backgrounds_whose_channels_are_not_packed(monkeypatch, layout):
    """A float32 background is taken as it is given: one stored as planes, in Fortran
    order or with its channels reversed reaches the mix as a view whose channels are not
    side by side; the compiled passes take a packed copy of it (found by review: they
    read past its end)."""
    shape, bg, env, fg = inputs(seed=9)
    given = {"planar": np.moveaxis(np.ascontiguousarray(np.moveaxis(bg, -1, 0)), 0, -1),
             "fortran": np.asfortranarray(bg), "reversed": np.ascontiguousarray(bg[..., ::-1])[..., ::-1]}[layout]
    assert given.strides[2] != 4 and np.array_equal(given, bg)
    params = dict(a=0.7, at=(4, 6), adaptive_blur=0.3)
    got, _, other = both(monkeypatch, shape, given, env, fg, **params)
    assert_two_methods_agree(got, other, bg, "clamp")
    np.testing.assert_array_equal(got, render.composite(shape, bg, env, fg, **params))


def test_the_kernels_interface_is_the_loaders(monkeypatch, recwarn):
    """The extension's kernels_abi() is the loader's ABI, and an extension older than its
    source (an editable install not rebuilt after a change of _kernels.c) is refused with
    a warning: ctypes would call its kernels with the new arguments (found by review: a bus
    error)."""
    assert _compiled._LIB.kernels_abi() == _compiled.ABI
    import os

    from shapemaps.render import _kernels

    real = os.path.getmtime  # the source a second newer than the extension
    monkeypatch.setattr(os.path, "getmtime", lambda p: real(_kernels.__file__) + 1 if str(p).endswith(".c") else real(p))
    with pytest.warns(RuntimeWarning, match="pip install -e"):
        assert _compiled._load() is None
    monkeypatch.setattr(_compiled, "ABI", _compiled.ABI + 1)
    monkeypatch.setattr(os.path, "getmtime", real)
    with pytest.warns(RuntimeWarning, match="another version"):
        assert _compiled._load() is None


def test_run_returns_after_every_band_even_when_one_raises():
    import threading
    import time

    from shapemaps.render import _workers

    done = threading.Event()

    def work(cut):
        if cut[0] == 0:
            raise KeyboardInterrupt
        time.sleep(0.05)
        done.set()

    with pytest.raises(KeyboardInterrupt):
        _workers.run(work, [(0, 1), (1, 2)])
    assert done.is_set()  # the other band had ended before run gave up
    _workers.run(work, [])  # no bands: nothing to do


def test_levels_stay_in_the_tables_whatever_sigma():
    """σ² below 1 without `small` clamps to level 0 instead of reading before the tables,
    and NaN or infinite σ stay within them (found by review; composite's validation keeps
    such σ out)."""
    tables = [np.full(256, 2, np.float32), np.arange(256, dtype=np.float32), np.zeros(256, np.float32)]
    sigma = np.array([[0.0, 0.3, np.nan, 1e30]], np.float32)
    ac0, _, _, _, frac = _compiled.trilinear_maps(tables, np.zeros_like(sigma), np.zeros_like(sigma), sigma,
                                                  s2max=np.inf, small=False, size=(1, 4), mode=0)
    np.testing.assert_array_equal(ac0[0, :2], 0)  # bx[0]
    assert ((0 <= ac0) & (ac0 <= 254)).all() and (frac >= 0).all() and (frac < 1).all()  # NaN, inf: in range


@pytest.mark.parametrize("channels", [1, 2, 3, 4])
def test_a_pyramid_of_any_channel_count(monkeypatch, channels):
    """render.BlurPyramid with a per-pixel blur, through the compiled passes and through
    OpenCV's, for images of one to four channels (a grey one: the compiled passes once
    refused any but three or four stored channels; found in review)."""
    rng = np.random.default_rng(10)
    img = smooth(rng, (64, 80, channels), 0, 1)
    cols, rows = np.meshgrid(np.linspace(-5, 85, 40, dtype=np.float32), np.linspace(-4, 70, 30, dtype=np.float32))
    sigma = rng.uniform(0, 6, (30, 40)).astype(np.float32)
    got = render.BlurPyramid(img).sample(cols, rows, sigma)
    with monkeypatch.context() as m:
        m.setattr(_compiled, "AVAILABLE", False)
        other = render.BlurPyramid(img).sample(cols, rows, sigma)
    assert got.shape == other.shape == (30, 40, channels)
    diff = np.abs(got - other).max(axis=2)
    assert (diff > ALMOST_ALL).mean() <= 0.005 and diff.max() <= 2 * remap_error_bound(img, "clamp")
