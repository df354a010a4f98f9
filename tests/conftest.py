"""Test-wide set-up: the package is imported by its one installed name.

``python -m pytest`` puts the repository root on ``sys.path``, where the
folders ``render/``, ``authoring/``, ``studio/`` and ``tools/`` would import as
top-level packages that no user has. Dropping it makes a stray
``import render`` fail here as it would after ``pip install``.
"""

import os
import sys
from pathlib import Path

_ROOT = Path(__file__).resolve().parents[1]
sys.path[:] = [p for p in sys.path if Path(os.path.abspath(p or os.curdir)) != _ROOT]
