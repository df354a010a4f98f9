"""Fresnel curves (docs/format.md §4): piecewise-linear f(t), blended by the index control a."""

import numpy as np

from ._errors import ShapemapError

#: f₊, the a = +1 curve (η = 2, entering glass; Schlick with R₀ = 1/9).
FRESNEL_HI = "0:0.111,0.5:0.111,0.7:0.113,0.8:0.120,0.9:0.162,0.95:0.248,0.98:0.404,1:1"
#: f₋, the a = −1 curve (η = 0.5, leaving glass; total internal reflection from t = 0.5).
FRESNEL_LO = "0:0.111,0.3:0.111,0.4:0.120,0.45:0.162,0.48:0.283,0.5:1,1:1"

FRESNEL_T_CHOICES = ("euclid", "linf", "nz")


def parse_curve(curve, *, name="`curve`"):
    """Parse a Fresnel curve ``'t:f,t:f,...'`` into control points.

    Parameters
    ----------
    curve : str or (K, 2) array_like
        Control points with t strictly increasing from 0 to 1 and f in [0, 1].
    name : str
        Used in error messages as it is (e.g. ``'`fresnel_hi`'`` or ``'--fresnel-hi'``).

    Returns
    -------
    points : (K, 2) float64
        Columns t and f.

    Examples
    --------
    >>> parse_curve("0:0,0.6:0,0.62:1,1:1")[:, 1]
    array([0., 0., 1., 1.])
    """
    if isinstance(curve, str):
        try:
            pts = [tuple(float(v) for v in item.split(":")) for item in curve.replace(" ", "").split(",")]
        except ValueError:
            pts = None
        if pts is None or any(len(p) != 2 for p in pts):
            raise ShapemapError(f"{name} must look like 't:f,t:f,...' (e.g. '0:0.1,1:1'); got {curve!r}")
        points = np.array(pts, dtype=np.float64)
    else:
        try:
            points = np.asarray(curve, dtype=np.float64)
        except (TypeError, ValueError):
            raise ShapemapError(f"{name} must be 't:f,t:f,...' or (K, 2) control points; got {curve!r}"[:200]) from None
        if points.ndim != 2 or points.shape[1] != 2:
            raise ShapemapError(f"{name} must be (K, 2) control points; got shape {points.shape}")
    t, f = points[:, 0], points[:, 1]
    if len(t) < 2 or not np.isfinite(points).all():
        raise ShapemapError(f"{name} needs at least two finite control points")
    if np.any(np.diff(t) <= 0):
        raise ShapemapError(f"{name}: t must be strictly increasing; got {t.tolist()}")
    if t[0] != 0 or t[-1] != 1:
        raise ShapemapError(f"{name}: t must run from 0 to 1; got {t[0]:g} to {t[-1]:g}")
    if f.min() < 0 or f.max() > 1:
        raise ShapemapError(f"{name}: f must lie in [0, 1]")
    return points


def blend_curves(lo, hi, a):
    """The curve f(t, a) = ((1 − a)/2)·f₋(t) + ((1 + a)/2)·f₊(t), as control points.

    A convex blend of two piecewise-linear curves is piecewise linear on the
    union of their breakpoints, so the result is exact, not resampled.

    Examples
    --------
    >>> blend_curves("0:0,1:1", "0:1,1:1", 0.0)
    array([[0. , 0.5],
           [1. , 1. ]])
    """
    lo, hi = parse_curve(lo, name="`fresnel_lo`"), parse_curve(hi, name="`fresnel_hi`")
    t = np.union1d(lo[:, 0], hi[:, 0])
    f = (1 - a) / 2 * np.interp(t, lo[:, 0], lo[:, 1]) + (1 + a) / 2 * np.interp(t, hi[:, 0], hi[:, 1])
    return np.column_stack([t, np.clip(f, 0, 1)])


def fresnel_weight(t, a, *, lo=FRESNEL_LO, hi=FRESNEL_HI):
    """Evaluate the Fresnel weight f for incidence parameter `t` and index control `a`.

    Parameters
    ----------
    t : array_like of float in [0, 1]
    a : float
        The index control; −1 gives f₋, +1 gives f₊.
    lo, hi : str or (K, 2) array_like
        The a = −1 and a = +1 curves.

    Returns
    -------
    f : ndarray of float32 in [0, 1]

    Examples
    --------
    >>> fresnel_weight([0.0, 0.5, 1.0], 1.0)
    array([0.111, 0.111, 1.   ], dtype=float32)
    """
    curve = blend_curves(lo, hi, a)
    return np.interp(np.asarray(t, np.float64), curve[:, 0], curve[:, 1]).astype(np.float32)


def fresnel_lut(a, lo, hi, size=65536):
    """The blended curve tabulated at t = k / (size − 1), float32 (size,)."""
    curve = blend_curves(lo, hi, a)
    return np.interp(np.linspace(0, 1, size), curve[:, 0], curve[:, 1]).astype(np.float32)
