"""``bm25``: Okapi BM25 over each cell's names and tag values, the keyword baseline."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from gotpr.retrieval.methods.base import Method, Ranking, sorted_ranking

if TYPE_CHECKING:
    from gotpr.retrieval.context import QueryContext
    from gotpr.retrieval.methods.pieces import Pieces


class Bm25(Method):
    """Okapi BM25 over each cell's names and tag values: the keyword baseline."""

    name = "bm25"
    ranks_without_objects = True

    def scores(self, r: Pieces, ctx: QueryContext) -> np.ndarray:
        return r.bm25().scores(ctx.tokens)

    def rank(self, r: Pieces, ctx: QueryContext) -> Ranking:
        scores = self.scores(r, ctx)
        ctx.lap(self.name)
        return sorted_ranking(scores, ctx)
