"""``match``: structured label-and-relation matching (:mod:`gotpr.retrieval.match`), no learning."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from gotpr.retrieval.methods.base import Method, Ranking

if TYPE_CHECKING:
    from gotpr.retrieval.context import QueryContext
    from gotpr.retrieval.methods.pieces import Pieces


class Match(Method):
    """Structured label-and-relation matching, no learning."""

    name = "match"
    uses_match = True

    def rank(self, r: Pieces, ctx: QueryContext) -> Ranking:
        scores = r.structured_match(ctx)
        ctx.lap("match")
        order = np.argsort(-scores, kind="stable")
        return Ranking(order, scores[order], ctx.timings, best_match=float(scores[order[0]]))
