"""``QueryContext``: what one query's retrieval methods consume.

A context holds one parsed description and everything computed from it that more than
one method (or a later step, such as refining a position) reads: the text's BM25
tokens, the query embedding and the whole-city vector search, the label similarity rows
against the city's terms, the structured match scores, and the joint model's scores of
re-ranked heads. Every field past the inputs starts empty and is filled by the
:class:`~gotpr.retrieval.retriever.Retriever` on first use (``Retriever.rank``, one
query), or up front for many queries by batched calls (``Retriever.rank_batch``). The
methods read the fields through the Retriever, never compute them on their own, so a
query ranks through the same code whichever way its context was filled.

A context can be ranked by several methods; each call records its own stage timings.
Which map node each query object matched is asked of the Retriever for the few cells a
caller looks at (``Retriever.matched_nodes(ctx, rows)``), from the context's similarity
rows. New consumers add a field here and fill it in the Retriever, the one place that
knows how each piece is computed.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from gotpr.retrieval.bm25 import tokenize
from gotpr.scene.graph import SceneGraph


@dataclass(eq=False)
class QueryContext:
    """One query's inputs and the pieces its methods share.

    Attributes
    ----------
    graph
        The parsed description.
    text
        The description itself, for the lexical methods; None reads the graph's
        object labels instead.
    read_text
        The text as the parser read it (``ParseResult.text``), when the caller has it:
        ``hybrid``'s lexical part reads it, the keyword baselines read ``text`` as typed.
    top_n
        The head that ``rerank``, ``ged`` and the model part of ``hybrid`` re-score.
    ged_timeout_s
        Bound on each graph-edit-distance pair.
    embedding
        ``(1, dim)`` self-only embedding of the graph.
    search
        ``(rows, cosines)`` of the vector search over every cell, best first.
    label_sim
        ``(objects, city terms)`` label similarity of the graph's objects (its nodes
        but the observer, in order) to the city's terms: what the matcher reads.
    match
        Structured match score of every cell (row order).
    credits
        The label part of the structured match (:func:`gotpr.retrieval.match.
        object_credits`: objects, weights, credit per descriptor set), keyed by
        :func:`gotpr.retrieval.match.credit_key`; the refinement reads it again.
    head_scores
        Joint-model scores of re-scored heads, keyed by the head's rows (int64 bytes).
    timings
        Stage timings (ms) of the latest ranking call on this context.
    """

    graph: SceneGraph
    text: str | None = None
    read_text: str | None = None
    top_n: int = 10
    ged_timeout_s: float = 0.02
    embedding: np.ndarray | None = None
    search: tuple[np.ndarray, np.ndarray] | None = None
    label_sim: np.ndarray | None = None
    match: np.ndarray | None = None
    credits: dict[tuple, tuple] = field(default_factory=dict)
    head_scores: dict[bytes, np.ndarray] = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)
    _tokens: list[str] | None = field(default=None, repr=False)
    _t0: float = field(default=0.0, repr=False)

    @property
    def objects(self) -> list[int]:
        """Indices of the graph's nodes that are not the observer."""
        return [i for i in range(self.graph.n_nodes) if i != self.graph.observer]

    @property
    def tokens(self) -> list[str]:
        """BM25 tokens of the description (of the graph's object labels when no text)."""
        if self._tokens is None:
            self._tokens = tokenize(self.text if self.text is not None
                                    else " ".join(self.graph.object_labels()))
        return self._tokens

    @property
    def read_tokens(self) -> list[str]:
        """BM25 tokens of the text as the parser read it, else :attr:`tokens`."""
        return tokenize(self.read_text) if self.read_text is not None else self.tokens

    def start(self) -> dict[str, float]:
        """Begin a ranking call: a fresh timings dict (returned), the clock started."""
        self.timings = {}
        self._t0 = time.perf_counter()
        return self.timings

    def lap(self, name: str) -> None:
        """Record the time since the previous lap (or :meth:`start`) as stage ``name``,
        added to what the stage took before in this call (a stage timed in two parts)."""
        now = time.perf_counter()
        self.timings[name] = self.timings.get(name, 0.0) + (now - self._t0) * 1000
        self._t0 = now
