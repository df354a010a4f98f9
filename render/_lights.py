"""Lights for painted shading (docs/format.md §8): one value shared by every part.

A :class:`Light` is what ``composite``, ``Compositor``, scenes (``[[lights]]``),
the studio and ``shapecomp --light`` hand each other; it is parsed and checked
here and nowhere else. The shading itself (dark/bright paintings, the bright
weight T, specular) is computed from these values by the renderer.

Geometry (docs/format.md §8): a point of a layer of h×w pixels, m = min(h, w), is
P = ((j + 0.5)/m, (h − i − 0.5)/m, 0) in layer shorter sides, x right, y up,
z to the viewer. A point light's `at` is a pixel (col, row) of the composite
(rows down, like a layer's ``at``), so a light stays put when a layer moves;
it sits at that pixel's centre, `height` shorter sides above the layer plane.
A directional light gives the direction towards the light.
"""

import math
import re
from dataclasses import dataclass

import numpy as np

from ._errors import ShapemapError

#: At most this many lights in one render.
MAX_LIGHTS = 16
LIGHT_KINDS = ("point", "directional")
_KIND_ALIASES = {"point": "point", "directional": "directional", "dir": "directional"}
_KEY_ALIASES = {"at": "at", "height": "height", "h": "height", "direction": "direction",
                "dir": "direction", "colour": "colour", "color": "colour", "c": "colour",
                "intensity": "intensity", "i": "intensity", "decay": "decay", "k": "decay",
                "specular": "specular", "radius": "radius", "r": "radius"}
#: The keys of a light in a scene file (``[[lights]]``) and in studio JSON.
LIGHT_KEYS = ("kind", "at", "height", "direction", "colour", "intensity", "decay", "specular", "radius")

LIGHT_SYNTAX = """\
--light KIND[:POSITION][:KEY=VALUE]...  (repeatable, up to 16 lights)
  KIND      point | directional (or dir)
  POSITION  point: COL,ROW[,HEIGHT] in composite pixels (rows down), height in
            layer shorter sides above the layer (default 0.5);
            directional: X,Y,Z towards the light (x right, y up, z to the viewer)
  KEYS      colour=R,G,B (0..1) or colour=#RRGGBB; intensity=I (default 1);
            decay=K (point: I/(1 + K·distance), default 0); specular=on|off;
            radius=R (light radius in layer shorter sides, soft shadows);
            short forms: h= c= i= k= r=
  examples  --light point:320,100            --light point:320,100,0.8:colour=#ffd9b3:i=0.7
            --light dir:1,1,1:specular=off   --light point:at=40,60:height=1:decay=0.5"""


def _number(value, key, *, low=-math.inf, high=math.inf, low_open=False):
    if isinstance(value, bool):
        raise ShapemapError(f"light `{key}` must be a number; got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ShapemapError(f"light `{key}` must be a number; got {value!r}") from None
    if not math.isfinite(v):
        raise ShapemapError(f"light `{key}` must be finite; got {value!r}")
    if v < low or (low_open and v == low) or v > high:
        lo = "(" if low_open else "["
        raise ShapemapError(f"light `{key}` must lie in {lo}{low:g}, {high:g}]; got {v:g}")
    return v


def _vector(value, key, n, **limits):
    if isinstance(value, str):
        value = value.split(",")
    try:
        items = list(value)
    except TypeError:
        raise ShapemapError(f"light `{key}` must be {n} numbers; got {value!r}") from None
    if len(items) != n:
        raise ShapemapError(f"light `{key}` must be {n} numbers; got {value!r}")
    return tuple(_number(v, key, **limits) for v in items)


def hex_rgb(text):
    """``'#RRGGBB'`` (or ``'RRGGBB'``) as three floats in [0, 1]; None if `text` is not that.

    Examples
    --------
    >>> hex_rgb("#ff8000")
    (1.0, 0.5019607843137255, 0.0)
    >>> hex_rgb("1,0,0") is None
    True
    """
    if isinstance(text, str) and re.fullmatch(r"#?[0-9a-fA-F]{6}", text.strip()):
        h = text.strip().lstrip("#")
        return tuple(int(h[k:k + 2], 16) / 255 for k in (0, 2, 4))
    return None


def _colour(value):
    rgb = hex_rgb(value)
    return rgb if rgb is not None else _vector(value, "colour", 3, low=0)


def _bool(value, key):
    if isinstance(value, bool):
        return value
    if isinstance(value, str) and value.lower() in ("on", "off", "true", "false", "yes", "no", "1", "0"):
        return value.lower() in ("on", "true", "yes", "1")
    raise ShapemapError(f"light `{key}` must be true or false (on/off); got {value!r}")


def _light_table(mapping, known):
    """`mapping` if it is a table with only `known` keys; else the error naming the others."""
    if not isinstance(mapping, dict):
        raise ShapemapError(f"a light must be a table of keys; got {mapping!r}")
    unknown = set(mapping) - set(known)
    if unknown:
        raise ShapemapError(f"unknown light key(s) {', '.join(sorted(map(str, unknown)))}; "
                            f"known: {', '.join(known)}")
    return mapping


@dataclass(frozen=True)
class Light:
    """A point or directional light (docs/format.md §8).

    Parameters
    ----------
    kind : {'point', 'directional'}
    at : (float, float)
        Point light: its pixel (col, row) in the composite, rows down.
    height : float, default 0.5
        Point light: height above the layer plane, layer shorter sides.
    direction : (float, float, float)
        Directional light: towards the light, x right, y up, z to the viewer
        (normalised when used).
    colour : (float, float, float), default white
        Linear weights per channel, ≥ 0.
    intensity : float, default 1
    decay : float, default 0
        Point light: the weight is divided by (1 + decay·distance), distance
        in layer shorter sides; it halves at distance 1/decay.
    specular : bool, default True
        Whether this light makes a highlight (when specular is on).
    radius : float, default 0
        Light radius in layer shorter sides (0: hard shadows).

    Examples
    --------
    >>> Light.parse("point:320,100,0.8:colour=#ff8000:i=0.5")
    Light(kind='point', at=(320.0, 100.0), height=0.8, direction=None, colour=(1.0, 0.5019607843137255, 0.0), intensity=0.5, decay=0.0, specular=True, radius=0.0)
    >>> Light.from_dict({"kind": "directional", "direction": [1, 1, 1]}).to_dict()["direction"]
    [1.0, 1.0, 1.0]
    """

    kind: str = "point"
    at: tuple = None
    height: float = 0.5
    direction: tuple = None
    colour: tuple = (1.0, 1.0, 1.0)
    intensity: float = 1.0
    decay: float = 0.0
    specular: bool = True
    radius: float = 0.0

    def __post_init__(self):
        kind = _KIND_ALIASES.get(self.kind) if isinstance(self.kind, str) else None
        if kind is None:
            raise ShapemapError(f"light `kind` must be one of {', '.join(LIGHT_KINDS)}; got {self.kind!r}")
        set_ = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731 (frozen)
        set_("kind", kind)
        if kind == "point":
            if self.at is None:
                raise ShapemapError("a point light needs `at` = (col, row) in composite pixels")
            set_("at", _vector(self.at, "at", 2, low=-1e7, high=1e7))
            set_("direction", None)
        else:
            if self.direction is None:
                raise ShapemapError("a directional light needs `direction` = (x, y, z) towards the light")
            d = _vector(self.direction, "direction", 3, low=-1e7, high=1e7)
            if math.hypot(*d) == 0:
                raise ShapemapError("light `direction` must not be (0, 0, 0)")
            set_("direction", d)
            set_("at", None)
        set_("height", _number(self.height, "height", low=-1e4, high=1e4))
        set_("colour", _colour(self.colour))
        set_("intensity", _number(self.intensity, "intensity", low=0, high=1e6))
        set_("decay", _number(self.decay, "decay", low=0, high=1e6))
        set_("specular", _bool(self.specular, "specular"))
        set_("radius", _number(self.radius, "radius", low=0, high=1e4))

    @classmethod
    def from_dict(cls, mapping):
        """A light from a scene's ``[[lights]]`` table or studio JSON (keys: :data:`LIGHT_KEYS`)."""
        return cls(**_light_table(mapping, LIGHT_KEYS))

    @classmethod
    def parse(cls, text):
        """A light from the compact ``--light`` syntax (:data:`LIGHT_SYNTAX`)."""
        if not isinstance(text, str) or not text.strip():
            raise ShapemapError(f"--light needs KIND[:POSITION][:KEY=VALUE]...; got {text!r}")
        kind, *fields = text.strip().split(":")
        kind = kind.strip().lower()
        if kind not in _KIND_ALIASES:
            raise ShapemapError(f"--light {text!r}: the kind must be point or directional (dir)")
        values = {"kind": _KIND_ALIASES[kind]}
        for n, field in enumerate(fields):
            field = field.strip()
            if "=" not in field:
                if n != 0:
                    raise ShapemapError(f"--light {text!r}: {field!r} must be KEY=VALUE "
                                        f"(only the position comes without a key)")
                parts = field.split(",")
                if values["kind"] == "point":
                    if len(parts) not in (2, 3):
                        raise ShapemapError(f"--light {text!r}: a point light's position is COL,ROW[,HEIGHT]")
                    values["at"] = parts[:2]
                    if len(parts) == 3:
                        values["height"] = parts[2]
                else:
                    values["direction"] = parts
                continue
            key, value = (s.strip() for s in field.split("=", 1))
            if key.lower() not in _KEY_ALIASES:
                raise ShapemapError(f"--light {text!r}: unknown key {key!r}; known: "
                                    f"{', '.join(k for k in LIGHT_KEYS if k != 'kind')}")
            values[_KEY_ALIASES[key.lower()]] = value
        try:
            return cls(**values)
        except ShapemapError as exc:
            raise ShapemapError(f"--light {text!r}: {exc}") from None

    def to_dict(self):
        """The scene-file form: plain lists and numbers (TOML and JSON write it)."""
        out = {"kind": self.kind}
        if self.kind == "point":
            out["at"], out["height"] = list(self.at), self.height
        else:
            out["direction"] = list(self.direction)
        out.update(colour=list(self.colour), intensity=self.intensity, decay=self.decay,
                   specular=self.specular, radius=self.radius)
        return out

    def position(self, at, layer_hw):
        """A point light's position in a layer's units (docs/format.md §8), as a float64 3-vector.

        Parameters
        ----------
        at : (int, int)
            The layer's placement, the composite pixel (x0, y0) of its top-left corner.
        layer_hw : (int, int)
            The layer's (h, w).

        Examples
        --------
        >>> Light(at=(10, 0), height=0.5).position((0, 0), (20, 40))   # m = 20
        array([0.525, 0.975, 0.5  ])
        """
        if self.kind != "point":
            raise ShapemapError("a directional light has no position")
        h, w = layer_hw
        m = min(h, w)
        col, row = self.at[0] - at[0], self.at[1] - at[1]
        return np.array([(col + 0.5) / m, (h - row - 0.5) / m, self.height], np.float64)

    def unit_direction(self):
        """A directional light's direction, normalised (float64 3-vector)."""
        if self.kind != "directional":
            raise ShapemapError("a point light has no single direction")
        d = np.asarray(self.direction, np.float64)
        return d / np.linalg.norm(d)


def as_lights(lights):
    """Check a sequence of lights (:class:`Light`, dicts or ``--light`` strings) and return a tuple.

    Examples
    --------
    >>> as_lights(["point:1,2", {"kind": "dir", "direction": [0, 0, 1]}])[1].kind
    'directional'
    >>> as_lights([])
    ()
    """
    if lights is None:
        return ()
    if isinstance(lights, (Light, dict, str)):
        lights = [lights]
    try:
        lights = list(lights)
    except TypeError:
        raise ShapemapError(f"`lights` must be a list of lights; got {lights!r}") from None
    if len(lights) > MAX_LIGHTS:
        raise ShapemapError(f"at most {MAX_LIGHTS} lights; got {len(lights)}")
    out = []
    for light in lights:
        if isinstance(light, Light):
            out.append(light)
        elif isinstance(light, dict):
            out.append(Light.from_dict(light))
        elif isinstance(light, str):
            out.append(Light.parse(light))
        else:
            raise ShapemapError(f"a light must be a table of keys or a --light string; got {light!r}")
    return tuple(out)


# -- Mock3D's lights (the `mock3d` profile, docs/mock3d_arithmetic.md) ---------------------------

#: At most this many lights in a Mock3D scene (the page's limit).
MOCK3D_MAX_LIGHTS = 14
#: The keys of a light in a Mock3D scene's ``[[lights]]`` (the page's own names).
MOCK3D_LIGHT_KEYS = ("mouseXY", "pointLightDis", "color", "intensity", "decay", "diffuse", "specular")


def _strict_bool(value, key):
    if not isinstance(value, bool):
        raise ShapemapError(f"light `{key}` must be true or false; got {value!r}")
    return value


@dataclass(frozen=True)
class Mock3DLight:
    """A light of the authors' program, Mock3D, as its page holds it (docs/mock3d_arithmetic.md).

    Parameters
    ----------
    mouseXY : (float, float), default (0.3, -0.3)
        The cursor relative to the canvas centre in canvas units, y down; the
        light sits twice as far from the centre.
    pointLightDis : float, default 0.5
        Height above the canvas: the light's z is pointLightDis + 0.05.
    color : (float, float, float), default white
    intensity : float, default 1
        Diffuse weight (the highlight ignores it).
    decay : float, default 0
        The diffuse weight is divided by 1 + 4·decay·distance.
    diffuse, specular : bool, default True
        Whether the light shades the paintings / makes a highlight.

    Examples
    --------
    >>> light = Mock3DLight(mouseXY=(0.25, -0.1))
    >>> light.position()
    (0.5, 0.2, 0.55)
    >>> light.to_light((100, 100)).to_dict()["at"]
    [99.5, 29.5]
    """

    mouseXY: tuple = (0.3, -0.3)
    pointLightDis: float = 0.5
    color: tuple = (1.0, 1.0, 1.0)
    intensity: float = 1.0
    decay: float = 0.0
    diffuse: bool = True
    specular: bool = True

    def __post_init__(self):
        set_ = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731 (frozen)
        set_("mouseXY", _vector(self.mouseXY, "mouseXY", 2, low=-1e4, high=1e4))
        set_("pointLightDis", _number(self.pointLightDis, "pointLightDis", low=0, high=1e4))
        set_("color", _vector(self.color, "color", 3, low=0, high=1e4))
        set_("intensity", _number(self.intensity, "intensity", low=0, high=1e4))
        set_("decay", _number(self.decay, "decay", low=0, high=1e4))
        set_("diffuse", _strict_bool(self.diffuse, "diffuse"))
        set_("specular", _strict_bool(self.specular, "specular"))

    @classmethod
    def from_dict(cls, mapping):
        """A light from a Mock3D scene's ``[[lights]]`` table (keys: :data:`MOCK3D_LIGHT_KEYS`)."""
        _light_table(mapping, MOCK3D_LIGHT_KEYS)
        for key in ("mouseXY", "color"):  # a string would pass _vector's "1,2" form; TOML wants arrays
            if key in mapping and isinstance(mapping[key], str):
                raise ShapemapError(f"light `{key}` must be an array of numbers; got {mapping[key]!r}")
        return cls(**mapping)

    def to_dict(self):
        """The scene-file form."""
        return {"mouseXY": list(self.mouseXY), "pointLightDis": self.pointLightDis, "color": list(self.color),
                "intensity": self.intensity, "decay": self.decay, "diffuse": self.diffuse,
                "specular": self.specular}

    def position(self):
        """The light in the page's canvas units: (2·mx, −2·my, pointLightDis + 0.05), centre at 0."""
        mx, my = self.mouseXY
        return (2 * mx, -2 * my, self.pointLightDis + 0.05)

    def to_light(self, canvas_hw):
        """The nearest :class:`Light` (docs/format.md §8) for a canvas of (h, w) pixels.

        The position maps exactly onto the canvas (col, row); the height, in
        canvas units in Mock3D, becomes layer shorter sides through
        √(h·w)/min(h, w) (exact for a square canvas). Mock3D's decay divides
        by 1 + 4·decay·distance, so the native decay is 4·decay (distances in
        shorter sides; exact for a square). The highlight follows `specular`;
        a light without `diffuse` has no native equivalent (it keeps its
        intensity; :func:`render.mock3d_to_native` notes it).
        """
        h, w = canvas_hw
        x, y, z = self.position()
        scale = math.sqrt(h * w) / min(h, w)
        return Light(kind="point", at=((x + 0.5) * w - 0.5, (0.5 - y) * h - 0.5), height=z * scale,
                     colour=self.color, intensity=self.intensity, decay=4 * self.decay, specular=self.specular)
