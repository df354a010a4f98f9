"""sketch2shapemap CLI, run in-process: outputs, reports, and bad input (exit 2, nothing written)."""

import re

import numpy as np
import pytest
from numpy.testing import assert_allclose

import shapemaps.render as render
from shapemaps.tools.sketch2shapemap import main
from shapemaps.authoring.sketch import read_sketch, sketch_to_shapemap

HALF_CODE = 0.5 / 32767 + 1e-7


def disk_rgba(n=96, radius=36.0):
    yy, xx = np.mgrid[:n, :n] + 0.5 - n / 2
    a = np.clip(radius - np.hypot(xx, yy) + 0.5, 0, 1).astype(np.float32)
    rgba = np.zeros((n, n, 4), np.float32)
    rgba[:, :, :3] = 0.2
    rgba[:, :, 3] = a
    return rgba


def run_bad(argv, capsys):
    code = main(argv)
    assert code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    return err


def test_silhouette_to_16_bit_map_and_report(tmp_path, capsys):
    src = tmp_path / "disk.png"
    render.write_image(src, disk_rgba())
    out = tmp_path / "map.png"
    assert main([str(src), "-o", str(out)]) == 0
    assert "filled silhouette, alpha (auto-detected)" in capsys.readouterr().err
    assert render.image_bits(out) == 16
    back = render.read_shapemap(out)
    lib = sketch_to_shapemap(read_sketch(src))
    assert_allclose(back.data, lib.data, atol=HALF_CODE, rtol=0)
    assert back.d.max() == pytest.approx(1.0, abs=1e-4)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["disk.png", "map.png"]


def test_flags_reach_the_library(tmp_path, capsys):
    src = tmp_path / "disk.png"
    render.write_image(src, disk_rgba())
    out = tmp_path / "map.npy"
    assert main([str(src), "-o", str(out), "--thickness", "flat", "0.25", "--edge-strength", "0.5",
                 "-q"]) == 0
    assert capsys.readouterr().err == ""
    sm = render.read_shapemap(out)
    assert set(np.unique(sm.d[sm.c > 0])) == {np.float32(0.25)}
    assert np.hypot(sm.x, sm.y).max() == pytest.approx(0.5, abs=0.02)
    out8 = tmp_path / "map8.png"
    assert main([str(src), "-o", str(out8), "--gamma", "1", "--max-thickness", "0.5", "--bits", "8", "-q"]) == 0
    sm8 = render.read_shapemap(out8)
    assert render.image_bits(out8) == 8
    assert sm8.d.max() == pytest.approx(0.5, abs=1 / 255)


def test_svg_with_size_margin_and_creases(tmp_path, capsys):
    svg = tmp_path / "ring.svg"
    svg.write_text('<svg xmlns="http://www.w3.org/2000/svg" width="100" height="100" viewBox="0 0 10 10">'
                   '<path fill-rule="evenodd" d="M1 5 A4 4 0 1 0 9 5 A4 4 0 1 0 1 5 Z M3 5 A2 2 0 1 0 7 5 '
                   'A2 2 0 1 0 3 5 Z"/></svg>')
    creases = tmp_path / "cut.svg"
    creases.write_text('<svg xmlns="http://www.w3.org/2000/svg" width="100" height="100" viewBox="0 0 10 10">'
                       '<path d="M 5 0 L 5 10" fill="none" stroke="black"/></svg>')
    out = tmp_path / "ring.png"
    assert main([str(svg), "-o", str(out), "--size", "120", "--margin", "10", "--creases", str(creases),
                 "--crease-sign", "-1"]) == 0
    assert "SVG, 1 filled element(s), fill rule evenodd" in capsys.readouterr().err
    sm = render.read_shapemap(out)
    assert sm.shape == (120, 120)
    assert sm.c[55:65, 55:65].max() == 0  # the hole (radius 2 of 10 → 20 px) is empty
    # valley crease down the middle (column 60): the upper band's normals point at it
    assert sm.x[30, 57] > 0.8 and sm.x[30, 62] < -0.8


def test_preview_is_a_composite_over_the_shipped_background(tmp_path):
    src = tmp_path / "disk.png"
    render.write_image(src, disk_rgba())
    out, prev = tmp_path / "map.png", tmp_path / "prev.png"
    assert main([str(src), "-o", str(out), "--preview", str(prev), "-q"]) == 0
    image = render.read_image(prev)
    sm = render.read_shapemap(out)
    assert image.shape == sm.shape + (3,)
    # outside the disk it is the shipped background, scaled to cover the map (640x427 ->
    # 144x96) and centre-cropped to 96x96 (8-bit); through the disk it is refracted
    import cv2

    bg = cv2.resize(render.default_background(), (144, 96), interpolation=cv2.INTER_AREA)[:, 24:120]
    assert np.abs(image - bg)[sm.c == 0].max() <= 1 / 255 + 1e-6
    assert np.abs(image - bg)[sm.c == 1].mean() > 0.02


def test_open_outline_says_where_and_writes_nothing(tmp_path, capsys):
    img = np.ones((120, 120), np.float32)
    yy, xx = np.mgrid[:120, :120] + 0.5 - 60
    r = np.hypot(xx, yy)
    ring = (np.abs(r - 40) < 1.5) & ~((xx > 30) & (np.abs(yy) < 4))  # a circle with an 8 px cut at the right
    img[ring] = 0
    src = tmp_path / "open.png"
    render.write_image(src, img)
    out = tmp_path / "map.png"
    err = run_bad([str(src), "-o", str(out)], capsys)
    assert "enclose no region" in err and "--close-gaps" in err and "x=9" in err
    assert not out.exists()
    assert main([str(src), "-o", str(out), "--close-gaps", "12", "-q"]) == 0
    assert render.read_shapemap(out).d.max() == pytest.approx(1.0, abs=1e-3)


@pytest.mark.parametrize("name, text, message", [
    ("empty.svg", '<svg xmlns="http://www.w3.org/2000/svg" width="10" height="10"></svg>', "no shapes"),
    ("open.svg", '<svg xmlns="http://www.w3.org/2000/svg" width="10" height="10">'
                 '<path d="M1 1 L 9 9 L 9 1"/><polyline points="1,5 5,5"/></svg>', "only open paths"),
    ("broken.svg", "<svg xmlns=", "cannot read SVG"),
    ("garbage.png", "not an image at all", "(cannot read image|not an image)"),
])
def test_bad_files_fail_in_one_line(tmp_path, capsys, name, text, message):
    src = tmp_path / name
    src.write_text(text)
    out = tmp_path / "map.png"
    err = run_bad([str(src), "-o", str(out)], capsys)
    assert re.search(message, err)
    assert not out.exists()


def test_missing_file_overwrite_and_bad_flags(tmp_path, capsys):
    out = tmp_path / "map.png"
    assert "no such file" in run_bad([str(tmp_path / "nope.png"), "-o", str(out)], capsys)
    src = tmp_path / "disk.png"
    render.write_image(src, disk_rgba())
    assert "refusing to overwrite" in run_bad([str(src), "-o", str(src)], capsys)
    assert "--thickness" in run_bad([str(src), "-o", str(out), "--thickness", "flat"], capsys)
    assert "SVG input only" in run_bad([str(src), "-o", str(out), "--size", "64"], capsys)
    assert "invalid choice" in run_bad([str(src), "-o", str(out), "--mode", "paint"], capsys)
    assert not out.exists()


def test_help_lists_every_flag(capsys):
    code = main(["--help"])
    assert code == 0
    text = capsys.readouterr().out
    for flag in ["--mode", "--invert", "--close-gaps", "--size", "--margin", "--fill-rule", "--edge-strength",
                 "--thickness", "--gamma", "--max-thickness", "--creases", "--crease-sign", "--bits",
                 "--preview", "--solver", "--quiet", "examples:"]:
        assert flag in text
