"""The shape-map format (docs/format.md §2) and ordinary image I/O.

In memory a shape map is float32 (H, W, 4) holding (x, y, d, c): x, y in
[-1, 1], thickness d and coverage c in [0, 1]. As an image it is
r = x, g = y with the middle code exactly zero (8-bit x = (r - 128) / 127,
16-bit x = (r - 32768) / 32767), b = d, alpha = c.
"""

from pathlib import Path

import cv2
import numpy as np

from ._color import linear_to_srgb, srgb_to_linear
from ._dtype import all_finite, as_float32, check_image, in_bounds, to_codes
from ._errors import ShapemapError
from ._imageio import decode, encode_exr, encode_png, encode_tiff, file_info, read_file
from ._io import atomic_path, atomic_write_bytes

# The code of x = 0 and the codes per unit of x, per integer depth.
_ZERO = {np.dtype(np.uint8): (128, 127), np.dtype(np.uint16): (32768, 32767)}
_BITS = {8: np.uint8, 16: np.uint16}
IMAGE_SUFFIXES = (".png", ".tif", ".tiff", ".jpg", ".jpeg", ".tga", ".bmp", ".webp", ".gif", ".exr")
ARRAY_SUFFIXES = (".npy", ".npz")


class ShapeMap:
    """A shape map: float32 (H, W, 4) array of (x, y, d, c), see docs/format.md §2.

    Parameters
    ----------
    data : (H, W, 4) or (H, W, 3) array_like
        x, y in [-1, 1] (values outside are clipped), d in [0, 1], c in [0, 1].
        With three channels the coverage is 1 where d > 0, else 0.

    Notes
    -----
    A C-contiguous float32 array already in range is kept as a read-only view,
    not copied (a 4K map is 133 MB); change the source array afterwards and the
    shape map changes with it. Anything else is copied and clipped.

    Examples
    --------
    >>> sm = ShapeMap(np.zeros((2, 3, 4), np.float32))
    >>> sm.shape, sm.x.dtype
    ((2, 3), dtype('float32'))
    """

    def __init__(self, data):
        data = np.asarray(data)
        if isinstance(data, np.ndarray) and data.dtype.kind == "u":
            self._set(decode_shapemap(data))
            return
        data = np.asarray(data, dtype=np.float32)
        if data.ndim != 3 or data.shape[2] not in (3, 4) or 0 in data.shape[:2]:
            raise ShapemapError(f"a shape map must be (H, W, 4) (x, y, d, c); got shape {data.shape}")
        if data.shape[2] == 3:
            if not all_finite(data):
                raise ShapemapError("the shape map contains NaN or infinite values")
            data = np.dstack([data, (data[:, :, 2] > 0).astype(np.float32)])
        if data.flags.c_contiguous and _in_range(data):
            out = data.view()  # in range already (so finite): a read-only view, no copy of a large map
        else:
            if not all_finite(data):
                raise ShapemapError("the shape map contains NaN or infinite values")
            out = np.empty(data.shape, np.float32)
            np.clip(data[:, :, :2], -1, 1, out=out[:, :, :2])
            np.clip(data[:, :, 2:], 0, 1, out=out[:, :, 2:])
        self._set(out)

    def _set(self, data):
        """Keep float32 (H, W, 4) `data` known to be in range (decode_shapemap's, say), read-only."""
        data.flags.writeable = False
        self.data = data

    @classmethod
    def _decoded(cls, image, convention="opengl"):
        """The shape map of encoded codes or floats: decode_shapemap clips, so nothing is checked twice."""
        sm = cls.__new__(cls)
        sm._set(decode_shapemap(image, convention=convention))
        return sm

    @classmethod
    def from_channels(cls, x, y, d, c=None):
        """Build a shape map from (H, W) channels; `c` defaults to d > 0."""
        d = np.asarray(d, np.float32)
        if c is None:
            c = (d > 0).astype(np.float32)
        return cls(np.stack([x, y, d, c], axis=-1).astype(np.float32))

    x = property(lambda self: self.data[:, :, 0], doc="x component, (H, W) float32 in [-1, 1].")
    y = property(lambda self: self.data[:, :, 1], doc="y component (up), (H, W) float32 in [-1, 1].")
    d = property(lambda self: self.data[:, :, 2], doc="thickness, (H, W) float32 in [0, 1].")
    c = property(lambda self: self.data[:, :, 3], doc="coverage, (H, W) float32 in [0, 1].")
    shape = property(lambda self: self.data.shape[:2], doc="(H, W).")

    def __array__(self, dtype=None, copy=None):
        return self.data if dtype is None else self.data.astype(dtype)

    def __repr__(self):
        h, w = self.shape
        return f"ShapeMap({w}x{h}, coverage {float(self.c.mean()):.3f})"


def as_shapemap(shape):
    """Return `shape` (ShapeMap, array or path) as a :class:`ShapeMap`."""
    if isinstance(shape, ShapeMap):
        return shape
    if isinstance(shape, (str, Path)):
        return read_shapemap(shape)
    return ShapeMap(shape)


def _in_range(data):
    """x, y in [-1, 1] and d, c in [0, 1] everywhere (NaN is not): each channel's extremes, in bands."""
    return in_bounds(data, (-1, -1, 0, 0), (1, 1, 1, 1))


def decode_shapemap(image, *, convention="opengl"):
    """Decode an encoded shape-map image to float32 (H, W, 4) (x, y, d, c).

    Parameters
    ----------
    image : (H, W, 3) or (H, W, 4) uint8, uint16 or float array
        r, g, b[, alpha]. Floats are taken as r in [0, 1] with x = 2r - 1.
    convention : {'opengl', 'directx'}
        'directx' maps have green growing downwards; y is negated on reading.

    Returns
    -------
    data : (H, W, 4) float32
        Without alpha, c = 1 where d > 0, else 0.

    Examples
    --------
    >>> px = np.array([[[128, 255, 255, 255], [1, 128, 0, 0]]], np.uint8)
    >>> decode_shapemap(px)[0]
    array([[ 0.,  1.,  1.,  1.],
           [-1.,  0.,  0.,  0.]], dtype=float32)
    """
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] not in (3, 4):
        raise ShapemapError(f"a shape-map image must be RGB or RGBA; got shape {image.shape}")
    if image.dtype in _ZERO and image.shape[2] == 4:
        return _decode_codes(np.ascontiguousarray(image), _check_convention(convention) == "directx")
    if image.dtype in _ZERO:
        zero, unit = _ZERO[image.dtype]
        xy = (image[:, :, :2].astype(np.float32) - zero) / np.float32(unit)
        rest = as_float32(image[:, :, 2:])
    elif image.dtype.kind == "f":
        xy = image[:, :, :2].astype(np.float32) * 2 - 1
        rest = image[:, :, 2:].astype(np.float32)
    else:
        raise ShapemapError(f"unsupported shape-map dtype {image.dtype}")
    if not (np.isfinite(xy).all() and np.isfinite(rest).all()):
        raise ShapemapError("the shape map contains NaN or infinite values")
    out = np.empty(image.shape[:2] + (4,), np.float32)
    np.clip(xy, -1, 1, out=out[:, :, :2])
    np.clip(rest[:, :, 0], 0, 1, out=out[:, :, 2])
    if image.shape[2] == 4:
        np.clip(rest[:, :, 1], 0, 1, out=out[:, :, 3])
    else:
        out[:, :, 3] = out[:, :, 2] > 0
    if _check_convention(convention) == "directx":
        out[:, :, 1] *= -1
    return out


def encode_shapemap(shape, *, bits=16, convention="opengl"):
    """Encode a shape map as an RGBA integer image (inverse of :func:`decode_shapemap`).

    Parameters
    ----------
    shape : ShapeMap or (H, W, 4) float array
    bits : {8, 16}
    convention : {'opengl', 'directx'}

    Returns
    -------
    image : (H, W, 4) uint8 or uint16
        Codes are rounded, so decoding is exact to half a code.

    Examples
    --------
    >>> sm = np.array([[[0.0, 1.0, 0.5, 1.0]]], np.float32)
    >>> encode_shapemap(sm, bits=8)
    array([[[128, 255, 128, 255]]], dtype=uint8)
    """
    data = as_shapemap(shape).data
    if bits not in _BITS:
        raise ShapemapError(f"`bits` must be 8 or 16; got {bits!r}")
    dtype = np.dtype(_BITS[bits])
    zero, unit = _ZERO[dtype]
    top = np.iinfo(dtype).max
    sign = -1 if _check_convention(convention) == "directx" else 1
    # round(zero + unit * x) in float32, rounding half to even as np.rint, in two OpenCV passes
    scaled = cv2.multiply(np.ascontiguousarray(data), (unit, sign * unit, top, top))
    return cv2.add(scaled, (zero, zero, 0, 0), dtype=cv2.CV_16U if bits == 16 else cv2.CV_8U)


#: Rows per band of the decoding passes: a band's float32 values (4096 wide: 4 MB) stay in the
#: cache from one pass to the next.
_DECODE_ROWS = 64


def _decode_codes(image, directx):
    """(r − zero)/unit for x and y, r/top for d and c, as float32 (H, W, 4): the same float32
    arithmetic as decode_shapemap's NumPy formula, in three OpenCV passes over bands of
    rows written in place (a 4096² map: 0.09 s of CPU where separate whole-image passes
    took 0.33 s, mostly in mapping fresh pages for their temporaries)."""
    zero, unit = _ZERO[image.dtype]
    top = np.iinfo(image.dtype).max
    out = np.empty(image.shape, np.float32)
    for r0 in range(0, image.shape[0], _DECODE_ROWS):
        band = out[r0 : r0 + _DECODE_ROWS]
        cv2.subtract(image[r0 : r0 + _DECODE_ROWS], (zero, zero, 0, 0), dst=band, dtype=cv2.CV_32F)  # exact
        cv2.divide(band, (unit, -unit if directx else unit, top, top), dst=band)
        # the code 0 of x and y gives −zero/unit < −1; the top code gives exactly 1
        cv2.max(band, (-1.0, -1.0, 0.0, 0.0), dst=band)
        if directx:  # and y's code 0 +zero/unit > 1
            cv2.min(band, (1.0, 1.0, 1.0, 1.0), dst=band)
    return out


def _check_convention(convention):
    if convention not in ("opengl", "directx"):
        raise ShapemapError(f"`convention` must be 'opengl' or 'directx'; got {convention!r}")
    return convention


def read_shapemap(path, *, convention="opengl"):
    """Read a shape map from PNG (8/16-bit), TIFF, OpenEXR, .npy or .npz.

    .npy / .npz and OpenEXR files hold the float (x, y, d[, c]) values
    themselves (.npz: the first array, or the one named ``shapemap``; EXR: R,
    G, B[, A] = x, y, d[, c], no colour conversion); other images hold the
    encoding of docs/format.md §2. The file is read once and sized from its header
    before it is decoded (see :func:`render.check_size`).

    Returns
    -------
    ShapeMap
    """
    path = Path(path)
    image, info = read_file(path)
    if info.is_array or info.format == "exr":
        if image.ndim != 3 or image.shape[2] not in (3, 4):
            raise ShapemapError(f"{path}: a float shape map must be (H, W, 3 or 4) (x, y, d[, c]); "
                                f"got shape {image.shape}")
        if _check_convention(convention) == "directx":
            image = image.astype(np.float32, copy=True)
            image[:, :, 1] *= -1
        return ShapeMap(image)
    if image.ndim == 2 or image.shape[2] not in (3, 4):
        raise ShapemapError(f"{path}: a shape map must be an RGB or RGBA image; this one has "
                            f"{1 if image.ndim == 2 else image.shape[2]} channel(s)")
    return ShapeMap._decoded(image, convention=convention)


def write_shapemap(path, shape, *, bits=16, convention="opengl"):
    """Write a shape map: 16-bit RGBA PNG/TIFF by default, OpenEXR, or .npy/.npz floats.

    Parameters
    ----------
    path : str or Path
        The suffix chooses the format: .png, .tif/.tiff (the encoding of
        docs/format.md §2), .exr (the float x, y, d, c as R, G, B, A), .npy/.npz.
    bits : {8, 16, 32}
        PNG/TIFF: 8 or 16 bits per channel. OpenEXR: 32 writes float, else half.

    The file is written to a temporary name and renamed, so an interrupted
    write never leaves a half-written map.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    sm = as_shapemap(shape)
    if suffix in ARRAY_SUFFIXES:
        with atomic_path(path) as tmp:
            if suffix == ".npy":
                np.save(tmp, sm.data)
            else:
                np.savez_compressed(tmp, shapemap=sm.data)
        return
    if suffix == ".exr":
        data = sm.data
        if _check_convention(convention) == "directx":
            data = data * np.array([1, -1, 1, 1], np.float32)
        atomic_write_bytes(path, encode_exr(data, half=_exr_half(bits)))
        return
    if suffix not in (".png", ".tif", ".tiff"):
        raise ShapemapError(f"{path}: shape maps are written as .png, .tif, .tiff, .exr, .npy or .npz")
    _write_raw(path, encode_shapemap(sm, bits=bits, convention=convention))


def _exr_half(bits):
    if bits not in (8, 16, 32):
        raise ShapemapError(f"`bits` must be 8, 16 or 32; got {bits!r}")
    return bits != 32


def _read_raw(path):
    """Read an image file as stored: (H, W) or (H, W, C) uint8/uint16/float, RGB order."""
    return read_file(path)[0]


def _display(image, info):
    """OpenEXR holds linear light: encode its colour channels as sRGB in [0, 1] (alpha kept)."""
    if info.format != "exr":
        return image
    image = np.array(image, np.float32)
    colour = image if image.ndim == 2 else image[:, :, : 3 if image.shape[2] >= 3 else 1]
    colour[...] = np.clip(linear_to_srgb(colour), 0, 1)
    return np.clip(image, 0, 1, out=image) if image.ndim == 3 else image


def decode_image(data, *, name="image", max_pixels=None, srgb=True):
    """Decode image file bytes to the array as stored, in RGB(A) order.

    The image is sized from its header first and refused, before anything
    is decoded, if it cannot be sized or is over the pixel cap.

    Parameters
    ----------
    data : bytes
        PNG, TIFF, JPEG, TGA, BMP, WebP, GIF, OpenEXR, .npy or .npz file contents.
    name : str
        Names the image in error messages.
    max_pixels : int, optional
        The pixel cap (default :func:`render.max_pixels`: ``SHAPEMAPS_MAX_PIXELS``
        or 2^28 = 268 435 456).
    srgb : bool
        OpenEXR holds linear light; with True (the default) its colour
        channels are encoded as sRGB in [0, 1] like every other image (alpha
        is kept). False returns the EXR's floats as stored.

    Returns
    -------
    raw : (H, W) or (H, W, C) uint8, uint16 or float ndarray
        Palette images are expanded (RGBA where they have transparency).

    Examples
    --------
    >>> raw = decode_image(encode_image(np.full((2, 3, 3), 7, np.uint8)))
    >>> raw.shape, raw.dtype.name, int(raw[0, 0, 0])
    ((2, 3, 3), 'uint8', 7)
    """
    image, info = decode(data, name=name, max_pixels=max_pixels)
    return _display(image, info) if srgb else image


def encode_image(codes, suffix=".png", *, name="image"):
    """Encode an integer RGB(A) or grey image as file bytes (inverse of :func:`decode_image`).

    Parameters
    ----------
    codes : (H, W[, C]) uint8 or uint16, RGB(A) order
    suffix : str
        ``.png``, ``.tif``/``.tiff`` (8 or 16 bit), ``.jpg``, ``.webp``, ``.bmp`` (8 bit).

    Returns
    -------
    data : bytes
        PNG: libpng (imagecodecs) at zlib level 1 with the Up filter; TIFF:
        tifffile, Adobe deflate level 1 with the horizontal predictor
        (see benchmarks/bench_io.py for why).
    """
    image = np.asarray(codes)
    if image.ndim == 3 and image.shape[2] == 1:
        image = image[:, :, 0]
    if image.dtype not in (np.uint8, np.uint16) or image.ndim not in (2, 3) or 0 in image.shape:
        raise ShapemapError(f"{name}: images are written from (H, W[, C]) uint8/uint16 codes; "
                            f"got {image.dtype} of shape {image.shape}")
    ext = ".tif" if suffix.lower() == ".tiff" else suffix.lower()
    if ext == ".png":
        return encode_png(image)
    if ext == ".tif":
        return encode_tiff(image)
    if ext in (".jpg", ".jpeg", ".webp", ".bmp") and image.dtype != np.uint8:
        raise ShapemapError(f"{name}: {ext} holds 8 bits only; use --bits 8 or a .png/.tif output")
    if image.ndim == 3 and image.shape[2] in (3, 4):
        image = image[:, :, [2, 1, 0, 3][: image.shape[2]]]
    try:
        ok, data = cv2.imencode(ext, np.ascontiguousarray(image))
    except cv2.error as exc:
        raise ShapemapError(f"{name}: cannot encode {ext} ({exc})".splitlines()[0]) from None
    if not ok:
        raise ShapemapError(f"{name}: cannot encode {ext}")
    return data.tobytes()


def _write_raw(path, image):
    """Encode an RGB(A)/grey integer image by suffix and write it atomically."""
    path = Path(path)
    atomic_write_bytes(path, encode_image(image, path.suffix, name=str(path)))


def read_image(path):
    """Read an ordinary image (background, environment, foreground).

    Parameters
    ----------
    path : str or Path
        PNG (8/16-bit, grey, RGB, RGBA, palette), TIFF, JPEG, TGA, BMP, WebP,
        GIF, OpenEXR (linear light: encoded as sRGB on reading, values above
        1 clipped), or .npy/.npz float (H, W[, C]) in [0, 1]. The file is read
        once and sized from its header before it is decoded.

    Returns
    -------
    image : (H, W, C) float32 in [0, 1]
        C is 1 (grey), 2 (grey, alpha), 3 (RGB) or 4 (RGBA); alpha is kept.
        The source depth is returned by :func:`image_bits` (from this read,
        without looking at the file again).
    """
    path = Path(path)
    raw, info = read_file(path)
    return check_image(_display(raw, info), name=str(path), channels=(1, 2, 3, 4))


def image_bits(path):
    """Bit depth of an image file as stored: 8 or 16 (floats count as 16).

    Learnt from the file's header (or from the read that decoded it last),
    never by decoding the image.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "deep.png"
    >>> write_image(p, np.zeros((2, 2, 3), np.float32), bits=16)
    >>> image_bits(p)
    16
    """
    return file_info(path).bits


def write_image(path, image, *, bits=8):
    """Write a float image in [0, 1] (H, W[, C]) as 8- or 16-bit, or as OpenEXR, atomically.

    Values are clipped to [0, 1] and rounded. JPEG, WebP and BMP take 8 bits
    only; PNG and TIFF take both. An ``.exr`` path writes linear light (the
    colour channels decoded from sRGB, alpha as it is), half floats, or
    floats with ``bits=32``; :func:`read_image` gives the image back.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "grey.png"
    >>> write_image(p, np.full((2, 2), 0.5, np.float32))
    >>> read_image(p)[0, 0]
    array([0.5019608], dtype=float32)
    """
    path = Path(path)
    image = as_float32(image)
    if image.ndim == 3 and image.shape[2] == 1:
        image = image[:, :, 0]
    if path.suffix.lower() == ".exr":
        half = _exr_half(bits)
        image = np.array(image, np.float32)
        colour = image if image.ndim == 2 else image[:, :, : 3 if image.shape[2] >= 3 else 1]
        colour[...] = srgb_to_linear(np.clip(colour, 0, 1))
        atomic_write_bytes(path, encode_exr(image, half=half))
        return
    if bits not in _BITS:
        raise ShapemapError(f"`bits` must be 8 or 16 (32: .exr only); got {bits!r}")
    _write_raw(path, to_codes(image, bits))

