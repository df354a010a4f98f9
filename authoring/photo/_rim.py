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


def _sample(image, x, y, border=cv2.BORDER_REPLICATE):
    """Bilinear samples of a 2D (H, W) or (H, W, C) float32 image at points (x, y) = (col, row)."""
    n = x.size
    cols = 1024 if n > 1024 else max(n, 1)
    pad = -n % cols  # remap's maps are images under 32767 rows: points in rows of 1024
    mx = np.pad(x.astype(np.float32), (0, pad)).reshape(-1, cols)
    my = np.pad(y.astype(np.float32), (0, pad)).reshape(-1, cols)
    out = cv2.remap(image, mx, my, cv2.INTER_LINEAR, borderMode=border)
    return out.reshape((-1,) + image.shape[2:])[:n]


def _tangent_at(soft, x, y):
    """Unit tangent (tx, ty) of the level lines of `soft` at points (x, y), from central
    differences of bilinear samples (the inward normal is (ty, -tx))."""
    gx = _sample(soft, x + 1, y) - _sample(soft, x - 1, y)
    gy = _sample(soft, x, y + 1) - _sample(soft, x, y - 1)
    norm = np.maximum(np.hypot(gx, gy), 1e-9)
    return -gy / norm, gx / norm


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
    dist = cv2.distanceTransform(mask.astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    rows, cols = np.nonzero(mask & (dist < band + 0.5))
    local = (sigma * np.clip(1 - (dist[rows, cols] - 0.5) / band, 0, 1)).astype(np.float32)
    keep = local > 0.05
    rows, cols, local = rows[keep], cols[keep], local[keep]
    if rows.size == 0:
        return values
    # Only the band's pixels are computed (a few per cent of a large photo's).
    soft = cv2.GaussianBlur(dist, (0, 0), 1.5)
    x, y = cols.astype(np.float32), rows.astype(np.float32)
    tx, ty = _tangent_at(soft, x, y)
    d = dist[rows, cols]
    w = trusted.astype(np.float32)
    vw = np.ascontiguousarray(values * w[:, :, None], dtype=np.float32)
    step = local / 2  # taps at k * sigma / 2, k = -4..4, Gaussian weights of σ = 2 taps
    num = np.zeros((rows.size, values.shape[2]), np.float32)
    den = np.zeros(rows.size, np.float32)
    for k in range(-RIM_SAMPLES, RIM_SAMPLES + 1):
        g = np.float32(np.exp(-k * k / 8.0))
        qx, qy = x + k * step * tx, y + k * step * ty
        if k:
            # Back onto the pixel's own distance from the outline (the tangent is a
            # chord of a curved outline): one step along the inward normal there.
            dq = _sample(dist, qx, qy)
            nx, ny = _tangent_at(soft, qx, qy)
            qx, qy = qx + (d - dq) * ny, qy - (d - dq) * nx
        num += g * _sample(vw, qx, qy, cv2.BORDER_CONSTANT).reshape(num.shape)
        den += g * _sample(w, qx, qy, cv2.BORDER_CONSTANT)
    out = values.copy()
    ok = den > 1e-3
    out[rows[ok], cols[ok]] = num[ok] / den[ok, None]
    return out
