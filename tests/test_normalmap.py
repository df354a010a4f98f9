"""normal2shapemap: normal maps of known shapes, in every format and convention."""

import warnings

import numpy as np
import pytest
from PIL import Image

import _photo_scenes as scenes
import shapemaps.render as render
from shapemaps.tools.normal2shapemap import main
from shapemaps.authoring.normalmap import NormalMapWarning, decode_normals, normalmap_to_shapemap
from shapemaps.authoring.sketch import inflate


def sphere_normals(n=96, radius=0.9):
    """Analytic unit sphere (docs/format.md §6) on an n x n grid, (x, y) = (u', v') in the disk."""
    c = (np.arange(n) + 0.5) / n * 2 - 1
    u, v = np.meshgrid(c, -c)
    u, v = u / radius, v / radius
    inside = u**2 + v**2 < 1
    nz = np.sqrt(np.clip(1 - u**2 - v**2, 0, 1))
    normals = np.where(inside[..., None], np.dstack([u, v, nz]), [0.0, 0.0, 1.0])
    return normals, inside


def encode(normals, bits=8, *, directx=False):
    """docs/format.md §2 codes (128 + 127 x in 8 bits), as a normal-map tool writes them."""
    n = normals.copy()
    if directx:
        n[..., 1] *= -1
    zero, unit = (128, 127) if bits == 8 else (32768, 32767)
    dtype = np.uint8 if bits == 8 else np.uint16
    return np.clip(np.rint(zero + unit * n), 0, 2**bits - 1).astype(dtype)


@pytest.mark.parametrize("bits", [8, 16])
def test_both_conventions_give_the_same_shape_map(bits):
    normals, inside = sphere_normals()
    a = normalmap_to_shapemap(encode(normals, bits), convention="opengl")
    b = normalmap_to_shapemap(encode(normals, bits, directx=True), convention="directx")
    np.testing.assert_allclose(a.data, b.data, rtol=0, atol=1e-6)
    # Against the analytic sphere: half a code plus the renormalisation, <= 1.5 codes.
    tol = 1.5 / (127 if bits == 8 else 32767)
    assert np.abs(a.x - normals[..., 0])[inside].max() <= tol
    assert np.abs(a.y - normals[..., 1])[inside].max() <= tol
    np.testing.assert_array_equal(a.c > 0.5, inside)  # the flat border is background
    # normal-z thickness is the sphere's profile.
    assert np.abs(a.d - normals[..., 2])[inside].max() <= tol


@pytest.mark.parametrize("bits", [8, 16])
def test_mesh2shapemap_normals_round_trip(tmp_path, bits):
    # A normal map written from mesh2shapemap's (x, y) of an icosphere, with its
    # coverage as alpha, reads back within 1/255 (16-bit) or 1.5/127 (8-bit codes).
    import trimesh

    from shapemaps.authoring.mesh import mesh_to_shapemap

    sm = mesh_to_shapemap(trimesh.creation.icosphere(subdivisions=4), size=(96, 80),
                          thickness="normal-z")
    x, y = sm.x.astype(np.float64), sm.y.astype(np.float64)
    z = np.sqrt(np.clip(1 - x**2 - y**2, 0, 1))
    rgba = np.dstack([encode(np.dstack([x, y, z]), bits),
                      np.rint(sm.c * (2**bits - 1)).astype(np.uint8 if bits == 8 else np.uint16)])
    render.write_image(tmp_path / "n.png", rgba / np.float32(2**bits - 1), bits=bits)
    assert main([str(tmp_path / "n.png"), "-o", str(tmp_path / "s.png"), "--quiet"]) == 0
    back = render.read_shapemap(tmp_path / "s.png")
    inside = sm.c > 0
    tol = 1 / 255 if bits == 16 else 1.5 / 127
    assert np.abs(back.x - sm.x)[inside].max() <= tol
    assert np.abs(back.y - sm.y)[inside].max() <= tol
    assert np.abs(back.c - sm.c).max() <= 0.5 / (2**bits - 1) + 1e-4


@pytest.mark.parametrize("suffix, bits, tol", [
    (".png", 8, 1.5 / 127), (".png", 16, 1.5 / 32767), (".tif", 16, 1.5 / 32767),
    (".tga", 8, 1.5 / 127), (".jpg", 8, 0.1)])
def test_formats(tmp_path, suffix, bits, tol):
    # JPEG (PIL, quality 95, 4:2:0 chroma): measured max error 0.075 where the core meets the rim.
    normals, inside = sphere_normals()
    codes = encode(normals, bits)
    path = tmp_path / f"n{suffix}"
    if suffix in (".tga", ".jpg"):
        Image.fromarray(codes).save(path, **({"quality": 95} if suffix == ".jpg" else {}))
    else:
        render.write_image(path, codes / np.float32(2**bits - 1), bits=bits)
    out = tmp_path / "s.png"
    assert main([str(path), "-o", str(out), "--quiet"]) == 0
    sm = render.read_shapemap(out)
    core = inside & (normals[..., 2] > 0.3)  # JPEG rings at the outline
    assert np.abs(sm.x - normals[..., 0])[core].max() <= tol
    assert np.abs(sm.y - normals[..., 1])[core].max() <= tol
    if suffix == ".jpg":
        # Chroma bleeds into the flat border: measured 95.8 % of pixels agree (10-code test).
        assert ((sm.c > 0.5) == inside).mean() >= 0.95
    else:
        np.testing.assert_array_equal(sm.c > 0.5, inside)


def test_alpha_and_mask_give_the_object():
    normals, inside = sphere_normals()
    codes = encode(normals)
    alpha = np.where(inside, 255, 0).astype(np.uint8)
    alpha[:, :10] = 0
    sm = normalmap_to_shapemap(np.dstack([codes, alpha]))
    np.testing.assert_array_equal(sm.c, alpha / np.float32(255))
    sm = normalmap_to_shapemap(codes, mask=np.ones(inside.shape, bool))
    assert np.all(sm.c == 1)
    # A tiling texture (no flat border) is object everywhere.
    tiled = encode(np.dstack([np.full((8, 8), 0.6), np.zeros((8, 8)), np.full((8, 8), 0.8)]))
    assert np.all(normalmap_to_shapemap(tiled).c == 1)


def test_thickness_modes(tmp_path):
    normals, inside = sphere_normals()
    codes = encode(normals, 16)
    inflated = normalmap_to_shapemap(codes, thickness="inflate")
    np.testing.assert_allclose(inflated.d, inflate(inside), atol=1e-6)
    assert np.all(normalmap_to_shapemap(codes, thickness=0.25).d[inside] == 0.25)
    ramp = np.tile(np.linspace(0, 1, 96, dtype=np.float32), (96, 1))
    render.write_image(tmp_path / "d.png", ramp, bits=16)
    render.write_image(tmp_path / "n.png", codes / np.float32(65535), bits=16)
    assert main([str(tmp_path / "n.png"), "-o", str(tmp_path / "s.png"), "--thickness",
                 str(tmp_path / "d.png"), "--quiet"]) == 0
    d = render.read_shapemap(tmp_path / "s.png").d
    assert np.abs(d - ramp)[inside].max() <= 1 / 65535 + 1e-6


@pytest.mark.parametrize("stored, read", [("opengl", "directx"), ("directx", "opengl")])
def test_warns_when_the_map_looks_like_the_other_convention(stored, read, capsys, tmp_path):
    objs = [(scenes.placed(scenes.blob(subdivisions=3), scale=0.8, rotate=0.7), 1.0)]
    mask, normals = scenes.truth(objs, shape=(96, 96))
    normals[~mask] = (0, 0, 1)
    codes = encode(normals, directx=stored == "directx")
    with pytest.warns(NormalMapWarning, match=f"looks like the {stored} convention"):
        normalmap_to_shapemap(codes, convention=read)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        normalmap_to_shapemap(codes, convention=stored)  # the right one: silent
    render.write_image(tmp_path / "n.png", codes / np.float32(255))
    assert main([str(tmp_path / "n.png"), "-o", str(tmp_path / "s.png"), "--convention", read]) == 0
    assert f"warning: the map looks like the {stored} convention" in capsys.readouterr().err


def test_decode_uses_the_spec_zero_code():
    px = np.array([[[128, 128, 255], [255, 1, 128]]], np.uint8)
    np.testing.assert_array_equal(decode_normals(px)[0], [[0, 0, 1], [1, -1, 0]])


def _bad(tmp_path, capsys, args):
    out = tmp_path / "out.png"
    status = main([*args, "-o", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert status == 2
    assert not out.exists()
    assert err.count("\n") == 1 and err.startswith("normal2shapemap: error:") and "Traceback" not in err
    return err


def test_bad_input_not_unit_length(tmp_path, capsys):
    # A painted shape map (x, y = 0.8 of the sphere's, blue = the paper's thickness 0.5,
    # which decodes to z = 0) is no normal map: median length 0.57.
    normals, inside = sphere_normals()
    painted = normals.copy()
    painted[..., :2] *= 0.8
    painted[..., 2] = np.where(inside, 0.0, 1.0)
    render.write_image(tmp_path / "p.png", encode(painted) / np.float32(255))
    err = _bad(tmp_path, capsys, [str(tmp_path / "p.png")])
    assert "far from unit length" in err and "--w" in err
    out = tmp_path / "forced.png"
    assert main([str(tmp_path / "p.png"), "-o", str(out), "--allow-non-unit"]) == 0
    assert "warning: the vectors are far from unit length" in capsys.readouterr().err
    assert out.exists()


def test_bad_input_greyscale_size_unreadable_and_empty(tmp_path, capsys):
    render.write_image(tmp_path / "grey.png", np.full((16, 16), 0.5, np.float32))
    assert "channel" in _bad(tmp_path, capsys, [str(tmp_path / "grey.png")])
    normals, _ = sphere_normals()
    render.write_image(tmp_path / "n.png", encode(normals) / np.float32(255))
    render.write_image(tmp_path / "m.png", np.ones((10, 10), np.float32))
    assert "same size" in _bad(tmp_path, capsys, [str(tmp_path / "n.png"), "--mask",
                                                  str(tmp_path / "m.png")])
    (tmp_path / "broken.tga").write_bytes(b"\x00" * 7)
    _bad(tmp_path, capsys, [str(tmp_path / "broken.tga")])
    flat = encode(np.broadcast_to([0.0, 0.0, 1.0], (16, 16, 3)).copy())
    render.write_image(tmp_path / "flat.png", flat / np.float32(255))
    assert "no object" in _bad(tmp_path, capsys, [str(tmp_path / "flat.png")])
