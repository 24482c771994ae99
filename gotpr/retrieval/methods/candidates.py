"""``candidates``: FAISS search with the self-only graph embedding of the query."""

from __future__ import annotations

from typing import TYPE_CHECKING

from gotpr.retrieval.methods.base import Method, Ranking

if TYPE_CHECKING:
    from gotpr.retrieval.context import QueryContext
    from gotpr.retrieval.methods.pieces import Pieces


class Candidates(Method):
    """FAISS search with the self-only embedding of the query."""

    name = "candidates"
    needs_model = True
    uses_vectors = True

    def rank(self, r: Pieces, ctx: QueryContext) -> Ranking:
        rows, cos = r.vector_search(ctx)
        return Ranking(rows, cos, ctx.timings)
