"""Hostile values, paths and interrupts (issue 15 items 3, 4, 7, 8, 9; issue 17 item 7).

Every bad case must end with exit status 2, one line on stderr naming the value as
the user wrote it (a flag for flags, the key for TOML and JSON), no output file and
no temporary file left behind. Cases run in-process through each tool's main(); the
few that need a real process (signals, a dead worker) run in a subprocess with a
time limit.
"""

import json
from pathlib import Path

import numpy as np
import pytest

import shapemaps.render as render
from shapemaps.render import validate as V
from shapemaps.tools import mesh2shapemap, normal2shapemap, photo2shapemap, shapecomp, sketch2shapemap

ROOT = Path(__file__).resolve().parents[1]
TOOLS = {"shapecomp": shapecomp.main, "photo2shapemap": photo2shapemap.main,
         "sketch2shapemap": sketch2shapemap.main, "mesh2shapemap": mesh2shapemap.main,
         "normal2shapemap": normal2shapemap.main}


@pytest.fixture()
def files(tmp_path):
    h, w = 24, 20
    sm = np.zeros((h, w, 4), np.float32)
    sm[..., 0], sm[..., 2], sm[..., 3] = 0.3, 0.5, 1
    render.write_shapemap(tmp_path / "shape.png", sm)
    rng = np.random.default_rng(1)
    render.write_image(tmp_path / "bg.png", rng.random((30, 36, 3)).astype(np.float32))
    photo = np.zeros((32, 32, 3), np.float32)
    photo[..., 2] = 1  # a blue backdrop
    photo[8:24, 8:24] = (0.6, 0.4, 0.0)
    render.write_image(tmp_path / "photo.png", photo)
    sketch = np.ones((32, 32), np.float32)
    sketch[8:24, 8:24] = 0
    render.write_image(tmp_path / "sketch.png", sketch)
    normal = np.zeros((24, 24, 3), np.float32)
    normal[...] = (0.5, 0.5, 1.0)
    render.write_image(tmp_path / "normal.png", normal)
    (tmp_path / "cube.obj").write_text(
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
        "f 1 3 2\nf 1 4 3\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 2 3 7\nf 2 7 6\nf 3 4 8\nf 3 8 7\n"
        "f 4 1 5\nf 4 5 8\n")
    (tmp_path / "icon.svg").write_text('<svg xmlns="http://www.w3.org/2000/svg" width="40" height="40">'
                                       '<rect x="5" y="5" width="30" height="30"/></svg>')
    return tmp_path


def expect_refusal(tool, argv, folder, capsys, *words):
    """`tool` exits 2 with one line containing `words`; `folder` gains no file."""
    before = sorted(p.name for p in folder.rglob("*"))
    code = TOOLS[tool]([str(a) for a in argv])
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert len(err.splitlines()) == 1, err
    assert err.startswith(f"{tool}: error: ") and "Traceback" not in err
    for word in words:
        assert word in err, err
    assert sorted(p.name for p in folder.rglob("*")) == before  # no output, no temp file
    return err


# -- the validation layer itself ---------------------------------------------------------------
def test_numbers_are_finite_and_in_range():
    assert V.number("2.5", "--gloss", lo=0, hi=10) == 2.5
    for bad in ("nan", float("inf"), -float("inf"), "1e999"):
        with pytest.raises(render.ShapemapError, match=r"^--x must be a finite number"):
            V.number(bad, "--x", lo=0, hi=1)
    with pytest.raises(render.ShapemapError, match=r"^--x must be in \[0, 1\]; got 2$"):
        V.number(2, "--x", lo=0, hi=1)
    for bad in (True, "abc", [1], None):
        with pytest.raises(render.ShapemapError, match="must be a number"):
            V.number(bad, "--x")


def test_booleans_are_real_booleans():
    assert V.boolean(np.bool_(True), "`tile`") is True
    for bad in ("false", "no", 0, 1, None, "true"):
        with pytest.raises(render.ShapemapError, match="^`tile` must be true or false"):
            V.boolean(bad, "`tile`")


def test_integers_pairs_choices_tables():
    assert V.integer(3.0, "--n") == 3
    for bad in (3.5, True, "x", float("nan")):
        with pytest.raises(render.ShapemapError, match="--n"):
            V.integer(bad, "--n")
    assert V.pair(np.array([1.0, 2.0]), "`env_center`") == (1.0, 2.0)
    for bad in (5, "1", [1, 2, 3], [[1, 2], 3], ["a", 1], [True, 1], {"x": 1}):
        with pytest.raises(render.ShapemapError, match="`at`"):
            V.pair(bad, "`at`", kind=int)
    with pytest.raises(render.ShapemapError, match="one of clamp, mirror; got"):
        V.choice(["clamp"], "`edge`", ("clamp", "mirror"))
    with pytest.raises(render.ShapemapError, match="table"):
        V.table([1], "`params`")


@pytest.mark.parametrize("params, key", [
    ({"env_center": (float("nan"), float("nan"))}, "env_center"),
    ({"env_center": (float("inf"), 0)}, "env_center"),
    ({"scale": 1e308}, "scale"), ({"gloss": 1e308}, "gloss"), ({"translucency": 1e308}, "translucency"),
    ({"at": (-1e20, 0)}, "at"), ({"at": (1.5, 0)}, "at"),
    ({"mirror": "false"}, "mirror"), ({"allow_extreme": "no", "a": 3}, "allow_extreme"),
    ({"tile": 1}, "tile"), ({"edge": ["clamp"]}, "edge"), ({"fresnel_lo": {"t": 1}}, "fresnel_lo"),
    ({"ior": float("nan")}, "ior"), ({"ior": -1}, "ior"), ({"a": 1e308, "allow_extreme": True}, "a"),
    ({"gloss": np.full((2, 2), np.inf, np.float32)}, "gloss"),
])
def test_resolve_params_names_the_key(params, key):
    with pytest.raises(render.ShapemapError, match=f"`{key}`"):
        render.resolve_params(params)
    flag = "--" + key.replace("_", "-")
    with pytest.raises(render.ShapemapError, match=flag):
        render.resolve_params(params, names="flag")


def test_upper_bounds_still_render():
    # the largest accepted values give finite pictures, not tracebacks
    sm = np.zeros((8, 8, 4), np.float32)
    sm[..., 0], sm[..., 2], sm[..., 3] = 0.5, 0.5, 1
    bg = np.random.default_rng(0).random((12, 12, 3)).astype(np.float32)
    for kw in ({"gloss": 1e4, "translucency": 1e4}, {"scale": 1e3, "adaptive_blur": 1e3},
               {"at": (2 ** 24, -2 ** 24)}, {"env_center": (2.0 ** 24, 0.0)},
               {"a": 64, "allow_extreme": True, "scale": 1e3}, {"optics": "snell", "bg_distance": 1e6}):
        assert np.isfinite(render.composite(sm, bg, **kw)).all()


# -- flags: shapecomp -------------------------------------------------------------------------
@pytest.mark.parametrize("flags, words", [
    (["--env-center=nan,nan"], ["--env-center", "finite"]),
    (["--env-center=inf,0"], ["--env-center", "finite"]),
    (["--scale", "1e308"], ["--scale"]), (["--gloss", "1e308"], ["--gloss"]),
    (["--translucency", "1e308"], ["--translucency"]),
    (["--at=-100000000000000000000,0"], ["--at"]),
    (["--fps", "nan", "--sweep", "a=-1:1:3"], ["--fps"]),
    (["--sweep", "a=-1:1:1000000000"], ["--sweep", "COUNT"]),
    (["--sweep", "a=nan:1:3"], ["--sweep a", "START"]),
    (["--sweep", "a=-2:1:3"], ["--sweep a", "--allow-extreme"]),
    (["--sweep", "gloss=0:1e308:3"], ["--sweep gloss"]),
    (["--a", "1.5"], ["--a ", "--allow-extreme"]),
    (["--alpha-g", "2"], ["--alpha-g"]),
    (["--ior", "0"], ["--ior"]),
    (["--w", "nan"], ["--w"]),
])
def test_shapecomp_flags(files, capsys, flags, words):
    out = files / "sweep" if "--sweep" in flags else files / "out.png"
    expect_refusal("shapecomp", [files / "shape.png", "-b", files / "bg.png", *flags, "-o", out],
                   files, capsys, *words)


def test_shapecomp_checks_flags_before_reading(files, capsys):
    # the input does not exist: the flag is still what is reported
    expect_refusal("shapecomp", [files / "missing.png", "--scale", "nan", "-o", files / "o.png"],
                   files, capsys, "--scale")


# -- flags: the four producers ----------------------------------------------------------------
@pytest.mark.parametrize("tool, inp, flags, words", [
    ("photo2shapemap", "photo.png", ["--feather=nan"], ["--feather"]),
    ("photo2shapemap", "photo.png", ["--feather", "1e9"], ["--feather"]),
    ("photo2shapemap", "photo.png", ["--denoise-radius", "-1"], ["--denoise-radius"]),
    ("photo2shapemap", "photo.png", ["--denoise-eps", "nan"], ["--denoise-eps"]),
    ("photo2shapemap", "photo.png", ["--threshold", "inf"], ["--threshold"]),
    ("photo2shapemap", "photo.png", ["--thickness", "nan"], ["--thickness"]),
    ("sketch2shapemap", "icon.svg", ["--size", "100000"], ["--size", "16384"]),
    ("sketch2shapemap", "icon.svg", ["--size", "-5"], ["--size must be in"]),
    ("sketch2shapemap", "icon.svg", ["--size", "10", "--margin", "8"], ["--margin 8"]),
    ("sketch2shapemap", "missing.png", ["--max-thickness", "2"], ["--max-thickness"]),
    ("sketch2shapemap", "sketch.png", ["--gamma", "nan"], ["--gamma"]),
    ("sketch2shapemap", "sketch.png", ["--thickness", "flat", "nan"], ["--thickness"]),
    ("mesh2shapemap", "cube.obj", ["--size", "100000"], ["--size"]),
    ("mesh2shapemap", "cube.obj", ["--rotate", "nan,0,0"], ["--rotate"]),
    ("mesh2shapemap", "cube.obj", ["--samples", "1000"], ["--samples"]),
    ("mesh2shapemap", "cube.obj", ["--margin", "nan"], ["--margin"]),
    ("normal2shapemap", "normal.png", ["--thickness", "5"], ["--thickness"]),
])
def test_producer_flags(files, capsys, tool, inp, flags, words):
    expect_refusal(tool, [files / inp, *flags, "-o", files / "out.png"], files, capsys, *words)


@pytest.mark.parametrize("svg, words", [
    ('<svg xmlns="http://www.w3.org/2000/svg"><rect x="1" y="1" width="9" height="9"/></svg>', ["no size"]),
    ('<svg xmlns="http://www.w3.org/2000/svg" width="30000" height="30000"><rect width="9" height="9"/></svg>',
     ["30000", "--size"]),
    ('<svg xmlns="http://www.w3.org/2000/svg" width="20" height="20"><g transform="scale(1e308)">'
     '<rect x="1" y="1" width="9" height="9"/></g></svg>', ["overflow"]),
])
def test_hostile_svgs(files, capsys, svg, words):
    (files / "bad.svg").write_text(svg)
    expect_refusal("sketch2shapemap", [files / "bad.svg", "-o", files / "out.png"], files, capsys, *words)


# -- TOML scenes, sidecars, studio JSON --------------------------------------------------------
SCENES = [
    ("layers = [1, 2]", "layer 1"),
    ("params = 5\n[[layers]]\nshape = 'shape.png'", "`params`"),
    ("[[layers]]\nshape = 'shape.png'\nat = 5", "`at`"),
    ("[[layers]]\nshape = 'shape.png'\nmirror = 'false'", "`mirror`"),
    ("[[layers]]\nshape = 'shape.png'\na = 3\nallow_extreme = 'no'", "`allow_extreme`"),
    ("[[layers]]\nshape = 'shape.png'\nenv_center = [nan, nan]", "`env_center`"),
    ("[[layers]]\nshape = 'shape.png'\nat = [-1e20, 0]", "`at`"),
    ("[[layers]]\nshape = 'shape.png'\ngloss = 1e308", "`gloss`"),
    ("bits = 8.0\n[[layers]]\nshape = 'shape.png'", "`bits`"),
    ("layers = 5", "`layers`"),
    ("x = " + "[" * 50000 + "]" * 50000, "nested"),
]


@pytest.mark.parametrize("text, words", SCENES, ids=[w for _, w in SCENES])
def test_hostile_scenes(files, capsys, text, words):
    (files / "scene.toml").write_text(text)
    expect_refusal("shapecomp", ["--scene", files / "scene.toml", "-o", files / "out.png"], files, capsys,
                   words, "scene.toml")


def test_hostile_sidecar(files, capsys):
    (files / "p.toml").write_text("mirror = 'false'\n")
    with pytest.raises(render.ShapemapError, match=r"p\.toml: `mirror` must be true or false"):
        from shapemaps.tools.paintfiles import read_sidecar

        read_sidecar(files / "p.ora")
    (files / "p.toml").write_text("env-center = [nan, 1]\n")
    with pytest.raises(render.ShapemapError, match=r"p\.toml: `env-center` must be a finite"):
        read_sidecar(files / "p.ora")


@pytest.mark.parametrize("params, key", [
    ({"env_center": ["nan", 0]}, "env_center"), ({"env_center": [1e400, 0]}, "env_center"),
    ({"mirror": "false"}, "mirror"), ({"at": "12"}, "at"), ({"at": [1e20, 0]}, "at"),
    ({"scale": 1e308}, "scale"), ({"edge": []}, "edge"),
])
def test_studio_json(params, key):
    from shapemaps.studio import params_from_json

    with pytest.raises(render.ShapemapError, match=f"`{key}`"):
        params_from_json(json.loads(json.dumps(params).replace("Infinity", "1e400")))


# -- outputs against inputs: one table of destinations (item 3) --------------------------------
def test_sweep_frames_never_overwrite_inputs(files, capsys):
    frames = files / "frames"
    frames.mkdir()
    for k in range(2):
        (frames / f"frame_000{k}.png").write_bytes((files / "bg.png").read_bytes())
    before = {p.name: p.read_bytes() for p in frames.iterdir()}
    expect_refusal("shapecomp", [files / "shape.png", "-b", frames / "frame_0000.png", "-e", frames / "frame_0001.png",
                                 "--sweep", "a=0:1:3", "-o", frames], files, capsys, "frame_0000.png", "input")
    assert {p.name: p.read_bytes() for p in frames.iterdir()} == before


@pytest.mark.parametrize("tool, flag, tail", [
    ("photo2shapemap", "--preview", "_preview.png"), ("photo2shapemap", "--save-mask", "_mask.png"),
    ("normal2shapemap", "--preview", "_preview.png"),
])
def test_batch_side_folders_never_overwrite_inputs(files, capsys, tool, flag, tail):
    shots = files / "shots"
    shots.mkdir()
    src = files / ("photo.png" if tool == "photo2shapemap" else "normal.png")
    for name in ("a.png", f"a{tail}"):
        (shots / name).write_bytes(src.read_bytes())
    expect_refusal(tool, [shots, "-o", files / "maps", flag, shots], files, capsys, f"a{tail}", "input")


def test_passes_never_overwrite_inputs(files, capsys):
    passes = files / "passes"
    passes.mkdir()
    (passes / "background.png").write_bytes((files / "bg.png").read_bytes())
    expect_refusal("shapecomp", [files / "shape.png", "-b", passes / "background.png", "--passes", passes,
                                 "-o", files / "out.png"], files, capsys, "--passes", "input")


def test_hard_link_output_is_an_input(files, capsys):
    import os

    os.link(files / "bg.png", files / "same.png")
    expect_refusal("shapecomp", [files / "shape.png", "-b", files / "bg.png", "-o", files / "same.png"],
                   files, capsys, "input")


# -- odd paths (item 9) and all-or-none outputs (item 8) ---------------------------------------
def test_non_regular_destinations_are_refused(files, capsys):
    import os

    os.mkfifo(files / "fifo")
    expect_refusal("shapecomp", [files / "shape.png", "-o", files / "fifo"], files, capsys, "FIFO")
    expect_refusal("shapecomp", [files / "shape.png", "-o", "/dev/null"], files, capsys, "device")
    assert Path("/dev/null").is_char_device()
    expect_refusal("sketch2shapemap", [files / "sketch.png", "-o", files / "o.png", "--preview", files / "fifo"],
                   files, capsys, "--preview", "FIFO")


def test_fifo_input_and_symlink_loops_are_one_line(files, capsys):
    import os

    os.mkfifo(files / "fifo.png")
    os.symlink(files / "loop_b", files / "loop_a")
    os.symlink(files / "loop_a", files / "loop_b")
    for tool in TOOLS:
        expect_refusal(tool, [files / "fifo.png", "-o", files / "o.png"], files, capsys, "FIFO")
        expect_refusal(tool, [files / "loop_a", "-o", files / "o.png"], files, capsys, "symlink loop")
    expect_refusal("shapecomp", [files / "shape.png", "-o", files / "loop_a"], files, capsys, "symlink loop")


def test_a_symlink_destination_is_written_through(files):
    import os

    (files / "target.png").write_bytes(b"old")
    os.symlink("target.png", files / "link.png")
    assert shapecomp.main([str(files / "shape.png"), "-b", str(files / "bg.png"), "-o", str(files / "link.png")]) == 0
    assert (files / "link.png").is_symlink() and render.read_image(files / "target.png").shape == (30, 36, 3)


def test_a_side_output_that_cannot_be_written_leaves_no_main_output(files, capsys):
    expect_refusal("sketch2shapemap", [files / "sketch.png", "-o", files / "o.png", "--preview",
                                       files / "nowhere" / "p.png"], files, capsys, "nowhere")
    expect_refusal("photo2shapemap", [files / "photo.png", "-o", files / "o.png", "--save-mask",
                                      files / "nowhere" / "m.png"], files, capsys, "nowhere")
    # a failure while writing (not foreseeable from the path) also takes the main output with it
    expect_refusal("sketch2shapemap", [files / "sketch.png", "-q", "-o", files / "o.png", "--preview", files / "p.xyz"],
                   files, capsys)


def test_atomic_outputs_all_or_none(tmp_path):
    from shapemaps.render._io import PENDING, atomic_outputs, atomic_path

    with pytest.raises(KeyboardInterrupt):
        with atomic_outputs():
            for name in ("a.txt", "b.txt"):
                with atomic_path(tmp_path / name) as tmp:
                    Path(tmp).write_text(name)
            raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == [] and not PENDING
    with atomic_outputs():
        with atomic_path(tmp_path / "a.txt") as tmp:
            Path(tmp).write_text("a")
        assert [p.name for p in tmp_path.iterdir()][0].startswith(".a.")  # not there until the end
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"]


def test_messages_name_the_output_not_the_temporary_file(tmp_path):
    from shapemaps.render._io import atomic_path

    with pytest.raises(render.ShapemapError) as info:
        with atomic_path(tmp_path / "out.png") as tmp:
            raise render.ShapemapError(f"{tmp}: cannot encode")
    assert str(info.value) == f"{tmp_path / 'out.png'}: cannot encode"
