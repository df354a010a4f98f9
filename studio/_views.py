"""False-colour views of a shape map, placed where the layer lies on the background.

Each view maps one per-pixel quantity through a colour map; pixels the layer
does not cover (c = 0, or outside the layer) show the background dimmed to grey.
The Fresnel weight f is not recomputed here: it is the renderer's own
``fresnel`` pass (:meth:`render.Compositor.render_passes`).
"""

import numpy as np

from .. import render

#: Colour maps as stops (position in [0, 1], '#rrggbb'); the page draws legends from them.
COLORMAPS = {
    # Moreland's cool-warm diverging map (end points and centre)
    "diverging": [(0.0, "#3b4cc0"), (0.25, "#8db0fe"), (0.5, "#dddddd"), (0.75, "#f49a7b"), (1.0, "#b40426")],
    # viridis, sampled at five points
    "sequential": [(0.0, "#440154"), (0.25, "#3b528b"), (0.5, "#21918c"), (0.75, "#5ec962"), (1.0, "#fde725")],
    "grey": [(0.0, "#000000"), (1.0, "#ffffff")],
}

#: name -> (label, colour map, unit); ranges are fixed except the offset's (0 to its maximum)
#: and the curl's (symmetric, :func:`symmetric_range`).
VIEWS = {
    "composite": ("composite", None, ""),
    "lights": ("lights only (the bright weight T over black)", None, ""),
    "x": ("x (normal, rightwards)", "diverging", ""),
    "y": ("y (normal, upwards)", "diverging", ""),
    "d": ("thickness d", "sequential", ""),
    "coverage": ("coverage c", "grey", ""),
    "f": ("Fresnel weight f", "sequential", ""),
    "offset": ("refraction offset |a·d·s·m·(x, y)|", "sequential", "px"),
    "curl": ("curl of the field (0: a real surface)", "diverging", "/ shorter side"),
}
_FIXED_RANGES = {"x": (-1.0, 1.0), "y": (-1.0, 1.0), "d": (0.0, 1.0), "coverage": (0.0, 1.0), "f": (0.0, 1.0)}


def colormap_lut(name, size=256):
    """The colour map `name` as a (size, 3) float32 table in [0, 1].

    Examples
    --------
    >>> colormap_lut("grey", 3)[1]
    array([0.5, 0.5, 0.5], dtype=float32)
    """
    stops = COLORMAPS[name]
    pos = np.array([p for p, _ in stops])
    rgb = np.array([[int(h[i:i + 2], 16) / 255 for i in (1, 3, 5)] for _, h in stops])
    t = np.linspace(0, 1, size)
    return np.stack([np.interp(t, pos, rgb[:, k]) for k in range(3)], axis=1).astype(np.float32)


def symmetric_range(values, floor=0.05):
    """(−R, R) with R the 99th percentile of |values| (at least `floor`): a diverging map's range.

    Examples
    --------
    >>> symmetric_range(np.array([0.0, 0.01]))
    (-0.05, 0.05)
    """
    top = float(np.percentile(np.abs(values), 99)) if np.size(values) else 0.0
    top = max(top, floor)
    return -top, top


def colorize(values, lo, hi, cmap):
    """Map float `values` through colour map `cmap` over [lo, hi] (clipped); (…, 3) float32."""
    lut = colormap_lut(cmap)
    span = hi - lo if hi > lo else 1.0
    idx = np.rint(np.clip((values - lo) / span, 0, 1) * (len(lut) - 1)).astype(np.intp)
    return lut[idx]


def placement(layer_hw, canvas_hw, at, tile):
    """Index arrays putting a layer on the canvas, the rule of render's layout.

    Returns
    -------
    window : (slice, slice)
        The canvas rectangle the layer covers.
    rows, cols : 1-D int arrays
        Layer row / column of each canvas row / column of the window.
    """
    (h, w), (H, W) = layer_hw, canvas_hw
    x0, y0 = at
    if tile:
        return (slice(0, H), slice(0, W)), np.mod(np.arange(H) - y0, h), np.mod(np.arange(W) - x0, w)
    r0, r1 = max(0, y0), min(H, y0 + h)
    c0, c1 = max(0, x0), min(W, x0 + w)
    r1, c1 = max(r0, r1), max(c0, c1)
    return (slice(r0, r1), slice(c0, c1)), np.arange(r0, r1) - y0, np.arange(c0, c1) - x0


def place(layer_values, canvas_hw, at, tile, fill=0.0):
    """Put an (h, w) layer array on an (H, W) canvas filled with `fill`."""
    window, rows, cols = placement(layer_values.shape[:2], canvas_hw, at, tile)
    out = np.full(canvas_hw, fill, np.float32)
    out[window] = layer_values[rows[:, None], cols[None, :]]
    return out


def offset_length(shape, params, *, unit=1.0):
    """Length of the refraction offset a·d·s·m·(x, y) in pixels (docs/format.md §4), (h, w) float32.

    `unit` divides the result (the preview's scale factor gives full-size pixels).
    """
    sm = render.as_shapemap(shape)
    k = abs(params["a"]) * params["scale"] * min(sm.shape) / unit
    return (np.float32(k) * sm.d * np.hypot(sm.x, sm.y)).astype(np.float32)


def false_colour(view, shape, background, params, *, fresnel=None, unit=1.0):
    """A false-colour view on the background's canvas.

    Parameters
    ----------
    view : str
        A key of :data:`VIEWS` other than 'composite'.
    shape : render.ShapeMap
    background : (H, W, 3) float32
        Shown dimmed where the layer does not cover.
    params : dict
        Resolved composite() parameters (``at``, ``tile``, ``a``, ``scale``).
    fresnel : (H, W) float32, optional
        For 'f': the renderer's Fresnel pass f.
    unit : float
        Canvas pixels per full-size pixel (for the offset's legend).

    Returns
    -------
    image : (H, W, 3) float32
    value_range : (float, float)
        The values at the two ends of the colour map (for the legend).
    """
    label, cmap, _ = VIEWS[view]
    hw = background.shape[:2]
    at, tile = params["at"], params["tile"]
    cov = place(shape.c, hw, at, tile)
    if view == "f":
        values = fresnel
    elif view == "offset":
        values = place(offset_length(shape, params, unit=unit), hw, at, tile)
    elif view == "curl":
        values = place(render.field_curl(shape, w=params["w"]), hw, at, tile)
    else:
        values = place({"x": shape.x, "y": shape.y, "d": shape.d, "coverage": shape.c}[view], hw, at, tile)
    if view in _FIXED_RANGES:
        lo, hi = _FIXED_RANGES[view]
    elif view == "curl":
        lo, hi = symmetric_range(values[cov > 0])
    else:
        lo, hi = 0.0, float(values[cov > 0].max()) if (cov > 0).any() else 1.0
        hi = hi if hi > 0 else 1.0
    grey = np.float32(0.3) * background.mean(axis=2, keepdims=True)
    shown = place(np.ones(shape.shape, np.float32), hw, at, tile) > 0 if view == "coverage" else cov > 0
    out = np.repeat(grey, 3, axis=2)
    out[shown] = colorize(values[shown], lo, hi, cmap)
    return out, (lo, hi)
