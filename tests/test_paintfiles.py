"""Render passes as files, OpenRaster in and out, Photoshop in (shapemaps.tools.paintfiles via shapecomp)."""

import io
import xml.etree.ElementTree as ET
import zipfile

import cv2
import numpy as np
import pytest
from PIL import Image

import shapemaps.render as render
from shapemaps.tools.shapecomp import main
from shapemaps.tools import paintfiles
from shapemaps.tools.paintfiles import PASS_ORDER, read_psd

H, W = 48, 64  # canvas (background)
h, w = 24, 32  # shape layer


def lens(h=h, w=w):
    v, u = np.mgrid[0:h, 0:w].astype(np.float32)
    cx, cy, r0 = w / 2, h / 2, min(h, w) / 2 - 1
    r = np.hypot(u + 0.5 - cx, v + 0.5 - cy) / r0
    inside = r < 1
    return render.ShapeMap.from_channels(np.where(inside, (u + 0.5 - cx) / r0, 0), np.where(inside, (cy - v - 0.5) / r0, 0),
                                         np.sqrt(np.clip(1 - r**2, 0, 1)), np.clip((1 - r) * 6, 0, 1))


@pytest.fixture()
def files(tmp_path):
    rng = np.random.default_rng(11)
    bg = rng.random((H, W, 3)).astype(np.float32)
    render.write_image(tmp_path / "bg.png", bg)
    render.write_image(tmp_path / "bg16.png", bg, bits=16)
    render.write_image(tmp_path / "env.png", rng.random((20, 30, 3)).astype(np.float32))
    render.write_shapemap(tmp_path / "shape.png", lens())
    v = np.mgrid[0:h, 0:w][0].astype(np.float32)
    fg = np.dstack([rng.random((h, w, 3)), np.clip((v - 8) / 10, 0, 1)]).astype(np.float32)  # alpha 0 .. 1
    render.write_image(tmp_path / "fg.png", fg, bits=16)
    return tmp_path


def comp(files, *extra, bg="bg16.png"):
    return [str(files / "shape.png"), "-b", str(files / bg), "-e", str(files / "env.png"), "-f",
            str(files / "fg.png"), "--at", "20,10", "--gloss", "1.5", "--alpha-g", "0.8", "-q", *map(str, extra)]


def recombine(p):
    c, f, a = (p[k][..., 0] if p[k].ndim == 3 else p[k] for k in ("coverage", "fresnel", "alpha"))
    c, f, a = c[..., None], f[..., None], a[..., None]
    inner = c * (f * p["reflection"] + (1 - f) * p["refraction"]) + (1 - c) * p["background"]
    return a * p["foreground"] + (1 - a) * inner  # SPEC §4


@pytest.mark.parametrize("bg, bits, bound", [
    ("bg16.png", 16, 1 / 255),
    # 8-bit passes: each pass is rounded by up to 0.5/255; the colour terms are a convex blend (0.5/255),
    # f, c and α each move it by at most 0.5/255, and the composite is rounded once more: 2.5/255 at worst.
    ("bg.png", 8, 2.5 / 255),
])
def test_passes_recombine_into_the_composite(files, bg, bits, bound):
    out, passes = files / "out.png", files / "passes"
    assert main(comp(files, "-o", out, "--passes", passes, bg=bg)) == 0
    assert sorted(p.name for p in passes.iterdir()) == sorted(f"{n}.png" for n in PASS_ORDER)
    assert all(render.image_bits(passes / f"{n}.png") == bits for n in PASS_ORDER)
    p = {n: render.read_image(passes / f"{n}.png") for n in PASS_ORDER}
    composite = render.read_image(out)
    assert np.array_equal(composite, p["composite"])
    err = np.abs(recombine(p) - composite).max()
    print(f"{bits}-bit passes: recombined within {err * 255:.3f}/255")
    assert err <= bound, err
    assert p["coverage"].max() == 1 and p["alpha"].max() > 0.7  # the layer and its foreground are there


def png_depth(data):
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR"
    return data[24]


@pytest.mark.parametrize("bg, depth", [("bg.png", 8), ("bg16.png", 16)])
def test_ora_output_reads_back_with_zipfile_and_xml(files, bg, depth):
    ora, png = files / "result.ora", files / "result.png"
    assert main(comp(files, "-o", ora, bg=bg)) == 0
    assert main(comp(files, "-o", png, bg=bg)) == 0
    with zipfile.ZipFile(ora) as zf:
        first = zf.infolist()[0]
        assert first.filename == "mimetype" and first.compress_type == zipfile.ZIP_STORED
        assert zf.read("mimetype") == b"image/openraster"
        root = ET.fromstring(zf.read("stack.xml"))
        assert root.tag == "image" and (root.get("w"), root.get("h")) == (str(W), str(H))
        layers = root.find("stack").findall("layer")
        assert [layer.get("name") for layer in layers] == list(PASS_ORDER)  # top first
        assert [layer.get("visibility") for layer in layers] == ["visible"] + ["hidden"] * 7
        assert {(layer.get("x"), layer.get("y")) for layer in layers} == {("0", "0")}
        data = {layer.get("name"): zf.read(layer.get("src")) for layer in layers}
        merged, thumb = zf.read("mergedimage.png"), zf.read("Thumbnails/thumbnail.png")
    for name, blob in data.items():
        with Image.open(io.BytesIO(blob)) as im:
            assert im.size == (W, H), name
        assert png_depth(blob) == depth, name
    with Image.open(io.BytesIO(thumb)) as im:
        assert max(im.size) <= 256
    # the composite layer and the merged image hold the same pixels as the plain PNG output
    plain = decode(png.read_bytes())
    assert np.array_equal(decode(data["composite"]), plain)
    assert np.array_equal(decode(merged)[..., :3], plain) and (decode(merged)[..., 3] == 2**depth - 1).all()
    fg = decode(data["foreground"])
    assert fg.shape == (H, W, 4)
    assert np.array_equal(fg[..., 3], decode(data["alpha"]))  # the foreground carries the alpha pass


def decode(blob):
    """PNG bytes -> codes as stored (OpenCV, BGR(A) order kept: only equality is compared)."""
    return cv2.imdecode(np.frombuffer(blob, np.uint8), cv2.IMREAD_UNCHANGED)


def layer_png(array):
    """PNG bytes written by Pillow (not by the project) from uint8 RGB(A)."""
    buf = io.BytesIO()
    Image.fromarray(array).save(buf, format="PNG")
    return buf.getvalue()


def write_test_ora(path, layers, size):
    """An OpenRaster file built by hand with zipfile and ElementTree: (name, uint8 array, x, y, opacity)."""
    root = ET.Element("image", w=str(size[0]), h=str(size[1]))
    stack = ET.SubElement(root, "stack")
    group = ET.SubElement(stack, "stack", name="layer roles", x="0", y="0")  # a group, as Krita writes
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("mimetype", "image/openraster")
        for i, (name, array, x, y, opacity) in enumerate(layers):
            ET.SubElement(group if i else stack, "layer", name=name, src=f"data/{i}.png", x=str(x), y=str(y),
                          opacity=str(opacity), visibility="visible")
            zf.writestr(f"data/{i}.png", layer_png(array))
        zf.writestr("stack.xml", ET.tostring(root))


@pytest.fixture()
def painting(tmp_path):
    """Layers as a paint program holds them: the foreground layer is bigger than and offset from the shape."""
    rng = np.random.default_rng(4)
    shape = render.encode_shapemap(lens(), bits=8)
    fg = (rng.random((30, 40, 4)) * 255).astype(np.uint8)
    env = (rng.random((20, 30, 3)) * 255).astype(np.uint8)
    bg = (rng.random((H, W, 3)) * 255).astype(np.uint8)
    sketch = np.zeros((H, W, 4), np.uint8)
    layers = [("Foreground", fg, 24, 14, 0.6), ("sketch", sketch, 0, 0, 1.0), ("shape", shape, 20, 10, 1.0),
              ("environment", env, 3, 3, 1.0), ("Background", bg, 0, 0, 1.0)]
    # what the compositor should get: the foreground moved onto the shape layer (columns 20..52, rows
    # 10..34), transparent where it does not reach, cropped where it overhangs
    fg_on_shape = np.zeros((h, w, 4), np.uint8)
    fg_on_shape[4:, 4:] = fg[:20, :28]
    expected = render.composite(render.decode_shapemap(shape), bg, env, fg_on_shape, at=(20, 10), alpha_g=0.6)
    return tmp_path, layers, expected


def test_an_ora_painting_composites_by_layer_roles(painting):
    tmp_path, layers, expected = painting
    ora = tmp_path / "painting.ora"
    write_test_ora(ora, layers, (W, H))
    assert main([str(ora), "-o", str(tmp_path / "out.png"), "-q"]) == 0
    render.write_image(tmp_path / "want.png", expected)
    assert (tmp_path / "out.png").read_bytes() == (tmp_path / "want.png").read_bytes()
    # and it comes back out as a layered file
    assert main([str(ora), "-o", str(tmp_path / "result.ora"), "-q"]) == 0
    back = paintfiles.read_ora(tmp_path / "result.ora")
    assert [layer.name for layer in back.layers] == list(PASS_ORDER)
    assert np.array_equal(back.layers[0].image, np.rint(render.read_image(tmp_path / "out.png") * 255))


def test_a_toml_sidecar_sets_parameters_and_flags_win(painting):
    tmp_path, layers, _ = painting
    ora = tmp_path / "painting.ora"
    write_test_ora(ora, layers, (W, H))
    (tmp_path / "painting.toml").write_text('a = -0.3\nenv-center = [0.1, 0.2]\nalpha_g = 1.0\nbits = 16\n')
    out = tmp_path / "side.png"
    assert main([str(ora), "-o", str(out), "-q"]) == 0
    assert render.image_bits(out) == 16
    base = dict(at=(20, 10), env_center=(0.1, 0.2), alpha_g=1.0)
    lay = paintfiles.painting_inputs(paintfiles.read_ora(ora))
    args = (lay["shape"], lay["background"], lay["environment"], lay["foreground"])
    want = render.composite(*args, a=-0.3, **base)
    assert np.abs(render.read_image(out) - want).max() <= 0.5 / 65535 + 1e-7  # 16-bit rounding
    assert main([str(ora), "-o", str(out), "--a", "0.2", "-q"]) == 0  # the command line wins
    want = render.composite(*args, a=0.2, **base)
    assert np.abs(render.read_image(out) - want).max() <= 0.5 / 65535 + 1e-7
    (tmp_path / "painting.toml").write_text("sharpness = 3\n")
    code = main([str(ora), "-o", str(tmp_path / "bad.png"), "-q"])
    assert code == 2 and not (tmp_path / "bad.png").exists()


def test_a_painting_without_a_shape_layer_names_its_layers(tmp_path, capsys):
    write_test_ora(tmp_path / "p.ora", [("Layer 1", np.zeros((4, 4, 3), np.uint8), 0, 0, 1.0),
                                        ("background", np.zeros((4, 4, 3), np.uint8), 0, 0, 1.0)], (4, 4))
    code = main([str(tmp_path / "p.ora"), "-o", str(tmp_path / "o.png"), "-q"])
    assert code == 2
    err = capsys.readouterr().err
    assert "no layer named shape" in err and "'Layer 1'" in err
    (tmp_path / "junk.ora").write_bytes(b"not a zip")
    code = main([str(tmp_path / "junk.ora"), "-o", str(tmp_path / "o.png"), "-q"])
    assert code == 2 and "OpenRaster" in capsys.readouterr().err


def test_a_16_bit_psd_from_psd_tools_is_read_code_for_code(tmp_path):
    from psd_tools import PSDImage

    rng = np.random.default_rng(8)
    shape = render.encode_shapemap(lens(), bits=16)
    bg = (rng.random((H, W, 3)) * 65535).astype(np.uint16)
    fg = (rng.random((h, w, 4)) * 65535).astype(np.uint16)
    psd = PSDImage.new("RGB", (W, H), depth=16)
    psd.create_pixel_layer_from_array(bg, name="Background")  # psd-tools stacks each new layer on top
    psd.create_pixel_layer_from_array(shape, name="Shape", top=10, left=20)
    psd.create_pixel_layer_from_array(fg, name="foreground", top=10, left=20, opacity=153)
    psd.save(tmp_path / "painting.psd")

    read = read_psd(tmp_path / "painting.psd")
    assert read.size == (W, H) and read.bits == 16
    assert [(layer.name, layer.x, layer.y) for layer in read.layers] == [
        ("foreground", 20, 10), ("Shape", 20, 10), ("Background", 0, 0)]
    assert np.array_equal(read.layers[1].image, shape)  # 16-bit codes come back exactly
    assert np.array_equal(read.layers[2].image[..., :3], bg)
    assert read.layers[0].opacity == pytest.approx(0.6)

    out = tmp_path / "out.png"
    assert main([str(tmp_path / "painting.psd"), "-o", str(out), "-q"]) == 0
    assert render.image_bits(out) == 16  # the painting's depth
    want = render.composite(render.decode_shapemap(shape), bg, None, fg, at=(20, 10), alpha_g=0.6)
    assert np.abs(render.read_image(out) - want).max() <= 0.5 / 65535 + 1e-7


def test_a_folder_of_paintings_with_sidecars_is_a_batch(painting):
    tmp_path, layers, expected = painting
    folder = tmp_path / "paintings"
    folder.mkdir()
    for name in ("one", "two"):
        write_test_ora(folder / f"{name}.ora", layers, (W, H))
    (folder / "two.toml").write_text("a = -0.5\n")  # a sidecar, not an input
    assert main([str(folder), "-o", str(tmp_path / "out"), "-q"]) == 0
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["one_comp.png", "two_comp.png"]
    render.write_image(tmp_path / "want.png", expected)
    assert (tmp_path / "out" / "one_comp.png").read_bytes() == (tmp_path / "want.png").read_bytes()
    assert (tmp_path / "out" / "two_comp.png").read_bytes() != (tmp_path / "want.png").read_bytes()
