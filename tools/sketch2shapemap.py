"""`sketch2shapemap`: a shape map from a sketched outline (Lumo-style diffusion)."""

import sys

from ..render import ShapemapError
from ..render import _validate as V
from .batch import PICTURE_SUFFIXES, add_batch_args, run_batch
from .clitools import (IMAGE_OUTPUTS, SHAPEMAP_OUTPUTS, add_shapemap_output_args, make_parser,
                       progress, run_cli)
from .paintfiles import add_layer_arg, read_input_codes
from .preview import preview as shape_preview

EPILOG = """\
examples:
  sketch2shapemap samples/sketch/drop.png -o drop_map.png --preview drop_preview.png
  sketch2shapemap samples/sketch/icon.svg -o icon_map.png --size 512 --margin 16 --gamma 0.7
  sketch2shapemap samples/sketch/fish_lines.png -o fish.png --close-gaps 4 \\
      --creases samples/sketch/fish_creases.png --crease-sign -0.6
  sketch2shapemap drawings/ -o maps/ --jobs 2      # a batch: maps/<name>_shape.png

Inputs: a filled silhouette (alpha, dark on light or light on dark: the border
decides, and what was found is reported), a line drawing whose closed outlines
enclose the parts (each enclosed region is one part, grown to the middle of its
strokes), or an SVG (filled paths and shapes, holes, both fill rules,
transforms, viewBox). x, y are the outward boundary normal diffused inwards
(Laplace), d is Poisson inflation, c the antialiased coverage (docs/format.md §2).
"""


def _thickness(values):
    if values == ["inflate"]:
        return "inflate"
    if len(values) == 2 and values[0] == "flat":
        try:
            return float(values[1])
        except ValueError:
            pass
    raise ShapemapError(f"--thickness must be 'inflate' or 'flat K'; got {' '.join(values)!r}")


def build_parser():
    from ..authoring.sketch._options import FILL_RULES, MODES, SOLVERS

    p = make_parser("sketch2shapemap", "Make a shape map (x, y = outward normal diffused from the "
                    "outline, d = inflated thickness, c = coverage; docs/format.md §2) from a sketch.", EPILOG)
    p.add_argument("sketch", nargs="+", help="PNG/TIFF/JPEG silhouette or line drawing, an .svg file, or an "
                   ".ora/.psd painting (its layer named sketch, --layer, else its merged image); several, "
                   "a folder, a glob or a sequence s_%%04d.png make a batch (-o and --preview are then folders)")
    p.add_argument("-o", "--output", required=True, help="shape map to write (.png, .tif, .exr, .npy, .npz)")
    g = p.add_argument_group("reading the sketch")
    g.add_argument("--mode", choices=MODES, default="auto",
                   help="raster input: a filled silhouette, or lines whose enclosed regions are the "
                        "parts; auto takes thin ink (mean width <= max(8 px, 4%% of the shorter "
                        "side)) for lines (default auto)")
    add_layer_arg(g, "sketch")
    g.add_argument("--invert", action="store_true",
                   help="swap shape and background (e.g. a light shape on a light border)")
    g.add_argument("--close-gaps", type=int, default=0, metavar="N",
                   help="line drawings: close gaps of up to N px in the strokes (default 0)")
    g.add_argument("--size", type=int, metavar="PX",
                   help="SVG: longer side of the output in px (default: the SVG's own size)")
    g.add_argument("--margin", type=int, metavar="PX", help="SVG: empty border in px (default 0)")
    g.add_argument("--fill-rule", choices=FILL_RULES,
                   help="SVG: override every element's fill-rule (default: as the file says)")
    g = p.add_argument_group("shape")
    g.add_argument("--edge-strength", type=float, default=1.0, metavar="S",
                   help="length of (x, y) on the outline, in (0, 1]; smaller flattens the rim (default 1)")
    g.add_argument("--thickness", nargs="+", default=["inflate"], metavar="MODE",
                   help="'inflate' (Poisson, default) or 'flat K' for a constant d = K")
    g.add_argument("--gamma", type=float, default=0.5,
                   help="inflation profile d = max·(h/max h)^gamma; 0.5 makes a disk a sphere (default 0.5)")
    g.add_argument("--max-thickness", type=float, default=1.0, metavar="D",
                   help="d at the thickest point of each part, in [0, 1] (default 1)")
    g.add_argument("--creases", metavar="FILE",
                   help="crease strokes (PNG the sketch's size, or SVG on the same canvas): the "
                        "normal turns across them")
    g.add_argument("--crease-sign", type=float, default=1.0, metavar="S",
                   help="+1 ridge (normals point away from the stroke on both sides), -1 valley; "
                        "|S| < 1 softens the fold (default 1)")
    g = p.add_argument_group("output")
    add_shapemap_output_args(g)
    g.add_argument("--solver", choices=SOLVERS, default="auto",
                   help="amg: multigrid (geometric coarse grids, pyamg Ruge-Stueben at the bottom); "
                        "direct: sparse LU (slow when large); auto: direct below 20000 unknowns (default)")
    g.add_argument("-q", "--quiet", action="store_true", help="no progress bar, no report")
    add_batch_args(p)
    return p


def check_flags(args):
    """Every number flag in range, in the flag's own words, before any file is read."""
    if args.size is not None:
        V.integer(args.size, "--size", lo=4, hi=V.MAX_SIDE)
    margin = 0 if args.margin is None else V.integer(args.margin, "--margin", lo=0, hi=V.MAX_SIDE)
    if args.size is not None and args.size - 2 * margin < 4:
        raise ShapemapError(f"--size {args.size} leaves no room inside --margin {margin} (2 x margin + 4 at least)")
    V.integer(args.close_gaps, "--close-gaps", lo=0, hi=1000)
    V.number(args.edge_strength, "--edge-strength", lo=0, hi=1, lo_open=True)
    V.number(args.gamma, "--gamma", lo=0, hi=100, lo_open=True)
    V.number(args.max_thickness, "--max-thickness", lo=0, hi=1)
    sign = V.number(args.crease_sign, "--crease-sign", lo=-1, hi=1)
    if sign == 0:
        raise ShapemapError("--crease-sign must not be 0 (+1 ridge, -1 valley)")
    thickness = _thickness(args.thickness)
    if thickness != "inflate":
        V.number(thickness, "--thickness flat K", lo=0, hi=1)
    return thickness


def files(args):
    """(inputs, outputs, folders): every file read, every file any option writes."""
    return [args.sketch, args.creases], [("-o", args.output, SHAPEMAP_OUTPUTS), ("--preview", args.preview, IMAGE_OUTPUTS)], ()


def handle(args):
    from .. import render
    from ..authoring.sketch import read_creases, sketch_to_shapemap

    thickness = check_flags(args)
    with progress(total=4, desc="sketch2shapemap", quiet=args.quiet) as bar:
        sketch = _read(args)
        if not args.quiet:
            print(f"{args.sketch}: {sketch.description}", file=sys.stderr)
        creases = None
        if args.creases:
            creases = read_creases(args.creases, sketch.shape, svg_transform=sketch.svg_transform)
        bar.update()
        sm = sketch_to_shapemap(sketch, edge_strength=args.edge_strength, thickness=thickness,
                                gamma=args.gamma, max_thickness=args.max_thickness, creases=creases,
                                crease_sign=args.crease_sign, solver=args.solver,
                                progress=lambda stage: bar.update())
        preview = shape_preview(sm) if args.preview else None
    # everything is computed before anything is written
    render.write_shapemap(args.output, sm, bits=args.bits)
    if preview is not None:
        render.write_image(args.preview, preview)
    return 0


def _read(args):
    from ..authoring.sketch import read_sketch, sketch_from_image
    from ..render._dtype import as_float32

    codes = read_input_codes(args.sketch, roles=("sketch",), layer=args.layer)
    if codes is None:
        return read_sketch(args.sketch, mode=args.mode, invert=args.invert, close_gaps=args.close_gaps,
                           size=args.size, margin=args.margin, fill_rule=args.fill_rule)
    if args.size is not None or args.margin is not None or args.fill_rule is not None:
        raise ShapemapError("--size, --margin and --fill-rule apply to SVG input only")
    return sketch_from_image(as_float32(codes), mode=args.mode, invert=args.invert, close_gaps=args.close_gaps,
                             name=str(args.sketch))


def main(argv=None):
    """Console entry point: ``sketch2shapemap SKETCH -o MAP [options]``."""
    return run_cli(build_parser(), _batch, argv)


def _batch(args):
    return run_batch(args, handle, "_shape", input="sketch", also={"preview": "_preview.png"},
                     extensions=(*PICTURE_SUFFIXES, ".svg"), files=files, check=check_flags)


if __name__ == "__main__":
    sys.exit(main())
