"""What every retrieval method shares: the ranking it returns, the base class, and the
small steps several methods take (sorting, z-scores, tail offsets)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from gotpr.retrieval.context import QueryContext

if TYPE_CHECKING:
    from gotpr.retrieval.methods.pieces import Pieces


@dataclass
class Ranking:
    """Every cell row, best first, with its score.

    ``context`` is the :class:`~gotpr.retrieval.context.QueryContext` the ranking was
    computed from, for callers that read more than the order (match scores, timings).
    """

    rows: np.ndarray
    scores: np.ndarray
    timings_ms: dict = field(default_factory=dict)
    pairs_scored: int = 0
    best_match: float | None = None  # the structured match score of the best cell, if computed
    context: QueryContext | None = field(default=None, repr=False)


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


class Method:
    """How one retrieval method scores a city's cells; one subclass per method.

    A method reads the shared pieces of a query through the Retriever
    (``r.vector_search(ctx)``, ``r.structured_match(ctx)``, ``r.head_scores(ctx, rows)``:
    :class:`~gotpr.retrieval.methods.pieces.Pieces`), which computes each on first use
    or finds it filled by ``Retriever.rank_batch``.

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
    uses_vectors, uses_match
        Whether it reads the vector search and the structured match: what
        ``rank_batch`` computes up front, in batches, for the methods it is given.
    uses_joint_model
        Whether it always scores pairs with the joint (torch) model, which
        ``rank_batch`` then loads before its timed stages.
    """

    name: str
    needs_model = False
    ranks_without_objects = False
    uses_vectors = False
    uses_match = False
    uses_joint_model = False

    def rank(self, r: Pieces, ctx: QueryContext) -> Ranking:
        raise NotImplementedError

    def head_rows(self, r: Pieces, ctx: QueryContext) -> np.ndarray | None:
        """The rows whose joint-model scores :meth:`rank` will ask for, or None when it
        asks for none; ``rank_batch`` scores the heads of many queries in one call."""
        return None


def sorted_ranking(scores: np.ndarray, ctx: QueryContext, **extra) -> Ranking:
    order = np.argsort(-scores, kind="stable")
    return Ranking(order, scores[order], ctx.timings, **extra)


def zscore(x: np.ndarray) -> np.ndarray:
    x = np.asarray(x, np.float32)
    sd = float(x.std())
    return (x - float(x.mean())) / (sd if sd > 1e-9 else 1.0)
