"""The mock3d profile against an independent transcription of docs/mock3d_arithmetic.md (tests/reference_mock3d.py)."""

import math
import warnings

import numpy as np
import pytest

import shapemaps.render as render
from reference_mock3d import mock3d_render as oracle

H, W = 17, 24  # a non-square canvas
TOL = 1 / 255
ILL = 0.05  # d_z below this: the plane lookup divides by d_z (ill-conditioned), bounded separately


def smooth(h, w, seed, channels=3):
    """A smooth colourful image (so bilinear differences stay small)."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:h, 0:w] / np.array([h, w]).reshape(2, 1, 1)
    out = np.empty((h, w, channels), np.float32)
    for k in range(channels):
        a, b, c = rng.uniform(1, 4, 3)
        out[..., k] = 0.5 + 0.45 * np.sin(a * 6.3 * x + b * 3.1 * y + c)
    return out


def ball(h=H, w=W, *, alpha=True):
    """A shape map in the page's encoding: a ball over the canvas (normals down to the rim and beyond)."""
    y, x = np.mgrid[0:h, 0:w]
    u = ((x + 0.5) / w - 0.48) / 0.42
    v = (0.5 - (y + 0.5) / h) / 0.45
    r = np.hypot(u, v)
    theta = np.minimum(r, 1.15) * (math.pi / 2) * 1.05  # past 90°: d_z < 0 near the rim
    phi = np.arctan2(v, u)
    d = np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], -1)
    rgb = (d + 1) / 2
    mask = np.clip((1.1 - r) * 6, 0, 1)
    rgb[mask == 0] = (1.0, 1.0, 0.0)  # the paper's yellow outside
    if not alpha:
        return rgb.astype(np.float32)
    return np.dstack([rgb, mask]).astype(np.float32)


def images(*, shape=None, alpha_image=True, dark_hw=(H, W)):
    rng = np.random.default_rng(3)
    out = {
        "shape": ball() if shape is None else shape,
        "dark": np.dstack([smooth(*dark_hw, 1) * 0.4, np.full(dark_hw, 0.7, np.float32)]),
        "bright": np.dstack([smooth(*dark_hw, 2), np.full(dark_hw, 0.9, np.float32)]),
        "reflection": smooth(13, 9, 4),  # other sizes than the canvas
        "refraction": smooth(31, 20, 5),
        "alpha": None,
    }
    if alpha_image:
        region = np.zeros((H, W, 3), np.float32)
        region[:, : W // 3, 0] = 1
        region[:, W // 3 : 2 * W // 3, 1] = 1
        region[:, 2 * W // 3 :, 2] = rng.uniform(0.3, 1, (H, W - 2 * W // 3))
        out["alpha"] = region
    return out


LIGHTS = [
    {"mouseXY": [0.34, -0.0746], "pointLightDis": 0.5, "color": [1.0, 0.9, 0.8], "intensity": 0.8, "decay": 0.3,
     "diffuse": True, "specular": True},
    {"mouseXY": [-0.3, 0.25], "pointLightDis": 0.2, "color": [0.2, 0.4, 1.0], "intensity": 0.6, "decay": 0.9,
     "diffuse": True, "specular": False},
    {"mouseXY": [0.1, 0.4], "pointLightDis": 0.9, "color": [1.0, 0.2, 0.1], "intensity": 1.0, "decay": 0.0,
     "diffuse": False, "specular": True},
]

BASE = dict(render.MOCK3D_UNIFORMS)
CASES = {
    # every preset's setting: plane reflection, positive logIOR, styleBright < styleDark
    "plane+": dict(logIOR=0.27, BGdis=0.6, FGdis=0.22, FGshiftX=-0.11, FGscaleX=0.6, FGscaleY=0.67,
                   fresnelC=0.53, alphaR=0.0, alphaG=1.0, alphaB=0.4),
    "hemisphere-": dict(logIOR=-0.6, reflMap=2, FGdis=0.9, fresnelIntensity=-0.4, styleBright=0.8, styleDark=0.2,
                        alphaR=0.5, alphaG=0.2, alphaB=0.9, fresnelB=0.4, fresnelC=0.7),
    "wraps": dict(logIOR=0.9, BGdis=1.0, FGdis=1.5, FGshiftX=0.7, FGshiftY=-0.8, FGscaleX=0.1, FGscaleY=0.0,
                  fresnelIntensity=0.5, styleBright=0.3, styleDark=0.6),
    "logIOR0": dict(logIOR=0.0, reflMap=2, FGdis=0.3, fresnelIntensity=0.2),
    "negative-full": dict(logIOR=-1.0, BGdis=0.3, FGshiftY=0.5, fresnelIntensity=-1.0, alphaB=0.0),
    "lightsOnly": dict(lightsOnly=True, styleBright=0.2, styleDark=0.9),
    "checkFresnel": dict(checkFresnel=True, logIOR=0.5, fresnelIntensity=0.3),
}


def profile(imgs, uniforms, lights):
    comp = render.mock3d_compositor(imgs["shape"], imgs["dark"], imgs["bright"], imgs["reflection"],
                                    imgs["refraction"], imgs["alpha"])
    return comp.render(profile="mock3d", mock3d={**uniforms, "lights": lights})


def compare(out, truth, dz, shape):
    """Worst error where the lookups are well conditioned, worst where not (inside the mask), their count."""
    err = np.abs(out.astype(np.float64) - truth).max(axis=2)
    good = (dz >= ILL) | (shape[..., 3] == 0 if shape.shape[2] == 4 else False)
    return err[good].max(), (err[~good].max() if (~good).any() else 0.0), int((~good).sum())


SEEN = set()


@pytest.mark.parametrize("name", list(CASES))
def test_profile_matches_the_transcription(name):
    u = {**BASE, **CASES[name]}
    lights = LIGHTS if name != "logIOR0" else LIGHTS[:1]
    imgs = images()
    out = profile(imgs, u, lights)
    assert out.shape == (H, W, 3) and out.dtype == np.float32
    seen = set()
    truth, dz = oracle(imgs, u, [{**render.Mock3DLight().to_dict(), **li} for li in lights], seen)
    SEEN.update(seen)
    worst, worst_ill, n_ill = compare(out, truth, dz, imgs["shape"])
    # measured: worst ≤ 1.3e-7 in every case (float64 geometry, float32 images on both sides)
    assert worst <= TOL, (name, worst)
    # d_z < 0.05 inside the mask (88 of 408 pixels): measured ≤ 1.0e-7, the same float64 arithmetic
    # dividing by a small d_z (a float32 shape map would make it ~3e-5: the rim amplifies rounding)
    assert n_ill > 0 and worst_ill <= TOL, (name, worst_ill, n_ill)


def test_every_branch_is_exercised():
    seen = set()
    for name, case in CASES.items():
        oracle(images(), {**BASE, **case}, [{**render.Mock3DLight().to_dict(), **li} for li in LIGHTS], seen)
    assert {"fresnel-1", "fresnel-2", "fresnel-3", "wrap-low", "wrap-high"} <= seen, seen


def test_rgb_shape_map_without_alpha_has_mask_one():
    imgs = images(shape=ball(alpha=False))
    u = {**BASE, **CASES["plane+"]}
    out = profile(imgs, u, LIGHTS)
    truth, dz = oracle(imgs, u, LIGHTS)
    worst, worst_ill, _ = compare(out, truth, dz, imgs["shape"])
    assert worst <= TOL and worst_ill <= TOL


def test_paintings_of_another_size_are_stretched_with_a_warning():
    imgs = images(dark_hw=(9, 31))
    u = {**BASE, **CASES["hemisphere-"]}
    with pytest.warns(render.Mock3DWarning, match="stretched"):
        out = profile(imgs, u, LIGHTS)
    truth, dz = oracle(imgs, u, LIGHTS)
    worst, worst_ill, _ = compare(out, truth, dz, imgs["shape"])
    assert worst <= TOL and worst_ill <= TOL


def test_a_light_drag_reuses_the_light_independent_lookups():
    imgs = images()
    comp = render.mock3d_compositor(imgs["shape"], imgs["dark"], imgs["bright"], imgs["reflection"],
                                    imgs["refraction"], imgs["alpha"])
    u = {**BASE, **CASES["plane+"]}
    comp.render(profile="mock3d", mock3d={**u, "lights": LIGHTS})
    refraction = comp._cache["mock3d-refraction"]
    geometry = comp._cache["mock3d-geometry"][None]
    moved = [LIGHTS[0], {**LIGHTS[1], "mouseXY": [0.0, 0.1]}, LIGHTS[2]]  # not light 0: reflection stays too
    comp.render(profile="mock3d", mock3d={**u, "lights": moved})
    assert comp._cache["mock3d-geometry"][None] is geometry
    assert len(comp._cache["mock3d-refraction"]) == 1 and comp._cache["mock3d-refraction"] == refraction
    assert len(comp._cache["mock3d-reflection"]) == 1
    assert len(comp._cache["mock3d-lights"]) == 2
    assert len(comp._cache["mock3d-light-0"]) == 1 and len(comp._cache["mock3d-light-2"]) == 1  # not recomputed
    assert len(comp._cache["mock3d-light-1"]) == 2


@pytest.mark.parametrize("bad, match", [
    ({"logIOR": 1.5}, "logIOR"),
    ({"logIOR": "0.2"}, "logIOR"),
    ({"reflMap": 3}, "reflMap"),
    ({"lightsOnly": 1}, "lightsOnly"),
    ({"fresnelB": 1.2}, "fresnelB"),
    ({"FGdis": [1]}, "FGdis"),
    ({"gloss": 1}, "gloss.*known: logIOR"),
    ({"lights": [{}] * 15}, "14 lights"),
    ({"lights": [{"mouseXY": [0, 0], "colour": [1, 1, 1]}]}, "colour.*known: mouseXY"),
    ({"lights": [{"mouseXY": "0,0"}]}, "mouseXY"),
    ({"lights": [{"diffuse": "yes"}]}, "diffuse"),
    ({"lights": [{"intensity": -1}]}, "intensity"),
])
def test_bad_settings_name_the_key(bad, match):
    with pytest.raises(render.ShapemapError, match=match):
        render.mock3d_settings(bad)


def test_no_warnings_on_matching_sizes():
    imgs = images()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        profile(imgs, BASE, LIGHTS[:1])
