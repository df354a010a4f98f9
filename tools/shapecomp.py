"""`shapecomp`: composite a shape-mapped layer (or a scene) over a background."""

import argparse
import os
import sys
import threading
from pathlib import Path

from ..render._blend import BLEND_MODES
from ..render._composite import DEFAULTS, REFLECTION_MODES, Compositor, resolve_params
from ..render._data import DEFAULT_BACKGROUND, DEFAULT_ENVIRONMENT
from ..render._errors import ShapemapError
from ..render._format import image_bits, read_image
from ..render._fresnel import FRESNEL_T_CHOICES
from ..render._io import check_output_path
from ..render._lights import LIGHT_SYNTAX
from ..render._sample import EDGE_MODES
from ..render._scene import gloss_from_map, load_scene, render_scene
from .sequence import MAX_FPS, MOVIE_SUFFIXES, frame_name, parse_sweep, swept_lights, write_sequence
from ..render import _validate as V
from ..render._snell import BACK_MODES, OPTICS_MODES
from .batch import add_batch_args, run_batch
from .paintfiles import (PASS_ORDER, SHADING_PASSES, WRITERS, BlendModeWarning, is_paintfile, picture, picture_bits,
                         refuse_kra, shapecomp_painting, sidecar_path, write_passes)
from .clitools import IMAGE_OUTPUTS, colour, make_parser, pair, progress, run_cli, warnings_in_one_line

EPILOG = """\
examples:
  shapecomp samples/bottle/shape.png -o bottle.png
  shapecomp samples/sphere/shape.png -b photo.jpg -e sky.png --ior 1.5 --gloss 3 --at 120,40 -o out.png
  shapecomp samples/sphere/shape.png --sweep a=-1:1:24 --fps 12 -o sweep.gif
  shapecomp --scene samples/scene.toml -o scene.png
  shapecomp --scene samples/mock3d/ball.toml -o ball.png      # a Mock3D scene (docs/mock3d.md)
  shapecomp --scene samples/mock3d/ball.toml --to-native native.toml
  shapecomp samples/sphere/shape.png --optics snell --ior 1.5 --w 1 --bg-distance 2 --adaptive-blur 0 -o glass.png
  shapecomp shots/*.png -b plates/plate_%04d.png -o comps/ --jobs 2
  shapecomp painting.ora -o result.ora --passes passes/
  shapecomp result.ora --a 0.2 -o again.psd       # a result file is a painting again
  shapecomp samples/bottle/shape.png -f samples/bottle/foreground.png --blend multiply -o multiplied.png
  shapecomp samples/bottle/shape.png -b samples/bottle/bright.png --a 0 --mirror --gloss 12 \\
      --reflection-blend multiply -o lit.png      # the blurred environment illuminates the painting
  shapecomp samples/bottle/shape.png --dark samples/bottle/dark.png --bright samples/bottle/bright.png \\
      --light point:150,60,0.6 --specular --env-follows-light -o lit.png
  shapecomp samples/bottle/shape.png --dark samples/bottle/dark.png --bright samples/bottle/bright.png \\
      --light point:150,60,0.6 --sweep light_angle=0:360:24 -o circling.gif

Without -b and -e the shipped background (a rocket launch photograph) and
environment (a painted photographer's studio, tileable: samples/make_environment.py) are used. Units follow docs/format.md:
--gloss and --translucency are Gaussian sigmas in pixels, --scale is in
layer shorter sides, --at is the layer's top-left corner in background pixels.

painted shading (docs/format.md §8, docs/shading.md): --dark and --bright paintings of
the object are blended by the lights through the shape map's normals, and the
result is the layer's foreground. Lights:
""" + LIGHT_SYNTAX + """
A sweep of light 0: light_x, light_y (composite pixels), light_height, or
light_angle (degrees about the layer's centre: a light circling the object).
"""

# flag name -> composite() keyword, for the parameters passed through as they are
_PASS = ("a", "ior", "alpha_g", "scale", "w", "gloss", "translucency", "adaptive_blur", "fresnel_lo",
         "fresnel_hi", "fresnel_t", "mirror", "no_reflection", "reflection", "env_distance", "env_center",
         "at", "edge", "tile", "linear", "allow_extreme", "optics", "object_depth", "bg_distance", "back", "tint", "density",
         "style", "alpha_rgb", "specular", "shininess", "env_follows_light", "lights_only", "blend", "reflection_blend")


def build_parser():
    p = make_parser("shapecomp", "Composite a shape map's refraction and reflection over a background "
                    "(the equation of docs/format.md §4).", EPILOG)
    p.add_argument("shape", nargs="*",
                   help="shape map (PNG 8/16-bit, TIFF, .npy/.npz), or an .ora/.psd painting whose layers are "
                        "named shape, background, environment, foreground (parameters in a same-name .toml); "
                        "several, a folder, a glob or a sequence frame_%%04d.png make a batch")
    p.add_argument("-b", "--background", help="background image (an .ora/.psd: its merged image), or a "
                   "numbered sequence plate_%%04d.png "
                   "taken frame by frame (default: the shipped photograph)")
    p.add_argument("-e", "--environment", help="environment image, reflected (default: the shipped one)")
    p.add_argument("-f", "--foreground", help="foreground image over the layer, same size as the shape map")
    p.add_argument("-o", "--output",
                   help="output image (.png, .tif: 8/16-bit; .jpg, .webp, .bmp: 8-bit; .exr: half or float, "
                        "linear light; .ora/.psd: the composite, its passes and its inputs as layers, readable "
                        "again as SHAPE); "
                        "with --sweep a .gif, .mp4 or a folder; for a batch, a folder")
    g = p.add_argument_group("refraction")
    a = g.add_mutually_exclusive_group()
    a.add_argument("--a", type=float, default=DEFAULTS["a"], metavar="A",
                   help="index control a = log2(eta) in [-1, 1] (default %(default)s)")
    a.add_argument("--ior", type=float, metavar="ETA", help="index of refraction instead of --a (1.5: glass)")
    g.add_argument("--scale", type=float, default=DEFAULTS["scale"], metavar="S",
                   help="displacement scale, in layer shorter sides (default %(default)s; 1 = the paper's)")
    g.add_argument("--w", type=float, default=DEFAULTS["w"], metavar="W",
                   help="normal flattening in (0, 1] for plane reflection and --fresnel-t nz (default %(default)s)")
    g.add_argument("--translucency", type=float, default=DEFAULTS["translucency"], metavar="T",
                   help="background blur sigma in pixels (default %(default)s)")
    g.add_argument("--adaptive-blur", type=float, metavar="K",
                   help=f"extra blur sigma per pixel of displacement (default {DEFAULTS['adaptive_blur']})")
    g.add_argument("--edge", choices=sorted(EDGE_MODES), default=DEFAULTS["edge"],
                   help="background samples outside the image (default %(default)s)")
    g.add_argument("--allow-extreme", action="store_true", help="let --a leave [-1, 1]")
    g.add_argument("--tint", type=lambda s: colour(s, name="--tint"), default=DEFAULTS["tint"], metavar="R,G,B",
                   help="tinted glass: the refracted background times tint^(d x density), Beer-Lambert, so thick "
                        "parts take the colour (R,G,B in (0, 1] or #RRGGBB; default white: clear)")
    g.add_argument("--density", type=float, default=DEFAULTS["density"], metavar="K",
                   help="how strongly --tint absorbs (default %(default)s)")
    g = p.add_argument_group("reflection")
    r = g.add_mutually_exclusive_group()
    r.add_argument("--mirror", action="store_true", help="reflection only (f = 1)")
    r.add_argument("--no-reflection", action="store_true", help="refraction only (f = 0)")
    g.add_argument("--reflection", choices=REFLECTION_MODES, default=DEFAULTS["reflection"],
                   help="sphere: the paper's (x, y) lookup; plane: an environment plane in front (default %(default)s)")
    g.add_argument("--env-distance", type=float, default=DEFAULTS["env_distance"], metavar="D",
                   help="plane mode: the plane's distance in layer shorter sides (default %(default)s)")
    g.add_argument("--env-center", type=lambda s: pair(s, name="--env-center"), default=DEFAULTS["env_center"],
                   metavar="CX,CY", help="offset of the reflection in environment units, v up (default 0,0)")
    g.add_argument("--gloss", type=float, default=DEFAULTS["gloss"], metavar="G",
                   help="environment blur sigma in environment pixels (default %(default)s)")
    g.add_argument("--gloss-map", metavar="FILE",
                   help="grey image, shape-map size: per-pixel gloss = value x G (x 8 without --gloss)")
    g.add_argument("--reflection-blend", choices=BLEND_MODES, default=DEFAULTS["reflection_blend"], metavar="MODE",
                   help="how the reflection meets the refracted background inside the object, weighted by f: "
                        "normal (the Fresnel mix), multiply (the environment illuminates it), screen, add, ... "
                        f"({', '.join(BLEND_MODES)}; default %(default)s)")
    g = p.add_argument_group("Fresnel")
    g.add_argument("--fresnel-lo", default=DEFAULTS["fresnel_lo"], metavar="CURVE",
                   help="curve t:f,t:f,... for a = -1 (default: Schlick, leaving glass)")
    g.add_argument("--fresnel-hi", default=DEFAULTS["fresnel_hi"], metavar="CURVE",
                   help="curve t:f,t:f,... for a = +1 (default: Schlick, entering glass)")
    g.add_argument("--fresnel-t", choices=FRESNEL_T_CHOICES, default=DEFAULTS["fresnel_t"],
                   help="incidence parameter: euclid |(x,y)|, linf max(|x|,|y|), nz 1 - n_z (default %(default)s)")
    g = p.add_argument_group("physical refraction (docs/snell.md)")
    g.add_argument("--optics", choices=OPTICS_MODES, default=DEFAULTS["optics"],
                   help="artistic: the paper's linear refraction; snell: Snell's law through the object onto a "
                        "background plane, with eta = --ior or 2^a (default %(default)s)")
    g.add_argument("--object-depth", type=float, default=DEFAULTS["object_depth"], metavar="L",
                   help="snell: thickness d = 1 is L layer shorter sides (default %(default)s)")
    g.add_argument("--bg-distance", type=float, default=DEFAULTS["bg_distance"], metavar="D",
                   help="snell: the background plane lies D layer shorter sides behind the layer's middle "
                        "(default %(default)s)")
    g.add_argument("--back", choices=BACK_MODES, default=DEFAULTS["back"],
                   help="snell: back surface = the front mirrored about the mid-plane, or flat (default %(default)s)")
    g.add_argument("--back-map", metavar="FILE",
                   help="snell: the object's back (mesh2shapemap --two-sided writes NAME_back.png): the ray leaves "
                        "through its normal at its depth instead of through the mirrored front")
    g.add_argument("--suggest-a", action="store_true",
                   help="print the artistic a that best matches the snell mode for these --ior, --object-depth, "
                        "--bg-distance, --back, --w, and render the artistic composite with it")
    _add_shadow_args(p)
    g = p.add_argument_group("layer and output")
    g.add_argument("--alpha-g", type=float, default=DEFAULTS["alpha_g"], metavar="G",
                   help="global opacity of the foreground in [0, 1] (default %(default)s)")
    g.add_argument("--at", type=lambda s: pair(s, kind=int, name="--at"), default=DEFAULTS["at"], metavar="X,Y",
                   help="background pixel of the layer's top-left corner (default 0,0)")
    g.add_argument("--blend", choices=BLEND_MODES, default=DEFAULTS["blend"], metavar="MODE",
                   help="blend mode of the layer (glass and foreground) over what lies behind it, W3C formulas; "
                        f"add is a clamped linear dodge ({', '.join(BLEND_MODES)}; default %(default)s)")
    g.add_argument("--tile", action="store_true", help="repeat the shape map over the whole background")
    g.add_argument("--linear", action="store_true", help="composite in linear light (inputs are sRGB)")
    g.add_argument("--bits", type=int, choices=(8, 16, 32),
                   help="output depth (default: the background's); an .exr output is half floats, or floats with 32")
    g.add_argument("--passes", metavar="DIR", help="also write the render passes (composite, background, "
                   "refraction, reflection, foreground, fresnel, coverage, alpha) as PNGs in DIR, at the output's depth")
    g = p.add_argument_group("painted shading (docs/format.md §8, docs/shading.md)")
    g.add_argument("--dark", metavar="FILE", help="the object painted unlit (shape-map size; replaces -f)")
    g.add_argument("--bright", metavar="FILE", help="the object painted fully lit (shape-map size; replaces -f)")
    g.add_argument("--light", action="append", default=[], metavar="SPEC",
                   help="a light, e.g. point:320,100,0.5:colour=#ffd9b3 or dir:1,1,1 (repeatable, up to 16; "
                        "syntax below)")
    g.add_argument("--style", default=DEFAULTS["style"], metavar="LO,HI",
                   help="bright weight clamp((n.l - LO)/(HI - LO), 0, 1) per light (default 0,1: Lambert; "
                        "0.4,0.5: a hard toon edge)")
    g.add_argument("--alpha-control", metavar="PNG",
                   help="region image (shape-map size) whose red, green, blue take the opacities of --alpha-rgb")
    g.add_argument("--alpha-rgb", default=DEFAULTS["alpha_rgb"], metavar="R,G,B",
                   help="opacities of the alpha-control regions, each in [0, 1] (default 1,1,1)")
    g.add_argument("--specular", action=argparse.BooleanOptionalAction, default=DEFAULTS["specular"],
                   help="add each light's Phong highlight to the reflection (so Fresnel carries it); "
                        "per light: specular=off")
    g.add_argument("--shininess", type=float, default=DEFAULTS["shininess"], metavar="P",
                   help="Phong exponent of the highlight (default %(default)g; smaller is wider)")
    g.add_argument("--env-follows-light", type=float, nargs="?", const=0.25, default=DEFAULTS["env_follows_light"],
                   metavar="G", help="the environment's centre follows light 0 with gain G (0.25 without G; "
                                      "default 0: off)")
    g.add_argument("--lights-only", action="store_true",
                   help="write the bright weight T alone over black (where the lights fall)")
    g = p.add_argument_group("scenes and sweeps")
    g.add_argument("--scene", metavar="TOML", help="render a multi-layer scene file instead of SHAPE")
    g.add_argument("--to-native", metavar="TOML", help="with a Mock3D --scene (profile = \"mock3d\"): write the "
                   "nearest native scene, with notes of what has no native equivalent, instead of rendering")
    g.add_argument("--sweep", metavar="NAME=START:STOP:COUNT",
                   help="render COUNT frames with NAME from START to STOP (e.g. a=-1:1:24; "
                        "light_angle=0:360:24 circles light 0)")
    g.add_argument("--fps", type=float, default=24, help="frames per second of a swept GIF/MP4 (default %(default)s)")
    g.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    add_batch_args(p)
    return p


#: The shadow flags (issue 13), passed through as they are.
_PASS_SHADOWS = ("shadows", "light_radius", "shadow_height", "ao", "ao_radius", "bg_shadow")


def _add_shadow_args(p):
    from ..render._shadows import SHADOW_HEIGHTS

    g = p.add_argument_group("shadows of the lights (docs/shading.md)")
    g.add_argument("--shadows", action="store_true",
                   help="cast shadows from each light over the layer (self-shadowing)")
    g.add_argument("--light-radius", type=float, default=DEFAULTS["light_radius"], metavar="R",
                   help="soft shadows: light radius in layer shorter sides for lights without radius= "
                        "(default %(default)s: hard)")
    g.add_argument("--shadow-height", choices=SHADOW_HEIGHTS, default=DEFAULTS["shadow_height"],
                   help="shadows from the relief d*L/2 (--object-depth L) or from the height integrated "
                        "from the field, for maps whose d is flat (default %(default)s)")
    g.add_argument("--ao", type=float, default=DEFAULTS["ao"], metavar="STRENGTH",
                   help="ambient occlusion strength in [0, 1] on the bright weight (default %(default)s: off)")
    g.add_argument("--ao-radius", type=float, default=DEFAULTS["ao_radius"], metavar="R",
                   help="ambient occlusion reach, layer shorter sides (default %(default)s)")
    g.add_argument("--bg-shadow", type=float, default=DEFAULTS["bg_shadow"], metavar="OPACITY",
                   help="the layer's shadow on the background plane --bg-distance behind it, with this "
                        "opacity in [0, 1] (default %(default)s: off)")


def _params(args):
    params = {k: getattr(args, k) for k in _PASS + _PASS_SHADOWS}
    params["lights"] = args.light
    for name in ("ior", "adaptive_blur"):  # None: not given (the library's default applies)
        if params[name] is None:
            params.pop(name)
    return params


def _suggested(shape, params, blur_given, back_map=None):
    """--suggest-a: the artistic parameters closest to the Snell setup in `params` (printed).

    The fit matches displacements only, so the suggestion is rendered as it was
    fitted: without the adaptive blur unless --adaptive-blur was given (a blur
    that grows with a large displacement washes the comparison out).
    """
    from ..render._snell import suggest_a

    p = resolve_params({**params, "optics": "snell"}, names="flag")
    a, err = suggest_a(shape, ior=2.0 ** p["a"], object_depth=p["object_depth"], bg_distance=p["bg_distance"],
                       scale=p["scale"], w=p["w"], back=p["back"], back_map=back_map, return_error=True)
    print(f"suggested a = {a:.4f} at --scale {p['scale']:g} (a*s = {a * p['scale']:.4f})")
    print(f"endpoint error against the Snell lookups: median {err['median']:.2f} px, p90 {err['p90']:.2f} px, "
          f"RMS {err['rms']:.2f} px (the Snell displacement itself: median {err['snell_median']:.2f} px)")
    params = {**params, "optics": "artistic", "a": a}
    params.pop("ior", None)
    if not blur_given:
        params["adaptive_blur"] = 0.0
        print("rendering it as it was fitted: --adaptive-blur 0 (give --adaptive-blur to blur)")
    if abs(a) > 1 and not p["allow_extreme"]:
        params["a"], params["scale"] = (1.0 if a > 0 else -1.0), abs(a) * p["scale"]
        print(f"outside [-1, 1]: rendering with --a {params['a']:g} --scale {params['scale']:.4f} (the same a*s)")
    return params


def _check(args):
    """Every flag, in its own words, before any file is read."""
    p = resolve_params(_params(args), names="flag")
    V.number(args.fps, "--fps", lo=0, hi=MAX_FPS, lo_open=True)
    if args.sweep:
        name, _ = parse_sweep(args.sweep)
        if name.startswith("light_") and not p.get("lights"):
            raise ShapemapError(f"--sweep {name} needs a --light to move")


def _files(args):
    """(inputs, outputs, folders) of one run: every file read, every file any option writes."""
    if args.scene:
        inputs = [args.scene, *load_scene(args.scene).inputs()]
    elif is_paintfile(args.shape or ""):
        inputs = [args.shape, sidecar_path(args.shape), args.background, args.environment, args.foreground,
                  args.gloss_map]
    else:
        inputs = [args.shape, args.background or DEFAULT_BACKGROUND, args.environment or DEFAULT_ENVIRONMENT,
                  args.foreground, args.gloss_map]
    inputs += [getattr(args, k, None) for k in ("dark", "bright", "alpha_control", "back_map")]
    suffix = Path(args.output).suffix.lower()
    outputs, folders = [("-o", args.output, MOVIE_SUFFIXES if args.sweep else (*IMAGE_OUTPUTS, *WRITERS))], []
    if args.sweep and not suffix:
        count = len(parse_sweep(args.sweep)[1])
        outputs = [("--sweep -o", Path(args.output) / frame_name(i)) for i in range(count)]
        folders.append(args.output)
    if args.passes:
        outputs += [("--passes", Path(args.passes) / f"{name}.png") for name in PASS_ORDER + SHADING_PASSES]
        folders.append(args.passes)
    return inputs, outputs, folders


def _run(args):
    if args.passes and (args.scene or args.sweep):
        raise ShapemapError("--passes writes the passes of one layer and one frame; not with --scene or --sweep")
    if args.scene:
        if args.shape:
            raise ShapemapError("give either SHAPE or --scene, not both")
        if args.suggest_a:
            raise ShapemapError("--suggest-a works on one SHAPE, not on a --scene")
        scene = load_scene(args.scene)
        check_output_path(args.output, [args.scene, *scene.inputs()])
        bits = args.bits or scene.bits or image_bits(scene.background)
        _write(args.output, render_scene(scene), bits)
        return 0
    if not args.shape:
        raise ShapemapError("a shape map (SHAPE) or --scene is required")
    if args.back_map and args.optics != "snell":
        raise ShapemapError("--back-map is for --optics snell (the artistic mode has no back)")
    if is_paintfile(args.shape):
        if args.back_map:
            raise ShapemapError("--back-map goes with a shape-map file, not a paint-program file")
        comp, params, bits = shapecomp_painting(args, _params(args))
        return _output(args, comp, params, bits, [args.shape])
    background = args.background or DEFAULT_BACKGROUND
    environment = args.environment or DEFAULT_ENVIRONMENT
    if args.foreground and (args.dark or args.bright):
        raise ShapemapError("-f/--foreground and --dark/--bright exclude each other "
                            "(the lights blend dark and bright into the foreground)")
    inputs = [args.shape, background, environment, args.foreground, args.gloss_map, args.dark, args.bright,
              args.alpha_control, args.back_map]
    refuse_kra(*inputs)
    check_output_path(args.output, inputs)
    for path in inputs:
        if path is not None and not Path(path).is_file():
            raise ShapemapError(f"{path}: no such file")
    comp = over_plate(background, environment,
                      lambda bg, env: Compositor(args.shape, picture(bg), picture(env), picture(args.foreground),
                                                 dark=args.dark, bright=args.bright,
                                                 alpha_control=args.alpha_control, back_map=args.back_map))
    params = _params(args)
    if args.suggest_a:
        params = _suggested(comp.shape, params, blur_given=args.adaptive_blur is not None, back_map=comp.back_map)
    if args.gloss_map:
        params["gloss"] = gloss_from_map(read_image(args.gloss_map), args.gloss)
    bits = args.bits or picture_bits(background)
    return _output(args, comp, params, bits, inputs)


_PLATE = threading.local()


def _file_key(path):
    st = os.stat(path)
    return os.path.realpath(path), st.st_mtime_ns, st.st_size


def over_plate(background, environment, make):
    """``make(background, environment)`` -> Compositor, sharing the last one's plate when the files are the same.

    A batch of shape maps over one plate (or a sequence whose plate does not
    change) then reads the background and the environment and builds their
    blur pyramids once per thread, not once per frame (issue 14); a sequence of
    plates with one environment reads and blurs the environment once. Each
    thread keeps its own last plate; a file that changed on disk is read again.
    """
    key = (_file_key(background), _file_key(environment))
    last = getattr(_PLATE, "last", None)
    if last is not None and last[0] == key:
        return make(last[1].background, last[1].environment).share_plate(last[1])
    if last is not None and last[0][1] == key[1] and key[0] != key[1]:  # a new plate, the same environment
        comp = make(background, last[1].environment).share_plate(last[1], environment_only=True)
    else:
        comp = make(background, environment)
    _PLATE.last = (key, comp)
    return comp


def _to_native(args):
    """--to-native: a Mock3D scene's nearest native scene, written instead of a render."""
    from ..render._mock3d_scene import Mock3DScene, background_file, mock3d_to_native

    if not args.scene or args.shape:
        raise ShapemapError("--to-native converts a Mock3D --scene; give --scene TOML and no SHAPE")
    if args.output:
        raise ShapemapError("--to-native writes a scene file, not an image; leave out -o")
    scene = load_scene(args.scene)
    if not isinstance(scene, Mock3DScene):
        raise ShapemapError(f"{args.scene} is a native scene already (--to-native needs profile = \"mock3d\")")
    for out in (args.to_native, background_file(args.to_native)):
        check_output_path(out, [args.scene, *scene.inputs()])
    mock3d_to_native(scene, args.to_native)
    return 0


def _output(args, comp, params, bits, inputs):
    """Write the sweep, the composite, or the composite with its passes (.ora or --passes)."""
    if args.sweep:
        name, values = parse_sweep(args.sweep)
        if name == "a":
            params.pop("ior", None)
        if name.startswith("light_"):
            frame_params = [{**params, "lights": swept_lights(params["lights"], name, float(v), comp,
                                                              at=resolve_params(params)["at"])} for v in values]
            for fp in (frame_params[0], frame_params[-1]):
                resolve_params(fp, names="flag")
        else:
            flag = V.spell("flag")
            for end in (values[0], values[-1]):  # both ends in range: every frame is (a bad value fails before
                resolve_params({**params, name: float(end)},  # anything is written)
                               names=lambda k: f"--sweep {k}" if k == name else flag(k))
            frame_params = [{**params, name: float(v)} for v in values]
        frames = (comp.render(**fp) for fp in frame_params)
        bar = progress(frames, total=len(values), desc="frames", quiet=args.quiet)
        write_sequence(bar, args.output, fps=args.fps, bits=bits)
        return 0
    if args.passes or Path(args.output).suffix.lower() in WRITERS:
        return write_passes(comp, params, args.output, bits=bits, passes=args.passes, inputs=inputs)
    _write(args.output, comp.render(**params), bits)
    return 0


def _write(path, image, bits):
    from ..render._format import write_image

    if Path(path).suffix.lower() in (".jpg", ".jpeg", ".webp", ".bmp"):
        bits = 8
    write_image(path, image, bits=bits)


def main(argv=None):
    """Entry point of ``shapecomp``; returns the exit status."""
    return run_cli(build_parser(), _batch, argv)


def _batch(args):
    """One composite, or a batch of them (render.batch): NAME.png -> NAME_comp.png; says what it
    wrote unless -q."""
    from ..render._io import WRITTEN
    from .clitools import written_since

    mark = len(WRITTEN)
    with warnings_in_one_line("shapecomp", BlendModeWarning):  # a painting's blend mode with no equivalent
        status = _run_batch(args)
    if status == 0 and not args.quiet:
        print(f"shapecomp: {written_since(mark)}", file=sys.stderr)
    return status


def _run_batch(args):
    if args.to_native:
        _check(args)
        return _to_native(args)
    if not args.output:
        raise ShapemapError("-o/--output is required")
    return run_batch(args, _run, "_comp", input="shape", paired=("background",), also={"passes": ""},
                     files=_files, check=_check)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
