"""Image files in and out: every image is sized from its header before it is decoded.

One place learns an image's width, height, channels and depth from the first
bytes of the file (:func:`probe_image`): PNG (IHDR), TIFF (its first IFD, by
tifffile), JPEG, BMP, GIF, WebP, TGA (by Pillow, which reads headers lazily),
OpenEXR (the OpenEXR library, header only) and .npy / .npz (the NumPy header,
``np.lib.format``; .npz members through ``ZipInfo``). What cannot be sized is
refused, and so is anything over the pixel cap (:func:`max_pixels`: 2^28 = 268 MP, 16384², by
default, the environment variable ``SHAPEMAPS_MAX_PIXELS``, ``--max-pixels``
on every command). Other readers (.ora members, PSD layers, an SVG's output
size) call :func:`check_size` with the size they read.

Only then is the image decoded, from the bytes already in memory (a file is
read once): PNG and TIFF by imagecodecs / tifffile, JPEG, BMP and WebP by
OpenCV (only formats whose OpenCV decoder reads from memory, so OpenCV never
spills a buffer to ``/tmp/__opencv_temp.*``; its own limit
``OPENCV_IO_MAX_IMAGE_PIXELS`` is set to the cap too), palette, grey-alpha,
GIF and TGA by Pillow, EXR by OpenEXR. Nothing else reaches a decoder.
"""

import contextlib
import io
import os
import struct
import warnings
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ._errors import ShapemapError

#: The environment variable that sets the pixel cap (``--max-pixels`` sets it for one command).
MAX_PIXELS_ENV = "SHAPEMAPS_MAX_PIXELS"
#: The default cap on the pixels of any one image read: 2^28 = 16384² (a float32 RGBA image of
#: that size is 4.3 GB). Issue 15's 20000² layer (400 MP) took 15.7 GB and two minutes: it is over.
DEFAULT_MAX_PIXELS = 1 << 28


def _parse_cap(text, what):
    try:
        value = float(str(text).replace("_", "").strip())
    except ValueError:
        value = float("nan")
    if not (value >= 1 and value < 2**62) or value != int(value):
        raise ShapemapError(f"{what} must be a whole number of pixels >= 1; got {text!r}")
    return int(value)


def max_pixels():
    """The pixel cap in force: ``SHAPEMAPS_MAX_PIXELS`` if set, else 2^28 = 268 435 456 (16384²).

    Examples
    --------
    >>> max_pixels() >= 1
    True
    """
    text = os.environ.get(MAX_PIXELS_ENV, "").strip()
    return DEFAULT_MAX_PIXELS if not text else _parse_cap(text, MAX_PIXELS_ENV)


def parse_max_pixels(text):
    """``--max-pixels`` value: a whole number >= 1 (``400e6`` and ``400_000_000`` work)."""
    return _parse_cap(text, "--max-pixels")


@contextlib.contextmanager
def pixel_limit(cap):
    """Set the pixel cap for the duration of a ``with`` block (None: leave it).

    The cap is kept in ``SHAPEMAPS_MAX_PIXELS``, so worker processes started
    inside the block inherit it.

    Examples
    --------
    >>> with pixel_limit(1000):
    ...     max_pixels()
    1000
    """
    if cap is None:
        yield
        return
    cap = _parse_cap(cap, "the pixel cap")
    old = os.environ.get(MAX_PIXELS_ENV)
    os.environ[MAX_PIXELS_ENV] = str(cap)
    try:
        yield
    finally:
        if old is None:
            os.environ.pop(MAX_PIXELS_ENV, None)
        else:
            os.environ[MAX_PIXELS_ENV] = old


_max_pixels = max_pixels

# OpenCV reads its own limit once, at its first decode: set it before that.
try:
    _START_CAP = max_pixels()
except ShapemapError:
    _START_CAP = DEFAULT_MAX_PIXELS
os.environ.setdefault("OPENCV_IO_MAX_IMAGE_PIXELS", str(_START_CAP))
import cv2  # noqa: E402  (after the environment variable above)


def check_size(width, height, *, name="image", channels=None, max_pixels=None):
    """Refuse an image size that is not positive or is over the pixel cap.

    The one size check every reader calls with the size it learnt from a
    header, before decoding anything.

    Parameters
    ----------
    width, height : int
    name : str
        Names the image in the message (a path, a layer, an upload).
    channels : int, optional
        Refused unless 1 to 4.
    max_pixels : int, optional
        The cap; default :func:`max_pixels`.

    Returns
    -------
    (width, height) : tuple of int

    Examples
    --------
    >>> check_size(640, 480)
    (640, 480)
    >>> check_size(20000, 20000, name="big.png", max_pixels=10**8)
    Traceback (most recent call last):
    ...
    shapemaps.render._errors.ShapemapError: big.png: 20000x20000 (400 MP) is more than the 100,000,000 pixels allowed (raise the cap with --max-pixels or SHAPEMAPS_MAX_PIXELS)
    """
    cap = _max_pixels() if max_pixels is None else int(max_pixels)
    try:
        w, h = int(width), int(height)
        ok = w == width and h == height and w >= 1 and h >= 1
    except (TypeError, ValueError, OverflowError):
        ok = False
    if not ok:
        raise ShapemapError(f"{name}: the header gives no usable size ({width!r} x {height!r})")
    if w * h > cap:
        mp = f" ({w * h / 1e6:,.0f} MP)" if w * h >= 10**6 else ""
        raise ShapemapError(f"{name}: {w}x{h}{mp} is more than the {cap:,} pixels allowed "
                            f"(raise the cap with --max-pixels or {MAX_PIXELS_ENV})")
    if channels is not None and not 1 <= int(channels) <= 4:
        raise ShapemapError(f"{name}: {channels} channels; images here have 1 to 4")
    return w, h


@dataclass(frozen=True)
class ImageInfo:
    """What a header says of an image, before any decoding.

    Attributes
    ----------
    format : str
        'png', 'tiff', 'jpeg', 'exr', 'npy', 'npz', or Pillow's name ('gif', 'bmp', 'webp', 'tga', ...).
    width, height, channels : int
    dtype : numpy.dtype
        Of the array as stored (uint8, uint16, float16, float32, ...).
    """

    format: str
    width: int
    height: int
    channels: int
    dtype: np.dtype

    @property
    def bits(self):
        """8 or 16: the stored depth (floats count as 16, see :func:`render.image_bits`)."""
        return 8 if self.dtype == np.uint8 else 16

    @property
    def is_array(self):
        """True for .npy / .npz (a float array, not an encoded image)."""
        return self.format in ("npy", "npz")


_PNG = b"\x89PNG\r\n\x1a\n"
_TIFF = (b"II*\x00", b"MM\x00*", b"II+\x00", b"MM\x00+")
_EXR = b"v/1\x01"
_NPY = b"\x93NUMPY"
_ZIP = (b"PK\x03\x04", b"PK\x05\x06")
_PNG_CHANNELS = {0: 1, 2: 3, 3: 4, 4: 2, 6: 4}
#: Pillow formats decoded by OpenCV from memory (their OpenCV decoders never spill to a temp file).
_OPENCV = ("jpeg", "bmp", "webp")
READABLE = "PNG, TIFF, JPEG, BMP, WebP, GIF, TGA, OpenEXR, .npy, .npz"


def probe_image(source, *, name=None, max_pixels=None):
    """Learn an image's size, channels and depth from its header, without decoding it.

    Parameters
    ----------
    source : bytes, path or binary file object
        A path is opened and only its header is read.
    name : str, optional
        Names the image in error messages (default: the path, or "image").
    max_pixels : int, optional
        The cap; default :func:`max_pixels`.

    Returns
    -------
    ImageInfo

    Raises
    ------
    ShapemapError
        Not a format this toolkit reads, a header that gives no size, or a
        size over the pixel cap (:func:`check_size`).

    Examples
    --------
    >>> import imagecodecs
    >>> probe_image(imagecodecs.png_encode(np.zeros((2, 3, 4), np.uint16)))
    ImageInfo(format='png', width=3, height=2, channels=4, dtype=dtype('uint16'))
    """
    if isinstance(source, (str, os.PathLike)):
        path = Path(source)
        name = str(path) if name is None else name
        _check_file(path)
        with open(path, "rb") as fh:
            return _probe(fh, name, max_pixels)
    name = "image" if name is None else name
    if isinstance(source, (bytes, bytearray, memoryview)):
        if not len(source):
            raise ShapemapError(f"{name}: the file is empty")
        return _probe(io.BytesIO(source), name, max_pixels)
    return _probe(source, name, max_pixels)


def _check_file(path):
    if not path.is_file():
        raise ShapemapError(f"{path}: no such file" if not path.exists() else f"{path}: not a regular file")


def _probe(fh, name, cap=None):
    cap = _max_pixels() if cap is None else int(cap)
    head = fh.read(64)
    fh.seek(0)
    if not head:
        raise ShapemapError(f"{name}: the file is empty")
    if head.startswith(_PNG):
        info = _probe_png(head, name)
    elif head.startswith(_TIFF):
        info = _probe_tiff(fh, name)
    elif head.startswith(_EXR):
        info = _probe_exr(fh, name)
    elif head.startswith(_NPY):
        info = _probe_npy(fh, name, cap)
    elif head.startswith(_ZIP):
        info = _probe_npz(fh, name, cap)
    else:
        info = _probe_pil(fh, name, cap)
    check_size(info.width, info.height, name=name, channels=info.channels, max_pixels=cap)
    return info


def _probe_png(head, name):
    if len(head) < 26 or head[12:16] != b"IHDR":
        raise ShapemapError(f"{name}: cannot read image (a PNG without its IHDR header)")
    width, height, depth, color = struct.unpack(">IIBB", head[16:26])
    if color not in _PNG_CHANNELS or depth not in (1, 2, 4, 8, 16):
        raise ShapemapError(f"{name}: cannot read image (a PNG header with colour type {color}, depth {depth})")
    return ImageInfo("png", width, height, _PNG_CHANNELS[color], np.dtype(np.uint16 if depth == 16 else np.uint8))


def _probe_tiff(fh, name):
    import tifffile

    try:
        with warnings.catch_warnings(), tifffile.TiffFile(fh) as tif:
            warnings.simplefilter("ignore")
            page = tif.pages.first
            width, height, depth = page.imagewidth, page.imagelength, page.imagedepth
            channels, dtype = page.samplesperpixel, page.dtype
    except ShapemapError:
        raise
    except Exception as exc:  # tifffile raises many kinds on a damaged header
        raise ShapemapError(f"{name}: not a readable TIFF ({exc.__class__.__name__}: {exc})".splitlines()[0]) from None
    finally:
        fh.seek(0)
    if depth != 1:
        raise ShapemapError(f"{name}: a volume TIFF (depth {depth}); images here are 2-D")
    if dtype is None or dtype.kind not in "uf":
        raise ShapemapError(f"{name}: a TIFF of {dtype} samples; images here are unsigned integers or floats")
    return ImageInfo("tiff", width, height, channels, np.dtype(dtype))


def _exr():
    try:
        import OpenEXR
    except ImportError:  # pragma: no cover - a dependency
        raise ShapemapError("OpenEXR files need the OpenEXR package: pip install OpenEXR") from None
    return OpenEXR


def _probe_exr(fh, name):
    OpenEXR = _exr()
    try:
        with OpenEXR.File(fh, header_only=True) as f:
            if len(f.parts) != 1:
                raise ShapemapError(f"{name}: a multi-part OpenEXR file; save one part")
            header = f.header()  # a view of the open file: take what is needed before closing it
            lo, hi = (int(v) for v in header["dataWindow"][0]), (int(v) for v in header["dataWindow"][1])
            (x0, y0), (x1, y1) = lo, hi
            names = [c.name for c in header["channels"]]
            subsampled = any(c.xSampling != 1 or c.ySampling != 1 for c in header["channels"])
    except ShapemapError:
        raise
    except Exception as exc:
        raise ShapemapError(f"{name}: not a readable OpenEXR file ({exc})".splitlines()[0]) from None
    finally:
        fh.seek(0)
    width, height = x1 - x0 + 1, y1 - y0 + 1
    if subsampled:
        raise ShapemapError(f"{name}: an OpenEXR file with subsampled channels")
    return ImageInfo("exr", width, height, len(_exr_layout(names, name)), np.dtype(np.float32))


def _exr_layout(names, name):
    """The channel names read, in order: R, G, B[, A], or Y[, A]."""
    for want in (("R", "G", "B", "A"), ("R", "G", "B"), ("Y", "A"), ("Y",)):
        if set(want) <= set(names):
            return want
    raise ShapemapError(f"{name}: an OpenEXR file without R, G, B or Y channels (it has {', '.join(names)})")


def _npy_header(fh, name, what=".npy"):
    fmt = np.lib.format
    try:
        version = fmt.read_magic(fh)
        if version == (1, 0):
            shape, fortran, dtype = fmt.read_array_header_1_0(fh)
        elif version == (2, 0):
            shape, fortran, dtype = fmt.read_array_header_2_0(fh)
        else:
            raise ValueError(f"unsupported .npy version {version}")
    except (ValueError, OSError, EOFError, SyntaxError) as exc:
        raise ShapemapError(f"{name}: not a valid {what} file ({exc})".splitlines()[0]) from None
    if len(shape) not in (2, 3) or dtype.kind != "f" or dtype.hasobject:
        raise ShapemapError(f"{name}: {what} arrays here must hold floats, (H, W[, C]); got {dtype} of shape {shape}")
    return shape, fh.tell(), dtype


def _probe_npy(fh, name, cap):
    size = fh.seek(0, io.SEEK_END)
    fh.seek(0)
    shape, offset, dtype = _npy_header(fh, name)
    fh.seek(0)
    channels = shape[2] if len(shape) == 3 else 1
    check_size(shape[1], shape[0], name=name, channels=channels, max_pixels=cap)
    if offset + int(np.prod(shape)) * dtype.itemsize > size:
        raise ShapemapError(f"{name}: the file is shorter than its header says (shape {shape}, {dtype})")
    return ImageInfo("npy", shape[1], shape[0], channels, dtype)


def _npz_member(zf, name):
    names = [n for n in zf.namelist() if n.endswith(".npy")]
    if not names:
        raise ShapemapError(f"{name}: the .npz file holds no array")
    return zf.getinfo("shapemap.npy" if "shapemap.npy" in names else names[0])


def _probe_npz(fh, name, cap):
    try:
        with zipfile.ZipFile(fh) as zf:
            member = _npz_member(zf, name)
            with zf.open(member) as inner:
                shape, offset, dtype = _npy_header(inner, name, ".npz member")
    except (zipfile.BadZipFile, zipfile.LargeZipFile, NotImplementedError, OSError, EOFError) as exc:
        raise ShapemapError(f"{name}: not a readable .npz file ({exc})".splitlines()[0]) from None
    finally:
        fh.seek(0)
    channels = shape[2] if len(shape) == 3 else 1
    check_size(shape[1], shape[0], name=name, channels=channels, max_pixels=cap)
    if member.file_size != offset + int(np.prod(shape)) * dtype.itemsize:
        raise ShapemapError(f"{name}: the .npz member {member.filename} is {member.file_size:,} bytes, "
                            f"not the size its header gives (shape {shape}, {dtype})")
    return ImageInfo("npz", shape[1], shape[0], channels, dtype)


_PIL_MODES = {"1": (1, np.uint8), "L": (1, np.uint8), "P": (4, np.uint8), "PA": (4, np.uint8),
              "LA": (2, np.uint8), "RGB": (3, np.uint8), "RGBA": (4, np.uint8), "CMYK": (3, np.uint8),
              "YCbCr": (3, np.uint8), "I;16": (1, np.uint16), "I;16B": (1, np.uint16),
              "I;16L": (1, np.uint16), "I": (1, np.uint16), "F": (1, np.float32)}


def _pil_open(fh, cap=None):
    """Pillow's lazy open (header only), with its own bomb guard set to the cap."""
    from PIL import Image

    Image.MAX_IMAGE_PIXELS = _max_pixels() if cap is None else cap
    return Image.open(fh)


def _probe_pil(fh, name, cap):
    from PIL import Image, UnidentifiedImageError

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            with _pil_open(fh, cap) as im:
                (width, height), mode, fmt = im.size, im.mode, (im.format or "").lower()
    except Image.DecompressionBombError as exc:  # Pillow's own guard, at twice the cap
        import re

        found = re.search(r"\((\d+) pixels\)", str(exc))
        size = f"{int(found.group(1)) / 1e6:,.0f} MP" if found else "its size"
        raise ShapemapError(f"{name}: {size} is more than the {cap:,} pixels allowed "
                            f"(raise the cap with --max-pixels or {MAX_PIXELS_ENV})") from None
    except (UnidentifiedImageError, OSError, ValueError, SyntaxError, struct.error, EOFError):
        raise ShapemapError(f"{name}: not an image this toolkit can read ({READABLE})") from None
    finally:
        fh.seek(0)
    channels, dtype = _PIL_MODES.get(mode, (4, np.uint8))
    return ImageInfo(fmt, width, height, channels, np.dtype(dtype))


# -- decoding ---------------------------------------------------------------------------------
def _decode_png(data, info, name):
    import imagecodecs

    try:  # libpng expands palette, low-depth grey and tRNS as Pillow did
        return imagecodecs.png_decode(data)
    except Exception as exc:  # imagecodecs.PngError
        raise ShapemapError(f"{name}: cannot read image ({exc})".splitlines()[0]) from None


def _decode_tiff(data, info, name):
    import tifffile

    try:
        with warnings.catch_warnings(), tifffile.TiffFile(io.BytesIO(data)) as tif:
            warnings.simplefilter("ignore")
            page = tif.pages.first
            simple = (page.photometric in (tifffile.PHOTOMETRIC.MINISBLACK, tifffile.PHOTOMETRIC.RGB)
                      and page.dtype in (np.uint8, np.uint16, np.float32, np.float16))
            if simple:
                image = page.asarray()
                if page.planarconfig == tifffile.PLANARCONFIG.SEPARATE and image.ndim == 3:
                    image = np.moveaxis(image, 0, -1)
                return np.ascontiguousarray(image)
    except Exception as exc:
        raise ShapemapError(f"{name}: cannot read TIFF ({exc.__class__.__name__}: {exc})".splitlines()[0]) from None
    return _decode_opencv(data, info, name)  # palette, CMYK, YCbCr ...: OpenCV's libtiff reads from memory


def _decode_opencv(data, info, name):
    image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    if image is None:
        return _decode_pil(data, info, name)
    if image.ndim == 3 and image.shape[2] in (3, 4):
        image = image[:, :, [2, 1, 0, 3][: image.shape[2]]]
    return np.ascontiguousarray(image)


def _decode_pil(data, info, name):
    from PIL import Image, UnidentifiedImageError

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)  # sized already
            with _pil_open(io.BytesIO(data)) as im:
                if im.mode in ("P", "PA"):
                    im = im.convert("RGBA" if ("transparency" in im.info or im.mode == "PA") else "RGB")
                elif im.mode == "1":
                    im = im.convert("L")
                elif im.mode in ("CMYK", "YCbCr"):
                    im = im.convert("RGB")
                elif im.mode in ("I;16", "I;16B", "I;16L"):
                    return np.array(im, dtype=np.uint16)
                return np.array(im)
    except UnidentifiedImageError:
        raise ShapemapError(f"{name}: not an image this toolkit can read ({READABLE})") from None
    except (OSError, ValueError, SyntaxError, struct.error, EOFError) as exc:
        raise ShapemapError(f"{name}: cannot read image ({exc})".splitlines()[0]) from None


def _decode_exr(data, info, name):
    OpenEXR = _exr()
    try:
        with OpenEXR.File(io.BytesIO(data), separate_channels=True) as f:
            channels = f.channels()
            planes = [channels[c].pixels for c in _exr_layout(list(channels), name)]
    except ShapemapError:
        raise
    except Exception as exc:
        raise ShapemapError(f"{name}: cannot read OpenEXR file ({exc})".splitlines()[0]) from None
    image = np.stack([np.asarray(p, np.float32) for p in planes], axis=-1)
    return image[:, :, 0] if image.shape[2] == 1 else image


def _decode_npy(data, info, name):
    try:
        return np.load(io.BytesIO(data), allow_pickle=False)
    except (ValueError, OSError, EOFError) as exc:
        raise ShapemapError(f"{name}: cannot read array file ({exc})".splitlines()[0]) from None


def _decode_npz(data, info, name):
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as zf, zf.open(_npz_member(zf, name)) as inner:
            return np.lib.format.read_array(inner, allow_pickle=False)
    except (zipfile.BadZipFile, ValueError, OSError, EOFError) as exc:
        raise ShapemapError(f"{name}: cannot read .npz file ({exc})".splitlines()[0]) from None


#: Decoder by format (tests replace them to count decodes).
DECODERS = {"png": _decode_png, "tiff": _decode_tiff, "exr": _decode_exr, "npy": _decode_npy,
            "npz": _decode_npz, **{fmt: _decode_opencv for fmt in _OPENCV}}


def decode(data, *, name="image", max_pixels=None):
    """Size `data` from its header, then decode it: (array as stored, :class:`ImageInfo`).

    The array is (H, W) or (H, W, C) in RGB(A) order: uint8 / uint16 codes,
    float32 for OpenEXR (linear light, as stored), the float array of a
    .npy / .npz file.
    """
    data = bytes(data) if not isinstance(data, bytes) else data
    info = probe_image(data, name=name, max_pixels=max_pixels)
    image = DECODERS.get(info.format, _decode_pil)(data, info, name)
    if image.ndim < 2 or image.shape[:2] != (info.height, info.width):
        raise ShapemapError(f"{name}: decoded to shape {image.shape}, not the {info.width}x{info.height} "
                            "its header gives")
    return image, info


# Infos of files read lately, so that image_bits after a read costs no second look at the file.
_SEEN = {}


def _key(path):
    st = os.stat(path)
    return (str(Path(path).resolve()), st.st_mtime_ns, st.st_size)


def read_file(path):
    """Read an image or array file once: (array as stored, :class:`ImageInfo`)."""
    path = Path(path)
    _check_file(path)
    data = path.read_bytes()
    image, info = decode(data, name=str(path))
    with contextlib.suppress(OSError):
        if len(_SEEN) > 256:
            _SEEN.clear()
        _SEEN[_key(path)] = info
    return image, info


def file_info(path):
    """:class:`ImageInfo` of a file: from the last read of it, else from its header alone."""
    with contextlib.suppress(OSError):
        info = _SEEN.get(_key(path))
        if info is not None:
            return info
    return probe_image(path)


# -- encoding ---------------------------------------------------------------------------------
#: zlib level of PNG and TIFF output. Level 1 with PNG's Up filter writes a 4096² 16-bit shape
#: map in ~0.3 s of CPU and smaller than OpenCV's defaults did (benchmarks/bench_io.py).
COMPRESSION_LEVEL = 1


def encode_png(codes):
    """PNG bytes of (H, W[, C]) uint8/uint16 codes in RGB(A) order (libpng through imagecodecs)."""
    import imagecodecs

    return imagecodecs.png_encode(np.ascontiguousarray(codes), level=COMPRESSION_LEVEL,
                                  filter=imagecodecs.PNG.FILTER.UP)


def encode_tiff(codes):
    """TIFF bytes (Adobe deflate with the horizontal predictor, tifffile) of (H, W[, C]) codes or floats."""
    import tifffile

    codes = np.ascontiguousarray(codes)
    c = 1 if codes.ndim == 2 else codes.shape[2]
    buf = io.BytesIO()
    tifffile.imwrite(buf, codes, photometric="rgb" if c >= 3 else "minisblack",
                     extrasamples=["unassalpha"] if c in (2, 4) else None, planarconfig="contig",
                     compression="zlib", compressionargs={"level": COMPRESSION_LEVEL},
                     predictor=codes.dtype.kind == "u" or None, rowsperstrip=64, metadata=None)
    return buf.getvalue()


def encode_exr(image, *, half=True):
    """OpenEXR bytes (ZIP compression) of a float (H, W[, C]) image: Y, YA, RGB or RGBA channels."""
    OpenEXR = _exr()
    image = np.asarray(image, np.float32)
    if image.ndim == 2:
        image = image[:, :, None]
    names = {1: "Y", 2: "YA", 3: "RGB", 4: "RGBA"}.get(image.shape[2])
    if names is None:
        raise ShapemapError(f"an OpenEXR image has 1 to 4 channels; got {image.shape[2]}")
    dtype = np.float16 if half else np.float32
    channels = {n: np.ascontiguousarray(image[:, :, i], dtype) for i, n in enumerate(names)}
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    buf = io.BytesIO()
    with OpenEXR.File(header, channels) as f:
        f.write(buf)
    return buf.getvalue()
