"""Paint-program files: OpenRaster (.ora) read and write, Photoshop (.psd) read.

A painting whose layers are named by role is composited directly::

    shape         the shape map (its alpha is the coverage c)
    background    BI, placed on the canvas (its alpha is ignored)
    environment   EI (optional: the background)
    foreground    FI over the layer (optional); its opacity is α_G, and a
                  hidden foreground is left out

Every role layer is read as the canvas shows it: placed on the canvas,
transparent where it holds nothing. So the shape map is canvas-sized, ``at``
is (0, 0), and nothing depends on how tightly a program cropped a layer when
it saved it (Krita crops every layer to its painted pixels). A file that
shapecomp wrote itself records that its layers are whole and keeps each
layer's own rectangle instead.

Names are matched without case (``Background`` is Photoshop's own name;
Krita's PSD names end in a NUL, which is dropped); if the painting has a
group named ``inputs``, the roles are read from it (shapecomp's own
``result.ora`` keeps its inputs there, under the passes). Other layers
(sketches, notes) are ignored, and so is the visibility of all but the
foreground. Parameters can sit in a TOML sidecar of the same name
(``painting.toml`` beside ``painting.ora``) with :func:`render.composite`'s
keywords, e.g. ``a = 0.6`` and ``gloss = 2``, plus ``bits = 16``; a flag given
on the command line wins over the sidecar, which wins over the layers.

Writing: :func:`write_ora` and :func:`write_psd` write layers top first (an
.ora with ``mergedimage.png`` and a thumbnail, as OpenRaster 0.0.5 asks, and
an sRGB ICC profile in its 16-bit PNGs, without which Krita stops on a
profile dialog); :func:`result_layers` turns render passes and the inputs
into such layers.

Blend modes (docs/blend.md): the shape layer's blend mode (OpenRaster's
``composite-op``, Photoshop's blend key), else the foreground's, is the
layer's ``blend``; a mode with no equivalent draws a :class:`BlendModeWarning`
naming it and is taken as normal. The shape layer of a result file's inputs
carries it back.

Reading guards (hostile files): the canvas and every layer are sized from
stack.xml and the PNG headers before anything is decoded and held to the
pixel cap; a zip member may not be longer than its PNG header allows;
stack.xml is parsed without DTDs or entities, its numbers must be finite and
its groups at most 32 deep. Each refusal is one ShapemapError line.
"""

import math
import os
import re
import struct
import sys
import warnings
import xml.etree.ElementTree as ET
import zipfile
import zlib
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import cv2
import numpy as np

from ..render._blend import BLEND_MODES
from ..render._composite import DEFAULTS, Compositor, resolve_params
from ..render._dtype import as_float32
from ..render._errors import ShapemapError
from ..render._format import ShapeMap, decode_shapemap, encode_shapemap, image_bits, read_image, write_image
from ..render._io import atomic_path, check_output_path
from .clitools import require

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROLES = ("shape", "background", "environment", "foreground")
_ALIASES = {"shape map": "shape", "shapemap": "shape", "bg": "background", "env": "environment",
            "fg": "foreground"}
#: Pass names in the order they are written (an .ora stack lists them top first).
PASS_ORDER = ("composite", "foreground", "reflection", "refraction", "background", "fresnel",
              "coverage", "alpha")
#: The group of shapecomp's own result files that holds the inputs (the roles).
INPUTS_GROUP = "inputs"
#: stack.xml attribute by which shapecomp marks a file whose layers are whole (never cropped).
_WHOLE = "{https://github.com/shapemaps/shapemaps}whole-layers"
#: The painted-shading passes (docs/format.md §8), written after those when the render has them.
SHADING_PASSES = ("diffuse", "bright_weight", "specular", "shadow", "ao")  # shadow, ao: issue 13
#: OpenRaster composite-op -> blend mode (docs/blend.md); written back by the inverse.
ORA_BLEND = {"svg:src-over": "normal", "svg:multiply": "multiply", "svg:screen": "screen", "svg:plus": "add",
             "svg:overlay": "overlay", "svg:soft-light": "soft-light", "svg:darken": "darken",
             "svg:lighten": "lighten", "svg:difference": "difference"}
#: psd-tools BlendMode name -> blend mode.
PSD_BLEND = {"NORMAL": "normal", "MULTIPLY": "multiply", "SCREEN": "screen", "LINEAR_DODGE": "add",
             "OVERLAY": "overlay", "SOFT_LIGHT": "soft-light", "DARKEN": "darken", "LIGHTEN": "lighten",
             "DIFFERENCE": "difference"}
_THUMBNAIL = 256
_MAX_DEPTH = 32           # nested groups in stack.xml
_MAX_NODES = 10_000       # elements in stack.xml
_MAX_XML = 4 << 20        # bytes of stack.xml


@dataclass
class Layer:
    """One raster layer of a paint-program file.

    Attributes
    ----------
    name : str
    image : (h, w, C) ndarray
        As stored (uint8 or uint16 codes) when read; float in [0, 1] or
        integers when written. C is 1 (grey), 3 or 4 (RGBA, straight alpha).
    x, y : int
        Canvas position of the layer's top-left pixel (rows grow downwards).
    opacity : float in [0, 1]
    visible : bool
        The layer's own visibility.
    groups : tuple of str
        Names of the groups it sits in, outermost first.
    shown : bool, optional
        Visible together with its groups (default: `visible`).
    blend : str
        Its blend mode (render.BLEND_MODES); when read, a mode with no
        equivalent keeps the file's own name (``svg:color-dodge``, ``HARD_MIX``).
    """

    name: str
    image: np.ndarray
    x: int = 0
    y: int = 0
    opacity: float = 1.0
    visible: bool = True
    groups: tuple = ()
    shown: bool = None
    blend: str = "normal"

    def __post_init__(self):
        if self.shown is None:
            self.shown = self.visible


@dataclass
class Painting:
    """A layered file: canvas size (width, height), layers top first, bit depth.

    `whole` is True for files whose layers were written uncropped (shapecomp's
    own): their rectangles are then kept as they are.
    """

    size: tuple
    layers: list
    bits: int = 8
    whole: bool = False

    def role(self, name):
        """The layer named `name` (a role, case-insensitive), or None; two of them is an error.

        With a group named ``inputs``, only its layers count.
        """
        pool = [layer for layer in self.layers if INPUTS_GROUP in map(_role, layer.groups)] or self.layers
        found = [layer for layer in pool if _role(layer.name) == name]
        if len(found) > 1:
            raise ShapemapError(f"the painting has {len(found)} layers named {name!r}; keep one")
        return found[0] if found else None

    def on_canvas(self, layer):
        """A layer's codes (H, W, 4) as the canvas shows it: placed, transparent where it holds nothing."""
        return _place(layer, self.size)

    def names(self):
        """The layer names, quoted, for messages."""
        return ", ".join(repr(layer.name) for layer in self.layers) or "none"


def _role(name):
    key = " ".join(name.replace("\x00", "").strip().lower().split())
    return _ALIASES.get(key, key)


def _rgba(codes):
    """(h, w[, C]) integer codes (or floats) as (h, w, 4), opaque where there was no alpha."""
    codes = np.asarray(codes)
    if codes.ndim == 2:
        codes = codes[:, :, None]
    top = np.iinfo(codes.dtype).max if codes.dtype.kind == "u" else 1
    if codes.shape[2] in (1, 2):
        codes = np.concatenate([np.repeat(codes[:, :, :1], 3, axis=2), codes[:, :, 1:]], axis=2)
    if codes.shape[2] == 3:
        codes = np.concatenate([codes, np.full(codes.shape[:2] + (1,), top, codes.dtype)], axis=2)
    return np.ascontiguousarray(codes)


# -- guards -------------------------------------------------------------------
def max_pixels():
    """The pixel cap: render.max_pixels() (--max-pixels, $SHAPEMAPS_MAX_PIXELS, else 2^28 = 16384²)."""
    from ..render._imageio import max_pixels as cap

    return cap()


def _check_pixels(w, h, name):
    from ..render._imageio import check_size

    check_size(w, h, name=name)


_PNG_CHANNELS = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}


def png_header(head, name):
    """(width, height, bit depth, channels) from a PNG's first 33 bytes, checked against the cap.

    Examples
    --------
    >>> png_header(_encode_png(np.zeros((2, 3, 4), np.uint16), 16)[:33], "x")
    (3, 2, 16, 4)
    """
    if len(head) < 33 or head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        raise ShapemapError(f"{name}: not a PNG image")
    w, h, depth, color = struct.unpack(">IIBB", head[16:26])
    if w < 1 or h < 1 or color not in _PNG_CHANNELS or depth not in (1, 2, 4, 8, 16):
        raise ShapemapError(f"{name}: a PNG header with impossible values ({w}x{h}, depth {depth}, colour {color})")
    _check_pixels(w, h, name)
    return w, h, depth, _PNG_CHANNELS[color]


def _read_png_member(zf, src, name):
    """A PNG member's bytes, sized from its header before the rest is inflated."""
    try:
        info = zf.getinfo(src)
    except KeyError:
        raise ShapemapError(f"{name}: the file has no member {src!r}") from None
    with zf.open(info) as fh:
        head = fh.read(33)
        w, h, depth, channels = png_header(head, name)
        # deflate never grows data by more than 5 bytes per 16 KB block (stored blocks)
        raw = h * (1 + (w * channels * depth + 7) // 8)
        bound = raw + raw // 1000 + (1 << 20)
        if info.file_size > bound:
            raise ShapemapError(f"{name}: its zip member inflates to {info.file_size:,} bytes, more than "
                                f"a {w}x{h} PNG can hold")
        return head + fh.read(info.file_size - len(head))


def _number(node, key, default, path, *, positive=False):
    text = node.get(key)
    if text is None:
        return default
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or abs(value) > 2**31 or (positive and value < 1):
        raise ShapemapError(f"{path}: stack.xml has {key}={text!r} on <{node.tag}>"
                            + ("; it must be a whole number >= 1" if positive else "; it must be a finite number"))
    return value


_DTD = re.compile(rb"<!\s*(DOCTYPE|ENTITY)", re.IGNORECASE)


def _parse_stack(zf, path):
    try:
        info = zf.getinfo("stack.xml")
    except KeyError:
        raise ShapemapError(f"{path}: not a readable OpenRaster file (no stack.xml)") from None
    if info.file_size > _MAX_XML:
        raise ShapemapError(f"{path}: stack.xml is {info.file_size:,} bytes; at most {_MAX_XML:,} are read")
    data = zf.read(info)
    if _DTD.search(data):
        raise ShapemapError(f"{path}: stack.xml declares a DTD or entities; OpenRaster files have none")
    root = ET.fromstring(data)
    if sum(1 for _ in root.iter()) > _MAX_NODES:
        raise ShapemapError(f"{path}: stack.xml has more than {_MAX_NODES:,} elements")
    return root


# -- OpenRaster ---------------------------------------------------------------
def _decode_png(data, name):
    image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise ShapemapError(f"layer {name!r}: cannot decode its image")
    if image.ndim == 3:
        image = image[:, :, [2, 1, 0, 3][: image.shape[2]]] if image.shape[2] in (3, 4) else image
    return np.ascontiguousarray(image)


@lru_cache(maxsize=1)
def srgb_icc():
    """An sRGB ICC profile (LittleCMS's built-in sRGB, through Pillow's ImageCms) as bytes."""
    from PIL import ImageCms

    return ImageCms.ImageCmsProfile(ImageCms.createProfile("sRGB")).tobytes()


def _chunk(kind, data):
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def _encode_png(image, bits, *, icc=None):
    """Float [0, 1] or integer (h, w[, C]) -> PNG bytes at `bits` (integers keep their depth).

    `icc` (profile bytes) is embedded as an iCCP chunk right after IHDR.
    """
    image = np.asarray(image)
    if image.dtype.kind == "f" or image.dtype == np.bool_:
        dtype = np.uint16 if bits == 16 else np.uint8
        image = np.rint(np.clip(as_float32(image), 0, 1) * np.iinfo(dtype).max).astype(dtype)
    if image.ndim == 3 and image.shape[2] == 1:
        image = image[:, :, 0]
    if image.ndim == 3 and image.shape[2] in (3, 4):
        image = image[:, :, [2, 1, 0, 3][: image.shape[2]]]
    ok, data = cv2.imencode(".png", np.ascontiguousarray(image))
    if not ok:  # pragma: no cover
        raise ShapemapError("cannot encode a layer as PNG")
    data = data.tobytes()
    if icc is not None:
        data = data[:33] + _chunk(b"iCCP", b"sRGB\x00\x00" + zlib.compress(icc)) + data[33:]
    return data


def read_ora(path):
    """Read an OpenRaster file: its canvas, its raster layers (top first), its depth.

    Nested stacks (groups) are flattened into the list, their offsets added
    and their names kept in :attr:`Layer.groups`.

    Returns
    -------
    Painting
    """
    path = Path(path)
    try:
        with zipfile.ZipFile(path) as zf:
            root = _parse_stack(zf, path)
            if root.tag != "image":
                raise ShapemapError(f"{path}: stack.xml has no <image> root")
            w = int(_number(root, "w", None, path, positive=True) or 0)
            h = int(_number(root, "h", None, path, positive=True) or 0)
            if not (w and h):
                raise ShapemapError(f"{path}: stack.xml gives no canvas size (w, h)")
            _check_pixels(w, h, f"{path}: the canvas")
            layers = []

            def walk(stack, dx, dy, groups, shown):
                if len(groups) > _MAX_DEPTH:
                    raise ShapemapError(f"{path}: stack.xml nests groups more than {_MAX_DEPTH} deep")
                for node in stack:
                    x = dx + int(_number(node, "x", 0, path))
                    y = dy + int(_number(node, "y", 0, path))
                    visible = node.get("visibility", "visible") != "hidden"
                    if node.tag == "stack":
                        walk(node, x, y, groups + (node.get("name", ""),), shown and visible)
                    elif node.tag == "layer" and node.get("src"):
                        name = node.get("name", "")
                        image = _decode_png(_read_png_member(zf, node.get("src"), f"{path}: layer {name!r}"), name)
                        opacity = min(1.0, max(0.0, _number(node, "opacity", 1.0, path)))
                        op = node.get("composite-op", "svg:src-over")
                        layers.append(Layer(name, image, x, y, opacity, visible, groups, shown and visible,
                                            ORA_BLEND.get(op, op)))

            top = root.find("stack")
            walk(top if top is not None else [], 0, 0, (), True)
            whole = root.get(_WHOLE) == "true"
    except ShapemapError:
        raise
    except FileNotFoundError:
        raise ShapemapError(f"{path}: no such file") from None
    except RecursionError:
        raise ShapemapError(f"{path}: stack.xml nests too deep") from None
    except (zipfile.BadZipFile, zipfile.LargeZipFile, KeyError, ET.ParseError, TypeError, ValueError,
            NotImplementedError, EOFError, zlib.error) as exc:
        raise ShapemapError(f"{path}: not a readable OpenRaster file ({exc})") from None
    bits = max((16 if layer.image.dtype == np.uint16 else 8 for layer in layers), default=8)
    return Painting((w, h), layers, bits, whole)


def merged_ora(path):
    """The merged image an .ora file stores (``mergedimage.png``, as its program saw it), as codes."""
    path = Path(path)
    try:
        with zipfile.ZipFile(path) as zf:
            if "mergedimage.png" not in zf.namelist():
                return None
            return _decode_png(_read_png_member(zf, "mergedimage.png", f"{path}: mergedimage.png"), "mergedimage")
    except ShapemapError:
        raise
    except (zipfile.BadZipFile, zipfile.LargeZipFile, NotImplementedError, EOFError, zlib.error) as exc:
        raise ShapemapError(f"{path}: not a readable OpenRaster file ({exc})") from None


def flatten(layers, size):
    """Composite shown layers (top first) source-over onto a transparent canvas.

    Returns
    -------
    (H, W, 4) float32 RGBA, straight alpha.

    Examples
    --------
    >>> red = Layer("r", np.array([[[1.0, 0, 0, 0.5]]], np.float32))
    >>> flatten([red], (2, 1))[0]
    array([[1. , 0. , 0. , 0.5],
           [0. , 0. , 0. , 0. ]], dtype=float32)
    """
    w, h = size
    premul = np.zeros((h, w, 3), np.float32)
    alpha = np.zeros((h, w), np.float32)
    for layer in reversed(layers):
        if not layer.shown:
            continue
        img = as_float32(_rgba(layer.image))
        src, dst = _overlap(img.shape, layer.x, layer.y, (h, w))
        if src is None:
            continue
        a = img[src][:, :, 3] * np.float32(layer.opacity)
        premul[dst] = img[src][:, :, :3] * a[:, :, None] + premul[dst] * (1 - a[:, :, None])
        alpha[dst] = a + alpha[dst] * (1 - a)
    rgb = np.divide(premul, alpha[:, :, None], out=np.zeros_like(premul), where=alpha[:, :, None] > 0)
    return np.dstack([rgb, alpha])


def _overlap(shape, x, y, canvas):
    """Slices (source, destination) of an image placed at (x, y) on a canvas (h, w)."""
    h, w = shape[:2]
    r0, c0 = max(0, y), max(0, x)
    r1, c1 = min(canvas[0], y + h), min(canvas[1], x + w)
    if r0 >= r1 or c0 >= c1:
        return None, None
    return (slice(r0 - y, r1 - y), slice(c0 - x, c1 - x)), (slice(r0, r1), slice(c0, c1))


def _canvas_size(layers, size):
    if not layers:
        raise ShapemapError("a layered file needs at least one layer")
    if size is None:
        size = (max(layer.x + layer.image.shape[1] for layer in layers),
                max(layer.y + layer.image.shape[0] for layer in layers))
    return int(size[0]), int(size[1])


def _stacks(root_stack, layers):
    """One <stack> per group (one level, consecutive layers), in order; yields (parent, layer)."""
    current, name = root_stack, None
    for layer in layers:
        group = layer.groups[0] if layer.groups else None
        if group != name:
            name = group
            current = root_stack if group is None else ET.SubElement(root_stack, "stack", {
                "name": group, "x": "0", "y": "0", "opacity": "1.0000", "composite-op": "svg:src-over",
                "visibility": "visible" if any(lay.shown for lay in layers if lay.groups[:1] == (group,))
                else "hidden"})
        yield current, layer


def write_ora(path, layers, *, size=None, bits=8, whole=False):
    """Write layers (top first) as an OpenRaster file, atomically.

    Parameters
    ----------
    path : str or Path
    layers : list of Layer
        Float images are written at `bits`; integer ones keep their depth.
        Layers whose :attr:`Layer.groups` name a group go into one <stack>
        of that name (one level), hidden if none of them is shown.
    size : (width, height), optional
        The canvas; default: the bounding box of the layers from (0, 0).
    bits : {8, 16}
    whole : bool
        Mark the layers as whole (uncropped): reading the file back keeps
        their rectangles (see :func:`painting_inputs`).

    Notes
    -----
    The zip holds ``mimetype`` first and uncompressed, ``stack.xml``, one
    PNG per layer in ``data/``, ``mergedimage.png`` (the shown layers
    flattened) and ``Thumbnails/thumbnail.png`` (at most 256 px, 8-bit), as
    OpenRaster 0.0.5 requires. 16-bit PNGs carry an sRGB ICC profile (grey
    16-bit layers are written as RGB, where that profile belongs). Krita,
    GIMP and MyPaint read it.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "two.ora"
    >>> write_ora(p, [Layer("top", np.ones((2, 2, 3), np.float32), x=1),
    ...               Layer("bottom", np.zeros((2, 3, 3), np.float32))])
    >>> [(layer.name, layer.x, layer.image.shape) for layer in read_ora(p).layers]
    [('top', 1, (2, 2, 3)), ('bottom', 0, (2, 3, 3))]
    """
    if bits not in (8, 16):
        raise ShapemapError(f"`bits` must be 8 or 16; got {bits!r}")
    w, h = _canvas_size(layers, size)
    attrs = {"version": "0.0.5", "w": str(w), "h": str(h), "xres": "72", "yres": "72"}
    if whole:
        attrs[_WHOLE] = "true"
    root = ET.Element("image", attrs)
    stack = ET.SubElement(root, "stack")
    entries = []

    def png(image):
        image = np.asarray(image)
        deep = bits == 16 if image.dtype.kind == "f" else image.dtype == np.uint16
        if deep and (image.ndim == 2 or image.shape[2] in (1, 2)):
            image = _rgba(image)[..., :3 if image.ndim == 2 or image.shape[2] == 1 else 4]  # an RGB profile
        return _encode_png(image, bits, icc=srgb_icc() if deep else None)

    for i, (parent, layer) in enumerate(_stacks(stack, layers)):
        src = f"data/layer{i:03d}.png"
        ET.SubElement(parent, "layer", {
            "name": layer.name, "src": src, "x": str(int(layer.x)), "y": str(int(layer.y)),
            "opacity": f"{float(layer.opacity):.4f}", "visibility": "visible" if layer.visible else "hidden",
            "composite-op": _ORA_OP.get(layer.blend, "svg:src-over")})
        entries.append((src, png(layer.image)))
    merged = flatten(layers, (w, h))
    scale = min(1.0, _THUMBNAIL / max(w, h))
    thumb = cv2.resize(merged, (max(1, round(w * scale)), max(1, round(h * scale))), interpolation=cv2.INTER_AREA)
    ET.register_namespace("shapemaps", _WHOLE[1:].split("}")[0])
    xml = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    with atomic_path(path) as tmp:
        with zipfile.ZipFile(tmp, "w") as zf:
            zf.writestr(zipfile.ZipInfo("mimetype"), "image/openraster", compress_type=zipfile.ZIP_STORED)
            zf.writestr("stack.xml", xml, compress_type=zipfile.ZIP_DEFLATED)
            for src, data in entries:  # PNGs are compressed already
                zf.writestr(src, data, compress_type=zipfile.ZIP_STORED)
            zf.writestr("mergedimage.png", png(merged), compress_type=zipfile.ZIP_STORED)
            zf.writestr("Thumbnails/thumbnail.png", _encode_png(thumb, 8), compress_type=zipfile.ZIP_STORED)


# -- Photoshop ------------------------------------------------------------------
def _open_psd(path):
    PSDImage = require("psd_tools", "psd").PSDImage

    path = Path(path)
    if not path.is_file():
        raise ShapemapError(f"{path}: no such file")
    try:
        psd = PSDImage.open(path)
    except Exception as exc:  # psd-tools raises many kinds on a damaged file
        raise ShapemapError(f"{path}: not a readable Photoshop file ({exc.__class__.__name__}: {exc})") from None
    if psd.color_mode.name not in ("RGB", "GRAYSCALE"):
        raise ShapemapError(f"{path}: only RGB and greyscale PSD files are read; this one is {psd.color_mode.name}")
    _check_pixels(psd.width, psd.height, f"{path}: the canvas")
    return psd


def _psd_codes(data, bits):
    dtype = np.uint8 if bits == 8 else np.uint16
    return np.rint(np.clip(data, 0, 1) * np.iinfo(dtype).max).astype(dtype)


def read_psd(path):
    """Read a Photoshop file's raster layers (top first) with psd-tools.

    Groups are flattened into the list (their names kept); masks and
    adjustment layers are not applied. 8- and 16-bit files keep their codes;
    32-bit ones become 16-bit. A trailing NUL in a name (Krita writes one)
    is dropped.

    Returns
    -------
    Painting
    """
    psd = _open_psd(path)
    bits = 8 if psd.depth == 8 else 16
    layers = []
    for layer in psd.descendants():
        if layer.is_group() or layer.width == 0 or layer.height == 0:
            continue
        _check_pixels(layer.width, layer.height, f"{path}: layer {layer.name!r}")
        data = layer.numpy()
        if data is None:
            continue
        groups, shown, parent = [], bool(layer.visible), layer.parent
        while parent is not None and parent is not psd:
            groups.insert(0, parent.name.rstrip("\x00"))
            shown = shown and bool(parent.visible)
            parent = parent.parent
        mode = layer.blend_mode.name
        layers.append(Layer(layer.name.rstrip("\x00"), _rgba(_psd_codes(data, bits)), layer.left, layer.top,
                            layer.opacity / 255, bool(layer.visible), tuple(groups), shown, PSD_BLEND.get(mode, mode)))
    layers.reverse()  # psd-tools lists bottom first
    return Painting((psd.width, psd.height), layers, bits)


def merged_psd(path):
    """The merged image a .psd file stores, as codes (None if it has none)."""
    psd = _open_psd(path)
    data = psd.numpy()
    return None if data is None else _psd_codes(data, 8 if psd.depth == 8 else 16)


def write_psd(path, layers, *, size=None, bits=8):
    """Write layers (top first) as a layered Photoshop file with psd-tools, atomically.

    Float images are written at `bits` (8 or 16), integer ones must match it;
    grey layers become RGB. Groups (one level, as in :func:`write_ora`) are
    written as PSD groups; psd-tools composites the merged image. A 16-bit
    file carries an sRGB ICC profile (image resource 1039). Krita, GIMP and Photoshop read it.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "two.psd"
    >>> write_psd(p, [Layer("top", np.ones((2, 2, 3), np.float32), x=1),
    ...               Layer("bottom", np.zeros((2, 3, 3), np.float32))])
    >>> [(layer.name, layer.x, layer.image.shape) for layer in read_psd(p).layers]
    [('top', 1, (2, 2, 4)), ('bottom', 0, (2, 3, 4))]
    """
    psd_tools = require("psd_tools", "psd")
    from psd_tools.api.layers import Group
    from psd_tools.constants import BlendMode

    if bits not in (8, 16):
        raise ShapemapError(f"`bits` must be 8 or 16; got {bits!r}")
    w, h = _canvas_size(layers, size)
    dtype = np.uint8 if bits == 8 else np.uint16

    def codes(image):
        image = np.asarray(image)
        if image.dtype.kind == "f" or image.dtype == np.bool_:
            image = np.rint(np.clip(as_float32(image), 0, 1) * np.iinfo(dtype).max).astype(dtype)
        if image.dtype != dtype:
            raise ShapemapError(f"a {image.dtype} layer cannot go into a {bits}-bit PSD")
        return _rgba(image)

    psd = psd_tools.PSDImage.new("RGB", (w, h), depth=bits)
    groups = {}
    for layer in reversed(layers):  # psd-tools stacks each new layer on top
        pixel = psd.create_pixel_layer_from_array(codes(layer.image), name=layer.name, top=int(layer.y),
                                                  left=int(layer.x), opacity=int(round(layer.opacity * 255)))
        pixel.visible = bool(layer.visible)
        if layer.blend in _PSD_KEY:
            pixel.blend_mode = BlendMode[_PSD_KEY[layer.blend]]
        if layer.groups:
            groups.setdefault(layer.groups[0], []).append(pixel)
    for name, members in groups.items():
        at = min(psd.index(member) for member in members)
        group = Group.group_layers(psd, members, name=name)
        psd.remove(group)  # psd-tools puts the new group on top; it goes where its layers were
        psd.insert(at, group)
        group.visible = any(lay.shown for lay in layers if lay.groups[:1] == (name,))
    if bits == 16:  # without a profile Krita reads a 16-bit PSD as linear light (off by up to 73 levels)
        from psd_tools.constants import Resource
        from psd_tools.psd.image_resources import ImageResource

        psd.image_resources[Resource.ICC_PROFILE] = ImageResource(key=Resource.ICC_PROFILE.value, data=srgb_icc())
    with atomic_path(path) as tmp:  # psd-tools writes the merged image from the layers
        psd.save(tmp)


_ORA_OP = {mode: op for op, mode in ORA_BLEND.items()}
_PSD_KEY = {mode: key for key, mode in PSD_BLEND.items() if mode != "normal"}


class BlendModeWarning(UserWarning):
    """A paint-program file's blend mode with no equivalent here: composited as normal."""


def layer_blend(layer):
    """A layer's blend mode as the renderer takes it; one with no equivalent warns and is normal."""
    if layer.blend in BLEND_MODES:
        return layer.blend
    warnings.warn(f"layer {layer.name.rstrip(chr(0))!r}: blend mode {layer.blend!r} has no equivalent here "
                  f"({', '.join(BLEND_MODES)}); composited as normal", BlendModeWarning, stacklevel=2)
    return "normal"


#: Readers by suffix.
READERS = {".ora": read_ora, ".psd": read_psd}
#: Writers by suffix.
WRITERS = {".ora": write_ora, ".psd": write_psd}
_KRA = ("{path}: Krita's own .kra files are not read; in Krita, File > Export… (or Save As) to "
        ".ora (8-bit layers) or .psd (keeps 16 bits), and give that file")


def is_paintfile(path):
    """True if `path` names a layered paint-program file (.ora, .psd, or Krita's .kra, refused when read)."""
    return path is not None and Path(path).suffix.lower() in (*READERS, ".kra")


def refuse_kra(*paths):
    """One line naming .ora/.psd for any Krita .kra among `paths`."""
    for path in paths:
        if path is not None and Path(path).suffix.lower() == ".kra":
            raise ShapemapError(_KRA.format(path=path))


def read_painting(path):
    """Read an .ora or .psd file into a :class:`Painting` (layers top first)."""
    refuse_kra(path)
    suffix = Path(path).suffix.lower()
    if suffix not in READERS:
        raise ShapemapError(f"{path}: paint-program files are {', '.join(READERS)}")
    return READERS[suffix](path)


def _place(layer, size, origin=(0, 0)):
    """The layer's codes on a (w, h) window at canvas `origin`, transparent outside."""
    codes = _rgba(layer.image)
    w, h = size
    if (layer.x, layer.y) == tuple(origin) and codes.shape[:2] == (h, w):
        return codes
    out = np.zeros((h, w, 4), codes.dtype)
    src, dst = _overlap(codes.shape, layer.x - origin[0], layer.y - origin[1], (h, w))
    if src is not None:
        out[dst] = codes[src]
    return out


def painting_inputs(painting):
    """The compositor's inputs from the role layers of a :class:`Painting`.

    Every role layer is placed on the canvas (so a layer cropped to its
    painted pixels gives what the uncropped one gives): the shape map is
    canvas-sized at (0, 0), the environment is the canvas-sized layer, the
    foreground lies over the shape map. In a file marked whole
    (:attr:`Painting.whole`, shapecomp's own), the shape layer keeps its
    own rectangle (its offset is ``at``), the environment its own pixels,
    and the foreground is moved onto the shape layer.

    Returns
    -------
    inputs : dict
        ``shape`` (ShapeMap), ``background`` (H, W, 4) float32 on the
        canvas, ``environment`` and ``foreground`` (arrays or None), and
        ``params`` (``at``, and ``alpha_g`` from the foreground's opacity).

    Examples
    --------
    >>> codes = np.zeros((2, 2, 4), np.uint8); codes[..., :2] = 128; codes[..., 3] = 255
    >>> p = Painting((4, 3), [Layer("Shape", codes, x=1, y=1),
    ...                       Layer("Background", np.full((3, 4, 3), 255, np.uint8))])
    >>> inputs = painting_inputs(p)
    >>> inputs["params"], inputs["background"].shape, inputs["shape"].shape
    ({'at': (0, 0)}, (3, 4, 4), (3, 4))
    """
    shape, background = painting.role("shape"), painting.role("background")
    missing = [name for name, layer in (("shape", shape), ("background", background)) if layer is None]
    if missing:
        raise ShapemapError(f"the painting has no layer named {' or '.join(missing)} "
                            f"(layers: {painting.names()}); name the layers by role: {', '.join(ROLES)}")
    if painting.whole:
        origin, size = (int(shape.x), int(shape.y)), shape.image.shape[1::-1]
        shape_codes = _rgba(shape.image)
    else:
        origin, size = (0, 0), painting.size
        shape_codes = _place(shape, size)
    out = {
        "shape": ShapeMap(decode_shapemap(shape_codes)),
        "background": as_float32(_place(background, painting.size)),
        "environment": None,
        "foreground": None,
        "params": {"at": origin},
    }
    env = painting.role("environment")
    if env is not None:
        out["environment"] = as_float32(_rgba(env.image) if painting.whole else _place(env, painting.size))
    fg = painting.role("foreground")
    if fg is not None and fg.visible:
        out["foreground"] = as_float32(_place(fg, size, origin))
        if fg.opacity < 1:
            out["params"]["alpha_g"] = float(fg.opacity)
    blend = layer_blend(shape)  # the object's blend mode, else the foreground's (docs/blend.md)
    if blend == "normal" and out["foreground"] is not None:
        blend = layer_blend(fg)
    if blend != "normal":
        out["params"]["blend"] = blend
    return out


def layered_codes(path, *, roles, layer=None, painting=None):
    """One picture from a layered file, as stored codes (H, W, 4) on the canvas.

    The layer named `layer` (any case), else the first layer whose name is one
    of `roles`, else the merged image the file stores (its shown layers
    flattened when it stores none). This is how the shape-map producers read
    .ora/.psd inputs. `painting` is the file read already, if it was.

    Returns
    -------
    codes : (H, W, 4) uint8 or uint16
    """
    painting = painting or read_painting(path)
    if layer is not None:
        found = [lay for lay in painting.layers if _role(lay.name) == _role(layer)]
        if not found:
            raise ShapemapError(f"--layer {layer}: {path} has no such layer (layers: {painting.names()})")
        return _place(found[0], painting.size)
    for role in roles:
        found = painting.role(role)
        if found is not None:
            return _place(found, painting.size)
    merged = (merged_ora if Path(path).suffix.lower() == ".ora" else merged_psd)(path)
    if merged is None:
        top = np.uint16 if painting.bits == 16 else np.uint8
        merged = np.rint(flatten(painting.layers, painting.size) * np.iinfo(top).max).astype(top)
    if merged.shape[1::-1] != tuple(painting.size):
        raise ShapemapError(f"{path}: its merged image is {merged.shape[1]}x{merged.shape[0]}, "
                            f"not the canvas {painting.size[0]}x{painting.size[1]}")
    return _rgba(merged)


def picture(path):
    """An image input as the compositor takes it: a layered file's merged image (float32 RGBA), else `path`.

    So ``-b``, ``-e`` and ``-f`` take an .ora/.psd too (e.g. a ``result.ora`` as the background of the
    next object).
    """
    if not isinstance(path, (str, os.PathLike)) or not is_paintfile(path):
        return path  # None, an array, or an image file
    codes = layered_codes(path, roles=())
    return as_float32(codes)


def picture_bits(path):
    """Bit depth of an image input (:func:`picture`): a layered file's, else the image file's."""
    if is_paintfile(path):
        refuse_kra(path)
        suffix = Path(path).suffix.lower()
        merged = merged_ora(path) if suffix == ".ora" else merged_psd(path)
        if merged is not None:
            return 16 if merged.dtype == np.uint16 else 8
        return read_painting(path).bits
    return image_bits(path)


def add_layer_arg(parser, role):
    """``--layer NAME``: which layer of an .ora/.psd input a producer reads."""
    parser.add_argument("--layer", metavar="NAME",
                        help=f"with an .ora/.psd input: the layer to read (default: the layer named {role}, "
                             "else the merged image)")


def read_input_codes(path, *, roles, layer=None, painting=None):
    """A producer's input as stored codes: a layered file through :func:`layered_codes`, else None.

    Refuses ``--layer`` without a layered file, and Krita's .kra.
    """
    refuse_kra(path)
    if is_paintfile(path):
        return layered_codes(path, roles=roles, layer=layer, painting=painting)
    if layer is not None:
        raise ShapemapError(f"--layer applies to .ora/.psd inputs; {path} is not one")
    return None


def sidecar_path(path):
    """The TOML sidecar of a painting: same folder and name, ``.toml``."""
    return Path(path).with_suffix(".toml")


def read_sidecar(path):
    """Parameters from the TOML sidecar of `path` ({} when there is none).

    Keys are :func:`render.composite`'s keywords (dashes or underscores) and
    ``bits``; anything else is an error naming the file.

    Returns
    -------
    params : dict
    """
    toml = sidecar_path(path)
    if not toml.is_file():
        return {}
    try:
        doc = tomllib.loads(toml.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ShapemapError(f"{toml}: not a valid TOML file ({exc})") from None
    except RecursionError:
        raise ShapemapError(f"{toml}: not a valid TOML file (nested too deeply)") from None
    spelt = {k.replace("-", "_"): k for k in doc}
    doc = {k.replace("-", "_"): v for k, v in doc.items()}
    unknown = set(doc) - set(DEFAULTS) - {"bits"}
    if unknown:
        raise ShapemapError(f"{toml}: unknown key(s) {', '.join(sorted(unknown))}; expected "
                            f"composite() parameters ({', '.join(DEFAULTS)}) or bits")
    bits = doc.get("bits", 8)
    if type(bits) is not int or bits not in (8, 16):
        raise ShapemapError(f"{toml}: `bits` must be 8 or 16")
    params = {k: v for k, v in doc.items() if k != "bits"}
    resolved = resolve_params(params, names=lambda k: f"{toml}: `{spelt.get(k, k)}`")
    return {**{k: resolved[k] for k in params}, **({"bits": doc["bits"]} if "bits" in doc else {})}


def shapecomp_painting(args, params):
    """shapecomp's reading of a painting: (Compositor, params, bits).

    `params` are the command line's; those that differ from the defaults
    win over the sidecar, which wins over the layers. ``-b``, ``-e`` and
    ``-f`` replace the painting's layer of that role.
    """
    from ..render._scene import gloss_from_map

    path = Path(args.shape)
    extra = [args.background, args.environment, args.foreground, args.gloss_map]
    refuse_kra(*extra)
    check_output_path(args.output, [path, sidecar_path(path), *extra])
    for p in [path, *extra]:
        if p is not None and not Path(p).is_file():
            raise ShapemapError(f"{p}: no such file")
    painting = read_painting(path)
    inputs = painting_inputs(painting)
    sidecar = read_sidecar(path)
    bits = sidecar.pop("bits", None)
    explicit = {k: v for k, v in params.items() if v != DEFAULTS.get(k)}
    if "a" in explicit:
        sidecar.pop("ior", None)
    merged = {**inputs["params"], **sidecar, **explicit}
    if args.gloss_map:
        merged["gloss"] = gloss_from_map(read_image(args.gloss_map), merged.get("gloss", 0.0))
    comp = Compositor(
        inputs["shape"],
        picture(args.background) if args.background else inputs["background"],
        picture(args.environment) if args.environment else inputs["environment"],
        picture(args.foreground) if args.foreground else inputs["foreground"],
    )
    bits = args.bits or bits or (picture_bits(args.background) if args.background else painting.bits)
    return comp, merged, bits


# -- render passes as files ---------------------------------------------------------
def pass_layers(passes):
    """Layers from :meth:`render.Compositor.render_passes`' dict.

    The composite is the visible top layer; below it, hidden, the foreground
    (with the alpha pass as its alpha), reflection, refraction, background,
    and the grey fresnel, coverage and alpha passes.
    """
    layers = []
    for name in _pass_names(passes):
        image = passes[name]
        if name == "foreground":
            image = np.dstack([image, passes["alpha"]])
        layers.append(Layer(name, image, visible=name == "composite"))
    return layers


def input_layers(comp, params):
    """The compositor's inputs as role layers in a hidden ``inputs`` group, whole.

    ``shape`` (at ``at``, its own size, its blend mode ``blend``), ``background``,
    ``environment`` (when it is not the background) and ``foreground`` (on the
    shape layer, its opacity α_G): read back, they give the same compositor.
    """
    x, y = (int(v) for v in params.get("at", DEFAULTS["at"]))
    group = dict(groups=(INPUTS_GROUP,), shown=False)
    layers = [Layer("shape", encode_shapemap(comp.shape, bits=16), x, y, blend=params.get("blend", "normal"),
                    **group)]
    if comp.foreground is not None:
        alpha_g = float(params.get("alpha_g", DEFAULTS["alpha_g"]))
        layers.insert(0, Layer("foreground", np.dstack([comp.foreground, comp.foreground_alpha]), x, y,
                               opacity=alpha_g, **group))
    layers.append(Layer("background", comp.background, **group))
    if comp.environment is not comp.background:
        layers.append(Layer("environment", comp.environment, **group))
    return layers


def result_layers(result, comp, params, bits):
    """The layers of shapecomp's ``-o result.ora``/``.psd``: the passes, then the inputs.

    The shape layer is written at `bits` (a 16-bit shape map in an 8-bit
    file loses its low bits, as an 8-bit PNG would).
    """
    inputs = input_layers(comp, params)
    if bits == 8:
        inputs[[layer.name for layer in inputs].index("shape")].image = encode_shapemap(comp.shape, bits=8)
    return pass_layers(result) + inputs


def write_passes(comp, params, output, *, bits=8, passes=None, inputs=()):
    """Render once and write the composite to `output` (.ora/.psd: with the passes
    and the inputs as layers) and, if `passes` names a folder, each pass there as
    ``<name>.png``.

    Parameters
    ----------
    comp : Compositor
    params : dict
        :meth:`Compositor.render_passes` keywords.
    output : path
        ``.ora`` or ``.psd`` for a layered file (:func:`result_layers`); else
        an image (JPEG/WebP/BMP are 8-bit).
    bits : {8, 16}
        Depth of the composite and of every pass PNG.
    passes : path, optional
        Folder (made if missing) for ``composite.png``, ``refraction.png`` …
    inputs : sequence of paths
        Files that no output may overwrite.

    Returns
    -------
    0
    """
    targets = [Path(output)]
    if passes is not None:
        folder = Path(passes)
        if folder.exists() and not folder.is_dir():
            raise ShapemapError(f"--passes: {folder} is a file, not a folder")
        targets += [folder / f"{name}.png" for name in PASS_ORDER + SHADING_PASSES]
    for target in targets:
        check_output_path(target, inputs)
    result = comp.render_passes(**params)
    suffix = Path(output).suffix.lower()
    if suffix in WRITERS:
        h, w = result["composite"].shape[:2]
        layers = result_layers(result, comp, params, bits)
        if suffix == ".ora":
            write_ora(output, layers, size=(w, h), bits=bits, whole=True)
        else:
            write_psd(output, layers, size=(w, h), bits=bits)
    else:
        write_image(output, result["composite"],
                    bits=8 if suffix in (".jpg", ".jpeg", ".webp", ".bmp") else bits)
    if passes is not None:
        folder.mkdir(parents=True, exist_ok=True)
        for name in _pass_names(result):
            write_image(folder / f"{name}.png", result[name], bits=min(bits, 16))
    return 0


def _pass_names(passes):
    """PASS_ORDER, then the shading passes the render has."""
    return PASS_ORDER + tuple(name for name in SHADING_PASSES if name in passes)


__all__ = ["BlendModeWarning", "INPUTS_GROUP", "Layer", "ORA_BLEND", "PSD_BLEND", "layer_blend",
           "Painting", "PASS_ORDER", "READERS", "ROLES", "SHADING_PASSES", "WRITERS", "add_layer_arg",
           "flatten", "input_layers", "is_paintfile", "layered_codes", "max_pixels", "merged_ora",
           "merged_psd", "painting_inputs", "pass_layers", "picture", "picture_bits", "png_header", "read_input_codes", "read_ora",
           "read_painting", "read_psd", "read_sidecar", "refuse_kra", "result_layers", "shapecomp_painting",
           "sidecar_path", "srgb_icc", "write_ora", "write_passes", "write_psd"]
