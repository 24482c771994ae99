"""Graph-transformer attention in plain torch, weight-compatible with PyG's ``TransformerConv``.

The embedder's layers were first PyG ``TransformerConv`` modules; importing
``torch_geometric`` costs seconds, which a one-off ``gotpr locate`` cannot afford.
:class:`TransformerConv` here keeps the same parameter names and shapes
(``lin_query``, ``lin_key``, ``lin_value``, ``lin_edge``, ``lin_skip``), so existing
checkpoints load unchanged, and computes the same function (``concat=True``,
``beta=False``, ``root_weight=True``): for each destination node ``i`` and head ``h``,

    alpha_ij = softmax_j( q_i . (k_j + e_ij) / sqrt(C) )
    out_i    = sum_j alpha_ij (v_j + e_ij)  +  W_skip x_i

where ``j`` ranges over the senders of ``i``. Tests hold it equal to PyG's layer.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn


class TransformerConv(nn.Module):
    """Multi-head graph attention with optional edge features and a root (skip) term.

    Parameters
    ----------
    in_channels
        Feature size of the nodes, or ``(source, destination)`` sizes for a bipartite
        layer.
    out_channels
        Per-head output size ``C``; the output has ``heads * C`` features.
    heads
        Number of attention heads.
    edge_dim
        Size of edge features, or None for a layer without them.
    dropout
        Dropout on the attention weights during training.
    """

    def __init__(self, in_channels: int | tuple[int, int], out_channels: int, heads: int = 1,
                 edge_dim: int | None = None, dropout: float = 0.0):
        super().__init__()
        src_dim, dst_dim = (in_channels, in_channels) if isinstance(in_channels, int) \
            else in_channels
        self.heads, self.out_channels, self.dropout = heads, out_channels, dropout
        width = heads * out_channels
        self.lin_key = nn.Linear(src_dim, width)
        self.lin_query = nn.Linear(dst_dim, width)
        self.lin_value = nn.Linear(src_dim, width)
        self.lin_edge = nn.Linear(edge_dim, width, bias=False) if edge_dim else None
        self.lin_skip = nn.Linear(dst_dim, width)

    def forward(self, x: Tensor | tuple[Tensor, Tensor], edge_index: Tensor,
                edge_attr: Tensor | None = None) -> Tensor:
        """Messages along ``edge_index`` (row 0 senders, row 1 receivers).

        Returns ``(n_destination, heads * out_channels)``; a destination without
        incoming edges gets the root term only.
        """
        x_src, x_dst = (x, x) if isinstance(x, Tensor) else x
        src, dst = edge_index[0], edge_index[1]
        heads, c = self.heads, self.out_channels
        q = self.lin_query(x_dst).view(-1, heads, c)[dst]
        k = self.lin_key(x_src).view(-1, heads, c)[src]
        v = self.lin_value(x_src).view(-1, heads, c)[src]
        if self.lin_edge is not None and edge_attr is not None:
            e = self.lin_edge(edge_attr).view(-1, heads, c)
            k, v = k + e, v + e
        scores = (q * k).sum(-1) / math.sqrt(c)  # (E, H)
        alpha = _group_softmax(scores, dst, x_dst.shape[0])
        alpha = nn.functional.dropout(alpha, p=self.dropout, training=self.training)
        out = x_dst.new_zeros(x_dst.shape[0], heads, c)
        out.index_add_(0, dst, v * alpha.unsqueeze(-1))
        return out.reshape(-1, heads * c) + self.lin_skip(x_dst)


def _group_softmax(scores: Tensor, group: Tensor, n_groups: int) -> Tensor:
    """Softmax of ``scores`` rows among the rows that share a ``group`` id."""
    index = group.unsqueeze(-1).expand_as(scores)
    peak = scores.new_full((n_groups, scores.shape[1]), float("-inf"))
    # the peak only keeps exp() in range; softmax is unchanged by it, so no gradient through it
    peak = peak.scatter_reduce(0, index, scores.detach(), reduce="amax", include_self=True)
    w = torch.exp(scores - peak[group])
    total = scores.new_zeros((n_groups, scores.shape[1])).index_add_(0, group, w)
    return w / (total[group] + 1e-16)
