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

from render import ShapemapError

# The four grid directions as (drow, dcol).
DIRECTIONS = ((0, 1), (0, -1), (1, 0), (-1, 0))
# A crossing never sits closer to p than this (in pixels); keeps 1/theta finite.
THETA_MIN = 1e-3
# Below this many unknowns a direct sparse solve is quicker than building AMG.
DIRECT_LIMIT = 20_000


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
        rr, cc = np.nonzero(inside)
        diag = np.zeros(n)
        off_r, off_c = [], []
        b_rows, b_theta, b_dir, b_where, b_foreign = [], [], [], [], []
        for k, (dr, dc) in enumerate(DIRECTIONS):
            lab_q = lab_pad[rr + 1 + dr, cc + 1 + dc]
            same = lab_q == labels[rr, cc]
            me = index[rr, cc]
            off_r.append(me[same])
            off_c.append(idx_pad[rr[same] + 1 + dr, cc[same] + 1 + dc])
            diag[me[same]] += 1.0
            bnd = ~same
            p_in = phi[rr[bnd], cc[bnd]]
            q = phi_pad[rr[bnd] + 1 + dr, cc[bnd] + 1 + dc]
            # A neighbour of another part is outside for this one: its level
            # field, seen from here, is minus its own (the two add to 1).
            foreign = lab_q[bnd] > 0
            q = np.where(foreign, -np.abs(q), q)
            q = np.minimum(q, -1e-9)
            theta = np.clip(p_in / np.maximum(p_in - q, 1e-12), THETA_MIN, 1.0)
            if hard_pad is not None:
                on_hard = hard_pad[rr[bnd] + 1 + dr, cc[bnd] + 1 + dc]
                theta[on_hard] = 0.5
                foreign &= ~on_hard
            diag[me[bnd]] += 1.0 / theta
            b_rows.append(me[bnd])
            b_theta.append(theta)
            b_dir.append(np.full(theta.size, k, np.int8))
            b_foreign.append(foreign)
            b_where.append(np.stack([rr[bnd] + theta * dr, cc[bnd] + theta * dc], axis=1))
        off_r = np.concatenate(off_r)
        off_c = np.concatenate(off_c)
        rows = np.concatenate([np.arange(n), off_r])
        cols = np.concatenate([np.arange(n), off_c])
        vals = np.concatenate([diag, -np.ones(off_r.size)])
        self.matrix = sp.csr_matrix((vals, (rows, cols)), shape=(n, n))
        self.index = index
        self.inside = inside
        self.labels = labels
        self.rows = np.concatenate(b_rows)
        self.theta = np.concatenate(b_theta)
        self.direction = np.concatenate(b_dir)
        self.where = np.concatenate(b_where)
        self.foreign = np.concatenate(b_foreign)
        step = np.array(DIRECTIONS, np.int64)[self.direction]
        self.pixel = np.stack([rr, cc], axis=1)[self.rows]
        self.neighbour = np.clip(self.pixel + step, 0, [h - 1, w - 1])
        self._solver = None

    @property
    def n(self):
        return self.matrix.shape[0]

    def boundary_rhs(self, values):
        """The right-hand side contributed by `values` (m,) at the crossings."""
        return np.bincount(self.rows, weights=np.asarray(values, np.float64) / self.theta,
                           minlength=self.n)

    def solve(self, rhs, *, method="auto", tol=1e-8, x0=None):
        """Solve ``matrix @ u = rhs``; returns (n,) float64.

        `method` is 'amg' (pyamg Ruge–Stüben, CG-accelerated, set up
        once and reused for later right-hand sides), 'direct'
        (``scipy.sparse.linalg.spsolve``) or 'auto' (direct below
        ``DIRECT_LIMIT`` unknowns, else amg). `tol` is the relative residual
        for amg.
        """
        rhs = np.asarray(rhs, np.float64)
        if method == "auto":
            method = "direct" if self.n < DIRECT_LIMIT else "amg"
        if method == "direct":
            from scipy.sparse.linalg import spsolve

            return spsolve(self.matrix.tocsc(), rhs)
        if method != "amg":
            raise ShapemapError(f"`method` must be 'auto', 'amg' or 'direct'; got {method!r}")
        if self._solver is None:
            import pyamg

            # Ruge–Stüben: measured 2.5x quicker than smoothed aggregation
            # on these M-matrices (benchmarks/bench_sketch.py).
            self._solver = pyamg.ruge_stuben_solver(self.matrix)
        return self._solver.solve(rhs, x0=x0, tol=tol, accel="cg", maxiter=200)

    def to_image(self, u, *, fill=0.0, dtype=np.float32):
        """Scatter the unknowns `u` (n,) back to an (H, W) image."""
        out = np.full(self.index.shape, fill, dtype)
        out[self.inside] = u
        return out


def sample(field, where):
    """Bilinear sample of (H, W) `field` at (row, col) points `where` (m, 2)."""
    from scipy.ndimage import map_coordinates

    return map_coordinates(np.asarray(field, np.float64), where.T, order=1, mode="nearest")
