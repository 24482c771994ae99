"""Dense batching: ``TransformerConv`` as padded, batched attention, and the padded layout.

Every ``TransformerConv`` of :class:`gotpr.model.modules.GraphEmbedder` runs in
one of two backends with the same weights: message passing over the edge list
(``backend="sparse"``, :mod:`gotpr.model.attention`), or the equivalent padded,
batched attention here (``backend="dense"``, the default), which is several times
faster on CPU for
graphs of a few dozen nodes; tests hold the two equal to 1e-5.
:class:`NodeStates` carries a batch's node states in either layout.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import torch
import torch.nn.functional as F
from torch import Tensor, nn

if TYPE_CHECKING:
    from gotpr.model.attention import TransformerConv
    from gotpr.model.features import GraphBatch as Batch


#: Per first layer, its stacked parameters (weak: a dropped model takes them along).
_FUSED: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def fused_linear(x: Tensor, layers: Sequence[nn.Module]) -> list[Tensor]:
    """Apply several Linear layers to the same input as one matrix product."""
    weight, bias = _fused_parameters(layers)
    return list(F.linear(x, weight, bias).split([lin.weight.shape[0] for lin in layers], -1))


def _fused_parameters(layers: Sequence[nn.Module]) -> tuple[Tensor, Tensor]:
    """The layers' weights and biases stacked; without autograd kept on the first layer.

    Stacked once and reused: stacking them per call would be the largest single op of
    embedding one query.
    The key holds each parameter's identity and version counter, so a training step
    or a loaded state dict (both write the parameters in place) stacks them afresh.
    """
    params = [p for lin in layers for p in (lin.weight, lin.bias)]
    if torch.is_grad_enabled():
        return torch.cat(params[0::2]), torch.cat(params[1::2])
    key = tuple((id(p), p.data_ptr(), p._version) for p in params)
    cache = _FUSED.setdefault(layers[0], {})
    if key not in cache:
        if len(cache) > 8:
            cache.clear()
        cache[key] = (torch.cat(params[0::2]), torch.cat(params[1::2]))
    return cache[key]


def dense_conv(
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
    if xs is xd:
        q, k, v, skip = fused_linear(xd, [conv.lin_query, conv.lin_key, conv.lin_value,
                                          conv.lin_skip])
    else:
        q, skip = fused_linear(xd, [conv.lin_query, conv.lin_skip])
        k, v = fused_linear(xs, [conv.lin_key, conv.lin_value])
    return dense_attend(conv, q, k, v, skip, edges, edge_vecs)


def dense_attend(
    conv: TransformerConv, q: Tensor, k: Tensor, v: Tensor, skip: Tensor, edges: Tensor,
    edge_vecs: Tensor | None,
) -> Tensor:
    """The attention part of :func:`dense_conv`, from projected node states.

    ``q`` and ``skip`` are ``conv.lin_query``/``conv.lin_skip`` of the destination
    nodes ``(B, Nd, heads * C)``, ``k`` and ``v`` ``conv.lin_key``/``conv.lin_value``
    of the source nodes ``(B, Ns, heads * C)``. The projections act on each node
    alone, so a caller that pairs the same graph many times (the cross module over a
    query's candidates) projects each graph once and gathers the rows per pair.
    """
    n_b, n_d, n_s = q.shape[0], q.shape[1], k.shape[1]
    heads, c = conv.heads, conv.out_channels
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


def edge_slots(batch: Batch, graph: Tensor, slot: Tensor, n_graphs: int, n_max: int) -> Tensor:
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


def _mean_pool(h: Tensor, ptr: Tensor) -> Tensor:
    """Mean of node rows per graph given CSR offsets ``ptr``; zeros for empty graphs."""
    n_graphs = ptr.numel() - 1
    counts = ptr[1:] - ptr[:-1]
    seg = torch.repeat_interleave(torch.arange(n_graphs), counts)
    out = h.new_zeros(n_graphs, h.shape[1]).index_add_(0, seg, h)
    return out / counts.clamp(min=1).unsqueeze(1).to(h.dtype)


def masked_mean(h: Tensor, mask: Tensor) -> Tensor:
    """Mean over valid rows of padded ``(G, N, F)`` states; zeros for empty graphs."""
    m = mask.unsqueeze(-1).to(h.dtype)
    return (h * m).sum(1) / m.sum(1).clamp(min=1.0)


def gather_graphs(ptr: Tensor, index: Tensor) -> tuple[Tensor, Tensor]:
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
            return masked_mean(self.padded, self.mask)
        return _mean_pool(self.flat, self.ptr)

    def to_flat(self) -> Tensor:
        if self.flat is not None:
            return self.flat
        return self.padded[self.mask]


def padding(batch: Batch) -> tuple[Tensor, Tensor, Tensor, int]:
    """Graph id, slot and padding mask of every node of a batch."""
    ptr = batch.ptr
    counts = ptr[1:] - ptr[:-1]
    n_max = max(int(counts.max()) if counts.numel() else 0, 1)  # >= 1 keeps shapes valid
    graph = torch.repeat_interleave(torch.arange(counts.numel()), counts)
    slot = torch.arange(graph.numel()) - ptr[:-1][graph]
    mask = torch.arange(n_max).unsqueeze(0) < counts.unsqueeze(1)
    return graph, slot, mask, n_max
