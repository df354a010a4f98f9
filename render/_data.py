"""The images shipped inside the package, for defaults and previews.

background.png is scikit-image's ``rocket`` (SpaceX, public domain);
environment.png is its ``coffee`` (Rachel Michetti, CC0), mirrored 2×2 so it
tiles without seams, at half size.
"""

from pathlib import Path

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
    """The shipped tileable environment, (400, 600, 3) float32 in [0, 1]."""
    return read_image(DEFAULT_ENVIRONMENT)
