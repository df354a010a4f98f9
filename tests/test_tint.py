"""Tinted glass (issue 17): the refracted background times tint^(d·density), Beer–Lambert."""

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

import shapemaps.render as render
from shapemaps.tools.shapecomp import main as shapecomp


def _slab(n=32, d=0.6):
    """A flat disk of constant thickness d: (x, y) = 0, so nothing moves."""
    v, u = (np.mgrid[0:n, 0:n] + 0.5) / n * 2 - 1
    inside = (u * u + v * v < 0.8).astype(np.float32)
    sm = np.zeros((n, n, 4), np.float32)
    sm[..., 2] = d * inside
    sm[..., 3] = inside
    return sm, inside > 0


@pytest.fixture
def background():
    rng = np.random.default_rng(3)
    return rng.uniform(0.2, 1.0, (32, 32, 3)).astype(np.float32)


@pytest.mark.parametrize("optics", ["artistic", "snell"])
def test_a_flat_slab_transmits_tint_to_the_power_of_its_thickness(background, optics):
    sm, inside = _slab(d=0.6)
    tint, density = (0.9, 0.5, 0.2), 2.0
    out = render.composite(sm, background, no_reflection=True, adaptive_blur=0, tint=tint, density=density,
                           optics=optics)
    expected = background * np.power(np.array(tint, np.float32), 0.6 * density)
    # measured max error 1.2e-7 (artistic), 6e-8 (snell: normal incidence goes straight through)
    assert_allclose(out[inside], expected[inside], rtol=0, atol=1e-5)
    assert_array_equal(out[~inside], background[~inside])


def test_white_tint_is_the_untinted_render_bit_for_bit(background):
    sm = render.read_shapemap("samples/sphere/shape.png")
    bg = np.resize(background, (sm.shape[0], sm.shape[1], 3))
    plain = render.composite(sm, bg, gloss=1)
    assert_array_equal(render.composite(sm, bg, gloss=1, tint=(1, 1, 1), density=5), plain)
    assert_array_equal(render.composite(sm, bg, gloss=1, tint=(0.3, 0.2, 0.1), density=0), plain)


def test_thick_parts_take_the_colour_and_the_rim_stays_clear():
    n = 64
    v, u = (np.mgrid[0:n, 0:n] + 0.5) / n * 2 - 1
    r2 = u * u + v * v
    inside = r2 < 1
    sm = np.stack([np.zeros_like(u), np.zeros_like(u), np.sqrt(np.clip(1 - r2, 0, 1)) * inside,
                   inside], -1).astype(np.float32)
    white = np.ones((n, n, 3), np.float32)
    out = render.composite(sm, white, no_reflection=True, adaptive_blur=0, tint=(1.0, 0.25, 0.25), density=1)
    d = sm[..., 2]
    assert_allclose(out[..., 1][inside], 0.25 ** d[inside], atol=1e-5)   # measured 6e-8
    centre, rim = out[n // 2, n // 2], out[n // 2, 1]
    assert_allclose(centre, [1.0, 0.25, 0.25], atol=2e-3)   # d = 0.9998 at the centre: the tint itself
    assert rim[1] > 0.65                                    # d = 0.30 at this rim pixel: 0.25^0.30 = 0.66
    assert_allclose(out[..., 0][inside], 1.0, atol=1e-6)   # red passes everywhere


def test_passes_carry_the_tint_in_the_refraction(background):
    sm, inside = _slab(d=1.0)
    comp = render.Compositor(sm, background)
    passes = comp.render_passes(no_reflection=True, adaptive_blur=0, tint=(0.5, 0.5, 0.5), density=1)
    assert_allclose(passes["refraction"][inside], background[inside] * 0.5, atol=1e-6)


def test_shapecomp_and_scene_take_the_tint(tmp_path, background):
    sm, _ = _slab(d=1.0)
    render.write_shapemap(tmp_path / "slab.png", sm)
    render.write_image(tmp_path / "bg.png", background, bits=16)
    assert shapecomp([str(tmp_path / "slab.png"), "-b", str(tmp_path / "bg.png"), "--no-reflection",
                      "--adaptive-blur", "0", "--tint", "#808080", "--density", "1", "-q",
                      "-o", str(tmp_path / "cli.png")]) == 0
    (tmp_path / "scene.toml").write_text('background = "bg.png"\n[[layers]]\nshape = "slab.png"\n'
                                         'no_reflection = true\nadaptive_blur = 0\n'
                                         'tint = [0.50196078, 0.50196078, 0.50196078]\ndensity = 1\n')
    assert shapecomp(["--scene", str(tmp_path / "scene.toml"), "-q", "-o", str(tmp_path / "scene.png")]) == 0
    cli, scene = render.read_image(tmp_path / "cli.png"), render.read_image(tmp_path / "scene.png")
    assert_allclose(cli, scene, atol=1 / 65535)
    inside = sm[..., 3] > 0
    assert_allclose(cli[inside], background[inside] * (128 / 255), atol=1 / 65535 + 1e-6)


@pytest.mark.parametrize("flags, word", [
    (["--tint", "0,1,1"], "tint"), (["--tint", "nan,1,1"], "tint"), (["--tint", "1,1"], "--tint"),
    (["--tint", "#12345"], "--tint"), (["--density", "-1"], "density"), (["--density", "nan"], "density"),
])
def test_bad_tint_is_one_line_and_nothing_written(tmp_path, capsys, flags, word):
    sm, _ = _slab()
    render.write_shapemap(tmp_path / "slab.png", sm)
    out = tmp_path / "out.png"
    assert shapecomp([str(tmp_path / "slab.png"), *flags, "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and word in err, err
    assert not out.exists()
