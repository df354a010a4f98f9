"""`shapestudio`: start the live compositing page on 127.0.0.1 and open it."""

from .clitools import make_parser, run_cli

EPILOG = """\
examples:
  shapestudio
  shapestudio samples/sphere/shape.png -b samples/backgrounds/chelsea.png --port 8800 --no-browser
  shapestudio --scene my_scene.toml
  shapestudio samples/bottle/shape.png --dark dark.png --bright bright.png --light point:500,120,0.6

Without arguments the shipped samples open (the bottle over the rocket launch,
reflecting the painted studio). Inputs can be swapped on the page (file pickers, or
drag and drop onto the canvas). The server listens on 127.0.0.1 only unless
--host says otherwise (::1 works too); on any other address (0.0.0.0, a network
card's address, 127.0.0.2) it warns, and serves only requests carrying a random
token, printed in the address to open (as Jupyter does). It reads only the files
named here and keeps uploads in memory. Stop it with Ctrl-C.
"""


def build_parser():
    p = make_parser("shapestudio", "A local web page that composites a shape map live while you drag its "
                    "sliders (the renderer of shapecomp, in the browser).", EPILOG)
    p.add_argument("shape", nargs="?", help="shape map (PNG 8/16-bit, TIFF, .npy); default: the bottle sample")
    p.add_argument("-b", "--background", help="background image (default: the shipped photograph)")
    p.add_argument("-e", "--environment", help="environment image, reflected (default: the shipped one)")
    p.add_argument("-f", "--foreground", help="foreground image over the layer, same size as the shape map")
    p.add_argument("--gloss-map", metavar="FILE", help="grey image, shape-map size: per-pixel gloss = value x the "
                   "gloss slider (x 8 while the slider is 0), as in shapecomp")
    p.add_argument("--dark", metavar="FILE", help="dark painting (docs/format.md §8): the object unlit, shape-map size; "
                   "with --bright it replaces -f")
    p.add_argument("--bright", metavar="FILE", help="bright painting: the object fully lit, shape-map size")
    p.add_argument("--alpha-control", metavar="FILE", help="region image whose red, green, blue take the "
                   "opacities set on the page (alpha R, G, B)")
    p.add_argument("--back-map", metavar="FILE", help="the object's back for the snell optics (docs/format.md, "
                   "\"The back map\"; mesh2shapemap --two-sided writes one), shape-map size")
    p.add_argument("--light", action="append", metavar="SPEC", help="a starting light, as in shapecomp "
                   "(repeatable; more can be added on the page), e.g. point:320,100,0.8:colour=#ffd0a0")
    p.add_argument("--scene", metavar="TOML", help="open a scene file: its top layer is edited, the layers "
                   "below are baked into the background")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to listen on (default %(default)s: this machine only; any other address "
                   "needs the token printed in the page's address)")
    p.add_argument("--port", type=int, default=8765, help="port (default %(default)s; 0 picks a free one)")
    p.add_argument("--no-browser", action="store_true", help="print the address instead of opening a browser")
    p.add_argument("--preview-pixels", type=int, default=1_000_000, metavar="N",
                   help="size of the preview rendered while dragging, in pixels (default %(default)s)")
    p.add_argument("--workers", type=int, default=2,
                   help="renders that may run at once, each with its own caches (default %(default)s)")
    p.add_argument("--max-upload-mb", type=float, default=64, metavar="MB",
                   help="largest file accepted by upload (default %(default)s)")
    p.add_argument("-v", "--verbose", action="store_true", help="log every request on stderr")
    return p


def _run(args):
    import sys
    import webbrowser

    from ..render import ShapemapError

    from ..studio._server import StudioServer
    from ..studio._session import studio_from_files

    if args.preview_pixels < 1 or args.workers < 1 or args.max_upload_mb <= 0:
        raise ShapemapError("--preview-pixels, --workers and --max-upload-mb must be positive")
    if not 0 <= args.port <= 65535:  # before any file is read
        raise ShapemapError(f"--port {args.port}: a port is 0 to 65535 (--port 0 picks a free one)")
    studio = studio_from_files(args.shape, args.background, args.environment, args.foreground,
                               gloss_map=args.gloss_map, scene=args.scene, dark=args.dark, bright=args.bright,
                               alpha_control=args.alpha_control, back_map=args.back_map, lights=args.light,
                               preview_pixels=args.preview_pixels, workers=args.workers,
                               max_upload=int(args.max_upload_mb * 2**20))
    server = StudioServer(studio, args.host, args.port, verbose=args.verbose)
    if server.warning:
        print(server.warning, file=sys.stderr, flush=True)
    print(f"shapestudio: serving on {server.url} (Ctrl-C stops it)", file=sys.stderr, flush=True)
    if not args.no_browser:
        webbrowser.open(server.url)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()
    return 0


def main(argv=None):
    """Entry point of ``shapestudio``; returns the exit status."""
    return run_cli(build_parser(), _run, argv)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
