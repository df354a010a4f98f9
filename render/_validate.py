"""One validation layer for every value a user types: numbers, integers, booleans, pairs, choices.

Flags, scene TOML keys, painting sidecars and the studio's JSON all reach the
renderer through :func:`render.resolve_params`, which checks each parameter with
these functions; the commands check their own flags with them too. Each checker
returns the value in its canonical type or raises a one-line
:class:`ShapemapError` naming the value *as the user wrote it*: the caller passes
that spelling as `name` (``"--env-center"`` for a flag, ``"`env_center`"`` for a
TOML or JSON key, see :func:`spell`).

Rules (issue 15 item 4):

- numbers are finite (no nan, no inf) and lie in a stated range; an upper bound
  exists for every number, so ``1e308`` is refused before it reaches an array size;
- booleans are real booleans: TOML ``mirror = "false"`` or ``allow_extreme = "no"``
  is an error, not True;
- integers are whole numbers (``3.0`` is taken, ``3.5`` and ``True`` are not);
- a pair is exactly two of those (a list, a tuple or an array, never a string);
- a choice is one of a fixed set, listed in the message.

Examples
--------
>>> number("0.5", "--a", lo=-1, hi=1)
0.5
>>> number(float("nan"), "--feather", lo=0, hi=1000)
Traceback (most recent call last):
...
shapemaps.render._errors.ShapemapError: --feather must be a finite number; got nan
>>> boolean("false", "`mirror`")
Traceback (most recent call last):
...
shapemaps.render._errors.ShapemapError: `mirror` must be true or false (a boolean); got 'false'
>>> pair([3, 4.0], "`at`", kind=int)
(3, 4)
"""

import math
import numbers as _numbers

import numpy as np

from ._errors import ShapemapError

#: The largest magnitude any pixel position or offset may have (2^24: far beyond any image,
#: small enough that float32 and int32 arithmetic stays exact).
MAX_COORD = float(1 << 24)
#: The longest side, in pixels, of an image a tool makes from scratch (a sketch's --size, an
#: SVG's own size, a mesh's --size); reading images has its own pixel cap.
MAX_SIDE = 16384


def spell(style):
    """How a parameter key is written in messages: a function key -> spelling.

    ``"flag"``: ``env_center`` -> ``--env-center`` (the command line);
    ``"key"``: ``env_center`` -> ```env_center``` (TOML, JSON and Python keywords).
    A callable is returned as it is.

    Examples
    --------
    >>> spell("flag")("env_center"), spell("key")("env_center")
    ('--env-center', '`env_center`')
    """
    if callable(style):
        return style
    if style == "flag":
        return lambda key: "--" + key.replace("_", "-")
    if style in (None, "key"):
        return lambda key: f"`{key}`"
    raise ValueError(f"unknown spelling style {style!r}")


def _show(value):
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _g(x):
    return str(int(x)) if float(x).is_integer() and abs(x) < 1e16 else f"{x:g}"


def _range_text(lo, hi, lo_open, hi_open):
    if lo is not None and hi is not None:
        return f"in {'(' if lo_open else '['}{_g(lo)}, {_g(hi)}{')' if hi_open else ']'}"
    if lo is not None:
        return f"{'>' if lo_open else '>='} {_g(lo)}"
    return f"{'<' if hi_open else '<='} {_g(hi)}"


def _in_range(x, name, lo, hi, lo_open, hi_open, got):
    if ((lo is not None and (x < lo or (lo_open and x == lo)))
            or (hi is not None and (x > hi or (hi_open and x == hi)))):
        raise ShapemapError(f"{name} must be {_range_text(lo, hi, lo_open, hi_open)}; got {got}")


def number(value, name, *, lo=None, hi=None, lo_open=False, hi_open=False):
    """A finite float within [lo, hi] (an open end with `lo_open` / `hi_open`).

    Strings are parsed (a flag's text); booleans are refused (``True`` is not 1.0).

    Examples
    --------
    >>> number(2, "--gloss", lo=0, hi=1e4)
    2.0
    >>> number(0, "--w", lo=0, hi=1, lo_open=True)
    Traceback (most recent call last):
    ...
    shapemaps.render._errors.ShapemapError: --w must be in (0, 1]; got 0
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (_numbers.Real, str, np.generic)):
        raise ShapemapError(f"{name} must be a number; got {_show(value)}")
    try:
        x = float(value)
    except (TypeError, ValueError, OverflowError):
        raise ShapemapError(f"{name} must be a number; got {_show(value)}") from None
    if not math.isfinite(x):
        raise ShapemapError(f"{name} must be a finite number; got {_show(value) if isinstance(value, str) else x}")
    _in_range(x, name, lo, hi, lo_open, hi_open, _g(x))
    return x


def integer(value, name, *, lo=None, hi=None):
    """A whole number within [lo, hi] (``3.0`` and ``"3"`` are taken; ``3.5``, ``True`` are not).

    Examples
    --------
    >>> integer("4", "--denoise-radius", lo=1, hi=100)
    4
    >>> integer(-1, "--denoise-radius", lo=1, hi=100)
    Traceback (most recent call last):
    ...
    shapemaps.render._errors.ShapemapError: --denoise-radius must be in [1, 100]; got -1
    """
    if isinstance(value, (bool, np.bool_)):
        raise ShapemapError(f"{name} must be a whole number; got {_show(value)}")
    if isinstance(value, (int, np.integer)):
        n = int(value)
    else:
        x = number(value, name) if not isinstance(value, str) else None
        if isinstance(value, str):
            try:
                n = int(value.strip())
            except ValueError:
                raise ShapemapError(f"{name} must be a whole number; got {_show(value)}") from None
        elif x != int(x):
            raise ShapemapError(f"{name} must be a whole number; got {x:g}")
        else:
            n = int(x)
    _in_range(n, name, lo, hi, False, False, str(n))
    return n


def boolean(value, name):
    """A real boolean (Python or NumPy ``bool``); strings and numbers are refused.

    Examples
    --------
    >>> boolean(True, "`tile`")
    True
    >>> boolean(1, "`tile`")
    Traceback (most recent call last):
    ...
    shapemaps.render._errors.ShapemapError: `tile` must be true or false (a boolean); got 1
    """
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise ShapemapError(f"{name} must be true or false (a boolean); got {_show(value)}")


def vector(value, name, count, *, kind=float, lo=None, hi=None, lo_open=False, what=None):
    """`count` numbers (`kind` float or int), each finite and in [lo, hi], as a tuple.

    A string ``"A,B,C"`` (a flag's text) is split at the commas; `what` names the
    parts in messages (default ``x, y`` for two).

    Examples
    --------
    >>> vector([1, 0.5, 0.25], "`tint`", 3, lo=0, hi=1, lo_open=True)
    (1.0, 0.5, 0.25)
    """
    items = value.split(",") if isinstance(value, str) else value
    if isinstance(items, np.ndarray):
        items = items.tolist() if items.ndim == 1 else None
    if (not isinstance(items, (list, tuple)) or len(items) != count
            or any(isinstance(v, (bool, np.bool_)) or not isinstance(v, (_numbers.Real, str, np.generic))
                   for v in items)):
        what = what or ("x, y" if count == 2 else f"{count} numbers")
        kind_text = "a pair of numbers" if count == 2 else f"{count} numbers"
        raise ShapemapError(f"{name} must be {kind_text} [{what}]; got {_show(value)}")
    if kind is int:
        return tuple(integer(v, name, lo=lo, hi=hi) for v in items)
    return tuple(number(v, name, lo=lo, hi=hi, lo_open=lo_open) for v in items)


def pair(value, name, *, kind=float, lo=None, hi=None):
    """Two numbers (`kind` float or int), each finite and in [lo, hi], as a tuple.

    A string ``"A,B"`` (a flag's text) is split at the comma.

    Examples
    --------
    >>> pair("1.5,-2", "--env-center")
    (1.5, -2.0)
    >>> pair(5, "`at`", kind=int)
    Traceback (most recent call last):
    ...
    shapemaps.render._errors.ShapemapError: `at` must be a pair of numbers [x, y]; got 5
    """
    return vector(value, name, 2, kind=kind, lo=lo, hi=hi)


def choice(value, name, choices):
    """`value` if it is one of `choices`, else an error listing them.

    Examples
    --------
    >>> choice("clamp", "--edge", ("clamp", "mirror"))
    'clamp'
    >>> choice(3, "`edge`", ("clamp", "mirror"))
    Traceback (most recent call last):
    ...
    shapemaps.render._errors.ShapemapError: `edge` must be one of clamp, mirror; got 3
    """
    try:
        ok = value in choices and isinstance(value, type(next(iter(choices))))
    except TypeError:  # an unhashable value (a list) in a set of choices
        ok = False
    if not ok:
        raise ShapemapError(f"{name} must be one of {', '.join(map(str, choices))}; got {_show(value)}")
    return value


def table(value, name):
    """A TOML table / JSON object (a dict), else a one-line error.

    Examples
    --------
    >>> table(5, "`params`")
    Traceback (most recent call last):
    ...
    shapemaps.render._errors.ShapemapError: `params` must be a table of key = value; got 5
    """
    if not isinstance(value, dict):
        raise ShapemapError(f"{name} must be a table of key = value; got {_show(value)}")
    return value


__all__ = ["MAX_COORD", "MAX_SIDE", "boolean", "choice", "integer", "number", "pair", "spell", "table", "vector"]
