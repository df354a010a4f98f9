"""What every command-line tool of the project shares: error handling and flags.

A tool is ``main(argv=None) -> int``: it builds an ``argparse`` parser, then
hands a handler to :func:`run_cli`, which turns expected failures (bad input)
into one line on stderr and exit status 2. Anything else is a bug and keeps
its traceback.
"""

import argparse
import sys

from ._errors import ShapemapError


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
    """
    args = parser.parse_args(argv)
    try:
        status = handler(args)
    except (ShapemapError, OSError) as exc:
        msg = str(exc) or exc.__class__.__name__
        if isinstance(exc, OSError) and getattr(exc, "filename", None) and str(exc.filename) not in msg:
            msg = f"{exc.filename}: {msg}"
        parser.exit(2, f"{parser.prog}: error: {msg.splitlines()[0]}\n")
    except KeyboardInterrupt:
        parser.exit(130, f"{parser.prog}: interrupted; nothing was written\n")
    return 0 if status is None else int(status)


def make_parser(prog, description, epilog=None):
    """An ``ArgumentParser`` with the project's look: raw epilog with examples."""
    return argparse.ArgumentParser(
        prog=prog,
        description=description,
        epilog=epilog,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )


def pair(text, *, kind=float, name="value"):
    """Parse ``'A,B'`` into a tuple of two numbers (for ``--at``, ``--env-center``)."""
    parts = text.split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        return tuple(kind(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{name} must be two numbers 'A,B'; got {text!r}") from None


def progress(iterable=None, *, total=None, desc=None, quiet=False, **kwargs):
    """A tqdm progress bar on stderr, silent when `quiet` or stderr is not a terminal
    and the work is short; ``leave=False`` so finished bars do not clutter logs."""
    from tqdm.auto import tqdm

    return tqdm(iterable, total=total, desc=desc, disable=quiet or None, leave=False,
                file=sys.stderr, **kwargs)
