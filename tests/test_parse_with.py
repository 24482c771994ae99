"""Things said *with* another object are placed where that object is (``_with.py``).

The real spaCy model; each text is one a new user might write.
"""

from __future__ import annotations

import pytest

from gotpr.text.parse import load_nlp, parse_description


@pytest.fixture(scope="module")
def nlp():
    return load_nlp()


def _node(graph, label: str) -> int:
    return next(i for i, lab in enumerate(graph.labels) if lab == label)


def _edges_of(graph, node: int) -> set[tuple[str, str, str]]:
    lab = graph.labels
    return {(lab[s], r, lab[d]) for s, d, r in graph.edges if node in (s, d)}


def test_a_list_after_with_is_where_its_host_is(nlp):
    g = parse_description("About 40 m south there's a barrier gate with an information "
                          "board and a map.", nlp).graph
    obs = g.labels[g.observer]
    for label in ("information board", "map"):
        n = _node(g, label)
        assert (label, "near", "barrier gate") in _edges_of(g, n)
        assert (label, "south", obs) in _edges_of(g, n)
        assert g.distances[n] == 40.0


def test_shorthand_with_takes_direction_and_distance(nlp):
    g = parse_description("metro entrence like 20m e w/ a lift", nlp).graph
    lift = _node(g, "lift")
    assert (("lift", "near", "metro entrence") in _edges_of(g, lift)
            or ("metro entrence", "near", "lift") in _edges_of(g, lift))
    assert ("lift", "east", g.labels[g.observer]) in _edges_of(g, lift)
    assert g.distances[lift] == 20.0


def test_its_own_relation_is_kept_alone(nlp):
    g = parse_description("On Carrer Ciutat de Sabadell, with a car park right on the west "
                          "side and a little pond just east.", nlp).graph
    park = _node(g, "car park")
    assert all(r != "near" or "Carrer" not in s + d for s, r, d in _edges_of(g, park))
    assert ("car park", "west", g.labels[g.observer]) in _edges_of(g, park)


def test_a_new_clause_after_comma_and_is_not_listed(nlp):
    g = parse_description("There's a crossing with a traffic island, and Heiligkreuz and "
                          "Aulestrasse leave the roundabout to the east.", nlp).graph
    island = _node(g, "traffic island")
    assert ("traffic island", "near", "crossing") in _edges_of(g, island) or \
        ("crossing", "near", "traffic island") in _edges_of(g, island)
    for i, lab in enumerate(g.labels):
        if lab.startswith(("Heiligkreuz", "Aulestrasse")):
            assert not any("crossing" in (s, d) for s, _, d in _edges_of(g, i))


def test_no_object_before_with_in_the_clause(nlp):
    g = parse_description("I'm here. With a bench just north of me.", nlp).graph
    bench = _node(g, "bench")
    assert ("bench", "north", g.labels[g.observer]) in _edges_of(g, bench)
    assert all(r != "near" for _, r, _ in _edges_of(g, bench))


def test_a_closed_with_list_is_not_the_next_item_s(nlp):
    # "with a bin and a couple trees" closes at its "and"; the wall after the comma has
    # its own direction and distance, which the bin and the trees do not take
    g = parse_description("gravel footpth ~40m se w/ a bin n a couple trees, low wall s abt "
                          "50m", nlp).graph
    obs = g.labels[g.observer]
    path = next(lab for lab in g.labels if "footp" in lab)
    for label in ("bin", "couple trees"):
        n = _node(g, label)
        assert (label, "near", path) in _edges_of(g, n)
        assert (label, "south", obs) in _edges_of(g, n)
        assert (label, "east", obs) in _edges_of(g, n)
        assert g.distances[n] == 40.0
    assert g.distances[_node(g, "low wall")] == 50.0


def test_an_open_with_list_goes_on_past_its_comma(nlp):
    # no "and" before the comma: the list goes on, and the direction after its last
    # item is every item's, as before
    g = parse_description("a park with a pond, a bench and a fountain to the north", nlp).graph
    obs = g.labels[g.observer]
    for label in ("pond", "bench", "fountain"):
        assert (label, "north", obs) in _edges_of(g, _node(g, label))
