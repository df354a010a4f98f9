"""What every command-line tool of the project shares: error handling and flags.

A tool is ``main(argv=None) -> int``: it builds an ``argparse`` parser, then
hands a handler to :func:`run_cli`, which turns expected failures (bad input)
into one line on stderr and returns exit status 2. Anything else is a bug and keeps
its traceback.
"""

import argparse
import contextlib
import signal
import sys
import threading
import warnings

from ..render._errors import ShapemapError


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the program is, so that temporary files are removed on the way out."""


def _on_sigterm(signum, frame):
    raise Terminated()


@contextlib.contextmanager
def sigterm_unwinds():
    """Within the block, SIGTERM raises :class:`Terminated` (main thread only; elsewhere a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextlib.contextmanager
def warnings_in_one_line(prog, category=UserWarning):
    """Within the block, each warning of `category` prints as one line, ``prog: warning: message``, on stderr.

    Other warnings are shown as Python shows them.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("always", category)
        previous = warnings.showwarning

        def show(message, kind, filename, lineno, file=None, line=None):
            if issubclass(kind, category):
                print(f"{prog}: warning: {str(message).splitlines()[0]}", file=sys.stderr)
            else:
                previous(message, kind, filename, lineno, file, line)

        warnings.showwarning = show
        yield


def written_since(mark):
    """What this process has written since ``len(WRITTEN)`` was `mark`, in one phrase.

    >>> written_since(10 ** 9)
    'nothing written'
    """
    from ..render._io import WRITTEN

    done = sorted(WRITTEN[mark:])
    if not done:
        return "nothing written"
    if len(done) == 1:
        return f"1 file written: {done[0]}"
    return f"{len(done)} files written: {done[0]} ... {done[-1]}"


def run_cli(parser, handler, argv=None):
    """Parse `argv` with `parser`, call ``handler(args)``, map errors to status 2.

    Parameters
    ----------
    parser : argparse.ArgumentParser
    handler : callable
        Takes the parsed namespace; returns an int exit status or None (0).
    argv : list of str, optional
        Defaults to ``sys.argv[1:]``.

    Returns
    -------
    status : int
        0 on success, 2 for bad input or a usage error (one line on stderr),
        130 when interrupted (Ctrl-C), 143 on SIGTERM; an interruption says what
        was written (temporary files are removed either way); ``--help``
        returns 0. Nothing raises SystemExit, so in-process callers and tests
        get the status as a value.
    """
    from ..render._imageio import pixel_limit
    from ..render._io import WRITTEN

    mark = len(WRITTEN)
    try:
        with sigterm_unwinds():
            args = parser.parse_args(argv)
            with pixel_limit(getattr(args, "max_pixels", None)):
                status = handler(args)
    except SystemExit as exc:  # argparse (--help, usage errors) and parser.exit
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except (ShapemapError, OSError) as exc:
        print(f"{parser.prog}: error: {error_line(exc)}", file=sys.stderr)
        return 2
    except MemoryError:
        print(f"{parser.prog}: error: out of memory; a smaller image, or a lower --max-pixels, fits", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        what = "terminated" if isinstance(exc, Terminated) else "interrupted"
        print(f"{parser.prog}: {what}; {written_since(mark)}", file=sys.stderr)
        return 143 if isinstance(exc, Terminated) else 130
    return 0 if status is None else int(status)


def error_line(exc):
    """One line for an expected failure (ShapemapError, OSError): the file name once, then what went wrong."""
    msg = str(exc) or exc.__class__.__name__
    if isinstance(exc, OSError):
        msg = exc.strerror or msg
        if getattr(exc, "filename", None) and str(exc.filename) not in msg:
            msg = f"{exc.filename}: {msg}"
    return msg.splitlines()[0]


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        # one line, like every other bad input (argparse would print the usage too)
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def make_parser(prog, description, epilog=None):
    """An ``ArgumentParser`` with the project's look: raw epilog with examples,
    usage errors in one line, and ``--max-pixels`` (every command has it)."""
    parser = _Parser(
        prog=prog,
        description=description,
        epilog=epilog,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_max_pixels_arg(parser)
    return parser


def add_max_pixels_arg(parser):
    """``--max-pixels N``: the cap on any one image read (render.max_pixels(); 2^28 = 16384² = 268 MP by default,
    or SHAPEMAPS_MAX_PIXELS). Images are sized from their headers and refused before decoding."""
    from ..render._imageio import DEFAULT_MAX_PIXELS, MAX_PIXELS_ENV, parse_max_pixels

    def cap(text):
        try:
            return parse_max_pixels(text)
        except ShapemapError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    parser.add_argument("--max-pixels", type=cap, metavar="N",
                        help=f"refuse images of more than N pixels, from their headers, before decoding them "
                             f"(default: {MAX_PIXELS_ENV} or {DEFAULT_MAX_PIXELS:,})")


def add_shapemap_output_args(group):
    """The output flags every shape-map producer shares: ``--bits`` (default 16, docs/format.md §2)
    and ``--preview PNG`` (:func:`shapemaps.tools.preview.preview`)."""
    group.add_argument("--bits", type=int, choices=(8, 16, 32), default=16,
                       help="bits per channel of the shape map (default %(default)s); "
                            "an .exr output is half floats, or floats with 32")
    group.add_argument("--preview", metavar="PNG",
                       help="also write the map composited over the shipped background, for a quick look")


#: What -o, --preview and --save-mask can write: images (JPEG, WebP and BMP are 8-bit) and shape maps.
IMAGE_OUTPUTS = (".png", ".tif", ".tiff", ".jpg", ".jpeg", ".webp", ".bmp", ".exr")
SHAPEMAP_OUTPUTS = (".png", ".tif", ".tiff", ".exr", ".npy", ".npz")


def check_suffix(path, flag, allowed):
    """Refuse, before any work, an output whose extension no writer takes (in the flag's words).

    Examples
    --------
    >>> check_suffix("x.xyz", "--preview", IMAGE_OUTPUTS)
    Traceback (most recent call last):
    ...
    shapemaps.render._errors.ShapemapError: --preview x.xyz: writes .png, .tif, .tiff, .jpg, .jpeg, .webp, .bmp or .exr files
    """
    from pathlib import Path

    if path is not None and Path(path).suffix.lower() not in allowed:
        raise ShapemapError(f"{flag} {path}: writes {', '.join(allowed[:-1])} or {allowed[-1]} files")


def pair(text, *, kind=float, name="value"):
    """Parse ``'A,B'`` into a tuple of two numbers (for ``--at``, ``--env-center``)."""
    parts = text.split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        return tuple(kind(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{name} must be two numbers 'A,B'; got {text!r}") from None


def colour(text, *, name="colour"):
    """Parse ``'R,G,B'`` (each 0..1) or ``'#RRGGBB'`` into a tuple of three floats (for ``--tint``).

    Examples
    --------
    >>> colour("#ff8000")
    (1.0, 0.5019607843137255, 0.0)
    >>> colour("0.9,0.2,0.2")
    (0.9, 0.2, 0.2)
    """
    from ..render._lights import hex_rgb  # the one reader of #RRGGBB (lights use it too)

    text = text.strip()
    if text.startswith("#") and hex_rgb(text) is not None:
        return hex_rgb(text)
    parts = text.split(",")
    try:
        if len(parts) != 3:
            raise ValueError
        return tuple(float(v) for v in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{name} must be R,G,B (0..1) or #RRGGBB; got {text!r}") from None


def progress(iterable=None, *, total=None, desc=None, quiet=False, **kwargs):
    """A tqdm progress bar on stderr, silent when `quiet` or stderr is not a terminal
    and the work is short; ``leave=False`` so finished bars do not clutter logs."""
    from tqdm.auto import tqdm

    return tqdm(iterable, total=total, desc=desc, disable=quiet or None, leave=False,
                file=sys.stderr, **kwargs)


def require(module, extra):
    """Import an optional dependency, or fail in one line naming the extra that brings it.

    Parameters
    ----------
    module : str
        The import name, e.g. ``"psd_tools"``.
    extra : str
        The ``shapemaps`` extra that installs it (``"psd"``, ``"video"``, ``"dask"``).

    Examples
    --------
    >>> require("json", "none").__name__
    'json'
    >>> require("no_such_module_here", "psd")
    Traceback (most recent call last):
    ...
    shapemaps.render._errors.ShapemapError: this needs no_such_module_here: pip install 'shapemaps[psd]'
    """
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise ShapemapError(f"this needs {module}: pip install 'shapemaps[{extra}]'") from None
