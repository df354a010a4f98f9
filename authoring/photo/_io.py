"""Reading images as their stored integer codes."""

from pathlib import Path

import numpy as np

from ... import render


def _png_bit_depth(path):
    """Bit depth from a PNG's IHDR chunk, or None if `path` is no PNG."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(25)
    except OSError:
        return None
    if len(head) == 25 and head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR":
        return head[24]
    return None


def read_codes(path):
    """Read an image as stored: (H, W, C) uint8 or uint16 codes (float .npy as is).

    render.read_image gives float32 code / max; this undoes the division
    exactly, so tone curves can be looked up per code and normal maps decoded
    with docs/format.md §2's zero code.
    """
    image = render.read_image(path)
    if Path(path).suffix.lower() == ".npy":
        return image
    depth = _png_bit_depth(path)  # saves decoding a PNG twice
    bits = (16 if depth == 16 else 8) if depth is not None else render.image_bits(path)
    top = 255 if bits == 8 else 65535
    return np.rint(image * np.float32(top)).astype(np.uint8 if bits == 8 else np.uint16)
