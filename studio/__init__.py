"""shapestudio: a live compositing page in the browser, on top of :mod:`render`.

The page shows what :class:`render.Compositor` computes; the browser only
draws the pixels it receives. See ``docs/shapestudio.md``.
"""

from ._inputs import SLOTS, Input, decode_raw, load_input
from ._server import StudioServer, serve_in_thread
from ._session import Studio, params_from_json, studio_from_files
from ._views import COLORMAPS, VIEWS, false_colour

__all__ = [
    "COLORMAPS",
    "Input",
    "SLOTS",
    "Studio",
    "StudioServer",
    "VIEWS",
    "decode_raw",
    "false_colour",
    "load_input",
    "params_from_json",
    "serve_in_thread",
    "studio_from_files",
]
