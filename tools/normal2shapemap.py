"""normal2shapemap: a shape map from an ordinary tangent-space normal map."""

import sys
import warnings
from pathlib import Path

from .batch import PICTURE_SUFFIXES, add_batch_args, run_batch
from .clitools import (IMAGE_OUTPUTS, SHAPEMAP_OUTPUTS, add_shapemap_output_args, make_parser,
                       progress, run_cli)
from .paintfiles import add_layer_arg, read_input_codes
from .preview import preview as shape_preview

#: Layer names a normal map goes by in a painting.
ROLES = ("normal map", "normalmap", "normal", "normals")

EPILOG = """examples:
  normal2shapemap sprite_normal.png -o sprite_shape.png
  normal2shapemap rock_n.tga --convention directx --thickness inflate -o rock_shape.png
  normal2shapemap sprites/*_n.png -o shapes/ --jobs 2      # a batch: shapes/<name>_shape.png
"""


def build_parser():
    p = make_parser(
        "normal2shapemap",
        "Make a shape map from a tangent-space normal map (Blender, Substance, game engines, "
        "sprite tools): x, y are the unit normal's image-plane part, d a thickness, c the "
        "object's coverage (docs/normal2shapemap.md).",
        EPILOG)
    p.add_argument("normalmap", nargs="+", help="the normal map: 8- or 16-bit PNG, TIFF, TGA or JPEG, or an "
                   ".ora/.psd file (its layer named normal map, --layer, else its merged image); several, "
                   "a folder, a glob or a sequence n_%%04d.png make a batch (-o and --preview are then folders)")
    p.add_argument("-o", "--output", required=True,
                   help="output shape map (.png/.tif 16-bit RGBA by default, or .exr, .npy/.npz)")
    add_layer_arg(p, "normal map")
    p.add_argument("--convention", choices=("opengl", "directx"), default="opengl",
                   help="green grows upwards (opengl: Blender, Substance's OpenGL preset, docs/format.md §1) "
                        "or downwards (directx: Unreal, 3ds Max) (default: %(default)s)")
    p.add_argument("--mask", metavar="FILE",
                   help="the object's coverage (white = object; an RGBA image gives its alpha); "
                        "default: the map's alpha, else everything but the flat (0.5, 0.5, 1) or "
                        "black colour connected to the border")
    p.add_argument("--thickness", default="normal-z", metavar="normal-z|inflate|VALUE|FILE",
                   help="blue channel: normal-z (the normal's z, small at silhouettes, as in the "
                        "paper), inflate (a sphere-like profile from the object's outline, as "
                        "sketch2shapemap does), a constant in [0, 1], or a grey image "
                        "(default: %(default)s)")
    p.add_argument("--allow-non-unit", action="store_true",
                   help="convert a map whose vectors are far from unit length (normally refused: "
                        "it may not be a normal map) with a warning")
    add_shapemap_output_args(p)
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar or warnings")
    add_batch_args(p)
    return p


def _thickness(text):
    from .. import render

    if text in ("normal-z", "inflate"):
        return text
    try:
        float(text)
    except ValueError:
        pass
    else:
        return render.validate.number(text, "--thickness", lo=0, hi=1)
    if not Path(text).is_file():
        raise render.ShapemapError(
            f"--thickness: {text} is not normal-z, inflate, a number or an image file")
    img = render.read_image(text)
    return img[:, :, :3].mean(axis=2) if img.shape[2] >= 3 else img[:, :, 0]


def _files(args):
    """(inputs, outputs, folders): every file read, every file any option writes."""
    thickness = args.thickness if Path(args.thickness).suffix else None
    return [args.normalmap, args.mask, thickness], [("-o", args.output, SHAPEMAP_OUTPUTS), ("--preview", args.preview, IMAGE_OUTPUTS)], ()


def _handle(args):
    from .. import render
    from ..authoring.normalmap import NormalMapWarning, normalmap_to_shapemap
    from ..authoring.photo import read_codes

    thickness = _thickness(args.thickness)  # a bad constant fails before the map is read
    codes = read_input_codes(args.normalmap, roles=ROLES, layer=args.layer)
    if codes is None:
        codes = read_codes(args.normalmap)
    if codes.shape[2] < 3:
        raise render.ShapemapError(f"{args.normalmap}: a normal map must be an RGB or RGBA "
                                   f"image; this one has {codes.shape[2]} channel(s)")
    mask = render.read_image(args.mask) if args.mask else None
    with progress(total=2, desc="normal2shapemap", quiet=args.quiet) as bar:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            # JPEG's chroma subsampling bleeds the object's colour into the flat
            # border: 10 codes instead of 3 (docs/normal2shapemap.md).
            jpeg = Path(args.normalmap).suffix.lower() in (".jpg", ".jpeg")
            sm = normalmap_to_shapemap(codes, convention=args.convention, mask=mask,
                                       thickness=thickness, allow_non_unit=args.allow_non_unit,
                                       tolerance=10 / 127 if jpeg else None)
        bar.update(1)
        shown = shape_preview(sm) if args.preview else None
        bar.update(1)
    for w in caught:
        if not issubclass(w.category, NormalMapWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        elif not args.quiet:
            print(f"normal2shapemap: warning: {w.message}", file=sys.stderr)
    render.write_shapemap(args.output, sm, bits=args.bits)
    if shown is not None:
        render.write_image(args.preview, shown)
    return 0


def main(argv=None):
    """Run normal2shapemap; returns the exit status (2 for bad input, 0 after --help)."""
    return run_cli(build_parser(), _batch, argv)


def _batch(args):
    return run_batch(args, _handle, "_shape", input="normalmap", also={"preview": "_preview.png"},
                     extensions=PICTURE_SUFFIXES, files=_files)


if __name__ == "__main__":
    raise SystemExit(main())
