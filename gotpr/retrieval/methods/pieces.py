"""``Pieces``: the Retriever as the retrieval methods see it.

A method ranks a city's cells from pieces of one query (its vector search, structured
match, joint-model head scores, ...) that the
:class:`~gotpr.retrieval.retriever.Retriever` computes on first use and keeps in the
query's :class:`~gotpr.retrieval.context.QueryContext`. This protocol names what a
method reads, so the methods stand below the Retriever, which picks them by name from
the registry (:mod:`gotpr.retrieval.methods.registry`) and passes itself in.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

if TYPE_CHECKING:
    import numpy as np

    from gotpr.labels.similarity import Similarity
    from gotpr.retrieval.bm25 import BM25Index
    from gotpr.retrieval.context import QueryContext
    from gotpr.retrieval.match import MatchParams
    from gotpr.retrieval.methods.hybrid_params import HybridParams
    from gotpr.scene.citygraphs import CityGraphs
    from gotpr.scene.graph import SceneGraph


class Pieces(Protocol):
    """What a retrieval method reads through the Retriever.

    Attributes
    ----------
    city
        The city's graphs (cell rows, terms, node positions).
    sim
        The city's label similarity, or None.
    params, hybrid
        The structured match's parameters and the hybrid fusion's weights.
    """

    city: CityGraphs
    sim: Similarity | None
    params: MatchParams
    hybrid: HybridParams

    def query_embedding(self, ctx: QueryContext) -> np.ndarray:
        """The query's self-only embedding, ``(1, dim)``."""

    def vector_search(self, ctx: QueryContext) -> tuple[np.ndarray, np.ndarray]:
        """Cell rows by the query's cosine to their vectors, best first, and the cosines."""

    def structured_match(self, ctx: QueryContext) -> np.ndarray:
        """The structured match score of every cell."""

    def object_credits(self, ctx: QueryContext, params: MatchParams) -> tuple:
        """The query objects' weights and label credits per descriptor set."""

    def head_scores(self, ctx: QueryContext, rows: np.ndarray) -> np.ndarray:
        """Joint-model logits of the query against the cells at ``rows``."""

    def model_scores(self, graph: SceneGraph, rows: np.ndarray) -> np.ndarray:
        """Joint-model logits of ``graph`` against the cells at ``rows``."""

    def map_graph(self, row: int) -> SceneGraph:
        """The model graph of the cell at ``row``."""

    def bm25(self) -> BM25Index:
        """BM25 over each cell's names and tag values."""

    def bm25_terms(self) -> BM25Index:
        """BM25 over every descriptor of each cell's nodes."""

    def direction_bonus(self, graph: SceneGraph) -> np.ndarray:
        """Per cell, the summed compass agreement of the query's observer relations."""

    def names_an_object(self, graph: SceneGraph) -> bool:
        """Whether the text graph names one of the city's objects."""
