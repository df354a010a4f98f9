"""photo2shapemap: a shape map from a photo lit by a red and a green light."""

import argparse
import sys
import warnings
from pathlib import Path

from ..render import _validate as V
from .batch import PICTURE_SUFFIXES, add_batch_args, run_batch
from .clitools import (IMAGE_OUTPUTS, SHAPEMAP_OUTPUTS, add_shapemap_output_args, make_parser,
                       progress, run_cli)
from .paintfiles import add_layer_arg, is_paintfile, read_input_codes, read_painting
from .preview import preview as shape_preview

EPILOG = """examples:
  photo2shapemap bottle.jpg -o bottle_shape.png
  photo2shapemap shot.png --clean-plate plate.png --thickness dome --denoise guided -o shape.png
  photo2shapemap shoot/*.jpg -o maps/ --save-mask masks/ --jobs 2      # a batch: maps/<name>_shape.png
"""


def _levels(text):
    if text in ("auto", "global", "silhouette"):
        return text
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) not in (2, 4):
        raise argparse.ArgumentTypeError(
            f"--levels must be auto, global, silhouette, LO,HI or RLO,RHI,GLO,GHI; got {text!r}")
    return values


def _colour(text):
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 3 or not all(0 <= v <= 255 for v in values):
        raise argparse.ArgumentTypeError(f"--key-color must be R,G,B in 0..255; got {text!r}")
    return [v / 255 for v in values]


def build_parser():
    p = make_parser(
        "photo2shapemap",
        "Make a shape map from one photo of an object lit by a red light on one side and a "
        "green light above (or below), each filling a half-space: the photo's linear red and "
        "green are the normal's x and y, up to albedo and exposure (docs/photo2shapemap.md).",
        EPILOG)
    p.add_argument("photo", nargs="+", help="the photo (PNG, JPEG, TIFF; sRGB-encoded unless --input-linear), or an "
                   ".ora/.psd file (its layer named photo, --layer, else its merged image; layers named mask and "
                   "clean plate serve as --mask and --clean-plate); "
                   "several, a folder, a glob or a sequence p_%%04d.png make a batch (-o, --save-mask and "
                   "--preview are then folders)")
    p.add_argument("-o", "--output", required=True,
                   help="output shape map (.png/.tif 16-bit RGBA by default, or .exr, .npy/.npz)")
    add_layer_arg(p, "photo")
    g = p.add_argument_group("object mask (first given wins; default automatic)")
    g.add_argument("--mask", metavar="FILE",
                   help="the object's mask (white = object; grey = partial coverage; an RGBA "
                        "image gives its alpha); same size as the photo")
    g.add_argument("--clean-plate", metavar="FILE",
                   help="the same shot without the object: the mask is where they differ")
    g.add_argument("--auto-mask", choices=("auto", "grabcut", "chroma"), default="auto",
                   help="without --mask/--clean-plate: GrabCut seeded from the image border "
                        "(on a small copy, refined at full size), or a chroma key on "
                        "a flat backdrop; auto keys when the border is one flat colour "
                        "(default: %(default)s)")
    g.add_argument("--key-color", type=_colour, metavar="R,G,B",
                   help="chroma-key backdrop colour in 0..255 (default: the border's median)")
    g.add_argument("--threshold", type=float, metavar="T",
                   help="clean-plate difference or chroma-key distance threshold in [0, 1] "
                        "(default: automatic)")
    g.add_argument("--grabcut-megapixels", type=float, default=0.5, metavar="MP",
                   help="size of the copy GrabCut works on, at most 1 (default: %(default)s; "
                        "its mask is refined at full size)")
    g.add_argument("--no-blue-hint", action="store_true",
                   help="GrabCut: do not use the two-light colour model (bluish or near-black "
                        "pixels start as probable background; a second pass takes out regions "
                        "the lights cannot make, such as a warm backdrop, and a warning names "
                        "the area where the model and the mask disagree); use this when blue "
                        "ambient light reaches the object, or for a very dark object")
    g.add_argument("--feather", type=float, default=1.0, metavar="PX",
                   help="Gaussian sigma in pixels that softens the mask's edge into coverage "
                        "(default: %(default)s; 0 = hard edge)")
    g.add_argument("--save-mask", metavar="PNG", help="also write the coverage as a grey image")
    g = p.add_argument_group("lights and levels")
    g.add_argument("--red-from", choices=("right", "left"), default="right",
                   help="side of the red light (default: %(default)s, format document's +x; the paper's text "
                        "puts it on the left)")
    g.add_argument("--green-from", choices=("top", "bottom"), default="top",
                   help="side of the green light (default: %(default)s)")
    g.add_argument("--input-linear", action="store_true",
                   help="the photo is already linear (e.g. a float .npy render or a linear "
                        "16-bit TIFF): do not undo sRGB")
    g.add_argument("--levels", type=_levels, default="auto", metavar="MODE",
                   help="map each channel's range over the object onto [0, 1]: auto (robust "
                        "0.1/99.9 percentiles per separate object), global (one range for all "
                        "objects), silhouette (fit on the outline), or linear values LO,HI or "
                        "RLO,RHI,GLO,GHI (default: %(default)s)")
    g.add_argument("--denoise", choices=("auto", "none", "guided", "bilateral"), default="auto",
                   help="edge-preserving denoise of red and green: auto estimates the photo's "
                        "noise over the object and smooths only as much as it needs (a bilateral "
                        "filter; nothing on a clean photo), none keeps the photo as it is, guided / "
                        "bilateral use --denoise-radius and --denoise-eps (default: %(default)s)")
    g.add_argument("--denoise-radius", type=int, default=4, metavar="PX",
                   help="guided/bilateral: window radius / spatial sigma (default: %(default)s)")
    g.add_argument("--rim-sigma", type=float, default=None, metavar="PX",
                   help="after denoising, fit a local plane (Gaussian window of this sigma in "
                        "pixels) to red and green in a band 6 px inside the outline, fading out "
                        "over 3 px more (no sparkles at the rim; a sphere's values are kept "
                        "exactly); 0 = off (default: 2.5 when --denoise auto smooths, else 0)")
    g.add_argument("--denoise-eps", type=float, default=1e-3, metavar="EPS",
                   help="guided/bilateral: regularisation in squared linear units (default: %(default)s)")
    g = p.add_argument_group("thickness and outside")
    g.add_argument("--thickness", default=None, metavar="dome|VALUE|FILE",
                   help="blue channel: a constant in [0, 1], 'dome' (0 at the outline, growing "
                        "inwards; a sphere's profile on a disk) or a grey image (default: 0.5)")
    g.add_argument("--blue", type=float, default=None, metavar="VALUE",
                   help="constant thickness, as in the paper (same as --thickness VALUE)")
    g.add_argument("--outside", choices=("yellow", "neutral"), default="yellow",
                   help="what the uncovered area holds: yellow (1, 1, 0) as in the paper, or "
                        "neutral (0.5, 0.5, 0) (default: %(default)s)")
    add_shapemap_output_args(p)
    p.add_argument("-q", "--quiet", action="store_true",
                   help="no progress bar, no warning about an uncertain automatic mask")
    add_batch_args(p)
    return p


def _thickness(args, shape):
    from .. import render

    if args.blue is not None and args.thickness is not None:
        raise render.ShapemapError("give --blue or --thickness, not both")
    if args.blue is not None:
        return args.blue
    text = args.thickness
    if text is None:
        return 0.5
    if text == "dome":
        return "dome"
    try:
        return float(text)
    except ValueError:
        pass
    if not Path(text).is_file():
        raise render.ShapemapError(f"--thickness: {text} is not 'dome', a number or an image file")
    img = render.read_image(text)
    return img[:, :, :3].mean(axis=2) if img.shape[2] >= 3 else img[:, :, 0]


def _check_flags(args):
    """Every number flag in range, in the flag's own words, before any file is read."""
    V.number(args.grabcut_megapixels, "--grabcut-megapixels", lo=0.01, hi=1)
    V.number(args.feather, "--feather", lo=0, hi=1000)
    if args.rim_sigma is not None:
        V.number(args.rim_sigma, "--rim-sigma", lo=0, hi=100)
    V.integer(args.denoise_radius, "--denoise-radius", lo=1, hi=100)
    V.number(args.denoise_eps, "--denoise-eps", lo=0, hi=1, lo_open=True)
    if args.threshold is not None:
        V.number(args.threshold, "--threshold", lo=0, hi=1)
    if args.blue is not None:
        V.number(args.blue, "--blue", lo=0, hi=1)
    if isinstance(args.levels, list):
        for v in args.levels:
            V.number(v, "--levels", lo=-1e6, hi=1e6)
    try:
        constant = float(args.thickness) if args.thickness not in (None, "dome") else None
    except ValueError:
        constant = None
    if constant is not None:
        V.number(args.thickness, "--thickness", lo=0, hi=1)


def _files(args):
    """(inputs, outputs, folders): every file read, every file any option writes."""
    thickness = args.thickness if args.thickness and Path(args.thickness).suffix else None
    return ([args.photo, args.mask, args.clean_plate, thickness],
            [("-o", args.output, SHAPEMAP_OUTPUTS), ("--save-mask", args.save_mask, IMAGE_OUTPUTS), ("--preview", args.preview, IMAGE_OUTPUTS)], ())


def _handle(args):
    from .. import render
    from ..authoring.photo import MaskUncertainWarning, photo_to_shapemap, read_codes

    painting = read_painting(args.photo) if is_paintfile(args.photo) else None
    photo = read_input_codes(args.photo, roles=("photo",), layer=args.layer, painting=painting)
    if photo is None:
        photo = read_codes(args.photo)
    mask = render.read_image(args.mask) if args.mask else _side_layer(painting, "mask")
    plate = render.read_image(args.clean_plate) if args.clean_plate else _side_layer(painting, "clean plate")
    thickness = _thickness(args, photo.shape[:2])
    with progress(total=5, desc="photo2shapemap", quiet=args.quiet) as bar, \
            warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", MaskUncertainWarning)
        sm = photo_to_shapemap(
            photo, mask=mask, clean_plate=plate, auto_mask=args.auto_mask,
            key_color=args.key_color, threshold=args.threshold, red_from=args.red_from,
            green_from=args.green_from, linear=args.input_linear, levels=args.levels,
            denoise=args.denoise, denoise_radius=args.denoise_radius,
            denoise_eps=args.denoise_eps, thickness=thickness, feather=args.feather,
            outside=args.outside, blue_hint=not args.no_blue_hint, rim_sigma=args.rim_sigma,
            max_grabcut_pixels=int(args.grabcut_megapixels * 1e6),
            on_step=lambda label: bar.update(1))
        shown = shape_preview(sm) if args.preview else None
    for w in caught:
        if not issubclass(w.category, MaskUncertainWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        elif not args.quiet:
            print(f"photo2shapemap: warning: {args.photo}: {w.message}", file=sys.stderr)
    render.write_shapemap(args.output, sm, bits=args.bits)
    if args.save_mask:
        render.write_image(args.save_mask, sm.c, bits=8)
    if shown is not None:
        render.write_image(args.preview, shown)
    return 0


def _side_layer(painting, role):
    """The painting's layer named `role` (mask, clean plate) on the canvas, as float; None without one."""
    from ..render._dtype import as_float32

    layer = None if painting is None else painting.role(role)
    return None if layer is None else as_float32(painting.on_canvas(layer))


def main(argv=None):
    """Run photo2shapemap; returns the exit status (2 for bad input, 0 after --help)."""
    return run_cli(build_parser(), _batch, argv)


def _batch(args):
    return run_batch(args, _handle, "_shape", input="photo", extensions=PICTURE_SUFFIXES,
                     also={"save_mask": "_mask.png", "preview": "_preview.png"}, files=_files, check=_check_flags)


if __name__ == "__main__":
    raise SystemExit(main())
