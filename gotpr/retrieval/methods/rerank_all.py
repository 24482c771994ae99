"""``rerank_all``: the joint (cross-attention) model scores the query against every cell."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from gotpr.retrieval.methods.base import Method, Ranking, sorted_ranking

if TYPE_CHECKING:
    from gotpr.retrieval.context import QueryContext
    from gotpr.retrieval.methods.pieces import Pieces


class RerankAll(Method):
    """The joint model scores the query against every cell."""

    name = "rerank_all"
    needs_model = True
    uses_joint_model = True

    def rank(self, r: Pieces, ctx: QueryContext) -> Ranking:
        r.query_embedding(ctx)  # timed like the other model methods' embedding stage
        ctx.lap("embed")
        n = len(r.city)
        scores = r.model_scores(ctx.graph, np.arange(n))
        ctx.lap("rerank")
        return sorted_ranking(scores, ctx, pairs_scored=n)
