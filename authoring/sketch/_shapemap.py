"""sketch → shape map: harmonic normals, Poisson thickness, antialiased coverage."""

from pathlib import Path

import numpy as np

from ... import render
from ...render import ShapemapError

from ._fields import solve_fields
from ._inflate import thickness_from_system
from ._options import SOLVERS
from ._sketch import Sketch, read_sketch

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


