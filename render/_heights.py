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
with one pixel pinned so that the block is positive definite. It is solved
by pyamg's Ruge–Stüben algebraic multigrid as a preconditioner of conjugate
gradients (no dense matrix). Each island's lowest pixel is then set to
height 0, so the height is ≥ 0 like the relief d·L·m/2.
"""

import cv2
import numpy as np

from ._errors import ShapemapError
from ._format import as_shapemap

#: Slopes are clipped to this magnitude (|(w·x, w·y)| → 1 gives an infinite slope).
SLOPE_MAX = 8.0
#: Relative residual at which conjugate gradients stop.
SOLVE_TOL = 1e-4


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
    See the module's docstring for the discretisation. Cost: 2.3 s of CPU
    for a covered 1024² map on a shared machine (load ≈ 25 on 2 cores), most
    of it the multigrid's set-up (``benchmarks/bench_shadows.py``).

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
    gc, gr = field_slopes(sm, w=w)
    inside = sm.c > 0
    hh, ww = sm.shape
    height = np.zeros((hh, ww), np.float32)
    residual = np.zeros((hh, ww, 2), np.float32)
    n = int(inside.sum())
    if n == 0:
        return height, residual
    index = np.full((hh, ww), -1, np.int64)
    index[inside] = np.arange(n)
    gc64, gr64 = gc.astype(np.float64), gr.astype(np.float64)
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
    rhs = (t_left - t_right + t_up - t_down)[inside]
    deg = (e_right.astype(np.int64) + e_left + e_down + e_up)[inside].astype(np.float64)
    # one pixel per island (its first in raster order) gets 1 on its diagonal: since
    # each island's rows of L sum to zero and so does its rhs, that pixel solves to 0
    count, labels = cv2.connectedComponents(inside.astype(np.uint8), connectivity=4)
    lab = labels[inside]
    _, first = np.unique(lab, return_index=True)
    deg[first] += 1
    shifted = lambda a, dr, dc: np.pad(a, 1, constant_values=-1)[1 + dr:hh + 1 + dr, 1 + dc:ww + 1 + dc]  # noqa: E731
    cols = np.stack([shifted(index, -1, 0)[inside], shifted(index, 0, -1)[inside], np.arange(n),
                     shifted(index, 0, 1)[inside], shifted(index, 1, 0)[inside]], axis=1)
    valid = np.stack([e_up[inside], e_left[inside], np.ones(n, bool), e_right[inside], e_down[inside]], axis=1)
    data = np.full((n, 5), -1.0)
    data[:, 2] = deg
    indptr = np.concatenate([[0], np.cumsum(valid.sum(axis=1))])
    import scipy.sparse as sp  # here, not at the top: a plain composite never needs it (import time)

    A = sp.csr_matrix((data[valid], cols[valid], indptr), shape=(n, n))
    A.has_sorted_indices = True
    u = _solve(A, rhs, tol)
    # each island's lowest pixel at 0
    from scipy import ndimage

    low = np.zeros(count)
    low[1:] = ndimage.minimum(u, lab, np.arange(1, count))
    u -= low[lab]
    height[inside] = u.astype(np.float32)
    # residual per pixel: the mean of the edge residuals (target − difference) along each axis
    h64 = np.zeros((hh, ww))
    h64[inside] = u
    for axis, (diff, target, ok) in enumerate((
            (h64[:, 1:] - h64[:, :-1], t_h, horiz), (h64[1:, :] - h64[:-1, :], t_v, vert))):
        e = np.where(ok, target - diff, 0)
        pe, po = pad(e), pad(ok.astype(np.float64))
        if axis == 0:
            tot, cnt = pe[:, 1:] + pe[:, :-1], po[:, 1:] + po[:, :-1]
        else:
            tot, cnt = pe[1:, :] + pe[:-1, :], po[1:, :] + po[:-1, :]
        residual[:, :, axis] = np.where(cnt > 0, tot / np.maximum(cnt, 1), 0)
    return height, residual


def _solve(A, b, tol):
    """A x = b for the SPD Laplacian blocks: a direct solve when small, else AMG-preconditioned CG."""
    if A.shape[0] < 4000:
        from scipy.sparse.linalg import spsolve

        return spsolve(A.tocsc(), b)
    import pyamg

    # Ruge–Stüben: measured at 1024² against smoothed aggregation (2.5x slower) and
    # PMIS splittings (no convergence in 200 steps); 6-7 CG steps to 1e-5, 4-5 to 1e-4.
    ml = pyamg.ruge_stuben_solver(A)
    return ml.solve(b, tol=tol, accel="cg", maxiter=200)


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
