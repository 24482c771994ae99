"""Evaluation: recall, latency and sizes per city, tier and method.

Protocol (DESIGN.md): queries from the query cells only, the database holds
every cell of the city. Recall@k counts the exact cell (the paper's measure)
and, fairer on an overlapping grid, any top-k cell within 25 m of the query
point. Every figure carries n_queries and n_cells.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np
import pandas as pd

from gotpr.geometry import haversine_m
from gotpr.graph import SceneGraph
from gotpr.retrieval import Retriever

KS = (1, 3, 5, 10)
WITHIN_M = 25.0

#: The paper's city-scale figures (R@1/3/5, seconds per query, MB) to print beside ours.
PAPER = {
    "karlsruhe": {"r1": 0.28, "r3": 0.44, "r5": 0.52, "s_per_query": 0.15, "mb": 15.44,
                  "cells": 1000},
    "sydney": {"r1": 0.23, "r3": 0.38, "r5": 0.49, "s_per_query": 0.13, "mb": 34.31,
               "cells": 486},
    "toronto": {"r1": 0.22, "r3": 0.36, "r5": 0.44, "s_per_query": 0.29, "mb": 38.74,
                "cells": 479},
}


def evaluate_city(retriever: Retriever, queries: pd.DataFrame, graphs: dict[str, SceneGraph],
                  methods: Sequence[str], *, parse_ms: dict[str, float] | None = None,
                  top_n: int = 10, max_queries: dict[str, int] | None = None,
                  progress: Callable[[str], None] | None = None):
    """Rank every query with every method.

    Parameters
    ----------
    queries
        ``descriptions`` rows to evaluate (query_id, cell_id, tier, text, lat, lon).
    graphs
        Parsed text graph by query id.
    parse_ms
        Per-query parse time, added to the "parse included" latency.
    max_queries
        Per method, evaluate at most this many queries (a seeded sample), for
        slow methods such as GED.

    Returns
    -------
    recall, timings : DataFrame
        ``recall(city, method, tier, k, recall_cell, recall_within_m, n_queries, n_cells)``
        and ``timings(city, method, p50_ms, p95_ms, p50_with_parse_ms, p95_with_parse_ms,
        pairs_per_s, n_queries)``.
    """
    city = retriever.city
    n_cells = len(city)
    max_k = max(KS)
    truth_row = city.row_of(queries["cell_id"].to_numpy())
    recall_rows, timing_rows = [], []
    for method in methods:
        limit = (max_queries or {}).get(method)
        sel = np.arange(len(queries))
        if limit is not None and limit < len(sel):
            sel = np.sort(np.random.default_rng(0).choice(sel, limit, replace=False))
        hits_cell = np.zeros((len(sel), len(KS)), bool)
        hits_near = np.zeros((len(sel), len(KS)), bool)
        lat_ms, pairs, busy = [], 0, 0.0
        for n, qi in enumerate(sel):
            row = queries.iloc[qi]
            graph = graphs.get(row["query_id"], SceneGraph(labels=[]))
            started = time.perf_counter()
            ranking = retriever.rank(graph, method, top_n=top_n, text=row["text"])
            elapsed = time.perf_counter() - started
            lat_ms.append(elapsed * 1000)
            if ranking.pairs_scored:
                pairs += ranking.pairs_scored
                busy += elapsed
            top = ranking.rows[:max_k]
            dist = haversine_m(row["lat"], row["lon"], city.lat[top], city.lon[top])
            for j, k in enumerate(KS):
                hits_cell[n, j] = truth_row[qi] in top[:k]
                hits_near[n, j] = bool((dist[:k] <= WITHIN_M).any())
            if progress and (n + 1) % 100 == 0:
                progress(f"{method}: {n + 1}/{len(sel)} queries")
        tiers = queries["tier"].to_numpy()[sel]
        for tier in sorted(set(tiers)):
            mask = tiers == tier
            for j, k in enumerate(KS):
                recall_rows.append({
                    "city": city.city, "method": method, "tier": tier, "k": k,
                    "recall_cell": float(hits_cell[mask, j].mean()),
                    "recall_within_m": float(hits_near[mask, j].mean()),
                    "n_queries": int(mask.sum()), "n_cells": n_cells,
                })
        lat = np.asarray(lat_ms)
        with_parse = lat + np.array([(parse_ms or {}).get(queries.iloc[q]["query_id"], 0.0)
                                     for q in sel])
        timing_rows.append({
            "city": city.city, "method": method,
            "p50_ms": float(np.percentile(lat, 50)), "p95_ms": float(np.percentile(lat, 95)),
            "p50_with_parse_ms": float(np.percentile(with_parse, 50)),
            "p95_with_parse_ms": float(np.percentile(with_parse, 95)),
            "pairs_per_s": float(pairs / busy) if busy > 0 else float("nan"),
            "n_queries": len(sel), "n_cells": n_cells,
        })
        if progress:
            r1 = hits_cell[:, 0].mean()
            progress(f"{method}: R@1 {r1:.3f} over {len(sel)} queries, p50 "
                     f"{np.percentile(lat, 50):.1f} ms")
    return pd.DataFrame(recall_rows), pd.DataFrame(timing_rows)


def recall_markdown(recall: pd.DataFrame, within: bool = False) -> str:
    """Recall@1/3/5/10 as a markdown table, one row per tier and method."""
    col = "recall_within_m" if within else "recall_cell"
    lines = ["| tier | method | " + " | ".join(f"R@{k}" for k in KS) + " | n_queries |",
             "|" + "---|" * (len(KS) + 3)]
    for (tier, method), g in recall.groupby(["tier", "method"], sort=True):
        by_k = g.set_index("k")[col]
        vals = " | ".join(f"{by_k.get(k, float('nan')):.3f}" for k in KS)
        lines.append(f"| {tier} | {method} | {vals} | {int(g['n_queries'].iloc[0])} |")
    return "\n".join(lines)


def time_parse(texts: Sequence[str], query_ids: Sequence[str], nlp) -> dict[str, float]:
    """Single-call parse time per query (what one ``gotpr locate`` pays), in ms."""
    from gotpr.parse import parse_description

    out = {}
    for qid, text in zip(query_ids, texts, strict=True):
        started = time.perf_counter()
        try:
            parse_description(text, nlp=nlp)
        except Exception:  # noqa: BLE001 - a failed parse still took its time
            pass
        out[qid] = (time.perf_counter() - started) * 1000
    return out
