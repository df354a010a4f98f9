"""Smoothing along the outline: the rim's normals without isolated outliers.

Near an occluding contour the normal turns quickly across the outline but
slowly along it, and the 3D normal's angle is most sensitive there (its
z = sqrt(1 - x² - y²) magnifies any error in x, y by about 1/z). So the
rim gets a 1D Gaussian along the outline's tangent, strongest at the
outline and fading out over a band inside it, restricted to the object's
trusted pixels: noise is averaged where the shape changes least, and the
outside never bleeds in.
"""

import cv2
import numpy as np

RIM_SAMPLES = 4  # taps on each side of the pixel along the tangent


def outline_tangent(mask):
    """Unit tangent of `mask`'s outline (H, W, 2) in (col, row) pixel steps, and the
    distance (px) of each pixel inside `mask` to its outline."""
    dist = cv2.distanceTransform(mask.astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    soft = cv2.GaussianBlur(dist, (0, 0), 1.5)
    gy, gx = np.gradient(soft)
    norm = np.maximum(np.hypot(gx, gy), 1e-9)
    return np.dstack([-gy / norm, gx / norm]).astype(np.float32), dist


def smooth_along_outline(values, mask, trusted, *, sigma, band):
    """Gaussian of σ = `sigma` px along the outline's tangent, fading to none `band` px in.

    Parameters
    ----------
    values : (H, W, C) float32
    mask : (H, W) bool
        The object; its outline sets the tangent and the band.
    trusted : (H, W) bool
        Pixels whose values may be averaged in (the taps' weights).
    sigma : float
        σ at the outline, in px; σ(δ) = sigma (1 - δ / band) at δ px inside.
    band : float

    Returns
    -------
    out : (H, W, C) float32, `values` itself outside the band.

    Examples
    --------
    Noise along the rim of a disk is averaged away, the inside is left alone:

    >>> yy, xx = np.mgrid[:64, :64]
    >>> disk = np.hypot(yy - 32, xx - 32) < 25
    >>> v = np.random.default_rng(0).normal(0, 1, (64, 64, 1)).astype(np.float32)
    >>> out = smooth_along_outline(v, disk, disk, sigma=3, band=6)
    >>> rim = disk & (np.hypot(yy - 32, xx - 32) > 22)
    >>> round(float(v[rim].std()), 2), round(float(out[rim].std()), 2)
    (0.97, 0.34)
    >>> bool((out[np.hypot(yy - 32, xx - 32) < 18] == v[np.hypot(yy - 32, xx - 32) < 18]).all())
    True
    """
    tangent, dist = outline_tangent(mask)
    local = sigma * np.clip(1 - (dist - 0.5) / band, 0, 1) * mask
    rows, cols = np.nonzero(local > 0.05)
    if rows.size == 0:
        return values
    r0, r1 = max(0, rows.min() - 1), rows.max() + 2
    c0, c1 = max(0, cols.min() - 1), cols.max() + 2
    crop = (slice(r0, r1), slice(c0, c1))
    v = values[crop]
    w = trusted[crop].astype(np.float32)
    t, s = tangent[crop], local[crop]
    hh, ww = s.shape
    jj, ii = np.meshgrid(np.arange(ww, dtype=np.float32), np.arange(hh, dtype=np.float32))
    step = s / 2  # taps at k * sigma / 2, k = -4..4, Gaussian weights of σ = 2 taps
    num = np.zeros(v.shape, np.float32)
    den = np.zeros(s.shape, np.float32)
    vw = v * w[:, :, None]
    d = np.ascontiguousarray(dist[crop])
    tx, ty = np.ascontiguousarray(t[:, :, 0]), np.ascontiguousarray(t[:, :, 1])
    for k in range(-RIM_SAMPLES, RIM_SAMPLES + 1):
        g = np.float32(np.exp(-k * k / 8.0))
        mx, my = jj + k * step * tx, ii + k * step * ty
        # Back onto the pixel's own distance from the outline (the tangent is a chord
        # of a curved outline): one step along the inward normal, (ty, -tx).
        dq = cv2.remap(d, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        qx = cv2.remap(tx, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        qy = cv2.remap(ty, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        mx, my = mx + (d - dq) * qy, my - (d - dq) * qx
        sw = cv2.remap(w, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
        sv = cv2.remap(vw, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
        num += g * sv.reshape(v.shape)
        den += g * sw
    smoothed = num / np.maximum(den, 1e-6)[:, :, None]
    out = values.copy()
    inside = (s > 0.05) & (den > 1e-3)
    out[crop][inside] = smoothed[inside]
    return out
