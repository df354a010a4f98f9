"""A plain composite imports only what it uses (issue 14: `shapecomp` as a process).

scipy.sparse alone took ~120 ms of a `shapecomp` call's ~0.3 s of imports
(`python -X importtime -m shapemaps.tools.shapecomp --help`, 15 Dec 2026); the
producers' and extras' libraries are imported by the functions that need them.
"""

import subprocess
import sys

#: Not needed to composite a PNG over a PNG and write a PNG.
HEAVY = ("scipy.sparse", "scipy.ndimage", "skimage", "trimesh", "pyamg", "tqdm", "OpenEXR", "embreex",
         "pyrender", "svgelements", "tifffile", "imageio", "psd_tools")


def test_a_plain_composite_imports_nothing_heavy(tmp_path):
    code = f"""
import sys
import numpy as np
import shapemaps.render as render
from shapemaps.tools import shapecomp
sm = np.zeros((16, 16, 4), np.float32); sm[4:12, 4:12] = (0.3, -0.2, 0.8, 1)
render.write_shapemap({str(tmp_path / 'shape.png')!r}, sm)
render.write_image({str(tmp_path / 'bg.png')!r}, np.full((24, 24, 3), 0.5, np.float32))
assert shapecomp.main([{str(tmp_path / 'shape.png')!r}, "-b", {str(tmp_path / 'bg.png')!r}, "-q",
                       "-o", {str(tmp_path / 'out.png')!r}]) == 0
print(" ".join(m for m in {HEAVY!r} if m in sys.modules))
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=tmp_path)
    assert out.stdout.split() == []
    assert (tmp_path / "out.png").exists()
