"""The graph transformer: featurisation, cross module, batching, checkpoints, training.

Label vectors here are hashed random unit vectors (a deterministic fake of
the sentence model), which is all the model's mechanics need.
"""

from __future__ import annotations

import hashlib

import numpy as np
import pytest
import torch

from gotpr.errors import CheckpointError
from gotpr.model.checkpoint import load_checkpoint, save_checkpoint
from gotpr.model.features import RELATION_ID, GraphBatchBuilder
from gotpr.model.modules import (
    GraphEmbedder,
    ModelConfig,
    embed_graphs,
    n_parameters,
    score_graph_pairs,
)
from gotpr.model.train import evaluate_recall, train_embedder
from gotpr.scene.geometry import OPPOSITE, RELATIONS
from gotpr.scene.graph import SceneGraph

DIM = 24
TINY = ModelConfig(in_dim=DIM, hidden=32, heads=2, self_layers=2, edge_dim=8, head_hidden=32)


def fake_vecs(labels: list[str]) -> np.ndarray:
    rows = []
    for lab in labels:
        seed = int.from_bytes(hashlib.sha1(lab.encode()).digest()[:8], "little")
        v = np.random.default_rng(seed).standard_normal(DIM).astype(np.float32)
        rows.append(v / np.linalg.norm(v))
    return np.stack(rows) if rows else np.zeros((0, DIM), np.float32)


def random_graph(rng: np.random.Generator, n: int, key=None, vocab: int = 60) -> SceneGraph:
    labels = [f"thing{rng.integers(vocab)}" for _ in range(n)]
    edges = [
        (i, j, RELATIONS[rng.integers(len(RELATIONS))])
        for i in range(n) for j in range(i + 1, n) if rng.random() < 0.4
    ]
    return SceneGraph(labels, edges, key=key)


def noisy_text(rng: np.random.Generator, g: SceneGraph, k: int = 6) -> SceneGraph:
    """Six of the map's nodes with their edges, one label swapped, plus an observer."""
    keep = sorted(rng.choice(g.n_nodes, size=min(k, g.n_nodes), replace=False).tolist())
    pos = {old: new for new, old in enumerate(keep)}
    labels = [g.labels[i] for i in keep]
    labels[rng.integers(len(labels))] = f"thing{rng.integers(60)}"
    edges = [(pos[s], pos[d], r) for s, d, r in g.edges if s in pos and d in pos]
    obs = len(labels)
    edges += [(i, obs, RELATIONS[rng.integers(4)]) for i in range(2)]
    return SceneGraph([*labels, "observer"], edges, observer=obs, key=g.key)


def synthetic_pairs(n: int, seed: int):
    rng = np.random.default_rng(seed)
    maps = [random_graph(rng, int(rng.integers(8, 13)), key=i) for i in range(n)]
    return [(noisy_text(rng, m), m, m.key) for m in maps]


@pytest.fixture(autouse=True, scope="module")
def one_thread():
    """Tiny tensors: one thread is faster, and immune to a busy shared CPU."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture()
def builder() -> GraphBatchBuilder:
    return GraphBatchBuilder(fake_vecs)


def tiny_model(seed: int = 0, backend: str = "dense") -> GraphEmbedder:
    torch.manual_seed(seed)
    return GraphEmbedder(TINY, backend=backend).eval()


# --------------------------------------------------------------------------- featurisation


def test_builder_adds_reverse_edges_and_flags_observer(builder):
    g = SceneGraph(["parking", "school", "observer"],
                   [(0, 1, "north"), (1, 2, "near")], observer=2)
    b = builder.batch([g])
    pairs = {(int(s), int(d), RELATIONS[int(r)])
             for (s, d), r in zip(b.edge_index.T.tolist(), b.edge_attr, strict=True)}
    assert pairs == {(0, 1, "north"), (1, 0, "south"), (1, 2, "near"), (2, 1, "near")}
    assert b.is_observer.tolist() == [False, False, True]
    assert torch.all(b.x[2] == 0)
    assert torch.allclose(b.x[0], torch.from_numpy(fake_vecs(["parking"])[0]))
    assert RELATION_ID[OPPOSITE["east"]] == RELATION_ID["west"]


def test_builder_caches_label_vectors():
    calls = []

    def counting(labels):
        calls.append(list(labels))
        return fake_vecs(labels)

    b = GraphBatchBuilder(counting)
    b.batch([SceneGraph(["a", "b", "a"]), SceneGraph(["b", "c"])])
    b.batch([SceneGraph(["c", "a"])])
    assert sorted(lab for call in calls for lab in call) == ["a", "b", "c"]


def test_builder_rejects_bad_graphs(builder):
    with pytest.raises(ValueError, match="outside"):
        builder.batch([SceneGraph(["a"], [(0, 3, "north")])])
    with pytest.raises(ValueError, match="unknown relation"):
        builder.batch([SceneGraph(["a", "b"], [(0, 1, "above")])])
    with pytest.raises(ValueError, match="observer"):
        builder.batch([SceneGraph(["a"], observer=4)])


# --------------------------------------------------------------------------- cross module


@pytest.mark.parametrize("backend", ["dense", "sparse"])
def test_cross_module_passes_messages_between_graphs(builder, backend):
    model = tiny_model(backend=backend)
    text = SceneGraph(["bakery", "church", "observer"], [(0, 2, "north"), (1, 0, "east")], 2)
    map_b = SceneGraph(["bakery", "church", "parking", "tree"],
                       [(0, 1, "west"), (2, 0, "north"), (3, 2, "near")])
    relabelled = SceneGraph(["bakery", "church", "school", "tree"], map_b.edges)
    rewired = SceneGraph(map_b.labels, [(0, 1, "east"), (2, 0, "north"), (3, 2, "near")])
    tb = builder.batch([text])
    with torch.inference_mode():
        base = model.cross_embed(tb, builder.batch([map_b]))
        single = model.embed_single(tb)
        for other in (relabelled, rewired):
            out = model.cross_embed(tb, builder.batch([other]))
            node_change = (out["text_nodes"] - base["text_nodes"]).abs().max()
            assert node_change > 1e-4, "text nodes received nothing from the map graph"
            assert (out["text_vec"] - base["text_vec"]).abs().max() > 1e-4
            assert torch.equal(model.embed_single(tb), single)
        # and the other way: changing the text changes the map's cross-attended nodes
        other_text = SceneGraph(["pharmacy", "church", "observer"], text.edges, 2)
        out = model.cross_embed(builder.batch([other_text]), builder.batch([map_b]))
        assert (out["map_nodes"] - base["map_nodes"]).abs().max() > 1e-4


def test_dense_backend_equals_message_passing(builder):
    pairs = synthetic_pairs(12, seed=3)
    tb = builder.batch([t for t, _, _ in pairs])
    mb = builder.batch([m for _, m, _ in pairs])
    model = tiny_model()
    with torch.inference_mode():
        dense = model.score_pairs(tb, mb), model.embed_single(mb), model.encode_nodes(tb)
        model.backend = "sparse"
        sparse = model.score_pairs(tb, mb), model.embed_single(mb), model.encode_nodes(tb)
    for d, s in zip(dense, sparse, strict=True):
        assert torch.allclose(d, s, atol=1e-5), (d - s).abs().max()


def test_duplicate_edges_count_like_message_passing(builder):
    g = SceneGraph(["a", "b", "c"], [(0, 1, "north"), (1, 0, "south"), (0, 1, "east")])
    b = builder.batch([g])
    model = tiny_model()
    with torch.inference_mode():
        dense = model.encode_nodes(b)
        model.backend = "sparse"
        assert torch.allclose(dense, model.encode_nodes(b), atol=1e-5)


# --------------------------------------------------------------------------- batching


@pytest.mark.parametrize("backend", ["dense", "sparse"])
def test_batched_scores_equal_one_by_one(builder, backend):
    pairs = synthetic_pairs(9, seed=1)
    pairs.append((SceneGraph(["lonely"]), SceneGraph(["x", "y"]), "edge-less"))
    texts = [t for t, _, _ in pairs]
    maps = [m for _, m, _ in pairs]
    model = tiny_model(backend=backend)
    with torch.inference_mode():
        batched = model.score_pairs(builder.batch(texts), builder.batch(maps))
        alone = torch.cat([model.score_pairs(builder.batch([t]), builder.batch([m]))
                           for t, m in zip(texts, maps, strict=True)])
        emb = model.embed_single(builder.batch(maps))
        emb_alone = torch.cat([model.embed_single(builder.batch([m])) for m in maps])
    assert batched.shape == (len(pairs),)
    assert torch.allclose(batched, alone, atol=1e-5)
    assert torch.allclose(emb, emb_alone, atol=1e-5)
    assert torch.allclose(emb.norm(dim=1), torch.ones(len(maps)), atol=1e-5)


def test_one_text_broadcasts_and_index_pairs(builder):
    pairs = synthetic_pairs(5, seed=2)
    maps = [m for _, m, _ in pairs]
    text = pairs[0][0]
    model = tiny_model()
    with torch.inference_mode():
        tb, mb = builder.batch([text]), builder.batch(maps)
        broadcast = model.score_pairs(tb, mb)
        explicit = model.score_pairs(tb, mb, torch.zeros(5, dtype=torch.long), torch.arange(5))
    assert torch.allclose(broadcast, explicit)
    helper = score_graph_pairs(model, builder, [text], maps)
    assert np.allclose(helper, broadcast.numpy(), atol=1e-5)
    assert embed_graphs(model, builder, maps).shape == (5, TINY.hidden)
    with pytest.raises(ValueError, match="align"):
        model.score_pairs(builder.batch(maps[:2]), mb)


@pytest.mark.parametrize(("cross_layers", "texts_per_block"), [(1, 512), (2, 512), (1, 4)])
def test_pair_scorer_equals_score_pairs(builder, monkeypatch, cross_layers, texts_per_block):
    """PairScorer (each graph's states once, pairs in size-sorted batches, texts in
    blocks) gives score_pairs' logits for any pairing, on repeated calls (cached map
    states)."""
    from dataclasses import replace

    from gotpr.model import scoring
    from gotpr.model.scoring import PairScorer

    monkeypatch.setattr(scoring, "TEXTS_PER_BLOCK", texts_per_block)

    pairs = synthetic_pairs(14, seed=6)
    texts = [t for t, _, _ in pairs] + [SceneGraph(["lonely"]), SceneGraph([])]
    maps = [m for _, m, _ in pairs] + [SceneGraph(["x", "y"]), SceneGraph([])]
    torch.manual_seed(1)
    model = GraphEmbedder(replace(TINY, cross_layers=cross_layers)).eval()
    torch.nn.init.normal_(model.head[-1].weight)  # a trained head, not the zero init
    rng = np.random.default_rng(0)
    ti, mi = rng.integers(len(texts), size=120), rng.integers(len(maps), size=120)
    with torch.inference_mode():
        plain = model.score_pairs(builder.batch(texts), builder.batch(maps),
                                  torch.as_tensor(ti), torch.as_tensor(mi)).numpy()
    encoded = [builder.encode(m) for m in maps]
    asked: list[int] = []

    def map_encoded(rows):
        asked.extend(rows)
        return [encoded[r] for r in rows]

    scorer = PairScorer(model, builder, map_encoded, pairs_per_batch=17)
    enc_texts = [builder.encode(t) for t in texts]
    first = scorer.score(enc_texts, ti[:30], mi[:30])
    full = scorer.score(enc_texts, ti, mi)
    assert np.allclose(first, plain[:30], atol=1e-5)
    assert np.allclose(full, plain, atol=1e-5), np.abs(full - plain).max()
    assert sorted(asked) == sorted(set(mi.tolist()))  # each map cell encoded once
    assert scorer.score(enc_texts, [], []).shape == (0,)


# --------------------------------------------------------------------------- checkpoints


def _scores(model, builder, pairs):
    with torch.inference_mode():
        return model.score_pairs(builder.batch([t for t, _, _ in pairs]),
                                 builder.batch([m for _, m, _ in pairs]))


def test_checkpoint_round_trip(tmp_path, builder):
    model = tiny_model(seed=5)
    pairs = synthetic_pairs(6, seed=4)
    path = save_checkpoint(model, tmp_path / "ckpt" / "embedder.pt", {"seed": 5, "data": ["x"]})
    loaded, meta = load_checkpoint(path, in_dim=DIM)
    assert meta == {"seed": 5, "data": ["x"]}
    assert loaded.config == TINY
    assert torch.equal(_scores(model, builder, pairs), _scores(loaded, builder, pairs))
    assert [p.name for p in path.parent.iterdir()] == ["embedder.pt"]  # no temp file left


def test_checkpoint_refuses_unstorable_meta(tmp_path):
    with pytest.raises(TypeError, match="meta"):
        save_checkpoint(tiny_model(), tmp_path / "m.pt", {"when": object()})
    assert not (tmp_path / "m.pt").exists()


def test_missing_checkpoint(tmp_path):
    with pytest.raises(CheckpointError, match="not found"):
        load_checkpoint(tmp_path / "nope.pt")


def test_corrupt_checkpoint(tmp_path):
    path = tmp_path / "bad.pt"
    path.write_bytes(b"this is not a checkpoint at all")
    with pytest.raises(CheckpointError, match="corrupt"):
        load_checkpoint(path)
    good = save_checkpoint(tiny_model(), tmp_path / "good.pt")
    truncated = tmp_path / "truncated.pt"
    truncated.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(CheckpointError):
        load_checkpoint(truncated)


def test_checkpoint_with_foreign_pickle_is_refused(tmp_path):
    path = tmp_path / "pickle.pt"
    torch.save({"format": "gotpr-embedder/1", "config": object()}, path)
    with pytest.raises(CheckpointError, match="corrupt"):
        load_checkpoint(path)


def test_mismatched_checkpoint(tmp_path):
    path = save_checkpoint(tiny_model(), tmp_path / "m.pt")
    payload = torch.load(path, weights_only=True)
    payload["config"]["hidden"] = 64
    torch.save(payload, tmp_path / "shapes.pt")
    with pytest.raises(CheckpointError, match="does not fit"):
        load_checkpoint(tmp_path / "shapes.pt")
    payload["config"] = {"hidden": 32, "colour": "red"}
    torch.save(payload, tmp_path / "config.pt")
    with pytest.raises(CheckpointError, match="invalid config"):
        load_checkpoint(tmp_path / "config.pt")
    torch.save({"weights": torch.zeros(2)}, tmp_path / "other.pt")
    with pytest.raises(CheckpointError, match="not a gotpr-embedder"):
        load_checkpoint(tmp_path / "other.pt")
    with pytest.raises(CheckpointError, match="label vectors"):
        load_checkpoint(path, in_dim=384)


# --------------------------------------------------------------------------- training


@pytest.fixture(scope="module")
def trained():
    pairs = synthetic_pairs(200, seed=7)
    steps = []
    model, history = train_embedder(
        pairs, fake_vecs, epochs=6, batch_size=32, lr=3e-3, seed=0, config=TINY,
        val_pairs=pairs[:100], progress=lambda e, s, loss: steps.append((e, s, loss)),
    )
    return model, history, steps, pairs


def test_training_reduces_loss_and_retrieves(trained):
    model, history, steps, pairs = trained
    assert len(history) == 6 and len(steps) == 6 * (200 // 32)
    assert steps[0][:2] == (1, 1)
    assert history[-1]["loss"] < 0.6 * history[0]["loss"]
    last = history[-1]
    assert last["pairs_per_s"] > 0
    # 100 cells in the validation database: chance recall@1 is 0.01
    assert last["val_recall@1"] >= 0.4
    assert last["val_recall@5"] >= last["val_recall@1"]
    assert last["val_rerank_recall@1"] >= 0.4
    assert not model.training


def test_evaluate_recall_masks_same_cell(trained):
    model, _, _, pairs = trained
    b = GraphBatchBuilder(fake_vecs)
    # two texts per cell: the database still holds each cell once
    doubled = pairs[:20] + [(t, m, g) for t, m, g in pairs[:20]]
    out = evaluate_recall(model, b, doubled)
    assert out["n_cells"] == 20 and out["n_queries"] == 40


def test_training_is_deterministic():
    pairs = synthetic_pairs(48, seed=11)
    runs = [train_embedder(pairs, fake_vecs, epochs=2, batch_size=16, seed=3, config=TINY)
            for _ in range(2)]
    (m1, h1), (m2, h2) = runs
    assert [h["loss"] for h in h1] == [h["loss"] for h in h2]
    for (k, v1), v2 in zip(m1.state_dict().items(), m2.state_dict().values(), strict=True):
        assert torch.equal(v1, v2), k
    _, h3 = train_embedder(pairs, fake_vecs, epochs=2, batch_size=16, seed=4, config=TINY)
    assert [h["loss"] for h in h3] != [h["loss"] for h in h1]


def test_paper_loss_trains(builder):
    pairs = synthetic_pairs(48, seed=12)
    model, history = train_embedder(
        pairs, fake_vecs, epochs=2, batch_size=16, seed=0, config=TINY, loss="paper",
        builder=builder,
    )
    assert all(np.isfinite(h["loss"]) for h in history)
    with pytest.raises(ValueError, match="loss"):
        train_embedder(pairs, fake_vecs, epochs=1, loss="triplet")


def test_parameter_count_of_default_model():
    assert 200_000 < n_parameters(GraphEmbedder(ModelConfig())) < 1_000_000


@pytest.mark.parametrize("backend", ["dense", "sparse"])
def test_empty_graph_scores_finite(builder, backend):
    model = tiny_model(backend=backend)
    with torch.inference_mode():
        empty = builder.batch([SceneGraph([])])
        score = model.score_pairs(empty, builder.batch([SceneGraph(["a", "b"])]))
        emb = model.embed_single(empty)
    assert torch.isfinite(score).all() and torch.isfinite(emb).all()


def test_stacked_parameters_follow_the_weights(builder):
    """Without autograd the stacked projections are kept, and restacked once a weight
    changes in place (a training step, a loaded state dict)."""
    model = tiny_model()
    graphs = [random_graph(np.random.default_rng(1), 6)]
    with torch.inference_mode():
        first = model.embed_single(builder.batch(graphs))
        again = model.embed_single(builder.batch(graphs))
    assert torch.equal(first, again)
    with torch.no_grad():
        model.self_blocks[0].conv.lin_query.weight.mul_(2.0)
    with torch.inference_mode():
        changed = model.embed_single(builder.batch(graphs))
    fresh = tiny_model()
    fresh.load_state_dict(model.state_dict())
    with torch.inference_mode():
        assert torch.equal(changed, fresh.embed_single(builder.batch(graphs)))
    assert not torch.equal(changed, first)


def test_one_graph_embeds_as_in_a_batch(builder):
    """The one-graph layout of GraphEmbedder.states: the embedding it gets in a batch."""
    rng = np.random.default_rng(5)
    graphs = [random_graph(rng, n) for n in (1, 3, 9)]
    model = tiny_model()
    with torch.inference_mode():
        for g in graphs:
            alone = model.embed_single(builder.batch([g]))
            in_batch = model.embed_single(builder.batch([g, g]))[:1]
            assert torch.allclose(alone, in_batch, atol=1e-6, rtol=0)


def test_validation_hook_and_keep_best():
    pairs = synthetic_pairs(48, seed=13)
    seen = []

    def validate(model):  # a score that falls with every call: epoch 0 is the best
        seen.append({k: v.detach().clone() for k, v in model.state_dict().items()})
        return {"score": 1.0 - 0.1 * len(seen)}

    model, history = train_embedder(pairs, fake_vecs, epochs=2, batch_size=16, seed=0,
                                    config=TINY, validate=validate, keep_best="score")
    assert [h["epoch"] for h in history] == [0, 1, 2]
    assert np.isnan(history[0]["loss"]) and history[1]["loss"] > 0
    assert [round(h["score"], 3) for h in history] == [0.9, 0.8, 0.7]
    assert all(h["best_epoch"] == 0 for h in history)
    for key, value in model.state_dict().items():  # the model before training came back
        assert torch.equal(value, seen[0][key]), key
    assert not all(torch.equal(seen[0][k], seen[-1][k]) for k in seen[0])
    with pytest.raises(ValueError, match="keep_best 'nope'"):
        train_embedder(pairs, fake_vecs, epochs=1, batch_size=16, config=TINY,
                       validate=validate, keep_best="nope")


# --------------------------------------------------------------------------- node features v2


def _unit(v):
    return v / np.linalg.norm(v)


def test_term_features_mix_a_map_nodes_terms_into_its_label():
    graph = SceneGraph(labels=["cafe", "bench", "observer"], edges=[(0, 2, "north")],
                       observer=2, terms=[("coffee", "espresso", "cafe"), (), ()])
    text = SceneGraph(labels=["cafe", "coffee"], edges=[(0, 1, "near")])
    v1 = GraphBatchBuilder(fake_vecs)
    v2 = GraphBatchBuilder(fake_vecs, term_weight=0.5)
    x1, obs = v1.node_features(v1.encode(graph))
    x2, _ = v2.node_features(v2.encode(graph))
    assert obs.tolist() == [False, False, True]
    np.testing.assert_allclose(x1[:2], fake_vecs(["cafe", "bench"]), atol=1e-6)
    want = _unit(fake_vecs(["cafe"])[0]
                 + 0.5 * _unit(fake_vecs(["coffee", "espresso"]).mean(0)))  # label not twice
    np.testing.assert_allclose(x2[0], want, atol=1e-6)
    np.testing.assert_allclose(x2[1], fake_vecs(["bench"])[0], atol=1e-6)  # no terms: label
    assert not x2[2].any()  # the observer
    # parsed text has no terms: both versions read its labels, from one shared table
    t2, _ = v2.node_features(v2.encode(text))
    np.testing.assert_allclose(t2, fake_vecs(["cafe", "coffee"]), atol=1e-6)
    batch = v2.batch([graph, text])
    np.testing.assert_allclose(batch.x.numpy()[0], want, atol=1e-6)
    with pytest.raises(ValueError, match="2 term lists for 3 nodes"):
        v2.encode(SceneGraph(labels=["a", "b", "c"], terms=[(), ()]))
    with pytest.raises(ValueError, match="term_weight"):
        GraphBatchBuilder(fake_vecs, term_weight=-1)


def test_feature_version_is_stored_and_old_configs_load(tmp_path):
    v1 = ModelConfig()
    assert v1.feature_version == 1 and "term_weight" not in v1.to_dict()
    assert ModelConfig.from_dict(v1.to_dict()) == v1  # a config written before the field
    cfg = ModelConfig(**{**TINY.to_dict(), "term_weight": 0.5})
    assert cfg.feature_version == 2 and cfg.builder(fake_vecs).term_weight == 0.5
    path = save_checkpoint(GraphEmbedder(cfg), tmp_path / "v2.pt")
    net, _ = load_checkpoint(path)
    assert net.config.term_weight == 0.5
    with pytest.raises(ValueError, match="term_weight"):
        ModelConfig(term_weight=-0.1)
    # training follows the model's features; a builder of other features is refused
    pairs = synthetic_pairs(32, seed=5)
    _, history = train_embedder(pairs, fake_vecs, epochs=1, batch_size=16, config=cfg)
    assert np.isfinite(history[0]["loss"])
    with pytest.raises(ValueError, match="term_weight"):
        train_embedder(pairs, fake_vecs, epochs=1, batch_size=16, config=cfg,
                       builder=GraphBatchBuilder(fake_vecs))
