"""Test-wide set-up.

The package is imported by its one installed name: ``python -m pytest`` puts
the repository root on ``sys.path``, where the folders ``render/``,
``authoring/``, ``studio/`` and ``tools/`` would import as top-level packages
that no user has. Dropping it makes a stray ``import render`` fail here as it
would after ``pip install``.

Tests that need a system program carry a marker (``browser``, ``gl``,
``krita``). On a developer's machine without it they skip, naming the command
that installs it; under ``CI=true`` nothing skips (CI installs them all with
``scripts/install-system-deps.sh``), so a missing component fails loudly.
"""

import ctypes.util
import os
import shutil
import sys
from pathlib import Path

import pytest

_ROOT = Path(__file__).resolve().parents[1]
sys.path[:] = [p for p in sys.path if Path(os.path.abspath(p or os.curdir)) != _ROOT]

from shapemaps.studio._chromium import chromium_path  # noqa: E402 - after the path fix above; tests import it

IN_CI = os.environ.get("CI", "").lower() in ("1", "true", "yes")
_APT = "bash scripts/install-system-deps.sh (or: sudo apt-get install {})"


def _has_gl():
    return ctypes.util.find_library("EGL") is not None


def _has_krita():
    # kritarunner's scripts import PyQt5 from Debian's python3-pyqt5
    return (all(shutil.which(p) for p in ("krita", "kritarunner", "xvfb-run", "xauth"))
            and Path("/usr/lib/python3/dist-packages/PyQt5").is_dir())


#: marker -> (is it there?, what installs it)
REQUIREMENTS = {
    "browser": (lambda: chromium_path() is not None,
                "Chromium: " + _APT.format("chromium") + ", or set SHAPEMAPS_CHROMIUM to a Chromium binary"),
    "gl": (_has_gl, "Mesa's offscreen OpenGL (EGL): " + _APT.format("libegl1 libegl-mesa0 libgl1-mesa-dri")),
    "krita": (_has_krita, "Krita under Xvfb: " + _APT.format("krita xvfb xauth python3-pyqt5")),
    "compiled": (lambda: __import__("shapemaps.render._compiled").render._compiled.AVAILABLE,
                 "the renderer's compiled passes (setup.py): a C compiler and Python's headers "
                 "(sudo apt-get install gcc python3-dev), then pip install -e . again"),
}


def pytest_configure(config):
    for name, (_, what) in REQUIREMENTS.items():
        config.addinivalue_line("markers", f"{name}: needs {what.split(':')[0]}")


def pytest_collection_modifyitems(config, items):
    if IN_CI:
        return  # CI installs every component: a missing one must fail, not skip
    missing = {name: what for name, (present, what) in REQUIREMENTS.items() if not present()}
    for item in items:
        for name, what in missing.items():
            if item.get_closest_marker(name):
                item.add_marker(pytest.mark.skip(reason=f"needs {what}"))
