"""Joint-embedding graph transformer: featurisation, model and checkpoints.

Two scoring paths share one self module:

* :meth:`GraphEmbedder.embed_single` runs ``TransformerConv`` layers over
  each graph's own edges, mean-pools and L2-normalises. It needs nothing but
  the graph itself, so map cells are embedded once and stored in the vector
  index; queries are embedded the same way.
* :meth:`GraphEmbedder.score_pairs` adds a cross module on top: for every
  (text, map) pair it builds a complete bipartite edge set between the two
  graphs' nodes, both directions, and runs ``TransformerConv`` so that each
  graph's nodes receive messages from the other graph's nodes (the authors'
  cross blocks sent messages the wrong way and the kept nodes received
  nothing). A matching head over ``[a, b, a*b, |a-b|]`` of the pooled
  cross-attended vectors, plus a learned multiple of the single-embedding
  cosine, gives the re-rank logit.

Every ``TransformerConv`` runs in one of two backends with the same weights:
PyG message passing (``backend="sparse"``), or an equivalent padded, batched
attention (``backend="dense"``, the default) that is several times faster on
CPU for graphs of a few dozen nodes; tests hold the two equal to 1e-5.

Message direction follows the scene-graph convention: a graph edge
``(src, dst, rel)`` reads "src is <rel> of dst" and becomes the message
``src -> dst`` with relation ``rel`` plus the reverse message ``dst -> src``
with ``OPPOSITE[rel]``. Every message thus reads "sender is <rel> of
receiver", and the relation is a learned edge embedding.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor, nn

from gotpr.errors import CheckpointError
from gotpr.scene.geometry import OPPOSITE, RELATIONS
from gotpr.scene.graph import SceneGraph
from gotpr.store.atomic import atomic_file

if TYPE_CHECKING:  # torch_geometric (seconds to import) loads where a batch or layer is made
    from torch_geometric.data import Batch
    from torch_geometric.nn import TransformerConv

LabelVecs = Callable[[list[str]], np.ndarray]

#: Relation name -> edge type id.
RELATION_ID: dict[str, int] = {rel: i for i, rel in enumerate(RELATIONS)}
_OPPOSITE_ID = np.array([RELATION_ID[OPPOSITE[rel]] for rel in RELATIONS], dtype=np.int64)

CHECKPOINT_FORMAT = "gotpr-embedder/1"


# --------------------------------------------------------------------------- featurisation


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


class GraphBatchBuilder:
    """Turns :class:`SceneGraph` objects into torch_geometric batches.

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
    """

    def __init__(self, label_vecs: LabelVecs, dim: int | None = None):
        self._label_vecs = label_vecs
        self.dim = dim
        self._rows: dict[str, int] = {}
        self._chunks: list[np.ndarray] = []
        self._table: np.ndarray | None = None

    # ---- label table
    def _add_labels(self, labels: Sequence[str]) -> None:
        new = list(dict.fromkeys(lab for lab in labels if lab not in self._rows))
        if not new:
            return
        vecs = np.asarray(self._label_vecs(new), dtype=np.float32)
        if vecs.ndim != 2 or vecs.shape[0] != len(new):
            raise ValueError(
                f"label_vecs returned shape {vecs.shape} for {len(new)} labels; "
                "expected (n_labels, D)"
            )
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
        self._add_labels([lab for i, lab in enumerate(graph.labels) if i != obs])
        rows = np.array(
            [-1 if i == obs else self._rows[lab] for i, lab in enumerate(graph.labels)],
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

    def collate(self, encoded: Sequence[EncodedGraph]) -> Batch:
        """Concatenate encoded graphs into one :class:`~torch_geometric.data.Batch`.

        The batch holds ``x`` (label vectors, zeros for observers), ``edge_index``,
        ``edge_attr`` (relation ids, long), ``is_observer``, ``batch`` and ``ptr``.
        """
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
        dim = self.dim or 0
        table = self.table
        x = np.zeros((rows.shape[0], dim), dtype=np.float32)
        obs = rows < 0
        if (~obs).any():
            x[~obs] = table[rows[~obs]]
        from torch_geometric.data import Batch

        return Batch(
            x=torch.from_numpy(x),
            edge_index=torch.from_numpy(np.stack([src, dst])),
            edge_attr=torch.from_numpy(rel),
            is_observer=torch.from_numpy(obs),
            batch=torch.from_numpy(np.repeat(np.arange(len(encoded)), counts)),
            ptr=torch.from_numpy(ptr),
        )

    def batch(self, graphs: Sequence[SceneGraph]) -> Batch:
        """Featurise and collate ``graphs`` in one call."""
        return self.collate([self.encode(g) for g in graphs])


# --------------------------------------------------------------------------- model


@dataclass(frozen=True)
class ModelConfig:
    """Hyper-parameters of :class:`GraphEmbedder` (stored in checkpoints)."""

    in_dim: int = 384
    hidden: int = 128
    heads: int = 2
    self_layers: int = 1
    cross_layers: int = 1
    edge_dim: int = 16
    head_hidden: int = 128
    dropout: float = 0.1

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> ModelConfig:
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ValueError(f"unknown model config keys: {sorted(unknown)}")
        return cls(**data)


def _fused_linear(x: Tensor, layers: Sequence[nn.Module]) -> list[Tensor]:
    """Apply several Linear layers to the same input as one matrix product."""
    weight = torch.cat([lin.weight for lin in layers])
    bias = torch.cat([lin.bias for lin in layers])
    return list(F.linear(x, weight, bias).split([lin.weight.shape[0] for lin in layers], -1))


def _dense_conv(
    conv: TransformerConv, xs: Tensor, xd: Tensor, edges: Tensor, edge_vecs: Tensor | None
) -> Tensor:
    """Dense batched evaluation of a ``TransformerConv`` (same weights, same maths).

    Parameters
    ----------
    conv
        The layer whose weights are used (``concat=True``, ``beta=False``).
    xs, xd
        Source and destination node states, ``(B, Ns, F)`` and ``(B, Nd, F)``.
    edges
        Without edge features: boolean ``(B, Nd, Ns)``, True where source
        ``j`` sends to destination ``i``. With edge features: long
        ``(B, Nd, Ns, K)`` edge-type ids in ``K`` slots (several edges may
        join the same nodes), -1 for an empty slot.
    edge_vecs
        ``(R, heads * out_channels)``: ``conv.lin_edge`` applied to each edge
        type's feature vector, or None.

    Returns
    -------
    Tensor
        ``(B, Nd, heads * out_channels)``, equal (to float rounding) to the
        message-passing forward on the same edges; destination rows without
        incoming edges get the root term only, as in PyG.
    """
    n_b, n_d, n_s = xd.shape[0], xd.shape[1], xs.shape[1]
    heads, c = conv.heads, conv.out_channels
    if xs is xd:
        q, k, v, skip = _fused_linear(xd, [conv.lin_query, conv.lin_key, conv.lin_value,
                                           conv.lin_skip])
    else:
        q, skip = _fused_linear(xd, [conv.lin_query, conv.lin_skip])
        k, v = _fused_linear(xs, [conv.lin_key, conv.lin_value])
    q = q.reshape(n_b, n_d, heads, c).transpose(1, 2)
    k = k.reshape(n_b, n_s, heads, c).transpose(1, 2)
    v = v.reshape(n_b, n_s, heads, c).transpose(1, 2)
    scale = 1.0 / math.sqrt(c)
    scores = (q @ k.transpose(-1, -2)) * scale  # (B, H, Nd, Ns)
    if edge_vecs is None:
        valid = edges.unsqueeze(1)
        dims: tuple[int, ...] = (-1,)
    else:
        n_slots = edges.shape[-1]
        e = edge_vecs.view(-1, heads, c)  # (R, H, C)
        qe = torch.einsum("bhic,rhc->bhir", q, e) * scale  # (B, H, Nd, R)
        types = edges.clamp(min=0).view(n_b, 1, n_d, n_s * n_slots).expand(-1, heads, -1, -1)
        edge_term = torch.gather(qe, 3, types).view(n_b, heads, n_d, n_s, n_slots)
        scores = scores.unsqueeze(-1) + edge_term  # (B, H, Nd, Ns, K)
        valid = (edges >= 0).unsqueeze(1)
        dims = (-2, -1)
    scores = scores.masked_fill(~valid, float("-inf"))
    peak = scores.amax(dim=dims, keepdim=True)
    peak = torch.where(torch.isfinite(peak), peak, torch.zeros_like(peak))
    w = torch.exp(scores - peak)  # exactly 0 where masked
    p = w / (w.sum(dim=dims, keepdim=True) + 1e-16)
    p = F.dropout(p, p=conv.dropout, training=conv.training)
    if edge_vecs is None:
        out = p @ v
    else:
        per_type = qe.new_zeros(qe.shape).scatter_add_(
            3, types, p.reshape(n_b, heads, n_d, n_s * n_slots)
        )
        out = p.sum(-1) @ v + torch.einsum("bhir,rhc->bhic", per_type, e)
    out = out.transpose(1, 2).reshape(n_b, n_d, heads * c)
    return out + skip


def _edge_slots(batch: Batch, graph: Tensor, slot: Tensor, n_graphs: int, n_max: int) -> Tensor:
    """``(G, N, N, K)`` edge types by (graph, dst slot, src slot, k), -1 where empty."""
    src, dst = batch.edge_index
    if src.numel() == 0:
        return torch.full((n_graphs, n_max, n_max, 1), -1, dtype=torch.long)
    g = graph[dst]
    key = (g * n_max + slot[dst]) * n_max + slot[src]
    order = torch.argsort(key, stable=True)
    sk = key[order]
    pos = torch.arange(sk.numel())
    starts = torch.ones_like(sk, dtype=torch.bool)
    starts[1:] = sk[1:] != sk[:-1]
    rank = pos - torch.cummax(torch.where(starts, pos, 0), 0).values
    out = torch.full((n_graphs, n_max, n_max, int(rank.max()) + 1), -1, dtype=torch.long)
    out[g[order], slot[dst][order], slot[src][order], rank] = batch.edge_attr[order]
    return out


class _SelfBlock(nn.Module):
    """TransformerConv over a graph's own edges, residual + LayerNorm."""

    def __init__(self, cfg: ModelConfig):
        super().__init__()
        from torch_geometric.nn import TransformerConv

        self.conv = TransformerConv(
            cfg.hidden, cfg.hidden // cfg.heads, heads=cfg.heads, edge_dim=cfg.edge_dim,
            dropout=cfg.dropout,
        )
        self.norm = nn.LayerNorm(cfg.hidden)
        self.drop = nn.Dropout(cfg.dropout)

    def _out(self, h: Tensor, msg: Tensor) -> Tensor:
        return self.norm(h + self.drop(F.gelu(msg)))

    def sparse(self, h: Tensor, edge_index: Tensor, edge_feat: Tensor) -> Tensor:
        return self._out(h, self.conv(h, edge_index, edge_feat))

    def dense(self, h: Tensor, edges: Tensor, type_feat: Tensor) -> Tensor:
        return self._out(h, _dense_conv(self.conv, h, h, edges, self.conv.lin_edge(type_feat)))


class _CrossBlock(nn.Module):
    """Bipartite TransformerConv each way between the two graphs of a pair."""

    def __init__(self, cfg: ModelConfig):
        super().__init__()
        from torch_geometric.nn import TransformerConv

        c, h = cfg.hidden // cfg.heads, cfg.heads
        self.to_a = TransformerConv((cfg.hidden, cfg.hidden), c, heads=h, dropout=cfg.dropout)
        self.to_b = TransformerConv((cfg.hidden, cfg.hidden), c, heads=h, dropout=cfg.dropout)
        self.norm_a = nn.LayerNorm(cfg.hidden)
        self.norm_b = nn.LayerNorm(cfg.hidden)
        self.drop = nn.Dropout(cfg.dropout)

    def sparse(self, ha: Tensor, hb: Tensor, a_idx: Tensor, b_idx: Tensor):
        """Flat node states; ``(a_idx[k], b_idx[k])`` are the bipartite edges."""
        msg_a = self.to_a((hb, ha), torch.stack([b_idx, a_idx]))  # b -> a
        msg_b = self.to_b((ha, hb), torch.stack([a_idx, b_idx]))  # a -> b
        return (
            self.norm_a(ha + self.drop(F.gelu(msg_a))),
            self.norm_b(hb + self.drop(F.gelu(msg_b))),
        )

    def dense(self, ha: Tensor, hb: Tensor, adj_ab: Tensor):
        """Padded ``(P, Na, F)``/``(P, Nb, F)``; boolean ``adj_ab[p, i, j]`` joins a_i, b_j."""
        msg_a = _dense_conv(self.to_a, hb, ha, adj_ab, None)
        msg_b = _dense_conv(self.to_b, ha, hb, adj_ab.transpose(1, 2), None)
        return (
            self.norm_a(ha + self.drop(F.gelu(msg_a))),
            self.norm_b(hb + self.drop(F.gelu(msg_b))),
        )


def _mean_pool(h: Tensor, ptr: Tensor) -> Tensor:
    """Mean of node rows per graph given CSR offsets ``ptr``; zeros for empty graphs."""
    n_graphs = ptr.numel() - 1
    counts = ptr[1:] - ptr[:-1]
    seg = torch.repeat_interleave(torch.arange(n_graphs), counts)
    out = h.new_zeros(n_graphs, h.shape[1]).index_add_(0, seg, h)
    return out / counts.clamp(min=1).unsqueeze(1).to(h.dtype)


def _masked_mean(h: Tensor, mask: Tensor) -> Tensor:
    """Mean over valid rows of padded ``(G, N, F)`` states; zeros for empty graphs."""
    m = mask.unsqueeze(-1).to(h.dtype)
    return (h * m).sum(1) / m.sum(1).clamp(min=1.0)


def _gather_graphs(ptr: Tensor, index: Tensor) -> tuple[Tensor, Tensor]:
    """Node rows and new offsets for the graphs ``index`` (repeats allowed)."""
    counts = ptr[index + 1] - ptr[index]
    new_ptr = torch.cat([counts.new_zeros(1), torch.cumsum(counts, 0)])
    total = int(new_ptr[-1])
    start = torch.repeat_interleave(ptr[index] - new_ptr[:-1], counts)
    return start + torch.arange(total), new_ptr


def bipartite_edges(ptr_a: Tensor, ptr_b: Tensor) -> tuple[Tensor, Tensor]:
    """All (a-node, b-node) index pairs within each aligned pair of graphs.

    Parameters
    ----------
    ptr_a, ptr_b
        CSR offsets of the A and B node blocks, both with ``n_pairs + 1`` entries.

    Returns
    -------
    a_idx, b_idx
        Equal-length long tensors; row ``k`` joins node ``a_idx[k]`` of the A
        block to node ``b_idx[k]`` of the B block of the same pair.
    """
    na = ptr_a[1:] - ptr_a[:-1]
    nb = ptr_b[1:] - ptr_b[:-1]
    per_pair = na * nb
    pair = torch.repeat_interleave(torch.arange(per_pair.numel()), per_pair)
    offs = torch.cumsum(per_pair, 0) - per_pair
    local = torch.arange(pair.numel()) - offs[pair]
    nb_p = nb[pair]
    return ptr_a[:-1][pair] + local // nb_p, ptr_b[:-1][pair] + local % nb_p


@dataclass
class NodeStates:
    """Self-module output of one batch, in the layout of the backend that made it.

    ``flat`` (n_nodes, F) with CSR ``ptr`` for the sparse backend; ``padded``
    (n_graphs, max_nodes, F) with boolean ``mask`` for the dense backend.
    """

    ptr: Tensor
    flat: Tensor | None = None
    padded: Tensor | None = None
    mask: Tensor | None = None

    @property
    def n_graphs(self) -> int:
        return self.ptr.numel() - 1

    def pooled(self) -> Tensor:
        if self.padded is not None:
            return _masked_mean(self.padded, self.mask)
        return _mean_pool(self.flat, self.ptr)

    def to_flat(self) -> Tensor:
        if self.flat is not None:
            return self.flat
        return self.padded[self.mask]


def _padding(batch: Batch) -> tuple[Tensor, Tensor, Tensor, int]:
    """Graph id, slot and padding mask of every node of a batch."""
    ptr = batch.ptr
    counts = ptr[1:] - ptr[:-1]
    n_max = max(int(counts.max()) if counts.numel() else 0, 1)  # >= 1 keeps shapes valid
    graph = torch.repeat_interleave(torch.arange(counts.numel()), counts)
    slot = torch.arange(graph.numel()) - ptr[:-1][graph]
    mask = torch.arange(n_max).unsqueeze(0) < counts.unsqueeze(1)
    return graph, slot, mask, n_max


BACKENDS = ("dense", "sparse")


class GraphEmbedder(nn.Module):
    """Graph transformer with a self module, a cross module and a matching head.

    Parameters
    ----------
    config
        Hyper-parameters; ``in_dim`` must match the label-vector width.
    backend
        ``"dense"`` (default) evaluates every ``TransformerConv`` as padded,
        batched attention over each graph's (or pair's) edge-count tensor,
        which is several times faster on CPU for these small graphs;
        ``"sparse"`` runs PyG message passing. Both use the same weights and
        give the same outputs (tested to 1e-5); switch with :attr:`backend`.
    """

    def __init__(self, config: ModelConfig | None = None, backend: str = "dense"):
        super().__init__()
        cfg = config or ModelConfig()
        if cfg.hidden % cfg.heads:
            raise ValueError(f"hidden={cfg.hidden} must be divisible by heads={cfg.heads}")
        self.config = cfg
        self.backend = backend
        self.lin_in = nn.Linear(cfg.in_dim, cfg.hidden)
        self.observer = nn.Parameter(torch.randn(cfg.hidden) * 0.1)
        self.rel_emb = nn.Embedding(len(RELATIONS), cfg.edge_dim)
        self.self_blocks = nn.ModuleList(_SelfBlock(cfg) for _ in range(cfg.self_layers))
        self.single_proj = nn.Linear(cfg.hidden, cfg.hidden)
        self.cross_blocks = nn.ModuleList(_CrossBlock(cfg) for _ in range(cfg.cross_layers))
        self.head = nn.Sequential(
            nn.Linear(4 * cfg.hidden, cfg.head_hidden),
            nn.GELU(),
            nn.Dropout(cfg.dropout),
            nn.Linear(cfg.head_hidden, 1),
        )
        # zero-initialised output: an untrained head ranks exactly by the cosine term
        nn.init.zeros_(self.head[-1].weight)
        nn.init.zeros_(self.head[-1].bias)
        #: weight of the single-embedding cosine added to the head's logit
        self.cos_weight = nn.Parameter(torch.tensor(5.0))
        #: log inverse temperature of the in-batch contrastive loss
        self.logit_scale = nn.Parameter(torch.tensor(float(np.log(1 / 0.07))))

    @property
    def backend(self) -> str:
        return self._backend

    @backend.setter
    def backend(self, value: str) -> None:
        if value not in BACKENDS:
            raise ValueError(f"backend must be one of {BACKENDS}, got {value!r}")
        self._backend = value

    # ---- self path
    def states(self, batch: Batch) -> NodeStates:
        """Self-module node states of ``batch`` (input of both scoring paths)."""
        x = batch.x if batch.x.shape[0] else batch.x.new_zeros(0, self.config.in_dim)
        h = self.lin_in(x)
        if batch.is_observer.any():
            h = torch.where(batch.is_observer.unsqueeze(1), self.observer.expand_as(h), h)
        if self.backend == "sparse":
            edge_feat = self.rel_emb(batch.edge_attr)
            for block in self.self_blocks:
                h = block.sparse(h, batch.edge_index, edge_feat)
            return NodeStates(ptr=batch.ptr, flat=h)
        graph, slot, mask, n_max = _padding(batch)
        padded = h.new_zeros(mask.shape[0], n_max, h.shape[1])
        padded[graph, slot] = h
        edges = _edge_slots(batch, graph, slot, mask.shape[0], n_max)
        for block in self.self_blocks:
            padded = block.dense(padded, edges, self.rel_emb.weight)
        return NodeStates(ptr=batch.ptr, padded=padded, mask=mask)

    def encode_nodes(self, batch: Batch) -> Tensor:
        """Self-module node states, ``(n_nodes, hidden)`` in batch node order."""
        return self.states(batch).to_flat()

    def single_from_states(self, states: NodeStates) -> Tensor:
        """L2-normalised graph vectors from self-module states."""
        return F.normalize(self.single_proj(states.pooled()), dim=-1)

    def embed_single(self, batch: Batch) -> Tensor:
        """Self-only graph embeddings, ``(n_graphs, hidden)``, unit length."""
        return self.single_from_states(self.states(batch))

    # ---- cross path
    def cross_states(
        self, sa: NodeStates, sb: NodeStates, a_index: Tensor, b_index: Tensor
    ) -> tuple[NodeStates, NodeStates]:
        """Cross-attend graph ``a_index[p]`` of A with graph ``b_index[p]`` of B.

        Every node of the A graph of a pair receives messages from every node
        of its B graph and vice versa. Returns one block per pair.
        """
        if sa.padded is not None and sb.padded is not None:
            xa, ma = sa.padded[a_index], sa.mask[a_index]
            xb, mb = sb.padded[b_index], sb.mask[b_index]
            adj = ma.unsqueeze(2) & mb.unsqueeze(1)
            for block in self.cross_blocks:
                xa, xb = block.dense(xa, xb, adj)
            ptr_a = torch.cat([a_index.new_zeros(1), torch.cumsum(ma.sum(1), 0)])
            ptr_b = torch.cat([b_index.new_zeros(1), torch.cumsum(mb.sum(1), 0)])
            return NodeStates(ptr_a, padded=xa, mask=ma), NodeStates(ptr_b, padded=xb, mask=mb)
        rows_a, pa = _gather_graphs(sa.ptr, a_index)
        rows_b, pb = _gather_graphs(sb.ptr, b_index)
        xa, xb = sa.to_flat()[rows_a], sb.to_flat()[rows_b]
        a_idx, b_idx = bipartite_edges(pa, pb)
        for block in self.cross_blocks:
            xa, xb = block.sparse(xa, xb, a_idx, b_idx)
        return NodeStates(pa, flat=xa), NodeStates(pb, flat=xb)

    def score_states(
        self, sa: NodeStates, sb: NodeStates, a_index: Tensor, b_index: Tensor,
        ea: Tensor | None = None, eb: Tensor | None = None,
    ) -> Tensor:
        """Re-rank logits from self-module states (``ea``/``eb``: their single embeddings)."""
        if ea is None:
            ea = self.single_from_states(sa)
        if eb is None:
            eb = self.single_from_states(sb)
        ca, cb = self.cross_states(sa, sb, a_index, b_index)
        a, b = ca.pooled(), cb.pooled()
        feats = torch.cat([a, b, a * b, (a - b).abs()], dim=-1)
        cos = (ea[a_index] * eb[b_index]).sum(-1)
        return self.head(feats).squeeze(-1) + self.cos_weight * cos

    @staticmethod
    def _pair_index(n_a: int, n_b: int, a_index, b_index) -> tuple[Tensor, Tensor]:
        if a_index is None and b_index is None:
            if n_a == n_b:
                return torch.arange(n_a), torch.arange(n_b)
            if n_a == 1:
                return torch.zeros(n_b, dtype=torch.long), torch.arange(n_b)
            raise ValueError(f"cannot align {n_a} text graphs with {n_b} map graphs")
        if a_index is None or b_index is None:
            raise ValueError("give both text_index and map_index, or neither")
        a_index = torch.as_tensor(a_index, dtype=torch.long)
        b_index = torch.as_tensor(b_index, dtype=torch.long)
        if a_index.shape != b_index.shape:
            raise ValueError("text_index and map_index must have the same length")
        return a_index, b_index

    def score_pairs(
        self, text_batch: Batch, map_batch: Batch,
        text_index: Tensor | None = None, map_index: Tensor | None = None,
    ) -> Tensor:
        """Joint cross-attended matching logits, shape ``(n_pairs,)``.

        Pairs are graph ``i`` of ``text_batch`` with graph ``i`` of
        ``map_batch``; a one-graph ``text_batch`` is paired with every map
        graph; explicit ``text_index``/``map_index`` pick any combination.
        """
        a_index, b_index = self._pair_index(
            text_batch.num_graphs, map_batch.num_graphs, text_index, map_index
        )
        return self.score_states(self.states(text_batch), self.states(map_batch), a_index, b_index)

    def cross_embed(self, text_batch: Batch, map_batch: Batch) -> dict[str, Tensor]:
        """Aligned pairs' cross-attended node states and pooled vectors (for inspection)."""
        a_index, b_index = self._pair_index(text_batch.num_graphs, map_batch.num_graphs, None, None)
        ca, cb = self.cross_states(
            self.states(text_batch), self.states(map_batch), a_index, b_index
        )
        return {
            "text_nodes": ca.to_flat(), "map_nodes": cb.to_flat(),
            "text_vec": ca.pooled(), "map_vec": cb.pooled(),
        }


def n_parameters(model: nn.Module) -> int:
    """Number of trainable parameters."""
    return sum(p.numel() for p in model.parameters() if p.requires_grad)


# --------------------------------------------------------------------------- convenience


@torch.inference_mode()
def embed_graphs(
    model: GraphEmbedder, builder: GraphBatchBuilder, graphs: Sequence[SceneGraph],
    batch_size: int = 1024,
) -> np.ndarray:
    """Self-only embeddings of ``graphs`` as a float32 ``(n, hidden)`` array."""
    was_training = model.training
    model.eval()
    out = [np.zeros((0, model.config.hidden), dtype=np.float32)]
    for start in range(0, len(graphs), batch_size):
        out.append(model.embed_single(builder.batch(graphs[start:start + batch_size])).numpy())
    model.train(was_training)
    return np.concatenate(out)


@torch.inference_mode()
def score_graph_pairs(
    model: GraphEmbedder, builder: GraphBatchBuilder,
    text_graphs: Sequence[SceneGraph], map_graphs: Sequence[SceneGraph], batch_size: int = 1024,
) -> np.ndarray:
    """Re-rank logits of aligned (text, map) graph pairs (one text broadcasts)."""
    if len(text_graphs) == 1 and len(map_graphs) != 1:
        text_graphs = list(text_graphs) * len(map_graphs)
    if len(text_graphs) != len(map_graphs):
        raise ValueError(f"{len(text_graphs)} text graphs vs {len(map_graphs)} map graphs")
    was_training = model.training
    model.eval()
    out = [np.zeros(0, dtype=np.float32)]
    for s in range(0, len(map_graphs), batch_size):
        tb = builder.batch(text_graphs[s:s + batch_size])
        mb = builder.batch(map_graphs[s:s + batch_size])
        out.append(model.score_pairs(tb, mb).numpy())
    model.train(was_training)
    return np.concatenate(out)


# --------------------------------------------------------------------------- checkpoints

_META_SCALARS = (str, int, float, bool, type(None))


def _check_meta(value, where: str = "meta") -> None:
    if isinstance(value, _META_SCALARS):
        return
    if isinstance(value, dict):
        for k, v in value.items():
            if not isinstance(k, str):
                raise TypeError(f"{where}: keys must be str, got {type(k).__name__}")
            _check_meta(v, f"{where}[{k!r}]")
        return
    if isinstance(value, list | tuple):
        for i, v in enumerate(value):
            _check_meta(v, f"{where}[{i}]")
        return
    raise TypeError(f"{where}: {type(value).__name__} cannot go in a weights-only checkpoint")


def save_checkpoint(
    model: GraphEmbedder, path: str | os.PathLike, meta: dict | None = None
) -> Path:
    """Write state dict, config and ``meta`` to ``path`` atomically.

    ``meta`` may hold only str/int/float/bool/None, lists, tuples and
    str-keyed dicts, so that the file loads with ``weights_only=True``.
    """
    meta = dict(meta or {})
    _check_meta(meta)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {
        "format": CHECKPOINT_FORMAT,
        "config": model.config.to_dict(),
        "state_dict": {k: v.detach().cpu().clone() for k, v in model.state_dict().items()},
        "meta": meta,
    }
    with atomic_file(path) as tmp:
        torch.save(payload, tmp)
    return path


def load_checkpoint(
    path: str | os.PathLike, *, in_dim: int | None = None
) -> tuple[GraphEmbedder, dict]:
    """Load a checkpoint written by :func:`save_checkpoint` (weights only).

    Parameters
    ----------
    path
        Checkpoint file.
    in_dim
        If given, the label-vector width the caller will feed; a checkpoint
        trained on another width is refused.

    Returns
    -------
    model, meta
        The model in eval mode and the stored metadata.

    Raises
    ------
    CheckpointError
        If the file is missing, unreadable or corrupt, not a gotpr embedder
        checkpoint, or its weights do not fit its configuration.
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint not found: {path}")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - any failure to unpickle means a bad file
        raise CheckpointError(f"checkpoint {path} is corrupt or not a torch file: {exc}") from exc
    if not isinstance(payload, dict) or payload.get("format") != CHECKPOINT_FORMAT:
        raise CheckpointError(f"{path} is not a {CHECKPOINT_FORMAT} checkpoint")
    for key in ("config", "state_dict", "meta"):
        if key not in payload:
            raise CheckpointError(f"checkpoint {path} lacks {key!r}")
    try:
        config = ModelConfig.from_dict(payload["config"])
        model = GraphEmbedder(config)
    except (TypeError, ValueError) as exc:
        raise CheckpointError(f"checkpoint {path} has an invalid config: {exc}") from exc
    if in_dim is not None and config.in_dim != in_dim:
        raise CheckpointError(
            f"checkpoint {path} expects {config.in_dim}-d label vectors, caller has {in_dim}-d"
        )
    try:
        model.load_state_dict(payload["state_dict"], strict=True)
    except (RuntimeError, TypeError, AttributeError) as exc:
        raise CheckpointError(f"checkpoint {path} does not fit its model config: {exc}") from exc
    model.eval()
    return model, payload["meta"]
