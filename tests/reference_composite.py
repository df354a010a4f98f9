"""A slow, literal per-pixel evaluation of the compositing equation (docs/format.md §4).

This is the test oracle for ``render.composite``. It is written from docs/format.md
and the lead's written definitions only, never from the implementation: one
Python loop over the background's pixels, plain ``math`` per pixel, its own
bilinear interpolation and edge modes, its own Fresnel curve parser and
piecewise-linear interpolation, its own sRGB transfer functions. Being slow
is the point; use it on images of a few thousand pixels.

    CI = α·FI + (1 − α)·( c·( f·EI(R) + (1 − f)·BI(T) ) + (1 − c)·BI )

Blur (gloss, translucency, adaptive blur) is not modelled; a test that needs
it hands in pre-blurred images through ``refraction_image`` and
``environment_image``.
"""

import math

import numpy as np

from reference_blend import over

FRESNEL_LO = "0:0.111,0.3:0.111,0.4:0.120,0.45:0.162,0.48:0.283,0.5:1,1:1"
FRESNEL_HI = "0:0.111,0.5:0.111,0.7:0.113,0.8:0.120,0.9:0.162,0.95:0.248,0.98:0.404,1:1"


# -- small helpers -----------------------------------------------------------

def parse_curve(text):
    """'t:f,t:f,...' -> list of (t, f) floats, in the given order."""
    points = []
    for item in text.split(","):
        t, f = item.split(":")
        points.append((float(t), float(f)))
    return points


def curve_value(points, t):
    """Piecewise-linear interpolation with np.interp's semantics (ends held)."""
    if t <= points[0][0]:
        return points[0][1]
    if t >= points[-1][0]:
        return points[-1][1]
    for (t0, f0), (t1, f1) in zip(points, points[1:]):
        if t0 <= t <= t1:
            if t1 == t0:
                return f1
            return f0 + (f1 - f0) * (t - t0) / (t1 - t0)
    raise AssertionError("unreachable: curve not increasing in t")


def srgb_to_linear(v):
    """IEC 61966-2-1 decoding of one value in [0, 1]."""
    if v <= 0.04045:
        return v / 12.92
    return ((v + 0.055) / 1.055) ** 2.4


def linear_to_srgb(v):
    """IEC 61966-2-1 encoding of one value in [0, 1]."""
    if v <= 0.0031308:
        return 12.92 * v
    return 1.055 * v ** (1 / 2.4) - 0.055


def edge_index(k, n, edge):
    """Integer pixel index k mapped into [0, n) by an edge mode.

    clamp: replicate the edge pixel; reflect: half-sample symmetric
    (... c b a | a b c ...); wrap: periodic.
    """
    if edge == "clamp":
        return min(max(k, 0), n - 1)
    if edge == "reflect":
        k = k % (2 * n)
        return k if k < n else 2 * n - 1 - k
    if edge == "wrap":
        return k % n
    raise ValueError(f"unknown edge mode {edge!r}")


def bilinear(image, col, row, edge):
    """Bilinear sample of a nested-list image [row][col][channel] at (col, row).

    Pixel centres sit at integer coordinates.
    """
    n_rows, n_cols = len(image), len(image[0])
    c0, r0 = math.floor(col), math.floor(row)
    fc, fr = col - c0, row - r0
    ca, cb = edge_index(c0, n_cols, edge), edge_index(c0 + 1, n_cols, edge)
    ra, rb = edge_index(r0, n_rows, edge), edge_index(r0 + 1, n_rows, edge)
    p00, p01 = image[ra][ca], image[ra][cb]
    p10, p11 = image[rb][ca], image[rb][cb]
    return [
        (1 - fr) * ((1 - fc) * p00[k] + fc * p01[k]) + fr * ((1 - fc) * p10[k] + fc * p11[k])
        for k in range(len(p00))
    ]


def _rgb(image, name):
    """(H, W[, C]) array -> float64 (H, W, 3): alpha dropped, grey repeated."""
    image = np.asarray(image, dtype=np.float64)
    if image.ndim == 2:
        image = image[:, :, None]
    if image.shape[2] in (1, 2):
        return np.repeat(image[:, :, :1], 3, axis=2)
    if image.shape[2] in (3, 4):
        return image[:, :, :3].copy()
    raise ValueError(f"{name}: unexpected shape {image.shape}")


def _to_list(image, linear):
    if linear:
        image = np.vectorize(srgb_to_linear)(image)
    return image.tolist()


def normal(x, y, w):
    """docs/format.md §3: n = normalize(w·x, w·y, sqrt(max(0, 1 − w²(x² + y²))))."""
    nx, ny = w * x, w * y
    nz = math.sqrt(max(0.0, 1.0 - w * w * (x * x + y * y)))
    norm = math.sqrt(nx * nx + ny * ny + nz * nz)
    return nx / norm, ny / norm, nz / norm


# -- the oracle --------------------------------------------------------------

def reference_composite(
    shape,
    background,
    environment=None,
    foreground=None,
    *,
    a=0.5,
    ior=None,
    alpha_g=1.0,
    scale=0.25,
    w=0.5,
    fresnel_lo=FRESNEL_LO,
    fresnel_hi=FRESNEL_HI,
    fresnel_t="euclid",
    mirror=False,
    no_reflection=False,
    reflection="sphere",
    env_distance=1.0,
    env_center=(0.0, 0.0),
    at=(0, 0),
    edge="clamp",
    tile=False,
    linear=False,
    refraction_image=None,
    environment_image=None,
    blend="normal",
    reflection_blend="normal",
):
    """Evaluate docs/format.md §4 pixel by pixel; returns float64 (H, W, 3).

    ``refraction_image`` (H, W, 3), if given, replaces the background for the
    refracted lookup BI(T) only (a pre-blurred background); likewise
    ``environment_image`` replaces the environment for EI(R). Both are taken
    as already in the working space (no sRGB decoding applied to them).

    ``blend`` and ``reflection_blend`` (reference_blend.py's modes): the layer, of
    colour Cs and alpha M with M·Cs = α·FI + (1 − α)·c·L and M = α + (1 − α)·c (so that
    normal is the equation above), is blended onto BI: M·B(BI, Cs) + (1 − M)·BI; inside
    the object L = f·B(BI(T), EI(R)) + (1 − f)·BI(T) instead of the Fresnel mix.
    """
    sm = np.asarray(getattr(shape, "data", shape), dtype=np.float64)
    h, wid = sm.shape[:2]
    m = min(h, wid)
    smap = sm.tolist()

    bg = _rgb(background, "background")
    H, W = bg.shape[:2]
    env = bg if environment is None else _rgb(environment, "environment")
    He, We = env.shape[:2]
    BI = _to_list(bg, linear)
    EI = _to_list(env, linear) if environment_image is None else np.asarray(environment_image, np.float64).tolist()
    BT = BI if refraction_image is None else np.asarray(refraction_image, np.float64).tolist()

    if foreground is None:
        FI = None
    else:
        fg = np.asarray(foreground, dtype=np.float64)
        if fg.ndim == 2:
            fg = fg[:, :, None]
        fg_alpha = fg[:, :, 3] if fg.shape[2] == 4 else (fg[:, :, 1] if fg.shape[2] == 2 else np.ones((h, wid)))
        FI = _to_list(_rgb(fg, "foreground"), linear)
        FA = fg_alpha.tolist()

    if ior is not None:
        a = math.log2(ior)
    lo, hi = parse_curve(fresnel_lo), parse_curve(fresnel_hi)
    cx, cy = env_center
    x0, y0 = at

    out = [[list(BI[I][J]) for J in range(W)] for I in range(H)]
    for I in range(H):
        for J in range(W):
            if tile:
                i, j = (I - y0) % h, (J - x0) % wid
            else:
                i, j = I - y0, J - x0
                if not (0 <= i < h and 0 <= j < wid):
                    continue
            x, y, d, c = smap[i][j]
            bi = BI[I][J]

            # Refraction: sample BI at (J, I) + a·d·s·m·(−x, +y).
            dcol = a * d * scale * m * (-x)
            drow = a * d * scale * m * y
            bt = bilinear(BT, J + dcol, I + drow, edge)

            # Reflection and Fresnel.
            if no_reflection:
                f, e = 0.0, [0.0, 0.0, 0.0]
            else:
                nx, ny, nz = normal(x, y, w)
                if reflection == "sphere":
                    ru, rv = 0.5 * x + 0.5 + cx, 0.5 * y + 0.5 + cy
                elif reflection == "plane":
                    rx, ry, rz = 2 * nz * nx, 2 * nz * ny, 2 * nz * nz - 1
                    rz = max(rz, 0.1)
                    u, v = (j + 0.5) / wid, 1 - (i + 0.5) / h
                    ru = u + env_distance * (rx / rz) * m / wid
                    rv = v + env_distance * (ry / rz) * m / h
                else:
                    raise ValueError(f"unknown reflection {reflection!r}")
                e = bilinear(EI, ru * We - 0.5, (1 - rv) * He - 0.5, "wrap")
                if mirror:
                    f = 1.0
                else:
                    if fresnel_t == "euclid":
                        t = min(1.0, math.sqrt(x * x + y * y))
                    elif fresnel_t == "linf":
                        t = min(1.0, max(abs(x), abs(y)))
                    elif fresnel_t == "nz":
                        t = 1.0 - nz
                    else:
                        raise ValueError(f"unknown fresnel_t {fresnel_t!r}")
                    f = (1 - a) / 2 * curve_value(lo, t) + (1 + a) / 2 * curve_value(hi, t)
                    f = min(1.0, max(0.0, f))

            if FI is None:
                alpha, fi = 0.0, [0.0, 0.0, 0.0]
            else:
                alpha, fi = alpha_g * FA[i][j], FI[i][j]
            if blend == "normal" and reflection_blend == "normal":
                out[I][J] = [
                    alpha * fi[k] + (1 - alpha) * (c * (f * e[k] + (1 - f) * bt[k]) + (1 - c) * bi[k])
                    for k in range(3)
                ]
                continue
            inside = [over(reflection_blend, bt[k], e[k], f) for k in range(3)]
            mask = alpha + (1 - alpha) * c
            for k in range(3):
                cs = (alpha * fi[k] + (1 - alpha) * c * inside[k]) / mask if mask > 0 else 0.0
                out[I][J][k] = over(blend, bi[k], cs, mask)

    result = np.array(out, dtype=np.float64)
    if linear:
        result = np.vectorize(linear_to_srgb)(np.clip(result, 0, 1))
    return result


# -- the tolerance -----------------------------------------------------------

def remap_error_bound(image, edge, *, step=1 / 32):
    """Largest change of a bilinear lookup when its position moves by step/2.

    OpenCV's remap rounds each coordinate to a multiple of 1/32 pixel, so a
    sample lands up to 1/64 px away (per axis) from where it should. Inside a
    bilinear cell the partial derivative along an axis is a convex mix of
    neighbouring-pixel differences along that axis, so the error is at most
    (max |Δcol| + max |Δrow|) · 1/64, with the differences taken across the
    edge the way the edge mode extends the image (wrap adds the last-first
    pair; clamp and reflect add only zero differences).
    """
    image = np.asarray(image, np.float64)
    if image.ndim == 2:
        image = image[:, :, None]
    wrap = edge == "wrap"
    gcol = np.abs(np.diff(image, axis=1, append=image[:, :1] if wrap else image[:, -1:])).max()
    grow = np.abs(np.diff(image, axis=0, append=image[:1] if wrap else image[-1:])).max()
    return (gcol + grow) * step / 2
