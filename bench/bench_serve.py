"""Load test of ``gotpr serve`` on loopback, beside in-process ``Locator.locate``.

Starts ``gotpr serve --city CITY`` on a free loopback port (its own session,
stopped by its pid), sends ``--requests`` GETs of ``/locate`` from
``--clients`` concurrent keep-alive clients, cycling over ``--texts``
generated descriptions of the city, and prints one table: throughput,
p50/p99 latency, errors, the server's RSS at start, after a warm pass and at
the end, and the same-run reference: ``Locator.locate`` p50 in this process
for the same texts (one client, no HTTP).

    GOTPR_WAREHOUSE=... .venv/bin/python bench/bench_serve.py kitti --requests 2000 --clients 8

With ``--abuse`` it then starts a second server (as deployed: without
``--allow-heavy`` unless given) and measures
the p99 of normal queries from one client alone (unloaded), and again while
``--slow-clients`` connections send half a request head each (reconnecting when the
server closes them) and ``--hangups`` clients keep sending heavy ``--heavy-method``
requests and hanging up after 0.5 s; it prints both p99s and their ratio (issue 20:
within 3x).
"""

from __future__ import annotations

import argparse
import http.client
import json
import os
import socket
import subprocess
import sys
import threading
import time
import urllib.parse
from pathlib import Path

import numpy as np

from gotpr.subprocs import stop_process

REPO = Path(__file__).resolve().parent.parent


def rss_mb(pid: int) -> float:
    """Resident set size of ``pid`` in MB (from /proc)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def sample_texts(city: str, n: int, seed: int) -> list[str]:
    """``n`` generated descriptions of ``city`` (every tier), a seeded sample."""
    from gotpr.store import warehouse

    desc = warehouse.read_table("descriptions", city)
    return desc.sample(n=min(n, len(desc)), random_state=seed)["text"].tolist()


def start_server(city: str, port: int, cities_file: str | None,
                 extra: tuple[str, ...] = ()) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "pipelines.cli", "serve", "--city", city, "--port", str(port),
           *extra]
    if cities_file:
        cmd += ["--cities-file", cities_file]
    env = dict(os.environ, HF_HUB_OFFLINE="1")
    proc = subprocess.Popen(cmd, env=env, cwd=REPO, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, start_new_session=True)
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise SystemExit(f"gotpr serve exited {proc.returncode}: "
                             f"{proc.stderr.read().decode()[-2000:]}")
        try:
            conn = http.client.HTTPConnection("127.0.0.1", port, timeout=5)
            conn.request("GET", "/health")
            if conn.getresponse().status == 200:
                conn.close()
                return proc
        except OSError:
            time.sleep(0.3)
    stop_process(proc)
    raise SystemExit("gotpr serve did not answer within 300 s")


def run_load(port: int, paths: list[str], n_requests: int, n_clients: int):
    """``n_requests`` GETs over ``n_clients`` keep-alive connections; latencies in ms."""
    latencies: list[float] = []
    errors: list[str] = []
    counter = iter(range(n_requests))
    lock = threading.Lock()

    def client():
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=120)
        while True:
            with lock:
                i = next(counter, None)
            if i is None:
                break
            started = time.perf_counter()
            try:
                conn.request("GET", paths[i % len(paths)])
                resp = conn.getresponse()
                body = resp.read()
                ok = resp.status == 200 and "results" in json.loads(body)
            except (OSError, http.client.HTTPException, ValueError) as exc:
                ok, body = False, str(exc).encode()
                conn.close()
                conn = http.client.HTTPConnection("127.0.0.1", port, timeout=120)
            elapsed = (time.perf_counter() - started) * 1000
            with lock:
                latencies.append(elapsed)
                if not ok:
                    errors.append(body[:200].decode("utf-8", "replace"))
        conn.close()

    threads = [threading.Thread(target=client) for _ in range(n_clients)]
    started = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return np.array(latencies), errors, time.perf_counter() - started


def slow_clients(port: int, n: int, stop: threading.Event) -> list[int]:
    """``n`` connections that each send half a request head and wait; when the server
    closes one, another takes its place. Returns ``[closed by the server]``."""
    closed = [0]

    def one():
        while not stop.is_set():
            try:
                sock = socket.create_connection(("127.0.0.1", port), timeout=30)
                sock.sendall(b"GET /health HTTP/1.1\r\nHost: x\r\nX-Slow: ")
                sock.settimeout(0.5)
                while not stop.is_set():
                    try:
                        if sock.recv(64) == b"":
                            closed[0] += 1
                            break
                    except TimeoutError:
                        continue
                sock.close()
            except OSError:
                time.sleep(0.1)

    for _ in range(n):
        threading.Thread(target=one, daemon=True).start()
    return closed


def hangup_flood(port: int, path: str, n: int, stop: threading.Event) -> list[int]:
    """``n`` clients sending ``path`` and hanging up after 0.5 s, over and over."""
    sent = [0]
    head = f"GET {path} HTTP/1.1\r\nHost: x\r\n\r\n".encode()

    def one():
        while not stop.is_set():
            try:
                sock = socket.create_connection(("127.0.0.1", port), timeout=30)
                sock.sendall(head)
                sent[0] += 1
                stop.wait(0.5)
                sock.close()
            except OSError:
                time.sleep(0.1)

    for _ in range(n):
        threading.Thread(target=one, daemon=True).start()
    return sent


def abuse(args, texts: list[str], paths: list[str]) -> None:
    """Normal-query p99 alone and under a slow-client and hang-up flood (one server)."""
    heavy = "/locate?" + urllib.parse.urlencode(
        {"city": args.city, "q": max(texts, key=len), "k": 100, "method": args.heavy_method})
    port = free_port()
    proc = start_server(args.city, port, args.cities_file,
                        ("--allow-heavy",) if args.allow_heavy else ())
    try:
        run_load(port, paths, len(paths), 1)  # warm
        alone, alone_err, _ = run_load(port, paths, args.abuse_requests, 1)
        one_heavy, _, _ = run_load(port, [heavy], 3, 1)  # errors when refused: expected
        stop = threading.Event()
        closed = slow_clients(port, args.slow_clients, stop)
        sent = hangup_flood(port, heavy, args.hangups, stop)
        time.sleep(2.0)  # the flood under way
        loaded, loaded_err, _ = run_load(port, paths, args.abuse_requests, 1)
        stop.set()
        rss = rss_mb(proc.pid)
    finally:
        stop_process(proc)
    p99a = float(np.percentile(alone, 99))
    p99l = float(np.percentile(loaded, 99))
    print(f"\nabuse: {args.slow_clients} slow clients (half a head each), {args.hangups} "
          f"clients sending {args.heavy_method} k=100 and hanging up after 0.5 s; "
          f"{args.abuse_requests} normal queries from one client alone, then during it\n")
    print("| what | value |")
    print("|---|---|")
    print(f"| one {args.heavy_method} request (median of 3; a 403 without --allow-heavy) | "
          f"{float(np.median(one_heavy)):.0f} ms |")
    print(f"| normal p50 / p99 alone | {float(np.median(alone)):.1f} / {p99a:.1f} ms |")
    print(f"| normal p50 / p99 under abuse | {float(np.median(loaded)):.1f} / {p99l:.1f} ms |")
    print(f"| ratio p99 under abuse / alone (target <= 3) | {p99l / p99a:.2f} |")
    print(f"| heavy requests sent and hung up | {sent[0]} |")
    print(f"| slow connections closed by the server | {closed[0]} |")
    print(f"| errors alone / under abuse | {len(alone_err)} / {len(loaded_err)} |")
    print(f"| server RSS at the end | {rss:.0f} MB |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("city")
    parser.add_argument("--requests", type=int, default=2000)
    parser.add_argument("--clients", type=int, default=8)
    parser.add_argument("--texts", type=int, default=100, help="distinct descriptions")
    parser.add_argument("--method", default="hybrid")
    parser.add_argument("--k", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--cities-file", default=None)
    parser.add_argument("--abuse", action="store_true",
                        help="also measure normal queries under a slow-client and hang-up flood")
    parser.add_argument("--abuse-requests", type=int, default=300)
    parser.add_argument("--slow-clients", type=int, default=200)
    parser.add_argument("--hangups", type=int, default=20)
    parser.add_argument("--heavy-method", default="ged",
                        help="method of the hung-up flood (default ged: refused by a server "
                             "started without --allow-heavy)")
    parser.add_argument("--allow-heavy", action="store_true",
                        help="start the abuse server with --allow-heavy")
    args = parser.parse_args()
    os.environ.setdefault("HF_HUB_OFFLINE", "1")

    texts = sample_texts(args.city, args.texts, args.seed)
    paths = ["/locate?" + urllib.parse.urlencode(
        {"city": args.city, "q": t, "k": args.k, "method": args.method}) for t in texts]
    port = free_port()
    t0 = time.perf_counter()
    proc = start_server(args.city, port, args.cities_file)
    startup_s = time.perf_counter() - t0
    try:
        rss_start = rss_mb(proc.pid)
        warm, warm_errors, _ = run_load(port, paths, len(paths), 1)  # every text once
        rss_warm = rss_mb(proc.pid)
        lat, errors, wall = run_load(port, paths, args.requests, args.clients)
        rss_end = rss_mb(proc.pid)
    finally:
        stop_process(proc)

    from gotpr.locate.locator import Locator
    from gotpr.threads import single_thread_inference

    single_thread_inference()  # as the server runs
    locator = Locator.open(args.city, cities_file=args.cities_file)
    for t in texts:  # warm pass, as the server had
        locator.locate(t, top_k=args.k, method=args.method)
    direct = []
    for t in texts:
        started = time.perf_counter()
        locator.locate(t, top_k=args.k, method=args.method)
        direct.append((time.perf_counter() - started) * 1000)
    direct = np.array(direct)

    p50, p99 = np.percentile(lat, [50, 99])
    ref50 = float(np.median(direct))
    print(f"gotpr serve --city {args.city}: {args.requests} GET /locate from {args.clients} "
          f"clients, {len(texts)} distinct texts, method {args.method}, k {args.k}, "
          f"loopback; {os.cpu_count()} CPUs; server start {startup_s:.1f} s\n")
    print("| what | value |")
    print("|---|---|")
    print(f"| throughput | {len(lat) / wall:.1f} requests/s ({wall:.1f} s wall) |")
    print(f"| latency p50 / p99 (8 clients queue on one locator) | {p50:.1f} / {p99:.1f} ms |")
    print(f"| errors | {len(errors) + len(warm_errors)} of {len(lat) + len(warm)} |")
    print(f"| server RSS start / after warm pass / end | {rss_start:.0f} / {rss_warm:.0f} / "
          f"{rss_end:.0f} MB |")
    print(f"| one client, warm pass: HTTP p50 | {float(np.median(warm)):.1f} ms |")
    print(f"| reference: in-process `Locator.locate` p50, same texts | {ref50:.1f} ms |")
    print(f"| ratio: serial service time (wall / requests) to reference p50 | "
          f"{wall * 1000 / len(lat) / ref50:.2f} |")
    for e in (errors + warm_errors)[:5]:
        print(f"error: {e}")
    if args.abuse:
        abuse(args, texts, paths)


if __name__ == "__main__":
    main()
