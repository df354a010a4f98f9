"""A quick look at a shape map: rendered over the shipped background."""

import cv2
import numpy as np

import render


def preview(shape):
    """Composite `shape` over render's default background and environment.

    The background is resized to the shape map's size so the layer fills it.

    Parameters
    ----------
    shape : render.ShapeMap

    Returns
    -------
    image : (H, W, 3) float32 in [0, 1]
    """
    h, w = shape.shape
    background = np.asarray(render.default_background(), np.float32)
    background = cv2.resize(background, (w, h), interpolation=cv2.INTER_AREA)
    return render.composite(shape, background, render.default_environment())
