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

_SWEEPABLE = tuple(k for k, v in DEFAULTS.items() if isinstance(v, float) or k == "ior")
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
            write_image(output / f"frame_{i:04d}.png", frame, bits=bits)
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
