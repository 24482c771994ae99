"""``candidates``: FAISS search with the self-only graph embedding of the query."""

from __future__ import annotations

from typing import TYPE_CHECKING

from gotpr.retrieval.methods.base import Call, Method, Ranking, vector_search

if TYPE_CHECKING:
    from gotpr.retrieval.retriever import Retriever


class Candidates(Method):
    """FAISS search with the self-only embedding of the query."""

    name = "candidates"
    needs_model = True

    def rank(self, r: Retriever, call: Call) -> Ranking:
        rows, cos = vector_search(r, call)
        return Ranking(rows, cos, call.timings)
