"""Painted shading (docs/format.md §8): dark and bright paintings blended by lights.

The artist paints the object twice, *dark* (D, as if unlit) and *bright*
(B, fully lit). Lights blend the two through the shape map's normal:

- n from docs/format.md §3 with the layer's flattening w (flat, (0, 0, 1), where c = 0);
- per light i: l = normalize(light − P) (or its direction), cᵢ = n·l (not
  clamped), bᵢ = clamp((cᵢ − lo)/(hi − lo), 0, 1);
- bright weight per channel T = Σᵢ bᵢ·colourᵢ·Iᵢ·attenᵢ·shadowᵢ, with
  attenᵢ = 1/(1 + kᵢ·distᵢ) for a point light (1 for a directional one) and
  shadowᵢ a per-light multiplier (1 unless a shadow pass supplies one);
- S = D·(1 − T) + B·T per channel; alpha(S) blends D's alpha to B's by
  clamp(mean T, 0, 1); with the alpha control A = Π (1 − r + α_r·r) over
  its channels, FI = S and α_FI = alpha(S)·A go into docs/format.md §4 unchanged;
- specular (optional): colourᵢ·Iᵢ·shadowᵢ·max(Rᵢ_z, 0)^p with
  Rᵢ = 2(n·l)n − l, added to EI(R) so that the Fresnel weight carries it.

Everything is float32, one pass of OpenCV calls over bands of rows on two
threads (OpenCV releases the GIL; a band's arrays stay in the processor's
cache from the lights' terms to S), into arrays recycled from earlier renders,
so that a light dragged over a 1080p layer costs a few tens of milliseconds.
:class:`render.Compositor` caches the inputs (normals, crops) per placement
and the result per lights, so that dragging `a` reuses the shading and
dragging a light recomputes only this.
"""

import cv2
import numpy as np

from . import _validate as V
from . import _workers
from ._errors import ShapemapError
from ._lights import Light, as_lights

#: Rows per band of the banded evaluation.
_BAND = 64
# Frame-sized arrays recycled from earlier renders, at any size: a light drag makes six new
# ones per render, and at 4K and beyond their page faults cost more than keeping them.
_empty = _workers.Recycler(idle=8, idle_bytes=float("inf"), largest=float("inf")).empty


def alpha_control(rgb, alpha_rgb):
    """A = (1 − r + αR·r)(1 − g + αG·g)(1 − b + αB·b) of docs/format.md §8.

    Parameters
    ----------
    rgb : (h, w, 3) float32 in [0, 1]
        The region image.
    alpha_rgb : (float, float, float)
        Opacities of the red, green and blue regions.

    Returns
    -------
    A : (h, w) float32

    Examples
    --------
    >>> im = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 1]]], np.float32)
    >>> [round(float(v), 4) for v in alpha_control(im, (0.2, 0.5, 0.5))[0]]
    [1.0, 0.2, 0.25]
    """
    out = np.ones(rgb.shape[:2], np.float32)
    for k, a in enumerate(alpha_rgb):
        if a != 1:
            out *= 1 - np.float32(1 - a) * rgb[:, :, k]
    return out


def normal_field(x, y, c, w):
    """The unit normal of docs/format.md §3 for flattening `w`, flat (0, 0, 1) where c = 0.

    Examples
    --------
    >>> nx, ny, nz = normal_field(np.array([[1.0, 1.0]], np.float32), np.zeros((1, 2), np.float32),
    ...                           np.array([[1.0, 0.0]], np.float32), 0.5)
    >>> nx.round(4).tolist(), [round(float(v), 4) for v in nz[0]]
    ([[0.5, 0.0]], [0.866, 1.0])
    """
    inside = c > 0
    wx = np.where(inside, np.float32(w) * x, np.float32(0)).astype(np.float32)
    wy = np.where(inside, np.float32(w) * y, np.float32(0)).astype(np.float32)
    r2 = wx * wx + wy * wy
    nz = np.sqrt(np.maximum(0, 1 - r2))
    inv = 1 / np.maximum(1, np.sqrt(r2))
    return wx * inv, wy * inv, (nz * inv).astype(np.float32)


class ShadingInputs:
    """What shading needs over one background region, built once per placement.

    Attributes
    ----------
    nx, ny, nz : (h, w) float32
        The normal (docs/format.md §3), flat where c = 0.
    px : (1, w) float32, py : (h, 1) float32
        P's x and y (docs/format.md §8) in layer shorter sides.
    c : (h, w) float32
    dark : (h, w, 3) float32 or None; dark_alpha : (h, w) float32 or None
    span : (h, w, 3) float32 or None; alpha_span : (h, w) float32 or None
        bright − dark and alpha(bright) − alpha(dark).
    control : (h, w, 3) float32 or None
        The alpha-control image.
    lit_box : (slice, slice) or None
        The bounding box of c > 0 in the region: where highlights can be.
    """

    def __init__(self, lay, region, shape, w, dark, bright, control):
        rows, cols = lay._indices(region)
        data = shape.data[rows[:, None], cols[None, :]]
        x, y, self.c = (np.ascontiguousarray(data[:, :, k]) for k in (0, 1, 3))
        self.nx, self.ny, self.nz = normal_field(x, y, self.c, w)
        covered = self.c > 0
        self.inside = None if covered.all() else covered.astype(np.float32)
        # the highlight lives where c > 0: it is computed over this box of the region only
        lit_r, lit_c = np.flatnonzero(covered.any(axis=1)), np.flatnonzero(covered.any(axis=0))
        self.lit_box = (slice(lit_r[0], lit_r[-1] + 1), slice(lit_c[0], lit_c[-1] + 1)) if lit_r.size else None
        h, wd = lay.hw
        m = np.float32(lay.m)
        r0, c0 = lay.origin
        (x0, y0) = lay.at
        bg_cols = np.arange(region[1].start, region[1].stop, dtype=np.float32)
        bg_rows = np.arange(region[0].start, region[0].stop, dtype=np.float32)
        self.px = ((bg_cols - np.float32(x0) + np.float32(0.5)) / m)[None, :]
        self.py = ((np.float32(h + y0) - bg_rows - np.float32(0.5)) / m)[:, None]

        def take(image):
            return None if image is None else np.ascontiguousarray(image[rows[:, None], cols[None, :]])

        (d_rgb, d_a), (b_rgb, b_a) = dark, bright
        self.dark, self.dark_alpha = take(d_rgb), take(d_a)
        # B − D and alpha(B) − alpha(D): S = D + (B − D)·T needs no more than these
        self.span = None if d_rgb is None else cv2.subtract(take(b_rgb), self.dark)
        self.alpha_span = None if d_a is None else cv2.subtract(take(b_a), self.dark_alpha)
        self.control = take(control)
        self.shape = self.c.shape
        self._n_dot_p = None

    def neg_n_dot_p(self):
        """−n·P (h, w) float32, so that n·(L − P) = nx·lx + ny·ly + nz·lz − n·P (built on first use)."""
        if self._n_dot_p is None:
            out = self.nx * self.px
            out += self.ny * self.py
            np.negative(out, out=out)
            self._n_dot_p = out
        return self._n_dot_p


def _bands(h):
    return [slice(r, min(h, r + _BAND)) for r in range(0, h, _BAND)]


def _banded(h, run):
    """run(rows) for every band of rows, on the pool when there are more than two."""
    bands = _bands(h)
    if len(bands) > 2:
        list(_workers.pool().map(run, bands))
    else:
        for rs in bands:
            run(rs)


def _light_band(inp, rs, light, at, layer_hw, lo, hi, shininess, shadow, term):
    """bᵢ·attenᵢ·shadowᵢ (and max(Rᵢ_z, 0)^p·shadowᵢ over the lit box) of one light for rows `rs`.

    Every step is one pass of OpenCV (or numpy) into a buffer of the band:
    no temporaries beyond two scratch arrays of the band's size.
    """
    nx, ny, nz = inp.nx[rs], inp.ny[rs], inp.nz[rs]
    b = term.b[rs]
    cos = np.empty_like(b)
    inv = None
    if light.kind == "point":
        lx, ly, lz = (float(v) for v in light.position(at, layer_hw))
        ax = np.float32(lx) - inp.px  # (1, w)
        ay = np.float32(ly) - inp.py[rs]  # (h, 1)
        inv = np.empty_like(b)
        np.add(ax * ax, ay * ay + np.float32(lz * lz), out=inv)  # dist²
        cv2.sqrt(inv, dst=inv)
        cv2.max(inv, 1e-12, dst=inv)
        cv2.divide(1.0, inv, dst=inv)  # 1 / dist
        # n·(L − P) = nx·lx + ny·ly + nz·lz − n·P, then over dist
        cv2.scaleAdd(nx, lx, inp.neg_n_dot_p()[rs], dst=cos)
        cv2.scaleAdd(ny, ly, cos, dst=cos)
        cv2.scaleAdd(nz, lz, cos, dst=cos)
        cv2.multiply(cos, inv, dst=cos)
    else:
        dx, dy, dz = (float(v) for v in light.unit_direction())
        cv2.multiply(nx, dx, dst=cos)
        cv2.scaleAdd(ny, dy, cos, dst=cos)
        cv2.scaleAdd(nz, dz, cos, dst=cos)
    if lo == 0 and hi == 1:
        np.clip(cos, 0, 1, out=b)
    else:
        cv2.subtract(cos, float(lo), dst=b)
        cv2.multiply(b, 1 / (hi - lo), dst=b)
        np.clip(b, 0, 1, out=b)
    if inv is not None and light.decay > 0:
        # 1/(1 + k·dist) = inv/(inv + k), inv = 1/dist
        cv2.multiply(b, inv, dst=b)
        att = cv2.add(inv, float(light.decay))
        cv2.divide(b, att, dst=b)
    if shadow is not None:
        cv2.multiply(b, shadow[rs], dst=b)
    if term.spec is None:
        return
    band, lit = _lit_rows(inp, rs)
    if band is None:
        return
    rz = term.spec[lit]  # R_z = 2(n·l)n_z − l_z, then max(R_z, 0)^p in place
    cv2.multiply(cos[band], nz[band], dst=rz, scale=2)
    if inv is not None:
        cv2.scaleAdd(inv[band], -lz, rz, dst=rz)
    else:
        cv2.subtract(rz, dz, dst=rz)
    _power(rz, shininess)
    full = (slice(rs.start + band[0].start, rs.start + band[0].stop), band[1])  # in the region
    if inp.inside is not None:
        cv2.multiply(rz, inp.inside[full], dst=rz)  # a highlight only where there is an object
    if shadow is not None:
        cv2.multiply(rz, shadow[full], dst=rz)


def _lit_rows(inp, rs):
    """The part of band `rs` in the lit box: (relative to the band, relative to the box), or (None, None)."""
    box = inp.lit_box
    if box is None:
        return None, None
    r0, r1 = max(rs.start, box[0].start), min(rs.stop, box[0].stop)
    if r0 >= r1:
        return None, None
    return ((slice(r0 - rs.start, r1 - rs.start), box[1]),
            (slice(r0 - box[0].start, r1 - box[0].start), slice(None)))


class _Term:
    """One light's arrays, or a sum of them: b (or T), and the highlight over the lit box.

    Made empty by a cache's build and filled by the one banded pass of
    :func:`bright_weight`; `ready` once filled (a pass interrupted leaves it
    unready, and the next pass fills it again).
    """

    def __init__(self, b, spec):
        self.b, self.spec, self.ready = b, spec, False


def _empty_term(inp, channels, spec):
    h, w = inp.shape
    shape = (h, w) if channels == 1 else (h, w, channels)
    box = inp.lit_box
    has_spec = spec and box is not None
    lit = (box[0].stop - box[0].start, box[1].stop - box[1].start) + shape[2:]
    return _Term(_empty(shape), _empty(lit) if has_spec else None)


def _weighted_sum(target, items, base):
    """target (n, w, 3) = base + Σ a·(r, g, b) over items (a (n, w), (r, g, b)), without (n, w, 3) temporaries.

    Grey weights add into one plane, coloured ones into three planes, merged
    once into the interleaved target (numpy's broadcasting of an (n, w, 1)
    array against 3 channels walks an inner loop of length 3: 8x slower).
    """
    grey, planes = None, None
    for a, wgt in items:
        if wgt[0] == wgt[1] == wgt[2]:
            if grey is None:
                grey = cv2.multiply(a, wgt[0])
            else:
                cv2.scaleAdd(a, wgt[0], grey, dst=grey)
    for a, wgt in items:
        if wgt[0] == wgt[1] == wgt[2]:
            continue
        if planes is None:
            planes = [cv2.multiply(a, c) if grey is None else cv2.scaleAdd(a, c, grey) for c in wgt]
        else:
            for plane, c in zip(planes, wgt):
                cv2.scaleAdd(a, c, plane, dst=plane)
    if planes is None and grey is not None:
        planes = [grey] * 3
    if planes is None:
        if base is None:
            target[...] = 0
        else:
            np.copyto(target, base)
        return
    cv2.merge(planes, dst=target)
    if base is not None:
        cv2.add(target, base, dst=target)


#: ln of the smallest highlight kept: max(R_z, 0)^p below e^−60 ≈ 1e−26 is 0.
_LOG_FLOOR = -60.0
#: R_z is raised to at least this before its logarithm: OpenCV's log of 0 (−inf) is 15x slower
#: than of a number, and its exp of anything under −87 (a denormal or 0) 60x slower.
_TINY = 1e-30


def _power(x, p):
    """x**p in place for x (any sign: max(x, 0) is taken), p > 0, float32.

    exp(p·ln x) by OpenCV, six passes whatever p (repeated squaring takes
    2·log2(p) passes of numpy: 14 for p = 200); results under 1e−26 and
    those of x ≤ 1e−30 are 0. The relative error is ≈ p·|ln x|·6e−8
    (7e−7 at p = 200 where x^p = 1e−3), like the float32 rounding of x itself.

    Examples
    --------
    >>> x = np.array([[-0.5, 0.0, 0.5, 0.9, 1.0]], np.float32)
    >>> [round(float(v), 6) for v in _power(x.copy(), 3)[0]]
    [0.0, 0.0, 0.125, 0.729, 1.0]
    >>> [round(float(v), 6) for v in _power(x.copy(), 0.5)[0]]
    [0.0, 0.0, 0.707107, 0.948683, 1.0]
    """
    floor = max(float(p) * float(np.log(np.float32(_TINY))), _LOG_FLOOR)
    cv2.max(x, _TINY, dst=x)
    cv2.log(x, dst=x)
    cv2.multiply(x, float(p), dst=x)
    cv2.max(x, floor, dst=x)
    cv2.exp(x, dst=x)
    cv2.threshold(x, float(np.exp(np.float32(floor))) * 1.001, 0, cv2.THRESH_TOZERO, dst=x)
    return x


def bright_weight(inp, lights, *, at, layer_hw, style=(0.0, 1.0), shininess=200.0, specular=False,
                  shadows=None, terms=None, others=None, alpha_rgb=None):
    """The bright weight T (docs/format.md §8) and, with `specular`, the highlight over a region.

    One banded pass over the rows computes the lights' terms that are not
    cached, T, the highlight and (with `alpha_rgb`) the shaded painting, so
    that each band's arrays are reused while they are in the processor's cache.

    Parameters
    ----------
    inp : ShadingInputs
    lights : sequence of Light
    at : (int, int)
        The layer's placement.
    layer_hw : (int, int)
    style : (lo, hi)
    shininess : float
        The Phong exponent p.
    specular : bool
    shadows : sequence of (h, w) float32 arrays or None, optional
        Per-light multipliers (shadowᵢ of docs/format.md §8); None or a None entry is 1.
    terms : callable, optional
        terms(i, light, build) -> term: where the per-light terms come from
        (a cache; :class:`render.Compositor` keeps them so that dragging one light
        recomputes that light alone). Default: build each.
    others : callable, optional
        others(k, build) -> the sum over every light but light k (a cache): when
        exactly light k was rebuilt, T is that plus light k's term alone.
    alpha_rgb : (float, float, float), optional
        With paintings in `inp`: also S and α_FI (:func:`shaded_painting`).

    Returns
    -------
    T : (h, w, 3) float32
    spec : (bh, bw, 3) float32 or None
        Over the lit box (``inp.lit_box``, the bounding box of c > 0); None
        without specular lights or covered pixels.
    rgb, alpha : (h, w, 3), (h, w) float32
        Only with `alpha_rgb` and paintings.
    """
    lo, hi = style
    shadows = shadows or [None] * len(lights)
    built, pending = [], []
    for i, light in enumerate(lights):
        want = bool(specular) and light.specular

        def build(want=want):
            return _empty_term(inp, 1, want)

        term = build() if terms is None else terms(i, light, build)
        if not term.ready:
            pending.append((light, shadows[i], term))
        built.append(term)
    weights = [tuple(float(v) * float(light.intensity) for v in light.colour) for light in lights]
    has_spec = any(t.spec is not None for t in built)
    items = list(zip(built, weights))
    base = pending_base = None
    if others is not None and len(lights) > 1 and len(pending) == 1:
        # one light moved (a drag): the others' sum comes from the cache, then this light is added
        k = next(i for i, t in enumerate(built) if t is pending[0][2])
        base = others(k, lambda: _empty_term(inp, 3, has_spec))
        if not base.ready:  # built now, in the same pass
            pending_base = (base, items[:k] + items[k + 1:])
        items = [items[k]]
    h, w = inp.shape
    out = _empty_term(inp, 3, has_spec)
    T, lit_spec = out.b, out.spec
    paint = alpha_rgb is not None and inp.span is not None
    rgb = _empty((h, w, 3)) if paint else None
    alpha = _empty((h, w)) if paint else None

    def run(rs):
        for light, shadow, term in pending:
            _light_band(inp, rs, light, at, layer_hw, lo, hi, shininess, shadow, term)
        _, lit = _lit_rows(inp, rs)
        if pending_base is not None:
            total, rest = pending_base
            _weighted_sum(total.b[rs], [(t.b[rs], wgt) for t, wgt in rest], None)
            if total.spec is not None and lit is not None:
                _weighted_sum(total.spec[lit], [(t.spec[lit], wgt) for t, wgt in rest if t.spec is not None], None)
        _weighted_sum(T[rs], [(t.b[rs], wgt) for t, wgt in items], None if base is None else base.b[rs])
        if lit_spec is not None and lit is not None:
            # (a sum cached while no light had a highlight has none: light k's switch is not in its key)
            _weighted_sum(lit_spec[lit], [(t.spec[lit], wgt) for t, wgt in items if t.spec is not None],
                          None if base is None or base.spec is None else base.spec[lit])
        if paint:
            _paint_band(inp, rs, T, alpha_rgb, rgb, alpha)

    _banded(h, run)
    for _, _, term in pending:
        term.ready = True
    if pending_base is not None:
        pending_base[0].ready = True
    return (T, lit_spec, rgb, alpha) if paint else (T, lit_spec)


def shaded_painting(inp, T, alpha_rgb):
    """S = D·(1 − T) + B·T and α_FI = alpha(S)·A (docs/format.md §8) over a region.

    Returns
    -------
    rgb : (h, w, 3) float32
    alpha : (h, w) float32
    """
    h, w = inp.shape
    rgb = np.empty((h, w, 3), np.float32)
    alpha = np.empty((h, w), np.float32)
    _banded(h, lambda rs: _paint_band(inp, rs, T, alpha_rgb, rgb, alpha))
    return rgb, alpha


def _paint_band(inp, rs, T, alpha_rgb, rgb, alpha):
    t, out, a = T[rs], rgb[rs], alpha[rs]
    cv2.multiply(inp.span[rs], t, dst=out)  # S = D + (B − D)·T
    cv2.add(out, inp.dark[rs], dst=out)
    cv2.transform(t, _MEAN, dst=a)  # clamp(mean T, 0, 1)
    np.clip(a, 0, 1, out=a)
    cv2.multiply(inp.alpha_span[rs], a, dst=a)
    cv2.add(a, inp.dark_alpha[rs], dst=a)
    if inp.control is not None:
        cv2.multiply(a, alpha_control(inp.control[rs], alpha_rgb), dst=a)
    np.clip(a, 0, 1, out=a)


#: The mean of three channels, for cv2.transform.
_MEAN = np.full((1, 3), 1 / 3)


def light_centre_shift(lights, gain, at, layer_hw):
    """The environment centre's shift −g·(light₀ − layer centre), environment units (v up).

    A directional light 0 counts as sitting at its unit direction's (x, y)
    from the layer centre.

    Examples
    --------
    >>> light_centre_shift([Light(at=(13.5, 1.5))], 0.25, (0, 0), (10, 20))  # m = 10: P (1.4, 0.8), centre (1, 0.5)
    (-0.1, -0.075)
    """
    if not gain or not lights:
        return (0.0, 0.0)
    light = lights[0]
    h, w = layer_hw
    m = min(h, w)
    if light.kind == "point":
        lx, ly, _ = light.position(at, layer_hw)
        dx, dy = lx - w / (2 * m), ly - h / (2 * m)
    else:
        dx, dy, _ = light.unit_direction()
    return (round(-gain * float(dx), 12), round(-gain * float(dy), 12))


def check_shading_params(p, name=lambda key: f"`{key}`"):
    """Check and normalise `lights`, `style` and `alpha_rgb` in place (``resolve_params``).

    The numbers and booleans of docs/format.md §8 (shininess, env_follows_light,
    specular, lights_only) are checked with the others in ``resolve_params``.
    """
    p["lights"] = as_lights(p["lights"])
    lo, hi = V.vector(p["style"], name("style"), 2, lo=-1e3, hi=1e3, what="LO,HI")
    if lo >= hi:
        raise ShapemapError(f"{name('style')} needs LO < HI; got {lo:g},{hi:g}")
    p["style"] = (lo, hi)
    p["alpha_rgb"] = V.vector(p["alpha_rgb"], name("alpha_rgb"), 3, lo=0, hi=1, what="R,G,B")
    return p
