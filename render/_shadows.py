"""Shadows through a shape map (docs/format.md §8, issue 13): cast shadows, ambient occlusion,
and the layer's shadow on the background plane.

Heights are in layer pixels (the units of columns and rows), z towards the
viewer. The relief is the front surface z = d·L·m/2 of the Snell mode (L the
object depth, m the layer's shorter side; :func:`relief_height`), or the
height integrated from the field (:func:`render.height_from_field`), for maps
whose d is flat or missing.

Cast shadows (:func:`light_visibility`) are a visibility in [0, 1] per pixel
and light, the shadowᵢ that multiplies the light's bright weight:

- **Directional light**: a sweep. The height is resampled (bilinear) onto a
  grid turned so that the light lies towards column 0 of every row; along a
  row, with k the distance in pixels and tan θ the light's slope, a pixel is
  in shadow where max over k' < k of H(k') + k'·tan θ exceeds H(k) + k·tan θ:
  one running maximum per row, O(pixels). The result is turned back.
- **Point light**: the same sweep along rays from the light, on a polar grid
  centred under it (radial step 1 px, so every pixel between a point and the
  light is visited: the "march" has as many steps as the point is pixels
  from the light; the angular step, the cone each ray stands for, is
  1 px at the farthest point of the layer, widened so that there are at
  most 2·(h + w) rays, about 1 px at the rim of a layer whose light is
  over it). A pixel is in shadow where the running maximum of
  (H − z_light)/r over the radii before it exceeds its own. Layers over
  1 Mpx are swept at half resolution (:data:`POINT_FULL_RES`) and the
  visibility is scaled back up.
- **Soft shadows** (a light radius ρ > 0): the sweep runs for the lowest
  point of the light (a directional light: the lowest edge of a disk of
  angular radius atan ρ; a point light: ρ below its centre), keeping where the
  running maximum was taken, the occluder. The elevation a ray needs to clear
  that occluder, against the light's disk, gives the visible fraction of the
  disk ((acos s − s·√(1 − s²))/π); the penumbra is therefore as wide as the
  distance to the occluder times the light's angular size.
- Nothing leaks: points outside the layer never occlude, so a pixel whose
  path to the light leaves the layer is lit. A light below the relief's
  horizon shadows what it should: no special case.

Ambient occlusion (:func:`ambient_occlusion`) is horizon based: in 8
directions, the highest elevation of the relief seen within a radius (4
samples per direction), averaged as 1 − strength·mean(sin h⁺). It is 1 on a
flat map. Radii over 16 px are computed at half resolution.

The background shadow (:func:`background_shadow`) is the layer's coverage
cast onto the background plane D = bg_distance shorter sides behind the
layer, offset by the light's direction (a point light: scaled from under it),
blurred by the distance times the light's angular radius.
"""

import math

import cv2
import numpy as np

from ._errors import ShapemapError

#: Height excess (pixels) below which an occluder does not count (bilinear resampling noise).
BIAS = 0.05
#: Point lights over layers larger than this many pixels are swept at half resolution.
POINT_FULL_RES = 1 << 20
#: Ambient occlusion: directions and samples per direction.
AO_DIRECTIONS = 8
AO_STEPS = 4
#: A directional light lower than this (z of the unit direction) casts its background shadow this far.
_LZ_MIN = 0.05
#: Softness floor of the background shadow (σ, pixels), so its edge is never aliased.
_BG_SIGMA_MIN = 0.7
_FAR = np.float32(-1e30)


def relief_height(d, c, *, object_depth, m):
    """The front surface z = d·L·m/2 (pixels) where c > 0, else 0.

    Examples
    --------
    >>> relief_height(np.array([[1.0, 0.5]], np.float32), np.array([[1.0, 0.0]], np.float32), object_depth=1, m=10)
    array([[5., 0.]], dtype=float32)
    """
    d = np.asarray(d, np.float32)
    return np.where(np.asarray(c) > 0, d * np.float32(object_depth * m / 2), np.float32(0)).astype(np.float32)


def _disk_above(s):
    """The fraction of a unit disk above the chord at height s (1 for s ≤ −1, 0 for s ≥ 1)."""
    s = np.clip(s, -1, 1)
    return ((np.arccos(s) - s * np.sqrt(1 - s * s)) / np.float32(np.pi)).astype(np.float32)


def _check_height(height):
    height = np.asarray(height, np.float32)
    if height.ndim != 2 or 0 in height.shape:
        raise ShapemapError(f"`height` must be an (h, w) array; got shape {height.shape}")
    if not np.isfinite(height).all():
        raise ShapemapError("`height` contains NaN or infinite values")
    return height


def directional_visibility(height, direction, *, radius=0.0, bias=BIAS):
    """Cast shadows of a height field from a directional light, by a sweep.

    Parameters
    ----------
    height : (h, w) float32
        Pixels, z towards the viewer.
    direction : (3,) float
        Towards the light: x right, y up, z to the viewer.
    radius : float, default 0
        The light's radius at unit distance: the light is a disk of angular
        radius atan(radius) (0: hard shadows).
    bias : float
        Occluders must rise this many pixels above the ray.

    Returns
    -------
    visibility : (h, w) float32 in [0, 1]
        1 lit, 0 in full shadow.

    Examples
    --------
    >>> h = np.zeros((5, 9), np.float32); h[:, 4] = 3      # a wall 3 px high
    >>> v = directional_visibility(h, (1, 0, 1))           # light from the right, 45°
    >>> v[2].tolist()                                      # 2 px of shadow; at 3 px the ray grazes it
    [1.0, 1.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    """
    height = _check_height(height)
    lx, ly, lz = (float(v) for v in direction)
    norm = math.sqrt(lx * lx + ly * ly + lz * lz)
    if norm == 0:
        raise ShapemapError("a light direction must not be (0, 0, 0)")
    flat = math.hypot(lx, ly)
    h, w = height.shape
    if flat < 1e-6 * norm:  # straight overhead: nothing casts a shadow
        return np.ones((h, w), np.float32)
    theta = math.atan2(lz, flat)
    alpha = math.atan(max(0.0, float(radius)))
    slope = math.tan(max(theta - alpha, -1.55)) if alpha > 0 else math.tan(theta)
    # the sweep runs down the columns of a turned grid: k (rows) away from the light, s across
    ac, ar = -lx / flat, ly / flat  # away from the light in (col, row); rows grow downwards, y up
    pc, pr = -ar, ac
    K = int(math.ceil(abs(w * ac) + abs(h * ar))) + 4
    S = int(math.ceil(abs(w * pc) + abs(h * pr))) + 4
    cx, cy = (w - 1) / 2, (h - 1) / 2
    kc, sc = (K - 1) / 2, (S - 1) / 2
    # whole-pixel offsets, so that a light along an axis resamples nothing
    tx, ty = round(cx - kc * ac - sc * pc), round(cy - kc * ar - sc * pr)
    to_src = np.array([[pc, ac, tx], [pr, ar, ty]], np.float64)  # (s, k) -> (col, row)
    # G = H + k·slope, built on the layer (k is affine in col and row), then turned
    g = height + (np.float32(slope * ac) * (np.arange(w, dtype=np.float32) - np.float32(tx)))[None, :]
    g += (np.float32(slope * ar) * (np.arange(h, dtype=np.float32) - np.float32(ty)))[:, None]
    padded, mask = _padded(g)
    shifted = to_src + [[0, 0, _PAD], [0, 0, _PAD]]
    rot = cv2.warpAffine(padded, shifted, (S, K), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                         borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    inside = cv2.warpAffine(mask, shifted, (S, K), flags=cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP,
                            borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    vis, track = _sweep(rot, inside, bias, track=alpha > 0)
    if track is not None:
        kk, ss, excess, dist = track
        need = np.float32(slope) + excess / dist  # the slope that clears the occluder
        vis = np.ones(rot.shape, np.float32)
        vis[kk, ss] = _disk_above((np.arctan(need) - np.float32(theta)) / np.float32(alpha))
    out = cv2.warpAffine(vis, to_src, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                         borderValue=255 if vis.dtype == np.uint8 else 1)
    return out if out.dtype == np.float32 else out.astype(np.float32) * np.float32(1 / 255)


_PAD = 2


def _padded(a):
    """`a` with a border of :data:`_PAD` edge pixels, and a uint8 mask of the original (255).

    Resampled with a constant border (OpenCV's replicate border is 10x slower),
    the edge pixels still interpolate against their own values.
    """
    padded = cv2.copyMakeBorder(a, _PAD, _PAD, _PAD, _PAD, cv2.BORDER_REPLICATE)
    mask = np.zeros(padded.shape, np.uint8)
    mask[_PAD:-_PAD, _PAD:-_PAD] = 255
    return padded, mask


def _running_max(a):
    """The running maximum down the rows of `a`, in place.

    Row by row: each step is one vectorised maximum of two rows, 5x quicker
    than ``np.maximum.accumulate`` along either axis (measured at 2200x1820).
    """
    for i in range(1, a.shape[0]):
        np.maximum(a[i - 1], a[i], out=a[i])
    return a


def _sweep(g, inside, bias, *, lift=None, track=False):
    """The running-maximum test down the columns of `g` (see the module docstring).

    Samples outside the layer (`inside` = 0) never occlude and are lit.
    `lift` (n, 1), if given, turns the excess of `g` into pixels for the bias
    test (point lights). Returns ``lit`` (uint8, 255 = lit) and, with
    `track`, the shadowed samples' (rows, columns, excess of g over them,
    distance in samples to their occluder).
    """
    np.copyto(g, _FAR, where=inside == 0)
    run = _running_max(g.copy())
    excess = np.empty_like(g)
    excess[0] = _FAR
    cv2.subtract(run[:-1], g[1:], dst=excess[1:])
    lit = cv2.compare(excess if lift is None else excess * lift, float(bias), cv2.CMP_LE)
    cv2.max(lit, cv2.bitwise_not(inside), dst=lit)
    if not track:
        return lit, None
    # where the running maximum was last taken: the occluder of each pixel, tracked only in
    # the columns that hold shadow and down to its last row (the occluders lie before it)
    c0, r0, bw, bh = cv2.boundingRect(cv2.compare(lit, 0, cv2.CMP_EQ))
    if bw == 0:
        empty = np.zeros(0, np.intp)
        return lit, (empty, empty, np.zeros(0, np.float32), np.ones(0, np.float32))
    part = (slice(0, r0 + bh), slice(c0, c0 + bw))
    # row numbers in 16 bits where they fit: half the bytes for the running maximum to move
    index = np.int16 if r0 + bh <= np.iinfo(np.int16).max else np.int32
    k = np.arange(r0 + bh, dtype=index)[:, None]
    where = _running_max(np.where(g[part] >= run[part], k, index(0)))
    kk, ss = np.nonzero(lit[r0:r0 + bh, c0:c0 + bw] == 0)
    kk += r0
    dist = (kk - where[kk - 1, ss]).astype(np.float32)
    ss += c0
    return lit, (kk, ss, excess[kk, ss], np.maximum(dist, 1))


def point_visibility(height, position, *, radius=0.0, bias=BIAS):
    """Cast shadows of a height field from a point light, by a sweep along rays from it.

    Parameters
    ----------
    height : (h, w) float32
        Pixels.
    position : (col, row, z)
        The light in the layer's pixel coordinates (pixel (i, j)'s centre is
        col = j, row = i) and its height in pixels above z = 0.
    radius : float, default 0
        The light's radius in pixels (a sphere; 0: hard shadows).

    Returns
    -------
    visibility : (h, w) float32 in [0, 1]

    Examples
    --------
    >>> h = np.zeros((5, 9), np.float32); h[:, 4] = 3
    >>> v = point_visibility(h, (8, 2, 4))        # over the right edge, 4 px up
    >>> v[2].round(2).tolist()
    [0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    """
    height = _check_height(height)
    lc, lr, lz = (float(v) for v in position)
    rho = max(0.0, float(radius))
    h, w = height.shape
    if h * w > POINT_FULL_RES:  # half resolution: a quarter of the rays and radii
        half = cv2.resize(height, ((w + 1) // 2, (h + 1) // 2), interpolation=cv2.INTER_AREA) / np.float32(2)
        vis = point_visibility(half, ((lc - 0.5) / 2, (lr - 0.5) / 2, lz / 2), radius=rho / 2, bias=bias / 2)
        return cv2.resize(vis, (w, h), interpolation=cv2.INTER_LINEAR)
    corners = np.array([[-0.5, -0.5], [w - 0.5, -0.5], [-0.5, h - 0.5], [w - 0.5, h - 0.5]])
    rel = corners - [lc, lr]
    r_max = float(np.hypot(rel[:, 0], rel[:, 1]).max()) + 1
    above = -0.5 <= lc <= w - 0.5 and -0.5 <= lr <= h - 0.5
    if above:
        phi0, span, r_min = -math.pi, 2 * math.pi, 0.0
    else:
        centre = math.atan2((h - 1) / 2 - lr, (w - 1) / 2 - lc)
        rel_ang = np.angle(np.exp(1j * (np.arctan2(rel[:, 1], rel[:, 0]) - centre)))
        phi0, span = centre + rel_ang.min(), float(np.ptp(rel_ang))
        nc = min(max(lc, -0.5), w - 0.5)
        nr = min(max(lr, -0.5), h - 0.5)
        r_min = max(0.0, math.hypot(nc - lc, nr - lr) - 1)
    # Polar grid: columns are rays (angle), rows radii (1 px steps). Angular step: 1 px at
    # the farthest point, but at most 2·(h + w) rays (about one per pixel of the layer's rim).
    n_r = int(math.ceil(r_max - r_min)) + 2
    n_a = max(8, min(int(math.ceil(span * r_max)), 2 * (h + w)))
    d_phi = span / n_a
    phis = phi0 + (np.arange(n_a, dtype=np.float64) + 0.5) * d_phi
    r0 = math.floor(r_min)
    radii = r0 + np.arange(n_r, dtype=np.float64)
    cos_p, sin_p = np.cos(phis)[None, :], np.sin(phis)[None, :]
    map_c = (lc + radii[:, None] * cos_p).astype(np.float32)
    map_r = (lr + radii[:, None] * sin_p).astype(np.float32)
    padded, mask = _padded(height)
    map_c += np.float32(_PAD)
    map_r += np.float32(_PAD)
    polar = cv2.remap(padded, map_c, map_r, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    inside = cv2.remap(mask, map_c, map_r, cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    inv_r = (1 / np.maximum(radii, 0.5)).astype(np.float32)[:, None]
    g = cv2.multiply(cv2.subtract(polar, float(lz - rho)), np.broadcast_to(inv_r, polar.shape).copy())
    r_row = np.maximum(radii, 0.5).astype(np.float32)[:, None]
    vis, track = _sweep(g, inside, bias, lift=r_row, track=rho > 0)
    if track is not None:
        # the ray from the point (r_p) over its occluder (r_b) meets the light's axis at
        # z_need = z_low + r_p·r_b·excess/(r_p − r_b), excess in g = (H − z_low)/r
        kk, aa, excess, dist = track
        r_p = r_row[kk, 0]
        r_b = np.maximum(r_p - dist, np.float32(0.5))
        z_need = np.float32(lz - rho) + r_p * r_b * excess / dist
        vis = np.ones(g.shape, np.float32)  # outside: lit
        vis[kk, aa] = _disk_above((z_need - np.float32(lz)) / np.float32(rho))
    # back to the layer: each pixel's angle and radius on the polar grid
    jj = np.arange(w, dtype=np.float32)[None, :] - np.float32(lc)
    ii = np.arange(h, dtype=np.float32)[:, None] - np.float32(lr)
    ang = cv2.phase(np.broadcast_to(jj, (h, w)).copy(), np.broadcast_to(ii, (h, w)).copy())  # [0, 2π)
    ang -= np.float32(phi0)
    if above:
        ang = np.mod(ang, np.float32(2 * math.pi))
        vis = np.hstack([vis[:, -1:], vis, vis[:, :1]])  # the seam at ±π
        col = ang / np.float32(d_phi) + np.float32(0.5)
    else:
        ang = np.mod(ang + np.float32(math.pi), np.float32(2 * math.pi)) - np.float32(math.pi)
        col = ang / np.float32(d_phi) - np.float32(0.5)
    row = cv2.magnitude(np.broadcast_to(jj, (h, w)).copy(), np.broadcast_to(ii, (h, w)).copy()) - np.float32(r0)
    out = cv2.remap(vis, col, row, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                    borderValue=255 if vis.dtype == np.uint8 else 1)
    return out if out.dtype == np.float32 else out.astype(np.float32) * np.float32(1 / 255)


def light_visibility(height, light, *, at, layer_hw):
    """The visibility of `light` (a :class:`render.Light`) over a layer's height (pixels).

    `at` is the layer's placement and `layer_hw` its (h, w); the light's
    radius is in layer shorter sides (docs/format.md §8).
    """
    h, w = layer_hw
    m = min(h, w)
    if light.kind == "directional":
        return directional_visibility(height, light.unit_direction(), radius=light.radius)
    x, y, z = light.position(at, layer_hw)
    return point_visibility(height, (x * m - 0.5, h - y * m - 0.5, z * m), radius=light.radius * m)


def ambient_occlusion(height, *, radius, strength=1.0, directions=AO_DIRECTIONS, steps=AO_STEPS):
    """Horizon-based ambient occlusion of a height field, a multiplier in [0, 1].

    Parameters
    ----------
    height : (h, w) float32
        Pixels.
    radius : float
        How far (pixels) the horizon is searched.
    strength : float, default 1
        AO = 1 − strength·mean over directions of sin(h⁺), h⁺ the horizon's
        elevation (0 when it lies below the pixel).

    Returns
    -------
    ao : (h, w) float32 in [0, 1]
        1 on a flat map.

    Examples
    --------
    >>> ambient_occlusion(np.zeros((4, 4), np.float32), radius=2).min()
    np.float32(1.0)
    """
    height = _check_height(height)
    if not (math.isfinite(radius) and radius >= 0):
        raise ShapemapError(f"`ao_radius` must be a non-negative number; got {radius!r}")
    h, w = height.shape
    if radius < 1 or strength == 0:
        return np.ones((h, w), np.float32)
    scale = 1
    if radius > 16:  # occlusion is smooth: work at half resolution
        scale = 2
        small = cv2.resize(height, ((w + 1) // 2, (h + 1) // 2), interpolation=cv2.INTER_AREA) / np.float32(2)
    else:
        small = height
    sh, sw = small.shape
    rad = radius / scale
    pad = int(math.ceil(rad)) + 1
    padded = cv2.copyMakeBorder(small, pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=float(_FAR))
    total = np.zeros((sh, sw), np.float32)
    for k in range(directions):
        ang = 2 * math.pi * (k + 0.5) / directions
        best = np.zeros((sh, sw), np.float32)
        for s in range(1, steps + 1):
            t = rad * s / steps
            dc, dr = int(round(t * math.cos(ang))), int(round(-t * math.sin(ang)))
            dist = math.hypot(dc, dr)
            if dist == 0:
                continue
            view = padded[pad + dr:pad + dr + sh, pad + dc:pad + dc + sw]
            rise = cv2.subtract(view, small)
            cv2.max(best, cv2.multiply(rise, float(1 / dist)), dst=best)
        # sin(atan(t)) = t / sqrt(1 + t²)
        total += best / np.sqrt(1 + best * best)
    ao = 1 - np.float32(strength / directions) * total
    np.clip(ao, 0, 1, out=ao)
    if scale != 1:
        ao = cv2.resize(ao, (w, h), interpolation=cv2.INTER_LINEAR)
    return ao


def background_shadow(coverage, light, *, at, bg_shape, bg_distance, m=None):
    """The layer's coverage cast by `light` onto the background plane, in background pixels.

    Parameters
    ----------
    coverage : (h, w) float32
        The layer's c.
    light : render.Light
    at : (int, int)
        The layer's placement (x0, y0) on the background.
    bg_shape : (H, W)
    bg_distance : float
        The plane's distance behind the layer, layer shorter sides.
    m : int, optional
        The layer's shorter side (default min(h, w)).

    Returns
    -------
    shadow : (H, W) float32 in [0, 1]
        1 where the background is fully in the layer's shadow. A point light
        at or below the layer plane casts none.

    Examples
    --------
    >>> from shapemaps.render import Light
    >>> c = np.zeros((4, 4), np.float32); c[1:3, 1:3] = 1
    >>> s = background_shadow(c, Light(kind="dir", direction=(1, 0, 1)), at=(0, 0), bg_shape=(4, 8), bg_distance=0.5)
    >>> int(s[1].argmax())                             # moved 2 px away from the light (to the left)
    0
    """
    c = np.asarray(coverage, np.float32)
    h, w = c.shape
    m = min(h, w) if m is None else m
    H, W = bg_shape
    D = float(bg_distance) * m
    x0, y0 = at
    if light.kind == "directional":
        lx, ly, lz = light.unit_direction()
        lz = max(lz, _LZ_MIN)
        shift_c, shift_r = -lx / lz * D, ly / lz * D
        affine = np.array([[1, 0, x0 + shift_c], [0, 1, y0 + shift_r]], np.float64)
        sigma = D * light.radius / max(lz, _LZ_MIN)
    else:
        zl = light.height * m
        if zl <= 0:
            return np.zeros((H, W), np.float32)
        k = (zl + D) / zl
        lc, lr = light.at  # the light's pixel centre, in pixel-index coordinates like the layer's
        # layer pixel (j, i) sits at background (j + x0, i + y0); scaled by k about the light
        affine = np.array([[k, 0, (1 - k) * lc + k * x0], [0, k, (1 - k) * lr + k * y0]], np.float64)
        sigma = light.radius * m * D / zl
    out = cv2.warpAffine(c, affine, (W, H), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    sigma = max(float(sigma), _BG_SIGMA_MIN)
    out = cv2.GaussianBlur(out, (0, 0), sigma, borderType=cv2.BORDER_CONSTANT)
    return np.clip(out, 0, 1)


# -- the renderer's side: parameters, caches, the hook of docs/format.md §8 ---------------------------

#: Where shadows take their heights: the relief d·L·m/2, or the field integrated.
SHADOW_HEIGHTS = ("thickness", "field")
#: The shadow parameters of :data:`render.DEFAULTS` and their defaults.
SHADOW_DEFAULTS = {
    "shadows": False,          # cast shadows from each light (shadowᵢ of docs/format.md §8)
    "light_radius": 0.0,       # soft shadows: light radius (shorter sides) for lights without their own
    "shadow_height": "thickness",
    "ao": 0.0,                 # ambient occlusion strength (0: off), a multiplier of the bright weight
    "ao_radius": 0.05,         # its reach, layer shorter sides
    "bg_shadow": 0.0,          # opacity of the layer's shadow on the background plane (0: off)
}
#: Ranges (low, high, low end open) for render.RANGES.
SHADOW_RANGES = {
    "light_radius": (0.0, 1e4, False),
    "ao": (0.0, 1.0, False),
    "ao_radius": (0.0, 10.0, False),
    "bg_shadow": (0.0, 1.0, False),
}


def _height_key(p):
    return ("field", p["w"]) if p["shadow_height"] == "field" else ("thickness", p["object_depth"])


def layer_height(shape, p):
    """The height (pixels) shadows and AO use over the whole layer, per ``shadow_height``."""
    m = min(shape.shape)
    if p["shadow_height"] == "field":
        from ._heights import height_from_field

        return height_from_field(shape, w=p["w"])[0]
    return relief_height(shape.d, shape.c, object_depth=p["object_depth"], m=m)


def _light_radius(light, p):
    return light.radius if light.radius > 0 else p["light_radius"]


def _ao_key(p):
    return (p["ao"], p["ao_radius"]) if p["ao"] > 0 else None


def _light_key(light, p):
    """What light i's visibility depends on (its colour and intensity do not count), or None."""
    if not p["shadows"]:
        return None
    return (light.kind, light.at, light.height, light.direction, _light_radius(light, p),
            p["at"] if light.kind == "point" else None)


def layer_multipliers(comp, lay, p):
    """Per light, shadowᵢ·AO over the whole layer (h, w), cached in the Compositor; or None."""
    lights = p["lights"]
    if not lights or not (p["shadows"] or p["ao"] > 0):
        return None
    return [_layer_multiplier(comp, lay, p, i, light) for i, light in enumerate(lights)]


def _layer_multiplier(comp, lay, p, i, light):
    """Light i's shadowᵢ·AO over the whole layer (its visibility and AO from the cache), or None."""
    hkey = _height_key(p)
    height = comp._cached("shadow-height", hkey, lambda: layer_height(comp.shape, p))
    ao = None
    if p["ao"] > 0:
        ao = comp._cached("ao", (hkey,) + _ao_key(p),
                          lambda: ambient_occlusion(height, radius=p["ao_radius"] * lay.m, strength=p["ao"]))
    if not p["shadows"]:
        return ao
    lit = _with_radius(light, _light_radius(light, p))
    vis = comp._cached(f"shadow-{i}", (hkey,) + _light_key(light, p),
                       lambda: light_visibility(height, lit, at=p["at"], layer_hw=lay.hw))
    return vis if ao is None else vis * ao


def _with_radius(light, radius):
    """`light` with its radius set (dataclasses.replace; Light is frozen)."""
    import dataclasses

    return light if light.radius == radius else dataclasses.replace(light, radius=radius)


def light_multipliers(comp, lay, p, inputs):
    """The hook of docs/format.md §8: shadowᵢ·AO per light over the shading region, and a key per light.

    Returns (None, None) when neither shadows nor AO are on. Each light's
    multiplier is cached under its own key (the height's source, AO, the
    region and what moves that light), so moving one light recomputes that
    light's visibility and crop alone; moving `a` (or anything else that is
    not a light, the placement, the height's source or these parameters)
    reuses every array.
    """
    lights = p["lights"]
    if not lights or not (p["shadows"] or p["ao"] > 0):
        return None, None
    common = (_height_key(p), _ao_key(p), p["at"], p["tile"], tuple((sl.start, sl.stop) for sl in inputs.region))
    keys = tuple(common + (_light_key(light, p),) for light in lights)

    def crop(i):
        a = _layer_multiplier(comp, lay, p, i, lights[i])
        if a is None:
            return None
        rows, cols = lay._indices(inputs.region)
        return np.ascontiguousarray(a[rows[:, None], cols[None, :]])

    out = [comp._cached(f"light-multiplier-{i}", key, lambda i=i: crop(i)) for i, key in enumerate(keys)]
    return out, keys


def background_factor(comp, lay, p):
    """1 − opacity·(the lights' weighted shadow of the layer on the background plane), (H, W, 3); or None.

    Each light casts :func:`background_shadow`; they are averaged with weights
    intensity·mean(colour), so a region shadowed from one of two equal lights
    darkens by half the opacity.
    """
    lights = p["lights"]
    if not lights or p["bg_shadow"] <= 0:
        return None
    key = (lights, p["at"], p["tile"], p["bg_distance"], p["bg_shadow"], p["light_radius"])

    def build():
        H, W = comp.background.shape[:2]
        total = np.zeros((H, W), np.float32)
        weights = 0.0
        c = comp.shape.c
        for light in lights:
            wgt = light.intensity * float(np.mean(light.colour))
            if wgt <= 0:
                continue
            lit = _with_radius(light, _light_radius(light, p))
            total += np.float32(wgt) * background_shadow(c, lit, at=p["at"], bg_shape=(H, W),
                                                         bg_distance=p["bg_distance"], m=lay.m)
            weights += wgt
        if weights <= 0:
            return None
        factor = 1 - np.float32(p["bg_shadow"] / weights) * total
        return cv2.merge([factor, factor, factor])  # (H, W, 3), for cv2.multiply

    return comp._cached("bg-shadow", key, build)


def shadowed_background(comp, p, bg, factor):
    """`bg` times `factor` (:func:`background_factor`), cached with it; with `factor`
    None, `bg` (a shadowed linear background) back in sRGB, cached too."""
    key = (p["lights"], p["at"], p["tile"], p["bg_distance"], p["bg_shadow"], p["light_radius"], p["linear"])
    if factor is None:
        from ._color import linear_to_srgb

        return comp._cached("bg-shadowed-srgb", key, lambda: linear_to_srgb(bg))
    return comp._cached("bg-shadowed", key, lambda: cv2.multiply(bg, factor))


def shadow_passes(comp, lay, p, size):
    """The ``shadow`` pass (the lights' intensity-weighted visibility, 1 lit) and ``ao``, (H, W)."""
    out = {}
    if not p["lights"] or lay.box is None:
        return out
    if p["shadows"]:
        q = {**p, "ao": 0.0}
        per = layer_multipliers(comp, lay, q)
        weights = [light.intensity * float(np.mean(light.colour)) for light in p["lights"]]
        total = sum(weights) or 1.0
        vis = sum(np.float32(wt / total) * v for wt, v in zip(weights, per))
        out["shadow"] = np.ones(size, np.float32)
        out["shadow"][lay.box] = lay.crop_box(vis)
    if p["ao"] > 0:
        q = {**p, "shadows": False}
        ao = layer_multipliers(comp, lay, q)[0]
        out["ao"] = np.ones(size, np.float32)
        out["ao"][lay.box] = lay.crop_box(ao)
    return out
