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
