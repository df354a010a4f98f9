"""Heights from the field: the surface a shape map's (x, y) would be the normal of.

Read as a normal (docs/format.md §3, flattening w), the field gives the slopes of a
height h(col, row) in pixels: with n = normalize(w·x, w·y, n_z),

    ∂h/∂col = −n_x / n_z        (x right)
    ∂h/∂row = +n_y / n_z        (y up, rows down)

A painted field need not be the gradient of anything (an impossible object,
a rotating field, a careless stroke). :func:`height_from_field` returns the
least-squares surface, the h whose gradient is nearest the slopes over the
covered pixels, and the residual: the part of the slopes no surface has
(the curl part). :func:`field_curl` is the curl itself.

Discretisation: one equation per pair of 4-neighbours both covered (c > 0),
h_q − h_p = (g_p + g_q)/2 with g the slope along that axis; the normal
equations are the graph Laplacian of the covered pixels (natural Neumann
condition at the outline) and each 4-connected island is its own block,
with one pixel pinned so that the block is positive definite. The work is
done on the coverage's bounding box. Small systems are solved directly;
larger ones by conjugate gradients (no dense matrix) that start from the
same least squares over the whole box (the slopes 0 off the coverage, which
a DCT solves at once) and are preconditioned by that box solve restricted to
the coverage (a fictitious domain); should that not converge within
:data:`BOX_CG_STEPS`, pyamg's Ruge–Stüben algebraic multigrid preconditions
the rest. Each island's lowest pixel is then set to height 0, so the height
is ≥ 0 like the relief d·L·m/2.
"""

import cv2
import numpy as np

from ._errors import ShapemapError
from ._format import as_shapemap

#: Slopes are clipped to this magnitude (|(w·x, w·y)| → 1 gives an infinite slope).
SLOPE_MAX = 8.0
#: Relative residual at which conjugate gradients stop (8 DCT-preconditioned steps at 1024²; on
#: tests/test_heights.py's 128² sphere: edge residual 4e-6, height error 3.5e-4 px, against
#: 1.1e-4 and 4.9e-4 px at 1e-4).
SOLVE_TOL = 1e-5


def field_slopes(shape, *, w=0.5):
    """The slopes (∂h/∂col, ∂h/∂row) the field stands for, pixels per pixel.

    Parameters
    ----------
    shape : ShapeMap or (h, w, 4) float32 array
    w : float, default 0.5
        The flattening of docs/format.md §3, in (0, 1].

    Returns
    -------
    gc, gr : (h, w) float32
        Zero where c = 0; each clipped to ±:data:`SLOPE_MAX`.

    Examples
    --------
    >>> sm = np.zeros((1, 2, 4), np.float32); sm[..., 0] = 0.6; sm[..., 3] = 1
    >>> gc, gr = field_slopes(sm, w=1)
    >>> gc.round(3).tolist()   # −0.6/0.8
    [[-0.75, -0.75]]
    """
    if not (np.isscalar(w) and 0 < float(w) <= 1):
        raise ShapemapError(f"`w` must lie in (0, 1]; got {w!r}")
    sm = as_shapemap(shape)
    inside = sm.c > 0
    wx = np.float32(w) * sm.x
    wy = np.float32(w) * sm.y
    nz = np.sqrt(np.maximum(0, 1 - (wx * wx + wy * wy)))
    nz = np.maximum(nz, np.float32(1 / SLOPE_MAX))
    gc = np.clip(-wx / nz, -SLOPE_MAX, SLOPE_MAX)
    gr = np.clip(wy / nz, -SLOPE_MAX, SLOPE_MAX)
    return np.where(inside, gc, 0).astype(np.float32), np.where(inside, gr, 0).astype(np.float32)


def field_curl(shape, *, w=0.5):
    """The curl of the field's slopes, per layer shorter side (0 for any real surface).

    curl = ∂g_v/∂u − ∂g_u/∂v with g_u = ∂h/∂u, g_v = ∂h/∂v (u right, v up),
    by central differences over 2×2 cells whose four pixels are covered,
    times m = min(h, w) so that the number does not depend on the map's
    resolution. A rotating field (x, y) = (v', −u') on a disk filling the
    layer has curl ≈ 4 (at w = 1, near the centre); a sphere's is 0.

    Returns
    -------
    curl : (h, w) float32
        Zero where a pixel has no covered 2×2 cell around it.

    Examples
    --------
    >>> yy, xx = np.mgrid[0:8, 0:8].astype(np.float32)
    >>> sm = np.zeros((8, 8, 4), np.float32); sm[..., 3] = 1
    >>> sm[..., 0], sm[..., 1] = (3.5 - yy) / 40, -(xx - 3.5) / 40   # a small rotation
    >>> round(float(field_curl(sm, w=1)[4, 4]), 3)
    0.4
    """
    sm = as_shapemap(shape)
    gc, gr = field_slopes(sm, w=w)
    gu, gv = gc, -gr  # per pixel, u right, v up
    inside = (sm.c > 0).astype(np.float32)
    # cell (i + 1/2, j + 1/2): ∂gv/∂u − ∂gu/∂v, v up = rows decreasing
    dgv_du = 0.5 * ((gv[:-1, 1:] - gv[:-1, :-1]) + (gv[1:, 1:] - gv[1:, :-1]))
    dgu_dv = 0.5 * ((gu[:-1, :-1] - gu[1:, :-1]) + (gu[:-1, 1:] - gu[1:, 1:]))
    ok = inside[:-1, :-1] * inside[:-1, 1:] * inside[1:, :-1] * inside[1:, 1:]
    cell = (dgv_du - dgu_dv) * ok
    # back to pixels: the mean of the (up to four) valid cells touching each pixel
    total = np.zeros(sm.shape, np.float32)
    count = np.zeros(sm.shape, np.float32)
    for dr in (0, 1):
        for dc in (0, 1):
            total[dr:dr + cell.shape[0], dc:dc + cell.shape[1]] += cell
            count[dr:dr + cell.shape[0], dc:dc + cell.shape[1]] += ok
    m = min(sm.shape)
    return np.where(count > 0, total / np.maximum(count, 1) * np.float32(m), 0).astype(np.float32)


def height_from_field(shape, *, w=0.5, tol=SOLVE_TOL):
    """The least-squares height of a shape map's field, and what no height explains.

    Parameters
    ----------
    shape : ShapeMap or (h, w, 4) float32 array
    w : float, default 0.5
        The flattening of docs/format.md §3 with which (x, y) is read as a normal;
        w = 1 makes the sphere of docs/format.md §6 a hemisphere of radius R pixels.
    tol : float
        Relative residual of the solve.

    Returns
    -------
    height : (h, w) float32
        Pixels (the units of columns and rows), 0 where c = 0; each
        island's lowest pixel is 0.
    residual : (h, w, 2) float32
        The slopes (∂/∂col, ∂/∂row) that the height's gradient leaves
        unexplained, 0 where c = 0. For a field that is a gradient it is ≈ 0;
        for a pure rotation it is the whole field.

    Notes
    -----
    See the module's docstring for the discretisation and the solver.
    ``benchmarks/bench_shadows.py`` times it on a 1024² sphere.

    Examples
    --------
    >>> sm = np.zeros((4, 6, 4), np.float32); sm[..., 3] = 1
    >>> sm[..., 0] = -0.6            # tilted to the left: height grows to the right
    >>> h, r = height_from_field(sm, w=1)
    >>> np.round(h[0], 3).tolist()   # slope 0.6/0.8 per pixel
    [0.0, 0.75, 1.5, 2.25, 3.0, 3.75]
    >>> float(np.abs(r).max()) < 1e-5
    True
    """
    sm = as_shapemap(shape)
    gc_full, gr_full = field_slopes(sm, w=w)
    inside_full = sm.c > 0
    height = np.zeros(sm.shape, np.float32)
    residual = np.zeros(sm.shape + (2,), np.float32)
    rows, cols = np.flatnonzero(inside_full.any(axis=1)), np.flatnonzero(inside_full.any(axis=0))
    if rows.size == 0:
        return height, residual
    box = (slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1))  # the coverage's box: all the work
    inside = inside_full[box]
    hh, ww = inside.shape
    n = int(inside.sum())
    index = np.full((hh, ww), -1, np.int32)
    index[inside] = np.arange(n, dtype=np.int32)
    gc64, gr64 = gc_full[box].astype(np.float64), gr_full[box].astype(np.float64)
    # edges to the right and downwards, both ends covered; target difference h_q − h_p
    horiz = inside[:, :-1] & inside[:, 1:]
    vert = inside[:-1, :] & inside[1:, :]
    t_h = np.where(horiz, 0.5 * (gc64[:, :-1] + gc64[:, 1:]), 0)
    t_v = np.where(vert, 0.5 * (gr64[:-1, :] + gr64[1:, :]), 0)
    # normal equations L h = Dᵀ t, as CSR with five slots a row (up, left, centre, right, down)
    pad = lambda a: np.pad(a, ((0, 0), (1, 1)) if a.shape[0] == hh else ((1, 1), (0, 0)))  # noqa: E731
    e_right, e_left = pad(horiz)[:, 1:], pad(horiz)[:, :-1]  # an edge to the right / left of each pixel
    e_down, e_up = pad(vert)[1:, :], pad(vert)[:-1, :]
    t_right, t_left = pad(t_h)[:, 1:], pad(t_h)[:, :-1]
    t_down, t_up = pad(t_v)[1:, :], pad(t_v)[:-1, :]
    rhs_box = t_left - t_right + t_up - t_down  # 0 off the coverage
    rhs = rhs_box[inside]
    deg = (e_right.astype(np.int64) + e_left + e_down + e_up)[inside].astype(np.float64)
    # one pixel per island (its first in raster order) gets 1 on its diagonal: since
    # each island's rows of L sum to zero and so does its rhs, that pixel solves to 0
    count, labels = cv2.connectedComponents(inside.astype(np.uint8), connectivity=4)
    lab = labels[inside]
    first = np.zeros(1, np.int64) if count == 2 else np.unique(lab, return_index=True)[1]
    deg[first] += 1
    shifted = lambda a, dr, dc: np.pad(a, 1, constant_values=-1)[1 + dr:hh + 1 + dr, 1 + dc:ww + 1 + dc]  # noqa: E731
    nbr = np.stack([shifted(index, -1, 0)[inside], shifted(index, 0, -1)[inside], np.arange(n, dtype=np.int32),
                    shifted(index, 0, 1)[inside], shifted(index, 1, 0)[inside]], axis=1)
    valid = np.stack([e_up[inside], e_left[inside], np.ones(n, bool), e_right[inside], e_down[inside]], axis=1)
    data = np.full((n, 5), -1.0)
    data[:, 2] = deg
    indptr = np.zeros(n + 1, np.int32)
    np.cumsum(valid.sum(axis=1), out=indptr[1:])
    import scipy.sparse as sp  # here, not at the top: a plain composite never needs it (import time)

    A = sp.csr_matrix((data[valid], nbr[valid], indptr), shape=(n, n))
    A.has_sorted_indices = True
    if n < DIRECT_LIMIT:
        from scipy.sparse.linalg import spsolve

        u = spsolve(A.tocsc(), rhs)
    else:
        # the first guess: the same least squares over the whole box (the slopes 0 off the
        # coverage), which the DCT solves at once; each island shifted to its pinned pixel's 0
        box_solve = _BoxPoisson(inside)
        guess = box_solve(rhs_box)[inside]
        guess -= guess[first][lab - 1]
        u = _solve(A, rhs, tol, guess, box_solve)
    # each island's lowest pixel at 0
    from scipy import ndimage

    if count == 2:
        u -= u.min()
    else:
        low = np.zeros(count)
        low[1:] = ndimage.minimum(u, lab, np.arange(1, count))
        u -= low[lab]
    height[box][inside] = u.astype(np.float32)
    # residual per pixel: the mean of the edge residuals (target − difference) along each axis
    h64 = np.zeros((hh, ww))
    h64[inside] = u
    res_box = residual[box]
    for axis, (diff, target, ok) in enumerate((
            (h64[:, 1:] - h64[:, :-1], t_h, horiz), (h64[1:, :] - h64[:-1, :], t_v, vert))):
        e = np.where(ok, target - diff, 0)
        pe, po = pad(e), pad(ok.astype(np.float64))
        if axis == 0:
            tot, cnt = pe[:, 1:] + pe[:, :-1], po[:, 1:] + po[:, :-1]
        else:
            tot, cnt = pe[1:, :] + pe[:-1, :], po[1:, :] + po[:-1, :]
        res_box[:, :, axis] = np.where(cnt > 0, tot / np.maximum(cnt, 1), 0)
    return height, residual


#: Below this many unknowns the system is solved directly (a sparse LU).
DIRECT_LIMIT = 4000
#: Conjugate-gradient steps preconditioned by the box's DCT before AMG takes over.
BOX_CG_STEPS = 40


class _BoxPoisson:
    """Solves L h = rhs for L the Neumann graph Laplacian of the whole box, by the DCT-II.

    The 4-neighbour Laplacian with Neumann ends is diagonalised by the
    DCT-II, eigenvalues (2 − 2 cos(π j/H)) + (2 − 2 cos(π k/W)): two
    transforms, 0.04 s at 1024². The constant mode (eigenvalue 0) gets a
    small positive one, so that restricted to the coverage
    (:meth:`precondition`) it is a positive definite preconditioner of the
    coverage's own Laplacian, which it approximates (a fictitious domain: the
    slopes are 0 off the coverage).
    """

    def __init__(self, inside):
        hh, ww = inside.shape
        self.inside = inside
        self.lam = (2 - 2 * np.cos(np.pi * np.arange(hh) / hh))[:, None] + \
            (2 - 2 * np.cos(np.pi * np.arange(ww) / ww))[None, :]
        self.lam[0, 0] = 1 / (hh * ww)
        self._lam32 = self.lam.astype(np.float32)
        self._buf = np.zeros((hh, ww), np.float32)

    def __call__(self, rhs):
        from scipy import fft

        spec = fft.dctn(rhs, type=2, norm="ortho")
        spec /= self.lam
        spec[0, 0] = 0
        return fft.idctn(spec, type=2, norm="ortho")

    def precondition(self, r):
        """The box solve of r (on the coverage, 0 off it), back on the coverage: in float32
        (a third of float64's time; a preconditioner needs no more)."""
        from scipy import fft

        self._buf[self.inside] = r
        spec = fft.dctn(self._buf, type=2, norm="ortho")
        spec /= self._lam32
        return fft.idctn(spec, type=2, norm="ortho")[self.inside].astype(np.float64)


def _solve(A, b, tol, x0, box):
    """A x = b for the SPD Laplacian blocks: CG from x0 preconditioned by the box's DCT, then AMG.

    Measured at 1024² (a sphere covering the box's disk): 7 steps and 0.6 s
    of CPU to a relative residual of 1e-4 (8 to 1e-5), against 1.2 s of
    Ruge–Stüben set-up and 4 of its steps (2 from x0); the shipped samples
    take 6 to 9 steps, 64 disks in a grid 6, a thin ring 19. Where the
    coverage is far from its box and :data:`BOX_CG_STEPS` do not reach
    `tol`, Ruge–Stüben AMG (measured against smoothed aggregation: 2.5x slower)
    goes on from where they stopped.
    """
    from scipy.sparse.linalg import LinearOperator, cg

    M = LinearOperator(A.shape, box.precondition, dtype=np.float64)
    x, info = cg(A, b, x0=x0, rtol=tol, M=M, maxiter=BOX_CG_STEPS)
    if info == 0:
        return x
    import pyamg

    ml = pyamg.ruge_stuben_solver(A)
    return ml.solve(b, x0=x, tol=tol, accel="cg", maxiter=200)


def unexplained_share(shape, residual, *, w=0.5, ratio=0.5, floor=0.02):
    """The share of the covered area whose slopes no height field explains.

    A covered pixel counts when its residual is more than `ratio` times its
    slope (and more than `floor`, so that a flat centre does not count).

    Examples
    --------
    >>> sm = np.zeros((4, 4, 4), np.float32); sm[..., 3] = 1
    >>> unexplained_share(sm, np.zeros((4, 4, 2), np.float32))
    0.0
    """
    sm = as_shapemap(shape)
    gc, gr = field_slopes(sm, w=w)
    inside = sm.c > 0
    if not inside.any():
        return 0.0
    r = np.hypot(residual[:, :, 0], residual[:, :, 1])
    g = np.hypot(gc, gr)
    bad = (r > ratio * g) & (r > floor) & inside
    return float(bad.sum() / inside.sum())
