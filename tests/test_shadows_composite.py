"""Shadows in the renderer (issue 13): the hook shadowᵢ of docs/format.md §8, caches, passes, the background shadow."""

import numpy as np

import shapemaps.render as render
from shapemaps.render import Compositor, Light
from shapemaps.render import _shading, _shadows

N, R = 96, 24


def scene():
    """A hemisphere on a covered plane (d = 0 around it), grey background, black/white paintings."""
    yy, xx = np.mgrid[0:N, 0:N].astype(np.float32)
    u, v = (xx + 0.5 - N / 2) / R, (N / 2 - yy - 0.5) / R
    r2 = u * u + v * v
    inside = r2 < 1
    sm = np.zeros((N, N, 4), np.float32)
    sm[..., 3] = 1
    sm[inside, 0], sm[inside, 1] = u[inside], v[inside]
    sm[..., 2] = np.sqrt(np.maximum(0, 1 - r2))
    dark = np.zeros((N, N, 4), np.float32)
    dark[..., 3] = 1
    bright = np.ones((N, N, 4), np.float32)
    bg = np.full((140, 160, 3), 0.5, np.float32)
    params = dict(at=(20, 10), no_reflection=True, a=0.0, object_depth=2 * R / N)  # d = 1 is R px: a hemisphere
    return Compositor(sm, bg, dark=dark, bright=bright), params


def test_shadowed_plane_shows_the_dark_painting():
    comp, params = scene()
    light = Light(kind="directional", direction=(1, 0, 1))  # from the right, 45°: shadow R px beyond the rim
    lit = comp.render(lights=[light], **params)
    shaded = comp.render(lights=[light], shadows=True, **params)
    row = 10 + N // 2
    left_rim = 20 + N // 2 - R
    # the plane just left of the hemisphere: lit by Lambert (n·l = 0.707) without shadows, dark with them
    assert abs(lit[row, left_rim - 5, 0] - 0.7071) < 0.01
    assert shaded[row, left_rim - 5, 0] < 0.01
    assert abs(shaded[row, 25, 0] - lit[row, 25, 0]) < 1e-6  # far from it: unchanged
    passes = comp.render_passes(lights=[light], shadows=True, **params)
    assert passes["shadow"][row, left_rim - 5] == 0 and passes["shadow"][row, 25] == 1


def test_moving_a_reuses_shadows_and_ao(monkeypatch):
    comp, params = scene()
    calls = {"vis": 0, "ao": 0}
    vis, ao = _shadows.light_visibility, _shadows.ambient_occlusion

    def count(name, fn):
        def wrapped(*a, **k):
            calls[name] += 1
            return fn(*a, **k)
        return wrapped

    monkeypatch.setattr(_shadows, "light_visibility", count("vis", vis))
    monkeypatch.setattr(_shadows, "ambient_occlusion", count("ao", ao))
    lights = [Light(kind="directional", direction=(1, 0, 1)), Light(at=(150, 20), height=1.0)]
    extra = dict(lights=lights, shadows=True, ao=0.5, light_radius=0.05)
    for a in (0.0, 0.3, 0.6, -0.2):
        comp.render(**{**params, "a": a}, **extra)
    assert calls == {"vis": 2, "ao": 1}
    comp.render(**{**params, "at": (22, 10)}, **extra)  # the point light moves relative to the layer
    assert calls == {"vis": 3, "ao": 1}


def test_moving_one_of_three_lights_recomputes_that_lights_shadow_alone(monkeypatch):
    comp, params = scene()
    vis_calls, shaded = [], []
    vis, band = _shadows.light_visibility, _shading._light_band

    def count_vis(height, light, **k):
        vis_calls.append(light)
        return vis(height, light, **k)

    def count_band(inp, rs, light, *a):
        shaded.append(light)  # once per band of rows: the lights whose terms are computed
        return band(inp, rs, light, *a)

    monkeypatch.setattr(_shadows, "light_visibility", count_vis)
    monkeypatch.setattr(_shading, "_light_band", count_band)
    lights = [Light(kind="directional", direction=(1, 0, 1)), Light(at=(150, 20), height=1.0),
              Light(at=(30, 120), height=0.6, colour=(1, 0.5, 0.2))]
    extra = dict(shadows=True, ao=0.5, light_radius=0.05, specular=True)
    comp.render(lights=lights, **params, **extra)
    assert len(vis_calls) == 3 and set(shaded) == set(lights)
    for x in (140, 130, 120):  # light 1 dragged
        vis_calls.clear()
        shaded.clear()
        moved = [lights[0], Light(at=(x, 20), height=1.0), lights[2]]
        out = comp.render(lights=moved, **params, **extra)
        assert [light.at for light in vis_calls] == [(x, 20)] and set(shaded) == {moved[1]}
    fresh, _ = scene()
    # measured: max |diff| 0
    assert np.abs(out - fresh.render(lights=moved, **params, **extra)).max() <= 1e-6


def test_ao_is_one_on_a_flat_map_and_shadows_off_is_the_old_render():
    comp, params = scene()
    light = Light(kind="directional", direction=(0.3, 0.2, 1))
    flat = np.zeros((N, N, 4), np.float32)
    flat[..., 3] = 1
    dark = np.dstack([np.zeros((N, N, 3), np.float32), np.ones((N, N), np.float32)])
    c2 = Compositor(flat, comp.background, dark=dark, bright=np.ones((N, N, 4), np.float32))
    np.testing.assert_array_equal(c2.render(lights=[light], ao=1.0, **params), c2.render(lights=[light], **params))
    np.testing.assert_array_equal(comp.render(lights=[light], **params),
                                  comp.render(lights=[light], shadows=False, ao=0, bg_shadow=0, **params))


def test_background_shadow_darkens_the_background_not_the_object():
    comp, params = scene()
    sm = np.zeros((N, N, 4), np.float32)
    sm[30:66, 30:66, 3] = 1  # a covered square, flat
    fg = np.dstack([np.full((N, N, 3), 0.9, np.float32), sm[..., 3]])
    c = Compositor(sm, np.full((140, 160, 3), 0.5, np.float32), foreground=fg)
    light = Light(kind="directional", direction=(1, 0, 1))
    q = dict(at=(20, 10), no_reflection=True, a=0.0, lights=[light], bg_distance=0.25)
    plain = c.render(**q)
    dark = c.render(**q, bg_shadow=0.6)
    # the square (background cols 50..85) casts onto the plane 0.25·96 = 24 px to the left
    assert abs(dark[10 + 48, 20 + 30 - 20, 0] - 0.5 * (1 - 0.6)) < 0.01  # in the shadow: darkened by 0.6
    assert dark[10 + 48, 20 + 48, 0] == plain[10 + 48, 20 + 48, 0] == np.float32(0.9)  # the object is not
    assert dark[10 + 48, 150, 0] == plain[10 + 48, 150, 0] == np.float32(0.5)  # nor the lit background


def test_shadow_height_from_the_field_for_a_flat_thickness():
    comp, params = scene()
    sm = comp.shape.data.copy()
    sm[..., 2] = np.where(sm[..., 2] > 0, 0.3, 0)  # a painted constant blue: no relief to speak of
    dark = np.dstack([np.zeros((N, N, 3), np.float32), np.ones((N, N), np.float32)])
    c = Compositor(sm, comp.background, dark=dark, bright=np.ones((N, N, 4), np.float32))
    light = Light(kind="directional", direction=(1, 0, 0.5))
    p = {**params, "w": 1.0}
    by_field = c.render_passes(lights=[light], shadows=True, shadow_height="field", **p)["shadow"]
    by_d = c.render_passes(lights=[light], shadows=True, **p)["shadow"]
    height, _ = render.height_from_field(sm, w=1.0)
    assert height.max() > 15  # the field's dome (measured 17 px, clipped slopes at the rim)
    assert (by_field < 0.5).sum() > 2 * (by_d < 0.5).sum()  # the dome casts a longer shadow than the plateau


def test_background_shadow_inside_the_coverage_box():
    # two squares: the coverage box spans the gap between them, where c = 0
    sm = np.zeros((N, N, 4), np.float32)
    sm[10:30, 10:30, 3] = 1
    sm[60:80, 60:80, 3] = 1
    c = Compositor(sm, np.full((140, 160, 3), 0.5, np.float32))
    light = Light(kind="directional", direction=(1, 0, 1))  # the shadow falls 24 px to the left
    q = dict(at=(20, 10), no_reflection=True, a=0.0, lights=[light], bg_distance=0.25, bg_shadow=0.6)
    out = c.render(**q)
    # background (row 70, col 20 + 60 - 24 + 10) lies in the box of the two squares, uncovered, shadowed
    assert abs(out[10 + 70, 20 + 46, 0] - 0.5 * 0.4) < 0.01
    # in linear light the shadow darkens the same inside the box and outside it (no seam)
    lin = c.render(**q, linear=True)
    assert abs(lin[10 + 70, 20 + 46, 0] - lin[10 + 20, 16, 0]) < 1e-6
    assert abs(lin[10 + 20, 16, 0] - 0.5) > 0.1  # darkened (measured 0.324)
