"""What both kinds of backend share: hits along a ray to a thickness, and the
barycentric coordinates of a sample in the face it sees."""

import numpy as np


def inside_length(t, s):
    """Length of each ray inside the mesh, from its sorted hits.

    Parameters
    ----------
    t : (R, K) float
        Distances of the hits along each ray, ascending; padding (where
        ``s == 0``) comes last and must be finite.
    s : (R, K) int
        +1 where the ray enters the mesh (the face looks at the viewer), -1
        where it leaves, 0 for padding.

    Returns
    -------
    length : (R,) float64
    repaired : (R,) bool
        Rays whose hits do not describe a closed surface and were repaired.

    Notes
    -----
    A ray whose winding number (+1 per entry, -1 per exit) never drops below
    zero and ends at zero is *consistent*: its length is the total length
    where the winding number is positive, so nested and overlapping closed
    bodies (a glass shell around a liquid) count once each.

    Any other ray with hits (an open mesh, flipped faces, a missed hit) is
    repaired by ray parity, ignoring orientation: with an even count k the
    hits pair up in order, (t1, t2), (t3, t4), ...; with an odd count the
    pairing is tried from the front (dropping the last hit) and from the back
    (dropping the first) and the shorter length is kept, so a repair never
    invents thickness beyond the hits it saw (a single hit gives 0).

    Examples
    --------
    >>> t = np.array([[1.0, 2.0, 3.0, 5.0], [1.0, 4.0, 0.0, 0.0], [1.0, 0, 0, 0]])
    >>> s = np.array([[1, 1, -1, -1], [1, -1, 0, 0], [-1, 0, 0, 0]])
    >>> inside_length(t, s)
    (array([4., 3., 0.]), array([False, False,  True]))
    """
    t = np.asarray(t, dtype=np.float64)
    s = np.asarray(s, dtype=np.int32)
    R, K = t.shape
    if K == 0:
        return np.zeros(R), np.zeros(R, bool)
    k = (s != 0).sum(axis=1)
    winding = np.cumsum(s, axis=1)
    consistent = (winding.min(axis=1) >= 0) & (winding[:, -1] == 0)
    inside = (winding[:, :-1] > 0) & (s[:, 1:] != 0)
    by_winding = (np.diff(t, axis=1) * inside).sum(axis=1)

    p = np.arange(K)[None, :]
    kk = k[:, None]
    odd_p = p % 2 == 1
    front = np.where(p < 2 * (kk // 2), np.where(odd_p, 1.0, -1.0), 0.0)
    back = np.where((kk % 2 == 1) & (p >= 1) & (p < kk), np.where(odd_p, -1.0, 1.0), 0.0)
    from_front = (t * front).sum(axis=1)
    from_back = (t * back).sum(axis=1)
    by_parity = np.where(k % 2 == 0, from_front, np.minimum(from_front, from_back))
    length = np.where(consistent, by_winding, by_parity)
    return length, ~consistent & (k > 0)


def pad_hits(ray, t, s, n_rays, *, eps=0.0, faces=None):
    """Gather flat hit lists into sorted, padded (R, K) arrays.

    Hits of one ray closer than `eps` are merged first: two with the same
    orientation (a ray through the edge two faces share) count once, an entry
    and an exit (a ray grazing a silhouette edge) cancel.

    Parameters
    ----------
    ray : (M,) int
        Which ray each hit belongs to, in [0, n_rays).
    t : (M,) float
    s : (M,) int
        +1 entering, -1 leaving.
    n_rays : int
    faces : (M,) int, optional
        The face of each hit: then the first and last hit of each ray are
        returned too (the two-sided map's first entry and last exit).

    Returns
    -------
    t_pad, s_pad : (n_rays, K) arrays for :func:`inside_length`.
    ends : :class:`RayEnds`
        Only with `faces`.

    Examples
    --------
    >>> tp, sp = pad_hits(np.array([1, 0, 1]), np.array([2.0, 1.0, 1.0]), np.array([-1, 1, 1]), 2)
    >>> tp.tolist(), sp.tolist()
    ([[1.0, 0.0], [1.0, 2.0]], [[1, 0], [1, -1]])
    """
    ray = np.asarray(ray, dtype=np.int64)
    t = np.asarray(t, dtype=np.float64)
    s = np.asarray(s, dtype=np.int32)
    order = np.lexsort((t, ray))
    ray, t, s = ray[order], t[order], s[order]
    if faces is not None:
        faces = np.asarray(faces, dtype=np.int64)[order]
    if eps > 0 and len(ray) > 1:
        keep = _merge_close(ray, t, s, eps)
        ray, t, s = ray[keep], t[keep], s[keep]
        if faces is not None:
            faces = faces[keep]
    counts = np.bincount(ray, minlength=n_rays)
    K = int(counts.max()) if len(counts) else 0
    start = np.concatenate([[0], np.cumsum(counts)[:-1]])
    rank = np.arange(len(ray)) - start[ray]
    t_pad = np.zeros((n_rays, K))
    s_pad = np.zeros((n_rays, K), np.int32)
    t_pad[ray, rank] = t
    s_pad[ray, rank] = s
    if faces is None:
        return t_pad, s_pad
    hit = counts > 0
    first, last = start[hit], (start + counts - 1)[hit]
    first_t, last_t = np.zeros(n_rays), np.zeros(n_rays)
    last_face = np.full(n_rays, -1, np.int64)
    first_t[hit], last_t[hit], last_face[hit] = t[first], t[last], faces[last]
    return t_pad, s_pad, RayEnds(first_t, last_t, last_face, counts)


class RayEnds:
    """First entry and last exit of each ray (see :func:`pad_hits`): distances along the
    ray, the face of the last hit (-1 for none) and the number of surface crossings."""

    def __init__(self, first_t, last_t, last_face, count):
        self.first_t, self.last_t, self.last_face, self.count = first_t, last_t, last_face, count


def _merge_close(ray, t, s, eps):
    keep = np.ones(len(ray), bool)
    close = (ray[1:] == ray[:-1]) & (t[1:] - t[:-1] < eps)
    same = close & (s[1:] == s[:-1])
    keep[1:][same] = False                      # duplicate through a shared edge
    graze = close & (s[1:] != s[:-1])
    graze &= ~np.concatenate([[False], graze[:-1]])  # do not cancel a hit twice
    keep[1:][graze] = False
    keep[:-1][graze] = False
    return keep


def barycentric_2d(tri_xy, p):
    """Barycentric coordinates of points in projected triangles.

    An orthographic projection is affine, so a sample's barycentric
    coordinates in the projected triangle are those of the 3D hit point.

    Parameters
    ----------
    tri_xy : (M, 3, 2) float
        Projected corners.
    p : (M, 2) float

    Returns
    -------
    bary : (M, 3) float64
        Clipped to [0, 1] and summing to 1 (samples a rounding error outside
        the triangle are pulled onto it; edge-on triangles give 1/3 each).

    Examples
    --------
    >>> barycentric_2d(np.array([[[0.0, 0], [1, 0], [0, 1]]]), np.array([[0.25, 0.5]]))
    array([[0.25, 0.25, 0.5 ]])
    """
    a, b, c = tri_xy[:, 0], tri_xy[:, 1], tri_xy[:, 2]
    v0, v1, v2 = b - a, c - a, p - a
    den = v0[:, 0] * v1[:, 1] - v1[:, 0] * v0[:, 1]
    ok = np.abs(den) > 1e-300
    den = np.where(ok, den, 1.0)
    w1 = (v2[:, 0] * v1[:, 1] - v1[:, 0] * v2[:, 1]) / den
    w2 = (v0[:, 0] * v2[:, 1] - v2[:, 0] * v0[:, 1]) / den
    bary = np.stack([1 - w1 - w2, w1, w2], axis=1)
    bary[~ok] = 1 / 3
    np.clip(bary, 0, 1, out=bary)
    bary /= bary.sum(axis=1, keepdims=True)
    return bary
