"""mesh_to_shapemap with the Embree backend against analytic geometry."""

import numpy as np
import pytest
import trimesh
from numpy.testing import assert_allclose, assert_array_equal

from shapemaps.authoring.mesh import (MeshRepairWarning, inside_length, load_mesh, mesh_to_shapemap,
                            view_rotation)
from shapemaps.authoring.mesh._shapes import BOTTLE, torus_knot, wine_bottle
from shapemaps.render import ShapemapError



def pixel_grid(shape, window):
    """View-space (x, y) of every pixel centre (docs/format.md §1), for a report's window."""
    H, W = shape
    x0, x1, y0, y1 = window
    u = x0 + (np.arange(W) + 0.5) / W * (x1 - x0)
    v = y1 - (np.arange(H) + 0.5) / H * (y1 - y0)
    return np.meshgrid(u, v)


def torus_truth(U, V, R=1.0, r=0.3):
    """Length of a view ray along -y (view 'top') inside a z-axis torus, at image (U, V).

    At height z = -V the tube's half-width is a = sqrt(r² - z²); the ray
    is inside where R - a <= sqrt(x² + y²) <= R + a: two segments while
    |x| < R - a, one across the middle otherwise.
    """
    a = np.sqrt(np.clip(r * r - V * V, 0, None))
    outer = np.sqrt(np.clip((R + a) ** 2 - U**2, 0, None))
    inner = np.sqrt(np.clip((R - a) ** 2 - U**2, 0, None))
    return 2 * (outer - inner), a


def open_cup(sections=64):
    """A cylinder (axis z, radius 1, height 2) without its top cap: not watertight."""
    cyl = trimesh.creation.cylinder(radius=1.0, height=2.0, sections=sections)
    keep = cyl.face_normals[:, 2] < 0.5
    cup = trimesh.Trimesh(cyl.vertices, cyl.faces[keep], process=False)
    assert not cup.is_watertight
    return cup


def asymmetric_mesh():
    """A box with a ball on its +z face and a smaller one on its +x face."""
    body = trimesh.creation.box(extents=(1.0, 1.6, 0.8))
    front = trimesh.creation.icosphere(3, radius=0.3)
    front.apply_translation((0.0, 0.4, 0.4))
    side = trimesh.creation.icosphere(3, radius=0.2)
    side.apply_translation((0.5, -0.5, 0.0))
    return trimesh.util.concatenate([body, front, side])


@pytest.fixture(scope="module")
def sphere512():
    # icosphere(5): 20480 faces on the unit sphere; extent 2 puts it exactly in the frame
    return mesh_to_shapemap(trimesh.creation.icosphere(5), size=512, extent=2, samples=2,
                            return_report=True)


def test_unit_sphere_normals_and_thickness_at_512(sphere512):
    sm, rep = sphere512
    U, V = pixel_grid(sm.shape, rep.window)
    r = np.hypot(U, V)
    inner = r < 0.95  # away from the silhouette
    truth_z = np.sqrt(np.clip(1 - r**2, 0, 1))
    nz = np.sqrt(np.clip(1 - sm.x**2 - sm.y**2, 0, 1))
    angle = np.degrees(np.arccos(np.clip(sm.x * U + sm.y * V + nz * truth_z, -1, 1)))
    # measured: mean 0.0175 deg, max 0.091 deg (faceting of 20480 faces); bounds 2x
    assert angle[inner].mean() < 0.035
    assert angle[inner].max() < 0.2
    # measured: max |d - sqrt(1 - r²)| = 0.00084 inside r < 0.95, 0.0019 inside r < 0.99
    assert np.abs(sm.d - truth_z)[inner].max() < 0.002
    assert np.abs(sm.d - truth_z)[r < 0.99].max() < 0.004
    # coverage integrates to the disk's area pi r² (measured 0.03 % off)
    assert sm.c.sum() / (512 / 2) ** 2 == pytest.approx(np.pi, rel=1e-3)
    assert rep.repaired_rays == 0 and rep.watertight
    assert rep.thickness_unit == pytest.approx(2.0, abs=1e-3)  # the diameter became d = 1
    assert_array_equal(sm.d[sm.c == 0], 0)


def test_normal_z_mode_equals_thickness_on_a_sphere():
    mesh = trimesh.creation.icosphere(5)
    a, rep = mesh_to_shapemap(mesh, size=128, extent=2, return_report=True)
    b = mesh_to_shapemap(mesh, size=128, extent=2, thickness="normal-z")
    U, V = pixel_grid(a.shape, rep.window)
    inner = np.hypot(U, V) < 0.95
    # d = sqrt(1 - r²) = n_z for the unit sphere: both ways agree to faceting error
    assert np.abs(a.d - b.d)[inner].max() < 0.01
    assert_array_equal(a.x, b.x)


def test_cylinder_from_the_side_gives_the_chord():
    # axis along z; the top view looks along -y, so the image shows x right and -z up
    cyl = trimesh.creation.cylinder(radius=1, height=3, sections=256)
    sm, rep = mesh_to_shapemap(cyl, size=(256, 384), view="top", extent=4, thickness_scale=2.0,
                               return_report=True)
    U, V = pixel_grid(sm.shape, rep.window)
    sel = (np.abs(U) < 0.95) & (np.abs(V) < 1.4)
    chord = 2 * np.sqrt(np.clip(1 - U**2, 0, 1))
    # measured max error 0.00046 world units (256-gon vs circle); bound 0.002
    assert np.abs(2.0 * sm.d - chord)[sel].max() < 0.002
    assert rep.thickness_unit == 2.0


def test_torus_from_the_top_sums_two_segments():
    tor = trimesh.creation.torus(major_radius=1.0, minor_radius=0.3, major_sections=256, minor_sections=64)
    sm, rep = mesh_to_shapemap(tor, size=(384, 128), view="top", extent=(-1.5, 1.5, -0.5, 0.5),
                               thickness_scale=3.0, return_report=True)
    U, V = pixel_grid(sm.shape, rep.window)
    truth, a = torus_truth(U, V)
    # stay off the places where the length has a square-root edge (silhouettes)
    smooth = ((1 + a) ** 2 - U**2 > 0.05) & (np.abs((1 - a) ** 2 - U**2) > 0.05) & (a > 0.08)
    two = smooth & (np.abs(U) < 1 - a)
    err = np.abs(3.0 * sm.d - truth)
    assert two.sum() > 1000
    # measured: max 0.0041 over the two-segment region; bound 0.01 world units
    assert err[two].max() < 0.01
    assert err[smooth].max() < 0.02
    # in the two-segment region the thickness really is two tubes: more than one tube's 2a
    assert (3.0 * sm.d[two] > 2 * a[two] + 0.1).all()


def test_bottle_neck_is_thinner_than_the_liquid_body_by_the_geometric_ratio():
    glass, liquid = wine_bottle(sections=128)
    scene = trimesh.Scene([glass, liquid])
    sm, rep = mesh_to_shapemap(scene, size=(128, 256), thickness_scale=2.0, return_report=True)
    U, V = pixel_grid(sm.shape, rep.window)
    col = int(np.argmin(np.abs(U[0])))  # W even: no pixel centre lies exactly on the axis
    x = U[0, col]
    b = BOTTLE

    def annulus(ro, ri):
        return 2 * (np.sqrt(ro**2 - x**2) - np.sqrt(ri**2 - x**2))

    neck_row = int(np.argmin(np.abs(V[:, 0] - 5.0)))
    body_row = int(np.argmin(np.abs(V[:, 0] - 1.2)))
    empty_row = int(np.argmin(np.abs(V[:, 0] - 2.6)))
    neck = annulus(b["neck_radius"], b["neck_radius"] - b["wall"])
    body = annulus(b["body_radius"], b["body_radius"] - b["wall"]) + 2 * np.sqrt(
        (b["body_radius"] - b["wall"] - b["gap"]) ** 2 - x**2)
    measured = sm.d[neck_row, col] / sm.d[body_row, col]
    # geometric ratio 0.0602 (2 walls of 0.06 vs 2 x 0.996); 128-gon faceting is < 0.1 %
    assert measured == pytest.approx(neck / body, rel=0.01)
    assert 2.0 * sm.d[neck_row, col] == pytest.approx(neck, rel=0.01)
    # above the liquid the body is as thin as the neck's two walls
    assert 2.0 * sm.d[empty_row, col] == pytest.approx(
        annulus(b["body_radius"], b["body_radius"] - b["wall"]), rel=0.01)
    assert rep.repaired_rays == 0


def test_view_left_is_rotate_0_90_0_and_matches_a_rotated_mesh():
    mesh = asymmetric_mesh()
    left = mesh_to_shapemap(mesh, size=96, view="left", extent=2.4)
    rot = mesh_to_shapemap(mesh, size=96, rotate=(0, 90, 0), extent=2.4)
    assert_array_equal(left.data, rot.data)
    # independent truth: turn the mesh itself with trimesh, world (x, y, z) -> (z, y, -x)
    turned = mesh.copy()
    turned.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
    assert_allclose(turned.vertices, mesh.vertices[:, [2, 1, 0]] * [1, 1, -1], atol=1e-12)
    front = mesh_to_shapemap(turned, size=96, extent=2.4)
    assert np.abs(front.data - left.data).max() < 1e-5
    # a wrong sign shows: the ball on the +z face is on the right of the left view,
    # the small ball on +x faces away (hidden behind the box), the box's -x face looks at us
    sm = left
    cols = np.nonzero(sm.c[30] > 0)[0]  # row 30: y = 1.2 - 30.5 * 0.025 = 0.44, the front ball
    assert cols.max() >= 75  # reaches x = 0.69: box half-depth 0.4 + the ball's 0.30 at this row
    assert cols.min() > 48 - 0.45 / 0.025  # the left edge is the box's back at x = -0.4
    assert np.abs(sm.x[60:80, 40:56]).max() < 1e-3  # the box's flat -x face, seen head on


@pytest.mark.parametrize("view, mapping", [
    ("front", lambda p: p),
    ("back", lambda p: p * [-1, 1, -1]),
    ("left", lambda p: np.stack([p[:, 2], p[:, 1], -p[:, 0]], 1)),
    ("right", lambda p: np.stack([-p[:, 2], p[:, 1], p[:, 0]], 1)),
    ("top", lambda p: np.stack([p[:, 0], -p[:, 2], p[:, 1]], 1)),
    ("bottom", lambda p: np.stack([p[:, 0], p[:, 2], -p[:, 1]], 1)),
])
def test_named_views_are_the_documented_rotations(view, mapping):
    p = np.random.default_rng(1).normal(size=(5, 3))
    assert_allclose(p @ view_rotation(view).T, mapping(p), atol=1e-12)


def test_rotate_is_applied_after_view_about_image_axes():
    # top then 90 about the image's z: image-right becomes image-up
    R = view_rotation("top", rotate=(0, 0, 90))
    assert_allclose(R @ [1.0, 0, 0], [0, 1, 0], atol=1e-12)
    assert_allclose(R @ [0, 1.0, 0], [0, 0, 1], atol=1e-12)  # world up still looks at us


def test_open_cup_warns_and_gives_a_finite_map():
    cup = open_cup()
    with pytest.warns(MeshRepairWarning, match=r"not watertight: \d+ view rays .*% of covered pixels"):
        sm, rep = mesh_to_shapemap(cup, size=64, extent=2.2, return_report=True)
    assert np.isfinite(sm.data).all()
    # looking into the cup every ray sees the bottom's inside only: one exit, repaired to 0
    inside = sm.c == 1
    assert rep.repaired_share > 0.9
    assert_array_equal(sm.d[inside], 0)
    # the bottom seen from inside faces the viewer once flipped: a flat (0, 0) normal
    assert np.abs(sm.x[inside]).max() < 1e-6 and np.abs(sm.y[inside]).max() < 1e-6
    # seen from the side the walls close every ray: no repair, the chord again
    # (pytest turns any warning into an error here: the side view must not warn)
    side, srep = mesh_to_shapemap(cup, size=64, view="top", extent=2.2, thickness_scale=2.0,
                                  return_report=True)
    U, V = pixel_grid(side.shape, srep.window)
    sel = (np.abs(U) < 0.9) & (np.abs(V) < 0.9)
    assert srep.repaired_rays == 0
    assert np.abs(2 * side.d - 2 * np.sqrt(np.clip(1 - U**2, 0, 1)))[sel].max() < 0.01


def test_inside_length_rules():
    # nested bodies (shell + liquid): winding counts the overlap once
    t = np.array([[0.0, 1, 2, 3, 4, 5], [0, 1, 2, 3, 0, 0], [0, 2, 3, 0, 0, 0]])
    s = np.array([[1, -1, 1, -1, 1, -1], [1, 1, -1, -1, 0, 0], [1, -1, 1, 0, 0, 0]])
    length, repaired = inside_length(t, s)
    assert_allclose(length, [3, 3, 1])  # last: odd, min(front 2, back 1) = 1
    assert_array_equal(repaired, [False, False, True])
    # flipped faces (all signs reversed): repaired by parity, same length
    length, repaired = inside_length(t[:2], -s[:2])
    assert_allclose(length, [3, 2])
    assert repaired.all()


def test_scene_transforms_are_applied(tmp_path):
    scene = trimesh.Scene()
    box = trimesh.creation.box(extents=(1, 1, 1))
    scene.add_geometry(box, node_name="a", transform=trimesh.transformations.translation_matrix((-2, 0, 0)))
    scene.add_geometry(box, node_name="b", transform=trimesh.transformations.translation_matrix((2, 0, 0)))
    path = tmp_path / "two.glb"
    scene.export(path)
    mesh = load_mesh(path)
    assert_allclose(mesh.bounds, [[-2.5, -0.5, -0.5], [2.5, 0.5, 0.5]], atol=1e-6)
    sm = mesh_to_shapemap(path, size=(100, 20), margin=0, samples=1)
    # two unit boxes 4 apart in a 5-unit-wide frame: columns 0-19 and 80-99
    assert_array_equal(sm.c[10], np.r_[np.ones(20), np.zeros(60), np.ones(20)])


def test_extent_places_and_fits():
    ball = trimesh.creation.icosphere(3)
    sm, rep = mesh_to_shapemap(ball, size=(64, 32), extent=(0, 4, -1, 1), samples=1, return_report=True)
    assert rep.window == (0, 4, -1, 1)
    assert sm.c[:, 16:].sum() == 0 and sm.c[:, :16].sum() > 0  # the ball sits at the left edge
    with pytest.raises(ShapemapError, match="aspect"):
        mesh_to_shapemap(ball, size=(64, 32), extent=(0, 4, -2, 2))
    sm, rep = mesh_to_shapemap(ball, size=64, margin=0.25, samples=1, return_report=True)
    assert rep.window[1] - rep.window[0] == pytest.approx(4 * (ball.bounds[1, 0] - ball.bounds[0, 0]) / 2)


def test_flat_and_crease_normals():
    box = trimesh.creation.box(extents=(1, 1, 1))
    R = view_rotation(rotate=(20, 30, 0))
    sm = mesh_to_shapemap(box, size=48, rotate=(20, 30, 0), samples=1)
    flat = mesh_to_shapemap(box, size=48, rotate=(20, 30, 0), samples=1, flat=True)
    # 90-degree edges are creases: smooth shading keeps the face normals exactly
    assert_allclose(sm.x, flat.x, atol=1e-6)
    faces_xy = np.concatenate([R.T[:, :2], -R.T[:, :2]])  # the six face normals' (x, y) in view
    seen = flat.data[flat.c == 1][:, :2]
    assert np.abs(seen[:, None, :] - faces_xy[None]).max(axis=2).min(axis=1).max() < 1e-4
    smooth = mesh_to_shapemap(box, size=48, rotate=(20, 30, 0), samples=1, crease=180)
    assert np.abs(smooth.x - flat.x).max() > 0.1


def test_torus_knot_sample_is_watertight_and_self_occludes():
    knot = torus_knot(segments=128, sides=12)
    sm, rep = mesh_to_shapemap(knot, size=96, return_report=True)
    # a ray grazing a silhouette may lose its exit within the 1e-5 x scale step Embree
    # takes past each hit: counted (2 of 3572 pixels here), not warned about
    assert rep.watertight and rep.repaired_share < 0.002
    assert rep.thickness_unit > 2 * 0.35 * 1.3  # crossings stack two tubes


@pytest.mark.parametrize("kwargs, match", [
    ({"size": 0}, "size"),
    ({"size": (10, -1)}, "size"),
    ({"samples": 0}, "samples"),
    ({"size": 20000, "samples": 1}, "lower"),
    ({"thickness": "mean"}, "thickness"),
    ({"thickness": "normal-z", "thickness_scale": 1.0}, "thickness_scale"),
    ({"thickness_scale": -1.0}, "thickness_scale"),
    ({"view": "up"}, "view"),
    ({"rotate": (1, 2)}, "rotate"),
    ({"margin": 0.5}, "margin"),
    ({"backend": "optix"}, "backend"),
    ({"extent": -2}, "extent"),
])
def test_bad_arguments_name_the_parameter(kwargs, match):
    with pytest.raises(ShapemapError, match=match):
        mesh_to_shapemap(trimesh.creation.box(), **kwargs)


def test_bad_meshes():
    with pytest.raises(ShapemapError, match="no faces"):
        mesh_to_shapemap(trimesh.Trimesh(np.zeros((3, 3)), np.zeros((0, 3), int)))
    bad = trimesh.creation.box()
    bad.vertices[0, 0] = np.nan
    with pytest.raises(ShapemapError, match="NaN or infinite"):
        mesh_to_shapemap(bad)
    flat = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [0, 0, 1]], [[0, 1, 2]], process=False)
    with pytest.raises(ShapemapError, match="zero area"):
        mesh_to_shapemap(flat)  # a triangle in the y = 0 plane seen edge-on


@pytest.mark.parametrize("suffix", ["obj", "ply", "stl", "off", "glb"])
def test_every_common_format_gives_the_same_map(tmp_path, suffix):
    mesh = asymmetric_mesh()
    path = tmp_path / f"m.{suffix}"
    mesh.export(path)
    ref = mesh_to_shapemap(mesh, size=40, view="right", extent=2.4, samples=1)
    sm = mesh_to_shapemap(path, size=40, view="right", extent=2.4, samples=1)
    assert_array_equal(sm.c, ref.c)
    # float32 storage in some formats; OBJ/STL/OFF re-merge vertices: same normals to 1e-4
    assert np.abs(sm.data - ref.data).max() < 1e-4
