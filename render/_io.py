"""Atomic file output and the checks every writer shares."""

import contextlib
import errno
import os
import stat
import tempfile
import threading
from pathlib import Path

from ._errors import ShapemapError


def _file_mode():
    # mkstemp makes 0600 files; an output should get the permissions open() would give.
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


_FILE_MODE = _file_mode()


#: Temporary files being written now (each removed on every exit path, SIGTERM included:
#: shapemaps.tools.clitools.run_cli turns SIGTERM into an exception that unwinds through here).
PENDING = set()
#: Outputs completed by this process, in order (what an interrupted command reports).
WRITTEN = []
_local = threading.local()
_KINDS = ((stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
          (stat.S_ISSOCK, "a socket"), (stat.S_ISDIR, "a folder"))


def _stat(path, what):
    """os.stat(path) or None when it does not exist; a symlink loop is a one-line error."""
    try:
        return os.stat(path)
    except FileNotFoundError:
        return None
    except NotADirectoryError:
        raise ShapemapError(f"{path}: a part of the path is a file, not a folder") from None
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise ShapemapError(f"{path}: a symlink loop; cannot {what} it") from None
        raise


def _kind(st):
    return next((name for test, name in _KINDS if test(st.st_mode)), "not a regular file")


def destination(path):
    """The file that writing `path` replaces, checked: symlinks are followed.

    A symlink destination is written *through*: the link stays and its target
    gets the new contents (atomically, by a temporary file beside the target).
    A FIFO, a device node, a socket or a folder is refused, so that ``-o
    /dev/sda`` never replaces a device node with a regular file; a symlink
    loop is a one-line error.

    Returns
    -------
    real : Path
        The resolved destination.

    Examples
    --------
    >>> destination("/dev/null")
    Traceback (most recent call last):
    ...
    shapemaps.render._errors.ShapemapError: /dev/null is a character device, not a regular file; refusing to write to it
    """
    st = _stat(path, "write")
    if st is not None and not stat.S_ISREG(st.st_mode):
        raise ShapemapError(f"{path} is {_kind(st)}, not a regular file; refusing to write to it")
    return Path(os.path.realpath(path))


def check_input(path):
    """Raise a one-line :class:`ShapemapError` unless `path` is an existing regular file.

    Examples
    --------
    >>> check_input("/no/such/file.png")
    Traceback (most recent call last):
    ...
    shapemaps.render._errors.ShapemapError: /no/such/file.png: no such file
    """
    st = _stat(path, "read")
    if st is None:
        raise ShapemapError(f"{path}: no such file")
    if not stat.S_ISREG(st.st_mode):
        raise ShapemapError(f"{path} is {_kind(st)}, not a file to read")
    return Path(path)


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path beside `path`; rename it onto `path` on success.

    An interrupted or failed write leaves `path` untouched and no partial file.
    The temporary name keeps the suffix, so writers that dispatch on it work.
    Inside :func:`atomic_outputs` the rename waits until the whole group has
    been written. Messages name `path`, never the temporary file. See
    :func:`destination` for symlinks and non-regular files.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "a.txt"
    >>> with atomic_path(out) as tmp:
    ...     _ = pathlib.Path(tmp).write_text("hi")
    >>> out.read_text()
    'hi'
    """
    real = destination(path)
    if not real.parent.is_dir():
        raise ShapemapError(f"output folder does not exist: {Path(path).parent}")
    fd, tmp = tempfile.mkstemp(prefix=f".{real.stem}.", suffix="".join(real.suffixes) or ".tmp", dir=real.parent)
    os.close(fd)
    PENDING.add(tmp)
    try:
        try:
            yield tmp
        except ShapemapError as exc:
            if tmp in str(exc):
                raise ShapemapError(str(exc).replace(tmp, str(path))) from None
            raise
        except OSError as exc:
            if exc.filename == tmp:
                exc.filename = str(path)
            raise
        os.chmod(tmp, _FILE_MODE)
        group = getattr(_local, "group", None)
        if group is not None:
            group.append((tmp, real, str(path)))
        else:
            os.replace(tmp, real)
            PENDING.discard(tmp)
            WRITTEN.append(str(path))
    except BaseException:
        _drop(tmp)
        raise


def _drop(tmp):
    with contextlib.suppress(OSError):
        os.unlink(tmp)
    PENDING.discard(tmp)


@contextlib.contextmanager
def atomic_outputs():
    """All or none: the files written inside appear together when the block ends.

    Each :func:`atomic_path` write inside stays a temporary file until the
    block completes, then all are renamed onto their names; if anything fails
    or is interrupted first, every temporary file is removed and no output
    appears (so a main output is never left behind when a side output then
    fails). Nested blocks join the outermost one; each thread has its own.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> try:
    ...     with atomic_outputs():
    ...         with atomic_path(d / "main.txt") as tmp:
    ...             _ = pathlib.Path(tmp).write_text("main")
    ...         raise OSError("the side output failed")
    ... except OSError:
    ...     pass
    >>> sorted(p.name for p in d.iterdir())
    []
    """
    if getattr(_local, "group", None) is not None:
        yield
        return
    _local.group = group = []
    try:
        yield
    except BaseException:
        for tmp, _, _ in group:
            _drop(tmp)
        raise
    finally:
        _local.group = None
    try:
        while group:
            tmp, real, name = group[0]
            os.replace(tmp, real)
            PENDING.discard(tmp)
            WRITTEN.append(name)
            group.pop(0)
    except BaseException:
        for tmp, _, _ in group:
            _drop(tmp)
        raise


def remove_pending():
    """Remove every temporary file this process is writing (for a signal handler that exits)."""
    for tmp in list(PENDING):
        _drop(tmp)


def atomic_write_bytes(path, data):
    """Write `data` (bytes) to `path` atomically."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)


def check_output_path(output, inputs):
    """Raise :class:`ShapemapError` if `output` names one of `inputs`.

    `inputs` may hold paths, arrays or None; only paths are compared.
    """
    out = os.path.realpath(output)
    for item in inputs:
        if isinstance(item, (str, os.PathLike)) and os.path.realpath(item) == out:
            raise ShapemapError(f"output {output} is also an input; refusing to overwrite it")


def check_files(inputs=(), outputs=(), *, folders=(), inputs_exist=True):
    """One table of every file a command reads and writes, checked once before anything is written.

    Parameters
    ----------
    inputs : iterable of path or None
        Files the command reads (None is skipped): each must be an existing
        regular file (not a FIFO, a device or a folder) when `inputs_exist`.
    outputs : iterable of path or (label, path)
        Every file any option will write (``("--preview", "a.png")``); the
        label, when given, is how messages name it. None is skipped.
    folders : iterable of path
        Output folders the command will make: files under them need no
        existing parent folder.
    inputs_exist : bool
        Check that the inputs exist.

    Raises
    ------
    ShapemapError
        An input missing or not a regular file; an output that is an input
        (also through a symlink or a hard link), that two options both
        write, that is not a regular file (:func:`destination`), or whose
        folder does not exist.
    """
    def key(path, st):
        return (st.st_dev, st.st_ino) if st is not None else str(Path(os.path.realpath(path)))

    read = {}
    for path in inputs:
        if path is None:
            continue
        if inputs_exist:
            check_input(path)
        st = _stat(path, "read")
        read[key(path, st)] = path
        read.setdefault(str(Path(os.path.realpath(path))), path)
    made = {Path(os.path.realpath(f)) for f in folders if f is not None}
    written = {}
    for item in outputs:
        label, path = item if isinstance(item, tuple) else (None, item)
        if path is None:
            continue
        name = f"{label} {path}" if label else f"output {path}"
        try:
            real = destination(path)
        except ShapemapError as exc:
            raise ShapemapError(f"{label}: {exc}" if label else str(exc)) from None
        st = _stat(real, "write")
        k = key(real, st)
        if k in read or str(real) in read:
            raise ShapemapError(f"{name} is also an input; refusing to overwrite it")
        if k in written:
            other = written[k]
            raise ShapemapError(f"{other} and {label or 'output'} would both write {path}; give them "
                                "different names")
        written[k] = label or f"output {path}"
        if not real.parent.is_dir() and not any(real.parent == m or m in real.parent.parents for m in made):
            raise ShapemapError(f"output folder does not exist: {Path(path).parent}")
