"""One sampler: bilinear lookups through OpenCV's remap, with the edge modes."""

import cv2
import numpy as np

from ._errors import ShapemapError

#: Edge modes for samples outside the image, translated in this one place.
EDGE_MODES = {
    "clamp": cv2.BORDER_REPLICATE,
    "reflect": cv2.BORDER_REFLECT,  # half-sample symmetric: ...c b a | a b c...
    "wrap": cv2.BORDER_WRAP,
}


def edge_mode(edge):
    """Return the OpenCV border code of an edge mode name."""
    try:
        return EDGE_MODES[edge]
    except (KeyError, TypeError):
        raise ShapemapError(f"`edge` must be one of {', '.join(EDGE_MODES)}; got {edge!r}") from None


def sample(image, cols, rows, *, edge="clamp", exact=False):
    """Sample `image` bilinearly at (cols, rows), pixel centres at integer coordinates.

    Parameters
    ----------
    image : (H, W, C) float32
    cols, rows : (h, w) float32
        Sample positions in pixels.
    edge : {'clamp', 'reflect', 'wrap'}
    exact : bool
        Weigh the four neighbours by the exact fractions (numpy, slower)
        instead of OpenCV's 1/32-pixel steps; positions may then be float64.

    Returns
    -------
    out : (h, w, C) float32

    Notes
    -----
    OpenCV places bilinear samples in 1/32-pixel steps, so a lookup may sit up
    to 1/64 pixel from the exact position.

    Examples
    --------
    >>> img = np.arange(4, dtype=np.float32).reshape(1, 4, 1)
    >>> sample(img, np.array([[0.5, 3.5]], np.float32), np.zeros((1, 2), np.float32))[..., 0]
    array([[0.5, 3. ]], dtype=float32)
    """
    border = edge_mode(edge)
    if exact:
        return _sample_exact(image, cols, rows, border)
    if border == cv2.BORDER_WRAP:
        # remap's wrap handles any offset within its 16-bit integer coordinates, but
        # far-off ones lose float precision: fold those (np.mod is slow; most lookups,
        # a sphere reflection's, lie within the image already)
        h, w = image.shape[:2]
        if not _within(cols, _WRAP_SAFE):
            cols = np.mod(cols + 0.5, w, dtype=np.float32) - 0.5
        if not _within(rows, _WRAP_SAFE):
            rows = np.mod(rows + 0.5, h, dtype=np.float32) - 0.5
    out = cv2.remap(image, cols, rows, cv2.INTER_LINEAR, borderMode=border)
    if out.ndim == 2:
        out = out[:, :, None]
    return out


#: Positions remap's wrap takes as they are: float32 steps stay ≤ 1/1024 pixel, far
#: below its 1/32-pixel grid, and the integer part inside its 16-bit coordinates.
_WRAP_SAFE = 1 << 13


def _within(values, limit):
    """All of the float32 (h, w) array `values` in (−limit, limit) (NaN, refused upstream, is not looked at)."""
    if values.size == 0:
        return True
    lo, hi = cv2.minMaxLoc(values if values.ndim == 2 else values.reshape(1, -1))[:2]
    return -limit < lo and hi < limit


def _edge_index(index, n, border):
    """Integer indices mapped into [0, n) by an OpenCV border code."""
    if border == cv2.BORDER_REPLICATE:
        return np.clip(index, 0, n - 1)
    if border == cv2.BORDER_WRAP:
        return np.mod(index, n)
    k = np.mod(index, 2 * n)  # BORDER_REFLECT: ...c b a | a b c...
    return np.where(k < n, k, 2 * n - 1 - k)


def _sample_exact(image, cols, rows, border):
    """Bilinear lookup with exact weights, the GPU's texture filter without its sub-texel rounding."""
    image = np.asarray(image)
    if image.ndim == 2:
        image = image[:, :, None]
    h, w = image.shape[:2]
    cols = np.asarray(cols, np.float64)
    rows = np.asarray(rows, np.float64)
    c0, r0 = np.floor(cols), np.floor(rows)
    fc = (cols - c0).astype(np.float32)[..., None]
    fr = (rows - r0).astype(np.float32)[..., None]
    c0, r0 = c0.astype(np.intp), r0.astype(np.intp)
    ca, cb = _edge_index(c0, w, border), _edge_index(c0 + 1, w, border)
    ra, rb = _edge_index(r0, h, border), _edge_index(r0 + 1, h, border)
    top = image[ra, ca] * (1 - fc) + image[ra, cb] * fc
    bottom = image[rb, ca] * (1 - fc) + image[rb, cb] * fc
    return (top * (1 - fr) + bottom * fr).astype(np.float32)
