"""Atomic file output and the checks every writer shares."""

import contextlib
import os
import tempfile
from pathlib import Path

from ._errors import ShapemapError


def _file_mode():
    # mkstemp makes 0600 files; an output should get the permissions open() would give.
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


_FILE_MODE = _file_mode()


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path beside `path`; rename it onto `path` on success.

    An interrupted or failed write leaves `path` untouched and no partial file.
    The temporary name keeps the suffix, so writers that dispatch on it work.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "a.txt"
    >>> with atomic_path(out) as tmp:
    ...     _ = pathlib.Path(tmp).write_text("hi")
    >>> out.read_text()
    'hi'
    """
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise ShapemapError(f"output folder does not exist: {parent}")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix="".join(path.suffixes) or ".tmp", dir=parent)
    os.close(fd)
    try:
        yield tmp
        os.chmod(tmp, _FILE_MODE)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def atomic_write_bytes(path, data):
    """Write `data` (bytes) to `path` atomically."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)


def check_output_path(output, inputs):
    """Raise :class:`ShapemapError` if `output` names one of `inputs`.

    `inputs` may hold paths, arrays or None; only paths are compared.
    """
    out = Path(output).resolve()
    for item in inputs:
        if isinstance(item, (str, os.PathLike)) and Path(item).resolve() == out:
            raise ShapemapError(f"output {output} is also an input; refusing to overwrite it")
