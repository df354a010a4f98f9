"""render.height_from_field and field_curl (issue 13) against analytic surfaces.

The truths are written from the definition (docs/format.md §3: the field as a normal
with flattening w, slopes −n_x/n_z, −n_y/n_z): a sphere's field at w = 0.5
is the gradient of the dome h(ρ) = 2R·sqrt(1 − ρ²/4) (ρ = r/R) up to a
constant; a rotation (x, y) = (v', −u') is no gradient at all; a constant
field is a ramp.
"""

from pathlib import Path

import numpy as np

import shapemaps.render as render
from shapemaps.render._heights import field_curl, height_from_field, unexplained_share

SAMPLES = Path(__file__).resolve().parents[1] / "samples"


def disk_field(n, *, rotate=False, centre=None, radius=None):
    """The sphere's (or the rotation's) shape map on a disk; returns (map, ρ², inside, R)."""
    yy, xx = np.mgrid[0:n, 0:n].astype(np.float64)
    R = n / 2 if radius is None else radius
    cx, cy = (n / 2, n / 2) if centre is None else centre
    u = (xx + 0.5 - cx) / R
    v = (cy - yy - 0.5) / R
    r2 = u * u + v * v
    inside = r2 < 1
    sm = np.zeros((n, n, 4), np.float32)
    sm[..., 0], sm[..., 1] = (v, -u) if rotate else (u, v)
    sm[..., 2] = np.sqrt(np.maximum(0, 1 - r2))
    sm[..., 3] = inside
    sm[~inside, :2] = 0
    return sm, r2, inside, R


def test_sphere_integrates_to_the_analytic_dome():
    sm, r2, inside, R = disk_field(128)
    h, residual = height_from_field(sm, w=0.5)
    dome = 2 * R * np.sqrt(1 - 0.25 * r2)
    dome -= dome[inside].min()  # the lowest pixel is 0, as height_from_field sets it
    err = np.abs(h - dome)[inside]
    assert err.max() < 2e-3  # measured 3.5e-4 px on a dome 17.1 px high (3.9e-4 by AMG alone)
    assert np.abs(residual).max() < 1e-4  # measured 4.1e-6 (8e-6 by AMG alone)
    assert (h[~inside] == 0).all()
    curl = field_curl(sm, w=0.5)
    assert np.sqrt((curl[inside] ** 2).mean()) < 1e-4  # measured 1.5e-6


def test_multigrid_takes_over_where_the_box_preconditioner_stops(monkeypatch):
    # one DCT-preconditioned step only: Ruge–Stüben AMG finishes the solve from there
    monkeypatch.setattr(render._heights, "BOX_CG_STEPS", 1)
    sm, r2, inside, R = disk_field(128)
    h, residual = height_from_field(sm, w=0.5)
    dome = 2 * R * np.sqrt(1 - 0.25 * r2)
    dome -= dome[inside].min()
    assert np.abs(h - dome)[inside].max() < 2e-3  # measured 3.5e-4 px
    assert np.abs(residual).max() < 1e-4  # measured 2.1e-6


def test_shipped_sphere_has_no_curl_and_the_impossible_object_has_much():
    sphere = render.read_shapemap(SAMPLES / "sphere" / "shape.png")
    odd = render.read_shapemap(SAMPLES / "impossible" / "shape.png")
    rms = lambda sm: float(np.sqrt((field_curl(sm)[sm.c > 0] ** 2).mean()))  # noqa: E731
    assert rms(sphere) < 0.05  # measured 0.0087 (16-bit codes)
    assert rms(odd) > 2.0  # measured 2.31 (the continuum value is 2 at w = 0.5, per shorter side)
    _, res_sphere = height_from_field(sphere)
    _, res_odd = height_from_field(odd)
    assert unexplained_share(sphere, res_sphere) == 0.0  # measured 0
    assert unexplained_share(odd, res_odd) > 0.95  # measured 0.998


def test_a_pure_rotation_integrates_flat():
    sm, r2, inside, R = disk_field(128, rotate=True)
    h, residual = height_from_field(sm, w=0.5)
    sphere_h, _ = height_from_field(disk_field(128)[0], w=0.5)
    # flat inside; the staircase outline is not quite tangent to the field, a ripple at the rim
    spread = np.ptp(h[r2 < 0.8])
    assert spread < 0.01 * sphere_h.max()  # measured 0.10 px against a dome of 17.1 px
    assert h.max() < 0.1 * sphere_h.max()  # measured 0.94 px (at the rim)
    # the whole field is left over
    slopes = np.hypot(*render._heights.field_slopes(sm, w=0.5))
    left = np.hypot(residual[..., 0], residual[..., 1])
    assert np.median((left / np.maximum(slopes, 1e-6))[inside & (r2 > 0.04)]) > 0.95


def test_a_ramp_integrates_to_a_ramp():
    sm = np.zeros((40, 60, 4), np.float32)
    sm[..., 0], sm[..., 1], sm[..., 3] = 0.3, -0.4, 1  # n tilts right and down: h falls right, rises down
    h, residual = height_from_field(sm, w=1)
    nz = np.sqrt(1 - 0.25)
    rows, cols = np.mgrid[0:40, 0:60]
    ramp = -0.3 / nz * cols + (-0.4) / nz * rows  # ∂h/∂col = −x/z, ∂h/∂row = +y/z
    ramp -= ramp.min()
    np.testing.assert_allclose(h, ramp, atol=1e-3)  # measured 4e-6
    assert np.abs(residual).max() < 1e-4


def test_islands_integrate_on_their_own():
    n = 96
    a, *_ = disk_field(n, centre=(24, 24), radius=20)
    b = np.zeros((n, n, 4), np.float32)
    b[50:90, 40:90, 0], b[50:90, 40:90, 3] = -0.5, 1  # a ramp rising to the right
    both = a + b
    h_both, _ = height_from_field(both, w=0.5)
    h_a, _ = height_from_field(a, w=0.5)
    h_b, _ = height_from_field(b, w=0.5)
    np.testing.assert_allclose(h_both, h_a + h_b, atol=1e-3)  # measured 3e-5
    assert h_b[50:90, 40:90].min() == 0  # each island's lowest pixel is 0


def test_empty_map_is_flat():
    h, r = height_from_field(np.zeros((5, 5, 4), np.float32))
    assert not h.any() and not r.any()
