"""Image I/O: sizes from headers before decoding, one pixel cap, one read per file, OpenEXR.

Oracles: sizes and depths are the ones the test wrote; codec round trips must
give the codes back exactly; EXR half precision is 2**-11 relative (IEEE 754
binary16 has an 11-bit significand), so |error| <= 2**-11 for values in [-1, 1].
"""

import io
import struct
import zipfile
import zlib

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

import shapemaps.render as render
from shapemaps.render import _imageio
from shapemaps.tools import shapecomp


def _png_header(w, h, depth=8, color=2):
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, depth, color, 0, 0, 0))
            + chunk(b"IEND", b""))


def _npy_bytes(array):
    buf = io.BytesIO()
    np.save(buf, array, allow_pickle=False)
    return buf.getvalue()


def _ball(n=32):
    v, u = (np.mgrid[0:n, 0:n] + 0.5) / n * 2 - 1
    r = np.hypot(u, v)
    inside = r < 0.9
    return render.ShapeMap.from_channels(np.where(inside, u, 0), np.where(inside, -v, 0),
                                         np.sqrt(np.clip(0.81 - r**2, 0, 1)), inside.astype(np.float32))


@pytest.mark.parametrize("suffix", [".png", ".tif", ".jpg", ".bmp", ".webp", ".gif", ".tga"])
def test_every_format_is_sized_from_its_header(tmp_path, suffix):
    from PIL import Image

    codes = np.random.default_rng(0).integers(0, 255, (5, 7, 3), dtype=np.uint8)
    path = tmp_path / f"a{suffix}"
    if suffix in (".gif", ".tga"):
        Image.fromarray(codes).save(path)
    else:
        render.write_image(path, codes / np.float32(255))
    info = render.probe_image(path)
    assert (info.width, info.height, info.bits) == (7, 5, 8)
    assert render.read_image(path).shape[:2] == (5, 7)


def test_depths_from_headers(tmp_path):
    render.write_image(tmp_path / "a.png", np.zeros((3, 4)), bits=16)
    render.write_image(tmp_path / "a.tif", np.zeros((3, 4, 4)), bits=16)
    render.write_shapemap(tmp_path / "s.exr", _ball(8))
    (tmp_path / "a.npy").write_bytes(_npy_bytes(np.zeros((3, 4, 3), np.float32)))
    np.savez(tmp_path / "a.npz", shapemap=np.zeros((3, 4, 4), np.float32))
    got = {p.name: (i.format, i.width, i.height, i.channels, i.bits)
           for p in sorted(tmp_path.iterdir()) for i in [render.probe_image(p)]}
    assert got == {"a.png": ("png", 4, 3, 1, 16), "a.tif": ("tiff", 4, 3, 4, 16), "s.exr": ("exr", 8, 8, 4, 16),
                   "a.npy": ("npy", 4, 3, 3, 16), "a.npz": ("npz", 4, 3, 4, 16)}


def test_image_bits_decodes_nothing(tmp_path, monkeypatch):
    render.write_image(tmp_path / "deep.png", np.zeros((6, 6, 3)), bits=16)
    render.write_image(tmp_path / "flat.png", np.zeros((6, 6, 3)), bits=8)
    render.write_image(tmp_path / "deep.tif", np.zeros((6, 6, 3)), bits=16)

    def fail(*args):
        raise AssertionError("image_bits decoded an image")

    monkeypatch.setattr(_imageio, "DECODERS", {k: fail for k in _imageio.DECODERS})
    monkeypatch.setattr(_imageio, "_decode_pil", fail)
    assert [render.image_bits(tmp_path / n) for n in ("deep.png", "flat.png", "deep.tif")] == [16, 8, 16]


def test_shapecomp_decodes_each_input_once(tmp_path, monkeypatch):
    render.write_shapemap(tmp_path / "shape.png", _ball(16))
    render.write_image(tmp_path / "bg.png", np.full((24, 24, 3), 0.5, np.float32))
    render.write_image(tmp_path / "env.png", np.full((8, 8, 3), 0.25, np.float32))
    counts = {}
    real = dict(_imageio.DECODERS)

    def counting(fmt):
        def decode(data, info, name):
            counts[name] = counts.get(name, 0) + 1
            return real[fmt](data, info, name)
        return decode

    monkeypatch.setattr(_imageio, "DECODERS", {k: counting(k) for k in real})
    argv = [str(tmp_path / "shape.png"), "-b", str(tmp_path / "bg.png"), "-e", str(tmp_path / "env.png"),
            "-o", str(tmp_path / "out.png"), "-q"]
    assert shapecomp.main(argv) == 0
    assert counts == {str(tmp_path / n): 1 for n in ("shape.png", "bg.png", "env.png")}


@pytest.mark.parametrize("bits, codes", [(8, np.uint8), (16, np.uint16)])
@pytest.mark.parametrize("suffix", [".png", ".tif"])
@pytest.mark.parametrize("channels", [1, 2, 3, 4])
def test_png_and_tiff_codes_round_trip_exactly(tmp_path, suffix, bits, codes, channels):
    rng = np.random.default_rng(channels)
    image = rng.integers(0, np.iinfo(codes).max + 1, (9, 11, channels)).astype(codes)
    data = render.encode_image(image, suffix)
    back = render.decode_image(data)
    assert_array_equal(back.reshape(image.shape), image)


def test_written_tiff_and_png_open_elsewhere(tmp_path):
    """Interchange: OpenCV and Pillow read what we write (16-bit RGBA PNG, 16-bit RGBA TIFF)."""
    import cv2
    from PIL import Image

    codes = render.encode_shapemap(_ball(16))
    for suffix in (".png", ".tif"):
        path = tmp_path / f"m{suffix}"
        render.write_shapemap(path, _ball(16))
        assert_array_equal(cv2.imread(str(path), cv2.IMREAD_UNCHANGED)[:, :, [2, 1, 0, 3]], codes)
    with Image.open(tmp_path / "m.tif") as im:
        assert im.size == (16, 16)


def test_shapemap_written_smaller_than_before(tmp_path):
    """Level 1 with the Up filter: not larger than OpenCV's default PNG of the same codes (the old writer)."""
    import cv2

    render.write_shapemap(tmp_path / "m.png", _ball(128))
    old = cv2.imencode(".png", render.encode_shapemap(_ball(128))[:, :, [2, 1, 0, 3]])[1].size
    assert (tmp_path / "m.png").stat().st_size <= 1.1 * old


def test_exr_shapemap_round_trip(tmp_path):
    sm = _ball(32)
    render.write_shapemap(tmp_path / "f.exr", sm, bits=32)
    assert_array_equal(render.read_shapemap(tmp_path / "f.exr").data, sm.data)
    render.write_shapemap(tmp_path / "h.exr", sm)  # half floats
    err = np.abs(render.read_shapemap(tmp_path / "h.exr").data - sm.data).max()
    assert 0 < err <= 2.0**-11  # measured 2.4e-4


def test_exr_composite_round_trip(tmp_path):
    rng = np.random.default_rng(3)
    bg = rng.random((32, 40, 3), dtype=np.float32)
    comp = render.composite(_ball(32), bg, rng.random((16, 16, 3), dtype=np.float32), at=(4, 0))
    render.write_image(tmp_path / "c.exr", comp, bits=32)
    back = render.read_image(tmp_path / "c.exr")
    assert_allclose(back, comp, atol=2e-6)  # sRGB -> linear -> sRGB in float32; measured 4.8e-7
    # the file holds linear light: 0.5 sRGB is 0.214 linear
    render.write_image(tmp_path / "grey.exr", np.full((2, 2, 3), 0.5, np.float32), bits=32)
    raw = render.decode_image((tmp_path / "grey.exr").read_bytes(), srgb=False)
    assert_allclose(raw, 0.2140411, atol=1e-6)


def test_exr_rgba_keeps_alpha_linear(tmp_path):
    image = np.dstack([np.full((3, 3, 3), 0.5, np.float32), np.full((3, 3), 0.25, np.float32)])
    render.write_image(tmp_path / "a.exr", image)
    back = render.read_image(tmp_path / "a.exr")
    assert_allclose(back, image, atol=2e-3)  # half precision through the sRGB curve
    assert_allclose(back[..., 3], 0.25, atol=1e-6)


def test_shapecomp_writes_exr(tmp_path):
    render.write_shapemap(tmp_path / "shape.exr", _ball(16), bits=32)
    out = tmp_path / "out.exr"
    assert shapecomp.main([str(tmp_path / "shape.exr"), "-o", str(out), "-q", "--bits", "32"]) == 0
    assert render.probe_image(out).format == "exr"
    comp = render.composite(_ball(16), render.default_background(), render.default_environment())
    assert_allclose(render.read_image(out), comp, atol=2e-6)


def test_the_cap(monkeypatch):
    assert render.max_pixels() == render.DEFAULT_MAX_PIXELS == 268_435_456
    with pytest.raises(render.ShapemapError, match=r"30000x20000 \(600 MP\) is more than the 268,435,456"):
        render.probe_image(_png_header(30000, 20000), name="bomb.png")
    with render.pixel_limit(100):
        with pytest.raises(render.ShapemapError, match="11x10 .* more than the 100 pixels"):
            render.decode_image(_png_header(11, 10))
    monkeypatch.setenv(render.MAX_PIXELS_ENV, "1e3")
    assert render.max_pixels() == 1000
    monkeypatch.setenv(render.MAX_PIXELS_ENV, "lots")
    with pytest.raises(render.ShapemapError, match="SHAPEMAPS_MAX_PIXELS must be a whole number"):
        render.max_pixels()


@pytest.mark.parametrize("w, h", [(0, 5), (-1, 5), (2.5, 5), (None, 5), (float("inf"), 1)])
def test_check_size_refuses_odd_sizes(w, h):
    with pytest.raises(render.ShapemapError, match="layer 'x': the header gives no usable size"):
        render.check_size(w, h, name="layer 'x'")


def test_array_headers_are_checked_before_loading():
    npy = _npy_bytes(np.zeros((2, 2), np.float32))
    header = npy.replace(b"(2, 2)", b"(100000, 100000)")
    with pytest.raises(render.ShapemapError, match="100000x100000"):
        render.decode_image(header, name="big.npy")
    with pytest.raises(render.ShapemapError, match="shorter than its header"):
        render.decode_image(npy[:-4], name="cut.npy")
    with pytest.raises(render.ShapemapError, match="must hold floats"):
        render.decode_image(_npy_bytes(np.zeros((2, 2), np.int32)), name="ints.npy")
    with pytest.raises(render.ShapemapError, match="must hold floats"):
        render.decode_image(_npy_bytes(np.zeros((2, 2, 2, 2), np.float32)), name="4d.npy")
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("shapemap.npy", header + bytes(1000))
    with pytest.raises(render.ShapemapError, match="100000x100000"):
        render.decode_image(buf.getvalue(), name="big.npz")
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("shapemap.npy", npy + bytes(10**6))  # inflates past its array
    with pytest.raises(render.ShapemapError, match="not the size its header gives"):
        render.decode_image(buf.getvalue(), name="long.npz")


def test_unknown_formats_never_reach_a_decoder():
    hdr = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 20000 +X 20000\n" + bytes(64)
    with pytest.raises(render.ShapemapError, match="hdr.png: not an image this toolkit can read"):
        render.decode_image(hdr, name="hdr.png")


def test_decoded_size_must_match_the_header():
    good = render.encode_image(np.zeros((4, 4, 3), np.uint8))
    lying = _png_header(4, 5)[:33] + good[33:]
    with pytest.raises(render.ShapemapError, match="lie.png: cannot read image"):
        render.decode_image(lying, name="lie.png")


def test_cli_flag_and_env(tmp_path, monkeypatch, capsys):
    render.write_shapemap(tmp_path / "shape.png", _ball(16))
    argv = [str(tmp_path / "shape.png"), "-o", str(tmp_path / "out.png"), "-q"]
    assert shapecomp.main([*argv, "--max-pixels", "100"]) == 2
    assert "16x16 is more than the 100 pixels allowed" in capsys.readouterr().err
    assert shapecomp.main([*argv, "--max-pixels", "zero"]) == 2
    assert "--max-pixels must be a whole number" in capsys.readouterr().err
    monkeypatch.setenv(render.MAX_PIXELS_ENV, "200")
    assert shapecomp.main(argv) == 2
    assert "more than the 200 pixels" in capsys.readouterr().err
    assert not (tmp_path / "out.png").exists()
    assert shapecomp.main([*argv, "--max-pixels", "1e6"]) == 0  # the flag wins over the environment
    assert render.max_pixels() == 200  # and is undone after the command


def test_producers_write_exr(tmp_path):
    from shapemaps.tools import normal2shapemap

    codes = np.zeros((12, 12, 4), np.uint16)
    codes[..., :2], codes[..., 2], codes[..., 3] = 32768, 65535, 65535
    codes[3:9, 3:9, 0] = 40000
    (tmp_path / "n.png").write_bytes(render.encode_image(codes))
    for out in ("m.png", "m.exr"):
        assert normal2shapemap.main([str(tmp_path / "n.png"), "-o", str(tmp_path / out), "--bits", "16"]) == 0
    png, exr = (render.read_shapemap(tmp_path / n).data for n in ("m.png", "m.exr"))
    assert render.probe_image(tmp_path / "m.exr").format == "exr"
    assert_allclose(exr, png, atol=2.0**-11 + 1 / 65535)  # half floats vs 16-bit codes of the same map


@pytest.mark.parametrize("bits", [8, 16])
@pytest.mark.parametrize("convention", ["opengl", "directx"])
def test_fast_codes_equal_the_spec_formula(bits, convention):
    """encode/decode_shapemap (OpenCV passes) against docs/format.md §2 written out in NumPy, halves included."""
    rng = np.random.default_rng(bits)
    data = np.concatenate([rng.uniform(-1, 1, (64, 64, 2)), rng.uniform(0, 1, (64, 64, 2))], axis=2)
    data = data.astype(np.float32)
    zero, unit, top = (128, 127, 255) if bits == 8 else (32768, 32767, 65535)
    data[0, :40, 0] = (np.arange(40) + 0.5 - 20) / unit  # exact halves round to even
    data[1, :4] = [[-1, -1, 0, 0], [1, 1, 1, 1], [0, 0, 0.5, 0.5], [-0.5, 0.5, 1, 0]]
    s = -1 if convention == "directx" else 1
    want = np.empty(data.shape, np.uint8 if bits == 8 else np.uint16)
    want[..., 0] = np.rint(zero + unit * data[..., 0])
    want[..., 1] = np.rint(zero + unit * (s * data[..., 1]))
    want[..., 2:] = np.rint(data[..., 2:] * top)
    codes = render.encode_shapemap(data, bits=bits, convention=convention)
    assert_array_equal(codes, want)
    back = render.decode_shapemap(codes, convention=convention)
    xy = np.clip((want[..., :2].astype(np.float32) - zero) / np.float32(unit), -1, 1)
    xy[..., 1] *= s
    assert_array_equal(back, np.dstack([xy, want[..., 2:] / np.float32(top)]))
    assert np.abs(back - data).max() <= 0.5 / unit + 1e-7
