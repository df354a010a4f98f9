"""The sub-pixel outline of a sketch: parts, level field, boundary normals, coverage."""

import numpy as np
from scipy import ndimage

from ...render import ShapemapError, as_float32

# Gaussian sigmas (px) that turn a pixel mask into a smooth sub-pixel boundary:
# the 0.5 level of the smoothed coverage is the boundary, the gradient of a
# wider smoothing gives its normal. A hard (binary) mask needs more smoothing
# than an antialiased one to lose its staircase.
SIGMA_SOFT = 0.7
SIGMA_HARD = 1.2
SIGMA_NORMAL_SOFT = 2.0
SIGMA_NORMAL_HARD = 3.0


def is_hard(coverage):
    """True if `coverage` is essentially binary along its 0.5 boundary (a staircase)."""
    inside = coverage > 0.5
    edge = inside ^ ndimage.binary_erosion(inside) | ~inside & ndimage.binary_dilation(inside)
    if not edge.any():
        return True
    soft = (coverage[edge] > 0.02) & (coverage[edge] < 0.98)
    return float(soft.mean()) < 0.3


def _unit_normals(field, sigma):
    """Outward unit normal (x right, y up) of the inside-ness `field`: −∇ smoothed.

    Returns (H, W, 2) float32 and the gradient length (H, W) (of the smoothing).
    """
    g_row = ndimage.gaussian_filter(field, sigma, order=(1, 0), mode="constant")
    g_col = ndimage.gaussian_filter(field, sigma, order=(0, 1), mode="constant")
    length = np.hypot(g_row, g_col)
    safe = np.where(length > 1e-6, length, np.inf)
    # outward = −∇g; x grows with the column, y grows upwards (against the row).
    out = np.stack([-g_col / safe, g_row / safe], axis=-1).astype(np.float32)
    return out, length


class Outline:
    """A sketch's parts with a sub-pixel boundary.

    Attributes
    ----------
    labels : (H, W) int32, 0 outside, k for the interior pixels of part k.
    phi : (H, W) float32, level field: smoothed coverage − 0.5 (of the pixel's
        own part inside), > 0 inside; the boundary is its zero crossing.
    normal : (H, W, 2) float32, unit outward boundary normal (x right, y up),
        of the pixel's own part inside, of the nearest part outside.
    coverage : (H, W) float32 in [0, 1], antialiased from the sub-pixel
        boundary: clip(0.5 + signed distance, 0, 1).
    count : int, number of parts.
    """

    def __init__(self, labels, phi, normal, coverage):
        self.labels = labels
        self.phi = phi
        self.normal = normal
        self.coverage = coverage
        self.count = int(labels.max()) if labels.size else 0

    @property
    def shape(self):
        return self.labels.shape

    def downsampled(self):
        """The outline on a grid twice as coarse (2×2 pixels a cell), for a first guess.

        phi, the normal and the coverage are averaged over each cell; a cell
        is inside where its mean phi is > 0, with the label of its most
        inside pixel.
        """
        h, w = self.labels.shape
        ph, pw = h % 2, w % 2
        lab = np.pad(self.labels, ((0, ph), (0, pw)))
        phi = np.pad(self.phi, ((0, ph), (0, pw)), mode="edge")
        nrm = np.pad(self.normal, ((0, ph), (0, pw), (0, 0)), mode="edge")
        cov = np.pad(self.coverage, ((0, ph), (0, pw)))
        hc, wc = lab.shape[0] // 2, lab.shape[1] // 2
        blocks = lambda a: a.reshape(hc, 2, wc, 2, *a.shape[2:]).swapaxes(1, 2).reshape(hc, wc, 4, *a.shape[2:])
        lab4, phi4 = blocks(lab), blocks(phi)
        phi_c = phi4.mean(axis=2)
        best = np.argmax(np.where(lab4 > 0, phi4, -np.inf), axis=2)[:, :, None]
        lab_c = np.take_along_axis(lab4, best, axis=2)[:, :, 0]
        lab_c[phi_c <= 0] = 0
        n_c = blocks(nrm).mean(axis=2)
        n_c /= np.maximum(np.hypot(n_c[:, :, 0], n_c[:, :, 1]), 1e-9)[:, :, None]
        return Outline(lab_c.astype(np.int32), phi_c.astype(np.float32), n_c.astype(np.float32),
                       blocks(cov).mean(axis=2).astype(np.float32))

    @classmethod
    def from_coverage(cls, coverage, *, sigma=None, min_area=4):
        """Parts are the connected pieces of the smoothed coverage's 0.5 level.

        Parameters
        ----------
        coverage : (H, W) float array in [0, 1], or bool
            An antialiased coverage keeps its values as the output coverage;
            a hard (binary) mask is antialiased from its smoothed boundary.
        sigma : float, optional
            Smoothing of the boundary in px (default: ``SIGMA_HARD`` for a
            binary mask, ``SIGMA_SOFT`` for an antialiased one; 0 for none).
        min_area : int
            Parts of fewer pixels are dropped as specks.
        """
        cov = np.asarray(as_float32(np.asarray(coverage)), np.float32)
        if cov.ndim != 2 or 0 in cov.shape:
            raise ShapemapError(f"coverage must be a non-empty (H, W) array; got shape {cov.shape}")
        hard = is_hard(cov)
        if sigma is None:
            sigma = SIGMA_HARD if hard else SIGMA_SOFT
        g = ndimage.gaussian_filter(cov, sigma, mode="constant") if sigma > 0 else cov.copy()
        labels, count = ndimage.label(g > 0.5)
        if count and min_area > 1:
            sizes = np.bincount(labels.ravel(), minlength=count + 1)
            small = sizes < min_area
            small[0] = False
            if small.any():
                keep = np.cumsum(~small) - 1
                keep[small] = 0
                labels = keep[labels]
        if hard and sigma > 0:
            phi = _distance(g, sigma)
            out_cov = np.clip(0.5 + phi, 0, 1).astype(np.float32)
            normal, _ = _unit_normals(cov, SIGMA_NORMAL_HARD)
        else:
            phi = (g - 0.5).astype(np.float32)
            out_cov = np.where(labels > 0, np.maximum(cov, 0.5), np.minimum(cov, 0.5) * (g > 0.02))
            normal, _ = _unit_normals(cov, SIGMA_NORMAL_SOFT)
        return cls(labels.astype(np.int32), phi, normal, out_cov.astype(np.float32))

    @classmethod
    def from_regions(cls, regions, *, sigma=SIGMA_HARD):
        """Parts given as a label image (0 outside), e.g. the regions of a line drawing.

        Each part is smoothed on its own, so two parts that touch keep the
        boundary between them (its normal points from one into the other).
        """
        regions = np.asarray(regions)
        h, w = regions.shape
        union = (regions > 0).astype(np.float32)
        g_union = ndimage.gaussian_filter(union, sigma, mode="constant")
        phi = _distance(g_union, sigma)
        coverage = np.clip(0.5 + phi, 0, 1).astype(np.float32)
        np.minimum(phi, -1e-6, out=phi)  # only a part's own field is ever inside
        normal, _ = _unit_normals(union, SIGMA_NORMAL_HARD)
        labels = np.zeros((h, w), np.int32)
        pad = int(np.ceil(4 * max(sigma, SIGMA_NORMAL_HARD))) + 2
        next_label = 1
        for k, box in enumerate(ndimage.find_objects(regions), start=1):
            if box is None:
                continue
            r0, r1 = max(box[0].start - pad, 0), min(box[0].stop + pad, h)
            c0, c1 = max(box[1].start - pad, 0), min(box[1].stop + pad, w)
            # the crop reaches 4 sigma beyond the part; beyond the image is outside
            ind = (regions[r0:r1, c0:c1] == k).astype(np.float32)
            g = ndimage.gaussian_filter(ind, sigma, mode="constant")
            inside = g > 0.5
            if not inside.any():
                continue
            n_k, _ = _unit_normals(ind, SIGMA_NORMAL_HARD)
            sub, pieces = ndimage.label(inside)
            labels[r0:r1, c0:c1][inside] = sub[inside] + next_label - 1
            next_label += pieces
            phi[r0:r1, c0:c1][inside] = _distance(g[inside], sigma)
            normal[r0:r1, c0:c1][inside] = n_k[inside]
        return cls(labels, phi, normal, coverage)


def _distance(g, sigma):
    """Signed distance (px, > 0 inside) to the edge of a step blurred by `sigma`.

    A straight edge blurred by a Gaussian is g = Φ(d / sigma), so
    d = sigma · Φ⁻¹(g): exact for straight edges, and linear in d, so the
    crossing between two pixel centres is found exactly by interpolation.
    """
    from scipy.special import ndtri

    return (sigma * ndtri(np.clip(g, 1e-7, 1 - 1e-7))).astype(np.float32)
