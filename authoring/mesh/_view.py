"""The view: named views and rotations, and where the image lies in view space.

View space is docs/format.md §1's: +x image-right, +y image-up, +z towards the viewer,
who looks along -z (orthographic). The world is taken as glTF/OBJ do: +y up,
the object's front facing +z, so ``view='front'`` is the identity.
"""

import numpy as np

from ...render import ShapemapError

#: Named views as rotations (degrees about the view's x, y, z axes). The camera
#: of 'left' stands at world -x looking along +x, which is the same as turning
#: the object +90 degrees about the vertical axis; 'top' looks down along -y
#: with the object's back at the top of the image.
VIEWS = {
    "front": (0.0, 0.0, 0.0),
    "back": (0.0, 180.0, 0.0),
    "left": (0.0, 90.0, 0.0),
    "right": (0.0, -90.0, 0.0),
    "top": (90.0, 0.0, 0.0),
    "bottom": (-90.0, 0.0, 0.0),
}


def _euler(angles):
    from scipy.spatial.transform import Rotation

    return Rotation.from_euler("xyz", angles, degrees=True).as_matrix()


def view_rotation(view="front", rotate=None):
    """The rotation that takes world coordinates to view coordinates.

    Parameters
    ----------
    view : {'front', 'back', 'left', 'right', 'top', 'bottom'}
        Where the camera stands (see :data:`VIEWS`).
    rotate : (3,) float, optional
        Further turns of the object, in degrees, about the view's fixed axes:
        first x (image-right), then y (image-up), then z (towards the viewer),
        applied after `view`; positive angles turn counter-clockwise as seen
        from the axis' tip (right-hand rule).

    Returns
    -------
    R : (3, 3) float64
        ``p_view = R @ p_world``.

    Examples
    --------
    >>> np.round(view_rotation("left") @ [1.0, 0.0, 0.0], 6) + 0.0  # world +x points away
    array([ 0.,  0., -1.])
    >>> np.allclose(view_rotation("left"), view_rotation(rotate=(0, 90, 0)))
    True
    """
    if view not in VIEWS:
        raise ShapemapError(f"`view` must be one of {', '.join(VIEWS)}; got {view!r}")
    R = _euler(VIEWS[view])
    if rotate is not None:
        rotate = np.asarray(rotate, dtype=np.float64)
        if rotate.shape != (3,) or not np.isfinite(rotate).all():
            raise ShapemapError(f"`rotate` must be three finite angles RX,RY,RZ; got {rotate.tolist()!r}")
        R = _euler(rotate) @ R
    return R


def image_extent(points, size, *, margin=0.05, extent=None):
    """The view-space window ``(xmin, xmax, ymin, ymax)`` the image shows.

    Parameters
    ----------
    points : (n, 3) float
        The mesh's vertices in view space (used only when fitting).
    size : (W, H) int
        Image size in pixels.
    margin : float
        When fitting, the free border on each side as a share of the image's
        shorter side, in [0, 0.5).
    extent : float or (4,) float, optional
        Place the mesh instead of fitting it: a single number S makes the
        shorter image side span S world units centred on the view axis; four
        numbers give the window (xmin, xmax, ymin, ymax) in view space, whose
        aspect must match the image's (square pixels).

    Returns
    -------
    window : tuple of 4 float

    Examples
    --------
    >>> image_extent(np.array([[-1.0, -1, 0], [1, 1, 0]]), (100, 100), margin=0)
    (-1.0, 1.0, -1.0, 1.0)
    >>> image_extent(None, (200, 100), extent=2)
    (-2.0, 2.0, -1.0, 1.0)
    """
    W, H = size
    if extent is not None:
        ext = np.atleast_1d(np.asarray(extent, dtype=np.float64))
        if ext.shape == (1,):
            if not (np.isfinite(ext[0]) and ext[0] > 0):
                raise ShapemapError(f"`extent` must be a positive size; got {float(ext[0])}")
            half = 0.5 * float(ext[0]) / min(W, H)
            return (-half * W, half * W, -half * H, half * H)
        if ext.shape != (4,) or not np.isfinite(ext).all():
            raise ShapemapError("`extent` must be one size S or XMIN,XMAX,YMIN,YMAX")
        x0, x1, y0, y1 = ext
        if x1 <= x0 or y1 <= y0:
            raise ShapemapError(f"`extent` must have XMAX > XMIN and YMAX > YMIN; got {ext.tolist()}")
        if abs((x1 - x0) / (y1 - y0) / (W / H) - 1) > 1e-3:
            raise ShapemapError(f"`extent` {ext.tolist()} has aspect {(x1 - x0) / (y1 - y0):.4g} "
                                f"but the image {W}x{H} has {W / H:.4g}; pixels must stay square")
        return tuple(float(e) for e in ext)
    if not (0 <= margin < 0.5):
        raise ShapemapError(f"`margin` must be in [0, 0.5); got {margin}")
    lo, hi = points[:, :2].min(axis=0), points[:, :2].max(axis=0)
    span = hi - lo
    if not (span > 0).all():
        raise ShapemapError("the mesh projects to zero area in this view")
    pad = margin * min(W, H)
    scale = min((W - 2 * pad) / span[0], (H - 2 * pad) / span[1])  # pixels per world unit
    centre = 0.5 * (lo + hi)
    hw, hh = 0.5 * W / scale, 0.5 * H / scale
    return (float(centre[0] - hw), float(centre[0] + hw), float(centre[1] - hh), float(centre[1] + hh))


def sample_grid(size, window, samples):
    """View-space (x, y) of the N x N stratified rays of every pixel.

    Each pixel is split into N x N equal cells and one ray goes through the
    centre of each cell, so the grid is the image at N times the resolution.

    Returns
    -------
    x : (N*W,) float64
        Columns, left to right.
    y : (N*H,) float64
        Rows, top to bottom (y decreasing), docs/format.md §1.

    Examples
    --------
    >>> x, y = sample_grid((2, 1), (0.0, 2.0, 0.0, 1.0), 1)
    >>> x.tolist(), y.tolist()
    ([0.5, 1.5], [0.5])
    """
    W, H = size
    x0, x1, y0, y1 = window
    x = x0 + (np.arange(W * samples) + 0.5) * ((x1 - x0) / (W * samples))
    y = y1 - (np.arange(H * samples) + 0.5) * ((y1 - y0) / (H * samples))
    return x, y
