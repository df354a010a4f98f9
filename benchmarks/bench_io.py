"""Image I/O speed: 16-bit RGBA PNG and TIFF codecs, and the toolkit's own readers and writers.

    python benchmarks/bench_io.py                 # 4096x4096, every candidate codec
    python benchmarks/bench_io.py --size 1024 --repeat 5

The image is a real shape map (samples/bottle/shape.png, 16-bit) resized to
SIZE x SIZE with cubic interpolation: smooth gradients in x, y, d and an
antialiased coverage, as the producers write them. Each codec encodes and
decodes the same uint16 RGBA array in memory (best of --repeat, wall time and, in brackets, CPU time);
the size column is the encoded bytes, beside the size OpenCV's default PNG
settings give ("today": what render.write_shapemap wrote before this change).
Every decode is checked to give the array back exactly. The last rows time
``render.write_shapemap`` / ``render.read_shapemap`` / ``render.image_bits`` (from
the header alone) end to end on a file, and the OpenEXR writer (half, float). The machine has 2 cores shared with other work: the
load average is printed beside the figures.
"""

import argparse
import io
import os
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

import shapemaps.render as render
from shapemaps.render import _imageio

ROOT = Path(__file__).resolve().parents[1]


def _best(fn, repeat):
    """(best wall seconds, best CPU seconds, result) over `repeat` runs."""
    best, cpu, out = float("inf"), float("inf"), None
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        out = fn()
        best, cpu = min(best, time.perf_counter() - t), min(cpu, time.process_time() - c)
    return best, cpu, out


def _bgra(rgba):
    return np.ascontiguousarray(rgba[:, :, [2, 1, 0, 3]])


def candidates():
    """(name, encode(rgba)->bytes, decode(bytes)->rgba) for every codec installed."""
    out = []

    def cv_png(level):
        params = [] if level is None else [cv2.IMWRITE_PNG_COMPRESSION, level]
        return (lambda a: cv2.imencode(".png", _bgra(a), params)[1].tobytes())

    def cv_dec(b):
        return _bgra(cv2.imdecode(np.frombuffer(b, np.uint8), cv2.IMREAD_UNCHANGED))

    out.append(("opencv png default", cv_png(None), cv_dec))
    for level in (1, 2, 3):
        out.append((f"opencv png level {level}", cv_png(level), cv_dec))
    try:
        import imagecodecs

        for level in (1, 2, 3):
            out.append((f"imagecodecs png (libpng) level {level}",
                        lambda a, lv=level: imagecodecs.png_encode(a, level=lv), imagecodecs.png_decode))
        for level in (1, 2, 3):
            out.append((f"imagecodecs png (libpng) level {level}, Up filter{' (chosen)' if level == 1 else ''}",
                        lambda a, lv=level: imagecodecs.png_encode(a, level=lv, filter=imagecodecs.PNG.FILTER.UP),
                        imagecodecs.png_decode))
        for level in (1, 2, 3):
            out.append((f"imagecodecs spng level {level}",
                        lambda a, lv=level: imagecodecs.spng_encode(a, level=lv), imagecodecs.spng_decode))
    except ImportError:
        print("imagecodecs not installed: pip install imagecodecs")
    try:
        import pyspng

        enc = out[1][1]  # pyspng only decodes: time its decode of OpenCV's level-1 file
        out.append(("pyspng (decode only)", enc, lambda b: pyspng.load(b)))
    except ImportError:
        print("pyspng not installed: pip install pyspng")
    # Pillow has no 16-bit RGBA mode (I;16 is grey only): it cannot take part.
    out.append(("opencv tiff deflate", lambda a: cv2.imencode(".tif", _bgra(a), [
        cv2.IMWRITE_TIFF_COMPRESSION, cv2.IMWRITE_TIFF_COMPRESSION_ADOBE_DEFLATE])[1].tobytes(), cv_dec))
    out.append(("opencv tiff default (lzw)", lambda a: cv2.imencode(".tif", _bgra(a))[1].tobytes(), cv_dec))
    try:
        import tifffile

        for comp, level, pred in (("zlib", 1, True), ("zlib", 6, True), ("zstd", 1, True), (None, None, False)):
            name = (f"tifffile {comp or 'none'}{'' if level is None else f' level {level}'}{' +predictor' if pred else ''}"
                    f"{' (chosen)' if (comp, level) == ('zlib', 1) else ''}")

            def enc(a, comp=comp, level=level, pred=pred):
                buf = io.BytesIO()
                tifffile.imwrite(buf, a, photometric="rgb", extrasamples=["unassalpha"],
                                 compression=comp, compressionargs=None if level is None else {"level": level},
                                 predictor=pred or None, rowsperstrip=64)
                return buf.getvalue()

            out.append((name, enc, lambda b: tifffile.imread(io.BytesIO(b))))
    except ImportError:
        print("tifffile not installed: pip install tifffile")
    return out


def shapemap(size):
    sm = render.read_shapemap(ROOT / "samples/bottle/shape.png")
    data = cv2.resize(sm.data, (size, size), interpolation=cv2.INTER_CUBIC)
    return render.encode_shapemap(np.clip(data, [-1, -1, 0, 0], 1).astype(np.float32))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=4096)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    rgba = shapemap(args.size)
    mp = rgba.shape[0] * rgba.shape[1] / 1e6
    print(f"{args.size}x{args.size} 16-bit RGBA shape map ({mp:.1f} MP), best of {args.repeat}; "
          f"load average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f}; cv2 {cv2.__version__}")
    rows, today = [], None
    for name, enc, dec in candidates():
        t_enc, c_enc, data = _best(lambda: enc(rgba), args.repeat)
        t_dec, c_dec, back = _best(lambda: dec(data), args.repeat)
        ok = back is not None and back.shape == rgba.shape and np.array_equal(back, rgba)
        today = today or len(data)
        rows.append((name, t_enc, c_enc, t_dec, c_dec, len(data), ok))
    print("| codec | write s (CPU s) | read s (CPU s) | MB | size vs today | exact |\n|---|---|---|---|---|---|")
    for name, t_enc, c_enc, t_dec, c_dec, n, ok in rows:
        print(f"| {name} | {t_enc:.3f} ({c_enc:.3f}) | {t_dec:.3f} ({c_dec:.3f}) | {n / 1e6:.1f} | "
              f"{n / today - 1:+.1%} | {'yes' if ok else 'NO'} |")
    with tempfile.TemporaryDirectory() as tmp:
        sm = render.ShapeMap(render.decode_shapemap(rgba))
        for suffix in (".png", ".tif"):
            path = Path(tmp) / f"map{suffix}"
            t_w, c_w, _ = _best(lambda: render.write_shapemap(path, sm), args.repeat)
            t_r, c_r, back = _best(lambda: render.read_shapemap(path), args.repeat)
            t_b, _, bits = _best(lambda: (_imageio._SEEN.clear(), render.image_bits(path))[1], args.repeat)
            exact = np.array_equal(render.encode_shapemap(back), rgba)
            print(f"render.write_shapemap {suffix}: {t_w:.3f} s (CPU {c_w:.3f}; {path.stat().st_size / 1e6:.1f} MB); "
                  f"read_shapemap: {t_r:.3f} s (CPU {c_r:.3f}; exact: {exact}); image_bits: {t_b * 1e3:.2f} ms -> {bits}")
        path = Path(tmp) / "map.exr"
        for bits in (16, 32):
            t_w, c_w, _ = _best(lambda: render.write_shapemap(path, sm, bits=bits), args.repeat)
            t_r, c_r, back = _best(lambda: render.read_shapemap(path), args.repeat)
            err = float(np.abs(back.data - sm.data).max())
            print(f"render.write_shapemap .exr {'half' if bits == 16 else 'float'}: {t_w:.3f} s (CPU {c_w:.3f}; "
                  f"{path.stat().st_size / 1e6:.1f} MB); read: {t_r:.3f} s (CPU {c_r:.3f}); max error {err:.2e}")
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
