"""``hybrid`` (the default of ``gotpr locate``): ``match``, BM25 over every node
descriptor and ``candidates`` scores fused over all cells (z-scored, fixed weights;
:class:`HybridParams`). Optionally the top-n of the fusion re-ranked by the joint model
(``model_weight > 0``). The fusion's best cells are scored again from a few positions
around their points (:mod:`gotpr.retrieval.offsets`, ``HybridParams.offsets``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from gotpr.retrieval.methods.base import MODEL_TAIL_OFFSET, Method, Ranking, zscore
from gotpr.retrieval.methods.hybrid_params import HybridParams
from gotpr.retrieval.offsets import raise_cells

if TYPE_CHECKING:
    from gotpr.retrieval.context import QueryContext
    from gotpr.retrieval.methods.pieces import Pieces

__all__ = ["Hybrid", "HybridParams"]


class Hybrid(Method):
    """Match, BM25 over node descriptors and candidate cosines fused over all cells.

    With ``HybridParams.model_weight > 0`` the fusion's top-n is re-ranked by adding
    the weighted z-scored joint-model logit.
    """

    name = "hybrid"
    needs_model = True
    uses_vectors = True
    uses_match = True

    def _fuse(self, r: Pieces, ctx: QueryContext) -> tuple[np.ndarray, np.ndarray]:
        """The fused score of every cell, and the structured match it started from."""
        rows, cos = r.vector_search(ctx)
        vec = np.zeros(len(r.city), np.float32)
        vec[rows] = cos
        structured = r.structured_match(ctx)
        ctx.lap("match")
        hp = r.hybrid
        weight = hp.vector_weight
        # the name check only runs when a name-free weight is set (off by default)
        if hp.name_free_vector_weight is not None and not r.names_an_object(ctx.graph):
            weight = hp.name_free_vector_weight
        coarse = zscore(structured) + weight * zscore(vec)
        if hp.lexical_weight:
            coarse = coarse + hp.lexical_weight * zscore(r.bm25_terms().scores(ctx.read_tokens))
        if hp.offsets.rows and ctx.objects:
            ctx.lap("fuse")  # the fusion so far; the offset stage is timed on its own
            coarse = self._offset(r, ctx, coarse, structured)
        return coarse, structured

    def _offset(self, r: Pieces, ctx: QueryContext, coarse: np.ndarray,
                structured: np.ndarray) -> np.ndarray:
        """``coarse`` with its best cells raised by how much better they fit seen from
        around their points (:func:`gotpr.retrieval.offsets.raise_cells`)."""
        credits = r.object_credits(ctx, r.params)
        out = raise_cells(coarse, structured, ctx.graph, r.city, credits[1:], r.params,
                          r.hybrid.offsets)
        ctx.lap("offsets")
        return out

    def head_rows(self, r: Pieces, ctx: QueryContext) -> np.ndarray | None:
        if not r.hybrid.model_weight:
            return None
        return np.argsort(-self._fuse(r, ctx)[0], kind="stable")[:ctx.top_n]

    def rank(self, r: Pieces, ctx: QueryContext) -> Ranking:
        coarse, structured = self._fuse(r, ctx)
        hp = r.hybrid
        best = float(structured.max())
        if not hp.model_weight:
            order = np.argsort(-coarse, kind="stable")
            ctx.lap("fuse")
            return Ranking(order, coarse[order], ctx.timings, best_match=best)
        cand = np.argsort(-coarse, kind="stable")[:ctx.top_n]
        model = r.head_scores(ctx, cand)
        ctx.lap("rerank")
        final = coarse[cand] + hp.model_weight * zscore(model)
        order = np.argsort(-final, kind="stable")
        rest = np.argsort(-coarse, kind="stable")[ctx.top_n:]
        return Ranking(np.r_[cand[order], rest],
                       np.r_[final[order], coarse[rest] - MODEL_TAIL_OFFSET],
                       ctx.timings, pairs_scored=len(cand), best_match=best)
