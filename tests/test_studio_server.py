"""shapestudio without a browser: decoding, limits, the HTTP endpoints, previews, exports, the CLI."""

import doctest
import http.client
import io
import json
import struct
import zipfile
import zlib
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

import shapemaps.render as render
import shapemaps.studio as studio
from shapemaps.tools.shapecomp import main as shapecomp
from shapemaps.studio import _delta, _inputs, _net, _server, _session, _views, _wire
from shapemaps.studio._inputs import encode_png, load_input, quantize
from shapemaps.tools import shapestudio as shapestudio_cli
from shapemaps.tools.shapestudio import main as shapestudio

ROOT = Path(__file__).resolve().parents[1]
BOTTLE = ROOT / "samples" / "bottle"


def small_inputs(rng, *, h=40, w=56, H=72, W=96):
    v, u = np.mgrid[0:h, 0:w].astype(np.float32)
    sm = np.zeros((h, w, 4), np.float32)
    sm[..., 0] = np.sin(u / 6)
    sm[..., 1] = np.cos(v / 7)
    sm[..., 2] = 0.7
    sm[..., 3] = 1
    sm[:5] = 0
    fg = np.dstack([rng.random((h, w, 3)), np.full((h, w), 0.4)]).astype(np.float32)
    return {
        "shape": load_input(encode_png(render.encode_shapemap(sm, bits=16)), "shape", name="shape.png"),
        "background": load_input(encode_png(quantize(rng.random((H, W, 3)), 8)), "background", name="bg.png"),
        "environment": load_input(encode_png(quantize(rng.random((30, 50, 3)), 16)), "environment", name="env.png"),
        "foreground": load_input(encode_png(quantize(fg, 8)), "foreground", name="fg.png"),
    }


@pytest.fixture()
def small_studio():
    return studio.Studio(small_inputs(np.random.default_rng(1)), preview_pixels=1500)


@pytest.fixture()
def served(small_studio):
    srv = studio.serve_in_thread(small_studio)
    yield srv
    srv.shutdown()
    srv.server_close()


def request(srv, method, path, body=None, headers=None):
    host, port = srv.server_address[:2]
    conn = http.client.HTTPConnection(host, port, timeout=20)
    if isinstance(body, dict):
        body = json.dumps(body).encode()
    conn.request(method, path, body=body, headers=headers or {})
    resp = conn.getresponse()
    data = resp.read()
    conn.close()
    return resp, data


def png_header(width, height):
    """A PNG that claims a size: signature, IHDR and IEND (enough for Pillow to open it)."""
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)) + \
        chunk(b"IEND", b"")


@pytest.mark.parametrize("module", [_delta, _inputs, _net, _server, _session, _views, _wire])
def test_doctests(module):
    assert doctest.testmod(module).failed == 0


def test_decoding_matches_render_readers(tmp_path):
    rng = np.random.default_rng(2)
    cases = {"rgb8.png": quantize(rng.random((9, 7, 3)), 8), "rgba16.png": quantize(rng.random((9, 7, 4)), 16),
             "grey16.png": quantize(rng.random((9, 7)), 16)}
    for name, codes in cases.items():
        (tmp_path / name).write_bytes(encode_png(codes))
    from PIL import Image

    pal = Image.fromarray(quantize(rng.random((9, 7)), 8)).convert("P")
    pal.save(tmp_path / "palette.png")
    Image.fromarray(quantize(rng.random((9, 7, 3)), 8)).save(tmp_path / "photo.jpg", quality=80)
    Image.fromarray(quantize(rng.random((9, 7, 3)), 8)).convert("P").save(tmp_path / "anim.gif")
    np.save(tmp_path / "float.npy", rng.random((9, 7, 3)))
    for path in tmp_path.iterdir():
        got = load_input(path.read_bytes(), "background", name=path.name).value
        assert_array_equal(got, render.read_image(path))  # the studio decodes what render would read
    sm = render.ShapeMap(np.dstack([rng.uniform(-1, 1, (9, 7, 2)), rng.random((9, 7, 2))]).astype(np.float32))
    render.write_shapemap(tmp_path / "sm.png", sm)
    render.write_shapemap(tmp_path / "sm.npy", sm)
    for name in ("sm.png", "sm.npy"):
        got = load_input((tmp_path / name).read_bytes(), "shape", name=name).value
        assert_array_equal(got.data, render.read_shapemap(tmp_path / name).data)


def test_display_codes_are_the_8bit_export_codes():
    ties = (np.arange(256, dtype=np.float32) + 0.5) / 255  # exactly half-way codes: half to even, as np.rint
    rng = np.random.default_rng(3)
    image = np.concatenate([np.repeat(ties, 3), rng.random(3000, dtype=np.float32), [-0.2, 1.3, 0, 1]])
    image = image[: len(image) // 3 * 3].reshape(1, -1, 3).astype(np.float32)
    rgba = _inputs.display_rgba(image)
    assert_array_equal(rgba[:, :, :3], quantize(image, 8))
    assert (rgba[:, :, 3] == 255).all()


def test_bad_files_are_refused_with_their_name():
    with pytest.raises(render.ShapemapError, match="junk.png: (not an image|cannot read image)"):
        load_input(b"\x89PNG\r\n\x1a\n" + b"junk" * 20, "background", name="junk.png")
    with pytest.raises(render.ShapemapError, match="empty"):
        load_input(b"", "shape", name="e.png")
    with pytest.raises(render.ShapemapError, match="bomb.png: 20000x30000 .* more than the 268,435,456 pixels"):
        load_input(png_header(20_000, 30_000), "background", name="bomb.png")  # the one cap, from the header
    with pytest.raises(render.ShapemapError, match="more than the 40,000,000 pixels"):  # a studio's own cap
        load_input(png_header(8000, 6000), "background", name="big.png", max_pixels=40_000_000)
    with pytest.raises(render.ShapemapError, match="RGB or RGBA"):
        load_input(encode_png(np.zeros((4, 4), np.uint8)), "shape", name="grey.png")
    buf = io.BytesIO()
    np.save(buf, np.zeros((4, 4), np.int32))
    with pytest.raises(render.ShapemapError, match="floats"):
        load_input(buf.getvalue(), "background", name="ints.npy")


def test_render_is_the_compositor_and_previews_are_reduced(small_studio):
    inputs = small_inputs(np.random.default_rng(1))
    params = {"a": -0.4, "gloss": 1.5, "translucency": 2.0, "at": (20, 11), "env_center": (0.1, -0.2)}
    full, _ = small_studio.render(params, size="full")
    want = render.composite(inputs["shape"].value, inputs["background"].value, inputs["environment"].value,
                            inputs["foreground"].value, **params)
    assert_array_equal(full, want)
    preview, _ = small_studio.render(params, size="preview")
    factor = small_studio.preview_factor()
    assert factor == pytest.approx(np.sqrt(1500 / (72 * 96)))
    assert preview.shape == (round(72 * factor), round(96 * factor), 3)
    # the preview is the same picture, smaller: close to the full size averaged down (loose: a preview)
    import cv2

    down = cv2.resize(full, preview.shape[1::-1], interpolation=cv2.INTER_AREA)
    assert np.mean(np.abs(down - preview)) < 0.08


def test_preview_levels_halve_the_pixels(small_studio):
    factor = small_studio.preview_factor()
    for level in (0, 1, 2):
        image, _ = small_studio.render({"a": 0.2}, size="preview", level=level)
        assert image.shape[:2] == (round(72 * factor / 2 ** (level / 2)), round(96 * factor / 2 ** (level / 2)))
    assert small_studio.state()["preview_levels"] == [pytest.approx(factor / 2 ** (k / 2)) for k in (0, 1, 2)]
    with pytest.raises(render.ShapemapError, match="`level` must be one of 0, 1, 2"):
        small_studio.render({}, size="preview", level=3)


def test_a_preview_part_is_exactly_what_changed_since_the_base(served, small_studio):
    """Parts applied one after another onto the first picture give each new picture code for code."""
    body = {"id": 1, "client": "p", "params": {"a": 0.1}, "size": "preview", "format": "raw", "base": None}
    resp, data = request(served, "POST", "/api/render", body)
    assert resp.status == 200 and resp.getheader("X-Rect") is None  # no base: the whole picture
    w, h = int(resp.getheader("X-Width")), int(resp.getheader("X-Height"))
    shown = np.frombuffer(data, np.uint8).reshape(h, w, 4)[:, :, :3].copy()
    f = small_studio.preview_factor()
    for k, params in enumerate(({"a": 0.4}, {"a": 0.4}, {"a": -0.6, "gloss": 2.0}, {"a": -0.6, "at": [9, 4]}), 2):
        resp, data = request(served, "POST", "/api/render", {**body, "id": k, "params": params, "base": k - 1})
        x, y, rw, rh = map(int, resp.getheader("X-Rect").split(","))
        assert resp.getheader("X-Base") == str(float(k - 1)) and len(data) == rw * rh * 4
        shown[y:y + rh, x:x + rw] = np.frombuffer(data, np.uint8).reshape(rh, rw, 4)[:, :, :3]
        assert_array_equal(shown, quantize(small_studio.render(params, size="preview")[0], 8))
        if k == 3:
            assert (rw, rh) == (0, 0) and data == b""  # nothing changed, nothing sent
        elif k in (2, 4):  # a and gloss change only the covered part of the layer (c = 0 in its top 5 rows)
            assert 0 < rw * rh < w * h and y >= int(5 * f) and y + rh <= np.ceil(40 * f) + 1 \
                and x + rw <= np.ceil(56 * f) + 1, (x, y, rw, rh)
    # a base the server no longer has, or of another size (another level): the whole picture
    for extra in ({"base": 1}, {"base": 5, "level": 1}, {"base": 99}):
        resp, data = request(served, "POST", "/api/render", {**body, "id": k + 1, **extra})
        assert resp.getheader("X-Rect") is None and len(data) == int(resp.getheader("X-Width")) * \
            int(resp.getheader("X-Height")) * 4
        k += 1
    # without `base` in the request (an older page) nothing is kept
    request(served, "POST", "/api/render", {k: v for k, v in {**body, "id": 50, "client": "old"}.items()
                                           if k != "base"})
    assert served.frames.get("old", 50.0) is None


def test_frames_are_bounded():
    frames = _delta.Frames(clients=2, frames=2)
    codes = np.zeros((2, 2, 3), np.uint8)
    for client in ("a", "b", "c"):
        for k in range(3):
            frames.put(client, k, codes)
    assert frames.get("a", 2) is None and frames.get("b", 0) is None and frames.get("b", 2) is codes
    assert frames.part("c", 1, 5, codes + 1) == (0, 0, 2, 2) and frames.part("c", 99, 6, codes) is None


def test_a_stale_request_is_skipped(small_studio):
    assert small_studio.render({}, client="c", request_id=5) is not None
    assert small_studio.render({}, client="c", request_id=3) is None  # older than one already started
    assert small_studio.render({}, client="other", request_id=3) is not None
    assert small_studio.render({}, client="c", request_id=6) is not None


def test_false_colour_views(small_studio):
    inputs = small_inputs(np.random.default_rng(1))
    sm, bg = inputs["shape"].value, inputs["background"].value
    params = render.resolve_params({"a": 0.7, "at": (10, 20)})
    lut = _views.colormap_lut("diverging")
    x_view, rng_x = small_studio.render(params, view="x")
    assert rng_x == (-1.0, 1.0)
    i, j = 30, 40  # background pixel -> layer pixel (10, 30), covered
    k = int(np.rint((sm.x[i - 20, j - 10] + 1) / 2 * 255))
    assert_allclose(x_view[i, j], lut[k], atol=1e-6)
    assert_allclose(x_view[0, 0], 0.3 * bg[0, 0].mean(), atol=1e-6)  # outside: the background, dimmed grey
    off, (lo, hi) = small_studio.render(params, view="offset")
    want = 0.7 * 0.25 * 40 * sm.d * np.hypot(sm.x, sm.y)  # |a|·s·m·d·|(x, y)| px, m = 40
    assert lo == 0 and hi == pytest.approx(float(want.max()), rel=1e-6)
    f_view, _ = small_studio.render(params, view="f")
    comp = render.Compositor(sm, bg, inputs["environment"].value)
    f = comp.render_passes(**params)["fresnel"]
    seq = _views.colormap_lut("sequential")
    covered = _views.place(sm.c, bg.shape[:2], (10, 20), False) > 0
    assert_allclose(f_view[covered], seq[np.rint(f[covered] * 255).astype(int)], atol=1e-6)


def test_probe_reads_the_map_and_the_renderers_f(small_studio):
    inputs = small_inputs(np.random.default_rng(1))
    sm = inputs["shape"].value
    for mode in ("euclid", "linf", "nz"):
        params = {"a": 0.3, "at": (5, 7), "fresnel_t": mode, "w": 0.8}
        v = small_studio.probe(params, 25, 30)
        x, y = sm.x[23, 20], sm.y[23, 20]
        assert (v["row"], v["col"], v["x"], v["y"]) == (23, 20, float(x), float(y))
        comp = render.Compositor(sm, np.zeros((60, 80, 3), np.float32))
        assert v["f"] == float(comp.render_passes(**params)["fresnel"][30, 25])
    assert small_studio.probe({"at": (5, 7)}, 2, 2) == {"inside": False}


def test_bundle_reproduces_the_export(small_studio, tmp_path):
    params = {"a": 0.35, "gloss": 2.0, "reflection": "plane", "env_distance": 0.7, "at": (-6, 14),
              "fresnel_hi": "0:0,0.6:0,0.62:1,1:1", "linear": True}
    for bits in (8, 16):
        png = small_studio.export_png(params, bits)
        folder = tmp_path / f"b{bits}"
        with zipfile.ZipFile(io.BytesIO(small_studio.export_bundle(params, bits))) as zf:
            zf.extractall(folder)
        out = folder / "out.png"
        assert shapecomp(["--scene", str(folder / "scene.toml"), "-o", str(out)]) == 0
        exported = folder / "studio.png"
        exported.write_bytes(png)
        assert render.image_bits(out) == render.image_bits(exported) == bits
        assert_array_equal(render.read_image(out), render.read_image(exported))  # pixel for pixel


def test_gloss_map_is_renders_and_survives_the_bundle(tmp_path):
    rng = np.random.default_rng(4)
    inputs = small_inputs(rng)
    grey = quantize(np.tile(np.linspace(0, 1, 56, dtype=np.float32), (40, 1)), 8)
    inputs["gloss_map"] = load_input(encode_png(grey), "gloss_map", name="gloss.png")
    st = studio.Studio(inputs, preview_pixels=1500)
    for gloss in (0.0, 3.0):  # 0: the map times 8, as in shapecomp
        params = {"gloss": gloss, "at": (4, 9)}
        got, _ = st.render(params)
        want = render.composite(inputs["shape"].value, inputs["background"].value, inputs["environment"].value,
                                inputs["foreground"].value,
                                **{**params, "gloss": render.gloss_from_map(inputs["gloss_map"].value, gloss)})
        assert_array_equal(got, want)
        assert st.render(params, size="preview") is not None
        folder = tmp_path / f"g{gloss}"
        with zipfile.ZipFile(io.BytesIO(st.export_bundle(params, 16))) as zf:
            assert "gloss_map.png" in zf.namelist()
            zf.extractall(folder)
        out = folder / "out.png"
        assert shapecomp(["--scene", str(folder / "scene.toml"), "-o", str(out)]) == 0
        (folder / "studio.png").write_bytes(st.export_png(params, 16))
        assert_array_equal(render.read_image(out), render.read_image(folder / "studio.png"))
    with pytest.raises(render.ShapemapError, match="the gloss map is 3x2 but the shape map is 56x40"):
        st.set_input("gloss_map", encode_png(np.zeros((2, 3), np.uint8)), "small.png")
    st.clear("gloss_map")
    assert st.state()["inputs"]["gloss_map"] is None


def test_scene_file_opens_with_lower_layers_baked(tmp_path):
    scene = tmp_path / "scene.toml"
    scene.write_text(f"""
[params]
a = 0.4
[[layers]]
shape = "{(ROOT / 'samples' / 'sphere' / 'shape.png').as_posix()}"
at = [40, 30]
[[layers]]
shape = "{(BOTTLE / 'shape.png').as_posix()}"
foreground = "{(BOTTLE / 'foreground.png').as_posix()}"
gloss = 1.5
""")
    st = studio.studio_from_files(None, scene=scene)
    assert st.params["gloss"] == 1.5 and st.params["a"] == 0.4
    got, _ = st.render(st.params)
    # the two layers below are baked to 16 bits: within a code of render_scene
    assert_allclose(got, render.render_scene(scene), atol=1.5 / 65535)


def test_future_parameters_pass_through(monkeypatch, small_studio):
    monkeypatch.setitem(render.DEFAULTS, "future_flag", False)  # a key render/ may gain
    state = small_studio.state()
    assert state["defaults"]["future_flag"] is False
    assert studio.params_from_json({"future_flag": True, "no_such": 1})["future_flag"] is True
    assert state["choices"]["optics"] == ["artistic", "snell"]
    assert "no_such" not in studio.params_from_json({"no_such": 1})


def test_http_endpoints(served, small_studio):
    resp, data = request(served, "GET", "/")
    assert resp.status == 200 and b"shapestudio" in data
    state = json.loads(request(served, "GET", "/api/state")[1])
    assert state["inputs"]["background"] == {"name": "bg.png", "width": 96, "height": 72, "bits": 8}
    body = {"id": 1, "client": "t", "params": {"a": 0.1}, "view": "composite", "size": "full"}
    resp, data = request(served, "POST", "/api/render", body)
    assert resp.status == 200 and (resp.getheader("X-Width"), resp.getheader("X-Height")) == ("96", "72")
    rgba = np.frombuffer(data, np.uint8).reshape(72, 96, 4)
    assert_array_equal(rgba[:, :, :3], quantize(small_studio.render({"a": 0.1})[0], 8))
    assert (rgba[:, :, 3] == 255).all()
    resp, _ = request(served, "POST", "/api/render", {**body, "id": 0})
    assert resp.status == 409  # superseded
    resp, data = request(served, "POST", "/api/render", {**body, "id": 2, "params": {"a": 7}})
    assert resp.status == 400 and "`a` must lie in [-1, 1]" in json.loads(data)["error"]
    resp, data = request(served, "POST", "/api/upload?slot=background&name=x.png", b"nonsense")
    assert resp.status == 400 and json.loads(data)["error"].startswith("x.png: ")
    resp, data = request(served, "POST", "/api/upload?slot=shape&name=x.png",
                         encode_png(np.zeros((4, 4, 3), np.uint8)))
    assert resp.status == 200 and json.loads(data)["note"].startswith("the foreground (56x40) does not match")
    assert json.loads(data)["inputs"]["foreground"] is None
    resp, data = request(served, "POST", "/api/clear?slot=shape", b"")
    assert resp.status == 400 and "can be removed" in json.loads(data)["error"]


def test_no_request_path_reaches_the_disk(served):
    for path in ("/../../etc/passwd", "/static/app.js", "/studio/_server.py", "/%2e%2e/pyproject.toml",
                 "/api/thumb/../../pyproject.toml", "/api/thumb/nothing", "//etc/passwd"):
        resp, data = request(served, "GET", path)
        assert resp.status == 404, path
    assert request(served, "GET", "/api/thumb/shape")[0].status == 200


def test_grey_alpha_input_thumbnail_and_bundle(small_studio, tmp_path):
    from PIL import Image

    buf = io.BytesIO()
    grey_alpha = np.dstack([np.full((72, 96), 90, np.uint8), np.full((72, 96), 200, np.uint8)])
    Image.fromarray(grey_alpha, "LA").save(buf, "PNG")
    small_studio.set_input("background", buf.getvalue(), "la.png")
    assert small_studio.thumbnail("background").startswith(b"\x89PNG")
    with zipfile.ZipFile(io.BytesIO(small_studio.export_bundle({}, 8))) as zf:
        assert "background.npy" in zf.namelist()  # PNG via OpenCV cannot hold 2 channels: floats, exact
        zf.extractall(tmp_path)
    out = tmp_path / "out.png"
    assert shapecomp(["--scene", str(tmp_path / "scene.toml"), "-o", str(out)]) == 0
    (tmp_path / "studio.png").write_bytes(small_studio.export_png({}, 8))
    assert_array_equal(render.read_image(out), render.read_image(tmp_path / "studio.png"))


def test_limits_host_and_origin(small_studio):
    small_studio.max_upload = 1000
    srv = studio.serve_in_thread(small_studio)
    try:
        resp, data = request(srv, "POST", "/api/upload?slot=background&name=big.png", b"x" * 5000)
        assert resp.status == 413 and "limit is" in json.loads(data)["error"]
        host, port = srv.server_address[:2]
        assert host == "127.0.0.1"
        resp, _ = request(srv, "GET", "/api/state", headers={"Host": f"evil.example:{port}"})
        assert resp.status == 403  # DNS rebinding
        resp, _ = request(srv, "POST", "/api/render", {"params": {}}, headers={"Origin": "http://evil.example"})
        assert resp.status == 403  # another site's page
    finally:
        srv.shutdown()
        srv.server_close()


def test_cli_help_and_errors(capsys, tmp_path):
    code = shapestudio(["--help"])
    assert code == 0
    help_text = capsys.readouterr().out
    assert "--host" in help_text and "127.0.0.1" in help_text and "examples:" in help_text
    assert shapestudio_cli.build_parser().parse_args([]).host == "127.0.0.1"
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"not an image")
    code = shapestudio([str(bad), "--no-browser"])
    assert code == 2
    assert "bad.png: not an image" in capsys.readouterr().err
    code = shapestudio([str(tmp_path / "missing.png"), "--no-browser"])
    assert code == 2


# -- under load, off loopback (issue 15 items 5 and 6) ----------------------------------------------------

def raw_exchange(srv, data, *, shut=True):
    """Send bytes on a fresh connection (optionally closing our side), return all the server answers."""
    import socket

    host, port = srv.server_address[:2]
    with socket.create_connection((host, port), timeout=20) as s:
        s.sendall(data)
        if shut:
            s.shutdown(socket.SHUT_WR)
        chunks = []
        while chunk := s.recv(65536):
            chunks.append(chunk)
    return b"".join(chunks)


def test_bad_requests_get_400_and_one_line(served, capfd):
    render_req = {"id": 1, "client": "t", "params": {}, "view": "composite", "size": "preview"}
    cases = [("/api/render", {**render_req, "id": "abc"}, "`id` must be a number"),
             ("/api/render", {**render_req, "view": []}, "`view` must be one of"),
             ("/api/render", {**render_req, "size": {"a": 1}}, "`size` must be one of"),
             ("/api/render", {**render_req, "format": "gif"}, "`format` must be one of"),
             ("/api/render", {**render_req, "level": 3}, "`level` must be one of 0, 1, 2"),
             ("/api/render", {**render_req, "level": True}, "`level` must be one of 0, 1, 2"),
             ("/api/render", {**render_req, "base": "1"}, "`base` must be a number"),
             ("/api/render", {**render_req, "client": "x" * 100_000}, "`client` must be a text of at most 64"),
             ("/api/export", {"params": {}, "bits": "abc"}, "`bits` must be 8 or 16; got 'abc'"),
             ("/api/export", {"params": {}, "bits": True}, "`bits` must be 8 or 16"),
             ("/api/export", {"params": {}, "kind": 3}, "`kind` must be one of png, bundle"),
             ("/api/probe", {"params": {}, "col": "1", "row": 2}, "`col` and `row` must be integers"),
             ("/api/render", b"[" * 100_000 + b"]" * 100_000, "nested too deeply"),
             ("/api/render", b"{\"id\": ", "not JSON"),
             ("/api/render", b"[1, 2]", "must be a JSON object")]
    for path, body, message in cases:
        resp, data = request(served, "POST", path, body, headers={"Content-Type": "application/json"})
        error = json.loads(data)["error"]
        assert resp.status == 400 and message in error and "\n" not in error, (path, error)
    out, err = capfd.readouterr()
    assert "Traceback" not in out + err


def test_a_truncated_upload_is_refused_and_an_aborted_one_is_quiet(served, small_studio, capfd):
    before = small_studio.inputs()[0]["background"]
    png = encode_png(quantize(np.random.default_rng(5).random((72, 96, 3)), 8))
    head = (f"POST /api/upload?slot=background&name=cut.png HTTP/1.1\r\nHost: 127.0.0.1:{served.server_address[1]}"
            f"\r\nContent-Length: {len(png)}\r\n\r\n").encode()
    answer = raw_exchange(served, head + png[: len(png) // 2])  # half the file, then our side closes
    assert answer.startswith(b"HTTP/1.1 400") and f"ended after {len(png) // 2} of {len(png)} bytes".encode() in answer
    assert small_studio.inputs()[0]["background"] is before  # nothing was decoded
    # a client that goes away before the answer: no traceback
    import socket

    host, port = served.server_address[:2]
    for _ in range(5):
        s = socket.create_connection((host, port))
        s.sendall(b"POST /api/render HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 2\r\n\r\n{}")
        s.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))  # reset, not a clean close
        s.close()
    assert request(served, "GET", "/api/state")[0].status == 200
    out, err = capfd.readouterr()
    assert "Traceback" not in out + err and "BrokenPipe" not in out + err


def test_idle_connections_do_not_lock_others_out_and_client_state_is_bounded(served, small_studio):
    import socket
    from concurrent.futures import ThreadPoolExecutor

    host, port = served.server_address[:2]
    idle = [socket.create_connection((host, port)) for _ in range(3 * _net.HTTP_WORKERS)]
    try:  # more idle connections than HTTP workers: the others are still served
        with ThreadPoolExecutor(20) as pool:
            statuses = list(pool.map(lambda _: request(served, "GET", "/api/state")[0].status, range(60)))
        assert statuses == [200] * 60
    finally:
        for s in idle:
            s.close()
    for k in range(_session.MAX_CLIENTS + 50):  # random tokens: the server remembers the latest few only
        small_studio.render({}, size="preview", client=f"c{k}", request_id=1)
    assert len(small_studio._latest) == _session.MAX_CLIENTS
    assert served.request_queue_size >= 128


def test_off_loopback_a_token_is_required(small_studio):
    srv = _server.StudioServer(small_studio, "127.0.0.2", 0)
    import threading

    threading.Thread(target=srv.serve_forever, daemon=True).start()
    try:
        assert srv.token and len(srv.token) >= 24 and "warning" in srv.warning and "127.0.0.2" in srv.warning
        assert srv.url.startswith("http://127.0.0.2:") and srv.url.endswith(f"/?token={srv.token}")
        for path in ("/", "/api/state", "/api/state?token=wrong"):
            resp, data = request(srv, "GET", path)
            assert resp.status == 403 and "token" in json.loads(data)["error"]
        resp, data = request(srv, "GET", f"/?token={srv.token}")
        assert resp.status == 200 and b"shapestudio" in data
        cookie = resp.getheader("Set-Cookie").split(";", 1)[0]
        assert "HttpOnly" in resp.getheader("Set-Cookie") and cookie.endswith(srv.token)
        assert request(srv, "GET", "/api/state", headers={"Cookie": cookie})[0].status == 200  # the page's fetches
        assert request(srv, "GET", "/api/state", headers={"X-Shapestudio-Token": srv.token})[0].status == 200
        wrong = cookie[:-1] + ("x" if cookie[-1] != "x" else "y")  # one character off
        resp, _ = request(srv, "POST", "/api/export", {"params": {}}, headers={"Cookie": wrong})
        assert resp.status == 403
    finally:
        srv.shutdown()
        srv.server_close()


def test_ipv6_loopback_serves():
    import socket
    import threading

    st = studio.Studio(small_inputs(np.random.default_rng(1)), preview_pixels=1500)
    try:
        with socket.socket(socket.AF_INET6) as s:
            s.bind(("::1", 0))
    except OSError:  # a machine without IPv6: the studio says so in one line
        with pytest.raises(render.ShapemapError, match="--host ::1: not an address of this machine"):
            _server.StudioServer(st, "::1", 0)
        return
    srv = _server.StudioServer(st, "::1", 0)
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    try:
        assert srv.token is None and srv.url.startswith("http://[::1]:")
        conn = http.client.HTTPConnection("::1", srv.server_address[1], timeout=20)
        conn.request("GET", "/api/state")
        assert conn.getresponse().status == 200
        conn.close()
    finally:
        srv.shutdown()
        srv.server_close()


def test_cli_port_errors_name_the_port(capsys):
    import socket

    assert shapestudio(["--port", "99999", "--no-browser"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--port 99999" in err and "--port 0" in err
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        assert shapestudio(["--port", str(port), "--no-browser"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and f"--port {port}: the port is in use" in err and "--port 0" in err


def test_scene_with_paintings_and_lights_opens_as_it_renders(tmp_path):
    scene = tmp_path / "scene.toml"
    scene.write_text(f"""
[[layers]]
shape = "{(ROOT / 'samples' / 'sphere' / 'shape.png').as_posix()}"
at = [40, 30]
specular = true
[[layers]]
shape = "{(BOTTLE / 'shape.png').as_posix()}"
dark = "{(BOTTLE / 'dark.png').as_posix()}"
bright = "{(BOTTLE / 'bright.png').as_posix()}"
alpha_control = "{(BOTTLE / 'regions.png').as_posix()}"
alpha_rgb = [0.4, 1.0, 0.9]
[[lights]]
kind = "point"
at = [120, 90]
height = 0.7
""")
    st = studio.studio_from_files(None, scene=scene)
    inputs = st.inputs()[0]
    assert inputs["foreground"] is None and all(inputs[k] is not None for k in ("dark", "bright", "alpha_control"))
    assert st.params["lights"] == (render.Light(at=(120, 90), height=0.7),)
    got, _ = st.render(st.params)
    # the lower layer (lit by the scene's light, with its highlight) is baked to 16 bits: within a code
    assert_allclose(got, render.render_scene(scene), atol=1.5 / 65535)
    lit = render.Light(at=(500, 90), height=0.7)
    moved, _ = st.render({**st.params, "lights": (lit,)})
    assert np.abs(moved - got).max() > 0.1  # the studio's light moves the top layer's shading
