"""photo2shapemap against photographs rendered by pyrender (tests/_photo_scenes.py).

The truth (silhouette, shading normals) comes from a trimesh ray cast, not from
the renderer. Scenes: a bright sphere (albedo 0.85) and an irregular blob of a
bluish albedo (0.45, 0.35, 0.6), 256x192, 1 code of sensor noise, sRGB-encoded.
"""

import numpy as np
import pytest
from scipy import ndimage

import _photo_scenes as scenes
import shapemaps.render as render
from shapemaps.tools.photo2shapemap import main
import cv2

from shapemaps.authoring.photo import (MaskUncertainWarning, auto_denoise, dome_thickness,
                                       estimate_noise, grabcut_mask, photo_to_shapemap,
                                       smooth_rim, srgb_to_linear)

pytestmark = pytest.mark.gl

SHAPE = (192, 256)


@pytest.fixture(scope="module")
def objects():
    return scenes.default_objects()


@pytest.fixture(scope="module")
def truth(objects):
    return scenes.truth(objects, shape=SHAPE)


@pytest.fixture(scope="module")
def photos(objects):
    """name -> (photo, clean plate) uint8 sRGB."""
    out = {}
    for bg in scenes.BACKGROUNDS:
        out[bg] = (scenes.render_scene(objects, shape=SHAPE, background=bg),
                   scenes.render_scene(objects, shape=SHAPE, background=bg, with_objects=False,
                                       seed=1))
    for name, colour in (("bluescreen", (40, 60, 200)), ("black", (0, 0, 0)),
                         ("white", (255, 255, 255)), ("yellow", (255, 255, 0))):
        out[name] = (scenes.render_scene(objects, shape=SHAPE, background=colour), None)
    return out


def iou(sm, mask):
    m = sm.c >= 0.5
    return (m & mask).sum() / (m | mask).sum()


def mean_angle(sm, mask, normals, *, erode=2):
    """Mean angle (degrees) between (x, y, sqrt(1 - x² - y²)) and the true normal.

    Over the true silhouette shrunk by `erode` px (edge pixels mix with the
    background) and inside the recovered mask.
    """
    sel = ndimage.binary_erosion(mask, iterations=erode) & (sm.c >= 0.5)
    x, y = sm.x[sel], sm.y[sel]
    rec = np.stack([x, y, np.sqrt(np.clip(1 - x * x - y * y, 0, 1))], axis=1)
    rec /= np.linalg.norm(rec, axis=1, keepdims=True)
    cos = np.clip((rec * normals[sel]).sum(axis=1), -1, 1)
    return float(np.degrees(np.arccos(cos)).mean())


def test_the_renderer_is_lambertian_under_half_space_lights(objects, truth, photos):
    # The scene itself: linear red = k rho (1 + n_x) / 2 on the sphere, fitted
    # slope within 2 % of 0.9 * 0.96 * 0.85 and residual under 0.01 (noise, 64 lights).
    mask, normals = truth
    lin = srgb_to_linear(photos["rocket"][0] / np.float32(255))
    sphere = ndimage.binary_erosion(mask, iterations=2) & (np.arange(SHAPE[1]) < 120)[None, :]
    a = np.stack([(1 + normals[sphere, 0]) / 2, np.ones(sphere.sum())], axis=1)
    (slope, offset), res, *_ = np.linalg.lstsq(a, lin[sphere, 0], rcond=None)
    assert abs(slope / (0.9 * 0.96 * 0.85) - 1) < 0.02
    assert abs(offset) < 0.01 and np.sqrt(res[0] / sphere.sum()) < 0.01
    assert np.abs(lin[sphere, 2]).max() < 0.002  # no blue light reaches the object


# Measured (256x192): IoU / mean angle for mask file 1 / 2.96 deg; clean plate
# 0.986 / 2.61 (each background); GrabCut astronaut 0.994 / 3.45, rocket 0.994 /
# 3.46, chelsea 0.993 / 3.21 (0.974 / 3.14 before the lighting pass), coffee
# 0.993 / 3.32 (0.953 / 3.00 before: the saucer); chroma key 0.994 / 3.03. Bounds:
# IoU as listed (1 for a given mask), mean angle <= 4 degrees everywhere. Chroma
# key on flat black / white / yellow: IoU 0.990 / 0.994 / 0.942 (yellow is the
# object's own colour where it faces both lights), angles 3.05 / 2.99 / 2.95.
@pytest.mark.parametrize("mode, background, min_iou", [
    ("mask", "astronaut", 1.0), ("clean-plate", "astronaut", 0.98), ("clean-plate", "rocket", 0.98),
    ("clean-plate", "coffee", 0.98), ("grabcut", "astronaut", 0.98), ("grabcut", "rocket", 0.98),
    ("grabcut", "chelsea", 0.98), ("grabcut", "coffee", 0.98), ("chroma", "bluescreen", 0.98),
    ("chroma", "black", 0.98), ("chroma", "white", 0.98), ("chroma", "yellow", 0.93)])
def test_mask_modes_recover_silhouette_and_normals(mode, background, min_iou, truth, photos):
    mask, normals = truth
    photo, plate = photos[background]
    kwargs = {"mask": {"mask": mask}, "clean-plate": {"clean_plate": plate},
              "grabcut": {"auto_mask": "grabcut"}, "chroma": {"auto_mask": "auto"}}[mode]
    if background == "yellow":  # the model sees yellow object next to the yellow key: 1.4 %
        with pytest.warns(MaskUncertainWarning):
            sm = photo_to_shapemap(photo, **kwargs)
    else:
        sm = photo_to_shapemap(photo, **kwargs)
    assert iou(sm, mask) >= min_iou
    assert mean_angle(sm, mask, normals) <= 4.0


def test_the_colour_hint_is_what_makes_grabcut_work_on_warm_backgrounds(truth, photos):
    # Without the hint (bluish or near-black pixels start as probable background)
    # GrabCut takes the coffee cup's saucer in: measured IoU 0.67 against 0.95.
    mask, _ = truth
    sm = photo_to_shapemap(photos["coffee"][0], auto_mask="grabcut", blue_hint=False)
    assert iou(sm, mask) < 0.85


# ---- warm backdrops (issue 20): masks that know the lighting ----

@pytest.fixture(scope="module")
def warm_photos(objects):
    """(backdrop, 'render' | 'camera') -> uint8 sRGB photo: the procedural warm backdrops
    as rendered (1 code of noise), and through a phone camera (noise level 2, white
    balance off, JPEG 85); the coffee cup's saucer through the camera too."""
    out = {}
    for bg in (*scenes.WARM_BACKDROPS, "coffee"):
        clean = scenes.render_scene(objects, shape=SHAPE, background=bg, noise=0)
        if bg in scenes.WARM_BACKDROPS:
            out[bg, "render"] = scenes.sensor_noise(clean)
        out[bg, "camera"] = scenes.camera_effects(clean, level=2)
    return out


# Measured, automatic mask (GrabCut), IoU / mean angle without -> with the lighting pass:
# wood 0.9905 / 3.47 -> same (render), 0.9838 / 4.65 -> same (camera); terracotta (a
# chroma key: the wall's border is flat; it takes the saucer in) 0.8199 / 3.51 -> 0.9939 /
# 3.44, 0.8200 / 4.13 -> 0.9891 / 4.13; red cloth 0.9910 / 3.58 -> same,
# 0.6284 / 25.41 -> 0.9807 / 4.11 (camera: GrabCut took the whole cloth); coffee
# (camera) 0.7891 / 28.94 -> 0.9607 / 4.45 (the saucer); (the cat through the camera:
# 0.9350 / 24.89 -> 0.9891 / 4.37, not tested). None warns (uncertain: 0-0.4 % of the mask).
# With the rim's first-order fit since (same masks), mean angle render / camera: wood
# 3.38 / 4.25, terracotta 3.36 / 3.66, red cloth 3.49 / 3.70, coffee (camera) 3.95.
@pytest.mark.parametrize("background, kind", [
    ("wood", "render"), ("wood", "camera"), ("terracotta", "render"), ("terracotta", "camera"),
    ("red cloth", "render"), ("red cloth", "camera"), ("coffee", "camera")])
def test_warm_backdrops_stay_out_of_the_mask(truth, warm_photos, background, kind):
    mask, normals = truth
    sm = photo_to_shapemap(warm_photos[background, kind])
    assert iou(sm, mask) >= 0.95
    assert mean_angle(sm, mask, normals) <= (4.0 if kind == "render" else 5.0)


def test_the_lighting_pass_is_what_keeps_the_red_cloth_out(truth, warm_photos):
    # GrabCut with the colour hint alone takes the whole red cloth in (measured IoU 0.628):
    # its linear blue (about 0.01) is under the hint's threshold once JPEG has smeared it.
    mask, _ = truth
    photo = warm_photos["red cloth", "camera"] / np.float32(255)
    before = grabcut_mask(photo, lighting=False)
    after, unsure = grabcut_mask(photo, return_uncertain=True)
    assert (before & mask).sum() / (before | mask).sum() < 0.8
    assert (after & mask).sum() / (after | mask).sum() >= 0.95
    assert unsure.where.shape == mask.shape and unsure.pixels == unsure.where.sum()
    assert unsure.share < 0.01  # measured 81 px, 0.43 %


def _ball_on_cloth(cloth_linear):
    """A 96x96 sRGB photo of a ball lit as the model says, on a cloth of linear colour
    `cloth_linear` below a grey wall; and the ball's mask."""
    v, u = np.mgrid[1:-1:96j, -1:1:96j]
    ball = u**2 + (v - 0.1) ** 2 < 0.45
    lin = np.full((96, 96, 3), 0.5, np.float32)
    lin[(v < -0.3) & (abs(u) < 0.9)] = cloth_linear
    n = np.dstack([u, v - 0.1]) / 0.45**0.5
    lin[ball] = np.dstack([0.4 * (1 + n[..., 0]), 0.4 * (1 + n[..., 1]), 0 * u])[ball]
    return np.rint(255 * np.where(lin <= 0.0031308, lin * 12.92, 1.055 * lin ** (1 / 2.4) - 0.055)
                   ).astype(np.uint8), ball


def test_an_uncertain_mask_warns_with_its_area(tmp_path, capsys):
    # A cloth of the very colour the lights give the ball's centre (linear (0.4, 0.4, 0)):
    # GrabCut leaves it out, but the model cannot tell it from the ball where they touch
    # (it is what a flat board facing the camera would look like). Measured 280 px, 8.8 %.
    # (The chroma key takes the cloth in, and the model agrees: no warning there.)
    photo, ball = _ball_on_cloth((0.4, 0.4, 0.0))
    with pytest.warns(MaskUncertainWarning, match=r"uncertain over \d+ px \(\d+\.\d% of the mask\)") as rec:
        sm = photo_to_shapemap(photo, auto_mask="grabcut")
    assert (sm.c >= 0.5).sum() == ball.sum()
    w = rec[0].message
    assert w.pixels > 100 and 0.05 < w.share < 0.15
    # The CLI says it in one line on stderr (and not with --quiet).
    render.write_image(tmp_path / "p.png", photo / np.float32(255))
    args = [str(tmp_path / "p.png"), "--auto-mask", "grabcut", "-o", str(tmp_path / "s.png")]
    assert main(args) == 0
    err = [line for line in capsys.readouterr().err.splitlines() if "warning" in line]
    assert len(err) == 1 and err[0].startswith("photo2shapemap: warning: ") and "% of the mask" in err[0]
    assert main([*args, "--quiet"]) == 0
    assert "warning" not in capsys.readouterr().err
    # A cloth the lights cannot make (dark red, some blue): no warning.
    photo, ball = _ball_on_cloth((0.3, 0.012, 0.01))
    sm = photo_to_shapemap(photo, auto_mask="grabcut")
    assert (sm.c >= 0.5).sum() == ball.sum()


def test_a_16_bit_photo_gives_the_same_map(tmp_path, truth, photos):
    # The same codes stored in 16 bits (x 257): the sRGB table is looked up per 16-bit
    # code; the maps agree to float rounding.
    mask, _ = truth
    photo = photos["rocket"][0]
    a = photo_to_shapemap(photo, mask=mask)
    b = photo_to_shapemap(photo.astype(np.uint16) * 257, mask=mask)
    np.testing.assert_allclose(a.data, b.data, rtol=0, atol=1e-5)


def test_undoing_srgb_matters(truth, photos):
    # Reading the sRGB photo as if linear bends the vectors: at least twice the error.
    mask, normals = truth
    photo = photos["rocket"][0]
    good = mean_angle(photo_to_shapemap(photo, mask=mask), mask, normals)
    bad = mean_angle(photo_to_shapemap(photo, mask=mask, linear=True), mask, normals)
    assert bad > 2 * good and bad > 6


def test_levels_are_per_object(truth, photos):
    # One range for both objects leaves the darker blob with short vectors: measured
    # 24.75 degrees (global) against 2.96 (auto); the silhouette fit 6.66.
    mask, normals = truth
    photo = photos["rocket"][0]
    per_object = mean_angle(photo_to_shapemap(photo, mask=mask), mask, normals)
    shared = mean_angle(photo_to_shapemap(photo, mask=mask, levels="global"), mask, normals)
    assert shared > per_object + 10
    fitted = mean_angle(photo_to_shapemap(photo, mask=mask, levels="silhouette"), mask, normals)
    assert fitted <= 8.0


def test_a_thin_bridge_does_not_join_the_objects_levels(truth, photos):
    # A 3-px strip of background joining the two objects in the mask (a typical
    # GrabCut slip) must not make them share one range: same bound as without.
    mask, normals = truth
    bridged = mask.copy()
    bridged[110:113, 80:200] = True
    sm = photo_to_shapemap(photos["rocket"][0], mask=bridged)
    assert mean_angle(sm, mask, normals) <= 4.0


@pytest.mark.parametrize("red_from, green_from", [("left", "top"), ("right", "bottom")])
def test_lights_from_the_other_sides(objects, truth, red_from, green_from):
    mask, normals = truth
    photo = scenes.render_scene(objects, shape=SHAPE, background="rocket", red_from=red_from,
                                green_from=green_from)
    sm = photo_to_shapemap(photo, mask=mask, red_from=red_from, green_from=green_from)
    assert mean_angle(sm, mask, normals) <= 4.0
    wrong = photo_to_shapemap(photo, mask=mask)
    assert mean_angle(wrong, mask, normals) > 20


@pytest.mark.parametrize("method", ["guided", "bilateral"])
def test_denoise_keeps_the_error_small(truth, photos, method):
    # Measured 4.28 (guided, r=2) and 3.63 (bilateral) degrees against 2.96 without: the noise is
    # 1 code, so smoothing has little to gain; the bound checks it does no harm.
    mask, normals = truth
    sm = photo_to_shapemap(photos["rocket"][0], mask=mask, denoise=method, denoise_radius=2,
                           denoise_eps=1e-4)
    assert mean_angle(sm, mask, normals) <= 5.0


def test_dome_thickness_is_the_sphere_profile():
    # A disk of radius 60.5 px: d = sqrt(1 - r²), measured mean error 0.0045 and
    # max 0.095 (the outermost pixels, where the profile is steepest).
    h = w = 129
    ii, jj = np.mgrid[:h, :w]
    r = np.hypot(ii - 64, jj - 64) / 60.5
    disk = r < 1
    d = dome_thickness(disk)
    assert np.abs(d - np.sqrt(np.clip(1 - r**2, 0, 1)))[disk].max() < 0.1
    assert np.abs(d - np.sqrt(np.clip(1 - r**2, 0, 1)))[disk].mean() < 0.01


@pytest.mark.parametrize("outside, paint", [("yellow", (1, 1, 0)), ("neutral", (0, 0, 0))])
def test_outside_is_painted(truth, photos, outside, paint):
    mask, _ = truth
    sm = photo_to_shapemap(photos["rocket"][0], mask=mask, outside=outside, thickness=0.5)
    outside_px = sm.data[sm.c == 0][:, :3]
    np.testing.assert_array_equal(outside_px, np.broadcast_to(paint, outside_px.shape))
    assert np.all(sm.d[sm.c > 0] == 0.5)


def test_cli_writes_map_mask_and_preview(tmp_path, photos, truth):
    mask, normals = truth
    render.write_image(tmp_path / "photo.png", photos["astronaut"][0] / np.float32(255))
    out = tmp_path / "shape.png"
    status = main([str(tmp_path / "photo.png"), "-o", str(out), "--thickness", "dome",
                   "--save-mask", str(tmp_path / "mask.png"), "--preview", str(tmp_path / "p.png"),
                   "--quiet"])
    assert status == 0
    assert render.image_bits(out) == 16
    sm = render.read_shapemap(out)
    assert iou(sm, mask) >= 0.98 and mean_angle(sm, mask, normals) <= 4.0
    assert render.read_image(tmp_path / "p.png").shape == SHAPE + (3,)
    assert render.read_image(tmp_path / "mask.png").shape[:2] == SHAPE


def test_cli_reads_a_jpeg_photo(tmp_path, photos, truth):
    # A camera JPEG (Pillow, quality 90, 4:2:0 chroma) with the automatic mask. Measured
    # IoU 0.988 and mean angle 4.41 degrees (3.4 at quality 95, 5.45 at 85).
    from PIL import Image

    mask, normals = truth
    Image.fromarray(photos["astronaut"][0]).save(tmp_path / "photo.jpg", quality=90)
    assert main([str(tmp_path / "photo.jpg"), "-o", str(tmp_path / "s.png"), "--quiet"]) == 0
    sm = render.read_shapemap(tmp_path / "s.png")
    assert iou(sm, mask) >= 0.98 and mean_angle(sm, mask, normals) <= 6.0


def test_cli_key_colour_and_thickness_flags(tmp_path, photos, truth):
    mask, normals = truth
    render.write_image(tmp_path / "blue.png", photos["bluescreen"][0] / np.float32(255))
    out = tmp_path / "s.png"
    assert main([str(tmp_path / "blue.png"), "-o", str(out), "--key-color", "40,60,200",
                 "--blue", "0.3", "--outside", "neutral", "--quiet"]) == 0
    sm = render.read_shapemap(out)
    assert iou(sm, mask) >= 0.98 and mean_angle(sm, mask, normals) <= 4.0
    assert np.abs(sm.d[sm.c > 0] - 0.3).max() <= 0.5 / 65535 + 1e-7
    ramp = np.tile(np.linspace(0, 1, SHAPE[1], dtype=np.float32), (SHAPE[0], 1))
    render.write_image(tmp_path / "d.png", ramp, bits=16)
    assert main([str(tmp_path / "blue.png"), "-o", str(out), "--thickness", str(tmp_path / "d.png"),
                 "--quiet"]) == 0
    sm = render.read_shapemap(out)
    assert np.abs(sm.d - ramp)[sm.c > 0].max() <= 1 / 65535 + 1e-6


def test_bad_flags(tmp_path, capsys, photos):
    render.write_image(tmp_path / "photo.png", photos["rocket"][0] / np.float32(255))
    assert "not both" in _bad(tmp_path, capsys, [str(tmp_path / "photo.png"), "--blue", "0.3",
                                                 "--thickness", "dome"])
    assert "in [0, 1]" in _bad(tmp_path, capsys, [str(tmp_path / "photo.png"), "--blue", "2"])


def _bad(tmp_path, capsys, args):
    out = tmp_path / "out.png"
    status = main([*args, "-o", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert status == 2
    assert not out.exists()
    assert err.count("\n") == 1 and err.startswith("photo2shapemap: error:") and "Traceback" not in err
    return err


def test_bad_input_greyscale(tmp_path, capsys, photos):
    grey = photos["rocket"][0].mean(axis=2) / 255
    render.write_image(tmp_path / "grey.png", grey)
    assert "greyscale" in _bad(tmp_path, capsys, [str(tmp_path / "grey.png")])
    render.write_image(tmp_path / "grey3.png", np.dstack([grey] * 3))
    assert "greyscale" in _bad(tmp_path, capsys, [str(tmp_path / "grey3.png")])


def test_bad_input_no_object(tmp_path, capsys):
    flat = np.zeros((64, 80, 3), np.float32)
    flat[..., 2] = 0.8
    flat[..., 0] = 0.1
    render.write_image(tmp_path / "flat.png", flat)
    assert "no object" in _bad(tmp_path, capsys, [str(tmp_path / "flat.png")])


def test_bad_input_mask_of_another_size(tmp_path, capsys, photos):
    render.write_image(tmp_path / "photo.png", photos["rocket"][0] / np.float32(255))
    render.write_image(tmp_path / "mask.png", np.ones((10, 12), np.float32))
    err = _bad(tmp_path, capsys, [str(tmp_path / "photo.png"), "--mask", str(tmp_path / "mask.png")])
    assert "same size" in err


def test_bad_input_unreadable(tmp_path, capsys):
    (tmp_path / "broken.png").write_bytes(b"not a png")
    _bad(tmp_path, capsys, [str(tmp_path / "broken.png")])
    _bad(tmp_path, capsys, [str(tmp_path / "missing.png")])


# ---- camera effects (issue 20): shot + read noise in linear light, JPEG 85, white balance ----

@pytest.fixture(scope="module")
def noise_free(objects):
    """The rocket scene rendered without any sensor noise (uint8 sRGB)."""
    return scenes.render_scene(objects, shape=SHAPE, background="rocket", noise=0)


def _local_plane(values, sel, sigma):
    """Per pixel, the Gaussian-weighted (sigma px) least-squares plane a + b di + c dj
    through `values` (H, W, C) over the pixels `sel`, evaluated at the pixel."""
    h, w = sel.shape
    ii, jj = np.mgrid[:h, :w].astype(np.float64)
    wt = sel.astype(np.float64)

    def g(a):
        return cv2.GaussianBlur(a, (0, 0), sigma)

    s0, si, sj = g(wt), g(wt * ii), g(wt * jj)
    sii, sjj, sij = g(wt * ii * ii), g(wt * jj * jj), g(wt * ii * jj)
    mi, mj = si - ii * s0, sj - jj * s0  # moments about the pixel itself
    mii = sii - 2 * ii * si + ii * ii * s0
    mjj = sjj - 2 * jj * sj + jj * jj * s0
    mij = sij - ii * sj - jj * si + ii * jj * s0
    m = np.stack([np.stack([s0, mi, mj], -1), np.stack([mi, mii, mij], -1),
                  np.stack([mj, mij, mjj], -1)], -2) + np.eye(3) * 1e-9
    out = np.zeros(values.shape)
    for k in range(values.shape[2]):
        f = np.where(sel, values[:, :, k], 0)
        b0 = g(wt * f)
        rhs = np.stack([b0, g(wt * ii * f) - ii * b0, g(wt * jj * f) - jj * b0], -1)[..., None]
        out[:, :, k] = np.linalg.solve(m, rhs)[..., 0, 0]
    return out


def rim_roughness(sm, mask, normals):
    """(rim band, interior) angular roughness in degrees: the estimate's deviation from
    its own local smooth fit, against the same for the truth.

    With E = n_est - n_true (3D unit normals, n_est = (x, y, sqrt(1 - x² - y²))),
    the roughness at a pixel is |E - P(E)| in degrees (small angles), P(E) the
    Gaussian-weighted (sigma 1.5 px) least-squares plane through E over the measured
    area (the true silhouette shrunk by 2 px, inside the recovered mask, as in
    `mean_angle`), evaluated at the pixel. P is linear, so E - P(E) is the estimate's
    deviation from its own local fit minus the truth's from its own: the truth's
    curvature, which grows without bound at the outline, cancels, and so does any
    error that is smooth on the scale of the window, even one that grows steeply
    towards the outline as a constant error in x, y does once z = sqrt(1 - x² - y²)
    magnifies it (the previous measure, the angle minus its Gaussian average,
    counted that as roughness). What is left is speckle: isolated outliers and
    noise. RMS over the 3-px band inside the rim (2 to 5 px in) and over the
    interior (more than 5 px in).
    """
    x, y = sm.x.astype(np.float64), sm.y.astype(np.float64)
    est = np.dstack([x, y, np.sqrt(np.clip(1 - x * x - y * y, 0, 1))])
    est /= np.linalg.norm(est, axis=2, keepdims=True)
    sel = ndimage.binary_erosion(mask, iterations=2) & (sm.c >= 0.5)
    e = est - normals
    r = np.degrees(np.linalg.norm(e - _local_plane(e, sel, 1.5), axis=2))
    inner = ndimage.binary_erosion(mask, iterations=5)
    band = sel & ~inner
    return float(np.sqrt((r[band] ** 2).mean())), float(np.sqrt((r[inner & sel] ** 2).mean()))


# Measured (256x192, rocket, given mask, seed 0), mean angle none -> auto (auto without
# the rim's fit, rim_sigma=0, in brackets): white balance only 2.99 -> 2.99 (auto leaves
# a clean photo alone), JPEG 85 only 5.16 -> 3.56 (4.06), noise level 1 / 2 / 3 (PNG)
# 3.39 / 5.47 / 10.13 -> 3.38 / 3.79 / 3.43 (3.46 / 3.88 / 3.52), everything at level 3:
# 8.05 -> 3.70 (4.16). (With the tangential smoother before the fit: 3.71, 3.55 / 4.06 /
# 3.72 and 4.54; the JPEG-only and level-3 bounds were 4.5 and 5.0.)
@pytest.mark.parametrize("effects, bound", [
    (dict(level=0, jpeg_quality=None), 3.5),
    (dict(level=0, jpeg_quality=85, white_balance=(1, 1, 1)), 4.0),
    (dict(level=1, jpeg_quality=None, white_balance=(1, 1, 1)), 4.0),
    (dict(level=2, jpeg_quality=None, white_balance=(1, 1, 1)), 4.5),
    (dict(level=3, jpeg_quality=None, white_balance=(1, 1, 1)), 4.5),
    (dict(level=3), 4.5)])
def test_camera_effects_have_bounds(noise_free, truth, effects, bound):
    mask, normals = truth
    photo = scenes.camera_effects(noise_free, **effects)
    assert mean_angle(photo_to_shapemap(photo, mask=mask), mask, normals) <= bound


def test_middle_noise_costs_under_half_a_degree(noise_free, truth):
    # The same camera (JPEG 85, white balance off by 4 % / 5 %) with and without
    # sensor noise at level 2 (a phone at ISO 800): measured 3.28 (no sensor noise)
    # and 3.38 degrees (level 2) with --denoise auto (3.83 and 3.96 without the rim's
    # fit); 5.05 and 5.23 with none. The noise-free PNG measures 2.99: JPEG, not the
    # sensor, is what costs most.
    mask, normals = truth
    clean = mean_angle(photo_to_shapemap(scenes.camera_effects(noise_free, level=0), mask=mask),
                       mask, normals)
    noisy = mean_angle(photo_to_shapemap(scenes.camera_effects(noise_free, level=2), mask=mask),
                       mask, normals)
    assert noisy <= clean + 0.5


# Rim band / interior roughness (`rim_roughness`, degrees) and mean angle, rocket scene,
# true mask; --denoise none | auto without the rim's fit (rim_sigma=0) | auto as it is
# (rim_sigma 2.5 px: `smooth_rim`, levels taken before it):
#   noise-free PNG    2.01/0.64 (3.13x) 2.91 | same | same (auto does nothing)
#   level 1 PNG       4.65/2.48 (1.87x) 3.39 | 1.53/0.59 (2.58x) 3.46 | 1.51/0.64 (2.34x) 3.38
#   level 2 PNG       7.12/4.40 (1.62x) 5.47 | 1.64/0.72 (2.27x) 3.88 | 1.55/0.72 (2.14x) 3.79
#   level 3 PNG      10.64/7.82 (1.36x) 10.13 | 1.97/0.83 (2.38x) 3.52 | 1.59/0.79 (2.03x) 3.43
#   JPEG 85 + wb      7.47/2.50 (2.99x) 5.05 | 6.10/2.09 (2.92x) 3.83 | 1.56/1.35 (1.16x) 3.28
#   level 2 + JPEG    7.95/2.95 (2.70x) 5.23 | 6.13/2.22 (2.76x) 3.96 | 1.52/1.56 (0.97x) 3.38
#   level 3 + JPEG   10.11/5.14 (1.97x) 8.05 | 4.15/1.64 (2.53x) 4.16 | 1.60/1.20 (1.34x) 3.70
# (The tangential smoother before it: 1.82x at level 2 + JPEG.) The PNG rows stay near
# 2x: their interior is very smooth (0.24 deg on the sphere after the bilateral filter),
# and what is left in their band is mostly the blob's, where the scene departs from
# Lambert's half-space shading (its concave rim, 2.0 deg alone), as in the noise-free PNG
# (3.13x: 8-bit rounding is white noise where the shading changes fast; forcing the fit
# on it, denoise none + rim_sigma 2.5, gives 1.55/0.64 (2.42x), 2.86 deg).
def test_denoise_smooths_the_rim_band(noise_free, truth):
    mask, normals = truth
    photo = scenes.camera_effects(noise_free, level=2)
    before = rim_roughness(photo_to_shapemap(photo, mask=mask, denoise="none"), mask, normals)
    plain = rim_roughness(photo_to_shapemap(photo, mask=mask, rim_sigma=0), mask, normals)
    after = rim_roughness(photo_to_shapemap(photo, mask=mask), mask, normals)
    assert after[0] < 0.3 * before[0] and after[0] < 0.4 * plain[0]
    assert after[0] / after[1] <= 1.5 and after[1] < before[1]


def test_the_rim_fit_keeps_a_linear_field_and_the_inside():
    # A disk whose values are noise: within 6 px of the outline the local plane
    # averages it (measured std 0.97 -> 0.19 in the outer 3 px), more than 9 px in
    # nothing moves; a linear ramp comes back exactly (measured 8e-7), the one-sided
    # windows at the outline included.
    yy, xx = np.mgrid[:64, :64]
    r = np.hypot(yy - 32, xx - 32)
    disk = r < 25
    v = np.random.default_rng(0).normal(0, 1, (64, 64, 1)).astype(np.float32)
    out = smooth_rim(v, disk, disk, sigma=2.5, band=6)
    assert out[disk & (r > 22)].std() < 0.25 * v[disk & (r > 22)].std()
    np.testing.assert_array_equal(out[r < 15], v[r < 15])
    np.testing.assert_array_equal(out[~disk], v[~disk])
    ramp = np.dstack([0.01 * xx - 0.02 * yy, 0.03 * yy]).astype(np.float32)
    np.testing.assert_allclose(smooth_rim(ramp, disk, disk, sigma=2.5, band=6), ramp, atol=1e-5)
    # Each part's plane is its own: a second disk's values (another albedo) never come in.
    other = np.hypot(yy - 32, xx - 62) < 4
    parts = disk.astype(np.int32) + 2 * other
    both = np.where(other[..., None], 10 + ramp, ramp)
    out = smooth_rim(both, disk | other, disk | other, sigma=2.5, band=6, parts=parts)
    np.testing.assert_allclose(out[disk], ramp[disk], atol=1e-5)
    # A part one pixel wide: the slope across it is undetermined, a line along it is fitted.
    line = np.zeros((20, 40), bool)
    line[8, 5:35] = True
    along = np.tile(np.float32(0.1) * np.arange(40, dtype=np.float32), (20, 1))[..., None]
    np.testing.assert_allclose(smooth_rim(along, line, line, sigma=2.5, band=6), along, atol=1e-5)


def _red_green_ball(*, noise=0.0, bits=8, size=128, radius=50.0, albedo=0.8):
    """A Lambertian ball under the two half-space lights, drawn analytically: linear
    red = albedo (1 + x) / 2, green = albedo (1 + y) / 2, x = (col - c) / R, y = (c - row) / R
    at pixel centres; optional Gaussian noise in linear light, then sRGB codes of
    `bits` bits (None: the linear float image). Returns (photo, mask, x, y)."""
    rows, cols = np.mgrid[:size, :size] + 0.5 - size / 2
    x, y = cols / radius, -rows / radius
    ball = x * x + y * y < 1
    lin = np.where(ball[..., None], np.dstack([albedo * (1 + x) / 2, albedo * (1 + y) / 2,
                                               0 * x]), 0.2)
    lin = np.clip(lin + np.random.default_rng(0).normal(0, noise, lin.shape), 0, 1)
    if bits is None:
        return lin.astype(np.float32), ball, x, y
    enc = np.where(lin <= 0.0031308, lin * 12.92, 1.055 * lin ** (1 / 2.4) - 0.055)
    return np.rint(enc * 255).astype(np.uint8), ball, x, y


@pytest.mark.parametrize("noise, bits, xy_bound, angle_bound", [
    (0.0, None, 1e-5, 0.01), (0.0, 8, 0.005, 0.4), (0.005, 8, 0.005, 0.5)])
def test_the_rim_fit_on_an_analytic_sphere(noise, bits, xy_bound, angle_bound):
    # The truth is known exactly, so the rim's fit (rim_sigma 2.5, the default under
    # --denoise auto; here alone, after no denoising) is measured against it, 2-5 px
    # inside the outline: RMS |(x, y) - truth| and the mean 3D angle.
    # Measured without -> with the fit: linear float photo 0 -> 0 and 0.002 -> 0.002 deg
    # (a sphere's x, y are linear in the image: the fit leaves them to float rounding,
    # max 3e-6 over the whole band and its fade); 8-bit codes 0.0062 -> 0.0028 and
    # 0.67 -> 0.29 deg (the rounding's noise, which 1/z magnifies); noise 0.005 in
    # linear light 0.0187 -> 0.0030 and 1.98 -> 0.30 deg.
    photo, ball, x, y = _red_green_ball(noise=noise, bits=bits)
    dist = cv2.distanceTransform(ball.astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    band = ball & (dist > 2) & (dist <= 5)
    z = np.sqrt(np.clip(1 - x * x - y * y, 0, 1))

    def errors(sm):
        rms = float(np.sqrt(((sm.x - x) ** 2 + (sm.y - y) ** 2)[band].mean()))
        n = np.dstack([sm.x, sm.y, np.sqrt(np.clip(1 - sm.x ** 2 - sm.y ** 2, 0, 1))])
        cos = (n * np.dstack([x, y, z])).sum(axis=2) / np.linalg.norm(n, axis=2)
        return rms, float(np.degrees(np.arccos(np.clip(cos, -1, 1)))[band].mean())

    kw = dict(mask=ball, linear=bits is None, levels=(0, 0.8), denoise="none")
    plain = photo_to_shapemap(photo, rim_sigma=0, **kw)
    fitted = photo_to_shapemap(photo, rim_sigma=2.5, **kw)
    (rms0, angle0), (rms1, angle1) = errors(plain), errors(fitted)
    assert rms1 <= xy_bound and angle1 <= angle_bound
    if bits is None:
        on = ball & (dist <= 9)
        np.testing.assert_allclose(fitted.x[on], x[on], atol=1e-5)
        np.testing.assert_allclose(fitted.y[on], y[on], atol=1e-5)
    else:
        assert rms1 < 0.5 * rms0 and angle1 < 0.6 * angle0
    deep = ball & (dist > 9.5)  # beyond the band and its fade nothing moves
    np.testing.assert_array_equal(fitted.data[deep], plain.data[deep])


def test_noise_estimate_follows_the_level(noise_free, truth):
    # Linear noise over the object (red, green): measured level 0 (PNG) 0.44e-3 /
    # 0.35e-3 (below the 1e-3 floor: no denoising), level 2 + JPEG 2.70e-3 / 1.95e-3,
    # level 3 + JPEG 4.94e-3 / 4.17e-3.
    mask, _ = truth
    sig = [estimate_noise(srgb_to_linear(scenes.camera_effects(noise_free, **kw) / np.float32(255))
                          [:, :, :2], mask).mean()
           for kw in (dict(level=0, jpeg_quality=None), dict(level=2), dict(level=3))]
    assert sig[0] < 1e-3 < sig[1] < sig[2]
    assert auto_denoise(sig[0])[0] == "none"


def test_denoise_none_is_the_photo_as_it_is(noise_free, truth, tmp_path):
    # --denoise none reproduces the output before --denoise auto: in the trusted
    # area (mask shrunk by 1 px) x is exactly the levelled linear red, no smoothing.
    mask, _ = truth
    photo = scenes.camera_effects(noise_free, level=2, jpeg_quality=None)
    sm = photo_to_shapemap(photo, mask=mask, denoise="none", levels=(0.0, 0.8))
    lin = srgb_to_linear(photo / np.float32(255))
    trusted = ndimage.binary_erosion(mask, structure=np.ones((3, 3)))
    expect = np.clip(lin[:, :, 0] / np.float32(0.8), 0, 1) * 2 - 1
    np.testing.assert_allclose(sm.x[trusted], expect[trusted], rtol=0, atol=1e-6)
    smoothed = photo_to_shapemap(photo, mask=mask, levels=(0.0, 0.8))
    assert np.abs(smoothed.x - sm.x)[trusted].max() > 0.01
    # A clean photo: auto picks none, to the bit.
    clean = scenes.camera_effects(noise_free, level=0, jpeg_quality=None)
    np.testing.assert_array_equal(photo_to_shapemap(clean, mask=mask).data,
                                  photo_to_shapemap(clean, mask=mask, denoise="none").data)
    # The CLI flag is the same thing.
    render.write_image(tmp_path / "p.png", photo / np.float32(255))
    render.write_image(tmp_path / "m.png", mask.astype(np.float32))
    assert main([str(tmp_path / "p.png"), "--mask", str(tmp_path / "m.png"), "--denoise", "none",
                 "--levels", "0,0.8", "-o", str(tmp_path / "s.npy"), "--quiet"]) == 0
    np.testing.assert_allclose(render.read_shapemap(tmp_path / "s.npy").data, sm.data, atol=1e-6)
