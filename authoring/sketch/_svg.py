"""SVG outlines to antialiased coverage: exact winding numbers, both fill rules."""

from pathlib import Path

import numpy as np

from ...render import ShapemapError
from ...render._validate import MAX_SIDE

# Supersampling per axis for the coverage (16 samples a pixel).
SUPERSAMPLE = 4
# Curves are flattened to chords of at most this many output pixels.
CHORD_PX = 0.25


def load_svg(path):
    """Parse `path` with svgelements; returns (svg, canvas width, canvas height) in SVG px."""
    from svgelements import SVG

    path = Path(path)
    if not path.is_file():
        raise ShapemapError(f"{path}: no such file")
    try:
        svg = SVG.parse(str(path), reify=True)
    except Exception as exc:  # svgelements raises ParseError, ValueError, ET.ParseError…
        raise ShapemapError(f"{path}: cannot read SVG ({exc.__class__.__name__}: {exc})") from None
    width, height = _canvas(svg)
    return svg, width, height


def _canvas(svg):
    vb = svg.viewbox
    # svgelements makes an SVG without width/height 1000x1000 ("100%" of a default viewport):
    # only sizes the file itself states count
    width = svg.width if "width" in svg.values else None
    height = svg.height if "height" in svg.values else None
    if not (width and height) and vb is not None:
        width, height = vb.width, vb.height
    return float(width or 0), float(height or 0)


def svg_outlines(svg, *, scale=1.0, closed_only=True, filled_only=True):
    """Flatten the shapes of a parsed SVG into polygons.

    Returns
    -------
    shapes : list of (fill_rule, list of (k, 2) float64 arrays)
        One entry per filled element, its subpaths as polylines in SVG px
        (transforms and viewBox applied), curves cut into chords of about
        ``CHORD_PX / scale`` SVG px (`scale`: output px per SVG px). Closed subpaths only when
        `closed_only`; an open subpath then counts in ``stats['open']``.
    stats : dict
        ``elements`` (shapes seen), ``open`` (open subpaths skipped),
        ``unfilled`` (elements with ``fill="none"``).
    """
    from svgelements import Close, Move, Path as SvgPath, Shape

    shapes, stats = [], {"elements": 0, "open": 0, "unfilled": 0}
    for element in svg.elements():
        if not isinstance(element, Shape):
            continue
        stats["elements"] += 1
        fill = getattr(element, "fill", None)
        if filled_only and (fill is None or fill.value is None):
            stats["unfilled"] += 1
            continue
        rule = str(element.values.get("fill-rule", "nonzero")).strip().lower()
        rule = "evenodd" if rule == "evenodd" else "nonzero"
        polys = []
        for sub in SvgPath(element).as_subpaths():
            segments = [s for s in sub if not isinstance(s, Move)]
            if not segments:
                continue
            closed = any(isinstance(s, Close) for s in segments) or _same(segments[0].start, segments[-1].end)
            if closed_only and not closed:
                stats["open"] += 1
                continue
            poly = _flatten(segments, scale)
            if not np.isfinite(poly).all() or np.abs(poly).max(initial=0) > 1e12:
                raise ShapemapError("the SVG's coordinates overflow (a transform or a number too large)")
            if len(poly) >= (3 if closed_only else 2):
                polys.append(poly)
        if polys:
            shapes.append((rule, polys))
    return shapes, stats


def _same(a, b):
    return a is not None and b is not None and abs(a[0] - b[0]) + abs(a[1] - b[1]) < 1e-9


def _flatten(segments, scale=1.0):
    """Polyline through the segments; curves sampled by their control-polygon length."""
    from svgelements import Line, Close

    pts = []
    for seg in segments:
        if seg.start is None or seg.end is None:
            continue
        if isinstance(seg, (Line, Close)):
            pts.append(np.array([[seg.start[0], seg.start[1]]]))
            continue
        ctrl = [p for p in (seg.start, getattr(seg, "control", None), getattr(seg, "control1", None),
                            getattr(seg, "control2", None), seg.end) if p is not None]
        ctrl = np.array([[p[0], p[1]] for p in ctrl], float)
        rough = float(np.hypot(*np.diff(ctrl, axis=0).T).sum())
        if type(seg).__name__ == "Arc":
            rough = max(rough, float(seg.length()))
        k = int(np.clip(np.ceil(rough * scale / CHORD_PX), 4, 20000))
        pts.append(np.asarray(seg.npoint(np.linspace(0, 1, k, endpoint=False)), float))
    last = segments[-1].end
    if last is not None:
        pts.append(np.array([[last[0], last[1]]]))
    return np.concatenate(pts) if pts else np.zeros((0, 2))


def crossings(polys, shape):
    """Where closed polylines cross the sample rows of a grid: (row, col, sign).

    `polys` are in (x = column, y = row) units of an `shape` grid whose
    sample points are (i + 0.5, j + 0.5). For every edge and every sample
    row it spans (half-open, so a vertex counts once), `col` is the first
    sample right of the crossing and `sign` is +1 downwards, -1 upwards.
    """
    h, w = shape
    out_r, out_c, out_s = [], [], []
    for poly in polys:
        b = np.roll(poly, -1, axis=0)
        x0, y0, x1, y1 = poly[:, 0], poly[:, 1], b[:, 0], b[:, 1]
        # rows i with lo <= i + 0.5 < hi
        first = np.clip(np.ceil(np.minimum(y0, y1) - 0.5).astype(np.int64), 0, h)
        last = np.clip(np.ceil(np.maximum(y0, y1) - 0.5).astype(np.int64), 0, h)
        count = np.maximum(last - first, 0)
        keep = count > 0
        if not keep.any():
            continue
        count, first = count[keep], first[keep]
        x0, x1, y0, y1 = x0[keep], x1[keep], y0[keep], y1[keep]
        edge = np.repeat(np.arange(count.size), count)
        row = first[edge] + (np.arange(edge.size) - np.repeat(np.cumsum(count) - count, count))
        t = (row + 0.5 - y0[edge]) / (y1[edge] - y0[edge])
        xc = x0[edge] + t * (x1[edge] - x0[edge])
        out_r.append(row)
        out_c.append(np.clip(np.floor(xc - 0.5).astype(np.int64) + 1, 0, w))
        out_s.append(np.where(y1[edge] > y0[edge], 1, -1).astype(np.int32))
    if not out_r:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0, np.int32)
    return np.concatenate(out_r), np.concatenate(out_c), np.concatenate(out_s)


def winding(polys, shape, *, rows=None):
    """Winding number (int32) of the sample points of an `shape` grid.

    Vectorised scanline: every crossing (see :func:`crossings`) adds its
    sign at the first sample to its right, and a cumulative sum along the
    row gives the winding number. Exact for polygons. `rows` (start, stop)
    computes a band of rows only, from precomputed ``crossings`` given as
    `polys` = (row, col, sign).
    """
    h, w = shape
    row, col, sign = crossings(polys, shape) if rows is None else polys
    r0, r1 = (0, h) if rows is None else rows
    sel = (row >= r0) & (row < r1)
    diff = np.zeros((r1 - r0, w + 1), np.int32)
    np.add.at(diff, (row[sel] - r0, col[sel]), sign[sel])
    return np.cumsum(diff[:, :w], axis=1, dtype=np.int32)


def rasterize(shapes, transform, shape, *, supersample=SUPERSAMPLE, band=256):
    """Antialiased coverage (H, W) float32 of `shapes` (from :func:`svg_outlines`).

    `transform` maps SVG px to output pixels: ``(scale, offset_x, offset_y)``.
    Each element is filled by its own rule; elements are united. Works in
    bands of `band` output rows, so memory stays at a few bands of samples.
    """
    h, w = shape
    s = supersample
    scale, ox, oy = transform
    fine = (h * s, w * s)
    elements = []
    for rule, polys in shapes:
        grid = [np.column_stack([(p[:, 0] * scale + ox) * s, (p[:, 1] * scale + oy) * s]) for p in polys]
        elements.append((rule, crossings(grid, fine)))
    coverage = np.empty((h, w), np.float32)
    for top in range(0, h, band):
        bottom = min(top + band, h)
        inside = np.zeros(((bottom - top) * s, w * s), bool)
        for rule, cross in elements:
            wn = winding(cross, fine, rows=(top * s, bottom * s))
            inside |= (wn % 2 != 0) if rule == "evenodd" else (wn != 0)
        coverage[top:bottom] = inside.reshape(bottom - top, s, w, s).mean(axis=(1, 3), dtype=np.float32)
    return coverage


def fit_transform(svg_size, *, size=None, margin=0):
    """Scale and offset putting an SVG canvas of `svg_size` (w, h) into an image.

    The longer side becomes `size` − 2·`margin` pixels (`size` None: the SVG's
    own size in px); `margin` pixels of empty border go round it.
    Returns ``(scale, ox, oy), (H, W)``.
    """
    sw, sh = svg_size
    if not (sw > 0 and sh > 0):
        raise ShapemapError("the SVG has no size (no width/height and no viewBox)")
    if margin < 0:
        raise ShapemapError(f"`margin` must be >= 0; got {margin!r}")
    if not (np.isfinite(sw) and np.isfinite(sh)) or (size is None and max(sw, sh) > MAX_SIDE):
        raise ShapemapError(f"the SVG's own size {sw:g}x{sh:g} px is larger than {MAX_SIDE} px; "
                            f"give --size (at most {MAX_SIDE})")
    if size is not None and not 4 <= size <= MAX_SIDE:
        raise ShapemapError(f"`size` must be in [4, {MAX_SIDE}] px; got {size!r}")
    inner = max(sw, sh) if size is None else size - 2 * margin
    if inner < 4:
        raise ShapemapError(f"`size` {size} leaves no room inside a margin of {margin} px")
    scale = inner / max(sw, sh)
    w = int(round(sw * scale)) + 2 * margin
    h = int(round(sh * scale)) + 2 * margin
    from ...render import check_size  # the one pixel cap (--max-pixels, SHAPEMAPS_MAX_PIXELS)

    check_size(w, h, name="the SVG's output")
    return (scale, float(margin), float(margin)), (h, w)


def stroke_mask(polys, transform, shape, *, width=1.5):
    """Antialiased (H, W) float32 coverage of polylines drawn `width` px wide."""
    import cv2

    h, w = shape
    scale, ox, oy = transform
    shift = 4
    canvas = np.zeros((h, w), np.uint8)
    pts = [np.round(np.column_stack([p[:, 0] * scale + ox - 0.5, p[:, 1] * scale + oy - 0.5])
                    * (1 << shift)).astype(np.int32) for p in polys]
    cv2.polylines(canvas, pts, False, 255, thickness=max(1, int(round(width))),
                  lineType=cv2.LINE_AA, shift=shift)
    return canvas.astype(np.float32) / 255
