"""One value policy: images are float32 in [0, 1]; shape maps float32 (H, W, 4)."""

import math

import cv2
import numpy as np

from . import _workers
from ._errors import ShapemapError

_CODES = {8: (np.uint8, cv2.CV_8U), 16: (np.uint16, cv2.CV_16U)}


def as_float32(image):
    """Return `image` as float32, scaling unsigned integers to [0, 1].

    Parameters
    ----------
    image : ndarray
        uint8, uint16, bool or floating-point array of any shape.

    Returns
    -------
    out : ndarray of float32
        Integers are divided by their dtype's maximum; floats are cast, never
        rescaled; float32 input is returned as it is (no copy).

    Examples
    --------
    >>> as_float32(np.array([0, 128, 255], dtype=np.uint8))
    array([0.       , 0.5019608, 1.       ], dtype=float32)
    """
    image = np.asarray(image)
    if image.dtype == np.float32:
        return image
    if image.dtype == np.bool_:
        return image.astype(np.float32)
    if image.dtype.kind == "u":
        return image.astype(np.float32) / np.float32(np.iinfo(image.dtype).max)
    if image.dtype.kind == "f":
        return image.astype(np.float32)
    raise ShapemapError(f"unsupported image dtype {image.dtype}; use uint8, uint16 or float")


def to_codes(values, bits=8):
    """Integer codes rint(clip(values, 0, 1)·(2^bits − 1)) of a float image, in one pass.

    Parameters
    ----------
    values : (H, W[, C]) float array
    bits : {8, 16}

    Returns
    -------
    codes : (H, W[, C]) uint8 or uint16
        Rounded half to even, as ``np.rint`` does: OpenCV multiplies in float32,
        then saturates and rounds (NumPy's clip, multiply, rint and cast take
        four passes and three temporaries).

    Examples
    --------
    >>> to_codes(np.array([[-0.1, 0.5, 1 / 510, 3 / 510, 1.5]], np.float32))
    array([[  0, 128,   0,   2, 255]], dtype=uint8)
    """
    dtype, depth = _CODES[bits]
    values = np.asarray(values, np.float32)
    top = np.iinfo(dtype).max
    if values.ndim not in (2, 3) or values.size <= 4:  # OpenCV takes a Mat of ≤ 4 values for a scalar
        return np.rint(np.clip(values, 0, 1) * top).astype(dtype)
    flat = values.reshape(values.shape[0], -1)
    return cv2.multiply(flat, float(top), dtype=depth).reshape(values.shape)


def check_image(image, *, name="image", channels=(1, 3, 4)):
    """Validate an image array and return it as float32 (H, W, C).

    A 2-D array gains a channel axis. NaN or infinite values, or a channel
    count outside `channels`, raise :class:`ShapemapError` naming `name`.
    """
    image = as_float32(image)
    if image.ndim == 2:
        image = image[:, :, None]
    if image.ndim != 3 or image.shape[2] not in channels:
        raise ShapemapError(
            f"`{name}` must be (H, W) or (H, W, C) with C in {channels}; got shape {image.shape}"
        )
    if image.shape[0] == 0 or image.shape[1] == 0:
        raise ShapemapError(f"`{name}` is empty (shape {image.shape})")
    if not all_finite(image):
        raise ShapemapError(f"`{name}` contains NaN or infinite values")
    return image


#: Arrays of at least this many values take the fast paths of :func:`all_finite` and
#: :func:`in_bounds` (below it the exact tests are as quick, and OpenCV would take an
#: array of at most four values for a scalar).
_FAST = 1 << 16


def all_finite(values):
    """Whether every value of a float32 array is finite (no NaN, no ±inf), like
    ``np.isfinite(values).all()`` but in about a third of its time at a frame's size.

    OpenCV sums each channel of an (H, W, C ≤ 4) array whose rows are contiguous (a
    crop of a frame, say) in float64 on its threads, in one pass, with no temporary.
    A NaN or infinite value makes its channel's sum NaN or infinite (IEEE addition),
    and finite float32 values, at most 3.4e38 each, cannot overflow a float64 sum of
    fewer than 2^40 of them; so a finite sum means finite values. Where a sum is not
    finite, or the array is small or not such an image, the answer is numpy's exact test.

    Examples
    --------
    >>> all_finite(np.zeros((2, 2, 3), np.float32)), all_finite(np.array([0, np.nan], np.float32))
    (True, False)
    """
    if (values.dtype == np.float32 and values.ndim == 3 and 1 <= values.shape[2] <= 4 and values.size >= _FAST
            and values.strides[1:] == (4 * values.shape[2], 4) and values.strides[0] >= values.strides[1] * values.shape[1]
            and values.flags.aligned and max(values.shape[:2]) < 2**31):  # rows OpenCV takes as they are
        if all(math.isfinite(s) for s in cv2.sumElems(values)):
            return True
    return bool(np.isfinite(values).all())


def in_bounds(values, lo, hi):
    """Whether lo[k] ≤ values[..., k] ≤ hi[k] for every value (so none is NaN), like
    ``cv2.inRange`` over the whole array, but in a third of its time at a frame's size.

    Parameters
    ----------
    values : (..., C) float array (C-contiguous, or it is copied)
    lo, hi : sequences of C numbers

    Notes
    -----
    The smallest and largest value of each channel, by ``np.minimum.reduce`` and
    ``np.maximum.reduce`` over rows of whole pixels, in bands of rows on the worker
    threads for a large array; both propagate NaN, which then fails the comparisons.

    Examples
    --------
    >>> in_bounds(np.array([[0.5, -1]], np.float32), (0, -1), (1, 1))
    True
    >>> in_bounds(np.array([[0.5, np.nan]], np.float32), (0, -1), (1, 1))
    False
    """
    c = values.shape[-1]
    flat = values.reshape(-1)
    row = c * 1024  # whole pixels a row
    n = flat.size - flat.size % row
    parts = [flat[n:].reshape(-1, c)]
    if n:
        rows = flat[:n].reshape(-1, row)
        cuts = _workers.bands(len(rows), _workers.threads() if flat.size >= _FAST else 1)
        parts += [rows[r0:r1] for r0, r1 in cuts]

    def extremes(part):
        if not len(part):
            return None
        return (np.minimum.reduce(part, axis=0).reshape(-1, c).min(axis=0),
                np.maximum.reduce(part, axis=0).reshape(-1, c).max(axis=0))

    found = [e for e in (_workers.pool().map(extremes, parts) if len(parts) > 2 else map(extremes, parts))
             if e is not None]
    if not found:  # no values
        return True
    low = np.minimum.reduce([e[0] for e in found])
    high = np.maximum.reduce([e[1] for e in found])
    return bool((low >= np.asarray(lo, np.float64)).all() and (high <= np.asarray(hi, np.float64)).all())


def split_alpha(image):
    """Split a float32 (H, W, C) image into RGB (H, W, 3) and alpha (H, W) or None.

    Grey is repeated to three channels.
    """
    c = image.shape[2]
    if c == 1:
        return np.repeat(image, 3, axis=2), None
    if c == 2:
        return np.repeat(image[:, :, :1], 3, axis=2), image[:, :, 1]
    if c == 3:
        return image, None
    return image[:, :, :3], image[:, :, 3]


def as_plane(image, shape, *, name="image", of="the shape map"):
    """One float32 (H, W) plane of `image`: its alpha if it has one, else its first channel.

    Parameters
    ----------
    image : (H, W) or (H, W, C) array
    shape : (int, int)
        The (H, W) the plane must have.
    name, of : str
        Name the parameter and what it must match, in the error message.

    Examples
    --------
    >>> as_plane(np.full((2, 3, 4), 255, np.uint8), (2, 3)).shape
    (2, 3)
    """
    values = as_float32(image)
    if values.ndim == 3:
        values = values[:, :, -1] if values.shape[2] in (2, 4) else values[:, :, 0]
    if values.shape != tuple(shape):
        raise ShapemapError(f"`{name}` is {values.shape[1]}x{values.shape[0]} but {of} is "
                            f"{shape[1]}x{shape[0]}; they must be the same size")
    return values


def as_level(value, shape, *, name="thickness", of="the shape map"):
    """A (H, W) float32 plane in [0, 1] from a constant in [0, 1] or an image (see :func:`as_plane`).

    Examples
    --------
    >>> as_level(0.25, (1, 2))
    array([[0.25, 0.25]], dtype=float32)
    """
    if np.ndim(value) == 0:
        t = float(value)
        if not 0 <= t <= 1:
            raise ShapemapError(f"a constant {name} must be in [0, 1]; got {t}")
        return np.full(shape, t, np.float32)
    return np.clip(as_plane(value, shape, name=name, of=of), 0, 1)
