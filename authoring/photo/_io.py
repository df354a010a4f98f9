"""Reading images as their stored integer codes."""

import numpy as np

import render


def read_codes(path):
    """Read an image as stored: (H, W, C) uint8 or uint16 codes (float .npy as is).

    render.read_image gives float32 code / max; this undoes the division
    exactly, so tone curves can be looked up per code and normal maps decoded
    with SPEC §2's zero code.
    """
    image = render.read_image(path)
    if str(path).lower().endswith(".npy"):
        return image
    bits = render.image_bits(path)
    top = 255 if bits == 8 else 65535
    return np.rint(image * np.float32(top)).astype(np.uint8 if bits == 8 else np.uint16)
