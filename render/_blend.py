"""Blend modes: how a layer meets what lies behind it, and how the reflection meets the refraction.

The separable modes of the W3C *Compositing and Blending Level 1* recommendation
(the ones paint programs and compositors follow), each a function B(Cb, Cs) of
the backdrop Cb and the source Cs, per channel, both in [0, 1]:

============  ===========================================================
normal        Cs
multiply      Cb·Cs
screen        Cb + Cs − Cb·Cs
add           min(1, Cb + Cs): *clamped linear dodge* (not a W3C blend mode;
              Photoshop's Linear Dodge, Krita's Addition, OpenRaster's svg:plus)
overlay       HardLight(Cs, Cb): 2·Cb·Cs for Cb ≤ ½, else Screen(Cs, 2·Cb − 1)
soft-light    Cb − (1 − 2Cs)·Cb·(1 − Cb) for Cs ≤ ½,
              else Cb + (2Cs − 1)·(D(Cb) − Cb), with
              D(Cb) = ((16Cb − 12)Cb + 4)Cb for Cb ≤ ¼, else √Cb
darken        min(Cb, Cs)
lighten       max(Cb, Cs)
difference    |Cb − Cs|
============  ===========================================================

With an opaque backdrop the W3C's general formula is
co = αs·B(Cb, Cs) + (1 − αs)·Cb, the source's alpha αs the mask.

**The layer** (``blend``). docs/format.md §4's equation is a source-over of the
layer's own colour Cs with the mask M onto the backdrop BI::

    CI = α·FI + (1 − α)·(c·L + (1 − c)·BI) = M·Cs + (1 − M)·BI,
    M = α + (1 − α)·c,   M·Cs = α·FI + (1 − α)·c·L,   L = f·EI(R) + (1 − f)·BI(T)

(the foreground over the glass, both over the background). A blend mode
replaces Cs by B(BI, Cs): CI = M·B(BI, Cs) + (1 − M)·BI. Mode ``normal`` is
today's equation and takes today's code path untouched. The renderer first
composites as ``normal`` and then recovers M·Cs = CI − (1 − M)·BI from it, so
the hook is one call after the composite. Each mode is evaluated in premultiplied
form, M·B(Cb, Cs) from M·Cs and M (clipping Cs to [0, 1] is clipping M·Cs to
[0, M]), so nothing is divided by M: the float32 rounding of that subtraction
stays of the order of float32 rounding in the result, however small M is.

**The reflection** (``reflection_blend``): inside the object EI(R) is the
source and the refracted background BI(T) the backdrop, with the Fresnel weight
f as the mask: L = f·B(BI(T), EI(R)) + (1 − f)·BI(T). ``normal`` is today's
Fresnel mix; ``multiply`` lets a blurred environment *illuminate* what shows
through the object (the paper: "glossy reflections combined with other
compositing operations such as multiplication can be used to obtain other
effects such as environment illumination"), ``screen`` and ``add`` lighten it.
A specular highlight (docs/format.md §8) is part of EI(R), so it blends with it.

Both operands are clipped to [0, 1] first in the non-normal modes, the
W3C's domain (a highlight over 1 saturates at white; normal leaves its
values as they were). Everything happens in the space the renderer
composites in: sRGB values, or linear light with ``linear``.
"""

import numpy as np

from . import _validate as V
from ._errors import ShapemapError
from . import _workers  # the renderer's worker threads

#: Rows per band of the banded evaluation (as render/_shading.py).
_BAND = 64

#: The blend modes, W3C names (docs/format.md §4, docs/renderer.md).
BLEND_MODES = ("normal", "multiply", "screen", "add", "overlay", "soft-light", "darken", "lighten", "difference")
#: render.DEFAULTS entries: the layer's mode and the reflection's.
BLEND_DEFAULTS = {"blend": "normal", "reflection_blend": "normal"}


# Each mode in premultiplied form: M·B(Cb, Cs) from Cb, P = M·Cs (P in [0, M]) and the mask M,
# so that no division by M is needed (M·Cs is what the normal composite holds) and the
# branch tests Cs ≤ ½ read P ≤ M/2. With M = 1 they are B(Cb, Cs) itself.
_ONE, _TWO = np.float32(1), np.float32(2)


def _normal(cb, p, m):
    return p


def _multiply(cb, p, m):
    return cb * p


def _screen(cb, p, m):  # M·(Cb + Cs − Cb·Cs)
    return p + cb * (m - p)


def _add(cb, p, m):  # M·min(1, Cb + Cs)
    return np.minimum(m * cb + p, m)


def _overlay(cb, p, m):
    # HardLight(Cs, Cb), the roles swapped: the backdrop chooses multiply (2Cb·Cs) or
    # Screen(Cs, 2Cb − 1) = Cs·(2 − 2Cb) + 2Cb − 1
    twice = cb + cb
    return np.where(cb <= 0.5, twice * p, p * (_TWO - twice) + m * (twice - _ONE))


def _soft_light(cb, p, m):
    # M·Cb + M·(2Cs − 1)·G with G = Cb·(1 − Cb) where Cs ≤ ½, else D(Cb) − Cb
    d = np.where(cb <= 0.25, ((np.float32(16) * cb - np.float32(12)) * cb + np.float32(4)) * cb, np.sqrt(cb))
    k = p + p - m  # M·(2Cs − 1): ≤ 0 in the darkening half
    g = np.where(k <= 0, cb * (_ONE - cb), d - cb)
    g *= k
    g += m * cb
    return g


def _darken(cb, p, m):
    return np.minimum(m * cb, p)


def _lighten(cb, p, m):
    return np.maximum(m * cb, p)


def _difference(cb, p, m):
    return np.abs(m * cb - p)


_FUNCTIONS = {"normal": _normal, "multiply": _multiply, "screen": _screen, "add": _add, "overlay": _overlay,
              "soft-light": _soft_light, "darken": _darken, "lighten": _lighten, "difference": _difference}


def check_blend_params(p, name=lambda key: f"`{key}`"):
    """Check ``blend`` and ``reflection_blend`` in place (``resolve_params``)."""
    for key in BLEND_DEFAULTS:
        p[key] = V.choice(p[key], name(key), BLEND_MODES)
        if p[key] != "normal" and p["profile"] == "mock3d":
            raise ShapemapError(f"{name(key)} {p[key]} needs the native profile; the mock3d profile "
                                "composites as its program does")
    return p


def blend_function(backdrop, source, *, mode):
    """B(Cb, Cs) of a W3C separable blend mode, per channel (no mask).

    Parameters
    ----------
    backdrop, source : (..., C) float32 arrays in [0, 1]
        Cb and Cs; they broadcast.
    mode : str
        One of :data:`BLEND_MODES`.

    Returns
    -------
    (..., C) float32

    Examples
    --------
    >>> cb = np.array([0.25, 0.75], np.float32); cs = np.array([0.5, 0.5], np.float32)
    >>> blend_function(cb, cs, mode="multiply"), blend_function(cb, cs, mode="screen")
    (array([0.125, 0.375], dtype=float32), array([0.625, 0.875], dtype=float32))
    """
    V.choice(mode, "`mode`", BLEND_MODES)
    cb = np.asarray(backdrop, np.float32)
    cs = np.asarray(source, np.float32)
    return np.asarray(_FUNCTIONS[mode](cb, cs, _ONE), np.float32)


def blend(backdrop, source, mask, *, mode):
    """A source blended onto an opaque backdrop through a mask: M·B(Cb, Cs) + (1 − M)·Cb.

    Parameters
    ----------
    backdrop, source : (h, w, C) float32 in [0, 1]
        Cb and Cs (clipped to [0, 1] unless `mode` is ``normal``).
    mask : (h, w) float32 in [0, 1]
        The source's alpha M.
    mode : str
        One of :data:`BLEND_MODES`.

    Returns
    -------
    (h, w, C) float32

    Examples
    --------
    >>> cb = np.full((1, 2, 3), 0.5, np.float32); cs = np.full((1, 2, 3), 0.25, np.float32)
    >>> blend(cb, cs, np.array([[1.0, 0.5]], np.float32), mode="multiply")[0, :, 0]
    array([0.125 , 0.3125], dtype=float32)
    """
    V.choice(mode, "`mode`", BLEND_MODES)
    cb = np.asarray(backdrop, np.float32)
    cs = np.asarray(source, np.float32)
    m = np.asarray(mask, np.float32)[..., None]
    if mode != "normal":
        cb, cs = np.clip(cb, 0, 1), np.clip(cs, 0, 1)
    out = _FUNCTIONS[mode](cb, cs * m, m)
    out += cb - m * cb
    return out


def _in_bands(rows, task):
    """``task(band)`` for bands of :data:`_BAND` rows, on the renderer's worker threads.

    numpy releases the GIL, and a band's temporaries stay in the cache, so the
    arithmetic costs less CPU time as well as less wall time.
    """
    _workers.run(task, [slice(r, min(rows, r + _BAND)) for r in range(0, rows, _BAND)])


def mix_reflection(reflection, refraction, f, mode):
    """L = f·B(BI(T), EI(R)) + (1 − f)·BI(T) over the coverage box (``reflection_blend``, not normal)."""
    out = np.empty_like(refraction)

    def task(band):
        out[band] = blend(refraction[band], reflection[band], f[band], mode=mode)

    _in_bands(out.shape[0], task)
    return out


def blend_layer(comp, lay, p, region, fg_box, work, backdrop):
    """The hook of ``Compositor.render``: `work` (CI in the working space, over `region`) blended in place.

    `work` holds the normal composite M·Cs + (1 − M)·BI; it becomes
    M·B(BI, Cs) + (1 − M)·BI with M = α + (1 − α)·c (see the module docstring).
    """
    mask = np.zeros(work.shape[:2], np.float32)
    if lay.box is not None:
        mask[lay.within(lay.box, region)] = lay.fields.c
    if fg_box is not None:
        _, fg_alpha = comp._foreground_layer(lay, p, fg_box)
        alpha = fg_alpha * np.float32(p["alpha_g"])
        sub = lay.within(fg_box, region)
        mask[sub] = alpha + (1 - alpha) * mask[sub]

    def task(band):
        cb = np.clip(backdrop[band], 0, 1)
        m = mask[band][:, :, None]
        base = cb - m * cb  # (1 − M)·BI
        premultiplied = work[band] - base  # M·Cs
        np.clip(premultiplied, 0, m, out=premultiplied)  # Cs in [0, 1]
        out = _FUNCTIONS[p["blend"]](cb, premultiplied, m)
        out += base
        work[band] = out

    _in_bands(work.shape[0], task)
    return work


__all__ = ["BLEND_DEFAULTS", "BLEND_MODES", "blend", "blend_function", "check_blend_params"]
