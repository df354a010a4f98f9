"""Interior normals: harmonic interpolation of the outward boundary normal (Lumo)."""

import numpy as np
from scipy import ndimage

from ...render import ShapemapError

from ._outline import Outline
from ._solve import DirichletSystem

# Smoothing (px) of a crease stroke whose gradient gives the across-stroke direction.
SIGMA_CREASE = 1.5


def harmonic_normals(mask, *, edge_strength=1.0, creases=None, crease_sign=1.0):
    """The (x, y) of a shape map: boundary normals interpolated harmonically.

    On the sub-pixel boundary of each part of `mask` the vector is the
    outward unit normal times `edge_strength`; inside, x and y each solve
    Laplace's equation with those Dirichlet values (holes are boundaries too).
    For a disk this is exactly the sphere's (x, y) (docs/format.md §6).

    Parameters
    ----------
    mask : (H, W) bool or float array in [0, 1]
        The region, hard or antialiased (see :func:`inflate`). It is lightly
        smoothed (Gaussian, about 1 px) so that a staircase edge gives a
        smooth boundary; its 0.5 level is the boundary.
    edge_strength : float, optional
        Length of the boundary vector, in (0, 1]; smaller flattens the rim.
    creases : (H, W) bool or float array, optional
        Crease strokes inside the region (coverage > 0.5 counts). Across a
        crease the normal turns: on both sides it is set perpendicular to the
        stroke, pointing away from it.
    crease_sign : float, optional
        In [−1, 1]: +1 a ridge (normals point away from the stroke on both
        sides), −1 a valley (towards it); the magnitude is the tilt at the
        stroke.

    Returns
    -------
    xy : (H, W, 2) float32
        x (right) and y (up). Outside the region, where the antialiased
        coverage is partial, the boundary normal; elsewhere outside 0.

    Examples
    --------
    >>> yy, xx = np.mgrid[:64, :64] + 0.5 - 32
    >>> xy = harmonic_normals(np.hypot(xx, yy) < 25)
    >>> xy[32, [7, 32, 56]].round(2)  # left rim, centre, right rim
    array([[-0.98, -0.02],
           [ 0.02, -0.02],
           [ 0.98, -0.02]], dtype=float32)
    """
    outline = mask if isinstance(mask, Outline) else Outline.from_coverage(mask)
    return normals_from_outline(outline, edge_strength=edge_strength, creases=creases,
                                crease_sign=crease_sign)


def _check(edge_strength, crease_sign):
    if not (0 < edge_strength <= 1):
        raise ShapemapError(f"`edge_strength` must be in (0, 1]; got {edge_strength!r}")
    if not (-1 <= crease_sign <= 1) or crease_sign == 0:
        raise ShapemapError(f"`crease_sign` must be in [-1, 1] and not 0; got {crease_sign!r}")


def boundary_normals(system, outline):
    """Unit outward normal (m, 2) at each crossing of `system`, from `outline`."""
    pr, pc = system.pixel.T
    qr, qc = system.neighbour.T
    n_p = outline.normal[pr, pc].astype(np.float64)
    n_q = outline.normal[qr, qc].astype(np.float64)
    # seen from this part, a touching part's outward normal is reversed
    n_q[system.foreign] *= -1
    t = system.theta[:, None]
    v = (1 - t) * n_p + t * n_q
    length = np.hypot(v[:, 0], v[:, 1])[:, None]
    return np.where(length > 1e-9, v / np.maximum(length, 1e-12), n_p)


def normal_problem(outline, *, edge_strength=1.0, creases=None, crease_sign=1.0, system=None):
    """The Laplace problem for (x, y) of `outline`.

    Returns ``(system, values, crease_px)``: the :class:`DirichletSystem`
    (`system` itself when given and there is no crease), the (m, 2) boundary
    values at its crossings, and the crease pixels inside the shape (or None).
    Crease pixels leave the system; the pixels beside them take the crease
    value, ``crease_sign`` times the unit vector away from the stroke.
    """
    _check(edge_strength, crease_sign)
    h, w = outline.shape
    crease_px = None
    if creases is not None:
        creases = np.asarray(creases, np.float32)
        if creases.shape != (h, w):
            raise ShapemapError(f"creases must be {w}x{h} like the sketch; got {creases.shape[1]}x{creases.shape[0]}")
        crease_px = (creases > 0.5) & (outline.labels > 0)
        if not crease_px.any():
            crease_px = None
    if crease_px is None:
        if system is None:
            system = DirichletSystem(outline.labels, outline.phi)
        return system, edge_strength * boundary_normals(system, outline), None
    labels = np.where(crease_px, 0, outline.labels)
    if not (labels > 0).any():
        raise ShapemapError("the crease strokes cover the whole shape")
    system = DirichletSystem(labels, outline.phi, hard=crease_px)
    values = edge_strength * boundary_normals(system, outline)
    on_crease = crease_px[system.neighbour[:, 0], system.neighbour[:, 1]]
    across = _away_from(creases)[system.pixel[on_crease, 0], system.pixel[on_crease, 1]]
    values[on_crease] = crease_sign * across
    return system, values, crease_px


def solve_normals(outline, system, values, crease_px, *, edge_strength=1.0, guess=None, **solve_kw):
    """Solve the problem of :func:`normal_problem`; (H, W, 2) float32 x, y.

    `guess` (H, W, 2) is a first estimate for the iterative solver. Outside
    the shape, where the coverage is partial, (x, y) is the boundary normal
    times `edge_strength`; a crease pixel takes the value beside it.
    """
    h, w = outline.shape
    xy = np.zeros((h, w, 2), np.float32)
    rim = (outline.labels == 0) & (outline.coverage > 0)
    xy[rim] = edge_strength * outline.normal[rim]
    for k in range(2):
        x0 = None if guess is None else guess[:, :, k][system.inside]
        xy[:, :, k][system.inside] = system.solve(system.boundary_rhs(values[:, k]), x0=x0, **solve_kw)
    if crease_px is not None:
        _, (ri, ci) = ndimage.distance_transform_edt(~system.inside, return_indices=True)
        xy[crease_px] = xy[ri[crease_px], ci[crease_px]]
    return xy


def normals_from_outline(outline, *, edge_strength=1.0, creases=None, crease_sign=1.0, **solve_kw):
    """:func:`harmonic_normals` on an :class:`Outline`."""
    if outline.count == 0:
        _check(edge_strength, crease_sign)
        xy = np.zeros(outline.shape + (2,), np.float32)
        rim = outline.coverage > 0
        xy[rim] = edge_strength * outline.normal[rim]
        return xy
    system, values, crease_px = normal_problem(outline, edge_strength=edge_strength, creases=creases,
                                               crease_sign=crease_sign)
    return solve_normals(outline, system, values, crease_px, edge_strength=edge_strength, **solve_kw)


def _away_from(creases):
    """Unit vector (x right, y up) pointing away from the stroke centreline."""
    g = ndimage.gaussian_filter(creases, SIGMA_CREASE, mode="constant")
    g_row, g_col = np.gradient(g)
    length = np.hypot(g_row, g_col)
    safe = np.where(length > 1e-9, length, np.inf)
    return np.stack([-g_col / safe, g_row / safe], axis=-1)
