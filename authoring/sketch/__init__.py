"""Shape maps from sketched outlines (Lumo, Johnston 2002).

At a silhouette the normal lies in the image plane and points outwards;
inside, the normal's (x, y) is the harmonic interpolation of its boundary
values, and the thickness comes from inflating the region (Poisson).
Boundaries are sub-pixel (the 0.5 level of a lightly smoothed coverage) and
the sparse systems are solved by multigrid (geometric on top, pyamg's
Ruge–Stüben AMG at the bottom).

The names below load their modules (scipy, pyamg…) on first use, so that
importing the package, and a CLI's ``--help``, stay quick.
"""

import importlib

_EXPORTS = {
    "Sketch": "._sketch",
    "harmonic_normals": "._normals",
    "inflate": "._inflate",
    "ink_coverage": "._sketch",
    "read_creases": "._sketch",
    "read_sketch": "._sketch",
    "sketch_from_image": "._sketch",
    "sketch_to_shapemap": "._shapemap",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name], __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return __all__
