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

ROOT = Path(__file__).resolve().parents[2]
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


# -- batches: overlap, one plate, dead workers, a dead parent (item 7; issue 14) ---------------
def _lens(k, h=40, w=48):
    v, u = np.mgrid[0:h, 0:w].astype(np.float32)
    r = np.hypot(u - 16 - 3 * k, v - 20) / 12
    inside = r < 1
    return render.ShapeMap.from_channels(np.where(inside, (u - 16 - 3 * k) / 12, 0), np.where(inside, (20 - v) / 12, 0),
                                         np.sqrt(np.clip(1 - r**2, 0, 1)), np.clip((1 - r) * 6, 0, 1))


def test_batches_with_overlap_and_one_plate_write_the_same_bytes_as_serial_ones(tmp_path, monkeypatch):
    from shapemaps.tools import batch

    shots = tmp_path / "shots"
    shots.mkdir()
    for k in range(6):
        render.write_shapemap(shots / f"s{k}.png", _lens(k))
    rng = np.random.default_rng(5)
    render.write_image(tmp_path / "plate.png", rng.random((48, 56, 3)).astype(np.float32))
    render.write_image(tmp_path / "env.png", rng.random((20, 20, 3)).astype(np.float32))
    common = ["-b", str(tmp_path / "plate.png"), "-e", str(tmp_path / "env.png"), "--gloss", "1",
              "--translucency", "1", "-q"]
    outs = {}
    for label, threads, jobs in (("serial", 1, "1"), ("overlap", 2, "1"), ("jobs2", 2, "2")):
        monkeypatch.setattr(batch, "IO_THREADS", threads)
        out = tmp_path / label
        assert shapecomp.main([str(shots), "-o", str(out), "--jobs", jobs, *common]) == 0
        outs[label] = {p.name: p.read_bytes() for p in out.iterdir()}
    assert len(outs["serial"]) == 6 and outs["serial"] == outs["overlap"] == outs["jobs2"]
    for k in (0, 5):  # and a fresh process-free single run (no plate reused) agrees
        assert shapecomp.main([str(shots / f"s{k}.png"), "-o", str(tmp_path / f"one{k}.png"), *common]) == 0
        assert (tmp_path / f"one{k}.png").read_bytes() == outs["serial"][f"s{k}_comp.png"]


def crash_on_a(args):
    """A toy tool whose process dies on one input (a segfault in a native library, the OOM killer)."""
    if Path(args.input).read_text() == "crash":
        import os

        os._exit(3)
    from shapemaps.render._io import atomic_write_bytes

    atomic_write_bytes(args.output, b"ok")
    return 0


def test_a_dead_workers_inputs_are_retried_once_and_written_ones_reported_as_written(tmp_path, capsys):
    import argparse

    from shapemaps.tools import batch

    for name in "abcdef":
        (tmp_path / f"{name}.txt").write_text("crash" if name == "a" else "fine")
    parser = argparse.ArgumentParser(prog="toy")
    parser.add_argument("input", nargs="+")
    parser.add_argument("-o", "--output")
    batch.add_batch_args(parser)
    args = parser.parse_args([str(tmp_path / "*.txt"), "-o", str(tmp_path / "o"), "--jobs", "2", "--out-ext", ".txt"])
    assert batch.run_batch(args, crash_on_a, "_x", extensions=None) == 1
    err = capsys.readouterr().err
    assert "a.txt: its worker process died twice" in err and "1 of 6 inputs failed" in err
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == [f"{n}_x.txt" for n in "bcdef"]


SLOW = '''
import sys, time
from pathlib import Path
from shapemaps.render._io import atomic_write_bytes
def slow(args):
    time.sleep(60)
    atomic_write_bytes(args.output, b"late")
    return 0
if __name__ == "__main__":
    import argparse
    from shapemaps.tools import batch
    p = argparse.ArgumentParser(prog="toy")
    p.add_argument("input", nargs="+")
    p.add_argument("-o", "--output")
    batch.add_batch_args(p)
    args = p.parse_args(sys.argv[1:])
    import toyslow
    raise SystemExit(batch.run_batch(args, toyslow.slow, "_x", extensions=None))
'''


def _descendants(pid):
    found, todo = [], [pid]
    while todo:
        p = todo.pop()
        try:
            kids = [int(c) for t in Path(f"/proc/{p}/task").iterdir()
                    for c in (t / "children").read_text().split()]
        except OSError:
            kids = []
        found += kids
        todo += kids
    return found


def _alive(pid):
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.parametrize("how", ["TERM", "KILL"])
def test_workers_end_when_the_parent_dies(tmp_path, how):
    import os
    import signal
    import subprocess
    import sys
    import time

    (tmp_path / "toyslow.py").write_text(SLOW)
    for name in "abcd":
        (tmp_path / f"{name}.txt").write_text("x")
    env = {**os.environ, "PYTHONPATH": str(tmp_path)}
    proc = subprocess.Popen([sys.executable, str(tmp_path / "toyslow.py"), *[str(tmp_path / f"{n}.txt") for n in "abcd"],
                             "-o", str(tmp_path / "o"), "--jobs", "2", "--out-ext", ".txt"],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    kids = []
    while len(kids) < 3 and time.monotonic() < deadline:  # two workers and the resource tracker
        time.sleep(0.5)
        kids = _descendants(proc.pid)
    assert len(kids) >= 2, kids
    proc.send_signal(signal.SIGTERM if how == "TERM" else signal.SIGKILL)
    proc.wait(30)
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and any(_alive(k) for k in kids):
        time.sleep(0.2)
    alive = [k for k in kids if _alive(k)]
    assert not alive, alive
    assert not list((tmp_path / "o").iterdir())  # nothing half-written, no temp file
