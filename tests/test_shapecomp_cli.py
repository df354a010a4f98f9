"""`shapecomp` through its real entry point: every flag, scenes, sweeps, bad input."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_array_equal

import shapemaps.render as render
from shapemaps.tools.shapecomp import main

ROOT = Path(__file__).resolve().parents[1]
SPHERE = ROOT / "samples" / "sphere" / "shape.png"
BOTTLE = ROOT / "samples" / "bottle" / "shape.png"


@pytest.fixture()
def files(tmp_path):
    rng = np.random.default_rng(0)
    h, w = 48, 40
    v, u = np.mgrid[0:h, 0:w].astype(np.float32)
    sm = np.zeros((h, w, 4), np.float32)
    sm[..., 0] = np.sin(u / 7)
    sm[..., 1] = np.cos(v / 9)
    sm[..., 2] = 0.6
    sm[..., 3] = 1
    sm[:4] = 0  # an uncovered strip
    render.write_shapemap(tmp_path / "shape.png", sm)
    bg = rng.random((70, 90, 3)).astype(np.float32)
    render.write_image(tmp_path / "bg.png", bg)
    render.write_image(tmp_path / "bg16.png", bg, bits=16)
    render.write_image(tmp_path / "env.png", rng.random((30, 50, 3)).astype(np.float32))
    fg = np.dstack([rng.random((h, w, 3)), np.full((h, w), 0.5)]).astype(np.float32)
    render.write_image(tmp_path / "fg.png", fg)
    render.write_image(tmp_path / "gloss.png", np.full((h, w), 0.5, np.float32))
    return tmp_path


def run(files, *args):
    base = [str(files / "shape.png"), "-b", str(files / "bg.png"), "-e", str(files / "env.png")]
    return main(base + [str(a) for a in args])


def expected(files, **params):
    return render.composite(render.read_shapemap(files / "shape.png"), render.read_image(files / "bg.png"),
                            render.read_image(files / "env.png"), **params)


FLAG_CASES = [
    ([], {}),
    (["--a", "-0.3"], {"a": -0.3}),
    (["--ior", "1.5"], {"ior": 1.5}),
    (["--scale", "0.5"], {"scale": 0.5}),
    (["--w", "0.9", "--fresnel-t", "nz"], {"w": 0.9, "fresnel_t": "nz"}),
    (["--gloss", "2"], {"gloss": 2.0}),
    (["--translucency", "3", "--adaptive-blur", "0.5"], {"translucency": 3.0, "adaptive_blur": 0.5}),
    (["--fresnel-lo", "0:0,1:1", "--fresnel-hi", "0:0,0.6:0,0.62:1,1:1"],
     {"fresnel_lo": "0:0,1:1", "fresnel_hi": "0:0,0.6:0,0.62:1,1:1"}),
    (["--fresnel-t", "linf"], {"fresnel_t": "linf"}),
    (["--mirror"], {"mirror": True}),
    (["--no-reflection"], {"no_reflection": True}),
    (["--reflection", "plane", "--env-distance", "0.5"], {"reflection": "plane", "env_distance": 0.5}),
    (["--env-center", "0.25,-0.1"], {"env_center": (0.25, -0.1)}),
    (["--at", "30,-5"], {"at": (30, -5)}),
    (["--edge", "reflect"], {"edge": "reflect"}),
    (["--edge", "wrap"], {"edge": "wrap"}),
    (["--tile"], {"tile": True}),
    (["--linear"], {"linear": True}),
    (["--a", "1.5", "--allow-extreme"], {"a": 1.5, "allow_extreme": True}),
]


@pytest.mark.parametrize("flags, params", FLAG_CASES, ids=[" ".join(f) or "defaults" for f, _ in FLAG_CASES])
def test_flag_matches_library(files, flags, params):
    out = files / "out.png"
    assert run(files, "-o", out, *flags) == 0
    got = render.read_image(out)
    want = expected(files, **params)
    # the output is 8-bit like the background: half a code of rounding
    assert np.abs(got - want).max() <= 0.5 / 255 + 1e-6
    # and the flag did something (except the defaults themselves)
    if flags:
        assert np.abs(want - expected(files)).max() > 1e-3


def test_foreground_alpha_g_and_gloss_map(files):
    out = files / "out.png"
    assert run(files, "-f", files / "fg.png", "--alpha-g", "0.6", "--gloss-map", files / "gloss.png",
               "--gloss", "4", "-o", out) == 0
    gloss = render.read_image(files / "gloss.png")[:, :, 0] * 4  # 128/255 x G
    want = render.composite(render.read_shapemap(files / "shape.png"), render.read_image(files / "bg.png"),
                            render.read_image(files / "env.png"), render.read_image(files / "fg.png"),
                            alpha_g=0.6, gloss=gloss)
    assert np.abs(render.read_image(out) - want).max() <= 0.5 / 255 + 1e-6


def test_bits_follow_background_unless_asked(files):
    assert main([str(files / "shape.png"), "-b", str(files / "bg16.png"), "-o", str(files / "o16.png")]) == 0
    assert render.image_bits(files / "o16.png") == 16
    assert run(files, "--bits", "16", "-o", files / "o.png") == 0
    assert render.image_bits(files / "o.png") == 16
    assert main([str(files / "shape.png"), "-b", str(files / "bg16.png"), "--bits", "8", "-o",
                 str(files / "o8.tif")]) == 0
    assert render.image_bits(files / "o8.tif") == 8


def test_defaults_use_the_shipped_images(tmp_path):
    out = tmp_path / "bottle.png"
    assert main([str(BOTTLE), "-o", str(out)]) == 0
    want = render.composite(render.read_shapemap(BOTTLE), render.default_background(), render.default_environment())
    assert np.abs(render.read_image(out) - want).max() <= 0.5 / 255 + 1e-6
    assert render.read_image(out).shape == (427, 640, 3)


def test_scene(files):
    scene = files / "scene.toml"
    scene.write_text(
        'background = "bg.png"\nenvironment = "env.png"\nbits = 16\n'
        "[params]\na = 0.4\n"
        '[[layers]]\nshape = "shape.png"\nat = [5, 10]\n'
        '[[layers]]\nshape = "shape.png"\nforeground = "fg.png"\nat = [40, 20]\na = -0.2\ngloss = 1.5\n'
    )
    out = files / "scene.png"
    assert main(["--scene", str(scene), "-o", str(out)]) == 0
    assert render.image_bits(out) == 16
    sm = render.read_shapemap(files / "shape.png")
    bg, env = render.read_image(files / "bg.png"), render.read_image(files / "env.png")
    first = render.composite(sm, bg, env, a=0.4, at=(5, 10))
    # the second layer refracts the first composite, not the bare background
    want = render.composite(sm, first, env, render.read_image(files / "fg.png"), a=-0.2, gloss=1.5, at=(40, 20))
    assert np.abs(render.read_image(out) - want).max() <= 0.5 / 65535 + 1e-6


def read_movie(path):
    """Frames of a GIF (Pillow) or an MP4 (OpenCV's FFmpeg), float RGB in [0, 1]."""
    if path.suffix == ".gif":
        from PIL import Image, ImageSequence

        with Image.open(path) as im:
            return [np.asarray(f.convert("RGB"), np.float32) / 255 for f in ImageSequence.Iterator(im)]
    import cv2

    cap = cv2.VideoCapture(str(path))
    frames = []
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        frames.append(frame[:, :, ::-1].astype(np.float32) / 255)
    cap.release()
    return frames


@pytest.mark.parametrize("target", ["anim.gif", "anim.mp4", "frames"])
def test_sweep(tmp_path, target):
    out = tmp_path / target
    assert main([str(SPHERE), "--at", "180,60", "--sweep", "a=-1:1:3", "--fps", "10", "-q", "-o", str(out)]) == 0
    sm, bg, env = render.read_shapemap(SPHERE), render.default_background(), render.default_environment()
    want = [render.composite(sm, bg, env, a=v, at=(180, 60)) for v in (-1.0, 0.0, 1.0)]
    if target == "frames":
        frames = [render.read_image(f) for f in sorted(out.glob("frame_*.png"))]
        tol = 0.5 / 255 + 1e-6  # 8-bit rounding only
    else:
        frames = read_movie(out)
        # GIF: a 256-colour palette per frame; MP4: lossy yuv420 -- both judged by the mean error
        tol = 0.02 if target.endswith("gif") else 0.03
    assert len(frames) == 3
    for f, w in zip(frames, want):
        err = np.abs(f - w[: f.shape[0], : f.shape[1]])  # MP4 drops an odd last row/column
        assert (err.max() if target == "frames" else err.mean()) <= tol
    # the frames differ: the sweep moved a
    assert np.abs(frames[0] - frames[2]).mean() > 0.005


BAD = [
    (["{missing}", "-o", "{out}"], "no such file"),
    (["{shape}", "-f", "{bg}", "-o", "{out}"], "foreground"),
    (["{shape}", "--fresnel-hi", "0:0,0.5:1,0.4:1,1:1", "-o", "{out}"], "increasing"),
    (["{shape}", "--fresnel-lo", "zero:one", "-o", "{out}"], "t:f"),
    (["{nan}", "-o", "{out}"], "NaN"),
    (["{shape}", "--a", "1.5", "-o", "{out}"], "allow-extreme"),
    (["{shape}", "-b", "{bg}", "-o", "{bg}"], "overwrite"),
    (["{shape}", "--sweep", "q=0:1:3", "-o", "{out}"], "cannot sweep"),
    (["{shape}", "--alpha-g", "2", "-o", "{out}"], "--alpha-g"),
    (["{garbage}", "-o", "{out}"], "garbage.png"),
]


@pytest.mark.parametrize("argv, message", BAD, ids=[m for _, m in BAD])
def test_bad_input_is_one_line_and_status_2(files, argv, message, capsys):
    bad = np.zeros((8, 8, 4), np.float32)
    bad[2, 2, 0] = np.nan
    np.save(files / "nan.npy", bad)
    (files / "garbage.png").write_bytes(b"\x89PNG not really")
    names = {"missing": files / "missing.png", "shape": files / "shape.png", "bg": files / "bg.png",
             "out": files / "out.png", "nan": files / "nan.npy", "garbage": files / "garbage.png"}
    before = sorted(p.name for p in files.iterdir())
    code = main([a.format(**names) for a in argv])
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err and "Traceback" not in err
    assert sorted(p.name for p in files.iterdir()) == before  # nothing written


def test_console_script_help_and_error():
    res = subprocess.run([sys.executable, "-m", "shapemaps.tools.shapecomp", "--help"], capture_output=True, text=True)
    assert res.returncode == 0 and "--fresnel-hi" in res.stdout and "examples:" in res.stdout
    res = subprocess.run([sys.executable, "-m", "shapemaps.tools.shapecomp", "nothere.png", "-o", "x.png"],
                         capture_output=True, text=True)
    assert res.returncode == 2 and res.stderr.count("\n") == 1 and "Traceback" not in res.stderr


def test_output_is_untouched_when_a_render_fails(files, capsys):
    out = files / "out.png"
    out.write_bytes(b"previous")
    assert run(files, "--w", "0", "-o", out) == 2
    assert out.read_bytes() == b"previous"
    assert_array_equal(sorted(p.name for p in files.iterdir() if p.name.startswith(".")), [])


def test_shipped_scene_is_the_layers_composited_in_turn(tmp_path):
    scene = ROOT / "samples" / "scene.toml"
    out = tmp_path / "scene.png"
    assert main(["--scene", str(scene), "-o", str(out)]) == 0
    s = ROOT / "samples"
    env = render.default_environment()
    first = render.composite(render.read_shapemap(s / "impossible" / "shape.png"),
                             render.read_image(s / "backgrounds" / "astronaut.png"), env,
                             a=0.8, gloss=1.0, at=(20, 236))
    want = render.composite(render.read_shapemap(s / "sphere" / "shape.png"), first, env, a=0.5, gloss=1.0,
                            at=(200, 180), reflection="plane", env_distance=0.3)
    assert np.abs(render.read_image(out) - want).max() <= 0.5 / 255 + 1e-6
