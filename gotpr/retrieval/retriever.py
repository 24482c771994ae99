"""``Retriever``: one city's graphs, label caches, embedder and index; ``rank`` and
``rank_batch``.

The Retriever loads a city and keeps its caches; it changes nothing process-wide (thread
pools are the entry points' choice: :mod:`gotpr.threads`). A query's shared pieces live
in a :class:`~gotpr.retrieval.context.QueryContext`: :meth:`Retriever.rank` fills one
context on first use, :meth:`Retriever.rank_batch` fills many with batched calls
(:mod:`gotpr.retrieval.batch`, which also holds the :class:`BatchRanking` it returns,
re-exported here) and then ranks each through the same per-query code. The methods are
looked up by name in :mod:`gotpr.retrieval.methods.registry` and read the Retriever
through the protocol :class:`~gotpr.retrieval.methods.pieces.Pieces`, so none imports
this module. Reading a built city's parts from the warehouse is the private
``_opening`` module.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from gotpr.errors import GotprError
from gotpr.labels.similarity import Similarity
from gotpr.retrieval import batch
from gotpr.retrieval._opening import open_parts
from gotpr.retrieval.batch import BatchRanking, Progress
from gotpr.retrieval.bm25 import BM25Index, tokenize
from gotpr.retrieval.context import QueryContext
from gotpr.retrieval.match import (
    MatchParams,
    credit_key,
    match_layout,
    match_scores,
    matched_nodes,
    object_credits,
)
from gotpr.retrieval.methods.base import Ranking
from gotpr.retrieval.methods.documents import cell_index, term_index
from gotpr.retrieval.methods.hybrid_params import HybridParams
from gotpr.retrieval.methods.registry import method_named
from gotpr.retrieval.vocabulary import NameSpotter
from gotpr.scene.citygraphs import CityGraphs
from gotpr.scene.graph import SceneGraph
from gotpr.store import warehouse

__all__ = ["BatchRanking", "Progress", "Retriever"]


class Retriever:
    """Everything needed to rank one city's cells for a text graph."""

    def __init__(self, city: CityGraphs, sim: Similarity | None, *, model=None, builder=None,
                 index=None, params: MatchParams | None = None,
                 hybrid: HybridParams | None = None, query_encoder=None, load_model=None):
        self.city = city
        self.sim = sim
        self._model = None
        self._load_model = load_model
        self.model = model
        # A numpy QueryEncoder embeds queries without torch; the joint model (re-rank
        # methods, cell vectors) still loads through ``load_model`` on first use.
        self.query_encoder = query_encoder
        self.builder = builder
        self.index = index
        self.params = params or MatchParams()
        self.hybrid = hybrid or HybridParams()
        self._bm25: BM25Index | None = None
        self._bm25_terms: BM25Index | None = None
        self._postings: dict[str, tuple[np.ndarray, np.ndarray]] | None = None
        self._term_tokens: list[list[str]] | None = None
        self._name_spotter: NameSpotter | None = None
        self._map_encoded = None
        self._map_graphs = None
        self._pair_scorer = None

    @property
    def model(self):
        """The torch embedder, loaded on first use when the retriever was opened lazily."""
        if self._model is None and self._load_model is not None:
            loader, self._load_model = self._load_model, None
            self.model = loader()
        return self._model

    @model.setter
    def model(self, value) -> None:
        self._model = value

    @property
    def has_model(self) -> bool:
        """Whether the embedder is here or loadable (without loading it)."""
        return self._model is not None or self._load_model is not None

    # ------------------------------------------------------------------ loading
    @classmethod
    def open(cls, city_name: str, root: Path | None = None, *, checkpoint: str | None = None,
             need_model: bool = True) -> Retriever:
        """Load a built city: graphs, label cache, model and index.

        Queries are embedded by the index's exported :class:`QueryEncoder` in numpy when
        the index has one and ``checkpoint`` names no other model; torch and the joint
        model then load only when a method needs them (``rerank``, ``rerank_all``).

        Raises
        ------
        NotBuiltError
            Naming the asset to materialize when a table or artifact is missing.
        """
        # One generation for every file below, kept until the city is opened again.
        with warehouse.pinned(city_name, root):
            return cls(**open_parts(city_name, root, checkpoint=checkpoint,
                                    need_model=need_model))

    def prepare(self) -> Retriever:
        """Build now what the first ``hybrid`` query would build lazily; returns self.

        The descriptor sets and their node lists of the structured match (its own
        scenes' layout and, with ``MatchParams.ring_m``, the ring layout), the node
        proximity credits, the BM25 index over node descriptors, and a first call
        through the embedder and the index (their first call allocates): paid at load,
        so that a one-off query costs what a warm one does. Still lazy: the
        ``bm25``/``bm25_dir`` indexes, and per text label its lexical row (the first
        time a label is seen).
        """
        for ring in (False, True) if self.params.ring_m is not None else (False,):
            layout, prox = match_layout(self.city, self.params, ring=ring)
            layout.combo_nodes(prox, len(self.city.term_combos()[0]))
        if self.hybrid.lexical_weight:
            self.bm25_terms()
        if self.hybrid.name_free_vector_weight is not None:
            self.names_an_object(SceneGraph(labels=[]))
        if self.index is not None and self.can_embed and self.city.terms:
            # A map term: its vector is in the label cache, so no sentence model loads.
            q = self.embed_query(SceneGraph(labels=[self.city.terms[0]]))
            self.index.search(q, len(self.city))
        return self

    # ------------------------------------------------------------------ pieces
    @property
    def map_graphs(self) -> list[SceneGraph]:
        """Every cell's model graph (built once; for bulk work such as the index)."""
        if self._map_graphs is None:
            self._map_graphs = self.city.graphs(with_terms=self._model_reads_terms)
        return self._map_graphs

    def map_graph(self, row: int) -> SceneGraph:
        if self._map_graphs is not None:
            return self._map_graphs[row]
        return self.city.graph(int(row), with_terms=self._model_reads_terms)

    @property
    def _model_reads_terms(self) -> bool:
        """Whether the model's node features read map terms (version 2); the other
        users of the map graphs (``ged``) read labels and edges only."""
        return self.builder is not None and self.builder.term_weight > 0

    def map_encoded(self, rows=None) -> list:
        """Encoded model graphs of ``rows`` (default all), cached: a one-off query encodes
        only its candidates instead of the whole city."""
        if self._map_encoded is None:
            self._map_encoded = {}
        rows = range(len(self.city)) if rows is None else rows
        out = []
        for r in rows:
            r = int(r)
            if r not in self._map_encoded:
                self._map_encoded[r] = self.builder.encode(self.map_graph(r))
            out.append(self._map_encoded[r])
        return out

    def names_an_object(self, graph: SceneGraph) -> bool:
        """Whether the text graph names one of the city's objects
        (:class:`~gotpr.retrieval.vocabulary.NameSpotter`, built on first use)."""
        if self._name_spotter is None:
            self._name_spotter = NameSpotter(self.city)
        return self._name_spotter(graph)

    def bm25(self) -> BM25Index:
        if self._bm25 is None:
            self._bm25 = cell_index(self.city)
        return self._bm25

    def bm25_terms(self) -> BM25Index:
        if self._bm25_terms is None:
            self._bm25_terms = term_index(self.city, self.term_tokens())
        return self._bm25_terms

    def term_tokens(self) -> list[list[str]]:
        """BM25 tokens of each of the city's terms (shared by the two lexical indexes)."""
        if self._term_tokens is None:
            self._term_tokens = [tokenize(t) for t in self.city.terms]
        return self._term_tokens

    def postings(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Token -> (cell rows, node columns) of the nodes whose descriptors hold it."""
        if self._postings is None:
            city = self.city
            per_token: dict[str, list[tuple[int, int]]] = {}
            term_tokens = [set(toks) for toks in self.term_tokens()]
            r, c, k = np.nonzero(city.term_idx >= 0)
            for row, col, t in zip(r.tolist(), c.tolist(), city.term_idx[r, c, k].tolist(),
                                   strict=True):
                for tok in term_tokens[t]:
                    per_token.setdefault(tok, []).append((row, col))
            self._postings = {tok: (np.array([p[0] for p in v]), np.array([p[1] for p in v]))
                              for tok, v in per_token.items()}
        return self._postings

    def direction_bonus(self, graph: SceneGraph) -> np.ndarray:
        """Per cell, the summed compass agreement of the query's observer relations.

        For "a bakery to my north": the best ``cos(bearing, north)`` (clipped at 0) over
        the cell's nodes sharing a word with "bakery". Lexical only: the baseline's bonus.
        """
        from gotpr.retrieval.match import UNIT, directed_relations

        out = np.zeros(len(self.city), np.float32)
        if graph.observer is None:
            return out
        postings = self.postings()
        for src, dst, rel in directed_relations(graph.edges):
            if rel == "near" or graph.observer not in (src, dst) or src == dst:
                continue
            obj = dst if src == graph.observer else src
            u = np.asarray(UNIT[rel] if isinstance(rel, str) else rel, np.float32)
            if src != obj:
                u = -u
            hits = [postings[t] for t in tokenize(graph.labels[obj]) if t in postings]
            if not hits:
                continue
            rows = np.concatenate([h[0] for h in hits])
            cols = np.concatenate([h[1] for h in hits])
            p = self.city.pos[rows, cols]
            cos = np.clip((p @ u) / np.maximum(np.linalg.norm(p, axis=1), 1e-6), 0.0, 1.0)
            best = np.zeros(len(self.city), np.float32)
            np.maximum.at(best, rows, cos)
            out += best
        return out

    @property
    def can_embed(self) -> bool:
        """Whether queries can be embedded (numpy encoder, or the embedder)."""
        return self.query_encoder is not None or self.has_model

    def _require_model(self, method: str) -> None:
        if not self.can_embed or self.index is None:
            raise GotprError(f"method {method!r} needs the embedder; open the retriever with it")

    def embed_query(self, graph: SceneGraph) -> np.ndarray:
        """The query's self-only embedding, ``(1, dim)``: numpy when the index exported its
        encoder (no torch import), else the torch embedder."""
        if self.query_encoder is not None:
            return self.query_encoder.embed_graph(self.builder, graph)
        import torch

        with torch.inference_mode():
            self._eval_mode()
            return self.model.embed_single(self.builder.batch([graph])).numpy()

    def _eval_mode(self) -> None:
        # eval() walks every submodule: a real share of embedding one query, so skip it.
        if self.model.training:
            self.model.eval()

    def cell_vectors(self, batch_size: int = 512) -> np.ndarray:
        """Self-only embeddings of every cell (the index contents)."""
        from gotpr.model.modules import embed_graphs

        return embed_graphs(self.model, self.builder, self.map_graphs, batch_size)

    def pair_scorer(self):
        """The joint model's :class:`gotpr.model.scoring.PairScorer`: it keeps the model
        states of every cell it has scored, so a cell is encoded once per session."""
        if self._pair_scorer is None:
            from gotpr.model.scoring import PairScorer

            self._pair_scorer = PairScorer(self.model, self.builder, self.map_encoded)
        return self._pair_scorer

    def model_scores(self, graph: SceneGraph, rows: np.ndarray) -> np.ndarray:
        """Joint-model logits of ``graph`` against the cells at ``rows``."""
        rows = np.asarray(rows, np.int64)
        return self.pair_scorer().score([self.builder.encode(graph)],
                                        np.zeros(len(rows), np.int64), rows)

    def match(self, graph: SceneGraph, rows=None) -> np.ndarray:
        return match_scores(graph, self.city, self.sim, rows, self.params)

    # ------------------------------------------------------------- a query's pieces
    # Each reads its field of the context, computing and storing it on first use.
    def query_embedding(self, ctx: QueryContext) -> np.ndarray:
        """``ctx.embedding``: the query's self-only embedding, ``(1, dim)``."""
        if ctx.embedding is None:
            ctx.embedding = self.embed_query(ctx.graph)
        return ctx.embedding

    def vector_search(self, ctx: QueryContext) -> tuple[np.ndarray, np.ndarray]:
        """``ctx.search``: cell rows by the query's cosine to their vectors, best first,
        and those cosines."""
        if ctx.search is None:
            q = self.query_embedding(ctx)
            ctx.lap("embed")
            ids, cos = self.index.search(q, len(self.city))
            ctx.search = (self.city.row_of(ids[0]), cos[0])
            ctx.lap("search")
        return ctx.search

    def structured_match(self, ctx: QueryContext) -> np.ndarray:
        """``ctx.match``: the structured match score of every cell (from ``ctx.label_sim``
        when it was filled)."""
        if ctx.match is None:
            credits = self.object_credits(ctx, self.params) if ctx.objects else None
            ctx.match = match_scores(ctx.graph, self.city, self.sim, None, self.params,
                                     label_sim=ctx.label_sim,
                                     credits=credits[1:] if credits else None)
        return ctx.match

    def object_credits(self, ctx: QueryContext, params: MatchParams) -> tuple:
        """``ctx.credits``: the query objects' weights and label credits per descriptor
        set under ``params`` (:func:`gotpr.retrieval.match.object_credits`), computed once
        per context for the match and the refinement both."""
        key = credit_key(params)
        if key not in ctx.credits:
            ctx.credits[key] = object_credits(ctx.graph, self.city, self.sim, params,
                                              label_sim=ctx.label_sim)
        return ctx.credits[key]

    def matched_nodes(self, ctx: QueryContext, rows) -> tuple[np.ndarray, np.ndarray]:
        """For the cells at ``rows`` (a few: the top of a ranking), which node each query
        object matched and its credit (:func:`gotpr.retrieval.match.matched_nodes`);
        the label similarity rows are kept in ``ctx.label_sim`` for the match."""
        objects = ctx.objects
        if ctx.label_sim is None and objects and self.sim is not None:
            ctx.label_sim = self.sim([ctx.graph.labels[i] for i in objects], self.city.terms)
        return matched_nodes(ctx.graph, self.city, self.sim, rows, self.params,
                             label_sim=ctx.label_sim)

    def head_scores(self, ctx: QueryContext, rows: np.ndarray) -> np.ndarray:
        """Joint-model logits of the query against the cells at ``rows`` (a re-scored
        head), kept in ``ctx.head_scores``."""
        rows = np.asarray(rows, np.int64)
        key = rows.tobytes()
        if key not in ctx.head_scores:
            ctx.head_scores[key] = self.model_scores(ctx.graph, rows)
        return ctx.head_scores[key]

    # ------------------------------------------------------------------ ranking
    def rank(self, graph: SceneGraph, method: str = "hybrid", *, top_n: int = 10,
             text: str | None = None, ged_timeout_s: float = 0.02,
             read_text: str | None = None) -> Ranking:
        """Rank every cell (best first) for ``graph`` with ``method``.

        ``method`` is one of :data:`gotpr.retrieval.methods.registry.METHODS`; ``top_n``
        is the head that ``rerank``, ``ged`` and the model part of ``hybrid``
        re-score; ``text`` is the description itself, for the lexical methods (default:
        the graph's object labels); ``ged_timeout_s`` bounds each GED pair.
        ``read_text`` is the text as the parser read it (``ParseResult.text``: shorthand
        expanded, names spelt as the map does); ``hybrid``'s lexical part reads it when
        given, while the keyword baselines keep reading ``text`` as typed. The
        ranking's ``context`` holds the pieces computed on the way.
        """
        ctx = QueryContext(graph, text=text, read_text=read_text, top_n=top_n,
                           ged_timeout_s=ged_timeout_s)
        return self.rank_context(ctx, method)

    def rank_context(self, ctx: QueryContext, method: str) -> Ranking:
        """Rank every cell for the query of ``ctx`` with ``method``, reading (and filling)
        the context's pieces."""
        how = method_named(method)
        if how.needs_model:
            self._require_model(method)
        timings = ctx.start()
        if ctx.graph.n_nodes == 0 and not how.ranks_without_objects:
            n = len(self.city)
            timings["empty"] = 0.0
            ranking = Ranking(np.arange(n), np.zeros(n, np.float32), timings)
        else:
            ranking = how.rank(self, ctx)
        ranking.context = ctx
        return ranking

    def rank_batch(self, graphs: Sequence[SceneGraph], methods: Sequence[str], *,
                   texts: Sequence[str | None] | None = None,
                   read_texts: Sequence[str | None] | None = None, top_n: int = 10,
                   ged_timeout_s: float = 0.02, subsets: Mapping[str, Sequence[int]] | None = None,
                   batch_size: int = 256, progress: Progress | None = None) -> BatchRanking:
        """Rank many queries with each of ``methods``: the pieces the methods share are
        computed up front in batches, then every query is ranked as :meth:`rank` would.

        Batched: the label similarity of every distinct text label to the city's terms
        in one call; query embeddings and one index search for all queries; the joint
        model on every query's re-scored head in one pair-scoring call. The structured
        match is computed once per query and shared by the methods that read it.

        Parameters
        ----------
        graphs, texts
            The parsed queries and their descriptions (None: the graphs' labels).
        read_texts
            The descriptions as the parser read them (see :meth:`rank`), or None.
        methods
            Methods to rank with.
        subsets
            Per method, the indices of the queries it ranks (default: all).
        batch_size
            Graphs per batched embedding call.
        progress
            Called with ``(method, done, total)`` as queries are ranked.

        Returns
        -------
        BatchRanking
            The contexts, per method the ranking of each query it ranked, and the
            seconds each batched stage and each method took.
        """
        texts = list(texts) if texts is not None else [None] * len(graphs)
        read_texts = list(read_texts) if read_texts is not None else [None] * len(graphs)
        contexts = [QueryContext(g, text=t, read_text=rt, top_n=top_n,
                                 ged_timeout_s=ged_timeout_s)
                    for g, t, rt in zip(graphs, texts, read_texts, strict=True)]
        hows = [method_named(m) for m in methods]
        for how in hows:
            if how.needs_model:
                self._require_model(how.name)
        chosen = {how.name: list(subsets[how.name]) if subsets and how.name in subsets
                  else list(range(len(contexts))) for how in hows}
        out = BatchRanking(contexts)
        batch.fill(self, out, hows, chosen, batch_size=batch_size, progress=progress)
        for how in hows:
            started = time.perf_counter()
            done: dict[int, Ranking] = {}
            for n, qi in enumerate(chosen[how.name]):
                done[qi] = self.rank_context(contexts[qi], how.name)
                if progress and ((n + 1) % 25 == 0 or n + 1 == len(chosen[how.name])):
                    progress(how.name, n + 1, len(chosen[how.name]))
            out.rankings[how.name] = done
            out.seconds[f"rank:{how.name}"] = time.perf_counter() - started
        return out
