"""``rerank_all``: the joint (cross-attention) model scores the query against every cell."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from gotpr.retrieval.methods.base import Call, Method, Ranking, sorted_ranking

if TYPE_CHECKING:
    from gotpr.retrieval.retriever import Retriever


class RerankAll(Method):
    """The joint model scores the query against every cell."""

    name = "rerank_all"
    needs_model = True

    def rank(self, r: Retriever, call: Call) -> Ranking:
        r.embed_query(call.graph)  # timed like the other model methods' embedding stage
        call.lap("embed")
        n = len(r.city)
        scores = r.model_scores(call.graph, np.arange(n))
        call.lap("rerank")
        return sorted_ranking(scores, call, pairs_scored=n)
