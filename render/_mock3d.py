"""The `mock3d` render profile: a scene shown as the paper authors' program, Mock3D, shows it.

Mock3D (a WebGL page, 2016) is where the paper's painted results were made;
``docs/mock3d_arithmetic.md`` gives its arithmetic, and this module follows it term by term:
the half-vector normal, the page's lights, specular, alpha control, plane and
hemisphere reflection with their shift, scale and always-flipping wrap,
"Ergun's" refraction with BGdis, the piecewise Fresnel and the final mix.
It is a profile of :class:`render.Compositor` (``profile="mock3d"``), not a
second compositor: it samples through :func:`render._sample.sample` and keeps
what does not change in ``Compositor._cached``, so that dragging a light
recomputes the lights (and the reflection, which follows light 0) only.

Coordinates are the page's: a canvas of the shape map's size, (s, t) in the
unit square with t up, every image stretched over it (bilinear, clamp to edge,
texel centres). The image roles map onto the compositor's inputs:
``background`` is the refraction image (refracted, and plain outside the
mask), ``environment`` the reflection image, ``dark``/``bright``/
``alpha_control`` the paintings and the region image.
"""

import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import _validate as V
from ._dtype import check_image
from ._errors import ShapemapError
from ._lights import MOCK3D_MAX_LIGHTS, Mock3DLight
from ._sample import sample

#: The page's uniforms with their defaults (docs/mock3d_arithmetic.md "Defaults and ranges").
MOCK3D_UNIFORMS = {
    "logIOR": 0.25,
    "BGdis": 0.6,
    "FGdis": 0.2,
    "reflMap": 1,
    "FGshiftX": 0.0,
    "FGshiftY": 0.0,
    "FGscaleX": 0.5,
    "FGscaleY": 0.5,
    "fresnelIntensity": 0.0,
    "fresnelB": 0.3,
    "fresnelC": 0.6,
    "styleBright": 0.0,
    "styleDark": 1.0,
    "alphaR": 1.0,
    "alphaG": 1.0,
    "alphaB": 1.0,
    "lightsOnly": False,
    "checkFresnel": False,
}
#: The page's slider ranges (documentation; only logIOR, fresnelB and fresnelC are enforced).
MOCK3D_RANGES = {
    "logIOR": (-1, 1), "BGdis": (0, 1), "FGdis": (0, 5), "FGshiftX": (-1, 1), "FGshiftY": (-1, 1),
    "FGscaleX": (0, 1), "FGscaleY": (0, 1), "fresnelIntensity": (-1, 1), "fresnelB": (0, 1),
    "fresnelC": (0, 1), "styleBright": (0, 1), "styleDark": (0, 1), "alphaR": (0, 1), "alphaG": (0, 1),
    "alphaB": (0, 1),
}
_ENFORCED = ("logIOR", "fresnelB", "fresnelC")  # beyond these the page's arithmetic breaks down
_BOUND = 1e6  # every other number: finite and at most this large (render/_validate.py's rule)
REFL_MAPS = {1: "plane", 2: "hemisphere"}
#: The images of a Mock3D scene, in the page's order; all but alpha are required.
MOCK3D_IMAGES = ("dark", "bright", "shape", "reflection", "refraction", "alpha")
SPECULAR_POWER = 200


@dataclass(frozen=True)
class Mock3DSettings:
    """The page's uniforms and lights, checked (see :func:`mock3d_settings`)."""

    uniforms: tuple  # (name, value) pairs in MOCK3D_UNIFORMS order
    lights: tuple  # of Mock3DLight

    def __getitem__(self, name):
        return dict(self.uniforms)[name]

    def as_dict(self):
        """Uniforms by name plus ``lights`` as a list of dicts (the scene-file form)."""
        return {**dict(self.uniforms), "lights": [light.to_dict() for light in self.lights]}


def mock3d_settings(value=None, **uniforms):
    """Check Mock3D uniforms and lights and fill in the page's defaults.

    Parameters
    ----------
    value : Mock3DSettings or dict, optional
        Uniforms by the page's names (:data:`MOCK3D_UNIFORMS`), and ``lights``:
        a list of :class:`render.Mock3DLight` or dicts with
        :data:`render.MOCK3D_LIGHT_KEYS` (default: one light with the page's
        defaults; at most 14).
    **uniforms
        More uniforms, overriding `value`.

    Returns
    -------
    Mock3DSettings

    Examples
    --------
    >>> m = mock3d_settings({"logIOR": -0.4, "lights": [{"mouseXY": [0.1, 0.2]}]})
    >>> m["logIOR"], m["FGdis"], m.lights[0].pointLightDis
    (-0.4, 0.2, 0.5)
    """
    if isinstance(value, Mock3DSettings):
        if not uniforms:
            return value
        value = value.as_dict()
    if value is None:
        value = {}
    if not isinstance(value, dict):
        raise ShapemapError(f"`mock3d` must be a table of the page's uniforms; got {value!r}")
    value = {**value, **uniforms}
    lights = value.pop("lights", None)
    unknown = set(value) - set(MOCK3D_UNIFORMS)
    if unknown:
        raise ShapemapError(f"unknown Mock3D uniform(s) {', '.join(sorted(map(str, unknown)))}; "
                            f"known: {', '.join(MOCK3D_UNIFORMS)}")
    out = []
    for name, default in MOCK3D_UNIFORMS.items():
        v = value.get(name, default)
        if isinstance(default, bool):
            v = V.boolean(v, f"`{name}`")
        elif name == "reflMap":
            if isinstance(v, bool) or v not in REFL_MAPS:
                raise ShapemapError(f"`reflMap` must be 1 (plane) or 2 (hemisphere); got {v!r}")
            v = int(v)
        else:
            if isinstance(v, str):  # a scene's number is a TOML number (V.number would parse a flag's text)
                raise ShapemapError(f"`{name}` must be a number; got {v!r}")
            lo, hi = MOCK3D_RANGES[name] if name in _ENFORCED else (-_BOUND, _BOUND)
            v = V.number(v, f"`{name}`", lo=lo, hi=hi)
        out.append((name, v))
    if lights is None:
        lights = [Mock3DLight()]
    if isinstance(lights, (dict, Mock3DLight)) or not isinstance(lights, (list, tuple)):
        raise ShapemapError(f"`lights` must be a list of lights; got {lights!r}")
    if not 1 <= len(lights) <= MOCK3D_MAX_LIGHTS:
        raise ShapemapError(f"a Mock3D scene has 1 to {MOCK3D_MAX_LIGHTS} lights; got {len(lights)}")
    lights = tuple(light if isinstance(light, Mock3DLight) else Mock3DLight.from_dict(light) for light in lights)
    return Mock3DSettings(tuple(out), lights)


# -- the page's arithmetic, on whole arrays ----------------------------------------

def canvas_st(hw):
    """The page's texel-centre coordinates of an (h, w) canvas: s = (j + ½)/w, t = 1 − (i + ½)/h (float64)."""
    h, w = hw
    s = (np.arange(w, dtype=np.float64) + 0.5) / w
    t = 1 - (np.arange(h, dtype=np.float64) + 0.5) / h
    return np.broadcast_to(s[None, :], (h, w)), np.broadcast_to(t[:, None], (h, w))


def lookup(image, s, t):
    """Sample `image` at unit-square (s, t), t up, whatever its size: bilinear, clamp to edge, texel centres."""
    h, w = image.shape[:2]
    return sample(image, np.asarray(s) * w - 0.5, (1 - np.asarray(t)) * h - 0.5, edge="clamp", exact=True)


def _normalize(v):
    norm = np.sqrt((v * v).sum(axis=-1, keepdims=True))
    return np.where(norm > 0, v / np.where(norm > 0, norm, 1), np.array([0.0, 0.0, 1.0]))


def mock3d_normal(rgb):
    """d = normalize(2·rgb − 1) and the half vector n = normalize(ẑ + d), float64 (h, w, 3) each.

    Examples
    --------
    >>> d, n = mock3d_normal(np.array([[[1.0, 0.5, 0.5]]]))
    >>> np.round(n[0, 0], 4)
    array([0.7071, 0.    , 0.7071])
    """
    d = _normalize(2 * np.asarray(rgb, np.float64)[..., :3] - 1)
    n = _normalize(d + np.array([0.0, 0.0, 1.0]))
    return d, n


def flip_wrap(c):
    """The page's wrap: a coordinate outside [0, 1] becomes 1 − fract(c) (always flipped)."""
    return np.where((c < 0) | (c > 1), 1 - (c - np.floor(c)), c)


def reflection_coords(n, s, t, *, refl_map, fg_dis, shift, scale, mouse):
    """Where the reflection image is read: the page's plane (1) or hemisphere (2) lookup, scaled, shifted, wrapped."""
    if refl_map == 1:
        r = 2 * n[..., 2:3] * n - np.array([0.0, 0.0, 1.0])  # = d
        rz = r[..., 2]
        rz = np.where(rz == 0, np.finfo(np.float64).tiny, rz)
        ox, oy = r[..., 0] / rz, r[..., 1] / rz
    else:
        nz = np.maximum(n[..., 2], np.finfo(np.float64).tiny)
        ox, oy = n[..., 0] / nz, n[..., 1] / nz
    mx, my = mouse
    rx = s + ox * fg_dis - 0.5 * mx
    ry = t + oy * fg_dis + 0.5 * my
    rx = (rx - 0.5) / 0.5 * (1 - scale[0]) - shift[0] + 0.5
    ry = (ry - 0.5) / 0.5 * (1 - scale[1]) - shift[1] + 0.5
    return flip_wrap(rx), flip_wrap(ry)


def refraction_coords(n, s, t, *, log_ior, bg_dis):
    """"Ergun's" refraction: where the refraction image is read (logIOR = 0 looks straight through)."""
    k = log_ior
    nx, ny, nz = n[..., 0], n[..., 1], n[..., 2]
    if k > 0:
        dx, dy, dz = k * nx, k * ny, k * nz - 1 - k
    elif k < 0:
        dx, dy, dz = k * nz * nx, k * nz * ny, -(1 - k) - k * (nx * nx + ny * ny)
    else:
        return s, t
    return s + dx / dz * 2 * bg_dis, t + dy / dz * 2 * bg_dis


def fresnel_weight(c, *, log_ior, fresnel_b, fresnel_c, fresnel_intensity):
    """The page's piecewise-linear Fresnel in c = n_z, then fresnelIntensity.

    Examples
    --------
    >>> fresnel_weight(np.array([1.0, 0.0]), log_ior=1, fresnel_b=0.3, fresnel_c=0.6, fresnel_intensity=0)
    array([0.3, 1. ])
    """
    N = (log_ior + 1) / 2
    A, B, C, D = 0.02 * (1 - N) + 0.30 * N, 0.0, 0.4 * (1 - N) + 1.0 * N, 1.0
    k1, k2 = math.sqrt(1 - fresnel_b ** 2), math.sqrt(1 - fresnel_c ** 2)

    def ramp(x, lo, hi):  # F of a piece; an empty piece (lo = hi) counts as its upper end
        return (x - lo) / (hi - lo) if hi > lo else np.ones_like(x)

    with np.errstate(invalid="ignore", divide="ignore"):
        f1 = A * ramp(c, k1, 1) + B * (1 - ramp(c, k1, 1))
        f2 = B * ramp(c, k2, k1) + C * (1 - ramp(c, k2, k1))
        f3 = C * ramp(c, 0, k2) + D * (1 - ramp(c, 0, k2))
    f = np.where(c >= k1, f1, np.where(c >= k2, f2, f3))  # exact boundaries: the nearest piece
    phi = fresnel_intensity
    return phi + f * (1 - phi) if phi > 0 else f * (1 + phi)


def light_term(n, s, t, light, *, style_bright, style_dark):
    """One light's share: its diffuse weight (h, w) (None without diffuse) and highlight (h, w) (None without)."""
    nx, ny, nz = n[..., 0], n[..., 1], n[..., 2]
    lx, ly, lz = light.position()
    tx, ty = lx - (s - 0.5), ly - (t - 0.5)  # light − P, P = (s − ½, t − ½, 0)
    dist = np.sqrt(tx * tx + ty * ty + lz * lz)
    inv = 1 / np.maximum(dist, np.finfo(np.float64).tiny)
    cos = (nx * tx + ny * ty + nz * lz) * inv  # n·vL, not clamped
    weight = spec = None
    if light.diffuse:
        span = style_bright - style_dark
        with np.errstate(invalid="ignore", divide="ignore"):
            ti = (cos - style_dark) / span if span != 0 else np.where(cos > style_dark, np.inf, -np.inf)
        weight = (1 - np.clip(ti, 0, 1)) * (light.intensity / (1 + 4 * light.decay * dist))
    if light.specular:
        rz = 2 * cos * nz - lz * inv  # R = −vL + 2(n·vL)n, its z
        spec = np.maximum(rz, 0) ** SPECULAR_POWER
    return weight, spec


def light_terms(n, s, t, lights, *, style_bright, style_dark, term=None):
    """The lights' sums: T (h, w, 4), starting at (0, 0, 0, 1), and the highlight (h, w, 3).

    `term(index, light)` may supply each light's :func:`light_term` (a cache).
    """
    T = np.zeros(n.shape[:2] + (4,), np.float64)
    T[..., 3] = 1
    spec = np.zeros(n.shape[:2] + (3,), np.float64)
    for index, light in enumerate(lights):
        weight, highlight = (term(index, light) if term is not None else
                             light_term(n, s, t, light, style_bright=style_bright, style_dark=style_dark))
        colour = np.array(light.color)
        if weight is not None:
            T[..., :3] += weight[..., None] * colour
            T[..., 3] += weight
        if highlight is not None:
            spec += highlight[..., None] * colour
    return T, spec


def alpha_control_factor(rgb, alpha_rgb):
    """(1 − r + αR·r)(1 − g + αG·g)(1 − b + αB·b) of the region image."""
    f = np.ones(rgb.shape[:2], np.float64)
    for k in range(3):
        f = f * (1 - rgb[..., k] + alpha_rgb[k] * rgb[..., k])
    return f


# -- inputs and the profile's render (called from Compositor.render) --------------

def _rgba(image, dtype=np.float32):
    """An image as the page's RGBA texture: grey repeated, alpha 1 where absent."""
    c = image.shape[2]
    rgb = np.repeat(image[..., :1], 3, axis=2) if c in (1, 2) else image[..., :3]
    alpha = image[..., c - 1:c] if c in (2, 4) else np.ones(image.shape[:2] + (1,), dtype)
    return np.concatenate([rgb, alpha], axis=2).astype(dtype)


def shape_rgba(source, shape):
    """The shape map's raw RGBA in [0, 1] as the page reads it (mask 1 where the file has no alpha).

    `source` is the RGBA itself (:func:`mock3d_compositor` keeps it), the
    path the compositor was given (read raw, not through the native reader,
    whose no-alpha rule is c = [d > 0]), or None: then the float map
    (x, y, d, c) is encoded back as ((x + 1)/2, (y + 1)/2, d, c).
    """
    if isinstance(source, np.ndarray):
        return source
    if source is not None and Path(source).suffix.lower() not in (".npy", ".npz"):
        from ._format import _read_raw

        return _rgba(check_image(_read_raw(source), name=str(source), channels=(1, 2, 3, 4)))
    x, y, d, c = (shape.data[..., k] for k in range(4))
    return np.stack([(x + 1) / 2, (y + 1) / 2, d, c], axis=-1).astype(np.float32)


class Mock3DWarning(UserWarning):
    """An input the page accepts but an artist may not mean (e.g. a painting of another size)."""


def _load(image, name):
    from ._format import read_image

    if isinstance(image, (str, Path)):
        image = read_image(image)
    return check_image(image, name=name, channels=(1, 2, 3, 4))


def _painting(image, hw, name):
    """A painting as the page's RGBA texture on the canvas: as it is, or stretched (with a warning)."""
    image = _rgba(_load(image, name))
    if image.shape[:2] != tuple(hw):
        warnings.warn(f"the {name} image is {image.shape[1]}x{image.shape[0]} but the shape map is "
                      f"{hw[1]}x{hw[0]}; it is stretched over the canvas, as Mock3D does", Mock3DWarning,
                      stacklevel=3)
        image = lookup(image, *canvas_st(hw))
    return image


def mock3d_compositor(shape, dark, bright, reflection, refraction, alpha=None):
    """A :class:`render.Compositor` holding a Mock3D scene's six images.

    Parameters
    ----------
    shape : path or (h, w, 3|4) array
        The page's normal map (rgb = (d + 1)/2), read raw; without alpha the
        mask is 1 everywhere. Its size is the canvas's.
    dark, bright : path or array
        The paintings (RGBA; alpha 1 where absent). Another size than the
        shape map is stretched over the canvas, with a :class:`Mock3DWarning`.
    reflection, refraction : path or array, any size
        Stretched over the unit square as the page does.
    alpha : path or array, optional
        The alpha-control region image (omitted: white). Stretched like dark.

    Returns
    -------
    Compositor
        Render it with ``render(profile="mock3d", mock3d=...)``.

    Examples
    --------
    >>> flat = np.zeros((4, 6, 3), np.float32); flat[..., :] = (0.5, 0.5, 1.0)
    >>> grey = np.full((4, 6, 3), 0.5, np.float32)
    >>> comp = mock3d_compositor(flat, grey, grey, grey, grey)
    >>> comp.render(profile="mock3d", mock3d={"logIOR": 0.3}).shape
    (4, 6, 3)
    """
    from ._composite import Compositor

    if isinstance(shape, (str, Path)):
        from ._format import _read_raw

        shape = _read_raw(shape)
    checked = check_image(shape, name="shape", channels=(1, 2, 3, 4))  # float32: for the checks
    shape = np.asarray(shape)
    if shape.dtype.kind == "u":  # the codes exactly, in float64 (the rim divides by a small d_z)
        shape = shape.astype(np.float64) / np.iinfo(shape.dtype).max
    rgba = _rgba(shape.reshape(checked.shape), np.float64)
    hw = rgba.shape[:2]
    as_map = np.dstack([2 * rgba[..., 0] - 1, 2 * rgba[..., 1] - 1, rgba[..., 2], rgba[..., 3]])
    paintings = {name: None if image is None else _painting(image, hw, name)
                 for name, image in (("dark", dark), ("bright", bright), ("alpha", alpha))}
    comp = Compositor(as_map.astype(np.float32), _load(refraction, "refraction"), _load(reflection, "reflection"),
                      dark=paintings["dark"], bright=paintings["bright"], alpha_control=paintings["alpha"])
    comp.shape_source = rgba  # the exact codes: d / d_z amplifies any rounding near the rim
    return comp


def _as_rgba(image):
    """A compositor's painting (an array, or an (rgb, alpha) pair) as float64 RGBA."""
    if isinstance(image, tuple):
        rgb, alpha = image
        image = np.dstack([rgb, np.ones(rgb.shape[:2], np.float32) if alpha is None else alpha])
    return _rgba(check_image(image, name="painting", channels=(1, 2, 3, 4))).astype(np.float64)


def render_mock3d(comp, settings):
    """The page's picture for a :class:`Compositor`'s inputs (shape-map size, (h, w, 3) float32 in [0, 1])."""
    m = settings if isinstance(settings, Mock3DSettings) else mock3d_settings(settings)
    u = dict(m.uniforms)
    dark, bright = getattr(comp, "dark", None), getattr(comp, "bright", None)
    if dark is None or bright is None:
        raise ShapemapError("the mock3d profile needs a `dark` and a `bright` painting")
    hw = comp.shape.shape

    def geometry():
        rgba = shape_rgba(getattr(comp, "shape_source", None), comp.shape)
        d, n = mock3d_normal(rgba[..., :3])
        s, t = canvas_st(hw)
        return d, n, s, t, rgba[..., 3].astype(np.float64)

    d, n, s, t, mask = comp._cached("mock3d-geometry", None, geometry)
    def paintings():
        images = (dark, bright, getattr(comp, "alpha_control", None))
        out = tuple(None if img is None else _as_rgba(img) for img in images)
        for img, name in zip(out, ("dark", "bright", "alpha_control")):
            if img is not None and img.shape[:2] != tuple(hw):
                raise ShapemapError(f"the {name} image is {img.shape[1]}x{img.shape[0]} but the shape map is "
                                    f"{hw[1]}x{hw[0]}; render.mock3d_compositor stretches it as Mock3D does")
        return out

    dark, bright, region = comp._cached("mock3d-paintings", None, paintings)
    background = comp._cached("mock3d-background", None, lambda: lookup(comp.background, s, t))

    style = {"style_bright": u["styleBright"], "style_dark": u["styleDark"]}

    def term(index, light):  # each light's share cached apart: dragging one light recomputes that one
        return comp._cached(f"mock3d-light-{index}", (light, *style.values()),
                            lambda: light_term(n, s, t, light, **style))

    T, spec = comp._cached("mock3d-lights", (m.lights, *style.values()),
                           lambda: light_terms(n, s, t, m.lights, **style, term=term))
    if u["lightsOnly"]:
        out = T[..., :3] * mask[..., None]
        return np.clip(out, 0, 1).astype(np.float32)

    diffuse = dark * (1 - T) + bright * T
    factor = 1.0
    if region is not None:
        alpha_rgb = (u["alphaR"], u["alphaG"], u["alphaB"])
        factor = comp._cached("mock3d-alpha-control", alpha_rgb,
                              lambda: alpha_control_factor(region, alpha_rgb))
    else:  # omitted: white
        factor = u["alphaR"] * u["alphaG"] * u["alphaB"]
    alpha = (diffuse[..., 3] * factor)[..., None]

    f = comp._cached("mock3d-fresnel", (u["logIOR"], u["fresnelB"], u["fresnelC"], u["fresnelIntensity"]),
                     lambda: fresnel_weight(n[..., 2], log_ior=u["logIOR"], fresnel_b=u["fresnelB"],
                                            fresnel_c=u["fresnelC"], fresnel_intensity=u["fresnelIntensity"]))
    f = f[..., None]
    if u["checkFresnel"]:
        fres = np.broadcast_to(f, f.shape[:2] + (3,))  # refl = white (no highlight), refr = black
    else:
        mouse = m.lights[0].mouseXY
        rkey = (u["reflMap"], u["FGdis"], u["FGshiftX"], u["FGshiftY"], u["FGscaleX"], u["FGscaleY"], mouse)
        refl = comp._cached("mock3d-reflection", rkey, lambda: lookup(comp.environment, *reflection_coords(
            n, s, t, refl_map=u["reflMap"], fg_dis=u["FGdis"], shift=(u["FGshiftX"], u["FGshiftY"]),
            scale=(u["FGscaleX"], u["FGscaleY"]), mouse=mouse)))
        refr = comp._cached("mock3d-refraction", (u["logIOR"], u["BGdis"]), lambda: lookup(
            comp.background, *refraction_coords(n, s, t, log_ior=u["logIOR"], bg_dis=u["BGdis"])))
        fres = (refl + spec) * f + refr * (1 - f)
    final = fres * (1 - alpha) + diffuse[..., :3] * alpha
    mask3 = mask[..., None]
    out = background * (1 - mask3) + np.where(mask3 > 0, final, 0) * mask3
    return np.clip(out, 0, 1).astype(np.float32)
