"""Pairs scored per second by the joint model, batched, on real cells and parsed queries.

    GOTPR_CITIES=... .venv/bin/python bench/bench_pairs.py CITY [--threads 2] [--batch 512]

Scores every (query, cell) pair of ``--queries`` parsed descriptions against all cells of
a built city in batches, and prints the median pairs/s over the queries (and writes it to
``<warehouse>/parquet/bench_pairs/``).
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import pandas as pd

from gotpr.store import warehouse


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("city")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--batch", type=int, default=512)
    parser.add_argument("--queries", type=int, default=20)
    args = parser.parse_args()
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    import numpy as np
    import torch

    from gotpr.retrieval.methods import Retriever
    from gotpr.scene.graph import text_graphs_from_tables

    r = Retriever.open(args.city)
    torch.set_num_threads(args.threads)
    graphs = list(text_graphs_from_tables(warehouse.read_table("text_nodes", args.city),
                                          warehouse.read_table("text_edges", args.city))
                  .values())[: args.queries]
    enc = r.map_encoded()
    rows = np.arange(len(r.city))
    rates = []
    with torch.inference_mode():
        for g in graphs:
            t = r.builder.encode(g)
            started = time.perf_counter()
            for s in range(0, len(rows), args.batch):
                chunk = rows[s:s + args.batch]
                r.model.score_pairs(r.builder.collate([t] * len(chunk)),
                                    r.builder.collate([enc[i] for i in chunk]))  # noqa: B023
            rates.append(len(rows) / (time.perf_counter() - started))
    row = {"city": args.city, "n_cells": len(rows), "threads": args.threads,
           "batch": args.batch, "queries": len(graphs),
           "pairs_per_s_median": statistics.median(rates), "pairs_per_s_max": max(rates)}
    print(pd.DataFrame([row]).round(1).to_string(index=False))
    warehouse.write_table("bench_pairs", args.city, pd.DataFrame([row]))


if __name__ == "__main__":
    main()
