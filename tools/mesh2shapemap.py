"""`mesh2shapemap`: a shape map from a 3D mesh (normals plus ray-traversed thickness)."""

import warnings

from ..render import ShapemapError
from ..render import _validate as V
from .batch import add_batch_args, run_batch
from .clitools import (IMAGE_OUTPUTS, SHAPEMAP_OUTPUTS, add_shapemap_output_args, make_parser,
                       progress, run_cli)
from .preview import preview as shape_preview

EPILOG = """\
examples:
  mesh2shapemap samples/meshes/wine_bottle.glb -o bottle.png --size 512 --preview bottle_preview.png
  mesh2shapemap model.obj -o side.png --view left --rotate 0,0,15 --samples 3 --extent 2.5
  mesh2shapemap props/ -o maps/ --size 512 --jobs 2      # a batch: maps/<name>_shape.png
  mesh2shapemap bunny.ply -o bunny.png --two-sided       # also bunny_back.png, for --optics snell --back-map

World axes as in glTF/OBJ: +y up, the object's front faces +z; the camera is
orthographic and looks along -z (docs/format.md §1). --view left puts the camera at -x,
the same as --rotate 0,90,0; --rotate turns the object after --view about the
image's x (right), y (up) and z (towards you) axes, in that order, in degrees.
Thickness d is the length of the view ray inside the mesh; rays that meet an
open surface are repaired by ray parity and reported as a warning.
--two-sided also writes the back map (docs/format.md, "The back map") beside
the output: OUT_back.EXT with the first entry, the last exit and the outward
normal there; pixels whose ray crosses the surface more than twice are taken
as solid from first entry to last exit and marked.
"""


def build_parser():
    from ..authoring.mesh import BACKENDS, THICKNESS_MODES, VIEWS

    p = make_parser("mesh2shapemap", "Render a shape map (x, y = view-space normal, d = thickness, "
                    "c = coverage; docs/format.md §2) of a mesh.", EPILOG)
    p.add_argument("mesh", nargs="+", help="mesh file: OBJ, PLY, STL, OFF, GLB/glTF (scenes are flattened); "
                   "several, a folder, a glob or a sequence m_%%04d.obj make a batch (-o and --preview are then folders)")
    p.add_argument("-o", "--output", required=True, help="shape map to write (.png, .tif, .exr, .npy, .npz)")
    g = p.add_argument_group("view")
    g.add_argument("--size", default="1024", metavar="W[xH]", help="image size in pixels (default 1024)")
    g.add_argument("--view", choices=list(VIEWS), default="front",
                   help="camera position: front looks along -z at the +z side (default front)")
    g.add_argument("--rotate", metavar="RX,RY,RZ",
                   help="degrees about the image's x, y, z axes, applied after --view")
    g.add_argument("--margin", type=float, default=0.05, metavar="F",
                   help="free border when fitting, share of the shorter side (default %(default)s)")
    g.add_argument("--extent", metavar="S|X0,X1,Y0,Y1",
                   help="place instead of fit: the shorter side spans S world units around the view "
                        "axis, or the view-space window X0,X1,Y0,Y1 (same scale across frames)")
    g = p.add_argument_group("shading")
    g.add_argument("--samples", type=int, default=2, metavar="N",
                   help="N x N rays per pixel for antialiasing; coverage = share that hit (default 2)")
    g.add_argument("--thickness", choices=THICKNESS_MODES, default="max",
                   help="max: ray length inside / the largest; normal-z: d = n_z (default max)")
    g.add_argument("--thickness-scale", type=float, metavar="L",
                   help="L world units map to d = 1 instead of the largest (consistent across frames)")
    g.add_argument("--flat", action="store_true", help="face normals instead of interpolated vertex normals")
    g.add_argument("--two-sided", action="store_true",
                   help="also write the back map OUT_back.EXT (16-bit PNG/TIFF, float EXR/.npy/.npz): the exit "
                        "normal and the front and back depths, for shapecomp --optics snell --back-map")
    g.add_argument("--crease", type=float, default=30.0, metavar="DEG",
                   help="edges sharper than DEG keep crisp normals (default %(default)s; 180 smooths all)")
    g = p.add_argument_group("output")
    g.add_argument("--backend", choices=BACKENDS, default="embree",
                   help="embree: Embree rays (default); triangle: trimesh's pure-Python rays (slow); "
                        "raster: OpenGL offscreen (EGL) with depth peeling")
    add_shapemap_output_args(g)
    g.add_argument("-q", "--quiet", action="store_true", help="no progress bar, no warnings")
    add_batch_args(p)
    return p


def _numbers(text, name, counts):
    try:
        vals = tuple(float(v) for v in text.split(","))
    except ValueError:
        vals = ()
    if len(vals) not in counts:
        want = " or ".join(str(c) for c in counts)
        raise ShapemapError(f"{name} must be {want} comma-separated numbers; got {text!r}")
    return tuple(V.number(v, name, lo=-1e12, hi=1e12) for v in vals)


def parse_size(text):
    """``'512'`` -> (512, 512); ``'640x480'`` -> (640, 480)."""
    parts = text.lower().split("x")
    try:
        if len(parts) not in (1, 2):
            raise ValueError
        vals = [int(p) for p in parts]
    except ValueError:
        raise ShapemapError(f"--size must be W or WxH in pixels; got {text!r}") from None
    for v in vals:
        V.integer(v, "--size", lo=1, hi=V.MAX_SIDE)
    return (vals[0], vals[-1])


def _check(args):
    """Every number flag, in the flag's own words, before the mesh is read."""
    parse_size(args.size)
    if args.rotate:
        _numbers(args.rotate, "--rotate", (3,))
    if args.extent:
        _numbers(args.extent, "--extent", (1, 4))
    V.number(args.margin, "--margin", lo=0, hi=0.5, hi_open=True)
    V.integer(args.samples, "--samples", lo=1, hi=16)
    V.number(args.crease, "--crease", lo=0, hi=180)
    if args.two_sided and args.backend == "raster":
        raise ShapemapError("--two-sided needs a ray backend (--backend embree or triangle), not raster")
    if args.two_sided and args.thickness != "max":
        raise ShapemapError("--two-sided needs --thickness max")
    if args.thickness_scale is not None:
        V.number(args.thickness_scale, "--thickness-scale", lo=0, hi=1e12, lo_open=True)


def _files(args):
    """(inputs, outputs, folders): every file read, every file any option writes."""
    from ..render import back_map_path

    back = ("--two-sided", str(back_map_path(args.output)), SHAPEMAP_OUTPUTS) if args.two_sided else None
    return [args.mesh], [o for o in (("-o", args.output, SHAPEMAP_OUTPUTS), back,
                                     ("--preview", args.preview, IMAGE_OUTPUTS)) if o is not None], ()


def _run(args):
    from .. import render
    from ..authoring.mesh import MeshRepairWarning, mesh_to_shapemap
    from ..render import _io as render_io

    size = parse_size(args.size)
    rotate = _numbers(args.rotate, "--rotate", (3,)) if args.rotate else None
    extent = None
    if args.extent:
        extent = _numbers(args.extent, "--extent", (1, 4))
        extent = extent[0] if len(extent) == 1 else extent

    with progress(total=1, desc="rays", quiet=args.quiet, unit="ray", unit_scale=True) as bar:
        def tick(done, total):
            bar.total = total
            bar.update(done - bar.n)

        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", MeshRepairWarning)
            out = mesh_to_shapemap(
                args.mesh, size=size, view=args.view, rotate=rotate, margin=args.margin,
                extent=extent, samples=args.samples, thickness=args.thickness,
                thickness_scale=args.thickness_scale, flat=args.flat, crease=args.crease,
                backend=args.backend, two_sided=args.two_sided, progress=tick)
    sm, back = out if args.two_sided else (out, None)
    for w in caught:
        if not args.quiet:
            print(f"mesh2shapemap: warning: {w.message}", file=__import__("sys").stderr)
    preview = shape_preview(sm) if args.preview else None
    with render_io.atomic_outputs():  # the map and its back map appear together or not at all
        if back is not None:
            render.write_back_map(render.back_map_path(args.output), back, bits=16)
        render.write_shapemap(args.output, sm, bits=args.bits)
        if preview is not None:
            render.write_image(args.preview, preview, bits=8)
    return 0


def main(argv=None):
    """Entry point of ``mesh2shapemap``; returns the exit status."""
    return run_cli(build_parser(), _batch, argv)


def _batch(args):
    return run_batch(args, _run, "_shape", input="mesh", also={"preview": "_preview.png"},
                     extensions=(".obj", ".ply", ".stl", ".off", ".glb", ".gltf"), files=_files, check=_check)


if __name__ == "__main__":
    raise SystemExit(main())
