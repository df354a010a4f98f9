"""One import name on install (issue 21): the wheel holds `shapemaps` only, and
lives beside an unrelated package called `render`."""

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _run(*cmd, **kw):
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=600, **kw)
    assert res.returncode == 0, f"{' '.join(map(str, cmd))}\n{res.stdout}\n{res.stderr}"
    return res.stdout


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    out = tmp_path_factory.mktemp("wheel")
    _run(sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
         "-w", str(out), str(ROOT))
    (path,) = out.glob("shapemaps-*.whl")
    return path


def test_wheel_has_one_top_level_name(wheel):
    with zipfile.ZipFile(wheel) as zf:
        names = zf.namelist()
    top = {n.split("/")[0] for n in names if not n.split("/")[0].endswith((".dist-info", ".data"))}
    assert top == {"shapemaps"}
    for member in ("shapemaps/render/_composite.py", "shapemaps/render/data/environment.png",
                   "shapemaps/authoring/sketch/_solve.py", "shapemaps/studio/static/app.js",
                   "shapemaps/tools/shapecomp.py"):
        assert member in names
    entry_points = zipfile.ZipFile(wheel).read(
        next(n for n in names if n.endswith(".dist-info/entry_points.txt"))).decode()
    assert "shapecomp = shapemaps.tools.shapecomp:main" in entry_points


def test_wheel_installs_beside_a_package_named_render(wheel, tmp_path):
    venv = tmp_path / "venv"
    _run(sys.executable, "-m", "venv", "--without-pip", str(venv))
    py = venv / "bin" / "python"
    site = Path(_run(py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])").strip())
    # The dependencies come from this interpreter's site-packages, added as plain
    # paths (their .pth files, the editable install's among them, are not run);
    # the venv's own site-packages, searched first, hold the wheel and `render`.
    deps = [p for p in sys.path if p.endswith(("site-packages", "dist-packages"))]
    (site / "_deps.pth").write_text("\n".join(deps) + "\n")
    other = tmp_path / "other"
    (other / "render").mkdir(parents=True)
    (other / "render" / "__init__.py").write_text("WHO = 'somebody else'\n")
    (other / "pyproject.toml").write_text(
        '[build-system]\nrequires = ["setuptools"]\nbuild-backend = "setuptools.build_meta"\n'
        '[project]\nname = "render"\nversion = "1.0"\n[tool.setuptools]\npackages = ["render"]\n')
    for target in (other, wheel):
        _run(sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation",
             "--target", str(site), str(target))
    code = ("import render, shapemaps.render as r, shapemaps.tools.shapecomp as sc, sys; "
            "assert render.WHO == 'somebody else'; "
            "assert r.ShapeMap.__module__ == 'shapemaps.render._format'; "
            "assert sys.prefix in r.__file__, r.__file__; print(sc.main(['--help']) if False else 'ok')")
    assert _run(py, "-c", code, cwd=tmp_path).strip() == "ok"
    helped = _run(py, "-m", "shapemaps.tools.shapecomp", "--help", cwd=tmp_path)
    assert "usage: shapecomp" in helped


def test_editable_install_exposes_only_shapemaps(tmp_path):
    code = ("import importlib.util as u, shapemaps.render, shapemaps.tools, shapemaps.studio, "
            "shapemaps.authoring; print([n for n in ('render', 'authoring', 'studio', 'tools') "
            "if u.find_spec(n) is not None])")
    assert _run(sys.executable, "-c", code, cwd=tmp_path).strip() == "[]"


@pytest.mark.compiled
def test_wheel_holds_the_compiled_passes(wheel):
    """setup.py builds render/_kernels.c into the wheel (where a C compiler is: the marker),
    and the wheel's extension answers the loader's interface version."""
    import ctypes

    from shapemaps.render import _compiled

    with zipfile.ZipFile(wheel) as zf:
        (so,) = [n for n in zf.namelist() if n.startswith("shapemaps/render/_kernels.") and n.endswith(".so")]
        data = zf.read(so)
    path = Path(wheel).parent / Path(so).name
    path.write_bytes(data)
    assert ctypes.CDLL(str(path)).kernels_abi() == _compiled.ABI
