"""Parameter sweeps (the paper's "dynamic version") written as frames, GIF or MP4."""

import re
from pathlib import Path

import numpy as np

from ..render._composite import DEFAULTS
from ..render._errors import ShapemapError
from ..render._format import write_image
from ..render._io import atomic_path
from ..render import _validate as V
from .clitools import require

#: Sweeps of light 0 (docs/format.md §8): its position (composite pixels), height, or angle about the layer centre.
LIGHT_SWEEPS = ("light_x", "light_y", "light_height", "light_angle")
_SWEEPABLE = tuple(k for k, v in DEFAULTS.items() if isinstance(v, float) or k == "ior") + LIGHT_SWEEPS
_SWEEP = re.compile(r"^\s*([a-z_-]+)\s*=\s*([^:]+):([^:]+):(\d+)\s*$")
MOVIE_SUFFIXES = (".gif", ".mp4")
#: Most frames a sweep may have (checked before anything is allocated).
MAX_FRAMES = 10000
#: Highest frame rate of a swept movie.
MAX_FPS = 1000.0


def parse_sweep(text):
    """Parse ``'NAME=START:STOP:COUNT'`` into (name, values).

    Values run from START to STOP inclusive; NAME is any numeric parameter of
    :func:`render.composite` (dashes or underscores).

    Examples
    --------
    >>> parse_sweep("a=-1:1:5")
    ('a', array([-1. , -0.5,  0. ,  0.5,  1. ]))
    """
    m = _SWEEP.match(text)
    if not m:
        raise ShapemapError(f"a sweep looks like NAME=START:STOP:COUNT (e.g. a=-1:1:24); got {text!r}")
    name = m.group(1).replace("-", "_")
    if name not in _SWEEPABLE:
        raise ShapemapError(f"cannot sweep {name!r}; numeric parameters are {', '.join(_SWEEPABLE)}")
    start = V.number(m.group(2).strip(), f"--sweep {name}'s START")
    stop = V.number(m.group(3).strip(), f"--sweep {name}'s STOP")
    count = V.integer(m.group(4), "--sweep's COUNT", lo=1, hi=MAX_FRAMES)
    return name, np.linspace(start, stop, count)


def swept_lights(lights, name, value, comp, *, at=(0, 0)):
    """The lights with light 0 moved for one frame of a light sweep (:data:`LIGHT_SWEEPS`).

    ``light_x``/``light_y`` set a point light's column/row (composite pixels)
    or a directional light's direction x/y; ``light_height`` its height (or
    direction z); ``light_angle`` turns it by `value` degrees about the
    centre of the layer placed at `at` (a directional light about the view
    axis), counter-clockwise as seen, keeping its distance.

    Examples
    --------
    >>> import numpy as np
    >>> from shapemaps.render import Compositor
    >>> comp = Compositor(np.zeros((10, 10, 4), np.float32), np.zeros((10, 10, 3), np.float32))
    >>> swept_lights(["point:9.5,4.5"], "light_angle", 90, comp)[0].at   # centre (4.5, 4.5): to the top
    (4.5, -0.5)
    """
    from dataclasses import replace

    from ..render._lights import as_lights

    lights = as_lights(lights)
    if not lights:
        raise ShapemapError(f"--sweep {name} needs a --light to move")
    first = lights[0]
    if name == "light_angle":
        t = np.radians(value)
        cos, sin = float(np.cos(t)), float(np.sin(t))
        if first.kind == "point":
            h, w = comp.shape.shape
            cx, cy = at[0] + w / 2 - 0.5, at[1] + h / 2 - 0.5
            dx, dy = first.at[0] - cx, cy - first.at[1]  # y up, so the turn reads counter-clockwise
            moved = replace(first, at=(round(cx + cos * dx - sin * dy, 9), round(cy - (sin * dx + cos * dy), 9)))
        else:
            x, y, z = first.direction
            moved = replace(first, direction=(cos * x - sin * y, sin * x + cos * y, z))
    elif first.kind == "point":
        col, row = first.at
        moved = {"light_x": lambda: replace(first, at=(value, row)),
                 "light_y": lambda: replace(first, at=(col, value)),
                 "light_height": lambda: replace(first, height=value)}[name]()
    else:
        d = list(first.direction)
        d[{"light_x": 0, "light_y": 1, "light_height": 2}[name]] = value
        moved = replace(first, direction=tuple(d))
    return (moved, *lights[1:])


def frame_name(i):
    """The file name of frame `i` in a folder of frames: ``frame_0000.png`` ...

    >>> frame_name(12)
    'frame_0012.png'
    """
    return f"frame_{i:04d}.png"


def write_sequence(frames, output, *, fps=24, bits=8, count=None):
    """Write an iterable of float (H, W, 3) frames as a GIF, an MP4 or a folder of PNGs.

    Parameters
    ----------
    frames : iterable of (H, W, 3) float32 in [0, 1]
    output : path
        ``*.gif`` or ``*.mp4`` for a movie; anything else is a folder (made if
        missing) that receives ``frame_0000.png`` …
    fps : float
    bits : {8, 16}
        Depth of PNG frames (movies are 8-bit).

    Notes
    -----
    A movie is written to a temporary file and renamed when complete.
    """
    output = Path(output)
    fps = V.number(fps, "`fps`", lo=0, hi=MAX_FPS, lo_open=True)
    suffix = output.suffix.lower()
    if suffix not in MOVIE_SUFFIXES:
        if output.suffix:
            raise ShapemapError(f"{output}: a sweep writes .gif, .mp4 or a folder of frames")
        output.mkdir(parents=True, exist_ok=True)
        for i, frame in enumerate(frames):
            write_image(output / frame_name(i), frame, bits=bits)
        return
    import imageio.v2 as imageio

    with atomic_path(output) as tmp:
        if suffix == ".gif":
            writer = imageio.get_writer(tmp, mode="I", duration=1000 / fps, loop=0)
        else:
            require("imageio_ffmpeg", "video")
            writer = imageio.get_writer(tmp, fps=fps, codec="libx264", macro_block_size=2,
                                        ffmpeg_log_level="error", pixelformat="yuv420p")
        with writer:
            for frame in frames:
                frame8 = np.rint(np.clip(frame, 0, 1) * 255).astype(np.uint8)
                if suffix == ".mp4" and (frame8.shape[0] % 2 or frame8.shape[1] % 2):
                    frame8 = frame8[: frame8.shape[0] // 2 * 2, : frame8.shape[1] // 2 * 2]
                writer.append_data(frame8)
