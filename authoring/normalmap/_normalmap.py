"""Shape maps from ordinary tangent-space normal maps (docs/format.md §1–2)."""

import warnings

import cv2
import numpy as np

from ...render import ShapeMap, ShapemapError, as_float32, as_level, as_plane

# Zero code and codes per unit (docs/format.md §2), per integer depth.
_ZERO = {np.dtype(np.uint8): (128.0, 127.0), np.dtype(np.uint16): (32768.0, 32767.0)}
THICKNESS = ("normal-z", "inflate")


class NormalMapWarning(UserWarning):
    """The input may not be what the user meant (other convention, not unit length)."""


def decode_normals(image, *, convention="opengl"):
    """Decode normal-map codes to float32 (H, W, 3) vectors in the axes of docs/format.md §1.

    Parameters
    ----------
    image : (H, W, 3+) uint8, uint16 or float array
        r, g, b codes as stored. Integers use docs/format.md §2's zero code (128 in 8
        bits: x = (r - 128) / 127; 32768 and 32767 in 16 bits), z from blue
        the same way; floats in [0, 1] use x = 2 r - 1.
    convention : {'opengl', 'directx'}
        'directx' maps have green growing downwards; y is negated.

    Returns
    -------
    n : (H, W, 3) float32
        As stored (not normalised).

    Examples
    --------
    >>> decode_normals(np.array([[[128, 255, 255], [1, 128, 128]]], np.uint8))
    array([[[ 0.,  1.,  1.],
            [-1.,  0.,  0.]]], dtype=float32)
    >>> decode_normals(np.array([[[128, 255, 255]]], np.uint8), convention="directx")[0, 0]
    array([ 0., -1.,  1.], dtype=float32)
    """
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] < 3:
        raise ShapemapError("a normal map must be an RGB or RGBA image; this one has "
                            f"{1 if image.ndim == 2 else image.shape[2]} channel(s)")
    if convention not in ("opengl", "directx"):
        raise ShapemapError(f"`convention` must be 'opengl' or 'directx'; got {convention!r}")
    rgb = image[:, :, :3]
    if rgb.dtype in _ZERO:
        zero, unit = _ZERO[rgb.dtype]
        n = rgb.astype(np.float32)
        n -= np.float32(zero)
        n /= np.float32(unit)
    elif rgb.dtype.kind == "f":
        n = rgb.astype(np.float32)
        n *= 2
        n -= 1
    else:
        raise ShapemapError(f"unsupported normal-map dtype {rgb.dtype}; use 8- or 16-bit images")
    if not np.isfinite(n).all():
        raise ShapemapError("the normal map contains NaN or infinite values")
    np.clip(n, -1, 1, out=n)
    if convention == "directx":
        n[:, :, 1] *= -1
    return n


def background_mask(normals, *, tolerance=None, bits=8):
    """Background of a normal map without alpha: flat or empty colour at the border.

    A pixel is background when it holds the "facing the viewer" colour
    (0, 0, 1) (codes (128, 128, 255)) or black (codes (0, 0, 0), what many
    tools leave outside the object), within `tolerance`, and is connected to
    the image border through such pixels. Flat areas inside the object stay
    object.

    Parameters
    ----------
    normals : (H, W, 3) float32, from :func:`decode_normals`
    tolerance : float, optional
        In units of x; default 3 codes of `bits` (JPEG's ringing).

    Returns
    -------
    background : (H, W) bool
    """
    if tolerance is None:
        tolerance = 3.0 / (127 if bits == 8 else 32767) + 1e-6
    t = float(tolerance)
    flat = cv2.inRange(normals, (-t, -t, 1 - t), (t, t, 2.0))
    black = cv2.inRange(normals, (-2.0, -2.0, -2.0), (-1 + t + 1.0 / 127,) * 3)
    candidate = cv2.bitwise_or(flat, black)
    n, labels = cv2.connectedComponents(candidate, connectivity=4)
    border = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
    touching = np.zeros(n, bool)
    touching[border] = True
    touching[0] = False  # label 0 is "not a candidate"
    return touching[labels]


def _convention_votes(normals, mask):
    """How well (x, y) agree with the outline's outward normal, per axis.

    At an object's outline the surface normal points outwards in the image
    plane; returns (mean of x · o_x, mean of y · o_y) over a 3-px ring inside
    the outline, o the outline's outward normal. A negative y vote with a
    positive x vote is a map of the other convention. None without outline.
    """
    if mask.all() or not mask.any():
        return None
    scale = min(1.0, (1e6 / mask.size) ** 0.5)  # the outline's direction needs no more than 1 MP
    if scale < 1:
        size = (max(8, round(mask.shape[1] * scale)), max(8, round(mask.shape[0] * scale)))
        normals = cv2.resize(normals, size, interpolation=cv2.INTER_AREA)
        mask = cv2.resize(mask.astype(np.uint8), size, interpolation=cv2.INTER_NEAREST).astype(bool)
    m8 = mask.astype(np.uint8)
    ring = mask & ~cv2.erode(m8, np.ones((7, 7), np.uint8)).astype(bool)
    soft = cv2.GaussianBlur(mask.astype(np.float32), (0, 0), 2.0)
    gy, gx = np.gradient(soft)
    ox, oy = -gx, gy
    length = np.hypot(ox, oy)
    sel = ring & (length > 1e-3)
    if sel.sum() < 20:
        return None
    ox, oy = ox[sel] / length[sel], oy[sel] / length[sel]
    x, y = normals[sel, 0], normals[sel, 1]
    return float(np.mean(x * ox)), float(np.mean(y * oy))


def check_unit_length(normals, mask, *, allow_non_unit=False, warn_at=0.05, fail_at=0.25):
    """Refuse (or warn about) maps whose vectors are far from unit length.

    The median of | |n| - 1 | over the object above `fail_at` raises
    :class:`ShapemapError` (a :class:`NormalMapWarning` with
    `allow_non_unit`); above `warn_at` it warns.

    Returns
    -------
    median_length : float
    """
    s = max(1, int(np.ceil(np.sqrt(mask.size / 1e6))))  # a regular 1-in-s² sample is enough
    lengths = np.linalg.norm(normals[::s, ::s][mask[::s, ::s]], axis=1)
    if lengths.size == 0:
        return 1.0
    median = float(np.median(lengths))
    off = float(np.median(np.abs(lengths - 1)))
    msg = (f"the vectors are far from unit length (median length {median:.2f}): this may not be "
           "a normal map; a painted shape map can be used as it is, and the renderer's --w "
           "flattens long vectors")
    if off > fail_at and not allow_non_unit:
        raise ShapemapError(msg + " (pass --allow-non-unit to convert it anyway)")
    if off > warn_at:
        warnings.warn(msg, NormalMapWarning, stacklevel=3)
    return median


def normalmap_to_shapemap(image, *, convention="opengl", mask=None, alpha=None,
                          thickness="normal-z", allow_non_unit=False, check_convention=True,
                          tolerance=None):
    """Make a shape map from a tangent-space normal map.

    Parameters
    ----------
    image : (H, W, 3) or (H, W, 4) uint8, uint16 or float array
        The map as stored (codes, see :func:`decode_normals`). A fourth
        channel is alpha (the object's coverage) unless `alpha` is given.
    convention : {'opengl', 'directx'}
        Green up (OpenGL, Blender; docs/format.md §1) or down (DirectX, Unreal).
    mask : (H, W) array, optional
        The object's coverage in [0, 1] (wins over alpha and the border test).
    alpha : (H, W) array, optional
        Coverage from a separate alpha.
    thickness : 'normal-z', 'inflate', float or (H, W) array
        'normal-z': d = n_z of the unit normal (the paper: small at
        silhouettes); 'inflate': :func:`authoring.sketch.inflate` of the
        object's coverage (a sphere's profile on a disk); a constant in
        [0, 1]; or an image in [0, 1].
    allow_non_unit : bool
        Convert maps whose vectors are far from unit length, with a warning,
        instead of refusing them (:func:`check_unit_length`).
    check_convention : bool
        Warn (:class:`NormalMapWarning`) when the map looks like the other
        convention: its y points into the object along the outline.
    tolerance : float, optional
        Of the border test, in units of x (see :func:`background_mask`).

    Returns
    -------
    ShapeMap
        x, y: the unit normal's image-plane part; d as asked; c the coverage.
        Outside the object x = y = d = 0 (neutral), c = 0.

    Notes
    -----
    Without alpha or `mask`, the object is everything except the flat
    (0.5, 0.5, 1) or black colour connected to the border
    (:func:`background_mask`); a map with no such border (a tiling texture)
    is object everywhere.

    Examples
    --------
    >>> px = np.array([[[128, 128, 255], [255, 128, 128], [128, 128, 255]]], np.uint8)
    >>> sm = normalmap_to_shapemap(np.repeat(px, 3, axis=0))
    >>> sm.data[1]  # background, an edge-on normal facing right, background
    array([[0., 0., 0., 0.],
           [1., 0., 0., 1.],
           [0., 0., 0., 0.]], dtype=float32)
    """
    image = np.asarray(image)
    normals = decode_normals(image, convention=convention)
    shape = normals.shape[:2]
    bits = 16 if image.dtype == np.uint16 else 8
    if mask is not None:
        coverage = as_plane(mask, shape, name="mask", of="the normal map")
    elif alpha is not None:
        coverage = as_plane(alpha, shape, name="alpha", of="the normal map")
    elif image.shape[2] >= 4 and not np.all(as_float32(image[:, :, 3]) >= 1):
        coverage = as_float32(image[:, :, 3]).copy()
    else:
        background = background_mask(normals, bits=bits, tolerance=tolerance)
        coverage = (~background).view(np.uint8).astype(np.float32)
    coverage = np.clip(coverage, 0, 1).astype(np.float32)
    inside = coverage > 0.5
    if not inside.any():
        raise ShapemapError("no object found in the normal map (everything is background); "
                            "pass --mask")
    check_unit_length(normals, inside, allow_non_unit=allow_non_unit)
    length2 = normals[:, :, 0] ** 2
    length2 += normals[:, :, 1] ** 2
    length2 += normals[:, :, 2] ** 2
    zero = length2 < 1e-12
    inv = 1 / np.sqrt(np.maximum(length2, 1e-12, out=length2), out=length2)
    unit = normals * inv[:, :, None]
    unit[zero] = (0, 0, 1)  # no direction at all: facing the viewer
    if check_convention:
        votes = _convention_votes(unit, inside)
        if votes is not None and votes[0] > 0.1 and votes[1] < -0.1:
            other = "directx" if convention == "opengl" else "opengl"
            warnings.warn(f"the map looks like the {other} convention (its green points into the "
                          f"object along the outline); pass --convention {other} if the shape "
                          "comes out upside down", NormalMapWarning, stacklevel=2)
    if isinstance(thickness, str):
        if thickness not in THICKNESS:
            raise ShapemapError(f"`thickness` must be one of {', '.join(THICKNESS)}, a number or "
                                f"an image; got {thickness!r}")
        if thickness == "normal-z":
            d = np.clip(unit[:, :, 2], 0, 1)
        else:
            from ..sketch import inflate

            d = inflate(coverage if np.any((coverage > 0) & (coverage < 1)) else inside)
    else:
        d = as_level(thickness, shape, name="thickness", of="the normal map")
    out = np.empty(shape + (4,), np.float32)
    keep = coverage > 0
    np.multiply(unit[:, :, 0], keep, out=out[:, :, 0])
    np.multiply(unit[:, :, 1], keep, out=out[:, :, 1])
    np.multiply(d, keep, out=out[:, :, 2])
    out[:, :, 3] = coverage
    return ShapeMap(out)


