"""An independent, literal transcription of docs/mock3d_arithmetic.md: the oracle for the mock3d profile.

It imports only math and numpy, never render, and walks the canvas pixel by
pixel in float64 (slow: keep its images small). Images are float arrays in
[0, 1] of shape (H, W, C); lights are dicts with the page's keys.
"""

import math

import numpy as np


def texel(image, s, t):
    """Bilinear, clamp to edge, texel centres, unit square, row 0 at t = 1."""
    H, W = image.shape[:2]
    x = s * W - 0.5
    y = (1 - t) * H - 0.5
    j0 = math.floor(x)
    i0 = math.floor(y)
    fx = x - j0
    fy = y - i0

    def px(i, j):
        i = min(max(i, 0), H - 1)
        j = min(max(j, 0), W - 1)
        return np.asarray(image[i, j], np.float64)

    top = px(i0, j0) * (1 - fx) + px(i0, j0 + 1) * fx
    bottom = px(i0 + 1, j0) * (1 - fx) + px(i0 + 1, j0 + 1) * fx
    return top * (1 - fy) + bottom * fy


def rgba(v):
    """A texel as the page's vec4: grey repeated, alpha 1 when the image has none."""
    v = np.atleast_1d(np.asarray(v, np.float64))
    if v.size == 1:
        return np.array([v[0], v[0], v[0], 1.0])
    if v.size == 2:
        return np.array([v[0], v[0], v[0], v[1]])
    if v.size == 3:
        return np.array([v[0], v[1], v[2], 1.0])
    return v[:4].copy()


def norm(v):
    return v / math.sqrt(float(v @ v))


def fract(x):
    return x - math.floor(x)


def wrap(c):
    return 1 - fract(c) if (c < 0 or c > 1) else c


def mock3d_pixel(s, t, images, u, lights, seen=None):
    """The page's colour at canvas point (s, t); also returns d_z (for the ill-conditioned test).

    `seen`, a set, collects the names of the branches taken (inside the mask).
    """
    seen = set() if seen is None else seen
    shape = rgba(texel(images["shape"], s, t))
    d = norm(2 * shape[:3] - 1)
    n = norm(np.array([0.0, 0.0, 1.0]) + d)
    mask = shape[3]
    inside = mask > 0
    nx, ny, nz = n

    # lights
    P = np.array([s - 0.5, t - 0.5, 0.0])
    T = np.array([0.0, 0.0, 0.0, 1.0])
    spec = np.zeros(3)
    for L in lights:
        mx, my = L["mouseXY"]
        pos = np.array([2 * mx, -2 * my, L["pointLightDis"] + 0.05])
        vL = norm(pos - P)
        cos = float(n @ vL)
        col = np.array(L["color"], np.float64)
        if L["diffuse"]:
            ti = min(max((cos - u["styleDark"]) / (u["styleBright"] - u["styleDark"]), 0.0), 1.0)
            dist = math.sqrt(float((pos - P) @ (pos - P)))
            T = T + (1 - ti) * np.append(col, 1.0) * L["intensity"] / (1 + 4 * L["decay"] * dist)
        if L["specular"]:
            R = -vL + 2 * float(n @ vL) * n
            spec = spec + col * max(R[2], 0.0) ** 200
    dark = rgba(texel(images["dark"], s, t))
    bright = rgba(texel(images["bright"], s, t))
    diffuse = dark * (1 - T) + bright * T
    if u["lightsOnly"]:
        return T[:3] * mask, d[2]

    # alpha control
    if images.get("alpha") is not None:
        r, g, b = rgba(texel(images["alpha"], s, t))[:3]
    else:
        r = g = b = 1.0
    alpha = diffuse[3] * (1 - r + u["alphaR"] * r) * (1 - g + u["alphaG"] * g) * (1 - b + u["alphaB"] * b)

    # reflection
    mx, my = lights[0]["mouseXY"]
    if u["reflMap"] == 1:
        rv = 2 * float(n @ np.array([0.0, 0.0, 1.0])) * n - np.array([0.0, 0.0, 1.0])
        rcx = s + rv[0] / rv[2] * u["FGdis"] - 0.5 * mx
        rcy = t + rv[1] / rv[2] * u["FGdis"] + 0.5 * my
    else:
        rcx = s + nx / nz * u["FGdis"] - 0.5 * mx
        rcy = t + ny / nz * u["FGdis"] + 0.5 * my
    vx, vy = (rcx - 0.5) / 0.5, (rcy - 0.5) / 0.5
    rcx = vx * (1 - u["FGscaleX"]) - u["FGshiftX"] + 0.5
    rcy = vy * (1 - u["FGscaleY"]) - u["FGshiftY"] + 0.5
    if inside:
        seen.update(name for name, hit in (("wrap-low", min(rcx, rcy) < 0), ("wrap-high", max(rcx, rcy) > 1))
                    if hit)
    rcx, rcy = wrap(rcx), wrap(rcy)
    refl = rgba(texel(images["reflection"], rcx, rcy))[:3] + spec

    # refraction
    k = u["logIOR"]
    if k > 0:
        direction = (k * nx, k * ny, k * nz - 1 - k)
    elif k < 0:
        direction = (k * nz * nx, k * nz * ny, -(1 - k) - k * (nx * nx + ny * ny))
    else:
        direction = (0.0, 0.0, -1.0)
    rc2x = s + direction[0] / direction[2] * 2 * u["BGdis"]
    rc2y = t + direction[1] / direction[2] * 2 * u["BGdis"]
    refr = rgba(texel(images["refraction"], rc2x, rc2y))[:3]

    # Fresnel
    c = nz
    N = (k + 1) / 2
    A = 0.02 * (1 - N) + 0.30 * N
    B = 0.0
    C = 0.4 * (1 - N) + 1.0 * N
    D = 1.0
    k1 = math.sqrt(1 - u["fresnelB"] ** 2)
    k2 = math.sqrt(1 - u["fresnelC"] ** 2)
    if c > k1:
        F = (c - k1) / (1 - k1)
        piece = "fresnel-1"
        f = A * F + B * (1 - F)
    elif c > k2:
        F = (c - k2) / (k1 - k2)
        piece = "fresnel-2"
        f = B * F + C * (1 - F)
    else:
        F = c / k2
        piece = "fresnel-3"
        f = C * F + D * (1 - F)
    if inside:
        seen.add(piece)
    phi = u["fresnelIntensity"]
    f = phi + f * (1 - phi) if phi > 0 else f * (1 + phi)
    if u["checkFresnel"]:
        refl = np.ones(3)
        refr = np.zeros(3)
    fres = refl * f + refr * (1 - f)

    final = fres * (1 - alpha) + diffuse[:3] * alpha
    background = rgba(texel(images["refraction"], s, t))[:3]
    return background * (1 - mask) + final * mask, d[2]


def mock3d_render(images, uniforms, lights, seen=None):
    """The whole canvas (the shape map's size): (H, W, 3) clamped to [0, 1], and d_z (H, W)."""
    H, W = images["shape"].shape[:2]
    out = np.zeros((H, W, 3))
    dz = np.zeros((H, W))
    for i in range(H):
        for j in range(W):
            s = (j + 0.5) / W
            t = 1 - (i + 0.5) / H
            out[i, j], dz[i, j] = mock3d_pixel(s, t, images, uniforms, lights, seen)
    return np.clip(out, 0, 1), dz
