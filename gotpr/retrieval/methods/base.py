"""What every retrieval method shares: the ranking it returns, the per-call state, the
base class, and the steps several methods take (vector search, sorting, z-scores)."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from gotpr.retrieval.bm25 import tokenize
from gotpr.scene.graph import SceneGraph

if TYPE_CHECKING:
    from gotpr.retrieval.retriever import Retriever


@dataclass
class Ranking:
    rows: np.ndarray
    scores: np.ndarray
    timings_ms: dict = field(default_factory=dict)
    pairs_scored: int = 0
    best_match: float | None = None  # the structured match score of the best cell, if computed


#: Cells outside a re-scored head get their coarse score minus an offset, so that the
#: scores column stays sorted with the ranks: the head's new scores live on another scale
#: than the tail's coarse ones. After GED the head holds GED similarities in [0, 1] and
#: the tail structured-match scores in [0, 1 + relation_weight]; minus 10 puts the whole
#: tail below the head and keeps its own order.
GED_TAIL_OFFSET = 10.0
#: After a joint-model re-rank the head holds model logits (or fused z-scores plus a
#: weighted model z-score) and the tail cosines in [-1, 1] (or fused z-scores): minus 100
#: is below any of them on a city's cells.
MODEL_TAIL_OFFSET = 100.0


class Call:
    """One :meth:`Retriever.rank` call: its inputs and the per-stage timings it records."""

    def __init__(self, graph: SceneGraph, top_n: int, text: str | None, ged_timeout_s: float):
        self.graph, self.top_n, self.text, self.ged_timeout_s = graph, top_n, text, ged_timeout_s
        self.timings: dict[str, float] = {}
        self._t0 = time.perf_counter()

    def lap(self, name: str) -> None:
        """Record the time since the previous lap (or the start) as stage ``name``."""
        now = time.perf_counter()
        self.timings[name] = (now - self._t0) * 1000
        self._t0 = now

    def tokens(self) -> list[str]:
        """BM25 tokens of the description (of the graph's object labels when no text)."""
        return tokenize(self.text if self.text is not None
                        else " ".join(self.graph.object_labels()))


class Method:
    """How one retrieval method scores a city's cells; one subclass per method.

    Attributes
    ----------
    name
        The name callers pass (``gotpr locate --method``), listed in
        :data:`gotpr.retrieval.methods.registry.METHODS`.
    needs_model
        Whether it needs the embedder (and the cell index).
    ranks_without_objects
        Whether it still ranks when the parse found no object (the lexical baselines
        read the text itself); otherwise such a query gets every cell at score 0.
    """

    name: str
    needs_model = False
    ranks_without_objects = False

    def rank(self, r: Retriever, call: Call) -> Ranking:
        raise NotImplementedError


def vector_search(r: Retriever, call: Call) -> tuple[np.ndarray, np.ndarray]:
    """Cell rows by the query's cosine to their vectors, best first, and those cosines."""
    q = r.embed_query(call.graph)
    call.lap("embed")
    ids, cos = r.index.search(q, len(r.city))
    rows = r.city.row_of(ids[0])
    call.lap("search")
    return rows, cos[0]


def sorted_ranking(scores: np.ndarray, call: Call, **extra) -> Ranking:
    order = np.argsort(-scores, kind="stable")
    return Ranking(order, scores[order], call.timings, **extra)


def zscore(x: np.ndarray) -> np.ndarray:
    x = np.asarray(x, np.float32)
    sd = float(x.std())
    return (x - float(x.mean())) / (sd if sd > 1e-9 else 1.0)
