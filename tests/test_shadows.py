"""Cast shadows, ambient occlusion and the background shadow (issue 13) against geometry.

Truths come from the geometry alone: a hemisphere of radius R on a plane, lit
by a directional light at elevation θ, shadows the plane out to R/sin θ from
its centre (along the direction away from the light); from a point light the
shadow's tip is where the tangent from the light over the sphere meets the
plane (closed form below). Run with ``-s`` to see the measured figures.
"""

import math

import numpy as np
import pytest

from shapemaps.render import Light
from shapemaps.render._shadows import (
    ambient_occlusion,
    background_shadow,
    directional_visibility,
    point_visibility,
    relief_height,
)

N, R = 160, 30.0


def hemisphere(n=N, radius=R, centre=None):
    """A hemisphere of `radius` px on a plane (the whole layer covered), as a height in px,
    made the way the renderer makes it: d = sqrt(1 − r²), L chosen so that d = 1 is `radius`."""
    cy, cx = ((n - 1) / 2, (n - 1) / 2) if centre is None else centre
    yy, xx = np.mgrid[0:n, 0:n].astype(np.float64)
    r2 = ((xx - cx) ** 2 + (yy - cy) ** 2) / radius ** 2
    d = np.sqrt(np.maximum(0, 1 - r2)).astype(np.float32)
    c = np.ones_like(d)
    return relief_height(d, c, object_depth=2 * radius / n, m=n), (xx - cx), (yy - cy), r2


@pytest.mark.parametrize("elevation", [25, 40, 60])
@pytest.mark.parametrize("azimuth", [0, 35, 90, 200])
def test_hemisphere_shadow_reaches_the_analytic_distance(elevation, azimuth):
    height, dx, dy, r2 = hemisphere()
    th, az = math.radians(elevation), math.radians(azimuth)
    light = (math.cos(th) * math.cos(az), math.cos(th) * math.sin(az), math.sin(th))  # y up
    vis = directional_visibility(height, light)
    # distance of each plane pixel from the centre, away from the light (rows grow down)
    away = -(dx * math.cos(az) - dy * math.sin(az))
    shadowed = (vis < 0.5) & (r2 > 1)
    reach = away[shadowed].max()
    expected = R / math.sin(th)
    print(f"elevation {elevation}°, azimuth {azimuth}°: shadow reaches {reach:.2f} px, analytic {expected:.2f}")
    assert abs(reach - expected) < 1.5  # measured within 0.72 px over these 12 cases
    # and nothing on the lit side of the sphere is shadowed
    assert (vis[(away < -R - 1)] == 1).all()


def test_point_light_shadow_tip_is_where_the_tangent_meets_the_plane():
    height, dx, dy, r2 = hemisphere()
    c0 = (N - 1) / 2
    a, lz = 50.0, 70.0  # the light 50 px right of the centre, 70 px up
    vis = point_visibility(height, (c0 + a, c0, lz))
    row = vis[int(c0)]
    cols = np.arange(N) - c0
    reach = -cols[(row < 0.5) & (np.abs(cols) > R)].min()
    # 2-D: tangent from (a, lz) over the circle of radius R at the origin, to z = 0
    rho = math.hypot(a, lz)
    beta = math.atan2(-lz, -a) - math.asin(R / rho)  # the upper tangent
    tip = -(a - lz * math.cos(beta) / math.sin(beta))
    print(f"point light: shadow reaches {reach:.2f} px, analytic {tip:.2f}")
    assert abs(reach - tip) < 1.5  # measured 0.8 px (52.50 against 53.31)


@pytest.mark.parametrize("kind", ["directional", "point"])
def test_soft_shadows_widen_with_the_light_radius(kind):
    height, dx, dy, r2 = hemisphere()
    c0 = (N - 1) / 2
    widths = []
    for radius in (0.0, 0.05, 0.1, 0.2, 0.3):
        if kind == "directional":
            vis = directional_visibility(height, (1, 0, 1), radius=radius)
        else:
            vis = point_visibility(height, (c0 + 50, c0, 70), radius=radius * 70)
        row = vis[int(c0)]
        widths.append(int(((row > 0.05) & (row < 0.95)).sum()))
    print(kind, "penumbra widths (px) for radii 0, .05, .1, .2, .3:", widths)
    assert all(b > a for a, b in zip(widths, widths[1:]))  # measured [0, 5, 13, 26, 39] directional, [2, 7, 15, 33, 54] point


def test_penumbra_widens_with_distance_from_the_occluder():
    # a tall thin wall: the penumbra far from it is wider than near it
    h = np.zeros((40, 200), np.float32)
    h[:, 150:153] = 60
    vis = directional_visibility(h, (1, 0, 0.5), radius=0.1)  # light from the right, low
    row = vis[20, :150]
    near = row[120:150]
    assert (near < 0.05).all()  # right behind the wall: umbra
    # the light's lowest edge clears the wall 60/tan(θ − α) px away, the centre 60/tan θ:
    # the penumbra spans that range and widens linearly with the wall's height
    lit = np.flatnonzero(row > 0.95).max()
    dark = np.flatnonzero(row < 0.05).min()
    width_tall = dark - lit
    h[:, 150:153] = 30
    row2 = directional_visibility(h, (1, 0, 0.5), radius=0.1)[20, :150]
    width_short = np.flatnonzero(row2 < 0.05).min() - np.flatnonzero(row2 > 0.95).max()
    print("penumbra of a 60 px wall", width_tall, "px, of a 30 px wall", width_short, "px")
    assert width_tall > 1.6 * width_short  # measured 50 against 26


def test_nothing_leaks_in_from_outside_the_layer():
    flat = np.full((50, 70), 5.0, np.float32)  # a raised flat layer
    for light in ((1, 0, 0.05), (-1, -1, 0.1), (0, 1, 0.02)):
        assert directional_visibility(flat, light).min() == 1
    assert point_visibility(flat, (200, -40, 6)).min() == 1  # low, outside the layer
    assert point_visibility(flat, (35, 25, 6)).min() == 1  # above it


def test_light_overhead_and_below():
    height, _, _, r2 = hemisphere(64, 12)
    assert directional_visibility(height, (0, 0, 1)).min() == 1
    below = directional_visibility(height, (1, 0, -0.2))  # below the horizon: the plane is dark,
    plane = r2 > 1
    plane[:, -2:] = False  # but for the pixels whose path leaves the layer at once
    assert below[plane].max() == 0


def test_ambient_occlusion_is_one_on_a_flat_map_and_darkest_in_a_crease():
    assert ambient_occlusion(np.full((32, 48), 3.0, np.float32), radius=8).min() == 1
    cols = np.arange(96, dtype=np.float32)
    ridges = 12 * (np.exp(-((cols - 36) / 6) ** 2) + np.exp(-((cols - 60) / 6) ** 2))
    h = np.tile(ridges, (40, 1))
    ao = ambient_occlusion(h, radius=12, strength=1)
    row = ao[20]
    print("AO: crease", row[48].round(3), "ridge top", row[36].round(3), "plane", row[5].round(3))
    # measured: crease 0.553, ridge top 1.0, plane 1.0
    assert abs(int(row.argmin()) - 48) <= 1  # the crease between the ridges (measured 48)
    assert row[48] < row[36] and row[48] < row[5]
    assert row[5] > 0.999  # the ridges' Gaussian tails: measured 0.999996
    weaker = ambient_occlusion(h, radius=12, strength=0.5)[20, 48]
    assert row[48] < weaker < 1


def test_background_shadow_moves_away_from_the_light_and_blurs_with_distance():
    c = np.zeros((40, 40), np.float32)
    c[10:30, 10:30] = 1
    light = Light(kind="directional", direction=(1, 0, 1))  # from the right, 45°
    near = background_shadow(c, light, at=(30, 20), bg_shape=(100, 120), bg_distance=0.25)
    far = background_shadow(c, light, at=(30, 20), bg_shape=(100, 120), bg_distance=0.5)
    # the square's centre (background col 30 + 19.5) moves left by D·m = 10 and 20 px
    centre = lambda s: float((s.sum(axis=0) * np.arange(120)).sum() / s.sum())  # noqa: E731
    assert abs(centre(near) - (49.5 - 10)) < 0.3 and abs(centre(far) - (49.5 - 20)) < 0.3
    soft = Light(kind="directional", direction=(1, 0, 1), radius=0.1)
    a = background_shadow(c, soft, at=(30, 20), bg_shape=(100, 120), bg_distance=0.25)
    b = background_shadow(c, soft, at=(30, 20), bg_shape=(100, 120), bg_distance=0.5)
    edge = lambda s: int(((s[40] > 0.05) & (s[40] < 0.95)).sum())  # noqa: E731
    assert edge(b) > edge(a) > 0
    low = Light(at=(50, 40), height=-0.1)
    assert not background_shadow(c, low, at=(30, 20), bg_shape=(100, 120), bg_distance=0.5).any()
    point = Light(at=(50, 40), height=1.0)  # 40 px above the layer, over the square's centre
    s = background_shadow(c, point, at=(30, 20), bg_shape=(100, 120), bg_distance=0.5)
    # scaled by (40 + 20)/40 = 1.5 about the light: 20 px wide becomes 30
    assert abs(int((s[40] > 0.5).sum()) - 30) <= 1
