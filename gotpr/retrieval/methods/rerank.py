"""``rerank``: the ``candidates`` top-n (10, as the paper) re-scored by the joint model."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from gotpr.retrieval.methods.base import MODEL_TAIL_OFFSET, Method, Ranking

if TYPE_CHECKING:
    from gotpr.retrieval.context import QueryContext
    from gotpr.retrieval.methods.pieces import Pieces


class Rerank(Method):
    """``candidates`` top-n re-scored by the joint model; the rest keep their cosine order."""

    name = "rerank"
    needs_model = True
    uses_vectors = True
    uses_joint_model = True

    def head_rows(self, r: Pieces, ctx: QueryContext) -> np.ndarray:
        return r.vector_search(ctx)[0][:ctx.top_n]

    def rank(self, r: Pieces, ctx: QueryContext) -> Ranking:
        rows, cos = r.vector_search(ctx)
        head = rows[:ctx.top_n]
        scores = r.head_scores(ctx, head)
        ctx.lap("rerank")
        order = np.argsort(-scores, kind="stable")
        return Ranking(np.r_[head[order], rows[ctx.top_n:]],
                       np.r_[scores[order], cos[ctx.top_n:] - MODEL_TAIL_OFFSET],
                       ctx.timings, pairs_scored=len(head))
