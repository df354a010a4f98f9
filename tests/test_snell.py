"""The physical (Snell) refraction mode (issue 8) against exact ray traces.

- A glass ball: rays intersected with a true sphere, in closed form (two
  refractions, then the background plane), for η ∈ {1.33, 1.5}, D ∈ {1, 3}.
- A flat-backed glass dome (a half ball on a plane) for ``back='flat'``,
  including where the exact ray is totally internally reflected.
- A revolved bottle: a ray trace through its trimesh mesh (Embree).
- η = 1 or d = 0 leaves the background unshifted; no NaN/inf for any map.

Errors are distances in background pixels between the position each covered
pixel samples and the exact one. Run with ``-s`` to see the figures that
docs/snell.md quotes.
"""

import numpy as np
import pytest

from shapemaps.render import ShapemapError
from shapemaps.render._snell import snell_lookup, suggest_a

N = 256  # the resolution for the ball


def refract(incident, normal, r):
    """Snell's law for unit vectors (..., 3); `normal` faces the incident ray, r = n1/n2."""
    c = -(incident * normal).sum(-1, keepdims=True)
    k = 1 - r * r * (1 - c * c)
    return r * incident + (r * c - np.sqrt(np.maximum(k, 0))) * normal, k[..., 0] < 0


def pixel_offsets(h, w, unit):
    """(x right, y up) of each pixel centre from the layer's centre, in units of `unit` pixels."""
    px = (np.arange(w) + 0.5 - w / 2) / unit
    py = (h / 2 - np.arange(h) - 0.5) / unit
    return np.meshgrid(px, py)


def ball_map(n):
    """The analytic unit-sphere shape map of docs/format.md §6, float64 x, y, d, c and pixel offsets."""
    R = n / 2
    px, py = pixel_offsets(n, n, 1.0)
    rho2 = (px**2 + py**2) / R**2
    inside = rho2 < 1
    d = np.where(inside, np.sqrt(np.maximum(0, 1 - rho2)), 0)
    return np.where(inside, px / R, 0), np.where(inside, py / R, 0), d, inside, px, py


def to_background(p_exit, e, plane_z, px, py):
    """Background (col, row) offsets from the pixel where the ray from p_exit along e meets z = plane_z."""
    with np.errstate(divide="ignore", invalid="ignore"):  # outside the object, or trapped rays
        s = (p_exit[..., 2] - plane_z) / -e[..., 2]
    return p_exit[..., 0] + s * e[..., 0] - px, -(p_exit[..., 1] + s * e[..., 1] - py)


def ball_exact(n, eta, D):
    """Exact offsets through a glass sphere of diameter n centred on the mid-plane."""
    R = n / 2
    *_, inside, px, py = ball_map(n)
    p1 = np.stack([px, py, np.sqrt(np.maximum(R * R - px**2 - py**2, 0))], -1)
    eye = np.broadcast_to([0.0, 0.0, -1.0], p1.shape)
    t_dir, _ = refract(eye, p1 / R, 1 / eta)
    p2 = p1 + -2 * (p1 * t_dir).sum(-1, keepdims=True) * t_dir  # the other end of the chord
    e_dir, tir = refract(t_dir, -p2 / R, eta)
    assert not tir[inside].any()  # a sphere never traps a ray (entry and exit angles are equal)
    return to_background(p2, e_dir, -D * n, px, py)


def errors_px(got_c, got_r, exact_c, exact_r, mask):
    err = np.hypot(got_c - exact_c, got_r - exact_r)[mask]
    return float(np.median(err)), float(np.percentile(err, 90))


def snell_offsets(x, y, d, c, **kw):
    cols, rows, weight, tir = snell_lookup(x.astype(np.float32), y.astype(np.float32), d.astype(np.float32),
                                           c.astype(np.float32), **kw)
    h, w = d.shape
    return cols - np.arange(w)[None, :], rows - np.arange(h)[:, None], weight, tir


@pytest.mark.parametrize("method", ["fixed-point", "march"])
@pytest.mark.parametrize("eta", [1.33, 1.5])
@pytest.mark.parametrize("D", [1.0, 3.0])
def test_glass_ball_matches_the_exact_sphere(eta, D, method):
    x, y, d, inside, *_ = ball_map(N)
    exact_c, exact_r = ball_exact(N, eta, D)
    dc, dr, weight, tir = snell_offsets(x, y, d, inside, ior=eta, object_depth=1, bg_distance=D, w=1,
                                        method=method)
    med, p90 = errors_px(dc, dr, exact_c, exact_r, inside)
    # artistic mode at its best a (s = 0.25): a·s·m·d·(−x, +y)
    a = suggest_a(np.dstack([x, y, d, inside]).astype(np.float32), ior=eta, object_depth=1, bg_distance=D, w=1)
    s_m = 0.25 * N
    a_med, a_p90 = errors_px(-a * s_m * d * x, a * s_m * d * y, exact_c, exact_r, inside)
    print(f"\nball eta={eta} D={D:g} {method}: snell median {med:.3f} px, p90 {p90:.3f} px; "
          f"artistic a={a:.2f}: median {a_med:.1f} px, p90 {a_p90:.1f} px")
    # The bounds; measured: fixed-point ≤ 0.005 / 0.07 px, march (48 steps) ≤ 0.01 / 0.3 px.
    assert med <= 0.5 and p90 <= 2.0
    # fixed-point: none; the march finds a few rim pixels (≤ 16 of 51 000) trapped
    assert tir[inside].sum() <= 0.001 * inside.sum()
    # the linear model cannot follow a ball lens: it misses by more than 10 px median here
    assert a_med > 10


def test_fixed_point_converges_in_fewer_lookups_than_the_march():
    """The measurement behind the default method (η = 1.5, D = 3: the hardest case)."""
    x, y, d, inside, *_ = ball_map(N)
    exact_c, exact_r = ball_exact(N, 1.5, 3.0)
    kw = dict(ior=1.5, object_depth=1, bg_distance=3.0, w=1)
    fp = errors_px(*snell_offsets(x, y, d, inside, method="fixed-point", steps=8, **kw)[:2], exact_c, exact_r, inside)
    march = errors_px(*snell_offsets(x, y, d, inside, method="march", steps=8, **kw)[:2], exact_c, exact_r, inside)
    print(f"\n8 lookups: fixed-point median/p90 {fp[0]:.3f}/{fp[1]:.3f} px, march {march[0]:.3f}/{march[1]:.3f} px")
    assert fp[1] < 0.1 and march[1] > 5 * fp[1]  # measured 0.067 px against 1.7 px


def dome_exact(n, eta, D, L):
    """A half ball of radius n/2 on the plane z = −L·n/2 (the flat back), traced exactly."""
    R = n / 2
    *_, inside, px, py = ball_map(n)
    zb = -L * n / 2
    p1 = np.stack([px, py, zb + np.sqrt(np.maximum(R * R - px**2 - py**2, 0))], -1)
    eye = np.broadcast_to([0.0, 0.0, -1.0], p1.shape)
    t_dir, _ = refract(eye, (p1 - [0, 0, zb]) / R, 1 / eta)
    p2 = p1 + ((p1[..., 2] - zb) / -t_dir[..., 2])[..., None] * t_dir
    e_dir, tir = refract(t_dir, np.broadcast_to([0.0, 0.0, 1.0], p1.shape), eta)
    return (*to_background(p2, e_dir, -D * n, px, py), tir, -e_dir[..., 2])


@pytest.mark.parametrize("eta", [1.5, 2.0])
def test_flat_back_matches_an_exact_dome_and_its_total_internal_reflection(eta):
    n, D = 128, 1.5
    x, y, d, inside, *_ = ball_map(n)
    L = 0.5  # the dome's height n/2 is d = 1
    exact_c, exact_r, exact_tir, exact_ez = dome_exact(n, eta, D, L)
    dc, dr, weight, tir = snell_offsets(x, y, d, inside, ior=eta, object_depth=L, bg_distance=D, w=1, back="flat")
    # No march with a flat back: the same closed form in float32, to 0.02 px wherever
    # the exit ray is steeper than |E_z| = 0.1 (grazing exits amplify float32 rounding
    # and meet the EZ_MIN clamp). TIR pixels compare as flags only.
    ok = inside & ~exact_tir & (exact_ez > 0.1)
    assert np.abs(tir[inside] ^ exact_tir[inside]).sum() == 0
    assert np.hypot(dc - exact_c, dr - exact_r)[ok].max() < 0.02
    assert (weight[tir] == 0).all() and (weight[ok] > 0).all()
    assert np.isfinite(dc).all() and np.isfinite(dr).all()
    if eta == 2.0:  # rays at the rim meet the flat back beyond the critical angle of 30°
        assert tir.sum() > 100


def bottle_profile(t):
    """Radius r(t) and r·r'(t) of a flask-like bottle along its axis t ∈ [−1, 1] (units)."""
    s = np.clip((t + 0.1) / 0.6, 0, 1)
    g = 0.5 - 0.28 * s * s * (3 - 2 * s)  # a wide body narrowing to a neck towards the top
    dg = np.where((t > -0.1) & (t < 0.5), -0.28 * 6 * s * (1 - s) / 0.6, 0)
    root = np.sqrt(np.maximum(1 - t * t, 0))
    return root * g, -t * g * g + (1 - t * t) * g * dg


def test_revolved_bottle_matches_a_ray_trace_through_its_mesh():
    import trimesh
    from trimesh.ray.ray_pyembree import RayMeshIntersector
    from trimesh.triangles import points_to_barycentric

    h, w = 256, 160  # a tall layer: m = 160
    unit = 0.45 * h  # pixels per bottle unit; the axis spans 0.9·h
    eta, D = 1.5, 2.0
    # the mesh: the profile revolved about its axis, turned so the axis is image-up (y)
    t = np.cos(np.linspace(np.pi, 0, 721))  # denser towards the poles
    r, _ = bottle_profile(t)
    r[[0, -1]] = 0
    mesh = trimesh.creation.revolve(np.column_stack([r * unit, t * unit]), sections=720)
    mesh.apply_transform([[1, 0, 0, 0], [0, 0, 1, 0], [0, -1, 0, 0], [0, 0, 0, 1]])  # (x, y, z) → (x, z, −y)
    rays = RayMeshIntersector(mesh)

    def cast(origins, dirs):
        loc, idx, tri = rays.intersects_location(origins, dirs, multiple_hits=False)
        hit = np.zeros(len(origins), bool)
        hit[idx] = True
        points = np.zeros_like(origins)
        points[idx] = loc
        bary = points_to_barycentric(mesh.triangles[tri], loc)
        normals = np.zeros_like(origins)
        nv = (mesh.vertex_normals[mesh.faces[tri]] * bary[:, :, None]).sum(1)  # Phong normals
        normals[idx] = nv / np.linalg.norm(nv, axis=1, keepdims=True)
        return hit, points, normals

    # the shape map, analytic: front z = sqrt(r² − x²), normal ∝ (x, −r·r', z), thickness 2z
    px, py = pixel_offsets(h, w, 1.0)
    r_px, rr = bottle_profile(py / unit)
    r_px = r_px * unit
    inside = np.abs(px) < r_px
    z = np.sqrt(np.maximum(r_px**2 - px**2, 0))
    nvec = np.stack([px, -rr * unit, z], -1)
    nvec /= np.maximum(np.linalg.norm(nvec, axis=-1, keepdims=True), 1e-12)
    L = 2 * z.max() / w  # d = 1 is the thickest point
    x, y = np.where(inside, nvec[..., 0], 0), np.where(inside, nvec[..., 1], 0)
    d = np.where(inside, 2 * z / (L * w), 0)
    dc, dr, weight, tir = snell_offsets(x, y, d, inside, ior=eta, object_depth=L, bg_distance=D, w=1)

    # the ray trace: front hit, refraction, back hit, refraction, background plane
    sel = inside.ravel()
    origins = np.column_stack([px.ravel(), py.ravel(), np.full(px.size, 4.0 * h)])[sel]
    down = np.tile([0.0, 0.0, -1.0], (len(origins), 1))
    hit1, p1, n1 = cast(origins, down)
    n1 *= -np.sign((n1 * down).sum(1, keepdims=True))  # face the eye ray
    t_dir, _ = refract(down, n1, 1 / eta)
    hit2, p2, n2 = cast(p1 + 1e-3 * t_dir, t_dir)
    n2 *= -np.sign((n2 * t_dir).sum(1, keepdims=True))
    e_dir, trace_tir = refract(t_dir, n2, eta)
    ec, er = to_background(p2, e_dir, -D * w, px.ravel()[sel], py.ravel()[sel])
    snell_tir = tir.ravel()[sel]
    ok = hit1 & hit2 & ~trace_tir & ~snell_tir
    med, p90 = errors_px(dc.ravel()[sel], dr.ravel()[sel], ec, er, ok)
    tir_diff = int((trace_tir != snell_tir).sum())
    print(f"\nbottle eta={eta} D={D:g}: {sel.sum()} px, {trace_tir.sum()} trapped in the trace, TIR flags differ "
          f"on {tir_diff}; median {med:.3f} px, p90 {p90:.3f} px")
    assert hit1.all() and hit2.all()
    # the shoulders trap rays (total internal reflection); the mode flags the same pixels
    assert trace_tir.sum() > 1000 and tir_diff <= 0.01 * sel.sum()
    assert med <= 0.5 and p90 <= 2.0


@pytest.mark.parametrize("back", ["mirror", "flat"])
def test_no_glass_or_no_interface_leaves_the_background_unshifted(back):
    x, y, d, inside, *_ = ball_map(64)
    grid_c = np.broadcast_to(np.arange(64, dtype=np.float32), (64, 64))
    grid_r = grid_c.T
    # η = 1: no interface, transmission 1
    cols, rows, weight, tir = snell_lookup(x, y, d, inside, ior=1.0, w=1, back=back)
    assert (cols == grid_c).all() and (rows == grid_r).all() and (weight == 1).all() and not tir.any()
    # d = 0 everywhere, with tilted (even x² + y² > 1) normals: no material, no shift
    cols, rows, weight, tir = snell_lookup(3 * x, y, 0 * d, inside, ior=1.5, w=1, back=back)
    assert (cols == grid_c).all() and (rows == grid_r).all() and (weight == 1).all()
    # a d = 0 island inside the ball: those pixels are not shifted, the rest are
    island = (np.abs(grid_c - 32) < 4) & (np.abs(grid_r - 20) < 4)
    cols, rows, weight, tir = snell_lookup(x, y, np.where(island, 0, d), inside, ior=1.5, w=1, back=back)
    assert (cols[island] == grid_c[island]).all() and (rows[island] == grid_r[island]).all()
    assert np.abs(cols - grid_c)[inside & ~island].max() > 5


def test_any_map_gives_finite_positions_and_weights():
    rng = np.random.default_rng(8)
    n = 48
    x = rng.uniform(-3, 3, (n, n)).astype(np.float32)  # far outside the unit disk, too
    y = rng.uniform(-3, 3, (n, n)).astype(np.float32)
    d = rng.uniform(0, 1, (n, n)).astype(np.float32)
    d[rng.random((n, n)) < 0.3] = 0  # d = 0 islands
    d[:8, :8] = 0
    c = (rng.random((n, n)) < 0.9).astype(np.float32)
    for eta in (0.5, 0.9, 1.5, 2.0, 16.0):
        for w in (0.2, 1.0):
            for back in ("mirror", "flat"):
                for method in ("fixed-point", "march"):
                    cols, rows, weight, tir = snell_lookup(x, y, d, c, ior=eta, object_depth=2.0, bg_distance=0.25,
                                                           w=w, back=back, method=method)
                    assert np.isfinite(cols).all() and np.isfinite(rows).all()
                    assert weight.min() >= 0 and weight.max() <= 1 and (weight[tir] == 0).all()
    assert np.isfinite(suggest_a(np.dstack([x, y, d, c]), ior=1.5))
    assert suggest_a(np.zeros((8, 8, 4), np.float32), ior=1.5) == 0.0


def test_bad_parameters_name_themselves():
    z = np.zeros((4, 4), np.float32)
    with pytest.raises(ShapemapError, match="back"):
        snell_lookup(z, z, z, ior=1.5, back="curved")
    with pytest.raises(ShapemapError, match="ior"):
        snell_lookup(z, z, z, ior=0)
    with pytest.raises(ShapemapError, match="bg_distance"):
        snell_lookup(z, z, z, ior=1.5, bg_distance=-1)
    with pytest.raises(ShapemapError, match="method"):
        snell_lookup(z, z, z, ior=1.5, method="bisection")


def test_suggest_a_is_the_weighted_least_squares_fit():
    """Against numpy's lstsq on the same residuals (displacement per unit a vs Snell's)."""
    x, y, d, inside, *_ = ball_map(96)
    sm = np.dstack([x, y, d, inside]).astype(np.float32)
    kw = dict(ior=1.5, object_depth=1.0, bg_distance=1.0, w=1.0)
    dc, dr, weight, tir = snell_offsets(x, y, d, inside, **kw)
    s_m = 0.25 * 96
    sw = np.sqrt(weight * inside * ~tir).ravel()
    A = np.concatenate([-s_m * (d * x).ravel() * sw, s_m * (d * y).ravel() * sw])[:, None]
    b = np.concatenate([dc.ravel() * sw, dr.ravel() * sw])
    expected = np.linalg.lstsq(A, b, rcond=None)[0][0]
    assert suggest_a(sm, scale=0.25, **kw) == pytest.approx(expected, rel=1e-5)  # float32 fields
    # only a·s is fitted
    assert suggest_a(sm, scale=1.0, **kw) == pytest.approx(expected / 4, rel=1e-5)
    # the endpoint error it reports is the residual of that fit, in pixels
    a, err = suggest_a(sm, scale=0.25, return_error=True, **kw)
    used = (weight * inside * ~tir) > 0
    miss = np.hypot(a * -s_m * d * x - dc, a * s_m * d * y - dr)[used]
    assert err["median"] == pytest.approx(np.median(miss), rel=1e-4, abs=1e-4)
    assert err["rms"] == pytest.approx(np.sqrt(np.mean(miss ** 2)), rel=1e-4, abs=1e-4)
    assert err["snell_median"] == pytest.approx(np.median(np.hypot(dc, dr)[used]), rel=1e-4)
    assert err["median"] < err["snell_median"]  # the fit explains most of the Snell displacement


# -- through render.composite, shapecomp and scene files (the integration) -------------------

def coordinate_background(h, w):
    """R = column / w, G = row / h: a bilinear lookup of it returns its position exactly."""
    rows, cols = np.mgrid[0:h, 0:w].astype(np.float32)
    return np.dstack([cols / w, rows / h, np.zeros((h, w), np.float32)])


def ball_layer(n):
    x, y, d, inside, *_ = ball_map(n)
    return np.dstack([x, y, d, inside]).astype(np.float32), inside


CLEAR = dict(no_reflection=True, adaptive_blur=0, translucency=0, w=1.0)


def test_composite_samples_the_exact_ball_positions():
    import shapemaps.render as render

    n, H, W, at = 128, 640, 640, (256, 256)
    sm, inside = ball_layer(n)
    bg = coordinate_background(H, W)
    out = render.composite(sm, bg, optics="snell", ior=1.33, object_depth=1, bg_distance=1, at=at, **CLEAR)
    got_c = out[at[1]:at[1] + n, at[0]:at[0] + n, 0] * W - at[0] - np.arange(n)[None, :]
    got_r = out[at[1]:at[1] + n, at[0]:at[0] + n, 1] * H - at[1] - np.arange(n)[:, None]
    exact_c, exact_r = ball_exact(n, 1.33, 1.0)
    # only where the exact sample lies on the background (clamped samples say nothing)
    on = inside & (exact_c + at[0] + np.arange(n) > 0) & (exact_c + at[0] + np.arange(n) < W - 1)
    on &= (exact_r + at[1] + np.arange(n)[:, None] > 0) & (exact_r + at[1] + np.arange(n)[:, None] < H - 1)
    med, p90 = errors_px(got_c, got_r, exact_c, exact_r, on)
    assert on.sum() > 0.95 * inside.sum()
    # the lookup adds ≤ 1/64 px (remap's grid) and float32 rounding of the ramp (640·6e-8 px)
    assert med <= 0.05 and p90 <= 0.5


@pytest.mark.parametrize("params", [dict(ior=1.0), dict(ior=1.5, object_depth=0.0)])
def test_composite_without_an_interface_is_the_background(params):
    import shapemaps.render as render

    sm, _ = ball_layer(64)
    bg = coordinate_background(96, 96)
    out = render.composite(sm, bg, optics="snell", at=(16, 16), w=1.0, **params)  # default Fresnel, blur
    np.testing.assert_allclose(out, bg, rtol=0, atol=1e-6)  # blendLinear's 1e-10, remap at whole pixels: exact


def test_total_internal_reflection_shows_the_environment_or_is_dark():
    import shapemaps.render as render

    n = 96
    sm, inside = ball_layer(n)
    rng = np.random.default_rng(1)
    bg = rng.random((n, n, 3)).astype(np.float32)
    env = rng.random((40, 40, 3)).astype(np.float32)
    snell = dict(optics="snell", ior=2.0, object_depth=0.5, bg_distance=1.0, back="flat", w=1.0, adaptive_blur=0)
    x, y, d = (sm[..., i] for i in range(3))
    tir = snell_lookup(x, y, d, sm[..., 3], ior=2.0, object_depth=0.5, bg_distance=1.0, w=1.0, back="flat")[3]
    assert tir.sum() > 100
    out = render.composite(sm, bg, env, **snell)
    mirror = render.composite(sm, bg, env, mirror=True, w=1.0)
    np.testing.assert_allclose(out[tir], mirror[tir], atol=1e-5)  # f = 1: the environment
    dark = render.composite(sm, bg, env, no_reflection=True, **snell)
    assert dark[tir].max() == 0
    # explicit Fresnel curves replace Schlick: f = 0 everywhere here, and trapped pixels are dark
    curves = render.composite(sm, bg, env, fresnel_lo="0:0,1:0", fresnel_hi="0:0,1:0", **snell)
    np.testing.assert_allclose(curves, dark, atol=1e-6)


def test_snell_parameters_are_checked():
    import shapemaps.render as render

    sm, _ = ball_layer(16)
    bg = np.zeros((16, 16, 3), np.float32)
    for bad, match in ((dict(optics="physical"), "optics"), (dict(back="round"), "back"),
                       (dict(object_depth=-1), "object_depth"), (dict(bg_distance="far"), "bg_distance")):
        with pytest.raises(ShapemapError, match=match):
            render.composite(sm, bg, **bad)
    # Snell mode takes real indices beyond a = log2 η = 1 (diamond, 2.42) without allow_extreme
    assert np.isfinite(render.composite(sm, bg, optics="snell", ior=2.42)).all()


def test_shapecomp_snell_flags_and_suggest_a(tmp_path, capsys):
    import shapemaps.render as render
    from shapemaps.tools.shapecomp import main

    sm, _ = ball_layer(64)
    render.write_shapemap(tmp_path / "ball.png", sm)
    bg = np.random.default_rng(2).random((96, 96, 3)).astype(np.float32)
    render.write_image(tmp_path / "bg.png", bg, bits=16)
    argv = [str(tmp_path / "ball.png"), "-b", str(tmp_path / "bg.png"), "-e", str(tmp_path / "bg.png"),
            "--at", "16,16", "--ior", "1.5", "--w", "1", "--object-depth", "1", "--bg-distance", "0.5",
            "--back", "mirror", "-q"]
    assert main([*argv, "--optics", "snell", "-o", str(tmp_path / "snell.png")]) == 0
    lib = render.composite(render.read_shapemap(tmp_path / "ball.png"), render.read_image(tmp_path / "bg.png"),
                           optics="snell", ior=1.5, w=1.0, object_depth=1, bg_distance=0.5, at=(16, 16))
    np.testing.assert_allclose(render.read_image(tmp_path / "snell.png"), lib, atol=1 / 65535 + 1e-6)
    capsys.readouterr()
    assert main([*argv, "--suggest-a", "-o", str(tmp_path / "artistic.png")]) == 0
    printed = capsys.readouterr().out
    a = suggest_a(render.read_shapemap(tmp_path / "ball.png"), ior=1.5, object_depth=1, bg_distance=0.5, w=1.0)
    assert f"{a:.4f}" in printed and "endpoint error" in printed
    # rendered as it was fitted: the displacement only, no adaptive blur (none was asked for)
    a_s = dict(a=a, scale=0.25) if abs(a) <= 1 else dict(a=np.sign(a), scale=abs(a) * 0.25)  # the same a·s
    fitted = render.composite(render.read_shapemap(tmp_path / "ball.png"), render.read_image(tmp_path / "bg.png"),
                              w=1.0, at=(16, 16), adaptive_blur=0, **a_s)
    np.testing.assert_allclose(render.read_image(tmp_path / "artistic.png"), fitted, atol=1 / 65535 + 1e-6)
    for bad in (["--optics", "lens"], ["--optics", "snell", "--object-depth", "-1"], ["--back", "round"]):
        try:  # status 2 (returned, or argparse's SystemExit), one line on stderr, nothing written
            status = main([*argv, *bad, "-o", str(tmp_path / "x.png")])
        except SystemExit as exc:
            status = exc.code
        assert status == 2
        assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert not (tmp_path / "x.png").exists()


def test_scene_layers_take_the_snell_parameters(tmp_path):
    import shapemaps.render as render

    sm, _ = ball_layer(32)
    render.write_shapemap(tmp_path / "ball.png", sm)
    bg = np.random.default_rng(3).random((48, 48, 3)).astype(np.float32)
    render.write_image(tmp_path / "bg.png", bg, bits=16)
    (tmp_path / "scene.toml").write_text(
        'background = "bg.png"\nenvironment = "bg.png"\n[[layers]]\nshape = "ball.png"\nat = [8, 8]\n'
        'optics = "snell"\nior = 1.5\nobject_depth = 1.0\nbg_distance = 2.0\nback = "flat"\n')
    out = render.render_scene(render.load_scene(tmp_path / "scene.toml"))
    lib = render.composite(render.read_shapemap(tmp_path / "ball.png"), render.read_image(tmp_path / "bg.png"),
                           optics="snell", ior=1.5, object_depth=1.0, bg_distance=2.0, back="flat", at=(8, 8))
    np.testing.assert_allclose(out, lib, atol=1e-6)
