import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

import shapemaps.render as render
from shapemaps.render import ShapemapError


def random_map(rng, h=17, w=23):
    data = np.empty((h, w, 4), np.float32)
    data[:, :, :2] = rng.uniform(-1, 1, (h, w, 2))
    data[:, :, 2:] = rng.uniform(0, 1, (h, w, 2))
    return data


@pytest.mark.parametrize("bits, codes", [(8, 127), (16, 32767)])
def test_round_trip_is_exact_to_half_a_code(bits, codes):
    data = random_map(np.random.default_rng(0))
    back = render.decode_shapemap(render.encode_shapemap(data, bits=bits))
    top = 2**bits - 1
    # x, y: codes per unit are 127 / 32767; d, c: 255 / 65535.
    assert np.abs(back[:, :, :2] - data[:, :, :2]).max() <= 0.5 / codes + 1e-7
    assert np.abs(back[:, :, 2:] - data[:, :, 2:]).max() <= 0.5 / top + 1e-7


def test_middle_code_is_exactly_zero_and_extremes_clip():
    px = np.array([[[128, 128, 0], [0, 255, 10]]], np.uint8)
    out = render.decode_shapemap(px)
    assert_array_equal(out[0, 0, :2], [0, 0])
    assert_array_equal(out[0, 1, :2], [-1, 1])
    # no alpha: coverage is d > 0
    assert_array_equal(out[0, :, 3], [0, 1])
    px16 = np.array([[[32768, 65535, 65535, 65535]]], np.uint16)
    assert_array_equal(render.decode_shapemap(px16)[0, 0], [0, 1, 1, 1])


def test_directx_flips_green():
    data = random_map(np.random.default_rng(1))
    enc = render.encode_shapemap(data, convention="directx")
    back = render.decode_shapemap(enc)
    assert_allclose(back[:, :, 1], -data[:, :, 1], atol=0.5 / 32767 + 1e-7)
    assert_allclose(render.decode_shapemap(enc, convention="directx"), data, atol=0.5 / 127)


@pytest.mark.parametrize("name", ["m.png", "m.tif", "m.tiff", "m.npy", "m.npz"])
def test_file_round_trip(tmp_path, name):
    data = random_map(np.random.default_rng(2))
    render.write_shapemap(tmp_path / name, data)
    back = render.read_shapemap(tmp_path / name).data
    tol = 0 if name.endswith(("npy", "npz")) else 0.5 / 32767 + 1e-7
    assert_allclose(back, data, atol=tol, rtol=0)
    if name.endswith((".png", ".tif", ".tiff")):
        assert render.image_bits(tmp_path / name) == 16
    assert [p.name for p in tmp_path.iterdir()] == [name]  # no temporary left behind


def test_eight_bit_png_on_request(tmp_path):
    data = random_map(np.random.default_rng(3))
    render.write_shapemap(tmp_path / "m8.png", data, bits=8)
    assert render.image_bits(tmp_path / "m8.png") == 8
    assert_allclose(render.read_shapemap(tmp_path / "m8.png").data, data, atol=0.5 / 127 + 1e-7)


def test_nan_map_is_rejected(tmp_path):
    data = random_map(np.random.default_rng(4))
    data[3, 3, 0] = np.nan
    np.save(tmp_path / "bad.npy", data)
    with pytest.raises(ShapemapError, match="NaN"):
        render.read_shapemap(tmp_path / "bad.npy")


def test_read_image_modes(tmp_path):
    from PIL import Image

    grey = (np.arange(12, dtype=np.uint8) * 20).reshape(3, 4)
    Image.fromarray(grey, "L").save(tmp_path / "g.png")
    assert_allclose(render.read_image(tmp_path / "g.png")[:, :, 0], grey / 255, atol=1e-7)
    rgba = np.random.default_rng(5).integers(0, 256, (3, 4, 4), dtype=np.uint8)
    Image.fromarray(rgba, "RGBA").save(tmp_path / "c.png")
    assert_allclose(render.read_image(tmp_path / "c.png"), rgba / 255, atol=1e-7)
    pal = Image.fromarray(grey % 3, "P")
    pal.putpalette([255, 0, 0, 0, 255, 0, 0, 0, 255] + [0] * 759)
    pal.info["transparency"] = 0
    pal.save(tmp_path / "p.png", transparency=0)
    img = render.read_image(tmp_path / "p.png")
    assert img.shape == (3, 4, 4)
    idx = grey % 3
    assert_array_equal(img[:, :, 3], (idx != 0).astype(np.float32))
    assert_array_equal(img[idx == 1][:, :3], [[0, 1, 0]] * int((idx == 1).sum()))
    rgb16 = np.random.default_rng(6).integers(0, 65536, (3, 4, 3), dtype=np.uint16)
    render.write_image(tmp_path / "c16.tif", rgb16 / 65535, bits=16)
    assert_allclose(render.read_image(tmp_path / "c16.tif"), rgb16 / 65535, atol=1e-7)


def test_unreadable_file_is_a_shapemap_error(tmp_path):
    (tmp_path / "x.png").write_bytes(b"not a png")
    with pytest.raises(ShapemapError, match="x.png"):
        render.read_image(tmp_path / "x.png")
    with pytest.raises(ShapemapError, match="no such file"):
        render.read_shapemap(tmp_path / "missing.png")
