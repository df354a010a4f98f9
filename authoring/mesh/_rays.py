"""Ray backends: Embree (``embreex``) and trimesh's pure-Python engine, one interface.

An engine answers two questions for rays ``origins + t * direction``:
``first(origins, direction)`` gives the face each ray hits first (-1 for a
miss) and ``all(origins, direction)`` gives every hit as flat arrays
(ray index, t, +1 entering / -1 leaving). :func:`trace_rays` drives either
engine over the sample grid of a view.
"""

import numpy as np

from ._hits import inside_length, pad_hits
from ._view import sample_grid

_CHUNK = 1 << 18  # rays per call: bounds memory and feeds the progress bar
_MAX_HITS = 256


class EmbreeEngine:
    """Intel Embree through ``embreex``: about 10M first-hit rays/s on one core."""

    name = "embree"

    def __init__(self, mesh, *, eps):
        try:
            from embreex import rtcore_scene
            from embreex.mesh_construction import TriangleMesh
        except ImportError as exc:  # pragma: no cover - embreex is a dependency
            raise ImportError("ray backend 'embree' needs `pip install embreex`") from exc
        # embree works in float32: move the mesh to its own centre first
        self._origin = mesh.bounds.mean(axis=0)
        try:
            self._scene = rtcore_scene.EmbreeScene(robust=True)  # watertight edges
        except TypeError:  # older embreex: no robust flag
            self._scene = rtcore_scene.EmbreeScene()
        TriangleMesh(scene=self._scene, vertices=(mesh.vertices - self._origin).astype(np.float32),
                     indices=np.asarray(mesh.faces, dtype=np.int32))
        self._normals = np.asarray(mesh.face_normals)
        self._eps = eps

    def _run(self, origins, direction):
        o = (origins - self._origin).astype(np.float32)
        d = np.broadcast_to(direction.astype(np.float32), o.shape)
        res = self._scene.run(o, np.ascontiguousarray(d), output=1)
        return res["primID"].astype(np.int64), res["tfar"].astype(np.float64)

    def first(self, origins, direction):
        o = (origins - self._origin).astype(np.float32)
        d = np.ascontiguousarray(np.broadcast_to(direction.astype(np.float32), o.shape))
        return self._scene.run(o, d).astype(np.int64)  # primID only: the fastest query

    def all(self, origins, direction, *, faces=False):
        n = len(origins)
        origins = np.array(origins, dtype=np.float64)
        travelled = np.zeros(n)
        last = np.full(n, -1, np.int64)
        live = np.arange(n)
        rays, ts, hit_faces = [], [], []
        for _ in range(_MAX_HITS):
            if not len(live):
                break
            face, t = self._run(origins[live], direction)
            hit = face >= 0
            live, face, t = live[hit], face[hit], t[hit]
            travelled[live] += t
            new = face != last[live]  # a ray stuck on the face it left is not a new hit
            rays.append(live[new])
            ts.append(travelled[live[new]])
            hit_faces.append(face[new])
            last[live] = face
            step = t + self._eps
            origins[live] += step[:, None] * direction
            travelled[live] += self._eps
        ray = np.concatenate(rays) if rays else np.zeros(0, np.int64)
        face = np.concatenate(hit_faces) if hit_faces else np.zeros(0, np.int64)
        t = np.concatenate(ts) if ts else np.zeros(0)
        sign = _sign(self._normals[face], direction)
        return (ray, t, sign, face) if faces else (ray, t, sign)


class TriangleEngine:
    """trimesh's pure-Python (numpy + rtree) ray-triangle engine: slow, dependency-light."""

    name = "triangle"

    def __init__(self, mesh, *, eps):
        from trimesh.ray.ray_triangle import RayMeshIntersector

        self._ray = RayMeshIntersector(mesh)
        self._normals = np.asarray(mesh.face_normals)

    def _hits(self, origins, direction, multiple):
        d = np.broadcast_to(direction, origins.shape)
        face, ray, loc = self._ray.intersects_id(origins, d, multiple_hits=multiple,
                                                 return_locations=True)
        t = np.einsum("ij,j->i", loc - origins[ray], direction)
        return np.asarray(ray, np.int64), t, np.asarray(face, np.int64)

    def first(self, origins, direction):
        d = np.broadcast_to(direction, origins.shape)
        return np.asarray(self._ray.intersects_first(origins, d), np.int64)

    def all(self, origins, direction, *, faces=False):
        ray, t, face = self._hits(origins, direction, True)
        sign = _sign(self._normals[face], direction)
        return (ray, t, sign, face) if faces else (ray, t, sign)


RAY_ENGINES = {"embree": EmbreeEngine, "triangle": TriangleEngine}


def _sign(face_normals, direction):
    """+1 where a ray enters through the face (it faces the ray), -1 where it leaves."""
    return np.where(face_normals @ direction < 0, 1, -1).astype(np.int32)


def _chunks(n, progress):
    for lo in range(0, n, _CHUNK):
        hi = min(n, lo + _CHUNK)
        yield slice(lo, hi)
        if progress is not None:
            progress(hi - lo)


class RayTrace:
    """What a backend returns (see ``_core``): per-sample faces, per-pixel thickness."""

    def __init__(self, face, thickness, repaired, rays, thickness_rays, repaired_rays, ends=None):
        self.face = face                    # (N*H, N*W) int64, -1 = miss
        self.ends = ends                    # two-sided: per thickness ray, see trace_rays
        self.thickness = thickness          # (H, W) float64 world units, mean over hit rays
        self.repaired = repaired            # (H, W) bool, a repaired ray in the pixel
        self.rays = rays                    # first-hit rays cast
        self.thickness_rays = thickness_rays
        self.repaired_rays = repaired_rays


def trace_rays(mesh, rotation, size, window, samples, *, engine="embree", thickness=True,
               two_sided=False, progress=None):
    """Cast the view's rays with a ray engine.

    First hits at every one of the N x N samples of each pixel (normals and
    coverage); all hits for thickness at one ray per fully covered pixel (its
    centre: thickness is smooth) and at every hitting sample of a pixel on the
    silhouette, averaged per pixel. With `two_sided`, ``ends`` holds per
    thickness ray its pixel, view-space (x, y), the view-space z of its first
    and last hit, the last hit's face and its number of crossings.
    """
    W, H = size
    N = samples
    eps = 1e-5 * float(mesh.scale)
    eng = RAY_ENGINES[engine](mesh, eps=eps)
    direction = rotation.T @ np.array([0.0, 0.0, -1.0])
    z0 = float((mesh.vertices @ rotation.T)[:, 2].max()) + 1e-3 * float(mesh.scale) + eps

    def origins(x, y):
        # view -> world: the rows of R are the view axes in world coordinates
        return x[:, None] * rotation[0] + y[:, None] * rotation[1] + z0 * rotation[2]

    xs, ys = sample_grid(size, window, N)
    X = np.broadcast_to(xs[None, :], (N * H, N * W)).ravel()
    Y = np.broadcast_to(ys[:, None], (N * H, N * W)).ravel()
    face = np.empty(X.size, np.int64)
    for sl in _chunks(X.size, progress):
        face[sl] = eng.first(origins(X[sl], Y[sl]), direction)
    face = face.reshape(N * H, N * W)
    hit = face >= 0
    rays = int(X.size)

    thick = np.zeros((H, W))
    repaired = np.zeros((H, W), bool)
    if not thickness:
        return RayTrace(face, thick, repaired, rays, 0, 0)
    count = hit.reshape(H, N, W, N).sum(axis=(1, 3))
    full = count == N * N
    partial_sample = hit & ~np.repeat(np.repeat(full, N, axis=0), N, axis=1)
    cx, cy = sample_grid(size, window, 1)
    fi, fj = np.nonzero(full)
    si, sj = np.nonzero(partial_sample)
    tx = np.concatenate([cx[fj], xs[sj]])
    ty = np.concatenate([cy[fi], ys[si]])
    pix = np.concatenate([fi * W + fj, (si // N) * W + sj // N])
    length = np.empty(len(tx))
    bad = np.empty(len(tx), bool)
    if two_sided:
        z_first, z_last = np.empty(len(tx)), np.empty(len(tx))
        last_face, crossings = np.empty(len(tx), np.int64), np.empty(len(tx), np.int64)
    for sl in _chunks(len(tx), progress):
        if two_sided:
            ray, t, s, f = eng.all(origins(tx[sl], ty[sl]), direction, faces=True)
            t_pad, s_pad, ends = pad_hits(ray, t, s, sl.stop - sl.start, eps=eps, faces=f)
            z_first[sl], z_last[sl] = z0 - ends.first_t, z0 - ends.last_t
            last_face[sl], crossings[sl] = ends.last_face, ends.count
        else:
            ray, t, s = eng.all(origins(tx[sl], ty[sl]), direction)
            t_pad, s_pad = pad_hits(ray, t, s, sl.stop - sl.start, eps=eps)
        length[sl], bad[sl] = inside_length(t_pad, s_pad)
    n_per = np.bincount(pix, minlength=H * W)
    thick = (np.bincount(pix, weights=length, minlength=H * W) / np.maximum(n_per, 1)).reshape(H, W)
    repaired = (np.bincount(pix, weights=bad, minlength=H * W) > 0).reshape(H, W)
    ends = None
    if two_sided:
        ends = dict(pix=pix, x=tx, y=ty, z_front=z_first, z_back=z_last, face=last_face, crossings=crossings)
    return RayTrace(face, thick, repaired, rays, int(len(tx)), int(bad.sum()), ends)
