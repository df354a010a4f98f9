"""Making shape maps: from meshes, photographs, sketches and normal maps.

Every producer returns a :class:`render.ShapeMap` (float32 (H, W, 4): x, y,
d, c), the format ``render`` defines; ``render`` knows nothing of this package.
"""
