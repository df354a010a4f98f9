"""mesh2shapemap's command line, run in-process."""

import numpy as np
import pytest
import trimesh

import shapemaps.render as render
from shapemaps.tools.mesh2shapemap import main, parse_size
from shapemaps.tools.preview import preview
from test_mesh import open_cup


@pytest.fixture
def sphere_ply(tmp_path):
    path = tmp_path / "ball.ply"
    trimesh.creation.icosphere(4).export(path)
    return path


def test_writes_a_16_bit_map_like_the_library(sphere_ply, tmp_path):
    from shapemaps.authoring.mesh import mesh_to_shapemap

    out = tmp_path / "ball.png"
    assert main([str(sphere_ply), "-o", str(out), "--size", "64x48", "--view", "left", "-q"]) == 0
    assert render.image_bits(out) == 16
    sm = render.read_shapemap(out)
    ref = mesh_to_shapemap(sphere_ply, size=(64, 48), view="left")
    assert sm.shape == (48, 64)
    assert np.abs(sm.data - ref.data).max() <= 0.5 / 32767 + 1e-6  # half a 16-bit code


def test_rotate_extent_and_thickness_flags(sphere_ply, tmp_path):
    out = tmp_path / "b.npy"
    assert main([str(sphere_ply), "-o", str(out), "--size", "32", "--rotate", "10,20,30",
                 "--extent=-2,2,-2,2", "--thickness-scale", "4", "--samples", "1", "-q"]) == 0
    sm = render.read_shapemap(out)
    # the unit ball fills half the 4-unit frame; its 2-unit diameter is half of L = 4
    assert sm.d.max() == pytest.approx(0.5, abs=0.01)
    assert sm.c.sum() == pytest.approx(np.pi * 8**2, rel=0.05)


def test_open_mesh_warns_on_stderr(tmp_path, capsys):
    path = tmp_path / "cup.stl"
    open_cup().export(path)
    out = tmp_path / "cup.png"
    assert main([str(path), "-o", str(out), "--size", "32"]) == 0
    err = capsys.readouterr().err
    assert "warning:" in err and "not watertight" in err and "% of covered pixels" in err
    assert np.isfinite(render.read_shapemap(out).data).all()


def test_preview_is_a_composite_over_the_shipped_background(sphere_ply, tmp_path):
    out, prev = tmp_path / "m.png", tmp_path / "p.png"
    assert main([str(sphere_ply), "-o", str(out), "--size", "64", "--preview", str(prev), "-q"]) == 0
    img = render.read_image(prev)
    assert img.shape == (64, 64, 3)
    sm = render.read_shapemap(out)
    assert np.abs(img - preview(sm)).max() <= 1 / 255 + 1e-6  # 8-bit PNG of the same
    # outside the object the preview is the shipped background, scaled to cover the map
    # (640x427 -> 96x64) and centre-cropped to 64x64
    import cv2

    bg = cv2.resize(render.default_background(), (96, 64), interpolation=cv2.INTER_AREA)[:, 16:80]
    out_px = sm.c == 0
    assert out_px.sum() > 500
    assert np.abs(img - bg)[out_px].max() <= 1 / 255 + 1e-6
    assert np.abs(img - bg)[sm.c == 1].mean() > 0.02  # and the ball does refract


def _bad(tmp_path, name, content):
    path = tmp_path / name
    path.write_bytes(content) if isinstance(content, bytes) else path.write_text(content)
    return path


@pytest.mark.parametrize("make, extra, needle", [
    (lambda p: _bad(p, "empty.obj", ""), [], "no triangle mesh"),
    (lambda p: _bad(p, "junk.stl", b"\x00\x01junk"), [], "cannot read|no triangle mesh"),
    (lambda p: _bad(p, "mesh.foo", "v 0 0 0\n"), [], "unknown mesh format"),
    (lambda p: _bad(p, "nan.obj", "v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n"), [], "NaN or infinite"),
    (lambda p: _bad(p, "edge.obj", "v 0 0 0\nv 1 0 0\nv 0 0 1\nf 1 2 3\n"), [], "zero area"),
    (lambda p: p / "missing.ply", [], "no such file"),
    (lambda p: _bad(p, "ok.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"), ["--size", "0"], "--size"),
    (lambda p: _bad(p, "ok.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"), ["--rotate", "1,2"], "--rotate"),
    (lambda p: _bad(p, "ok.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"), ["--samples", "x"], "samples"),
    (lambda p: _bad(p, "ok.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"), ["--extent", "1,2,3"], "--extent"),
])
def test_bad_input_is_one_line_exit_2_nothing_written(tmp_path, capsys, make, extra, needle):
    import re

    src = make(tmp_path)
    out, prev = tmp_path / "out.png", tmp_path / "prev.png"
    code = main([str(src), "-o", str(out), "--preview", str(prev), "-q", *extra])
    assert code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("mesh2shapemap: error:") and re.search(needle, err)
    assert not out.exists() and not prev.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ([src.name] if src.exists() else [])


def test_refuses_to_overwrite_its_input(sphere_ply, capsys):
    code = main([str(sphere_ply), "-o", str(sphere_ply)])
    assert code == 2 and "refusing to overwrite" in capsys.readouterr().err


def test_parse_size():
    assert parse_size("512") == (512, 512)
    assert parse_size("640x480") == (640, 480)


def test_help_lists_every_flag(capsys):
    assert main(["--help"]) == 0
    text = capsys.readouterr().out
    for flag in ("--size", "--view", "--rotate", "--margin", "--extent", "--samples", "--thickness",
                 "--thickness-scale", "--flat", "--crease", "--backend", "--bits", "--preview", "--quiet"):
        assert flag in text
    assert "mesh2shapemap samples/meshes/wine_bottle.glb" in text


def test_shipped_samples_are_reproducible(tmp_path):
    from pathlib import Path

    here = Path(__file__).resolve().parent.parent / "samples" / "meshes"
    out = tmp_path / "bottle.png"
    # the generator's settings (make_samples.py): 256x512, 3x3 samples, 16-bit
    assert main([str(here / "wine_bottle.glb"), "-o", str(out), "--size", "256x512", "--samples", "3",
                 "-q"]) == 0
    ours, shipped = render.read_shapemap(out), render.read_shapemap(here / "wine_bottle_shape.png")
    assert np.abs(ours.data - shipped.data).max() <= 1 / 32767
