"""Shape maps from photographs lit by a red and a green half-space light.

See ``docs/photo2shapemap.md``. The entry point is :func:`photo_to_shapemap`;
the mask, levels and thickness steps are public so they can be used alone.
"""

from ._mask import (
    border_is_flat,
    chroma_key_mask,
    clean_plate_mask,
    feather_coverage,
    grabcut_mask,
    object_mask,
)
from ._lighting import MaskUncertainWarning, MaskUncertainty, lighting_consistent
from ._photo import (
    apply_levels,
    auto_denoise,
    check_colour_photo,
    denoise_channels,
    dome_thickness,
    estimate_noise,
    photo_to_shapemap,
    srgb_to_linear,
)
from ._io import read_codes
from ._rim import smooth_rim

__all__ = [
    "MaskUncertainWarning",
    "MaskUncertainty",
    "apply_levels",
    "auto_denoise",
    "border_is_flat",
    "check_colour_photo",
    "chroma_key_mask",
    "clean_plate_mask",
    "denoise_channels",
    "dome_thickness",
    "estimate_noise",
    "feather_coverage",
    "grabcut_mask",
    "lighting_consistent",
    "object_mask",
    "photo_to_shapemap",
    "read_codes",
    "smooth_rim",
    "srgb_to_linear",
]
