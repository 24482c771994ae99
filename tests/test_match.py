"""The structured matcher on hand-placed cells: labels, relations, observer, proximity."""

import numpy as np
import pandas as pd

from gotpr.retrieval.ged import exact_similarity
from gotpr.retrieval.match import (
    MatchParams,
    _kind_terms,
    _top_nodes,
    match_scores,
    matched_nodes,
    object_credits,
    split_name_and_kind,
)
from gotpr.scene.citygraphs import CityGraphs
from gotpr.scene.graph import SceneGraph


def city(cells: dict[int, list[tuple[str, float, float]]]) -> CityGraphs:
    rows = [{"city": "t", "cell_id": c, "node_id": i, "label": lab, "name": None,
             "tag_key": "amenity", "tag_value": lab, "east_m": e, "north_m": n,
             "dist_m": float(np.hypot(e, n)), "bearing": 0.0}
            for c, objs in cells.items() for i, (lab, e, n) in enumerate(objs)]
    nodes = pd.DataFrame(rows)
    frame = pd.DataFrame({"city": "t", "cell_id": list(cells), "lat": 0.0, "lon": 0.0,
                          "n_nodes": [len(v) for v in cells.values()], "split": "test"})
    edges = pd.DataFrame(columns=["city", "cell_id", "src", "dst", "relation", "dist_m"])
    return CityGraphs.from_tables("t", frame, nodes, edges)


CELLS = {
    0: [("parking", 0, 20), ("school", 0, -5), ("bench", 30, 30)],  # parking north of school
    1: [("parking", 0, -20), ("school", 0, 5), ("bench", 30, 30)],  # parking south of school
    2: [("church", 0, 0), ("bench", 10, 10), ("tree", 5, 5)],
}


def test_labels_pick_the_cells_holding_them():
    c = city(CELLS)
    scores = match_scores(SceneGraph(["church", "tree"]), c, exact_similarity)
    assert int(np.argmax(scores)) == 2


def test_relation_decides_between_cells_with_the_same_objects():
    c = city(CELLS)
    north = SceneGraph(["parking", "school"], edges=[(0, 1, "north")])
    south = SceneGraph(["parking", "school"], edges=[(0, 1, "south")])
    assert np.argmax(match_scores(north, c, exact_similarity)[:2]) == 0
    assert np.argmax(match_scores(south, c, exact_similarity)[:2]) == 1


def test_observer_relation_uses_the_position_from_the_cell_point():
    c = city(CELLS)
    graph = SceneGraph(["parking", "observer"], edges=[(0, 1, "north")], observer=1)
    scores = match_scores(graph, c, exact_similarity)
    assert scores[0] > scores[1]


def test_rare_labels_weigh_more_and_unknown_objects_score_nothing():
    c = city(CELLS)
    scores = match_scores(SceneGraph(["bench", "church"]), c, exact_similarity)
    assert int(np.argmax(scores)) == 2  # the church is rare, benches are everywhere
    none = match_scores(SceneGraph(["volcano"]), c, exact_similarity)
    assert np.allclose(none, none[0])


def test_proximity_prefers_the_cell_where_the_object_is_close():
    c = city({0: [("kiosk", 2, 2), ("tree", 40, 0)], 1: [("kiosk", 45, 0), ("tree", 2, 2)]})
    scores = match_scores(SceneGraph(["kiosk"]), c, exact_similarity)
    assert scores[0] > scores[1]
    flat = match_scores(SceneGraph(["kiosk"]), c, exact_similarity, params=MatchParams(
        far_credit=1.0))
    assert flat[0] == flat[1]


def test_sparse_match_equals_the_dense_form():
    c = city({**CELLS, 3: [("parking", 5, 5)] * 5})
    graphs = [SceneGraph(["parking", "school", "observer"], [(0, 1, "north"), (0, 2, "east")],
                         observer=2),
              SceneGraph(["bench", "tree"]), SceneGraph(["volcano"]), SceneGraph(["parking"])]
    for params in (MatchParams(), MatchParams(far_credit=1.0, max_nodes=None),
                   MatchParams(max_nodes=2, top_m=1)):
        for g in graphs:
            assert np.array_equal(match_scores(g, c, exact_similarity, params=params),
                                  match_scores(g, c, exact_similarity, params=params,
                                               dense=True))


def test_top_nodes_pick_what_argpartition_picks_ties_included():
    """Credits on a coarse grid (many ties, many zeros): the same matching nodes per row
    as ``argpartition`` (which zero-credit columns fill a row does not matter)."""
    rng = np.random.default_rng(0)
    for _ in range(200):
        shape = (rng.integers(1, 6), rng.integers(1, 40), rng.integers(4, 30))
        F = (rng.integers(0, 4, shape) * (rng.random(shape) < rng.random())).astype(
            np.float32) / 3
        plain, fast = np.argpartition(-F, 2, axis=2)[:, :, :3], _top_nodes(F, 3)
        for t in range(shape[0]):
            for c in range(shape[1]):
                want = {int(j) for j in plain[t, c] if F[t, c, j] > 0}
                assert {int(j) for j in fast[t, c] if F[t, c, j] > 0} == want


def test_relations_with_tied_nodes_score_as_with_argpartition(monkeypatch):
    """Four equally close parkings: the tie at the third node goes the way it did."""
    from gotpr.retrieval import match

    c = city({0: [("parking", 5, 5), ("parking", -5, 5), ("parking", 5, -5),
                  ("parking", -5, -5), ("school", 0, -20)],
              1: [("parking", 0, 10), ("school", 0, 0)] * 3})
    g = SceneGraph(["parking", "school", "observer"], [(0, 1, "north"), (0, 2, "east")],
                   observer=2)
    fast = match_scores(g, c, exact_similarity)
    monkeypatch.setattr(match, "_top_nodes",
                        lambda F, m: np.argpartition(-F, m - 1, axis=2)[:, :, :m])
    assert np.array_equal(fast, match_scores(g, c, exact_similarity))


def test_matched_nodes_name_the_node_each_object_found():
    c = city(CELLS)
    graph = SceneGraph(["church", "tree", "observer", "volcano"], edges=[(0, 2, "north")],
                       observer=2)
    nodes, credit = matched_nodes(graph, c, exact_similarity, [2, 0])
    assert nodes.shape == credit.shape == (3, 2)  # objects (observer left out) x rows
    assert tuple(c.pos[2, nodes[0, 0]]) == (0, 0)  # the church of cell 2
    assert tuple(c.pos[2, nodes[1, 0]]) == (5, 5)  # its tree
    assert nodes[2, 0] == -1 and credit[2, 0] == 0  # the volcano is nowhere
    assert (nodes[:, 1] == -1).all() and (credit[:, 1] == 0).all()  # cell 0 has neither
    # One object, no relation: the match score is that object's credit.
    alone = SceneGraph(["tree"])
    _, credit = matched_nodes(alone, c, exact_similarity, np.arange(3))
    assert np.allclose(credit[0], match_scores(alone, c, exact_similarity), atol=1e-6)


def test_relations_are_checked_on_every_cell_tied_at_the_head_cut():
    """A scene of common things matches many cells equally: the relation stage must see
    all of them, not the first ``relation_rows`` in cell order (issue 21)."""
    cells = {c: [("house", 0, -20)] for c in range(6)}  # a house south of the point ...
    cells[5] = [("house", 0, 20)]  # ... except in the last cell, where it is north
    c = city(cells)
    graph = SceneGraph(["house", "observer"], edges=[(0, 1, "north")], observer=1)
    scores = match_scores(graph, c, exact_similarity, params=MatchParams(relation_rows=2))
    assert int(np.argmax(scores)) == 5
    assert np.allclose(scores[:5], scores[0])


def _named_city() -> CityGraphs:
    """One cell: an archive building and a tram stop both called "Kansallisarkisto", and a
    street "Snellmaninkatu"; terms as the build writes them (names and kinds)."""
    objs = [("way", 1, "Kansallisarkisto", "building", 0.0, 5.0),
            ("node", 2, "Kansallisarkisto", "tram_stop", 30.0, -30.0),
            ("way", 3, "Snellmaninkatu", "residential", 35.0, 0.0)]
    nodes = pd.DataFrame([{"city": "t", "cell_id": 0, "node_id": i, "osm_type": t,
                           "osm_id": oid, "label": name, "name": name, "tag_key": "x",
                           "tag_value": kind, "east_m": e, "north_m": n,
                           "dist_m": float(np.hypot(e, n)), "bearing": 0.0}
                          for i, (t, oid, name, kind, e, n) in enumerate(objs)])
    terms = pd.DataFrame([
        {"osm_type": "way", "osm_id": 1, "term": "building", "kind": "kind"},
        {"osm_type": "node", "osm_id": 2, "term": "tram stop", "kind": "kind"},
        {"osm_type": "way", "osm_id": 3, "term": "street", "kind": "kind"}])
    frame = pd.DataFrame({"city": "t", "cell_id": [0], "lat": 0.0, "lon": 0.0,
                          "n_nodes": [3], "split": "test"})
    edges = pd.DataFrame(columns=["city", "cell_id", "src", "dst", "relation", "dist_m"])
    return CityGraphs.from_tables("t", frame, nodes, edges, terms)


def test_a_name_and_a_kind_find_the_node_holding_both():
    c = _named_city()
    assert bool(c.term_is_name[c.terms.index("Kansallisarkisto")])
    kinds, spotter = _kind_terms(c)
    assert split_name_and_kind("Kansallisarkisto tram stop", kinds, spotter) == (
        "Kansallisarkisto", ["tram stop"])
    assert split_name_and_kind("Hotel Kansallisarkisto", kinds | {"hotel"}, spotter) == (
        "Kansallisarkisto", ["Hotel"])
    # kind words only, or a name part that names nothing of the city: no split
    assert split_name_and_kind("street building", kinds, spotter) is None
    assert split_name_and_kind("main street", kinds, spotter) is None
    text = SceneGraph(["Kansallisarkisto tram stop", "Kansallisarkisto building"])
    flat = MatchParams(far_credit=1.0)  # distance left out
    nodes, credit = matched_nodes(text, c, exact_similarity, [0], flat)
    assert nodes[:, 0].tolist() == [1, 0]  # each finds the node of its kind
    np.testing.assert_allclose(credit[:, 0], [1.0, 1.0])
    # the building of that name still earns the name-only share for the tram stop
    only = matched_nodes(SceneGraph(["Kansallisarkisto tram stop"]), c, exact_similarity, [0],
                         MatchParams(name_only_credit=0.5, max_nodes=1, far_credit=1.0))[1]
    np.testing.assert_allclose(only[0, 0], 0.5)


def test_a_kind_with_a_generic_head_is_a_kind_said_and_its_name_weighs_as_the_name():
    # "the Badearena swimming place": the kind word and a head noun that says no kind
    c = _named_city()
    kinds, spotter = _kind_terms(c)
    assert split_name_and_kind("Kansallisarkisto tram stop place", kinds, spotter) == (
        "Kansallisarkisto", ["tram stop place"])
    assert split_name_and_kind("tram stop place", kinds, spotter) is None  # no name part
    # the whole label spells no term; its name part does, and it weighs as that name
    text = SceneGraph(["Kansallisarkisto tram stop place", "Kansallisarkisto"])
    objects, weight, best = object_credits(text, c, exact_similarity, MatchParams())
    assert weight[0] > 0.1  # not the 1e-3 of a label that matches nothing
    np.testing.assert_allclose(weight[0], weight[1])
    assert best[0].max() > 0


def test_a_named_street_of_several_ways_is_seen_at_its_nearest_piece():
    # cell 0: the street's nearest way 5 m north, another way of it 20 m southwest;
    # cell 1: the street 15 m southwest only
    objs = {0: [("way", 1, 0.0, 5.0), ("way", 2, -14.0, -14.0)], 1: [("way", 1, -10.0, -11.0)]}
    nodes = pd.DataFrame([{"city": "t", "cell_id": c, "node_id": i, "osm_type": t,
                           "osm_id": oid, "label": "Hauptstrasse", "name": "Hauptstrasse",
                           "tag_key": "highway", "tag_value": "residential", "east_m": e,
                           "north_m": n, "dist_m": float(np.hypot(e, n)), "bearing": 0.0}
                          for c, rows in objs.items() for i, (t, oid, e, n) in enumerate(rows)])
    frame = pd.DataFrame({"city": "t", "cell_id": [0, 1], "lat": 0.0, "lon": 0.0,
                          "n_nodes": [2, 1], "split": "test"})
    edges = pd.DataFrame(columns=["city", "cell_id", "src", "dst", "relation", "dist_m"])
    c = CityGraphs.from_tables("t", frame, nodes, edges)
    np.testing.assert_allclose(c.line_positions()[0, 1], [0.0, 5.0])  # at the nearest piece
    np.testing.assert_allclose(c.pos[0, 1], [-14.0, -14.0])  # positions themselves kept
    text = SceneGraph(["Hauptstrasse", "observer"], edges=[(0, 1, "south"), (0, 1, "west")],
                      observer=1)
    scores = match_scores(text, c, exact_similarity, params=MatchParams(far_credit=1.0))
    assert scores[1] > scores[0]
