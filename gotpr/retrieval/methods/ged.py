"""``ged``: graph edit distance (networkx, per-pair timeout) over the ``match`` top-n
candidates; GED over every cell is far too slow to be a method.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from gotpr.retrieval.methods.base import GED_TAIL_OFFSET, Method, Ranking

if TYPE_CHECKING:
    from gotpr.retrieval.context import QueryContext
    from gotpr.retrieval.methods.pieces import Pieces


class Ged(Method):
    """Graph edit distance over the ``match`` top-n; the rest keep their match order."""

    name = "ged"
    uses_match = True

    def rank(self, r: Pieces, ctx: QueryContext) -> Ranking:
        from gotpr.retrieval.ged import ged_score

        coarse = r.structured_match(ctx)
        ctx.lap("match")
        cand = np.argsort(-coarse, kind="stable")[:ctx.top_n]
        ged = np.array([ged_score(ctx.graph, r.map_graph(row), r.sim,
                                  timeout_s=ctx.ged_timeout_s) for row in cand], np.float32)
        ctx.lap("ged")
        order = cand[np.argsort(-ged, kind="stable")]
        rest = np.setdiff1d(np.argsort(-coarse, kind="stable"), cand, assume_unique=True)
        rest = rest[np.argsort(-coarse[rest], kind="stable")]
        return Ranking(np.r_[order, rest],
                       np.r_[np.sort(ged)[::-1], coarse[rest] - GED_TAIL_OFFSET],
                       ctx.timings, pairs_scored=len(cand))
