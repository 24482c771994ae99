"""The embedder's self-only path for one graph, in numpy: a query's vector without torch.

``candidates`` and ``hybrid`` (the default of ``gotpr locate``) need from the model only
the self-only embedding of the query graph (:meth:`GraphEmbedder.embed_single`); the
cells' vectors are in the index already. Importing torch costs more than the rest of a
one-off query (bench/bench_oneoff.py), so the cell index stores the self path's
weights as ``query_encoder.npz`` (:meth:`QueryEncoder.to_bytes`) and the query side runs
them here. The maths is that of :class:`gotpr.model.attention.TransformerConv` over the
graph's own messages (``lin_in``, the learned observer row, ``self_layers`` blocks of
attention + GELU + residual LayerNorm, mean pool, ``single_proj``, L2 normalisation);
tests hold it equal to the torch model to 1e-5.
"""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np

from gotpr.errors import CheckpointError
from gotpr.numeric import gelu, l2_normalize, layer_norm

#: File name of the exported weights inside a cell index folder.
FILE_NAME = "query_encoder.npz"

_FORMAT = "gotpr-query-encoder/1"
_CONV = ("lin_query", "lin_key", "lin_value", "lin_skip")


class QueryEncoder:
    """Self-only graph embeddings from exported weights (numpy, one graph at a time).

    Parameters
    ----------
    params
        The embedder's self-path parameters under their state-dict names.
    heads
        Attention heads of each self block.
    n_layers
        Number of self blocks.
    norm_eps
        LayerNorm epsilon of the blocks.
    """

    def __init__(self, params: dict[str, np.ndarray], heads: int, n_layers: int,
                 norm_eps: float = 1e-5):
        self.heads, self.n_layers, self.norm_eps = int(heads), int(n_layers), float(norm_eps)
        p = {k: np.ascontiguousarray(v, np.float32) for k, v in params.items()}
        self._params = p
        self._in = (p["lin_in.weight"].T.copy(), p["lin_in.bias"])
        self._observer = p["observer"]
        self._blocks = []
        for i in range(self.n_layers):
            pre = f"self_blocks.{i}."
            # one product for the four node projections (as the dense torch backend)
            w = np.concatenate([p[f"{pre}conv.{name}.weight"] for name in _CONV]).T.copy()
            b = np.concatenate([p[f"{pre}conv.{name}.bias"] for name in _CONV])
            # every relation's edge vector, once: (n_relations, heads * C)
            edge = p["rel_emb.weight"] @ p[f"{pre}conv.lin_edge.weight"].T
            self._blocks.append((w, b, edge, p[f"{pre}norm.weight"], p[f"{pre}norm.bias"]))
        self._proj = (p["single_proj.weight"].T.copy(), p["single_proj.bias"])
        self.dim = int(self._proj[0].shape[1])

    # ------------------------------------------------------------------ io
    @classmethod
    def from_model(cls, model) -> QueryEncoder:
        """Export the self path of a :class:`gotpr.model.modules.GraphEmbedder`."""
        cfg = model.config
        wanted = ("lin_in.", "observer", "rel_emb.", "self_blocks.", "single_proj.")
        params = {k: v.detach().cpu().numpy() for k, v in model.state_dict().items()
                  if k.startswith(wanted)}
        eps = model.self_blocks[0].norm.eps if cfg.self_layers else 1e-5
        return cls(params, cfg.heads, cfg.self_layers, eps)

    def to_bytes(self) -> bytes:
        """The weights as an ``.npz`` file's contents (for an index's attachments)."""
        buf = io.BytesIO()
        meta = np.array([_FORMAT, str(self.heads), str(self.n_layers), repr(self.norm_eps)])
        np.savez(buf, __meta__=meta, **self._params)
        return buf.getvalue()

    @classmethod
    def load(cls, path: str | os.PathLike) -> QueryEncoder:
        """Read weights written by :meth:`to_bytes`.

        Raises
        ------
        CheckpointError
            If the file is missing, unreadable, of another format or lacks a weight.
        """
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {k: data[k] for k in data.files}
        except (OSError, ValueError) as exc:
            raise CheckpointError(f"query encoder {path} is unreadable: {exc}") from exc
        meta = arrays.pop("__meta__", None)
        if meta is None or meta.shape != (4,) or str(meta[0]) != _FORMAT:
            raise CheckpointError(f"{path} is not a {_FORMAT} file")
        try:
            return cls(arrays, int(meta[1]), int(meta[2]), float(meta[3]))
        except KeyError as exc:
            raise CheckpointError(f"query encoder {path} lacks the weight {exc}") from exc

    # ------------------------------------------------------------------ maths
    def embed(self, x: np.ndarray, is_observer: np.ndarray, src: np.ndarray, dst: np.ndarray,
              rel: np.ndarray) -> np.ndarray:
        """The unit-length self-only embedding of one graph, ``(dim,)`` float32.

        Parameters
        ----------
        x
            ``(n_nodes, in_dim)`` label vectors (any row for observers).
        is_observer
            ``(n_nodes,)`` booleans: these nodes take the learned observer state.
        src, dst, rel
            Directed messages (both directions already present) and their relation ids.
        """
        w_in, b_in = self._in
        h = np.asarray(x, np.float32) @ w_in + b_in
        if is_observer.any():
            h[is_observer] = self._observer
        n, width = h.shape
        heads = self.heads
        c = width // heads
        scale = np.float32(1 / np.sqrt(c))
        for w, b, edge_vecs, norm_w, norm_b in self._blocks:
            q, k, v, skip = np.split(h @ w + b, 4, axis=1)
            msg = skip
            if len(src):
                e = edge_vecs[rel]
                keys = (k[src] + e).reshape(-1, heads, c)
                vals = (v[src] + e).reshape(-1, heads, c)
                scores = (q[dst].reshape(-1, heads, c) * keys).sum(-1) * scale  # (E, H)
                peak = np.full((n, heads), -np.inf, np.float32)
                np.maximum.at(peak, dst, scores)
                weight = np.exp(scores - peak[dst])
                total = np.zeros((n, heads), np.float32)
                np.add.at(total, dst, weight)
                alpha = weight / (total[dst] + np.float32(1e-16))
                out = np.zeros((n, heads, c), np.float32)
                np.add.at(out, dst, vals * alpha[:, :, None])
                msg = out.reshape(n, width) + skip
            h = layer_norm(h + gelu(msg), norm_w, norm_b, self.norm_eps)
        w_p, b_p = self._proj
        pooled = h.mean(0) if n else np.zeros(width, np.float32)
        return l2_normalize(pooled @ w_p + b_p).astype(np.float32, copy=False)

    def embed_graph(self, builder, graph) -> np.ndarray:
        """:meth:`embed` of a :class:`gotpr.scene.graph.SceneGraph`, featurised by a
        :class:`gotpr.model.features.GraphBatchBuilder`; ``(1, dim)`` like the torch path."""
        enc = builder.encode(graph)
        x, observer = builder.node_features(enc)
        return self.embed(x, observer, enc.src, enc.dst, enc.rel)[None, :]
