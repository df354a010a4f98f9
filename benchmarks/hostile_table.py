"""Issue 15's table, measured again over the hardening cases (items 3, 4, 7, 8, 9; issue 17 item 7).

Each case runs the real command in a fresh process with a 2 GB address-space limit and a
time limit, in a fresh folder, and is classed as the issue classed them:

- clean: exit 2, one line on stderr, no traceback, nothing new in the folder, inputs unchanged
- traceback: "Traceback" on stderr
- hang: over the time limit
- accepted: exit 0 for a bad input
- partial: a temporary file (".NAME.*") or an unexpected new file left behind
- overwritten: an input's bytes changed

    python benchmarks/hostile_table.py [--timeout 60] [-v]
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

ROOT = Path(__file__).resolve().parents[1]
SVG = '<svg xmlns="http://www.w3.org/2000/svg"{attrs}><rect x="1" y="1" width="9" height="9"{extra}/></svg>'


def setup(d):
    sm = np.zeros((24, 20, 4), np.float32)
    sm[..., 0], sm[..., 2], sm[..., 3] = 0.3, 0.5, 1
    render.write_shapemap(d / "shape.png", sm)
    rng = np.random.default_rng(1)
    render.write_image(d / "bg.png", rng.random((30, 36, 3)).astype(np.float32))
    photo = np.zeros((32, 32, 3), np.float32)
    photo[..., 2] = 1
    photo[8:24, 8:24] = (0.6, 0.4, 0.0)
    render.write_image(d / "photo.png", photo)
    sketch = np.ones((32, 32), np.float32)
    sketch[8:24, 8:24] = 0
    render.write_image(d / "sketch.png", sketch)
    render.write_image(d / "normal.png", np.dstack([np.full((24, 24), 0.5)] * 2 + [np.ones((24, 24))]).astype(np.float32))
    (d / "cube.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n")
    (d / "icon.svg").write_text(SVG.format(attrs=' width="40" height="40"', extra=""))
    (d / "frames").mkdir()
    for k in range(2):
        (d / "frames" / f"frame_000{k}.png").write_bytes((d / "bg.png").read_bytes())
    (d / "shots").mkdir()
    for name in ("a.png", "a_preview.png", "a_mask.png"):
        (d / "shots" / name).write_bytes((d / "photo.png").read_bytes())
    (d / "passes").mkdir()
    (d / "passes" / "background.png").write_bytes((d / "bg.png").read_bytes())
    os.mkfifo(d / "fifo.png")
    os.mkfifo(d / "fifo_out.png")
    os.symlink(d / "loop_b.png", d / "loop_a.png")
    os.symlink(d / "loop_a.png", d / "loop_b.png")
    os.link(d / "bg.png", d / "bg_link.png")
    import struct

    (d / "bad.stl").write_bytes(b"\0" * 80 + struct.pack("<I", 1000) + b"\x01\x02" * 100)
    (d / "nosize.svg").write_text(SVG.format(attrs="", extra=""))
    (d / "huge.svg").write_text(SVG.format(attrs=' width="30000" height="30000"', extra=""))
    (d / "overflow.svg").write_text('<svg xmlns="http://www.w3.org/2000/svg" width="20" height="20">'
                                    '<g transform="scale(1e308)"><rect x="1" y="1" width="9" height="9"/></g></svg>')
    scenes = {"layers_ints": "layers = [1, 2]", "params5": "params = 5\n[[layers]]\nshape = 'shape.png'",
              "at5": "[[layers]]\nshape = 'shape.png'\nat = 5",
              "mirror_str": "[[layers]]\nshape = 'shape.png'\nmirror = 'false'",
              "extreme_no": "[[layers]]\nshape = 'shape.png'\na = 3\nallow_extreme = 'no'",
              "env_nan": "[[layers]]\nshape = 'shape.png'\nenv_center = [nan, nan]",
              "at_huge": "[[layers]]\nshape = 'shape.png'\nat = [-1e20, 0]",
              "gloss_huge": "[[layers]]\nshape = 'shape.png'\ngloss = 1e308",
              "deep": "x = " + "[" * 50000 + "]" * 50000}
    for name, text in scenes.items():
        (d / f"{name}.toml").write_text(text)


S = ["shape.png", "-b", "bg.png"]
CASES = [  # (tool, argv); every one is a bad input
    # item 4: values that slip through
    ("shapecomp", [*S, "--env-center=nan,nan", "-o", "o.png"]),
    ("shapecomp", [*S, "--env-center=inf,0", "-o", "o.png"]),
    ("shapecomp", [*S, "--scale", "1e308", "-o", "o.png"]),
    ("shapecomp", [*S, "--gloss", "1e308", "-o", "o.png"]),
    ("shapecomp", [*S, "--translucency", "1e308", "-o", "o.png"]),
    ("shapecomp", [*S, "--at=-100000000000000000000,0", "-o", "o.png"]),
    ("shapecomp", [*S, "--fps", "nan", "--sweep", "a=-1:1:3", "-o", "o.gif"]),
    ("shapecomp", [*S, "--sweep", "a=-1:1:1000000000", "-o", "sweep"]),
    ("shapecomp", [*S, "--sweep", "a=nan:1:3", "-o", "sweep"]),
    ("shapecomp", [*S, "--sweep", "gloss=0:1e308:3", "-o", "sweep"]),
    ("shapecomp", [*S, "--w", "nan", "-o", "o.png"]),
    ("shapecomp", [*S, "--ior", "inf", "-o", "o.png"]),
    ("shapecomp", [*S, "--a", "1.5", "-o", "o.png"]),
    ("shapecomp", [*S, "--density", "nan", "-o", "o.png"]),
    ("photo2shapemap", ["photo.png", "--feather=nan", "-o", "o.png"]),
    ("photo2shapemap", ["photo.png", "--feather", "1e9", "-o", "o.png"]),
    ("photo2shapemap", ["photo.png", "--denoise-radius", "-1", "-o", "o.png"]),
    ("photo2shapemap", ["photo.png", "--denoise-eps", "nan", "-o", "o.png"]),
    ("photo2shapemap", ["photo.png", "--threshold", "inf", "-o", "o.png"]),
    ("sketch2shapemap", ["icon.svg", "--size", "100000", "-o", "o.png"]),
    ("sketch2shapemap", ["icon.svg", "--size", "-5", "-o", "o.png"]),
    ("sketch2shapemap", ["huge.svg", "-o", "o.png"]),
    ("sketch2shapemap", ["overflow.svg", "-o", "o.png"]),
    ("sketch2shapemap", ["nosize.svg", "-o", "o.png"]),
    ("sketch2shapemap", ["sketch.png", "--max-thickness", "2", "-o", "o.png"]),
    ("sketch2shapemap", ["missing.png", "--max-thickness", "2", "-o", "o.png"]),
    ("mesh2shapemap", ["cube.obj", "--size", "100000", "-o", "o.png"]),
    ("mesh2shapemap", ["cube.obj", "--rotate", "nan,0,0", "-o", "o.png"]),
    ("mesh2shapemap", ["cube.obj", "--samples", "1000", "-o", "o.png"]),
    ("normal2shapemap", ["normal.png", "--thickness", "5", "-o", "o.png"]),
    *[("shapecomp", ["--scene", f"{n}.toml", "-o", "o.png"]) for n in
      ("layers_ints", "params5", "at5", "mirror_str", "extreme_no", "env_nan", "at_huge", "gloss_huge", "deep")],
    # item 3: inputs overwritten
    ("shapecomp", ["shape.png", "-b", "frames/frame_0000.png", "-e", "frames/frame_0001.png", "--sweep", "a=0:1:3",
                   "-o", "frames"]),
    ("photo2shapemap", ["shots", "-o", "maps", "--preview", "shots"]),
    ("photo2shapemap", ["shots", "-o", "maps", "--save-mask", "shots"]),
    ("shapecomp", ["shape.png", "-b", "passes/background.png", "--passes", "passes", "-o", "o.png"]),
    ("shapecomp", ["shape.png", "-b", "bg.png", "-o", "bg_link.png"]),
    ("shapecomp", ["shape.png", "-b", "bg.png", "-o", "bg.png"]),
    # item 8: a side output failing after the main one
    ("sketch2shapemap", ["sketch.png", "-q", "-o", "o.png", "--preview", "nowhere/p.png"]),
    ("photo2shapemap", ["photo.png", "-o", "o.png", "--save-mask", "nowhere/m.png"]),
    ("mesh2shapemap", ["cube.obj", "--size", "16", "-o", "o.png", "--preview", "p.xyz"]),
    ("sketch2shapemap", ["sketch.png", "-q", "-o", "o.png", "--preview", "p.xyz"]),
    # item 9: odd paths
    *[(t, ["fifo.png", "-o", "o.png"]) for t in
      ("shapecomp", "photo2shapemap", "sketch2shapemap", "mesh2shapemap", "normal2shapemap")],
    *[(t, ["loop_a.png", "-o", "o.png"]) for t in
      ("shapecomp", "photo2shapemap", "sketch2shapemap", "mesh2shapemap", "normal2shapemap")],
    ("shapecomp", [*S, "-o", "fifo_out.png"]),
    ("shapecomp", [*S, "-o", "/dev/null"]),
    ("shapecomp", [*S, "-o", "loop_a.png"]),
    ("sketch2shapemap", ["sketch.png", "-o", "o.png", "--preview", "fifo_out.png"]),
    ("mesh2shapemap", ["bad.stl", "-o", "o.png", "--size", "16"]),
    ("shapecomp", [*S, "-o", "o.xyz"]),
]


def limit():
    resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))


def snapshot(d):
    out = {}
    for p in d.rglob("*"):
        if p.is_symlink() or not p.exists() or not p.is_file() and not p.is_dir():
            out[p.relative_to(d).as_posix()] = "special"
        elif p.is_file():
            out[p.relative_to(d).as_posix()] = p.read_bytes()
        else:
            out[p.relative_to(d).as_posix()] = "dir"
    return out


def run(tool, argv, timeout):
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        setup(d)
        before = snapshot(d)
        code = f"from shapemaps.tools.{tool} import main; raise SystemExit(main())"
        t0 = time.perf_counter()
        try:
            proc = subprocess.run([sys.executable, "-c", code, *argv], cwd=d, capture_output=True, text=True,
                                  timeout=timeout, preexec_fn=limit)
        except subprocess.TimeoutExpired:
            return "hang", "", time.perf_counter() - t0
        took = time.perf_counter() - t0
        after = snapshot(d)
        err = proc.stderr.strip()
        if any(after.get(k) != v for k, v in before.items() if v not in ("special", "dir")):
            return "overwritten", err, took
        new = set(after) - set(before)
        if "Traceback" in err:
            return "traceback", err, took
        if proc.returncode == 0:
            return "accepted", err, took
        if new:
            return "partial", f"{err} [left: {sorted(new)}]", took
        if proc.returncode == 2 and len(err.splitlines()) == 1:
            return "clean", err, took
        return "other", f"status {proc.returncode}: {err}", took


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--timeout", type=float, default=60)
    ap.add_argument("-v", "--verbose", action="store_true")
    args = ap.parse_args(argv)
    counts = {}
    slowest = 0.0
    for tool, argv_ in CASES:
        kind, err, took = run(tool, argv_, args.timeout)
        counts[kind] = counts.get(kind, 0) + 1
        slowest = max(slowest, took)
        if args.verbose or kind != "clean":
            print(f"{kind:11s} {took:5.1f}s {tool} {' '.join(argv_)[:70]}\n            {err[:200]}")
    order = ("clean", "traceback", "hang", "accepted", "partial", "overwritten", "other")
    print(f"tried {len(CASES)}: " + ", ".join(f"{k} {counts.get(k, 0)}" for k in order)
          + f"; slowest {slowest:.1f} s; load {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
