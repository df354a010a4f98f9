"""The renderer's compiled per-pixel passes (render/_kernels.c), in bands of rows.

Each replaces a chain of OpenCV passes whose frame-sized temporaries cost more
than their arithmetic. The extension is optional (setup.py): :data:`AVAILABLE`
is False where it was not built, or was built from another version of the
source, and the callers then take their OpenCV passes, which give the same
values but where a position rounds onto the neighbouring 1/32-pixel step of
remap's grid (tests/test_kernels.py). Calls go through ctypes, which releases
the GIL, so the bands run on the renderer's worker threads at once. Arrays are
checked (and made packed where they are not) before any pointer is passed.
"""

import ctypes
import os
import warnings

import numpy as np

from . import _workers

#: The kernels' interface version; render/_kernels.c's kernels_abi() must return it.
#: Raise both with any change of a kernel's arguments.
ABI = 5


def _load():
    try:
        from . import _kernels
    except ImportError:
        return None
    lib = ctypes.CDLL(_kernels.__file__)
    source = os.path.join(os.path.dirname(__file__), "_kernels.c")
    abi = lib.kernels_abi() if hasattr(lib, "kernels_abi") else None
    stale = os.path.exists(source) and os.path.getmtime(source) > os.path.getmtime(_kernels.__file__)
    if abi != ABI or stale:  # an editable install's extension built from an older _kernels.c
        warnings.warn(f"shapemaps: the compiled passes ({_kernels.__file__}) were built from another version "
                      "of render/_kernels.c; using the OpenCV passes. Rebuild them: pip install -e .",
                      RuntimeWarning, stacklevel=2)
        return None
    p, i64, f32, i32 = ctypes.c_void_p, ctypes.c_int64, ctypes.c_float, ctypes.c_int
    lib.trilinear_maps.argtypes = [p, p, p] + [p, i64, i64] * 3 + [f32, i32, f32, f32, i32, i64, i64, i64] + [p] * 5
    lib.moved_maps.argtypes = ([p, p, p, f32, f32] + [p, i64, i64] * 3 + [f32] * 5 + [i32, f32, f32, i32, i64, i64, i64]
                               + [p] * 6)
    lib.blend_levels.argtypes = [p, p, i64, i32, p, i64, i64, i64, p, i64, i64]
    lib.mix_layer.argtypes = ([p, i64, i64] * 2 + [p, p, i64, p] + [p, i64, i64] * 2 + [p, p, f32, f32]
                              + [p, i64, i64] * 4 + [f32] + [i64] * 4 + [i32] + [i64] * 3 + [p, i64, i64])
    for fn in (lib.trilinear_maps, lib.moved_maps, lib.blend_levels, lib.mix_layer):
        fn.restype = None
    return lib


_LIB = _load()
#: Whether the compiled passes are there (tests set it False to compare with the OpenCV passes).
AVAILABLE = _LIB is not None


def _packed(a, dtype=np.float32):
    """`a` as `dtype` whose channels (the last axis of a 3-D array) lie side by side and
    whose strides are whole elements: `a` itself if so (a view: a box of a frame, the RGB
    of an RGBA image), else a contiguous copy (a planar or reversed image)."""
    item = np.dtype(dtype).itemsize
    if (a.dtype != dtype or (a.ndim == 3 and a.strides[2] != item)
            or any(st % item for st in a.strides) or not a.flags.aligned):
        a = np.ascontiguousarray(a, dtype)
    return a


def _view(a):
    """Pointer, row stride and pixel stride (elements) of a :func:`_packed` array."""
    item = a.itemsize
    if not (a.ndim in (2, 3) and (a.ndim == 2 or a.strides[2] == item) and a.strides[0] % item == 0
            and a.strides[1] % item == 0):
        raise ValueError(f"the compiled passes take packed (h, w[, c]) arrays; got strides {a.strides}")
    return a.ctypes.data, a.strides[0] // item, a.strides[1] // item


def _check(condition, what):
    if not condition:  # (not an assert: these guard the pointers the kernels follow)
        raise ValueError(f"the compiled passes: {what}")


def _out(out, shape):
    """`out` if the kernels can write into it, else a packed array to copy into it after."""
    _check(out.shape == shape and out.dtype == np.float32 and out.flags.writeable, f"out must be float32 {shape}")
    return out if _packed(out) is out else np.empty(shape, np.float32)


def _tables(tables):
    """The three 256-entry level tables (scale, bx, by) as contiguous float32, checked."""
    scale, bx, by = (np.ascontiguousarray(t, np.float32).ravel() for t in tables)
    _check(scale.size == bx.size == by.size == 256, "tables of 256 entries")
    return scale, bx, by


def trilinear_maps(tables, cols, rows, sigma, *, s2max, small, size, mode):
    """Both levels' atlas positions and the upper one's weight for each pixel.

    Parameters
    ----------
    tables : (scale, bx, by), each 256 float32
        Per level, atlas position = b + folded position · scale (_Window._tables).
    cols, rows, sigma : (h, w) float32
        Unfolded positions (image pixels) and blur σ.
    s2max : float
        The largest variance (the top level's); larger ones are clamped to it.
    small : bool
        Whether some σ² may be below 1 (then level 0 is blended towards level 1).
    size : (int, int)
        The image's (rows, cols), for folding.
    mode : int
        0 clamp, 1 reflect, 2 wrap.

    Returns
    -------
    ac0, ar0, ac1, ar1, frac : (h, w) float32
        Atlas columns and rows of the lower and the upper level, the upper's weight
        (recycled arrays).
    """
    scale, bx, by = _tables(tables)
    cols, rows, sigma = (_packed(a) for a in (cols, rows, sigma))
    h, w = cols.shape
    _check(rows.shape == sigma.shape == (h, w), "cols, rows and sigma of one shape")
    outs = [_workers.empty((h, w)) for _ in range(5)]
    views = [x for a in (cols, rows, sigma) for x in _view(a)]

    def band(cut):
        _LIB.trilinear_maps(scale.ctypes.data, bx.ctypes.data, by.ctypes.data, *views, min(s2max, 3e38),
                            int(small), size[0], size[1], mode, cut[0], cut[1], w, *(o.ctypes.data for o in outs))

    _workers.run(band, _workers.bands(h))
    return outs


def moved_maps(tables, origin, dcols, drows, field, *, move, blur, s2max, small, size, mode):
    """:func:`trilinear_maps` at (origin[1] + j + move[0]·dcols, origin[0] + i + move[1]·drows)
    for pixel (i, j), with blur σ = blur[0] + blur[1]·field, without those as arrays; also
    their folded bounds.

    Returns
    -------
    ac0, ar0, ac1, ar1, frac : (h, w) float32
    bounds : (rmin, rmax, cmin, cmax)
        Of the folded positions.
    """
    scale, bx, by = _tables(tables)
    dcols, drows, field = (_packed(a) for a in (dcols, drows, field))
    h, w = field.shape
    _check(dcols.shape == drows.shape == (h, w) and h * w > 0, "dcols, drows and field of one shape, not empty")
    outs = [_workers.empty((h, w)) for _ in range(5)]
    views = [x for a in (dcols, drows, field) for x in _view(a)]
    cuts = _workers.bands(h)
    bounds = np.empty((len(cuts), 4), np.float32)

    def band(i):
        _LIB.moved_maps(scale.ctypes.data, bx.ctypes.data, by.ctypes.data, origin[0], origin[1], *views,
                        move[0], move[1], blur[0], blur[1], min(s2max, 3e38), int(small), size[0], size[1], mode,
                        cuts[i][0], cuts[i][1], w, *(o.ctypes.data for o in outs), bounds[i].ctypes.data)

    _workers.run(band, range(len(cuts)))
    lo, hi = bounds.min(axis=0), bounds.max(axis=0)
    return outs, (float(lo[0]), float(hi[1]), float(lo[2]), float(hi[3]))


def _levels(lower, upper, frac, channels):
    """Two remapped levels and the upper one's weight, checked: what the kernels read whole
    (at least `channels` of at most four stored a pixel)."""
    _check(lower.dtype == upper.dtype == np.uint16 and lower.shape == upper.shape and lower.ndim == 3
           and channels <= lower.shape[2] <= 4 and lower.flags.c_contiguous and upper.flags.c_contiguous,
           f"two levels of uint16 (h, w, {channels} to 4), contiguous")
    frac = np.ascontiguousarray(frac, np.float32)
    _check(frac.shape == lower.shape[:2], "the weight of the levels' (h, w)")
    return lower, upper, frac


def blend_levels(lower, upper, frac, out):
    """out = ((1 − frac)·lower + frac·upper) / 65535 of two remapped uint16 levels.

    `lower`, `upper`: (h, w, stored) uint16, contiguous; `frac`: (h, w) float32;
    `out`: (h, w, channels ≤ stored) float32 (a view will do). Returns `out`.
    """
    _check(out.ndim == 3, "out (h, w, channels)")
    lower, upper, frac = _levels(lower, upper, frac, out.shape[2])
    h, w, stored = lower.shape
    target = _out(out, (h, w, out.shape[2]))
    view = _view(target)

    def band(cut):
        _LIB.blend_levels(lower.ctypes.data, upper.ctypes.data, stored, out.shape[2], frac.ctypes.data,
                          cut[0], cut[1], w, *view)

    _workers.run(band, _workers.bands(h))
    if target is not out:
        out[...] = target
    return out


def _maybe(a):
    return (0, 0, 0) if a is None else _view(a)


def mix_layer(reflection, refraction, f, c, base, out, *, foreground=None, clip=False):
    """The layer over its coverage box, into `out` (docs/format.md §4).

    ``out = α·FI + (1 − α)·(c·(f·reflection + (1 − f)·refraction) + (1 − c)·base)``, exactly
    the base where c = 0 and α = 0, then clipped to [0, 1] if `clip`.

    Parameters
    ----------
    reflection, base : (h, w, 3) float32
    refraction : (h, w, 3) float32, or (lower, upper, frac)
        The image, or two remapped levels ((h, w, stored) uint16 codes, contiguous) and
        the upper one's weight ((h, w) float32), blended as :func:`blend_levels` does.
    f : (h, w) float32, or (t_code, lut0, w0, lut1, w1)
        Fresnel's weight, or looked up as the pass goes: ``w0·lut0[t] + w1·lut1[t]`` for
        (h, w) uint16 codes t and float32 tables of 65536 (lut1 None: ``lut0[t]``).
    c : (h, w) float32
    out : (h, w, 3) float32
        Any strides: a box of a frame.
    foreground : (FI, A, alpha_g, (r0, r1, c0, c1)), optional
        The foreground's colour (h', w', 3) and alpha (h', w') over rows r0:r1 and
        columns c0:c1 of the box; α = alpha_g·A.

    Returns
    -------
    out
    """
    c = _packed(c)
    h, w = c.shape
    reflection, base = _packed(reflection), _packed(base)
    _check(reflection.shape == base.shape == (h, w, 3), "reflection and base (h, w, 3) over c's (h, w)")
    target = _out(out, (h, w, 3))
    if isinstance(refraction, np.ndarray):
        refraction = _packed(refraction)
        _check(refraction.shape == (h, w, 3), "the refraction (h, w, 3)")
        source = [*_view(refraction), 0, 0, 0, 0]
    else:
        lower, upper, frac = refraction = _levels(*refraction, 3)
        _check(lower.shape[:2] == (h, w), "the levels over c's (h, w)")
        source = [0, 0, 0, lower.ctypes.data, upper.ctypes.data, lower.shape[2], frac.ctypes.data]
    if isinstance(f, np.ndarray):
        f = _packed(f)
        _check(f.shape == (h, w), "f over c's (h, w)")
        weight = [*_view(f), 0, 0, 0, 0, 0, 1.0, 0.0]
    else:
        t_code, lut0, w0, lut1, w1 = f
        t_code = _packed(t_code, np.uint16)
        tables = [np.ascontiguousarray(t, np.float32) for t in (lut0, lut1) if t is not None]
        _check(t_code.shape == (h, w) and all(t.shape == (65536,) for t in tables),
               "Fresnel's codes over c's (h, w) and tables of 65536")
        f = (t_code, tables)  # (held until the bands are done)
        weight = [0, 0, 0, t_code.ctypes.data, t_code.strides[0] // 2, t_code.strides[1] // 2,
                  tables[0].ctypes.data, tables[1].ctypes.data if len(tables) > 1 else 0, w0, w1]
    fg, alpha, alpha_g, (r0, r1, c0, c1) = foreground if foreground is not None else (None, None, 0.0, (0, 0, 0, 0))
    if fg is not None:
        fg, alpha = _packed(fg), _packed(alpha)
        _check(fg.shape == (r1 - r0, c1 - c0, 3) and alpha.shape == fg.shape[:2] and 0 <= r0 <= r1 <= h
               and 0 <= c0 <= c1 <= w, "the foreground's box within c's (h, w)")
    args = [*_view(reflection), *source, *weight, *_view(c), *_view(base),
            *_maybe(fg), *_maybe(alpha), alpha_g, r0, r1, c0, c1, int(clip)]
    view = _view(target)

    def band(cut):
        _LIB.mix_layer(*args, cut[0], cut[1], w, *view)

    _workers.run(band, _workers.bands(h))
    if target is not out:
        out[...] = target
    return out
