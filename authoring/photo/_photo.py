"""Shape maps from photographs lit by a red and a green half-space source.

For a large source filling the half-space on the side of L, a Lambertian
surface receives irradiance proportional to (1 + n·L) / 2, which is the
shape-map encoding r = (x + 1) / 2: once the camera's tone curve is undone,
the photo's linear red and green are the vector field up to the object's
albedo, the exposure and an offset, which per-object levels remove.
"""

import functools

import cv2
import numpy as np

from ...render import ShapeMap, ShapemapError, as_float32, as_level, as_plane

from ._lighting import warn_if_uncertain
from ._rim import smooth_rim
from ._mask import (
    clean_plate_mask,
    components,
    feather_coverage,
    nearest_fill,
    nearest_source,
    object_mask,
)

OUTSIDE = {"yellow": (1.0, 1.0, 0.0), "neutral": (0.0, 0.0, 0.0)}
DENOISE = ("auto", "none", "guided", "bilateral")
# --denoise auto: below this estimated noise (linear units, about the rounding
# of 8-bit sRGB codes at mid-grey) the photo is left alone; above it the bilateral
# filter's spatial sigma is NOISE_RADIUS_PER_SIGMA times the noise (0.5 to 3 px)
# and its range sigma NOISE_RANGE times it (docs/photo2shapemap.md, "Noise").
NOISE_FLOOR = 1e-3
NOISE_RADIUS_PER_SIGMA = 400.0
NOISE_RANGE = 20.0
NOISE_SAMPLE_PIXELS = 2_000_000
# The rim's first-order fit (rim_sigma, smooth_rim): the window's σ in px under
# --denoise auto; full up to RIM_BAND px inside the outline, fading out over RIM_FADE
# more (docs/photo2shapemap.md, "Rim").
RIM_SIGMA = 2.5
RIM_BAND = 6.0
RIM_FADE = 3.0
LEVELS_PERCENTILES = (0.1, 99.9)


def srgb_to_linear(image):
    """Undo the sRGB tone curve (IEC 61966-2-1) of a float image in [0, 1].

    Examples
    --------
    >>> srgb_to_linear(np.array([0.0, 0.04045, 0.5, 1.0], np.float32)).round(4)
    array([0.    , 0.0031, 0.214 , 1.    ], dtype=float32)
    """
    image = as_float32(image)
    return np.where(image <= 0.04045, image / np.float32(12.92),
                    ((image + np.float32(0.055)) / np.float32(1.055)) ** np.float32(2.4)
                    ).astype(np.float32)


@functools.lru_cache(maxsize=2)
def _srgb_table(dtype):
    """sRGB-to-linear look-up table for every code of an integer dtype."""
    top = np.iinfo(dtype).max
    table = srgb_to_linear(np.arange(top + 1, dtype=np.float32) / np.float32(top))
    table.flags.writeable = False
    return table


def check_colour_photo(photo, *, name="photo"):
    """Return the RGB part of `photo` as float32 (H, W, 3); refuse greyscale photos."""
    photo = as_float32(photo)
    if photo.ndim == 2 or photo.shape[2] in (1, 2):
        raise ShapemapError(f"`{name}` is a greyscale image; photo2shapemap needs a colour photo "
                            "whose red and green channels hold the two lights")
    if photo.ndim != 3 or photo.shape[2] not in (3, 4):
        raise ShapemapError(f"`{name}` must be (H, W, 3) RGB; got shape {photo.shape}")
    photo = photo[:, :, :3]
    if not np.isfinite(photo).all():
        raise ShapemapError(f"`{name}` contains NaN or infinite values")
    if np.array_equal(photo[:, :, 0], photo[:, :, 1]) and np.array_equal(photo[:, :, 1], photo[:, :, 2]):
        raise ShapemapError(f"`{name}` is greyscale (red = green = blue everywhere); photo2shapemap "
                            "needs a colour photo whose red and green channels hold the two lights")
    return np.ascontiguousarray(photo)


LEVELS = ("auto", "silhouette", "global")


def _levels_of(values, percentiles):
    lo, hi = np.percentile(values, percentiles, axis=0)
    return lo, np.maximum(hi, lo + 1e-6)


def _outward_normals(mask):
    """Unit outward normal of the mask's edge, (H, W, 2) (x right, y up)."""
    soft = cv2.GaussianBlur(mask.astype(np.float32), (0, 0), 2.0)
    gy, gx = np.gradient(soft)
    o = np.dstack([-gx, gy])  # outward = down the coverage slope; rows grow downwards
    return o / np.maximum(np.linalg.norm(o, axis=2, keepdims=True), 1e-12)


def _silhouette_levels(values, outward, percentiles):
    """Fit value = a + b o per channel on the silhouette ring; levels a -/+ b.

    At an occluding contour the normal lies in the image plane and equals the
    contour's outward normal o, so the light's full range shows there. Two
    passes: a least-squares fit, then a refit without residuals over 3 MADs.
    Falls back to percentiles when the ring is too small or the fit is flat.
    """
    lo, hi = np.empty(2), np.empty(2)
    fallback = _levels_of(values, percentiles) if len(values) else (np.zeros(2), np.ones(2))
    for ch in range(2):
        v, o = values[:, ch], outward[:, ch]
        keep = np.ones(len(v), bool)
        coef = None
        for _ in range(2):
            if keep.sum() < 20 or np.ptp(o[keep]) < 1:
                coef = None
                break
            a = np.stack([np.ones(keep.sum()), o[keep]], axis=1)
            coef = np.linalg.lstsq(a, v[keep], rcond=None)[0]
            res = v - (coef[0] + coef[1] * o)
            mad = np.median(np.abs(res[keep])) + 1e-9
            keep = np.abs(res) <= 3 * 1.4826 * mad
        if coef is None or coef[1] <= 1e-6:
            lo[ch], hi[ch] = fallback[0][ch], fallback[1][ch]
        else:
            lo[ch], hi[ch] = coef[0] - coef[1], coef[0] + coef[1]
    return lo, hi


def apply_levels(rg, mask, *, levels="auto", percentiles=None, min_part=0.02, parts=None):
    """Map each channel's range over the object onto [0, 1].

    Parameters
    ----------
    rg : (H, W, 2) float32
        Linear red and green.
    mask : (H, W) bool
        Pixels whose values are trusted (the object, without its edge).
    levels : 'auto', 'global', 'silhouette' or sequence of 2 or 4 floats
        'auto': robust percentiles (`percentiles`, default 0.1 and 99.9)
        per connected part of `mask`, so objects of different albedo in one
        photo each reach full range. 'global': the same over the whole
        object. 'silhouette': per part, the values on a 2-px ring inside the
        edge, fitted against the edge's outward normal o as ``a + b o``, give
        lo = a - b (o = -1) and hi = a + b (at an occluding contour the normal
        is o): no prior on the interior, but less accurate than 'auto' on
        the test scenes (docs/photo2shapemap.md). Parts
        smaller than `min_part` of the object use the whole object's.
        Numbers: (lo, hi) for both channels or
        (red lo, red hi, green lo, green hi), in linear units.
    percentiles : (float, float), optional
    min_part : float
    parts : (H, W) int array, optional
        For every pixel, the connected part of `mask` (numbered as
        ``cv2.connectedComponents`` numbers them, 8-connected) whose levels
        it takes, 0 for the whole object's; default: the nearest part.

    Returns
    -------
    out : (H, W, 2) float32 in [0, 1]
    """
    lo_map, hi_map = level_maps(rg, mask, levels=levels, percentiles=percentiles,
                                min_part=min_part, parts=parts)
    return map_levels(rg, lo_map, hi_map)


def map_levels(rg, lo_map, hi_map):
    """(rg - lo) / (hi - lo), clipped to [0, 1], float32 (`lo_map`, `hi_map` from
    :func:`level_maps`)."""
    return np.clip((rg - lo_map) / (hi_map - lo_map), 0, 1).astype(np.float32)


def level_maps(rg, mask, *, levels="auto", percentiles=None, min_part=0.02, parts=None):
    """The levels :func:`apply_levels` uses: (lo, hi), each (H, W, 2) or (2,) float32."""
    if percentiles is None:
        percentiles = LEVELS_PERCENTILES
    if isinstance(levels, str):
        if levels not in LEVELS:
            raise ShapemapError(f"`levels` must be one of {', '.join(LEVELS)} or numbers; "
                                f"got {levels!r}")
        if levels == "silhouette":
            outward = _outward_normals(mask)
            ring = mask & ~cv2.erode(mask.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)

            def estimate(sel):
                r = sel & ring
                return _silhouette_levels(rg[r], outward[r], percentiles)
        if parts is None:
            labels, _ = components(mask)
            parts = nearest_fill(labels[:, :, None], mask)[:, :, 0]
        # Percentiles of a regular 1-in-s² sample (about 2 MP at most) are as good.
        s = max(1, int(np.ceil(np.sqrt(mask.size / 2e6)))) if levels != "silhouette" else 1
        sample_rg, sample_mask = rg[::s, ::s], mask[::s, ::s]
        inside_parts = np.where(sample_mask, parts[::s, ::s], 0)
        if levels != "silhouette":
            def estimate(sel):
                return _levels_of(sample_rg[sel], percentiles)
        n = int(parts.max())
        lo_tab = np.empty((n + 1, 2), np.float32)
        hi_tab = np.empty((n + 1, 2), np.float32)
        lo_tab[:], hi_tab[:] = estimate(sample_mask)
        if levels != "global" and n > 1:
            counts = np.bincount(inside_parts.ravel(), minlength=n + 1)
            for k in np.nonzero(counts[1:] >= max(16, min_part * sample_mask.sum()))[0] + 1:
                lo_tab[k], hi_tab[k] = estimate(inside_parts == k)
        lo_map = lo_tab[parts]
        hi_map = hi_tab[parts]
    else:
        vals = [float(v) for v in levels]
        if len(vals) == 2:
            vals = vals * 2
        if len(vals) != 4 or vals[1] <= vals[0] or vals[3] <= vals[2]:
            raise ShapemapError("`levels` must be 'auto', 'global', 'silhouette', 'LO,HI' or "
                                "'RLO,RHI,GLO,GHI' "
                                f"with each HI > LO; got {levels!r}")
        lo_map = np.array([vals[0], vals[2]], np.float32)
        hi_map = np.array([vals[1], vals[3]], np.float32)
    return lo_map, hi_map


def estimate_noise(values, where=None):
    """Noise standard deviation of each channel of (H, W, C) `values`.

    The estimator of scikit-image's :func:`skimage.restoration.estimate_sigma`
    (Donoho's: the median absolute finest diagonal db2 wavelet detail over
    0.6745), taken without `where` (default: everywhere) through that function,
    and with it over the details whose support lies inside `where`, so the
    background's texture and the object's outline do not count.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> ramp = np.tile(np.linspace(0.2, 0.8, 96, dtype=np.float32), (96, 1))
    >>> noisy = np.dstack([ramp, ramp]) + rng.normal(0, 0.01, (96, 96, 2)).astype(np.float32)
    >>> estimate_noise(noisy).round(3)
    array([0.01, 0.01])
    >>> inside = np.zeros((96, 96), bool); inside[20:70, 10:60] = True
    >>> estimate_noise(noisy, inside).round(3)
    array([0.01, 0.01])
    """
    if where is None:
        from skimage.restoration import estimate_sigma

        return np.asarray(estimate_sigma(values, channel_axis=-1), float)
    import pywt

    if where.any():  # only the bounding box of `where` (even offsets keep the grid)
        rows, cols = np.nonzero(where.any(axis=1))[0], np.nonzero(where.any(axis=0))[0]
        r0, c0 = rows[0] // 2 * 2, cols[0] // 2 * 2
        values, where = (a[r0:rows[-1] + 1, c0:cols[-1] + 1] for a in (values, where))
    # Over NOISE_SAMPLE_PIXELS, every k-th band of 64 rows (a median needs no more;
    # the seams between bands are a few rows out of 64).
    k = int(np.ceil(values.shape[0] * values.shape[1] / NOISE_SAMPLE_PIXELS))
    if k > 1:
        keep = (np.arange(values.shape[0]) // 64) % k == 0
        values, where = values[keep], where[keep]
    # db2's finest details at (i, j) see rows and columns 2i-2 .. 2i+3 of the input.
    inner = cv2.erode(where.astype(np.uint8), np.ones((7, 7), np.uint8)).astype(bool)
    out = np.zeros(values.shape[2])
    for ch in range(values.shape[2]):
        detail = pywt.dwt2(values[:, :, ch], "db2")[1][2]
        sel = inner[::2, ::2][:detail.shape[0], :detail.shape[1]]
        sel = sel if sel.shape == detail.shape else np.pad(
            sel, [(0, detail.shape[0] - sel.shape[0]), (0, detail.shape[1] - sel.shape[1])])
        if sel.sum() >= 16:
            out[ch] = np.median(np.abs(detail[sel])) / 0.6745
    return out


def auto_denoise(sigma):
    """(method, radius, eps) that `denoise='auto'` uses for noise `sigma` (linear units).

    'none' below NOISE_FLOOR; else the bilateral filter with a spatial sigma
    of NOISE_RADIUS_PER_SIGMA * sigma px (0.5 to 3) and a range sigma of
    NOISE_RANGE * sigma (eps = (range sigma / 10)², as :func:`denoise_channels` takes it).

    Examples
    --------
    >>> auto_denoise(0.0)
    ('none', 0, 0.0)
    >>> auto_denoise(0.0025)
    ('bilateral', 1.0, 2.5e-05)
    """
    sigma = float(np.mean(sigma))
    if sigma < NOISE_FLOOR:
        return "none", 0, 0.0
    radius = float(np.clip(NOISE_RADIUS_PER_SIGMA * sigma, 0.5, 3.0))
    return "bilateral", round(radius, 3), round((NOISE_RANGE * sigma / 10) ** 2, 12)


def denoise_channels(values, guide, *, method="guided", radius=4, eps=1e-3):
    """Edge-preserving smoothing of (H, W, C) float32 `values` (opencv-contrib).

    'guided': He et al.'s guided filter (cv2.ximgproc.guidedFilter) with
    `guide` (H, W, 3) as guide, window radius `radius` px, regularisation
    `eps` (in squared guide units). 'bilateral': cv2.bilateralFilter with a
    spatial sigma of `radius` px and a range sigma of sqrt(`eps`) * 10.
    """
    if method not in DENOISE or method == "auto":
        raise ShapemapError(f"`denoise` must be one of {', '.join(DENOISE[1:])}; got {method!r}")
    if method == "none" or radius <= 0:
        return values
    if method == "guided":
        return cv2.ximgproc.guidedFilter(guide=guide, src=values, radius=int(radius), eps=float(eps))
    out = np.empty_like(values)
    for ch in range(values.shape[2]):  # OpenCV's float bilateral filter takes 1 or 3 channels
        out[:, :, ch] = cv2.bilateralFilter(np.ascontiguousarray(values[:, :, ch]), d=-1,
                                            sigmaColor=float(np.sqrt(eps) * 10),
                                            sigmaSpace=float(radius))
    return out


def dome_thickness(mask):
    """Thickness that is 0 at the boundary and grows inwards, per part.

    ``d = sqrt(1 - (1 - t)²)`` with t the distance to the mask's edge (half a
    pixel less than the distance to the nearest background pixel centre) over
    its maximum in the part; for a disk this is the sphere's sqrt(1 - r²).

    Examples
    --------
    >>> m = np.zeros((7, 7), bool); m[1:6, 1:6] = True
    >>> dome_thickness(m)[3].round(2)
    array([0.  , 0.6 , 0.92, 1.  , 0.92, 0.6 , 0.  ], dtype=float32)
    """
    from scipy import ndimage

    dist = cv2.distanceTransform(mask.astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    labels, n = components(mask)
    if n == 0:
        return np.zeros(mask.shape, np.float32)
    peak = np.zeros(n + 1, np.float32)
    peak[1:] = ndimage.maximum(dist, labels, index=np.arange(1, n + 1))
    t = np.clip((dist - 0.5) / np.maximum(peak[labels] - 0.5, 1e-6), 0, 1)
    return (np.sqrt(1 - (1 - t) ** 2) * mask).astype(np.float32)


def photo_to_shapemap(photo, *, mask=None, clean_plate=None, auto_mask="auto", key_color=None,
                      threshold=None, red_from="right", green_from="top", linear=False,
                      levels="auto", denoise="auto", denoise_radius=4, denoise_eps=1e-3,
                      thickness=0.5, feather=1.0, outside="yellow", max_grabcut_pixels=500_000,
                      blue_hint=True, rim_sigma=None, on_step=None):
    """Make a shape map from one photo lit by a red and a green half-space light.

    Parameters
    ----------
    photo : (H, W, 3) uint8, uint16 or float array in [0, 1]
        sRGB-encoded as cameras store it, unless `linear`.
    mask : (H, W) array, optional
        The object (values > 0.5; soft values are used as coverage). Wins
        over `clean_plate` and the automatic masks.
    clean_plate : (H, W, 3) array, optional
        The same shot without the object: the mask is where they differ.
    auto_mask : {'auto', 'grabcut', 'chroma'}
        Without `mask` or `clean_plate`: GrabCut seeded from the border, or
        a chroma key on a flat backdrop; 'auto' keys when the border is flat
        (or `key_color` is given) and uses GrabCut otherwise.
    key_color : (3,) float in [0, 1], optional
        Backdrop colour for the chroma key (as stored); default the border's.
    threshold : float, optional
        Clean-plate or chroma-key threshold (see :func:`clean_plate_mask`,
        :func:`chroma_key_mask`).
    red_from : {'right', 'left'}
        Side of the red light; 'right' gives docs/format.md §1's +x directly.
    green_from : {'top', 'bottom'}
    linear : bool
        The photo is already linear (e.g. a float render): no tone curve to undo.
    levels : 'auto', 'global', 'silhouette' or sequence of floats
        See :func:`apply_levels`.
    denoise : {'auto', 'none', 'guided', 'bilateral'}
        'auto' (default): estimate the noise of the linear red and green over
        the object (:func:`estimate_noise`) and smooth only as much as that
        needs (:func:`auto_denoise`; nothing on a clean photo); 'none' is the
        photo as it is; the others with `denoise_radius`, `denoise_eps`.
    denoise_radius : int
    denoise_eps : float
        See :func:`denoise_channels` (not used by 'auto').
    thickness : float, 'dome' or (H, W) array
        d inside the object: a constant (the paper's 0.5), 'dome'
        (:func:`dome_thickness`) or an image in [0, 1].
    feather : float
        σ in px of the Gaussian that turns the hard mask's edge into coverage
        (ignored for a soft `mask`).
    outside : {'yellow', 'neutral'}
        What (x, y, d) hold where the coverage is 0: (1, 1, 0) as in the
        paper, or (0, 0, 0).
    max_grabcut_pixels : int
        Size of GrabCut's working copy (default 0.5 MP).
    blue_hint : bool
        GrabCut's colour hint and its check against the two-light model
        (a second pass where a warm backdrop was taken in), see
        :func:`grabcut_mask`.
    rim_sigma : float, optional
        After denoising, the rim's first-order fit (:func:`smooth_rim`): each
        pixel up to RIM_BAND (6) px inside the outline takes the value of the
        least-squares plane through its part's trusted red and green, in a
        Gaussian window of this σ (px), fading out over RIM_FADE (3) px more.
        Noise across and along the outline goes (z = sqrt(1 - x² - y²)
        magnifies it there), a field linear in the image, as a sphere's x and
        y are, stays exactly. Default: RIM_SIGMA (2.5 px) when `denoise` is
        'auto' and it smooths, else 0 (off), so 'none' and a clean photo are
        left as they are. The levels are taken before it. On the test scenes
        through a phone camera (JPEG 85, level 2 noise) it takes the rim band's
        roughness from 2.8 to 1.0 times the interior's and the mean error from
        3.96° to 3.38° (docs/photo2shapemap.md, "Rim").
    on_step : callable, optional
        Called with a short label after each stage (for progress bars).

    Returns
    -------
    ShapeMap

    Warns
    -----
    MaskUncertainWarning
        GrabCut's mask and the two-light model disagree over more than 1 %
        of the mask (WARN_SHARE); the warning's ``pixels`` and ``share`` say
        how much, :func:`grabcut_mask` with ``return_uncertain=True`` where.

    Notes
    -----
    The red and green are taken where the object is certainly inside (its
    hard mask shrunk by one pixel, away from edge pixels mixed with the
    background) and copied outwards from the nearest such pixel, so the
    feathered edge carries the object's vectors, not the background's.
    Levels leave out pixels with blue (linear blue > 0.05 max(red, green)
    + 0.004), which the two lights cannot produce, unless that is most of
    the object.

    Examples
    --------
    A synthetic linear photo of a ball whose red and green are
    0.7 (1 + x) / 2 and 0.7 (1 + y) / 2, with levels given:

    >>> v, u = np.mgrid[1:-1:65j, -1:1:65j]
    >>> ball = u**2 + v**2 < 0.8
    >>> photo = np.dstack([0.35 * (1 + u), 0.35 * (1 + v), 0.3 + 0 * u]).astype(np.float32)
    >>> sm = photo_to_shapemap(photo, mask=ball, linear=True, levels=(0, 0.7))
    >>> u[32, 8:57:8]
    array([-0.75, -0.5 , -0.25,  0.  ,  0.25,  0.5 ,  0.75])
    >>> sm.x[32, 8:57:8].round(3)
    array([-0.75, -0.5 , -0.25,  0.  ,  0.25,  0.5 ,  0.75], dtype=float32)
    >>> sm.data[0, 0]  # outside: coverage 0, painted yellow
    array([1., 1., 0., 0.], dtype=float32)
    """
    step = on_step or (lambda label: None)
    raw = photo
    photo = check_colour_photo(photo)
    shape = photo.shape[:2]
    if red_from not in ("right", "left"):
        raise ShapemapError(f"`red_from` must be 'right' or 'left'; got {red_from!r}")
    if green_from not in ("top", "bottom"):
        raise ShapemapError(f"`green_from` must be 'top' or 'bottom'; got {green_from!r}")
    if outside not in OUTSIDE:
        raise ShapemapError(f"`outside` must be 'yellow' or 'neutral'; got {outside!r}")
    if denoise not in DENOISE:
        raise ShapemapError(f"`denoise` must be one of {', '.join(DENOISE)}; got {denoise!r}")
    if feather < 0:
        raise ShapemapError(f"`feather` must be >= 0; got {feather!r}")
    if rim_sigma is not None and not rim_sigma >= 0:
        raise ShapemapError(f"`rim_sigma` must be >= 0; got {rim_sigma!r}")

    soft = None
    if mask is not None:
        m = as_plane(mask, shape, name="mask", of="the photo")
        hard = m > 0.5
        if np.any((m > 0.01) & (m < 0.99)):
            soft = np.clip(m, 0, 1)
    elif clean_plate is not None:
        plate = check_colour_photo(clean_plate, name="clean_plate")
        hard = clean_plate_mask(photo, plate, threshold=threshold)
    else:
        hard, unsure = object_mask(photo, method=auto_mask, key_color=key_color,
                                   threshold=threshold, max_pixels=max_grabcut_pixels,
                                   blue_hint=blue_hint, return_uncertain=True)
        warn_if_uncertain(unsure)
    step("mask")
    if not hard.any():
        raise ShapemapError("no object found in the photo (the mask is empty); pass --mask, "
                            "--clean-plate or another --auto-mask")
    if hard.all():
        raise ShapemapError("the mask covers the whole photo: no background found; pass --mask "
                            "or --clean-plate")
    coverage = soft if soft is not None else feather_coverage(hard, feather=feather)

    raw = np.asarray(raw)
    if linear:
        lin = photo
    elif raw.dtype in (np.uint8, np.uint16) and raw.ndim == 3:
        lin = _srgb_table(raw.dtype)[raw[:, :, :3]]  # exact and fast for integer codes
    else:
        lin = srgb_to_linear(photo)
    trusted = cv2.erode(hard.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
    if trusted.sum() < 16:
        trusted = hard
    # Parts for the levels: the trusted area shrunk by 1 % of the shorter side, so
    # a thin bridge of mistaken background does not join two objects.
    k = 2 * max(2, int(0.01 * min(shape))) + 1
    core = cv2.erode(trusted.astype(np.uint8), cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k)))
    labels, n_parts = components(core.astype(bool))
    if n_parts == 0:
        labels, _ = components(trusted)
    else:
        inside, source = nearest_source(core.astype(bool))
        labels[inside & trusted] = labels.ravel()[source[trusted[inside]]]
    if denoise == "auto":
        denoise, denoise_radius, denoise_eps = auto_denoise(
            estimate_noise(lin[:, :, :2], hard))
        if rim_sigma is None:
            rim_sigma = RIM_SIGMA if denoise != "none" else 0.0
    # Values reach out from the trusted pixels as far as coverage and denoising look.
    reach = 4 * feather + 3 + (2 * denoise_radius if denoise != "none" else 0)
    where, source = nearest_source(trusted, max_distance=reach)
    rg = np.ascontiguousarray(lin[:, :, :2])
    rg[where] = rg.reshape(-1, 2)[source]
    parts = labels
    parts[where] = labels.ravel()[source]
    step("linear")
    if denoise != "none":
        guide = lin.copy()
        guide[where] = lin.reshape(-1, 3)[source]
        # Coverage-aware: the edge and the background beyond it hold the nearest
        # trusted pixel's values (above), so the filter never mixes the backdrop in.
        rg = denoise_channels(rg, guide, method=denoise, radius=denoise_radius, eps=denoise_eps)
        step("denoise")
    # Pixels with blue cannot be lit by the red and green lights alone: a mask
    # that took in some background leaves them out of the levels (unless most
    # of the object is bluish: blue ambient light, then all are used).
    stats = trusted & ~(lin[:, :, 2] > 0.05 * lin[:, :, :2].max(axis=2) + 0.004)
    if stats.sum() < 0.5 * trusted.sum():
        stats = trusted
    # The levels come before the rim's fit, which then changes the rim alone. They are
    # percentiles, whose extremes lie at the rim: measured on the JPEG test scenes,
    # taken after the fit the red's top fell 5 % short of a fit against the true
    # normals (JPEG's chroma darkens the outermost pixels; the spread the fit takes
    # away made up for it) and the mean error grew by 1.7 degrees; before it, 0.3 %.
    lo_map, hi_map = level_maps(rg, stats, levels=levels, parts=parts)
    if rim_sigma:
        rg = smooth_rim(rg, hard, trusted, sigma=rim_sigma, band=RIM_BAND, fade=RIM_FADE,
                        parts=parts)
        # Beyond the mask (the feathered edge), the nearest trusted pixel's new value.
        beyond = ~hard[where]
        flat = rg.reshape(-1, 2)
        flat[np.flatnonzero(where)[beyond]] = flat[source[beyond]]
    rg = map_levels(rg, lo_map, hi_map)
    xy = rg * 2 - 1
    if red_from == "left":
        xy[:, :, 0] *= -1
    if green_from == "bottom":
        xy[:, :, 1] *= -1
    step("levels")

    if isinstance(thickness, str):
        if thickness != "dome":
            raise ShapemapError(f"`thickness` must be a number, 'dome' or an image; got {thickness!r}")
        d = dome_thickness(hard)
        d = np.maximum(d, 1.0 / 255) * (coverage > 0)
    else:
        d = as_level(thickness, shape, name="thickness", of="the photo")
    paint = np.asarray(OUTSIDE[outside], np.float32)
    out = np.empty(shape + (4,), np.float32)
    out[:, :, :2] = xy
    out[:, :, 2] = d
    out[:, :, 3] = coverage
    out[coverage <= 0, :3] = paint
    step("done")
    return ShapeMap(out)

