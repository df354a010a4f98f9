"""shapemaps' renderer: the shape-map format and the compositing equation.

See ``SPEC.md`` (shipped beside the paper) for the contract: coordinates,
encoding, the compositing equation and Fresnel.
"""

from ._dtype import as_float32, check_image
from ._errors import ShapemapError
from ._format import (
    ShapeMap,
    as_shapemap,
    decode_shapemap,
    encode_shapemap,
    image_bits,
    read_image,
    read_shapemap,
    write_image,
    write_shapemap,
)
from ._io import atomic_path, check_output_path

__all__ = [
    "ShapeMap",
    "ShapemapError",
    "as_float32",
    "as_shapemap",
    "atomic_path",
    "check_image",
    "check_output_path",
    "decode_shapemap",
    "encode_shapemap",
    "image_bits",
    "read_image",
    "read_shapemap",
    "write_image",
    "write_shapemap",
]
