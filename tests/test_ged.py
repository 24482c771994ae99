"""Graph edit distance baseline."""

from __future__ import annotations

import time

import numpy as np
import pytest

from gotpr.labels.lexical import lexical_similarity
from gotpr.retrieval.ged import (
    bipartite_distance,
    canonical_edges,
    exact_similarity,
    ged_distance,
    ged_score,
    node_costs,
    rank_ged,
)
from gotpr.scene.graph import OBSERVER_LABEL, SceneGraph


def scene(labels, edges, key=None, observer=True) -> SceneGraph:
    if observer:
        labels = [OBSERVER_LABEL, *labels]
        edges = [(s + 1, d + 1, r) for s, d, r in edges] + [(1, 0, "north")]
    return SceneGraph(list(labels), list(edges), 0 if observer else None, key)


TEXT = scene(["pharmacy", "parking", "church"], [(1, 0, "north"), (2, 1, "east")], "text")


def test_identical_graph_scores_one_and_best():
    same = scene(["pharmacy", "parking", "church"], [(1, 0, "north"), (2, 1, "east")], "same")
    other = scene(["pharmacy", "parking", "school"], [(1, 0, "north"), (2, 1, "east")], "other")
    assert ged_score(TEXT, same) == 1.0
    assert ged_score(TEXT, other) < 1.0
    keys, scores = rank_ged(TEXT, [other, same])
    assert keys == ["same", "other"]
    assert scores[0] > scores[1]


def test_opposite_orientation_is_the_same_edge():
    flipped = scene(["pharmacy", "parking", "church"], [(0, 1, "south"), (1, 2, "west")])
    assert ged_score(TEXT, flipped) == 1.0


def test_relation_costs():
    wrong = scene(["pharmacy", "parking", "church"], [(1, 0, "north"), (2, 1, "north")])
    near = scene(["pharmacy", "parking", "church"], [(1, 0, "north"), (2, 1, "near")])
    d_wrong = ged_distance(TEXT, wrong, exact_similarity(TEXT.labels, wrong.labels))
    d_near = ged_distance(TEXT, near, exact_similarity(TEXT.labels, near.labels))
    assert d_wrong == pytest.approx(1.0)
    assert d_near == pytest.approx(0.5)


def test_label_similarity_lowers_substitution_cost():
    edges = [(1, 0, "north"), (2, 1, "east")]
    text = scene(["Apotheke", "car park", "Sparkasse"], edges)
    variant = scene(["Apotheke", "car park", "Sparkasse Karlsruhe"], edges)
    other = scene(["Apotheke", "car park", "Goethe school"], edges)
    assert ged_score(text, variant) == ged_score(text, other)  # exact labels only
    lexical = ged_score(text, variant, sim_fn=lexical_similarity)
    assert lexical > ged_score(text, other, sim_fn=lexical_similarity)
    assert lexical > 0.95


def test_observer_only_matches_observer():
    g = scene(["pharmacy"], [])
    cost = node_costs(g, g, np.ones((2, 2)))
    assert cost[0, 0] == 0 and cost[0, 1] == 1 and cost[1, 0] == 1


def test_near_never_overrides_direction():
    g = SceneGraph(["a", "b"], [(0, 1, "near"), (1, 0, "south"), (0, 1, "east")])
    assert canonical_edges(g) == {(0, 1, ): "north"}


def test_bipartite_bound_is_upper_bound():
    other = scene(["parking", "pharmacy", "bank", "bench"], [(0, 1, "east"), (2, 3, "near")])
    sim = exact_similarity(TEXT.labels, other.labels)
    bound = bipartite_distance(
        node_costs(TEXT, other, sim), canonical_edges(TEXT), canonical_edges(other)
    )
    exact = ged_distance(TEXT, other, sim, timeout_s=2.0)
    assert exact <= bound + 1e-9
    assert 0 <= ged_score(TEXT, other) <= 1


def _random_scene(rng, n, p, key=None) -> SceneGraph:
    words = ["pharmacy", "church", "parking", "school", "cafe", "bank", "bakery", "bench"]
    edges = [
        (i, j, str(rng.choice(["north", "south", "east", "west", "near"])))
        for i in range(n) for j in range(i + 1, n) if rng.random() < p
    ]
    return SceneGraph(list(rng.choice(words, n)), edges, None, key)


@pytest.mark.parametrize(("n_text", "n_map", "p"), [(14, 14, 0.4), (6, 40, 0.5), (30, 30, 0.3)])
def test_timeout_respected(n_text, n_map, p):
    rng = np.random.default_rng(n_map)
    a, b = _random_scene(rng, n_text, p), _random_scene(rng, n_map, p)
    timeout = 0.05
    start = time.perf_counter()
    score = ged_score(a, b, timeout_s=timeout)
    # An exact search on these graphs runs for minutes; a safety net of seconds shows the
    # budget cut it without timing a (possibly loaded) machine.
    assert time.perf_counter() - start < 10.0
    assert 0.0 <= score < 1.0


def test_rank_ged_k_and_empty_map_graph():
    empty = SceneGraph([], [], None, "empty")
    keys, scores = rank_ged(TEXT, [empty, TEXT], k=1, timeout_s=0)
    assert keys == ["text"] and scores[0] == 1.0
