"""shapestudio under load (issue 15 item 5), on loopback only, bounded in count and time.

Starts ``shapestudio`` (the shipped samples, previews of 2000 pixels so that a
render is cheap) as its own process on 127.0.0.1 and measures:

1. concurrency: C clients at once (default 200), each on its own connection,
   each sending R ``GET /api/state`` (default 5): connection resets and other
   errors, and the latency's median, p99 and maximum;
2. idle connections: I connections opened and left silent (default 1000),
   then the latency of ``GET /api/state`` from a new client;
3. memory: N requests (default 10 000) from 8 threads, each ``POST
   /api/render`` with a fresh random client token (plus every tenth a bad
   request: a 100 kB token, a broken body), with the server's resident memory
   (VmRSS) sampled every 1000 requests.

Every phase stops at --max-seconds. Prints ``os.getloadavg()`` beside the figures.

    python benchmarks/load_studio.py [--clients 200] [--requests 10000] [--idle 1000]
"""

import argparse
import http.client
import json
import os
import resource
import secrets
import socket
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server():
    port = free_port()
    proc = subprocess.Popen([sys.executable, "-m", "shapemaps.tools.shapestudio", "--port", str(port),
                             "--no-browser", "--preview-pixels", "2000"], stderr=subprocess.PIPE, text=True)
    for _ in range(300):
        try:
            conn = http.client.HTTPConnection("127.0.0.1", port, timeout=5)
            conn.request("GET", "/api/state")
            conn.getresponse().read()
            conn.close()
            return proc, port
        except OSError:
            time.sleep(0.1)
    proc.kill()
    raise RuntimeError("the server did not start")


def rss_mb(pid):
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def concurrency(port, clients, repeats, deadline):
    barrier = threading.Barrier(clients)
    latencies, errors = [], {}
    lock = threading.Lock()

    def client(_):
        try:
            barrier.wait(timeout=30)
        except threading.BrokenBarrierError:
            pass
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
        for _ in range(repeats):
            if time.monotonic() > deadline:
                break
            t = time.perf_counter()
            try:
                conn.request("GET", "/api/state")
                resp = conn.getresponse()
                resp.read()
                ok = resp.status == 200
                name = None if ok else f"HTTP {resp.status}"
            except OSError as exc:
                name = exc.__class__.__name__
                conn.close()
                conn = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
            with lock:
                if name is None:
                    latencies.append(time.perf_counter() - t)
                else:
                    errors[name] = errors.get(name, 0) + 1
        conn.close()

    with ThreadPoolExecutor(clients) as pool:
        list(pool.map(client, range(clients)))
    return np.array(latencies), errors


def idle_then_state(port, count):
    socks = []
    for _ in range(count):
        try:
            socks.append(socket.create_connection(("127.0.0.1", port), timeout=10))
        except OSError:
            break
    time.sleep(0.5)
    try:
        t = time.perf_counter()
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
        conn.request("GET", "/api/state")
        status = conn.getresponse().status
        conn.close()
        return len(socks), status, time.perf_counter() - t
    finally:
        for s in socks:
            s.close()


def memory(port, pid, count, deadline):
    samples = [(0, rss_mb(pid))]
    done = [0]
    lock = threading.Lock()
    counts = {"ok": 0, "bad": 0, "other": 0}

    def worker(k):
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
        while True:
            with lock:
                if done[0] >= count or time.monotonic() > deadline:
                    break
                done[0] += 1
                n = done[0]
                if n % 1000 == 0:
                    samples.append((n, rss_mb(pid)))
            client = secrets.token_hex(16)
            if n % 10 == 3:
                body = json.dumps({"id": 1, "client": "x" * 100_000, "size": "preview"}).encode()
            elif n % 10 == 7:
                body = b'{"id": 1, "params": '
            else:
                body = json.dumps({"id": n, "client": client, "params": {"a": float(np.sin(n))},
                                   "size": "preview", "format": "jpeg"}).encode()
            try:
                conn.request("POST", "/api/render", body=body, headers={"Content-Type": "application/json"})
                resp = conn.getresponse()
                resp.read()
                key = "ok" if resp.status == 200 else "bad" if resp.status == 400 else "other"
            except OSError:
                key = "other"
                conn.close()
                conn = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
            with lock:
                counts[key] += 1
        conn.close()

    t = time.perf_counter()
    with ThreadPoolExecutor(8) as pool:
        list(pool.map(worker, range(8)))
    samples.append((done[0], rss_mb(pid)))
    return samples, counts, time.perf_counter() - t


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clients", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--idle", type=int, default=1000)
    parser.add_argument("--requests", type=int, default=10_000)
    parser.add_argument("--max-seconds", type=float, default=300, help="time limit of each phase")
    args = parser.parse_args()
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    resource.setrlimit(resource.RLIMIT_NOFILE, (min(hard, max(soft, 4 * (args.clients + args.idle))), hard))
    proc, port = start_server()
    try:
        print(f"load average: {os.getloadavg()} (2 cores, shared)")
        lat, errors = concurrency(port, args.clients, args.repeats, time.monotonic() + args.max_seconds)
        print(f"{args.clients} concurrent clients x {args.repeats} GET /api/state: {len(lat)} answered, "
              f"errors {errors or 0}; median {np.median(lat) * 1e3:.1f} ms, p99 {np.percentile(lat, 99) * 1e3:.1f} ms, "
              f"max {lat.max() * 1e3:.1f} ms (load {os.getloadavg()[0]:.1f})")
        opened, status, seconds = idle_then_state(port, args.idle)
        print(f"{opened} idle connections open: a new client's GET /api/state -> {status} in {seconds * 1e3:.1f} ms")
        samples, counts, seconds = memory(port, proc.pid, args.requests, time.monotonic() + args.max_seconds)
        rss = [m for _, m in samples]
        print(f"{samples[-1][0]} requests with random client tokens in {seconds:.1f} s ({counts}); server RSS "
              f"{rss[0]:.1f} -> {rss[-1]:.1f} MB (min {min(rss):.1f}, max {max(rss):.1f}; after the first 1000: "
              f"{min(rss[1:]):.1f}..{max(rss[1:]):.1f}) (load {os.getloadavg()[0]:.1f})")
        print("RSS every 1000 requests (MB): " + ", ".join(f"{m:.0f}" for _, m in samples))
    finally:
        proc.terminate()
        _, err = proc.communicate(timeout=30)
        tracebacks = err.count("Traceback")
        print(f"server stderr: {len(err.splitlines())} lines, {tracebacks} tracebacks")


if __name__ == "__main__":
    main()
