"""An independent ray trace of refraction through a mesh (issue 18's oracle).

Written from docs/snell.md's statement of the physics, sharing nothing with
the renderer: it imports numpy and trimesh (whose Embree intersector,
``trimesh.ray.ray_pyembree``, finds the hits), never shapemaps.

Each eye ray (0, 0, −1) starts in front of the mesh at a pixel centre; at every
hit it refracts by Snell's law about the mesh's smooth normal there (vertex
normals split at creases sharper than `crease` degrees, interpolated with the
hit's barycentric coordinates; the mesh tool's definition of a normal), or stops
if it is totally internally reflected; once it leaves the mesh for good it
goes on to the background plane z = plane_z. Nothing is clamped.
"""

import numpy as np
import trimesh


def _refract(d, n, eta):
    """Refract unit directions d at unit normals n facing against d, index ratio eta = n1/n2.

    Returns (new directions, total internal reflection mask)."""
    cos_i = -(d * n).sum(axis=1)
    k = 1 - eta * eta * (1 - cos_i * cos_i)
    tir = k < 0
    t = eta[:, None] * d + (eta * cos_i - np.sqrt(np.maximum(k, 0)))[:, None] * n
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    return t, tir


def trace(mesh, xs, ys, *, ior, plane_z, crease=30.0, max_hits=16):
    """Where each eye ray through (xs, ys) meets the plane z = plane_z (world units).

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Watertight, in view space (the viewer on +z looking along −z).
    xs, ys : (n,) float
        Start points of the rays (pixel centres in view space).
    ior : float
    plane_z : float

    Returns
    -------
    end : (n, 2) float64
        The plane hit (x, y); NaN where the ray never reaches the plane.
    crossings : (n,) int
        Surface crossings along the refracted path (0: missed the mesh).
    tir : (n,) bool
        Totally internally reflected somewhere.
    exit_z : (n,) float
        The z component of the direction leaving the mesh for good.
    """
    smooth = mesh if crease >= 180 else trimesh.graph.smooth_shade(mesh, angle=np.radians(crease),
                                                                   facet_minarea=None)
    ray = trimesh.ray.ray_pyembree.RayMeshIntersector(smooth)
    n = len(xs)
    scale = float(mesh.scale)
    top = float(mesh.vertices[:, 2].max()) + 0.01 * scale
    o = np.stack([xs, ys, np.full(n, top)], axis=1).astype(np.float64)
    d = np.tile([0.0, 0.0, -1.0], (n, 1))
    crossings = np.zeros(n, int)
    tir = np.zeros(n, bool)
    live = np.arange(n)
    eps = 1e-6 * scale
    for _ in range(max_hits):
        if not len(live):
            break
        tri, idx, loc = ray.intersects_id(o[live], d[live], multiple_hits=False, return_locations=True)
        hit_rays = live[idx]
        live = hit_rays  # rays that missed have left for good
        if not len(live):
            break
        bary = trimesh.triangles.points_to_barycentric(smooth.triangles[tri], loc)
        vn = smooth.vertex_normals[smooth.faces[tri]]
        nrm = (bary[:, :, None] * vn).sum(axis=1)
        nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
        entering = (smooth.face_normals[tri] * d[live]).sum(axis=1) < 0
        nrm = np.where(((nrm * d[live]).sum(axis=1) > 0)[:, None], -nrm, nrm)  # face the ray
        eta = np.where(entering, 1.0 / ior, ior)
        new, t_ir = _refract(d[live], nrm, eta)
        crossings[live] += 1
        tir[live[t_ir]] = True
        ok = ~t_ir
        live, new, loc = live[ok], new[ok], loc[ok]
        d[live] = new
        o[live] = loc + eps * new
    end = np.full((n, 2), np.nan)
    free = ~tir & (d[:, 2] < 0)
    s = (plane_z - o[free, 2]) / d[free, 2]
    end[free] = o[free, :2] + s[:, None] * d[free, :2]
    return end, crossings, tir, d[:, 2]
