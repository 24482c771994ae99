"""The numpy query encoder and its helpers equal the torch embedder they were exported from."""

import math

import numpy as np
import pytest
import torch

from gotpr.errors import CheckpointError
from gotpr.model.features import GraphBatchBuilder
from gotpr.model.modules import GraphEmbedder, ModelConfig
from gotpr.model.query_encoder import QueryEncoder
from gotpr.numeric import erf, gelu, layer_norm
from gotpr.scene.graph import SceneGraph


def _label_vectors(labels):
    """Deterministic unit vectors per label (the encoder only reads the table)."""
    out = []
    for lab in labels:
        rng = np.random.default_rng(sum(map(ord, lab)) * 7919 + len(lab))
        v = rng.standard_normal(384).astype(np.float32)
        out.append(v / np.linalg.norm(v))
    return np.stack(out)


_GRAPHS = [
    # observer with objects on two sides, and two relations between one pair
    SceneGraph(labels=["observer", "cafe", "bank", "church"],
               edges=[(1, 0, "north"), (2, 0, "east"), (3, 2, "east"), (3, 2, "near")],
               observer=0),
    SceneGraph(labels=["bus stop"]),  # one node, no edges
    SceneGraph(labels=["school", "park", "pharmacy"], edges=[(0, 1, "south")]),  # isolated node
    SceneGraph(labels=["observer", "tram stop"], edges=[(1, 0, "near")], observer=0),
    SceneGraph(labels=["a", "b", "c", "d", "e", "f"],
               edges=[(i, j, rel) for i, j, rel in
                      [(0, 1, "north"), (1, 2, "west"), (2, 3, "south"), (3, 4, "east"),
                       (4, 5, "near"), (5, 0, "north"), (0, 0, "near")]]),  # self loop dropped
]


@pytest.mark.parametrize("cfg", [ModelConfig(), ModelConfig(self_layers=2, heads=4)])
@pytest.mark.parametrize("backend", ["dense", "sparse"])
def test_equals_the_torch_self_path(cfg, backend):
    torch.manual_seed(3)
    model = GraphEmbedder(cfg, backend=backend).eval()
    builder = GraphBatchBuilder(_label_vectors)
    encoder = QueryEncoder.from_model(model)
    for graph in _GRAPHS:
        with torch.inference_mode():
            want = model.embed_single(builder.batch([graph])).numpy()
        got = encoder.embed_graph(builder, graph)
        assert got.shape == want.shape == (1, cfg.hidden) and got.dtype == np.float32
        assert np.abs(got - want).max() < 1e-5, graph.labels
        assert abs(float(np.linalg.norm(got)) - 1.0) < 1e-5


def test_weights_round_trip_through_the_file(tmp_path):
    model = GraphEmbedder(ModelConfig(self_layers=2)).eval()
    builder = GraphBatchBuilder(_label_vectors)
    encoder = QueryEncoder.from_model(model)
    path = tmp_path / "query_encoder.npz"
    path.write_bytes(encoder.to_bytes())
    loaded = QueryEncoder.load(path)
    assert (loaded.heads, loaded.n_layers, loaded.norm_eps) == (2, 2, 1e-5)
    for graph in _GRAPHS:
        assert np.array_equal(loaded.embed_graph(builder, graph),
                              encoder.embed_graph(builder, graph))


def test_bad_files_are_refused_with_the_reason(tmp_path):
    with pytest.raises(CheckpointError, match="unreadable"):
        QueryEncoder.load(tmp_path / "missing.npz")
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip file")
    with pytest.raises(CheckpointError, match="unreadable"):
        QueryEncoder.load(junk)
    other = tmp_path / "other.npz"
    np.savez(other, weights=np.zeros(3))
    with pytest.raises(CheckpointError, match="is not a gotpr-query-encoder/1 file"):
        QueryEncoder.load(other)
    encoder = QueryEncoder.from_model(GraphEmbedder())
    params = dict(encoder._params)
    params.pop("single_proj.weight")
    short = tmp_path / "short.npz"
    np.savez(short, __meta__=np.array(["gotpr-query-encoder/1", "2", "1", "1e-05"]), **params)
    with pytest.raises(CheckpointError, match="single_proj.weight"):
        QueryEncoder.load(short)


def test_numeric_helpers_match_torch():
    x = np.linspace(-6, 6, 4001, dtype=np.float32)
    assert max(abs(float(e) - math.erf(float(v))) for v, e in zip(x, erf(x), strict=True)) < 1e-6
    assert erf(x).dtype == np.float32
    t = torch.from_numpy(x)
    assert np.abs(gelu(x) - torch.nn.functional.gelu(t).numpy()).max() < 1e-6
    rows = np.random.default_rng(0).standard_normal((5, 128)).astype(np.float32) * 3
    w, b = np.linspace(0.5, 1.5, 128, dtype=np.float32), np.linspace(-1, 1, 128, dtype=np.float32)
    want = torch.nn.functional.layer_norm(torch.from_numpy(rows), (128,), torch.from_numpy(w),
                                          torch.from_numpy(b), 1e-5).numpy()
    assert np.abs(layer_norm(rows, w, b, 1e-5) - want).max() < 1e-5
