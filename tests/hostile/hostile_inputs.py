"""Hostile inputs, made on the fly from headers (no large file is ever kept in the repository).

Each CASE is ``(name, make_input, argv)``: ``make_input(tmp_path)`` writes
the input(s) into `tmp_path` and returns a dict of names for ``argv``, a list
whose items are formatted with it (``"{bomb}"``, ``"{out}"``, ``"{shape}"``).
The first item of ``argv`` is the command (``shapecomp``, ``photo2shapemap``
...). ``{out}`` is always the output path, which must not exist afterwards.
To add a case (readers of .ora, PSD, SVG ...), append a row to CASES or
extend it from another module::

    CASES.append(("ora_huge_layer", make_my_ora, ["shapecomp", "{bomb}", "-o", "{out}"]))

test_hostile.py runs every case in a fresh process under an address-space
limit (RLIMIT_AS, 2 GB) and a time limit, and asserts exit 2, one line on
stderr, no output file and no temporary file anywhere it could be left.
"""

import struct
import zipfile
import zlib

import numpy as np


def _chunk(kind, data):
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def png_header(width, height, *, depth=8, color=2, idat=b""):
    """A PNG claiming `width` x `height`: signature, IHDR, optional IDAT bytes, IEND."""
    out = b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, depth, color, 0, 0, 0))
    return out + (_chunk(b"IDAT", idat) if idat else b"") + _chunk(b"IEND", b"")


def png_bomb(width, height):
    """A real, valid grey PNG of `width` x `height` zeros: 144 MP fit in about 150 KB."""
    comp = zlib.compressobj(9)
    row = bytes(width + 1)  # filter byte 0 + zeros
    parts = [comp.compress(row) for _ in range(height)]
    return png_header(width, height, depth=8, color=0, idat=b"".join(parts) + comp.flush())


def radiance_hdr(width, height):
    """A Radiance RGBE (.hdr) image of `width` x `height`, run-length coded: 20000² in about 25 MB."""
    runs, left = [], width
    while left:
        n = min(127, left)
        runs += [128 + n, 0]
        left -= n
    line = bytes([2, 2, width >> 8, width & 255]) + bytes(runs) * 4
    return b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n" + f"-Y {height} +X {width}\n".encode() + line * height


def npy_header(shape, dtype="<f4"):
    """The .npy header alone of an array of `shape` (the data is missing)."""
    header = repr({"descr": dtype, "fortran_order": False, "shape": tuple(shape)}).encode()
    header += b" " * (63 - (10 + len(header)) % 64) + b"\n"
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header


def npz_of(member_bytes, name="shapemap.npy", *, repeat=1):
    """A .npz (zip) holding `member_bytes` (repeated `repeat` times, deflated as it is written)."""
    import io

    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf, zf.open(name, "w", force_zip64=True) as fh:
        for _ in range(repeat):
            fh.write(member_bytes)
    return buf.getvalue()


def tiff_header(width, height, *, samples=3, bits=16):
    """A little-endian TIFF whose one IFD claims `width` x `height` (its strip is 8 bytes)."""
    entries = [(256, 4, 1, width), (257, 4, 1, height), (258, 3, 1, bits), (259, 3, 1, 1), (262, 3, 1, 2),
               (273, 4, 1, 8), (277, 3, 1, samples), (278, 4, 1, height), (279, 4, 1, 8), (284, 3, 1, 1)]
    ifd = struct.pack("<H", len(entries)) + b"".join(
        struct.pack("<HHI", tag, kind, count) + (struct.pack("<HH", value, 0) if kind == 3 else struct.pack("<I", value))
        for tag, kind, count, value in entries) + struct.pack("<I", 0)
    return b"II*\x00" + struct.pack("<I", 16) + bytes(8) + ifd


def jpeg_header(width, height):
    """SOI, a baseline SOF0 claiming `width` x `height` (3 components), EOI."""
    sof = struct.pack(">BHHB", 8, height, width, 3) + b"".join(bytes([i, 0x11, 0]) for i in (1, 2, 3))
    return b"\xff\xd8" + b"\xff\xc0" + struct.pack(">H", len(sof) + 2) + sof + b"\xff\xd9"


def exr_header(width, height):
    """A scan-line OpenEXR header (R, G, B half) whose data window is `width` x `height`; no pixels."""
    def attr(name, kind, value):
        return name.encode() + b"\0" + kind.encode() + b"\0" + struct.pack("<i", len(value)) + value
    chlist = b"".join(c.encode() + b"\0" + struct.pack("<iB3xii", 1, 0, 1, 1) for c in "BGR") + b"\0"
    box = struct.pack("<iiii", 0, 0, width - 1, height - 1)
    head = (attr("channels", "chlist", chlist) + attr("compression", "compression", b"\x03")
            + attr("dataWindow", "box2i", box) + attr("displayWindow", "box2i", box)
            + attr("lineOrder", "lineOrder", b"\0") + attr("pixelAspectRatio", "float", struct.pack("<f", 1))
            + attr("screenWindowCenter", "v2f", struct.pack("<ff", 0, 0))
            + attr("screenWindowWidth", "float", struct.pack("<f", 1)) + b"\0")
    return b"v/1\x01" + struct.pack("<I", 2) + head + bytes(64)


def gif_header(width, height):
    """GIF89a whose logical screen and one frame claim `width` x `height`."""
    frame = b"\x2c" + struct.pack("<HHHHB", 0, 0, width, height, 0) + b"\x02\x02\x44\x01\x00"
    return b"GIF89a" + struct.pack("<HHBBB", width, height, 0, 0, 0) + frame + b"\x3b"


def bmp_header(width, height):
    """A 24-bit BMP whose header claims `width` x `height` (no pixel data)."""
    info = struct.pack("<IiiHHIIiiII", 40, width, height, 1, 24, 0, 0, 2835, 2835, 0, 0)
    return b"BM" + struct.pack("<IHHI", 14 + len(info), 0, 0, 14 + len(info)) + info


def _shape(tmp_path):
    """A small, valid 16-bit shape map to pair with a hostile background."""
    import shapemaps.render as render

    n = 16
    v, u = (np.mgrid[0:n, 0:n] + 0.5) / n * 2 - 1
    inside = np.hypot(u, v) < 0.9
    path = tmp_path / "shape.png"
    render.write_shapemap(path, render.ShapeMap.from_channels(u * inside, -v * inside, 0.5 * inside, inside))
    return path


def writer(filename, make_bytes):
    """make_input for one hostile file `filename` (+ a valid shape map): {'bomb', 'shape'}."""
    def make(tmp_path):
        bomb = tmp_path / filename
        bomb.write_bytes(make_bytes())
        return {"bomb": bomb, "shape": _shape(tmp_path)}
    make.__name__ = f"make_{filename}"
    return make


SHAPECOMP_BG = ["shapecomp", "{shape}", "-b", "{bomb}", "-o", "{out}", "-q"]
SHAPECOMP_MAP = ["shapecomp", "{bomb}", "-o", "{out}", "-q"]

#: (name, make_input(tmp_path) -> dict, argv): every case must end in exit 2, one line, nothing written.
CASES = [
    ("hdr_renamed_png_20000sq", writer("plate.png", lambda: radiance_hdr(20000, 20000)), SHAPECOMP_BG),
    ("png_144mp_real_under_cap_flag", writer("plate.png", lambda: png_bomb(12000, 12000)),
     [*SHAPECOMP_BG, "--max-pixels", "100e6"]),
    ("png_144mp_real_as_shapemap_env", writer("map.png", lambda: png_bomb(12000, 12000)),
     ["env:SHAPEMAPS_MAX_PIXELS=50000000", *SHAPECOMP_MAP]),
    ("png_header_30000x20000", writer("plate.png", lambda: png_header(30000, 20000)), SHAPECOMP_BG),
    ("png_header_65535sq_16bit_map", writer("map.png", lambda: png_header(65535, 65535, depth=16, color=6)),
     SHAPECOMP_MAP),
    ("png_header_zero_width", writer("plate.png", lambda: png_header(0, 10)), SHAPECOMP_BG),
    ("npy_header_100000sq", writer("map.npy", lambda: npy_header((100000, 100000, 4))), SHAPECOMP_MAP),
    ("npy_header_channels_bomb", writer("plate.npy", lambda: npy_header((10, 10, 100_000_000))), SHAPECOMP_BG),
    ("npz_header_100000sq", writer("map.npz", lambda: npz_of(npy_header((100000, 100000, 4)))), SHAPECOMP_MAP),
    ("npz_member_inflates_256mb", writer("map.npz", lambda: npz_of(npy_header((8, 8, 4)) + bytes(1 << 20),
                                                                  repeat=256)), SHAPECOMP_MAP),
    ("tiff_header_100000sq", writer("plate.tif", lambda: tiff_header(100000, 100000)), SHAPECOMP_BG),
    ("jpeg_sof_60000sq", writer("plate.jpg", lambda: jpeg_header(60000, 60000)), SHAPECOMP_BG),
    ("exr_header_100000sq", writer("plate.exr", lambda: exr_header(100000, 100000)), SHAPECOMP_BG),
    ("gif_65535sq", writer("plate.gif", lambda: gif_header(65535, 65535)), SHAPECOMP_BG),
    ("bmp_header_50000sq", writer("plate.bmp", lambda: bmp_header(50000, 50000)), SHAPECOMP_BG),
    ("photo_png_header_bomb", writer("photo.png", lambda: png_header(40000, 40000)),
     ["photo2shapemap", "{bomb}", "-o", "{out}"]),
    ("normalmap_npy_bomb", writer("normal.png", lambda: npy_header((100000, 100000, 3))),
     ["normal2shapemap", "{bomb}", "-o", "{out}"]),
    ("svg_output_over_cap", writer("drop.svg", lambda: b'<svg xmlns="http://www.w3.org/2000/svg" width="4000" '
                                   b'height="4000"><circle cx="2000" cy="2000" r="1500" fill="black"/></svg>'),
     ["sketch2shapemap", "{bomb}", "-o", "{out}", "--max-pixels", "1e6"]),
    ("max_pixels_not_a_number", writer("plate.png", lambda: png_header(8, 8)), [*SHAPECOMP_BG, "--max-pixels", "nan"]),
]

# paint-program files (.ora, .psd: tools/paintfiles.py)
from hostile_paint import PAINT_CASES  # noqa: E402

CASES += PAINT_CASES
