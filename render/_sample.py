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


def sample(image, cols, rows, *, edge="clamp"):
    """Sample `image` bilinearly at (cols, rows), pixel centres at integer coordinates.

    Parameters
    ----------
    image : (H, W, C) float32
    cols, rows : (h, w) float32
        Sample positions in pixels.
    edge : {'clamp', 'reflect', 'wrap'}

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
    if border == cv2.BORDER_WRAP:
        # remap's wrap handles any offset, but far-off coordinates lose float precision.
        h, w = image.shape[:2]
        cols = np.mod(cols + 0.5, w, dtype=np.float32) - 0.5
        rows = np.mod(rows + 0.5, h, dtype=np.float32) - 0.5
    out = cv2.remap(image, cols, rows, cv2.INTER_LINEAR, borderMode=border)
    if out.ndim == 2:
        out = out[:, :, None]
    return out
