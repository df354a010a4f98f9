"""Blend modes (render/_blend.py, issue 19) against the W3C text (reference_blend.py).

Every mode is checked against reference_blend.py, written from the W3C
Compositing and Blending Level 1 recommendation with plain ``math``, and the
whole render against reference_composite.py's literal per-pixel loop with its
``blend`` / ``reflection_blend`` keys, on smooth random images with partial
coverage and partial foreground α, in sRGB and in linear light.

Tolerance. The oracle comparison of test_composite_reference.py bounds one
lookup's error by the inputs' gradients (OpenCV's remap works on a 1/32-px
grid). A blend mode multiplies that error by its Lipschitz constants: in the
source ≤ 2 (overlay: ∂B/∂Cs = 2·Cb; soft light ≤ ½; the rest ≤ 1), in the
backdrop ≤ 4 (soft light's D'(0) = 4; overlay 2; the rest ≤ 1). The layer's
backdrop BI is read without a lookup (no error); inside the object the
reflection blend's backdrop BI(T) and source EI(R) both carry one, so
L is off by (Lb + Ls)·ε at most. The division M·Cs / M that recovers the
layer's colour costs nothing: M·B(Cb, (M·Cs + δ)/M) moves by Ls·δ.
"""

import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

import shapemaps.render as render
from reference_blend import MODES, over
from reference_composite import reference_composite, remap_error_bound, srgb_to_linear
from test_composite_reference import BG, ENV, FG, FLOAT_SLACK, NO_BLUR, SHAPE, compare

from shapemaps.render._blend import BLEND_MODES, blend, blend_function
from shapemaps.tools.shapecomp import main as shapecomp

ROOT = Path(__file__).resolve().parents[1]
LIP_SOURCE = {"overlay": 2.0, "soft-light": 0.5}
LIP_BACKDROP = {"overlay": 2.0, "soft-light": 4.0}


def test_the_modes_are_the_w3c_list():
    assert BLEND_MODES == tuple(MODES)


@pytest.mark.parametrize("mode", BLEND_MODES)
def test_each_mode_against_the_w3c_formula(mode):
    rng = np.random.default_rng(1)
    cb, cs = rng.random((2, 64, 48, 3), dtype=np.float32)
    cb[0, :4] = np.array([0, 0.25, 0.5, 1])[:, None]  # the branch points of overlay and soft light
    cs[0, :4] = np.array([0.5, 0.5, 0.25, 1])[:, None]
    want = np.vectorize(MODES[mode])(cb.astype(np.float64), cs.astype(np.float64))
    assert_allclose(blend_function(cb, cs, mode=mode), want, rtol=0, atol=2e-7)  # float32 arithmetic
    mask = rng.random((64, 48), dtype=np.float32)
    want = np.vectorize(lambda b, s, m: over(mode, b, s, m))(cb, cs, mask[:, :, None])
    assert_allclose(blend(cb, cs, mask, mode=mode), want, rtol=0, atol=3e-7)


def _tolerance(bound, ref, linear):
    """`bound` (working space) carried through the sRGB encoding at `ref`, plus float slack."""
    if linear:
        low = np.maximum(np.vectorize(srgb_to_linear)(ref) - bound, 0)
        slope = np.where(low <= 0.0031308, 12.92, 1.055 / 2.4 * np.maximum(low, 1e-12) ** (1 / 2.4 - 1))
        bound = np.minimum(slope, 12.92) * bound
    return bound + 4 * FLOAT_SLACK


def compare_blend(*, fg=FG, linear=False, blend="normal", reflection_blend="normal", **params):
    params = dict(at=(10, 12), a=0.6, **params)
    out = render.composite(SHAPE, BG, ENV, fg, blend=blend, reflection_blend=reflection_blend, linear=linear,
                           **params, **NO_BLUR)
    ref = reference_composite(SHAPE, BG, ENV, fg, blend=blend, reflection_blend=reflection_blend, linear=linear,
                              **params)
    to = np.vectorize(srgb_to_linear) if linear else (lambda v: v)
    eps = max(remap_error_bound(to(BG.astype(np.float64)), "clamp"), remap_error_bound(to(ENV.astype(np.float64)), "wrap"))
    inside = 1.0 if reflection_blend == "normal" else LIP_BACKDROP.get(reflection_blend, 1) + LIP_SOURCE.get(
        reflection_blend, 1)
    tol = _tolerance(eps * inside * LIP_SOURCE.get(blend, 1), ref, linear)
    err = np.abs(out - ref)
    worst = np.unravel_index((err - tol).argmax(), err.shape)
    assert (err <= tol).all(), f"{blend}/{reflection_blend}: error {err[worst]:.3g} at {worst}"
    return out, ref


# measured 15 Dec 2026: largest |render − oracle| 5.6e-5 (difference, linear; reflection blends ≤ 4.4e-5),
# against bounds of 2e-3 and more
@pytest.mark.parametrize("linear", [False, True], ids=["srgb", "linear"])
@pytest.mark.parametrize("mode", BLEND_MODES)
def test_layer_blend_against_the_oracle(mode, linear):
    out, _ = compare_blend(blend=mode, linear=linear, alpha_g=0.8)
    if mode != "normal":  # the mode changes the picture where the layer is
        assert np.abs(out - render.composite(SHAPE, BG, ENV, FG, at=(10, 12), a=0.6, alpha_g=0.8, linear=linear,
                                             **NO_BLUR)).max() > 0.02


@pytest.mark.parametrize("linear", [False, True], ids=["srgb", "linear"])
@pytest.mark.parametrize("mode", BLEND_MODES)
def test_reflection_blend_against_the_oracle(mode, linear):
    compare_blend(reflection_blend=mode, linear=linear, fg=None, fresnel_lo="0:0.2,1:0.9")


@pytest.mark.parametrize("params", [dict(mirror=True), dict(reflection="plane", w=0.8), dict(no_reflection=True)],
                         ids=["mirror", "plane", "no-reflection"])
def test_both_blends_together(params):
    compare_blend(blend="soft-light", reflection_blend="multiply", alpha_g=0.7, **params)
    compare_blend(blend="difference", reflection_blend="screen", linear=True, **params)


def test_normal_is_the_oracle():
    compare(fg=FG, a=0.6, at=(10, 12), blend="normal", reflection_blend="normal", **NO_BLUR)
    compare(fg=FG, a=0.6, at=(10, 12), blend="normal", reflection_blend="normal", linear=True, **NO_BLUR)


BOTTLE = "samples/bottle/"


@pytest.mark.parametrize("params", [
    dict(),
    dict(linear=True, gloss=3, translucency=2),
    dict(foreground=True, alpha_g=0.6, at=(-40, 30)),
    dict(tile=True, at=(7, -3), reflection="plane"),
    dict(paintings=True, lights=["point:200,110,0.4"], specular=True, env_follows_light=0.25, w=1.0),
    dict(paintings=True, lights=["point:200,110,0.4"], shadows=True, bg_shadow=0.5, linear=True),
    dict(optics="snell", ior=1.5, w=1.0),
    dict(mirror=True, tint=(0.5, 0.2, 0.1)),
], ids=["defaults", "linear-blur", "foreground", "tile-plane", "shading-specular", "shadows-linear", "snell",
        "mirror-tint"])
def test_normal_is_todays_output_bit_for_bit(params):
    """blend = reflection_blend = "normal" takes today's path: the very same bits as no key at all."""
    params = dict(params)
    inputs = {}
    if params.pop("foreground", False):
        inputs["foreground"] = ROOT / BOTTLE / "foreground.png"
    if params.pop("paintings", False):
        inputs.update(dark=ROOT / BOTTLE / "dark.png", bright=ROOT / BOTTLE / "bright.png")
    comp = render.Compositor(ROOT / BOTTLE / "shape.png", render.default_background(), **inputs)
    plain = comp.render(**params)
    assert_array_equal(comp.render(blend="normal", reflection_blend="normal", **params), plain)
    fresh = render.Compositor(ROOT / BOTTLE / "shape.png", render.default_background(), **inputs)
    assert_array_equal(fresh.render(blend="normal", **params), plain)


def _w3c(mode):
    return np.vectorize(lambda cb, cs, m: over(mode, cb, cs, m), otypes=[np.float64])


@pytest.mark.parametrize("modes", [("multiply", "screen"), ("overlay", "multiply"), ("add", "add"),
                                   ("darken", "lighten")])
def test_blends_compose_with_the_painted_shading(modes):
    """With dark/bright paintings, lights and a specular highlight (docs/format.md §8), the composite is
    the passes recombined by the W3C formulas: the highlight is part of EI(R) and blends with it."""
    blend_mode, reflection_mode = modes
    comp = render.Compositor(ROOT / BOTTLE / "shape.png", render.default_background(),
                             dark=ROOT / BOTTLE / "dark.png", bright=ROOT / BOTTLE / "bright.png")
    params = dict(lights=["point:200,110,0.4"], specular=True, shininess=40, w=1.0, at=(0, 0), alpha_g=0.4, fresnel_lo="0:0.5,1:1", fresnel_hi="0:0.5,1:1",
                  blend=blend_mode, reflection_blend=reflection_mode)
    passes = comp.render_passes(**params)
    assert passes["specular"].max() > 0.5  # there is a highlight to blend
    box = (slice(60, 380), slice(230, 420))  # the bottle
    P = {k: np.asarray(v[box], np.float64) for k, v in passes.items()}
    c, alpha, f = P["coverage"][..., None], P["alpha"][..., None], P["fresnel"][..., None]
    inside = _w3c(reflection_mode)(P["refraction"], P["reflection"], f)
    mask = alpha + (1 - alpha) * c
    cs = np.divide(alpha * P["foreground"] + (1 - alpha) * c * inside, mask, out=np.zeros_like(inside),
                   where=mask > 0)
    want = np.clip(_w3c(blend_mode)(P["background"], cs, mask), 0, 1)
    assert_allclose(P["composite"], want, rtol=0, atol=2e-6)  # float32 rounding
    # and the highlight changes the result: without it the composite differs
    assert np.abs(comp.render(**{**params, "specular": False})[box] - P["composite"]).max() > 0.02  # measured 0.034–0.2


def test_scene_keys(tmp_path):
    (tmp_path / "scene.toml").write_text(f"""
background = "{ROOT / 'samples/backgrounds/astronaut.png'}"
[params]
reflection_blend = "screen"
[[layers]]
shape = "{ROOT / 'samples/sphere/shape.png'}"
at = [100, 100]
blend = "multiply"
[[layers]]
shape = "{ROOT / 'samples/sphere/shape.png'}"
at = [10, 200]
""")
    scene = render.load_scene(tmp_path / "scene.toml")
    assert scene.layers[0].params == {"reflection_blend": "screen", "blend": "multiply", "at": (100, 100)}
    out = render.render_scene(scene)
    env = render.default_environment()
    bg = render.read_image(ROOT / "samples/backgrounds/astronaut.png")
    sphere = render.read_shapemap(ROOT / "samples/sphere/shape.png")
    first = render.composite(sphere, bg, env, at=(100, 100), blend="multiply", reflection_blend="screen")
    assert_array_equal(out, render.composite(sphere, first, env, at=(10, 200), reflection_blend="screen"))
    (tmp_path / "bad.toml").write_text(f'[[layers]]\nshape = "{ROOT / "samples/sphere/shape.png"}"\n'
                                       'blend = "burn"\n')
    with pytest.raises(render.ShapemapError, match=r"layer 1: `blend` must be one of normal, multiply, .*; got 'burn'"):
        render.load_scene(tmp_path / "bad.toml")


@pytest.mark.parametrize("flag", ["--blend", "--reflection-blend"])
def test_unknown_mode_is_one_line_and_exit_2(flag, tmp_path, capsys):
    out = tmp_path / "out.png"
    assert shapecomp([str(ROOT / "samples/sphere/shape.png"), flag, "hard-mix", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "hard-mix" in err
    assert all(mode in err for mode in BLEND_MODES)
    assert not out.exists()
    with pytest.raises(render.ShapemapError, match="`reflection_blend` must be one of normal, multiply"):
        render.composite(np.zeros((4, 4, 4), np.float32), np.zeros((4, 4, 3), np.float32), reflection_blend="over")


def test_cli_flag_is_the_keyword(tmp_path):
    out = tmp_path / "out.png"
    bg = ROOT / "samples/backgrounds/astronaut.png"
    assert shapecomp([str(ROOT / "samples/sphere/shape.png"), "-b", str(bg), "--at", "100,100", "--blend",
                      "screen", "--reflection-blend", "multiply", "--bits", "16", "-q", "-o", str(out)]) == 0
    want = render.composite(ROOT / "samples/sphere/shape.png", bg, render.default_environment(), at=(100, 100),
                            blend="screen", reflection_blend="multiply")
    assert_allclose(render.read_image(out)[..., :3], want, rtol=0, atol=0.51 / 65535)  # 16-bit quantisation


# -- paint-program files: OpenRaster composite-op, Photoshop blend keys ---------------------------

from shapemaps.tools import paintfiles  # noqa: E402
from shapemaps.tools.paintfiles import BlendModeWarning, Layer, read_ora, read_psd, write_ora, write_psd  # noqa: E402

SMALL = 96


def _painting_layers(shape_blend="normal", fg_blend="normal"):
    """A glass ball with a half-transparent label over a photograph crop, as role layers (top first)."""
    sphere = render.read_shapemap(ROOT / "samples/sphere/shape.png")
    import cv2

    data = np.zeros((SMALL, SMALL, 4), np.float32)  # canvas-sized, as a painting's role layers are read
    data[30:78, 20:68] = cv2.resize(sphere.data, (48, 48), interpolation=cv2.INTER_AREA)
    bg = render.read_image(ROOT / "samples/backgrounds/astronaut.png")[100:100 + SMALL, 200:200 + SMALL, :3]
    rng = np.random.default_rng(3)
    fg = np.zeros((SMALL, SMALL, 4), np.float32)
    fg[30:78, 20:68] = np.dstack([rng.random((48, 48, 3)), np.clip(rng.random((48, 48)) * 1.4 - 0.2, 0, 1)])
    return [Layer("foreground", fg, blend=fg_blend),
            Layer("shape", render.encode_shapemap(render.ShapeMap(data), bits=16), blend=shape_blend),
            Layer("background", bg)], data, fg, bg


def _flags(tmp_path, data, fg, bg):
    render.write_shapemap(tmp_path / "s.png", render.ShapeMap(data))
    render.write_image(tmp_path / "fg.png", fg, bits=16)
    render.write_image(tmp_path / "bg.png", bg, bits=16)
    return [str(tmp_path / "s.png"), "-f", str(tmp_path / "fg.png"), "-b", str(tmp_path / "bg.png"),
            "-e", str(tmp_path / "bg.png"), "--bits", "16"]


@pytest.mark.parametrize("suffix", [".ora", ".psd"])
@pytest.mark.parametrize("where", ["shape", "foreground"])
def test_a_multiply_painting_composites_as_blend_multiply(where, suffix, tmp_path):
    layers, data, fg, bg = _painting_layers(**{f"{'shape' if where == 'shape' else 'fg'}_blend": "multiply"})
    painting = tmp_path / f"painting{suffix}"
    (write_ora if suffix == ".ora" else write_psd)(painting, layers, size=(SMALL, SMALL), bits=16)
    if suffix == ".ora":  # the file says svg:multiply, as Krita and GIMP write it
        with zipfile.ZipFile(painting) as zf:
            ops = [node.get("composite-op") for node in ET.fromstring(zf.read("stack.xml")).iter("layer")]
        assert ops.count("svg:multiply") == 1 and ops.count("svg:src-over") == 2
    else:
        assert [layer.blend for layer in read_psd(painting).layers].count("multiply") == 1
    assert shapecomp([str(painting), "-q", "-o", str(tmp_path / "from_file.png")]) == 0
    assert shapecomp([*_flags(tmp_path, data, fg, bg), "--blend", "multiply", "-q", "-o", str(tmp_path / "flags.png")]) == 0
    got, want = render.read_image(tmp_path / "from_file.png"), render.read_image(tmp_path / "flags.png")
    assert_array_equal(got, want)
    normal = tmp_path / "normal.png"
    assert shapecomp([*_flags(tmp_path, data, fg, bg), "-q", "-o", str(normal)]) == 0
    assert np.abs(render.read_image(normal) - want).max() > 0.05  # multiply shows


@pytest.mark.parametrize("suffix", [".ora", ".psd"])
def test_the_blend_mode_is_written_back(suffix, tmp_path):
    layers, data, fg, bg = _painting_layers(shape_blend="screen")
    painting = tmp_path / "painting.ora"
    write_ora(painting, layers, size=(SMALL, SMALL), bits=16)
    result = tmp_path / f"result{suffix}"
    assert shapecomp([str(painting), "-q", "-o", str(result)]) == 0
    read = (read_ora if suffix == ".ora" else read_psd)(result)
    shape = [layer for layer in read.layers if layer.name == "shape"][0]
    assert shape.blend == "screen" and [layer.blend for layer in read.layers].count("screen") == 1
    again, once = tmp_path / "again.png", tmp_path / "once.png"
    assert shapecomp([str(result), "-q", "--bits", "16", "-o", str(again)]) == 0
    assert shapecomp([str(painting), "-q", "--bits", "16", "-o", str(once)]) == 0
    assert_array_equal(render.read_image(again), render.read_image(once))


def test_an_unknown_mode_warns_in_one_line_and_is_normal(tmp_path, capsys):
    layers, data, fg, bg = _painting_layers()
    painting = tmp_path / "painting.ora"
    write_ora(painting, layers, size=(SMALL, SMALL), bits=16)
    dodged = tmp_path / "dodged.ora"
    with zipfile.ZipFile(painting) as src, zipfile.ZipFile(dodged, "w") as dst:
        for item in src.infolist():
            data_ = src.read(item)
            if item.filename == "stack.xml":  # the shape layer as Krita writes a Color Dodge layer
                root = ET.fromstring(data_)
                next(node for node in root.iter("layer") if node.get("name") == "shape").set(
                    "composite-op", "svg:color-dodge")
                data_ = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
            dst.writestr(item, data_)
    assert [layer.blend for layer in read_ora(dodged).layers if layer.name == "shape"] == ["svg:color-dodge"]
    with pytest.warns(BlendModeWarning, match="layer 'shape': blend mode 'svg:color-dodge' has no equivalent"):
        assert paintfiles.painting_inputs(read_ora(dodged))["params"] == {"at": (0, 0)}
    capsys.readouterr()
    assert shapecomp([str(dodged), "-q", "-o", str(tmp_path / "dodged.png")]) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("shapecomp: warning: layer 'shape': blend mode 'svg:color-dodge'")
    assert shapecomp([str(painting), "-q", "-o", str(tmp_path / "plain.png")]) == 0
    assert_array_equal(render.read_image(tmp_path / "dodged.png"), render.read_image(tmp_path / "plain.png"))


def modes_painting(path):
    """An 8-bit .ora: a backdrop under one band per blend mode (written with its composite-op), each band's
    source half opaque and half at α = ½. Returns the band height; tests/test_krita.py has Krita flatten it."""
    band, width = 8, 64
    u = (np.arange(width) + 0.5) / width
    rows = band * len(BLEND_MODES)
    backdrop = np.dstack([np.tile(u, (rows, 1)), np.tile(u[::-1], (rows, 1)), np.full((rows, width), 0.3)])
    source = np.zeros((band, width, 4), np.float32)
    source[..., 0] = u[None, :] ** 0.7
    source[..., 1] = 0.25
    source[..., 2] = np.linspace(1, 0, band)[:, None]
    source[..., 3] = np.where(np.arange(band) < band // 2, 1.0, 0.5)[:, None]
    layers = [Layer(mode, source, 0, i * band, blend=mode) for i, mode in enumerate(BLEND_MODES)]
    write_ora(path, layers[::-1] + [Layer("backdrop", backdrop.astype(np.float32))], size=(width, rows), bits=8)
    return band


def modes_expected(path, band):
    """What each band of :func:`modes_painting` is by render.blend, from the file's own 8-bit codes."""
    painting = read_ora(path)
    backdrop = render.as_float32(painting.role("backdrop").image)[..., :3]
    out = backdrop.copy()
    for layer in painting.layers:
        if layer.name in BLEND_MODES:
            src = render.as_float32(layer.image)
            rows = slice(layer.y, layer.y + band)
            out[rows] = blend(backdrop[rows], src[..., :3], src[..., 3], mode=layer.blend)
    return out


def test_modes_painting_reads_back(tmp_path):
    band = modes_painting(tmp_path / "modes.ora")
    painting = read_ora(tmp_path / "modes.ora")
    assert [layer.blend for layer in painting.layers] == list(BLEND_MODES[::-1]) + ["normal"]
    out = modes_expected(tmp_path / "modes.ora", band)
    assert out.shape == (band * len(BLEND_MODES), 64, 3) and 0 <= out.min() and out.max() <= 1


def test_a_sidecar_sets_the_blend_and_the_mock3d_profile_refuses_one(tmp_path):
    layers, data, fg, bg = _painting_layers()
    write_ora(tmp_path / "painting.ora", layers, size=(SMALL, SMALL), bits=16)
    (tmp_path / "painting.toml").write_text('blend = "screen"\nreflection-blend = "multiply"\n')
    assert shapecomp([str(tmp_path / "painting.ora"), "-q", "-o", str(tmp_path / "side.png")]) == 0
    flags = _flags(tmp_path, data, fg, bg)
    assert shapecomp([*flags, "--blend", "screen", "--reflection-blend", "multiply", "-q",
                      "-o", str(tmp_path / "flags.png")]) == 0
    assert_array_equal(render.read_image(tmp_path / "side.png"), render.read_image(tmp_path / "flags.png"))
    for key in ("blend", "reflection_blend"):
        with pytest.raises(render.ShapemapError, match=f"`{key}` multiply needs the native profile"):
            render.resolve_params({"profile": "mock3d", key: "multiply"})
