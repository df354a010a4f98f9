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
    return a * p["foreground"] + (1 - a) * inner  # docs/format.md §4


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
    alpha = decode(data["alpha"])
    assert alpha.ndim == (3 if depth == 16 else 2)  # 16-bit grey passes are RGB, where the sRGB profile belongs
    assert np.array_equal(fg[..., 3], alpha[..., 0] if alpha.ndim == 3 else alpha)  # the foreground carries α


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


def on_canvas(array, x, y, size=(W, H)):
    """`array` placed on a transparent canvas at (x, y), RGBA, clipped (the oracle of the canvas rule)."""
    a = np.asarray(array)
    if a.shape[2] == 3:
        a = np.dstack([a, np.full(a.shape[:2], np.iinfo(a.dtype).max, a.dtype)])
    out = np.zeros((size[1], size[0], 4), a.dtype)
    r0, c0, r1, c1 = max(0, y), max(0, x), min(size[1], y + a.shape[0]), min(size[0], x + a.shape[1])
    out[r0:r1, c0:c1] = a[r0 - y:r1 - y, c0 - x:c1 - x]
    return out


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
    # what the compositor should get: every role layer as the canvas shows it, the shape map canvas-sized
    # at (0, 0), the foreground over it (transparent where it does not reach)
    expected = render.composite(render.decode_shapemap(on_canvas(shape, 20, 10)), bg, on_canvas(env, 3, 3),
                                on_canvas(fg, 24, 14), at=(0, 0), alpha_g=0.6)
    return tmp_path, layers, expected


def test_an_ora_painting_composites_by_layer_roles(painting):
    tmp_path, layers, expected = painting
    ora = tmp_path / "painting.ora"
    write_test_ora(ora, layers, (W, H))
    assert main([str(ora), "-o", str(tmp_path / "out.png"), "-q"]) == 0
    render.write_image(tmp_path / "want.png", expected)
    assert (tmp_path / "out.png").read_bytes() == (tmp_path / "want.png").read_bytes()
    # and it comes back out as a layered file: the passes, then the inputs in a hidden group
    assert main([str(ora), "-o", str(tmp_path / "result.ora"), "-q"]) == 0
    back = paintfiles.read_ora(tmp_path / "result.ora")
    assert [layer.name for layer in back.layers] == [*PASS_ORDER, "foreground", "shape", "background",
                                                     "environment"]
    assert [layer.groups for layer in back.layers] == [()] * 8 + [("inputs",)] * 4
    assert [layer.shown for layer in back.layers] == [True] + [False] * 11
    assert np.array_equal(back.layers[0].image, np.rint(render.read_image(tmp_path / "out.png") * 255))


def test_a_toml_sidecar_sets_parameters_and_flags_win(painting):
    tmp_path, layers, _ = painting
    ora = tmp_path / "painting.ora"
    write_test_ora(ora, layers, (W, H))
    (tmp_path / "painting.toml").write_text('a = -0.3\nenv-center = [0.1, 0.2]\nalpha_g = 1.0\nbits = 16\n')
    out = tmp_path / "side.png"
    assert main([str(ora), "-o", str(out), "-q"]) == 0
    assert render.image_bits(out) == 16
    base = dict(at=(0, 0), env_center=(0.1, 0.2), alpha_g=1.0)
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
    want = render.composite(render.decode_shapemap(on_canvas(shape, 20, 10)), bg, None, on_canvas(fg, 20, 10),
                            alpha_g=0.6)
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


# -- files as Krita saves them: layers cropped to their painted pixels, a group, hidden layers, any case -----
def crop_to_alpha(array, x, y):
    """The layer as Krita stores it: cropped to the bounding box of alpha > 0, its offset moved."""
    rows, cols = np.nonzero(array[..., 3] if array.shape[2] == 4 else np.ones(array.shape[:2]))
    r0, r1, c0, c1 = rows.min(), rows.max() + 1, cols.min(), cols.max() + 1
    return array[r0:r1, c0:c1], x + c0, y + r0


def krita_painting(bits):
    """(name, codes, x, y, opacity, visible, group) top first, uncropped, transparent pixels all zero."""
    rng = np.random.default_rng(23)
    top = 2**bits - 1
    dtype = np.uint8 if bits == 8 else np.uint16
    shape = render.encode_shapemap(lens(), bits=bits)
    shape[shape[..., 3] == 0] = 0
    fg = (rng.random((30, 40, 4)) * top).astype(dtype)
    fg[:6, :, 3] = 0  # a transparent band, cropped away by Krita
    fg[fg[..., 3] == 0] = 0
    env = np.dstack([(rng.random((20, 30, 3)) * top).astype(dtype), np.full((20, 30), top, dtype)])
    bg = np.dstack([(rng.random((H, W, 3)) * top).astype(dtype), np.full((H, W), top, dtype)])
    sketch = np.zeros((H, W, 4), dtype)
    sketch[5:9, 5:20] = top
    return [("FOREGROUND", fg, 24, 14, 0.6, True, ()), ("sketch", sketch, 0, 0, 1.0, False, ()),
            ("Shape", shape, 20, 10, 1.0, False, ("Glass",)), ("environment", env, 3, 3, 1.0, True, ("Glass",)),
            ("Background", bg, 0, 0, 1.0, True, ())]


def write_krita_like_ora(path, layers):
    """An .ora as Krita writes one: a root stack, cropped layers, a group, visibility kept."""
    root = ET.Element("image", w=str(W), h=str(H), version="0.0.1")
    stack = ET.SubElement(root, "stack", name="root", x="0", y="0")
    groups = {}
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("mimetype", "image/openraster")
        for i, (name, codes, x, y, opacity, visible, group) in enumerate(layers):
            parent = stack
            if group:
                if group[0] not in groups:
                    groups[group[0]] = ET.SubElement(stack, "stack", name=group[0], x="0", y="0")
                parent = groups[group[0]]
            codes, x, y = crop_to_alpha(codes, x, y)
            ET.SubElement(parent, "layer", name=name, src=f"data/layer{i}.png", x=str(x), y=str(y),
                          opacity=str(opacity), visibility="visible" if visible else "hidden")
            zf.writestr(f"data/layer{i}.png", cv2.imencode(".png", codes[..., [2, 1, 0, 3]])[1].tobytes())
        zf.writestr("stack.xml", ET.tostring(root))


def write_krita_like_psd(path, layers, bits):
    """A .psd as Krita writes one: cropped layers, names ending in NUL, a group."""
    from psd_tools import PSDImage
    from psd_tools.api.layers import Group

    psd = PSDImage.new("RGB", (W, H), depth=bits)
    grouped = []
    for name, codes, x, y, opacity, visible, group in reversed(layers):
        codes, x, y = crop_to_alpha(codes, x, y)
        layer = psd.create_pixel_layer_from_array(codes, name=name + "\x00", top=y, left=x,
                                                  opacity=round(opacity * 255))
        layer.visible = visible
        if group:
            grouped.append(layer)
    Group.group_layers(psd, grouped, name="Glass\x00")
    psd.save(path)


def separate_files(tmp_path, layers, bits):
    """The same layers as separate canvas-size PNGs (what exporting each layer gives), and their flags."""
    by_role = {name.lower(): (codes, x, y, opacity) for name, codes, x, y, opacity, _, _ in layers}
    for role in ("shape", "background", "environment", "foreground"):
        codes, x, y, _ = by_role[role]
        render.write_image(tmp_path / f"{role}_layer.png",
                           on_canvas(codes, x, y) / np.float32(2**bits - 1), bits=bits)
    return [str(tmp_path / "shape_layer.png"), "-b", str(tmp_path / "background_layer.png"),
            "-e", str(tmp_path / "environment_layer.png"), "-f", str(tmp_path / "foreground_layer.png"),
            "--alpha-g", "0.6"]


@pytest.mark.parametrize("suffix, bits", [(".ora", 8), (".ora", 16), (".psd", 8), (".psd", 16)])
def test_a_krita_like_painting_composites_as_its_layers_given_as_separate_files(tmp_path, suffix, bits):
    layers = krita_painting(bits)
    painting = tmp_path / f"painting{suffix}"
    if suffix == ".ora":
        write_krita_like_ora(painting, layers)
    else:
        write_krita_like_psd(painting, layers, bits)
    read = paintfiles.read_painting(painting)
    shape = read.role("shape")
    assert shape.image.shape[:2] == (22, 22) and (shape.x, shape.y) == (25, 11)  # really cropped (was 32x24)
    assert read.role("foreground").y == 14 + 6 and not read.role("shape").visible
    flags = ["--gloss", "1.5", "-q"]
    assert main([str(painting), "-o", str(tmp_path / "out.png"), *flags]) == 0
    assert main([*separate_files(tmp_path, layers, bits), "-o", str(tmp_path / "want.png"), *flags]) == 0
    assert render.image_bits(tmp_path / "out.png") == bits
    assert (tmp_path / "out.png").read_bytes() == (tmp_path / "want.png").read_bytes()


@pytest.mark.parametrize("bg", ["bg16.png", "bg.png"])
def test_shapecomp_reads_its_own_result_ora_back(files, bg):
    """result.ora keeps the inputs (shape, background, environment, foreground with α_G) whole: read back
    with the same flags, it renders the same picture; with other flags, the picture those flags give."""
    result, direct, again = files / "result.ora", files / "direct.png", files / "again.png"
    assert main(comp(files, "-o", result, bg=bg)) == 0
    assert main(comp(files, "-o", direct, bg=bg)) == 0
    assert main([str(result), "--gloss", "1.5", "-q", "-o", str(again)]) == 0
    if bg == "bg16.png":
        assert again.read_bytes() == direct.read_bytes()
    else:  # the 8-bit file holds the 16-bit shape map at 8 bits
        err = np.abs(render.read_image(again) - render.read_image(direct)).max() * 255
        print(f"8-bit result.ora read back: max {err:.1f} levels")  # measured 2.0 levels
        assert err <= 8
    assert main([str(result), "--gloss", "1.5", "--a", "-0.4", "-q", "-o", str(again)]) == 0
    assert main([*comp(files, "-o", direct, bg=bg), "--a", "-0.4"]) == 0
    if bg == "bg16.png":
        assert again.read_bytes() == direct.read_bytes()


@pytest.mark.parametrize("bits", [8, 16])
def test_result_psd_is_a_layered_psd_like_result_ora(files, bits):
    from psd_tools import PSDImage

    bg = "bg16.png" if bits == 16 else "bg.png"
    assert main(comp(files, "-o", files / "result.psd", bg=bg)) == 0
    assert main(comp(files, "-o", files / "result.png", bg=bg)) == 0
    psd = PSDImage.open(files / "result.psd")
    assert psd.depth == bits and psd.size == (W, H)
    top = [layer.name for layer in psd]
    assert top[::-1] == [*PASS_ORDER, "inputs"]  # psd-tools lists bottom first
    assert [layer.name for layer in psd[0]][::-1] == ["foreground", "shape", "background", "environment"]
    assert not psd[0].visible and [layer.visible for layer in psd][::-1] == [True] + [False] * 8
    back = read_psd(files / "result.psd")
    plain = np.rint(render.read_image(files / "result.png") * (2**bits - 1))
    assert np.array_equal(back.layers[0].image[..., :3], plain)  # the composite, code for code
    merged = paintfiles.merged_psd(files / "result.psd")
    assert np.array_equal(merged[..., :3], plain)  # the merged image shows the composite only


def iccp(blob):
    """The iCCP chunk's profile of PNG bytes (None without one), parsed by hand."""
    import struct
    import zlib

    pos = 8
    while pos < len(blob):
        n, kind = struct.unpack(">I4s", blob[pos:pos + 8])
        if kind == b"iCCP":
            data = blob[pos + 8:pos + 8 + n]
            name, rest = data.split(b"\0", 1)
            return name, zlib.decompress(rest[1:])
        if kind == b"IDAT":
            return None
        pos += 12 + n
    return None


def test_16_bit_ora_layers_carry_an_srgb_icc_profile(files):
    from PIL import ImageCms

    for bg, depth in (("bg16.png", 16), ("bg.png", 8)):
        ora = files / f"r{depth}.ora"
        assert main(comp(files, "-o", ora, bg=bg)) == 0
        with zipfile.ZipFile(ora) as zf:
            blobs = [zf.read(n) for n in zf.namelist() if n.startswith("data/") or n == "mergedimage.png"]
        found = [iccp(b) for b in blobs if png_depth(b) == 16]
        assert len(found) == (len(blobs) if depth == 16 else 0)
        if depth == 16:
            name, profile = found[0]
            desc = ImageCms.getProfileDescription(ImageCms.ImageCmsProfile(io.BytesIO(profile)))
            assert name == b"sRGB" and "sRGB" in desc, desc
            with Image.open(io.BytesIO(blobs[0])) as im:  # a PNG reader sees it too
                assert im.info["icc_profile"] == profile
        assert not any(iccp(b) for b in blobs if png_depth(b) == 8)


def test_a_kra_file_gets_a_message_naming_ora_and_psd(tmp_path, capsys):
    (tmp_path / "art.kra").write_bytes(b"PK\x03\x04")
    for argv in ([str(tmp_path / "art.kra")], ["shape.png", "-b", str(tmp_path / "art.kra")]):
        assert main([*argv, "-o", str(tmp_path / "o.png"), "-q"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and ".ora" in err and ".psd" in err and "Export" in err, err
    assert not (tmp_path / "o.png").exists()


# -- hostile .ora files (issue 15 item 2): the cases live in tests/hostile/hostile_paint.py ----------------------
def test_the_pixel_cap_can_be_lowered(tmp_path, monkeypatch, capsys):
    path = tmp_path / "p.ora"
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("mimetype", "image/openraster")
        zf.writestr("stack.xml", '<image w="40" h="30"><stack/></image>')
    monkeypatch.setenv("SHAPEMAPS_MAX_PIXELS", "1000")
    assert main([str(path), "-o", str(tmp_path / "out.png"), "-q"]) == 2
    assert "40x30 is more than the 1,000 pixels" in capsys.readouterr().err


@pytest.mark.parametrize("bg, suffix", [("bg16.png", ".ora"), ("bg.png", ".ora"), ("bg16.png", ".psd")])
def test_a_result_file_is_the_background_of_the_next_object(files, bg, suffix):
    """-b takes a layered file's merged image: a second object over result.ora is the same as over result.png."""
    result, plain = files / f"result{suffix}", files / "result.png"
    assert main(comp(files, "-o", result, bg=bg)) == 0
    assert main(comp(files, "-o", plain, bg=bg)) == 0
    second = [str(files / "shape.png"), "--at", "2,3", "-e", str(files / "env.png"), "-q"]
    assert main([*second, "-b", str(result), "-o", str(files / "two.png")]) == 0
    assert main([*second, "-b", str(plain), "-o", str(files / "want.png")]) == 0
    assert render.image_bits(files / "two.png") == render.image_bits(plain)
    assert (files / "two.png").read_bytes() == (files / "want.png").read_bytes()
