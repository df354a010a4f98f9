"""The two-light model as a second mask cue: what the red and green lights can make.

Under a red half-space light from +x and a green one from +y a Lambertian
object of albedo (A_r, A_g) (times the exposure) shows, in linear light,
red = A_r (1 + n_x) / 2 and green = A_g (1 + n_y) / 2 and no blue. So its
implied normal (2 red / A_r - 1, 2 green / A_g - 1) lies in the unit disk and
its blue is near zero. A warm backdrop (wood, terracotta, a red cloth) has the
object's hue but breaks one of the two: it has some blue, or it is too dark or
too saturated for its chromaticity (a dark red of little green would need
normals outside the disk). That is what GrabCut, which only sees colours,
cannot know.
"""

import dataclasses
import warnings

import cv2
import numpy as np

from ._mask import _clean, components, nearest_source, run_grabcut

# The implied normal's length may exceed 1 by this much on the object (noise,
# JPEG, a levels error at the rim, where |n_xy| = 1); blue may reach this share
# of max(red, green) in linear light (JPEG's chroma bleeds the backdrop's blue
# a few pixels in). Measured on the test scenes: the object's 99th percentile
# is 0.14 and its 90th 0.007 (camera photos, JPEG 85).
TAU_EXCESS = 0.15
TAU_BLUE = 0.015
# A region of the mask is backdrop-like where more than DENSE of the pixels in
# a window of 1.5 % of the shorter side (at least 7 px) break the model; the
# second GrabCut pass runs when such regions cover more than TRIGGER of the
# mask, and photo_to_shapemap warns when the uncertain area exceeds WARN_SHARE.
DENSE = 0.5
TRIGGER = 0.005
WARN_SHARE = 0.01
ALBEDO_PERCENTILE = 99.5


class MaskUncertainWarning(UserWarning):
    """The automatic mask and the lighting model disagree over part of the object.

    ``pixels`` is the uncertain area in photo pixels, ``share`` that area over
    the mask's (a fraction, not per cent).
    """

    def __init__(self, message, pixels=0, share=0.0):
        super().__init__(message)
        self.pixels = int(pixels)
        self.share = float(share)


@dataclasses.dataclass(frozen=True)
class MaskUncertainty:
    """Where an automatic mask is uncertain (:func:`grabcut_mask`, ``return_uncertain=True``).

    ``where`` (H, W) bool are the pixels, ``pixels`` their count and
    ``share`` their count over the mask's (a fraction).
    """

    where: np.ndarray
    pixels: int
    share: float

    def message(self):
        return (f"the automatic mask is uncertain over {self.pixels} px ({100 * self.share:.1f}% of "
                f"the mask): there the backdrop looks lit like the object or the object unlike it; "
                f"check the mask (--save-mask) or pass --clean-plate or --mask")


def _window(shape):
    return max(3, int(round(0.015 * min(shape))))


def _albedo_map(lin, mask):
    """Per pixel (A_r, A_g): the top linear red and green of the nearest part of `mask`.

    Parts are 8-connected after shrinking `mask` by 1 % of the shorter side
    (as the levels split them), so a thin bridge does not join two objects of
    different albedo; each pixel of `mask` belongs to the nearest part, and a
    part's top is the ALBEDO_PERCENTILE-th percentile over its pixels.
    """
    k = 2 * max(2, int(0.01 * min(mask.shape))) + 1
    core = cv2.erode(mask.astype(np.uint8), cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k)))
    core = core.astype(bool)
    if core.sum() < 16:
        core = mask
    labels, n = components(core)
    where, source = nearest_source(labels > 0)
    labels[where] = labels.ravel()[source]
    rg = lin[:, :, :2]
    whole = np.percentile(rg[mask], ALBEDO_PERCENTILE, axis=0)
    table = np.tile(whole, (n + 1, 1)).astype(np.float32)
    if n > 1:  # each part's top over the part's pixels of `mask`, its outline included
        part = np.where(mask, labels, 0)
        counts = np.bincount(part.ravel(), minlength=n + 1)
        for i in np.nonzero(counts[1:] >= 16)[0] + 1:
            table[i] = np.percentile(rg[part == i], ALBEDO_PERCENTILE, axis=0)
    return np.maximum(table[labels], 1e-4)


def lighting_consistent(lin, mask, *, tau_excess=TAU_EXCESS, tau_blue=TAU_BLUE):
    """Pixels the two lights can make on an object of the albedo of `mask`'s nearest part.

    Parameters
    ----------
    lin : (H, W, 3) float32
        Linear RGB.
    mask : (H, W) bool
        A first mask of the object(s); its parts give the albedos.
    tau_excess, tau_blue : float
        Tolerances: the implied normal may be ``1 + tau_excess`` long, the
        linear blue ``tau_blue`` max(red, green).

    Returns
    -------
    consistent : (H, W) bool

    Notes
    -----
    Two rounds: the albedos from `mask`, then from its consistent pixels only
    (a warm backdrop taken into the mask joins objects and lowers nothing,
    but removing it splits the parts again).

    Examples
    --------
    A ball of albedo 0.8 lit as the model says, on a dark red cloth
    (linear (0.2, 0.01, 0.005)) that a first mask took in:

    >>> v, u = np.mgrid[1:-1:48j, -1:1:48j]
    >>> ball = u**2 + v**2 < 0.5
    >>> nx, ny = u / 0.5**0.5, v / 0.5**0.5
    >>> lin = np.zeros((48, 48, 3), np.float32)
    >>> lin[...] = (0.2, 0.01, 0.005)
    >>> lin[ball, 0], lin[ball, 1], lin[ball, 2] = 0.4 * (1 + nx[ball]), 0.4 * (1 + ny[ball]), 0
    >>> ok = lighting_consistent(lin, ball | (v < -0.4))
    >>> bool(ok[ball].all()), bool(ok[v < -0.8].any())
    (True, False)
    """
    ok = mask
    for _ in range(2):
        base = mask & ok if (mask & ok).sum() >= 16 else mask
        albedo = _albedo_map(lin, base)
        implied = 2 * lin[:, :, :2] / albedo - 1
        excess = np.hypot(implied[:, :, 0], implied[:, :, 1]) - 1
        blue = lin[:, :, 2] / np.maximum(lin[:, :, :2].max(axis=2), 1e-4)
        ok = (excess < tau_excess) & (blue < tau_blue)
    return ok


def _share(sel, within, radius):
    """Per pixel, the share of `within`'s pixels in a square window that are in `sel`."""
    k = (2 * radius + 1, 2 * radius + 1)
    a = cv2.boxFilter(sel.astype(np.float32), -1, k, normalize=False)
    b = cv2.boxFilter(within.astype(np.float32), -1, k, normalize=False)
    return a / np.maximum(b, 1)


def _depth(mask):
    """Distance of each pixel to the other side of `mask`'s outline (px, inside and out)."""
    inside = cv2.distanceTransform(mask.astype(np.uint8), cv2.DIST_L2, 3)
    outside = cv2.distanceTransform((~mask).astype(np.uint8), cv2.DIST_L2, 3)
    return inside, outside


def refine_with_lighting(small8, fg, lin, *, iterations=2):
    """GrabCut's mask checked against the two-light model; a second pass where it fails.

    Parameters
    ----------
    small8 : (h, w, 3) uint8
        GrabCut's working copy as it takes it (sRGB codes, BGR).
    fg : (h, w) bool
        The first pass's mask.
    lin : (h, w, 3) float32
        The working copy in linear light.

    Returns
    -------
    fg : (h, w) bool
        Unchanged unless backdrop-like regions (more than DENSE of a window
        breaking the model, the outline's own pixels left out) cover more than
        TRIGGER of it: then GrabCut runs again with them as background (certain
        where they break the model, probable elsewhere), so its colour models
        learn the backdrop's colours.
    uncertain : (h, w) bool
        Where the model and the mask still disagree, away from the outline's
        2-px zone (JPEG's chroma and mixed pixels live there): backdrop-like
        regions kept in the mask, and model-like regions just outside it
        (within two windows of the outline).
    """
    radius = _window(fg.shape)
    ok = lighting_consistent(lin, fg)
    inside, _ = _depth(fg)
    bad = fg & ~ok & (inside > 1)
    dense = fg & (_share(bad, fg, radius) > DENSE)
    dense = _clean(dense, radius=1, min_fraction=0.0005) & fg
    if dense.sum() > TRIGGER * fg.sum():
        seed = np.where(fg, cv2.GC_PR_FGD, cv2.GC_PR_BGD).astype(np.uint8)
        seed[dense] = cv2.GC_PR_BGD
        seed[dense & ~ok] = cv2.GC_BGD
        refined = run_grabcut(small8, seed, iterations=iterations)
        if refined.any():
            fg = refined
            ok = lighting_consistent(lin, fg)
    edge = 2
    inside, outside = _depth(fg)
    kept = fg & ~ok & (inside > edge)
    kept &= _share(kept, fg, radius) > DENSE
    near = ~fg & (outside > edge) & (outside <= 2 * radius)
    missed = near & ok
    missed &= _share(missed, near, radius) > DENSE
    return fg, kept | missed


def uncertainty(where, mask):
    """A :class:`MaskUncertainty` of the pixels `where` against `mask`'s area."""
    pixels = int(where.sum())
    return MaskUncertainty(where=where, pixels=pixels, share=pixels / max(int(mask.sum()), 1))


def warn_if_uncertain(report, *, stacklevel=3):
    """Warn (MaskUncertainWarning) when `report`'s share exceeds WARN_SHARE."""
    if report is not None and report.share > WARN_SHARE:
        warnings.warn(MaskUncertainWarning(report.message(), report.pixels, report.share),
                      stacklevel=stacklevel)
