"""shapestudio on the real page: Debian's Chromium driven by Playwright.

One server and one browser serve the whole module. The server previews at
60 000 pixels (the samples are 273 280), so a drag shows reduced-size pictures
and the release the full size. Every comparison with the renderer is exact:
the page draws the server's 8-bit codes, the exports are PNG.
"""

import base64
import zipfile
from pathlib import Path

import cv2
import numpy as np
import pytest
from numpy.testing import assert_array_equal
from playwright.sync_api import sync_playwright

import shapemaps.render as render
import shapemaps.studio as studio
from shapemaps.tools.shapecomp import main as shapecomp
from shapemaps.studio._inputs import quantize
from shapemaps.studio._wire import JPEG_MEAN_ERROR, JPEG_MIN_PSNR
from shapemaps.studio._chromium import ARGS, chromium_path

pytestmark = pytest.mark.browser

ROOT = Path(__file__).resolve().parents[1]
BOTTLE = ROOT / "samples" / "bottle"
CHELSEA = ROOT / "samples" / "backgrounds" / "chelsea.png"
CHROMIUM = chromium_path()


@pytest.fixture(scope="module")
def server():
    st = studio.studio_from_files(None, preview_pixels=60_000)
    srv = studio.serve_in_thread(st)
    yield srv
    srv.shutdown()
    srv.server_close()


@pytest.fixture(scope="module")
def browser_page(server, tmp_path_factory):
    with sync_playwright() as p:
        ctx = p.chromium.launch_persistent_context(
            str(tmp_path_factory.mktemp("chromium-profile")), executable_path=CHROMIUM, headless=True, args=ARGS,
            viewport={"width": 1400, "height": 1000}, accept_downloads=True)
        page = ctx.new_page()
        page.page_errors = []
        page.on("pageerror", lambda exc: page.page_errors.append(str(exc)))
        yield page
        ctx.close()


@pytest.fixture()
def page(browser_page, server):
    """The page, freshly loaded (parameters back to the start) and rendered."""
    browser_page.goto(server.url)
    settle(browser_page)
    yield browser_page
    assert browser_page.page_errors == []


def settle(page):
    page.wait_for_function("window.studio && window.studio.settled && window.studio.settled()", timeout=30_000)


def canvas_rgb(page):
    """The canvas's pixels as (H, W, 3) uint8 (PNG from the canvas is lossless)."""
    url = page.evaluate("document.getElementById('canvas').toDataURL('image/png')")
    png = np.frombuffer(base64.b64decode(url.split(",", 1)[1]), np.uint8)
    return cv2.imdecode(png, cv2.IMREAD_COLOR)[:, :, ::-1]


def page_params(page):
    return studio.params_from_json(page.evaluate("window.studio.params"))


def sample_composite(params, background=None):
    bg = render.default_background() if background is None else background
    return render.composite(render.read_shapemap(BOTTLE / "shape.png"), bg, render.default_environment(),
                            render.read_image(BOTTLE / "foreground.png"), **params)


def set_number(page, selector, value):
    page.fill(selector, str(value))
    page.press(selector, "Enter")
    settle(page)


def drag(page, start, end, steps=12):
    page.mouse.move(*start)
    page.mouse.down()
    page.mouse.move(*end, steps=steps)
    page.mouse.up()


def test_page_loads_the_samples(page):
    assert page.evaluate("[canvas.width, canvas.height]") == [640, 427]
    assert "shape.png" in page.inner_text("#tile-shape")
    assert "foreground.png" in page.inner_text("#tile-foreground")
    # what the page shows is render.composite of the samples with the defaults, code for code
    assert_array_equal(canvas_rgb(page), quantize(sample_composite({}), 8))


def test_a_slider_previews_while_dragging_then_renders_full_size(page):
    before = canvas_rgb(page)
    box = page.locator("#p-a").bounding_box()
    y = box["y"] + box["height"] / 2
    # a = 0.5 sits at 75 % of the track; drag it to about a = -0.4, showing a preview on the way
    page.mouse.move(box["x"] + 0.75 * box["width"], y)
    page.mouse.down()
    page.mouse.move(box["x"] + 0.5 * box["width"], y, steps=10)
    page.wait_for_function("window.studio.history.some((h) => h.size === 'preview')")
    page.mouse.move(box["x"] + 0.3 * box["width"], y, steps=10)
    page.mouse.up()
    settle(page)
    a = page.evaluate("window.studio.params.a")
    assert -0.6 < a < -0.2
    history = page.evaluate("window.studio.history")
    previews = [h for h in history if h["size"] == "preview"]
    assert previews and all(h["w"] < 640 and h["format"] == "jpeg" for h in previews)  # reduced, JPEG
    assert any(h["part"] < 1 for h in previews)  # only the part that changed, after the first
    assert history[-1]["size"] == "full" and history[-1]["w"] == 640 and history[-1]["format"] == "raw"
    ids = [h["id"] for h in history]
    assert ids == sorted(ids)  # never a stale picture after a newer one
    after = canvas_rgb(page)
    assert np.mean(np.any(after != before, axis=2)) > 0.05  # the glass changed visibly
    assert_array_equal(after, quantize(sample_composite(page_params(page)), 8))
    assert f"{2 ** a:.4f}" in page.inner_text("#refraction")  # the matching ior is shown


#: A preview drawn scaled up to the full size, against the full-size render: mean absolute error in codes.
#: Measured on the sample (640x427, previews of 300x200 down to 150x100 at level 2), before JPEG:
#: 3.9 (level 0), 4.7 (level 1), 5.7-6.1 codes (level 2); with the JPEG, on the page: 4.3 (level 0),
#: 6.3 codes (level 2). On the benchmark's
#: 1224x817 bottle (1 MP preview): 0 (level 0), 1.1 (level 1), 1.7 codes (level 2, 612x408).
SCALED_MEAN_ERROR = 8.0


@pytest.mark.parametrize("level", [None, 2])
def test_a_preview_is_a_jpeg_within_its_stated_error(browser_page, server, level):
    """The picture on screen mid-drag, assembled from a whole preview and the parts that changed since."""
    page = browser_page
    page.goto(server.url + ("" if level is None else f"?level={level}"))
    settle(page)
    box = page.locator("#p-a").bounding_box()
    y = box["y"] + box["height"] / 2
    page.mouse.move(box["x"] + 0.75 * box["width"], y)
    page.mouse.down()
    page.mouse.move(box["x"] + 0.55 * box["width"], y, steps=6)
    page.wait_for_function("window.studio.inflight === 0")
    page.mouse.move(box["x"] + 0.4 * box["width"], y, steps=6)
    # held still, not released: the picture on screen is the preview of the current parameters
    page.wait_for_function("window.studio.shownSize === 'preview' && window.studio.shownId === window.studio.seq "
                           "&& window.studio.inflight === 0")
    shown = canvas_rgb(page).astype(int)
    shown_box = page.locator("#canvas").bounding_box()
    history = page.evaluate("window.studio.history")
    params = page_params(page)
    page.mouse.up()
    # a smaller preview fills the background's box (640x427 CSS px): before, the canvas took the
    # preview's aspect (150x100 at level 2: 426.7 px high), so a drag read positions at another scale
    assert shown_box["width"] == pytest.approx(640, abs=0.01) and shown_box["height"] == pytest.approx(427, abs=0.01)
    settle(page)
    last = history[-1]
    assert last["format"] == "jpeg" and last["size"] == "preview" and last["level"] == (level or last["level"])
    assert all(last[k] >= 0 for k in ("render", "encode", "transfer", "decode", "draw"))  # the stages are timed
    previews = [h for h in history if h["size"] == "preview"]
    assert previews[0]["part"] == 1 and any(h["part"] < 0.7 for h in previews[1:]), previews  # parts: the layer's
    exact = quantize(server.studio.render(params, size="preview", level=last["level"])[0], 8).astype(int)
    assert shown.shape == exact.shape and shown.shape[1] < 640
    err = np.abs(shown - exact)
    psnr = 10 * np.log10(255 ** 2 / np.mean(err ** 2))
    # measured, assembled from a whole preview and 4-6 parts of 25 % of it (each pixel is then one JPEG's
    # picture of its present code): mean 1.33 codes, PSNR 41.1 dB, max 20 on the 300x200 preview (level 0;
    # 1.41 codes, 40.7 dB whole); 150x100 (level 2): mean 1.53 codes, 40.4 dB, max 21
    assert err.mean() <= JPEG_MEAN_ERROR and psnr >= JPEG_MIN_PSNR, (err.mean(), psnr)
    # drawn scaled up, as the page shows it, against the full-size render
    full = quantize(sample_composite(params), 8).astype(int)
    up = cv2.resize(shown.astype(np.uint8), (640, 427), interpolation=cv2.INTER_LINEAR).astype(int)
    assert np.abs(up - full).mean() <= SCALED_MEAN_ERROR, np.abs(up - full).mean()
    assert page.page_errors == []


def test_exported_png_equals_render_composite(page, tmp_path):
    set_number(page, "#n-gloss", 3)
    set_number(page, "#n-translucency", 1.5)
    page.select_option("#p-fresnel_t", "linf")
    settle(page)
    env = page.locator("#tile-environment .thumb").bounding_box()
    drag(page, (env["x"] + 0.5 * env["width"], env["y"] + 0.5 * env["height"]),
         (env["x"] + 0.7 * env["width"], env["y"] + 0.4 * env["height"]), steps=4)
    settle(page)
    cx, cy = page.evaluate("window.studio.params.env_center")
    assert cx == pytest.approx(0.2, abs=0.01) and cy == pytest.approx(0.1, abs=0.01)  # v grows upwards
    cv = page.locator("#canvas").bounding_box()
    drag(page, (cv["x"] + 300, cv["y"] + 200), (cv["x"] + 340, cv["y"] + 180), steps=5)  # CSS px = image px
    settle(page)
    params = page_params(page)
    assert params["at"] == (40, -20)
    page.select_option("#export-bits", "16")
    with page.expect_download() as info:
        page.click("#export-png")
    path = tmp_path / "export.png"
    info.value.save_as(path)
    expected = sample_composite(params)
    assert render.image_bits(path) == 16
    raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)[:, :, ::-1]
    assert_array_equal(raw, quantize(expected, 16))  # pixel for pixel, 16-bit codes
    assert_array_equal(canvas_rgb(page), quantize(expected, 8))


def test_dragging_a_fresnel_point_changes_f_where_expected(page):
    page.click("#view-f")
    settle(page)
    before = canvas_rgb(page)
    assert page.is_visible("#legend") and "Fresnel" in page.inner_text("#legend")
    old_hi = page.evaluate("window.studio.params.fresnel_hi")
    page.locator("#fresnel").scroll_into_view_if_needed()
    x, y = page.evaluate("window.studio.fresnelPoint('fresnel_hi', 1)")  # (t, f) = (0.5, 0.111)
    per_f = page.evaluate("(() => { const c = document.getElementById('fresnel'); "
                          "return (c.height - 36) * c.getBoundingClientRect().height / c.height; })()")
    drag(page, (x, y), (x, y - 0.489 * per_f), steps=6)
    settle(page)
    p = page_params(page)
    hi = render.parse_curve(p["fresnel_hi"])
    assert hi[1, 0] == 0.5 and hi[1, 1] == pytest.approx(0.6, abs=0.01)
    after = canvas_rgb(page)
    sm = render.read_shapemap(BOTTLE / "shape.png")
    t = np.minimum(1, np.hypot(sm.x, sm.y))
    f_old = render.fresnel_weight(t, p["a"], hi=old_hi)
    f_new = render.fresnel_weight(t, p["a"], hi=p["fresnel_hi"])
    changed = np.any(after != before, axis=2)
    covered = sm.c > 0
    # f moved by more than 0.01 (2.5 colour-map steps) -> the view changed; f unchanged (t >= 0.7) -> same colour
    assert changed[covered & (np.abs(f_new - f_old) > 0.01)].all()
    assert not changed[~covered | (f_new == f_old)].any()
    # the probe reads f at one pixel: the blend of the new curves there
    rows, cols = np.nonzero(covered & (sm.c == 1) & (t > 0.3) & (t < 0.45))
    i, j = rows[len(rows) // 2], cols[len(cols) // 2]
    page.locator("#canvas").scroll_into_view_if_needed()
    cv = page.locator("#canvas").bounding_box()
    page.mouse.move(cv["x"] + j + 0.5, cv["y"] + i + 0.5)
    page.wait_for_function(f"window.studio.probeValues && window.studio.probeValues.row === {i} "
                           f"&& window.studio.probeValues.col === {j}")
    probed = page.evaluate("window.studio.probeValues")
    assert probed["t"] == pytest.approx(float(t[i, j]), abs=1e-6)
    # the renderer tabulates f at t = k / 65535: compare with the blend at the tabulated t
    t_lut = np.rint(t[i, j] * 65535) / 65535
    assert probed["f"] == pytest.approx(float(render.fresnel_weight([t_lut], p["a"], hi=p["fresnel_hi"])[0]), abs=1e-6)
    assert f"f={probed['f']:.4f}" in page.inner_text("#probe")


def test_fresnel_points_are_added_and_deleted(page):
    page.locator("#fresnel").scroll_into_view_if_needed()
    box = page.locator("#fresnel").bounding_box()
    size = page.evaluate("[document.getElementById('fresnel').width, document.getElementById('fresnel').height]")
    sx, sy = box["width"] / size[0], box["height"] / size[1]

    def at(t, f):  # the editor's mapping: 18 px margins, t rightwards, f upwards
        return box["x"] + (18 + t * (size[0] - 36)) * sx, box["y"] + (size[1] - 18 - f * (size[1] - 36)) * sy

    page.select_option("#fresnel-curve", "fresnel_lo")
    page.mouse.dblclick(*at(0.2, 0.5))
    settle(page)
    lo = render.parse_curve(page.evaluate("window.studio.params.fresnel_lo"))
    # within about one editor pixel (1/384 in t, 1/184 in f: mouse positions are whole pixels)
    assert len(lo) == 8 and lo[1, 0] == pytest.approx(0.2, abs=0.006) and lo[1, 1] == pytest.approx(0.5, abs=0.01)
    page.mouse.click(*at(lo[1, 0], lo[1, 1]), button="right")  # delete it again
    settle(page)
    assert_array_equal(render.parse_curve(page.evaluate("window.studio.params.fresnel_lo")),
                       render.parse_curve(render.FRESNEL_LO))
    page.mouse.dblclick(*at(1.0, 1.0))  # the end points stay
    settle(page)
    assert len(render.parse_curve(page.evaluate("window.studio.params.fresnel_hi"))) == 8


def test_exported_scene_round_trips_through_shapecomp(page, server, tmp_path):
    grey = quantize(np.tile(np.linspace(0, 1, 640, dtype=np.float32), (427, 1)), 8)  # gloss grows to the right
    page.set_input_files("#file-gloss_map", files=[{"name": "gloss.png", "mimeType": "image/png",
                                                   "buffer": studio._inputs.encode_png(grey)}])
    page.wait_for_function("window.studio.state.inputs.gloss_map !== null")
    try:
        round_trip(page, tmp_path)
    finally:
        server.studio.clear("gloss_map")


def round_trip(page, tmp_path):
    settle(page)
    set_number(page, "#n-gloss", 2)
    set_number(page, "#n-a", -0.35)
    page.select_option("#p-reflection", "plane")
    set_number(page, "#n-env_distance", 0.6)
    cv = page.locator("#canvas").bounding_box()
    drag(page, (cv["x"] + 100, cv["y"] + 100), (cv["x"] + 75, cv["y"] + 130), steps=4)
    settle(page)
    with page.expect_download() as info:
        page.click("#export-bundle")
    bundle = tmp_path / "bundle.zip"
    info.value.save_as(bundle)
    with page.expect_download() as info:
        page.click("#export-png")
    png = tmp_path / "studio.png"
    info.value.save_as(png)
    folder = tmp_path / "scene"
    with zipfile.ZipFile(bundle) as zf:
        assert sorted(zf.namelist()) == ["background.png", "environment.png", "foreground.png", "gloss_map.png",
                                         "scene.toml", "shape.png"]
        zf.extractall(folder)
    out = tmp_path / "shapecomp.png"
    assert shapecomp(["--scene", str(folder / "scene.toml"), "-o", str(out)]) == 0
    assert render.image_bits(out) == render.image_bits(png) == 8
    assert_array_equal(cv2.imread(str(out), cv2.IMREAD_UNCHANGED), cv2.imread(str(png), cv2.IMREAD_UNCHANGED))
    assert page_params(page)["at"] == (-25, 30)
    assert_array_equal(render.read_image(out), render.read_image(png))


def test_blend_mode_selects(page):
    """The layer's blend mode and the reflection blend are menus of render.BLEND_MODES (docs/blend.md)."""
    for name in ("blend", "reflection_blend"):
        assert page.eval_on_selector_all(f"#p-{name} option", "os => os.map(o => o.value)") == list(render.BLEND_MODES)
    assert page.locator("#other #p-blend, #other #p-reflection_blend").count() == 0  # not generic controls
    assert page.locator("#layer #p-blend, #reflection #p-reflection_blend").count() == 2
    page.select_option("#p-blend", "multiply")
    settle(page)
    page.select_option("#p-reflection_blend", "screen")
    settle(page)
    params = page_params(page)
    assert (params["blend"], params["reflection_blend"]) == ("multiply", "screen")
    assert_array_equal(canvas_rgb(page), quantize(sample_composite(params), 8))


def test_corrupt_upload_shows_an_error_and_the_page_keeps_working(page, server):
    original = server.studio.inputs()[0]["background"]
    try:
        page.set_input_files("#file-background", files=[{"name": "broken.png", "mimeType": "image/png",
                                                         "buffer": b"\x89PNG\r\n\x1a\n" + b"not a png" * 50}])
        page.wait_for_selector("#error:not([hidden])")
        assert "broken.png" in page.inner_text("#error")
        assert "background.png" in page.inner_text("#tile-background")  # the input is unchanged
        set_number(page, "#n-a", 0.2)  # still renders
        assert page.is_visible("#error")  # a bad file's message stays until dismissed or replaced
        assert_array_equal(canvas_rgb(page), quantize(sample_composite(page_params(page)), 8))
        # a good file dropped onto the canvas replaces the background
        data = base64.b64encode(CHELSEA.read_bytes()).decode()
        cv = page.locator("#canvas").bounding_box()
        page.evaluate("""([data, x, y]) => {
            const bytes = Uint8Array.from(atob(data), (c) => c.charCodeAt(0));
            const dt = new DataTransfer();
            dt.items.add(new File([bytes], "chelsea.png", { type: "image/png" }));
            document.getElementById("canvas").dispatchEvent(
                new DragEvent("drop", { dataTransfer: dt, clientX: x, clientY: y, bubbles: true, cancelable: true }));
        }""", [data, cv["x"] + 50, cv["y"] + 50])
        page.click("#drop-menu button[data-slot=background]")
        page.wait_for_function("window.studio.state.inputs.background.name === 'chelsea.png'")
        settle(page)
        assert page.is_hidden("#error")
        chelsea = render.read_image(CHELSEA)
        assert page.evaluate("[canvas.width, canvas.height]") == [chelsea.shape[1], chelsea.shape[0]]
        assert_array_equal(canvas_rgb(page), quantize(sample_composite(page_params(page), chelsea), 8))
    finally:
        server.studio.put_input("background", original)


def test_a_bad_value_shows_the_renderers_message_until_a_good_render(page):
    page.fill("#n-ior", "4")  # a = 2: outside [-1, 1]
    page.press("#n-ior", "Enter")
    page.wait_for_selector("#error:not([hidden])")
    assert "`a` must lie in [-1, 1]" in page.inner_text("#error")
    set_number(page, "#n-ior", 1.5)
    assert page.is_hidden("#error")
    assert page.evaluate("window.studio.params.a") == pytest.approx(np.log2(1.5), abs=1e-12)


def test_a_parameter_render_gains_later_gets_a_generic_control(browser_page, server, monkeypatch):
    monkeypatch.setitem(render.DEFAULTS, "future_flag", False)  # a key render/ may gain later
    browser_page.goto(server.url)
    settle(browser_page)
    assert browser_page.is_visible("#other-box")
    browser_page.click("#other-box summary")
    browser_page.check("#p-future_flag")
    settle(browser_page)  # the page sends it, the server passes it on, the render still succeeds
    assert browser_page.evaluate("window.studio.params.future_flag") is True
    assert browser_page.is_hidden("#error") and browser_page.page_errors == []
    # a string parameter with choices (the physical refraction mode) is a menu of them
    assert browser_page.eval_on_selector_all("#p-optics option", "os => os.map(o => o.value)") == ["artistic", "snell"]
    browser_page.select_option("#p-optics", "snell")
    settle(browser_page)
    assert browser_page.evaluate("window.studio.params.optics") == "snell"
    assert browser_page.is_hidden("#error") and browser_page.page_errors == []


def grey_painting(level, covered):
    """An RGBA painting of the bottle's size: grey `level` where the object is, transparent elsewhere."""
    h, w = covered.shape
    return np.dstack([np.full((h, w, 3), level, np.float32), covered.astype(np.float32)])


@pytest.fixture()
def painted(page, server):
    """The page with a dark and a bright painting of the bottle in place of its foreground."""
    st = server.studio
    original = st.inputs()[0]["foreground"]
    covered = render.read_shapemap(BOTTLE / "shape.png").c > 0
    paintings = {"dark": grey_painting(0.1, covered), "bright": grey_painting(0.9, covered)}
    try:
        for slot, image in paintings.items():
            st.set_input(slot, studio._inputs.encode_png(quantize(image, 8)), f"{slot}.png")
        assert st.inputs()[0]["foreground"] is None  # the paintings replace the foreground
        page.goto(server.url)
        settle(page)
        yield page, {k: quantize(v, 8) for k, v in paintings.items()}
    finally:
        st.clear("dark")
        st.clear("bright")
        st.put_input("foreground", original)


def shaded_composite(params, paintings):
    return render.composite(render.read_shapemap(BOTTLE / "shape.png"), render.default_background(),
                            render.default_environment(), dark=render.as_float32(paintings["dark"]),
                            bright=render.as_float32(paintings["bright"]), **params)


def test_dragging_a_light_moves_the_light_on_the_glass(painted):
    page, paintings = painted
    page.click("#add-light")  # a point light over the bottle's right: (at + 0.75 w, at + 0.25 h)
    settle(page)
    assert page.evaluate("window.studio.params.lights")[0]["at"] == [480, 107]
    before = canvas_rgb(page).astype(int)
    assert_array_equal(before, quantize(shaded_composite(page_params(page), paintings), 8))
    page.locator("#canvas").scroll_into_view_if_needed()
    x, y = page.evaluate("window.studio.lightHandle(0)")
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x - 160, y, steps=8)
    # the drag shows previews (JPEG, reduced size) before the release
    page.wait_for_function("window.studio.history.some((h) => h.size === 'preview' && h.format === 'jpeg')")
    page.mouse.move(x - 320, y, steps=8)  # CSS pixels are image pixels: to column 160
    page.mouse.up()
    settle(page)
    light = page.evaluate("window.studio.params.lights")[0]
    assert light["at"][0] == pytest.approx(160, abs=1) and light["at"][1] == pytest.approx(107, abs=1)
    after = canvas_rgb(page).astype(int)
    assert_array_equal(after, quantize(shaded_composite(page_params(page), paintings), 8))
    # where expected: the glass's left-facing side (normal x < -0.3) brightens, its right-facing side darkens
    sm = render.read_shapemap(BOTTLE / "shape.png")
    left, right = (sm.c > 0.99) & (sm.x < -0.3), (sm.c > 0.99) & (sm.x > 0.3)
    gain = after.mean(axis=2) - before.mean(axis=2)
    # measured: +84 codes on the left side, -83 on the right
    assert gain[left].mean() > 20 and gain[right].mean() < -20, (gain[left].mean(), gain[right].mean())
    # the wheel over the ring raises the light; the lights-only view shows the bright weight alone
    x, y = page.evaluate("window.studio.lightHandle(0)")
    page.mouse.move(x, y)
    page.mouse.wheel(0, -400)
    settle(page)
    assert page.evaluate("window.studio.params.lights")[0]["height"] > 0.6
    page.click("#view-lights")
    settle(page)
    want = render.composite(sm, render.default_background(), render.default_environment(),
                            dark=render.as_float32(paintings["dark"]), bright=render.as_float32(paintings["bright"]),
                            **{**page_params(page), "lights_only": True})
    assert_array_equal(canvas_rgb(page), quantize(want, 8))


def test_dragging_a_directional_lights_square_turns_it(painted):
    page, paintings = painted
    page.click("#add-dir-light")  # direction (1, 1, 1): the square at the dome's (x, y) = (0.577, 0.577)
    settle(page)
    page.locator("#canvas").scroll_into_view_if_needed()
    cv = page.locator("#canvas").bounding_box()  # CSS pixels are image pixels: the dome is centred on the
    cx, cy, r = cv["x"] + 320, cv["y"] + 213.5, 213.5  # 640x427 layer at (0, 0), radius half its shorter side
    x, y = page.evaluate("window.studio.lightHandle(0)")
    assert (x, y) == (pytest.approx(cx + r / 3 ** 0.5, abs=1), pytest.approx(cy - r / 3 ** 0.5, abs=1))
    before = canvas_rgb(page).astype(int)
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(cx - r / 4, cy - r / 4, steps=6)
    assert page.is_visible("#light-dome")  # the horizon, while turning
    page.mouse.move(cx - r / 2, cy, steps=6)  # half way to the left horizon: (-0.5, 0, 0.866)
    page.mouse.up()
    settle(page)
    assert page.is_hidden("#light-dome")
    light = page.evaluate("window.studio.params.lights")[0]
    assert light["direction"] == [pytest.approx(-0.5, abs=0.01), pytest.approx(0, abs=0.01),
                                  pytest.approx(0.866, abs=0.01)]
    assert float(page.input_value("#n-light-0-dir-x")) == pytest.approx(-0.5, abs=0.01)  # the sliders follow
    after = canvas_rgb(page).astype(int)
    assert_array_equal(after, quantize(shaded_composite(page_params(page), paintings), 8))
    sm = render.read_shapemap(BOTTLE / "shape.png")
    left, right = (sm.c > 0.99) & (sm.x < -0.3), (sm.c > 0.99) & (sm.x > 0.3)
    gain = after.mean(axis=2) - before.mean(axis=2)
    # from the upper right to the left: measured +120 codes on the left-facing side, -18 on the right-facing one
    assert gain[left].mean() > 60 and gain[right].mean() < -8, (gain[left].mean(), gain[right].mean())
    # beyond the rim: on the horizon (z = 0)
    x, y = page.evaluate("window.studio.lightHandle(0)")
    drag(page, (x, y), (cx, cy + 2 * r), steps=6)
    settle(page)
    assert page.evaluate("window.studio.params.lights")[0]["direction"] == [0, -1, 0]


def test_an_exported_scene_with_lights_reproduces_through_shapecomp(painted, tmp_path):
    page, _ = painted
    page.click("#add-light")
    page.click("#add-dir-light")
    settle(page)
    page.fill("#light-0-colour", "#ffc080")  # a warm light, through the colour picker
    settle(page)
    set_number(page, "#n-light-0-intensity", 0.8)
    set_number(page, "#n-light-0-decay", 0.5)
    set_number(page, "#n-style-0", 0.1)
    page.check("#p-specular")
    settle(page)
    lights = page.evaluate("window.studio.params.lights")
    assert lights[0]["colour"] == [1, 192 / 255, 128 / 255] and lights[1]["kind"] == "directional"
    with page.expect_download() as info:
        page.click("#export-bundle")
    info.value.save_as(tmp_path / "bundle.zip")
    with page.expect_download() as info:
        page.click("#export-png")
    info.value.save_as(tmp_path / "studio.png")
    with zipfile.ZipFile(tmp_path / "bundle.zip") as zf:
        assert {"dark.png", "bright.png", "scene.toml"} <= set(zf.namelist())
        zf.extractall(tmp_path / "scene")
    assert "[[lights]]" in (tmp_path / "scene" / "scene.toml").read_text()
    out = tmp_path / "shapecomp.png"
    assert shapecomp(["--scene", str(tmp_path / "scene" / "scene.toml"), "-o", str(out)]) == 0
    assert_array_equal(cv2.imread(str(out), cv2.IMREAD_UNCHANGED),
                       cv2.imread(str(tmp_path / "studio.png"), cv2.IMREAD_UNCHANGED))  # pixel for pixel
