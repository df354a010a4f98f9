"""Mock3D scene files (``profile = "mock3d"``) and their nearest native scene.

A Mock3D scene names the page's six images and sets its uniforms and lights
by the page's own names, so that any tool can write one::

    profile = "mock3d"
    [images]          # paths relative to the TOML file; alpha may be omitted (white)
    dark = "dark.png"
    bright = "bright.png"
    shape = "shape.png"
    reflection = "reflect.jpg"
    refraction = "bg.png"
    alpha = "alpha.png"
    [uniforms]        # the page's names (render.MOCK3D_UNIFORMS); omitted: the page's default
    logIOR = 0.27
    [[lights]]        # 1 to 14; none given: one light with the page's defaults
    mouseXY = [0.34, -0.0746]

:func:`render.load_scene` returns a :class:`Mock3DScene` for such a file and
:func:`render.render_scene` renders it (the shape map's size);
:func:`mock3d_to_native` writes the nearest native scene (docs/format.md §4/§8).
"""

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ._errors import ShapemapError
from ._mock3d import MOCK3D_IMAGES, mock3d_compositor, mock3d_settings

_KEYS = ("profile", "images", "uniforms", "lights")
_REQUIRED = ("dark", "bright", "shape", "reflection", "refraction")


@dataclass
class Mock3DScene:
    """A Mock3D scene: the page's images (paths) and its checked uniforms and lights."""

    images: dict
    settings: object  # Mock3DSettings
    path: Path = None
    bits: int = 8  # the page's output; shapecomp --bits 16 keeps the float result finer

    @property
    def background(self):
        """The refraction image (also the plain background outside the mask)."""
        return self.images["refraction"]

    def inputs(self):
        """Every file the scene reads (so an output never overwrites one)."""
        return [p for p in self.images.values() if p is not None]

    def compositor(self):
        """A :class:`render.Compositor` holding the six images (read now)."""
        im = self.images
        return mock3d_compositor(im["shape"], im["dark"], im["bright"], im["reflection"], im["refraction"],
                                 im.get("alpha"))

    def render(self):
        """The page's picture: (h, w, 3) float32 in [0, 1], the shape map's size."""
        return self.compositor().render(profile="mock3d", mock3d=self.settings)


def load_mock3d_scene(path, doc):
    """A :class:`Mock3DScene` from a parsed TOML document (see the module docstring)."""
    path = Path(path)
    extra = set(doc) - set(_KEYS)
    if extra:
        raise ShapemapError(f"{path}: unknown key(s) {', '.join(sorted(extra))}; a mock3d scene has "
                            f"{', '.join(_KEYS)}")
    images = doc.get("images")
    if not isinstance(images, dict):
        raise ShapemapError(f"{path}: a mock3d scene needs an [images] table ({', '.join(MOCK3D_IMAGES)})")
    extra = set(images) - set(MOCK3D_IMAGES)
    if extra:
        raise ShapemapError(f"{path}: unknown image(s) {', '.join(sorted(extra))}; known: {', '.join(MOCK3D_IMAGES)}")
    files = {}
    for name in MOCK3D_IMAGES:
        if name not in images:
            if name in _REQUIRED:
                raise ShapemapError(f"{path}: [images] has no `{name}` image")
            files[name] = None
            continue
        value = images[name]
        if not isinstance(value, str):
            raise ShapemapError(f"{path}: images.{name} must be a file name; got {value!r}")
        file = Path(value) if Path(value).is_absolute() else path.parent / value
        if not file.is_file():
            raise ShapemapError(f"{path}: the {name} image {file} does not exist")
        files[name] = file
    uniforms = doc.get("uniforms", {})
    if not isinstance(uniforms, dict):
        raise ShapemapError(f"{path}: [uniforms] must be a table of the page's uniforms")
    lights = doc.get("lights")
    if lights is not None and not isinstance(lights, list):
        raise ShapemapError(f"{path}: `lights` must be [[lights]] tables")
    try:
        settings = mock3d_settings({**uniforms, **({} if lights is None else {"lights": lights})})
    except ShapemapError as exc:
        raise ShapemapError(f"{path}: {exc}") from None
    return Mock3DScene(files, settings, path)


# -- the nearest native scene ---------------------------------------------------

def _fresnel_curve(log_ior, u):
    """The page's Fresnel as a native curve f(t), t = |(x, y)| (fresnel_t = euclid), for one logIOR."""
    from ._mock3d import fresnel_weight

    k1, k2 = math.sqrt(1 - u["fresnelB"] ** 2), math.sqrt(1 - u["fresnelC"] ** 2)
    # c = n_z of the half vector of a unit normal d with |d_xy| = t: c = √((1 + √(1 − t²))/2)
    knots = {round(float(v), 4) for v in np.linspace(0, 1, 21)}
    for c in (k1, k2):
        if c >= math.sqrt(0.5):
            knots.add(round(math.sin(2 * math.acos(c)), 4))  # t where the page's piece changes
    t = np.array(sorted(knots))
    c = np.sqrt((1 + np.sqrt(np.clip(1 - t * t, 0, 1))) / 2)
    f = fresnel_weight(c, log_ior=log_ior, fresnel_b=u["fresnelB"], fresnel_c=u["fresnelC"],
                       fresnel_intensity=u["fresnelIntensity"])
    return ",".join(f"{a:.4g}:{b:.4f}" for a, b in zip(t, np.clip(f, 0, 1)))


def background_file(out):
    """Where --to-native writes the refraction image stretched to the canvas, beside `out`."""
    out = Path(out)
    return out.with_name(out.stem + "_background.png")


def native_scene(scene, out):
    """The nearest native scene of a :class:`Mock3DScene`: (TOML dict, notes, background or None).

    Paths are made relative to the folder of `out` (where the native TOML
    will live), or absolute when `out` is None. A refraction image of another size than the shape map comes
    back stretched to the canvas (the native composite has the background's
    size), to be written at :func:`background_file`.
    """
    from ._format import _read_raw, read_image
    from ._mock3d import canvas_st, lookup

    out_dir = None if out is None else Path(out).parent
    m = scene.settings
    u = dict(m.uniforms)
    for file in scene.inputs():  # an unreadable image fails here, before anything is written
        read_image(file)
    shape_raw = _read_raw(scene.images["shape"])
    h, w = shape_raw.shape[:2]
    refraction = read_image(scene.images["refraction"])
    stretched = None
    if refraction.shape[:2] != (h, w):
        stretched = lookup(refraction[..., :3] if refraction.shape[2] >= 3 else refraction, *canvas_st((h, w)))
    notes = []

    def rel(p):
        if out is None:
            return str(Path(p).resolve())
        try:
            return os.path.relpath(Path(p).resolve(), Path(out_dir).resolve())
        except ValueError:  # another drive
            return str(Path(p).resolve())

    kx, ky = 2 * (1 - u["FGscaleX"]), 2 * (1 - u["FGscaleY"])
    k = (kx + ky) / 2
    if kx != ky:
        notes.append(f"FGscaleX {u['FGscaleX']:g} != FGscaleY {u['FGscaleY']:g}: the native plane has one "
                     f"scale; their mean is used")
    if k != 1:
        notes.append(f"FGscale stretches the reflection image by 1/{k:g} about the canvas centre; the native "
                     f"plane spans it once over the layer (only the offsets are scaled: env_distance = "
                     f"{k:g}·FGdis)")
    lights = [light.to_light((h, w)) for light in m.lights]
    dark, bright = scene.images["dark"], scene.images["bright"]
    style = (u["styleBright"], u["styleDark"])
    if style[0] > style[1]:
        dark, bright, style = bright, dark, (style[1], style[0])
        notes.append("styleBright > styleDark (lit where the surface turns away): dark and bright are "
                     "swapped and style reversed, exact for one white light of intensity 1 without decay")
    elif style[0] == style[1]:
        style = (style[0], style[0] + 1e-6)
        notes.append("styleBright = styleDark (a hard terminator): style is widened by 1e-6")
    params = {
        "a": u["logIOR"],
        "scale": u["BGdis"],
        "w": 0.5,
        "adaptive_blur": 0.0,
        "reflection": "plane",
        "env_distance": k * u["FGdis"] * (1 if u["reflMap"] == 1 else 0.5),
        "env_center": [0.0 - u["FGshiftX"], 0.0 - u["FGshiftY"]],
        "fresnel_t": "euclid",
        "fresnel_lo": _fresnel_curve(-1.0, u),
        "fresnel_hi": _fresnel_curve(1.0, u),
        "style": list(style),
        "alpha_rgb": [u["alphaR"], u["alphaG"], u["alphaB"]],
        "specular": any(light.specular for light in m.lights),
        "shininess": 200.0,
        "env_follows_light": k / 4,
        "lights_only": u["lightsOnly"],
    }
    notes += [
        "the page's normal is the half vector of the map's (2·rgb − 1); native reads x, y from r, g "
        "((r − 128)/127) and the blue channel as thickness d, with n from docs/format.md §3 (w = 0.5 matches the "
        "half vector near the centre)",
        f"refraction: Ergun's 2·BGdis·dir_xy/dir_z becomes the paper's a·s·d·(x, y) with a = logIOR, "
        f"s = BGdis (equal near the centre of a square canvas; the page's grows towards the rim, the "
        f"native one falls with d)",
        "reflection: the page flips every coordinate outside [0, 1] to 1 − fract(c); the native "
        "environment wraps (tiles)",
        "Fresnel: the page's piecewise-linear curve in n_z is resampled as curves in t = |(x, y)|, blended "
        "by a as the page blends by (logIOR + 1)/2 (exact in a for each t)",
        "the page's diffuse alpha is dark.a·(1 − T.a) + bright.a·T.a with T.a = 1 + Σ weights; native "
        "blends the paintings' alpha by clamp(mean T, 0, 1)",
        "the page's highlight ignores intensity and decay; the native one is scaled by intensity",
        "outside the mask the page shows the refraction image only; native also paints the dark/bright "
        "paintings wherever their alpha is above 0",
    ]
    if u["reflMap"] == 2:
        notes.append("reflMap 2 (hemisphere, rc += n_xy/n_z·FGdis) has no native mode: a plane at half the "
                     "distance matches it near the centre")
    if h != w:
        notes.append(f"the canvas is {w}x{h}: the page's offsets are in canvas widths (x) and heights (y), "
                     f"native ones in shorter sides; light heights are scaled by √(h·w)/min(h, w)")
    if any(not light.diffuse for light in m.lights):
        notes.append("a light with diffuse = false (highlight only) has no native equivalent: it lights the "
                     "paintings too")
    if scene.images.get("alpha") is None:
        notes.append("no alpha-control image: the page takes white, so alpha_rgb multiplies everywhere; "
                     "native without alpha_control does not apply alpha_rgb")
    if u["checkFresnel"]:
        notes.append("checkFresnel (reflection white, refraction black) has no native scene equivalent; "
                     "use shapecomp --passes for the fresnel pass")
    if shape_raw.ndim == 2 or shape_raw.shape[2] in (1, 3):
        notes.append("the shape map has no alpha: the page's mask is 1 everywhere, native coverage is "
                     "c = 1 where the blue channel is above 0")
    layer = {"shape": rel(scene.images["shape"]), "dark": rel(dark), "bright": rel(bright)}
    if scene.images.get("alpha") is not None:
        layer["alpha_control"] = rel(scene.images["alpha"])
    background = scene.images["refraction"]
    if stretched is not None and out is not None:
        background = background_file(out)
        notes.append(f"the refraction image is {refraction.shape[1]}x{refraction.shape[0]}; the page stretches "
                     f"it over the {w}x{h} canvas and a native composite has its background's size, so "
                     f"{background.name} holds it stretched")
    doc = {"background": rel(background), "environment": rel(scene.images["reflection"]),
           "bits": 8, "layers": [{**layer, **params}], "lights": [light.to_dict() for light in lights]}
    return doc, notes, stretched


def mock3d_to_native(scene, out):
    """Write the nearest native scene of a Mock3D scene to `out` (TOML), its notes as comments.

    Returns
    -------
    notes : list of str
        What has no native equivalent (also at the top of the file).
    """
    import tomli_w

    from ._io import atomic_write_bytes

    from ._format import image_bits, write_image

    out = Path(out)
    doc, notes, stretched = native_scene(scene, out)
    if stretched is not None:
        write_image(background_file(out), stretched, bits=image_bits(scene.images["refraction"]))
    name = scene.path.name if scene.path is not None else "a mock3d scene"
    head = [f"# The nearest native scene (docs/format.md §4/§8) of {name}, written by shapecomp --to-native.",
            "# What has no native equivalent:"]
    head += [f"#  - {n}" for n in notes]
    atomic_write_bytes(out, ("\n".join(head) + "\n\n" + tomli_w.dumps(doc)).encode("utf-8"))
    return notes


def mock3d_native_scene(scene):
    """The nearest native scene in memory: (render.Scene, background or None), for the studio.

    The scene's paths are absolute; a refraction image of another size than
    the shape map comes back stretched to the canvas as the second value (to
    use in place of ``Scene.background``).
    """
    from ._lights import as_lights
    from ._scene import Layer, Scene

    doc, _notes, stretched = native_scene(scene, None)
    entry = dict(doc["layers"][0])
    files = {k: Path(entry.pop(k)) for k in ("shape", "dark", "bright", "alpha_control") if k in entry}
    entry["env_center"] = tuple(entry["env_center"])
    layer = Layer(params=entry, **files)
    return Scene(background=Path(doc["background"]), environment=Path(doc["environment"]), layers=[layer],
                 bits=doc["bits"], lights=as_lights(doc["lights"])), stretched
