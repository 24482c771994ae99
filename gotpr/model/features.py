"""Featurisation: scene graphs to integer arrays, and those to batches of tensors.

Message direction follows the scene-graph convention: a graph edge
``(src, dst, rel)`` reads "src is <rel> of dst" and becomes the message
``src -> dst`` with relation ``rel`` plus the reverse message ``dst -> src``
with ``OPPOSITE[rel]``. Every message thus reads "sender is <rel> of
receiver", and the relation is a learned edge embedding
(:class:`gotpr.model.modules.GraphEmbedder`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from gotpr.scene.geometry import OPPOSITE, RELATIONS
from gotpr.scene.graph import SceneGraph

if TYPE_CHECKING:
    from torch import Tensor

LabelVecs = Callable[[list[str]], np.ndarray]

#: Relation name -> edge type id.
RELATION_ID: dict[str, int] = {rel: i for i, rel in enumerate(RELATIONS)}
_OPPOSITE_ID = np.array([RELATION_ID[OPPOSITE[rel]] for rel in RELATIONS], dtype=np.int64)


@dataclass(frozen=True)
class EncodedGraph:
    """A scene graph reduced to integer arrays, ready for collation.

    Attributes
    ----------
    label_rows
        Row of each node's label in the builder's vector table; -1 for the
        observer node.
    src, dst, rel
        Directed message edges (both directions already added).
    """

    label_rows: np.ndarray
    src: np.ndarray
    dst: np.ndarray
    rel: np.ndarray

    @property
    def n_nodes(self) -> int:
        return int(self.label_rows.shape[0])


@dataclass
class GraphBatch:
    """Several graphs as one disjoint union of tensors (the layout PyG's ``Batch`` uses).

    Attributes
    ----------
    x
        ``(n_nodes, dim)`` label vectors, zeros for observers.
    edge_index
        ``(2, n_edges)`` senders and receivers, as node rows of the union.
    edge_attr
        ``(n_edges,)`` relation ids (long).
    is_observer
        ``(n_nodes,)`` True for observer nodes.
    batch
        ``(n_nodes,)`` the graph each node belongs to.
    ptr
        ``(n_graphs + 1,)`` CSR offsets of each graph's nodes.
    """

    x: Tensor
    edge_index: Tensor
    edge_attr: Tensor
    is_observer: Tensor
    batch: Tensor
    ptr: Tensor

    @property
    def num_graphs(self) -> int:
        return int(self.ptr.shape[0]) - 1


class GraphBatchBuilder:
    """Turns :class:`SceneGraph` objects into :class:`GraphBatch` batches.

    Label vectors are computed once per distinct label and kept in a table;
    the observer node gets a zero row and is flagged in ``is_observer`` so the
    model can substitute its learned observer embedding.

    Parameters
    ----------
    label_vecs
        ``label_vecs(labels) -> (n, D)`` float32 array, one L2-normalised row
        per label.
    dim
        Expected vector width ``D``; inferred from the first call if None.
    term_weight
        Node features of version 2 (``ModelConfig.term_weight > 0``): a node that has
        terms (the map side, :attr:`SceneGraph.terms`) gets the unit vector of
        ``label + term_weight * mean(terms)`` instead of its label's vector, so that
        "a coffee shop" meets a ``cafe`` whose kinds say coffee. 0 (version 1, the
        committed checkpoint) reads labels only; nodes without terms (parsed text) read
        their label either way.
    """

    def __init__(self, label_vecs: LabelVecs, dim: int | None = None,
                 term_weight: float = 0.0):
        if not term_weight >= 0:
            raise ValueError(f"term_weight must be >= 0, got {term_weight!r}")
        self._label_vecs = label_vecs
        self.term_weight = float(term_weight)
        self.dim = dim
        self._rows: dict[str, int] = {}
        self._chunks: list[np.ndarray] = []
        self._table: np.ndarray | None = None

    # ---- label table
    def _node_key(self, label: str, terms: Sequence[str]) -> str:
        """The table row a node reads: its label, or its label with its terms."""
        extra = [t for t in dict.fromkeys(terms) if t != label] if self.term_weight else []
        return label if not extra else "\x1f".join([label, *extra])

    def _vecs(self, keys: list[str]) -> np.ndarray:
        """Vectors of table keys: label vectors, mixed with the mean of the terms' vectors
        for a key that carries terms."""
        parts = [k.split("\x1f") for k in keys]
        words = list(dict.fromkeys(w for p in parts for w in p))
        table = np.asarray(self._label_vecs(words), dtype=np.float32)
        if table.ndim != 2 or table.shape[0] != len(words):
            raise ValueError(
                f"label_vecs returned shape {table.shape} for {len(words)} labels; "
                "expected (n_labels, D)"
            )
        if all(len(p) == 1 for p in parts):  # keys come deduplicated: words == keys
            return table
        at = {w: i for i, w in enumerate(words)}
        out = np.empty((len(keys), table.shape[1]), dtype=np.float32)
        for i, p in enumerate(parts):
            v = table[at[p[0]]]
            if len(p) > 1:
                mean = table[[at[w] for w in p[1:]]].mean(0)
                mean /= max(float(np.linalg.norm(mean)), 1e-12)
                v = v + self.term_weight * mean
                v = v / max(float(np.linalg.norm(v)), 1e-12)
            out[i] = v
        return out

    def _add_labels(self, labels: Sequence[str]) -> None:
        new = list(dict.fromkeys(lab for lab in labels if lab not in self._rows))
        if not new:
            return
        vecs = self._vecs(new)  # checks the shape label_vecs returned
        if self.dim is None:
            self.dim = int(vecs.shape[1])
        elif vecs.shape[1] != self.dim:
            raise ValueError(f"label_vecs returned width {vecs.shape[1]}, expected {self.dim}")
        start = sum(c.shape[0] for c in self._chunks)
        for i, lab in enumerate(new):
            self._rows[lab] = start + i
        self._chunks.append(vecs)
        self._table = None

    @property
    def table(self) -> np.ndarray:
        """All cached label vectors, one row per distinct label."""
        if self._table is None:
            if not self._chunks:
                return np.zeros((0, self.dim or 0), dtype=np.float32)
            self._table = np.concatenate(self._chunks, axis=0)
            self._chunks = [self._table]
        return self._table

    def vectors(self, labels: Sequence[str]) -> np.ndarray:
        """Cached label vectors of ``labels``, shape ``(len(labels), D)``."""
        self._add_labels(labels)
        return self.table[[self._rows[lab] for lab in labels]]

    # ---- graphs
    def encode(self, graph: SceneGraph) -> EncodedGraph:
        """Validate ``graph`` and reduce it to integer arrays.

        Raises
        ------
        ValueError
            On an edge naming a node that does not exist, an unknown relation,
            or an observer index out of range.
        """
        n = graph.n_nodes
        obs = graph.observer
        if obs is not None and not 0 <= obs < n:
            raise ValueError(f"graph {graph.key!r}: observer index {obs} out of range (n={n})")
        terms = graph.terms if self.term_weight and graph.terms is not None else None
        if terms is not None and len(terms) != n:
            raise ValueError(f"graph {graph.key!r}: {len(terms)} term lists for {n} nodes")
        keys = graph.labels if terms is None else [
            self._node_key(lab, t) for lab, t in zip(graph.labels, terms, strict=True)]
        self._add_labels([k for i, k in enumerate(keys) if i != obs])
        rows = np.array(
            [-1 if i == obs else self._rows[k] for i, k in enumerate(keys)],
            dtype=np.int64,
        )
        src, dst, rel = [], [], []
        for s, d, r in graph.edges:
            if not (0 <= s < n and 0 <= d < n):
                raise ValueError(f"graph {graph.key!r}: edge ({s}, {d}) outside 0..{n - 1}")
            if r not in RELATION_ID:
                raise ValueError(f"graph {graph.key!r}: unknown relation {r!r}; use {RELATIONS}")
            if s == d:
                continue
            src.append(s)
            dst.append(d)
            rel.append(RELATION_ID[r])
        s_arr = np.asarray(src, dtype=np.int64)
        d_arr = np.asarray(dst, dtype=np.int64)
        r_arr = np.asarray(rel, dtype=np.int64)
        return EncodedGraph(
            label_rows=rows,
            src=np.concatenate([s_arr, d_arr]),
            dst=np.concatenate([d_arr, s_arr]),
            rel=np.concatenate([r_arr, _OPPOSITE_ID[r_arr]]),
        )

    def node_features(self, encoded: EncodedGraph) -> tuple[np.ndarray, np.ndarray]:
        """One encoded graph's ``(n_nodes, D)`` label vectors (zeros for the observer)
        and its observer flags, as numpy (the torch-free query path)."""
        return self._node_vectors(encoded.label_rows)

    def _node_vectors(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Label vectors of table ``rows`` (zeros where -1, the observer) and the flags."""
        obs = rows < 0
        x = np.zeros((rows.shape[0], self.dim or 0), dtype=np.float32)
        if (~obs).any():
            x[~obs] = self.table[rows[~obs]]
        return x, obs

    def collate(self, encoded: Sequence[EncodedGraph]) -> GraphBatch:
        """Concatenate encoded graphs into one :class:`GraphBatch`.

        The batch holds ``x`` (label vectors, zeros for observers), ``edge_index``,
        ``edge_attr`` (relation ids, long), ``is_observer``, ``batch`` and ``ptr``.
        """
        import torch  # here, not at import: the query path featurises without torch

        counts = np.array([e.n_nodes for e in encoded], dtype=np.int64)
        ptr = np.zeros(len(encoded) + 1, dtype=np.int64)
        np.cumsum(counts, out=ptr[1:])
        if len(encoded):
            rows = np.concatenate([e.label_rows for e in encoded])
            src = np.concatenate([e.src + o for e, o in zip(encoded, ptr[:-1], strict=True)])
            dst = np.concatenate([e.dst + o for e, o in zip(encoded, ptr[:-1], strict=True)])
            rel = np.concatenate([e.rel for e in encoded])
        else:
            rows = src = dst = rel = np.zeros(0, dtype=np.int64)
        x, obs = self._node_vectors(rows)
        return GraphBatch(
            x=torch.from_numpy(x),
            edge_index=torch.from_numpy(np.stack([src, dst])),
            edge_attr=torch.from_numpy(rel),
            is_observer=torch.from_numpy(obs),
            batch=torch.from_numpy(np.repeat(np.arange(len(encoded)), counts)),
            ptr=torch.from_numpy(ptr),
        )

    def batch(self, graphs: Sequence[SceneGraph]) -> GraphBatch:
        """Featurise and collate ``graphs`` in one call."""
        return self.collate([self.encode(g) for g in graphs])
