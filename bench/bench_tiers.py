"""Generated tiers, every query: exact-cell R@1/5/10 per tier for a few fast methods.

The full ``evaluation`` job scores seven methods (GED and re-rank-all among them); this
benchmark answers the one question asked after a change to parsing or matching: did
the generated tiers move? Every description of each target patch is parsed afresh with
the current parser and ranked by each method; the table is printed and written to
``<warehouse>/parquet/bench_tiers/``.

    .venv/bin/python bench/bench_tiers.py [--cities ...] [--methods hybrid match] [--skip-build]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
from bench_eval import TARGETS, cities_file


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cities", nargs="*", default=list(TARGETS))
    ap.add_argument("--methods", nargs="*", default=["hybrid", "match", "bm25"])
    ap.add_argument("--skip-build", action="store_true", help="reuse built cities")
    args = ap.parse_args()
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    os.environ.setdefault("GOTPR_WAREHOUSE", str(Path(tempfile.gettempdir()) / "gotpr_tiers_wh"))
    Path(os.environ["GOTPR_WAREHOUSE"]).mkdir(parents=True, exist_ok=True)
    cities = cities_file(Path(os.environ["GOTPR_WAREHOUSE"]))
    from gotpr.retrieval.retriever import Retriever
    from gotpr.store import warehouse
    from gotpr.text.parse import load_nlp, parse_many
    from gotpr.threads import single_thread_inference

    nlp = load_nlp()
    single_thread_inference()  # ranks as `gotpr locate` does
    rows = []
    for city in args.cities:
        if not args.skip_build:
            from pipelines.build import build_city

            build_city(city, cities_file=str(cities), select="warehouse,text,retrieval")
        retriever = Retriever.open(city)
        desc = warehouse.read_table("descriptions", city)
        for tier, group in desc.groupby("tier"):
            parsed = parse_many(group["text"].tolist(), nlp=nlp)
            truth = retriever.city.row_of(group["cell_id"].to_numpy())
            for method in args.methods:
                ranks, started = [], time.perf_counter()
                for p, text, row in zip(parsed, group["text"], truth, strict=True):
                    order = retriever.rank(p.graph, method, text=text).rows[:10]
                    hit = np.flatnonzero(order == row)
                    ranks.append(int(hit[0]) + 1 if len(hit) else 99)
                ranks = np.asarray(ranks)
                rows.append({"city": city, "tier": tier, "method": method,
                             "n_queries": len(ranks), "n_cells": len(retriever.city),
                             **{f"R@{k}": float((ranks <= k).mean()) for k in (1, 5, 10)},
                             "queries_per_s": len(ranks) / (time.perf_counter() - started)})
                print(f"{city} {tier} {method}: R@1 {rows[-1]['R@1']:.3f}", flush=True)
    table = pd.DataFrame(rows)
    with pd.option_context("display.width", 200, "display.max_rows", 200):
        print(table.round(3).to_string(index=False))
    warehouse.write_table("bench_tiers", "all", table)


if __name__ == "__main__":
    main()
