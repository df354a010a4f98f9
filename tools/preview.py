"""A quick look at a shape map: composited over the shipped photographs."""

import cv2
import numpy as np

from ..render._composite import composite
from ..render._data import default_background, default_environment
from ..render._format import as_shapemap


def cover(image, size):
    """Resize and centre-crop `image` to fill `size` = (H, W) without distortion.

    Examples
    --------
    >>> cover(np.zeros((10, 20, 3), np.float32), (8, 8)).shape
    (8, 8, 3)
    """
    H, W = size
    h, w = image.shape[:2]
    k = max(W / w, H / h)
    bw, bh = max(W, round(w * k)), max(H, round(h * k))
    out = cv2.resize(image, (bw, bh), interpolation=cv2.INTER_AREA if k < 1 else cv2.INTER_LINEAR)
    out = out.reshape(bh, bw, -1)
    y0, x0 = (bh - H) // 2, (bw - W) // 2
    return np.ascontiguousarray(out[y0 : y0 + H, x0 : x0 + W])


def preview(shape, **params):
    """Composite `shape` over the shipped background (resized to cover it) and environment.

    Parameters
    ----------
    shape : ShapeMap, (H, W, 4) array or path
    **params
        Any :func:`render.composite` parameter.

    Returns
    -------
    image : (H, W, 3) float32 in [0, 1]
        The shape map's size; what the authoring tools' ``--preview`` writes.

    Examples
    --------
    >>> preview(np.zeros((6, 9, 4), np.float32)).shape
    (6, 9, 3)
    """
    sm = as_shapemap(shape)
    return composite(sm, cover(default_background(), sm.shape), default_environment(), **params)
