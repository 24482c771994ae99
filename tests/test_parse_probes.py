"""The parser on short probe descriptions, typed in a hurry and written with care: the
objects, relations to the speaker and distances each must give (real spaCy model).

Each case lists what the parse must hold (``objects``: labels that are nodes; ``rel``:
``(label, relation)`` edges to the observer, a diagonal given as its two axes; ``dist``:
metres per label) and what it must not (``absent``: labels that are no node)."""

from __future__ import annotations

import pytest

from gotpr.scene.graph import OBSERVER_LABEL
from gotpr.text.parse import NameVocabulary, load_nlp, parse_description


@pytest.fixture(scope="module")
def nlp():
    return load_nlp()


@pytest.fixture(scope="module")
def names():
    from gotpr.retrieval.vocabulary import english_words

    return NameVocabulary(
        ["Hakaniemen torikatu", "Hakaniemi", "Mitterweg", "Robinson Park",
         "Avinguda de Tarragona", "Carrer Esteve Dolsa Pujol"],
        common=["bus stop", "restaurant", "car park", "pharmacy", "street", "church",
                "bridge", "parking", "school", "supermarket", "building", "house"],
        english=english_words())


def _axes(relation: str) -> tuple[str, ...]:
    for ns in ("north", "south"):
        for ew in ("east", "west"):
            if relation == ns + ew:
                return ns, ew
    return (relation,)


def check(graph, objects=(), rel=(), dist=None, absent=(), not_rel=()):
    labels = [lab.casefold() for lab in graph.labels]
    for lab in objects:
        assert lab.casefold() in labels, (lab, graph.labels)
    for lab in absent:
        assert lab.casefold() not in labels, (lab, graph.labels)
    edges = {(graph.labels[s].casefold(), r) for s, d, r in graph.edges if d == graph.observer}
    edges |= {(graph.labels[d].casefold(), r) for s, d, r in graph.edges
              if s == graph.observer and r == "near"}
    for lab, relation in rel:
        for axis in _axes(relation):
            assert (lab.casefold(), axis) in edges, (lab, axis, sorted(edges))
    for lab, relation in not_rel:
        assert (lab.casefold(), relation) not in edges, (lab, relation, sorted(edges))
    for lab, metres in (dist or {}).items():
        node = labels.index(lab.casefold())
        assert graph.distances.get(node) == pytest.approx(metres), (lab, graph.distances)


# --- from the fresh set's diagnosis ------------------------------------------------------

COLON_AND_ACCESS = [
    ("The nearest things are 50 m or more to the south-east: Hakaniemen torikatu, closed "
     "to cars, with the Hakaniemi bus stop and its shelter, a tree, and a low one-storey "
     "building to the south.",
     dict(objects=["Hakaniemen torikatu", "Hakaniemi bus stop", "tree"], absent=["cars"],
          rel=[("Hakaniemen torikatu", "southeast"), ("Hakaniemi bus stop", "southeast"),
               ("tree", "southeast"), ("low one-storey building", "south")],
          not_rel=[("low one-storey building", "east")],
          dist={"Hakaniemi bus stop": 50.0, "tree": 50.0})),
    ("To the north: a bakery, a bank and a school.",
     dict(rel=[("bakery", "north"), ("bank", "north"), ("school", "north")])),
    ("the road is closed for traffic, a cafe north of me",
     dict(objects=["road", "cafe"], absent=["traffic"], rel=[("cafe", "north")])),
]


FRONTED = [
    ("The B3 dual carriageway is 25-35 m north of me, and beyond it to the north-west, "
     "about 55 m off, is Robinson Park.",
     dict(rel=[("B3 dual carriageway", "north"), ("Robinson Park", "northwest")],
          not_rel=[("B3 dual carriageway", "west")],
          dist={"B3 dual carriageway": 35.0, "Robinson Park": 55.0})),
    ("South of me, a bakery.", dict(rel=[("bakery", "south")])),
    ("behind me to the south, a bank to the east",
     dict(rel=[("bank", "east")], not_rel=[("bank", "south")])),
]


WORDS = [
    ("houses area, side st rite w of me n a one way st sw",
     dict(objects=["one-way street"], absent=["way street"],
          rel=[("one-way street", "southwest")])),
    ("on c/ esteve dolsa pujol, av de tarragona (cg-1) ~45m n, woods s abt 45m",
     dict(absent=["cg-1"], rel=[("Avinguda de Tarragona", "north")],
          dist={"Avinguda de Tarragona": 45.0, "woods": 45.0})),
    ("A row of trees and a cycle path are a few metres to the south-east, there are woods "
     "on both sides",
     dict(objects=["row of trees", "woods"], absent=["row", "trees", "sides"],
          rel=[("row of trees", "southeast"), ("woods", "near")])),
    ("The main road is 20-25 m west with bus stops on both sides and a supermarket across "
     "it about 30 m west",
     dict(absent=["sides"], rel=[("main road", "west"), ("supermarket", "west")],
          dist={"main road": 25.0, "supermarket": 30.0})),
]


STAND_INS = [
    ("Between big buildings: one just north of me, an eight-storey one to the north-west "
     "and a ten-storey office block about 50 m north-east.",
     dict(objects=["building", "eight-storey building"], absent=["eight-storey"],
          rel=[("building", "north"), ("eight-storey building", "northwest")])),
    ("Small streets all around: one about 20 m south-south-west, others about 40 m north, "
     "east and south.",
     dict(objects=["street", "streets"], absent=["others"],
          rel=[("street", "south"), ("streets", "north"), ("streets", "east")],
          dist={"street": 20.0})),
    ("Two hairdressers, one south and one east",
     dict(rel=[("hairdresser", "south"), ("hairdresser", "east")])),
    ("no one is here, a cafe is one of the shops north of me",
     dict(absent=["one", "shop"])),
    ("some 3 or 4 m north, a bench", dict(rel=[("bench", "north")], dist={"bench": 4.0})),
]


@pytest.mark.parametrize(("text", "want"), COLON_AND_ACCESS + FRONTED + WORDS + STAND_INS)
def test_colon_list_and_access(nlp, names, text, want):
    check(parse_description(text, nlp, names=names).graph, **want)


def test_another_stretch_is_a_new_object(nlp, names):
    g = parse_description("Standing on Mitterweg, houses around me. Another stretch of "
                          "Mitterweg is some 50 m to the south-west.", nlp, names=names).graph
    ways = [k for k, lab in enumerate(g.labels) if lab == "Mitterweg"]
    assert len(ways) == 2
    near, other = ways
    assert (g.observer, near, "near") in g.edges and near not in g.distances
    assert (other, g.observer, "south") in g.edges and g.distances[other] == 50.0


def test_it_is_no_plural(nlp, names):
    g = parse_description("The main road is 20 m west with bus stops on both sides and a "
                          "supermarket across it", nlp, names=names).graph
    lab = g.labels
    near = {(lab[s], lab[d]) for s, d, r in g.edges if r == "near"}
    assert ("supermarket", "main road") in near and ("supermarket", "bus stops") not in near


def test_observer_label_is_the_speaker(nlp):
    g = parse_description("To the north: a bakery.", nlp).graph
    assert g.labels[g.observer] == OBSERVER_LABEL
