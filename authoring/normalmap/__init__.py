"""Shape maps from ordinary tangent-space normal maps (Blender, Substance, engines).

See ``docs/normal2shapemap.md``. The entry point is :func:`normalmap_to_shapemap`.
"""

from ._normalmap import (
    NormalMapWarning,
    background_mask,
    check_unit_length,
    decode_normals,
    normalmap_to_shapemap,
)

__all__ = [
    "NormalMapWarning",
    "background_mask",
    "check_unit_length",
    "decode_normals",
    "normalmap_to_shapemap",
]
