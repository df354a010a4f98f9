"""The raster backend (OpenGL offscreen via EGL, depth peeling) against the ray backends,
analytic geometry and pyrender's own renderer. CI installs Mesa's EGL
(scripts/install-system-deps.sh): nothing here is skipped."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before anything imports OpenGL

import numpy as np
import pytest
import trimesh

from shapemaps.authoring.mesh import MeshRepairWarning, available_backends, mesh_to_shapemap
from shapemaps.authoring.mesh._shapes import torus_knot, wine_bottle
from test_mesh import open_cup, pixel_grid

pytestmark = pytest.mark.gl


def test_raster_backend_is_available():
    assert {"embree", "triangle", "raster"} <= set(available_backends())


@pytest.fixture(scope="module")
def bottle():
    glass, liquid = wine_bottle(sections=96)
    return trimesh.Scene([glass, liquid])


def _compare(a, b):
    both = (a.c == 1) & (b.c == 1)
    dxy = np.maximum(np.abs(a.x - b.x), np.abs(a.y - b.y))[both]
    return np.abs(a.c - b.c), dxy, np.abs(a.d - b.d)[both]


@pytest.mark.parametrize("name", ["bottle", "knot"])
def test_raster_and_embree_agree(name, bottle):
    mesh = bottle if name == "bottle" else torus_knot(segments=256, sides=16)
    size = (128, 256) if name == "bottle" else 128
    a = mesh_to_shapemap(mesh, size=size, samples=2)
    b = mesh_to_shapemap(mesh, size=size, samples=2, backend="raster")
    dc, dxy, dd = _compare(a, b)
    # Both sample the same 2x2 positions per pixel; OpenGL's fill rule and Embree's
    # watertight test may disagree only for a sample exactly on an edge.
    # Measured: coverage identical, thickness within 3.4e-5, normals identical but at one
    # knot sample where two self-intersecting tubes tie in depth (0.15).
    assert dc.mean() < 1e-3 and dc.max() <= 0.25 + 1e-6
    assert np.percentile(dxy, 99.9) < 1e-4
    assert dxy.max() < 0.3
    assert dd.max() < 1e-3


def test_pure_python_engine_agrees_with_embree(bottle):
    a = mesh_to_shapemap(bottle, size=(48, 96))
    b = mesh_to_shapemap(bottle, size=(48, 96), backend="triangle")
    dc, dxy, dd = _compare(a, b)
    # measured: identical coverage and normals, thickness within 3e-7
    assert dc.max() == 0 and dxy.max() < 1e-5 and dd.max() < 1e-4


def test_raster_unit_sphere():
    sm, rep = mesh_to_shapemap(trimesh.creation.icosphere(5), size=256, extent=2, backend="raster",
                               return_report=True)
    U, V = pixel_grid(sm.shape, rep.window)
    r = np.hypot(U, V)
    inner = r < 0.95
    truth_z = np.sqrt(np.clip(1 - r**2, 0, 1))
    nz = np.sqrt(np.clip(1 - sm.x**2 - sm.y**2, 0, 1))
    angle = np.degrees(np.arccos(np.clip(sm.x * U + sm.y * V + nz * truth_z, -1, 1)))
    # the same bounds as the Embree test at 512² (measured 0.0175 deg mean, 0.00084 in d)
    assert angle[inner].mean() < 0.035
    assert np.abs(sm.d - truth_z)[inner].max() < 0.002
    assert rep.repaired_rays == 0


def test_raster_open_cup_warns_and_is_finite():
    with pytest.warns(MeshRepairWarning, match="not watertight"):
        sm = mesh_to_shapemap(open_cup(), size=48, extent=2.2, backend="raster")
    assert np.isfinite(sm.data).all()
    assert sm.d[sm.c == 1].max() == 0  # single hits are repaired to no thickness


def test_raster_normals_match_pyrenders_own_render():
    import pyrender

    # pyrender's FLAT render of vertex colours = normal * 0.5 + 0.5, an independent pipeline
    mesh = trimesh.creation.torus(1.0, 0.4, major_sections=96, minor_sections=48)
    mesh.apply_transform(trimesh.transformations.rotation_matrix(0.5, [1, 0, 0]))
    sm, rep = mesh_to_shapemap(mesh, size=128, samples=1, backend="raster", return_report=True)
    x0, x1, y0, y1 = rep.window
    coloured = mesh.copy()
    rgb = (mesh.vertex_normals * 0.5 + 0.5) * 255
    coloured.visual.vertex_colors = np.c_[rgb, np.full(len(rgb), 255)].astype(np.uint8)
    scene = pyrender.Scene(bg_color=[0, 0, 0, 0], ambient_light=[1, 1, 1])
    scene.add(pyrender.Mesh.from_trimesh(coloured, smooth=True))
    pose = np.eye(4)
    pose[:3, 3] = [(x0 + x1) / 2, (y0 + y1) / 2, 5]
    scene.add(pyrender.OrthographicCamera(xmag=(x1 - x0) / 2, ymag=(y1 - y0) / 2, znear=0.05, zfar=20),
              pose=pose)
    renderer = pyrender.OffscreenRenderer(128, 128)
    try:
        out, _ = renderer.render(scene, flags=pyrender.RenderFlags.FLAT | pyrender.RenderFlags.RGBA)
    finally:
        renderer.delete()
    px, py = out[..., 0] / 255 * 2 - 1, out[..., 1] / 255 * 2 - 1
    inner = (sm.c == 1) & (out[..., 3] == 255)
    err = np.maximum(np.abs(px - sm.x), np.abs(py - sm.y))[inner]
    # pyrender: 8-bit colour (steps of 2/255 = 0.008), unnormalised interpolation and 4x MSAA
    # blending at the inner occlusion edges; measured p99 0.0104
    assert np.median(err) < 0.008  # measured 0.0056 (max of two 8-bit roundings)
    assert np.percentile(err, 99) < 0.02
    assert inner.sum() > 7000


def test_raster_backend_leaves_other_egl_contexts_working():
    import pyrender

    scene = pyrender.Scene(bg_color=[0, 0, 0, 0], ambient_light=[1, 1, 1])
    scene.add(pyrender.Mesh.from_trimesh(trimesh.creation.box()))
    scene.add(pyrender.OrthographicCamera(xmag=1, ymag=1, znear=0.1, zfar=10),
              pose=np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 3], [0, 0, 0, 1.0]]))
    renderer = pyrender.OffscreenRenderer(16, 16)
    try:
        first, _ = renderer.render(scene, flags=pyrender.RenderFlags.FLAT)
        sm = mesh_to_shapemap(trimesh.creation.box(), size=16, backend="raster")
        again, _ = renderer.render(scene, flags=pyrender.RenderFlags.FLAT)
    finally:
        renderer.delete()
    assert (first == again).all() and first.any()
    assert sm.c.sum() > 0
