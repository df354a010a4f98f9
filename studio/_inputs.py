"""Inputs of the studio, decoded in memory from the bytes a user named or uploaded.

Every input keeps the array *as stored* (``raw``: uint8/uint16 codes, or the
float array of a .npy file) beside the float32 the renderer uses. A scene
bundle writes ``raw`` back losslessly (PNG of the same codes, or .npy), so
``shapecomp --scene`` on the bundle decodes exactly the arrays the studio
composited with.
"""

import io
from dataclasses import dataclass

import cv2
import numpy as np

from .. import render

#: Upload slots and what they hold.
SLOTS = ("shape", "background", "environment", "foreground", "gloss_map", "dark", "bright", "alpha_control",
         "back_map")
#: Optional inputs with one value per layer pixel: they must match the shape map's size.
LAYER_SLOTS = ("foreground", "gloss_map", "dark", "bright", "alpha_control", "back_map")
#: The painted shading's paintings (docs/format.md §8): they replace the foreground.
PAINTING_SLOTS = ("dark", "bright")
#: Default cap on the pixels of one input: None is the toolkit's one cap (render.max_pixels(),
#: ``--max-pixels`` / ``SHAPEMAPS_MAX_PIXELS``), checked from the header before decoding.
MAX_PIXELS = None


@dataclass
class Input:
    """One decoded input.

    Attributes
    ----------
    name : str
        The file name shown on the page (never used to open a file).
    raw : ndarray
        The image as stored: (H, W[, C]) uint8/uint16, or float from a .npy file.
    value : ndarray or render.ShapeMap
        float32 (H, W, C) image in [0, 1], or the decoded shape map.
    """

    name: str
    raw: np.ndarray
    value: object

    @property
    def size(self):
        """(width, height) in pixels."""
        return int(self.raw.shape[1]), int(self.raw.shape[0])

    @property
    def bits(self):
        """8 or 16: the depth of the stored codes (floats count as 16, as in render.image_bits)."""
        return 8 if self.raw.dtype == np.uint8 else 16

    def bundle_file(self, stem):
        """(file name, bytes) that ``render.read_image`` / ``read_shapemap`` decode to `value` exactly."""
        raw = self.raw
        if raw.dtype in (np.uint8, np.uint16) and (raw.ndim == 2 or raw.shape[2] in (1, 3, 4)):
            return f"{stem}.png", encode_png(raw)
        buf = io.BytesIO()
        np.save(buf, np.asarray(raw, np.float32) if raw.dtype.kind == "f" else render.as_float32(raw),
                allow_pickle=False)
        return f"{stem}.npy", buf.getvalue()


def encode_png(codes):
    """PNG bytes of an integer (H, W[, C]) image in RGB(A) order (8 or 16 bit), as render writes them."""
    return render.encode_image(codes, ".png")


def quantize(image, bits):
    """Float image in [0, 1] to integer codes, exactly as ``render.write_image`` rounds them."""
    dtype = np.uint8 if bits == 8 else np.uint16
    return np.rint(np.clip(image, 0, 1) * np.iinfo(dtype).max).astype(dtype)


def display_codes(image):
    """(H, W, 3) float in [0, 1] to uint8 RGB codes for the page: those of ``quantize(image, 8)``.

    OpenCV does it in ~1 ms a megapixel (NumPy's clip/rint/astype takes ~10x
    longer); it rounds half to even as ``np.rint`` does (tested).
    """
    return cv2.convertScaleAbs(cv2.max(np.ascontiguousarray(image, np.float32), 0.0), alpha=255.0)


def display_rgba(image):
    """(H, W, 3) float in [0, 1] to RGBA8 for the page: :func:`display_codes`, alpha 255."""
    return cv2.cvtColor(display_codes(image), cv2.COLOR_RGB2RGBA)


def decode_raw(data, *, name="upload", max_pixels=MAX_PIXELS, srgb=True):
    """Decode image bytes (or a .npy/.npz array) to the array as stored, in RGB(A) order.

    Parameters
    ----------
    data : bytes
    name : str
        For error messages only.
    max_pixels : int, optional
        Images over it are refused from their header, before they are decoded
        (default: the toolkit's cap, ``render.max_pixels()``).
    srgb : bool
        OpenEXR (linear light) is encoded as sRGB, as ``render.read_image`` does; False keeps its floats.

    Returns
    -------
    raw : (H, W[, C]) uint8, uint16 or float ndarray

    Examples
    --------
    >>> raw = decode_raw(encode_png(np.full((2, 3, 3), 7, np.uint8)))
    >>> raw.shape, raw.dtype.name, int(raw[0, 0, 0])
    ((2, 3, 3), 'uint8', 7)
    """
    return render.decode_image(data, name=name, max_pixels=max_pixels, srgb=srgb)


def load_input(data, slot, *, name="upload", max_pixels=MAX_PIXELS):
    """Decode the bytes of one input for `slot` ('shape', 'background', ...).

    Raises :class:`render.ShapemapError` with a message for the page when the
    file is not a usable image or shape map.
    """
    if slot not in SLOTS:
        raise render.ShapemapError(f"unknown input slot {slot!r}; expected one of {', '.join(SLOTS)}")
    raw = decode_raw(data, name=name, max_pixels=max_pixels, srgb=slot not in ("shape", "back_map"))
    try:
        if slot == "back_map":  # the Snell mode's back (docs/format.md, "The back map")
            value = render.BackMap.from_stored(raw) if raw.dtype.kind == "f" else render.decode_back_map(raw)
        elif slot == "shape":
            if raw.dtype.kind == "f":
                value = render.ShapeMap(raw)
            else:
                if raw.ndim != 3 or raw.shape[2] not in (3, 4):
                    raise render.ShapemapError("a shape map must be an RGB or RGBA image; this one has "
                                               f"{1 if raw.ndim == 2 else raw.shape[2]} channel(s)")
                value = render.ShapeMap(render.decode_shapemap(raw))
        else:
            value = render.check_image(raw, name=slot, channels=(1, 2, 3, 4))
    except render.ShapemapError as exc:
        raise render.ShapemapError(f"{name}: {exc}") from None
    return Input(name=name, raw=raw, value=value)


def input_from_array(image, slot, *, name, bits=16):
    """An :class:`Input` from a float image in [0, 1], stored as `bits`-bit codes (e.g. a baked scene)."""
    raw = quantize(render.as_float32(image), bits)
    value = render.ShapeMap(render.decode_shapemap(raw)) if slot == "shape" else render.check_image(raw)
    return Input(name=name, raw=raw, value=value)
