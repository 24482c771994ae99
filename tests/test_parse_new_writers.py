"""The parse of real ``tune`` rows by the new writers (bench/data/human_hurried,
human_more, human_fresh) that the ``nfnew`` fixes read right: each reading agrees with
what OSM has at the row's spot (``bench/osm_around.py REGION LAT LON``, quoted per case).
Real spaCy model, the rows' own text."""

from __future__ import annotations

import pytest

from gotpr.evaluate import human
from gotpr.text.parse import load_nlp, parse_description


@pytest.fixture(scope="module")
def nlp():
    return load_nlp()


def _row(set_name: str, row_id: str):
    q = human.load_set(human.set_path(set_name))
    row = q[q["id"] == row_id].iloc[0]
    assert row["split"] == "tune"  # check rows are never read one by one
    return row


def _graph(nlp, set_name: str, row_id: str):
    return parse_description(_row(set_name, row_id)["text"], nlp).graph


def _edges(g) -> set[tuple[str, str, str]]:
    lab = [x.casefold() for x in g.labels]
    return {(lab[s], r, lab[d]) for s, d, r in g.edges}


def _dist(g, label: str) -> float | None:
    return g.distances.get([x.casefold() for x in g.labels].index(label))


def test_hli_014_main_road_keeps_main(nlp):
    # "... bus stop ~35m s, main rd se": a primary road 44 m south-east of the spot;
    # "road" alone would be any way, the footpath the speaker stands on included
    g = _graph(nlp, "hurried", "hli-014")
    labels = [x.casefold() for x in g.labels]
    assert "main road" in labels and "road" not in labels
    obs = labels[g.observer]
    assert {("main road", "south", obs), ("main road", "east", obs)} <= _edges(g)


def test_he_m15_marshy_ground_is_whole(nlp):
    # "marshy ground right beside me": reaching the matcher as "ground" it read like
    # "playground" (0.90) and took the answer to a playground 610 m off
    labels = [x.casefold() for x in _graph(nlp, "more", "he-m15").labels]
    assert "marshy ground" in labels and "ground" not in labels


def test_an_f08_the_road_across_the_river_takes_its_own_distance(nlp):
    # OSM at the spot: Valira del Nord 12 m NE, the one-way primary carriageways 45-49 m
    # NE; the river used to take the road's 45 m
    g = _graph(nlp, "fresh", "an-f08")
    assert _dist(g, "river") == 10.0
    assert _dist(g, "main road") == 45.0
    obs = [x.casefold() for x in g.labels][g.observer]
    assert {("main road", "north", obs), ("main road", "east", obs)} <= _edges(g)


def test_he_f06_the_bin_and_trees_are_the_footpath_s(nlp):
    # "gravel footpth ~40m se w/ a bin n a couple trees, low wall s abt 50m": the bin and
    # the trees are with the footpath (south-east, 40 m), not with the wall (south, 50 m)
    g = _graph(nlp, "fresh", "he-f06")
    labels = [x.casefold() for x in g.labels]
    path = next(x for x in labels if "footp" in x)
    obs = labels[g.observer]
    for thing in ("bin", "couple trees"):
        assert (thing, "near", path) in _edges(g)
        assert (thing, "east", obs) in _edges(g)
        assert _dist(g, thing) == 40.0
    assert _dist(g, "low wall") == 50.0


def test_an_m15_it_is_the_main_road(nlp):
    # OSM at the spot: Avinguda de Tarragona (primary) 21 m N, the Gran Valira 34-41 m N
    # beyond it; the speaker is south of the road, the river takes no distance of its own
    g = _graph(nlp, "more", "an-m15")
    labels = [x.casefold() for x in g.labels]
    obs = labels[g.observer]
    assert ("main road", "north", obs) in _edges(g)
    assert (obs, "south", "main road") in _edges(g)
    assert _dist(g, "main road") == 20.0
    assert _dist(g, "river") is None
