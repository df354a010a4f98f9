"""The rim: a first-order fit of the values in a band inside the outline.

Near an occluding contour the 3D normal's angle is most sensitive to noise:
z = sqrt(1 - x² - y²) magnifies an error in x, y by about 1/z. But x and y
themselves are smooth there (on a sphere they are linear in image position,
x = (u - u0) / R), and so are the photo's linear red and green, which are
affine in x and y. So each pixel of the band takes the value at the pixel of
the least-squares plane a + b di + c dj through the trusted pixels around it,
Gaussian-weighted (first-order normalised convolution): radial and tangential
noise are both averaged away, while a linear field, and with it the sphere's
true x and y, is left exactly as it is. The plane is fitted to one part's
trusted pixels only, so the backdrop and a neighbouring object never come in,
and the fit reaches the edge pixels the trusted area leaves out.
"""

import cv2
import numpy as np

MIN_WEIGHT = 1.0  # at least one pixel's worth of trusted weight under the window
RCOND = 1e-4  # directions of the moment matrix weaker than this are not fitted
TILE = 128  # the band is fitted in tiles of TILE x TILE px


def _kernels(sigma):
    """Gaussian g(t), s g(t) and s² g(t), s = t / sigma, t = -r..r with r = ceil(3 sigma)
    (float32; offsets in units of sigma keep the moments of one scale)."""
    r = int(np.ceil(3 * sigma))
    t = np.arange(-r, r + 1, dtype=np.float32)
    g = np.exp(-t * t / np.float32(2 * sigma * sigma)).astype(np.float32)
    s = t / np.float32(sigma)
    return r, g, s * g, s * s * g


def _correlate(image, kx, ky):
    """Separable correlation (kx along columns, ky along rows), zero outside the image."""
    return cv2.sepFilter2D(image, cv2.CV_32F, kx, ky, borderType=cv2.BORDER_CONSTANT)


def _plane_values(values, weight, points, sigma):
    """The weighted plane fit's value at `points` (rows, cols): (N, C) float32, and
    whether the window held enough weight there (N,) bool."""
    _, k0, k1, k2 = _kernels(sigma)
    w = weight.astype(np.float32)
    c = values.shape[2]
    stack = np.empty(w.shape + (c + 1,), np.float32)
    stack[:, :, 0] = w
    np.multiply(values, w[:, :, None], out=stack[:, :, 1:])
    rows, cols = points
    # Moments about each pixel: t is (q - p) along the kernel's axis.
    zeroth = _correlate(stack, k0, k0).reshape(w.shape + (c + 1,))[rows, cols]
    along_i = _correlate(stack, k0, k1).reshape(w.shape + (c + 1,))[rows, cols]
    along_j = _correlate(stack, k1, k0).reshape(w.shape + (c + 1,))[rows, cols]
    mii = _correlate(w, k0, k2)[rows, cols]
    mjj = _correlate(w, k2, k0)[rows, cols]
    mij = _correlate(w, k1, k1)[rows, cols]
    s0, mi, mj = zeroth[:, 0], along_i[:, 0], along_j[:, 0]
    m = np.empty((rows.size, 3, 3), np.float64)
    m[:, 0] = np.stack([s0, mi, mj], -1)
    m[:, 1] = np.stack([mi, mii, mij], -1)
    m[:, 2] = np.stack([mj, mij, mjj], -1)
    ok = s0 >= MIN_WEIGHT
    m[~ok] = np.eye(3)
    rhs = np.stack([zeroth[:, 1:], along_i[:, 1:], along_j[:, 1:]], axis=1).astype(np.float64)
    # The pseudo-inverse: on a part one or two pixels wide the slope across it is not
    # fitted (a line along the part instead of a plane), elsewhere it is the solution.
    inverse = np.linalg.pinv(m, rcond=RCOND, hermitian=True)
    return np.einsum("nk,nkc->nc", inverse[:, 0], rhs).astype(np.float32), ok


def smooth_rim(values, mask, trusted, *, sigma, band, fade=3.0, parts=None):
    """First-order (local plane) smoothing of `values` within `band` px of the outline.

    Parameters
    ----------
    values : (H, W, C) float32
    mask : (H, W) bool
        The object; its outline sets the band (distance to the nearest
        background pixel).
    trusted : (H, W) bool
        Pixels whose values the plane is fitted to.
    sigma : float
        σ in px of the Gaussian window of the fit.
    band : float
        Pixels up to `band` px inside the outline take the fit; from there the
        fit fades out linearly over `fade` px, deeper pixels are left alone.
    fade : float
    parts : (H, W) int array, optional
        Each pixel's part (as :func:`cv2.connectedComponents` numbers them,
        0 for none): a pixel's plane is fitted to its own part's trusted pixels
        only. Default: one part.

    Returns
    -------
    out : (H, W, C) float32, `values` outside the band and its fade (and where
        fewer than one trusted pixel's weight is within the window).

    Notes
    -----
    Per pixel p, the plane a + b (i - p_i) + c (j - p_j) minimises
    Σ_q w_q G_σ(q - p) (v_q - a - b (q_i - p_i) - c (q_j - p_j))² over the trusted
    pixels q of p's part, and a is the result; its nine moments are Gaussian
    correlations of w, w v with g, t g, t² g (``cv2.sepFilter2D``), so a linear
    field comes back exactly, the outline's one-sided window included. The 3×3
    systems are solved by pseudo-inverse (relative cut RCOND), so on a part one or
    two pixels wide, where the slope across it is undetermined, the fit is a line.

    Examples
    --------
    A linear ramp comes back as it was, noise on it is averaged away:

    >>> yy, xx = np.mgrid[:64, :64]
    >>> disk = np.hypot(yy - 32, xx - 32) < 25
    >>> ramp = (0.01 * xx - 0.02 * yy)[..., None].astype(np.float32)
    >>> out = smooth_rim(ramp, disk, disk, sigma=2.5, band=6)
    >>> float(np.abs(out - ramp)[disk].max()) < 1e-5
    True
    >>> noise = np.random.default_rng(0).normal(0, 1, (64, 64, 1)).astype(np.float32)
    >>> out = smooth_rim(noise, disk, disk, sigma=2.5, band=6)
    >>> rim = disk & (np.hypot(yy - 32, xx - 32) > 22)
    >>> round(float(noise[rim].std()), 2), round(float(out[rim].std()), 2)
    (0.97, 0.19)
    >>> bool((out[np.hypot(yy - 32, xx - 32) < 15] == noise[np.hypot(yy - 32, xx - 32) < 15]).all())
    True
    """
    dist = cv2.distanceTransform(mask.astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    out = np.array(values, np.float32, copy=True)
    if parts is None:
        parts = mask.astype(np.int32)
    rows, cols = np.nonzero(mask & (dist < band + fade))
    blend = np.clip((band + fade - dist[rows, cols]) / max(fade, 1e-6), 0, 1)
    keep = (blend > 0) & (parts[rows, cols] > 0)
    rows, cols, blend = rows[keep], cols[keep], blend[keep]
    # The band's points in tiles of TILE² px per part: only each tile's box (the window's
    # reach around its points) is filtered, a few per cent of a large photo.
    across, down = -(-values.shape[1] // TILE), -(-values.shape[0] // TILE)
    key = (parts[rows, cols].astype(np.int64) * down + rows // TILE) * across + cols // TILE
    order = np.argsort(key, kind="stable")
    rows, cols, blend, key = rows[order], cols[order], blend[order], key[order]
    reach = _kernels(sigma)[0] + 1
    _, starts = np.unique(key, return_index=True)
    for a, b in zip(starts, np.append(starts[1:], key.size)):
        r, c = rows[a:b], cols[a:b]
        r0, c0 = max(r.min() - reach, 0), max(c.min() - reach, 0)
        box = (slice(r0, r.max() + reach + 1), slice(c0, c.max() + reach + 1))
        weight = trusted[box] & (parts[box] == parts[r[0], c[0]])
        fit, ok = _plane_values(values[box], weight, (r - r0, c - c0), sigma)
        r, c, fit = r[ok], c[ok], fit[ok]
        v = values[r, c]
        out[r, c] = v + blend[a:b][ok][:, None] * (fit - v)
    return out
