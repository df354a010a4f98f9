"""Dirichlet problems on the pixel grid with a sub-pixel boundary.

Every interior pixel p (``labels > 0``) is an unknown. Along each of the four
grid directions its neighbour q is either an unknown of the same part (the
ordinary 5-point coupling) or lies across the boundary. In that case the
boundary is crossed at the fraction ``theta`` of the way from p to q, found by
linear interpolation of a level field ``phi`` (positive inside), and the
boundary value sits there. This is the symmetric ghost-fluid discretisation of
Gibou, Fedkiw, Cheng & Kang (J. Comput. Phys. 176, 2002): the flux towards the
boundary is ``(g - u_p) / theta``, the matrix stays symmetric positive
definite (an M-matrix), the scheme reproduces linear functions exactly and
converges at second order. Pixel spacing is 1.
"""

import numpy as np
import scipy.sparse as sp

from ...render import ShapemapError

# The four grid directions as (drow, dcol).
DIRECTIONS = ((0, 1), (0, -1), (1, 0), (-1, 0))
# A crossing never sits closer to p than this (in pixels); keeps 1/theta finite.
THETA_MIN = 1e-3
# Below this many unknowns a direct sparse solve is quicker than building AMG.
DIRECT_LIMIT = 20_000
# The V-cycles stop once the error they leave, estimated from the last update
# and the contraction ρ of the last two (0.1-0.3 measured), is below AMG_TOL
# times the largest |u|: 1e-5 is a third of a 16-bit code of x. A test on the
# update, unlike one on the residual, is not fooled by the rough residual of an
# upsampled first guess.
AMG_TOL = 1e-5
# h is square-rooted into d, which magnifies its error near the rim (10x tighter).
AMG_TOL_POISSON = 1e-6
AMG_MAXITER = 60


class DirichletSystem:
    """The matrix of −Δ on the interior pixels and the boundary crossings.

    Parameters
    ----------
    labels : (H, W) int array
        0 outside, k > 0 for the pixels of part k. Parts never couple.
    phi : (H, W) float array
        Level field, > 0 on interior pixels and <= 0 outside; the boundary is
        its zero crossing between pixel centres.
    hard : (H, W) bool array, optional
        Outside pixels whose boundary is their pixel edge (theta = 0.5), such
        as the pixels of a crease stroke.

    Attributes
    ----------
    matrix : (n, n) scipy.sparse.csr_matrix, float64
    index : (H, W) int64, the unknown of each pixel or -1.
    rows : (m,) int64, the unknown each boundary crossing belongs to.
    where : (m, 2) float64, (row, col) of each crossing in pixel coordinates.
    pixel, neighbour : (m, 2) int64, (row, col) of the pixel inside and of its
        neighbour across the crossing (clipped into the image).
    foreign : (m,) bool, the neighbour is a pixel of another part.
    theta : (m,) float64, distance from the pixel centre to the crossing.
    direction : (m,) int, index into ``DIRECTIONS``.
    """

    def __init__(self, labels, phi, *, hard=None):
        labels = np.asarray(labels)
        phi = np.asarray(phi, np.float64)
        h, w = labels.shape
        inside = labels > 0
        n = int(inside.sum())
        if n == 0:
            raise ShapemapError("there is no interior pixel to solve for")
        index = np.full((h, w), -1, np.int64)
        index[inside] = np.arange(n)
        lab_pad = np.pad(labels, 1)
        phi_pad = np.pad(phi, 1, constant_values=-0.5)
        idx_pad = np.pad(index, 1, constant_values=-1)
        hard_pad = None if hard is None else np.pad(np.asarray(hard, bool), 1)
        shifted = lambda a, dr, dc: a[1 + dr:h + 1 + dr, 1 + dc:w + 1 + dc]
        rr, cc = np.nonzero(inside)
        lab_in = labels[inside]
        phi_in = phi[inside]
        diag = np.zeros(n)
        # CSR built directly, five slots a row in increasing column order
        # (up, left, centre, right, down): no sort, no duplicates.
        slot_of = {(-1, 0): 0, (0, -1): 1, (0, 1): 3, (1, 0): 4}
        cols = np.empty((n, 5), np.int64)
        valid = np.zeros((n, 5), bool)
        cols[:, 2] = np.arange(n)
        valid[:, 2] = True
        b_rows, b_theta, b_dir, b_foreign = [], [], [], []
        for k, (dr, dc) in enumerate(DIRECTIONS):
            lab_q = shifted(lab_pad, dr, dc)[inside]
            same = lab_q == lab_in
            slot = slot_of[(dr, dc)]
            cols[:, slot] = shifted(idx_pad, dr, dc)[inside]
            valid[:, slot] = same
            diag += same
            bnd = np.flatnonzero(~same)
            p_in = phi_in[bnd]
            q = shifted(phi_pad, dr, dc)[inside][bnd]
            # A neighbour of another part is outside for this one: its level
            # field, seen from here, is minus its own (the two add to 1).
            foreign = lab_q[bnd] > 0
            q = np.where(foreign, -np.abs(q), q)
            q = np.minimum(q, -1e-9)
            theta = np.clip(p_in / np.maximum(p_in - q, 1e-12), THETA_MIN, 1.0)
            if hard_pad is not None:
                on_hard = shifted(hard_pad, dr, dc)[inside][bnd]
                theta[on_hard] = 0.5
                foreign &= ~on_hard
            diag[bnd] += 1.0 / theta
            b_rows.append(bnd)
            b_theta.append(theta)
            b_dir.append(np.full(theta.size, k, np.int8))
            b_foreign.append(foreign)
        data = np.full((n, 5), -1.0)
        data[:, 2] = diag
        indptr = np.concatenate([[0], np.cumsum(valid.sum(axis=1))])
        self.matrix = sp.csr_matrix((data[valid], cols[valid], indptr), shape=(n, n))
        self.matrix.has_sorted_indices = True
        self.index = index
        self.inside = inside
        self.labels = labels
        self.rows = np.concatenate(b_rows)
        self.theta = np.concatenate(b_theta)
        self.direction = np.concatenate(b_dir)
        self.foreign = np.concatenate(b_foreign)
        step = np.array(DIRECTIONS, np.int64)[self.direction]
        self.pixel = np.stack([rr[self.rows], cc[self.rows]], axis=1)
        self.where = self.pixel + self.theta[:, None] * step
        self.neighbour = np.clip(self.pixel + step, 0, [h - 1, w - 1])
        self._solver = None
        self._lu = None

    @property
    def n(self):
        return self.matrix.shape[0]

    def boundary_rhs(self, values):
        """The right-hand side contributed by `values` (m,) at the crossings."""
        return np.bincount(self.rows, weights=np.asarray(values, np.float64) / self.theta,
                           minlength=self.n)

    def solve(self, rhs, *, method="auto", tol=AMG_TOL, x0=None):
        """Solve ``matrix @ u = rhs``; returns (n,) float64.

        `method` is 'amg' (plain multigrid V-cycles, see :meth:`multigrid`,
        until the estimated error left is below `tol` · max |u|; the
        hierarchy is built once and reused for later right-hand sides), 'direct' (a sparse
        LU, factorised once) or 'auto' (direct below ``DIRECT_LIMIT``
        unknowns, else amg). `x0` is a first guess for amg.
        """
        rhs = np.asarray(rhs, np.float64)
        if method == "auto":
            method = "direct" if self.n < DIRECT_LIMIT else "amg"
        if method == "direct":
            if self._lu is None:
                from scipy.sparse.linalg import splu

                self._lu = splu(self.matrix.tocsc())
            return self._lu.solve(rhs)
        if method != "amg":
            raise ShapemapError(f"`method` must be 'auto', 'amg' or 'direct'; got {method!r}")
        ml = self.multigrid()
        u = np.zeros(self.n) if x0 is None else np.array(x0, np.float64)
        last = None
        for _ in range(AMG_MAXITER):
            before = u.copy()
            v_cycle(ml, 0, u, rhs)
            change = np.abs(u - before).max()
            # the error left after this cycle is about change·ρ/(1 − ρ), with
            # the contraction ρ estimated from the last two changes
            rho = 1.0 if last is None else min(change / max(last, 1e-300), 0.9)
            left = change if last is None else change * rho / (1 - rho)
            if left <= tol * max(np.abs(u).max(), 1e-300):
                break
            last = change
        return u

    def multigrid(self):
        """The pyamg multilevel solver: built on first use, kept for later solves.

        Without :meth:`use_coarse` it is pyamg's Ruge–Stüben AMG of the
        matrix (measured at 1024²: 5-9 V-cycles where smoothed aggregation
        needs ~20 CG steps; float32 stalls above 1e-6 for −Δh = 1).
        """
        if self._solver is None:
            import pyamg

            self._solver = pyamg.ruge_stuben_solver(self.matrix)
        return self._solver

    def use_coarse(self, coarse):
        """Make the multigrid geometric on top: this grid, then `coarse`'s hierarchy.

        `coarse` is the system of the same outline on a grid twice as coarse
        (:meth:`Outline.downsampled`), rediscretised with its own sub-pixel
        crossings. The two are linked by cell-centred bilinear interpolation
        P (weights 9/16, 3/16, 3/16, 1/16) and R = Pᵀ; with pixel spacing 1 on
        both grids, Pᵀ A P ≈ A_coarse for smooth fields, so the coarse
        operator needs no Galerkin product. Measured at 1024²: the same
        convergence per V-cycle as Ruge–Stüben on the fine matrix, a third
        cheaper cycles, and a setup of 0.1 s instead of 0.6 s.
        """
        from pyamg.multilevel import MultilevelSolver
        from pyamg.relaxation.smoothing import change_smoothers

        top = MultilevelSolver.Level()
        top.A = self.matrix
        top.P = prolongation(self.inside, coarse.index)
        top.R = top.P.T.tocsr()
        ml = MultilevelSolver([top] + list(coarse.multigrid().levels), coarse_solver="pinv")
        gs = ("gauss_seidel", {"sweep": "symmetric"})
        change_smoothers(ml, gs, gs)
        self._solver = ml

    def to_image(self, u, *, fill=0.0, dtype=np.float32):
        """Scatter the unknowns `u` (n,) back to an (H, W) image."""
        out = np.full(self.index.shape, fill, dtype)
        out[self.inside] = u
        return out


def v_cycle(ml, level, x, b):
    """One V-cycle of pyamg multilevel solver `ml` on ``A x = b`` from `level`, in place.

    The same cycle as ``ml.solve(b, x0=x, maxiter=1)`` without its two
    residual norms, which cost a third of a cycle on the finest grid.
    """
    lev = ml.levels[level]
    if len(ml.levels) == 1:  # a system so small that AMG made no hierarchy
        x[:] = ml.coarse_solver(lev.A, b)
        return
    lev.presmoother(lev.A, x, b)
    coarse_b = lev.R @ (b - lev.A @ x)
    if level + 2 == len(ml.levels):
        coarse_x = ml.coarse_solver(ml.levels[-1].A, coarse_b)
    else:
        coarse_x = np.zeros_like(coarse_b)
        v_cycle(ml, level + 1, coarse_x, coarse_b)
    x += lev.P @ coarse_x
    lev.postsmoother(lev.A, x, b)


def prolongation(fine_inside, coarse_index):
    """Cell-centred bilinear interpolation (nf, nc) from a 2× coarser grid.

    Fine pixel i (centre i + 1/2) lies between coarse cells i // 2 (weight
    3/4) and i // 2 ∓ 1 (1/4, the nearer side); in 2-D the product. Coarse
    cells outside the coarse domain (index -1) are dropped: there the error
    is taken as zero, as on the boundary.
    """
    hc, wc = coarse_index.shape
    r, c = np.nonzero(fine_inside)
    nf = r.size

    def axis(i, count):
        near = i // 2
        far = np.where(i % 2 == 0, near - 1, near + 1)
        return np.clip(near, 0, count - 1), np.clip(far, 0, count - 1)

    r0, r1 = axis(r, hc)
    c0, c1 = axis(c, wc)
    # (nf, 4) columns and weights, one row per fine pixel; built as CSR directly
    cells = np.stack([coarse_index[r0, c0], coarse_index[r0, c1], coarse_index[r1, c0],
                      coarse_index[r1, c1]], axis=1)
    weights = np.broadcast_to(np.array([9 / 16, 3 / 16, 3 / 16, 1 / 16]), cells.shape)
    ok = cells >= 0
    indptr = np.concatenate([[0], np.cumsum(ok.sum(axis=1))])
    nc = int(coarse_index.max()) + 1
    P = sp.csr_matrix((weights[ok], cells[ok], indptr), shape=(nf, nc))
    P.sum_duplicates()  # at the image edge near and far can be the same cell
    return P
