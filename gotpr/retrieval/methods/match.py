"""``match``: structured label-and-relation matching (:mod:`gotpr.retrieval.match`), no learning."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from gotpr.retrieval.methods.base import Call, Method, Ranking

if TYPE_CHECKING:
    from gotpr.retrieval.retriever import Retriever


class Match(Method):
    """Structured label-and-relation matching, no learning."""

    name = "match"

    def rank(self, r: Retriever, call: Call) -> Ranking:
        scores = r.match(call.graph)
        call.lap("match")
        order = np.argsort(-scores, kind="stable")
        return Ranking(order, scores[order], call.timings, best_match=float(scores[order[0]]))
