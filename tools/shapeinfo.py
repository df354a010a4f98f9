"""`shapeinfo`: what a shape map holds, and how far it is from any real surface."""

import json
import math
import sys
from pathlib import Path

from .batch import add_batch_args, expand_inputs, run_batch
from .clitools import make_parser, run_cli

EPILOG = """\
examples:
  shapeinfo samples/sphere/shape.png
  shapeinfo samples/impossible/shape.png --curl curl.png --height height.png
  shapeinfo shots/*.png --json                 # one JSON list on stdout
  shapeinfo shots/*.png -o info/ --jobs 2      # a batch: info/<name>_info.json

The curl is per layer shorter side: 0 for any map that is the normal of a
surface, about 2 near the centre of the shipped impossible (rotating) field
(docs/shapeinfo.md).
"""

#: Edges of the |(x, y)| histogram.
HIST_EDGES = (0.0, 0.25, 0.5, 0.75, 0.9, 1.0, 1.1, math.inf)
#: |correlation| below which the convention is "undetermined".
TREND_MIN = 0.2


def build_parser():
    p = make_parser("shapeinfo", "Describe shape maps: size, depth, coverage, the field's length and "
                    "convention, thickness, and integrability (the curl no height field has).", EPILOG)
    p.add_argument("shape", nargs="+", help="shape map(s): PNG 8/16-bit, TIFF, .npy/.npz; several, a folder or "
                   "a glob describe each")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--w", type=float, default=0.5, metavar="W",
                   help="flattening with which (x, y) is read as a normal (docs/format.md §3; default %(default)s)")
    p.add_argument("--curl", metavar="PNG", help="write the curl as a false-colour picture with a legend")
    p.add_argument("--curl-range", type=float, metavar="R",
                   help="the curl picture spans -R..R (default: the 99th percentile of |curl|, at least 0.05)")
    p.add_argument("--height", metavar="PNG", help="write the integrated height as a false-colour picture")
    p.add_argument("-o", "--output", metavar="FILE|DIR",
                   help="write the report to a file (.json: JSON, else the table) instead of stdout; "
                        "for several inputs a folder of NAME_info.json")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    add_batch_args(p)
    return p


def describe(path, *, w=0.5):
    """The report of one shape map, a dict of plain numbers and strings (the --json keys),
    with the height and curl arrays under the private keys ``_height`` and ``_curl``."""
    import numpy as np

    from .. import render
    from ..render._heights import field_curl, height_from_field, unexplained_share

    sm = render.read_shapemap(path)
    h, wd = sm.shape
    c = sm.c
    inside = c > 0
    n_in = int(inside.sum())
    length = np.hypot(sm.x, sm.y)[inside]
    d = sm.d[inside]
    hist, _ = np.histogram(length, bins=np.array(HIST_EDGES[:-1] + (max(2.0, float(length.max(initial=0)) + 1),)))
    height, residual = height_from_field(sm, w=w)
    curl = field_curl(sm, w=w)
    energy = float((residual[inside] ** 2).sum())
    slopes = np.stack(render.field_slopes(sm, w=w), axis=-1)[inside]
    total = float((slopes ** 2).sum())
    report = {
        "file": str(path),
        "width": wd,
        "height": h,
        "bits": render.image_bits(path) if Path(path).suffix.lower() not in (".npy", ".npz") else 32,
        "coverage_pixels": n_in,
        "coverage_area": float(c.sum()),
        "coverage_fraction": float(c.sum() / (h * wd)),
        "length_min": float(length.min()) if n_in else 0.0,
        "length_max": float(length.max()) if n_in else 0.0,
        "length_histogram": {f"{a:g}-{b:g}": int(n) for a, b, n in zip(HIST_EDGES, HIST_EDGES[1:], hist)},
        "beyond_unit_fraction": float((length > 1).mean()) if n_in else 0.0,
        "thickness_min": float(d.min()) if n_in else 0.0,
        "thickness_max": float(d.max()) if n_in else 0.0,
        "convention": _convention(sm, inside),
        "curl_rms": float(np.sqrt((curl[inside] ** 2).mean())) if n_in else 0.0,
        "curl_max": float(np.abs(curl[inside]).max()) if n_in else 0.0,
        "unexplained_area": unexplained_share(sm, residual, w=w),
        "unexplained_energy": energy / total if total > 0 else 0.0,
        "height_max_px": float(height.max()),
        "w": w,
    }
    report["_height"], report["_curl"], report["_inside"] = height, curl, inside
    return report


def _convention(sm, inside):
    """'opengl', 'directx' or 'undetermined', from how x and y grow across the object.

    An outward normal points right on the right of a bump and up on its top
    (OpenGL, docs/format.md §1): x grows with u and y with v. A map whose y falls with v
    while x grows with u has its green growing downwards (DirectX style). A
    dent reverses both, so only their agreement counts.
    """
    import numpy as np

    if inside.sum() < 16:
        return "undetermined"
    rows, cols = np.nonzero(inside)
    u = cols - cols.mean()
    v = -(rows - rows.mean())
    x, y = sm.x[inside], sm.y[inside]

    def corr(a, b):
        sa, sb = a.std(), b.std()
        return float(((a - a.mean()) * (b - b.mean())).mean() / (sa * sb)) if sa > 0 and sb > 0 else 0.0

    tx, ty = corr(x, u), corr(y, v)
    if abs(ty) < TREND_MIN:
        return "undetermined"
    if abs(tx) < TREND_MIN:  # no horizontal trend to compare with: assume a bump
        return "opengl" if ty > 0 else "directx"
    return "opengl" if (tx > 0) == (ty > 0) else "directx"


def table(report):
    """The report as a readable table (one 'name  value' line each)."""
    conv = report["convention"]
    note = {"opengl": "OpenGL (green grows upwards, as docs/format.md §1 stores it)",
            "directx": "DirectX-style? green grows downwards: flip y (normal2shapemap --convention directx)",
            "undetermined": "undetermined (no clear trend of x and y across the object)"}[conv]
    hist = "  ".join(f"{k}:{v}" for k, v in report["length_histogram"].items())
    rows = [
        ("file", report["file"]),
        ("size", f"{report['width']} x {report['height']}, {report['bits']}-bit"),
        ("coverage", f"{report['coverage_pixels']} px covered, area {report['coverage_area']:.0f} px "
                     f"({100 * report['coverage_fraction']:.1f} %)"),
        ("|(x, y)|", f"{report['length_min']:.3f} .. {report['length_max']:.3f}; "
                     f"{100 * report['beyond_unit_fraction']:.2f} % beyond 1"),
        ("histogram", hist),
        ("thickness d", f"{report['thickness_min']:.3f} .. {report['thickness_max']:.3f}"),
        ("convention", note),
        ("curl", f"RMS {report['curl_rms']:.4f}, max {report['curl_max']:.3f} (per shorter side; 0 = a real surface)"),
        ("unexplained", f"{100 * report['unexplained_area']:.1f} % of the area, "
                        f"{100 * report['unexplained_energy']:.1f} % of the slopes' energy (no height explains it)"),
        ("height", f"integrated (w = {report['w']:g}) up to {report['height_max_px']:.2f} px"),
    ]
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k.ljust(width)}  {v}" for k, v in rows)


def picture(values, inside, *, kind, span=None):
    """A false-colour picture (H + legend, W, 3) float32 of the curl (diverging, symmetric)
    or the height (sequential), grey where c = 0, with a colour bar and its range below."""
    import cv2
    import numpy as np

    from ..studio._views import colorize, symmetric_range

    if kind == "curl":
        lo, hi = symmetric_range(values[inside]) if span is None else (-float(span), float(span))
        cmap, label = "diverging", "curl per shorter side"
    else:
        hi = max(float(values.max()), 1e-6)
        lo, cmap, label = 0.0, "sequential", "height px"
    img = colorize(values, lo, hi, cmap)
    img[~inside] = 0.5
    h, w = values.shape
    bar_h = max(28, h // 8)
    legend = np.full((bar_h, w, 3), 255, np.uint8)  # OpenCV writes text on 8-bit images only
    ramp = np.linspace(lo, hi, w, dtype=np.float32)[None, :].repeat(bar_h // 3, 0)
    legend[: bar_h // 3] = np.rint(colorize(ramp, lo, hi, cmap) * 255).astype(np.uint8)
    scale = max(0.3, min(1.0, w / 600))
    text = f"{lo:.3g}"
    cv2.putText(legend, text, (2, bar_h - 4), cv2.FONT_HERSHEY_SIMPLEX, scale, (0, 0, 0), 1, cv2.LINE_AA)
    text = f"{hi:.3g}"
    size = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)[0][0]
    cv2.putText(legend, text, (w - size - 2, bar_h - 4), cv2.FONT_HERSHEY_SIMPLEX, scale, (0, 0, 0), 1, cv2.LINE_AA)
    size = cv2.getTextSize(label, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)[0][0]
    if size < w - 120 * scale:
        cv2.putText(legend, label, ((w - size) // 2, bar_h - 4), cv2.FONT_HERSHEY_SIMPLEX, scale, (0, 0, 0), 1,
                    cv2.LINE_AA)
    return np.vstack([img, legend.astype(np.float32) / 255])


def _public(report):
    return {k: v for k, v in report.items() if not k.startswith("_")}


def _handle(args):
    """One shape map: the report to stdout or -o, and the pictures."""
    from .. import render

    shape = args.shape
    outputs = [o for o in (args.output, args.curl, args.height) if o]
    for out in outputs:
        render.check_output_path(out, [shape])
    if not Path(shape).is_file():
        raise render.ShapemapError(f"{shape}: no such file")
    if args.curl_range is not None and not (math.isfinite(args.curl_range) and args.curl_range > 0):
        raise render.ShapemapError(f"--curl-range must be a positive number; got {args.curl_range:g}")
    report = describe(shape, w=args.w)
    if args.curl:
        render.write_image(args.curl, picture(report["_curl"], report["_inside"], kind="curl", span=args.curl_range))
    if args.height:
        render.write_image(args.height, picture(report["_height"], report["_inside"], kind="height"))
    as_json = args.json or (args.output and Path(args.output).suffix.lower() == ".json")
    text = json.dumps(_public(report), indent=2) if as_json else table(report)
    if args.output:
        with render.atomic_path(args.output) as tmp:
            Path(tmp).write_text(text + "\n")
    else:
        print(text)
    return 0


def _batch(args):
    from ..render._errors import ShapemapError
    from .batch import is_batch

    if not is_batch(args, "shape"):
        args.shape = args.shape[0]
        return _handle(args)
    if args.output:  # a folder of NAME_info.json (and NAME_curl.png, NAME_height.png)
        if args.out_ext is None:
            args.out_ext = ".json"
        return run_batch(args, _handle, "_info", input="shape", also={"curl": "_curl.png", "height": "_height.png"})
    # several inputs, no -o: every report on stdout, in turn (a JSON list with --json)
    if args.curl or args.height:
        raise ShapemapError("--curl and --height name one picture; for several inputs give -o FOLDER")
    reports = [describe(f, w=args.w) for f in expand_inputs(args.shape)]
    if args.json:
        print(json.dumps([_public(r) for r in reports], indent=2))
    else:
        print("\n\n".join(table(r) for r in reports))
    return 0


def main(argv=None):
    """Entry point of ``shapeinfo``; returns the exit status (2 for bad input)."""
    return run_cli(build_parser(), _batch, argv)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
