"""The compositing equation of docs/format.md §4:

    CI = α·FI + (1 − α)·( c·( f·EI(R) + (1 − f)·BI(T) ) + (1 − c)·BI )

:class:`Compositor` holds the inputs and caches what does not change between
two renders (blur pyramids, the layer's crops, Fresnel parameters), so that an
artist dragging a slider pays only for the lookups; :func:`composite` is the
one-shot function.
"""

import functools
import hashlib
import math
from pathlib import Path

import cv2
import numpy as np

from ._color import linear_to_srgb, srgb_to_linear
from ._dtype import check_image, split_alpha, to_codes
from ._errors import ShapemapError
from ._format import as_shapemap, read_image
from ._mock3d import mock3d_settings, render_mock3d
from ._fresnel import FRESNEL_HI, FRESNEL_LO, FRESNEL_T_CHOICES, fresnel_lut, parse_curve
from ._pyramid import BlurPyramid, TwoLevels, values
from ._sample import EDGE_MODES
from . import _blend as _modes  # blend modes (the name _blend is the linear mix below)
from . import _compiled, _workers
from . import _shading
from . import _shadows
from . import _snell
from ._snell import BACK_MODES, OPTICS_MODES, snell_lookups
from . import _validate as V

#: Every parameter of :func:`composite` with its default (docs/format.md §5).
DEFAULTS = {
    "a": 0.5,
    "ior": None,
    "alpha_g": 1.0,
    "scale": 0.25,
    "w": 0.5,
    "gloss": 0.0,
    "translucency": 0.0,
    "adaptive_blur": 0.1,
    "fresnel_lo": FRESNEL_LO,
    "fresnel_hi": FRESNEL_HI,
    "fresnel_t": "euclid",
    "mirror": False,
    "no_reflection": False,
    "reflection": "sphere",
    "env_distance": 1.0,
    "env_center": (0.0, 0.0),
    "at": (0, 0),
    "edge": "clamp",
    "tile": False,
    "linear": False,
    "allow_extreme": False,
    "optics": "artistic",  # or "snell": physical refraction (render/_snell.py, docs/snell.md)
    "object_depth": 1.0,
    "bg_distance": 1.0,
    "back": "mirror",
    "tint": (1.0, 1.0, 1.0),  # tinted glass: BI(T) times tint^(d·density), Beer–Lambert
    "density": 1.0,
    # painted shading, docs/format.md §8 (render/_shading.py, docs/shading.md)
    "lights": (),
    "style": (0.0, 1.0),
    "alpha_rgb": (1.0, 1.0, 1.0),
    "specular": False,
    "shininess": 200.0,
    "env_follows_light": 0.0,
    "lights_only": False,
    # shadows, docs/format.md §8 (render/_shadows.py, docs/shading.md)
    **_shadows.SHADOW_DEFAULTS,
    **_modes.BLEND_DEFAULTS,  # blend modes of the layer and of the reflection (render/_blend.py)
    "profile": "native",  # or "mock3d": the authors' program's arithmetic (render/_mock3d.py, docs/mock3d.md)
    "mock3d": None,  # the mock3d profile's uniforms and lights (render.mock3d_settings)
}
PROFILES = ("native", "mock3d")
REFLECTION_MODES = ("sphere", "plane")
#: Plane-mode reflection: r_z is clamped from below, so grazing and backward rays
#: (n_z < 1/√2) hit the plane at most 1/RZ_MIN·D away instead of at infinity.
RZ_MIN = 0.1
_LUT_SIZE = 65536


#: Ranges of the numeric parameters: (low, high, low end open). Every number has an upper
#: bound, so that 1e308 is refused in one line before it becomes an array size or a blur.
RANGES = {
    "alpha_g": (0.0, 1.0, False),
    "scale": (0.0, 1e3, False),             # layer shorter sides (the paper's 1)
    "w": (0.0, 1.0, True),
    "gloss": (0.0, 1e4, False),             # environment pixels (sigma)
    "translucency": (0.0, 1e4, False),      # background pixels (sigma)
    "adaptive_blur": (0.0, 1e3, False),
    "env_distance": (0.0, 1e6, False),
    "object_depth": (0.0, 1e6, False),
    "bg_distance": (0.0, 1e6, False),
    "density": (0.0, 1e3, False),           # Beer-Lambert exponent per unit thickness
    "shininess": (0.0, 1e4, True),          # the Phong exponent p of docs/format.md §8
    "env_follows_light": (-1e3, 1e3, False),  # the gain g of docs/format.md §8
    **_shadows.SHADOW_RANGES,
}
#: |a| with ``allow_extreme`` (eta = 2^64 is far past any material).
A_EXTREME = 64.0
_BOOLS = ("mirror", "no_reflection", "tile", "linear", "allow_extreme", "specular", "lights_only", "shadows")


def resolve_params(params, *, names=None):
    """Check the parameters of :func:`composite` and fill in the defaults.

    Returns a dict with every key of :data:`DEFAULTS`; ``a`` is set from
    ``ior`` when given (a = log2 η). Raises :class:`ShapemapError` naming the
    parameter for a bad value (render/_validate.py: finite numbers within
    :data:`RANGES`, real booleans, pairs, choices).

    Parameters
    ----------
    params : dict
    names : {"key", "flag"} or callable, optional
        How messages spell a key: ```env_center``` (default: Python, TOML and
        JSON keys), ``--env-center`` (flags), or any function key -> text.

    Examples
    --------
    >>> round(resolve_params({"ior": 1.5})["a"], 3)
    0.585
    >>> resolve_params({"env_center": ("nan", 0)}, names="flag")
    Traceback (most recent call last):
    ...
    shapemaps.render._errors.ShapemapError: --env-center must be a finite number; got 'nan'
    """
    name = V.spell(names)
    unknown = set(params) - set(DEFAULTS)
    if unknown:
        raise ShapemapError(f"unknown parameter(s): {', '.join(sorted(unknown))}")
    p = {**DEFAULTS, **params}
    for key in _BOOLS:
        p[key] = V.boolean(p[key], name(key))
    p["optics"] = V.choice(p["optics"], name("optics"), OPTICS_MODES)
    p["back"] = V.choice(p["back"], name("back"), BACK_MODES)
    p["fresnel_t"] = V.choice(p["fresnel_t"], name("fresnel_t"), FRESNEL_T_CHOICES)
    p["reflection"] = V.choice(p["reflection"], name("reflection"), REFLECTION_MODES)
    p["edge"] = V.choice(p["edge"], name("edge"), tuple(EDGE_MODES))
    p["shadow_height"] = V.choice(p["shadow_height"], name("shadow_height"), _shadows.SHADOW_HEIGHTS)
    lim = 2 if p["optics"] == "snell" else 1  # Snell mode: real indices from 1/4 to 4 (diamond: 2.42)
    top = A_EXTREME if p["allow_extreme"] else lim
    if p["ior"] is not None:
        ior = V.number(p["ior"], name("ior"), lo=2.0 ** -top, hi=2.0 ** top)
        p["a"] = math.log2(ior)
    p["a"] = V.number(p["a"], name("a"))
    if not p["allow_extreme"] and not -lim <= p["a"] <= lim:
        raise ShapemapError(f"{name('a')} must lie in [-{lim}, {lim}] (got {p['a']:g}); "
                            f"{name('allow_extreme')} goes beyond")
    V.number(p["a"], name("a"), lo=-top, hi=top)
    for key, (lo, hi, lo_open) in RANGES.items():
        if key == "gloss" and np.ndim(p[key]) != 0:
            continue
        p[key] = V.number(p[key], name(key), lo=lo, hi=hi, lo_open=lo_open)
    if np.ndim(p["gloss"]) != 0:
        gloss = np.asarray(p["gloss"], np.float32)
        if gloss.ndim != 2 or not np.isfinite(gloss).all() or gloss.min() < 0 or gloss.max() > RANGES["gloss"][1]:
            raise ShapemapError(f"a per-pixel {name('gloss')} must be a finite (H, W) array in "
                                f"[0, {RANGES['gloss'][1]:g}]")
        p["gloss"] = gloss
    if p["mirror"] and p["no_reflection"]:
        raise ShapemapError(f"{name('mirror')} and {name('no_reflection')} exclude each other")
    p["fresnel_lo"] = parse_curve(p["fresnel_lo"], name=name("fresnel_lo"))
    p["fresnel_hi"] = parse_curve(p["fresnel_hi"], name=name("fresnel_hi"))
    p["tint"] = V.vector(p["tint"], name("tint"), 3, lo=0, hi=1, lo_open=True, what="R,G,B")
    p["env_center"] = V.pair(p["env_center"], name("env_center"), lo=-V.MAX_COORD, hi=V.MAX_COORD)
    p["at"] = V.pair(p["at"], name("at"), kind=int, lo=-V.MAX_COORD, hi=V.MAX_COORD)
    _shading.check_shading_params(p, name)
    p["profile"] = V.choice(p["profile"], name("profile"), PROFILES)
    _modes.check_blend_params(p, name)
    if p["profile"] == "mock3d" or p["mock3d"] is not None:
        p["mock3d"] = mock3d_settings(p["mock3d"])
    return p


def _load(image, name):
    if isinstance(image, (str, Path)):
        image = read_image(image)
    return check_image(image, name=name, channels=(1, 2, 3, 4))


class Compositor:
    """Inputs of a composite, with the caches that make repeated renders fast.

    Parameters
    ----------
    shape : ShapeMap, (h, w, 4) float32 array or path
    background : (H, W[, C]) array or path
        Float in [0, 1] (or uint8/uint16); alpha, if any, is ignored.
    environment : array or path, optional
        The image reflected; defaults to the background (as in the paper's
        figures, where one image serves as both).
    foreground : (h, w[, C]) array or path, optional
        Painted over the layer with its alpha (1 where it has none); same
        size as the shape map.
    dark, bright : (h, w[, C]) array or path, optional
        The painted shading of docs/format.md §8: the object unlit and fully lit, the
        size of the shape map; the `lights` blend them into the foreground
        (so not together with `foreground`). One alone: the other is black
        (dark) or white (bright) with the given one's alpha.
    alpha_control : (h, w[, C]) array or path, optional
        Region image whose r, g, b take the opacities `alpha_rgb` (docs/format.md §8).
    back_map : BackMap, (h, w, 4) array or path, optional
        The object's back (render.read_back_map, docs/format.md "The back
        map"): the Snell mode then refracts out through it (docs/snell.md).

    Examples
    --------
    >>> sm = np.zeros((4, 4, 4), np.float32)
    >>> comp = Compositor(sm, np.full((6, 6, 3), 0.5, np.float32))
    >>> float(comp.render(at=(1, 1)).max())
    0.5
    """

    def __init__(self, shape, background, environment=None, foreground=None, *, dark=None, bright=None,
                 alpha_control=None, back_map=None):
        # (one after the other: the readers' warnings filters are the process's, and
        # warnings.catch_warnings is not thread-safe, so decoding on two threads lost them)
        self.shape = as_shapemap(shape)
        self.shape_source = shape if isinstance(shape, (str, Path)) else None  # the mock3d profile reads it raw
        self.background, _ = split_alpha(_load(background, "background"))
        if environment is None:
            self.environment = self.background
        else:
            self.environment, _ = split_alpha(_load(environment, "environment"))
        fg = None if foreground is None else _load(foreground, "foreground")
        self.foreground = self.foreground_alpha = None
        if foreground is not None:
            if fg.shape[:2] != self.shape.shape:
                raise ShapemapError(
                    f"the foreground is {fg.shape[1]}x{fg.shape[0]} but the shape map is "
                    f"{self.shape.shape[1]}x{self.shape.shape[0]}; they must match"
                )
            rgb, alpha = split_alpha(fg)
            self.foreground = rgb
            self.foreground_alpha = np.ones(rgb.shape[:2], np.float32) if alpha is None else alpha
        if foreground is not None and (dark is not None or bright is not None):
            raise ShapemapError("give either a foreground or dark/bright paintings, not both "
                                "(dark and bright are blended into the foreground)")
        self.dark = self.bright = self.alpha_control = None
        if dark is not None or bright is not None:
            self.dark, self.bright = _paintings(self._layer_image(dark, "dark"), self._layer_image(bright, "bright"))
            self.foreground_alpha = np.maximum(self.dark[1], self.bright[1])  # where it may paint
        if alpha_control is not None:
            control = self._layer_image(alpha_control, "alpha_control")
            rgb, _ = split_alpha(control)
            self.alpha_control = rgb if rgb.ndim == 3 else np.repeat(rgb[:, :, None], 3, axis=2)
        self.back_map = _snell.check_back_map(back_map, self.shape)
        self._cache = {}

    def _layer_image(self, image, name):
        """An image the size of the shape map (or None), as float32."""
        if image is None:
            return None
        image = _load(image, name)
        if image.shape[:2] != self.shape.shape:
            raise ShapemapError(
                f"the {name} image is {image.shape[1]}x{image.shape[0]} but the shape map is "
                f"{self.shape.shape[1]}x{self.shape.shape[0]}; they must match"
            )
        return image

    # -- caches --------------------------------------------------------------
    #: Cache kinds that depend on the background and environment only, never on the layer.
    PLATE_CACHES = ("linear-background", "linear-environment", "pyramid-background", "pyramid-environment")

    def share_plate(self, other, *, environment_only=False):
        """Use `other`'s caches of the background and environment (:data:`PLATE_CACHES`).

        For a sequence of layers over one plate (a batch): build the blur
        pyramids once. Both must hold the very same background and
        environment arrays; with ``environment_only`` only the environment
        (a sequence of plates reflecting one environment) and its caches. Returns self.
        """
        if other.environment is not self.environment or (
                not environment_only and other.background is not self.background):
            raise ValueError("share_plate needs the same background and environment arrays")
        for kind in self.PLATE_CACHES:
            if kind in other._cache and (kind.endswith("-environment") or not environment_only):
                self._cache[kind] = other._cache[kind]
        return self

    def _cached(self, kind, key, build):
        """Memoise `build()` under (kind, key), keeping the last two keys of each kind.

        Two, so that a slider moving back and forth between renders, or a
        preview and a full render, do not rebuild; no more, so that dragging
        through many values does not pile up memory.
        """
        slot = self._cache.setdefault(kind, {})
        if key in slot:
            slot[key] = slot.pop(key)  # most recent last
        else:
            while len(slot) >= 2:
                slot.pop(next(iter(slot)))
            slot[key] = build()
        return slot[key]

    def _colors(self, which, linear):
        image = getattr(self, which)
        if not linear or image is None:
            return image
        return self._cached("linear-" + which, True, lambda: srgb_to_linear(image))

    def _pyramid(self, which, edge, linear):
        return self._cached("pyramid-" + which, (edge, linear),
                            lambda: BlurPyramid(self._colors(which, linear), edge=edge))

    def _layout(self, at, tile):
        """Where the layer lies: window in the background, layer indices, coverage box."""
        return self._cached("layout", (at, tile),
                            lambda: _Layout(self.shape, self.background.shape[:2], at, tile, self.foreground_alpha))

    # -- rendering -----------------------------------------------------------
    def render(self, **params):
        """Composite with the given parameters (see :func:`composite`).

        Returns
        -------
        out : (H, W, 3) float32 in [0, 1]
        """
        p = resolve_params(params)
        if p["profile"] == "mock3d":
            return render_mock3d(self, p["mock3d"])
        if p["lights_only"]:
            return self._lights_only(p)
        linear = p["linear"]
        lay = self._layout(p["at"], p["tile"])
        fg_box = lay.fg_box if self.foreground_alpha is not None and p["alpha_g"] > 0 else None
        region = lay.region(fg_box)
        if region is None:
            return self.background.copy()
        bg = self._colors("background", linear)
        darken = _shadows.background_factor(self, lay, p)  # the layer's shadow on the background plane
        direct = darken is None and not linear and region == lay.box
        # the output starts as the background, but for the coverage box when the layer's
        # result is written straight into it below (one copy of the box fewer)
        out = _copy_outside(self.background, region) if direct else self.background.copy()
        if darken is not None:
            bg = _shadows.shadowed_background(self, p, bg, darken)
            if linear:  # darkened in linear light, like the layer's region
                np.copyto(out, _shadows.shadowed_background(self, p, bg, None))
            else:
                cv2.multiply(out, darken, dst=out)
        work = bg[region].copy() if linear else out[region]  # sRGB: composite in the output, in place
        # written straight into the output with nothing after it, the layer's mix also
        # paints the foreground and clips (one pass where it is compiled)
        last = direct and p["blend"] == "normal"
        foreground = None
        if fg_box is not None:
            foreground = (*self._foreground_layer(lay, p, fg_box), lay.within(fg_box, region))
        if direct:
            self._refract_reflect(lay, p, bg, out=work, foreground=foreground if last else None, clip=last)
        elif lay.box is not None:
            work[lay.within(lay.box, region)] = self._refract_reflect(lay, p, bg)
        if foreground is not None and not last:
            self._paint_foreground(work, foreground, p)
        if p["blend"] != "normal":  # a blend mode: the layer's result meets what lies behind it (render/_blend.py)
            _modes.blend_layer(self, lay, p, region, fg_box, work, bg[region])
        if linear:
            work = linear_to_srgb(work)
        if not last:
            _clip_unit(work)
        if linear:
            out[region] = work
        return out

    def _paint_foreground(self, work, foreground, p):
        """work[box] = α·FI + (1 − α)·work[box], α = α_G·α_FI, for `foreground` = (FI, α_FI, box)."""
        fg, fg_alpha, sub = foreground
        if self.dark is None and fg_alpha.size <= _KEPT_WEIGHTS:  # a foreground's α stays for the layout
            # (a painting's follows the lights; at 8K the memory counts more)
            weights = self._cached("foreground-weights", (p["at"], p["tile"], p["linear"], p["alpha_g"]),
                                   lambda: _blend_weights(fg_alpha * np.float32(p["alpha_g"]), kept=True))
        else:
            weights = _blend_weights(fg_alpha * np.float32(p["alpha_g"]))
        work[sub] = _blend(fg, work[sub], None, weights=weights)

    def _foreground_layer(self, lay, p, fg_box):
        """FI and α_FI under `fg_box`: the foreground, or the shaded painting S (docs/format.md §8)."""
        linear = p["linear"]
        if self.dark is None:
            return self._cached("foreground", (p["at"], p["tile"], linear),
                                lambda: lay.crop(self._colors("foreground", linear), fg_box, self.foreground_alpha))
        shading = self._shading(lay, p)
        sub = lay.within(fg_box, shading.region)
        return shading.rgb[sub], shading.alpha[sub]

    def _shading_inputs(self, lay, p):
        """Normals, P and the paintings' crops over the layer's region (cached per placement)."""
        region = lay.region(lay.fg_box if self.dark is not None else None)
        linear = p["linear"]

        def build():
            paint = [(None, None), (None, None)]
            if self.dark is not None:
                paint = [(self._cached(f"linear-{which}", True, lambda rgb=rgb: srgb_to_linear(rgb)) if linear
                          else rgb, alpha) for which, (rgb, alpha) in (("dark", self.dark), ("bright", self.bright))]
            inputs = _shading.ShadingInputs(lay, region, self.shape, p["w"], *paint, self.alpha_control)
            inputs.region = region
            return inputs

        return self._cached("shading-inputs", (p["at"], p["tile"], p["w"], linear), build)

    def _light_multipliers(self, lay, p, inputs):
        """Per-light multipliers shadowᵢ of docs/format.md §8 over the shading region, and a cache key per light.

        Cast shadows and ambient occlusion (render/_shadows.py), cached per light.
        """
        return _shadows.light_multipliers(self, lay, p, inputs)

    def _shading(self, lay, p):
        """T, S, α_FI and the specular highlight over the shading region (docs/format.md §8), cached per lights."""
        inputs = self._shading_inputs(lay, p)
        shadows, shadow_keys = self._light_multipliers(lay, p, inputs)  # a key per light: moving one
        shadow_keys = shadow_keys or (None,) * len(p["lights"])           # light keeps the others' terms
        key = (p["at"], p["tile"], p["w"], p["linear"], p["lights"], p["style"], p["alpha_rgb"],
               p["specular"], p["shininess"] if p["specular"] else None, shadow_keys)

        geometry = (p["at"], p["tile"], p["w"], p["style"], p["specular"] and p["shininess"])

        def moves(i, light):
            return (light.kind, light.at, light.height, light.direction, light.decay, light.specular, shadow_keys[i])

        def term(i, light, build):
            """One light's terms, cached by what moves it (not its colour or intensity)."""
            return self._cached(f"light-{i}", geometry + moves(i, light), build)

        def others(k, build):
            """The sum over every light but light k (the one being dragged), cached."""
            rest = tuple((j, moves(j, light), light.colour, light.intensity) for j, light in enumerate(p["lights"])
                         if j != k)
            return self._cached("lights-but-one", geometry + (k, rest), build)

        def build():
            out = _shading.bright_weight(inputs, p["lights"], at=p["at"], layer_hw=lay.hw, style=p["style"],
                                         shininess=p["shininess"], specular=p["specular"], shadows=shadows,
                                         terms=term, others=others,
                                         alpha_rgb=p["alpha_rgb"] if self.dark is not None else None)
            result = _Shading(inputs.region, *out[:2])
            if self.dark is not None:
                result.rgb, result.alpha = out[2:]  # S and α_FI, from the same pass
            return result

        return self._cached("shading", key, build)

    def _lights_only(self, p):
        """The bright weight T alone, times c, over black (Mock3D's "show lights only")."""
        out = np.zeros(self.background.shape[:2] + (3,), np.float32)
        lay = self._layout(p["at"], p["tile"])
        if lay.box is None:
            return out
        shading = self._shading(lay, p)
        inputs = self._shading_inputs(lay, p)
        sub = lay.within(lay.box, shading.region)
        out[lay.box] = np.clip(shading.T[sub] * inputs.c[sub][:, :, None], 0, 1)
        return out

    def _lookups(self, lay, p, *, fresnel_table=False):
        """BI(T), EI(R) and f over the coverage box; EI and f are None without reflection.

        With `fresnel_table`, f may be :meth:`_fresnel`'s table instead of an array.
        """
        if p["optics"] == "snell":
            return snell_lookups(self, lay, p)
        refraction = self._cached("refraction", (p["at"], p["tile"], p["a"], p["scale"], p["translucency"],
                                                 p["adaptive_blur"], p["edge"], p["linear"], p["tint"], p["density"]),
                                  lambda: self._refraction(lay, p))
        g = lay.fields
        if p["no_reflection"]:
            return refraction, None, None
        reflection = self._reflection(lay, p)
        f = np.ones(g.c.shape, np.float32) if p["mirror"] else self._fresnel(lay, p, table=fresnel_table)
        return refraction, reflection, f

    def _refraction(self, lay, p):
        """BI(T) over the coverage box (artistic mode); cached, so a light drag does not redo it."""
        g = lay.fields
        k = p["a"] * p["scale"] * lay.m
        pyramid = self._pyramid("background", p["edge"], p["linear"])
        if p["adaptive_blur"] > 0 and k != 0:  # σ = T + K·|k|·d·|(x, y)|, its range the layout's
            blur = (p["translucency"], p["adaptive_blur"] * abs(k))
            lo, hi = g.dlen_range
            refraction = pyramid.sample_moved(g.origin, g.dx, g.dy, g.dlen, move=(-k, k), blur=blur,
                                              sigma_range=(blur[0] + blur[1] * lo, blur[0] + blur[1] * hi),
                                              levels=True,  # blended as the mix reads them
                                              grid=lambda: (g.rows, g.cols))  # the layout's, kept
            return self._tinted(lay, p, refraction)
        cols = cv2.scaleAdd(g.dx, -k, g.cols, dst=_workers.empty(g.cols.shape))
        rows = cv2.scaleAdd(g.dy, k, g.rows, dst=_workers.empty(g.rows.shape))
        refraction = pyramid.sample(cols, rows, p["translucency"])
        return self._tinted(lay, p, refraction)

    def _tinted(self, lay, p, refraction):
        """Tinted glass: the refracted light times tint^(d·density) per channel (Beer–Lambert).

        d is the layer's thickness, so thick parts take the colour and thin rims stay clear.
        """
        if p["tint"] == (1.0, 1.0, 1.0) or p["density"] == 0:
            return refraction
        transmit = self._cached("transmittance", (p["at"], p["tile"], p["tint"], p["density"]),
                                lambda: lay.transmittance(p["tint"], p["density"]))
        return values(refraction) * transmit

    def _refract_reflect(self, lay, p, bg, out=None, *, foreground=None, clip=False):
        """c·(f·EI(R) + (1 − f)·BI(T)) + (1 − c)·BI over the coverage box (into `out`, if given).

        `foreground` (FI, α_FI, its box within the coverage box) is then painted over
        it, and the result clipped to [0, 1] if `clip`: render's last steps, which need
        `out`.
        """
        g = lay.fields
        compiled = _compiled.AVAILABLE and p["reflection_blend"] == "normal" and not p["mirror"]
        refraction, reflection, f = self._lookups(lay, p, fresnel_table=compiled)
        if compiled and reflection is not None:
            fg = None
            if foreground is not None:  # (one pass for all of it)
                rgb, alpha, sub = foreground
                fg = (rgb, alpha, float(p["alpha_g"]), (sub[0].start, sub[0].stop, sub[1].start, sub[1].stop))
            if isinstance(refraction, TwoLevels):
                refraction = (refraction.lower, refraction.upper, refraction.frac)
            return _compiled.mix_layer(reflection, refraction, f, g.c, bg[lay.box],
                                       _workers.empty(reflection.shape) if out is None else out,
                                       foreground=fg, clip=clip)
        result = self._mix(lay, p, bg, values(refraction), reflection, f, out)
        if foreground is not None:
            self._paint_foreground(out, foreground, p)
        if clip:
            _clip_unit(out)
        return result if out is None else out

    def _mix(self, lay, p, bg, refraction, reflection, f, out):
        """:meth:`_refract_reflect`'s mix with OpenCV's passes."""
        g = lay.fields
        if reflection is None:
            inside = refraction
        elif p["reflection_blend"] != "normal":
            inside = _modes.mix_reflection(reflection, refraction, f, p["reflection_blend"])
        elif p["mirror"]:
            inside = reflection
        else:
            inside = _blend(reflection, refraction, f)
        if g.fully_covered:
            if out is not None:
                np.copyto(out, inside)
                return out
            return inside
        base = bg[lay.box]
        if not hasattr(g, "weights"):  # the coverage stays for the layout: its weights too (not at 8K: memory)
            g.weights = _blend_weights(g.c, kept=True) if g.c.size <= _KEPT_WEIGHTS else None
        out = _blend(inside, base, g.c, out=out, weights=g.weights)
        cv2.copyTo(base, g.uncovered, out)  # exactly the background where c = 0
        return out

    def render_passes(self, **params):
        """The composite and what it is made of, as full-size images (render passes).

        Returns
        -------
        passes : dict of ndarray
            ``composite`` (H, W, 3), as :meth:`render` gives it; ``background``
            BI, ``refraction`` BI(T) (BI where c = 0), ``reflection`` EI(R) (0 where
            c = 0 or without reflection), ``foreground`` FI (0 outside it), all
            (H, W, 3); ``fresnel`` f (0 where c = 0), ``coverage`` c and ``alpha`` α = α_G·α_FI,
            (H, W). With ``linear=True`` every pass but ``composite`` is in linear
            light. They recombine by docs/format.md §4::

                CI = α·FI + (1 − α)·(c·(f·EI + (1 − f)·BI(T)) + (1 − c)·BI)

            (with `blend` or `reflection_blend` other than normal, by the blend
            modes' formulas of render/_blend.py instead).

            With dark/bright paintings or lights (docs/format.md §8) also ``diffuse`` S
            (= ``foreground`` there), ``bright_weight`` T and ``specular`` (0
            without it; ``reflection`` includes it), all (H, W, 3):
            S = D·(1 − T) + B·T.
            With ``shadows`` also ``shadow`` (the lights' visibility, weighted
            by intensity, 1 lit) and with ``ao`` the ``ao`` multiplier, (H, W).
        """
        p = resolve_params(params)
        bg = self._colors("background", p["linear"])
        H, W = bg.shape[:2]
        passes = {
            "composite": self.render(**params),
            "background": bg.copy(),
            "refraction": bg.copy(),
            "reflection": np.zeros((H, W, 3), np.float32),
            "foreground": np.zeros((H, W, 3), np.float32),
            "fresnel": np.zeros((H, W), np.float32),
            "coverage": np.zeros((H, W), np.float32),
            "alpha": np.zeros((H, W), np.float32),
        }
        lay = self._layout(p["at"], p["tile"])
        if lay.box is not None:
            refraction, reflection, f = self._lookups(lay, p)
            passes["refraction"][lay.box] = values(refraction)
            passes["coverage"][lay.box] = lay.fields.c
            if reflection is not None:
                passes["reflection"][lay.box] = reflection
                passes["fresnel"][lay.box] = np.where(lay.fields.c > 0, f, 0)  # 0 off the object, like EI
        if self.foreground_alpha is not None and lay.fg_box is not None:
            fg, fg_alpha = self._foreground_layer(lay, p, lay.fg_box)
            passes["foreground"][lay.fg_box] = fg
            passes["alpha"][lay.fg_box] = fg_alpha * np.float32(p["alpha_g"])
        if self.dark is not None or p["lights"]:
            passes.update(_shading_passes(self, lay, p, (H, W)))
        passes.update(_shadows.shadow_passes(self, lay, p, (H, W)))
        return passes

    def _fresnel(self, lay, p, *, table=False):
        """Fresnel's weight f over the coverage box; with `table`, left for a compiled mix
        to look up as it reads t: (t_code, lut₀, w₀, lut₁, w₁), f = w₀·lut₀[t] + w₁·lut₁[t]
        (lut₁ None: f = lut₀[t])."""
        key = (p["at"], p["tile"], p["fresnel_t"], p["w"])
        t_code = self._cached("fresnel-t", key, lambda: lay.fresnel_t_code(p["fresnel_t"], p["w"], _LUT_SIZE))
        a = p["a"]
        first = self._cached("fresnel-a", key, lambda: a) == a  # no drag on a yet
        if abs(a) > 1 or first:  # beyond the two curves the blend is clipped: through the blended curve
            lut = fresnel_lut(a, p["fresnel_lo"], p["fresnel_hi"], _LUT_SIZE)
            return (t_code, lut, 1.0, None, 0.0) if table else np.take(lut, t_code)
        # f = ((1 − a)/2)·f₋(t) + ((1 + a)/2)·f₊(t) (render/_fresnel.py): during a drag on a, f₋ and
        # f₊ looked up once, so that each render costs one pass, not a gather from a 64K table
        curves = tuple(np.asarray(p[k], np.float64).tobytes() for k in ("fresnel_lo", "fresnel_hi"))
        if table:  # the two curves' tables (the compiled mix gathers from them, 256 KB each)
            lo, hi = self._cached("fresnel-luts", curves, lambda: [
                fresnel_lut(end, p["fresnel_lo"], p["fresnel_hi"], _LUT_SIZE) for end in (-1.0, 1.0)])
            return t_code, lo, (1 - a) / 2, hi, (1 + a) / 2
        ends = self._cached("fresnel-ends", key + curves, lambda: [
            np.take(fresnel_lut(end, p["fresnel_lo"], p["fresnel_hi"], _LUT_SIZE), t_code) for end in (-1.0, 1.0)])
        return cv2.addWeighted(ends[0], (1 - a) / 2, ends[1], (1 + a) / 2, 0.0)

    def _reflection(self, lay, p):
        """EI(R) over the coverage box; it does not depend on a, so a slider on a reuses it."""
        gloss = p["gloss"]
        if np.ndim(gloss) == 2:
            if gloss.shape != self.shape.shape:
                raise ShapemapError(f"the gloss map is {gloss.shape[1]}x{gloss.shape[0]} but the shape map "
                                    f"is {self.shape.shape[1]}x{self.shape.shape[0]}")
            gloss_key = hashlib.blake2b(np.ascontiguousarray(gloss, np.float32).tobytes(), digest_size=16).digest()
        else:
            gloss_key = gloss
        if p["env_follows_light"] and p["lights"]:
            sx, sy = _shading.light_centre_shift(p["lights"], p["env_follows_light"], p["at"], lay.hw)
            p = {**p, "env_center": (p["env_center"][0] + sx, p["env_center"][1] + sy)}
        key = (p["at"], p["tile"], p["reflection"], p["env_center"], gloss_key, p["linear"])
        if p["reflection"] == "plane":
            key += (p["w"], p["env_distance"])
        reflection = self._cached("reflection", key, lambda: self._lookup_environment(lay, p))
        spec = self._specular(lay, p)
        return reflection if spec is None else reflection + spec

    def _specular(self, lay, p):
        """The highlight Σ colourᵢ·Iᵢ·max(Rᵢ_z, 0)^p over the coverage box, or None (docs/format.md §8)."""
        if not (p["specular"] and any(light.specular for light in p["lights"])):
            return None
        return self._shading(lay, p).spec  # over the coverage box (ShadingInputs.lit_box)

    def _lookup_environment(self, lay, p):
        he, we = self.environment.shape[:2]
        cx, cy = p["env_center"]
        if p["reflection"] == "sphere":  # u = 0.5·x + 0.5, v = 0.5·y + 0.5: one pass each
            g = lay.fields
            cols = _affine(g.x, 0.5 * we, (0.5 + cx) * we - 0.5)
            rows = _affine(g.y, -0.5 * he, (0.5 - cy) * he - 0.5)
        else:
            ucol, vrow = lay.plane_uv(p["w"], p["env_distance"])
            cols = (ucol + np.float32(cx)) * np.float32(we) - np.float32(0.5)
            rows = (np.float32(1 - cy) - vrow) * np.float32(he) - np.float32(0.5)
        gloss = p["gloss"]
        if np.ndim(gloss) == 2:
            gloss = lay.crop_box(gloss)
        return self._pyramid("environment", "wrap", p["linear"]).sample(cols, rows, gloss)


def _shading_passes(comp, lay, p, size):
    """The §8 passes: diffuse S, bright weight T and specular, full size (zeros outside)."""
    out = {name: np.zeros(size + (3,), np.float32) for name in ("diffuse", "bright_weight", "specular")}
    if lay.box is None and lay.fg_box is None:
        return out
    shading = comp._shading(lay, p)
    out["bright_weight"][shading.region] = shading.T
    if shading.rgb is not None and lay.fg_box is not None:
        out["diffuse"][lay.fg_box] = shading.rgb[lay.within(lay.fg_box, shading.region)]
    spec = comp._specular(lay, p) if lay.box is not None else None
    if spec is not None:
        out["specular"][lay.box] = spec
    return out


class _Shading:
    """The shading of one set of lights over a background region (see Compositor._shading)."""

    def __init__(self, region, T, spec):
        self.region, self.T, self.spec = region, T, spec
        self.rgb = self.alpha = None


def _paintings(dark, bright):
    """(rgb, alpha) of the dark and bright paintings; a missing one is black/white with the other's alpha."""
    def split(image):
        rgb, alpha = split_alpha(image)
        if rgb.ndim == 2:
            rgb = np.repeat(rgb[:, :, None], 3, axis=2)
        return np.ascontiguousarray(rgb[:, :, :3]), (np.ones(rgb.shape[:2], np.float32) if alpha is None else alpha)

    d = split(dark) if dark is not None else None
    b = split(bright) if bright is not None else None
    if d is None:
        d = (np.zeros_like(b[0]), b[1])
    if b is None:
        b = (np.ones_like(d[0]), d[1])
    return d, b


#: Blend weights of at most this many pixels are kept for the layout (two arrays each).
_KEPT_WEIGHTS = 1 << 23


def _blend_weights(weight, *, kept=False):
    """(1e5·weight, 1e5 − 1e5·weight): :func:`_blend`'s weights, to compute once for a weight
    that stays; `kept` ones (cached) are arrays of their own, not recycled temporaries."""
    empty = (lambda shape: np.empty(shape, np.float32)) if kept else _workers.empty
    w1 = np.multiply(weight, np.float32(1e5), out=empty(weight.shape))
    return w1, np.subtract(np.float32(1e5), w1, out=empty(weight.shape))


def _blend(top, bottom, weight, out=None, *, weights=None):
    """weight·top + (1 − weight)·bottom for (h, w, 3) images and an (h, w) weight.

    OpenCV's blendLinear divides by (w₁ + w₂ + 1e-5); scaling both weights by
    1e5 makes that a relative error of 1e-10 instead of 1e-5. `out` (float32,
    each row contiguous: a box of a frame) receives the result in place;
    `weights` are :func:`_blend_weights` of `weight`, computed before.
    """
    w1, w0 = _blend_weights(weight) if weights is None else weights
    if out is not None and out.strides[1:] == (12, 4):  # OpenCV writes such rows in place
        return cv2.blendLinear(top, bottom, w1, w0, dst=out)
    result = cv2.blendLinear(top, bottom, w1, w0, dst=_workers.empty(top.shape) if out is None else None)
    if out is None:
        return result
    out[...] = result
    return out


def _affine(x, scale, offset):
    """scale·x + offset for a float32 (h, w) array, in one pass (recycled)."""
    if x.size <= 4:  # OpenCV would take so small an array for a scalar
        return (x * np.float32(scale) + np.float32(offset)).astype(np.float32)
    return cv2.addWeighted(x, scale, x, 0.0, offset, dst=_workers.empty(x.shape), dtype=cv2.CV_32F)


def _clip_unit(image):
    """Clip float32 `image` to [0, 1] in place: two passes of OpenCV's threshold (half of np.clip's time)."""
    if image.ndim == 3 and image.shape[2] <= 4 and image.strides[1:] == (4 * image.shape[2], 4):
        cv2.threshold(image, 1.0, 1.0, cv2.THRESH_TRUNC, dst=image)
        cv2.threshold(image, 0.0, 0.0, cv2.THRESH_TOZERO, dst=image)
    else:
        np.clip(image, 0, 1, out=image)
    return image


def _copy_outside(image, box):
    """A new array like `image` holding its values outside `box` (slices); inside, nothing yet.

    In bands of rows on the worker threads for a frame: the copy's cost is mostly
    the kernel's, mapping the fresh pages on their first write.
    """
    out = np.empty(image.shape, image.dtype)  # C order, as image.copy() gives (the caller keeps it: not recycled)
    (r0, r1), (c0, c1) = (box[0].start, box[0].stop), (box[1].start, box[1].stop)

    def band(cut):
        a, b = cut
        for s, e in ((a, min(b, r0)), (max(a, r1), b)):  # rows above and below the box
            if e > s:
                out[s:e] = image[s:e]
        s, e = max(a, r0), min(b, r1)
        if e > s:  # beside it
            out[s:e, :c0], out[s:e, c1:] = image[s:e, :c0], image[s:e, c1:]

    n = _workers.threads() if image.size >= 1 << 19 else 1
    cuts = _workers.bands(image.shape[0], n)
    _workers.run(band, cuts)
    return out


class _Fields:
    """Per-pixel inputs over the coverage box, computed once per layout (in bands of
    rows on the worker threads: a dozen passes of numpy arithmetic, each on one core).

    `data` is the shape map under the box, whose top-left pixel is background
    pixel `origin` (row, column): `rows` and `cols`, made when first asked for,
    hold each pixel's background row and column.
    """

    NAMES = ("x", "y", "d", "c", "dx", "dy", "length", "dlen")

    def __init__(self, data, origin):
        h, w = data.shape[:2]
        for name in self.NAMES:
            setattr(self, name, np.empty((h, w), np.float32))
        self.origin = origin  # (the grid of rows and cols starts there)
        n = _workers.threads() if h * w >= 1 << 17 else 1
        parts = [(slice(r0, r1), data[r0:r1]) for r0, r1 in _workers.bands(h, n)]
        _workers.run(self._band, parts)

    # the compiled lookups take the grid from `origin`: the full grids are for the others
    @functools.cached_property
    def rows(self):
        """Each pixel's background row, float32 (h, w)."""
        out = np.empty(self.c.shape, np.float32)
        out[...] = np.arange(self.origin[0], self.origin[0] + out.shape[0], dtype=np.float32)[:, None]
        return out

    @functools.cached_property
    def cols(self):
        """Each pixel's background column, float32 (h, w)."""
        out = np.empty(self.c.shape, np.float32)
        out[...] = np.arange(self.origin[1], self.origin[1] + out.shape[1], dtype=np.float32)
        return out

    # only the OpenCV passes of the layer's mix ask for these (the compiled one reads c)
    @functools.cached_property
    def uncovered(self):
        """A cv2.copyTo mask, uint8 (h, w): 1 where c ≤ 0."""
        return np.less_equal(self.c, 0).view(np.uint8)

    @functools.cached_property
    def fully_covered(self):
        return cv2.minMaxLoc(self.c)[0] >= 1

    @functools.cached_property
    def dlen_range(self):
        """(min, max) of d·|(x, y)|, which bound an adaptive blur's σ without a pass over it."""
        return cv2.minMaxLoc(self.dlen)[:2]

    def _band(self, part):
        rows, data = part
        x, y, d, c = (getattr(self, name)[rows] for name in ("x", "y", "d", "c"))
        cv2.split(np.ascontiguousarray(data) if data.strides[1:] != (16, 4) else data, [x, y, d, c])
        np.multiply(d, x, out=self.dx[rows])  # displacement per unit of a·s·m, before the sign
        np.multiply(d, y, out=self.dy[rows])
        # |(x, y)|: np.hypot is slow; cv2.magnitude differs in the last bit with the arrays'
        # alignment (its vector and scalar paths round differently), which a Fresnel curve's
        # steep step turns into 6e-5 between two renders: IEEE operations, one at a time
        dlen = np.multiply(y, y, out=self.dlen[rows])  # y² for now
        length = np.multiply(x, x, out=self.length[rows])
        length += dlen
        np.sqrt(length, out=length)
        np.multiply(d, length, out=dlen)


def _bbox(row_any, col_any, r0, c0):
    """Bounding box, as background slices offset by (r0, c0), of a mask whose rows and
    columns holding a True are `row_any` and `col_any`; None if it is empty."""
    rr = np.flatnonzero(row_any)
    if rr.size == 0:
        return None
    cc = np.flatnonzero(col_any)
    return (slice(r0 + rr[0], r0 + rr[-1] + 1), slice(c0 + cc[0], c0 + cc[-1] + 1))


class _Layout:
    """The layer's footprint on the background for one placement and tiling.

    Boxes are pairs of slices in background pixels: `box` holds the covered
    pixels (c > 0), `fg_box` the pixels the foreground paints (α_FI > 0).
    """

    def __init__(self, shape, bg_shape, at, tile, fg_alpha=None):
        H, W = bg_shape
        h, w = shape.shape
        x0, y0 = at
        self.m = min(h, w)
        self.hw = (h, w)
        self.tiled = bool(tile)
        self.at = (x0, y0)
        if tile:
            r0, r1, c0, c1 = 0, H, 0, W
            self.rows = np.mod(np.arange(H) - y0, h)
            self.cols = np.mod(np.arange(W) - x0, w)
        else:
            r0, r1 = max(0, y0), min(H, y0 + h)
            c0, c1 = max(0, x0), min(W, x0 + w)
            self.rows = np.arange(r0, max(r0, r1)) - y0
            self.cols = np.arange(c0, max(c0, c1)) - x0
        self.origin = (r0, c0)  # background pixel of window row/column 0
        self.box = self.fg_box = None
        if r1 <= r0 or c1 <= c0:
            return
        self.box, self.fg_box = self._boxes([shape.c] + ([] if fg_alpha is None else [fg_alpha]),
                                            (slice(r0, r1), slice(c0, c1)))
        if self.box is None:
            return
        self.box_rows, self.box_cols = self._indices(self.box)
        self.fields = _Fields(self._take(shape.data, self.box), (self.box[0].start, self.box[1].start))

    def _boxes(self, planes, window):
        """The bounding boxes of `planes` > 0 (layer (h, w) arrays) over the background
        `window`, each None if empty: both planes in bands of rows on the worker threads."""
        (r0, r1), c0 = (window[0].start, window[0].stop), window[1].start
        n = _workers.threads() if (r1 - r0) * (window[1].stop - c0) >= 1 << 17 else 1

        def band(cut):  # per plane: which of the band's rows, and which columns, hold a pixel > 0
            found = []
            for plane in planes:
                mask = self._take(plane, (slice(*cut), window[1])) > 0
                found.append((mask.any(axis=1), mask.any(axis=0)))
            return found

        cuts = [(r0 + a, r0 + b) for a, b in _workers.bands(r1 - r0, n)]
        found = _workers.run(band, cuts)
        boxes = [_bbox(np.concatenate([f[k][0] for f in found]), np.logical_or.reduce([f[k][1] for f in found]),
                       r0, c0) for k in range(len(planes))]
        return boxes[0], (boxes[1] if len(planes) > 1 else None)

    def _take(self, layer_array, box=None):
        rows, cols = (self.rows, self.cols) if box is None else self._indices(box)
        if not self.tiled and len(rows) and len(cols):  # untiled: a slice (a view), not a gather
            return layer_array[rows[0] : rows[-1] + 1, cols[0] : cols[-1] + 1]
        return layer_array[rows[:, None], cols[None, :]]

    def _indices(self, box):
        """Layer rows and columns under a background box."""
        r0, c0 = self.origin
        return (self.rows[box[0].start - r0 : box[0].stop - r0], self.cols[box[1].start - c0 : box[1].stop - c0])

    def region(self, fg_box=None):
        """The smallest background box that holds the coverage box and `fg_box`."""
        boxes = [b for b in (self.box, fg_box) if b is not None]
        if not boxes:
            return None
        return (slice(min(b[0].start for b in boxes), max(b[0].stop for b in boxes)),
                slice(min(b[1].start for b in boxes), max(b[1].stop for b in boxes)))

    @staticmethod
    def within(box, region):
        """`box` relative to `region` (both background boxes)."""
        return (slice(box[0].start - region[0].start, box[0].stop - region[0].start),
                slice(box[1].start - region[1].start, box[1].stop - region[1].start))

    def crop(self, fg_rgb, box, fg_alpha):
        """Foreground colour and alpha under a background box."""
        return (np.ascontiguousarray(self._take(fg_rgb, box)),
                np.ascontiguousarray(self._take(fg_alpha, box)))

    def crop_box(self, layer_array):
        """A per-layer-pixel (h, w) array cut to the coverage box."""
        return np.ascontiguousarray(self._take(np.asarray(layer_array, np.float32), self.box))

    def normal(self, w):
        """The unit normal of docs/format.md §3 for flattening w, over the box."""
        g = self.fields
        wx, wy = np.float32(w) * g.x, np.float32(w) * g.y
        r2 = wx * wx + wy * wy
        nz = np.sqrt(np.maximum(0, 1 - r2))
        norm = np.maximum(1, np.sqrt(r2))  # |(wx, wy, nz)|: 1 unless w·|(x, y)| > 1
        return wx / norm, wy / norm, nz / norm

    def fresnel_t_code(self, mode, w, size):
        """t of docs/format.md §4 quantised to a LUT index (uint16; 1/65535 steps)."""
        g = self.fields
        if mode == "euclid":
            t = g.length
        elif mode == "linf":
            t = np.maximum(np.abs(g.x), np.abs(g.y))
        else:
            t = 1 - self.normal(w)[2]
        if size == 65536:
            return to_codes(t, 16)
        return np.rint(np.clip(t, 0, 1) * (size - 1)).astype(np.uint16 if size <= 65536 else np.uint32)

    def transmittance(self, tint, density):
        """tint^(d·density) over the box, (h, w, 3) float32 (Beer–Lambert absorption)."""
        log_tint = np.log(np.asarray(tint, np.float32)) * np.float32(density)
        return np.exp(self.fields.d[:, :, None] * log_tint[None, None, :]).astype(np.float32)

    def plane_uv(self, w, distance):
        """Where the reflected eye ray meets the environment plane, in layer (u, v)."""
        h, wd = self.hw
        nx, ny, nz = self.normal(w)
        rz = np.maximum(2 * nz * nz - 1, np.float32(RZ_MIN))
        u = (self.box_cols.astype(np.float32) + 0.5) / wd
        v = 1 - (self.box_rows.astype(np.float32) + 0.5) / h
        u_hit = u[None, :] + np.float32(distance * self.m / wd) * (2 * nz * nx) / rz
        v_hit = v[:, None] + np.float32(distance * self.m / h) * (2 * nz * ny) / rz
        return u_hit.astype(np.float32), v_hit.astype(np.float32)


def composite(shape, background, environment=None, foreground=None, *, dark=None, bright=None,
              alpha_control=None, back_map=None, **params):
    """Composite a shape-mapped layer over a background (docs/format.md §4).

    Parameters
    ----------
    shape : ShapeMap, (h, w, 4) float32 array (x, y, d, c) or path
    background : (H, W[, C]) float32 array in [0, 1] or path
    environment : array or path, optional
        Reflected image; defaults to the background.
    foreground : (h, w[, C]) array or path, optional
        Painted over the layer with opacity α = alpha_g·α_FI.
    dark, bright, alpha_control : (h, w[, C]) arrays or paths, optional
        Painted shading (docs/format.md §8, docs/shading.md): the dark and bright
        paintings blended by `lights` into the foreground (not with
        `foreground`), and the region image of `alpha_rgb`.
    back_map : BackMap, (h, w, 4) array or path, optional
        Snell mode: the object's back (docs/format.md, "The back map"); the
        ray leaves through it instead of through the mirrored front.
    a : float, default 0.5
        Index control in [−1, 1] (a = log2 η); set `ior` instead to give η.
    ior : float, optional
    alpha_g : float, default 1
        Global opacity of the foreground.
    scale : float, default 0.25
        Displacement scale s, in layer shorter sides.
    w : float, default 0.5
        Flattening of the normal (docs/format.md §3), in (0, 1].
    gloss : float or (h, w) array, default 0
        Gaussian σ of the environment blur, environment pixels.
    translucency : float, default 0
        Gaussian σ of the background blur, pixels.
    adaptive_blur : float, default 0.1
        Extra σ per pixel of refraction displacement.
    fresnel_lo, fresnel_hi : str, optional
        The a = −1 and a = +1 Fresnel curves, ``'t:f,t:f,...'``.
    fresnel_t : {'euclid', 'linf', 'nz'}
    mirror : bool
        f = 1 (no refraction shows).
    no_reflection : bool
        f = 0.
    reflection : {'sphere', 'plane'}
    env_distance : float, default 1
        Plane mode: distance D of the environment plane, layer shorter sides.
    env_center : (float, float)
        Offset (cx, cy) of the reflection in environment units (v up).
    at : (int, int)
        Background pixel (x0, y0) of the layer's top-left corner.
    edge : {'clamp', 'reflect', 'wrap'}
        Background samples outside the image.
    tile : bool
        Repeat the shape map (and foreground) over the whole background.
    linear : bool
        Composite in linear light (inputs and output are sRGB).
    allow_extreme : bool
        Let `a` leave [−1, 1] ([−2, 2] in Snell mode).
    optics : {'artistic', 'snell'}
        The paper's linear refraction, or Snell's law through the object
        onto a background plane (docs/snell.md); Snell mode uses
        η = `ior` (or 2^a), and its own Fresnel unless curves are given.
    object_depth : float, default 1
        Snell mode: thickness d = 1 is this many layer shorter sides.
    bg_distance : float, default 1
        Snell mode: the background plane's distance behind the layer's
        middle, layer shorter sides.
    back : {'mirror', 'flat'}
        Snell mode: the back surface is the front mirrored about the
        mid-plane, or a plane (without a `back_map`).
    tint : (float, float, float), default (1, 1, 1)
        Tinted glass: the refracted background is multiplied by
        tint^(d·density) per channel (Beer–Lambert absorption through the
        thickness d), so thick parts take the colour and thin rims stay clear.
        Each channel in (0, 1]; it is what a thickness d = 1 lets through at
        density 1.
    density : float, default 1
        How strongly the tint absorbs, in [0, 1000].
    lights : sequence of Light (or dicts, or ``--light`` strings), default ()
        Up to 16 point or directional lights (:class:`render.Light`).
    style : (lo, hi), default (0, 1)
        Bright weight per light clamp((n·l − lo)/(hi − lo), 0, 1); (0, 1) is Lambert.
    alpha_rgb : (float, float, float), default (1, 1, 1)
        Opacities of the alpha-control image's red, green and blue regions.
    specular : bool, default False
        Add each light's Phong highlight colour·I·max(R_z, 0)^shininess to EI(R).
    shininess : float, default 200
    env_follows_light : float, default 0
        Gain g: the environment centre moves by −g·(light 0 − layer centre).
    lights_only : bool
        Return the bright weight T times c over black (the lights alone).
    shadows : bool
        Cast shadows from each light over the layer (shadowᵢ of docs/format.md §8;
        render/_shadows.py, docs/shading.md).
    light_radius : float, default 0
        Soft shadows: the radius (layer shorter sides) of lights that give
        none of their own.
    shadow_height : {'thickness', 'field'}
        Shadows and AO from the relief d·object_depth·m/2, or from the height
        integrated from the field (:func:`render.height_from_field`).
    ao : float, default 0
        Ambient-occlusion strength in [0, 1], a multiplier of the bright weight.
    ao_radius : float, default 0.05
        Its reach, layer shorter sides.
    bg_shadow : float, default 0
        Opacity of the layer's shadow on the background plane `bg_distance`
        behind it (the background darkens, the object does not).
    blend : str, default 'normal'
        Blend mode of the layer over what lies behind it, a W3C separable mode
        (normal, multiply, screen, add, overlay, soft-light, darken, lighten,
        difference; add is a clamped linear dodge), the layer's coverage and α
        its mask (render/_blend.py, docs/blend.md).
    reflection_blend : str, default 'normal'
        How EI(R) meets BI(T) inside the object, weighted by f: normal is the
        Fresnel mix; multiply lets the environment illuminate what shows through.

    Returns
    -------
    out : (H, W, 3) float32 in [0, 1]

    Notes
    -----
    Inputs go through :func:`render.as_float32` once. The environment wraps;
    background samples follow `edge`. Blurs come from a mip pyramid with a
    per-pixel level (see ``render/_pyramid.py``). For repeated renders of the
    same inputs use :class:`Compositor`, which keeps its pyramids.

    Examples
    --------
    >>> sm = np.zeros((8, 8, 4), np.float32); sm[..., 2:] = 1; sm[..., 0] = 0.5
    >>> bg = np.tile(np.linspace(0, 1, 16, dtype=np.float32), (16, 1))
    >>> out = composite(sm, bg, no_reflection=True, adaptive_blur=0)
    >>> round(float(out[0, 4, 0] - bg[0, 4]), 4)   # moved −a·d·s·m·x = −0.5 px
    -0.0333
    """
    return Compositor(shape, background, environment, foreground, dark=dark, bright=bright,
                      alpha_control=alpha_control, back_map=back_map).render(**params)
