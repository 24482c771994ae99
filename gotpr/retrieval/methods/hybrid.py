"""``hybrid`` (the default of ``gotpr locate``): ``match``, BM25 over every node
descriptor and ``candidates`` scores fused over all cells (z-scored, fixed weights;
:class:`HybridParams`). Optionally the top-n of the fusion re-ranked by the joint model
(``model_weight > 0``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from gotpr.retrieval.methods.base import (
    MODEL_TAIL_OFFSET,
    Call,
    Method,
    Ranking,
    vector_search,
    zscore,
)

if TYPE_CHECKING:
    from gotpr.retrieval.retriever import Retriever


@dataclass(frozen=True)
class HybridParams:
    """Weights of the hybrid fusion (chosen on training-region validation cells)."""

    vector_weight: float = 0.3  # z-scored candidate cosine, added to the z-scored match
    # z-scored joint-model logit added for the re-ranked head. 0 by default: on the
    # hand-written tune half it cost 3 to 6 points R@1 at any weight tried (0.3 to 1),
    # while adding at most 1 to 3 on generated tiers; ``rerank`` keeps it as a method.
    model_weight: float = 0.0
    lexical_weight: float = 0.3  # z-scored BM25 over node descriptors
    direction_weight: float = 1.0  # compass bonus per observer relation (``bm25_dir``)


class Hybrid(Method):
    """Match, BM25 over node descriptors and candidate cosines fused over all cells.

    With ``HybridParams.model_weight > 0`` the fusion's top-n is re-ranked by adding
    the weighted z-scored joint-model logit.
    """

    name = "hybrid"
    needs_model = True

    def rank(self, r: Retriever, call: Call) -> Ranking:
        rows, cos = vector_search(r, call)
        vec = np.zeros(len(r.city), np.float32)
        vec[rows] = cos
        structured = r.match(call.graph)
        call.lap("match")
        hp = r.hybrid
        coarse = zscore(structured) + hp.vector_weight * zscore(vec)
        if hp.lexical_weight:
            coarse = coarse + hp.lexical_weight * zscore(r.bm25_terms().scores(call.tokens()))
        best = float(structured.max())
        if not hp.model_weight:
            order = np.argsort(-coarse, kind="stable")
            call.lap("fuse")
            return Ranking(order, coarse[order], call.timings, best_match=best)
        cand = np.argsort(-coarse, kind="stable")[:call.top_n]
        model = r.model_scores(call.graph, cand)
        call.lap("rerank")
        final = coarse[cand] + hp.model_weight * zscore(model)
        order = np.argsort(-final, kind="stable")
        rest = np.argsort(-coarse, kind="stable")[call.top_n:]
        return Ranking(np.r_[cand[order], rest],
                       np.r_[final[order], coarse[rest] - MODEL_TAIL_OFFSET],
                       call.timings, pairs_scored=len(cand), best_match=best)
