"""Batch throughput: 100 frames of 1080p through `shapecomp` with --jobs 1 and --jobs 2.

The frames are an animated object over an animated plate: a numbered sequence
of 1920x1080 16-bit shape maps (a glass ball that moves) paired frame by frame
with a sequence of 8-bit plates, generated in a temporary folder; and the same
shape maps over one still plate (--plates one), where the batch reads the plate
and builds its blur pyramids once per thread (shapecomp.over_plate). Each run is
the real command in a fresh process (start-up, reading, rendering, PNG
writing), timed with time.perf_counter; the figure is frames per second,
best of --repeat runs. The machine has 2 cores shared with other work: say so
when quoting the numbers.

    python benchmarks/bench_batch.py [--frames 100] [--repeat 1] [--jobs 1 2] [--plates sequence one]
    python benchmarks/bench_batch.py --frames 40 --jobs 2 --against /path/to/checkout

``--against`` runs another checkout of the repository (say a ``git archive`` of
main) interleaved with this one, run for run, and checks that both wrote the
same frames. The target of issue 14 (>= 5 frames/s at 1080p with --jobs 2) is
printed beside the figures.
"""

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import shapemaps.render as render

W, H = 1920, 1080
TARGET_FPS = 5.0


def make_frames(folder, count):
    rng = np.random.default_rng(0)
    v, u = np.mgrid[0:H, 0:W].astype(np.float32)
    texture = rng.random((H // 8, W // 8, 3)).astype(np.float32)
    import cv2

    texture = cv2.resize(texture, (W, H), interpolation=cv2.INTER_LINEAR)
    for k in range(count):
        cx, cy, r0 = 400 + 11 * k, 540 + 200 * np.sin(k / 10), 280
        r = np.hypot(u - cx, v - cy) / r0
        inside = r < 1
        sm = render.ShapeMap.from_channels(np.where(inside, (u - cx) / r0, 0), np.where(inside, (cy - v) / r0, 0),
                                           np.sqrt(np.clip(1 - r**2, 0, 1)), np.clip((1 - r) * r0 / 2, 0, 1))
        render.write_shapemap(folder / f"shape_{k:04d}.png", sm)
        plate = 0.5 + 0.5 * np.sin((u[..., None] + 7 * k) / np.float32([90, 130, 170]))
        render.write_image(folder / f"plate_{k:04d}.png", 0.6 * plate + 0.4 * np.roll(texture, 5 * k, axis=1))
    render.write_image(folder / "env.png", texture[:512, :512])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=100)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--jobs", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--plates", nargs="+", choices=("sequence", "one"), default=["sequence", "one"])
    ap.add_argument("--against", metavar="CHECKOUT", help="also run this other checkout, interleaved")
    ap.add_argument("--threads", type=int, nargs="+", default=[2],
                    help="runs in flight per process (tools.batch.IO_THREADS; 1 = serial)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        t0 = time.perf_counter()
        make_frames(tmp, args.frames)
        print(f"inputs: {args.frames} frames of {W}x{H} (16-bit shape maps + 8-bit plates), "
              f"made in {time.perf_counter() - t0:.1f} s")
        variants = [("this", {**os.environ}, tempfile.gettempdir())]
        if args.against:
            from _checkout import checkout_tree

            tree = checkout_tree(args.against)
            variants.append((f"against {args.against}", {**os.environ, "PYTHONPATH": str(tree)}, str(tree)))
        for plates in args.plates:
            plate = "plate_%04d.png" if plates == "sequence" else "plate_0000.png"
            for jobs in args.jobs:
                for threads in args.threads:
                    times = {name: [] for name, _, _ in variants}
                    cpus = {name: [] for name, _, _ in variants}
                    load = os.getloadavg()[0]
                    for rep in range(args.repeat):
                        for v, (name, env, cwd) in enumerate(variants):
                            out = tmp / f"out_{plates}_{jobs}_{threads}_{rep}_{v}"
                            code = ("from shapemaps.tools import batch; batch.IO_THREADS = %d; "
                                    "from shapemaps.tools.shapecomp import main; raise SystemExit(main())" % threads)
                            cmd = [sys.executable, "-c", code, str(tmp / "shape_%04d.png"), "-b", str(tmp / plate),
                                   "-e", str(tmp / "env.png"), "--gloss", "2", "-o", str(out), "-q", "--jobs", str(jobs)]
                            r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
                            t0 = time.perf_counter()
                            subprocess.run(cmd, check=True, env=env, cwd=cwd)
                            times[name].append(time.perf_counter() - t0)
                            r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
                            cpus[name].append(r1.ru_utime + r1.ru_stime - r0.ru_utime - r0.ru_stime)
                            assert len(list(out.iterdir())) == args.frames
                    if args.against:
                        a, b = (tmp / f"out_{plates}_{jobs}_{threads}_0_{v}" for v in (0, 1))
                        diff = max(float(np.abs(render.read_image(p) - render.read_image(b / p.name)).max())
                                   for p in a.iterdir()) * 255
                        print(f"  outputs of the two: max difference {diff:.0f} codes (8-bit)")
                    for name, _, _ in variants:
                        best = min(times[name])
                        print(f"{name}: plates {plates:8s} --jobs {jobs} threads {threads}: "
                              f"{args.frames / best:6.2f} frames/s, target >= {TARGET_FPS} "
                              f"({best:.1f} s wall, {min(cpus[name]) / args.frames:.2f} CPU s per frame, "
                              f"{args.frames} frames, best of {args.repeat}; load before {load:.1f}, after "
                              f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)", flush=True)

if __name__ == "__main__":
    main()
