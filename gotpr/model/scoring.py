"""Scoring many (text, map) pairs with the joint model, each graph's own work done once.

:meth:`gotpr.model.modules.GraphEmbedder.score_pairs` takes one batch per side and
recomputes the self module for every graph of it, so a query scored against its ten
candidates, or a city cell that is a candidate of a thousand queries, is encoded
again for every pair. Only the cross module needs the pair; the self-module node
states, the single embedding and the first cross layer's per-node projections of a
graph depend on that graph alone. :class:`PairScorer` therefore

* computes those once per graph (map cells once per city, kept in a
  :class:`StateCache`; text graphs once per call), in batches sorted by node count
  so that little is padded;
* runs the cross module and the head over all pairs in dense batches of pairs of
  similar size, gathering each pair's rows from the per-graph states.

The maths is the dense backend's, term by term (tests hold the scores equal to
``score_pairs`` to 1e-5). States are computed in eval mode; a cache belongs to one
model with fixed weights.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import torch
from torch import Tensor

from gotpr import cancel
from gotpr.model.batching import masked_mean
from gotpr.model.features import EncodedGraph, GraphBatchBuilder
from gotpr.model.modules import GraphEmbedder

#: Graphs per self-module batch when filling states.
_GRAPHS_PER_BATCH = 256
#: Pairs per cross-module batch: large enough to amortise the per-call overhead of
#: a dozen small ops, small enough to stay in cache (bench/bench_pairs.py).
PAIRS_PER_BATCH = 256
#: Text graphs whose states are held at once (their pairs are scored block by block).
TEXTS_PER_BLOCK = 512


class StateCache:
    """Per-graph rows of self-module states and first-cross-layer projections.

    Five row stores (the states and the four projections of :meth:`_CrossBlock.project_a`
    or ``project_b``), kept apart so that a gathered batch is contiguous. Row 0 of
    each store is a zero row that padded slots point at; graph ``key``'s nodes occupy
    rows ``start[key] .. start[key] + n[key]``. The stores grow geometrically, so
    filling them a few graphs at a time stays linear.

    Parameters
    ----------
    model
        The embedder (in eval mode while filling).
    builder
        Collates encoded graphs into batches.
    side
        ``"a"`` (text side of a pair) or ``"b"`` (map side): which projections of the
        first cross block are stored beside the states.
    """

    def __init__(self, model: GraphEmbedder, builder: GraphBatchBuilder, side: str):
        self.model, self.builder, self.side = model, builder, side
        width = model.config.hidden
        self._stores = [torch.zeros(64, width) for _ in range(5)]  # states, 4 projections
        self._emb = torch.zeros(64, width)
        self._used, self._graphs = 1, 0
        self._start: dict[int, int] = {}
        self._count: dict[int, int] = {}
        self._slot: dict[int, int] = {}  # key -> row of _emb

    def __len__(self) -> int:
        return len(self._start)

    def __contains__(self, key: int) -> bool:
        return key in self._start

    @torch.inference_mode()
    def fill(self, keys: Sequence[int], encoded: Sequence[EncodedGraph]) -> None:
        """Compute and store the graphs ``keys`` not stored yet (``encoded[i]`` is key i's)."""
        todo = list({k: e for k, e in zip(keys, encoded, strict=True)
                     if k not in self._start}.items())
        if not todo:
            return
        todo.sort(key=lambda ke: ke[1].n_nodes)  # similar sizes pad little
        model = self.model
        block = model.cross_blocks[0] if len(model.cross_blocks) else None
        for s in range(0, len(todo), _GRAPHS_PER_BATCH):
            chunk = todo[s:s + _GRAPHS_PER_BATCH]
            states = model.states(self.builder.collate([e for _, e in chunk]))
            h = states.to_flat()
            if block is None:
                proj = [torch.zeros_like(h) for _ in range(4)]
            else:
                proj = block.project_a(h) if self.side == "a" else block.project_b(h)
            self._append([k for k, _ in chunk], [e.n_nodes for _, e in chunk],
                         [h, *proj], model.single_from_states(states))

    def _append(self, keys: list[int], counts: list[int], rows: list[Tensor],
                emb: Tensor) -> None:
        n = rows[0].shape[0]
        for i, part in enumerate(rows):
            self._stores[i] = _ensure(self._stores[i], self._used + n)
            self._stores[i][self._used:self._used + n] = part
        self._emb = _ensure(self._emb, self._graphs + len(keys))
        self._emb[self._graphs:self._graphs + len(keys)] = emb
        for k, c in zip(keys, counts, strict=True):
            self._start[k], self._count[k] = self._used, c
            self._slot[k] = self._graphs
            self._used += c
            self._graphs += 1

    def layout(self, keys: Sequence[int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Start row, node count and embedding row of each of ``keys`` (all stored)."""
        return (np.fromiter((self._start[k] for k in keys), np.int64, len(keys)),
                np.fromiter((self._count[k] for k in keys), np.int64, len(keys)),
                np.fromiter((self._slot[k] for k in keys), np.int64, len(keys)))

    def gather(self, start: Tensor, count: Tensor) -> tuple[list[Tensor], Tensor]:
        """States and projections, each padded ``(P, N, hidden)``, of the graphs given
        by start row and count, and their ``(P, N)`` mask; N is the largest count (>= 1)."""
        n_max = max(int(count.max()) if count.numel() else 0, 1)
        slots = torch.arange(n_max)
        mask = slots.unsqueeze(0) < count.unsqueeze(1)
        index = torch.where(mask, start.unsqueeze(1) + slots, 0).reshape(-1)
        shape = (len(start), n_max, -1)
        return [store.index_select(0, index).view(shape) for store in self._stores], mask

    def embeddings(self, slot: Tensor) -> Tensor:
        return self._emb.index_select(0, slot)


def _ensure(store: Tensor, size: int) -> Tensor:
    """``store`` with room for ``size`` rows (doubled when it must grow)."""
    if size <= store.shape[0]:
        return store
    grown = store.new_zeros(max(size, 2 * store.shape[0]), store.shape[1])
    grown[:store.shape[0]] = store
    return grown


class PairScorer:
    """Joint-model logits of many (text, map) pairs; map-cell states cached across calls.

    Parameters
    ----------
    model, builder
        The embedder and the batch builder the cell index was built with.
    map_encoded
        ``map_encoded(rows) -> list[EncodedGraph]``: the encoded map graphs of cell
        rows (the Retriever's cache); called only for rows not cached yet.
    pairs_per_batch
        Pairs per cross-module batch.
    """

    def __init__(self, model: GraphEmbedder, builder: GraphBatchBuilder,
                 map_encoded: Callable[[Sequence[int]], list[EncodedGraph]],
                 pairs_per_batch: int = PAIRS_PER_BATCH):
        self.model, self.builder = model, builder
        self.map_encoded = map_encoded
        self.pairs_per_batch = pairs_per_batch
        self.maps = StateCache(model, builder, "b")

    @torch.inference_mode()
    def score(self, texts: Sequence[EncodedGraph], text_index, rows,
              progress: Callable[[int, int], None] | None = None) -> np.ndarray:
        """Logits of the pairs ``(texts[text_index[p]], map row rows[p])``, float32.

        ``progress(done, total)`` is called after each batch of pairs.
        """
        text_index = np.asarray(text_index, np.int64)
        rows = np.asarray(rows, np.int64)
        if text_index.shape != rows.shape:
            raise ValueError("text_index and rows must have the same length")
        n_pairs = len(rows)
        if n_pairs == 0:
            return np.zeros(0, np.float32)
        was_training = self.model.training
        if was_training:  # eval() walks every submodule: not on every query
            self.model.eval()
        try:
            return self._score(texts, text_index, rows, progress)
        finally:
            if was_training:
                self.model.train()

    def _score(self, texts, text_index, rows, progress) -> np.ndarray:
        uniq = np.unique(rows).tolist()
        missing = [r for r in uniq if r not in self.maps]
        if missing:
            self.maps.fill(missing, self.map_encoded(missing))
        out = np.empty(len(rows), np.float32)
        # Text states live for one block of texts: the evaluation's 6,000 queries at once
        # would hold ~120 MB of them; a block's pairs are all its texts ever take part in.
        used = np.unique(text_index)
        done = 0
        for s in range(0, len(used), TEXTS_PER_BLOCK):
            block = used[s:s + TEXTS_PER_BLOCK]
            pairs = np.flatnonzero(np.isin(text_index, block)) if len(used) > len(block) \
                else np.arange(len(rows))
            text_cache = StateCache(self.model, self.builder, "a")
            text_cache.fill(block.tolist(), [texts[i] for i in block.tolist()])
            for sel in self._batches(text_cache, text_index[pairs], rows[pairs]):
                out[pairs[sel[0]]] = sel[1]
                done += len(sel[0])
                if progress:
                    progress(done, len(rows))
        return out

    def _batches(self, text_cache: StateCache, text_index: np.ndarray, rows: np.ndarray):
        """Yield (pair positions, logits) per dense batch of pairs of similar sizes."""
        model = self.model
        a_start, a_count, a_slot = text_cache.layout(text_index.tolist())
        b_start, b_count, b_slot = self.maps.layout(rows.tolist())
        # Pairs of similar sizes side by side: each batch pads to its own largest graphs.
        order = np.lexsort((a_count, b_count))
        for s in range(0, len(order), self.pairs_per_batch):
            cancel.check()  # a request's budget or its client's hang-up stops it here
            sel = order[s:s + self.pairs_per_batch]
            xa, ma = text_cache.gather(torch.from_numpy(a_start[sel]),
                                       torch.from_numpy(a_count[sel]))
            xb, mb = self.maps.gather(torch.from_numpy(b_start[sel]),
                                      torch.from_numpy(b_count[sel]))
            ha, pa = xa[0], xa[1:]
            hb, pb = xb[0], xb[1:]
            adj = ma.unsqueeze(2) & mb.unsqueeze(1)
            blocks = list(model.cross_blocks)
            if blocks:
                ha, hb = blocks[0].attend(ha, hb, pa, pb, adj)
            for block in blocks[1:]:
                ha, hb = block.dense(ha, hb, adj)
            logits = model.pair_logits(
                masked_mean(ha, ma), masked_mean(hb, mb),
                text_cache.embeddings(torch.from_numpy(a_slot[sel])),
                self.maps.embeddings(torch.from_numpy(b_slot[sel])))
            yield sel, logits.numpy()
