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

Speed. Ranking goes through ``Retriever.rank`` query by query, so recall is
exactly what ``gotpr locate`` would answer, but the pieces that do not depend
on the method are computed once for all queries and handed to ``rank`` from a
cache (:class:`BatchedPieces`): query embeddings in one batched forward pass,
one batched FAISS search, label similarities of every distinct text label in
one call, one structured match per query shared by ``match``, ``hybrid`` and
``ged``, and the joint-model pairs of all queries' re-rank heads scored in one
call of the Retriever's :class:`gotpr.model.scoring.PairScorer` (each query and
each cell through the self module once, however many pairs it is in). A piece
the cache does not hold falls back to the Retriever's own code, so a change
inside the Retriever can cost speed, never correctness.

Latency is therefore measured separately, on a seeded sample of single
uncached ``rank`` calls (what one warm query costs), and throughput
(``queries_per_s``) from the batched run (what evaluating many costs).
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


class BatchedPieces:
    """Method-independent pieces of ``Retriever.rank``, computed once for many queries.

    Used as a context manager: while active, the Retriever's ``sim``,
    ``embed_query``, ``index``, ``match`` and ``model_scores`` answer from the
    caches filled by :meth:`prepare` and :meth:`prepare_model_heads`, and fall
    back to the originals for anything not cached (another graph, other rows).
    The originals are restored on exit. The caches are filled by calling the
    Retriever's own pieces, so the ranking logic stays the Retriever's.

    Parameters
    ----------
    retriever
        An open :class:`gotpr.retrieval.retriever.Retriever`.
    graphs
        The query graphs, in query order.
    batch_size
        Graphs per batched model call.
    """

    PIECES = ("sim", "embed_query", "index", "match", "model_scores")

    def __init__(self, retriever, graphs: Sequence[SceneGraph], batch_size: int = 256):
        self.r = retriever
        self.graphs = list(graphs)
        self.batch_size = batch_size
        self.orig = {name: getattr(retriever, name) for name in self.PIECES}
        self._emb: dict[int, np.ndarray] = {}
        self._search: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}
        self._match: dict[int, np.ndarray] = {}
        # id(map label list) -> (the list, text label -> row, similarity matrix)
        self._sim_cache: dict[int, tuple[Sequence[str], dict[str, int], np.ndarray]] = {}
        self._sim_seen: dict[int, int] = {}
        self._heads: dict[tuple[int, bytes], np.ndarray] = {}
        self._stack: list[dict] = []
        #: Seconds spent filling each cache (charged to the methods that use it).
        self.seconds: dict[str, float] = {}

    # ------------------------------------------------------------------ filling
    def prepare(self, *, model: bool, match: bool) -> BatchedPieces:
        """Fill the caches: label similarities and matches (``match``), query
        embeddings and their searches (``model``)."""
        if match:
            started = time.perf_counter()
            with self._patched(only=("sim",)):
                for g in self.graphs:
                    if g.n_nodes:
                        self._match[id(g)] = np.asarray(self.orig["match"](g))
            self.seconds["match"] = time.perf_counter() - started
        if model and self.r.model is not None:
            started = time.perf_counter()
            self._prepare_embeddings()
            self.seconds["embed_search"] = time.perf_counter() - started
        return self

    def _text_labels(self) -> list[str]:
        return sorted({lab for g in self.graphs for i, lab in enumerate(g.labels)
                       if i != g.observer})

    def _prepare_embeddings(self) -> None:
        import torch

        todo = [g for g in self.graphs if g.n_nodes]
        model, builder = self.r.model, self.r.builder
        with torch.inference_mode():
            model.eval()
            for s in range(0, len(todo), self.batch_size):
                chunk = todo[s:s + self.batch_size]
                vecs = model.embed_single(builder.batch(chunk)).numpy()
                for g, v in zip(chunk, vecs, strict=True):
                    self._emb[id(g)] = v[None, :]
        keys = list(self._emb)
        n = len(self.r.city)
        for s in range(0, len(keys), 1024):
            chunk = keys[s:s + 1024]
            ids, scores = self.orig["index"].search(np.concatenate([self._emb[k] for k in chunk]),
                                                    n)
            for j, k in enumerate(chunk):
                self._search[self._emb[k].tobytes()] = (ids[j:j + 1], scores[j:j + 1])

    def prepare_model_heads(self, methods: Sequence[str], top_n: int = 10,
                            progress: Progress | None = None) -> None:
        """Score the joint model on every query's re-rank head, in large batches.

        A first pass runs ``rank`` with a recording stand-in for ``model_scores``
        (everything before the re-rank is cached, so it is cheap) to learn which
        rows each query re-ranks; the pairs are then scored many queries at a time.
        """
        import torch

        wanted: dict[tuple[int, bytes], tuple[SceneGraph, np.ndarray]] = {}

        def record(graph, rows):
            rows = np.asarray(rows, np.int64)
            wanted.setdefault((id(graph), rows.tobytes()), (graph, rows))
            return np.zeros(len(rows), np.float32)

        started = time.perf_counter()
        with self._patched(model_scores=record):
            for method in methods:
                for g in self.graphs:
                    if g.n_nodes:
                        self.r.rank(g, method, top_n=top_n)
        items = list(wanted.items())
        # One thread: on this 2-core machine shared with other work, two threads scored
        # 1.3x faster when the other core was idle and up to 40x slower when it was not
        # (bench/bench_pairs.py); the Retriever's queries run on one thread too.
        threads = torch.get_num_threads()
        torch.set_num_threads(1)
        try:
            self._score_heads(items, progress)
        finally:
            torch.set_num_threads(threads)
        self.seconds["model_heads"] = time.perf_counter() - started

    def _score_heads(self, items, progress: Progress | None) -> None:
        # One call of the Retriever's pair scorer for every pair: each query graph and
        # each cell runs through the self module once, however many pairs it is in.
        builder = self.r.builder
        text_of: dict[int, int] = {}
        texts = []
        for _, (g, _) in items:
            if id(g) not in text_of:
                text_of[id(g)] = len(texts)
                texts.append(builder.encode(g))
        text_index = np.concatenate([np.full(len(r), text_of[id(g)], np.int64)
                                     for _, (g, r) in items] or [np.zeros(0, np.int64)])
        rows = np.concatenate([r for _, (_, r) in items] or [np.zeros(0, np.int64)])
        report = (lambda done, total: progress("re-rank heads", done, total)) if progress \
            else None
        out = self.r.pair_scorer().score(texts, text_index, rows, progress=report)
        at = 0
        for key, (_, r) in items:
            self._heads[key] = out[at:at + len(r)]
            at += len(r)

    # ------------------------------------------------------------------ serving
    def _sim(self, text_labels, map_labels):
        # The matcher compares every query with one fixed list (the city's labels or
        # terms): from its second use, the rows of every distinct text label against
        # that list come from one call. Rows of the matrix are independent, so each
        # query gets exactly the rows it would have computed alone.
        key = id(map_labels)
        entry = self._sim_cache.get(key)
        if entry is None:
            self._sim_seen[key] = self._sim_seen.get(key, 0) + 1
            if self._sim_seen[key] >= 2 and len(map_labels) > 1:
                labels = self._text_labels()
                entry = (map_labels, {lab: i for i, lab in enumerate(labels)},
                         np.asarray(self.orig["sim"](labels, map_labels)))
                self._sim_cache[key] = entry
        if entry is not None and entry[0] is map_labels:
            rows = entry[1]
            if all(lab in rows for lab in text_labels):
                return entry[2][[rows[lab] for lab in text_labels]]
        return self.orig["sim"](text_labels, map_labels)

    def _embed(self, graph):
        hit = self._emb.get(id(graph))
        return hit if hit is not None else self.orig["embed_query"](graph)

    def _match_fn(self, graph, rows=None):
        hit = self._match.get(id(graph)) if rows is None else None
        return hit if hit is not None else self.orig["match"](graph, rows)

    def _model_scores(self, graph, rows):
        hit = self._heads.get((id(graph), np.asarray(rows, np.int64).tobytes()))
        return hit if hit is not None else self.orig["model_scores"](graph, rows)

    def _patched(self, only: Sequence[str] = PIECES, **override):
        return _Patch(self, only, override)

    def __enter__(self) -> BatchedPieces:
        self._stack.append(_Patch(self, self.PIECES, {}))
        self._stack[-1].__enter__()
        return self

    def __exit__(self, *exc) -> None:
        self._stack.pop().__exit__(*exc)


class _Patch:
    """Swap some of the Retriever's pieces for cached ones; restore them on exit."""

    def __init__(self, pieces: BatchedPieces, names: Sequence[str], override: dict):
        self.p, self.names, self.override = pieces, tuple(names), override

    def __enter__(self):
        p, r = self.p, self.p.r
        self.before = {name: r.__dict__.get(name, _MISSING) for name in self.names}
        served = {"sim": _CachedSim(p) if p.orig["sim"] is not None else None,
                  "embed_query": p._embed, "match": p._match_fn,
                  "model_scores": p._model_scores,
                  "index": _CachedIndex(p) if p.orig["index"] is not None else None}
        for name in self.names:
            # Instance attributes shadow the class's methods, so rank() calls these.
            r.__dict__[name] = self.override.get(name, served[name])
        return self

    def __exit__(self, *exc):
        r = self.p.r
        for name, value in self.before.items():
            if value is _MISSING:
                r.__dict__.pop(name, None)
            else:
                r.__dict__[name] = value


_MISSING = object()


class _CachedSim:
    """The Retriever's label similarity, answering city-label rows from one matrix."""

    def __init__(self, pieces: BatchedPieces):
        self.p = pieces

    def __getattr__(self, name):  # vectors, map labels: whatever else callers read
        return getattr(self.p.orig["sim"], name)

    def __call__(self, text_labels, map_labels):
        return self.p._sim(text_labels, map_labels)


class _CachedIndex:
    """The cell index, answering whole-city searches of cached query vectors."""

    def __init__(self, pieces: BatchedPieces):
        self.p = pieces

    def __getattr__(self, name):
        return getattr(self.p.orig["index"], name)

    def search(self, queries, k):
        q = np.asarray(queries)
        if q.ndim == 2 and len(q) == 1 and k == len(self.p.r.city):
            hit = self.p._search.get(q.tobytes())
            if hit is not None:
                return hit
        return self.p.orig["index"].search(queries, k)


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
        Serve method-independent pieces from :class:`BatchedPieces` (default);
        False ranks every query from scratch (the reference for tests).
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
    from gotpr.retrieval.methods.registry import MODEL_METHODS

    city = retriever.city
    n_cells = len(city)
    max_k = max(KS)
    queries = queries.reset_index(drop=True)
    truth_row = city.row_of(queries["cell_id"].to_numpy())
    qgraphs = [graphs.get(q, SceneGraph(labels=[])) for q in queries["query_id"]]
    texts = queries["text"].tolist()
    lat_q_deg, lon_q_deg = queries["lat"].to_numpy(float), queries["lon"].to_numpy(float)
    selections = {m: _seeded(len(queries), (max_queries or {}).get(m)) for m in methods}

    # Per method, a seeded part of its queries is ranked as single uncached calls (timed:
    # the latency columns); the rest are served from the batched pieces. Both paths rank
    # alike, so every query counts for recall and no query is ranked twice.
    timed = {m: set(selections[m][_seeded(len(selections[m]), latency_queries, seed=1)]
                    .tolist()) for m in methods}
    parse_ms = _time_parse(texts, sorted(set().union(*timed.values())) if timed else [], nlp)

    shared_s: dict[str, float] = {}
    heads: list[str] = []
    pieces = None
    if batched:
        pieces = BatchedPieces(retriever, qgraphs)
        uses_match = any(m in ("match", "hybrid", "ged") for m in methods)
        uses_model = any(m in MODEL_METHODS for m in methods) and retriever.model is not None
        pieces.prepare(model=uses_model, match=uses_match)
        with pieces:
            # hybrid re-ranks its head only with a model weight (0 by default): otherwise
            # its recording pass would rank every query once more for no pair.
            heads = [m for m in methods
                     if m == "rerank" or (m == "hybrid" and retriever.hybrid.model_weight)]
            if heads and retriever.model is not None:
                pieces.prepare_model_heads(heads, top_n, progress)
        shared_s = dict(pieces.seconds)

    recall_rows, timing_rows = [], []
    for method in methods:
        sel = selections[method]
        hits_cell = np.zeros((len(sel), len(KS)), bool)
        hits_near = np.zeros((len(sel), len(KS)), bool)
        lat_ms, lat_q, pairs, pair_s = [], [], 0, 0.0
        if timed[method]:  # one untimed call: first-use costs are not what a warm query pays
            q0 = min(timed[method])
            retriever.rank(qgraphs[q0], method, top_n=top_n, text=texts[q0])
        busy = 0.0
        ctx = pieces if pieces is not None else _Null()
        for n, qi in enumerate(sel):
            started = time.perf_counter()
            if qi in timed[method]:
                ranking = retriever.rank(qgraphs[qi], method, top_n=top_n, text=texts[qi])
                elapsed = time.perf_counter() - started
                lat_ms.append(elapsed * 1000)
                lat_q.append(int(qi))
                if ranking.pairs_scored:
                    pairs += ranking.pairs_scored
                    pair_s += elapsed
            else:
                with ctx:
                    ranking = retriever.rank(qgraphs[qi], method, top_n=top_n, text=texts[qi])
            busy += time.perf_counter() - started
            top = ranking.rows[:max_k]
            dist = haversine_m(lat_q_deg[qi], lon_q_deg[qi], city.lat[top], city.lon[top])
            hits_cell[n] = [truth_row[qi] in top[:k] for k in KS]
            hits_near[n] = [bool((dist[:k] <= _WITHIN_M).any()) for k in KS]
            if progress and ((n + 1) % 25 == 0 or n + 1 == len(sel)):
                progress(method, n + 1, len(sel))
        busy += _share(method, methods, shared_s, heads)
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


class _Null:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return None


def _share(method: str, methods: Sequence[str], shared_s: dict[str, float],
           heads: Sequence[str]) -> float:
    """This method's share of the batched pieces' time (split evenly among their users;
    ``heads``: the methods whose re-rank heads were scored up front), so queries/s is
    not flattered by work done up front."""
    from gotpr.retrieval.methods.registry import MODEL_METHODS

    users = {
        "match": [m for m in methods if m in ("match", "hybrid", "ged")],
        "embed_search": [m for m in methods if m in MODEL_METHODS],
        "model_heads": list(heads),
    }
    return sum(s / len(users[k]) for k, s in shared_s.items()
               if k in users and method in users[k])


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
