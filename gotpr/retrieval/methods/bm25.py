"""``bm25``: Okapi BM25 over each cell's names and tag values, the keyword baseline."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from gotpr.retrieval.methods.base import Call, Method, Ranking, sorted_ranking

if TYPE_CHECKING:
    from gotpr.retrieval.retriever import Retriever


class Bm25(Method):
    """Okapi BM25 over each cell's names and tag values: the keyword baseline."""

    name = "bm25"
    ranks_without_objects = True

    def scores(self, r: Retriever, call: Call) -> np.ndarray:
        return r.bm25().scores(call.tokens())

    def rank(self, r: Retriever, call: Call) -> Ranking:
        scores = self.scores(r, call)
        call.lap(self.name)
        return sorted_ranking(scores, call)
