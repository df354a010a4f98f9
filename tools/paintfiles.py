"""Paint-program files: OpenRaster (.ora) read and write, Photoshop (.psd) read.

A painting whose layers are named by role is composited directly::

    shape         the shape map (its alpha is the coverage c); its offset is --at
    background    BI, placed on the canvas (its alpha is ignored)
    environment   EI, the layer's own pixels (optional: the background)
    foreground    FI over the layer, cropped to the shape layer (optional);
                  its opacity is α_G, and a hidden foreground is left out

Names are matched without case (``Background`` is Photoshop's own name);
other layers (sketches, notes) are ignored, and so is the visibility of all
but the foreground. Parameters can sit in a TOML sidecar of the same name
(``painting.toml`` beside ``painting.ora``) with :func:`render.composite`'s
keywords, e.g. ``a = 0.6`` and ``gloss = 2``, plus ``bits = 16``; a flag given
on the command line wins over the sidecar, which wins over the layers.

Writing: :func:`write_ora` writes layers top first, with ``mergedimage.png``
and a thumbnail, as OpenRaster 0.0.5 asks; :func:`pass_layers` turns render
passes into such layers (the composite visible on top, each pass hidden
below, named as :meth:`render.Compositor.render_passes` names them).
"""

import sys
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from ..render._composite import DEFAULTS, Compositor, resolve_params
from ..render._dtype import as_float32
from ..render._errors import ShapemapError
from ..render._format import ShapeMap, decode_shapemap, image_bits, read_image, write_image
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
_THUMBNAIL = 256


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
    """

    name: str
    image: np.ndarray
    x: int = 0
    y: int = 0
    opacity: float = 1.0
    visible: bool = True


@dataclass
class Painting:
    """A layered file: canvas size (width, height), layers top first, bit depth."""

    size: tuple
    layers: list
    bits: int = 8

    def role(self, name):
        """The layer named `name` (a role, case-insensitive), or None; two of them is an error."""
        found = [layer for layer in self.layers if _role(layer.name) == name]
        if len(found) > 1:
            raise ShapemapError(f"the painting has {len(found)} layers named {name!r}; keep one")
        return found[0] if found else None


def _role(name):
    key = " ".join(name.strip().lower().split())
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


# -- OpenRaster ---------------------------------------------------------------
def _decode_png(data, name):
    image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise ShapemapError(f"layer {name!r}: cannot decode its image")
    if image.ndim == 3:
        image = image[:, :, [2, 1, 0, 3][: image.shape[2]]] if image.shape[2] in (3, 4) else image
    return np.ascontiguousarray(image)


def _encode_png(image, bits):
    """Float [0, 1] or integer (h, w[, C]) -> PNG bytes at `bits` (integers keep their depth)."""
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
    return data.tobytes()


def read_ora(path):
    """Read an OpenRaster file: its canvas, its raster layers (top first), its depth.

    Nested stacks (groups) are flattened into the list, their offsets added.

    Returns
    -------
    Painting
    """
    path = Path(path)
    try:
        with zipfile.ZipFile(path) as zf:
            root = ET.fromstring(zf.read("stack.xml"))
            if root.tag != "image":
                raise ShapemapError(f"{path}: stack.xml has no <image> root")
            size = (int(root.get("w")), int(root.get("h")))
            layers = []

            def walk(stack, dx, dy):
                for node in stack:
                    x = dx + int(float(node.get("x", 0)))
                    y = dy + int(float(node.get("y", 0)))
                    if node.tag == "stack":
                        walk(node, x, y)
                    elif node.tag == "layer" and node.get("src"):
                        name = node.get("name", "")
                        layers.append(Layer(name, _decode_png(zf.read(node.get("src")), name), x, y,
                                            float(node.get("opacity", 1)),
                                            node.get("visibility", "visible") != "hidden"))

            top = root.find("stack")
            walk(top if top is not None else [], 0, 0)
    except FileNotFoundError:
        raise ShapemapError(f"{path}: no such file") from None
    except (zipfile.BadZipFile, KeyError, ET.ParseError, TypeError, ValueError) as exc:
        raise ShapemapError(f"{path}: not a readable OpenRaster file ({exc})") from None
    bits = max((16 if layer.image.dtype == np.uint16 else 8 for layer in layers), default=8)
    return Painting(size, layers, bits)


def flatten(layers, size):
    """Composite visible layers (top first) source-over onto a transparent canvas.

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
        if not layer.visible:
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


def write_ora(path, layers, *, size=None, bits=8):
    """Write layers (top first) as an OpenRaster file, atomically.

    Parameters
    ----------
    path : str or Path
    layers : list of Layer
        Float images are written at `bits`; integer ones keep their depth.
    size : (width, height), optional
        The canvas; default: the bounding box of the layers from (0, 0).
    bits : {8, 16}

    Notes
    -----
    The zip holds ``mimetype`` first and uncompressed, ``stack.xml``, one
    PNG per layer in ``data/``, ``mergedimage.png`` (the visible layers
    flattened) and ``Thumbnails/thumbnail.png`` (at most 256 px, 8-bit), as
    OpenRaster 0.0.5 requires. Krita, GIMP and MyPaint read it.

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
    if not layers:
        raise ShapemapError("an OpenRaster file needs at least one layer")
    if size is None:
        size = (max(layer.x + layer.image.shape[1] for layer in layers),
                max(layer.y + layer.image.shape[0] for layer in layers))
    w, h = int(size[0]), int(size[1])
    root = ET.Element("image", {"version": "0.0.5", "w": str(w), "h": str(h), "xres": "72", "yres": "72"})
    stack = ET.SubElement(root, "stack")
    entries = []
    for i, layer in enumerate(layers):
        src = f"data/layer{i:03d}.png"
        ET.SubElement(stack, "layer", {
            "name": layer.name, "src": src, "x": str(int(layer.x)), "y": str(int(layer.y)),
            "opacity": f"{float(layer.opacity):.4f}", "visibility": "visible" if layer.visible else "hidden",
            "composite-op": "svg:src-over"})
        entries.append((src, _encode_png(layer.image, bits)))
    merged = flatten(layers, (w, h))
    scale = min(1.0, _THUMBNAIL / max(w, h))
    thumb = cv2.resize(merged, (max(1, round(w * scale)), max(1, round(h * scale))), interpolation=cv2.INTER_AREA)
    xml = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    with atomic_path(path) as tmp:
        with zipfile.ZipFile(tmp, "w") as zf:
            zf.writestr(zipfile.ZipInfo("mimetype"), "image/openraster", compress_type=zipfile.ZIP_STORED)
            zf.writestr("stack.xml", xml, compress_type=zipfile.ZIP_DEFLATED)
            for src, data in entries:  # PNGs are compressed already
                zf.writestr(src, data, compress_type=zipfile.ZIP_STORED)
            zf.writestr("mergedimage.png", _encode_png(merged, bits), compress_type=zipfile.ZIP_STORED)
            zf.writestr("Thumbnails/thumbnail.png", _encode_png(thumb, 8), compress_type=zipfile.ZIP_STORED)


# -- Photoshop ------------------------------------------------------------------
def read_psd(path):
    """Read a Photoshop file's raster layers (top first) with psd-tools.

    Groups are flattened into the list; masks and adjustment layers are not
    applied. 8- and 16-bit files keep their codes; 32-bit ones become 16-bit.

    Returns
    -------
    Painting
    """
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
    bits = 8 if psd.depth == 8 else 16
    dtype = np.uint8 if bits == 8 else np.uint16
    layers = []
    for layer in psd.descendants():
        if layer.is_group() or layer.width == 0 or layer.height == 0:
            continue
        data = layer.numpy()
        if data is None:
            continue
        codes = np.rint(np.clip(data, 0, 1) * np.iinfo(dtype).max).astype(dtype)
        layers.append(Layer(layer.name, _rgba(codes), layer.left, layer.top, layer.opacity / 255,
                            bool(layer.visible)))
    layers.reverse()  # psd-tools lists bottom first
    return Painting((psd.width, psd.height), layers, bits)


#: Readers by suffix.
READERS = {".ora": read_ora, ".psd": read_psd}


def is_paintfile(path):
    """True if `path` names a layered paint-program file (.ora, .psd)."""
    return path is not None and Path(path).suffix.lower() in READERS


def read_painting(path):
    """Read an .ora or .psd file into a :class:`Painting` (layers top first)."""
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

    Returns
    -------
    inputs : dict
        ``shape`` (ShapeMap), ``background`` (H, W, 4) float32 on the
        canvas, ``environment`` and ``foreground`` (arrays or None), and
        ``params`` (``at`` from the shape layer's offset, ``alpha_g`` from
        the foreground's opacity).

    Examples
    --------
    >>> codes = np.zeros((2, 2, 4), np.uint8); codes[..., :2] = 128; codes[..., 3] = 255
    >>> p = Painting((4, 3), [Layer("Shape", codes, x=1, y=1),
    ...                       Layer("Background", np.full((3, 4, 3), 255, np.uint8))])
    >>> inputs = painting_inputs(p)
    >>> inputs["params"], inputs["background"].shape, inputs["shape"].shape
    ({'at': (1, 1)}, (3, 4, 4), (2, 2))
    """
    shape, background = painting.role("shape"), painting.role("background")
    missing = [name for name, layer in (("shape", shape), ("background", background)) if layer is None]
    if missing:
        names = ", ".join(repr(layer.name) for layer in painting.layers) or "none"
        raise ShapemapError(f"the painting has no layer named {' or '.join(missing)} "
                            f"(layers: {names}); name the layers by role: {', '.join(ROLES)}")
    out = {
        "shape": ShapeMap(decode_shapemap(_rgba(shape.image))),
        "background": as_float32(_place(background, painting.size)),
        "environment": None,
        "foreground": None,
        "params": {"at": (int(shape.x), int(shape.y))},
    }
    env = painting.role("environment")
    if env is not None:
        out["environment"] = as_float32(_rgba(env.image))
    fg = painting.role("foreground")
    if fg is not None and fg.visible:
        h, w = shape.image.shape[:2]
        out["foreground"] = as_float32(_place(fg, (w, h), (shape.x, shape.y)))
        if fg.opacity < 1:
            out["params"]["alpha_g"] = float(fg.opacity)
    return out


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
        args.background or inputs["background"],
        args.environment or inputs["environment"],
        args.foreground or inputs["foreground"],
    )
    bits = args.bits or bits or (image_bits(args.background) if args.background else painting.bits)
    return comp, merged, bits


# -- render passes as files ---------------------------------------------------------
def pass_layers(passes):
    """OpenRaster layers from :meth:`render.Compositor.render_passes`' dict.

    The composite is the visible top layer; below it, hidden, the foreground
    (with the alpha pass as its alpha), reflection, refraction, background,
    and the grey fresnel, coverage and alpha passes.
    """
    layers = []
    for name in PASS_ORDER:
        image = passes[name]
        if name == "foreground":
            image = np.dstack([image, passes["alpha"]])
        layers.append(Layer(name, image, visible=name == "composite"))
    return layers


def write_passes(comp, params, output, *, bits=8, passes=None, inputs=()):
    """Render once and write the composite to `output` (.ora: with the passes as
    layers) and, if `passes` names a folder, each pass there as ``<name>.png``.

    Parameters
    ----------
    comp : Compositor
    params : dict
        :meth:`Compositor.render_passes` keywords.
    output : path
        ``.ora`` for a layered file; else an image (JPEG/WebP/BMP are 8-bit).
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
        targets += [folder / f"{name}.png" for name in PASS_ORDER]
    for target in targets:
        check_output_path(target, inputs)
    result = comp.render_passes(**params)
    if Path(output).suffix.lower() == ".ora":
        h, w = result["composite"].shape[:2]
        write_ora(output, pass_layers(result), size=(w, h), bits=bits)
    else:
        write_image(output, result["composite"],
                    bits=8 if Path(output).suffix.lower() in (".jpg", ".jpeg", ".webp", ".bmp") else bits)
    if passes is not None:
        folder.mkdir(parents=True, exist_ok=True)
        for name in PASS_ORDER:
            write_image(folder / f"{name}.png", result[name], bits=bits)
    return 0


__all__ = ["Layer", "Painting", "PASS_ORDER", "READERS", "ROLES", "flatten", "is_paintfile",
           "painting_inputs", "pass_layers", "read_ora", "read_painting", "read_psd", "read_sidecar",
           "shapecomp_painting", "sidecar_path", "write_ora", "write_passes"]
