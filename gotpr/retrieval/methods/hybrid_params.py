"""``HybridParams``: the weights of the ``hybrid`` fusion, and the compass bonus that
``bm25_dir`` adds, read by the methods through the Retriever (``Retriever.hybrid``).

Apart from the method (:mod:`gotpr.retrieval.methods.hybrid`, which re-exports it) so
that what the methods read of the Retriever (:mod:`gotpr.retrieval.methods.pieces`) can
name it without importing a method.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from gotpr.retrieval.offsets import OffsetParams


@dataclass(frozen=True)
class HybridParams:
    """Weights of the hybrid fusion (chosen on training-region validation cells)."""

    vector_weight: float = 0.3  # z-scored candidate cosine, added to the z-scored match
    # z-scored joint-model logit added for the re-ranked head. 0 by default: on the
    # hand-written tune half it cost R@1 at every weight tried, while adding little on
    # generated tiers; ``rerank`` keeps the model as a method of its own.
    model_weight: float = 0.0
    lexical_weight: float = 0.3  # z-scored BM25 over node descriptors
    direction_weight: float = 1.0  # compass bonus per observer relation (``bm25_dir``)
    # ``vector_weight`` for a text that names no map object
    # (:class:`gotpr.retrieval.vocabulary.NameSpotter`); None: the same for every text.
    name_free_vector_weight: float | None = None
    #: The fusion's best cells scored from around their points, for a writer standing
    #: between cell points (:mod:`gotpr.retrieval.offsets`); ``rows`` 0: off.
    offsets: OffsetParams = field(default_factory=OffsetParams)
