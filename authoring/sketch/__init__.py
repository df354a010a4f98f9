"""Shape maps from sketched outlines (Lumo, Johnston 2002).

At a silhouette the normal lies in the image plane and points outwards;
inside, the normal's (x, y) is the harmonic interpolation of its boundary
values, and the thickness comes from inflating the region (Poisson).
"""

from ._inflate import inflate

__all__ = ["inflate"]
