"""Build benchmark: local extract -> cells, scene graphs, Parquet (and index when a model exists).

Prints one row per extract with the median of ``--repeat`` runs of each stage
and writes the table to ``<warehouse>/parquet/bench_build/``.

    .venv/bin/python bench/bench_build.py [--repeat 3] [--extracts a.osm.bz2 ...]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import pandas as pd

from gotpr import settings
from gotpr.cities import City
from gotpr.osm.extract import read_extract
from gotpr.scene.cells import build_scene_tables
from gotpr.store import warehouse

DEFAULT_EXTRACTS = [
    "karlsruhe-kitti-0005.osm.bz2",
    "toronto-downtown.osm.bz2",
    "sydney-cbd.osm.bz2",
    "bayreuth-north.osm.gz",
]


def _index_stage(city_name: str, root: Path):
    """Embed the city's labels (MiniLM) and cells (embedder), and build the FAISS index."""
    try:
        from gotpr.retrieval.build_index import build_cell_index
    except ImportError:
        return None
    started = time.perf_counter()
    build_cell_index(city_name, root)
    return time.perf_counter() - started


def run_once(path: Path, root: Path) -> dict:
    name = path.name.split(".")[0].replace("-", "_")
    city = City(name=name, source=str(path), spacing_m=50)
    t0 = time.perf_counter()
    features = read_extract(path)
    t1 = time.perf_counter()
    b = features.total_bounds
    cells, nodes, edges, _ = build_scene_tables(city, features, (b[1], b[0], b[3], b[2]))
    t2 = time.perf_counter()
    features.insert(0, "city", name)
    for table, frame in (("osm_features", features), ("cells", cells), ("scene_nodes", nodes),
                         ("scene_edges", edges)):
        warehouse.write_table(table, name, frame, root)
    t3 = time.perf_counter()
    index_s = _index_stage(name, root)
    graph_bytes = sum(warehouse.partition_bytes(t, name, root)
                      for t in ("cells", "scene_nodes", "scene_edges"))
    return {
        "extract": path.name, "features": len(features), "cells": len(cells),
        "nodes": len(nodes), "edges": len(edges), "read_s": t1 - t0, "graphs_s": t2 - t1,
        "write_s": t3 - t2, "index_s": index_s, "total_s": (t3 - t0) + (index_s or 0.0),
        "graph_bytes": graph_bytes,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--extracts", nargs="*", default=DEFAULT_EXTRACTS)
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.extracts:
            path = Path(name) if Path(name).exists() else settings.shared_dir() / "osm" / name
            # A fresh warehouse per run: label vectors are embedded from scratch each time.
            runs = [run_once(path, Path(tempfile.mkdtemp(dir=tmp))) for _ in range(args.repeat)]
            row = dict(runs[0])
            for key in ("read_s", "graphs_s", "write_s", "total_s"):
                row[key] = statistics.median(r[key] for r in runs)
            if row["index_s"] is not None:
                row["index_s"] = statistics.median(r["index_s"] for r in runs)
            row["s_per_1000_cells"] = row["total_s"] / max(row["cells"], 1) * 1000
            row["repeats"] = args.repeat
            rows.append(row)
            print(f"{path.name}: {row['cells']} cells in {row['total_s']:.2f} s", flush=True)
    table = pd.DataFrame(rows)
    with pd.option_context("display.width", 200, "display.max_columns", 20):
        print(table.round(3).to_string(index=False))
    warehouse.write_table("bench_build", "all", table)
    print(f"written to {warehouse.partition_dir('bench_build', 'all')}")


if __name__ == "__main__":
    main()
