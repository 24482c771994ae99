"""Person-like training pairs (issue 19): written from a real city's scene tables and read
back through the real parser; and fine-tuning from the committed checkpoint."""

import dagster as dg
import numpy as np
import pytest
import torch
from conftest import krems_region

from gotpr.model.checkpoint import load_checkpoint
from gotpr.model.human_like import HumanLikeParams, far_from, human_like_pairs
from gotpr.model.train import train_embedder
from gotpr.retrieval.paths import checkpoint_path
from gotpr.retrieval.vocabulary import name_vocabulary
from gotpr.store import warehouse as store
from gotpr.text.parse import load_nlp, parse_many

CITY = "krems_humanlike"
TABLES = ("cells", "scene_nodes", "scene_edges", "scene_node_terms")


@pytest.fixture(scope="module")
def tables(tmp_path_factory):
    region = krems_region(tmp_path_factory.mktemp("humanlike"), CITY, role="train")
    from pipelines import definitions

    assert definitions.materialize(region.defs, dg.AssetSelection.groups("city_warehouse"),
                                   partition_key=CITY).success
    return {t: store.read_table(t, CITY, region.root) for t in TABLES}


@pytest.fixture(scope="module")
def pairs(tables):
    nlp = load_nlp()
    texts = []

    def make_parse(graphs):
        names = name_vocabulary(graphs)

        def parse(batch):
            texts.extend(batch)
            return parse_many(batch, nlp, names=names)
        return parse

    train, val, stats = human_like_pairs(CITY, tables, make_parse=make_parse, per_cell=3,
                                         max_cells=40, seed=1)
    return train, val, stats, texts


def test_texts_vary_as_people_write(pairs, tables):
    train, val, stats, texts = pairs
    assert stats["texts"] == len(texts) > 20
    # about half the texts may not use names, and their words never name an object
    assert 0.25 < stats["named"] / stats["texts"] < 0.75
    assert stats["terms_used"] > 0
    assert 3 <= stats["objects"] <= 6
    names = {n for n in tables["scene_nodes"]["name"].dropna() if len(n) > 3}
    assert any(not any(n in t for n in names) for t in texts)
    assert any("m " in t for t in texts)  # stated distances


def test_pairs_are_parsed_text_graphs_with_observer_relations(pairs, tables):
    train, val, stats, _ = pairs
    got = train + val
    assert len(got) == stats["texts"] - stats["empty"] > 20
    cells = set(tables["cells"]["cell_id"].astype(int))
    for text, cell_map, key in got:
        assert text.n_nodes >= 1
        assert key.startswith(f"{CITY}:") and int(key.split(":")[1]) in cells
        assert cell_map.n_nodes >= text.n_nodes - 1 or cell_map.n_nodes > 0
    # the parser read observer-relative relations out of most texts
    with_obs = [t for t, _, _ in got if t.observer is not None and t.edges]
    assert len(with_obs) > len(got) / 2
    # partial scenes: the text graph holds far fewer objects than the map graph
    assert np.median([len(t.object_labels()) for t, _, _ in got]) <= 6


def test_dev_spots_are_kept_out(tables):
    cells = tables["cells"].sort_values("cell_id").reset_index(drop=True)
    spot = cells.iloc[len(cells) // 2]
    keep = far_from(cells, np.array([spot["lat"]]), np.array([spot["lon"]]), 100.0)
    assert not keep[len(cells) // 2] and keep.any()
    train, val, _ = human_like_pairs(CITY, {**tables, "cells": cells},
                                     make_parse=lambda g: parse_many,
                                     per_cell=1, keep=keep,
                                     params=HumanLikeParams(wrong_detail=0.0))
    used = {int(k.split(":")[1]) for _, _, k in train + val}
    assert used and not used & set(cells.loc[~keep, "cell_id"].astype(int))


def test_fine_tuning_continues_the_committed_checkpoint(pairs):
    from gotpr.labels.vectors import LabelVectors

    train, val, _, _ = pairs
    base, _ = load_checkpoint(checkpoint_path())
    again, _ = load_checkpoint(checkpoint_path())
    before = {k: v.clone() for k, v in base.state_dict().items()}
    model, history = train_embedder(train[:64], LabelVectors().vectors, epochs=1,
                                    batch_size=16, init=base, lr=1e-4)
    assert model is base and model.config == again.config and len(history) == 1
    assert any(not torch.equal(before[k], v) for k, v in model.state_dict().items())
    # the committed checkpoint itself is untouched: a fresh load gives its weights
    for k, v in load_checkpoint(checkpoint_path())[0].state_dict().items():
        assert torch.equal(v, before[k])


def test_neighbour_batches_hold_nearby_cells():
    from gotpr.model.train import _epoch_order

    rng = np.random.default_rng(0)
    pos = rng.uniform(0, 1200, size=(2048, 2))  # a dense city: ~1,400 pairs a km2
    order = _epoch_order(np.random.default_rng(1), len(pos), 64, pos)
    assert sorted(order.tolist()) == list(range(len(pos)))
    def spread(b):
        p = pos[order[b * 64:(b + 1) * 64]]
        return float(np.median(np.linalg.norm(p - p.mean(0), axis=1)))
    # tile batches (first half) cover a tile or two; random ones the whole area
    near = np.median([spread(b) for b in range(16)])
    far = np.median([spread(b) for b in range(16, 32)])
    assert near < 0.5 * far
    assert np.array_equal(_epoch_order(np.random.default_rng(1), 10, 4, None),
                          np.random.default_rng(1).permutation(10))
