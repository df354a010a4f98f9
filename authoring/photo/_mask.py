"""Object masks for photographs: clean plate, GrabCut, chroma key; coverage."""

import cv2
import numpy as np

from ...render import ShapemapError

MASK_METHODS = ("auto", "grabcut", "chroma")


def _disk(radius):
    r = max(1, int(round(radius)))
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))


def _auto_threshold(values):
    """Ridler–Calvard (isodata) threshold: midway between the two classes' means.

    Midway is where a blurred step edge crosses, so the mask's edge lands on
    the object's edge (scikit-image's implementation).
    """
    from skimage.filters import threshold_isodata

    return float(threshold_isodata(values, nbins=256))


def _clean(mask, *, radius, min_fraction=0.001):
    """Open, close, drop specks and pinholes smaller than `min_fraction` of the image."""
    m = mask.astype(np.uint8)
    if radius >= 1:
        k = _disk(radius)
        m = cv2.morphologyEx(m, cv2.MORPH_OPEN, k)
        m = cv2.morphologyEx(m, cv2.MORPH_CLOSE, k)
    min_size = max(4, int(min_fraction * m.size))
    n, labels, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
    keep = np.zeros(n, bool)
    keep[1:] = stats[1:, cv2.CC_STAT_AREA] >= min_size
    m = keep[labels]
    n, labels, stats, _ = cv2.connectedComponentsWithStats((~m).astype(np.uint8), connectivity=4)
    fill = np.zeros(n, bool)
    fill[1:] = stats[1:, cv2.CC_STAT_AREA] < min_size
    return m | fill[labels]


def _radius_for(shape):
    """Morphology radius: about 0.4 % of the shorter side, at least 1 px."""
    return max(1.0, 0.004 * min(shape))


def clean_plate_mask(photo, plate, *, threshold=None):
    """Object mask from the difference to a clean plate (the shot without the object).

    Parameters
    ----------
    photo, plate : (H, W, 3) float32 in [0, 1]
        Both as stored (sRGB-encoded), the same size.
    threshold : float, optional
        On the largest per-channel difference (3x3 median-filtered), in
        [0, 1]. Default: six noise sigmas above the
        background's typical difference, at least 0.03.

    Returns
    -------
    mask : (H, W) bool

    Examples
    --------
    >>> plate = np.full((40, 40, 3), 0.5, np.float32)
    >>> photo = plate.copy(); photo[10:30, 10:30] = 0.9
    >>> clean_plate_mask(photo, plate).sum()  # 20 x 20, corners rounded off
    np.int64(396)
    """
    if plate.shape != photo.shape:
        raise ShapemapError(f"the clean plate is {plate.shape[1]}x{plate.shape[0]} but the photo is "
                            f"{photo.shape[1]}x{photo.shape[0]}; they must be the same size")
    # A 3x3 median removes noise specks but, unlike a blur, keeps the edge in place.
    diff = cv2.medianBlur(np.abs(photo - plate).max(axis=2), 3)
    if threshold is None:
        threshold = _noise_threshold(diff)
    mask = diff > threshold
    return _clean(mask, radius=_radius_for(mask.shape))


def _noise_threshold(diff, *, k=6.0, floor=0.03):
    """A threshold `k` noise sigmas above the background's differences.

    The background class is what lies below the isodata threshold; its noise
    sigma is 1.4826 times its median absolute deviation.
    """
    split = _auto_threshold(diff) if diff.max() > floor else floor
    low = diff[diff <= split]
    if low.size < 16:
        return floor
    med = np.median(low)
    sigma = 1.4826 * np.median(np.abs(low - med))
    return float(max(floor, med + k * sigma))


def _border(image, width):
    return np.concatenate([image[:width].reshape(-1, image.shape[2]),
                           image[-width:].reshape(-1, image.shape[2]),
                           image[:, :width].reshape(-1, image.shape[2]),
                           image[:, -width:].reshape(-1, image.shape[2])])


def _border_width(shape):
    return max(2, int(round(0.02 * min(shape))))


def border_is_flat(photo, *, spread=0.04):
    """True where the image border is one flat colour (a chroma-key backdrop).

    `spread` is the largest allowed median absolute deviation per channel.
    """
    border = _border(photo, _border_width(photo.shape[:2]))
    mad = np.median(np.abs(border - np.median(border, axis=0)), axis=0)
    return bool(mad.max() <= spread)


def chroma_key_mask(photo, *, key_color=None, threshold=None):
    """Object mask by a chroma key: pixels far from the backdrop colour.

    Parameters
    ----------
    photo : (H, W, 3) float32 in [0, 1]
    key_color : (3,) float, optional
        The backdrop colour as stored; default the median colour of the border.
    threshold : float, optional
        On the Euclidean RGB distance to `key_color`. Default: the
        isodata threshold of the distances, at least 0.08.

    Returns
    -------
    mask : (H, W) bool

    Examples
    --------
    >>> photo = np.zeros((40, 40, 3), np.float32); photo[..., 2] = 1
    >>> photo[5:25, 8:20] = (0.6, 0.3, 0.0)
    >>> chroma_key_mask(photo).sum()  # 20 x 12, corners rounded off
    np.int64(236)
    """
    if key_color is None:
        key_color = np.median(_border(photo, _border_width(photo.shape[:2])), axis=0)
    key = np.asarray(key_color, np.float32).reshape(1, 1, 3)
    dist = np.sqrt(((photo - key) ** 2).sum(axis=2))
    dist = cv2.medianBlur(dist.astype(np.float32), 3)
    if threshold is None:
        threshold = max(0.08, _auto_threshold(dist)) if dist.max() > 0.08 else 0.08
    mask = dist > threshold
    return _clean(mask, radius=_radius_for(mask.shape))


def grabcut_mask(photo, *, max_pixels=500_000, iterations=3, refine=True, blue_hint=True,
                 lighting=None, return_uncertain=False):
    """Object mask by OpenCV's GrabCut, seeded from the image border.

    The border band (2 % of the shorter side) is certain background, the
    rest probable foreground. GrabCut runs on a copy of at most `max_pixels`
    (it costs about 1 s per megapixel and iteration on 2 busy cores); its mask
    is brought back to full size
    by a guided filter (cv2.ximgproc) with the full-size photo as guide, so
    the edge follows the photo's edges rather than the small copy's pixels.

    Parameters
    ----------
    photo : (H, W, 3) float32 in [0, 1]
        As stored (sRGB-encoded).
    max_pixels : int
    iterations : int
        GrabCut's; 3 gives the same masks as 5 or 8 on the test scenes.
    refine : bool
        False: upsample the small mask only (nearest), no guided refinement.
    blue_hint : bool
        The object is lit by the red and green lights only, so its blue is
        near zero: pixels whose linear blue exceeds 0.02 max(red, green) + 0.004
        start as probable background instead of probable foreground; and
        every visible normal sees one light at least, so do pixels whose
        linear max(red, green) is under 0.05 of the photo's 99th percentile.
        Turn it off for photos with blue ambient light on the object or a
        very dark object in a bright scene.
    lighting : bool, optional
        Check GrabCut's mask against the two-light model
        (:func:`lighting_consistent`: the implied normal inside the unit disk
        for the albedo of the nearest object, no blue) and, where regions of
        it break the model (a warm backdrop: wood, terracotta, a red cloth
        has the object's hue but not its lighting), run GrabCut again with
        them as background. Default: as `blue_hint` (the same assumption).
    return_uncertain : bool
        Also return a :class:`MaskUncertainty`: where the mask and the model
        still disagree (needs `lighting`; else an empty one).

    Returns
    -------
    mask : (H, W) bool
    uncertain : MaskUncertainty
        Only with `return_uncertain`.

    Examples
    --------
    A ball lit by the two lights (linear red 0.4 (1 + n_x), green
    0.4 (1 + n_y)) on a grey wall, sitting on a cloth of the colour the
    lights give its centre: the mask is right, but the lighting model
    cannot tell the cloth next to the ball from the ball, and says so:

    >>> v, u = np.mgrid[1:-1:96j, -1:1:96j]
    >>> ball = u**2 + (v - 0.1)**2 < 0.45
    >>> lin = np.full((96, 96, 3), 0.5, np.float32)
    >>> lin[(v < -0.3) & (abs(u) < 0.9)] = (0.4, 0.4, 0.0)
    >>> n = np.dstack([u, v - 0.1]) / 0.45**0.5
    >>> lin[ball] = np.dstack([0.4 * (1 + n[..., 0]), 0.4 * (1 + n[..., 1]), 0 * u])[ball]
    >>> photo = np.where(lin <= 0.0031308, lin * 12.92, 1.055 * lin ** (1 / 2.4) - 0.055)
    >>> m, unc = grabcut_mask(photo.astype(np.float32), return_uncertain=True)
    >>> bool((m == ball).all()), unc.pixels, round(unc.share, 3)
    (True, 280, 0.088)
    """
    small, small8, scale = _working_copy(photo, max_pixels)
    seed = np.full(small8.shape[:2], cv2.GC_PR_FGD, np.uint8)
    lighting = blue_hint if lighting is None else lighting
    if blue_hint or lighting:
        from ._photo import srgb_to_linear

        lin = srgb_to_linear(small)
    if blue_hint:
        rg = lin[:, :, :2].max(axis=2)
        seed[lin[:, :, 2] > 0.02 * rg + 0.004] = cv2.GC_PR_BGD
        # Every normal facing the camera sees part of one light or both: its
        # brighter channel is at least (1 - 1/sqrt(2)) / 2 = 0.15 of the object's
        # top, so near-black pixels are background too (0.05 of the photo's top).
        seed[rg < 0.05 * np.percentile(rg, 99)] = cv2.GC_PR_BGD
    fg = run_grabcut(small8, seed, iterations=iterations)
    unsure = np.zeros(fg.shape, bool)
    if lighting and fg.any():
        from ._lighting import refine_with_lighting

        fg, unsure = refine_with_lighting(small8, fg, lin)
    mask = _full_size(fg, photo, scale, refine=refine)
    return (mask, _uncertainty(unsure, mask)) if return_uncertain else mask


def run_grabcut(small8, seed, *, iterations):
    """GrabCut (seeded RNG) from `seed`'s labels, the border band certain background.

    `seed` (h, w) uint8 of cv2.GC_* labels is changed in place; returns the
    cleaned foreground, (h, w) bool.
    """
    b = _border_width(seed.shape)
    seed[:b] = seed[-b:] = cv2.GC_BGD
    seed[:, :b] = seed[:, -b:] = cv2.GC_BGD
    bgd, fgd = np.zeros((1, 65), np.float64), np.zeros((1, 65), np.float64)
    cv2.setRNGSeed(0)
    cv2.grabCut(small8, seed, None, bgd, fgd, iterations, cv2.GC_INIT_WITH_MASK)
    return _clean((seed == cv2.GC_FGD) | (seed == cv2.GC_PR_FGD), radius=_radius_for(seed.shape))


def _working_copy(photo, max_pixels):
    """(small float32, small uint8 BGR as GrabCut takes it, scale): at most `max_pixels`."""
    h, w = photo.shape[:2]
    scale = min(1.0, (max_pixels / (h * w)) ** 0.5)
    small_size = (max(8, int(round(w * scale))), max(8, int(round(h * scale))))
    small = photo if scale == 1.0 else cv2.resize(photo, small_size, interpolation=cv2.INTER_AREA)
    small8 = np.clip(np.rint(small * 255), 0, 255).astype(np.uint8)[:, :, ::-1].copy()
    return small, small8, scale


def _full_size(fg, photo, scale, *, refine=True):
    """The working copy's mask at the photo's size (guided-filter edge unless not `refine`)."""
    h, w = photo.shape[:2]
    fg = fg.astype(np.float32)
    if scale == 1.0:
        return fg > 0.5
    if not refine:
        return cv2.resize(fg, (w, h), interpolation=cv2.INTER_NEAREST) > 0.5
    up = cv2.resize(fg, (w, h), interpolation=cv2.INTER_LINEAR)
    radius = max(2, int(round(2 / scale)))
    return refine_edge(up, photo, radius=radius) > 0.5


def _uncertainty(unsure, mask):
    from ._lighting import uncertainty

    if unsure.shape != mask.shape:
        size = (mask.shape[1], mask.shape[0])
        unsure = cv2.resize(unsure.astype(np.uint8), size, interpolation=cv2.INTER_NEAREST) > 0
    return uncertainty(unsure, mask)


def _checked_key(photo, mask, *, max_pixels):
    """A chroma key's mask checked against the two-light model (see :func:`grabcut_mask`).

    On the working copy; where the model's second GrabCut pass takes regions
    out (a warm object beside the object on a flat backdrop), the key's mask
    loses them and keeps its own edge elsewhere.
    """
    from ._lighting import refine_with_lighting
    from ._photo import srgb_to_linear

    small, small8, scale = _working_copy(photo, max_pixels)
    fg = mask if scale == 1.0 else cv2.resize(mask.astype(np.float32), small.shape[1::-1],
                                              interpolation=cv2.INTER_AREA) > 0.5
    refined, unsure = refine_with_lighting(small8, fg, srgb_to_linear(small))
    if refined is not fg:
        mask = mask & _full_size(refined, photo, scale)
    return mask, _uncertainty(unsure, mask)


def object_mask(photo, *, method="auto", key_color=None, threshold=None, max_pixels=500_000,
                blue_hint=True, return_uncertain=False):
    """Automatic object mask: a chroma key on a flat backdrop, else GrabCut.

    Parameters
    ----------
    photo : (H, W, 3) float32 in [0, 1]
        As stored (sRGB-encoded).
    method : {'auto', 'grabcut', 'chroma'}
        'auto' keys when the border is one flat colour (:func:`border_is_flat`).
    key_color, threshold
        See :func:`chroma_key_mask`.
    max_pixels, blue_hint, return_uncertain
        See :func:`grabcut_mask`. With `blue_hint` the chroma key's mask is
        checked against the two-light model too: where GrabCut's second pass
        (on the key's mask) takes out regions the lights cannot make, they
        leave the key's mask.

    Returns
    -------
    mask : (H, W) bool
    uncertain : MaskUncertainty
        Only with `return_uncertain` (empty without `blue_hint`).
    """
    if method not in MASK_METHODS:
        raise ShapemapError(f"`method` must be one of {', '.join(MASK_METHODS)}; got {method!r}")
    if method == "chroma" or (method == "auto" and (key_color is not None or border_is_flat(photo))):
        mask = chroma_key_mask(photo, key_color=key_color, threshold=threshold)
        if blue_hint and mask.any():
            mask, unsure = _checked_key(photo, mask, max_pixels=max_pixels)
        else:
            unsure = _uncertainty(np.zeros(mask.shape, bool), mask)
        return (mask, unsure) if return_uncertain else mask
    return grabcut_mask(photo, max_pixels=max_pixels, blue_hint=blue_hint,
                        return_uncertain=return_uncertain)


def feather_coverage(mask, *, feather=1.0):
    """Coverage from a hard mask: a Gaussian of σ = `feather` px across its edge.

    Returns
    -------
    c : (H, W) float32 in [0, 1]; `mask` itself (as float) for ``feather == 0``.

    Examples
    --------
    >>> m = np.zeros((1, 8), bool); m[0, 4:] = True
    >>> feather_coverage(np.repeat(m, 8, 0), feather=1.0)[4].round(2)
    array([0.  , 0.  , 0.06, 0.3 , 0.7 , 0.94, 1.  , 1.  ], dtype=float32)
    """
    c = mask.astype(np.float32)
    if feather > 0:
        c = cv2.GaussianBlur(c, (0, 0), float(feather), borderType=cv2.BORDER_REPLICATE)
        c[c < 1e-3] = 0
        c[c > 1 - 1e-3] = 1
    return c


def nearest_source(trusted, *, max_distance=None):
    """For pixels outside `trusted`, the flat index of the nearest trusted pixel.

    Parameters
    ----------
    trusted : (H, W) bool, with at least one True
    max_distance : float, optional
        Only pixels at most this far (px) from `trusted` are reported.

    Returns
    -------
    where : (H, W) bool
        The pixels reported (outside `trusted`, within `max_distance`).
    source : (where.sum(),) int64
        Flat (row-major) index of the nearest trusted pixel of each.
    """
    dist, labels = cv2.distanceTransformWithLabels((~trusted).astype(np.uint8), cv2.DIST_L2, 5,
                                                   labelType=cv2.DIST_LABEL_PIXEL)
    where = ~trusted if max_distance is None else (~trusted) & (dist <= max_distance)
    flat = np.flatnonzero(trusted)  # labels number the zero pixels in raster order, from 1
    return where, flat[labels[where] - 1]


def nearest_fill(values, trusted, *, max_distance=None):
    """Copy into pixels outside `trusted` the values of their nearest trusted pixel.

    Parameters
    ----------
    values : (H, W, C) array
    trusted : (H, W) bool, with at least one True
    max_distance : float, optional
        Fill only this far (px) from `trusted`; farther pixels keep `values`.

    Returns
    -------
    out : (H, W, C) array, a new array

    Examples
    --------
    >>> v = np.arange(5, dtype=np.float32).reshape(1, 5, 1)
    >>> nearest_fill(v, np.array([[False, True, False, False, True]]))[0, :, 0]
    array([1., 1., 1., 4., 4.], dtype=float32)
    """
    where, source = nearest_source(trusted, max_distance=max_distance)
    out = values.copy()
    out[where] = values.reshape(-1, values.shape[2])[source]
    return out


def refine_edge(mask, guide, *, radius, eps=1e-3, tile=256):
    """Guided-filter a soft mask, only in the tiles where it is neither 0 nor 1.

    Equivalent to ``cv2.ximgproc.guidedFilter(guide, mask, radius, eps)``
    wherever the result matters (the filter of a constant window is that
    constant), at the cost of the edge's tiles and their neighbours only
    (`tile` must exceed 2 `radius`).
    """
    h, w = mask.shape
    tile = max(tile, 2 * radius + 2)
    out = mask.copy()
    edge = (mask > 0) & (mask < 1)
    th, tw = -(-h // tile), -(-w // tile)
    padded = np.zeros((th * tile, tw * tile), bool)
    padded[:h, :w] = edge
    busy = padded.reshape(th, tile, tw, tile).any(axis=(1, 3)).astype(np.uint8)
    busy = cv2.dilate(busy, np.ones((3, 3), np.uint8)).astype(bool)  # windows reach 2 r across tiles
    pad = 2 * radius + 2
    for ti, tj in zip(*np.nonzero(busy)):
        r0, c0 = ti * tile, tj * tile
        r1, c1 = min(h, r0 + tile), min(w, c0 + tile)
        a0, b0, a1, b1 = max(0, r0 - pad), max(0, c0 - pad), min(h, r1 + pad), min(w, c1 + pad)
        res = cv2.ximgproc.guidedFilter(guide=np.ascontiguousarray(guide[a0:a1, b0:b1]),
                                        src=np.ascontiguousarray(mask[a0:a1, b0:b1]),
                                        radius=radius, eps=eps)
        out[r0:r1, c0:c1] = res[r0 - a0:r1 - a0, c0 - b0:c1 - b0]
    return out


def components(mask):
    """8-connected parts of `mask`: (labels (H, W) int32, count)."""
    n, labels = cv2.connectedComponents(mask.astype(np.uint8), connectivity=8)
    return labels, n - 1

