"""Painted shading through shapecomp, scenes and passes (issue 11)."""

import numpy as np
import pytest

import shapemaps.render as render
from shapemaps.tools import shapecomp
from shapemaps.tools.paintfiles import PASS_ORDER, SHADING_PASSES
from shapemaps.tools.sequence import parse_sweep, swept_lights

from test_shading import ball, plain

N = 48


@pytest.fixture
def files(tmp_path):
    sm = ball(N)
    render.write_shapemap(tmp_path / "shape.png", sm)
    render.write_image(tmp_path / "bg.png", np.full((64, 64, 3), 0.5, np.float32), bits=16)
    render.write_image(tmp_path / "env.png", np.full((16, 16, 3), 0.2, np.float32), bits=16)
    render.write_image(tmp_path / "dark.png", plain(N, 0.1), bits=16)
    render.write_image(tmp_path / "bright.png", plain(N, 0.9), bits=16)
    control = np.zeros((N, N, 3), np.float32)
    control[:, : N // 2, 0] = 1
    render.write_image(tmp_path / "regions.png", control, bits=16)
    render.write_image(tmp_path / "small.png", plain(N - 8, 0.5), bits=16)
    return tmp_path


def run(files, *argv):
    base = [str(files / "shape.png"), "-b", str(files / "bg.png"), "-e", str(files / "env.png")]
    return shapecomp.main(base + [str(a) for a in argv])


def painted(files):
    return ["--dark", files / "dark.png", "--bright", files / "bright.png"]


def test_flags_reach_the_renderer(files):
    out = files / "out.png"
    args = [*painted(files), "--light", "point:40,10,0.4:colour=#ffcc99", "--light", "dir:-1,0,1:i=0.3",
            "--style", "0.1,0.9", "--alpha-control", files / "regions.png", "--alpha-rgb", "0.5,1,1",
            "--specular", "--shininess", "40", "--env-follows-light", "--at", "8,8", "--w", "0.8"]
    assert run(files, *args, "-o", out) == 0
    comp = render.Compositor(render.read_shapemap(files / "shape.png"), render.read_image(files / "bg.png"),
                             render.read_image(files / "env.png"), dark=render.read_image(files / "dark.png"),
                             bright=render.read_image(files / "bright.png"),
                             alpha_control=render.read_image(files / "regions.png"))
    want = comp.render(lights=["point:40,10,0.4:colour=#ffcc99", "dir:-1,0,1:i=0.3"], style=(0.1, 0.9),
                       alpha_rgb=(0.5, 1, 1), specular=True, shininess=40, env_follows_light=0.25, at=(8, 8), w=0.8)
    got = render.read_image(out)
    # measured: 7.6e-6 (half a 16-bit code)
    assert np.abs(got - want).max() <= 1 / 65535 / 2 + 1e-6


def test_lights_only(files):
    out = files / "lights.png"
    assert run(files, "--light", "point:10,10,0.5", "--lights-only", "-o", out) == 0
    got = render.read_image(out)
    assert got[60, 60].tolist() == [0, 0, 0]  # black outside the layer
    assert got[:N, :N].max() > 0.9


def test_light_sweep_makes_a_circling_gif(files):
    out = files / "circle.gif"
    assert run(files, *painted(files), "--light", "point:44,24,0.3", "--sweep", "light_angle=0:270:4", "-q",
               "-o", out) == 0
    import imageio.v2 as imageio

    frames = imageio.mimread(out)
    assert len(frames) == 4
    # the light goes right, top, left, bottom: the lit side follows it
    right, top, left = (f[:N, :N, 0].astype(float) for f in frames[:3])
    assert right[:, 30:].mean() > right[:, :18].mean() + 20  # measured: 158 vs 55 (8-bit), each turn
    assert top[:18].mean() > top[30:].mean() + 20
    assert left[:, :18].mean() > left[:, 30:].mean() + 20


def test_swept_lights():
    comp = render.Compositor(np.zeros((10, 20, 4), np.float32), np.zeros((30, 30, 3), np.float32))
    assert parse_sweep("light_x=0:10:3")[0] == "light_x"
    # centre of a 20x10 layer at (5, 5): pixel (14.5, 9.5); a quarter turn from the right goes up
    moved = swept_lights(["point:19.5,9.5,0.7"], "light_angle", 90, comp, at=(5, 5))[0]
    assert moved.at == pytest.approx((14.5, 4.5)) and moved.height == 0.7
    assert swept_lights(["point:1,2"], "light_height", 0.9, comp)[0].height == 0.9
    assert swept_lights(["dir:1,0,1"], "light_angle", 90, comp)[0].direction == pytest.approx((0, 1, 1))
    with pytest.raises(render.ShapemapError, match="needs a --light"):
        swept_lights([], "light_x", 3, comp)


def test_passes_recombine(files):
    folder = files / "passes"
    args = [*painted(files), "--light", "point:30,5,0.5", "--specular", "--shininess", "30",
            "--alpha-control", files / "regions.png", "--alpha-rgb", "0.3,1,1", "--bits", "16"]
    assert run(files, *args, "--passes", folder, "-o", files / "out.png") == 0
    names = sorted(p.stem for p in folder.iterdir())
    assert names == sorted(PASS_ORDER + ("diffuse", "bright_weight", "specular"))  # no shadows asked for
    assert set(names) <= set(PASS_ORDER + SHADING_PASSES)
    p = {n: render.read_image(folder / f"{n}.png") for n in names}
    grey = lambda k: p[k] if p[k].ndim == 2 else p[k][..., 0]  # noqa: E731
    c, f, a = (grey(k)[..., None] for k in ("coverage", "fresnel", "alpha"))
    inner = c * (f * p["reflection"] + (1 - f) * p["refraction"]) + (1 - c) * p["background"]
    rebuilt = a * p["foreground"] + (1 - a) * inner
    # measured: 1.3e-5 (16-bit passes)
    assert np.abs(rebuilt - p["composite"]).max() <= 1e-4
    # §8: S = D(1 − T) + B·T with D = 0.1, B = 0.9, where the paintings are
    T = p["bright_weight"][:N, :N]
    assert np.abs(p["diffuse"][:N, :N] - np.clip(0.1 * (1 - T) + 0.9 * T, 0, 1)).max() <= 1e-4  # measured: 2.0e-5
    assert np.array_equal(p["diffuse"], p["foreground"])
    assert p["specular"].max() > 0.5


SCENE = """
background = "bg.png"
environment = "env.png"
bits = 16

[params]
specular = true
shininess = 40

[[layers]]
shape = "shape.png"
dark = "dark.png"
bright = "bright.png"
style = [0.0, 1.0]
alpha_control = "regions.png"
alpha_rgb = [0.2, 1.0, 1.0]
env_follows_light = 0.25
at = [4, 6]

[[lights]]
kind = "point"
at = [40, 12]
height = 0.5
colour = [1.0, 0.9, 0.8]
intensity = 1.0
decay = 0.5

[[lights]]
kind = "directional"
direction = [1.0, 1.0, 1.0]
intensity = 0.25
"""


def test_scene_keys(files):
    (files / "scene.toml").write_text(SCENE)
    out = files / "scene.png"
    assert shapecomp.main(["--scene", str(files / "scene.toml"), "-o", str(out)]) == 0
    scene = render.load_scene(files / "scene.toml")
    assert len(scene.lights) == 2 and scene.layers[0].dark == files / "dark.png"
    comp = render.Compositor(files / "shape.png", files / "bg.png", files / "env.png", dark=files / "dark.png",
                             bright=files / "bright.png", alpha_control=files / "regions.png")
    want = comp.render(lights=[render.Light(at=(40, 12), height=0.5, colour=(1, 0.9, 0.8), decay=0.5),
                               render.Light(kind="directional", direction=(1, 1, 1), intensity=0.25)],
                       specular=True, shininess=40, alpha_rgb=(0.2, 1, 1), env_follows_light=0.25, at=(4, 6))
    # measured: 7.6e-6 (the 16-bit output)
    assert np.abs(render.read_image(out) - want).max() <= 1e-5


@pytest.mark.parametrize("argv, match", [
    (["--dark", "small.png"], "dark image is 40x40"),
    (["--light", "point:1"], "COL,ROW"),
    (["--light", "spot:1,1"], "kind"),
    (["--light", "point:1,1"] * 17, "at most 16 lights"),
    (["--light", "point:1,1:colour=nan,1,1"], "colour"),
    (["--style", "0.5,0.5"], "LO < HI"),
    (["--style", "0.5"], "style"),
    (["--alpha-rgb", "1,2,1"], "alpha-rgb"),
    (["--dark", "dark.png", "-f", "bright.png"], "exclude each other"),
    (["--sweep", "light_x=0:10:3"], "needs a --light"),
])
def test_bad_input_one_line_exit_2_nothing_written(files, capsys, argv, match):
    argv = [str(files / a) if a.endswith(".png") else a for a in argv]
    out = files / "bad.png"
    assert run(files, *argv, "-o", out) == 2
    err = capsys.readouterr().err
    assert match in err and err.count("\n") == 1
    assert not out.exists()


def test_bad_scene_lights(files):
    (files / "scene.toml").write_text(SCENE.replace("colour = [1.0, 0.9, 0.8]", 'colour = [nan, 1, 1]'))
    out = files / "scene.png"
    assert shapecomp.main(["--scene", str(files / "scene.toml"), "-o", str(out)]) == 2
    assert not out.exists()
    many = SCENE + '\n[[lights]]\nkind = "point"\nat = [1, 1]\n' * 15
    (files / "scene.toml").write_text(many)
    assert shapecomp.main(["--scene", str(files / "scene.toml"), "-o", str(out)]) == 2
    assert not out.exists()


def test_shipped_shading_samples():
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1] / "samples"
    sys.path.insert(0, str(root))
    import make_shading

    dark, bright, regions = make_shading.paint(render.read_shapemap(root / "bottle" / "shape.png"),
                                               render.read_image(root / "bottle" / "foreground.png"))
    for name, image in (("dark", dark), ("bright", bright), ("regions", regions)):
        # the tracked 8-bit files are what the script paints (measured: 0.5/255, rounding)
        assert np.abs(render.read_image(root / "bottle" / f"{name}.png") - image).max() <= 0.5 / 255 + 1e-6
    scene = render.load_scene(root / "shading.toml")
    assert len(scene.lights) == 2 and scene.layers[0].alpha_control.name == "regions.png"
    out = render.render_scene(scene)
    assert out.shape == (427, 640, 3) and np.isfinite(out).all()
