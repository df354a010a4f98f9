"""authoring.sketch.inflate: Poisson inflation against the analytic disk (docs/format.md §6)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from shapemaps.authoring.sketch import inflate
from shapemaps.render import ShapemapError


def disk_coverage(n, radius, *, centre=None, ss=4):
    """Area coverage of a disk on an n×n grid by ss×ss supersampling, float32."""
    cy, cx = (n / 2, n / 2) if centre is None else centre
    o = (np.arange(ss) + 0.5) / ss - 0.5
    rows = np.arange(n) + 0.5 - cy
    cols = np.arange(n) + 0.5 - cx
    yy = rows[:, None, None, None] + o[None, None, :, None]
    xx = cols[None, :, None, None] + o[None, None, None, :]
    return ((xx**2 + yy**2) < radius**2).mean(axis=(2, 3)).astype(np.float32)


def radius_map(n, radius, centre=None):
    cy, cx = (n / 2, n / 2) if centre is None else centre
    rows = np.arange(n) + 0.5 - cy
    cols = np.arange(n) + 0.5 - cx
    return np.hypot(rows[:, None], cols[None, :]) / radius


def test_disk_inflates_to_the_sphere_profile():
    n, radius = 256, 115.0
    d = inflate(disk_coverage(n, radius))
    r = radius_map(n, radius)
    truth = np.sqrt(np.clip(1 - r**2, 0, 1))
    assert d.dtype == np.float32 and d.shape == (n, n)
    # Sub-pixel boundary (antialiased coverage): measured 1.4e-3 inside 0.98 R
    # (where sqrt(1 - r²) is steep) and 2.5e-4 inside 0.9 R at R = 115 px.
    assert np.abs(d - truth)[r < 0.98].max() < 4e-3
    assert np.abs(d - truth)[r < 0.9].max() < 5e-4
    assert d[r > 1 + 1 / radius].max() == 0


def test_gamma_one_is_the_paraboloid():
    n, radius = 128, 50.0
    d = inflate(disk_coverage(n, radius), gamma=1.0, max_thickness=0.8)
    r = radius_map(n, radius)
    inside = r < 0.98
    # h = (R² - r²) / 4 normalised: 0.8 (1 - r²); measured 1.7e-3 (at the rim) at R = 50 px.
    assert_allclose(d[inside], (0.8 * (1 - r**2))[inside], atol=2.5e-3)
    assert d.max() == pytest.approx(0.8, abs=1e-6)


def test_each_part_reaches_the_maximum_on_its_own():
    n = 160
    m = np.maximum(disk_coverage(n, 50, centre=(80, 55)), disk_coverage(n, 20, centre=(80, 135)))
    d = inflate(m, max_thickness=0.6)
    big, small = d[:, :100], d[:, 100:]
    assert big.max() == pytest.approx(0.6, abs=1e-3)
    assert small.max() == pytest.approx(0.6, abs=1e-3)
    # the small disk is a sphere of its own radius (20 px): measured 6.4e-3 inside 0.98 R
    r = radius_map(n, 20, centre=(80, 135))
    near = (r < 0.98) & (np.arange(n)[None, :] > 100)
    assert np.abs(d - 0.6 * np.sqrt(np.clip(1 - r**2, 0, 1)))[near].max() < 1e-2


def test_binary_square_is_symmetric_and_zero_outside():
    m = np.zeros((40, 40), bool)
    m[5:35, 5:35] = True
    d = inflate(m)
    assert_allclose(d, np.rot90(d), atol=1e-6)  # the direct solve is exact to rounding
    assert_allclose(d, d.T, atol=1e-6)
    assert (d[~m] == 0).all() and (d[m] > 0).all()
    assert d.max() == pytest.approx(1.0)


def test_empty_mask_gives_zeros_and_bad_arguments_raise():
    assert (inflate(np.zeros((8, 8), bool)) == 0).all()
    with pytest.raises(ShapemapError, match="gamma"):
        inflate(np.ones((4, 4), bool), gamma=0)
    with pytest.raises(ShapemapError, match="max_thickness"):
        inflate(np.ones((4, 4), bool), max_thickness=2)
    with pytest.raises(ShapemapError, match="mask"):
        inflate(np.ones((4, 4, 3)))
