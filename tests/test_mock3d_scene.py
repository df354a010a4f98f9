"""Mock3D scene files through `shapecomp --scene`, --to-native and bad input."""

import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import shapemaps.render as render
from reference_mock3d import mock3d_render as oracle
from shapemaps.tools.shapecomp import main
from test_mock3d import LIGHTS, images

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
UNIFORMS = {"logIOR": -0.3, "BGdis": 0.5, "FGdis": 0.4, "reflMap": 1, "FGshiftX": 0.2, "FGscaleY": 0.3,
            "fresnelIntensity": 0.2, "styleBright": 0.1, "styleDark": 0.9, "alphaR": 0.3, "alphaG": 0.8}


def toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return repr(v)


def write_scene(folder, *, uniforms=UNIFORMS, lights=LIGHTS, shape_alpha=True, extra="", images_extra=None):
    """Six 8-bit PNGs and a mock3d TOML in `folder`; returns the TOML's path."""
    imgs = images(shape=None if shape_alpha else images()["shape"][..., :3])
    names = {"dark": "dark.png", "bright": "bright.png", "shape": "shape.png", "reflection": "refl.png",
             "refraction": "bg.png", "alpha": "alpha.png"}
    for key, file in names.items():
        render.write_image(folder / file, imgs[key], bits=8)
    names.update(images_extra or {})
    lines = ['profile = "mock3d"', extra, "[images]"] + [f'{k} = "{v}"' for k, v in names.items() if v is not None]
    lines += ["[uniforms]"] + [f"{k} = {toml_value(v)}" for k, v in uniforms.items()]
    for light in lights:
        lines += ["[[lights]]"] + [f"{k} = {toml_value(v)}" for k, v in light.items()]
    (folder / "scene.toml").write_text("\n".join(lines) + "\n", encoding="utf-8")
    return folder / "scene.toml"


def read_png(path):
    """8-bit PNG as float in [0, 1], read with Pillow (not the renderer)."""
    return np.asarray(Image.open(path), np.float64) / 255


@pytest.mark.parametrize("shape_alpha", [True, False])
def test_scene_renders_as_the_transcription(tmp_path, shape_alpha):
    toml = write_scene(tmp_path, shape_alpha=shape_alpha)
    assert main(["--scene", str(toml), "-o", str(tmp_path / "out.png"), "-q"]) == 0
    out = read_png(tmp_path / "out.png")
    assert out.shape == (17, 24, 3)  # the shape map's size, not the refraction image's
    files = {k: read_png(tmp_path / f) for k, f in (("dark", "dark.png"), ("bright", "bright.png"),
                                                    ("shape", "shape.png"), ("reflection", "refl.png"),
                                                    ("refraction", "bg.png"), ("alpha", "alpha.png"))}
    u = {**render.MOCK3D_UNIFORMS, **UNIFORMS}
    truth, dz = oracle(files, u, LIGHTS)
    mask = files["shape"][..., 3] if shape_alpha else np.ones(dz.shape)
    err = np.abs(out - np.rint(truth * 255) / 255).max(axis=2)
    good = (dz >= 0.05) | (mask == 0)
    # written 8-bit: measured ≤ 1 code apart (a rounding edge) everywhere, the d_z < 0.05 rim included
    assert err[good].max() <= 1 / 255 + 1e-9
    assert err[~good].max() <= 1 / 255 + 1e-9


def test_scene_16_bit_output_and_render_scene(tmp_path):
    toml = write_scene(tmp_path)
    scene = render.load_scene(toml)
    assert isinstance(scene, render.Mock3DScene) and scene.bits == 8
    image = render.render_scene(toml)
    assert image.shape == (17, 24, 3) and image.dtype == np.float32
    assert main(["--scene", str(toml), "--bits", "16", "-o", str(tmp_path / "out16.png"), "-q"]) == 0
    assert np.abs(render.read_image(tmp_path / "out16.png") - image).max() <= 0.5 / 65535 + 1e-7


def test_omitted_alpha_is_white_and_defaults_fill_in(tmp_path):
    toml = write_scene(tmp_path, uniforms={}, lights=[], images_extra={"alpha": None})
    scene = render.load_scene(toml)
    assert scene.images["alpha"] is None
    assert scene.settings["FGscaleX"] == 0.5 and scene.settings.lights == (render.Mock3DLight(),)
    files = {k: read_png(tmp_path / f) for k, f in (("dark", "dark.png"), ("bright", "bright.png"),
                                                    ("shape", "shape.png"), ("reflection", "refl.png"),
                                                    ("refraction", "bg.png"))}
    truth, dz = oracle(files, dict(render.MOCK3D_UNIFORMS), [render.Mock3DLight().to_dict()])
    assert np.abs(render.render_scene(scene) - truth)[dz >= 0.05].max() <= 1 / 255


BAD = [
    ("extra", 'colour = "red"\n', "unknown key.*colour.*profile, images, uniforms, lights"),
    ("uniform", None, "unknown Mock3D uniform.*gloss.*known: logIOR"),
    ("image-key", None, "unknown image.*normal.*known: dark"),
    ("missing-image", None, "no `bright` image"),
    ("absent-file", None, "the refraction image .*nope.png does not exist"),
    ("logIOR", None, "`logIOR` must be in \\[-1, 1\\]"),
    ("type", None, "`BGdis` must be a number"),
    ("bool", None, "`checkFresnel` must be true or false"),
    ("15-lights", None, "1 to 14 lights; got 15"),
    ("light-key", None, "unknown light key.*position"),
    ("light-type", None, "light `pointLightDis` must be a number"),
    ("unreadable", None, "bright"),
    ("profile", None, "`profile` must be"),
]


@pytest.mark.parametrize("case, extra, match", BAD, ids=[b[0] for b in BAD])
def test_bad_scenes_fail_in_one_line_and_write_nothing(tmp_path, capsys, case, extra, match):
    kw = {}
    if case == "uniform":
        kw["uniforms"] = {**UNIFORMS, "gloss": 1.0}
    elif case == "image-key":
        kw["images_extra"] = {"normal": "shape.png"}
    elif case == "missing-image":
        kw["images_extra"] = {"bright": None}
    elif case == "absent-file":
        kw["images_extra"] = {"refraction": "nope.png"}
    elif case == "logIOR":
        kw["uniforms"] = {**UNIFORMS, "logIOR": 1.5}
    elif case == "type":
        kw["uniforms"] = {**UNIFORMS, "BGdis": "0.5"}
    elif case == "bool":
        kw["uniforms"] = {**UNIFORMS, "checkFresnel": 1}
    elif case == "15-lights":
        kw["lights"] = [LIGHTS[0]] * 15
    elif case == "light-key":
        kw["lights"] = [{**LIGHTS[0], "position": [0, 0]}]
    elif case == "light-type":
        kw["lights"] = [{**LIGHTS[0], "pointLightDis": "far"}]
    toml = write_scene(tmp_path, extra=extra or "", **kw)
    if case == "unreadable":
        (tmp_path / "bright.png").write_bytes(b"not a png at all")
    if case == "profile":
        toml.write_text(toml.read_text().replace('"mock3d"', '"mock4d"'))
    out = tmp_path / "out.png"
    assert main(["--scene", str(toml), "-o", str(out), "-q"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    import re

    assert re.search(match, err), err
    assert not out.exists()
    assert main(["--scene", str(toml), "--to-native", str(tmp_path / "n.toml")]) == 2
    assert not (tmp_path / "n.toml").exists()


def test_to_native_writes_the_nearest_native_scene(tmp_path, capsys):
    toml = write_scene(tmp_path, uniforms={**UNIFORMS, "styleBright": 0.9, "styleDark": 0.1, "reflMap": 2})
    out = tmp_path / "native" / "native.toml"
    out.parent.mkdir()
    assert main(["--scene", str(toml), "--to-native", str(out)]) == 0
    text = out.read_text()
    assert "# What has no native equivalent:" in text and "hemisphere" in text and "swapped" in text
    doc = tomllib.loads(text)
    # the 20x31 refraction image, stretched to the 24x17 canvas as the page does, beside the scene
    assert doc["background"] == "native_background.png" and doc["environment"] == "../refl.png"
    assert render.read_image(out.parent / "native_background.png").shape == (17, 24, 3)
    layer = doc["layers"][0]
    assert layer["shape"] == "../shape.png" and layer["alpha_control"] == "../alpha.png"
    assert layer["dark"] == "../bright.png" and layer["bright"] == "../dark.png"  # styleBright > styleDark
    assert layer["a"] == -0.3 and layer["scale"] == 0.5 and layer["style"] == [0.1, 0.9]
    assert layer["alpha_rgb"] == [0.3, 0.8, 1.0]
    assert layer["env_center"] == [-0.2, -0.0]
    # k = 2(1 − mean FGscale) = 2(1 − 0.4) = 1.2; hemisphere: half the plane's distance
    assert layer["env_distance"] == pytest.approx(1.2 * 0.4 * 0.5)
    assert layer["env_follows_light"] == pytest.approx(0.3)
    lights = [render.Light.from_dict(li) for li in doc["lights"]]  # scene-wide [[lights]]
    assert len(lights) == 3 and lights[0].at == pytest.approx(((2 * 0.34 + 0.5) * 24 - 0.5, (0.5 - 2 * 0.0746) * 17 - 0.5))
    assert lights[0].decay == pytest.approx(4 * 0.3)
    lo, hi = render.parse_curve(layer["fresnel_lo"]), render.parse_curve(layer["fresnel_hi"])
    assert lo[0][0] == 0 and lo[-1][0] == 1 and hi[-1][0] == 1
    if "dark" in render.Layer.__dataclass_fields__:  # native scenes with §8 paintings (issue 11) read it back
        scene = render.load_scene(out)
        assert isinstance(scene, render.Scene) and render.render_scene(scene).shape == (17, 24, 3)


def test_to_native_refuses_a_native_scene_and_an_image_output(tmp_path):
    toml = write_scene(tmp_path)
    assert main(["--scene", str(ROOT / "samples" / "scene.toml"), "--to-native", str(tmp_path / "n.toml")]) == 2
    assert main(["--scene", str(toml), "--to-native", str(tmp_path / "n.toml"), "-o", str(tmp_path / "x.png")]) == 2
    assert not (tmp_path / "n.toml").exists() and not (tmp_path / "x.png").exists()


def test_shipped_sample_renders(tmp_path):
    toml = ROOT / "samples" / "mock3d" / "ball.toml"
    scene = render.load_scene(toml)
    image = render.render_scene(scene)
    assert image.shape == (240, 320, 3)
    assert main(["--scene", str(toml), "--to-native", str(tmp_path / "ball_native.toml")]) == 0


def test_the_studio_opens_the_nearest_native_scene(tmp_path):
    from shapemaps.studio._session import studio_from_files

    toml = write_scene(tmp_path)
    studio = studio_from_files(None, scene=toml)
    native = tmp_path / "n.toml"
    assert main(["--scene", str(toml), "--to-native", str(native), "-q"]) == 0
    scene = render.load_scene(native)
    inputs, _ = studio.inputs()
    assert inputs["background"].size == (24, 17)  # the refraction image stretched to the canvas
    assert set(inputs) >= {"shape", "dark", "bright", "alpha_control", "environment"}
    assert studio.params["a"] == scene.layers[0].params["a"] and len(studio.params["lights"]) == 3
    image, _ = studio.render(studio.params)
    assert image.shape == (17, 24, 3)
