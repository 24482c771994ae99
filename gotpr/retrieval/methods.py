"""Retrieval methods over one city's cells, side by side.

Methods (all return cell rows ranked best first, with scores):

``candidates``
    FAISS vector search with the self-only graph embedding of the query.
``rerank_all``
    The joint (cross-attention) model scores the query against every cell.
``rerank``
    ``candidates`` top-n (10, as the paper) re-ranked by the joint model.
``match``
    Structured label-and-relation matching (:mod:`gotpr.retrieval.match`), no learning.
``hybrid`` (the default of ``gotpr locate``)
    ``match``, BM25 over every node descriptor and ``candidates`` scores fused over
    all cells (z-scored, fixed weights; :class:`HybridParams`). Optionally the top-n
    of the fusion re-ranked by the joint model (``model_weight > 0``).
``ged``
    Graph edit distance (networkx, per-pair timeout) over the ``match`` top-n
    candidates; GED over every cell is far too slow to be a method (11 pairs/s).
``bm25``
    Okapi BM25 over each cell's names and tag values: the keyword baseline.
``bm25_dir``
    ``bm25`` plus a compass bonus: a query object stated in a direction from the
    observer earns credit where a node sharing one of its words lies that way. The
    fair keyword baseline for descriptions that give directions.
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gotpr import settings
from gotpr.errors import GotprError, NotBuiltError
from gotpr.labels.lexicon import TERM_LEXICAL_FILE, TermLexicon
from gotpr.labels.normalize import normalize_label
from gotpr.labels.similarity import Similarity
from gotpr.labels.vectors import LabelVectors
from gotpr.model.query_encoder import FILE_NAME as QUERY_ENCODER_FILE
from gotpr.retrieval.bm25 import BM25Index, tokenize
from gotpr.retrieval.match import MatchParams, match_scores
from gotpr.scene.citygraphs import CityGraphs
from gotpr.scene.graph import SceneGraph
from gotpr.store import warehouse

_DEFAULT_CHECKPOINT = "gotpr-embedder.pt"


def label_vectors_path(city: str, root: Path | None = None) -> Path:
    return warehouse.partition_dir("label_vectors", city, root) / "part-0.parquet"


def index_dir(city: str, root: Path | None = None) -> Path:
    return warehouse.root(root) / "artifacts" / city / "cell_index"


def require_cell_index(city: str, root: Path | None = None) -> Path:
    """The folder of ``city``'s cell index, or a :class:`NotBuiltError` naming what to build."""
    directory = index_dir(city, root)
    if not directory.exists():
        raise NotBuiltError(
            f"city {city!r} has no cell index at {directory}; materialize the "
            f"'cell_index' asset for {city!r} (gotpr build {city})")
    return directory


def index_checkpoint(directory: Path) -> str | None:
    """The checkpoint a cell index was built with (queries must be embedded with the same
    model), or None for an index that does not record it (the committed default)."""
    from gotpr.retrieval.index import read_meta

    return read_meta(directory).get("built_with", {}).get("checkpoint")


def checkpoint_path(name: str | None = None) -> Path:
    path = Path(name) if name else settings.models_dir() / _DEFAULT_CHECKPOINT
    return path if path.is_absolute() or path.exists() else settings.models_dir() / path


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


@dataclass
class Ranking:
    rows: np.ndarray
    scores: np.ndarray
    timings_ms: dict = field(default_factory=dict)
    pairs_scored: int = 0
    best_match: float | None = None  # the structured match score of the best cell, if computed


def _term_documents(city: CityGraphs, term_tokens: list[list[str]]) -> list[list[str]]:
    """Per cell, the tokens of every descriptor of its nodes (names, kinds, details).

    The lexical signal inside ``hybrid``: richer than :func:`_cell_documents`, so "an
    italian restaurant" and "a catholic church" find their words in the map.
    ``term_tokens`` are the tokens of each of ``city.terms``.
    """
    docs: list[list[str]] = []
    for row in range(len(city)):
        idx = city.term_idx[row]
        docs.append([tok for t in idx[idx >= 0].tolist() for tok in term_tokens[t]])
    return docs


def _cell_documents(city: CityGraphs) -> list[list[str]]:
    """Per cell, the tokens of its names and tag values (the BM25 documents)."""
    docs: list[list[str]] = [[] for _ in range(len(city))]
    rows = city.row_of(city.nodes["cell_id"].to_numpy())
    for r, text in zip(rows, _node_words(city).tolist(), strict=True):
        docs[r].extend(tokenize(text))
    return docs


def _node_words(city: CityGraphs):
    """Each node's name, tag value and label, as one text (what ``bm25`` reads)."""
    return (city.nodes["name"].fillna("") + " " + city.nodes["tag_value"].fillna("")
            .str.replace("_", " ") + " " + city.nodes["label"].fillna(""))


def _term_index(city: CityGraphs, term_tokens: list[list[str]]) -> BM25Index:
    """``BM25Index.build`` over :func:`_term_documents`, each term tokenized once.

    A cell's document is its nodes' descriptors in layout order (``term_idx`` row-major).
    """
    rows, _, _ = np.nonzero(city.term_idx >= 0)
    terms = city.term_idx[city.term_idx >= 0]
    return BM25Index.build_from_parts(np.arange(len(city)), rows, terms, term_tokens)


def _cell_index(city: CityGraphs) -> BM25Index:
    """``BM25Index.build`` over :func:`_cell_documents`, each distinct node text tokenized
    once (nodes sorted by cell come in document order)."""
    rows = city.row_of(city.nodes["cell_id"].to_numpy())
    texts, part = np.unique(_node_words(city).to_numpy(object), return_inverse=True)
    return BM25Index.build_from_parts(np.arange(len(city)), rows, part.ravel(),
                                      [tokenize(t) for t in texts.tolist()])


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
        if query_encoder is not None:
            _single_thread_inference(torch=False)
        self.builder = builder
        self.index = index
        self.params = params or MatchParams()
        self.hybrid = hybrid or HybridParams()
        self._bm25: BM25Index | None = None
        self._bm25_terms: BM25Index | None = None
        self._postings: dict[str, tuple[np.ndarray, np.ndarray]] | None = None
        self._term_tokens: list[list[str]] | None = None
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
        if value is not None:
            _single_thread_inference()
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
        city = CityGraphs.load(city_name, root)
        # Read-only: the query path never writes the warehouse (unseen labels stay in memory).
        vectors = LabelVectors(label_vectors_path(city_name, root), read_only=True)
        builder = index = encoder = model = load_model = None
        if need_model:
            from gotpr.model.features import GraphBatchBuilder
            from gotpr.retrieval.index import open_index

            directory = require_cell_index(city_name, root)
            recorded = index_checkpoint(directory)
            ckpt = checkpoint_path(checkpoint or recorded)
            if not ckpt.exists():
                raise NotBuiltError(f"no embedder checkpoint at {ckpt}; materialize 'embedder'")
            builder = GraphBatchBuilder(vectors.vectors)
            index = open_index(directory)
            exported = directory / QUERY_ENCODER_FILE
            same_model = checkpoint is None or (
                recorded is not None and checkpoint_path(recorded).resolve() == ckpt.resolve())
            if same_model and exported.is_file():
                from gotpr.model.query_encoder import QueryEncoder

                encoder = QueryEncoder.load(exported)
                load_model = functools.partial(_load_model, ckpt)
            else:  # an older index, or another model than the one it records
                model = _load_model(ckpt)
        sim = Similarity(vectors, city.terms)
        sim.use_lexicon(TermLexicon.load(index_dir(city_name, root) / TERM_LEXICAL_FILE))
        return cls(city, sim, model=model, builder=builder, index=index, query_encoder=encoder,
                   load_model=load_model)

    def prepare(self) -> Retriever:
        """Build now what the first ``hybrid`` query would build lazily; returns self.

        The descriptor sets and their node lists of the structured match, the node
        proximity credits, the BM25 index over node descriptors, and a first call
        through the embedder and the index (their first call allocates, ~7 ms): about
        20 ms at load on a 670-cell city, so a one-off query costs what the tenth does
        (it was 180-290 ms, against 7-11 ms warm). Still lazy: ``bm25``/``bm25_dir``
        indexes, and per text label its lexical row (the first time a label is seen).
        """
        p = self.params
        prox = (self.city.proximity(p.close_m, p.far_m, p.far_credit)
                if p.far_credit < 1.0 else None)
        self.city.combo_nodes(p.max_nodes, prox)
        if self.hybrid.lexical_weight:
            self.bm25_terms()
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
            self._map_graphs = self.city.graphs()
        return self._map_graphs

    def map_graph(self, row: int) -> SceneGraph:
        if self._map_graphs is not None:
            return self._map_graphs[row]
        return self.city.graph(int(row))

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

    def bm25(self) -> BM25Index:
        if self._bm25 is None:
            self._bm25 = _cell_index(self.city)
        return self._bm25

    def bm25_terms(self) -> BM25Index:
        if self._bm25_terms is None:
            self._bm25_terms = _term_index(self.city, self.term_tokens())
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
        # eval() walks every submodule (~0.4 ms a call, a fifth of embedding one query).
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
        # One thread even for re-rank all (670 pairs: 29 ms on two idle cores, 37 on one;
        # on two with the other core busy, 0.1 to 1.3 s): see _single_thread_inference.
        rows = np.asarray(rows, np.int64)
        return self.pair_scorer().score([self.builder.encode(graph)],
                                        np.zeros(len(rows), np.int64), rows)

    def match(self, graph: SceneGraph, rows=None) -> np.ndarray:
        return match_scores(graph, self.city, self.sim, rows, self.params)

    # ------------------------------------------------------------------ methods
    def rank(self, graph: SceneGraph, method: str = "hybrid", *, top_n: int = 10,
             text: str | None = None, ged_timeout_s: float = 0.02) -> Ranking:
        """Rank every cell (best first) for ``graph`` with ``method`` (one of :data:`METHODS`).

        ``top_n`` is the head that ``rerank``, ``ged`` and the model part of ``hybrid``
        re-score; ``text`` is the description itself, for the lexical methods (default:
        the graph's object labels); ``ged_timeout_s`` bounds each GED pair.
        """
        how = method_named(method)
        if how.needs_model:
            self._require_model(method)
        call = _Call(graph, top_n, text, ged_timeout_s)
        if graph.n_nodes == 0 and not how.ranks_without_objects:
            n = len(self.city)
            return Ranking(np.arange(n), np.zeros(n, np.float32), {"empty": 0.0})
        return how.rank(self, call)


# --------------------------------------------------------------------------- the methods

#: Cells outside a re-scored head get their coarse score minus an offset, so that the
#: scores column stays sorted with the ranks: the head's new scores live on another scale
#: than the tail's coarse ones. After GED the head holds GED similarities in [0, 1] and
#: the tail structured-match scores in [0, 1 + relation_weight]; minus 10 puts the whole
#: tail below the head and keeps its own order.
_GED_TAIL_OFFSET = 10.0
#: After a joint-model re-rank the head holds model logits (or fused z-scores plus a
#: weighted model z-score) and the tail cosines in [-1, 1] (or fused z-scores): minus 100
#: is below any of them on a city's cells.
_MODEL_TAIL_OFFSET = 100.0


class _Call:
    """One :meth:`Retriever.rank` call: its inputs and the per-stage timings it records."""

    def __init__(self, graph: SceneGraph, top_n: int, text: str | None, ged_timeout_s: float):
        self.graph, self.top_n, self.text, self.ged_timeout_s = graph, top_n, text, ged_timeout_s
        self.timings: dict[str, float] = {}
        self._t0 = time.perf_counter()

    def lap(self, name: str) -> None:
        """Record the time since the previous lap (or the start) as stage ``name``."""
        now = time.perf_counter()
        self.timings[name] = (now - self._t0) * 1000
        self._t0 = now

    def tokens(self) -> list[str]:
        """BM25 tokens of the description (of the graph's object labels when no text)."""
        return tokenize(self.text if self.text is not None
                        else " ".join(self.graph.object_labels()))


class Method:
    """How one retrieval method scores a city's cells; one subclass per method.

    Attributes
    ----------
    name
        The name callers pass (``gotpr locate --method``); registered in :data:`METHODS`.
    needs_model
        Whether it needs the embedder (and the cell index).
    ranks_without_objects
        Whether it still ranks when the parse found no object (the lexical baselines
        read the text itself); otherwise such a query gets every cell at score 0.
    """

    name: str
    needs_model = False
    ranks_without_objects = False

    def rank(self, r: Retriever, call: _Call) -> Ranking:
        raise NotImplementedError


_REGISTRY: dict[str, Method] = {}


def _register(cls: type[Method]) -> type[Method]:
    _REGISTRY[cls.name] = cls()
    return cls


def method_named(name: str) -> Method:
    """The registered :class:`Method` called ``name``.

    Raises
    ------
    GotprError
        For a name not in :data:`METHODS`, listing them.
    """
    how = _REGISTRY.get(name) if isinstance(name, str) else None
    if how is None:
        shown = name[:40] if isinstance(name, str) else name  # a request may send anything
        raise GotprError(f"unknown method {shown!r}; choose from {', '.join(METHODS)}")
    return how


def _vector_search(r: Retriever, call: _Call) -> tuple[np.ndarray, np.ndarray]:
    """Cell rows by the query's cosine to their vectors, best first, and those cosines."""
    q = r.embed_query(call.graph)
    call.lap("embed")
    ids, cos = r.index.search(q, len(r.city))
    rows = r.city.row_of(ids[0])
    call.lap("search")
    return rows, cos[0]


def _sorted(scores: np.ndarray, call: _Call, **extra) -> Ranking:
    order = np.argsort(-scores, kind="stable")
    return Ranking(order, scores[order], call.timings, **extra)


# Registered in the order of METHODS (the order tables and the CLI list them in).


@_register
class _Candidates(Method):
    """FAISS search with the self-only embedding of the query."""

    name = "candidates"
    needs_model = True

    def rank(self, r: Retriever, call: _Call) -> Ranking:
        rows, cos = _vector_search(r, call)
        return Ranking(rows, cos, call.timings)


@_register
class _Rerank(Method):
    """``candidates`` top-n re-scored by the joint model; the rest keep their cosine order."""

    name = "rerank"
    needs_model = True

    def rank(self, r: Retriever, call: _Call) -> Ranking:
        rows, cos = _vector_search(r, call)
        head = rows[:call.top_n]
        scores = r.model_scores(call.graph, head)
        call.lap("rerank")
        order = np.argsort(-scores, kind="stable")
        return Ranking(np.r_[head[order], rows[call.top_n:]],
                       np.r_[scores[order], cos[call.top_n:] - _MODEL_TAIL_OFFSET],
                       call.timings, pairs_scored=len(head))


@_register
class _RerankAll(Method):
    """The joint model scores the query against every cell."""

    name = "rerank_all"
    needs_model = True

    def rank(self, r: Retriever, call: _Call) -> Ranking:
        r.embed_query(call.graph)  # timed like the other model methods' embedding stage
        call.lap("embed")
        n = len(r.city)
        scores = r.model_scores(call.graph, np.arange(n))
        call.lap("rerank")
        return _sorted(scores, call, pairs_scored=n)


@_register
class _Match(Method):
    """Structured label-and-relation matching, no learning."""

    name = "match"

    def rank(self, r: Retriever, call: _Call) -> Ranking:
        scores = r.match(call.graph)
        call.lap("match")
        order = np.argsort(-scores, kind="stable")
        return Ranking(order, scores[order], call.timings, best_match=float(scores[order[0]]))


@_register
class _Hybrid(Method):
    """Match, BM25 over node descriptors and candidate cosines fused over all cells.

    With ``HybridParams.model_weight > 0`` the fusion's top-n is re-ranked by adding
    the weighted z-scored joint-model logit.
    """

    name = "hybrid"
    needs_model = True

    def rank(self, r: Retriever, call: _Call) -> Ranking:
        rows, cos = _vector_search(r, call)
        vec = np.zeros(len(r.city), np.float32)
        vec[rows] = cos
        structured = r.match(call.graph)
        call.lap("match")
        hp = r.hybrid
        coarse = _zscore(structured) + hp.vector_weight * _zscore(vec)
        if hp.lexical_weight:
            coarse = coarse + hp.lexical_weight * _zscore(r.bm25_terms().scores(call.tokens()))
        best = float(structured.max())
        if not hp.model_weight:
            order = np.argsort(-coarse, kind="stable")
            call.lap("fuse")
            return Ranking(order, coarse[order], call.timings, best_match=best)
        cand = np.argsort(-coarse, kind="stable")[:call.top_n]
        model = r.model_scores(call.graph, cand)
        call.lap("rerank")
        final = coarse[cand] + hp.model_weight * _zscore(model)
        order = np.argsort(-final, kind="stable")
        rest = np.argsort(-coarse, kind="stable")[call.top_n:]
        return Ranking(np.r_[cand[order], rest],
                       np.r_[final[order], coarse[rest] - _MODEL_TAIL_OFFSET],
                       call.timings, pairs_scored=len(cand), best_match=best)


@_register
class _Ged(Method):
    """Graph edit distance over the ``match`` top-n; the rest keep their match order."""

    name = "ged"

    def rank(self, r: Retriever, call: _Call) -> Ranking:
        from gotpr.retrieval.ged import ged_score

        coarse = r.match(call.graph)
        call.lap("match")
        cand = np.argsort(-coarse, kind="stable")[:call.top_n]
        ged = np.array([ged_score(call.graph, r.map_graph(row), r.sim,
                                  timeout_s=call.ged_timeout_s) for row in cand], np.float32)
        call.lap("ged")
        order = cand[np.argsort(-ged, kind="stable")]
        rest = np.setdiff1d(np.argsort(-coarse, kind="stable"), cand, assume_unique=True)
        rest = rest[np.argsort(-coarse[rest], kind="stable")]
        return Ranking(np.r_[order, rest],
                       np.r_[np.sort(ged)[::-1], coarse[rest] - _GED_TAIL_OFFSET],
                       call.timings, pairs_scored=len(cand))


@_register
class _Bm25(Method):
    """Okapi BM25 over each cell's names and tag values: the keyword baseline."""

    name = "bm25"
    ranks_without_objects = True

    def scores(self, r: Retriever, call: _Call) -> np.ndarray:
        return r.bm25().scores(call.tokens())

    def rank(self, r: Retriever, call: _Call) -> Ranking:
        scores = self.scores(r, call)
        call.lap(self.name)
        return _sorted(scores, call)


@_register
class _Bm25Dir(_Bm25):
    """``bm25`` plus a compass bonus for query objects stated in a direction."""

    name = "bm25_dir"

    def scores(self, r: Retriever, call: _Call) -> np.ndarray:
        return _zscore(super().scores(r, call)) + \
            r.hybrid.direction_weight * r.direction_bonus(call.graph)


#: Every method's name, in the order tables and the CLI list them.
METHODS = tuple(_REGISTRY)
#: The methods that need the embedder and the cell index.
MODEL_METHODS = {name for name, how in _REGISTRY.items() if how.needs_model}


def _single_thread_inference(torch: bool = True) -> None:
    """One thread for torch and BLAS: a query scores ~10 small graphs, where threads only
    add hand-offs, and on a busy 2-core machine torch's and OpenBLAS's spinning thread
    pools starve each other (measured: re-rank 4 ms on one thread, 80 ms on two while
    another process ran). ``torch=False`` for the numpy query path (no torch import)."""
    from threadpoolctl import threadpool_limits

    if torch:
        import torch as torch_module

        torch_module.set_num_threads(1)
    threadpool_limits(1, "blas")


def _load_model(checkpoint: Path):
    import torch

    from gotpr.model.checkpoint import load_checkpoint

    # Loaded on first use, maybe inside a caller's inference_mode block: parameters made
    # there would be inference tensors, which the stacked-weight cache cannot version.
    with torch.inference_mode(False):
        return load_checkpoint(checkpoint)[0]


def _zscore(x: np.ndarray) -> np.ndarray:
    x = np.asarray(x, np.float32)
    sd = float(x.std())
    return (x - float(x.mean())) / (sd if sd > 1e-9 else 1.0)


def build_cell_index(city_name: str, root: Path | None = None,
                     checkpoint: str | None = None) -> dict:
    """Embed every cell of a built city and save its FAISS index; returns a summary."""
    from gotpr.model.checkpoint import load_checkpoint
    from gotpr.model.features import GraphBatchBuilder
    from gotpr.retrieval.faiss_index import CellIndex

    graphs = CityGraphs.load(city_name, root)
    vectors = LabelVectors(label_vectors_path(city_name, root))
    ckpt = checkpoint_path(checkpoint).resolve()
    net, _ = load_checkpoint(ckpt)
    from gotpr.model.query_encoder import QueryEncoder

    retriever = Retriever(graphs, None, model=net, builder=GraphBatchBuilder(vectors.vectors))
    cell_vecs = retriever.cell_vectors()
    vectors.save()
    index = CellIndex.build(cell_vecs.astype(np.float32), graphs.cell_ids)
    directory = index_dir(city_name, root)
    lexicon = TermLexicon.build([normalize_label(t) for t in graphs.terms], graphs.term_df)
    index.save(directory, built_with={"checkpoint": str(ckpt)},
               attachments={QUERY_ENCODER_FILE: QueryEncoder.from_model(net).to_bytes(),
                            TERM_LEXICAL_FILE: lexicon.to_bytes()})
    size = sum(p.stat().st_size for p in directory.iterdir())
    return {"cells": len(graphs), "kind": index.meta()["kind"], "dim": int(cell_vecs.shape[1]),
            "bytes": size, "path": str(directory)}
