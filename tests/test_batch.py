"""Batches (shapemaps.tools.batch) through shapecomp: inputs, names, failures, --jobs, Dask, sequences."""

import os
from pathlib import Path

import numpy as np
import pytest

import shapemaps.render as render
from shapemaps.tools import batch
from shapemaps.tools import paintfiles
from shapemaps.tools.shapecomp import main

H, W = 48, 64


def shape_map(k):
    """A small shape map that differs from frame to frame (a lens whose centre moves)."""
    v, u = np.mgrid[0:H, 0:W].astype(np.float32)
    cx, cy = 20 + 6 * k, 24
    r = np.hypot(u - cx, v - cy) / 16
    inside = r < 1
    return render.ShapeMap.from_channels(np.where(inside, (u - cx) / 16, 0), np.where(inside, (cy - v) / 16, 0),
                                         np.sqrt(np.clip(1 - r**2, 0, 1)), np.clip((1 - r) * 8, 0, 1))


@pytest.fixture()
def scene(tmp_path):
    rng = np.random.default_rng(3)
    shots = tmp_path / "shots"
    shots.mkdir()
    for k in range(4):
        render.write_shapemap(shots / f"bottle{k}.png", shape_map(k))
    (shots / "broken.png").write_bytes(b"\x89PNG\r\n\x1a\n this is no image")
    render.write_image(shots / "grey.png", np.full((H, W), 0.5, np.float32))  # 1 channel: not a shape map
    render.write_image(tmp_path / "bg.png", rng.random((H + 8, W + 8, 3)).astype(np.float32))
    render.write_image(tmp_path / "env.png", rng.random((32, 32, 3)).astype(np.float32))
    return tmp_path


def comp_args(scene, *inputs, out, extra=()):
    return [*map(str, inputs), "-b", str(scene / "bg.png"), "-e", str(scene / "env.png"), "-o", str(out),
            "-q", "--gloss", "1", *extra]


def single(scene, shape, out):
    assert main(comp_args(scene, shape, out=out)) == 0
    return out.read_bytes()


def test_expand_inputs_folder_glob_sequence_in_natural_order(tmp_path):
    for name in ("f2.png", "f10.png", "f1.png", ".hidden.png", "notes.txt", "s_0009.png", "s_0010.png",
                 "s_010.png"):
        (tmp_path / name).write_bytes(b"")
    assert [p.name for p in batch.expand_inputs([tmp_path], extensions=None)] == [
        "f1.png", "f2.png", "f10.png", "notes.txt", "s_0009.png", "s_0010.png", "s_010.png"]
    names = [p.name for p in batch.expand_inputs([tmp_path])]  # images only by default
    assert names == ["f1.png", "f2.png", "f10.png", "s_0009.png", "s_0010.png", "s_010.png"]
    assert [p.name for p in batch.expand_inputs([tmp_path / "f*.png"])] == ["f1.png", "f2.png", "f10.png"]
    # %04d takes exactly the names printf gives: s_010.png is not frame 10 of s_%04d
    assert [p.name for p in batch.expand_inputs([tmp_path / "s_%04d.png"])] == ["s_0009.png", "s_0010.png"]
    assert list(batch.expand_sequence(tmp_path / "s_####.png")) == [9, 10]
    assert batch.expand_sequence(tmp_path / "s_%d.png") == {}  # %d prints 10 as s_10.png, not s_010.png
    with pytest.raises(render.ShapemapError, match="no input files"):
        batch.expand_inputs([tmp_path / "*.tif"])
    with pytest.raises(render.ShapemapError, match="no such file"):
        batch.expand_inputs([tmp_path / "missing.png"])


def test_mixed_batch_writes_every_good_one_and_names_every_bad_one(scene, capsys):
    out = scene / "out"
    status = main(comp_args(scene, scene / "shots", out=out))
    assert status == 1
    err = capsys.readouterr().err
    assert "broken.png" in err and "grey.png" in err
    assert "2 of 6 inputs failed" in err
    written = sorted(p.name for p in out.iterdir())
    assert written == [f"bottle{k}_comp.png" for k in range(4)]  # nothing for the bad ones
    for k in range(4):  # each equals the single-input run, byte for byte
        assert (out / f"bottle{k}_comp.png").read_bytes() == single(
            scene, scene / "shots" / f"bottle{k}.png", scene / f"one{k}.png")


def test_all_good_is_status_0_and_keeps_names_with_the_suffix(scene):
    out = scene / "o"
    shots = [scene / "shots" / f"bottle{k}.png" for k in (0, 1)]
    assert main(comp_args(scene, *shots, out=out, extra=["--suffix", "_v2", "--out-ext", "tif"])) == 0
    assert sorted(p.name for p in out.iterdir()) == ["bottle0_v2.tif", "bottle1_v2.tif"]


@pytest.mark.parametrize("inputs, message", [
    (["nothing/*.png"], "no input files"),
    (["shots/missing.png", "shots/bottle0.png"], "no such file"),
    (["shots/bottle0.png", "other/bottle0.png"], "would both write"),
    (["shots/bottle0.png", "shots/bottle0_comp.png"], "also an input"),
])
def test_unusable_arguments_are_status_2_and_write_nothing(scene, capsys, inputs, message):
    (scene / "other").mkdir()
    (scene / "other" / "bottle0.png").write_bytes((scene / "shots" / "bottle0.png").read_bytes())
    (scene / "shots" / "bottle0_comp.png").write_bytes(b"")
    code = main(comp_args(scene, *[scene / i for i in inputs], out=scene / "shots"))
    assert code == 2
    assert message in capsys.readouterr().err
    assert (scene / "shots" / "bottle0_comp.png").read_bytes() == b""


def test_jobs_2_gives_the_same_bytes_as_jobs_1(scene):
    outs = {}
    for jobs in (1, 2):
        out = scene / f"jobs{jobs}"
        assert main(comp_args(scene, scene / "shots" / "bottle*.png", out=out, extra=["--jobs", str(jobs)])) == 0
        outs[jobs] = {p.name: p.read_bytes() for p in out.iterdir()}
    assert len(outs[1]) == 4 and outs[1] == outs[2]


def test_dask_local_cluster_gives_the_same_bytes(scene, capsys):
    from distributed import LocalCluster

    assert main(comp_args(scene, scene / "shots", out=scene / "local")) == 1
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                      silence_logs=40) as cluster:
        status = main(comp_args(scene, scene / "shots", out=scene / "dask", extra=["--dask", cluster.scheduler_address]))
    assert status == 1  # the same two bad inputs fail there too
    assert "broken.png" in capsys.readouterr().err
    local = {p.name: p.read_bytes() for p in (scene / "local").iterdir()}
    remote = {p.name: p.read_bytes() for p in (scene / "dask").iterdir()}
    assert len(local) == 4 and local == remote


def test_unreachable_dask_scheduler_is_status_2(scene, capsys):
    import dask

    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        code = main(comp_args(scene, scene / "shots", out=scene / "x", extra=["--dask", "tcp://127.0.0.1:1"]))
    assert code == 2
    assert "--dask" in capsys.readouterr().err


def test_numbered_sequences_of_shape_maps_and_backgrounds(scene):
    rng = np.random.default_rng(5)
    seq = scene / "seq"
    seq.mkdir()
    for k in (1, 2, 3):
        render.write_shapemap(seq / f"shape_{k:04d}.png", shape_map(k))
        render.write_image(seq / f"plate_{k:04d}.png", rng.random((H, W, 3)).astype(np.float32))
    env = render.read_image(scene / "env.png")
    out = scene / "frames"
    assert main([str(seq / "shape_%04d.png"), "-b", str(seq / "plate_%04d.png"), "-e", str(scene / "env.png"),
                 "-o", str(out), "-q"]) == 0
    assert sorted(p.name for p in out.iterdir()) == [f"shape_{k:04d}_comp.png" for k in (1, 2, 3)]
    for k in (1, 2, 3):  # frame k of the shapes goes with frame k of the plates
        want = render.composite(render.read_shapemap(seq / f"shape_{k:04d}.png"),
                                render.read_image(seq / f"plate_{k:04d}.png"), env)
        got = render.read_image(out / f"shape_{k:04d}_comp.png")
        assert np.abs(got - want).max() <= 0.5 / 255 + 1e-6  # 8-bit rounding of the written frame
    # one shape over a sequence of plates: the frames are named after the plates
    out2 = scene / "frames2"
    assert main([str(seq / "shape_0002.png"), "-b", str(seq / "plate_####.png"), "-o", str(out2), "-q"]) == 0
    assert sorted(p.name for p in out2.iterdir()) == [f"plate_{k:04d}_comp.png" for k in (1, 2, 3)]
    # sequences with different frames are unusable
    (seq / "plate_0004.png").write_bytes((seq / "plate_0003.png").read_bytes())
    code = main([str(seq / "shape_%04d.png"), "-b", str(seq / "plate_%04d.png"), "-o", str(scene / "f3"), "-q"])
    assert code == 2 and not (scene / "f3").exists()


def test_a_sequence_of_plates_blurs_its_one_environment_once(scene, monkeypatch):
    """A new plate each frame, one environment (-e): the environment is read and its
    gloss pyramid built once per thread, and every frame is what composite gives."""
    import shapemaps.render._composite as composite_module

    built = []

    class Counted(composite_module.BlurPyramid):
        def __init__(self, image, **kw):
            built.append(image.shape)
            super().__init__(image, **kw)

    monkeypatch.setattr(composite_module, "BlurPyramid", Counted)
    monkeypatch.setattr(batch, "IO_THREADS", 1)
    rng = np.random.default_rng(6)
    seq = scene / "plates"
    seq.mkdir()
    for k in (1, 2, 3):
        render.write_image(seq / f"plate_{k:04d}.png", rng.random((H, W, 3)).astype(np.float32))
    out = scene / "frames"
    assert main([str(scene / "shots" / "bottle1.png"), "-b", str(seq / "plate_%04d.png"), "-e", str(scene / "env.png"),
                 "--gloss", "1.5", "-o", str(out), "-q"]) == 0
    assert built.count((32, 32, 3)) == 1 and built.count((H, W, 3)) == 3  # the environment's, the plates'
    env = render.read_image(scene / "env.png")
    for k in (1, 2, 3):
        want = render.composite(render.read_shapemap(scene / "shots" / "bottle1.png"),
                                render.read_image(seq / f"plate_{k:04d}.png"), env, gloss=1.5)
        got = render.read_image(out / f"plate_{k:04d}_comp.png")
        assert np.abs(got - want).max() <= 0.5 / 255 + 1e-6  # 8-bit rounding of the written frame


def test_passes_in_a_batch_go_to_one_folder_per_input(scene):
    shots = [scene / "shots" / f"bottle{k}.png" for k in (0, 1)]
    assert main(comp_args(scene, *shots, out=scene / "o", extra=["--passes", str(scene / "passes")])) == 0
    for k in (0, 1):
        names = sorted(p.name for p in (scene / "passes" / f"bottle{k}").iterdir())
        assert names == sorted(f"{n}.png" for n in paintfiles.PASS_ORDER)
        assert (scene / "passes" / f"bottle{k}" / "composite.png").read_bytes() == (
            scene / "o" / f"bottle{k}_comp.png").read_bytes()


# -- the machinery without shapecomp: any importable handler -----------------------
def copy_upper(args):
    """A toy tool: writes its input's text upper-cased; 'bug' in the text is a bug, 'bad' bad input."""
    text = Path(args.input).read_text()
    if "bug" in text:
        raise ZeroDivisionError("a bug")
    if "bad" in text:
        raise render.ShapemapError(f"{args.input}: bad input")
    Path(args.output).write_text(text.upper())
    return 0


def test_run_batch_reports_bugs_with_their_traceback_and_goes_on(tmp_path, capsys):
    import argparse

    for name, text in (("a.txt", "one"), ("b.txt", "bug"), ("c.txt", "bad"), ("d.txt", "four")):
        (tmp_path / name).write_text(text)
    parser = argparse.ArgumentParser(prog="toy")
    parser.add_argument("input", nargs="+")
    parser.add_argument("-o", "--output")
    parser.add_argument("-q", "--quiet", action="store_true")
    batch.add_batch_args(parser)
    for jobs in ("1", "2"):
        out = tmp_path / f"out{jobs}"
        args = parser.parse_args([str(tmp_path / "*.txt"), "-o", str(out), "--jobs", jobs, "-q", "--out-ext", ".txt"])
        assert batch.run_batch(args, copy_upper, "_up", extensions=[".txt"]) == 1
        err = capsys.readouterr().err
        assert "toy: error: " in err and "b.txt: ZeroDivisionError: a bug" in err and "Traceback" in err
        assert "c.txt: " in err and "bad input" in err and "2 of 4 inputs failed" in err
        assert sorted(os.listdir(out)) == ["a_up.txt", "d_up.txt"]
        assert (out / "a_up.txt").read_text() == "ONE"
    single = parser.parse_args([str(tmp_path / "a.txt"), "-o", str(tmp_path / "single.txt")])
    assert batch.run_batch(single, copy_upper, "_up") == 0 and (tmp_path / "single.txt").read_text() == "ONE"


# -- the authoring tools take the same batch flags ------------------------------------
def sphere_normal_map(n=32, shift=0):
    v, u = np.mgrid[0:n, 0:n].astype(np.float32)
    x, y = (u + 0.5 - n / 2 - shift) / (n / 2 - 2), (n / 2 - v - 0.5) / (n / 2 - 2)
    inside = x**2 + y**2 < 1
    z = np.sqrt(np.clip(1 - x**2 - y**2, 0, 1))
    normal = np.where(inside[..., None], np.dstack([x, y, z]), np.float32([0, 0, 1]))
    return (normal + 1) / 2


def test_normal2shapemap_batch(tmp_path, capsys):
    from shapemaps.tools.normal2shapemap import main as normal2shapemap

    for k in range(2):
        render.write_image(tmp_path / f"ball{k}_n.png", sphere_normal_map(shift=2 * k))
    render.write_image(tmp_path / "grey_n.png", np.full((8, 8), 0.5, np.float32))
    outs = {}
    for jobs in ("1", "2"):
        out = tmp_path / f"maps{jobs}"
        status = normal2shapemap([str(tmp_path / "*_n.png"), "-o", str(out), "--preview", str(tmp_path / "prev"),
                                  "--jobs", jobs, "--quiet"])
        assert status == 1 and "grey_n.png" in capsys.readouterr().err
        outs[jobs] = {p.name: p.read_bytes() for p in out.iterdir()}
    assert sorted(outs["1"]) == ["ball0_n_shape.png", "ball1_n_shape.png"] and outs["1"] == outs["2"]
    assert sorted(p.name for p in (tmp_path / "prev").iterdir()) == ["ball0_n_preview.png", "ball1_n_preview.png"]
    assert normal2shapemap([str(tmp_path / "ball0_n.png"), "-o", str(tmp_path / "one.png"), "--quiet"]) == 0
    assert (tmp_path / "one.png").read_bytes() == outs["1"]["ball0_n_shape.png"]


def test_sketch2shapemap_batch_takes_svg_and_raster_from_a_folder(tmp_path, capsys):
    from shapemaps.tools.sketch2shapemap import main as sketch2shapemap

    drawings = tmp_path / "drawings"
    drawings.mkdir()
    v, u = np.mgrid[0:40, 0:40]
    render.write_image(drawings / "disk.png", ((u - 20) ** 2 + (v - 20) ** 2 > 12**2).astype(np.float32))
    (drawings / "ring.svg").write_text('<svg xmlns="http://www.w3.org/2000/svg" width="40" height="40">'
                                       '<circle cx="20" cy="20" r="14" fill="black"/></svg>')
    render.write_image(drawings / "blank.png", np.ones((40, 40), np.float32))  # nothing drawn
    (drawings / "notes.txt").write_text("not an input")
    status = sketch2shapemap([str(drawings), "-o", str(tmp_path / "maps"), "--jobs", "2", "-q"])
    assert status == 1
    err = capsys.readouterr().err
    assert "blank.png" in err and "1 of 3 inputs failed" in err
    assert sorted(p.name for p in (tmp_path / "maps").iterdir()) == ["disk_shape.png", "ring_shape.png"]
    sm = render.read_shapemap(tmp_path / "maps" / "disk_shape.png")
    assert sm.c.sum() == pytest.approx(np.pi * 12**2, rel=0.1)  # the disk's area, coverage-weighted


def test_mesh2shapemap_batch(tmp_path, capsys):
    import trimesh

    from shapemaps.tools.mesh2shapemap import main as mesh2shapemap

    meshes = tmp_path / "meshes"
    meshes.mkdir()
    trimesh.creation.icosphere(3).export(meshes / "ball.ply")
    trimesh.creation.box().export(meshes / "box.obj")
    (meshes / "bad.stl").write_text("solid nothing\nendsolid nothing\n")  # no triangles
    (meshes / "ball.mtl").write_text("")  # not a mesh: left out
    status = mesh2shapemap([str(meshes), "-o", str(tmp_path / "maps"), "--size", "32", "--jobs", "2", "-q"])
    assert status == 1 and "bad.stl" in capsys.readouterr().err
    assert sorted(p.name for p in (tmp_path / "maps").iterdir()) == ["ball_shape.png", "box_shape.png"]
    assert mesh2shapemap([str(meshes / "ball.ply"), "-o", str(tmp_path / "one.png"), "--size", "32", "-q"]) == 0
    assert (tmp_path / "one.png").read_bytes() == (tmp_path / "maps" / "ball_shape.png").read_bytes()


def die_on_crash(args):
    """A toy tool whose process dies on one input, as a segfault in a native library would."""
    if "crash" in Path(args.input).read_text():
        os._exit(3)
    Path(args.output).write_text("ok")
    return 0


def test_a_worker_that_dies_fails_its_inputs_not_the_batch(tmp_path, capsys):
    import argparse

    (tmp_path / "a.txt").write_text("crash")
    (tmp_path / "b.txt").write_text("fine")
    parser = argparse.ArgumentParser(prog="toy")
    parser.add_argument("input", nargs="+")
    parser.add_argument("-o", "--output")
    batch.add_batch_args(parser)
    args = parser.parse_args([str(tmp_path / "a.txt"), str(tmp_path / "b.txt"), "-o", str(tmp_path / "o"),
                              "--jobs", "2"])
    # exit status 1 and the input named, not a traceback; a dead worker breaks the whole pool, so the
    # inputs not finished by then fail with it (b.txt may or may not have been done first)
    assert batch.run_batch(args, die_on_crash, "_x", extensions=None) == 1
    assert "a.txt: its worker process died" in capsys.readouterr().err


def test_photo2shapemap_batch_with_mask_folder(tmp_path, capsys):
    from shapemaps.tools.photo2shapemap import main as photo2shapemap

    v, u = np.mgrid[0:48, 0:48].astype(np.float32)
    for k in range(2):  # a ball lit by red from the right and green from above (each filling a
        x, y = (u - 24 - k) / 16, (24 - v) / 16  # half-space: linear (1 + n) / 2), on a flat blue backdrop
        inside = (x**2 + y**2 < 1)[..., None]
        lit = render.linear_to_srgb(np.dstack([(1 + x) / 2, (1 + y) / 2, np.zeros_like(x)]))
        photo = np.where(inside, lit, [0.1, 0.2, 0.9])
        render.write_image(tmp_path / f"ball{k}.png", photo.astype(np.float32))
    (tmp_path / "cut.png").write_bytes(b"\x89PNG\r\n\x1a\n truncated")
    outs = {}
    for jobs in ("1", "2"):
        out = tmp_path / f"maps{jobs}"
        status = photo2shapemap([str(tmp_path / "*.png"), "-o", str(out), "--save-mask", str(tmp_path / "masks"),
                                 "--jobs", jobs, "--quiet"])
        assert status == 1 and "cut.png" in capsys.readouterr().err
        outs[jobs] = {p.name: p.read_bytes() for p in out.iterdir()}
    assert sorted(outs["1"]) == ["ball0_shape.png", "ball1_shape.png"] and outs["1"] == outs["2"]
    assert sorted(p.name for p in (tmp_path / "masks").iterdir()) == ["ball0_mask.png", "ball1_mask.png"]
    mask = render.read_image(tmp_path / "masks" / "ball0_mask.png")[..., 0]
    assert mask.sum() == pytest.approx(np.pi * 16**2, rel=0.15)  # the ball's area


def test_relative_file_options_reach_workers_as_absolute_paths(scene, monkeypatch):
    import argparse

    monkeypatch.chdir(scene)
    ns = argparse.Namespace(shape=["shots/bottle0.png", "shots/bottle1.png"], environment="env.png",
                            thickness="inflate", a="0.5", output="out", jobs=2, dask=None, quiet=False)
    runs = batch.plan_batch(ns, "_comp", input="shape")
    for name, run in runs:
        assert run.environment == str(scene / "env.png") and run.shape == str(scene / name)
        assert (run.thickness, run.a, run.jobs, run.quiet) == ("inflate", "0.5", 1, True)
