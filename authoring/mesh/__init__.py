"""Shape maps from 3D meshes: view-space normals and ray-traversed thickness.

The main entry point is :func:`mesh_to_shapemap`; ``mesh2shapemap`` is its
command line. Backends: 'embree' (default, ``embreex``), 'triangle'
(trimesh's pure-Python rays) and 'raster' (OpenGL offscreen via EGL).
"""

from ._core import BACKENDS, THICKNESS_MODES, MeshRepairWarning, MeshReport, mesh_to_shapemap
from ._hits import inside_length
from ._load import load_mesh
from ._view import VIEWS, image_extent, view_rotation

__all__ = [
    "BACKENDS",
    "THICKNESS_MODES",
    "VIEWS",
    "MeshRepairWarning",
    "MeshReport",
    "available_backends",
    "image_extent",
    "inside_length",
    "load_mesh",
    "mesh_to_shapemap",
    "view_rotation",
]


def available_backends():
    """The backends that import on this machine (the raster one also needs EGL).

    Examples
    --------
    >>> "embree" in available_backends()
    True
    """
    out = []
    try:
        import embreex  # noqa: F401
        out.append("embree")
    except ImportError:
        pass
    try:
        import rtree  # noqa: F401
        out.append("triangle")
    except ImportError:
        pass
    from ._raster import raster_available

    if raster_available():
        out.append("raster")
    return out
