"""Batch runs for every command-line tool: many inputs, one output each.

A tool keeps its one-input handler and lets this module turn a list of
inputs into many runs of it::

    p = make_parser(...)
    p.add_argument("photo", nargs="+", help=...)   # was a single positional
    ...
    add_batch_args(p)
    ...
    run_cli(p, lambda args: run_batch(args, _handle, "_shape", input="photo"), argv)

With one plain input file, :func:`run_batch` calls the handler as before.
With several inputs, a folder, a glob (``"scans/*.png"``) or a numbered
sequence (``frame_%04d.png`` or ``frame_####.png``), ``-o`` names an output
folder (made if missing) and each input ``NAME.EXT`` is written there as
``NAME<suffix>.png`` (``.tif`` inputs keep ``.tif``; ``--out-ext`` chooses).
The runs go to a process pool (``--jobs N``) or a Dask cluster
(``--dask ADDRESS``); a failure is reported by name and the others go on.
Exit status: 0 when every input succeeded, 1 when some failed, 2 (raised as
:class:`ShapemapError`) when the arguments are unusable and nothing ran.

This module knows nothing about the tools: a handler is any importable
function ``handler(args) -> int`` that reads its input from one attribute of
the namespace and writes the file named by another.
"""

import argparse
import concurrent.futures
import glob
import os
import re
import sys
import traceback
from dataclasses import dataclass
from pathlib import Path

from ..render._errors import ShapemapError
from .clitools import check_suffix, error_line, progress

#: Files a folder or a glob contributes unless a tool says otherwise: images, arrays, paintings.
IMAGE_SUFFIXES = (".png", ".tif", ".tiff", ".jpg", ".jpeg", ".tga", ".bmp", ".webp", ".gif", ".exr", ".npy", ".npz",
                  ".ora", ".psd")
#: What the shape-map producers read: images, .npy arrays and paintings (no .npz: that is a shape map).
PICTURE_SUFFIXES = tuple(s for s in IMAGE_SUFFIXES if s != ".npz")
#: Output extensions an input keeps; any other input writes ``.png``.
KEPT_SUFFIXES = (".png", ".tif", ".tiff", ".exr")
_GLOB_CHARS = re.compile(r"[*?[]")
_PRINTF = re.compile(r"%(0?)(\d*)d")
_HASHES = re.compile(r"#+")


@dataclass(frozen=True)
class Result:
    """What one run of a batch gave: its name, success, and a message on failure."""

    name: str
    ok: bool
    message: str = ""
    detail: str = ""


def add_batch_args(parser):
    """Add ``--jobs``, ``--dask``, ``--suffix`` and ``--out-ext`` to `parser`.

    The tool's input positional must take ``nargs="+"`` (or ``"*"``) itself.
    """
    parser.set_defaults(batch_prog=parser.prog)
    g = parser.add_argument_group(
        "batches", "several inputs, a folder, a glob or a numbered sequence (frame_%04d.png) make a "
        "batch: -o is then an output folder and each input NAME.EXT becomes NAME<suffix>.png there")
    where = g.add_mutually_exclusive_group()
    where.add_argument("--jobs", type=_jobs, default=1, metavar="N",
                       help="run a batch in N parallel processes (0: one per core; default %(default)s)")
    where.add_argument("--dask", metavar="ADDRESS",
                       help="run a batch on the Dask distributed scheduler at ADDRESS (tcp://host:8786); "
                            "the workers must see the same files")
    g.add_argument("--suffix", metavar="TEXT", help="appended to each output's name (default: the tool's)")
    g.add_argument("--out-ext", metavar="EXT",
                   help="extension of a batch's outputs, e.g. .png or .tif (default: the input's .png/.tif, else .png)")


def _jobs(text):
    try:
        n = int(text)
    except ValueError:
        n = -1
    if n < 0:
        raise argparse.ArgumentTypeError(f"--jobs must be a whole number >= 0; got {text!r}")
    return n or os.cpu_count() or 1


def is_pattern(spec):
    """True if `spec` is a glob or a numbered sequence rather than a file name.

    Examples
    --------
    >>> is_pattern("frame_%04d.png"), is_pattern("shots/*.png"), is_pattern("a.png")
    (True, True, False)
    """
    spec = str(spec)
    if Path(spec).exists():
        return False
    name = Path(spec).name
    return bool(_GLOB_CHARS.search(spec) or _PRINTF.search(name) or _HASHES.search(name))


def expand_sequence(pattern):
    """Files of a numbered sequence, as {frame number: path}, in frame order.

    `pattern` names one folder and a file name with ``%d``, ``%04d`` or a run
    of ``#`` (``####`` = ``%04d``) for the frame number; a file matches only
    if printing its number back gives its name (``%04d`` takes ``0012`` and
    ``12345`` but not ``012``).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> for name in ("f_0002.png", "f_0010.png", "f_012.png", "g_0001.png"):
    ...     _ = (d / name).write_bytes(b"")
    >>> [p.name for p in expand_sequence(d / "f_%04d.png").values()]
    ['f_0002.png', 'f_0010.png']
    """
    pattern = Path(pattern)
    name = _HASHES.sub(lambda m: f"%0{len(m.group())}d", pattern.name)
    matches = list(_PRINTF.finditer(name))
    if len(matches) != 1:
        raise ShapemapError(f"{pattern}: a numbered sequence has exactly one %d, %04d or #### in its file name")
    m = matches[0]
    width = int(m.group(2) or 0) if m.group(1) else 0
    fmt = name[:m.start()] + "{:0%dd}" % width + name[m.end():]
    regex = re.compile(re.escape(name[:m.start()]) + r"(\d+)" + re.escape(name[m.end():]) + r"\Z")
    folder = pattern.parent
    if not folder.is_dir():
        raise ShapemapError(f"{pattern}: no such folder {folder}")
    frames = {}
    for entry in folder.iterdir():
        hit = regex.match(entry.name)
        if hit and entry.is_file() and fmt.format(int(hit.group(1))) == entry.name:
            frames[int(hit.group(1))] = entry
    return dict(sorted(frames.items()))


def _natural(path):
    key = [(1, int(t), "") if t.isdigit() else (0, 0, t.lower()) for t in re.split(r"(\d+)", str(path))]
    return key, str(path)


def expand_inputs(specs, *, extensions=IMAGE_SUFFIXES):
    """Turn command-line inputs into a list of files, in order.

    Parameters
    ----------
    specs : list of str or Path
        Files, folders (their files, not recursive), globs or numbered
        sequences (see :func:`expand_sequence`).
    extensions : sequence of str or None
        Suffixes (``".png"``) that a folder's or a glob's files must have
        (default :data:`IMAGE_SUFFIXES`, so that TOML sidecars and notes
        beside the images are left out); None: any file. Files named one by
        one are always taken; names starting with a dot never from a folder.

    Returns
    -------
    files : list of Path
        Natural order within a folder or glob (``f2`` before ``f10``), frame
        order within a sequence, command-line order between specs.

    Raises
    ------
    ShapemapError
        A spec that matches nothing, or a plain file that does not exist.
    """
    exts = None if extensions is None else {e.lower() for e in extensions}

    def wanted(p):
        return p.is_file() and not p.name.startswith(".") and (exts is None or p.suffix.lower() in exts)

    files = []
    for spec in specs:
        path = Path(spec)
        if path.is_dir():
            found = sorted((p for p in path.iterdir() if wanted(p)), key=_natural)
            what = "folder"
        elif path.exists():
            found, what = [path], "file"
        elif _PRINTF.search(path.name) or _HASHES.search(path.name):
            found, what = list(expand_sequence(path).values()), "sequence"
        elif _GLOB_CHARS.search(str(spec)):
            found = sorted((Path(p) for p in glob.glob(str(spec)) if wanted(Path(p))), key=_natural)
            what = "glob"
        else:
            raise ShapemapError(f"{spec}: no such file")
        if not found:
            raise ShapemapError(f"{spec}: the {what} has no input files" + (
                f" ({', '.join(sorted(exts))})" if exts and what in ("folder", "glob") else ""))
        files += found
    return files


def output_name(path, folder, suffix, ext=None):
    """The batch output of input `path`: ``folder/<stem><suffix><ext>``.

    Examples
    --------
    >>> output_name("shots/bottle.png", "out", "_shape").as_posix()
    'out/bottle_shape.png'
    >>> output_name("mesh/cup.obj", "out", "_shape").as_posix()
    'out/cup_shape.png'
    >>> output_name("a/scan.TIF", "out", "_comp", ".png").as_posix()
    'out/scan_comp.png'
    """
    path = Path(path)
    if ext is None:
        ext = path.suffix if path.suffix.lower() in KEPT_SUFFIXES else ".png"
    elif not ext.startswith("."):
        ext = "." + ext
    return Path(folder) / f"{path.stem}{suffix}{ext}"


def is_batch(args, input, paired=()):
    """True if the namespace asks for a batch (several inputs or a pattern/folder)."""
    specs = _as_list(getattr(args, input))
    if len(specs) > 1 or any(Path(s).is_dir() or is_pattern(s) for s in specs):
        return True
    return any(_is_sequence(getattr(args, name, None)) for name in paired)


def _as_list(value):
    if value is None:
        return []
    return [value] if isinstance(value, (str, os.PathLike)) else list(value)


def _is_sequence(value):
    return value is not None and not Path(value).exists() and bool(
        _PRINTF.search(Path(value).name) or _HASHES.search(Path(value).name))


def plan_batch(args, suffix, *, input="input", output="output", paired=(), also=None,
               extensions=IMAGE_SUFFIXES):
    """The runs of a batch: a list of (name, namespace) pairs, one per input.

    Parameters
    ----------
    args : argparse.Namespace
        As parsed; ``getattr(args, input)`` is a list of specs and
        ``getattr(args, output)`` the output folder.
    suffix : str
        Default for ``--suffix``.
    input, output : str
        Namespace attributes of the input and the output file.
    paired : sequence of str
        Attributes that may also name a numbered sequence (shapecomp's
        ``background``): frame k of each goes with frame k of the input
        (which may be a single file, repeated).
    also : dict, optional
        Other outputs, attribute -> tail: a batch reads the attribute as a
        folder and gives each run ``folder/<stem><tail>`` (``{"preview":
        "_preview.png"}``; ``{"passes": ""}`` for a folder per input).
    extensions : sequence of str, optional
        See :func:`expand_inputs`.

    Returns
    -------
    runs : list of (str, argparse.Namespace)
        Every namespace has absolute paths (inputs, outputs, and any other
        option naming an existing file), ``quiet=True`` and no batch options.
    """
    specs = _as_list(getattr(args, input))
    sequences = {name: expand_sequence(getattr(args, name)) for name in paired
                 if _is_sequence(getattr(args, name, None))}
    for name, frames in sequences.items():
        if not frames:
            raise ShapemapError(f"{getattr(args, name)}: the sequence has no files")
    if len(specs) == 1 and _is_sequence(specs[0]):
        sequences = {input: expand_sequence(specs[0]), **sequences}
        if not sequences[input]:
            raise ShapemapError(f"{specs[0]}: the sequence has no files")
    if sequences:
        if len(specs) != 1 or not (input in sequences or Path(specs[0]).is_file()):
            raise ShapemapError("a numbered sequence goes with one input file or one input sequence, not "
                                + (f"{len(specs)} inputs" if len(specs) != 1 else f"{specs[0]}"))
        numbers = [set(frames) for frames in sequences.values()]
        common = sorted(set.intersection(*numbers))
        if any(n != set(common) for n in numbers):
            names = ", ".join(str(getattr(args, k))[0:80] for k in sequences)
            raise ShapemapError(f"the sequences {names} do not have the same frame numbers")
        lead = next(iter(sequences))
        table = [{name: str(sequences[name][k]) if name in sequences else
                  (specs[0] if name == input else getattr(args, name)) for name in (input, *paired)}
                 for k in common]
        naming = [Path(row[lead]) for row in table]
    else:
        files = expand_inputs(specs, extensions=extensions)
        table = [{input: str(f)} for f in files]
        naming = files
    folder = Path(getattr(args, output))
    if folder.exists() and not folder.is_dir():
        raise ShapemapError(f"{folder}: a batch writes into a folder, and this is a file")
    suffix = args.suffix if getattr(args, "suffix", None) is not None else suffix
    ext = getattr(args, "out_ext", None)
    runs = []
    for row, name_from in zip(table, naming):
        key = output_name(name_from, folder, suffix, ext).resolve()
        ns = argparse.Namespace(**{k: _absolute(v) for k, v in vars(args).items()})
        for name, value in row.items():
            setattr(ns, name, None if value is None else os.path.abspath(value))
        setattr(ns, output, str(key))
        for name, tail in (also or {}).items():
            if getattr(args, name, None):
                setattr(ns, name, os.path.abspath(Path(getattr(args, name)) / f"{name_from.stem}{tail}"))
        for name, value in (("jobs", 1), ("dask", None), ("quiet", True)):
            if hasattr(ns, name):
                setattr(ns, name, value)
        runs.append((str(name_from), ns))
    return runs


def default_files(input, output, also=None):
    """A tool's ``files(args)`` when it names none: the input attribute read, the output and
    the `also` attributes written."""
    def files(args):
        outputs = [(None, getattr(args, output))]
        outputs += [(f"--{name.replace('_', '-')}", getattr(args, name, None)) for name in (also or {})]
        return [getattr(args, input)], outputs, ()
    return files


def check_runs(runs, files, made=()):
    """One table of every destination of every run, checked once against every input (item 3).

    `files(ns)` gives a run's (inputs, outputs, folders): outputs as (flag, path)
    pairs or (flag, path, allowed suffixes) triples; `made` are folders the batch makes. An output that is an input of any run, that two runs (or two options)
    would both write, or that is not a regular file stops the batch before anything
    is written; a missing input fails only its own run later.
    """
    from ..render._io import check_files

    inputs, outputs, folders, kinds = [], [], list(made), []
    for name, ns in runs:
        ins, outs, dirs = files(ns)
        inputs += [i for i in ins if isinstance(i, (str, os.PathLike)) and os.path.lexists(i)]
        for flag, path, *allowed in outs:
            if path is not None:
                outputs.append((flag if name is None else f"{name}'s {flag}" if flag else name, path))
                kinds += [(path, flag or "-o", allowed[0])] if allowed else []
        folders += [d for d in dirs if d is not None]
    check_files(inputs=inputs, outputs=outputs, folders=folders)
    for path, flag, allowed in kinds:
        check_suffix(path, flag, allowed)


def _absolute(value):
    """An existing relative file name (with a suffix, so never a keyword such as 'inflate')
    made absolute, so that a worker started elsewhere (Dask) finds it; anything else as it is."""
    if isinstance(value, str) and Path(value).suffix and not os.path.isabs(value) and os.path.isfile(value):
        return os.path.abspath(value)
    return value


def run_one(handler, name, args):
    """Run ``handler(args)`` and return a :class:`Result`; never raises.

    Expected failures (:class:`ShapemapError`, ``OSError``, a non-zero
    status) give their one-line message; anything else also keeps its
    traceback in ``Result.detail``.
    """
    from ..render._io import atomic_outputs

    try:
        with atomic_outputs():  # a run writes all its outputs or none
            status = handler(args)
    except ShapemapError as exc:
        return Result(name, False, str(exc).splitlines()[0] if str(exc) else "failed")
    except OSError as exc:
        return Result(name, False, error_line(exc))
    except SystemExit as exc:
        return Result(name, False, f"exited with status {exc.code}")
    except Exception as exc:  # a bug in the tool: report it and go on with the others
        return Result(name, False, f"{exc.__class__.__name__}: {exc}", traceback.format_exc())
    if status not in (None, 0):
        return Result(name, False, f"exited with status {status}")
    return Result(name, True)


#: Runs each process keeps in flight at once: while one renders, another reads or writes
#: (PNG codecs and most of NumPy/OpenCV release the GIL). 1 makes a batch strictly serial.
IO_THREADS = 2


def _watch_parent(parent):
    """In a worker: when the parent dies (even by -9), end this process the way SIGTERM would,
    so that temporary files go and nothing keeps the caller's pipes open."""
    import signal
    import threading
    import time

    def watch():
        while os.getppid() == parent:
            time.sleep(0.25)
        os.kill(os.getpid(), signal.SIGTERM)

    threading.Thread(target=watch, name="parent-watch", daemon=True).start()


def _worker_init(parent=None):
    import signal

    from ..render._io import remove_pending

    # Each process gets one core's share: OpenCV's own threads would fight the pool.
    try:
        import cv2

        cv2.setNumThreads(1)
    except ImportError:  # pragma: no cover
        pass

    def on_term(signum, frame):  # the pool's threads may be writing: drop their temporary files, go
        remove_pending()
        os._exit(143)

    signal.signal(signal.SIGTERM, on_term)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the parent, which stops the pool
    if parent is not None:
        _watch_parent(parent)


def run_many(handler, runs, threads):
    """``run_one`` over `runs` with `threads` in flight; Results in completion order (a list)."""
    if threads <= 1 or len(runs) == 1:
        return [run_one(handler, name, ns) for name, ns in runs]
    with concurrent.futures.ThreadPoolExecutor(threads) as pool:
        return list(pool.map(lambda run: run_one(handler, *run), runs))


def _threads_local(handler, runs, threads):
    if threads <= 1 or len(runs) == 1:
        for name, ns in runs:
            yield run_one(handler, name, ns)
        return
    with concurrent.futures.ThreadPoolExecutor(threads) as pool:
        futures = [pool.submit(run_one, handler, name, ns) for name, ns in runs]
        try:
            for future in concurrent.futures.as_completed(futures):
                yield future.result()
        except BaseException:
            for future in futures:
                future.cancel()
            raise


def _chunks(runs, jobs):
    """Contiguous runs per task (neighbouring frames share a worker's caches), small enough
    that progress moves and a crash costs little."""
    size = max(1, min(8, len(runs) // (4 * jobs)))
    return [runs[i:i + size] for i in range(0, len(runs), size)]


def _pool(jobs):
    import multiprocessing

    # spawn, not fork: the parent may hold threads (tqdm, OpenGL) that fork would copy half-way
    ctx = multiprocessing.get_context("spawn")
    return concurrent.futures.ProcessPoolExecutor(jobs, mp_context=ctx, initializer=_worker_init,
                                                  initargs=(os.getpid(),))


def _stop(pool):
    """Shut a pool down now: pending work cancelled, workers ended (they drop their temp files)."""
    procs = list(getattr(pool, "_processes", {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        if proc.is_alive():
            proc.terminate()
    for proc in procs:
        proc.join(5)


def _local(handler, runs, jobs, threads=None):
    threads = IO_THREADS if threads is None else threads
    if jobs <= 1 or len(runs) == 1:
        yield from _threads_local(handler, runs, threads)
        return
    retry = []
    pool = _pool(min(jobs, len(runs)))
    try:
        futures = {pool.submit(run_many, handler, chunk, threads): chunk for chunk in _chunks(runs, jobs)}
        for future in concurrent.futures.as_completed(futures):
            try:
                yield from future.result()
            except concurrent.futures.process.BrokenProcessPool:
                retry += futures[future]  # a worker died: these may be innocent, each gets a fresh one
    except BaseException:
        _stop(pool)
        raise
    pool.shutdown()
    # each input of a dead worker once more, alone in a fresh process, `jobs` at a time
    pools = {}
    try:
        for name, ns in retry:
            p = _pool(1)
            pools[p.submit(run_one, handler, name, ns)] = (p, name)
            if len(pools) >= jobs:
                yield from _drain(pools, 1)
        yield from _drain(pools, 0)
    except BaseException:
        for p, _ in pools.values():
            _stop(p)
        raise


def _drain(pools, keep):
    while len(pools) > keep:
        done, _ = concurrent.futures.wait(pools, return_when=concurrent.futures.FIRST_COMPLETED)
        for future in done:
            p, name = pools.pop(future)
            try:
                yield future.result()
            except concurrent.futures.process.BrokenProcessPool:
                yield Result(name, False, "its worker process died twice (a crash or out of memory)")
            p.shutdown()


def _dask(handler, runs, address):
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise ShapemapError("--dask needs distributed: pip install 'shapemaps[dask]'") from None
    try:
        client = Client(address, set_as_default=False)  # waits distributed.comm.timeouts.connect
    except (OSError, TimeoutError, ValueError) as exc:
        raise ShapemapError(f"--dask: cannot reach the scheduler at {address} ({exc})") from None
    with client:
        futures = [client.submit(run_one, handler, name, ns, pure=False) for name, ns in runs]
        for future in as_completed(futures, loop=client.loop):
            yield future.result()


def run_batch(args, handler, suffix, *, input="input", output="output", paired=(), also=None,
              extensions=IMAGE_SUFFIXES, prog=None, files=None, check=None):
    """Run `handler` once, or once per input of a batch; returns the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed by a parser that went through :func:`add_batch_args`.
    handler : callable
        ``handler(args) -> int``, importable by name (a module-level
        function), since a batch sends it to other processes or machines.
    suffix : str
        Appended to each output's stem (``"_shape"``, ``"_comp"``).
    input, output, paired, also, extensions
        See :func:`plan_batch`.
    prog : str, optional
        The tool's name in messages (default: the parser's).
    files : callable, optional
        ``files(args) -> (inputs, outputs, folders)``: every file one run reads,
        every file it writes as (flag, path) pairs, and the folders it makes.
        Checked as one table before anything is written (:func:`check_runs`);
        default: the input read, the output and the `also` options written.
    check : callable, optional
        ``check(args)``: the flags' checks, run once before any file is read.

    Returns
    -------
    status : int
        The handler's status without a batch; else 0 when every run
        succeeded, 1 when some failed (each named on stderr).

    Raises
    ------
    ShapemapError
        Unusable arguments (nothing ran; the CLI exits with status 2).

    Notes
    -----
    Each run writes all its outputs or none (:func:`render._io.atomic_outputs`).
    A worker process that dies (a crash, the OOM killer) costs its inputs one
    retry each, alone in a fresh process; workers end when the parent does
    (SIGTERM, Ctrl-C, or -9: they watch their parent).
    """
    files = files or default_files(input, output, also)
    if check is not None:
        check(args)
    if not is_batch(args, input, paired):
        from ..render._io import atomic_outputs

        single = _as_list(getattr(args, input))
        setattr(args, input, single[0] if single else None)
        check_runs([(None, args)], files)
        with atomic_outputs():  # all outputs or none
            return handler(args)
    runs = plan_batch(args, suffix, input=input, output=output, paired=paired, also=also,
                      extensions=extensions)
    check_runs(runs, files, made=[getattr(args, output)] + [getattr(args, n, None) for n in (also or {})])
    prog = prog or getattr(args, "batch_prog", None) or Path(sys.argv[0]).name
    Path(getattr(args, output)).mkdir(parents=True, exist_ok=True)
    for name in (also or {}):
        if getattr(args, name, None):
            Path(getattr(args, name)).mkdir(parents=True, exist_ok=True)
    dask = getattr(args, "dask", None)
    results = _dask(handler, runs, dask) if dask else _local(handler, runs, getattr(args, "jobs", 1))
    order = {name: i for i, (name, _) in enumerate(runs)}
    written = {name: [out[1] for out in files(ns)[1] if out[1] is not None] for name, ns in runs}
    failed, done = [], 0
    bar = progress(total=len(runs), desc=prog, quiet=getattr(args, "quiet", False), unit="file")
    from ..render._io import WRITTEN

    try:
        with bar:
            for result in results:
                bar.update(1)
                if result.ok:
                    done += 1
                    if dask or getattr(args, "jobs", 1) > 1:  # written by another process: recorded here
                        WRITTEN.extend(str(p) for p in written[result.name])
                    continue
                failed.append(result.name)
                message = result.message.replace(os.path.abspath(result.name), result.name)
                if result.name not in message:  # the path once, at the start
                    message = f"{result.name}: {message}"
                bar.write(f"{prog}: error: {message}", file=sys.stderr)
                if result.detail:
                    bar.write(result.detail.rstrip(), file=sys.stderr)
    except KeyboardInterrupt:
        print(f"{prog}: {done} of {len(runs)} inputs done before the interruption", file=sys.stderr)
        raise
    if failed:
        failed.sort(key=order.get)
        print(f"{prog}: {len(failed)} of {len(runs)} inputs failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0
