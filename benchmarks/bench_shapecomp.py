"""`shapecomp` end to end as a process: a 1080p 16-bit shape map over an 8-bit photo.

    python benchmarks/bench_shapecomp.py                      # 7 runs, median
    python benchmarks/bench_shapecomp.py --against /path/to/checkout --repeat 9

Each run is ``python -m shapemaps.tools.shapecomp shape.png -b photo.png -q -o
out.png`` in a fresh process (start-up, imports, reading both files, one cold
render with the default parameters, writing the 8-bit PNG), timed with
time.perf_counter; CPU time is the child's user + system time. The inputs are
bench_batch.py's first frame (a glass ball on a 1920x1080 16-bit map, an 8-bit
plate). ``--against`` runs another checkout of the repository (say a
``git archive`` of main) interleaved with this one, run for run, on the same
inputs, and checks that both write the same pixels. The import figure is
``python -X importtime -m shapemaps.tools.shapecomp --help``'s total and what
the import of ``shapemaps.render`` pulls in. The machine may be shared: the load
average is printed beside the figures.
"""

import argparse
import os
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
TARGET_S = 0.6
#: What a plain composite must not import (issue 14): each costs import time for nothing.
HEAVY = ("scipy.sparse", "scipy.ndimage", "skimage", "trimesh", "pyamg", "tqdm", "OpenEXR", "embreex", "pyrender",
         "svgelements", "PIL", "tifffile", "imageio")


def checkout_env(root):
    """Environment that runs the package `shapemaps` of the checkout `root`."""
    from _checkout import checkout_tree

    tree = checkout_tree(root)
    return {**os.environ, "PYTHONPATH": str(tree), "BENCH_CWD": str(tree)}


def run(cmd, env):
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, cwd=env["BENCH_CWD"])
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, r1.ru_utime + r1.ru_stime - r0.ru_utime - r0.ru_stime


def import_figures(env):
    """(total import ms of `shapecomp --help`, heavy modules a composite's imports pull in)."""
    err = subprocess.run([sys.executable, "-X", "importtime", "-m", "shapemaps.tools.shapecomp", "--help"],
                         capture_output=True, text=True, env=env, check=True, cwd=env["BENCH_CWD"]).stderr
    top = [int(m.group(1)) for m in re.finditer(r"import time:\s+\d+ \|\s+(\d+) \| \S", err)]
    code = ("import sys, shapemaps.tools.shapecomp, shapemaps.render; "
            f"print(' '.join(m for m in {HEAVY!r} if m in sys.modules))")
    heavy = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                           check=True, cwd=env["BENCH_CWD"]).stdout.split()
    return sum(top) / 1e3, heavy


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--against", help="another checkout of the repository, run interleaved")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(HERE))
    import bench_batch
    import shapemaps.render as render

    # run from a folder without a `shapemaps` in it (the current one would shadow PYTHONPATH)
    variants = [("this", {**os.environ, "BENCH_CWD": tempfile.gettempdir()})]
    if args.against:
        variants.append((f"against {args.against}", checkout_env(args.against)))
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        bench_batch.make_frames(tmp, 1)
        shape, photo = tmp / "shape_0000.png", tmp / "plate_0000.png"
        print(f"inputs: {shape.name} {render.image_bits(shape)}-bit, {photo.name} {render.image_bits(photo)}-bit, "
              f"1920x1080; {os.cpu_count()} CPUs")
        times = {name: [] for name, _ in variants}
        for name, env in variants:  # once each first: page cache, .pyc files
            run([sys.executable, "-m", "shapemaps.tools.shapecomp", str(shape), "-b", str(photo), "-q",
                 "-o", str(tmp / "warmup.png")], env)
        loads = [os.getloadavg()[0]]
        for rep in range(args.repeat):
            for name, env in variants:
                out = tmp / f"out_{len(times[name])}_{variants.index((name, env))}.png"
                times[name].append(run([sys.executable, "-m", "shapemaps.tools.shapecomp", str(shape), "-b",
                                        str(photo), "-q", "-o", str(out)], env))
            loads.append(os.getloadavg()[0])
        if args.against:
            a = render.read_image(tmp / "out_0_0.png")
            b = render.read_image(tmp / "out_0_1.png")
            print(f"outputs: max difference {float(np.abs(a - b).max()) * 255:.0f} codes (8-bit)")
        for name, env in variants:
            wall = statistics.median(t[0] for t in times[name])
            cpu = statistics.median(t[1] for t in times[name])
            imports, heavy = import_figures(env)
            print(f"{name}: shapecomp end to end {wall:.3f} s wall ({cpu:.3f} s CPU), median of {args.repeat}; "
                  f"target <= {TARGET_S} s; imports of --help {imports:.0f} ms; heavy modules imported: "
                  f"{' '.join(heavy) or 'none'}")
        print(f"load average over the runs: {min(loads):.1f}-{max(loads):.1f}")


if __name__ == "__main__":
    main()
