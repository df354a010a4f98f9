"""Reading sketches: filled silhouettes, line drawings with closed outlines, SVG."""

from pathlib import Path

import numpy as np
from scipy import ndimage

from ... import render
from ...render import ShapemapError

from ._options import FILL_RULES, MODES
from ._outline import Outline

# Enclosed areas smaller than this (px) are specks in the strokes, not parts.
MIN_REGION = 16
# Gaps in outlines are looked for up to this share of the shorter image side.
MAX_GAP_SHARE = 0.25
_LUMA = np.array([0.2126, 0.7152, 0.0722], np.float32)


class Sketch:
    """A sketch read from a file or array, ready to become a shape map.

    Attributes
    ----------
    kind : {'silhouette', 'lines', 'svg'}
    coverage : (H, W) float32 or None
        The shape's coverage (silhouettes, SVG).
    regions : (H, W) int32 or None
        A line drawing's parts: each enclosed region grown to the middle of
        its strokes, 0 outside.
    description : str
        What was read and how it was interpreted (for the CLI to report).
    svg_transform : (scale, ox, oy) or None
        SVG px to output pixels (for SVG creases).
    """

    def __init__(self, kind, *, coverage=None, regions=None, description="", svg_transform=None):
        self.kind = kind
        self.coverage = coverage
        self.regions = regions
        self.description = description
        self.svg_transform = svg_transform

    @property
    def shape(self):
        return (self.coverage if self.regions is None else self.regions).shape

    def outline(self):
        """The sub-pixel :class:`Outline` of the sketch's parts."""
        if self.regions is not None:
            return Outline.from_regions(self.regions)
        return Outline.from_coverage(self.coverage)

    def __repr__(self):
        h, w = self.shape
        return f"Sketch({self.kind}, {w}x{h}: {self.description})"


def read_sketch(path, *, mode="auto", invert=False, close_gaps=0, size=None, margin=None,
                fill_rule=None):
    """Read a sketch from an image or an SVG file.

    Parameters
    ----------
    path : str or Path
        PNG/TIFF/JPEG… (a filled silhouette or a line drawing) or ``.svg``.
    mode : {'auto', 'silhouette', 'lines'}
        How to read a raster image: a filled shape, or strokes whose enclosed
        regions are the parts. 'auto' calls ink whose mean width
        (2·area / perimeter) is under ``max(8, 4 % of the shorter side)``
        pixels strokes.
    invert : bool
        Swap what counts as the shape (ink) and the background.
    close_gaps : int
        Line drawings: close gaps of up to this many pixels in the strokes.
    size : int, optional
        SVG: the longer side of the output in pixels (default: the SVG's own
        size in px, 96 per inch).
    margin : int, optional
        SVG: empty pixels round the drawing (default 0).
    fill_rule : {'nonzero', 'evenodd'}, optional
        SVG: override every element's ``fill-rule``.

    Returns
    -------
    Sketch
    """
    path = Path(path)
    if mode not in MODES:
        raise ShapemapError(f"`mode` must be one of {', '.join(MODES)}; got {mode!r}")
    if close_gaps < 0:
        raise ShapemapError(f"`close_gaps` must be >= 0; got {close_gaps!r}")
    if path.suffix.lower() == ".svg":
        if invert:
            raise ShapemapError("--invert applies to raster images, not to SVG")
        return _read_svg(path, size=size, margin=0 if margin is None else margin, fill_rule=fill_rule)
    if size is not None or margin is not None or fill_rule is not None:
        raise ShapemapError("--size, --margin and --fill-rule apply to SVG input only")
    return sketch_from_image(render.read_image(path), mode=mode, invert=invert,
                             close_gaps=close_gaps, name=str(path))


def ink_coverage(image, *, invert=False, name="image"):
    """The ink of a raster image as coverage in [0, 1], and how it was found.

    Real transparency (alpha not all opaque) is the coverage. Otherwise the
    background is the median grey of the image's border: a light border
    means dark ink on light paper, a dark one light on dark; the grey is
    rescaled so that the background is 0 and the darkest (lightest) 0.1 % of
    the pixels is 1, which keeps antialiasing.

    Returns
    -------
    ink : (H, W) float32
    polarity : str, 'alpha', 'dark-on-light' or 'light-on-dark' (with
        ', inverted' when `invert`).
    """
    image = render.check_image(image, name=name, channels=(1, 2, 3, 4))
    c = image.shape[2]
    alpha = image[:, :, -1] if c in (2, 4) else None
    grey = image[:, :, 0] if c <= 2 else image[:, :, :3] @ _LUMA
    if alpha is not None and alpha.min() < 0.98 and alpha.max() > 0.02:
        ink, polarity = alpha.astype(np.float32), "alpha"
    else:
        border = np.concatenate([grey[0], grey[-1], grey[:, 0], grey[:, -1]])
        paper = float(np.median(border))
        if paper >= 0.5:
            level, polarity = float(np.percentile(grey, 0.1)), "dark-on-light"
        else:
            level, polarity = float(np.percentile(grey, 99.9)), "light-on-dark"
        if abs(paper - level) < 0.1:
            raise ShapemapError(f"{name}: no shape found: the image is nearly uniform "
                                f"(grey {paper:.2f}, ink {level:.2f}) and has no transparency")
        ink = np.clip((grey - paper) / (level - paper), 0, 1).astype(np.float32)
    if invert:
        ink = 1 - ink
        polarity += ", inverted"
    return ink, polarity


def mean_stroke_width(mask):
    """2·area / perimeter of a boolean mask, px: a stroke's width, a disk's radius."""
    area = int(mask.sum())
    if area == 0:
        return 0.0
    perimeter = int((mask & ~ndimage.binary_erosion(mask, border_value=0)).sum())
    return 2.0 * area / max(perimeter, 1)


def sketch_from_image(image, *, mode="auto", invert=False, close_gaps=0, name="image"):
    """A :class:`Sketch` from a raster image array (see :func:`read_sketch`)."""
    ink, polarity = ink_coverage(image, invert=invert, name=name)
    strokes = ink > 0.5
    if not strokes.any():
        raise ShapemapError(f"{name}: no shape found: no pixel is more ink than background ({polarity})")
    if strokes.all():
        raise ShapemapError(f"{name}: no shape found: the whole image is ink ({polarity}); try --invert")
    h, w = strokes.shape
    width = mean_stroke_width(strokes)
    detected = mode == "auto"
    if detected:
        mode = "lines" if width <= max(8.0, 0.04 * min(h, w)) else "silhouette"
    how = "auto-detected" if detected else "--mode"
    if mode == "silhouette":
        desc = f"filled silhouette, {polarity} ({how})"
        return Sketch("silhouette", coverage=ink, description=desc)
    regions, count = line_regions(strokes, gaps=close_gaps, name=name, width=width)
    desc = (f"line drawing, {polarity} strokes about {width:.1f} px wide, {count} enclosed "
            f"region{'s' if count != 1 else ''} ({how})")
    if close_gaps:
        desc += f", gaps up to {close_gaps} px closed"
    return Sketch("lines", regions=regions, description=desc)


def gap_candidates(strokes, width):
    """Places where a stroke stops short: (gap px, (row, col), (row, col)), nearest first.

    The ends of the strokes are the end points of their skeleton. A gap is
    either two ends facing each other (gap = distance − stroke width, as each
    tip reaches half a width past its skeleton end) or an end short of
    another stroke (gap = distance − half a width). Only gaps up to
    ``MAX_GAP_SHARE`` of the image's shorter side are looked for.
    """
    from scipy.spatial import cKDTree
    from skimage.morphology import skeletonize

    skel = skeletonize(strokes)
    count = ndimage.convolve(skel.astype(np.uint8), np.ones((3, 3), np.uint8), mode="constant")
    ends = np.argwhere(skel & (count == 2))
    if len(ends) == 0:
        return []
    reach = MAX_GAP_SHARE * min(strokes.shape) + width
    found = []
    # end to end
    tree = cKDTree(ends)
    pairs = tree.query_pairs(reach, output_type="ndarray")
    if len(pairs):
        dist = np.hypot(*(ends[pairs[:, 0]] - ends[pairs[:, 1]]).T)
        for (i, j), d in zip(pairs, dist):
            found.append((max(0.0, d - width), tuple(ends[i]), tuple(ends[j])))
    # end to the side of another stroke (not the one the end belongs to)
    comp, _ = ndimage.label(strokes, structure=np.ones((3, 3)))
    edge = np.argwhere(strokes & ~ndimage.binary_erosion(strokes))
    edge_comp = comp[tuple(edge.T)]
    etree = cKDTree(edge)
    for end, near in zip(ends, etree.query_ball_point(ends, reach)):
        near = np.asarray(near, np.int64)
        near = near[edge_comp[near] != comp[tuple(end)]]
        if near.size:
            d = np.hypot(*(edge[near] - end).T)
            k = int(np.argmin(d))
            found.append((max(0.0, d[k] - width / 2), tuple(end), tuple(edge[near[k]])))
    found.sort(key=lambda item: item[0])
    return found


def close_gaps(strokes, gap, *, width=None, candidates=None):
    """Bridge every gap of up to `gap` px (see :func:`gap_candidates`) with a straight stroke."""
    import cv2

    if gap <= 0:
        return strokes
    width = mean_stroke_width(strokes) if width is None else width
    candidates = gap_candidates(strokes, width) if candidates is None else candidates
    canvas = strokes.astype(np.uint8)
    thick = max(1, int(round(width)))
    for g, (r0, c0), (r1, c1) in candidates:
        if g <= gap:
            cv2.line(canvas, (int(c0), int(r0)), (int(c1), int(r1)), 1, thick)
    return canvas.astype(bool)


def _enclosed(strokes):
    """Labels of the non-stroke areas that do not touch the image border."""
    background, count = ndimage.label(~strokes)
    border = np.unique(np.concatenate([background[0], background[-1], background[:, 0], background[:, -1]]))
    sizes = np.bincount(background.ravel(), minlength=count + 1)
    keep = sizes >= MIN_REGION
    keep[border] = False
    keep[0] = False
    return background, keep


def line_regions(strokes, *, gaps=0, name="image", width=None):
    """Parts of a line drawing: every enclosed region, grown to its strokes' middle.

    Parameters
    ----------
    strokes : (H, W) bool
    gaps : int
        Bridge gaps of up to this many pixels first (:func:`close_gaps`).

    Returns
    -------
    regions : (H, W) int32, 0 outside; count : int

    Raises
    ------
    ShapemapError
        If no region is enclosed, naming the widest-open place (the nearest
        two stroke ends) and the ``--close-gaps`` that closes it.
    """
    width = mean_stroke_width(strokes) if width is None else width
    closed = close_gaps(strokes, gaps, width=width) if gaps else strokes
    background, keep = _enclosed(closed)
    count = int(keep.sum())
    if count == 0:
        raise ShapemapError(_gap_message(strokes, gaps, name, width))
    # part ids 1..count for the enclosed areas, count + 1 for the outside
    ids = np.full(keep.size, count + 1, np.int32)
    ids[keep] = np.arange(1, count + 1)
    ids[0] = 0
    labels = ids[background]
    labels[closed] = 0
    # each stroke pixel joins the nearest area: strokes split down the middle
    _, (ri, ci) = ndimage.distance_transform_edt(labels == 0, return_indices=True)
    grown = labels[ri, ci]
    grown[grown == count + 1] = 0
    return grown.astype(np.int32), count


def _gap_message(strokes, gaps, name, width):
    """Where the outline is open, and the --close-gaps that closes it."""
    already = f" even with --close-gaps {gaps}" if gaps else ""
    hint = "; or --mode silhouette if the ink is the shape itself"
    candidates = [c for c in gap_candidates(strokes, width) if c[0] > gaps]
    tries = sorted({int(np.ceil(c[0])) + 1 for c in candidates})[:24]
    for suggest in tries:
        if _enclosed(close_gaps(strokes, suggest, width=width, candidates=candidates))[1].any():
            # the widest of the gaps this closes is the one that mattered
            g, (r0, c0), (r1, c1) = [c for c in candidates if c[0] <= suggest][-1]
            return (f"{name}: the outlines enclose no region{already}: there is a gap of about "
                    f"{g:.0f} px between (x={c0}, y={r0}) and (x={c1}, y={r1}) (pixels from the "
                    f"top-left); try --close-gaps {suggest}{hint}")
    return (f"{name}: the strokes enclose no region{already}, and no gap up to "
            f"{MAX_GAP_SHARE:.0%} of the image closes one{hint}")


def _read_svg(path, *, size, margin, fill_rule):
    from ._svg import fit_transform, load_svg, rasterize, svg_outlines

    if fill_rule is not None and fill_rule not in FILL_RULES:
        raise ShapemapError(f"`fill_rule` must be one of {', '.join(FILL_RULES)}; got {fill_rule!r}")
    svg, sw, sh = load_svg(path)
    transform, shape = fit_transform((sw, sh), size=size, margin=margin)
    shapes, stats = svg_outlines(svg, scale=transform[0])
    note = ""
    if not shapes and stats["unfilled"]:
        shapes, stats2 = svg_outlines(svg, scale=transform[0], filled_only=False)
        note = ", unfilled outlines taken as shapes"
        stats["open"] = stats2["open"]
    if stats["elements"] == 0:
        raise ShapemapError(f"{path}: the SVG holds no shapes (no path, rect, circle, polygon…)")
    if not shapes:
        if stats["open"]:
            raise ShapemapError(f"{path}: the SVG has only open paths ({stats['open']}); a shape needs "
                                "closed outlines (end each path with Z)")
        raise ShapemapError(f"{path}: the SVG's shapes are empty (no area)")
    if fill_rule is not None:
        shapes = [(fill_rule, polys) for _, polys in shapes]
    coverage = rasterize(shapes, transform, shape)
    if coverage.max() < 0.5:
        h, w = shape
        raise ShapemapError(f"{path}: the SVG's shapes cover no pixel at {w}x{h}; try a larger --size")
    skipped = f", {stats['open']} open path(s) ignored" if stats["open"] else ""
    rules = sorted({r for r, _ in shapes})
    desc = (f"SVG, {len(shapes)} filled element(s), fill rule {'/'.join(rules)}{note}{skipped}, "
            f"{shape[1]}x{shape[0]} px")
    return Sketch("svg", coverage=coverage, description=desc, svg_transform=transform)


def read_creases(path, shape, *, svg_transform=None):
    """Crease strokes as (H, W) float32 coverage on the sketch's grid.

    A raster file must have the sketch's size; its ink is found as for a
    silhouette (alpha, or dark on light…). An SVG's paths (open or closed,
    filled or not) are drawn 2 px wide, mapped like the sketch when that is
    an SVG (`svg_transform`), else with the SVG canvas scaled onto the image.
    """
    from ._svg import load_svg, stroke_mask, svg_outlines

    path = Path(path)
    h, w = shape
    if path.suffix.lower() == ".svg":
        svg, sw, sh = load_svg(path)
        if svg_transform is None:
            if not (sw > 0 and sh > 0):
                raise ShapemapError(f"{path}: the SVG has no size (no width/height and no viewBox)")
            svg_transform = (min(w / sw, h / sh), 0.0, 0.0)
        shapes, _ = svg_outlines(svg, scale=svg_transform[0], closed_only=False, filled_only=False)
        polys = [p for _, ps in shapes for p in ps]
        if not polys:
            raise ShapemapError(f"{path}: the crease SVG holds no paths")
        return stroke_mask(polys, svg_transform, shape, width=2)
    ink, _ = ink_coverage(render.read_image(path), name=str(path))
    if ink.shape != (h, w):
        raise ShapemapError(f"{path}: the creases are {ink.shape[1]}x{ink.shape[0]} but the sketch is {w}x{h}")
    return ink
