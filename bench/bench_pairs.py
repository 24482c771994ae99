"""Pairs scored per second by the joint model, on real cells and parsed queries.

    GOTPR_CITIES=... .venv/bin/python bench/bench_pairs.py CITY [--threads 2] [--queries 20]

Two workloads, each timed both ways in the same run, interleaved query by query:

``all``
    One query against every cell of the city (``rerank_all``).
``heads``
    Many queries at once, each against ten cells (the evaluation's re-rank heads).

``plain`` is :meth:`GraphEmbedder.score_pairs` on collated batches of ``--batch`` pairs
(every pair runs both graphs through the self module); ``scorer`` is
:class:`gotpr.model.scoring.PairScorer`, the path the Retriever and the evaluation use
(each graph's self-module states once, cells cached across calls; its cache is warmed
first, as in a session). Prints median pairs/s of each and their ratio, and writes
them to ``<warehouse>/parquet/bench_pairs/``.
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
    parser.add_argument("--head", type=int, default=10, help="cells per query in 'heads'")
    args = parser.parse_args()
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    import numpy as np
    import torch

    from gotpr.model.scoring import PairScorer
    from gotpr.retrieval.retriever import Retriever
    from gotpr.scene.graph import text_graphs_from_tables

    r = Retriever.open(args.city)
    torch.set_num_threads(args.threads)
    graphs = [g for g in text_graphs_from_tables(
        warehouse.read_table("text_nodes", args.city),
        warehouse.read_table("text_edges", args.city)).values() if g.n_nodes]
    graphs = graphs[:args.queries]
    enc = r.map_encoded()
    n = len(r.city)
    model, builder = r.model.eval(), r.builder
    scorer = PairScorer(model, builder, r.map_encoded)
    scorer.score([builder.encode(graphs[0])], np.zeros(n, np.int64), np.arange(n))  # warm

    def plain(texts, text_index, rows):
        out = []
        for s in range(0, len(rows), args.batch):
            ti, mi = text_index[s:s + args.batch], rows[s:s + args.batch]
            out.append(model.score_pairs(builder.collate([texts[i] for i in ti]),
                                         builder.collate([enc[i] for i in mi])).numpy())
        return np.concatenate(out)

    rng = np.random.default_rng(0)
    workloads = {
        "all": [([builder.encode(g)], np.zeros(n, np.int64), np.arange(n)) for g in graphs],
        # ten queries per call, ten cells each: a slice of the evaluation's heads
        "heads": [([builder.encode(g) for g in graphs[s:s + 10]],
                   np.repeat(np.arange(len(graphs[s:s + 10])), args.head),
                   rng.integers(n, size=len(graphs[s:s + 10]) * args.head))
                  for s in range(0, len(graphs), 10)],
    }
    rows_out = []
    with torch.inference_mode():
        for name, calls in workloads.items():
            rates: dict[str, list[float]] = {"plain": [], "scorer": []}
            diff = 0.0
            for texts, ti, mi in calls:
                started = time.perf_counter()
                a = plain(texts, ti, mi)
                middle = time.perf_counter()
                b = scorer.score(texts, ti, mi)
                done = time.perf_counter()
                rates["plain"].append(len(mi) / (middle - started))
                rates["scorer"].append(len(mi) / (done - middle))
                diff = max(diff, float(np.abs(a - b).max()))
            p, s = statistics.median(rates["plain"]), statistics.median(rates["scorer"])
            rows_out.append({"city": args.city, "workload": name, "n_cells": n,
                             "threads": args.threads, "calls": len(calls),
                             "pairs_per_call": len(calls[0][2]),
                             "plain_pairs_per_s": p, "scorer_pairs_per_s": s,
                             "speedup": s / p, "max_abs_diff": diff})
    frame = pd.DataFrame(rows_out)
    print(frame.round(6).to_string(index=False))
    warehouse.write_table("bench_pairs", args.city, frame)


if __name__ == "__main__":
    main()
