"""shapemaps' renderer: the shape-map format and the compositing equation.

See ``docs/format.md`` for the contract: coordinates, encoding, the
compositing equation and Fresnel. The commands that use it live in
:mod:`shapemaps.tools`.
"""

from ._blend import BLEND_MODES, blend, blend_function
from ._backmap import (BackMap, as_back_map, back_map_from_shapemap, back_map_path, decode_back_map,
                       encode_back_map, read_back_map, write_back_map)
from ._color import linear_to_srgb, srgb_to_linear
from ._composite import DEFAULTS, REFLECTION_MODES, Compositor, composite, resolve_params
from ._data import DEFAULT_BACKGROUND, DEFAULT_ENVIRONMENT, default_background, default_environment
from ._dtype import as_float32, as_level, as_plane, check_image
from ._errors import ShapemapError
from ._format import (
    ShapeMap,
    as_shapemap,
    decode_image,
    decode_shapemap,
    encode_image,
    encode_shapemap,
    image_bits,
    read_image,
    read_shapemap,
    write_image,
    write_shapemap,
)
from ._imageio import (
    DEFAULT_MAX_PIXELS,
    MAX_PIXELS_ENV,
    ImageInfo,
    check_size,
    max_pixels,
    pixel_limit,
    probe_image,
)
from ._fresnel import FRESNEL_HI, FRESNEL_LO, FRESNEL_T_CHOICES, fresnel_weight, parse_curve
from ._heights import field_curl, field_slopes, height_from_field
from ._shadows import ambient_occlusion, background_shadow, light_visibility, relief_height
from ._io import atomic_path, check_output_path
from ._lights import (LIGHT_KEYS, LIGHT_KINDS, LIGHT_SYNTAX, MAX_LIGHTS, MOCK3D_LIGHT_KEYS, MOCK3D_MAX_LIGHTS, Light,
                      Mock3DLight, as_lights)
from ._mock3d import (MOCK3D_IMAGES, MOCK3D_RANGES, MOCK3D_UNIFORMS, Mock3DSettings, Mock3DWarning,
                      mock3d_compositor, mock3d_settings)
from ._mock3d_scene import Mock3DScene, mock3d_to_native
from ._pyramid import BlurPyramid
from ._sample import EDGE_MODES
from ._snell import BACK_MODES, OPTICS_MODES
from . import _validate as validate
from ._scene import Layer, Scene, gloss_from_map, load_scene, render_scene

__all__ = [
    "BACK_MODES",
    "BLEND_MODES",
    "blend",
    "blend_function",
    "BackMap",
    "as_back_map",
    "back_map_from_shapemap",
    "back_map_path",
    "decode_back_map",
    "encode_back_map",
    "read_back_map",
    "write_back_map",
    "BlurPyramid",
    "DEFAULT_MAX_PIXELS",
    "ImageInfo",
    "MAX_PIXELS_ENV",
    "check_size",
    "max_pixels",
    "pixel_limit",
    "probe_image",
    "Compositor",
    "DEFAULTS",
    "DEFAULT_BACKGROUND",
    "DEFAULT_ENVIRONMENT",
    "EDGE_MODES",
    "FRESNEL_T_CHOICES",
    "REFLECTION_MODES",
    "FRESNEL_HI",
    "FRESNEL_LO",
    "LIGHT_KEYS",
    "LIGHT_KINDS",
    "LIGHT_SYNTAX",
    "Layer",
    "Light",
    "MAX_LIGHTS",
    "MOCK3D_IMAGES",
    "MOCK3D_LIGHT_KEYS",
    "MOCK3D_MAX_LIGHTS",
    "MOCK3D_RANGES",
    "MOCK3D_UNIFORMS",
    "Mock3DLight",
    "Mock3DScene",
    "Mock3DSettings",
    "Mock3DWarning",
    "mock3d_compositor",
    "mock3d_settings",
    "mock3d_to_native",
    "OPTICS_MODES",
    "Scene",
    "gloss_from_map",
    "load_scene",
    "render_scene",
    "composite",
    "default_background",
    "default_environment",
    "ambient_occlusion",
    "background_shadow",
    "field_curl",
    "field_slopes",
    "fresnel_weight",
    "height_from_field",
    "light_visibility",
    "relief_height",
    "linear_to_srgb",
    "parse_curve",
    "resolve_params",
    "srgb_to_linear",
    "validate",
    "ShapeMap",
    "ShapemapError",
    "as_float32",
    "as_lights",
    "as_level",
    "as_plane",
    "as_shapemap",
    "atomic_path",
    "check_image",
    "check_output_path",
    "decode_image",
    "decode_shapemap",
    "encode_image",
    "encode_shapemap",
    "image_bits",
    "read_image",
    "read_shapemap",
    "write_image",
    "write_shapemap",
]
