"""Blur by a mip pyramid with a per-pixel level, as GPUs do (trilinear lookups).

Level 0 is the image itself (σ = 0); level k ≥ 1 is a Gaussian of
σ_k = 2^((k − 1)/2) pixels (two levels per octave: 1, 1.41, 2, 2.83, 4, …),
stored at 1/f_k of the size with f_k the largest power of two that keeps
σ_k ≥ 2 stored pixels. Blurred levels are stored as 16-bit integers (steps of
1/65535, far below what a blur leaves visible), which halves their memory. A lookup with blur σ blends the two levels around it
with the weight that makes the blend's variance σ², so a constant σ that falls
on a level is that level's Gaussian and one between levels is close to it.
"""

import math

import cv2
import numpy as np

from ._sample import edge_mode, sample


_UNIT = np.float32(1 / 65535)  # value of one step of the stored levels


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


def _blur(image, sigma, border):
    if sigma <= 0:
        return image
    if border == cv2.BORDER_WRAP:  # GaussianBlur has no wrap: pad periodically, blur, crop
        pad = int(math.ceil(4 * sigma))
        big = cv2.copyMakeBorder(image, pad, pad, pad, pad, cv2.BORDER_WRAP)
        out = cv2.GaussianBlur(big, (0, 0), sigma, borderType=cv2.BORDER_REFLECT)
        out = out[pad:-pad, pad:-pad]
    else:
        out = cv2.GaussianBlur(image, (0, 0), sigma, borderType=border)
    return out[:, :, None] if out.ndim == 2 else out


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
    PAD = 64
    #: The last level: the margin must stay ≥ 1 stored pixel (factor ≤ PAD): σ = 128.
    TOP = 15

    def __init__(self, image, *, edge="clamp"):
        self.edge = edge
        self._border = edge_mode(edge)
        self._image = image if image.ndim == 3 else image[:, :, None]
        h, w = self._image.shape[:2]
        sizes = [(h + 2 * self.PAD, w + 2 * self.PAD)]
        for k in range(1, self.TOP + 1):
            hh, ww = sizes[-1]
            sizes.append(sizes[-1] if factor_of_level(k) == factor_of_level(k - 1) else ((hh + 1) // 2, (ww + 1) // 2))
        self._sizes = sizes
        self._levels = []  # padded levels 0..n, views into the atlas when there is one
        self._atlas = None

    def _storage(self):
        """Allocate the atlas (all levels stacked) once; np.zeros leaves unused levels unbacked."""
        if self._levels:
            return
        heights = [h for h, _ in self._sizes]
        self._yoff = np.cumsum([0] + heights[:-1])
        if sum(heights) < 32000:  # remap's fixed-point coordinates stop at 32767
            self._atlas = np.zeros((sum(heights), self._sizes[0][1], self._image.shape[2]), np.uint16)
        pad = self.PAD
        padded = cv2.copyMakeBorder(self._image, pad, pad, pad, pad, self._border)
        self._put(0, padded)

    def _put(self, k, image):
        """Store level k (float32 in) as uint16; the float copy is kept only while
        it is the newest, to build the next level from."""
        image = image.reshape(image.shape[0], image.shape[1], -1)
        h, w = self._sizes[k]
        if self._atlas is None:
            view = np.empty((h, w, image.shape[2]), np.uint16)
        else:
            view = self._atlas[self._yoff[k] : self._yoff[k] + h, :w]
        view[...] = np.rint(np.clip(image, 0, 1) * np.float32(65535))
        self._levels.append(view)
        self._newest = image

    def level(self, k):
        """The image at level k (built on first use, then kept); k ≥ 1 includes the margin."""
        if k == 0:
            return self._image
        if k > self.TOP:
            raise ValueError(f"blur beyond level {self.TOP} (sigma 128) is not supported")
        self._storage()
        while len(self._levels) <= k:
            n = len(self._levels)
            prev = self._newest
            f_prev, f = factor_of_level(n - 1), factor_of_level(n)
            grow = _stored_variance(n) - _stored_variance(n - 1)  # level-0 px²
            if f == f_prev:
                self._put(n, _blur(prev, math.sqrt(grow) / f, self._border))
            else:  # blur in the previous level's pixels, then a 2×2 area average (+1/4)
                blurred = _blur(prev, math.sqrt(max(grow / f_prev**2 - 0.25, 0)), self._border)
                h, w = self._sizes[n]
                self._put(n, cv2.resize(blurred, (w, h), interpolation=cv2.INTER_AREA))
        return self._levels[k]

    def _sample_level(self, k, cols, rows):
        img = self.level(k)
        if k > 0:
            if self._border == cv2.BORDER_REPLICATE:
                # clamp looks up the blurred image's own edge, as at level 0
                cols = np.clip(cols, 0, self._image.shape[1] - 1)
                rows = np.clip(rows, 0, self._image.shape[0] - 1)
            pad = self.PAD
            h0, w0 = self._sizes[0]
            h, w = img.shape[:2]
            cols = (cols + (pad + 0.5)) * np.float32(w / w0) - 0.5
            rows = (rows + (pad + 0.5)) * np.float32(h / h0) - 0.5
            return np.multiply(sample(img, cols, rows, edge=self.edge), _UNIT, dtype=np.float32)
        return sample(img, cols, rows, edge=self.edge)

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
        if np.ndim(sigma) == 0:
            lam = min(float(level_of_sigma(float(sigma))), float(self.TOP))
            k = min(int(math.floor(lam)), self.TOP - 1)
            frac = lam - k
            out = self._sample_level(k, cols, rows)
            if frac > 0:
                out = out * np.float32(1 - frac) + self._sample_level(k + 1, cols, rows) * np.float32(frac)
            return out
        lam = level_of_sigma(sigma)
        top = int(math.ceil(float(lam.max())))
        if top == 0:
            return self._sample_level(0, cols, rows)
        top = min(top, self.TOP)
        self.level(top)
        if self._atlas is None:
            return self._sample_by_level(np.minimum(lam, top), top, cols, rows)
        # Trilinear in two lookups: every level sits in one atlas image, so each
        # pixel's lower and upper level are fetched by one remap each. Positions
        # are folded into the image first, and each level keeps its share of the
        # margin (≥ 1 stored pixel), so bilinear never reaches a neighbour level.
        yoff, sx, sy = self._tables()
        lo = np.minimum(lam.astype(np.int32), top - 1)
        frac = np.minimum(lam - lo.astype(np.float32), np.float32(1))
        cols, rows = self._fold(cols, rows)
        cols += np.float32(self.PAD + 0.5)
        rows += np.float32(self.PAD + 0.5)
        samples = []
        atlas = self._atlas[:, :, 0] if self._atlas.shape[2] == 1 else self._atlas
        for k in (lo, lo + 1):
            ac = cols * np.take(sx, k) - np.float32(0.5)
            ar = rows * np.take(sy, k) + np.take(yoff, k)
            codes = cv2.remap(atlas, ac, ar, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
            samples.append(np.multiply(codes, _UNIT, dtype=np.float32))
        w1 = frac * np.float32(1e5)  # blendLinear divides by (w1 + w2 + 1e-5): keep that negligible
        out = cv2.blendLinear(samples[1], samples[0], w1, np.float32(1e5) - w1)
        return out[:, :, None] if out.ndim == 2 else out

    def _tables(self):
        """Per level: the atlas row of its pixel centre −0.5, and its scale per axis."""
        h0, w0 = self._sizes[0]
        yoff = np.asarray(self._yoff, np.float32) - np.float32(0.5)
        sx = np.asarray([w / w0 for _, w in self._sizes], np.float32)
        sy = np.asarray([h / h0 for h, _ in self._sizes], np.float32)
        return yoff, sx, sy

    def _fold(self, cols, rows):
        """Bring positions into the image by the edge mode (the margin covers bilinear's reach)."""
        h, w = self._image.shape[:2]
        if self._border == cv2.BORDER_REPLICATE:
            return np.clip(cols, 0, w - 1), np.clip(rows, 0, h - 1)
        if self._border == cv2.BORDER_WRAP:
            return (np.mod(cols + 0.5, w, dtype=np.float32) - np.float32(0.5),
                    np.mod(rows + 0.5, h, dtype=np.float32) - np.float32(0.5))
        out = []
        for x, n in ((cols, w), (rows, h)):  # half-sample symmetric, period 2n
            t = np.mod(x + 0.5, 2 * n, dtype=np.float32)
            out.append(np.minimum(t, 2 * n - t) - np.float32(0.5))
        return out

    def _sample_by_level(self, lam, top, cols, rows):
        out = np.zeros(cols.shape + (self._image.shape[2],), np.float32)
        for k in range(top + 1):  # without an atlas: each level over the box of pixels using it
            weight = np.maximum(0, 1 - np.abs(lam - k))
            hit = weight > 0
            if not hit.any():
                continue
            # Only the bounding box of the pixels that use this level is looked up.
            r = np.flatnonzero(hit.any(axis=1))
            c = np.flatnonzero(hit.any(axis=0))
            box = (slice(r[0], r[-1] + 1), slice(c[0], c[-1] + 1))
            out[box] += weight[box][:, :, None] * self._sample_level(k, cols[box], rows[box])
        return out
