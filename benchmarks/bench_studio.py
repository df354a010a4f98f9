"""shapestudio: preview updates per second for a 1-megapixel preview, measured at the client.

Starts ``shapestudio`` as its own process on 127.0.0.1 with the bottle sample
scaled to 1224x817 (1.0 MP), then drives /api/render the way the page does
while a slider is dragged: every request changes `a`, and the answer (raw
RGBA, 4 MB) is read in full. Two figures per server setting:

- round trip: one request in flight (the page's default; latency of one
  update), median of N;
- pipelined: two requests in flight (the page with ``?inflight=2``), each
  answer drawn only if it is newer than the last one drawn;
- server CPU per update (user + system time of the server process over the
  round-trip run): less sensitive to other users' load than wall time.

With ``--browser`` it also drags the page's `a` slider in Debian's Chromium for
about three seconds and counts the previews the page drew (end to end: request,
render, encode, transfer, decode, draw), with the median of each stage, for
JPEG previews (the page's default) and raw RGBA ones (``?preview=raw``).

With ``--lights`` it drags a light instead (dark and bright paintings, two
point lights), the measure of issue 11's "as live as dragging a".

    python benchmarks/bench_studio.py [--count 60] [--browser] [--workers 2] [--lights] [--repeat 3]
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
    body = json.dumps({"id": rid, "client": client, "params": {"a": a}, "view": "composite", "size": "preview",
                       "format": fmt})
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


def browser_drag(port, seconds=3.0, steps=90, inflight=1, preview="jpeg", slider="#p-a"):
    """Drag a slider in Chromium; returns (previews drawn per second, median ms per preview, size, stage medians).

    The stages are the page's own timings of each preview drawn (S.history): the server's render and
    encode (from its headers), the wait (request to headers, less render and encode: HTTP, queueing),
    the body's transfer, the decode and the draw.
    """
    from playwright.sync_api import sync_playwright

    args = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
            "--disable-background-networking", "--disable-component-update", "--disable-sync"]
    with tempfile.TemporaryDirectory() as profile, sync_playwright() as p:
        ctx = p.chromium.launch_persistent_context(profile, executable_path="/usr/bin/chromium", headless=True,
                                                   args=args, viewport={"width": 1700, "height": 1100})
        page = ctx.new_page()
        page.goto(f"http://127.0.0.1:{port}/?inflight={inflight}&preview={preview}")
        page.wait_for_function("window.studio && window.studio.settled && window.studio.settled()", timeout=60_000)
        if slider == "light":  # the ring of light 0, dragged 600 CSS pixels to the left over the picture
            x0, y = page.evaluate("window.studio.lightHandle(0)")
            path = [(x0 - 600 * k / steps, y) for k in range(1, steps + 1)]
            page.mouse.move(x0, y)
        else:
            box = page.locator(slider).bounding_box()
            y = box["y"] + box["height"] / 2
            path = [(box["x"] + (0.75 - 0.5 * k / steps) * box["width"], y) for k in range(1, steps + 1)]
            page.mouse.move(box["x"] + 0.75 * box["width"], y)
        page.mouse.down()
        start = page.evaluate("performance.now()")
        for x, y in path:
            page.mouse.move(x, y)
            page.wait_for_timeout(seconds * 1000 / steps)
        end = page.evaluate("performance.now()")
        page.mouse.up()
        page.wait_for_function("window.studio.settled()", timeout=60_000)
        drawn = [h for h in page.evaluate("window.studio.history") if h["size"] == "preview" and start <= h["t"] <= end]
        ctx.close()
    if not drawn:
        return 0.0, float("nan"), "-", {}
    split = {k: float(np.median([h[k] for h in drawn])) for k in STAGES}
    return (len(drawn) / ((end - start) / 1000), float(np.median([h["ms"] for h in drawn])),
            f"{drawn[0]['w']}x{drawn[0]['h']}", split)


def print_browser(label, result):
    rate, ms, size, split = result
    stages = ", ".join(f"{k} {v:.1f}" for k, v in split.items())
    print(f"{label}: {rate:.1f} previews drawn/s at {size}, median {ms:.0f} ms from request to picture "
          f"[median ms: {stages}] (load {os.getloadavg()[0]:.1f})")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=60, help="updates per measurement (default %(default)s)")
    parser.add_argument("--browser", action="store_true", help="also drag the slider in Chromium (end to end)")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2], help="server settings to measure")
    parser.add_argument("--lights", action="store_true", help="only: drag a light over dark/bright paintings "
                        "(two point lights) in Chromium, JPEG previews")
    parser.add_argument("--repeat", type=int, default=1, help="browser drags per setting (default %(default)s)")
    args = parser.parse_args()
    print(f"load average before: {os.getloadavg()} (2 cores, shared with other developers)")
    with tempfile.TemporaryDirectory() as tmp:
        files = make_inputs(Path(tmp))
        if args.lights:
            for workers in args.workers:
                proc, port = start_server(files, workers, lights=True)
                try:
                    for _ in range(args.repeat):
                        print_browser(f"workers={workers} Chromium, dragging light 0 for 3 s (2 point lights)",
                                      browser_drag(port, slider="light"))
                finally:
                    proc.terminate()
                    proc.wait()
            return
        for workers in args.workers:
            proc, port = start_server(files, workers)
            try:
                round_trips(port, 4, "warm-up")  # warm up: pyramids and caches
                for fmt in ("raw", "jpeg"):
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
                for preview in ("jpeg", "raw") if args.browser else ():
                    for inflight in (1, 2) * args.repeat:
                        print_browser(f"workers={workers} Chromium, {preview} previews, {inflight} in flight, "
                                      f"dragging `a` for 3 s", browser_drag(port, inflight=inflight, preview=preview))
            finally:
                proc.terminate()
                proc.wait()


if __name__ == "__main__":
    main()
