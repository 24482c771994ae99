"""Evaluation: recall, latency and throughput per city, tier and method.

Protocol (docs/design.md, *Evaluation protocol*): queries from the query cells
only, the database holds every cell of the city. Recall@k counts the exact cell
(the paper's measure) and, fairer on an overlapping grid, any top-k cell within
25 m of the query point. Every figure carries n_queries and n_cells.

Two plans (:class:`EvalPlan`):

``quick`` (what ``gotpr build`` runs)
    A fixed seeded sample of :data:`_QUICK_PER_TIER` queries per tier, every
    method but GED (``rerank_all`` on a smaller sample): a first build stays
    about a minute.
``full`` (``gotpr evaluate CITY --full``, the ``full_evaluation_job``)
    Every query; GED and ``rerank_all`` on seeded samples.

Speed. The queries are ranked by ``Retriever.rank_batch``, the way an evaluator
of sentence-transformers calls ``encode``: the Retriever computes the pieces that
do not depend on the method in batches (label similarities of every distinct text
label in one call, one structured match per query shared by ``match``, ``hybrid``
and ``ged``, query embeddings and one index search, the joint-model pairs of all
re-rank heads in one pair-scoring call) and ranks each query through the same
per-query code as ``Retriever.rank``, so recall is what ``gotpr locate`` answers.

Latency is measured separately, on a seeded sample of single ``rank`` calls
(what one warm query costs), and throughput (``queries_per_s``) from the batched
run (what evaluating many costs).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from gotpr.scene.geometry import haversine_m
from gotpr.scene.graph import SceneGraph

KS = (1, 3, 5, 10)
_WITHIN_M = 25.0

#: Queries per tier in the quick evaluation.
_QUICK_PER_TIER = 100
#: Single-call latency is timed on this many queries per method (seeded sample).
_LATENCY_QUERIES = {"quick": 30, "full": 100}

#: The paper's city-scale figures (R@1/3/5, seconds per query, MB) to print beside ours.
PAPER = {
    "karlsruhe": {"r1": 0.28, "r3": 0.44, "r5": 0.52, "s_per_query": 0.15, "mb": 15.44,
                  "cells": 1000},
    "sydney": {"r1": 0.23, "r3": 0.38, "r5": 0.49, "s_per_query": 0.13, "mb": 34.31,
               "cells": 486},
    "toronto": {"r1": 0.22, "r3": 0.36, "r5": 0.44, "s_per_query": 0.29, "mb": 38.74,
                "cells": 479},
}

#: A progress callback: ``(method, queries done, queries of this method)``.
Progress = Callable[[str, int, int], None]


@dataclass(frozen=True)
class EvalPlan:
    """Which queries and methods an evaluation runs.

    Attributes
    ----------
    mode
        ``"quick"`` or ``"full"``; written into the recall and timings tables.
    methods
        Methods to evaluate, in order.
    per_tier
        Seeded sample size per tier; None evaluates every query.
    sampled
        Per method, at most this many queries (a seeded sample of the plan's
        queries), for the slow methods.
    latency_queries
        Queries per method timed as single uncached calls.
    """

    mode: str
    methods: tuple[str, ...]
    per_tier: int | None
    sampled: dict[str, int] = field(default_factory=dict)
    latency_queries: int = 30

    @classmethod
    def named(cls, mode: str) -> EvalPlan:
        """The ``quick`` or ``full`` plan."""
        from gotpr.retrieval.methods.registry import METHODS

        if mode == "quick":
            return cls("quick", tuple(m for m in METHODS if m != "ged"), _QUICK_PER_TIER,
                       {"rerank_all": 10}, _LATENCY_QUERIES["quick"])
        if mode == "full":
            return cls("full", tuple(METHODS), None, {"ged": 60, "rerank_all": 50},
                       _LATENCY_QUERIES["full"])
        from gotpr.errors import GotprError

        raise GotprError(f"unknown evaluation mode {mode!r}; choose quick or full")


def sample_per_tier(queries: pd.DataFrame, per_tier: int | None, seed: int = 0) -> pd.DataFrame:
    """A fixed seeded sample of at most ``per_tier`` queries of each tier.

    Sorted by query id first, so the sample depends on the queries, not on
    the order the table was read in.
    """
    if per_tier is None:
        return queries.reset_index(drop=True)
    parts = []
    for _, g in queries.sort_values("query_id").groupby("tier", sort=True):
        if len(g) > per_tier:
            g = g.iloc[np.sort(np.random.default_rng(seed).choice(len(g), per_tier,
                                                                  replace=False))]
        parts.append(g)
    if not parts:
        return queries.iloc[:0].reset_index(drop=True)
    return pd.concat(parts).reset_index(drop=True)


def _seeded(n: int, limit: int | None, seed: int = 0) -> np.ndarray:
    sel = np.arange(n)
    if limit is not None and limit < n:
        sel = np.sort(np.random.default_rng(seed).choice(sel, limit, replace=False))
    return sel


# ---------------------------------------------------------------------- evaluation
def evaluate_city(retriever, queries: pd.DataFrame, graphs: dict[str, SceneGraph],
                  methods: Sequence[str], *, top_n: int = 10,
                  max_queries: dict[str, int] | None = None, latency_queries: int = 30,
                  nlp=None, mode: str = "full", batched: bool = True,
                  progress: Progress | None = None, log: Callable[[str], None] | None = None):
    """Rank every query with every method; time single calls on a sample.

    Parameters
    ----------
    retriever
        An open :class:`gotpr.retrieval.retriever.Retriever`.
    queries
        ``descriptions`` rows to evaluate (query_id, cell_id, tier, text, lat, lon).
    graphs
        Parsed text graph by query id (the ``text_nodes``/``text_edges`` tables,
        parsed at build time with ``nlp.pipe``).
    methods
        Methods to evaluate.
    max_queries
        Per method, evaluate at most this many queries (a seeded sample), for
        slow methods such as GED.
    latency_queries
        Per method, this many of its queries (seeded) are ranked as single
        uncached calls, timed for the latency columns.
    nlp
        A loaded spaCy pipeline: the latency sample's texts are parsed one call
        each for the "parse included" columns; None leaves them NaN.
    mode
        Written into the tables (``quick`` or ``full``).
    batched
        Rank the queries outside the latency sample with ``Retriever.rank_batch``
        (default); False ranks every query with single ``rank`` calls (the
        reference for tests).
    progress
        Called with ``(method, done, total)`` as queries are ranked.
    log
        Called with one line per finished method.

    Returns
    -------
    recall, timings : DataFrame
        ``recall(city, mode, method, tier, k, recall_cell, recall_within_m, n_queries,
        n_cells)`` and ``timings(city, mode, method, p50_ms, p95_ms, p50_with_parse_ms,
        p95_with_parse_ms, parse_p50_ms, pairs_per_s, queries_per_s, n_queries,
        n_latency, n_cells)``.
    """
    city = retriever.city
    n_cells = len(city)
    max_k = max(KS)
    queries = queries.reset_index(drop=True)
    truth_row = city.row_of(queries["cell_id"].to_numpy())
    qgraphs = [graphs.get(q, SceneGraph(labels=[])) for q in queries["query_id"]]
    texts = queries["text"].tolist()
    lat_q_deg, lon_q_deg = queries["lat"].to_numpy(float), queries["lon"].to_numpy(float)
    selections = {m: _seeded(len(queries), (max_queries or {}).get(m)) for m in methods}

    # Per method, a seeded part of its queries is ranked as single calls (timed: the
    # latency columns); the rest in one batched call. Both rank through the same
    # per-query code, so every query counts for recall and no query is ranked twice.
    timed = {m: set(selections[m][_seeded(len(selections[m]), latency_queries, seed=1)]
                    .tolist()) for m in methods}
    parse_ms = _time_parse(texts, sorted(set().union(*timed.values())) if timed else [], nlp)

    batch = None
    if batched:
        rest = {m: [int(q) for q in selections[m] if q not in timed[m]] for m in methods}
        total = {m: len(selections[m]) for m in methods}

        def report(method, done, n):
            if progress:
                progress(method, done, total.get(method, n))

        batch = retriever.rank_batch(qgraphs, methods, texts=texts, top_n=top_n,
                                     subsets=rest, progress=report)

    recall_rows, timing_rows = [], []
    for method in methods:
        sel = selections[method]
        hits_cell = np.zeros((len(sel), len(KS)), bool)
        hits_near = np.zeros((len(sel), len(KS)), bool)
        lat_ms, lat_q, pairs, pair_s = [], [], 0, 0.0
        if timed[method]:  # one untimed call: first-use costs are not what a warm query pays
            q0 = min(timed[method])
            retriever.rank(qgraphs[q0], method, top_n=top_n, text=texts[q0])
        busy = 0.0 if batch is None else \
            batch.seconds.get(f"rank:{method}", 0.0) + _share(method, batch)
        for n, qi in enumerate(sel):
            if batch is not None and qi not in timed[method]:
                ranking = batch.rankings[method][int(qi)]
            else:
                started = time.perf_counter()
                ranking = retriever.rank(qgraphs[qi], method, top_n=top_n, text=texts[qi])
                elapsed = time.perf_counter() - started
                busy += elapsed
                if qi in timed[method]:
                    lat_ms.append(elapsed * 1000)
                    lat_q.append(int(qi))
                    if ranking.pairs_scored:
                        pairs += ranking.pairs_scored
                        pair_s += elapsed
            top = ranking.rows[:max_k]
            dist = haversine_m(lat_q_deg[qi], lon_q_deg[qi], city.lat[top], city.lon[top])
            hits_cell[n] = [truth_row[qi] in top[:k] for k in KS]
            hits_near[n] = [bool((dist[:k] <= _WITHIN_M).any()) for k in KS]
            if progress and ((n + 1) % 25 == 0 or n + 1 == len(sel)):
                progress(method, n + 1, len(sel))
        tiers = queries["tier"].to_numpy()[sel]
        for tier in sorted(set(tiers)):
            mask = tiers == tier
            for j, k in enumerate(KS):
                recall_rows.append({
                    "city": city.city, "mode": mode, "method": method, "tier": tier, "k": k,
                    "recall_cell": float(hits_cell[mask, j].mean()),
                    "recall_within_m": float(hits_near[mask, j].mean()),
                    "n_queries": int(mask.sum()), "n_cells": n_cells,
                })
        lat = np.asarray(lat_ms, float)
        parse = np.array([parse_ms.get(q, np.nan) for q in lat_q], float)
        with_parse = lat + parse
        timing_rows.append({
            "city": city.city, "mode": mode, "method": method,
            "p50_ms": _pct(lat, 50), "p95_ms": _pct(lat, 95),
            "p50_with_parse_ms": _pct(with_parse, 50), "p95_with_parse_ms": _pct(with_parse, 95),
            "parse_p50_ms": _pct(parse, 50),
            "pairs_per_s": float(pairs / pair_s) if pair_s > 0 else float("nan"),
            "queries_per_s": float(len(sel) / busy) if busy > 0 else float("nan"),
            "n_queries": len(sel), "n_latency": len(lat_q), "n_cells": n_cells,
        })
        if log:
            log(f"{method}: R@1 {hits_cell[:, 0].mean():.3f} over {len(sel)} queries, "
                f"{len(sel) / busy:.1f} queries/s, single-call p50 {_pct(lat, 50):.1f} ms")
    return pd.DataFrame(recall_rows), pd.DataFrame(timing_rows)


def _share(method: str, batch) -> float:
    """This method's share of the batched stages' time (split evenly among the methods
    that read each stage), so queries/s is not flattered by work done up front."""
    return sum(seconds / len(batch.users[stage]) for stage, seconds in batch.seconds.items()
               if method in batch.users.get(stage, ()))


def _pct(x: np.ndarray, q: float) -> float:
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    return float(np.percentile(x, q)) if len(x) else float("nan")


def _time_parse(texts: Sequence[str], sel: Sequence[int], nlp) -> dict[int, float]:
    """Single-call parse time (what one ``gotpr locate`` pays) of queries ``sel``, in ms."""
    if nlp is None:
        return {}
    from gotpr.text.parse import parse_description

    out = {}
    for qi in sel:
        started = time.perf_counter()
        try:
            parse_description(texts[qi], nlp=nlp)
        except Exception:  # noqa: BLE001 - a failed parse still took its time
            pass
        out[int(qi)] = (time.perf_counter() - started) * 1000
    return out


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
