"""Solving a sketch's fields: one multigrid for x, y (Laplace) and h (Poisson)."""

import numpy as np

from ._inflate import poisson_height
from ._normals import normal_problem, solve_normals
from ._solve import DIRECT_LIMIT, DirichletSystem

# Above this many unknowns the solve is geometric multigrid: the fields solved
# on a grid twice as coarse (recursively) are the first guess and that grid is
# the coarse level (measured at 1024²: 4 fine V-cycles a field instead of 5-9,
# 1.9 s instead of 3.4 s end to end); below it, Ruge–Stüben AMG alone.
CASCADE_MIN = 50_000


def solve_fields(outline, *, edge_strength=1.0, creases=None, crease_sign=1.0, solver="auto",
                 cascade_min=None, normals=True):
    """Solve the three fields of `outline`: Laplace for x and y, Poisson for h.

    Returns x, y (H, W, 2) float32 (None unless `normals`), h (H, W) float64
    in px², and the two :class:`DirichletSystem` used (h's, and x/y's, the
    same object without creases).

    With AMG and more than `cascade_min` (default ``CASCADE_MIN``) unknowns
    this is geometric multigrid: the same problem is solved first on
    :meth:`Outline.downsampled` (recursively), its fields upsampled
    bilinearly are the first guess (a cascade, as in full multigrid) and its
    systems are the coarse levels of the fine V-cycles
    (:meth:`DirichletSystem.use_coarse`). The answer is the fine grid's
    either way, to the solver's tolerance.
    """
    import cv2
    from scipy import ndimage

    cascade_min = CASCADE_MIN if cascade_min is None else cascade_min
    system = DirichletSystem(outline.labels, outline.phi)
    xy_system, values, crease_px = system, None, None
    if normals:
        xy_system, values, crease_px = normal_problem(outline, edge_strength=edge_strength,
                                                      creases=creases, crease_sign=crease_sign, system=system)
    method = solver
    if method == "auto":
        method = "direct" if system.n < DIRECT_LIMIT else "amg"
    guess_xy = guess_h = None
    if method == "amg" and system.n > cascade_min:
        coarse = outline.downsampled()
        c_creases = None
        if creases is not None:
            c = np.pad(creases, ((0, creases.shape[0] % 2), (0, creases.shape[1] % 2)))
            c_creases = c.reshape(c.shape[0] // 2, 2, c.shape[1] // 2, 2).max(axis=(1, 3))
        cxy, ch, csys, cxysys = solve_fields(coarse, edge_strength=edge_strength, creases=c_creases,
                                             crease_sign=crease_sign, solver="amg", cascade_min=cascade_min,
                                             normals=normals)
        system.use_coarse(csys)
        h, w = outline.shape
        size = (2 * coarse.shape[1], 2 * coarse.shape[0])
        guess_h = 4 * cv2.resize(ch.astype(np.float32), size, interpolation=cv2.INTER_LINEAR)[:h, :w]
        if normals:
            if xy_system is not system:
                xy_system.use_coarse(cxysys)
            # carry x, y past the coarse boundary (nearest inside value) so that
            # fine pixels along the boundary do not blend with zeros
            _, (ri, ci) = ndimage.distance_transform_edt(~cxysys.inside, return_indices=True)
            guess_xy = cv2.resize(cxy[ri, ci], size, interpolation=cv2.INTER_LINEAR)[:h, :w]
    xy = None
    if normals:
        xy = solve_normals(outline, xy_system, values, crease_px, edge_strength=edge_strength,
                           guess=guess_xy, method=method)
    height = poisson_height(system, guess=guess_h, method=method)
    return xy, height, system, xy_system
