"""The `shapeinfo` command (issue 13): convention guess, JSON, pictures, bad input, batches."""

import json

import numpy as np
import pytest

from shapemaps.tools.shapeinfo import main

KEYS = {"file", "width", "height", "bits", "coverage_pixels", "coverage_area", "coverage_fraction", "length_min",
        "length_max", "length_histogram", "beyond_unit_fraction", "thickness_min", "thickness_max", "convention",
        "curl_rms", "curl_max", "unexplained_area", "unexplained_energy", "height_max_px", "w"}


def sphere(n=64, *, flip_y=False, rotate=False):
    yy, xx = np.mgrid[0:n, 0:n].astype(np.float32)
    u, v = (xx + 0.5 - n / 2) / (n / 2), (n / 2 - yy - 0.5) / (n / 2)
    inside = u * u + v * v < 1
    sm = np.zeros((n, n, 4), np.float32)
    sm[..., 0], sm[..., 1] = (v, -u) if rotate else (u, -v if flip_y else v)
    sm[..., 2] = np.sqrt(np.maximum(0, 1 - u * u - v * v))
    sm[..., 3] = inside
    sm[~inside, :2] = 0
    return sm


def run_json(capsys, path, *extra):
    assert main([str(path), "--json", *extra]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("flip, expected", [(False, "opengl"), (True, "directx")])
def test_convention_guess(tmp_path, capsys, flip, expected):
    path = tmp_path / "s.npy"
    np.save(path, sphere(flip_y=flip))
    report = run_json(capsys, path)
    assert report["convention"] == expected
    assert set(report) == KEYS
    assert report["width"] == report["height"] == 64
    assert report["beyond_unit_fraction"] == 0
    assert sum(report["length_histogram"].values()) == report["coverage_pixels"]


def test_integrability_of_a_sphere_and_a_rotation(tmp_path, capsys):
    np.save(tmp_path / "s.npy", sphere())
    np.save(tmp_path / "r.npy", sphere(rotate=True))
    s = run_json(capsys, tmp_path / "s.npy")
    r = run_json(capsys, tmp_path / "r.npy")
    assert s["curl_rms"] < 0.01 and s["unexplained_area"] < 0.01  # measured 1e-6, 0
    assert r["curl_rms"] > 1.5 and r["unexplained_area"] > 0.9  # measured 2.3, 0.99
    assert r["convention"] == "undetermined"


def test_table_and_pictures(tmp_path, capsys):
    np.save(tmp_path / "s.npy", sphere())
    assert main([str(tmp_path / "s.npy"), "--curl", str(tmp_path / "c.png"), "--height", str(tmp_path / "h.png")]) == 0
    out = capsys.readouterr().out
    assert "convention" in out and "OpenGL" in out and "curl" in out
    from shapemaps.render import read_image

    assert read_image(tmp_path / "c.png").shape[:2][1] == 64
    assert read_image(tmp_path / "h.png").shape[0] > 64  # the legend is below


def test_bad_input_is_one_line_and_status_2(tmp_path, capsys):
    bad = tmp_path / "bad.png"
    bad.write_text("not an image")
    assert main([str(bad), "--curl", str(tmp_path / "c.png")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("shapeinfo: error:")
    assert not (tmp_path / "c.png").exists()
    assert main([str(tmp_path / "missing.png")]) == 2
    assert main([str(bad), "--curl-range", "-1"]) == 2


def test_batch(tmp_path, capsys):
    for name in ("a", "b"):
        np.save(tmp_path / f"{name}.npy", sphere(flip_y=name == "b"))
    reports = run_json(capsys, tmp_path / "*.npy")
    assert [r["convention"] for r in reports] == ["opengl", "directx"]
    assert main([str(tmp_path / "a.npy"), str(tmp_path / "b.npy"), "-o", str(tmp_path / "info"),
                 "--curl", str(tmp_path / "curl")]) == 0
    written = json.loads((tmp_path / "info" / "b_info.json").read_text())
    assert written["convention"] == "directx"
    assert (tmp_path / "curl" / "a_curl.png").is_file()


def test_studio_curl_view():
    from pathlib import Path

    import shapemaps.render as render
    from shapemaps.studio._views import VIEWS, false_colour

    assert "curl" in VIEWS  # beside the composite and the other false-colour views
    samples = Path(__file__).resolve().parents[1] / "samples"
    bg = np.full((300, 300, 3), 0.5, np.float32)
    params = render.resolve_params({"at": (20, 20)})
    ranges = {}
    for name in ("sphere", "impossible"):
        sm = render.read_shapemap(samples / name / "shape.png")
        image, ranges[name] = false_colour("curl", sm, bg, params)
        assert image.shape == (300, 300, 3)
    assert ranges["sphere"] == (-0.05, 0.05)  # the floor: its curl is all but zero
    assert ranges["impossible"][1] > 2  # measured 2.66
