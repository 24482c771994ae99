"""``rerank``: the ``candidates`` top-n (10, as the paper) re-scored by the joint model."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from gotpr.retrieval.methods.base import (
    MODEL_TAIL_OFFSET,
    Call,
    Method,
    Ranking,
    vector_search,
)

if TYPE_CHECKING:
    from gotpr.retrieval.retriever import Retriever


class Rerank(Method):
    """``candidates`` top-n re-scored by the joint model; the rest keep their cosine order."""

    name = "rerank"
    needs_model = True

    def rank(self, r: Retriever, call: Call) -> Ranking:
        rows, cos = vector_search(r, call)
        head = rows[:call.top_n]
        scores = r.model_scores(call.graph, head)
        call.lap("rerank")
        order = np.argsort(-scores, kind="stable")
        return Ranking(np.r_[head[order], rows[call.top_n:]],
                       np.r_[scores[order], cos[call.top_n:] - MODEL_TAIL_OFFSET],
                       call.timings, pairs_scored=len(head))
