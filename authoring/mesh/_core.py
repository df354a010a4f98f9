"""mesh_to_shapemap: trace (or rasterise) a view, then shade and measure."""

import dataclasses
import time
import warnings

import numpy as np

from ...render import ShapeMap, ShapemapError

from ._hits import barycentric_2d
from ._load import load_mesh
from ._view import image_extent, sample_grid, view_rotation

THICKNESS_MODES = ("max", "normal-z")
# On a watertight mesh a few odd rays are numerical (a ray grazing a silhouette
# edge): counted in the report, warned about only above this share of pixels.
_GLITCH_SHARE = 0.01
_MAX_SAMPLES = 1 << 28  # 16384² at 1 sample or 8192² at 2x2: about 10 GB of work arrays


class MeshRepairWarning(UserWarning):
    """Some view rays saw an open or inconsistent surface and were repaired."""


@dataclasses.dataclass(frozen=True)
class MeshReport:
    """What :func:`mesh_to_shapemap` did, for logs and tests.

    ``thickness_unit`` is the world length that became d = 1 (the largest
    thickness under ``thickness='max'``, `thickness_scale` otherwise, 0 for
    ``'normal-z'``); ``repaired_share`` is repaired pixels / covered pixels;
    ``object_depth`` is that unit in layer shorter sides (the Snell mode's L
    that gives the mesh's true thickness); ``multi_crossing_pixels`` counts the
    back map's marked pixels (0 without `two_sided`).
    """

    backend: str
    faces: int
    watertight: bool
    window: tuple
    rays: int
    thickness_rays: int
    repaired_rays: int
    repaired_pixels: int
    covered_pixels: int
    repaired_share: float
    thickness_unit: float
    object_depth: float
    multi_crossing_pixels: int
    seconds: float


def _backend(name):
    from . import _raster, _rays

    backends = {
        "embree": lambda *a, **k: _rays.trace_rays(*a, engine="embree", **k),
        "triangle": lambda *a, **k: _rays.trace_rays(*a, engine="triangle", **k),
        "raster": _raster.trace_raster,
    }
    if name not in backends:
        raise ShapemapError(f"`backend` must be one of {', '.join(BACKENDS)}; got {name!r}")
    return backends[name]


#: Backend names: 'embree' (default), 'triangle' (trimesh's pure-Python rays),
#: 'raster' (OpenGL offscreen through pyrender's EGL platform, depth peeling).
BACKENDS = ("embree", "triangle", "raster")


def _size(size):
    if np.ndim(size) == 0:
        size = (size, size)
    try:
        W, H = (int(v) for v in size)
    except (TypeError, ValueError):
        raise ShapemapError(f"`size` must be W or (W, H); got {size!r}") from None
    if W < 1 or H < 1 or W != size[0] or H != size[1]:
        raise ShapemapError(f"`size` must be positive whole numbers; got {tuple(size)!r}")
    return W, H


def _to_view(v, R):
    """(M, 3) world vectors to view space; broadcasting, not a BLAS call with K = 3."""
    return v[:, 0:1] * R[:, 0] + v[:, 1:2] * R[:, 1] + v[:, 2:3] * R[:, 2]


def _shading_mesh(mesh, flat, crease):
    """The mesh whose vertex normals the shading interpolates: split at creases."""
    import trimesh

    if flat or crease >= 180 or len(mesh.face_adjacency_angles) == 0:
        return mesh
    if mesh.face_adjacency_angles.max() <= np.radians(crease):
        return mesh
    return trimesh.graph.smooth_shade(mesh, angle=np.radians(crease), facet_minarea=None)


def _view_normals(mesh, tri_xy, f, px, py, R, flat):
    """View-space unit normals at view-space points (px, py) of faces f: face normals, or
    vertex normals interpolated with the point's barycentric coordinates."""
    if flat:
        return _to_view(mesh.face_normals[f], R)
    bary = barycentric_2d(tri_xy[f], np.stack([px, py], axis=1))
    corner = mesh.faces[f]
    vn = mesh.vertex_normals
    world = (bary[:, 0:1] * vn[corner[:, 0]] + bary[:, 1:2] * vn[corner[:, 1]]
             + bary[:, 2:3] * vn[corner[:, 2]])
    normals = _to_view(world, R)
    normals /= np.maximum(np.sqrt((normals * normals).sum(axis=1, keepdims=True)), 1e-12)
    return normals


def _back_map(mesh, tri_xy, R, ends, size, window, plane, flat):
    """The back map (render.BackMap) from the first and last hit of each thickness ray."""
    from ...render import BackMap

    W, H = size
    shorter = min(window[1] - window[0], window[3] - window[2])  # world length of the layer's shorter side
    ok = ends["crossings"] >= 2  # a ray that enters and leaves
    pix = ends["pix"][ok]
    normals = _view_normals(mesh, tri_xy, ends["face"][ok], ends["x"][ok], ends["y"][ok], R, flat)
    normals[normals[:, 2] > 0] *= -1  # outward where the ray leaves: away from the viewer
    n = np.bincount(pix, minlength=W * H)
    per = np.maximum(n, 1)

    def mean(values):
        return np.bincount(pix, weights=values, minlength=W * H) / per

    front = mean((ends["z_front"][ok] - plane) / shorter)
    back = mean((ends["z_back"][ok] - plane) / shorter)
    crossings = np.zeros(W * H, np.int64)
    np.maximum.at(crossings, pix, ends["crossings"][ok])
    data = np.stack([mean(normals[:, 0]), mean(normals[:, 1]), front, back], axis=-1)
    data[n == 0] = 0
    return BackMap(data.reshape(H, W, 4).astype(np.float32), (crossings > 2).reshape(H, W)), crossings


def mesh_to_shapemap(mesh_or_path, *, size=(1024, 1024), view="front", rotate=None, margin=0.05,
                     extent=None, samples=2, thickness="max", thickness_scale=None, flat=False,
                     crease=30.0, backend="embree", two_sided=False, return_report=False, progress=None):
    """Render a shape map of a mesh: view-space normals and thickness (docs/format.md §2).

    Parameters
    ----------
    mesh_or_path : str, os.PathLike, trimesh.Trimesh or trimesh.Scene
        Anything :func:`load_mesh` takes.
    size : int or (W, H) int
        Image size in pixels.
    view : {'front', 'back', 'left', 'right', 'top', 'bottom'}
        Where the camera stands; see :data:`VIEWS` (world +y up, front = +z).
    rotate : (3,) float, optional
        Degrees about the view's x, y, z axes, applied after `view`.
    margin : float
        Free border when fitting the mesh, as a share of the shorter side.
    extent : float or (4,) float, optional
        Place instead of fit: the shorter side spans `extent` world units
        centred on the view axis, or the window (xmin, xmax, ymin, ymax).
    samples : int
        N x N stratified rays per pixel; coverage c is the share that hit.
    thickness : {'max', 'normal-z'}
        'max': d is the length of the view ray inside the mesh divided by
        the largest such length (or by `thickness_scale`); 'normal-z': d = n_z.
    thickness_scale : float, optional
        World length that maps to d = 1 (longer is clipped), so that frames
        and objects share one scale. Only with ``thickness='max'``.
    flat : bool
        Face normals instead of normals interpolated from the vertices.
    crease : float
        Degrees: edges sharper than this keep a crisp normal (smooth shading
        is split there); 180 smooths everything.
    backend : {'embree', 'triangle', 'raster'}
    two_sided : bool
        Also return the back map (render.BackMap) from the same rays: the
        first entry and the last exit of the view ray, the outward normal at
        the exit, and a mark where the ray crossed the surface more than
        twice (see Notes). Ray backends only.
    return_report : bool
        Also return a :class:`MeshReport`.
    progress : callable, optional
        Called as ``progress(done, total)`` with the work units (rays) done.

    Returns
    -------
    shapemap : render.ShapeMap
    back : render.BackMap
        Only with `two_sided`.
    report : MeshReport
        Only with `return_report`.

    Warns
    -----
    MeshRepairWarning
        When view rays met an open or inconsistent surface and their
        thickness was repaired (see Notes); says the share of pixels. On a
        watertight mesh only when 1 % of the covered pixels or more are
        affected (a few grazing rays are rounding, and only counted).

    Notes
    -----
    Normals: at each sample, the first surface hit's normal, interpolated
    from the vertex normals with the hit's barycentric coordinates, turned
    into view space; where the visible face looks away from the viewer (the
    inside of an open cup, flipped faces) the normal is flipped to the visible
    side. x, y and d are averages over the samples that hit; c = hits / N².

    Thickness: all hits along a ray, sorted, summed where the winding number
    is positive; rays that do not close are repaired by ray parity (see
    ``inside_length``), counted in the report and warned about.

    Back map (`two_sided`): from the same thickness rays, the view-space depth
    of the first hit (front) and of the last (back), in layer shorter sides
    relative to the layer plane: the plane through the middle of the mesh's
    depth range in this view, or, with `extent`, through the world origin (so
    that frames placed alike share it). The back normal is the last hit's,
    interpolated as the front's and turned to face away from the viewer.
    Averages per pixel as for thickness. A ray with more than two crossings
    (a torus from the side) is taken as solid from its first entry to its
    last exit, the pixel is marked (``BackMap.multi``) and counted in the
    report (``multi_crossing_pixels``); rays with a single hit (grazing) are
    left out of the back map.

    Examples
    --------
    >>> import trimesh
    >>> sm = mesh_to_shapemap(trimesh.creation.icosphere(3), size=16, margin=0)
    >>> sm.shape, round(float(sm.d.max()), 2), round(float(sm.c[8, 8]), 2)
    ((16, 16), 1.0, 1.0)
    """
    start = time.perf_counter()
    W, H = _size(size)
    try:
        ok = int(samples) == samples and samples >= 1
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ShapemapError(f"`samples` must be a whole number >= 1; got {samples!r}")
    samples = int(samples)
    if W * H * samples * samples > _MAX_SAMPLES:
        raise ShapemapError(f"{W}x{H} pixels with {samples}x{samples} samples is more than "
                            f"{_MAX_SAMPLES:,} rays; lower `size` or `samples`")
    if thickness not in THICKNESS_MODES:
        raise ShapemapError(f"`thickness` must be one of {', '.join(THICKNESS_MODES)}; got {thickness!r}")
    if thickness_scale is not None:
        if thickness != "max":
            raise ShapemapError("`thickness_scale` applies to thickness='max' only")
        if not (np.isfinite(thickness_scale) and thickness_scale > 0):
            raise ShapemapError(f"`thickness_scale` must be a positive length; got {thickness_scale!r}")
    if not (np.isfinite(crease) and 0 <= crease <= 180):
        raise ShapemapError(f"`crease` must be in [0, 180] degrees; got {crease!r}")
    trace = _backend(backend)
    if two_sided and backend == "raster":
        raise ShapemapError("`two_sided` needs a ray backend (embree or triangle), not raster")
    if two_sided and thickness != "max":
        raise ShapemapError("`two_sided` needs thickness='max' (the rays through the mesh)")
    R = view_rotation(view, rotate)

    mesh = load_mesh(mesh_or_path)
    watertight = bool(mesh.is_watertight)
    mesh = _shading_mesh(mesh, flat, crease)
    verts = mesh.vertices @ R.T
    tri_xy = verts[mesh.faces][:, :, :2]
    e1, e2 = tri_xy[:, 1] - tri_xy[:, 0], tri_xy[:, 2] - tri_xy[:, 0]
    if np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]).sum() <= 1e-12 * float(mesh.scale) ** 2:
        raise ShapemapError("the mesh projects to zero area in this view")
    window = image_extent(verts, (W, H), margin=margin, extent=extent)

    total = samples * samples * W * H + (W * H if thickness == "max" else 0)
    done = [0]

    def tick(n):
        done[0] += n
        if progress is not None:
            progress(min(done[0], total), total)

    extra = {"two_sided": True} if two_sided else {}
    res = trace(mesh, R, (W, H), window, samples, thickness=thickness == "max", progress=tick, **extra)

    # shading: per-sample normals, averaged per pixel over the samples that hit
    N = samples
    xs, ys = sample_grid((W, H), window, N)
    hit = res.face >= 0
    ri, rj = np.nonzero(hit)
    f = res.face[ri, rj]
    normals = _view_normals(mesh, tri_xy, f, xs[rj], ys[ri], R, flat)
    # the visible side: a face seen from behind (inside of an open cup) shows -n
    fn = mesh.face_normals[f]
    back = fn[:, 0] * R[2, 0] + fn[:, 1] * R[2, 1] + fn[:, 2] * R[2, 2] < 0
    normals[back] *= -1
    pix = (ri // N) * W + rj // N
    count = np.bincount(pix, minlength=W * H)
    per = np.maximum(count, 1)
    nx = np.bincount(pix, weights=normals[:, 0], minlength=W * H) / per
    ny = np.bincount(pix, weights=normals[:, 1], minlength=W * H) / per
    c = count / float(N * N)
    covered = count > 0

    if thickness == "normal-z":
        d = np.bincount(pix, weights=normals[:, 2], minlength=W * H) / per
        unit = 0.0
    else:
        d = res.thickness.ravel().copy()
        unit = float(thickness_scale) if thickness_scale is not None else float(d.max())
        d = d / unit if unit > 0 else np.zeros_like(d)
    d = np.where(covered, np.clip(d, 0, 1), 0.0)

    repaired = res.repaired.ravel() & covered
    n_cov = int(covered.sum())
    share = float(repaired.sum()) / max(n_cov, 1)
    if res.repaired_rays and (not watertight or share >= _GLITCH_SHARE):
        warnings.warn(
            f"the mesh is {'watertight' if watertight else 'not watertight'}: {res.repaired_rays} view "
            f"rays met an open or inconsistent surface and were repaired by ray parity "
            f"({100 * share:.2f}% of covered pixels)", MeshRepairWarning, stacklevel=2)
    sm = ShapeMap.from_channels(*(a.reshape(H, W).astype(np.float32) for a in (nx, ny, d, c)))
    out = (sm,)
    multi = 0
    if two_sided:
        plane = 0.0 if extent is not None else 0.5 * float(verts[:, 2].min() + verts[:, 2].max())
        back_map, crossings = _back_map(mesh, tri_xy, R, res.ends, (W, H), window, plane, flat)
        out += (back_map,)
        multi = int((crossings > 2).sum())
    if not return_report:
        return out[0] if len(out) == 1 else out
    report = MeshReport(
        backend=backend, faces=int(len(mesh.faces)), watertight=watertight, window=window,
        rays=res.rays, thickness_rays=res.thickness_rays, repaired_rays=res.repaired_rays,
        repaired_pixels=int(repaired.sum()), covered_pixels=n_cov, repaired_share=share,
        thickness_unit=unit, object_depth=unit / min(window[1] - window[0], window[3] - window[2]),
        multi_crossing_pixels=multi, seconds=time.perf_counter() - start)
    return (*out, report)
