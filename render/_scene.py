"""Multi-layer scenes (docs/format.md §7) from TOML files.

A scene names a background, an environment and any number of layers, back
to front; each layer refracts the composite of everything behind it::

    background = "backgrounds/rocket.png"   # optional: the shipped one
    environment = "environments/coffee.png" # optional: the shipped one
    bits = 16                               # optional: output depth

    [params]            # defaults for every layer: any composite() parameter
    a = 0.5

    [[layers]]
    shape = "bottle/shape.png"
    foreground = "bottle/label.png"         # optional
    environment = "other.png"               # optional, this layer only
    at = [120, 40]
    gloss = 2.0
    blend = "multiply"                      # optional: a blend mode (render/_blend.py, docs/blend.md)

    [[layers]]                              # painted shading (docs/format.md §8, docs/shading.md)
    shape = "bottle/shape.png"
    dark = "bottle/dark.png"                # dark and bright replace `foreground`
    bright = "bottle/bright.png"
    alpha_control = "bottle/regions.png"    # optional, with alpha_rgb = [r, g, b]
    style = [0.0, 1.0]
    # back_map = "bunny_back.png"           # optional: the Snell mode's back (docs/snell.md)
    specular = true
    env_follows_light = 0.25

    [[lights]]                              # scene-wide, up to 16 (render.Light keys)
    kind = "point"
    at = [320, 100]                         # composite pixels (col, row)
    height = 0.5

Relative paths are relative to the TOML file. A file with ``profile =
"mock3d"`` is a Mock3D scene instead (render/_mock3d_scene.py, docs/mock3d.md).
"""

import sys
from dataclasses import dataclass, field
from pathlib import Path

from ._composite import DEFAULTS, Compositor, resolve_params
from ._data import DEFAULT_BACKGROUND, DEFAULT_ENVIRONMENT
from ._errors import ShapemapError
from ._lights import Light, as_lights
from . import _validate as V

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

_LAYER_FILES = ("shape", "foreground", "environment", "gloss_map", "dark", "bright", "alpha_control", "back_map")


@dataclass
class Layer:
    """One layer of a scene: its files and its composite() parameters."""

    shape: Path
    foreground: Path = None
    environment: Path = None
    gloss_map: Path = None
    dark: Path = None
    bright: Path = None
    alpha_control: Path = None
    back_map: Path = None
    params: dict = field(default_factory=dict)


@dataclass
class Scene:
    """A background, an environment and layers, back to front."""

    background: Path
    environment: Path
    layers: list
    bits: int = None
    lights: tuple = ()

    def inputs(self):
        """Every file the scene reads (so an output never overwrites one)."""
        files = [self.background, self.environment]
        for layer in self.layers:
            files += [getattr(layer, k) for k in _LAYER_FILES if getattr(layer, k) is not None]
        return files


def load_scene(path):
    """Read a scene TOML file (see the module docstring for the format).

    Returns
    -------
    Scene, or Mock3DScene for a file with ``profile = "mock3d"`` (render/_mock3d_scene.py)
    """
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ShapemapError(f"{path}: no such file") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ShapemapError(f"{path}: not a valid TOML file ({exc})") from None
    except RecursionError:
        raise ShapemapError(f"{path}: not a valid TOML file (nested too deeply)") from None
    base = path.parent
    profile = doc.pop("profile", "native")
    if profile == "mock3d":
        from ._mock3d_scene import load_mock3d_scene

        return load_mock3d_scene(path, {"profile": profile, **doc})
    if profile != "native":
        raise ShapemapError(f"{path}: `profile` must be \"native\" or \"mock3d\"; got {profile!r}")

    def file(value, what):
        if not isinstance(value, str):
            raise ShapemapError(f"{path}: `{what}` must be a file name")
        p = Path(value)
        return p if p.is_absolute() else base / p

    known = {"background", "environment", "bits", "params", "layers", "lights"}
    extra = set(doc) - known
    if extra:
        raise ShapemapError(f"{path}: unknown key(s) {', '.join(sorted(extra))}; expected {', '.join(sorted(known))}")
    defaults = V.table(doc.get("params", {}), f"{path}: `params`")
    lights = doc.get("lights", [])
    if not isinstance(lights, list):
        raise ShapemapError(f"{path}: `lights` must be [[lights]] tables; got {lights!r}"[:200])
    try:
        lights = tuple(Light.from_dict(V.table(light, f"{path}: light {k + 1} ([[lights]])"))
                       for k, light in enumerate(lights))
        lights = as_lights(lights)
    except ShapemapError as exc:
        raise ShapemapError(f"{path}: [[lights]]: {exc}") from None
    entries = doc.get("layers", [])
    if not isinstance(entries, list):
        raise ShapemapError(f"{path}: `layers` must be [[layers]] tables; got {entries!r}"[:200])
    layers = []
    for i, entry in enumerate(entries):
        V.table(entry, f"{path}: layer {i + 1} ([[layers]])")
        if "shape" not in entry:
            raise ShapemapError(f"{path}: layer {i + 1} has no `shape`")
        files = {k: file(entry[k], f"layers[{i}].{k}") for k in _LAYER_FILES if k in entry}
        params = {**defaults, **{k: v for k, v in entry.items() if k not in _LAYER_FILES}}
        bad = set(params) - set(DEFAULTS)
        if bad:
            raise ShapemapError(f"{path}: layer {i + 1}: unknown parameter(s) {', '.join(sorted(bad))}")
        # fail now, naming the file and the key, not half-way through a render
        resolved = resolve_params({"lights": lights, **params}, names=lambda k, i=i: f"{path}: layer {i + 1}: `{k}`")
        layers.append(Layer(params={k: resolved[k] for k in params}, **files))
    if not layers:
        raise ShapemapError(f"{path}: the scene has no [[layers]]")
    bits = doc.get("bits")
    if bits is not None and (type(bits) is not int or bits not in (8, 16)):
        raise ShapemapError(f"{path}: `bits` must be 8 or 16")
    return Scene(
        background=file(doc["background"], "background") if "background" in doc else DEFAULT_BACKGROUND,
        environment=file(doc["environment"], "environment") if "environment" in doc else DEFAULT_ENVIRONMENT,
        layers=layers,
        bits=bits,
        lights=lights,
    )


#: σ (environment pixels) that a white gloss map gives when no gloss σ is set.
GLOSS_MAP_SIGMA = 8.0


def gloss_from_map(gloss_map, gloss=0.0):
    """Per-pixel gloss σ from a grey map in [0, 1]: map × `gloss` (or × 8 if `gloss` is 0).

    Examples
    --------
    >>> import numpy as np
    >>> gloss_from_map(np.array([[0.0, 0.5]], np.float32))
    array([[0., 4.]], dtype=float32)
    """
    import numpy as np

    grey = np.asarray(gloss_map, np.float32)
    if grey.ndim == 3:
        grey = grey[:, :, :3].mean(axis=2) if grey.shape[2] >= 3 else grey[:, :, 0]
    return (grey * np.float32(gloss if gloss else GLOSS_MAP_SIGMA)).astype(np.float32)


def render_scene(scene):
    """Composite a :class:`Scene` back to front; returns (H, W, 3) float32."""
    from ._format import read_image

    if not isinstance(scene, Scene):
        scene = scene if hasattr(scene, "settings") else load_scene(scene)
        if hasattr(scene, "settings"):  # a Mock3DScene
            return scene.render()
    image = read_image(scene.background)
    environment = read_image(scene.environment)
    for layer in scene.layers:
        env = read_image(layer.environment) if layer.environment is not None else environment
        params = dict(layer.params)
        if layer.gloss_map is not None:
            params["gloss"] = gloss_from_map(read_image(layer.gloss_map), params.get("gloss", 0.0))
        params.setdefault("lights", scene.lights)
        image = Compositor(layer.shape, image, env, layer.foreground, dark=layer.dark, bright=layer.bright,
                           alpha_control=layer.alpha_control, back_map=layer.back_map).render(**params)
    return image
