"""The one compiled part: the renderer's per-pixel passes (render/_kernels.c).

Everything else is in pyproject.toml. The extension is optional: where it cannot
be built (no C compiler), the renderer makes the same passes with OpenCV, to the
same values but where a position rounds onto the next 1/32-pixel step of remap's
grid (tests/test_kernels.py), only slower.
"""

from setuptools import Extension, setup

setup(ext_modules=[Extension("shapemaps.render._kernels", ["render/_kernels.c"],
                             extra_compile_args=["-O3"], optional=True)])
