"""Scale benchmark of the candidate index: 1k to 1M tiled cells.

For each size the script builds a :class:`gotpr.retrieval.faiss_index.CellIndex` (``kind="auto"``
unless ``--kind`` says otherwise) over tiled cell vectors and reports

- the index kind and its tuned parameters (nlist / nprobe, M / efSearch),
- build time in seconds (normalising, training, adding and tuning),
- single-query candidate-search latency p50 / p95 in ms (k=10, one query per
  call, after a warm-up),
- recall@10 against exact flat search on a sample of queries,
- index bytes on disk (``index.faiss`` + ``ids.npy`` + ``index.json``),
- peak resident memory of the process (``resource.getrusage``), which includes
  the tiled vectors themselves.

Every size runs in its own subprocess, so the peak memory is per size.

Data
----
Tiling: a base set of cell vectors is repeated to the wanted size, every copy
after the first plus gaussian noise of norm about ``--noise`` (default 0.3,
i.e. cosine ~0.96 to its original) and renormalised, so a cell's neighbours
are near copies but never exact duplicates. The base set is ``--vectors PATH``
(a ``.npy`` of real cell embeddings, shape ``(n, d)``) when given; otherwise a
documented fallback: ``--base 1000`` vectors drawn from a standard normal with
``--seed``, d = ``--dim`` (128). Queries are sampled cells with the same noise
added, as a description lies near, not on, its cell's vector.

Output
------
A table on stdout, and the same rows as Parquet at
``$GOTPR_WAREHOUSE/parquet/bench_scale/bench_scale.parquet`` (written aside,
then renamed). Targets (docs/design.md): at 1M cells candidate search <= 50 ms p50,
peak memory <= 3 GB.

Usage::

    python bench/bench_scale.py --sizes 1000,10000,100000,1000000
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

P50_TARGET_MS = 50.0
RSS_TARGET_MB = 3 * 1024
CHUNK = 65_536


def base_vectors(path: str | None, base: int, dim: int, seed: int) -> tuple[np.ndarray, str]:
    """The vectors to tile and a description of where they came from."""
    if path:
        arr = np.load(path, allow_pickle=False)
        if arr.ndim != 2 or arr.shape[0] == 0:
            raise SystemExit(f"--vectors {path}: expected a 2-D array, got shape {arr.shape}")
        return arr.astype(np.float32), f"{path} ({arr.shape[0]} cells, d={arr.shape[1]})"
    rng = np.random.default_rng(seed)
    arr = rng.standard_normal((base, dim), dtype=np.float32)
    return arr, f"random normal base of {base} (seed {seed}, d={dim})"


def _unit(rows: np.ndarray) -> np.ndarray:
    rows /= np.linalg.norm(rows, axis=1, keepdims=True)
    return rows


def tile(base: np.ndarray, n: int, noise: float, seed: int) -> np.ndarray:
    """``n`` unit vectors: the base set repeated, every copy after the first perturbed."""
    nb, d = base.shape
    base = _unit(base.astype(np.float32, copy=True))
    out = np.empty((n, d), dtype=np.float32)
    rng = np.random.default_rng(seed + 1)
    sigma = np.float32(noise / np.sqrt(d))
    for start in range(0, n, CHUNK):
        stop = min(n, start + CHUNK)
        rows = np.arange(start, stop)
        chunk = base[rows % nb]
        jitter = rng.standard_normal(chunk.shape, dtype=np.float32) * sigma
        jitter[rows < nb] = 0.0  # the first copy is the base set itself
        out[start:stop] = _unit(chunk + jitter)
    return out


def queries_near(x: np.ndarray, m: int, noise: float, seed: int) -> np.ndarray:
    """``m`` queries: random cells plus the tiling noise, renormalised."""
    rng = np.random.default_rng(seed + 2)
    rows = x[rng.choice(len(x), m, replace=False)]
    jitter = rng.standard_normal(rows.shape, dtype=np.float32) * np.float32(
        noise / np.sqrt(x.shape[1])
    )
    return _unit(rows + jitter)


def run_one(args: argparse.Namespace) -> dict:
    """Benchmark one size in this process and return its row."""
    import faiss

    from gotpr.retrieval.faiss_index import CellIndex, exact_neighbours, recall_at_k

    n = args.size
    base, source = base_vectors(args.vectors, args.base, args.dim, args.seed)
    x = tile(base, n, args.noise, args.seed)
    del base
    ids = np.arange(n, dtype=np.int64)
    q_lat = queries_near(x, min(args.latency_queries, n), args.noise, args.seed)
    q_rec = queries_near(x, min(args.recall_queries, n), args.noise, args.seed + 10)

    t0 = time.perf_counter()
    index = CellIndex.build(x, ids, kind=args.kind, seed=args.seed)
    build_s = time.perf_counter() - t0

    for row in q_lat[:20]:
        index.search(row, 10)
    times = np.empty(len(q_lat))
    for i, row in enumerate(q_lat):
        t = time.perf_counter()
        index.search(row, 10)
        times[i] = time.perf_counter() - t
    t = time.perf_counter()
    index.search(q_lat, 10)
    batch_qps = len(q_lat) / (time.perf_counter() - t)

    k = min(10, n)
    truth = exact_neighbours(q_rec, x, k)
    found, _ = index.search(q_rec, k)
    recall = recall_at_k(found, truth)  # ids are row positions

    with tempfile.TemporaryDirectory(dir=args.tmp) as tmp:
        saved = index.save(Path(tmp) / "idx")
        disk = sum(p.stat().st_size for p in saved.iterdir())

    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB on Linux
    keys = ("nlist", "nprobe", "M", "efSearch")
    tuned = {key: index.params[key] for key in keys if key in index.params}
    return {
        "n_cells": n,
        "dim": int(x.shape[1]),
        "kind": index.kind,
        "params": json.dumps(tuned, sort_keys=True),
        "build_s": round(build_s, 3),
        "p50_ms": round(float(np.percentile(times, 50)) * 1e3, 4),
        "p95_ms": round(float(np.percentile(times, 95)) * 1e3, 4),
        "batch_qps": round(batch_qps, 1),
        "recall_at_10": round(recall, 4),
        "n_latency_queries": len(q_lat),
        "n_recall_queries": len(q_rec),
        "index_bytes": int(disk),
        "peak_rss_mb": round(peak_mb, 1),
        "source": source,
        "noise": args.noise,
        "threads": int(faiss.omp_get_max_threads()),
    }


def _worker_cmd(args: argparse.Namespace, size: int) -> list[str]:
    cmd = [sys.executable, __file__, "--worker", "--size", str(size)]
    for name in ("dim", "base", "noise", "seed", "kind", "latency_queries", "recall_queries"):
        cmd += [f"--{name.replace('_', '-')}", str(getattr(args, name))]
    if args.vectors:
        cmd += ["--vectors", args.vectors]
    if args.tmp:
        cmd += ["--tmp", args.tmp]
    return cmd


def write_parquet(rows: list[dict], path: Path) -> None:
    """Write ``rows`` to ``path`` atomically (temp file in the same folder, then rename)."""
    import pandas as pd

    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    pd.DataFrame(rows).to_parquet(tmp, index=False)
    os.replace(tmp, path)


def print_table(rows: list[dict]) -> None:
    """Print the rows as a fixed-width table."""
    head = (
        f"{'cells':>9}  {'kind':>4}  {'params':<27}  {'build s':>7}  {'p50 ms':>7}  "
        f"{'p95 ms':>7}  {'R@10':>6}  {'disk MB':>8}  {'peak MB':>7}"
    )
    print(head)
    for r in rows:
        print(
            f"{r['n_cells']:>9,}  {r['kind']:>4}  {r['params']:<27}  {r['build_s']:>7.2f}  "
            f"{r['p50_ms']:>7.3f}  {r['p95_ms']:>7.3f}  {r['recall_at_10']:>6.3f}  "
            f"{r['index_bytes'] / 1e6:>8.1f}  {r['peak_rss_mb']:>7.0f}"
        )


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark (parent) or one size of it (``--worker``)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="1000,10000,100000,1000000")
    parser.add_argument("--vectors", help=".npy of real cell embeddings to tile (n, d)")
    parser.add_argument("--dim", type=int, default=128, help="d of the random fallback base")
    parser.add_argument("--base", type=int, default=1000, help="size of the random fallback base")
    parser.add_argument("--noise", type=float, default=0.3, help="norm of the tiling noise")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--kind", default="auto", choices=["auto", "flat", "ivf", "hnsw"])
    parser.add_argument("--latency-queries", type=int, default=500)
    parser.add_argument("--recall-queries", type=int, default=200)
    parser.add_argument("--tmp", help="folder for the saved index (default: system temp)")
    parser.add_argument("--out", help="Parquet path (default: warehouse bench_scale table)")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--size", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)

    if args.worker:
        print(json.dumps(run_one(args)))
        return 0

    from gotpr.settings import warehouse_dir

    rows = []
    for size in (int(s) for s in args.sizes.split(",")):
        print(f"# {size:,} cells ...", file=sys.stderr, flush=True)
        proc = subprocess.run(_worker_cmd(args, size), capture_output=True, text=True)
        if proc.returncode != 0:
            print(proc.stderr, file=sys.stderr)
            return proc.returncode
        rows.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    print_table(rows)
    out = (
        Path(args.out)
        if args.out
        else (warehouse_dir() / "parquet" / "bench_scale" / "bench_scale.parquet")
    )
    write_parquet(rows, out)
    print(f"source: {rows[0]['source']}; noise {args.noise}; faiss threads {rows[0]['threads']}")
    big = max(rows, key=lambda r: r["n_cells"])
    print(
        f"targets at {big['n_cells']:,} cells: p50 {big['p50_ms']:.3f} ms "
        f"(<= {P50_TARGET_MS:.0f}: {'ok' if big['p50_ms'] <= P50_TARGET_MS else 'MISSED'}), "
        f"peak {big['peak_rss_mb']:.0f} MB "
        f"(<= {RSS_TARGET_MB}: {'ok' if big['peak_rss_mb'] <= RSS_TARGET_MB else 'MISSED'})"
    )
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
