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
    ap.add_argument("--threads", type=int, nargs="+", default=[2],
                    help="runs in flight per process (tools.batch.IO_THREADS; 1 = serial)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        t0 = time.perf_counter()
        make_frames(tmp, args.frames)
        print(f"inputs: {args.frames} frames of {W}x{H} (16-bit shape maps + 8-bit plates), "
              f"made in {time.perf_counter() - t0:.1f} s")
        for plates in args.plates:
            plate = "plate_%04d.png" if plates == "sequence" else "plate_0000.png"
            for jobs in args.jobs:
                for threads in args.threads:
                    times, cpus = [], []
                    for rep in range(args.repeat):
                        out = tmp / f"out_{plates}_{jobs}_{threads}_{rep}"
                        code = ("from shapemaps.tools import batch; batch.IO_THREADS = %d; "
                                "from shapemaps.tools.shapecomp import main; raise SystemExit(main())" % threads)
                        cmd = [sys.executable, "-c", code, str(tmp / "shape_%04d.png"), "-b", str(tmp / plate),
                               "-e", str(tmp / "env.png"), "--gloss", "2", "-o", str(out), "-q", "--jobs", str(jobs)]
                        load = os.getloadavg()[0]
                        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
                        t0 = time.perf_counter()
                        subprocess.run(cmd, check=True)
                        times.append(time.perf_counter() - t0)
                        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
                        cpus.append(r1.ru_utime + r1.ru_stime - r0.ru_utime - r0.ru_stime)
                        assert len(list(out.iterdir())) == args.frames
                    best = min(times)
                    print(f"plates {plates:8s} --jobs {jobs} threads {threads}: {args.frames / best:6.2f} frames/s "
                          f"({best:.1f} s wall, {min(cpus) / args.frames:.2f} CPU s per frame, {args.frames} frames, "
                          f"best of {args.repeat}; load before {load:.1f}, after {os.getloadavg()[0]:.1f} on "
                          f"{os.cpu_count()} cores)", flush=True)


if __name__ == "__main__":
    main()
