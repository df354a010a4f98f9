"""Blur by a mip pyramid with a per-pixel level, as GPUs do (trilinear lookups).

Level 0 is the image itself (σ = 0); level k ≥ 1 is a Gaussian of
σ_k = 2^((k − 1)/2) pixels (two levels per octave: 1, 1.41, 2, 2.83, 4, …),
stored at 1/f_k of the size with f_k the largest power of two that keeps
σ_k ≥ 2 stored pixels: stored pixel j of level k covers level-0 pixels
[j·f_k, (j + 1)·f_k) of the image extended by a margin. Levels are stored as
16-bit integers (steps of 1/65535: at most 7.6e-6 off, 1/257 of half an 8-bit
code), which halves their memory; float32 RGBA would make remap faster, but a
one-shot render would pay for touching 2.7 times the fresh pages (measured: a
batch's frames 30 % more CPU). A lookup with blur σ blends the two levels
around it with the weight that makes the blend's variance σ², so a constant σ
that falls on a level is that level's Gaussian and one between levels is close to it.

A pyramid builds only what its lookups need: the levels up to the largest σ
asked for, over a *window*: the part of the image the lookups reach, widened
by what the blurs of those levels reach, aligned to the coarsest level's
pixels. Inside the window every stored value is bit for bit what a build over
the whole image gives, so a render never depends on what was built before it.
"""

import math
import weakref

import cv2
import numpy as np

from . import _compiled, _workers
from ._dtype import to_codes
from ._sample import edge_mode, sample


_UNIT = np.float32(1 / 65535)  # value of one step of the stored levels
_FOLD_MODES = {cv2.BORDER_REPLICATE: 0, cv2.BORDER_REFLECT: 1, cv2.BORDER_WRAP: 2}


def _to_codes(image, out):
    """Write float32 `image` into uint16 `out` as rint(clip(image, 0, 1)·65535)
    (`out` may have a fourth channel, unused, where `image` has three)."""
    if out.shape[2] != image.shape[2]:  # RGB into RGBA storage
        cv2.cvtColor(to_codes(image, 16), cv2.COLOR_RGB2RGBA, dst=out)
    elif image.size > 4 and out.strides[1:] == (2 * out.shape[2], 2):
        # each row of `out` (a window of an atlas) is contiguous: OpenCV writes it in place,
        # saturating and rounding half to even (to_codes), with no temporary
        flat = image.reshape(image.shape[0], -1)
        cv2.multiply(flat, 65535.0, dst=out.reshape(flat.shape), dtype=cv2.CV_16U)
    else:
        out[...] = to_codes(image, 16)


def sigma_of_level(k):
    """The blur σ (level-0 pixels) of pyramid level k."""
    return 0.0 if k == 0 else 2.0 ** ((k - 1) / 2)


def factor_of_level(k):
    """How many level-0 pixels one stored pixel of level k spans (a power of two)."""
    # σ ≥ 2 stored pixels: then the bilinear tent, which depends on the sub-pixel
    # phase, stays small beside the blur (σ ≥ √2 measured 3× less accurate)
    return 1 if k == 0 else max(1, 2 ** int(math.floor(math.log2(sigma_of_level(k) / 2) + 1e-9)))


def level_of_sigma(sigma):
    """Fractional pyramid level λ for blur σ (pixels); σ may be an array.

    The integer part names the lower level, the fraction is the weight of the
    upper one, chosen so that the blend's variance is σ².

    Examples
    --------
    >>> level_of_sigma(np.array([0.0, 0.5, 1.0, 2.0, 8.0]))
    array([0.  , 0.25, 1.  , 3.  , 7.  ], dtype=float32)
    """
    s = np.asarray(sigma, np.float32)
    s2 = s * s
    with np.errstate(divide="ignore"):
        k = np.where(s < 1, 0, 1 + np.floor(2 * np.log2(np.maximum(s, 1)) + 1e-6))
    lo2 = np.where(k == 0, 0, np.exp2(k - 1))  # σ_k²
    frac = np.where(k == 0, s2, s2 / np.maximum(lo2, 1) - 1)
    return (k + np.clip(frac, 0, 1)).astype(np.float32)


def _stored_variance(k):
    # The truth a lookup is compared with is a Gaussian looked up bilinearly at
    # full size; a lookup in a level of factor f adds the variance of a wider
    # tent (on average over sub-pixel phases f²/6 rather than 1/6): store less.
    return sigma_of_level(k) ** 2 - (factor_of_level(k) ** 2 - 1) / 6


def _to_float(codes, channels):
    """uint16 codes (as remap returns them) -> float32 (h, w, channels) values (recycled arrays)."""
    h, w = codes.shape[:2]
    if codes.ndim == 3 and codes.shape[2] != channels:  # RGBA storage of RGB
        codes = cv2.cvtColor(codes, cv2.COLOR_RGBA2RGB, dst=_workers.empty((h, w, channels), np.uint16))
    out = _workers.empty((h, w, channels))
    if codes.size <= 4:  # OpenCV would take so small an array beside a number for a scalar
        np.multiply(codes.reshape(out.shape), _UNIT, out=out)
    else:
        cv2.multiply(codes.reshape(h, -1), float(_UNIT), dst=out.reshape(h, -1), dtype=cv2.CV_32F)
    return out


class _Spare:
    """Atlases of pyramids that are gone, for the next pyramid of the same size
    (a batch's frames, a sweep): a fresh one costs a page fault per 4 KB touched,
    most of a cold build's storing. Lookups read only what their window stored,
    so an atlas is reused as it is, not cleared. At most two, 512 MB in all."""

    LIMIT = 512 << 20

    def __init__(self):
        self.arrays = []

    def take(self, shape):
        for i, a in enumerate(self.arrays):
            if a.shape == shape:
                return self.arrays.pop(i)
        return np.zeros(shape, np.uint16)  # pages mapped on first touch

    def give(self, array):
        if array.nbytes <= self.LIMIT:
            self.arrays = ([array] + self.arrays)[:2]
            while sum(a.nbytes for a in self.arrays) > self.LIMIT:
                self.arrays.pop()


_SPARE = _Spare()


#: From this many pixels on, OpenCV (5.1) spreads one GaussianBlur over its own threads,
#: faster than bands (a 1208x1408x3 level at σ 1: 3.0 against 3.9 ms); below, it runs
#: on one core and the bands win (604x704x3 at σ 1.35: 1.75 against 2.08 ms).
_OWN_THREADS = 1 << 20


def _gaussian(image, sigma, border, *, bands=None):
    """cv2.GaussianBlur, in row bands on the worker threads where OpenCV would run it on one core.

    Each band is blurred with a halo of rows that covers the kernel and then
    cropped, so the result is bit for bit the one-call blur. Bands are at most
    about 512 rows, so that the bands' own copies stay small beside the image.
    `bands` True or False forces the choice (benchmarks/bench_cold.py compares them).
    """
    h = image.shape[0]
    n = _workers.threads()
    if bands is None:
        bands = image.size >= 1 << 19 and h * image.shape[1] < _OWN_THREADS
    if n == 1 or not bands:
        return cv2.GaussianBlur(image, (0, 0), sigma, borderType=border)
    halo = int(math.ceil(4 * sigma)) + 2
    n = max(n, h // max(512, 16 * halo))
    cuts = [h * i // n for i in range(n + 1)]
    out = np.empty_like(image)

    def band(i):
        r0, r1 = cuts[i], cuts[i + 1]
        a0, a1 = max(0, r0 - halo), min(h, r1 + halo)
        res = cv2.GaussianBlur(image[a0:a1], (0, 0), sigma, borderType=border)
        out[r0:r1] = res[r0 - a0 : r1 - a0]

    _workers.run(band, range(n))
    return out


#: A level of more values than this is blurred in place, on one core (8K: saves
#: two copies of the level, about 400 MB).
_IN_PLACE_VALUES = 1 << 26


def _blur(image, sigma, border, *, in_place=True):
    """`image` blurred by σ = sigma pixels; a large one is overwritten in place (if `in_place`)."""
    if sigma <= 0:
        return image
    if in_place and image.size >= _IN_PLACE_VALUES and border != cv2.BORDER_WRAP and image.flags.c_contiguous:
        return cv2.GaussianBlur(image, (0, 0), sigma, dst=image, borderType=border).reshape(image.shape)
    if border == cv2.BORDER_WRAP:  # GaussianBlur has no wrap: pad periodically, blur, crop
        pad = int(math.ceil(4 * sigma))
        big = cv2.copyMakeBorder(image, pad, pad, pad, pad, cv2.BORDER_WRAP)
        out = _gaussian(big, sigma, cv2.BORDER_REFLECT)
        out = out[pad:-pad, pad:-pad]
    else:
        out = _gaussian(image, sigma, border)
    return out.reshape(image.shape)


_TOP = 15  # the last level: the margin must stay ≥ 1 stored pixel (factor ≤ PAD): σ = 128
_PAD = 64
_ALIGN = factor_of_level(_TOP)  # windows start on a pixel of every level


def _steps():
    """Per level n ≥ 1: (σ of its blur, in its own pixels; halve the previous level first?).

    A halving level is the 2×2 area average of the previous level, then a blur at
    the new size: the previous level is blurred by σ ≥ 2.83 of its pixels already,
    so what the average folds over is below 1e-6 of the amplitude, and the blur
    runs on a quarter of the pixels (blurring first, at the previous size, cost a
    full-size pass with the widest kernel of the cascade). Measured against the
    exact Gaussian, level 5 of white noise is 5.9e-6 off either way.
    """
    steps = [(0.0, False)]
    for n in range(1, _TOP + 1):
        f_prev, f = factor_of_level(n - 1), factor_of_level(n)
        grow = _stored_variance(n) - _stored_variance(n - 1)  # level-0 px²
        if f == f_prev:
            steps.append((math.sqrt(grow) / f, False))
        else:  # the 2×2 area average adds (1/4)·f_prev² level-0 px²
            steps.append((math.sqrt(max(grow - 0.25 * f_prev**2, 0)) / f, True))
    return steps


_STEPS = _steps()


def _reaches():
    """Per level: how far (level-0 px) building it and looking it up reaches beyond
    the looked-up position: the kernels of the cascade up to it (≤ 4σ + 2 stored
    pixels each, in the pixels of the level blurred, the wrap padding included; a
    halving adds a pixel of the level before) plus a bilinear footprint of two pixels."""
    out, halo = [], 0
    for n in range(_TOP + 1):
        sigma, halve = _STEPS[n]
        if n:
            halo += (int(math.ceil(4 * sigma)) + 2) * factor_of_level(n) + halve * factor_of_level(n - 1)
        out.append(halo + 2 * factor_of_level(n) + 1)
    return out


_REACH = _reaches()


class BlurPyramid:
    """A lazily built Gaussian mip pyramid of one image, for blurred lookups.

    Parameters
    ----------
    image : (H, W, C) float32
    edge : {'clamp', 'reflect', 'wrap'}
        How the blur and the lookups treat the outside of the image.

    Examples
    --------
    >>> img = np.zeros((64, 64, 1), np.float32); img[32, 32] = 1
    >>> pyr = BlurPyramid(img)
    >>> f = factor_of_level(7)   # σ = 8, stored at a quarter of the size
    >>> f, round(float(pyr.level(7).sum() / 65535 * f * f), 2)   # mass is kept (16-bit codes)
    (4, 1.0)
    """

    #: Margin (level-0 pixels) added around the image before blurring: cascading
    #: blurs with a replicated border is not one blur of the replicated image,
    #: so blurred levels are built from the image extended by its edge mode.
    PAD = _PAD
    #: The last level: the margin must stay ≥ 1 stored pixel (factor ≤ PAD): σ = 128.
    TOP = _TOP

    def __init__(self, image, *, edge="clamp"):
        self.edge = edge
        self._border = edge_mode(edge)
        self._image = image if image.ndim == 3 else image[:, :, None]
        h, w = self._image.shape[:2]
        self._sizes = [(-(-(h + 2 * _PAD) // factor_of_level(k)), -(-(w + 2 * _PAD) // factor_of_level(k)))
                       for k in range(_TOP + 1)]
        self._offsets, self._atlas_hw = _pack(self._sizes)
        self._levels = None  # per level, the whole (padded) level: views into the atlas if there is one
        self._built = None  # the _Window built so far
        self._lookups = 0
        self._blurred = {}  # σ -> the image blurred exactly (_blurred_lookup), the last two
        self._sharp_rgba = None  # the image as RGBA (_sharp_lookup)

    def _storage(self, channels=None):
        """The levels' storage, laid out for the whole image. np.zeros maps pages on
        first touch, so what no window fills costs no memory; and since a position's
        atlas coordinate does not depend on the window, neither does its lookup."""
        if self._levels is None:
            c = channels or self._image.shape[2]
            height, width = self._atlas_hw
            self._atlas = None
            if height < 32000 and width < 32000:  # remap's fixed-point coordinates stop at 32767
                self._atlas = _SPARE.take((height, width, c))
                self._give_back = weakref.finalize(self, _SPARE.give, self._atlas)
                self._levels = [self._atlas[y : y + hk, x : x + wk]
                                for (y, x), (hk, wk) in zip(self._offsets, self._sizes)]
            else:
                self._levels = [np.zeros((hk, wk, c), np.uint16) for hk, wk in self._sizes]
        return self._levels

    def _rgba(self):
        """Re-store RGB levels as RGBA when the pyramid is looked up a second time
        (warm): OpenCV's remap of four 16-bit channels is twice as fast as of three,
        with the same values; the first (cold) lookup does not pay for the copy."""
        self._lookups += 1
        win = self._built
        if self._lookups != 2 or win is None or self._image.shape[2] != 3:
            return
        rgb, self._levels = self._levels, None
        if self._atlas is not None:  # the RGB atlas is free once copied
            self._give_back.detach()
            rgb_atlas = self._atlas
        self._storage(channels=4)
        for k in range(win.kmin, win.top + 1):
            f = factor_of_level(k)
            (h, w), y, x = win._size(k), win.box[0] // f, win.box[2] // f
            cv2.cvtColor(rgb[k][y : y + h, x : x + w], cv2.COLOR_RGB2RGBA, dst=self._levels[k][y : y + h, x : x + w])
        if self._atlas is not None:
            del rgb
            _SPARE.give(rgb_atlas)

    def _window(self, bounds, top):
        """The padded-image window (y0, y1, x0, x1) that lookups within `bounds`
        (rmin, rmax, cmin, cmax, image pixels, folded) at levels ≤ top need."""
        h, w = self._image.shape[:2]
        reach = _REACH[top]
        out = []
        for lo, hi, n in ((bounds[0], bounds[1], h), (bounds[2], bounds[3], w)):
            full = n + 2 * _PAD
            a = max(0, (math.floor(lo) + _PAD - reach) // _ALIGN * _ALIGN)
            b = min(full, -(-(math.ceil(hi) + _PAD + 1 + reach) // _ALIGN) * _ALIGN)
            # wrap and reflect extend the image from its far side or from up to PAD
            # pixels inside: a window that needs the margin takes the whole axis
            if self._border != cv2.BORDER_REPLICATE and (a < _PAD or b > n + _PAD):
                a, b = 0, full
            out += [a, b]
        return tuple(out)

    def _ensure(self, bounds, top, kmin):
        """Make levels kmin..top stored over a window covering `bounds`; return it."""
        top = min(top, _TOP)
        kmin = min(kmin, top)
        want = self._window(bounds, top)
        old = self._built
        if old is not None and old.covers(want) and kmin >= old.kmin:
            if top > old.top:
                old.extend(top)
            return old
        if old is not None:  # grow: the union of both windows, a level of headroom
            want = (min(want[0], old.box[0]), max(want[1], old.box[1]),
                    min(want[2], old.box[2]), max(want[3], old.box[3]))
            top, kmin = max(top, min(old.top + 1, _TOP)), min(kmin, old.kmin)
            want = tuple(np.maximum(want, 0))
            self._built = None
        self._built = _Window(self, want, kmin, top)
        return self._built

    def level(self, k):
        """The image at level k (uint16 codes), built over the whole image (kept); k ≥ 1 includes the margin."""
        if k == 0:
            return self._image
        if k > _TOP:
            raise ValueError(f"blur beyond level {_TOP} (sigma 128) is not supported")
        h, w = self._image.shape[:2]
        self._ensure((-_PAD, h + _PAD, -_PAD, w + _PAD), k, k)
        return np.array(self._levels[k][:, :, : self._image.shape[2]])  # uint16 codes, a copy

    # -- lookups ---------------------------------------------------------------
    def sample(self, cols, rows, sigma=0.0):
        """Look up the image blurred by `sigma` at (cols, rows).

        Parameters
        ----------
        cols, rows : (h, w) float32
            Positions in pixels of level 0.
        sigma : float or (h, w) float32
            Gaussian σ in pixels, constant or per pixel.

        Returns
        -------
        out : (h, w, C) float32
            With σ = 0 everywhere this is exactly the unblurred bilinear lookup.
        """
        self._rgba()
        h, w = cols.shape
        step = max(1, _BAND_PIXELS // max(1, w))
        if h <= step:
            return self._sample(cols, rows, sigma)
        # Many lookups (8K): build once for all, then look up a band of rows at a
        # time, so that the temporaries are a band's, not the whole box's. (Bands on
        # worker threads measured slower at 512² and 1080p: OpenCV's own threads
        # already share remap and the blends, and the two fight for the cores.)
        need = _levels_needed(sigma)
        if need is not None and not self._exact(sigma):
            self._ensure(self._reach(cols, rows), need[1], need[0])
        out = _workers.empty((h, w, self._image.shape[2]))
        for r in range(0, h, step):
            part = slice(r, r + step)
            self._sample(cols[part], rows[part], sigma if np.ndim(sigma) == 0 else sigma[part], out=out[part])
        return out

    def sample_moved(self, origin, dcols, drows, field, *, move, blur, sigma_range, levels=False, grid=None):
        """:meth:`sample` at (c₀ + j + move[0]·dcols, r₀ + i + move[1]·drows) for pixel (i, j)
        with blur σ = blur[0] + blur[1]·field (blur[1] ≥ 0), all (h, w) float32: a refraction
        of the box whose top-left pixel is image pixel `origin` = (r₀, c₀). With the compiled
        passes the positions and σ are never arrays; `sigma_range` is σ's (min, max), which
        the caller knows without a pass over σ. With `levels`, the result may be a
        :class:`TwoLevels` (the compiled passes), not yet blended. Where the positions must
        be arrays (no compiled passes, a box beyond one band), `grid()` gives the box's
        (rows, cols) grid if the caller keeps one (else it is made here).
        """
        h, w = field.shape
        need = _levels_between(*sigma_range)
        if not (need is not None and h * w <= _BAND_PIXELS and self._uses_compiled()):
            rows, cols = (grid() if grid is not None else
                          np.mgrid[origin[0] : origin[0] + h, origin[1] : origin[1] + w].astype(np.float32))
            cols = cv2.scaleAdd(dcols, move[0], cols, dst=_workers.empty((h, w)))
            rows = cv2.scaleAdd(drows, move[1], rows, dst=_workers.empty((h, w)))
            sigma = cv2.addWeighted(field, blur[1], field, 0.0, blur[0], dst=_workers.empty(field.shape))
            return self.sample(cols, rows, sigma)
        self._rgba()
        kmin, top = need
        s2max = sigma_of_level(_TOP) ** 2 if top == _TOP else math.inf
        # the atlas places do not depend on the window, so it is built after, around the
        # bounds found on the way (and a wider one built before holds these levels too)
        maps, bounds = _compiled.moved_maps(
            [t[0] for t in _level_tables(self._offsets, kmin, top)], origin, dcols, drows, field,
            move=move, blur=blur, s2max=s2max, small=kmin == 0, size=self._image.shape[:2],
            mode=_FOLD_MODES[self._border])
        return self._ensure(bounds, top, kmin).remap_blend(*maps, blend=not levels)

    def _uses_compiled(self):
        """Whether lookups go through the compiled passes: the extension is there and the
        levels lie in one atlas (they do unless it would pass remap's 32767 rows)."""
        return _compiled.AVAILABLE and self._storage() is not None and self._atlas is not None

    def _reach(self, cols, rows):
        """(rmin, rmax, cmin, cmax) holding every folded position of (cols, rows)."""
        out = []
        for x, n in ((rows, self._image.shape[0]), (cols, self._image.shape[1])):
            lo, hi = cv2.minMaxLoc(x)[:2]
            if self._border == cv2.BORDER_REPLICATE:
                lo, hi = min(max(lo, 0), n - 1), min(max(hi, 0), n - 1)
            elif not (-0.5 <= lo and hi < n - 0.5):  # folded, they may fall anywhere
                lo, hi = -0.5, n - 0.5
            out += [lo, hi]
        return tuple(out)

    def _sample(self, cols, rows, sigma, out=None):
        """Lookups of one band (into `out`, if given)."""
        result = self._lookup(cols, rows, sigma, out)
        if out is None or result is out:
            return result
        out[...] = result
        return out

    def _lookup(self, cols, rows, sigma, out=None):
        need = _levels_needed(sigma)
        if need is None:  # σ = 0: the image itself
            return self._sharp_lookup(cols, rows)
        kmin, top = need
        if self._exact(sigma):
            return self._blurred_lookup(cols, rows, float(sigma))
        s2max = sigma_of_level(_TOP) ** 2 if top == _TOP else math.inf
        if np.ndim(sigma) and self._uses_compiled():
            win = self._ensure(self._reach(cols, rows), top, kmin)
            return win.trilinear_compiled(cols, rows, sigma, s2max=s2max, small=kmin == 0, out=out)
        fc, fr = self._fold(cols, rows)
        win = self._ensure(_bounds(fc, fr), top, kmin)
        if np.ndim(sigma) == 0:
            lam = min(float(level_of_sigma(float(sigma))), float(_TOP))
            k = min(int(math.floor(lam)), _TOP - 1)
            frac = lam - k
            if k == 0:
                got = sample(self._image, cols, rows, edge=self.edge)
            else:
                got = win.sample_level(k, fc, fr)
            if frac > 0:
                got = cv2.addWeighted(got, 1 - frac, win.sample_level(k + 1, fc, fr), frac, 0)
            return got.reshape(cols.shape + (-1,))
        s2 = cv2.multiply(sigma, sigma, dst=_workers.empty(sigma.shape))
        if top == _TOP:
            np.minimum(s2, np.float32(s2max), out=s2)
        lo, frac = _levels_of_variance(s2, small=kmin == 0)
        if self._atlas is None:
            return win.sample_by_level(lo, frac, top, cols, rows, fc, fr)
        return win.trilinear(lo, frac, fc, fr, out)

    def _sharp_lookup(self, cols, rows):
        """The image itself at (cols, rows). An RGB image of at most half as many pixels as
        the lookups (an environment) is looked up as RGBA, made once: OpenCV's remap of
        four float channels takes half the time of three, same values."""
        image = self._image
        h, w = image.shape[:2]
        if image.shape[2] != 3 or 2 * h * w > cols.size:
            return sample(image, cols, rows, edge=self.edge)
        if self._sharp_rgba is None:
            self._sharp_rgba = cv2.cvtColor(image, cv2.COLOR_RGB2RGBA)
        got = sample(self._sharp_rgba, cols, rows, edge=self.edge)
        return cv2.cvtColor(got, cv2.COLOR_RGBA2RGB, dst=_workers.empty(cols.shape + (3,)))

    def _exact(self, sigma):
        """Whether lookups with blur `sigma` go to the exactly blurred image (:meth:`_blurred_lookup`)."""
        return (np.ndim(sigma) == 0 and 0 < sigma <= _DIRECT_SIGMA and self._border != cv2.BORDER_REPLICATE
                and self._image.shape[0] * self._image.shape[1] <= _DIRECT_PIXELS)

    def _blurred_lookup(self, cols, rows, sigma):
        """One σ everywhere, a small image (an environment's gloss): the image blurred by σ
        exactly, once (the last two σ kept), and one lookup in it; cheaper than a
        pyramid's levels, their two lookups and their blend, and exact. Wrap and
        reflect only: their extension of a blurred image is the blur of the extended
        image, while clamp's is not (the pyramid blurs the clamped margin)."""
        if sigma not in self._blurred:
            image = _blur(self._image, sigma, self._border, in_place=False)  # never the caller's image
            if image.shape[2] == 3:  # remap of four float channels is twice as fast as of three
                image = cv2.cvtColor(image, cv2.COLOR_RGB2RGBA)
            self._blurred = dict(list(self._blurred.items())[-1:] + [(sigma, image)])
        got = sample(self._blurred[sigma], cols, rows, edge=self.edge)
        if got.shape[2] != self._image.shape[2]:
            got = cv2.cvtColor(got, cv2.COLOR_RGBA2RGB)
        return got.reshape(cols.shape + (-1,))

    def _fold(self, cols, rows):
        """Bring positions into the image by the edge mode (the margin covers bilinear's reach)."""
        h, w = self._image.shape[:2]
        clamp = self._border == cv2.BORDER_REPLICATE
        out = []
        for x, n in ((cols, w), (rows, h)):
            lo, hi = cv2.minMaxLoc(x)[:2] if x.size and x.ndim == 2 else (-1, n)
            # inside already (a lens over a photo's middle, a sphere reflection): no pass
            if (0 <= lo and hi <= n - 1) if clamp else (-0.5 <= lo and hi < n - 0.5):
                out.append(x)
            elif clamp:
                out.append(np.clip(x, 0, n - 1, out=_workers.empty(x.shape)))
            elif self._border == cv2.BORDER_WRAP:
                out.append(np.mod(x + 0.5, n, dtype=np.float32) - np.float32(0.5))
            else:  # half-sample symmetric, period 2n
                t = np.mod(x + 0.5, 2 * n, dtype=np.float32)
                out.append(np.minimum(t, 2 * n - t) - np.float32(0.5))
        return out


#: Lookups of more pixels than this are made a band of rows at a time.
_BAND_PIXELS = 1 << 21
#: Images of at most this many pixels are blurred exactly for a constant σ of at most
#: _DIRECT_SIGMA (wrap, reflect; a wider kernel costs more than the pyramid's levels).
_DIRECT_PIXELS = 1 << 20
_DIRECT_SIGMA = 16.0


def _levels_needed(sigma):
    """(kmin, top): the stored levels that lookups with blur `sigma` (a number or
    a float32 array) use; None when σ = 0 everywhere (the image itself)."""
    if np.ndim(sigma) == 0:
        lam = min(float(level_of_sigma(float(sigma))), float(_TOP))
        k = min(int(math.floor(lam)), _TOP - 1)
        top = k + 1 if lam > k else k
        return None if top == 0 else (max(k, 1), top)
    return _levels_between(*cv2.minMaxLoc(sigma)[:2])


def _levels_between(smin, smax):
    """:func:`_levels_needed` for blurs σ anywhere in [smin, smax]."""
    top = min(int(math.ceil(float(level_of_sigma(smax)))), _TOP)
    kmin = min(int(math.floor(float(level_of_sigma(smin)))), top)
    return None if top == 0 else (kmin, top)


def _bounds(fc, fr):
    """(rmin, rmax, cmin, cmax) of folded positions."""
    rmin, rmax = cv2.minMaxLoc(fr)[:2]
    cmin, cmax = cv2.minMaxLoc(fc)[:2]
    return rmin, rmax, cmin, cmax


def _levels_of_variance(s2, *, small=True):
    """Lower level (uint8) and the upper one's weight for blur variances `s2`
    (float32 ≥ 0, overwritten): :func:`level_of_sigma` read off the float's bits.

    For σ² = m·2^E (m in [1, 2)) ≥ 1 the lower level is E and the weight m − 1,
    and E + m is the float's bit pattern as an integer, times 2⁻²³, minus 126 (the
    exponent's bias, 127, less one); below 1 they are 0 and σ², which the bit
    pattern's value never exceeds there: λ = max(bits·2⁻²³ − 126, min(σ², 1)).
    `small=False` says no σ² is below 1.

    Examples
    --------
    >>> lo, frac = _levels_of_variance(np.array([[0.25, 1.0, 3.0, 64.0]], np.float32))
    >>> lo, frac
    (array([[0, 1, 2, 7]], dtype=uint8), array([[0.25, 0.  , 0.5 , 0.  ]], dtype=float32))
    """
    bits = s2.view(np.int32)
    # in double, rounded once to float32: λ to 1e-6 (2⁻²⁰ at λ = 16)
    lam = cv2.addWeighted(bits, 2.0**-23, bits, 0.0, -126.0, dtype=cv2.CV_32F, dst=_workers.empty(s2.shape))
    if small:  # (numpy: OpenCV takes a 1x1 or 4x1 array beside a number for a scalar)
        np.maximum(lam, np.minimum(s2, np.float32(1), out=s2), out=lam)
    lo = _workers.empty(lam.shape, np.uint8)
    np.copyto(lo, lam, casting="unsafe")  # truncated, as astype does
    np.subtract(lam, lo, out=lam)
    return lo, lam


class TwoLevels:
    """A blurred lookup left as its two remapped levels and the upper one's weight, for
    a compiled pass that blends them as it reads them (render/_compiled.py mix_layer):
    the blended image is written and read once fewer. :meth:`values` blends them.

    Attributes
    ----------
    lower, upper : (h, w, stored) uint16
        The two levels' codes (steps of 1/65535), stored ≥ channels.
    frac : (h, w) float32
        The upper level's weight.
    """

    def __init__(self, lower, upper, frac, channels):
        self.lower, self.upper, self.frac, self.channels = lower, upper, frac, channels
        self._values = None

    shape = property(lambda self: self.frac.shape + (self.channels,))

    def values(self):
        """The blended lookup, (h, w, channels) float32 (made once)."""
        if self._values is None:
            self._values = _compiled.blend_levels(self.lower, self.upper, self.frac,
                                                  np.empty(self.shape, np.float32))
        return self._values


def values(lookup):
    """A lookup's (h, w, C) float32 image, whether an array or a :class:`TwoLevels`."""
    return lookup.values() if isinstance(lookup, TwoLevels) else lookup


def _level_tables(offsets, kmin, top):
    """_Window._tables for levels kmin..top of an atlas whose levels lie at `offsets`."""
    lev = np.clip(np.arange(256), kmin, top)
    f = np.array([factor_of_level(k) for k in range(_TOP + 1)], np.float64)[lev]
    y, x = np.array(offsets, np.float64)[lev].T
    scale = (1 / f).astype(np.float32)[None]
    bx = ((_PAD + 0.5) / f - 0.5 + x).astype(np.float32)[None]
    by = ((_PAD + 0.5) / f - 0.5 + y).astype(np.float32)[None]
    return scale, bx, by


class _Window:
    """The cascade of one pyramid over one window of the padded image.

    Levels kmin..top are stored (uint16) into the pyramid's whole-image levels
    over the window; `newest` is the float32 top level, to continue from.
    """

    def __init__(self, pyr, box, kmin, top):
        self._pyr = weakref.ref(pyr)  # no cycle: a pyramid (and its atlas) goes when its last user does
        self.box, self.kmin, self.top = box, kmin, 0
        pyr._storage()
        self.newest = self._base()
        self._store(0)
        self.extend(top)

    pyr = property(lambda self: self._pyr())

    def covers(self, box):
        return (self.box[0] <= box[0] and box[1] <= self.box[1]
                and self.box[2] <= box[2] and box[3] <= self.box[3])

    def _base(self):
        """Level 0 over the window: the image extended by its edge mode, as float32."""
        y0, y1, x0, x1 = self.box
        image, pad = self.pyr._image, _PAD
        h, w = image.shape[:2]
        r0, r1 = max(0, y0 - pad), min(h, y1 - pad)
        c0, c1 = max(0, x0 - pad), min(w, x1 - pad)
        crop = image[r0:r1, c0:c1]
        borders = (r0 - (y0 - pad), (y1 - pad) - r1, c0 - (x0 - pad), (x1 - pad) - c1)
        if not any(borders):
            return np.array(crop)
        return cv2.copyMakeBorder(crop, *borders, self.pyr._border).reshape(
            (y1 - y0, x1 - x0, image.shape[2]))

    def _size(self, k):
        """Level k's size over the window (windows start on a pixel of every level)."""
        y0, y1, x0, x1 = self.box
        f = factor_of_level(k)
        return -(-(y1 - y0) // f), -(-(x1 - x0) // f)

    def _store(self, k):
        if k < self.kmin:
            return
        f = factor_of_level(k)
        h, w = self._size(k)
        y, x = self.box[0] // f, self.box[2] // f
        _to_codes(self.newest, self.pyr._levels[k][y : y + h, x : x + w])

    def extend(self, top):
        """Continue the cascade up to level `top`."""
        border = self.pyr._border
        while self.top < top:
            n = self.top + 1
            sigma, halve = _STEPS[n]
            level = self.newest
            if halve:
                h, w = self._size(n)
                hp, wp = level.shape[:2]
                if (hp, wp) != (2 * h, 2 * w):  # odd: extend by one pixel first (at the padded image's end)
                    level = cv2.copyMakeBorder(level, 0, 2 * h - hp, 0, 2 * w - wp, border).reshape(
                        (2 * h, 2 * w, -1))
                level = cv2.resize(level, (w, h), interpolation=cv2.INTER_AREA).reshape((h, w, -1))
            self.newest = _blur(level, sigma, border)
            self.top = n
            self._store(n)

    def _tables(self):
        """Per level (256 entries, for cv2.LUT): scale and offsets from folded image
        positions to atlas coordinates. Levels above top repeat top (weight 0 there)."""
        key = (self.kmin, self.top)
        if getattr(self, "_table_key", None) != key:
            self._table_key, self._table = key, self._make_tables()
        return self._table

    def _make_tables(self):
        return _level_tables(self.pyr._offsets, self.kmin, self.top)

    def sample_level(self, k, fc, fr):
        """Level k ≥ 1 at folded positions, in place (no atlas needed)."""
        f = factor_of_level(k)
        ac = fc * np.float32(1 / f) + np.float32((_PAD + 0.5) / f - 0.5)
        ar = fr * np.float32(1 / f) + np.float32((_PAD + 0.5) / f - 0.5)
        img = self.pyr._levels[k]
        src = img[:, :, 0] if img.shape[2] == 1 else img
        codes = cv2.remap(src, ac, ar, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        return _to_float(codes, self.pyr._image.shape[2])

    def trilinear(self, lo, frac, fc, fr, out=None):
        """Every pixel's lower and upper level, each fetched by one remap of the atlas
        (into `out`, rows contiguous, if given).

        Temporaries are recycled (render/_workers.py): fresh pages would cost more.
        """
        scale, bx, by = self._tables()
        channels = self.pyr._image.shape[2]
        if out is None:
            out = _workers.empty(fc.shape + (channels,))
        h, w = fc.shape
        samples = []
        upper = np.add(lo, np.uint8(1), out=_workers.empty((h, w), np.uint8))
        s, ac, ar = (_workers.empty((h, w)) for _ in range(3))
        for k in (lo, upper):
            cv2.LUT(k, scale, dst=s)
            cv2.LUT(k, bx, dst=ac)
            cv2.accumulateProduct(fc, s, ac)  # ac += fc·s in one pass
            cv2.LUT(k, by, dst=ar)
            cv2.accumulateProduct(fr, s, ar)
            samples.append(_to_float(self._remap_atlas(ac, ar), channels))
        # blendLinear divides by (w1 + w2 + 1e-5): weights of 1e5 keep that negligible
        w1 = np.multiply(frac, np.float32(1e5), out=s)
        w0 = np.subtract(np.float32(1e5), w1, out=ac)
        if out.strides[1:] == (4 * channels, 4):  # rows contiguous: OpenCV writes into them
            cv2.blendLinear(samples[1], samples[0], w1, w0, dst=out)
        else:
            out[...] = cv2.blendLinear(samples[1], samples[0], w1, w0)
        return out

    def _remap_atlas(self, ac, ar):
        """The atlas at atlas positions (ac, ar): (h, w, stored) uint16 codes (recycled)."""
        atlas = self.pyr._atlas
        h, w = ac.shape
        codes = _workers.empty((h, w, atlas.shape[2]), np.uint16)
        cv2.remap(atlas if atlas.shape[2] > 1 else atlas[:, :, 0], ac, ar, cv2.INTER_LINEAR,
                  dst=codes if atlas.shape[2] > 1 else codes[:, :, 0], borderMode=cv2.BORDER_REPLICATE)
        return codes

    def trilinear_compiled(self, cols, rows, sigma, *, s2max, small, out=None):
        """:meth:`trilinear` from the unfolded positions and σ, with the passes around
        the two remaps compiled (render/_compiled.py), into `out` if given. Variances
        are clamped to `s2max`; `small` says some σ² may be below 1."""
        pyr = self.pyr
        maps = _compiled.trilinear_maps([t[0] for t in self._tables()], cols, rows, sigma, s2max=s2max,
                                        small=small, size=pyr._image.shape[:2], mode=_FOLD_MODES[pyr._border])
        return self.remap_blend(*maps, out=out)

    def remap_blend(self, ac0, ar0, ac1, ar1, frac, out=None, *, blend=True):
        """The atlas remapped at both levels' positions and blended by the upper one's
        weight `frac` (:func:`_compiled.trilinear_maps`'s outputs), into `out` if given;
        without `blend`, the two remapped levels as a :class:`TwoLevels`."""
        channels = self.pyr._image.shape[2]
        h, w = ac0.shape
        got = [self._remap_atlas(ac0, ar0), self._remap_atlas(ac1, ar1)]
        if not blend:
            return TwoLevels(*got, frac, channels)
        return _compiled.blend_levels(*got, frac, _workers.empty((h, w, channels)) if out is None else out)

    def sample_by_level(self, lo, frac, top, cols, rows, fc, fr):
        """Without an atlas: each level over the box of pixels using it."""
        lam = lo + frac
        out = np.zeros(cols.shape + (self.pyr._image.shape[2],), np.float32)
        for k in range(top + 1):
            weight = np.maximum(0, 1 - np.abs(lam - k))
            hit = weight > 0
            if not hit.any():
                continue
            # Only the bounding box of the pixels that use this level is looked up.
            r = np.flatnonzero(hit.any(axis=1))
            c = np.flatnonzero(hit.any(axis=0))
            box = (slice(r[0], r[-1] + 1), slice(c[0], c[-1] + 1))
            if k == 0:
                got = sample(self.pyr._image, cols[box], rows[box], edge=self.pyr.edge)
            else:
                got = self.sample_level(k, np.ascontiguousarray(fc[box]), np.ascontiguousarray(fr[box]))
            out[box] += weight[box][:, :, None] * got
        return out


def _pack(sizes):
    """Atlas places (row, col) per level: full-size levels stacked, then the halved
    levels in pairs side by side (two levels per octave share a size)."""
    offsets, y, width = [], 0, sizes[0][1]
    k = 0
    while k < len(sizes):
        h, w = sizes[k]
        if w == sizes[0][1]:
            offsets.append((y, 0))
            y += h
            k += 1
            continue
        offsets.append((y, 0))
        if k + 1 < len(sizes):
            offsets.append((y, w))
            width = max(width, w + sizes[k + 1][1])
            h = max(h, sizes[k + 1][0])
        y += h
        k += 2
    return offsets, (y, width)
