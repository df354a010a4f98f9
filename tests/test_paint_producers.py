"""Every shape-map producer reads a layered file (.ora/.psd): the layer by role or --layer, else the merged image.

The oracle is the same producer run on the layer given as a separate, canvas-size PNG: the outputs must be
the same bytes. The paintings imitate Krita: layers cropped to their painted pixels, names in any case.
"""

import numpy as np
import pytest

import shapemaps.render as render
from shapemaps.tools import normal2shapemap, photo2shapemap, sketch2shapemap
from shapemaps.tools.paintfiles import Layer, write_ora, write_psd

H, W = 48, 64


def disk(cx=30, cy=22, r=14):
    v, u = np.mgrid[0:H, 0:W].astype(np.float32)
    nx, ny = (u + 0.5 - cx) / r, (cy - v - 0.5) / r
    inside = nx**2 + ny**2 < 1
    return nx, ny, inside


def crop(codes):
    rows, cols = np.nonzero(codes[..., 3])
    r0, c0 = rows.min(), cols.min()
    return codes[r0:rows.max() + 1, c0:cols.max() + 1], int(c0), int(r0)


def as_layer(name, codes, **kw):
    cropped, x, y = crop(codes)
    return Layer(name, cropped, x, y, **kw)


def sketch_codes():
    _, _, inside = disk()
    codes = np.zeros((H, W, 4), np.uint8)
    codes[inside] = (20, 20, 20, 255)
    return codes


def normal_codes():
    nx, ny, inside = disk()
    nz = np.sqrt(np.clip(1 - nx**2 - ny**2, 0, 1))
    codes = np.zeros((H, W, 4), np.uint16)
    rgb = np.rint((np.dstack([nx, ny, nz]) * 0.5 + 0.5) * 65535)
    codes[inside, :3], codes[inside, 3] = rgb[inside], 65535
    return codes


def photo_codes():
    nx, ny, inside = disk()
    codes = np.full((H, W, 4), 255, np.uint8)
    codes[..., :3] = (10, 10, 60)  # a dark blue backdrop
    codes[inside, 0] = np.rint(np.clip(nx[inside], 0, 1) ** 0.45 * 240 + 10)
    codes[inside, 1] = np.rint(np.clip(ny[inside], 0, 1) ** 0.45 * 240 + 10)
    codes[inside, 2] = 10
    return codes


def mask_codes():
    _, _, inside = disk()
    codes = np.zeros((H, W, 4), np.uint8)
    codes[inside] = 255
    return codes


def png(path, codes):
    render.write_image(path, codes / np.float32(np.iinfo(codes.dtype).max), bits=8 * codes.itemsize)
    return str(path)


@pytest.mark.parametrize("suffix", [".ora", ".psd"])
def test_sketch_normal_and_photo_read_their_layer_of_a_painting(tmp_path, suffix):
    noise = np.zeros((H, W, 4), np.uint8)
    noise[2:10, 40:60] = 200
    cases = [
        (sketch2shapemap, "Sketch", sketch_codes(), []),
        (normal2shapemap, "NORMAL MAP", normal_codes(), []),
        (photo2shapemap, "photo", photo_codes(), ["--feather", "0"]),
    ]
    for tool, role, codes, flags in cases:
        bits = 8 * codes.itemsize
        layers = [Layer("notes", noise, visible=False), as_layer(role, codes, visible=False)]
        if tool is photo2shapemap:
            layers.append(as_layer("Mask", mask_codes()))
        painting = tmp_path / f"{tool.__name__.split('.')[-1]}{suffix}"
        if suffix == ".ora":
            write_ora(painting, layers, size=(W, H), bits=bits)
        else:
            write_psd(painting, [Layer(lay.name, lay.image.astype(codes.dtype) * (257 if bits == 16 and
                                 lay.image.dtype == np.uint8 else 1), lay.x, lay.y, visible=lay.visible)
                                 for lay in layers], size=(W, H), bits=bits)
        separate = [png(tmp_path / "layer.png", codes)]
        if tool is photo2shapemap:
            separate += ["--mask", png(tmp_path / "mask.png", mask_codes())]
        out, want = tmp_path / "out.png", tmp_path / "want.png"
        assert tool.main([str(painting), "-o", str(out), "-q", *flags]) == 0, tool
        assert tool.main([*separate, "-o", str(want), "-q", *flags]) == 0, tool
        assert out.read_bytes() == want.read_bytes(), tool
        # --layer picks a layer by name, in any case
        assert tool.main([str(painting), "--layer", role.swapcase(), "-o", str(out), "-q", *flags]) == 0
        assert out.read_bytes() == want.read_bytes(), tool


def test_without_a_role_layer_the_merged_image_is_read(tmp_path):
    ora = tmp_path / "drawing.ora"
    write_ora(ora, [as_layer("Layer 2", sketch_codes()), Layer("Layer 1", np.full((H, W, 3), 255, np.uint8))])
    flat = sketch_codes()
    flat[flat[..., 3] == 0] = 255  # the drawing over white paper
    assert sketch2shapemap.main([str(ora), "-o", str(tmp_path / "out.png"), "-q"]) == 0
    assert sketch2shapemap.main([png(tmp_path / "flat.png", flat[..., :3]), "-o", str(tmp_path / "want.png"),
                                 "-q"]) == 0
    assert (tmp_path / "out.png").read_bytes() == (tmp_path / "want.png").read_bytes()


def test_layer_errors_are_one_line(tmp_path, capsys):
    ora = tmp_path / "drawing.ora"
    write_ora(ora, [as_layer("ink", sketch_codes())], size=(W, H))
    assert sketch2shapemap.main([str(ora), "--layer", "pencil", "-o", str(tmp_path / "o.png"), "-q"]) == 2
    err = capsys.readouterr().err
    assert "no such layer" in err and "'ink'" in err and err.count("\n") == 1
    plain = png(tmp_path / "s.png", sketch_codes())
    assert normal2shapemap.main([plain, "--layer", "ink", "-o", str(tmp_path / "o.png"), "-q"]) == 2
    assert "--layer applies to .ora/.psd" in capsys.readouterr().err
    (tmp_path / "art.kra").write_bytes(b"PK")
    assert photo2shapemap.main([str(tmp_path / "art.kra"), "-o", str(tmp_path / "o.png"), "-q"]) == 2
    assert ".ora" in capsys.readouterr().err
    assert not (tmp_path / "o.png").exists()


def test_a_folder_batch_takes_only_what_the_producer_reads(tmp_path):
    folder = tmp_path / "in"
    folder.mkdir()
    png(folder / "a.png", sketch_codes())
    write_ora(folder / "b.ora", [as_layer("sketch", sketch_codes())], size=(W, H))
    np.savez(folder / "c.npz", shapemap=np.zeros((4, 4, 4), np.float32))  # a shape map, not a sketch
    (folder / "b.toml").write_text("a = 1\n")
    (folder / "d.kra").write_bytes(b"PK")
    assert sketch2shapemap.main([str(folder), "-o", str(tmp_path / "out"), "-q"]) == 0
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["a_shape.png", "b_shape.png"]
    assert (tmp_path / "out" / "a_shape.png").read_bytes() == (tmp_path / "out" / "b_shape.png").read_bytes()
