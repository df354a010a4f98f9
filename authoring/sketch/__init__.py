"""Shape maps from sketched outlines (Lumo, Johnston 2002).

At a silhouette the normal lies in the image plane and points outwards;
inside, the normal's (x, y) is the harmonic interpolation of its boundary
values, and the thickness comes from inflating the region (Poisson).
Boundaries are sub-pixel (the 0.5 level of a lightly smoothed coverage) and
the sparse systems are solved by algebraic multigrid (pyamg).
"""

from ._inflate import inflate
from ._normals import harmonic_normals
from ._shapemap import sketch_to_shapemap
from ._sketch import Sketch, ink_coverage, read_creases, read_sketch, sketch_from_image

__all__ = [
    "Sketch",
    "harmonic_normals",
    "inflate",
    "ink_coverage",
    "read_creases",
    "read_sketch",
    "sketch_from_image",
    "sketch_to_shapemap",
]
