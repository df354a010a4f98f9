"""The studio's state: the inputs, render workers with cached compositors, export.

All rendering goes through :class:`render.Compositor`; nothing here evaluates
the compositing equation. A render worker ("slot") owns its compositors, so two
requests render in parallel without sharing a cache (NumPy and OpenCV release
the GIL). A reduced-size preview has its own compositor over downscaled inputs;
when the image is larger than the preview, the full-size compositor is shared
by the workers (one full-size cache in memory, renders of it take turns).
"""

import collections
import dataclasses
import io
import math
import queue
import threading
import zipfile

import cv2
import numpy as np

from .. import render

from ._inputs import LAYER_SLOTS, PAINTING_SLOTS, SLOTS, Input, encode_png, load_input, quantize
from ._views import COLORMAPS, VIEWS, false_colour

#: Pixels of the preview rendered while the artist drags (the full size when smaller).
PREVIEW_PIXELS = 1_000_000
#: Clients whose latest request id is remembered (least recently seen forgotten first).
MAX_CLIENTS = 256
SIZES = ("preview", "full")
#: Preview levels: level k renders 1 / 2**k of the preview's pixels (the page picks one while dragging,
#: by how fast pictures come back; see studio/static/app.js).
PREVIEW_LEVELS = (0, 1, 2)
_THUMB = 256


def curve_text(points):
    """Control points (K, 2) as the 't:f,t:f,...' text render.parse_curve reads back exactly."""
    return ",".join(f"{float(t)!r}:{float(f)!r}" for t, f in np.asarray(points, np.float64))


def to_json(value):
    """A composite() parameter value as JSON (tuples as lists, curves as text)."""
    if isinstance(value, render.Light):
        return value.to_dict()
    if isinstance(value, tuple):
        return [to_json(v) for v in value]
    if isinstance(value, np.ndarray):
        return curve_text(value) if value.ndim == 2 and value.shape[1] == 2 else value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


def params_from_json(data):
    """composite() keyword arguments from the page's JSON; keys render does not know are dropped.

    Examples
    --------
    >>> params_from_json({"a": 0.2, "at": [3.0, 4.0], "zoom": 2})["at"]
    (3, 4)
    """
    if not isinstance(data, dict):
        raise render.ShapemapError("`params` must be an object")
    params = {k: v for k, v in data.items() if k in render.DEFAULTS and k != "ior" and v is not None}
    if "at" in params:  # the page's drag gives fractional pixels
        at = render.validate.pair(params["at"], "`at`", lo=-render.validate.MAX_COORD, hi=render.validate.MAX_COORD)
        params["at"] = tuple(int(round(v)) for v in at)
    resolved = render.resolve_params(params)  # a bad value fails here, naming the key (render/_validate.py)
    return {k: resolved[k] if k in ("at", "env_center") else v for k, v in params.items()}


class _Prepared:
    """Compositors for one generation of the inputs at one size."""

    def __init__(self, inputs, factor):
        shape, bg = inputs["shape"].value, inputs["background"].value
        env = inputs["environment"].value
        layer = {slot: inputs[slot].value if inputs.get(slot) is not None else None for slot in LAYER_SLOTS}
        self.factor = factor
        if factor != 1:
            h, w = shape.shape
            H, W = bg.shape[:2]
            lw, lh = max(1, round(w * factor)), max(1, round(h * factor))
            shape = render.ShapeMap(_resize(shape.data, lw, lh))
            bg = _resize(bg, max(1, round(W * factor)), max(1, round(H * factor)))
            layer = {slot: None if v is None or slot == "back_map" else _resize(v, lw, lh) for slot, v in layer.items()}
            if inputs.get("back_map") is not None:  # depths are in shorter sides: a smaller copy keeps them
                layer["back_map"] = render.BackMap(_resize(inputs["back_map"].value.data, lw, lh))
        self.gloss_map = layer["gloss_map"]
        self.comp = render.Compositor(shape, bg, env, layer["foreground"], dark=layer["dark"], bright=layer["bright"],
                                      alpha_control=layer["alpha_control"], back_map=layer["back_map"])
        self.shape = self.comp.shape

    def scaled(self, params):
        """Parameters in this size's pixels: placement and translucency shrink with the image.

        With a gloss map, gloss becomes render's per-pixel σ (``render.gloss_from_map``, as in scenes).
        """
        p = dict(params)
        if self.gloss_map is not None:
            p["gloss"] = render.gloss_from_map(self.gloss_map, p.get("gloss", render.DEFAULTS["gloss"]))
        if self.factor == 1:
            return p
        x, y = p.get("at", render.DEFAULTS["at"])
        p["at"] = (int(round(x * self.factor)), int(round(y * self.factor)))
        p["translucency"] = float(p.get("translucency", render.DEFAULTS["translucency"])) * self.factor
        # a point light sits at a composite pixel: the same place in the smaller picture (pixel centres)
        p["lights"] = tuple(dataclasses.replace(light, at=tuple((v + 0.5) * self.factor - 0.5 for v in light.at))
                            if light.kind == "point" else light
                            for light in render.as_lights(p.get("lights", ())))
        return p

    def render(self, params, view):
        p = self.scaled(params)
        if view == "composite":
            return self.comp.render(**p), None
        if view == "lights":  # the bright weight T alone over black (the authors' "show lights only")
            return self.comp.render(**{**p, "lights_only": True}), None
        resolved = render.resolve_params(p)
        fresnel = self.comp.render_passes(**p)["fresnel"] if view == "f" else None
        return false_colour(view, self.shape, self.comp.background, resolved, fresnel=fresnel, unit=self.factor)


def _resize(image, width, height):
    out = cv2.resize(np.ascontiguousarray(image), (width, height), interpolation=cv2.INTER_AREA)
    return out[:, :, None] if out.ndim == 2 else out


class Studio:
    """Inputs, parameters and render workers behind the page.

    Parameters
    ----------
    inputs : dict
        slot name ('shape', 'background', 'environment', 'foreground', 'gloss_map')
        -> :class:`studio._inputs.Input` (foreground and gloss map may be missing).
    params : dict, optional
        Initial composite() parameters (e.g. from a scene file).
    preview_pixels : int
        Size of the preview rendered while dragging.
    workers : int
        Renders that may run at once (one compositor cache each).
    max_pixels : int, optional
        Largest input accepted, in pixels (default: the toolkit's cap, render.max_pixels()).
    """

    def __init__(self, inputs, *, params=None, preview_pixels=PREVIEW_PIXELS, workers=2,
                 max_pixels=None, max_upload=64 << 20):
        self._inputs = {}
        self.preview_pixels = int(preview_pixels)
        self.max_pixels = None if max_pixels is None else int(max_pixels)
        self.max_upload = int(max_upload)
        self.notes = []
        self._lock = threading.Lock()
        self._generation = 0
        self._latest = collections.OrderedDict()  # client token -> latest request id, at most MAX_CLIENTS
        self._thumbs = {}
        for slot in SLOTS:
            self._inputs[slot] = inputs.get(slot)
        for slot in ("shape", "background", "environment"):
            if self._inputs[slot] is None:
                raise render.ShapemapError(f"the studio needs a {slot}")
        self._check_layer_inputs()
        self.params = render.resolve_params(params_from_json({k: to_json(v) for k, v in (params or {}).items()}))
        self._full_lock = threading.Lock()
        self._full_cache = {}
        self._slots = queue.Queue()
        for _ in range(max(1, int(workers))):
            self._slots.put({})

    # -- inputs ----------------------------------------------------------------
    def _check_layer_inputs(self):
        """Drop a foreground or gloss map that no longer matches the shape map; returns a note or None."""
        shape, notes = self._inputs["shape"], []
        for slot in LAYER_SLOTS:
            item = self._inputs[slot]
            if item is not None and item.size != shape.size:
                self._inputs[slot] = None
                notes.append(f"the {slot.replace('_', ' ')} ({item.size[0]}x{item.size[1]}) does not match the "
                             f"shape map ({shape.size[0]}x{shape.size[1]}) and was removed")
        return "; ".join(notes) or None

    def set_input(self, slot, data, name):
        """Replace an input with decoded `data` (bytes); returns a note for the page or None."""
        return self.put_input(slot, load_input(data, slot, name=name, max_pixels=self.max_pixels))

    def put_input(self, slot, new):
        """Replace an input with a decoded :class:`Input`; returns a note for the page or None."""
        shape = self._inputs["shape"]
        if slot in LAYER_SLOTS and new.size != shape.size:
            raise render.ShapemapError(f"{new.name}: the {slot.replace('_', ' ')} is {new.size[0]}x{new.size[1]} "
                                       f"but the shape map is {shape.size[0]}x{shape.size[1]}; they must match")
        with self._lock:
            self._inputs[slot] = new
            note = self._check_layer_inputs()
            # dark/bright paintings replace the foreground (render refuses both), and the other way round
            others = ("foreground",) if slot in PAINTING_SLOTS else PAINTING_SLOTS if slot == "foreground" else ()
            dropped = [o for o in others if self._inputs[o] is not None]
            for o in dropped:
                self._inputs[o] = None
            if dropped:
                what = " and ".join(f"the {o}" for o in dropped)
                why = "dark and bright paintings replace the foreground" if slot in PAINTING_SLOTS else \
                    "a foreground replaces the dark and bright paintings"
                note = "; ".join(filter(None, [note, f"{what} was removed ({why})"]))
            self._generation += 1
            self._thumbs.clear()
        return note

    def clear(self, slot):
        """Remove an optional input (foreground, gloss map, dark, bright, alpha control)."""
        if slot not in LAYER_SLOTS:
            raise render.ShapemapError(f"only the foreground, the gloss map, the dark or bright painting or the "
                                       f"alpha control can be removed, not {slot!r}")
        with self._lock:
            self._inputs[slot] = None
            self._generation += 1
            self._thumbs.clear()

    def inputs(self):
        with self._lock:
            return dict(self._inputs), self._generation

    def preview_factor(self, level=0):
        """Linear scale of a preview at `level` (1 / 2**level of the preview's pixels) against the full size."""
        w, h = self._inputs["background"].size
        return min(1.0, math.sqrt(self.preview_pixels / (w * h))) * 2 ** (-level / 2)

    def state(self):
        """What the page needs to build itself (JSON-ready)."""
        inputs, generation = self.inputs()
        return {
            "defaults": {k: to_json(v) for k, v in render.DEFAULTS.items()},
            "params": {k: to_json(v) for k, v in self.params.items()},
            "choices": {"fresnel_t": list(render.FRESNEL_T_CHOICES),
                        "reflection": list(render.REFLECTION_MODES),
                        "edge": list(render.EDGE_MODES),
                        "optics": list(render.OPTICS_MODES),
                        "back": list(render.BACK_MODES),
                        "shadow_height": ["thickness", "field"],
                        "blend": list(render.BLEND_MODES),
                        "reflection_blend": list(render.BLEND_MODES)},
            "inputs": {slot: None if i is None else {"name": i.name, "width": i.size[0], "height": i.size[1],
                                                    "bits": i.bits}
                       for slot, i in inputs.items()},
            "generation": generation,
            "views": {k: {"label": v[0], "colormap": v[1], "unit": v[2]} for k, v in VIEWS.items()},
            "colormaps": {k: [[p, c] for p, c in v] for k, v in COLORMAPS.items()},
            "preview_factor": self.preview_factor(),
            "preview_levels": [self.preview_factor(k) for k in PREVIEW_LEVELS],
            "max_upload": self.max_upload,
            "notes": list(self.notes),
        }

    def thumbnail(self, slot):
        """PNG bytes of an input, at most 256 pixels wide (the shape map's encoding as RGB)."""
        inputs, generation = self.inputs()
        item = inputs.get(slot) if slot in SLOTS else None
        if item is None:
            raise KeyError(slot)
        key = (slot, generation)
        if key not in self._thumbs:
            image = item.value
            if slot == "back_map":  # its normal and front depth as RGB
                image = (render.encode_back_map(np.clip(image.data, -2, 2))[:, :, :3] >> 8).astype(np.uint8)
            else:
                image = render.encode_shapemap(image, bits=8)[:, :, :3] if slot == "shape" else quantize(image, 8)
            if image.ndim == 3 and image.shape[2] == 2:  # grey + alpha: the grey
                image = image[:, :, 0]
            w, h = item.size
            if w > _THUMB:
                image = cv2.resize(image, (_THUMB, max(1, round(h * _THUMB / w))), interpolation=cv2.INTER_AREA)
            self._thumbs[key] = encode_png(image)
        return self._thumbs[key]

    # -- rendering ---------------------------------------------------------------
    @staticmethod
    def _prepared(cache, inputs, generation, factor):
        key = (generation, factor)
        if key not in cache:
            for old in [k for k in cache if k[0] != generation]:
                del cache[old]
            cache[key] = _Prepared(inputs, factor)
        return cache[key]

    def render(self, params, *, view="composite", size="full", level=0, client=None, request_id=None):
        """Render a view; returns (image (H, W, 3) float32, value range or None), or None when superseded.

        A preview is rendered at :meth:`preview_factor` (`level`) of the full
        size. A request whose `request_id` is older than one this `client`
        already started is skipped: a stale picture must never follow a newer one.
        """
        if view not in VIEWS:
            raise render.ShapemapError(f"unknown view {view!r}; expected one of {', '.join(VIEWS)}")
        if size not in SIZES:
            raise render.ShapemapError(f"`size` must be 'preview' or 'full'; got {size!r}")
        if level not in PREVIEW_LEVELS or isinstance(level, bool):
            raise render.ShapemapError(f"`level` must be one of {', '.join(map(str, PREVIEW_LEVELS))}; got {level!r}")
        slot_cache = self._slots.get()
        try:
            if request_id is not None:
                with self._lock:
                    if request_id < self._latest.get(client, -math.inf):
                        return None
                    self._latest[client] = request_id
                    self._latest.move_to_end(client)
                    while len(self._latest) > MAX_CLIENTS:
                        self._latest.popitem(last=False)
            inputs, generation = self.inputs()
            preview = self.preview_factor()
            if size == "full" and preview < 1:
                # a large image: one full-size compositor shared by the workers, so memory stays
                # one full-size cache plus a small preview cache per worker
                with self._full_lock:
                    return self._prepared(self._full_cache, inputs, generation, 1.0).render(params, view)
            factor = self.preview_factor(level) if size == "preview" else 1.0
            return self._prepared(slot_cache, inputs, generation, factor).render(params, view)
        finally:
            self._slots.put(slot_cache)

    def probe(self, params, col, row):
        """The map's values at full-size background pixel (col, row), and t, f and the offset there.

        t is the Fresnel parameter of docs/format.md §4 (shown to place the pixel on the
        curves); f is the renderer's own (its Fresnel pass).
        """
        inputs, _ = self.inputs()
        sm = inputs["shape"].value
        p = render.resolve_params(params)
        x0, y0 = p["at"]
        h, w = sm.shape
        i, j = int(row) - y0, int(col) - x0
        if p["tile"]:
            i, j = i % h, j % w
        if not (0 <= i < h and 0 <= j < w):
            return {"inside": False}
        x, y, d, c = (float(v) for v in sm.data[i, j])
        if p["fresnel_t"] == "euclid":
            t = min(1.0, math.hypot(x, y))
        elif p["fresnel_t"] == "linf":
            t = min(1.0, max(abs(x), abs(y)))
        else:  # 1 − n_z of docs/format.md §3's normal
            wx, wy = p["w"] * x, p["w"] * y
            nz = math.sqrt(max(0.0, 1 - wx * wx - wy * wy))
            t = 1 - nz / max(1.0, math.hypot(wx, wy, nz))
        # f as the renderer gives it: its Fresnel pass over this one pixel (f depends on nothing else)
        pixel = render.Compositor(sm.data[i:i + 1, j:j + 1], np.zeros((1, 1, 3), np.float32),
                                  np.ones((2, 2, 3), np.float32))
        one = {k: v for k, v in params.items() if k not in ("at", "tile", "gloss", "translucency")}
        f = float(pixel.render_passes(**one)["fresnel"][0, 0])
        offset = abs(p["a"]) * p["scale"] * min(h, w) * d * math.hypot(x, y)
        return {"inside": True, "col": j, "row": i, "x": x, "y": y, "d": d, "c": c, "t": t, "f": f,
                "offset": offset}

    # -- export ------------------------------------------------------------------
    def default_bits(self):
        return self.inputs()[0]["background"].bits

    def export_png(self, params, bits=None):
        """PNG bytes of the full-size composite, as ``render.write_image`` would write it."""
        bits = bits or self.default_bits()
        if bits not in (8, 16):
            raise render.ShapemapError(f"`bits` must be 8 or 16; got {bits!r}")
        image, _ = self.render(params, size="full")
        return encode_png(quantize(image, bits))

    def scene_toml(self, params, bits, files):
        """The scene file of the current state (see render/_scene.py), as text."""
        import tomli_w

        resolved = render.resolve_params(params)
        layer = {"shape": files["shape"]}
        for slot in LAYER_SLOTS:
            if slot in files:
                layer[slot] = files[slot]
        for key, value in resolved.items():
            if key in ("ior", "lights", "lights_only") or value is None:
                continue
            layer[key] = to_json(value)
        doc = {"bits": bits, "background": files["background"], "environment": files["environment"],
               "layers": [layer]}
        if resolved["lights"]:
            doc["lights"] = [light.to_dict() for light in resolved["lights"]]
        header = ("# shapestudio scene: `shapecomp --scene scene.toml -o out.png` reproduces the studio's\n"
                  "# exported PNG exactly (the images are the studio's decoded inputs, stored losslessly).\n")
        return header + tomli_w.dumps(doc)

    def export_bundle(self, params, bits=None):
        """Zip bytes: scene.toml and the input images it names."""
        bits = bits or self.default_bits()
        inputs, _ = self.inputs()
        files, blobs = {}, {}
        for slot in SLOTS:
            item = inputs.get(slot)
            if item is None:
                continue
            name, data = item.bundle_file(slot)
            files[slot], blobs[name] = name, data
        toml = self.scene_toml(params, bits, files)
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
            for name, data in {"scene.toml": toml.encode(), **blobs}.items():
                info = zipfile.ZipInfo(name, date_time=(2026, 1, 1, 0, 0, 0))
                info.external_attr = 0o644 << 16
                info.compress_type = zipfile.ZIP_DEFLATED
                zf.writestr(info, data)
        return buf.getvalue()


def studio_from_files(shape, background=None, environment=None, foreground=None, *, gloss_map=None, scene=None,
                      dark=None, bright=None, alpha_control=None, back_map=None, lights=None, **kwargs):
    """A :class:`Studio` from files the user named (paths), or the shipped samples.

    With `scene` (a TOML path) the scene's top layer (with its foreground,
    gloss map, paintings and alpha control) and the scene's lights are edited
    and the layers below it are baked into the background (16-bit), so the
    bundle the studio exports reproduces what it shows. `lights` (render.Light
    values, dicts or ``--light`` texts) are the starting lights otherwise.
    """
    from pathlib import Path

    def read(path, slot):
        path = Path(path)
        if not path.is_file():
            raise render.ShapemapError(f"{path}: no such file")
        return load_input(path.read_bytes(), slot, name=path.name, max_pixels=kwargs.get("max_pixels"))

    params = None
    layer_files = {"foreground": foreground, "gloss_map": gloss_map, "dark": dark, "bright": bright,
                   "alpha_control": alpha_control, "back_map": back_map}
    if scene is not None:
        if shape is not None:
            raise render.ShapemapError("give either SHAPE or --scene, not both")
        sc, stretched = render.load_scene(scene), None
        if isinstance(sc, render.Mock3DScene):  # the studio edits its nearest native scene (docs/mock3d.md)
            from ..render._mock3d_scene import mock3d_native_scene

            sc, stretched = mock3d_native_scene(sc)
        top = sc.layers[-1]
        shape = top.shape
        layer_files = {slot: getattr(top, slot, None) for slot in LAYER_SLOTS}
        environment = top.environment or sc.environment
        params = dict(top.params)
        if getattr(sc, "lights", None):
            params["lights"] = sc.lights
        if len(sc.layers) > 1:
            from ._inputs import input_from_array

            below = render.render_scene(render.Scene(sc.background, sc.environment, sc.layers[:-1],
                                                     lights=getattr(sc, "lights", ())))
            bg = input_from_array(below, "background", name=f"{Path(scene).name} (layers below the top)")
        elif stretched is not None:
            from ._inputs import input_from_array

            bg = input_from_array(stretched, "background", name=f"{Path(scene).name} (refraction, stretched)")
        else:
            bg = read(sc.background, "background")
        inputs = {"shape": read(shape, "shape"), "background": bg, "environment": read(environment, "environment")}
    else:
        if shape is None:
            shape, default_fg = _sample_paths()
            if foreground is None and dark is None and bright is None:
                layer_files["foreground"] = default_fg
        inputs = {"shape": read(shape, "shape") if not isinstance(shape, Input) else shape,
                  "background": read(background or render.DEFAULT_BACKGROUND, "background"),
                  "environment": read(environment or render.DEFAULT_ENVIRONMENT, "environment")}
        if lights:
            params = {"lights": render.as_lights(lights)}
    for slot, path in layer_files.items():
        if path is not None:
            inputs[slot] = read(path, slot)
    if inputs.get("foreground") is not None and (inputs.get("dark") is not None or inputs.get("bright") is not None):
        raise render.ShapemapError("give either a foreground or dark/bright paintings, not both")
    return Studio(inputs, params=params, **kwargs)


def _sample_paths():
    """The shipped bottle sample (shape map, foreground) or, without the samples folder, a sphere."""
    from pathlib import Path

    bottle = Path(__file__).resolve().parents[1] / "samples" / "bottle"
    if (bottle / "shape.png").is_file():
        return bottle / "shape.png", bottle / "foreground.png" if (bottle / "foreground.png").is_file() else None
    n = 256
    v, u = (np.mgrid[0:n, 0:n].astype(np.float32) + 0.5) / n * 2 - 1
    r2 = u * u + v * v
    inside = r2 < 1
    sm = render.ShapeMap.from_channels(u * inside, -v * inside, np.sqrt(np.maximum(0, 1 - r2)) * inside,
                                       inside.astype(np.float32))
    raw = render.encode_shapemap(sm, bits=16)
    return Input(name="sphere (generated)", raw=raw, value=render.ShapeMap(render.decode_shapemap(raw))), None
