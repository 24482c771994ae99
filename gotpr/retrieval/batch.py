"""Filling many queries' contexts at once, for :meth:`Retriever.rank_batch`, and what
it returns (:class:`BatchRanking`).

Each stage computes, for every query that one of the batch's methods will rank, a
piece the per-query code would otherwise compute alone, and stores it in the query's
:class:`~gotpr.retrieval.context.QueryContext`; ranking then reads it from there.

``similarity``
    The label similarity of every distinct text label to the city's terms, in one call;
    each query gets its objects' rows. They equal the rows the query computes alone to
    float32 rounding: a matrix product of another shape may add in another order.
``match``
    The structured match of each query, once, shared by ``match``, ``hybrid``, ``ged``.
``embed_search``
    Query embeddings (the numpy query encoder graph by graph when the index exported
    one, as single queries are embedded; else the torch embedder in batches), then one
    index search for all of them (equal to single searches to float32 rounding).
``load_model``
    The joint model, loaded before the stages that use it (charged to no method).
``model_heads``
    The rows each query's method re-scores with the joint model (``Method.head_rows``),
    all pairs in one call of the Retriever's pair scorer: each query and each cell goes
    through the self module once, however many pairs it is in.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

import numpy as np

from gotpr.retrieval.context import QueryContext
from gotpr.retrieval.methods.pieces import Pieces

if TYPE_CHECKING:
    from gotpr.model.features import GraphBatchBuilder
    from gotpr.model.modules import GraphEmbedder
    from gotpr.model.query_encoder import QueryEncoder
    from gotpr.model.scoring import PairScorer
    from gotpr.retrieval.faiss_index import CellIndex
    from gotpr.retrieval.methods.base import Method, Ranking
    from gotpr.retrieval.milvus_index import MilvusCellIndex
    from gotpr.scene.graph import SceneGraph

#: Query vectors per index search call.
_SEARCH_CHUNK = 1024

#: A progress callback: ``(method, queries done, queries of this method)``.
Progress = Callable[[str, int, int], None]


class BatchPieces(Pieces, Protocol):
    """What the batched stages read of the Retriever, beyond what a method reads: the
    embedder, its node-feature builder, the index and the pair scorer."""

    query_encoder: QueryEncoder | None
    model: GraphEmbedder | None
    builder: GraphBatchBuilder | None
    index: CellIndex | MilvusCellIndex | None

    def embed_query(self, graph: SceneGraph) -> np.ndarray:
        """The query's self-only embedding, ``(1, dim)``."""

    def pair_scorer(self) -> PairScorer:
        """The joint model's pair scorer, which keeps the cells' model states."""


@dataclass
class BatchRanking:
    """What :meth:`Retriever.rank_batch` returns.

    Attributes
    ----------
    contexts
        One :class:`~gotpr.retrieval.context.QueryContext` per query, in order.
    rankings
        Per method, query index -> :class:`Ranking`.
    seconds
        Seconds of each batched stage (``similarity``, ``match``, ``embed_search``,
        ``load_model``, ``model_heads``) and of each method's ranking pass
        (``rank:<method>``).
    users
        Per batched stage, the methods that read it (to share its time among them).
    """

    contexts: list[QueryContext]
    rankings: dict[str, dict[int, Ranking]] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)
    users: dict[str, list[str]] = field(default_factory=dict)


def fill(r: BatchPieces, out: BatchRanking, methods: Sequence[Method],
         chosen: dict[str, list[int]], *, batch_size: int = 256,
         progress: Progress | None = None) -> None:
    """Fill the contexts of ``out`` that ``methods`` will rank (``chosen``: indices per
    method) with the pieces those methods read; record in ``out`` each stage's seconds
    and the methods that read it."""
    contexts = out.contexts

    def users(flag: str) -> tuple[list[str], list[QueryContext]]:
        names = [how.name for how in methods if getattr(how, flag)]
        wanted = sorted({qi for name in names for qi in chosen[name]})
        return names, [contexts[qi] for qi in wanted if contexts[qi].graph.n_nodes]

    names, matched = users("uses_match")
    if matched:
        started = time.perf_counter()
        _fill_similarity(r, matched)
        out.seconds["similarity"] = time.perf_counter() - started
        started = time.perf_counter()
        for ctx in matched:
            r.structured_match(ctx)
        out.seconds["match"] = time.perf_counter() - started
        out.users["similarity"] = out.users["match"] = names
    names, searched = users("uses_vectors")
    if searched:
        started = time.perf_counter()
        _fill_search(r, searched, batch_size)
        out.seconds["embed_search"] = time.perf_counter() - started
        out.users["embed_search"] = names
    if any(how.uses_joint_model for how in methods):
        # Loading the model (torch, the checkpoint) is no query's cost: its own stage,
        # read by no method, so it is charged to none.
        started = time.perf_counter()
        r.model  # noqa: B018 - the property loads it
        out.seconds["load_model"] = time.perf_counter() - started
    started = time.perf_counter()
    names = _fill_heads(r, contexts, methods, chosen, progress)
    if names:
        out.seconds["model_heads"] = time.perf_counter() - started
        out.users["model_heads"] = names


def _fill_similarity(r: BatchPieces, contexts: Sequence[QueryContext]) -> None:
    terms = r.city.terms
    if r.sim is None or len(terms) < 2:
        return
    labels = sorted({ctx.graph.labels[i] for ctx in contexts for i in ctx.objects})
    if not labels:
        return
    slot = {lab: i for i, lab in enumerate(labels)}
    matrix = np.asarray(r.sim(labels, terms))
    for ctx in contexts:
        objects = ctx.objects
        if objects:
            ctx.label_sim = matrix[[slot[ctx.graph.labels[i]] for i in objects]]


def embed_graphs(r: BatchPieces, graphs: Sequence[SceneGraph], batch_size: int) -> np.ndarray:
    """``(len(graphs), dim)`` query embeddings, as :meth:`Retriever.embed_query` gives
    them one by one when the index exported its numpy encoder; in torch batches else."""
    if r.query_encoder is not None:
        return np.concatenate([r.embed_query(g) for g in graphs])
    import torch

    model, builder = r.model, r.builder
    out = []
    with torch.inference_mode():
        model.eval()
        for s in range(0, len(graphs), batch_size):
            out.append(model.embed_single(builder.batch(list(graphs[s:s + batch_size]))).numpy())
    return np.concatenate(out)


def _fill_search(r: BatchPieces, contexts: Sequence[QueryContext], batch_size: int) -> None:
    todo = [ctx for ctx in contexts if ctx.search is None]
    if not todo:
        return
    vectors = embed_graphs(r, [ctx.graph for ctx in todo], batch_size)
    n = len(r.city)
    for s in range(0, len(todo), _SEARCH_CHUNK):
        chunk = vectors[s:s + _SEARCH_CHUNK]
        ids, cos = r.index.search(chunk, n)
        for j, ctx in enumerate(todo[s:s + _SEARCH_CHUNK]):
            ctx.embedding = chunk[j:j + 1]
            ctx.search = (r.city.row_of(ids[j]), cos[j])


def _fill_heads(r: BatchPieces, contexts: Sequence[QueryContext], methods: Sequence[Method],
                chosen: dict[str, list[int]], progress: Progress | None) -> list[str]:
    """Score every wanted head in one pair-scorer call; the methods that wanted one."""
    wanted: dict[tuple[int, bytes], tuple[int, np.ndarray]] = {}
    names = []
    for how in methods:
        for qi in chosen[how.name]:
            ctx = contexts[qi]
            if not ctx.graph.n_nodes:
                continue
            rows = how.head_rows(r, ctx)
            if rows is None:
                continue
            rows = np.asarray(rows, np.int64)
            if how.name not in names:
                names.append(how.name)
            if rows.tobytes() not in ctx.head_scores:
                wanted.setdefault((qi, rows.tobytes()), (qi, rows))
    if not wanted:
        return names
    builder = r.builder
    text_of: dict[int, int] = {}
    texts = []
    for qi, _ in wanted.values():
        if qi not in text_of:
            text_of[qi] = len(texts)
            texts.append(builder.encode(contexts[qi].graph))
    items = list(wanted.values())
    text_index = np.concatenate([np.full(len(rows), text_of[qi], np.int64) for qi, rows in items])
    rows = np.concatenate([rows for _, rows in items])
    report = (lambda done, total: progress("re-rank heads", done, total)) if progress else None
    scores = r.pair_scorer().score(texts, text_index, rows, progress=report)
    at = 0
    for qi, head in items:
        contexts[qi].head_scores[head.tobytes()] = scores[at:at + len(head)]
        at += len(head)
    return names
