"""The images shipped inside the package, for defaults and previews.

background.png is scikit-image's ``rocket`` (SpaceX, public domain);
environment.png is a photographer's studio painted for glass by
``samples/make_environment.py`` (a dark backdrop, two softboxes, a warm floor
glow; it tiles without seams).
"""

from pathlib import Path

import numpy as np

from ._format import read_image

DATA_DIR = Path(__file__).parent / "data"
DEFAULT_BACKGROUND = DATA_DIR / "background.png"
DEFAULT_ENVIRONMENT = DATA_DIR / "environment.png"


def default_background():
    """The shipped background photograph, (427, 640, 3) float32 in [0, 1].

    Examples
    --------
    >>> default_background().shape
    (427, 640, 3)
    """
    return read_image(DEFAULT_BACKGROUND)


def default_environment():
    """The shipped tileable environment (a painted studio), (400, 600, 3) float32 in [0, 1].

    Examples
    --------
    >>> env = default_environment()
    >>> env.shape, float(env.max()) > 0.9, float(np.median(env)) < 0.2   # bright windows, dark room
    ((400, 600, 3), True, True)
    """
    return read_image(DEFAULT_ENVIRONMENT)
