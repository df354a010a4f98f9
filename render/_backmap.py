"""The back map (issue 18): what a shape map leaves out about an object's back.

A shape map (docs/format.md §2) holds one normal and one thickness per pixel,
so the Snell mode has to assume the back mirrors the front. A *back map*,
beside it and of the same size, holds per pixel

- (x, y): the image-plane part of the outward normal where the view ray
  leaves the object (its z is −sqrt(1 − x² − y²): an exit faces away from the
  viewer), raw like a shape map's (x, y), so docs/format.md §3's flattening
  w applies to it too;
- the depth along the view axis (z, towards the viewer) of the front surface,
  where the ray enters, and of the back surface, where it leaves, in layer
  shorter sides, relative to the layer plane (z = 0; the background plane of
  the Snell mode is `bg_distance` behind it);
- whether the ray crossed the surface more than twice (a torus seen from the
  side): the object is then taken as solid from the first entry to the last
  exit, and the pixel is *marked*;
- coverage: there is material where the front lies above the back.

It is stored in four channels, so that every shape-map file format holds it:

    R, G = x, y of the back normal (the shape map's signed encoding)
    B    = front depth, A = back depth (signed: z = DEPTH_RANGE·(code − 32768)/32767 in 16 bit)

and B < A marks a pixel of more than two crossings (both stored the other
way round; a reader takes the larger as the front). Float files (.npy, .npz,
OpenEXR, always float32) hold the same four values themselves. See
docs/format.md, "The back map".
"""

from pathlib import Path

import numpy as np

from ._errors import ShapemapError
from ._format import _ZERO, ARRAY_SUFFIXES, _write_raw, as_shapemap
from ._imageio import encode_exr, read_file
from ._io import atomic_path, atomic_write_bytes

#: The depth range of 16-bit back maps: |z| <= DEPTH_RANGE layer shorter sides
#: (steps of DEPTH_RANGE / 32767 = 6.1e-5 shorter sides: 0.03 px on a 512² layer).
DEPTH_RANGE = 2.0
#: The suffix a back map's file name gets before its extension (bunny.png -> bunny_back.png).
BACK_SUFFIX = "_back"


class BackMap:
    """A back map: the back normal, front and back depths and the crossing mark.

    Parameters
    ----------
    data : (H, W, 4) array_like
        (x, y, front, back): the back normal's x, y in [−1, 1] (clipped), the
        front and back depths in layer shorter sides (finite).
    multi : (H, W) bool array_like, optional
        Pixels whose view ray crossed the surface more than twice.

    Attributes
    ----------
    x, y, front, back : (H, W) float32
    multi : (H, W) bool
    c : (H, W) float32
        1 where the front lies above the back (there is material), else 0.

    Examples
    --------
    >>> bm = BackMap(np.array([[[0.0, 0.0, 0.25, -0.25], [0.0, 0.0, 0.0, 0.0]]], np.float32))
    >>> bm.shape, bm.c.tolist(), round(float(bm.thickness[0, 0]), 2)
    ((1, 2), [[1.0, 0.0]], 0.5)
    """

    def __init__(self, data, multi=None):
        data = np.asarray(data, dtype=np.float32)
        if data.ndim != 3 or data.shape[2] != 4 or 0 in data.shape[:2]:
            raise ShapemapError(f"a back map must be (H, W, 4) (x, y, front, back); got shape {data.shape}")
        if not np.isfinite(data).all():
            raise ShapemapError("the back map contains NaN or infinite values")
        data = data.copy()
        np.clip(data[:, :, :2], -1, 1, out=data[:, :, :2])
        data.flags.writeable = False
        self.data = data
        if multi is None:
            multi = np.zeros(data.shape[:2], bool)
        multi = np.asarray(multi, bool)
        if multi.shape != data.shape[:2]:
            raise ShapemapError(f"`multi` must be {data.shape[1]}x{data.shape[0]} like the back map; "
                                f"got shape {multi.shape}")
        self.multi = multi & (data[:, :, 2] > data[:, :, 3])
        self.multi.flags.writeable = False

    x = property(lambda self: self.data[:, :, 0], doc="back normal x, (H, W) float32 in [−1, 1].")
    y = property(lambda self: self.data[:, :, 1], doc="back normal y (up), (H, W) float32 in [−1, 1].")
    front = property(lambda self: self.data[:, :, 2], doc="front depth, layer shorter sides, (H, W) float32.")
    back = property(lambda self: self.data[:, :, 3], doc="back depth, layer shorter sides, (H, W) float32.")
    shape = property(lambda self: self.data.shape[:2], doc="(H, W).")

    @property
    def c(self):
        """Coverage: 1 where the front lies above the back, (H, W) float32."""
        return (self.front > self.back).astype(np.float32)

    @property
    def thickness(self):
        """front − back where covered, else 0 (layer shorter sides)."""
        return np.maximum(self.front - self.back, 0)

    def stored(self):
        """The four channels as files hold them: front and back swapped where marked."""
        out = np.array(self.data)
        out[:, :, 2] = np.where(self.multi, self.back, self.front)
        out[:, :, 3] = np.where(self.multi, self.front, self.back)
        return out

    @classmethod
    def from_stored(cls, data):
        """Inverse of :meth:`stored`: the larger depth is the front; B < A marks the pixel."""
        data = np.asarray(data, np.float32)
        if data.ndim != 3 or data.shape[2] != 4:
            raise ShapemapError(f"a back map must have 4 channels (R, G = back normal, B = front depth, "
                                f"A = back depth); got shape {data.shape}")
        b, a = data[:, :, 2], data[:, :, 3]
        multi = b < a
        return cls(np.dstack([data[:, :, 0], data[:, :, 1], np.maximum(a, b), np.minimum(a, b)]), multi)

    def __repr__(self):
        h, w = self.shape
        return f"BackMap({w}x{h}, coverage {float(self.c.mean()):.3f}, {int(self.multi.sum())} marked)"


def as_back_map(back):
    """Return `back` (BackMap, (H, W, 4) array or path) as a :class:`BackMap`."""
    if isinstance(back, BackMap):
        return back
    if isinstance(back, (str, Path)):
        return read_back_map(back)
    return BackMap(back)


def back_map_path(path):
    """The back map's file beside a shape map's: ``bunny.png`` -> ``bunny_back.png``.

    Examples
    --------
    >>> str(back_map_path("out/bunny.png")), str(back_map_path("b.npz"))
    ('out/bunny_back.png', 'b_back.npz')
    """
    path = Path(path)
    return path.with_name(path.stem + BACK_SUFFIX + path.suffix)


def encode_back_map(back, *, bits=16):
    """Encode a back map as (H, W, 4) uint16 codes (PNG/TIFF); inverse of :func:`decode_back_map`.

    x, y use the shape map's signed code (x = (r − 32768)/32767); the depths
    z = DEPTH_RANGE·(code − 32768)/32767, rounded, so a round trip is exact
    to half a code: 1.5e-5 in x, y and 3.1e-5 shorter sides in depth.

    Examples
    --------
    >>> bm = BackMap(np.array([[[0.0, -1.0, 2.0, -0.5]]], np.float32))
    >>> encode_back_map(bm).tolist()
    [[[32768, 1, 65535, 24576]]]
    """
    bm = as_back_map(back)
    if bits != 16:
        raise ShapemapError(f"back maps are written with 16 bits (their depths need them); got bits={bits!r}")
    zero, unit = _ZERO[np.dtype(np.uint16)]
    data = bm.stored()
    depth = data[:, :, 2:]
    worst = float(np.abs(depth).max(initial=0))
    if worst > DEPTH_RANGE:
        raise ShapemapError(f"the back map reaches {worst:.3g} layer shorter sides from the layer plane; a 16-bit "
                            f"back map holds ±{DEPTH_RANGE:g}: write it as .exr or .npz (floats), or widen the layer")
    scale = np.array([unit, unit, unit / DEPTH_RANGE, unit / DEPTH_RANGE], np.float64)
    return np.clip(np.rint(zero + data.astype(np.float64) * scale), 0, 65535).astype(np.uint16)


def decode_back_map(codes):
    """Decode (H, W, 4) uint8/uint16 back-map codes (see :func:`encode_back_map`).

    Examples
    --------
    >>> decode_back_map(np.array([[[32768, 1, 65535, 1]]], np.uint16)).data.tolist()
    [[[0.0, -1.0, 2.0, -2.0]]]
    """
    codes = np.asarray(codes)
    if codes.ndim != 3 or codes.shape[2] != 4:
        raise ShapemapError(f"a back map must have 4 channels (R, G = back normal, B = front depth, A = back "
                            f"depth); got shape {codes.shape}")
    if codes.dtype not in _ZERO:
        raise ShapemapError(f"unsupported back-map dtype {codes.dtype}")
    zero, unit = _ZERO[codes.dtype]
    out = (codes.astype(np.float32) - np.float32(zero)) / np.float32(unit)
    out[:, :, 2:] *= np.float32(DEPTH_RANGE)
    return BackMap.from_stored(out)


def read_back_map(path):
    """Read a back map: a 16-bit RGBA PNG or TIFF (the layout of :func:`encode_back_map`),
    OpenEXR, .npy or .npz (the four float values themselves).

    The file is sized from its header before it is decoded (the pixel cap of
    :func:`render.check_size`), like a shape map.

    Returns
    -------
    BackMap
    """
    path = Path(path)
    image, info = read_file(path)
    if info.is_array or info.format == "exr":
        if image.ndim != 3 or image.shape[2] != 4:
            raise ShapemapError(f"{path}: a float back map must be (H, W, 4) (x, y, front, back); "
                                f"got shape {image.shape}")
        try:
            return BackMap.from_stored(image)
        except ShapemapError as exc:
            raise ShapemapError(f"{path}: {exc}") from None
    if image.ndim == 2 or image.shape[2] != 4:
        raise ShapemapError(f"{path}: a back map must be an RGBA image (R, G = back normal, B = front depth, "
                            f"A = back depth); this one has {1 if image.ndim == 2 else image.shape[2]} channel(s)")
    return decode_back_map(image)


def write_back_map(path, back, *, bits=16):
    """Write a back map: 16-bit RGBA PNG/TIFF, float32 OpenEXR, or .npy/.npz, atomically.

    16 bits only (8 would step the depth by 1/64 of a shorter side); OpenEXR is
    always float32 (half floats keep 11 bits).
    """
    path = Path(path)
    suffix = path.suffix.lower()
    bm = as_back_map(back)
    if suffix in ARRAY_SUFFIXES:
        with atomic_path(path) as tmp:
            if suffix == ".npy":
                np.save(tmp, bm.stored())
            else:
                np.savez_compressed(tmp, backmap=bm.stored())
        return
    if suffix == ".exr":
        atomic_write_bytes(path, encode_exr(bm.stored(), half=False))
        return
    if suffix not in (".png", ".tif", ".tiff"):
        raise ShapemapError(f"{path}: back maps are written as .png, .tif, .tiff, .exr, .npy or .npz")
    _write_raw(path, encode_back_map(bm, bits=bits))


def back_map_from_shapemap(shape, *, back="mirror", object_depth=1.0):
    """The back map the Snell mode assumes without one: a start to paint over.

    Parameters
    ----------
    shape : ShapeMap, (H, W, 4) array or path
    back : {'mirror', 'flat'}
        'mirror': the front mirrored about the layer plane (back normal (x, y)
        as the front's, front depth +d·L/2, back −d·L/2); 'flat': the back is
        the plane z = −L/2 facing straight back, the front at (d − 1/2)·L:
        exactly what ``back='mirror'`` / ``'flat'`` render.
    object_depth : float
        L: the thickness d = 1 is L layer shorter sides.

    Examples
    --------
    >>> sm = np.array([[[0.5, 0.0, 1.0, 1.0]]], np.float32)
    >>> back_map_from_shapemap(sm).data.tolist(), back_map_from_shapemap(sm, back="flat").data.tolist()
    ([[[0.5, 0.0, 0.5, -0.5]]], [[[0.0, 0.0, 0.5, -0.5]]])
    """
    from . import _validate as V

    sm = as_shapemap(shape)
    V.choice(back, "`back`", ("mirror", "flat"))
    L = np.float32(V.number(object_depth, "`object_depth`", lo=0, hi=1e6))
    covered = (sm.c > 0) & (sm.d > 0)
    d = np.where(covered, sm.d, 0).astype(np.float32)
    if back == "mirror":
        x, y = np.where(covered, sm.x, 0), np.where(covered, sm.y, 0)
        front, rear = d * L / 2, -d * L / 2
    else:
        x = y = np.zeros(d.shape, np.float32)
        front = np.where(covered, (d - np.float32(0.5)) * L, 0)
        rear = np.where(covered, -L / 2, 0)
    return BackMap(np.dstack([x, y, front, rear]).astype(np.float32))
