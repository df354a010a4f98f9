"""How a rendered picture travels to the page: exact RGBA8 or a JPEG preview.

Measured on 1224x817 (1.0 MP) on the shared 2-core machine (see
``benchmarks/bench_studio.py`` and docs/shapestudio.md): a raw RGBA body is
4 MB, which Chromium takes ~20 ms to receive; libjpeg-turbo through OpenCV
encodes the same picture at quality 95 with full-resolution colour (4:4:4) in
~5 ms to ~300 kB, which ``createImageBitmap`` decodes off the page's main
thread. WebP (~90 ms) and PNG (~70 ms at the fastest level) encode too slowly
for a drag. So a drag is sent as JPEG and the release as the exact codes.
"""

import cv2
import numpy as np

from ._inputs import display_codes

#: Encodings the page may ask for.
FORMATS = ("raw", "jpeg")
#: JPEG quality of a preview (OpenCV's 0-100 scale).
JPEG_QUALITY = 95
#: The preview codec's stated error, in 8-bit codes against the exact picture, on photographic content:
#: mean absolute error at most JPEG_MEAN_ERROR, and PSNR at least JPEG_MIN_PSNR dB (measured: the 1 MP
#: bottle 0.73 codes and 45.6 dB, the 300x200 test preview 1.41 codes and 40.7 dB; single pixels at sharp
#: edges may differ by 20-25 codes, as with any JPEG).
JPEG_MEAN_ERROR = 2.0
JPEG_MIN_PSNR = 38.0
_JPEG_PARAMS = [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY,
                cv2.IMWRITE_JPEG_SAMPLING_FACTOR, cv2.IMWRITE_JPEG_SAMPLING_FACTOR_444]


def encode_picture(image, fmt):
    """(body bytes, content type) of a rendered (H, W, 3) float picture in encoding `fmt`.

    'raw' is RGBA8, row by row, alpha 255: exactly the 8-bit export's codes.
    'jpeg' is a JPEG of those codes at :data:`JPEG_QUALITY`, 4:4:4.

    Examples
    --------
    >>> body, ctype = encode_picture(np.full((2, 3, 3), 0.5, np.float32), "raw")
    >>> len(body), ctype, body[:4]
    (24, 'application/octet-stream', b'\\x80\\x80\\x80\\xff')
    >>> encode_picture(np.zeros((8, 8, 3), np.float32), "jpeg")[1]
    'image/jpeg'
    """
    return encode_codes(display_codes(image), fmt)


def encode_codes(codes, fmt):
    """(body bytes, content type) of (H, W, 3) uint8 RGB codes in encoding `fmt` (see :func:`encode_picture`).

    An empty picture (a part of nothing, see studio/_delta.py) is an empty body.
    """
    ctype = "image/jpeg" if fmt == "jpeg" else "application/octet-stream"
    if codes.size == 0:
        return b"", ctype
    if fmt == "jpeg":
        ok, buf = cv2.imencode(".jpg", cv2.cvtColor(codes, cv2.COLOR_RGB2BGR), _JPEG_PARAMS)
        return buf.tobytes(), ctype
    return cv2.cvtColor(codes, cv2.COLOR_RGB2RGBA).tobytes(), ctype
