"""Physical refraction through a shape map (issue 8): Snell's law at both surfaces.

The paper's refraction T = uv − a·d·s·(x, y) is linear for artistic control.
This module is the second, physical mode: the eye ray refracts into the
object at the front normal, travels through it, refracts out of its back and
goes on to a background plane behind the layer.

Geometry (pixels; x right, y up, z towards the viewer; the layer's middle is
z = 0; m is the layer's shorter side)

- Front surface at z = +d·L·m/2, the normal n of docs/format.md §3 (flattening w).
- ``back='mirror'`` (default): the object is taken as symmetric about the
  layer's mid-plane, so its back surface is z = −d·L·m/2 with the front
  normal mirrored, (n_x, n_y, −n_z), at the exit point. This is exact for a
  ball and for any body of revolution whose axis lies in the image plane.
  The exit point is found by marching the refracted ray against the
  thickness map (see :func:`snell_lookup` for the method and its accuracy).
- ``back='flat'``: the back is the plane z = −L·m/2 with normal (0, 0, −1)
  and the front is at z = (d − 1/2)·L·m (thickness d·L·m as before); the exit
  point is found in closed form.
- The background plane is at z = −D·m.

Rules where the physics has no finite answer

- d = 0 (or c = 0): no material; the ray passes straight through, unshifted,
  with transmission 1.
- Total internal reflection (TIR) on the way out (or on the way in, for
  η < 1): no light is transmitted; the pixel is flagged in the TIR mask, its
  transmission weight is 0 (so the compositor shows the reflected
  environment there, f = 1), and its sample position is where the ray would
  have gone had it continued undeviated (finite, never NaN).
- The exit ray's |E_z| is clamped from below at :data:`EZ_MIN`, so a grazing
  exit lands at most (depth to the plane)/EZ_MIN away instead of at infinity;
  a background plane in front of the exit point is met at the exit point.
"""

import math

import cv2
import numpy as np

from ._errors import ShapemapError

OPTICS_MODES = ("artistic", "snell")
BACK_MODES = ("mirror", "flat")
MARCH_METHODS = ("fixed-point", "march")
#: Floor of |E_z| for the ray that leaves the object (grazing exits).
EZ_MIN = 0.05
#: Floor of |T_z| for the ray inside the object.
TZ_MIN = 1e-3
#: Default number of lookups of the thickness map per method.
DEFAULT_STEPS = {"fixed-point": 7, "march": 48}
#: ... and with a back map: a torus knot's tube rims (the back's steepest slopes) need 10
#: fixed-point iterations for p90 <= 2 px at 512² (8: 2.02, 10: 1.75, 16: 1.63 px; docs/snell.md).
DEFAULT_STEPS_TWO_SIDED = {"fixed-point": 10, "march": 64}


def schlick(cos, ior):
    """Schlick's reflectance R₀ + (1 − R₀)(1 − cos θ)⁵, R₀ = ((η − 1)/(η + 1))².

    `cos` is the cosine on the optically thinner side of the interface.

    Examples
    --------
    >>> schlick(np.array([1.0, 0.0], np.float32), 1.5)
    array([0.04, 1.  ], dtype=float32)
    """
    r0 = np.float32(((ior - 1) / (ior + 1)) ** 2)
    c = np.clip(1 - np.asarray(cos, np.float32), 0, 1)
    c2 = c * c
    return r0 + np.float32(1 - r0) * (c2 * c2 * c)


def _normal(x, y, w):
    """docs/format.md §3: normalize(w·x, w·y, sqrt(max(0, 1 − w²(x² + y²)))), and n_x² + n_y² (= 1 − n_z²)."""
    wx, wy = (x, y) if w == 1 else (np.float32(w) * x, np.float32(w) * y)
    r2 = wx * wx + wy * wy
    if r2.max(initial=0) <= 1:  # the usual case: already a unit vector
        return wx, wy, np.sqrt(1 - r2), r2
    nz = np.sqrt(np.maximum(0, 1 - r2))
    inv = 1 / np.maximum(1, np.sqrt(r2))
    return wx * inv, wy * inv, nz * inv, np.minimum(r2, 1)


def _lookup(image, cols, rows):
    """Bilinear lookup, zero outside (OpenCV remap: positions on a 1/32-pixel grid)."""
    out = cv2.remap(image, cols, rows, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    return out


def _check(ior, object_depth, bg_distance, w, back, method):
    for name, value in (("ior", ior), ("object_depth", object_depth), ("bg_distance", bg_distance), ("w", w)):
        if not (np.isscalar(value) and math.isfinite(value)):
            raise ShapemapError(f"`{name}` must be a finite number; got {value!r}")
    if ior <= 0:
        raise ShapemapError(f"`ior` must be positive; got {ior:g}")
    if object_depth < 0:
        raise ShapemapError(f"`object_depth` must not be negative; got {object_depth:g}")
    if bg_distance < 0:
        raise ShapemapError(f"`bg_distance` must not be negative; got {bg_distance:g}")
    if not 0 < w <= 1:
        raise ShapemapError(f"`w` must lie in (0, 1]; got {w:g}")
    if back not in BACK_MODES:
        raise ShapemapError(f"`back` must be one of {', '.join(BACK_MODES)}; got {back!r}")
    if method not in MARCH_METHODS:
        raise ShapemapError(f"`method` must be one of {', '.join(MARCH_METHODS)}; got {method!r}")


def snell_lookup(x, y, d, c=None, *, ior, object_depth=1.0, bg_distance=1.0, m=None, w=0.5,
                 back="mirror", back_map=None, cols=None, rows=None, method="fixed-point", steps=None,
                 _prepared=None):
    """Where each pixel's eye ray meets the background, by Snell's law at both surfaces.

    Parameters
    ----------
    x, y, d : (h, w) float32
        The shape map's fields over the region (the coverage box), docs/format.md §2.
    c : (h, w) float32, optional
        Coverage; where c = 0 there is no material (default: d > 0 is covered).
    ior : float
        Index of refraction η of the object (the surroundings have 1).
    object_depth : float, default 1
        L: the thickness d = 1 is L layer shorter sides.
    bg_distance : float, default 1
        D: the background plane is D layer shorter sides behind the layer's middle.
    m : float, optional
        The layer's shorter side in pixels (default: min(h, w) of the arrays).
    w : float, default 0.5
        Normal flattening of docs/format.md §3, in (0, 1]; w = 1 when (x, y) are true normals.
    back : {'mirror', 'flat'}
        The back surface: the front mirrored about the mid-plane, or a plane.
        Ignored with `back_map`.
    back_map : BackMap or (h, w, 4) float32, optional
        The object's back (render.BackMap: back normal x, y, front and back
        depth in layer shorter sides from the layer plane), over the same
        pixels: the ray enters at the front depth and leaves where it crosses
        the back depth, through the back normal (two-sided mode). `object_depth`
        then plays no part in the path; material is where both maps have it.
    cols, rows : (h, w) float32, optional
        Background pixel of each array pixel (default: the array indices).
    method : {'fixed-point', 'march'}
        How the crossing of the back surface is found (``back='mirror'``).
    steps : int, optional
        Lookups of the thickness map: fixed-point iterations (default 7; 10
        with a back map) or uniform march steps (default 48; 64 with a back
        map; then one secant refinement).

    Returns
    -------
    cols, rows : (h, w) float32
        Background sample positions, pixels (rows grow downwards).
    weight : (h, w) float32 in [0, 1]
        Transmission (1 − F_in)(1 − F_out), Schlick's approximation for η;
        1 where there is no material, 0 under total internal reflection.
    tir : (h, w) bool
        Total internal reflection (the ray does not leave, or does not enter).

    Notes
    -----
    With h = d·L·m/2 and the refracted ray p(s) = p₀ + s·q at depth
    z = h₀ − s (s: depth travelled below the front point, q: lateral pixels
    per pixel of depth), the back surface z = −h(p) is crossed where
    s = h₀ + h(p(s)).

    - ``'fixed-point'`` iterates s ← h₀ + h(p(s)) from the straight chord
      s₀ = 2h₀, one bilinear lookup of h per iteration. It contracts where
      |∇h·q| < 1: everywhere but where the ray meets the far side of the
      object steeply (the rim of a ball), where it oscillates inwards.
    - ``'march'`` takes `steps` equal steps of s from 0 to h₀ + max h (below
      which the ray is out of the object), keeps the first sign change of
      f(s) = h₀ + h(p(s)) − s and refines it by one secant step.

    With a back map, h₀ is the front depth at the entry pixel and h(p) is
    minus the back depth (pixels; extended beyond the object by its nearest
    covered pixel, so the rim's lookups see the rim's depth), and the
    iteration starts from the straight chord through the entry pixel's own
    back. Without one, the symmetric path is computed exactly as before.

    Measured on the exact glass ball (256², η = 1.5, D = 3; docs/snell.md),
    median / 90th-percentile error of the background coordinate:
    fixed-point 0.003 / 0.067 px with 7 or 8 lookups (0.005 / 0.71 with 4); the
    march 0.062 / 1.7 px with 8, 0.005 / 0.20 px with 64. Fixed-point with
    7 iterations (the fewest with no ray wrongly trapped at the rim) is
    the default.

    Examples
    --------
    >>> n = 5
    >>> x = np.zeros((n, n), np.float32); y = x.copy(); d = np.full((n, n), 0.5, np.float32)
    >>> cols, rows, weight, tir = snell_lookup(x, y, d, ior=1.5)
    >>> float(np.abs(cols - np.arange(n)).max()), round(float(weight[0, 0]), 4), bool(tir.any())
    (0.0, 0.9216, False)
    """
    _check(ior, object_depth, bg_distance, w, back, method)
    x = np.asarray(x, np.float32)
    y = np.asarray(y, np.float32)
    d = np.asarray(d, np.float32)
    if x.shape != y.shape or x.shape != d.shape or x.ndim != 2:
        raise ShapemapError("`x`, `y` and `d` must be (h, w) arrays of one shape")
    h_, w_ = d.shape
    if m is None:
        m = min(h_, w_)
    if steps is None:
        steps = (DEFAULT_STEPS if back_map is None else DEFAULT_STEPS_TWO_SIDED)[method]
    if cols is None:
        cols = np.broadcast_to(np.arange(w_, dtype=np.float32)[None, :], d.shape)
    if rows is None:
        rows = np.broadcast_to(np.arange(h_, dtype=np.float32)[:, None], d.shape)
    out_c = np.array(cols, np.float32)
    out_r = np.array(rows, np.float32)
    if ior == 1 or (object_depth == 0 and back_map is None):  # no interface (Schlick would still reflect at grazing angles)
        return out_c, out_r, np.ones(d.shape, np.float32), np.zeros(d.shape, bool)
    if back_map is not None:
        prep = _prepare_two_sided(x, y, d, c, back_map, m) if _prepared is None else _prepared
        return _lookup_bands(prep, out_c, out_r, dict(
            eta=float(ior), half=0.0, plane=float(bg_distance * m), w=float(w), back="map", method=method,
            steps=int(steps), hmax=prep["gmax"], hmap=prep["gmap"], xyc=prep["xyc"]), prep["front"])
    prep = _prepare(x, y, d, c) if _prepared is None else _prepared
    half = object_depth * m / 2
    hmap = prep["dcov"] * np.float32(half)  # half thickness, pixels
    optics = dict(eta=float(ior), half=float(half), plane=float(bg_distance * m), w=float(w), back=back,
                  method=method, steps=int(steps), hmax=prep["dmax"] * half, hmap=hmap,
                  xyc=prep["xyc"] if back == "mirror" else None)
    return _lookup_bands(prep, out_c, out_r, optics, hmap)


def _lookup_bands(prep, out_c, out_r, optics, h0):
    """Trace every row band (see :func:`snell_lookup`); h0 is the front's height above the layer plane."""
    covered, cov, xm, ym = prep["covered"], prep["cov"], prep["xm"], prep["ym"]
    h_, w_ = cov.shape
    weight = np.ones(cov.shape, np.float32)
    tir = np.zeros(cov.shape, bool)
    # Row bands of 64K pixels keep the ~60 temporaries of a pixel's path in the CPU cache (1.5-2x faster
    # at 1080p), each cut to its covered columns.
    band = max(1, _BAND_PIXELS // w_)
    for r0 in range(0, h_, band):
        r1 = min(h_, r0 + band)
        span = np.flatnonzero(covered[r0:r1].any(axis=0))
        if span.size == 0:
            continue
        sl = (slice(r0, r1), slice(span[0], span[-1] + 1))
        h_init = optics["hmap"][sl] if optics["back"] == "map" else None
        dc, dr, weight[sl], tir[sl] = _trace(xm[sl], ym[sl], h0[sl], cov[sl], r0, span[0], h_init=h_init, **optics)
        out_c[sl] += dc
        out_r[sl] += dr
    return out_c, out_r, weight, tir


_BAND_PIXELS = 65536


def _prepare(x, y, d, c=None):
    """What :func:`snell_lookup` needs of the fields alone (a caller may cache it per layout)."""
    covered = d > 0 if c is None else (np.asarray(c) > 0) & (d > 0)
    cov = covered.astype(np.float32)
    xm, ym = x * cov, y * cov  # (x, y) only where they stand for a surface
    dcov = d * cov
    return dict(covered=covered, cov=cov, xm=xm, ym=ym, dcov=dcov, dmax=float(dcov.max(initial=0)),
                xyc=np.dstack([xm, ym, cov]))


def _prepare_two_sided(x, y, d, c, back_map, m):
    """What the two-sided path needs of the shape map and its back map (cacheable per layout).

    Material is where both have it; h(p) = −back·m is extended beyond it by its
    nearest material pixel (scipy's exact Euclidean distance transform)."""
    from scipy import ndimage

    data = np.asarray(getattr(back_map, "data", back_map), np.float32)
    if data.shape != d.shape + (4,):
        raise ShapemapError(f"the back map is {data.shape[1]}x{data.shape[0]} but the shape map is "
                            f"{d.shape[1]}x{d.shape[0]}; they must match")
    front, rear = data[:, :, 2], data[:, :, 3]
    covered = (d > 0) & (front > rear) if c is None else (np.asarray(c) > 0) & (d > 0) & (front > rear)
    cov = covered.astype(np.float32)
    f32m = np.float32(m)
    gmap = -rear * f32m
    if covered.any() and not covered.all():
        idx = ndimage.distance_transform_edt(~covered, return_distances=False, return_indices=True)
        gmap = gmap[idx[0], idx[1]]
    gmap = np.ascontiguousarray(gmap, np.float32)
    bx, by = data[:, :, 0] * cov, data[:, :, 1] * cov
    return dict(covered=covered, cov=cov, xm=x * cov, ym=y * cov, front=front * f32m * cov, gmap=gmap,
                gmax=float(gmap.max(initial=0)), xyc=np.dstack([bx, by, cov]))


def _trace(xs, ys, h0, cov, r0, c0, *, eta, half, plane, w, back, method, steps, hmax, hmap, xyc, h_init=None):
    """Displacement, weight and TIR flag of one band of rows (see :func:`snell_lookup`)."""
    nrow, ncol = h0.shape
    jj = np.arange(c0, c0 + ncol, dtype=np.float32)[None, :]
    ii = np.arange(r0, r0 + nrow, dtype=np.float32)[:, None]
    f32 = np.float32
    # 1. Refraction into the object at the front normal: I = (0, 0, −1), r = 1/η.
    nx, ny, nz, sin2 = _normal(xs, ys, w)
    r = f32(1 / eta)
    k_in = 1 - f32(r * r) * sin2
    cos_t_in = np.sqrt(np.maximum(k_in, 0))
    beta = r * nz - cos_t_in
    tx, ty = beta * nx, beta * ny
    tz = np.minimum(beta * nz - r, f32(-TZ_MIN))
    # lateral travel (columns, rows) per pixel of depth travelled inside
    inv_tz = f32(-1) / tz
    qc, qr = tx * inv_tz, -ty * inv_tz
    # 2. The crossing of the back surface, in the depth s travelled below the front point.
    if back == "flat":
        s = 2 * h0
        lat_c, lat_r = s * qc, s * qr  # lateral travel inside
        z_exit = f32(-half)
        bx = by = f32(0)
        bz = f32(-1)
    else:
        hx = _crossing(hmap, h0, qc, qr, jj, ii, method, steps, hmax, h_init=h_init, cov=cov)
        s = h0 + hx
        lat_c, lat_r = s * qc, s * qr  # lateral travel inside
        z_exit = -hx
        # the normal at the exit point from the covered neighbours only (normalised convolution)
        xyc_e = _lookup(xyc, jj + lat_c, ii + lat_r)
        inv = 1 / np.maximum(xyc_e[:, :, 2], f32(1e-6))
        bx, by, bz, _ = _normal(xyc_e[:, :, 0] * inv, xyc_e[:, :, 1] * inv, w)
        np.negative(bz, out=bz)
    # 3. Refraction out of the back: the inward normal N = −n_b faces the ray.
    cos_i = tx * bx + ty * by + tz * bz
    flip = cos_i < 0  # n_b·T < 0 only where the map disagrees with itself: face the ray anyway
    if flip.any():
        bx, by, bz = (np.where(flip, -b, b) for b in np.broadcast_arrays(bx, by, bz))
        cos_i = np.abs(cos_i)
    k_out = 1 - f32(eta * eta) * (1 - cos_i * cos_i)
    tir = k_out < 0
    tir_in = k_in < 0 if eta < 1 else None  # entering a thinner medium can trap, too
    if tir_in is not None:
        tir |= tir_in
    cos_t_out = np.sqrt(np.maximum(k_out, 0))
    gamma = f32(eta) * cos_i - cos_t_out  # E = ηT − γ·n_b
    ex = f32(eta) * tx - gamma * bx
    ey = f32(eta) * ty - gamma * by
    ez = f32(eta) * tz - gamma * bz
    if tir.any():  # under TIR the ray goes on undeviated (its weight is 0)
        np.copyto(ex, tx, where=tir)
        np.copyto(ey, ty, where=tir)
        np.copyto(ez, tz, where=tir)
    # 4. On to the background plane z = −D·m; grazing exits are clamped at |E_z| = EZ_MIN.
    s_bg = np.maximum(z_exit + f32(plane), 0) / np.maximum(-ez, f32(EZ_MIN))
    moved = cov if tir_in is None else cov * ~tir_in
    dc = (lat_c + s_bg * ex) * moved
    dr = (lat_r - s_bg * ey) * moved
    # Fresnel: Schlick on the optically thinner side (air for η ≥ 1) of each interface.
    r0_ = f32(((eta - 1) / (eta + 1)) ** 2)
    if eta >= 1:
        t_in, t_out = _transmit(nz, r0_), _transmit(cos_t_out, r0_)
    else:
        t_in, t_out = _transmit(cos_t_in, r0_), _transmit(cos_i, r0_)
    weight = t_in * t_out
    np.copyto(weight, 1, where=cov <= 0)
    tir &= cov > 0
    if tir.any():
        weight[tir] = 0
    return dc, dr, weight, tir


def _transmit(cos, r0):
    """1 − Schlick for a cosine already in [0, 1]."""
    c = 1 - cos
    c2 = c * c
    c2 *= c2
    c2 *= c
    return (1 - r0) * (1 - c2)


def _crossing(hmap, h0, qc, qr, jj, ii, method, steps, hmax, h_init=None, cov=None):
    """Half thickness h at the ray's first crossing of z = −h(p) (see :func:`snell_lookup`).

    The ray is p(s) = p₀ + s·q at depth z = h₀ − s; the crossing solves
    s = h₀ + h(p(s)). `h_init` (two-sided) starts the iteration from
    s₀ = h₀ + h_init instead of 2h₀; h may then be negative (a back in front
    of the layer plane), and `cov` says where there is material.
    """
    if method == "fixed-point":
        ac, ar = jj + h0 * qc, ii + h0 * qr  # p(h0); p(h0 + h) = a + h·q
        h = h0 if h_init is None else h_init  # s₀ = 2h₀ (symmetric): the straight chord
        pc, pr = np.empty_like(h0), np.empty_like(h0)
        for _ in range(steps):
            np.multiply(h, qc, out=pc)
            pc += ac
            np.multiply(h, qr, out=pr)
            pr += ar
            h = _lookup(hmap, pc, pr)
        return h
    # uniform march over s ∈ [0, h₀ + h_max]: below that depth the ray is out of the object
    ds = (h0 + np.float32(hmax)) / np.float32(steps)
    s_lo = np.zeros_like(h0)
    f_lo = 2 * h0 if h_init is None else h0 + h_init  # f(s) = h₀ + h(p(s)) − s; f(0) = 2h₀ (symmetric)
    s_hi = ds * np.float32(steps)
    f_hi = np.full_like(h0, -1)
    found = h0 <= 0 if h_init is None else cov <= 0
    for k in range(1, steps + 1):
        sk = ds * np.float32(k)
        f = h0 + _lookup(hmap, jj + sk * qc, ii + sk * qr) - sk
        hit = ~found & (f <= 0)
        np.copyto(s_hi, sk, where=hit)
        np.copyto(f_hi, f, where=hit)
        ahead = ~found & ~hit
        np.copyto(s_lo, sk, where=ahead)
        np.copyto(f_lo, f, where=ahead)
        found |= hit
    # linear interpolation of f inside the bracket (one secant step)
    s = s_lo + (s_hi - s_lo) * f_lo / np.maximum(f_lo - f_hi, np.float32(1e-12))
    if h_init is not None:
        return (s - h0) * cov
    return np.maximum(s - h0, 0) * (h0 > 0)


def suggest_a(shape, *, ior, object_depth=1.0, bg_distance=1.0, scale=0.25, w=0.5, back="mirror",
              back_map=None, return_error=False):
    """The artistic index control a that best matches the Snell mode on a shape map.

    The artistic mode moves the background by a·s·m·d·(−x, +y) pixels (docs/format.md §4);
    this is the a that minimises the squared difference to the Snell mode's
    displacement, summed over covered pixels weighted by coverage × Snell
    transmission (so that rims the Fresnel term hides, and total internal
    reflection, do not steer the fit).

    Parameters
    ----------
    shape : ShapeMap or (h, w, 4) float32 array
    ior, object_depth, bg_distance, w, back, back_map
        As in :func:`snell_lookup`.
    scale : float, default 0.25
        The artistic displacement scale s; only the product a·s is fitted, so a
        result outside [−1, 1] means: raise `scale` (or pass allow_extreme).

    return_error : bool, default False
        Also return how far the suggestion lands from the Snell lookups.

    Returns
    -------
    a : float
        0.0 for a map that does not refract in either mode.
    error : dict, with `return_error`
        Endpoint error |a·artistic − Snell| in background pixels over the pixels
        the fit uses (c > 0, no total internal reflection): ``median``, ``p90``,
        ``rms``, and ``snell_median``, the median length of the Snell
        displacement itself, to compare them with; NaN where no pixel is used.

    Examples
    --------
    >>> n = 64
    >>> v, u = np.mgrid[:n, :n]; px = (u + 0.5) / n * 2 - 1; py = 1 - (v + 0.5) / n * 2
    >>> inside = px**2 + py**2 < 1
    >>> d = np.where(inside, np.sqrt(np.clip(1 - px**2 - py**2, 0, 1)), 0)
    >>> sm = np.dstack([px * inside, py * inside, d, inside]).astype(np.float32)
    >>> round(suggest_a(sm, ior=1.5, object_depth=1, bg_distance=1, scale=1, w=1), 2)
    1.5
    """
    from ._format import as_shapemap

    sm = as_shapemap(shape)
    if scale <= 0:
        raise ShapemapError(f"`scale` must be positive; got {scale:g}")
    x, y, d, c = sm.x, sm.y, sm.d, sm.c
    h, wd = d.shape
    m = min(h, wd)
    back_map = check_back_map(back_map, sm)
    cols, rows, weight, tir = snell_lookup(x, y, d, c, ior=ior, object_depth=object_depth,
                                           bg_distance=bg_distance, w=w, back=back, m=m, back_map=back_map)
    jj = np.arange(wd, dtype=np.float64)[None, :]
    ii = np.arange(h, dtype=np.float64)[:, None]
    ax = -(d * x).astype(np.float64) * scale * m  # artistic displacement per unit a
    ay = (d * y).astype(np.float64) * scale * m
    wt = np.clip(c, 0, 1).astype(np.float64) * weight * ~tir
    den = float((wt * (ax * ax + ay * ay)).sum())
    a = float((wt * (ax * (cols - jj) + ay * (rows - ii))).sum() / den) if den > 0 else 0.0
    if not return_error:
        return a
    used = wt > 0
    miss = np.hypot(a * ax - (cols - jj), a * ay - (rows - ii))[used]
    moved = np.hypot(cols - jj, rows - ii)[used]
    if miss.size == 0:
        return a, dict.fromkeys(("median", "p90", "rms", "snell_median"), float("nan"))
    return a, {"median": float(np.median(miss)), "p90": float(np.percentile(miss, 90)),
               "rms": float(np.sqrt(np.mean(miss * miss))), "snell_median": float(np.median(moved))}


def _default_curves(p):
    from ._fresnel import FRESNEL_HI, FRESNEL_LO, parse_curve

    return (np.array_equal(p["fresnel_lo"], parse_curve(FRESNEL_LO))
            and np.array_equal(p["fresnel_hi"], parse_curve(FRESNEL_HI)))


def check_back_map(back_map, shape):
    """`back_map` (None, BackMap, array or path) as a :class:`render.BackMap` the size of `shape`."""
    if back_map is None:
        return None
    from ._backmap import as_back_map

    bm = as_back_map(back_map)
    if bm.shape != shape.shape:
        raise ShapemapError(f"the back map is {bm.shape[1]}x{bm.shape[0]} but the shape map is "
                            f"{shape.shape[1]}x{shape.shape[0]}; they must match")
    return bm


def snell_lookups(comp, lay, p):
    """BI(T), EI(R) and f over the coverage box in Snell mode (``Compositor._lookups``).

    The geometry is cached per (placement, η, L, D, w, back). Translucency
    blurs by σ = T + K·|displacement| as in the artistic mode. f is
    1 − (1 − F_in)(1 − F_out) unless Fresnel curves other than the defaults
    are given; under total internal reflection the background term is black,
    so with the default f = 1 the pixel shows the environment, and with
    ``no_reflection`` it is dark.
    """
    g = lay.fields
    eta = 2.0 ** min(max(p["a"], -16.0), 16.0)  # so that η² stays finite in float32
    bm = getattr(comp, "back_map", None)
    back = p["back"] if bm is None else "map"
    key = (p["at"], p["tile"], eta, p["object_depth"], p["bg_distance"], p["w"], back)
    if bm is None:
        prepared = comp._cached("snell-fields", (p["at"], p["tile"]), lambda: _prepare(g.x, g.y, g.d, g.c))
    else:
        prepared = comp._cached("snell-fields", (p["at"], p["tile"], "map"), lambda: _prepare_two_sided(
            g.x, g.y, g.d, g.c, lay.crop_box(bm.data), lay.m))
    cols, rows, weight, tir = comp._cached(
        "snell", key, lambda: snell_lookup(g.x, g.y, g.d, g.c, ior=eta, object_depth=p["object_depth"],
                                           bg_distance=p["bg_distance"], m=lay.m, w=p["w"], back=p["back"],
                                           back_map=bm, cols=g.cols,
                                           rows=g.rows, _prepared=prepared))
    sigma = p["translucency"]
    if p["adaptive_blur"] > 0:
        moved = np.hypot(cols - g.cols, rows - g.rows)
        sigma = np.minimum(moved * np.float32(p["adaptive_blur"]) + np.float32(p["translucency"]),
                           np.float32(max(comp.background.shape[:2])))  # far-flung rim samples
    refraction = comp._pyramid("background", p["edge"], p["linear"]).sample(cols, rows, sigma)
    if tir.any():
        refraction[tir] = 0
    refraction = comp._tinted(lay, p, refraction)
    if p["no_reflection"]:
        return refraction, None, None
    reflection = comp._reflection(lay, p)
    if p["mirror"]:
        f = np.ones(g.c.shape, np.float32)
    elif _default_curves(p):
        f = 1 - weight
    else:
        f = comp._fresnel(lay, p)
    return refraction, reflection, f
