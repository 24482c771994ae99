"""``bm25_dir``: ``bm25`` plus a compass bonus. A query object stated in a direction
from the observer earns credit where a node sharing one of its words lies that way:
the fair keyword baseline for descriptions that give directions.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from gotpr.retrieval.methods.base import zscore
from gotpr.retrieval.methods.bm25 import Bm25

if TYPE_CHECKING:
    from gotpr.retrieval.context import QueryContext
    from gotpr.retrieval.methods.pieces import Pieces


class Bm25Dir(Bm25):
    """``bm25`` plus a compass bonus for query objects stated in a direction."""

    name = "bm25_dir"

    def scores(self, r: Pieces, ctx: QueryContext) -> np.ndarray:
        return zscore(super().scores(r, ctx)) + \
            r.hybrid.direction_weight * r.direction_bonus(ctx.graph)
