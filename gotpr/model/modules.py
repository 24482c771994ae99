"""Joint-embedding graph transformer: :class:`GraphEmbedder` and its blocks.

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

Every ``TransformerConv`` (:mod:`gotpr.model.attention`, plain torch with PyG's
parameter names, so torch_geometric is never imported) runs in one of two backends with
the same weights (``backend="dense"``, the default, see :mod:`gotpr.model.batching`, or
``"sparse"``, message passing over the edge list). Many pairs that share graphs
(a query's candidates, a cell that is a candidate of many queries) are scored by
:class:`gotpr.model.scoring.PairScorer`, which runs each graph's own part once
(:meth:`_CrossBlock.project_a`, :meth:`_CrossBlock.attend`). Graphs come in as batches from
:class:`gotpr.model.features.GraphBatchBuilder`; weights go to and from disk
through :mod:`gotpr.model.checkpoint`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, fields
from typing import TYPE_CHECKING

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor, nn

from gotpr.model.attention import TransformerConv
from gotpr.model.batching import (
    NodeStates,
    bipartite_edges,
    dense_attend,
    dense_conv,
    edge_slots,
    fused_linear,
    gather_graphs,
    padding,
)
from gotpr.model.features import GraphBatchBuilder
from gotpr.scene.geometry import RELATIONS
from gotpr.scene.graph import SceneGraph

if TYPE_CHECKING:
    from gotpr.model.features import GraphBatch as Batch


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
    #: Node features: 0 is version 1 (a node reads its label's vector); > 0 is version 2
    #: (a map node with terms reads ``label + term_weight * mean(terms)``, normalised;
    #: :class:`gotpr.model.features.GraphBatchBuilder`). Left out of a version-1 config,
    #: so such checkpoints stay readable by code that predates the field.
    term_weight: float = 0.0

    def __post_init__(self):
        if not self.term_weight >= 0:
            raise ValueError(f"term_weight must be >= 0, got {self.term_weight!r}")

    @property
    def feature_version(self) -> int:
        return 2 if self.term_weight > 0 else 1

    def builder(self, label_vecs, dim: int | None = None) -> GraphBatchBuilder:
        """A :class:`GraphBatchBuilder` that makes this model's node features."""
        return GraphBatchBuilder(label_vecs, dim, term_weight=self.term_weight)

    def to_dict(self) -> dict:
        out = asdict(self)
        if not self.term_weight:
            del out["term_weight"]
        return out

    @classmethod
    def from_dict(cls, data: dict) -> ModelConfig:
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ValueError(f"unknown model config keys: {sorted(unknown)}")
        return cls(**data)


class _SelfBlock(nn.Module):
    """TransformerConv over a graph's own edges, residual + LayerNorm."""

    def __init__(self, cfg: ModelConfig):
        super().__init__()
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
        return self._out(h, dense_conv(self.conv, h, h, edges, self.conv.lin_edge(type_feat)))


class _CrossBlock(nn.Module):
    """Bipartite TransformerConv each way between the two graphs of a pair."""

    def __init__(self, cfg: ModelConfig):
        super().__init__()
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
        return self._out(ha, hb, msg_a, msg_b)

    def _out(self, ha: Tensor, hb: Tensor, msg_a: Tensor, msg_b: Tensor):
        return (
            self.norm_a(ha + self.drop(F.gelu(msg_a))),
            self.norm_b(hb + self.drop(F.gelu(msg_b))),
        )

    def project_a(self, ha: Tensor) -> list[Tensor]:
        """What the A side's nodes contribute to both directions: query and root term as
        receivers (``to_a``), key and value as senders (``to_b``), each ``(..., hidden)``.

        Each node's projections depend on that node alone, so a graph that takes part
        in many pairs is projected once (:class:`gotpr.model.scoring.PairScorer`).
        """
        return fused_linear(ha, [self.to_a.lin_query, self.to_a.lin_skip,
                                 self.to_b.lin_key, self.to_b.lin_value])

    def project_b(self, hb: Tensor) -> list[Tensor]:
        """The B side's projections: key and value for ``to_a``, query and root term for
        ``to_b``."""
        return fused_linear(hb, [self.to_a.lin_key, self.to_a.lin_value,
                                 self.to_b.lin_query, self.to_b.lin_skip])

    def attend(self, ha: Tensor, hb: Tensor, pa: Sequence[Tensor], pb: Sequence[Tensor],
               adj_ab: Tensor):
        """:meth:`dense` from the nodes' projections (``project_a(ha)``, ``project_b(hb)``)."""
        q_a, skip_a, k_b, v_b = pa
        k_a, v_a, q_b, skip_b = pb
        msg_a = dense_attend(self.to_a, q_a, k_a, v_a, skip_a, adj_ab, None)  # b -> a
        msg_b = dense_attend(self.to_b, q_b, k_b, v_b, skip_b, adj_ab.transpose(1, 2), None)
        return self._out(ha, hb, msg_a, msg_b)

    def dense(self, ha: Tensor, hb: Tensor, adj_ab: Tensor):
        """Padded ``(P, Na, F)``/``(P, Nb, F)``; boolean ``adj_ab[p, i, j]`` joins a_i, b_j."""
        return self.attend(ha, hb, self.project_a(ha), self.project_b(hb), adj_ab)


_BACKENDS = ("dense", "sparse")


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
        ``"sparse"`` runs message passing over the edge list. Both use the same weights and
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
        if value not in _BACKENDS:
            raise ValueError(f"backend must be one of {_BACKENDS}, got {value!r}")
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
        if batch.ptr.numel() == 2 and h.shape[0]:
            # One graph (a query): its nodes fill the only padded row, in order, so the
            # layout is known without building it (the same tensors, less work).
            n_max = h.shape[0]
            graph = torch.zeros(n_max, dtype=torch.long)
            slot = torch.arange(n_max)
            mask = torch.ones(1, n_max, dtype=torch.bool)
            padded = h.unsqueeze(0)
        else:
            graph, slot, mask, n_max = padding(batch)
            padded = h.new_zeros(mask.shape[0], n_max, h.shape[1])
            padded[graph, slot] = h
        edges = edge_slots(batch, graph, slot, mask.shape[0], n_max)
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
        rows_a, pa = gather_graphs(sa.ptr, a_index)
        rows_b, pb = gather_graphs(sb.ptr, b_index)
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
        return self.pair_logits(ca.pooled(), cb.pooled(), ea[a_index], eb[b_index])

    def pair_logits(self, a: Tensor, b: Tensor, ea: Tensor, eb: Tensor) -> Tensor:
        """The matching head on pooled cross-attended vectors ``a``, ``b`` of each pair,
        plus the weighted cosine of the pair's single embeddings ``ea``, ``eb``."""
        feats = torch.cat([a, b, a * b, (a - b).abs()], dim=-1)
        return self.head(feats).squeeze(-1) + self.cos_weight * (ea * eb).sum(-1)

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
