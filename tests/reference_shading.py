"""A slow, literal per-pixel evaluation of painted shading (docs/format.md §8).

The test oracle for ``render``'s shading, written from docs/format.md §3 and §8 only,
never from the implementation: plain ``math`` per pixel, one Python loop, its
own light geometry. Use it on images of a few thousand pixels.

Lights are plain dicts: ``{"kind": "point", "at": (col, row), "height": h}`` or
``{"kind": "directional", "direction": (x, y, z)}``, with optional
``colour`` (RGB), ``intensity``, ``decay`` and ``specular`` (bool).
"""

import math

import numpy as np


def normal(x, y, c, w):
    """docs/format.md §3, flat where c = 0 (§2: x, y are ignored there)."""
    if c <= 0:
        return (0.0, 0.0, 1.0)
    wx, wy = w * x, w * y
    nz = math.sqrt(max(0.0, 1 - (wx * wx + wy * wy)))
    norm = math.sqrt(wx * wx + wy * wy + nz * nz)
    return (wx / norm, wy / norm, nz / norm)


def _light_vector(light, P, at, hw):
    """(unit l, distance or None) from P towards the light, layer shorter sides."""
    h, w = hw
    m = min(h, w)
    if light["kind"] == "directional":
        d = light["direction"]
        n = math.sqrt(sum(v * v for v in d))
        return tuple(v / n for v in d), None
    col, row = light["at"][0] - at[0], light["at"][1] - at[1]
    L = ((col + 0.5) / m, (h - row - 0.5) / m, light.get("height", 0.5))
    v = tuple(L[k] - P[k] for k in range(3))
    dist = math.sqrt(sum(t * t for t in v))
    return tuple(t / dist for t in v), dist


def shade(shape, lights, *, dark=None, bright=None, control=None, w=0.5, style=(0.0, 1.0),
          alpha_rgb=(1.0, 1.0, 1.0), shininess=200.0, at=(0, 0)):
    """T, S (RGB), α_FI and the specular sum per layer pixel.

    Parameters
    ----------
    shape : (h, w, 4) array (x, y, d, c)
    dark, bright : (h, w, 4) RGBA arrays, optional
    control : (h, w, 3) array, optional

    Returns
    -------
    dict of arrays: T (h, w, 3), S (h, w, 3), alpha (h, w), spec (h, w, 3)
    """
    h, wd = shape.shape[:2]
    m = min(h, wd)
    lo, hi = style
    T = np.zeros((h, wd, 3))
    S = np.zeros((h, wd, 3))
    A = np.zeros((h, wd))
    spec = np.zeros((h, wd, 3))
    for i in range(h):
        for j in range(wd):
            x, y, _, c = (float(v) for v in shape[i, j])
            n = normal(x, y, c, w)
            P = ((j + 0.5) / m, (h - i - 0.5) / m, 0.0)
            t = [0.0, 0.0, 0.0]
            s = [0.0, 0.0, 0.0]
            for light in lights:
                l, dist = _light_vector(light, P, at, (h, wd))
                cos = sum(n[k] * l[k] for k in range(3))
                b = min(1.0, max(0.0, (cos - lo) / (hi - lo)))
                colour = light.get("colour", (1.0, 1.0, 1.0))
                intensity = light.get("intensity", 1.0)
                atten = 1.0 if dist is None else 1.0 / (1.0 + light.get("decay", 0.0) * dist)
                rz = 2 * cos * n[2] - l[2]
                for k in range(3):
                    t[k] += b * colour[k] * intensity * atten
                    if light.get("specular", True):
                        s[k] += colour[k] * intensity * max(rz, 0.0) ** shininess
            T[i, j] = t
            spec[i, j] = s
            if dark is not None:
                mean = min(1.0, max(0.0, sum(t) / 3))
                for k in range(3):
                    S[i, j, k] = dark[i, j, k] * (1 - t[k]) + bright[i, j, k] * t[k]
                alpha = dark[i, j, 3] * (1 - mean) + bright[i, j, 3] * mean
                if control is not None:
                    for k in range(3):
                        r = float(control[i, j, k])
                        alpha *= 1 - r + alpha_rgb[k] * r
                A[i, j] = alpha
    return {"T": T, "S": S, "alpha": A, "spec": spec}
