"""Timings of photo2shapemap and normal2shapemap on big inputs (prints, no asserts).

    python benchmarks/bench_photo.py [--repeat N]

1. A 12-megapixel (4000x3000) photo rendered by pyrender (tests/_photo_scenes.py,
   16 lights per source to keep the setup short), automatic mask (GrabCut on a
   0.5 MP copy, guided-filter refinement at full size; also 1 MP, with the IoU
   against the ray-cast silhouette): the library call, then the
   CLI end to end (read the PNG, write the 16-bit shape map). Target <= 10 s.
   The mask step without and with the two-light check (issue 20), interleaved
   (off, on, off, on ...), wall and CPU time, on that photo (the check finds
   nothing to do) and on the same objects over the red cloth through a phone
   camera (tests/_photo_scenes.camera_effects, level 2, JPEG 85), where it runs
   GrabCut a second time. That camera's photo end to end (--denoise auto smooths it,
   and the rim's first-order fit runs), and the fit alone on a 12 MP disk.
2. A 4096x4096 16-bit normal map of a sphere, --thickness normal-z: the library
   call, then the CLI end to end. Target <= 2 s.

Medians of N runs (default 3), time.perf_counter (and time.process_time for the
mask step: the machine is shared, so CPU time says more than wall time); setup is
outside the timed region. The load average is printed beside the figures.
"""

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from _timing import interleaved

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))


def timed(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), min(times)


def load():
    return "load average " + " / ".join(f"{v:.1f}" for v in os.getloadavg())


def sphere_codes(n):
    c = ((np.arange(n, dtype=np.float32) + 0.5) / n * 2 - 1) / 0.9
    u, v = np.meshgrid(c, -c)
    nz = np.sqrt(np.clip(1 - u * u - v * v, 0, 1))
    inside = nz > 0
    n3 = np.where(inside[..., None], np.dstack([u, v, nz]), np.float32([0, 0, 1]))
    return np.clip(np.rint(32768 + 32767 * n3), 0, 65535).astype(np.uint16)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()

    import _photo_scenes as scenes
    import shapemaps.render as render
    from shapemaps.tools.normal2shapemap import main as normal_cli
    from shapemaps.tools.photo2shapemap import main as photo_cli
    from shapemaps.authoring.normalmap import normalmap_to_shapemap
    from shapemaps.authoring.photo import grabcut_mask, photo_to_shapemap

    tmp = Path(tempfile.mkdtemp(prefix="bench_photo_"))
    t0 = time.perf_counter()
    photo = scenes.render_scene(scenes.default_objects(), shape=(3000, 4000),
                                background="astronaut", n_lights=16)
    print(f"setup: rendered a {photo.shape[1]}x{photo.shape[0]} photo in "
          f"{time.perf_counter() - t0:.1f} s")
    render.write_image(tmp / "photo.png", photo / np.float32(255))
    as_float = photo / np.float32(255)

    t0 = time.perf_counter()
    true_mask, _ = scenes.truth(scenes.default_objects(), shape=photo.shape[:2])
    print(f"setup: true silhouette by ray casting in {time.perf_counter() - t0:.1f} s")
    for mp in (0.5, 1.0):
        masks = []
        med, best = timed(lambda: masks.append(grabcut_mask(as_float, max_pixels=int(mp * 1e6))),
                          args.repeat)
        m = masks[-1]
        iou = (m & true_mask).sum() / (m | true_mask).sum()
        print(f"12 MP photo, GrabCut mask only ({mp} MP copy + guided refinement): "
              f"median {med:.2f} s, best {best:.2f} s, IoU {iou:.4f}")
    cases = [("astronaut backdrop, PNG", as_float)]
    t0 = time.perf_counter()
    cloth = scenes.camera_effects(scenes.render_scene(scenes.default_objects(), shape=photo.shape[:2],
                                                      background="red cloth", n_lights=16, noise=0),
                                  level=2) / np.float32(255)
    print(f"setup: rendered the red-cloth photo through the camera in {time.perf_counter() - t0:.1f} s")
    cases.append(("red cloth through a phone camera", cloth))
    for name, image in cases:
        out = {}

        def run(lighting):
            out[lighting] = grabcut_mask(image, lighting=lighting)

        (w0, c0), (w1, c1) = interleaved([lambda: run(False), lambda: run(True)], args.repeat)
        ious = {k: (m & true_mask).sum() / (m | true_mask).sum() for k, m in out.items()}
        print(f"12 MP photo, {name}: mask step without the two-light check wall {w0:.2f} s, "
              f"CPU {c0:.2f} s, IoU {ious[False]:.4f}; with it wall {w1:.2f} s, CPU {c1:.2f} s, "
              f"IoU {ious[True]:.4f}  ({load()})")
    med, best = timed(lambda: photo_to_shapemap(photo), args.repeat)
    print(f"12 MP photo, photo_to_shapemap (automatic mask): median {med:.2f} s, best {best:.2f} s")
    med, best = timed(lambda: photo_cli([str(tmp / "photo.png"), "-o", str(tmp / "shape.png"),
                                         "--quiet"]), args.repeat)
    print(f"12 MP photo, photo2shapemap CLI end to end (PNG in, 16-bit PNG out): "
          f"median {med:.2f} s, best {best:.2f} s  (target <= 10 s; {load()})")

    # The camera's photo (level 2 noise, JPEG 85), where --denoise auto smooths and the
    # rim's first-order fit runs: end to end, and the fit alone (wall and CPU).
    render.write_image(tmp / "cloth.png", cloth)
    med, best = timed(lambda: photo_cli([str(tmp / "cloth.png"), "-o", str(tmp / "cshape.png"),
                                         "--quiet"]), args.repeat)
    print(f"12 MP photo through a phone camera (red cloth, level 2, JPEG 85), photo2shapemap CLI "
          f"end to end (--denoise auto: bilateral + the rim's fit): median {med:.2f} s, "
          f"best {best:.2f} s  (target <= 10 s; {load()})")
    from shapemaps.authoring.photo import smooth_rim

    rows, cols = np.mgrid[:3000, :4000]
    disk = np.hypot(rows - 1500, cols - 2000) < 1100
    values = np.random.default_rng(0).random((3000, 4000, 2), dtype=np.float32)
    (wall, cpu), = interleaved([lambda: smooth_rim(values, disk, disk, sigma=2.5, band=6)],
                               args.repeat)
    print(f"12 MP frame, the rim's fit alone (smooth_rim, a disk of radius 1100 px, sigma 2.5, "
          f"band 6 + 3 px): wall {wall:.2f} s, CPU {cpu:.2f} s  ({load()})")

    codes = sphere_codes(4096)
    render.write_image(tmp / "normal.png", codes / np.float32(65535), bits=16)
    med, best = timed(lambda: normalmap_to_shapemap(codes, thickness="normal-z"), args.repeat)
    print(f"4096^2 normal map, normalmap_to_shapemap (normal-z): median {med:.2f} s, "
          f"best {best:.2f} s")
    med, best = timed(lambda: normal_cli([str(tmp / "normal.png"), "-o", str(tmp / "nshape.png"),
                                          "--quiet"]), args.repeat)
    print(f"4096^2 normal map, normal2shapemap CLI end to end (16-bit PNG in and out): "
          f"median {med:.2f} s, best {best:.2f} s  (target <= 2 s)")


if __name__ == "__main__":
    main()
