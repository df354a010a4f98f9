"""Meshes with known geometry, for samples, tests and benchmarks."""

import numpy as np

#: The wine bottle's dimensions (world units; the body's outer radius is 1).
BOTTLE = {
    "body_radius": 1.0, "neck_radius": 0.38, "wall": 0.06, "bottom": 0.1,
    "body_top": 3.0, "neck_bottom": 4.3, "neck_top": 5.5, "lip_radius": 0.46, "height": 5.8,
    "liquid_level": 2.2, "gap": 0.004,
}


def _revolve(profile, sections):
    """Revolve an (r, h) profile from axis to axis about +y into a closed solid."""
    import trimesh

    mesh = trimesh.creation.revolve(np.asarray(profile, dtype=np.float64), sections=sections)
    # trimesh revolves about +z; stand the solid up along +y (z -> y, y -> -z)
    mesh.apply_transform(trimesh.transformations.rotation_matrix(-np.pi / 2, [1, 0, 0]))
    if mesh.volume < 0:
        mesh.invert()
    return mesh


def wine_bottle(*, sections=128, level=None):
    """A half-full wine bottle: a glass shell and the liquid inside it.

    Parameters
    ----------
    sections : int
        Segments around the axis.
    level : float, optional
        Height of the liquid's surface (default ``BOTTLE['liquid_level']``,
        below the shoulder).

    Returns
    -------
    glass, liquid : trimesh.Trimesh
        Watertight solids standing on y = 0 along +y. The glass is the closed
        shell (outer surface, lip, inner surface); the liquid follows the
        inner wall, shrunk by ``BOTTLE['gap']`` so that no two surfaces
        coincide. At the axis the view ray crosses 2 x wall of glass in the
        neck and 2 x (body_radius - gap) in the liquid-filled body.

    Examples
    --------
    >>> glass, liquid = wine_bottle(sections=32)
    >>> glass.is_watertight, liquid.is_watertight
    (True, True)
    """
    b = BOTTLE
    level = b["liquid_level"] if level is None else level
    s = np.linspace(0, 1, 24)[1:-1]
    ease = 0.5 - 0.5 * np.cos(np.pi * s)  # the shoulder: a smooth S from body to neck
    sh_h = b["body_top"] + s * (b["neck_bottom"] - b["body_top"])
    sh_r = b["body_radius"] + ease * (b["neck_radius"] - b["body_radius"])
    w, R, Rn = b["wall"], b["body_radius"], b["neck_radius"]
    outer = ([(0, 0), (R - 0.04, 0), (R, 0.04), (R, b["body_top"])] + list(zip(sh_r, sh_h))
             + [(Rn, b["neck_bottom"]), (Rn, b["neck_top"]), (b["lip_radius"], b["neck_top"] + 0.05),
                (b["lip_radius"], b["height"] - 0.05), (Rn, b["height"])])
    inner = ([(Rn - w, b["height"]), (Rn - w, b["neck_bottom"])] + list(zip(sh_r[::-1] - w, sh_h[::-1]))
             + [(R - w, b["body_top"]), (R - w, b["bottom"]), (0, b["bottom"])])
    glass = _revolve(outer + inner, sections)
    g = b["gap"]
    liquid = _revolve([(0, b["bottom"] + g), (R - w - g, b["bottom"] + g), (R - w - g, level), (0, level)],
                      sections)
    return glass, liquid


def torus_knot(p=2, q=3, *, segments=512, sides=24, tube=0.35):
    """A closed tube along a (p, q) torus knot: a smooth, self-occluding test mesh.

    The centre line is ((2 + cos qt) cos pt, (2 + cos qt) sin pt, -sin qt);
    the tube's cross-section is a circle of radius `tube`, oriented by the
    curve's Frenet frame. ``2 * segments * sides`` faces, watertight.

    Examples
    --------
    >>> torus_knot(segments=64, sides=8).is_watertight
    True
    """
    import trimesh

    t = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    rr = 2 + np.cos(q * t)
    c = np.stack([rr * np.cos(p * t), rr * np.sin(p * t), -np.sin(q * t)], axis=1)
    d1 = np.roll(c, -1, axis=0) - np.roll(c, 1, axis=0)
    d2 = np.roll(c, -1, axis=0) - 2 * c + np.roll(c, 1, axis=0)
    T = d1 / np.linalg.norm(d1, axis=1, keepdims=True)
    B = np.cross(T, d2)
    B /= np.linalg.norm(B, axis=1, keepdims=True)
    Nrm = np.cross(B, T)
    a = np.linspace(0, 2 * np.pi, sides, endpoint=False)
    verts = (c[:, None, :] + tube * (np.cos(a)[None, :, None] * Nrm[:, None, :]
                                     + np.sin(a)[None, :, None] * B[:, None, :])).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(segments), np.arange(sides), indexing="ij")
    v00 = i * sides + j
    v10 = ((i + 1) % segments) * sides + j
    v11 = ((i + 1) % segments) * sides + (j + 1) % sides
    v01 = i * sides + (j + 1) % sides
    faces = np.concatenate([np.stack([v00, v10, v11], -1).reshape(-1, 3),
                            np.stack([v00, v11, v01], -1).reshape(-1, 3)])
    mesh = trimesh.Trimesh(verts, faces, process=False)
    if mesh.volume < 0:
        mesh.invert()
    return mesh


def _turned(mesh, degrees):
    """`mesh` turned by (RX, RY, RZ) degrees about the world x, y, z axes, in that order."""
    from scipy.spatial.transform import Rotation

    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("xyz", degrees, degrees=True).as_matrix()
    mesh.apply_transform(T)
    return mesh


def ellipsoid(radii=(1.0, 0.6, 0.45), *, centre=(0.3, -0.2, 0.25), turn=(35.0, 25.0, 10.0), subdivisions=5):
    """An ellipsoid, off the origin and turned so that its back is no mirror of its front.

    Examples
    --------
    >>> m = ellipsoid(subdivisions=2)
    >>> m.is_watertight, round(float(m.volume / (4 / 3 * np.pi * 0.27)), 2)
    (True, 0.97)
    """
    import trimesh

    mesh = trimesh.creation.icosphere(subdivisions)
    mesh.apply_scale(radii)
    _turned(mesh, turn)
    mesh.apply_translation(centre)
    return mesh


def dome(*, radius=1.0, turn=(0.0, 20.0, 0.0), sections=256, rings=96):
    """A half ball on its flat face, the flat face towards the back (−z), turned by `turn` degrees.

    Examples
    --------
    >>> m = dome(sections=32, rings=8)
    >>> m.is_watertight, round(float(m.volume / (2 / 3 * np.pi)), 2)
    (True, 0.98)
    """
    a = np.linspace(0, np.pi / 2, rings + 1)
    profile = [(0.0, 0.0)] + [(radius * np.cos(t), radius * np.sin(t)) for t in a[:-1]] + [(0.0, radius)]
    mesh = _revolve(profile, sections)  # stands on y = 0 along +y
    _turned(mesh, (90.0, 0.0, 0.0))  # +y -> +z: the dome faces the viewer, its flat face the back
    return _turned(mesh, turn)


def wedge(*, length=2.0, depth=0.8, height=1.2, turn=(-25.0, 30.0, 15.0)):
    """A tilted wedge: a prism whose section is a right triangle (a flat back, a sloping front).

    Examples
    --------
    >>> m = wedge()
    >>> m.is_watertight, round(float(m.volume), 3)
    (True, 0.96)
    """
    import trimesh

    tri = np.array([[0.0, -height / 2, -depth / 2], [0.0, height / 2, -depth / 2], [0.0, -height / 2, depth / 2]])
    verts = np.concatenate([tri + [-length / 2, 0, 0], tri + [length / 2, 0, 0]])
    faces = np.array([[0, 2, 1], [3, 4, 5],                     # the two ends
                      [0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4], [2, 0, 3], [2, 3, 5]])
    mesh = trimesh.Trimesh(verts, faces, process=True)
    if mesh.volume < 0:
        mesh.invert()
    mesh.fix_normals()
    return _turned(mesh, turn)


#: The glass rabbit's parts: (centre, radii) of ellipsoids, world units (+y up, facing −x).
RABBIT = (
    ((0.0, 0.0, 0.0), (0.56, 0.5, 0.46)),        # body
    ((-0.5, 0.42, 0.04), (0.31, 0.28, 0.27)),    # head
    ((-0.56, 0.92, 0.12), (0.085, 0.32, 0.06)),  # ears
    ((-0.42, 0.9, -0.08), (0.085, 0.3, 0.06)),
    ((0.56, -0.08, 0.0), (0.16, 0.16, 0.16)),    # tail
    ((-0.3, -0.44, 0.22), (0.22, 0.08, 0.14)),   # front feet
    ((-0.3, -0.44, -0.22), (0.22, 0.08, 0.14)),
)


def rabbit(*, resolution=128, turn=(10.0, -35.0, 0.0), blend=5.0):
    """A glass rabbit: the ellipsoids of :data:`RABBIT` blended into one smooth solid.

    The surface is the level 1 of the sum of exp(−blend·(q − 1)) over the
    parts (q: a point's ellipsoidal radius squared), by marching cubes on a
    grid of `resolution` steps along its longest side, turned by `turn`
    degrees about x, y, z. About 49k faces at the default resolution;
    watertight. An asymmetric object for the two-sided Snell mode
    (docs/snell.md): its ears cross in front of its head.

    Examples
    --------
    >>> m = rabbit(resolution=32)
    >>> m.is_watertight, bool(0.6 < m.volume < 0.75)
    (True, True)
    """
    import trimesh
    from skimage.measure import marching_cubes

    lo, hi = np.array([-1.0, -0.75, -0.75]), np.array([1.0, 1.4, 0.75])
    step = float((hi - lo).max()) / resolution
    X, Y, Z = np.meshgrid(*(np.arange(a, b + step, step) for a, b in zip(lo, hi)), indexing="ij")
    field = np.zeros(X.shape)
    for (cx, cy, cz), (rx, ry, rz) in RABBIT:
        field += np.exp(-blend * (((X - cx) / rx) ** 2 + ((Y - cy) / ry) ** 2 + ((Z - cz) / rz) ** 2 - 1))
    verts, faces, _, _ = marching_cubes(field, level=1.0, spacing=(step,) * 3)
    mesh = trimesh.Trimesh(verts + lo, faces[:, ::-1])
    if mesh.volume < 0:
        mesh.invert()
    return _turned(mesh, turn)
