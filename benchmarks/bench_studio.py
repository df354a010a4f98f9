"""shapestudio: previews per second while a slider or a light is dragged, measured at the client.

Starts ``shapestudio`` as its own process on 127.0.0.1 with the bottle sample
scaled to 1224x817 (1.0 MP, the preview's size at level 0), then drives
/api/render the way the page does while a slider is dragged: every request
changes `a`. Per server setting (``--workers``):

- round trip: one request in flight, median of N, as raw RGBA (4 MB), whole
  JPEG and JPEG parts (only the rectangle changed since the previous picture,
  studio/_delta.py), with the server's render and encode times and its CPU
  time per update (less sensitive to other users' load than wall time);
- pipelined: two requests in flight, each answer drawn only if newer.

With ``--browser`` it drags the page's `a` slider in Chromium (found as the
tests find it: $SHAPEMAPS_CHROMIUM or PATH) for 3 s at 60 pointer moves a
second, once per page setting (``--modes``: whole 1 MP previews as before,
parts at 1 MP, the page's adaptive default, ...), interleaved and repeated,
and prints the previews drawn per second and the median request->picture time
beside the issue's targets (>= 30/s, <= 30 ms), the median of every stage the
page timed (render, encode, wait, transfer, decode, draw), the preview sizes and
levels drawn, the mean part of the picture sent, and the CPU time per preview
of the server and of Chromium. With ``--lights`` it drags light 0's ring
instead (dark and bright paintings, two point lights; issue 11's >= 15/s).
Every line prints the load average: the machine has 2 cores shared with other
developers, and wall times follow the load.

    python benchmarks/bench_studio.py --browser --workers 2
    python benchmarks/bench_studio.py --browser --workers 2 --lights
    python benchmarks/bench_studio.py --browser --workers 2 --modes whole adaptive level2 --repeat 3
"""

import argparse
import http.client
import json
import os
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import cv2
import numpy as np

import shapemaps.render as render

ROOT = Path(__file__).resolve().parents[1]


def make_inputs(folder, width=1224, height=817):
    size = (width, height)
    bg = cv2.resize(render.default_background(), size, interpolation=cv2.INTER_CUBIC)
    sm = cv2.resize(render.read_shapemap(ROOT / "samples/bottle/shape.png").data, size, interpolation=cv2.INTER_LINEAR)
    fg = cv2.resize(render.read_image(ROOT / "samples/bottle/foreground.png"), size, interpolation=cv2.INTER_LINEAR)
    render.write_image(folder / "bg.png", np.clip(bg, 0, 1))
    render.write_shapemap(folder / "shape.png", sm)
    render.write_image(folder / "fg.png", np.clip(fg, 0, 1))
    # painted shading (docs/format.md §8): a dark and a bright version of the label painting
    rgb, alpha = np.clip(fg[..., :3], 0, 1), np.clip(fg[..., 3:], 0, 1)
    render.write_image(folder / "dark.png", np.dstack([rgb * 0.25, alpha]))
    render.write_image(folder / "bright.png", np.dstack([np.clip(rgb * 1.2 + 0.15, 0, 1), alpha]))
    return folder / "shape.png", folder / "bg.png", folder / "fg.png"


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(files, workers, lights=False):
    port = free_port()
    shape, bg, fg = files
    layer = ["-f", str(fg)] if not lights else [
        "--dark", str(fg.parent / "dark.png"), "--bright", str(fg.parent / "bright.png"),
        "--light", "point:900,200,0.5", "--light", "point:300,150,0.8:colour=0.6,0.7,1"]
    proc = subprocess.Popen([sys.executable, "-m", "shapemaps.tools.shapestudio", str(shape), "-b", str(bg), *layer,
                             "--port", str(port), "--no-browser", "--workers", str(workers),
                             "--preview-pixels", "1000000"], stderr=subprocess.DEVNULL)
    for _ in range(200):
        try:
            conn = http.client.HTTPConnection("127.0.0.1", port, timeout=5)
            conn.request("GET", "/api/state")
            conn.getresponse().read()
            return proc, port
        except OSError:
            time.sleep(0.1)
    proc.kill()
    raise RuntimeError("the server did not start")


def render_request(conn, rid, a, client, fmt="raw", stages=None):
    """One preview; fmt 'jpeg-parts' asks for the part changed since the previous id (the page's default)."""
    req = {"id": rid, "client": client, "params": {"a": a}, "view": "composite", "size": "preview",
           "format": fmt.split("-")[0]}
    if fmt == "jpeg-parts":
        req["base"] = rid - 1 if rid > 1 else None
    body = json.dumps(req)
    conn.request("POST", "/api/render", body=body, headers={"Content-Type": "application/json"})
    resp = conn.getresponse()
    data = resp.read()
    if stages is not None and resp.status == 200:
        stages.append((float(resp.getheader("X-Render-Ms")), float(resp.getheader("X-Encode-Ms")), len(data)))
    return resp.status, resp.getheader("X-Width"), resp.getheader("X-Height"), len(data)


def cpu_seconds(pid):
    """User + system CPU time of a process (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def round_trips(port, count, client="seq", fmt="raw", stages=None):
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
    times = []
    for k, a in enumerate(np.linspace(-0.9, 0.9, count)):
        t = time.perf_counter()
        status, w, h, n = render_request(conn, k + 1, float(a), f"{client}-{fmt}", fmt, stages)
        times.append(time.perf_counter() - t)
        assert status == 200 and (fmt != "raw" or n == int(w) * int(h) * 4)
    return float(np.median(times)), f"{w}x{h}"


def pipelined(port, count, inflight=2):
    values = iter(enumerate(np.linspace(0.9, -0.9, count)))
    lock = threading.Lock()
    shown = {"id": 0, "drawn": 0, "stale": 0, "superseded": 0}

    def worker():
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
        while True:
            with lock:
                item = next(values, None)
            if item is None:
                return
            rid, a = item[0] + 1, float(item[1])
            status = render_request(conn, rid, a, "drag")[0]
            with lock:
                if status == 409:
                    shown["superseded"] += 1
                elif rid > shown["id"]:
                    shown["id"], shown["drawn"] = rid, shown["drawn"] + 1
                else:
                    shown["stale"] += 1

    threads = [threading.Thread(target=worker) for _ in range(inflight)]
    t = time.perf_counter()
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    elapsed = time.perf_counter() - t
    return shown["drawn"] / elapsed, shown


STAGES = ("render", "encode", "wait", "transfer", "decode", "draw")
#: Page settings compared in one run, interleaved (name -> the page's query string; app.js reads them).
MODES = {
    "whole": "parts=0&level=0",     # every preview whole at --preview-pixels (1 MP): the page before issue 22's work
    "parts": "level=0",             # 1 MP previews, only the rectangle that changed (studio/_delta.py)
    "adaptive": "",                 # the page's default: parts, and the largest level within 30 ms
    "level2": "level=2",            # parts at a quarter of the pixels (612x408), drawn scaled up
    "raw": "preview=raw&parts=0&level=0",  # exact RGBA previews, whole
    "inflight2": "inflight=2",      # the default with two previews in flight
}
#: Pointer moves per second during a drag (a display's rate; Chromium delivers pointer events per frame).
MOVE_HZ = 60


def process_tree_cpu(marker):
    """User + system CPU seconds of the processes whose command line holds `marker`, and their descendants."""
    parents, roots = {}, set()
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            parents[int(d.name)] = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            if marker.encode() in (d / "cmdline").read_bytes():
                roots.add(int(d.name))
        except (OSError, ValueError, IndexError):
            continue
    tree, grew = set(roots), True
    while grew:
        new = {pid for pid, ppid in parents.items() if ppid in tree} - tree
        tree |= new
        grew = bool(new)
    total = 0.0
    for pid in tree:
        try:
            total += cpu_seconds(pid)
        except (OSError, ValueError, IndexError):
            pass
    return total


def move_along(page, path):
    """Move the (pressed) mouse through `path`, MOVE_HZ moves a second."""
    t0 = time.perf_counter()
    for k, (x, y) in enumerate(path):
        page.mouse.move(x, y)
        time.sleep(max(0.0, t0 + (k + 1) / MOVE_HZ - time.perf_counter()))


def browser_drag(port, server_pid, seconds=3.0, mode="adaptive", slider="#p-a"):
    """Drag a slider (or light 0's ring, ``slider="light"``) in Chromium for `seconds`, MOVE_HZ moves a second.

    Returns a dict: previews drawn per second, median ms from request to picture, the picture sizes,
    the median of every stage the page timed (S.history: the server's render and encode from its headers;
    wait = request to headers less those two: HTTP and queueing; transfer, decode, draw), the mean part
    of the picture sent, and the CPU seconds per preview of the server and of Chromium (all its processes).
    """
    from playwright.sync_api import sync_playwright

    from shapemaps.studio._chromium import ARGS, chromium_path

    chromium = chromium_path()
    if chromium is None:
        raise SystemExit("no Chromium: install it (sudo apt-get install chromium) or set SHAPEMAPS_CHROMIUM")
    with tempfile.TemporaryDirectory(prefix="bench-studio-") as profile, sync_playwright() as p:
        ctx = p.chromium.launch_persistent_context(profile, executable_path=chromium, headless=True,
                                                   args=ARGS, viewport={"width": 1700, "height": 1100})
        page = ctx.new_page()
        page.goto(f"http://127.0.0.1:{port}/?{MODES[mode]}")
        page.wait_for_function("window.studio && window.studio.settled && window.studio.settled()", timeout=60_000)
        steps = int(seconds * MOVE_HZ)
        if slider == "light":  # the ring of light 0, dragged 600 CSS pixels to the left over the picture
            x0, y = page.evaluate("window.studio.lightHandle(0)")
            path = [(x0 - 600 * k / steps, y) for k in range(1, steps + 1)]
        else:
            box = page.locator(slider).bounding_box()
            x0, y = box["x"] + 0.75 * box["width"], box["y"] + box["height"] / 2
            path = [(x0 - 0.5 * box["width"] * k / steps, y) for k in range(1, steps + 1)]
        # a warm-up drag first, there and back (as an artist who has been working a while: the caches of
        # every preview level built, the page's level learnt), then the measured drag
        half = path[: steps // 4]
        page.mouse.move(x0, y)
        page.mouse.down()
        move_along(page, half + half[::-1] + [(x0, y)])
        page.mouse.up()
        page.wait_for_function("window.studio.settled()", timeout=60_000)
        page.mouse.move(x0, y)
        page.mouse.down()
        cpu0 = cpu_seconds(server_pid), process_tree_cpu(profile)
        start = page.evaluate("performance.now()")
        move_along(page, path)
        end = page.evaluate("performance.now()")
        cpu1 = cpu_seconds(server_pid), process_tree_cpu(profile)
        page.mouse.up()
        page.wait_for_function("window.studio.settled()", timeout=60_000)
        history = page.evaluate("window.studio.history")
        ctx.close()
    drawn = [h for h in history if h["size"] == "preview" and start <= h["t"] <= end]
    result = {"rate": len(drawn) / ((end - start) / 1000), "moves": len(path) / ((end - start) / 1000),
              "ms": float(np.median([h["ms"] for h in drawn])) if drawn else float("nan"),
              "sizes": sorted({f"{h['w']}x{h['h']}" for h in drawn}, key=lambda t: -int(t.split("x")[0])),
              "levels": {lv: sum(h["level"] == lv for h in drawn) for lv in sorted({h["level"] for h in drawn})},
              "part": float(np.mean([h["part"] for h in drawn])) if drawn else float("nan"),
              "split": {k: float(np.median([h[k] for h in drawn])) for k in STAGES} if drawn else {},
              "cpu": [(b - a) / max(1, len(drawn)) for a, b in zip(cpu0, cpu1)],
              "busy": [(b - a) / ((end - start) / 1000) for a, b in zip(cpu0, cpu1)], "load": os.getloadavg()[0]}
    return result


def print_browser(label, r):
    stages = ", ".join(f"{k} {v:.1f}" for k, v in r["split"].items())
    levels = " ".join(f"L{k}:{n}" for k, n in r["levels"].items())
    print(f"{label}: {r['rate']:.1f} previews drawn/s (target >= 30; {r['moves']:.0f} moves/s), median "
          f"{r['ms']:.0f} ms request->picture (target <= 30) at {'/'.join(r['sizes'])} [{levels}], mean part "
          f"{r['part']:.2f} [median ms: {stages}] CPU/preview: server {r['cpu'][0] * 1e3:.0f} ms, Chromium "
          f"{r['cpu'][1] * 1e3:.0f} ms; cores busy: server {r['busy'][0]:.2f}, Chromium {r['busy'][1]:.2f} "
          f"(load {r['load']:.1f})", flush=True)


def print_summary(results):
    """Median over the repeats of each mode, one line each."""
    print("summary (median over repeats):")
    for mode, runs in results.items():
        med = {k: float(np.median([r[k] for r in runs])) for k in ("rate", "ms", "part")}
        split = {k: float(np.median([r["split"].get(k, np.nan) for r in runs])) for k in STAGES}
        cpu = [float(np.median([r["cpu"][i] for r in runs])) * 1e3 for i in (0, 1)]
        busy = [float(np.median([r["busy"][i] for r in runs])) for i in (0, 1)]
        loads = [r["load"] for r in runs]
        print(f"  {mode:9s} {med['rate']:5.1f} previews/s, {med['ms']:4.0f} ms, part {med['part']:.2f}, "
              + ", ".join(f"{k} {v:.1f}" for k, v in split.items())
              + f"; CPU/preview server {cpu[0]:.0f} ms, Chromium {cpu[1]:.0f} ms; cores busy {busy[0]:.2f} + "
              f"{busy[1]:.2f} (load {min(loads):.1f}-{max(loads):.1f})")


def drag_modes(port, server_pid, modes, repeat, slider, label):
    """Each mode's drag, interleaved (A, B, C, A, B, C, ...), one line each, then the medians."""
    results = {mode: [] for mode in modes}
    for _ in range(repeat):
        for mode in modes:
            r = browser_drag(port, server_pid, mode=mode, slider=slider)
            results[mode].append(r)
            print_browser(f"{label}, {mode} (?{MODES[mode]})", r)
    print_summary(results)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=60, help="updates per measurement (default %(default)s)")
    parser.add_argument("--browser", action="store_true", help="also drag the slider in Chromium (end to end)")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2], help="server settings to measure")
    parser.add_argument("--lights", action="store_true", help="only: drag a light over dark/bright paintings "
                        "(two point lights) in Chromium")
    parser.add_argument("--modes", nargs="+", choices=list(MODES), default=["whole", "parts", "adaptive"],
                        help="page settings compared in Chromium, interleaved (default %(default)s)")
    parser.add_argument("--repeat", type=int, default=2, help="browser drags per mode (default %(default)s)")
    args = parser.parse_args()
    print(f"load average before: {os.getloadavg()} (2 cores, shared with other developers)")
    with tempfile.TemporaryDirectory() as tmp:
        files = make_inputs(Path(tmp))
        for workers in args.workers:
            proc, port = start_server(files, workers, lights=args.lights)
            try:
                if args.lights:
                    drag_modes(port, proc.pid, args.modes, args.repeat, "light",
                               f"workers={workers} Chromium, light 0 dragged for 3 s (2 point lights)")
                    continue
                round_trips(port, 4, "warm-up")  # warm up: pyramids and caches
                for fmt in ("raw", "jpeg", "jpeg-parts"):
                    stages = []
                    cpu0 = cpu_seconds(proc.pid)
                    median, size = round_trips(port, args.count, fmt=fmt, stages=stages)
                    cpu = (cpu_seconds(proc.pid) - cpu0) / args.count
                    r, e, n = (float(np.median(v)) for v in zip(*stages))
                    print(f"workers={workers} preview {size} as {fmt}: round trip median {median * 1e3:.1f} ms "
                          f"({1 / median:.1f}/s one in flight; server render {r:.1f} ms + encode {e:.1f} ms, "
                          f"{n / 1e3:.0f} kB), server CPU {cpu * 1e3:.0f} ms/update (load {os.getloadavg()[0]:.1f})")
                rate, shown = pipelined(port, args.count)
                print(f"workers={workers} pipelined raw (2 in flight): {rate:.1f} updates/s "
                      f"[{shown['drawn']} drawn, {shown['stale']} stale dropped, {shown['superseded']} superseded]")
                if args.browser:
                    drag_modes(port, proc.pid, args.modes, args.repeat, "#p-a",
                               f"workers={workers} Chromium, `a` dragged for 3 s")
            finally:
                proc.terminate()
                proc.wait()


if __name__ == "__main__":
    main()
