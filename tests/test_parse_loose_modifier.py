"""An adjective before a noun the chunker left out keeps its place in the label: "a main
road runs north" is a main road, not any road (``units.find_units``; real spaCy model,
texts as new writers type them)."""

from __future__ import annotations

import pytest
from test_parse_probes import check

from gotpr.text.parse import load_nlp, parse_description


@pytest.fixture(scope="module")
def nlp():
    return load_nlp()


@pytest.mark.parametrize(("text", "want"), [
    ("a main road runs to the north",
     dict(objects=["main road"], absent=["road"], rel=[("main road", "north")])),
    ("on the riverbank, main rd ~15m s",
     dict(objects=["riverbank", "main road"], absent=["road"],
          rel=[("main road", "south")], dist={"main road": 15.0})),
    ("on a footpath, bus stop ~35m s, main rd se",
     dict(objects=["footpath", "bus stop", "main road"], absent=["road"],
          rel=[("main road", "southeast"), ("bus stop", "south")])),
    ("Across it, roughly 45 m north-east, a main road runs as two one-way carriageways.",
     dict(objects=["main road"], absent=["road"], rel=[("main road", "northeast")])),
    ("on a footpath, old roman road remains ~15m sw",
     dict(objects=["roman road"], rel=[("roman road", "southwest")])),
    ("At the wet edge of the bay, marshy ground right beside me.",
     dict(objects=["marshy ground"], absent=["ground"])),
])
def test_an_adjective_before_a_loose_noun_stays_in_its_label(nlp, text, want):
    check(parse_description(text, nlp).graph, **want)


@pytest.mark.parametrize(("text", "want"), [
    # a direction word before the noun is no modifier of it
    ("bus stop just north, road to the east",
     dict(objects=["bus stop", "road"], rel=[("bus stop", "north"), ("road", "east")])),
    # descriptive adjectives stay out of a label, as inside chunks
    ("a big road runs to the north", dict(objects=["road"], rel=[("road", "north")])),
])
def test_what_a_chunk_would_drop_stays_dropped(nlp, text, want):
    check(parse_description(text, nlp).graph, **want)


@pytest.mark.parametrize(("text", "figure", "ground", "relation", "metres"), [
    ("the river about 10 m north-east of me. Across it, roughly 45 m north-east, a main "
     "road runs as two one-way carriageways.", "main road", "river", "northeast", 45.0),
    ("the river is about 10 m north of me. Across it, about 45 m north, there is a school.",
     "school", "river", "north", 45.0),
    ("the river is about 10 m north of me. Beyond it, about 45 m north, there is a school.",
     "school", "river", "north", 45.0),
])
def test_a_distance_after_a_fronted_across_it_is_the_figure_s(nlp, text, figure, ground,
                                                               relation, metres):
    # the thing across (beyond) the river takes the distance and direction after the
    # comma; the river keeps its own 10 m
    g = parse_description(text, nlp).graph
    check(g, objects=[figure, ground], rel=[(figure, relation)], dist={figure: metres,
                                                                        ground: 10.0})
    lab = [x.casefold() for x in g.labels]
    f, r = lab.index(figure), lab.index(ground)
    assert (f, r, "near") in g.edges or (r, f, "near") in g.edges, g.edges


@pytest.mark.parametrize("text", [
    "South of the main road, it's about 20 m north of me, and the river runs just beyond it.",
    "South of the main road, it's about 20 m north of me.",
])
def test_it_after_a_fronted_ground_is_that_ground(nlp, text):
    # "it" can only be the main road: the road is 20 m north, the speaker south of it,
    # and the river (named after) takes neither
    g = parse_description(text, nlp).graph
    check(g, objects=["main road"], rel=[("main road", "north")], dist={"main road": 20.0})
    lab = [x.casefold() for x in g.labels]
    road = lab.index("main road")
    assert (g.observer, road, "south") in g.edges, g.edges
    if "river" in lab:
        assert lab.index("river") not in g.distances
        assert not any(s == lab.index("river") and d == g.observer for s, d, _ in g.edges)
