"""sRGB transfer functions (IEC 61966-2-1), for compositing in linear light."""

import numpy as np


def srgb_to_linear(image):
    """Decode sRGB-encoded values in [0, 1] to linear light (float32).

    Examples
    --------
    >>> srgb_to_linear(np.array([0.0, 0.5, 1.0], np.float32)).round(4)
    array([0.   , 0.214, 1.   ], dtype=float32)
    """
    c = np.asarray(image, np.float32)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4).astype(np.float32)


def linear_to_srgb(image):
    """Encode linear light in [0, 1] as sRGB (float32); inverse of :func:`srgb_to_linear`.

    Examples
    --------
    >>> linear_to_srgb(srgb_to_linear(np.array([0.25, 0.75], np.float32))).round(6)
    array([0.25, 0.75], dtype=float32)
    """
    c = np.clip(np.asarray(image, np.float32), 0, None)
    return np.where(c <= 0.0031308, c * 12.92, 1.055 * c ** (1 / 2.4) - 0.055).astype(np.float32)
