"""Painted shading (docs/format.md §8): dark/bright paintings, lights, style, alpha control, specular."""

import numpy as np
import pytest

import shapemaps.render as render
from shapemaps.render import _shading

from reference_shading import shade as oracle_shade


def ball(n=48, *, box=None):
    """The analytic unit sphere filling an n×n layer: (x, y) = (u', v'), d = sqrt(1 − r²)."""
    yy, xx = np.mgrid[0:n, 0:n]
    u = (xx + 0.5) / n * 2 - 1
    v = 1 - (yy + 0.5) / n * 2
    r2 = u * u + v * v
    inside = r2 < 1
    sm = np.zeros((n, n, 4), np.float32)
    sm[..., 0] = np.where(inside, u, 0)
    sm[..., 1] = np.where(inside, v, 0)
    sm[..., 2] = np.sqrt(np.clip(1 - r2, 0, 1))
    sm[..., 3] = inside
    return sm


def plain(n, value, alpha=1.0):
    im = np.empty((n, n, 4), np.float32)
    im[..., :3] = value
    im[..., 3] = alpha
    return im


GREY = np.full((48, 48, 3), 0.5, np.float32)
# composite = FI exactly where α_FI = 1: no refraction (a = 0) and no reflection
FLAT = {"a": 0, "no_reflection": True, "adaptive_blur": 0}


def shaded(sm, lights, dark, bright, **params):
    comp = render.Compositor(sm, np.zeros(sm.shape[:2] + (3,), np.float32), dark=dark, bright=bright)
    return comp.render_passes(lights=lights, **FLAT, **params)


@pytest.mark.parametrize("light, oracle_light", [
    ("dir:0.3,-0.5,0.8", {"kind": "directional", "direction": (0.3, -0.5, 0.8)}),
    ("point:40,10,0.6", {"kind": "point", "at": (40, 10), "height": 0.6}),
])
@pytest.mark.parametrize("w", [0.5, 1.0])
def test_lambert_limit_matches_the_oracle(light, oracle_light, w):
    # D black, B white, one white light, lo = 0, hi = 1: the composite is clamp(n·l, 0, 1).
    sm = ball()
    passes = shaded(sm, [light], plain(48, 0.0), plain(48, 1.0), w=w)
    want = oracle_shade(sm, [oracle_light], w=w)["T"]
    # measured: max |diff| 1.6e-7 (directional), 1.9e-7 (point) in T; 2.5e-7 in the composite
    assert np.abs(passes["bright_weight"] - want).max() <= 2e-6
    assert np.abs(passes["composite"] - np.clip(want, 0, 1)).max() <= 2e-6


def test_general_shading_matches_the_oracle():
    # colours, intensity, decay, style, alpha control and specular together, per pixel
    rng = np.random.default_rng(3)
    sm = ball(40)
    dark = rng.uniform(0, 1, (40, 40, 4)).astype(np.float32)
    bright = rng.uniform(0, 1, (40, 40, 4)).astype(np.float32)
    control = rng.uniform(0, 1, (40, 40, 3)).astype(np.float32)
    lights = [render.Light(at=(30, 5), height=0.4, colour=(1, 0.5, 0.2), intensity=0.7, decay=0.8),
              render.Light(kind="directional", direction=(-1, 0.5, 1), colour=(0.2, 0.4, 1), specular=False)]
    params = dict(w=0.7, style=(0.2, 0.9), alpha_rgb=(0.3, 0.6, 0.9), specular=True, shininess=20)
    comp = render.Compositor(sm, np.zeros((40, 40, 3), np.float32), dark=dark, bright=bright, alpha_control=control)
    passes = comp.render_passes(lights=lights, **params, **FLAT)
    want = oracle_shade(sm, [{**l.to_dict(), "at": l.at, "direction": l.direction} for l in lights],
                        dark=dark, bright=bright, control=control, w=0.7, style=(0.2, 0.9),
                        alpha_rgb=(0.3, 0.6, 0.9), shininess=20)
    # measured: T 2.0e-7, S 1.8e-7, alpha 1.2e-7, specular 2.5e-6
    assert np.abs(passes["bright_weight"] - want["T"]).max() <= 2e-6
    assert np.abs(passes["diffuse"] - want["S"]).max() <= 2e-6
    assert np.abs(passes["alpha"] - want["alpha"]).max() <= 2e-6
    spec = want["spec"] * sm[..., 3:]  # the highlight lives where c > 0
    assert np.abs(passes["specular"] - spec).max() <= 5e-6


def test_paintings_wider_than_the_object_match_the_oracle_also_while_a_light_is_dragged():
    # the highlight is computed over the coverage's box only, T and S over the whole painting
    rng = np.random.default_rng(5)
    sm = np.zeros((40, 44, 4), np.float32)
    sm[9:33, 12:36] = ball(24)  # a ball 24 px across, with a margin of c = 0 round it
    dark = rng.uniform(0, 1, (40, 44, 4)).astype(np.float32)
    bright = rng.uniform(0, 1, (40, 44, 4)).astype(np.float32)
    params = dict(w=0.8, specular=True, shininess=30)
    comp = render.Compositor(sm, np.zeros((40, 44, 3), np.float32), dark=dark, bright=bright)
    for x in (6, 20, 38):  # the first render builds every light, the next ones drag light 0
        lights = [render.Light(at=(x, 8), height=0.5, colour=(1, 0.7, 0.4)), render.Light(at=(30, 35), height=0.3),
                  render.Light(kind="directional", direction=(-0.5, 0.3, 1), intensity=0.5)]
        passes = comp.render_passes(lights=lights, **params, **FLAT)
        want = oracle_shade(sm, [{**l.to_dict(), "at": l.at, "direction": l.direction} for l in lights],
                            dark=dark, bright=bright, w=0.8, shininess=30)
        # measured: T 2.5e-7, S 2.4e-7, alpha 1.8e-7; specular 5.8e-6 (float32's n·l times p: the
        # earlier repeated squaring gave 6.1e-6 here), bounded as in the specular test below
        assert np.abs(passes["bright_weight"] - want["T"]).max() <= 2e-6
        assert np.abs(passes["diffuse"] - want["S"]).max() <= 2e-6
        assert np.abs(passes["alpha"] - want["alpha"]).max() <= 2e-6
        assert np.abs(passes["specular"] - want["spec"] * sm[..., 3:]).max() <= 2e-7 * 30 + 1e-6
    assert "lights-but-one" in comp._cache  # the drag path was taken



def test_point_light_moved_right_brightens_the_right_side():
    sm = ball()
    left = shaded(sm, ["point:8,24,0.3"], plain(48, 0.0), plain(48, 1.0))["composite"][..., 0]
    right = shaded(sm, ["point:40,24,0.3"], plain(48, 0.0), plain(48, 1.0))["composite"][..., 0]
    # measured: right half mean 0.216 -> 0.588, left half 0.588 -> 0.216 as the light moves
    # from column 8 to 40 (w = 0.5 flattens the ball, so the contrast is mild)
    assert right[:, 24:].mean() > left[:, 24:].mean() + 0.3
    assert right[:, :24].mean() < left[:, :24].mean() - 0.3


def test_environment_follows_the_light():
    # a bright vertical stripe in the environment: its reflection moves right with light 0
    n = 48
    env = np.zeros((64, 64, 3), np.float32)
    env[:, 30:34] = 1
    sm = ball(n)
    comp = render.Compositor(sm, np.zeros((n, n, 3), np.float32), env)
    spots = []
    for col in (10, 38):
        out = comp.render(lights=[f"point:{col},24,0.5"], env_follows_light=0.25, mirror=True)
        row = out[24, :, 0] * sm[24, :, 3]
        spots.append(float((row * np.arange(n)).sum() / row.sum()))
    # measured: stripe centre at column 20.0 with the light at column 10, 27.0 at 38
    assert spots[1] > spots[0] + 5
    still = comp.render(lights=["point:10,24,0.5"], env_follows_light=0, mirror=True)
    assert np.array_equal(still, comp.render(lights=["point:38,24,0.5"], env_follows_light=0, mirror=True))


def test_two_half_lights_equal_one_full():
    sm = ball()
    one = shaded(sm, ["point:30,12,0.5:i=1"], plain(48, 0.1), plain(48, 0.9))
    two = shaded(sm, ["point:30,12,0.5:i=0.5", "point:30,12,0.5:i=0.5"], plain(48, 0.1), plain(48, 0.9))
    # measured: max |diff| 0 in T and in the composite
    assert np.abs(one["bright_weight"] - two["bright_weight"]).max() <= 1e-6
    assert np.abs(one["composite"] - two["composite"]).max() <= 1e-6


def test_colour_is_per_channel():
    sm = ball()
    white = shaded(sm, ["dir:0,0,1"], plain(48, 0.0), plain(48, 1.0))["bright_weight"]
    tinted = shaded(sm, ["dir:0,0,1:colour=1,0.5,0.25"], plain(48, 0.0), plain(48, 1.0))["bright_weight"]
    # measured: exactly the channel weights (max |diff| 0)
    np.testing.assert_allclose(tinted, white * np.float32([1, 0.5, 0.25]), rtol=0, atol=1e-7)


def test_decay_halves_the_weight_at_one_over_k():
    # a flat layer, a point light 1/k = 0.5 shorter sides above pixel (row 16, col 15): there
    # P = (15.5/32, 15.5/32, 0) lies straight below it, n·l = 1 and atten = 1/(1 + k·(1/k)) = 1/2
    n = 32
    sm = np.zeros((n, n, 4), np.float32)
    sm[..., 2:] = 1
    T = shaded(sm, ["point:15,16,0.5:decay=2"], plain(n, 0.0), plain(n, 1.0))["bright_weight"]
    ref = shaded(sm, ["point:15,16,0.5"], plain(n, 0.0), plain(n, 1.0))["bright_weight"]
    # measured: T = 0.5000000 (ref 1.0000000)
    assert abs(T[16, 15, 0] - 0.5) <= 1e-6 and abs(ref[16, 15, 0] - 1) <= 1e-6


def test_alpha_control_regions():
    n = 32
    sm = ball(n)
    control = np.zeros((n, n, 3), np.float32)
    control[:, 8:16, 0] = 1
    control[:, 16:24, 1] = 1
    control[:, 24:, 2] = 1
    comp = render.Compositor(sm, np.zeros((n, n, 3), np.float32), dark=plain(n, 0.3), bright=plain(n, 0.8),
                             alpha_control=control)
    alpha = comp.render_passes(lights=["dir:0,0,1"], alpha_rgb=(0.2, 0.5, 0.7), **FLAT)["alpha"]
    # measured: 1, 0.2, 0.5, 0.7 exactly in the four bands
    assert np.allclose(alpha[:, :8], 1)
    assert np.allclose(alpha[:, 8:16], 0.2)
    assert np.allclose(alpha[:, 16:24], 0.5)
    assert np.allclose(alpha[:, 24:], 0.7)


def test_specular_peaks_where_rz_is_one_and_narrows_with_the_exponent():
    # w = 1 (true sphere normals), light straight in front: R_z = 2n_z² − 1, 1 at the ball's centre
    n = 96
    sm = ball(n)
    widths = []
    for p in (20, 200):
        comp = render.Compositor(sm, np.zeros((n, n, 3), np.float32))
        spec = comp.render_passes(lights=["dir:0,0,1"], specular=True, shininess=p, w=1)["specular"][..., 0]
        i, j = np.unravel_index(np.argmax(spec), spec.shape)
        assert (i, j) in {(47, 47), (47, 48), (48, 47), (48, 48)}  # the four pixels round the centre
        widths.append(int((spec[48] > 0.5 * spec.max()).sum()))
        # analytic R_z^p along the middle row
        u = (np.arange(n) + 0.5) / n * 2 - 1
        v = 1 - (48 + 0.5) / n * 2
        nz2 = np.clip(1 - u * u - v * v, 0, 1)
        want = np.where(u * u + v * v < 1, np.maximum(2 * nz2 - 1, 0) ** p, 0)
        # measured: max |diff| 3.2e-6 (p = 20), 2.4e-5 (p = 200: float32's 6e-8 in R_z, times p)
        assert np.abs(spec[48] - want).max() <= 2e-7 * p + 1e-6
    # half-maximum width ∝ 1/sqrt(p): measured 12 px at p = 20, 4 px at p = 200 (√10 ≈ 3.2)
    assert widths[0] > 2 * widths[1]


def test_specular_is_carried_by_fresnel_into_the_reflection():
    sm = ball()
    comp = render.Compositor(sm, np.zeros((48, 48, 3), np.float32), np.zeros((8, 8, 3), np.float32))
    passes = comp.render_passes(lights=["dir:0,0,1"], specular=True, shininess=50)
    # the environment is black, so the reflection pass is the highlight itself
    assert np.array_equal(passes["reflection"], passes["specular"])
    c, f = passes["coverage"][..., None], passes["fresnel"][..., None]
    # measured: 7.5e-9
    assert np.abs(passes["composite"] - np.clip(c * f * passes["specular"], 0, 1)).max() <= 1e-6
    off = comp.render_passes(lights=["dir:0,0,1:specular=off"], specular=True)
    assert not off["specular"].any()


def test_lights_only_view_is_T_times_coverage_over_black():
    sm = ball()
    comp = render.Compositor(sm, np.full((48, 48, 3), 0.7, np.float32))
    out = comp.render(lights=["point:10,10,0.5:colour=1,0.5,0"], lights_only=True)
    T = comp.render_passes(lights=["point:10,10,0.5:colour=1,0.5,0"])["bright_weight"]
    assert np.array_equal(out, np.clip(T * sm[..., 3:], 0, 1))
    assert out[0, 0].tolist() == [0, 0, 0]


def test_no_lights_shows_the_dark_painting():
    sm = ball()
    passes = shaded(sm, [], plain(48, 0.2), plain(48, 0.9))
    assert np.allclose(passes["composite"], 0.2)


def test_a_light_drag_recomputes_only_the_shading(monkeypatch):
    sm = ball()
    comp = render.Compositor(sm, GREY, dark=plain(48, 0.1), bright=plain(48, 0.9))
    calls = {"sample": 0, "shade": 0}
    sample, moved, weight = render.BlurPyramid.sample, render.BlurPyramid.sample_moved, _shading.bright_weight

    inside = []  # a lookup within a counted one (sample_moved without the compiled passes calls sample)

    def count(name, fn):
        def wrapped(*args, **kwargs):
            calls[name] += not inside
            inside.append(1)
            try:
                return fn(*args, **kwargs)
            finally:
                inside.pop()
        return wrapped

    monkeypatch.setattr(render.BlurPyramid, "sample", count("sample", sample))
    monkeypatch.setattr(render.BlurPyramid, "sample_moved", count("sample", moved))  # a refraction's lookup
    monkeypatch.setattr(_shading, "bright_weight", count("shade", weight))
    comp.render(lights=["point:10,10"], specular=True, gloss=2)
    assert calls == {"sample": 2, "shade": 1}  # refraction and reflection, then the shading
    comp.render(lights=["point:30,10"], specular=True, gloss=2)  # a light dragged
    assert calls == {"sample": 2, "shade": 2}
    comp.render(lights=["point:30,10"], specular=True, gloss=2, a=0.3)  # a dragged
    assert calls == {"sample": 3, "shade": 2}
    comp.render(lights=["point:12,10"], specular=True, gloss=2, a=0.3, env_follows_light=0.25)
    assert calls == {"sample": 4, "shade": 3}  # the reflection follows the light: one lookup more


@pytest.mark.parametrize("params, match", [
    ({"style": (0.5, 0.5)}, "style"),
    ({"style": (0.6, 0.2)}, "style"),
    ({"style": (float("nan"), 1)}, "style"),
    ({"lights": ["point:1,1"] * 17}, "at most 16 lights"),
    ({"lights": [{"kind": "point", "at": [1, 1], "colour": [float("nan"), 1, 1]}]}, "colour"),
    ({"lights": ["spot:1,1"]}, "kind"),
    ({"alpha_rgb": (1, 2, 1)}, "alpha_rgb"),
    ({"shininess": 0}, "shininess"),
    ({"env_follows_light": float("inf")}, "env_follows_light"),
    ({"specular": "yes"}, "specular"),
])
def test_bad_shading_parameters(params, match):
    with pytest.raises(render.ShapemapError, match=match):
        render.resolve_params(params)


def test_bad_paintings():
    sm = ball()
    with pytest.raises(render.ShapemapError, match="dark image is 40x48"):
        render.Compositor(sm, GREY, dark=np.zeros((48, 40, 3), np.float32))
    with pytest.raises(render.ShapemapError, match="not both"):
        render.Compositor(sm, GREY, foreground=plain(48, 0.5), bright=plain(48, 1.0))
    with pytest.raises(render.ShapemapError, match="alpha_control image"):
        render.Compositor(sm, GREY, alpha_control=np.zeros((10, 10, 3), np.float32))


def test_dragging_one_of_several_lights_gives_the_fresh_result():
    # the drag path (the other lights' sum from the cache, plus the moved one) against a new Compositor
    sm = ball()
    lights = ["point:10,10,0.5:colour=1,0.5,0.2", "point:30,40,0.3:i=0.6", "dir:1,1,1:colour=0.2,0.4,1"]
    params = dict(specular=True, shininess=30, **FLAT)
    comp = render.Compositor(sm, GREY, dark=plain(48, 0.1), bright=plain(48, 0.9))
    comp.render(lights=lights, **params)
    for x in (12, 20, 28):  # light 1 dragged
        moved = [lights[0], f"point:{x},40,0.3:i=0.6", lights[2]]
        fresh = render.Compositor(sm, GREY, dark=plain(48, 0.1), bright=plain(48, 0.9))
        a, b = comp.render_passes(lights=moved, **params), fresh.render_passes(lights=moved, **params)
        # measured: max |diff| 0 (the drag path is taken: "lights-but-one" is in the cache)
        for name in ("composite", "bright_weight", "specular"):
            assert np.abs(a[name] - b[name]).max() <= 1e-6


def test_a_dragged_light_that_gains_its_highlight_gives_the_fresh_result():
    # the others' sum was cached while no light had a highlight; then the dragged light turns its on
    sm = ball()
    params = dict(specular=True, shininess=30, **FLAT)
    comp = render.Compositor(sm, GREY, dark=plain(48, 0.1), bright=plain(48, 0.9))
    other = "point:30,40,0.3:specular=off"
    for light in ("point:10,10,0.5:specular=off", "point:14,10,0.5:specular=off", "point:18,10,0.5"):
        a = comp.render_passes(lights=[light, other], **params)
    fresh = render.Compositor(sm, GREY, dark=plain(48, 0.1), bright=plain(48, 0.9))
    b = fresh.render_passes(lights=[light, other], **params)
    # measured: max |diff| 0
    for name in ("composite", "bright_weight", "specular"):
        assert np.abs(a[name] - b[name]).max() <= 1e-6
    assert b["specular"].max() > 0.5


def test_recycled_arrays_are_only_those_nothing_holds():
    from shapemaps.render._workers import Recycler

    recycler = Recycler()
    held = recycler.empty((4, 5))
    view = recycler.empty((4, 5))[1:]  # a view holds its base
    first = recycler.empty((4, 5))
    assert first is not held and first is not view.base
    first_id = id(first)
    del first  # now nothing holds it: it is handed out again
    again = recycler.empty((4, 5))
    assert id(again) == first_id and len(recycler._arrays) == 3
    for n in range(20):  # unreferenced arrays of other shapes are let go beyond IDLE of them
        recycler.empty((3, 3 + n))
    assert len(recycler._arrays) <= 3 + recycler.IDLE + 1
    assert any(a is held for a in recycler._arrays) and any(a is again for a in recycler._arrays)
    assert recycler.empty((4, 5), np.uint8).dtype == np.uint8  # a dtype of its own, never a float one
