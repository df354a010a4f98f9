"""sketch2shapemap's library: the analytic sphere (docs/format.md §6), holes, parts, creases, symmetry."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

import shapemaps.render as render
from shapemaps.authoring.sketch import (
    harmonic_normals,
    read_sketch,
    sketch_from_image,
    sketch_to_shapemap,
)
from shapemaps.render import ShapemapError


def grid(n, centre=None):
    """Pixel-centre offsets (x right, y up) from `centre` (row, col) of an n×n image."""
    cy, cx = (n / 2, n / 2) if centre is None else centre
    x = np.arange(n)[None, :] + 0.5 - cx
    y = -(np.arange(n)[:, None] + 0.5 - cy)
    return np.broadcast_to(x, (n, n)), np.broadcast_to(y, (n, n))


def aa_disk(n, radius, centre=None):
    """An antialiased disk: coverage clip(R − r + 1/2) (a one-pixel linear ramp)."""
    x, y = grid(n, centre)
    return np.clip(radius - np.hypot(x, y) + 0.5, 0, 1).astype(np.float32)


@pytest.fixture(scope="module")
def disk512():
    n, radius = 512, 230.0
    return n, radius, sketch_to_shapemap(aa_disk(n, radius))


def test_disk_normals_are_the_spheres(disk512):
    n, radius, sm = disk512
    x, y = grid(n)
    r = np.hypot(x, y) / radius
    err = np.hypot(sm.x - x / radius, sm.y - y / radius)
    # docs/format.md §6: the harmonic interpolation of a disk's boundary normal is the
    # sphere's (x, y). The discrete error comes from the boundary normal
    # (gradient of a sampled one-pixel ramp): measured 3.0e-3 inside 0.98 R,
    # 1.9e-4 inside 0.9 R, 1.8e-6 inside 0.5 R.
    assert err[r < 0.98].max() < 5e-3
    assert err[r < 0.9].max() < 4e-4
    assert err[r < 0.5].max() < 1e-5


def test_disk_thickness_is_the_spheres(disk512):
    n, radius, sm = disk512
    x, y = grid(n)
    r = np.hypot(x, y) / radius
    err = np.abs(sm.d - np.sqrt(np.clip(1 - r**2, 0, 1)))
    # Poisson inflation square-rooted: measured 3.5e-4 inside 0.98 R, 5.1e-5 inside 0.9 R.
    assert err[r < 0.98].max() < 7e-4
    assert err[r < 0.9].max() < 1.5e-4
    # coverage: the input's antialiasing is kept; nothing outside R + 1 px
    assert_allclose(sm.c, aa_disk(n, radius), atol=1e-6)
    assert sm.d[r > 1 + 1 / radius].max() == 0


def test_hard_disk_is_close_to_the_sphere():
    # A binary mask (a staircase) is smoothed to a sub-pixel boundary first.
    n, radius = 256, 115.0
    x, y = grid(n)
    r = np.hypot(x, y) / radius
    sm = sketch_to_shapemap(np.hypot(x, y) < radius)
    err = np.hypot(sm.x - x / radius, sm.y - y / radius)
    # measured 1.1e-2 inside 0.98 R and 1.9e-3 inside 0.9 R (staircase of 115 px
    # radius); d 7.9e-4 inside 0.9 R
    assert err[r < 0.98].max() < 2e-2
    assert err[r < 0.9].max() < 4e-3
    assert np.abs(sm.d - np.sqrt(np.clip(1 - r**2, 0, 1)))[r < 0.9].max() < 2e-3
    # the coverage is antialiased: partial values on the rim (612 pixels), within
    # 0.6 px of the true circle
    rim = (sm.c > 0.05) & (sm.c < 0.95)
    assert rim.sum() > 2 * np.pi * radius * 0.8
    assert np.abs(np.hypot(x, y)[rim] - radius).max() < 1.0


def test_annulus_normals_near_the_hole_point_into_it():
    n, outer, inner = 256, 110.0, 45.0
    x, y = grid(n)
    r = np.hypot(x, y)
    ring = np.clip(outer - r + 0.5, 0, 1) * np.clip(r - inner + 0.5, 0, 1)
    sm = sketch_to_shapemap(ring.astype(np.float32))
    ux, uy = x / np.maximum(r, 1e-9), y / np.maximum(r, 1e-9)
    radial = sm.x * ux + sm.y * uy
    across = sm.x * uy - sm.y * ux
    near_hole = (r > inner + 0.5) & (r < inner + 2.5)
    near_rim = (r > outer - 2.5) & (r < outer - 0.5)
    # within 2.5 px of each boundary the vector is radial (tangential part measured
    # 7.4e-3 at worst): into the hole (radial component measured -0.87 at worst, since
    # it turns over 65 px to +1 at the rim) and out of the rim (measured +0.95 at worst)
    assert radial[near_hole].max() < -0.8
    assert radial[near_rim].min() > 0.85
    assert np.abs(across[near_hole | near_rim]).max() < 1e-2
    # the hole is empty and the middle of the ring is the thickest
    assert sm.c[r < inner - 1].max() == 0
    mid = np.abs(r - (outer + inner) / 2) < 1
    assert sm.d[mid].min() > 0.99


def test_square_is_symmetric_under_rotation():
    n = 128
    sq = np.zeros((n, n), np.float32)
    sq[24:104, 24:104] = 1
    sm = sketch_to_shapemap(sq, solver="direct")
    # Turning the picture 90° anticlockwise maps (x, y) to (−y, x). A square is
    # its own rotation, so its map must be too (direct solve, float32 output).
    assert_allclose(np.rot90(-sm.y), sm.x, atol=1e-5)
    assert_allclose(np.rot90(sm.x), sm.y, atol=1e-5)
    assert_allclose(np.rot90(sm.d), sm.d, atol=1e-5)
    assert_allclose(np.rot90(sm.c), sm.c, atol=1e-6)
    # and mirror-symmetric: x is odd in the column, y even
    assert_allclose(sm.x[:, ::-1], -sm.x, atol=1e-5)
    assert_allclose(sm.y[:, ::-1], sm.y, atol=1e-5)
    # AMG to its tolerance gives the same map within 1e-4
    amg = sketch_to_shapemap(sq, solver="amg")
    assert np.abs(amg.data - sm.data).max() < 1e-4


def test_polarity_is_detected_and_invert_swaps_it():
    n = 96
    disk = aa_disk(n, 30)
    dark = np.repeat((1 - 0.9 * disk)[:, :, None], 3, axis=2)  # dark grey disk on white
    light = 0.1 + 0.8 * disk  # light disk on dark grey
    alpha = np.dstack([np.zeros((n, n, 3), np.float32), disk])
    results = {}
    for name, image in [("dark-on-light", dark), ("light-on-dark", light), ("alpha", alpha)]:
        sk = sketch_from_image(image, mode="silhouette")
        assert sk.description.startswith(f"filled silhouette, {name} ")
        results[name] = sketch_to_shapemap(sk).data
    # the ink is rescaled to [0, 1] so antialiasing survives: the same map three times
    assert_allclose(results["dark-on-light"], results["alpha"], atol=2e-3)
    assert_allclose(results["light-on-dark"], results["alpha"], atol=2e-3)
    # --invert takes the paper for the shape: the complement of the disk
    inverted = sketch_from_image(dark, invert=True, mode="silhouette")
    assert "dark-on-light, inverted" in inverted.description
    assert_allclose(inverted.coverage, 1 - disk, atol=1e-6)


def lines_two_regions(n=160):
    """A rectangle outline split by a vertical stroke: two regions side by side."""
    img = np.ones((n, n), np.float32)
    img[30:33, 20:140] = 0
    img[127:130, 20:140] = 0
    img[30:130, 20:23] = 0
    img[30:130, 137:140] = 0
    img[30:130, 59:62] = 0  # the divider, nearer the left
    return img


def test_two_region_line_drawing_gives_two_parts_inflated_separately():
    img = lines_two_regions()
    sk = sketch_from_image(img)
    assert sk.kind == "lines" and "2 enclosed regions" in sk.description
    assert set(np.unique(sk.regions)) == {0, 1, 2}
    sm = sketch_to_shapemap(sk)
    left, right = sm.d[:, :60], sm.d[:, 61:]
    # each part reaches the maximum on its own, although the left one is narrower
    assert left.max() == pytest.approx(1.0, abs=1e-3)
    assert right.max() == pytest.approx(1.0, abs=1e-3)
    # the parts meet at the middle of the divider (column 60.5): thin there, and
    # the normals on each side point away from their own part
    assert sm.d[50:110, 60:62].max() < 0.3
    assert (sm.x[50:110, 57] > 0.8).all() and (sm.x[50:110, 64] < -0.8).all()
    # the outline belongs to the parts up to its middle: coverage ~0.5 at the
    # centre line of the outer stroke, 0 beyond
    # (stroke columns 20..22: the boundary is within a pixel of its middle, 21.5)
    row = sm.c[80, 15:30]  # the edge (in pixel-edge units) is at 24 - sum(c[20:24])
    assert row[:5].max() == 0 and row[9:].min() == 1
    assert 20.5 <= 24 - row[5:9].sum() <= 23


def test_crease_flips_the_normal_across_it():
    n, radius = 160, 70.0
    disk = aa_disk(n, radius)
    crease = np.zeros((n, n), np.float32)
    crease[20:140, 79:81] = 1  # a vertical stroke through the centre (col 80)
    plain = harmonic_normals(disk)
    for sign in (1.0, -1.0, 0.5):
        xy = harmonic_normals(disk, creases=crease, crease_sign=sign)
        left, right = xy[40:120, 77, 0], xy[40:120, 82, 0]
        # ridge (+): left of the stroke points left, right points right; valley (−) the reverse
        assert (np.sign(left) == -np.sign(sign)).all() and (np.sign(right) == np.sign(sign)).all()
        assert_allclose(left, -sign, atol=0.1)
        assert_allclose(right, sign, atol=0.1)
    # without the crease the same pixels are near the middle of a sphere: x ≈ ±2.5/70
    assert np.abs(plain[40:120, 77:83, 0]).max() < 0.05


def test_svg_letter_keeps_its_counter_and_both_fill_rules(tmp_path):
    svg = tmp_path / "a.svg"
    # viewBox twice the canvas, a group transform, a letter A with its counter
    # wound the other way (non-zero) and a ring by even-odd
    svg.write_text("""<svg xmlns="http://www.w3.org/2000/svg" width="200" height="100" viewBox="0 0 400 200">
      <g transform="translate(200 0)">
        <path d="M 20 190 L 90 10 L 110 10 L 180 190 L 140 190 L 126 150 L 74 150 L 60 190 Z
                 M 84 120 L 116 120 L 100 70 Z"/>
      </g>
      <path fill-rule="evenodd" d="M 10 100 A 90 90 0 1 0 190 100 A 90 90 0 1 0 10 100 Z
                                   M 60 100 A 40 40 0 1 0 140 100 A 40 40 0 1 0 60 100 Z"/>
    </svg>""")
    sk = read_sketch(svg)
    assert sk.kind == "svg" and sk.shape == (100, 200)
    sm = sketch_to_shapemap(sk)
    # counter of the A: the triangle (84, 120), (116, 120), (100, 70) of the
    # viewBox is (142, 60), (158, 60), (150, 35) in pixels; its inside stays empty
    assert sm.c[50:58, 147:153].max() == 0
    assert sm.c[80:90, 118:128].min() == 1  # the left leg (cols 114..133 at row 85) is full
    # ring: even-odd leaves the hole; the centre (50, 50) is empty, the band full
    assert sm.c[45:55, 45:55].max() == 0
    assert sm.c[50, 10:15].min() == 1
    # forcing non-zero on the ring (both circles wound the same way) fills the hole
    filled = read_sketch(svg, fill_rule="nonzero")
    assert filled.coverage[45:55, 45:55].min() == 1
    # the normals by the counter point into it (towards its centre)
    # (at row 55 the counter spans columns 143.6..156.4)
    assert sm.x[55, 142] > 0.5 and sm.x[55, 157] < -0.5
    # size and margin rescale the canvas
    big = read_sketch(svg, size=416, margin=8)
    assert big.shape == (216, 416)
    # (the ring's left edge, x = 10 of the viewBox, is at 8 + 10 = 18 px)
    assert big.coverage[108, 20:24].min() == 1 and big.coverage[:, :17].max() == 0


def test_svg_circle_matches_the_sphere(tmp_path):
    n, radius = 256, 115.0
    svg = tmp_path / "c.svg"
    svg.write_text(f'<svg xmlns="http://www.w3.org/2000/svg" width="{n}" height="{n}">'
                   f'<circle cx="{n / 2}" cy="{n / 2}" r="{radius}"/></svg>')
    sm = sketch_to_shapemap(read_sketch(svg))
    x, y = grid(n)
    r = np.hypot(x, y) / radius
    err = np.hypot(sm.x - x / radius, sm.y - y / radius)
    # 4×4 supersampled coverage: measured 2.4e-3 inside 0.98 R, 1.9e-4 inside 0.9 R;
    # d 1.8e-4 inside 0.9 R
    assert err[r < 0.98].max() < 5e-3
    assert err[r < 0.9].max() < 5e-4
    assert np.abs(sm.d - np.sqrt(np.clip(1 - r**2, 0, 1)))[r < 0.9].max() < 5e-4


def test_open_outline_names_the_gap_and_close_gaps_fixes_it():
    img = lines_two_regions()
    img[60:70, 137:140] = 1  # a 10 px gap in the right side
    img[33:127, 59:62] = 1   # no divider: one region, now open
    with pytest.raises(ShapemapError, match=r"enclose no region: there is a gap of about 1[0-3] px between \(x=13[89], y=5[6-9]\) and \(x=13[89], y=7[0-3]\).*--close-gaps 1[1-4]"):
        sketch_from_image(img)
    sk = sketch_from_image(img, close_gaps=12)
    assert "1 enclosed region" in sk.description
    sm = sketch_to_shapemap(sk)
    assert sm.d.max() == pytest.approx(1.0, abs=1e-3)


def test_bad_arguments_raise():
    disk = aa_disk(32, 10)
    with pytest.raises(ShapemapError, match="edge_strength"):
        sketch_to_shapemap(disk, edge_strength=0)
    with pytest.raises(ShapemapError, match="thickness"):
        sketch_to_shapemap(disk, thickness="puffy")
    with pytest.raises(ShapemapError, match="solver"):
        sketch_to_shapemap(disk, solver="lu")
    with pytest.raises(ShapemapError, match="no region"):
        sketch_to_shapemap(np.zeros((16, 16), np.float32))
    with pytest.raises(ShapemapError, match="uniform"):
        sketch_from_image(np.full((16, 16), 0.5, np.float32))


def test_flat_thickness_and_edge_strength():
    disk = aa_disk(64, 25)
    sm = sketch_to_shapemap(disk, thickness=0.3, edge_strength=0.5)
    assert set(np.unique(sm.d[sm.c > 0])) == {np.float32(0.3)}
    x, y = grid(64)
    rim = np.abs(np.hypot(x, y) - 25) < 0.5
    assert_allclose(np.hypot(sm.x, sm.y)[rim], 0.5, atol=0.02)
    assert isinstance(sm, render.ShapeMap)


def test_geometric_multigrid_matches_the_direct_solve(monkeypatch):
    import shapemaps.authoring.sketch._fields as fields

    # force two geometric levels (and creases, which have their own system) at 192²
    monkeypatch.setattr(fields, "CASCADE_MIN", 2_000)
    n = 192
    disk = aa_disk(n, 80)
    crease = np.zeros((n, n), np.float32)
    crease[40:150, 95:97] = 1
    direct = sketch_to_shapemap(disk, creases=crease, solver="direct")
    mg = sketch_to_shapemap(disk, creases=crease, solver="amg")
    # stop at an estimated error of 1e-5 (x, y) and 1e-6 (h): measured 7.3e-6 in x, y, 4.5e-7 in d
    assert np.abs(mg.data[:, :, :2] - direct.data[:, :, :2]).max() < 3e-5
    assert np.abs(mg.d - direct.d).max() < 5e-5


def test_svg_islands_from_use_and_an_offset_viewbox(tmp_path):
    svg = tmp_path / "dots.svg"
    svg.write_text("""<svg xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink"
        width="120" height="60" viewBox="-60 -30 120 60">
      <defs><circle id="dot" r="12"/></defs>
      <use xlink:href="#dot" x="-35"/><use href="#dot"/><use xlink:href="#dot" x="35"/>
    </svg>""")
    from scipy import ndimage

    sm = sketch_to_shapemap(read_sketch(svg))
    labels, count = ndimage.label(sm.c > 0.5)
    assert count == 3
    for k, col in zip(range(1, 4), (25, 60, 95)):  # viewBox x -35, 0, 35 -> pixel columns
        part = labels == k
        row_c, col_c = ndimage.center_of_mass(part)
        assert abs(row_c + 0.5 - 30) < 0.1 and abs(col_c + 0.5 - col) < 0.1  # index i is centred at i + 1/2
        assert sm.d[part].max() == pytest.approx(1.0, abs=2e-3)  # every island is a full dome
