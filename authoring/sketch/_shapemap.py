"""sketch → shape map: harmonic normals, Poisson thickness, antialiased coverage."""

from pathlib import Path

import numpy as np

import render
from render import ShapemapError

from ._inflate import poisson_height, thickness_from_system
from ._normals import normal_problem, solve_normals
from ._options import SOLVERS
from ._sketch import Sketch, read_sketch
from ._solve import DIRECT_LIMIT, DirichletSystem

# Above this many unknowns the solve is geometric multigrid: the fields solved
# on a grid twice as coarse (recursively) are the first guess and that grid is
# the coarse level (measured at 1024²: 3 fine V-cycles a field instead of 5-9,
# 1.6 s instead of 3.4 s end to end); below it, Ruge–Stüben AMG alone.
CASCADE_MIN = 50_000


def solve_fields(outline, *, edge_strength=1.0, creases=None, crease_sign=1.0, solver="auto",
                 cascade_min=None):
    """Solve the three fields of `outline`: Laplace for x and y, Poisson for h.

    Returns x, y (H, W, 2) float32, h (H, W) float64 in px², and the two
    :class:`DirichletSystem` used (h's, and x/y's, the same without creases).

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
    xy_system, values, crease_px = normal_problem(outline, edge_strength=edge_strength, creases=creases,
                                                  crease_sign=crease_sign, system=system)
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
                                             crease_sign=crease_sign, solver="amg", cascade_min=cascade_min)
        system.use_coarse(csys)
        if xy_system is not system:
            xy_system.use_coarse(cxysys)
        # carry x, y past the coarse boundary (nearest inside value) so that
        # fine pixels along the boundary do not blend with zeros
        _, (ri, ci) = ndimage.distance_transform_edt(~cxysys.inside, return_indices=True)
        h, w = outline.shape
        size = (2 * coarse.shape[1], 2 * coarse.shape[0])
        guess_xy = cv2.resize(cxy[ri, ci], size, interpolation=cv2.INTER_LINEAR)[:h, :w]
        guess_h = 4 * cv2.resize(ch.astype(np.float32), size, interpolation=cv2.INTER_LINEAR)[:h, :w]
    xy = solve_normals(outline, xy_system, values, crease_px, edge_strength=edge_strength, guess=guess_xy,
                       method=method)
    height = poisson_height(system, guess=guess_h, method=method)
    return xy, height, system, xy_system


def sketch_to_shapemap(sketch, *, edge_strength=1.0, thickness="inflate", gamma=0.5,
                       max_thickness=1.0, creases=None, crease_sign=1.0, solver="auto",
                       progress=None):
    """Make a shape map from a sketched outline (Lumo-style).

    Parameters
    ----------
    sketch : Sketch, str, Path or (H, W) array
        A :class:`Sketch` (from :func:`read_sketch`), a file to read with its
        defaults, or an (H, W) coverage array in [0, 1] taken as a filled
        silhouette.
    edge_strength : float, optional
        Length of the (x, y) vector on the boundary, in (0, 1].
    thickness : 'inflate' or float, optional
        'inflate': Poisson inflation, ``max_thickness · (h / max h)^gamma``
        per part (see :func:`inflate`); a number K in [0, 1]: d = K.
    gamma, max_thickness : float, optional
        The inflation profile.
    creases : (H, W) array, optional
        Crease strokes (coverage); see :func:`harmonic_normals`.
    crease_sign : float, optional
        +1 ridge, −1 valley (magnitude: tilt at the crease).
    solver : {'auto', 'amg', 'direct'}
        pyamg Ruge–Stüben AMG, or ``scipy.sparse.linalg.spsolve``.
    progress : callable, optional
        Called with a short stage name after each stage (for a progress bar).

    Returns
    -------
    render.ShapeMap
        x, y from the harmonic interpolation of the outward boundary normal,
        d from the inflation (0 where the coverage is partial outside the
        boundary), c the antialiased coverage.

    Examples
    --------
    >>> yy, xx = np.mgrid[:48, :48] + 0.5 - 24
    >>> disk = np.clip(20.5 - np.hypot(xx, yy), 0, 1)
    >>> sm = sketch_to_shapemap(disk)
    >>> sm.d[24, 24].round(3), sm.x[24, [4, 43]].round(2), sm.y[[4, 43], 24].round(2)
    (np.float32(1.0), array([-0.98,  0.98], dtype=float32), array([ 0.98, -0.98], dtype=float32))
    """
    if solver not in SOLVERS:
        raise ShapemapError(f"`solver` must be one of {', '.join(SOLVERS)}; got {solver!r}")
    flat = None
    if not (isinstance(thickness, str) and thickness == "inflate"):
        try:
            flat = float(thickness)
        except (TypeError, ValueError):
            raise ShapemapError(f"`thickness` must be 'inflate' or a number in [0, 1]; got {thickness!r}") from None
        if not (0 <= flat <= 1):
            raise ShapemapError(f"a flat `thickness` must be in [0, 1]; got {flat!r}")
    if isinstance(sketch, (str, Path)):
        sketch = read_sketch(sketch)
    elif not isinstance(sketch, Sketch):
        image = render.as_float32(np.asarray(sketch))
        if image.ndim != 2:
            raise ShapemapError(f"a sketch array must be (H, W) coverage; got shape {image.shape}")
        sketch = Sketch("silhouette", coverage=np.clip(image, 0, 1), description="coverage array")
    step = progress or (lambda stage: None)
    outline = sketch.outline()
    if outline.count == 0:
        raise ShapemapError("the sketch has no region larger than a speck to make a shape of")
    step("outline")
    xy, height, system, _ = solve_fields(outline, edge_strength=edge_strength, creases=creases,
                                         crease_sign=crease_sign, solver=solver)
    step("solve")
    if flat is None:
        d = thickness_from_system(system, gamma=gamma, max_thickness=max_thickness, height=height)
    else:
        d = np.where(outline.coverage > 0, flat, 0).astype(np.float32)
    step("thickness")
    return render.ShapeMap.from_channels(xy[:, :, 0], xy[:, :, 1], d, outline.coverage)


