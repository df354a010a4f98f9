"""render.composite against the slow literal oracle of docs/format.md §4 (reference_composite.py).

Tolerance. OpenCV's remap puts every bilinear sample on a 1/32-pixel grid, so a
lookup lands up to 1/64 px (per axis) from the exact position. Inside a bilinear
cell the slope along an axis is a convex mix of neighbouring-pixel differences,
so one lookup is off by at most (max|Δcol| + max|Δrow|)/64 of the image it reads
(``remap_error_bound``). The equation mixes the refracted and the reflected lookup
with convex weights (1 − α)·c·(1 − f) and (1 − α)·c·f, so the composite is off by at
most the larger of the two bounds. The inputs are smooth periodic noise whose
measured bound is below 2e-3 (asserted); 1e-5 more covers float32 arithmetic
(positions of ~100 px carry 1e-5 px of float32 rounding, values ~1e-7 per op). In
linear light the bound is carried through the sRGB encoding by its slope.
"""


import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.ndimage import gaussian_filter

import shapemaps.render as render
from reference_composite import (
    bilinear,
    curve_value,
    linear_to_srgb,
    parse_curve,
    reference_composite,
    remap_error_bound,
    srgb_to_linear,
)

FLOAT_SLACK = 1e-5
H, W = 64, 80  # background
h, w = 40, 56  # shape map / foreground
HE, WE = 64, 96  # environment


def smooth(rng, shape, sigma, lo=0.0, hi=1.0):
    """Periodic smooth noise in [lo, hi] (periodic, so 'wrap' has no seam)."""
    noise = rng.random(shape)
    sig = (sigma, sigma) + (0,) * (len(shape) - 2)
    g = gaussian_filter(noise, sigma=sig, mode="wrap")
    g = (g - g.min()) / (g.max() - g.min())
    return (lo + (hi - lo) * g).astype(np.float32)


def make_inputs(seed=0):
    rng = np.random.default_rng(seed)
    bg = smooth(rng, (H, W, 3), 7, 0.05, 0.95)
    env = smooth(rng, (HE, WE, 3), 8, 0.05, 0.95)
    xy = smooth(rng, (h, w, 2), 5, -0.98, 0.98)
    d = smooth(rng, (h, w), 5, 0.0, 1.0)
    c = np.clip((smooth(rng, (h, w), 4) - 0.25) * 2.5, 0, 1)  # zeros, ones and partial
    shape = np.dstack([xy, d, c]).astype(np.float32)
    fg = np.dstack([smooth(rng, (h, w, 3), 4), smooth(rng, (h, w), 4)]).astype(np.float32)
    return shape, bg, env, fg


SHAPE, BG, ENV, FG = make_inputs()


def tolerance(bg, env, edge, *, linear=False, ref=None):
    """Bound on |composite − oracle| from the inputs' measured gradients.

    A scalar, or in linear light a per-pixel array: the bound found in linear
    space times the steepest slope of the sRGB encoding over
    [CI_lin − bound, CI_lin + bound] at that pixel.
    """
    if linear:
        to_lin = np.vectorize(srgb_to_linear)
        bg, env = to_lin(bg), to_lin(env)
    bound = max(remap_error_bound(bg, edge), remap_error_bound(env, "wrap"))
    if linear:
        low = np.maximum(np.vectorize(srgb_to_linear)(ref) - bound, 0)
        slope = np.where(low <= 0.0031308, 12.92, 1.055 / 2.4 * np.maximum(low, 1e-12) ** (1 / 2.4 - 1))
        bound = np.minimum(slope, 12.92) * bound
    return bound + FLOAT_SLACK


def compare(shape=SHAPE, bg=BG, env=ENV, fg=None, **params):
    out = render.composite(shape, bg, env, fg, **params)
    assert out.dtype == np.float32 and out.shape == (bg.shape[0], bg.shape[1], 3)
    params.pop("gloss", None)
    params.pop("translucency", None)
    params.pop("adaptive_blur", None)
    ref = reference_composite(shape, bg, env, fg, **params)
    env_used = bg if env is None else env
    bg3 = np.asarray(bg)[:, :, :3] if np.ndim(bg) == 3 else np.asarray(bg)
    env3 = np.asarray(env_used)[:, :, :3] if np.ndim(env_used) == 3 else np.asarray(env_used)
    tol = tolerance(bg3, env3, params.get("edge", "clamp"), linear=params.get("linear", False), ref=ref)
    err = np.abs(out - ref)
    excess = err - tol
    worst = np.unravel_index(excess.argmax(), err.shape)
    assert excess.max() <= 0, (f"error {err[worst]:.3g} > tol {np.broadcast_to(tol, err.shape)[worst]:.3g} "
                               f"at (row, col, ch) {worst}")
    return out, ref, err, tol


NO_BLUR = dict(gloss=0, translucency=0, adaptive_blur=0)


# -- the oracle itself, against hand-computed values -------------------------

def test_oracle_bilinear_and_edge_modes_by_hand():
    img = [[[0.0], [1.0]], [[2.0], [3.0]]]
    assert bilinear(img, 0.5, 0.5, "clamp") == [1.5]
    assert bilinear(img, 0.25, 1.0, "clamp") == [2.25]
    assert bilinear(img, -1.0, 0.0, "clamp") == [0.0]
    assert bilinear(img, 3.0, 0.5, "clamp") == [2.0]  # replicated right column (1, 3)
    # reflect is half-sample symmetric: ... 1 0 | 0 1 | 1 0 ...
    assert bilinear(img, -1.0, 0.0, "reflect") == [0.0]
    assert bilinear(img, -1.5, 0.0, "reflect") == [0.5]
    assert bilinear(img, 2.0, 0.0, "reflect") == [1.0]
    assert bilinear(img, 0.0, -2.0, "reflect") == [2.0]
    # wrap: ... 0 1 | 0 1 | 0 1 ...
    assert bilinear(img, -0.5, 0.0, "wrap") == [0.5]
    assert bilinear(img, 1.25, 0.0, "wrap") == [0.75]
    assert bilinear(img, 0.0, 3.0, "wrap") == [2.0]


def test_oracle_curve_and_srgb_by_hand():
    pts = parse_curve("0:0.111,0.5:0.111,0.7:0.113,0.8:0.120,0.9:0.162,0.95:0.248,0.98:0.404,1:1")
    assert curve_value(pts, 0.85) == pytest.approx(0.141)  # halfway 0.120 .. 0.162
    assert curve_value(pts, 0.99) == pytest.approx(0.702)
    assert curve_value(pts, -1) == 0.111 and curve_value(pts, 2) == 1.0
    ts = np.linspace(-0.1, 1.1, 97)
    tk, fk = np.array(pts).T
    assert_allclose([curve_value(pts, t) for t in ts], np.interp(ts, tk, fk), atol=1e-15)
    assert srgb_to_linear(0.5) == pytest.approx(0.214041, abs=1e-6)
    assert srgb_to_linear(0.04) == pytest.approx(0.04 / 12.92)
    assert linear_to_srgb(0.214041) == pytest.approx(0.5, abs=1e-6)


def hand_case():
    """2x2 layer on a 2x2 grey background, 2x2 grey environment."""
    bg = np.array([[0.2, 0.4], [0.6, 0.8]])
    env = np.array([[0.1, 0.3], [0.5, 0.7]])
    sm = np.zeros((2, 2, 4))
    sm[0, 0] = [0.4, 0.8, 1.0, 1.0]
    sm[1, 1] = [0.3, -0.2, 0.5, 0.0]  # c = 0: background shows unchanged
    return sm, bg, env


def test_oracle_2x2_by_hand():
    sm, bg, env = hand_case()
    # Pixel (0, 0): m = 2, a·d·s·m = 0.5·1·0.25·2 = 0.25, so it samples the
    # background at (col, row) = (0 − 0.25·0.4, 0 + 0.25·0.8) = (−0.1, 0.2):
    # clamped column 0, rows 0/1 mixed 0.8/0.2 → 0.8·0.2 + 0.2·0.6 = 0.28.
    # Sphere R = (0.7, 0.9) → env (col, row) = (0.7·2 − 0.5, 0.1·2 − 0.5) = (0.9, −0.3),
    # wrapped: 0.7·(0.1·0.1 + 0.9·0.3) + 0.3·(0.1·0.5 + 0.9·0.7) = 0.4.
    # t = sqrt(0.8) = 0.894427; with f_lo = t, f_hi = t/2, a = 0.5:
    # f = 0.25·t + 0.75·t/2 = 0.559017; CI = 0.559017·0.4 + 0.440983·0.28 = 0.347082.
    out = reference_composite(sm, bg, env, fresnel_lo="0:0,1:1", fresnel_hi="0:0,1:0.5")
    assert_allclose(out[..., 0], [[0.347082, 0.4], [0.6, 0.8]], atol=1e-6)
    assert_allclose(out[..., 1], out[..., 0])
    assert_allclose(out[..., 2], out[..., 0])
    # Default curves: f_lo(t ≥ 0.5) = 1, f_hi(0.894427) = 0.120 + 0.94427·0.042 = 0.159659,
    # f = 0.25 + 0.75·0.159659 = 0.369744; CI = 0.369744·0.4 + 0.630256·0.28 = 0.324369.
    out = reference_composite(sm, bg, env)
    assert out[0, 0, 0] == pytest.approx(0.324369, abs=1e-6)
    # Plane mirror at (0, 0): u, v = (0.25, 0.75), n = (0.2, 0.4, 0.894427) (unit already),
    # r = (0.357771, 0.715542, 0.6); hit (0.25 + 0.596285, 0.75 + 1.192570) →
    # env (col, row) = (1.192570, −2.385141) wrapped → cols 1/0 weights 0.80743/0.19257,
    # rows 1/0 weights 0.385141/0.614859 → 0.385141·0.661486 + 0.614859·0.261486 = 0.415542.
    out = reference_composite(sm, bg, env, reflection="plane", mirror=True)
    assert out[0, 0, 0] == pytest.approx(0.415542, abs=2e-6)
    # Foreground (0.9, RGBA alpha 0.5) with alpha_g 0.8: α = 0.4 at pixel (1, 1) (c = 0):
    # CI = 0.4·0.9 + 0.6·0.8 = 0.84; pixel (0, 1) (c = 0): 0.4·0.9 + 0.6·0.4 = 0.6.
    fg = np.zeros((2, 2, 4))
    fg[..., :3], fg[..., 3] = 0.9, 0.5
    out = reference_composite(sm, bg, env, fg, alpha_g=0.8)
    assert_allclose(out[[1, 0], [1, 1], 0], [0.84, 0.6], atol=1e-12)
    # Placement at (1, 0) puts layer pixel (0, 0) on bg (0, 1): the sample there is
    # (1 − 0.1, 0.2) → 0.8·(0.9·0.4 + 0.1·0.2) + 0.2·(0.9·0.8 + 0.1·0.6) = 0.46;
    # bg column 0 is not under the layer and stays as it is.
    out = reference_composite(sm, bg, env, no_reflection=True, at=(1, 0))
    assert_allclose(out[..., 0], [[0.2, 0.46], [0.6, 0.8]], atol=1e-12)


def test_oracle_2x2_render_agrees():
    """The hand case through render.composite (exact to float32, on the 1/32 grid or nearly)."""
    sm, bg, env = hand_case()
    sm, bg, env = (np.asarray(v, np.float32) for v in (sm, np.dstack([bg] * 3), np.dstack([env] * 3)))
    out = render.composite(sm, bg, env, fresnel_lo="0:0,1:1", fresnel_hi="0:0,1:0.5", **NO_BLUR)
    ref = reference_composite(sm, bg, env, fresnel_lo="0:0,1:1", fresnel_hi="0:0,1:0.5")
    assert_allclose(out, ref, atol=tolerance(bg, env, "clamp"))


# -- random smooth inputs ----------------------------------------------------

def test_inputs_are_smooth_enough():
    for edge in ("clamp", "reflect", "wrap"):
        assert tolerance(BG, ENV, edge) <= 2e-3


REFLECTIONS = [
    dict(reflection="sphere", fresnel_t="euclid"),
    dict(reflection="sphere", fresnel_t="linf"),
    dict(reflection="sphere", fresnel_t="nz"),
    dict(reflection="plane", fresnel_t="euclid"),
    dict(reflection="plane", fresnel_t="linf"),
    dict(reflection="plane", fresnel_t="nz"),
    dict(reflection="sphere", mirror=True),
    dict(reflection="plane", mirror=True),
    dict(no_reflection=True),
]


@pytest.mark.parametrize("with_fg", [False, True], ids=["no-fg", "rgba-fg"])
@pytest.mark.parametrize("mode", REFLECTIONS, ids=lambda p: "-".join(str(v) for v in p.values()))
def test_reflection_modes_and_fresnel(mode, with_fg):
    compare(fg=FG if with_fg else None, a=0.6, at=(10, 12), **mode, **NO_BLUR)


@pytest.mark.parametrize("edge", ["clamp", "reflect", "wrap"])
@pytest.mark.parametrize("at", [(12, 10), (-15, 30), (50, -20)], ids=["inside", "left-bottom-out", "right-top-out"])
def test_placement_and_edges(edge, at):
    # scale 1: displacements up to 0.8·40 = 32 px, so many samples leave the background
    _, _, err, _ = compare(fg=FG, a=0.8, scale=1.0, at=at, edge=edge, **NO_BLUR)


@pytest.mark.parametrize(
    "params",
    [
        dict(tile=True, at=(7, -3)),
        dict(tile=True, at=(-20, 5), reflection="plane", edge="wrap"),
        dict(tile=True, reflection="plane", fresnel_t="nz", w=0.8, env_distance=2.5),
    ],
    ids=["sphere", "plane-wrap", "plane-nz"],
)
def test_tiling(params):
    compare(fg=FG, a=0.5, **params, **NO_BLUR)


@pytest.mark.parametrize(
    "params",
    [
        dict(ior=1.5),
        dict(ior=0.8, reflection="plane"),
        dict(a=-0.4, fresnel_lo="0:0,0.6:0,0.62:1,1:1", fresnel_hi="0:0.2,1:0.9"),
        dict(a=0.3, fresnel_lo="0:0.5,1:0.5", fresnel_hi="0:0,0.5:1,1:0", fresnel_t="linf"),
        dict(env_center=(0.3, -0.2)),
        dict(reflection="plane", env_distance=2.5, w=0.8, fresnel_t="nz"),
        dict(reflection="plane", env_distance=0.3, w=1.0),  # grazing: r_z clamped at 0.1
        dict(alpha_g=0.6),
        dict(a=-0.9, scale=0.6, edge="reflect"),
    ],
    ids=["ior1.5", "ior0.8-plane", "hard-rim", "hat-curve", "env-center", "plane-D2.5-w0.8",
         "plane-grazing", "alpha-g", "negative-a"],
)
def test_parameters(params):
    compare(fg=FG, at=(10, 12), **params, **NO_BLUR)


@pytest.mark.parametrize("with_fg", [False, True], ids=["no-fg", "rgba-fg"])
@pytest.mark.parametrize("reflection", ["sphere", "plane"])
def test_linear_light(reflection, with_fg):
    compare(fg=FG if with_fg else None, a=0.6, at=(10, 12), reflection=reflection, linear=True, **NO_BLUR)


def test_input_forms():
    """RGB foreground (alpha 1) with alpha_g, RGBA background, grey environment, ShapeMap input."""
    bg4 = np.dstack([BG, np.full((H, W), 0.3, np.float32)])
    grey_env = ENV[:, :, 1].copy()
    sm = render.ShapeMap(SHAPE)
    compare(sm, bg4, grey_env, FG[:, :, :3].copy(), alpha_g=0.7, at=(10, 12), **NO_BLUR)


@pytest.mark.parametrize("reflection", ["sphere", "plane"])
def test_environment_defaults_to_background(reflection):
    compare(env=None, fg=FG, at=(10, 12), reflection=reflection, **NO_BLUR)


# -- blur ----------------------------------------------------------------------

def test_zero_blur_leaves_the_other_lookup_unblurred():
    """translucency only blurs BI(T); gloss only blurs EI(R); 0 means no blur at all."""
    kw = dict(a=0.6, at=(10, 12), adaptive_blur=0)
    # mirror: f = 1, the refracted lookup has weight 0, so translucency changes nothing
    sharp = render.composite(SHAPE, BG, ENV, mirror=True, gloss=0, translucency=0, **kw)
    assert_allclose(render.composite(SHAPE, BG, ENV, mirror=True, gloss=0, translucency=6, **kw),
                    sharp, rtol=0, atol=1e-6)  # float32 rounding of the blend only
    # no reflection: f = 0, so gloss changes nothing
    sharp = render.composite(SHAPE, BG, ENV, no_reflection=True, gloss=0, translucency=0, **kw)
    assert_allclose(render.composite(SHAPE, BG, ENV, no_reflection=True, gloss=5, translucency=0, **kw),
                    sharp, rtol=0, atol=1e-6)
    # and gloss = translucency = 0 is the unblurred oracle
    compare(a=0.6, at=(10, 12), fg=FG, gloss=0, translucency=0, adaptive_blur=0)


# The blur is a mip pyramid with a per-pixel level (docs/format.md §4), an approximation of
# the Gaussian. Max |render − exact Gaussian| measured on these inputs (14 Dec 2026):
# translucency T=3: 7.0e-4, T=6: 3.9e-3 (3.7e-3 after 5915090). Each bound is ~1.5x the
# measured value. One σ over a small image with wrap or reflect (an environment's gloss) is
# the exact Gaussian instead (render/_pyramid.py, _blurred_lookup): G=3 1.8e-7, G=5 1.7e-7
# (the pyramid's 3.7e-4 and 2.3e-3 before 15 Dec 2026); bound 1e-6.
TRANSLUCENCY_BOUND = {3: 1.1e-3, 6: 6e-3}
GLOSS_BOUND = {3: 1e-6, 5: 1e-6}


@pytest.mark.parametrize("sigma", [3, 6])
def test_constant_translucency_is_a_gaussian_blur(sigma):
    blurred = gaussian_filter(BG.astype(np.float64), sigma=(sigma, sigma, 0), mode="nearest")
    out = render.composite(SHAPE, BG, ENV, no_reflection=True, a=0.6, at=(10, 12),
                           translucency=sigma, adaptive_blur=0, gloss=0)
    ref = reference_composite(SHAPE, BG, ENV, no_reflection=True, a=0.6, at=(10, 12),
                              refraction_image=blurred)
    assert np.abs(out - ref).max() <= TRANSLUCENCY_BOUND[sigma]


@pytest.mark.parametrize("sigma", [3, 5])
def test_gloss_is_a_gaussian_blur_of_the_environment(sigma):
    blurred = gaussian_filter(ENV.astype(np.float64), sigma=(sigma, sigma, 0), mode="wrap")
    out = render.composite(SHAPE, BG, ENV, mirror=True, a=0.6, at=(10, 12),
                           gloss=sigma, translucency=0, adaptive_blur=0)
    ref = reference_composite(SHAPE, BG, ENV, mirror=True, a=0.6, at=(10, 12),
                              environment_image=blurred)
    assert np.abs(out - ref).max() <= GLOSS_BOUND[sigma]


# A layer covering the whole background pushes samples across every border, so
# the blur's edge handling counts: a Gaussian of the background extended by the
# edge mode. Measured (clamp / reflect / wrap): T=3 9.0e-4 / 1.3e-3 / 8.4e-4,
# T=6 4.0e-3 / 4.1e-3 / 4.2e-3; the bounds are ~1.5x the largest. Since 15 Dec 2026 one σ
# over this small a background with reflect or wrap is the exact Gaussian: 2.4e-7 / 2.2e-7
# at T=3, 2.6e-7 / 2.5e-7 at T=6 (clamp still goes through the pyramid). (Before 5915090
# clamp's border was 0.018 / 0.045 off: the levels were not built from the clamped image.)
BORDER_BOUND = {3: 2e-3, 6: 6.5e-3}
NDIMAGE_MODE = {"clamp": "nearest", "reflect": "reflect", "wrap": "wrap"}


@pytest.mark.parametrize("edge", ["clamp", "reflect", "wrap"])
@pytest.mark.parametrize("sigma", [3, 6])
def test_translucency_border_follows_the_edge_mode(sigma, edge):
    rng = np.random.default_rng(5)
    full = np.dstack([smooth(rng, (H, W, 2), 6, -0.9, 0.9), smooth(rng, (H, W), 6, 0.3, 1),
                      np.ones((H, W), np.float32)]).astype(np.float32)
    blurred = gaussian_filter(BG.astype(np.float64), sigma=(sigma, sigma, 0), mode=NDIMAGE_MODE[edge])
    out = render.composite(full, BG, ENV, no_reflection=True, a=0.6, edge=edge,
                           translucency=sigma, adaptive_blur=0, gloss=0)
    ref = reference_composite(full, BG, ENV, no_reflection=True, a=0.6, edge=edge, refraction_image=blurred)
    err = np.abs(out - ref)
    worst = np.unravel_index(err.argmax(), err.shape)
    assert err.max() <= BORDER_BOUND[sigma], f"error {err.max():.3g} at (row, col, ch) {worst}"


@pytest.mark.parametrize("translucency, adaptive_blur", [(0, 0.375), (1, 0.25), (2, 0.125)])
def test_adaptive_blur_adds_sigma_per_pixel_moved(translucency, adaptive_blur):
    """docs/format.md §4: σ = T + K·|displacement|. A constant field moves every sample 8 px
    (a·d·s·m = 0.5·1·0.25·64 = 8, |(−x, y)| = |(0.6, 0.8)| = 1), so all three cases are σ = 3.
    Measured 1.7e-3 (all three; adding variances instead, σ = 2.24, is off by 0.031); bound 2.5e-3."""
    n = 64
    bg = BG[:n, :n].copy()
    field = np.zeros((n, n, 4), np.float32)
    field[...] = (-0.6, 0.8, 1.0, 1.0)
    sigma = translucency + 8 * adaptive_blur
    blurred = gaussian_filter(bg.astype(np.float64), sigma=(sigma, sigma, 0), mode="wrap")
    out = render.composite(field, bg, ENV, no_reflection=True, a=0.5, edge="wrap",
                           translucency=translucency, adaptive_blur=adaptive_blur, gloss=0)
    ref = reference_composite(field, bg, ENV, no_reflection=True, a=0.5, edge="wrap", refraction_image=blurred)
    assert np.abs(out - ref).max() <= 2.5e-3
