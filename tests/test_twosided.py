"""Two-sided shape maps (issue 18): the back map, mesh2shapemap --two-sided, Snell with a back map.

The accuracy tests trace eye rays through meshes the project generates (an
off-centre turned ellipsoid, a half ball on its flat face, a tilted wedge, a
torus knot) with the independent oracle of tests/reference_refraction.py
(trimesh + Embree, Snell and total internal reflection at every hit, its own
code) and compare where each pixel's ray meets the background plane. Errors
are in background pixels over the *two-crossing* pixels: the view ray crosses
the surface twice (not marked in the back map) and the traced refracted path
crosses it twice too, neither totally internally reflected. The symmetric
model's error on the same pixels is printed beside (``-s``).
"""

import warnings

import numpy as np
import pytest
import trimesh

import shapemaps.render as render
from shapemaps.authoring.mesh import _shapes, mesh_to_shapemap
from shapemaps.render._snell import snell_lookup
from reference_refraction import trace

MESHES = {
    "ellipsoid": lambda: _shapes.ellipsoid(),
    "dome": lambda: _shapes.dome(),
    "wedge": lambda: _shapes.wedge(),
    "knot": lambda: _shapes.torus_knot(segments=1024, sides=48),
}


def _maps(name, size, samples):
    mesh = MESHES[name]() if name in MESHES else trimesh.creation.icosphere(6)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a few grazing rays on the knot are counted, not news
        sm, bm, rep = mesh_to_shapemap(mesh, size=size, samples=samples, two_sided=True, return_report=True)
    return mesh, sm, bm, rep


def _errors(mesh, sm, bm, rep, eta, D):
    """(two-sided errors, symmetric errors, pixels compared) against the oracle."""
    S = sm.shape[0]
    x0, x1, y0, y1 = rep.window
    pix = (x1 - x0) / S
    plane = 0.5 * (mesh.vertices[:, 2].min() + mesh.vertices[:, 2].max())  # the layer plane
    jj, ii = np.meshgrid(np.arange(S), np.arange(S))
    cov = (sm.c > 0) & (bm.c > 0)
    xs, ys = x0 + (jj[cov] + 0.5) * pix, y1 - (ii[cov] + 0.5) * pix
    end, crossings, tir, _ = trace(mesh, xs, ys, ior=eta, plane_z=plane - D * (x1 - x0))
    col, row = (end[:, 0] - x0) / pix - 0.5, (y1 - end[:, 1]) / pix - 0.5
    two = snell_lookup(sm.x, sm.y, sm.d, sm.c, ior=eta, bg_distance=D, w=1, back_map=bm)
    sym = snell_lookup(sm.x, sm.y, sm.d, sm.c, ior=eta, bg_distance=D, w=1, object_depth=rep.object_depth)
    good = (crossings == 2) & ~bm.multi[cov] & ~tir & ~two[3][cov] & np.isfinite(col)
    err = [np.hypot(c[cov] - col, r[cov] - row)[good & ~t[cov]] for c, r, _, t in (two, sym)]
    return err[0], err[1], int(good.sum())


def _sphere_map(n):
    """docs/format.md §6's analytic unit-sphere map, (n, n, 4) float32, and its disk."""
    v, u = np.mgrid[:n, :n]
    px, py = (u + 0.5) / n * 2 - 1, 1 - (v + 0.5) / n * 2
    inside = px**2 + py**2 < 1
    d = np.where(inside, np.sqrt(np.clip(1 - px**2 - py**2, 0, 1)), 0)
    return np.dstack([px * inside, py * inside, d, inside]).astype(np.float32), inside


def _stats(e):
    return float(np.median(e)), float(np.percentile(e, 90))


# Measured (256², 1 ray per pixel), two-sided median / p90 px, symmetric median beside:
#   ellipsoid 1.33/1 0.002/0.017 (sym 73)    1.33/3 0.007/0.057 (256)   1.5/1 0.003/0.019 (113)   1.5/3 0.010/0.066 (401)
#   dome      1.33/1 0.000/0.000 (sym 45)    1.33/3 0.000/0.000 (163)   1.5/1 0.000/0.000 (60)    1.5/3 0.000/0.000 (217)
#   wedge     1.33/1 0.000/0.000 (sym 129)   1.33/3 0.000/0.000 (409)   1.5/1 0.001/0.002 (110)   1.5/3 0.001/0.002 (374)
#   knot      1.33/1 0.047/0.34 (sym 86)     1.33/3 0.15/1.04 (265)     1.5/1 0.070/0.58 (143)    1.5/3 0.22/1.82 (440)
@pytest.mark.parametrize("name", list(MESHES))
def test_two_sided_snell_matches_a_ray_trace_of_the_mesh(name):
    mesh, sm, bm, rep = _maps(name, 256, 1)
    for eta in (1.33, 1.5):
        for D in (1, 3):
            two, sym, n = _errors(mesh, sm, bm, rep, eta, D)
            (m2, p2), (ms, ps) = _stats(two), _stats(sym)
            print(f"{name} 256² eta {eta} D {D}: {n} pixels; two-sided median {m2:.3f} p90 {p2:.3f} px; "
                  f"symmetric median {ms:.1f} p90 {ps:.1f} px")
            assert n > 5000
            assert m2 <= 0.5 and p2 <= 2.0
            assert ms > 20 * max(m2, 0.05)  # the symmetric model is far off on these


# Measured (512², 2x2 rays per pixel, the hardest case): two-sided median 0.147 p90 1.75 px
# (8 iterations: 2.02, 16: 1.63), symmetric median 878 p90 1646 px, over 82 206 pixels.
def test_two_sided_snell_at_512_on_the_knot():
    mesh, sm, bm, rep = _maps("knot", 512, 2)
    two, sym, n = _errors(mesh, sm, bm, rep, 1.5, 3)
    (m2, p2), (ms, ps) = _stats(two), _stats(sym)
    print(f"knot 512² eta 1.5 D 3: {n} pixels; two-sided median {m2:.3f} p90 {p2:.3f} px; "
          f"symmetric median {ms:.1f} p90 {ps:.1f} px")
    assert n > 60000 and m2 <= 0.5 and p2 <= 2.0


# Measured: identical (0 px) with and without the back map; against the trace 0.001-0.004 px median,
# 0.011-0.073 px p90 for both.
def test_the_ball_is_the_same_with_and_without_a_back_map():
    mesh, sm, bm, rep = _maps("ball", 256, 1)
    for eta, D in ((1.33, 1), (1.5, 3)):
        two, sym, n = _errors(mesh, sm, bm, rep, eta, D)
        print(f"ball eta {eta} D {D}: two-sided {_stats(two)}, symmetric {_stats(sym)}")
        assert _stats(two)[1] <= 0.1 and _stats(sym)[1] <= 0.1
        assert abs(_stats(two)[0] - _stats(sym)[0]) <= 0.002
    # the mirrored front as a back map, with the symmetric mode's 7 iterations, gives its very answer
    ball, _ = _sphere_map(128)
    back = render.back_map_from_shapemap(ball, object_depth=1)
    for eta, D in ((1.33, 1), (1.5, 3)):
        a = snell_lookup(*ball.transpose(2, 0, 1), ior=eta, bg_distance=D, w=1)
        b = snell_lookup(*ball.transpose(2, 0, 1), ior=eta, bg_distance=D, w=1, back_map=back, steps=7)
        for x, y in zip(a, b):
            np.testing.assert_array_equal(x, y)


def test_a_flat_back_map_is_the_flat_back():
    dome, inside = _sphere_map(96)  # a half ball on its flat face
    back = render.back_map_from_shapemap(dome, back="flat", object_depth=0.5)
    a = snell_lookup(*dome.transpose(2, 0, 1), ior=1.5, bg_distance=1.5, w=1, object_depth=0.5, back="flat")
    b = snell_lookup(*dome.transpose(2, 0, 1), ior=1.5, bg_distance=1.5, w=1, back_map=back)
    ok = inside & ~a[3]
    err = np.hypot(a[0] - b[0], a[1] - b[1])[ok]
    assert err.max() <= 1e-3  # measured 6.1e-5 px
    np.testing.assert_array_equal(a[3], b[3])


# -- the format -------------------------------------------------------------------------
def _random_back(h=40, w=56, seed=3):
    rng = np.random.default_rng(seed)
    data = rng.uniform(-1, 1, (h, w, 4)).astype(np.float32)
    data[:, :, 2:] *= 1.9
    data[:, :, 2], data[:, :, 3] = np.maximum(data[:, :, 2], data[:, :, 3]), np.minimum(data[:, :, 2], data[:, :, 3])
    data[:5] = 0  # uncovered: front = back
    return render.BackMap(data, rng.random((h, w)) < 0.2)


@pytest.mark.parametrize("suffix", [".png", ".tif", ".exr", ".npy", ".npz"])
def test_round_trip_at_the_stated_precision(tmp_path, suffix):
    bm = _random_back()
    path = tmp_path / f"b{suffix}"
    render.write_back_map(path, bm)
    got = render.read_back_map(path)
    err = np.abs(got.data - bm.data).max(axis=(0, 1))
    if suffix in (".png", ".tif"):
        assert render.image_bits(path) == 16
        # half a code: 0.5/32767 in x, y and 0.5·2/32767 shorter sides in depth (float32 rounding on top)
        assert err[:2].max() <= 0.5 / 32767 + 1e-7
        assert err[2:].max() <= 0.5 * render._backmap.DEPTH_RANGE / 32767 + 1e-7
    else:  # floats as they are (EXR: float32, never half)
        assert err.max() == 0
    np.testing.assert_array_equal(got.multi, bm.multi)
    np.testing.assert_array_equal(got.c, bm.c)


def test_back_map_path_follows_the_extension_rule():
    assert str(render.back_map_path("maps/bunny.png")) == "maps/bunny_back.png"
    assert str(render.back_map_path("bunny.tar.npz")) == "bunny.tar_back.npz"


def test_bad_back_maps_are_one_line_errors(tmp_path):
    with pytest.raises(render.ShapemapError, match="4 channels"):
        render.decode_back_map(np.zeros((2, 2, 3), np.uint16))
    path = tmp_path / "rgb.png"
    render.write_image(path, np.zeros((4, 4, 3), np.float32), bits=16)
    with pytest.raises(render.ShapemapError, match="RGBA image"):
        render.read_back_map(path)
    with pytest.raises(render.ShapemapError, match=r"±2.*\.exr or \.npz"):
        render.write_back_map(tmp_path / "far.png", np.full((2, 2, 4), 3, np.float32))
    with pytest.raises(render.ShapemapError, match="NaN"):
        render.BackMap(np.full((2, 2, 4), np.nan, np.float32))
    with pytest.raises(render.ShapemapError, match="16 bits"):
        render.encode_back_map(np.zeros((2, 2, 4), np.float32), bits=8)
    sm = np.zeros((4, 4, 4), np.float32)
    with pytest.raises(render.ShapemapError, match="back map is 3x4 but the shape map is 4x4"):
        render.Compositor(sm, np.zeros((8, 8, 3), np.float32), back_map=np.zeros((4, 3, 4), np.float32))


# -- the mesh tool ------------------------------------------------------------------------
def test_mesh_back_map_of_a_ball_is_the_mirrored_front():
    sm, bm, rep = mesh_to_shapemap(trimesh.creation.icosphere(5), size=96, margin=0, samples=1,
                                   two_sided=True, return_report=True)
    c = bm.c > 0
    L = rep.object_depth
    assert np.abs(bm.front - sm.d * L / 2)[c].max() < 1e-5  # measured 9e-8
    assert np.abs(bm.back + sm.d * L / 2)[c].max() < 1e-5
    assert np.abs(bm.x - sm.x)[c].max() < 1e-3 and np.abs(bm.y - sm.y)[c].max() < 1e-3  # measured 6e-4
    assert rep.multi_crossing_pixels == 0 and not bm.multi.any()


def test_mesh_back_map_of_a_dome_has_its_flat_face():
    mesh = _shapes.dome(turn=(0, 0, 0), sections=128, rings=32)
    sm, bm, rep = mesh_to_shapemap(mesh, size=80, samples=1, margin=0, crease=30, two_sided=True,
                                   return_report=True)
    c = bm.c > 0
    # the flat face at z = 0 of a dome of height 1: the layer plane is z = 0.5, the shorter side 2
    assert np.abs(bm.back[c] + 0.25).max() < 1e-5
    assert np.abs(bm.x[c]).max() < 1e-6 and np.abs(bm.y[c]).max() < 1e-6  # the flat face's normal is (0, 0, −1)


def test_a_torus_from_the_side_is_marked():
    torus = trimesh.creation.torus(1.0, 0.3)
    torus.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    sm, bm, rep = mesh_to_shapemap(torus, size=(96, 40), samples=1, two_sided=True, return_report=True)
    assert rep.multi_crossing_pixels == int(bm.multi.sum()) > 100
    # first entry to last exit: the marked pixels hold the whole span, more than the glass along the ray
    span = bm.thickness[bm.multi] / rep.object_depth
    assert (span > sm.d[bm.multi] + 0.05).all()


def test_mesh2shapemap_two_sided_writes_both(tmp_path, capsys):
    from shapemaps.tools.mesh2shapemap import main

    src = tmp_path / "egg.ply"
    _shapes.ellipsoid(subdivisions=4).export(src)
    for suffix in (".png", ".npz"):
        out = tmp_path / f"egg{suffix}"
        assert main([str(src), "-o", str(out), "--size", "48", "--two-sided", "-q"]) == 0
        back = render.read_back_map(tmp_path / f"egg_back{suffix}")
        ref_sm, ref_bm = mesh_to_shapemap(src, size=48, two_sided=True)
        tol = 0 if suffix == ".npz" else 0.5 * 2 / 32767 + 1e-7
        assert np.abs(back.data - ref_bm.data).max() <= tol
        assert render.read_shapemap(out).shape == (48, 48)
    bad = tmp_path / "k.png"
    assert main([str(src), "-o", str(bad), "--two-sided", "--backend", "raster"]) == 2
    assert main([str(src), "-o", str(bad), "--two-sided", "--thickness", "normal-z"]) == 2
    err = capsys.readouterr().err
    assert "--two-sided needs a ray backend" in err and "--two-sided needs --thickness max" in err
    assert not bad.exists() and not (tmp_path / "k_back.png").exists()


# -- the renderer's inputs ------------------------------------------------------------------
@pytest.fixture
def egg(tmp_path):
    sm, bm = mesh_to_shapemap(_shapes.ellipsoid(subdivisions=4), size=40, two_sided=True)
    render.write_shapemap(tmp_path / "egg.png", sm)
    render.write_back_map(tmp_path / "egg_back.png", bm)
    render.write_image(tmp_path / "bg.png", np.random.default_rng(0).random((64, 64, 3)).astype(np.float32))
    return tmp_path


def test_shapecomp_and_scenes_take_the_back_map(egg):
    from shapemaps.tools.shapecomp import main

    kw = dict(optics="snell", ior=1.5, w=1.0, adaptive_blur=0.0, at=(10, 12))
    ref = render.composite(egg / "egg.png", egg / "bg.png", back_map=egg / "egg_back.png", **kw)
    sym = render.composite(egg / "egg.png", egg / "bg.png", **kw)
    assert np.abs(ref - sym).max() > 0.1  # the back map changes the picture
    assert main([str(egg / "egg.png"), "-b", str(egg / "bg.png"), "-e", str(egg / "bg.png"), "--optics", "snell", "--ior", "1.5", "--w", "1",
                 "--adaptive-blur", "0", "--at", "10,12", "--back-map", str(egg / "egg_back.png"),
                 "--bits", "16", "-o", str(egg / "out.png")]) == 0
    assert np.abs(render.read_image(egg / "out.png") - ref).max() <= 1 / 65535 + 1e-6
    (egg / "scene.toml").write_text('background = "bg.png"\nenvironment = "bg.png"\n[[layers]]\nshape = "egg.png"\nback_map = "egg_back.png"\n'
                                    'optics = "snell"\nior = 1.5\nw = 1.0\nadaptive_blur = 0.0\nat = [10, 12]\n')
    np.testing.assert_allclose(render.render_scene(render.load_scene(egg / "scene.toml")), ref, atol=1e-6)


@pytest.mark.parametrize("extra, needle", [
    (["--back-map", "{d}/egg_back.png"], "--back-map is for --optics snell"),
    (["--optics", "snell", "--back-map", "{d}/none.png"], "none.png: no such file"),
    (["--optics", "snell", "--back-map", "{d}/small.png"], "back map is 20x20 but the shape map is 40x40"),
])
def test_shapecomp_bad_back_map_is_one_line_exit_2(egg, capsys, extra, needle):
    from shapemaps.tools.shapecomp import main

    render.write_back_map(egg / "small.png", np.zeros((20, 20, 4), np.float32))
    out = egg / "bad.png"
    code = main([str(egg / "egg.png"), "-b", str(egg / "bg.png"), "-o", str(out)]
                + [e.format(d=egg) for e in extra])
    err = capsys.readouterr().err
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_the_studio_takes_a_back_map(egg, tmp_path):
    import io
    import zipfile

    from shapemaps import studio
    from shapemaps.studio._inputs import load_input
    from shapemaps.tools.shapecomp import main

    st = studio.studio_from_files(egg / "egg.png", egg / "bg.png", egg / "bg.png", back_map=egg / "egg_back.png",
                                  preview_pixels=800)
    params = {"optics": "snell", "ior": 1.5, "w": 1.0, "adaptive_blur": 0.0, "at": (10, 12)}
    got, _ = st.render(params)
    want = render.composite(egg / "egg.png", egg / "bg.png", egg / "bg.png", back_map=egg / "egg_back.png", **params)
    np.testing.assert_array_equal(got, want)
    assert st.render(params, size="preview") is not None  # a smaller copy of the back map
    assert st.thumbnail("back_map")[:4] == b"\x89PNG"
    with zipfile.ZipFile(io.BytesIO(st.export_bundle(params, 16))) as zf:
        assert "back_map.png" in zf.namelist()
        zf.extractall(tmp_path / "bundle")
    out = tmp_path / "bundle" / "out.png"
    assert main(["--scene", str(tmp_path / "bundle" / "scene.toml"), "-o", str(out)]) == 0
    (tmp_path / "studio.png").write_bytes(st.export_png(params, 16))
    np.testing.assert_array_equal(render.read_image(out), render.read_image(tmp_path / "studio.png"))
    with pytest.raises(render.ShapemapError, match="the back map is 20x20 but the shape map is 40x40"):
        st.put_input("back_map", load_input(render.encode_image(np.zeros((20, 20, 4), np.uint16)), "back_map",
                                            name="small.png"))
    st.clear("back_map")
    assert st.state()["inputs"]["back_map"] is None
