"""The W3C Compositing and Blending Level 1 separable blend modes, one value at a time.

Test oracle for ``render/_blend.py``, written from the recommendation's text
(https://www.w3.org/TR/compositing-1/#blending, section 10: "Blending"), never
from the code under test: plain ``math``, one channel value per call. ``cb``
is the backdrop, ``cs`` the source, both in [0, 1]. ``add`` is not a W3C blend
mode: it is the clamped linear dodge min(1, Cb + Cs) (the project's choice,
docs/renderer.md).

With an opaque backdrop the recommendation's general formula
``Cs' = (1 - αb)·Cs + αb·B(Cb, Cs)``, ``co = αs·Cs' + αb·Cb·(1 - αs)`` is
``αs·B(Cb, Cs) + (1 - αs)·Cb``: :func:`over`.
"""

import math


def normal(cb, cs):
    return cs


def multiply(cb, cs):
    return cb * cs


def screen(cb, cs):
    return cb + cs - cb * cs


def hard_light(cb, cs):
    # "if(Cs <= 0.5) B(Cb, Cs) = Multiply(Cb, 2 x Cs) else B(Cb, Cs) = Screen(Cb, 2 x Cs -1)"
    if cs <= 0.5:
        return multiply(cb, 2 * cs)
    return screen(cb, 2 * cs - 1)


def overlay(cb, cs):
    # "B(Cb, Cs) = HardLight(Cs, Cb)"
    return hard_light(cs, cb)


def soft_light(cb, cs):
    # "if(Cs <= 0.5) B(Cb, Cs) = Cb - (1 - 2 x Cs) x Cb x (1 - Cb)
    #  else B(Cb, Cs) = Cb + (2 x Cs - 1) x (D(Cb) - Cb)
    #  with if(Cb <= 0.25) D(Cb) = ((16 * Cb - 12) x Cb + 4) x Cb else D(Cb) = sqrt(Cb)"
    if cs <= 0.5:
        return cb - (1 - 2 * cs) * cb * (1 - cb)
    d = ((16 * cb - 12) * cb + 4) * cb if cb <= 0.25 else math.sqrt(cb)
    return cb + (2 * cs - 1) * (d - cb)


def darken(cb, cs):
    return min(cb, cs)


def lighten(cb, cs):
    return max(cb, cs)


def difference(cb, cs):
    return abs(cb - cs)


def add(cb, cs):
    return min(1.0, cb + cs)


MODES = {"normal": normal, "multiply": multiply, "screen": screen, "add": add, "overlay": overlay,
         "soft-light": soft_light, "darken": darken, "lighten": lighten, "difference": difference}


def clip01(v):
    return min(1.0, max(0.0, v))


def over(mode, cb, cs, alpha):
    """A source of alpha `alpha` blended onto an opaque backdrop: αs·B(Cb, Cs) + (1 − αs)·Cb.

    Outside normal, both colours are clipped to [0, 1] first (the recommendation's domain).
    """
    if mode != "normal":
        cb, cs = clip01(cb), clip01(cs)
    return alpha * MODES[mode](cb, cs) + (1 - alpha) * cb
