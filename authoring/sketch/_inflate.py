"""Thickness by inflation: Poisson's equation −Δh = 1, h = 0 on the boundary."""

import numpy as np

from ...render import ShapemapError, as_float32

from ._solve import AMG_TOL_POISSON


def inflate(mask, *, gamma=0.5, max_thickness=1.0):
    """Thickness of a region by Poisson inflation, normalised per part.

    Solves −Δh = 1 on the region with h = 0 on its boundary, then returns
    ``d = max_thickness * (h / max h) ** gamma``, where ``max h`` is taken
    over each connected part (4-connected) of the region on its own: every
    part reaches `max_thickness` at its thickest point, whatever its size.

    Parameters
    ----------
    mask : (H, W) bool, uint8, uint16 or float array
        The region. Booleans (and integers, scaled to [0, 1]) are a hard mask
        whose boundary runs along the pixel edges. Floats in [0, 1] are read
        as antialiased coverage: a pixel is inside where ``mask > 0.5`` and
        the boundary is the 0.5 level, placed between pixel centres by linear
        interpolation (sub-pixel), so a well antialiased disk inflates to a
        round dome rather than a staircase.
    gamma : float, optional
        Exponent of the profile, > 0. The default 0.5 turns the paraboloid
        of a disk, h = (R² − r²)/4, into the sphere's d = sqrt(1 − r²/R²)
        (docs/format.md §6). 1 keeps the paraboloid; smaller values flatten the top.
    max_thickness : float, optional
        Thickness at the thickest point of each part, in [0, 1].

    Returns
    -------
    d : (H, W) float32
        In [0, max_thickness]; 0 outside the region.

    Notes
    -----
    The discretisation is the symmetric ghost-fluid one (Gibou et al. 2002)
    on the pixel grid, with the boundary at its sub-pixel crossing; the
    sparse system is solved by multigrid (geometric coarse grids with
    pyamg's Ruge–Stüben AMG at the bottom; a direct sparse solve for small
    regions). Memory and time grow linearly with the
    number of pixels inside; no dense matrix is formed. The profile near the
    boundary of a part follows ``(distance)^gamma``.

    Examples
    --------
    >>> mask = np.zeros((5, 5), bool)
    >>> mask[1:4, 1:4] = True
    >>> d = inflate(mask)
    >>> d[2].round(3)
    array([0.   , 0.809, 1.   , 0.809, 0.   ], dtype=float32)
    >>> inflate(mask, gamma=1.0, max_thickness=0.5)[2, 1:4].round(3)
    array([0.328, 0.5  , 0.328], dtype=float32)
    """
    m = as_float32(np.asarray(mask))
    if m.ndim != 2 or 0 in m.shape:
        raise ShapemapError(f"`mask` must be a non-empty (H, W) array; got shape {m.shape}")
    if not np.isfinite(m).all():
        raise ShapemapError("`mask` contains NaN or infinite values")
    _check_profile(gamma, max_thickness)
    from scipy import ndimage

    from ._fields import solve_fields
    from ._outline import Outline

    labels, count = ndimage.label(m > 0.5)
    if count == 0:
        return np.zeros(m.shape, np.float32)
    outline = Outline(labels.astype(np.int32), m - np.float32(0.5), np.zeros(m.shape + (2,), np.float32), m)
    _, height, system, _ = solve_fields(outline, normals=False)
    return thickness_from_system(system, gamma=gamma, max_thickness=max_thickness, height=height)


def _check_profile(gamma, max_thickness):
    if not (np.isfinite(gamma) and gamma > 0):
        raise ShapemapError(f"`gamma` must be a positive number; got {gamma!r}")
    if not (0 <= max_thickness <= 1):
        raise ShapemapError(f"`max_thickness` must be in [0, 1]; got {max_thickness!r}")


def poisson_height(system, *, guess=None, **solve_kw):
    """h of −Δh = 1, h = 0 at the crossings of `system`: (H, W) float64, px².

    `guess` (H, W) is a first estimate for the iterative solver.
    """
    solve_kw.setdefault("tol", AMG_TOL_POISSON)
    x0 = None if guess is None else np.asarray(guess, np.float64)[system.inside]
    u = system.solve(np.ones(system.n), x0=x0, **solve_kw)
    return system.to_image(np.maximum(u, 0.0), dtype=np.float64)


def thickness_from_system(system, *, gamma=0.5, max_thickness=1.0, height=None, **solve_kw):
    """d = max_thickness · (h / max h)^gamma per part of ``system.labels``."""
    from scipy import ndimage

    _check_profile(gamma, max_thickness)
    h = poisson_height(system, **solve_kw) if height is None else height
    top = np.ones(int(system.labels.max()) + 1)
    for k, box in enumerate(ndimage.find_objects(system.labels), start=1):
        if box is not None:
            peak = h[box][system.labels[box] == k].max()
            top[k] = peak if peak > 0 else 1.0
    ratio = np.clip(h / top[system.labels], 0.0, 1.0)
    d = max_thickness * ratio**gamma
    d[~system.inside] = 0.0
    return d.astype(np.float32)
