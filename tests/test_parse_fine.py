"""The parser's finer relation kinds (across, corner, between), with the real spaCy model.

Each kind is kept beside the graph's edges, which stay in the shared vocabulary
(``near``) for every consumer that knows only it.
"""

from __future__ import annotations

import pytest

from gotpr.scene.geometry import FINE_RELATIONS, RELATIONS, coarse_relation
from gotpr.scene.graph import OBSERVER_LABEL
from gotpr.text.parse import load_nlp, parse_description

OBS = OBSERVER_LABEL


@pytest.fixture(scope="module")
def nlp():
    return load_nlp()


def fine(text: str, nlp) -> set[tuple]:
    """``(kind, figure, grounds, via)`` by label, after checking the graph's edges."""
    g = parse_description(text, nlp).graph
    assert all(r in RELATIONS for _, _, r in g.edges)
    pairs = {(min(s, d), max(s, d)) for s, d, r in g.edges if r == "near"}
    out = set()
    for f in g.fine:
        # every pair of a finer relation is also a near edge
        for other in (*f.grounds, *([f.via] if f.via is not None else [])):
            if not (f.via is not None and other == g.observer):
                assert (min(f.figure, other), max(f.figure, other)) in pairs
        out.add((f.kind, g.labels[f.figure], tuple(g.labels[x] for x in f.grounds),
                 None if f.via is None else g.labels[f.via]))
    return out


CASES = [
    ("I'm across the street from the bakery.", {("across", OBS, ("bakery",), None)}),
    ("I'm across the road from the church.", {("across", OBS, ("church",), None)}),
    ("Standing opposite the church.", {("across", OBS, ("church",), None)}),
    ("opp the church, bus stop to the north", {("across", OBS, ("church",), None)}),
    ("Opposite the church there is a bakery.", {("across", "bakery", ("church",), None)}),
    ("Police station across the street to the east.",
     {("across", "police station", (OBS,), None)}),
    ("I'm at the skate park, and the swimming pool is just east across Schaanerstrasse.",
     {("across", "swimming pool", (OBS,), "Schaanerstrasse")}),
    ("the hospital is accross the river to the north of me",
     {("across", "hospital", (OBS,), "river")}),
    ("On the corner of Bay Street and King Street.",
     {("corner", OBS, ("Bay Street", "King Street"), None)}),
    ("Corner of Kasarmikatu and Mikonkatu. A bank is just east of me.",
     {("corner", OBS, ("Kasarmikatu", "Mikonkatu"), None)}),
    ("I'm at the corner of the school.", {("corner", OBS, ("school",), None)}),
    ("I'm at the junction of Bay Street and King Street, a bakery to the north.",
     {("corner", OBS, ("Bay Street", "King Street"), None)}),
    ("At the intersection of Bay Street and King Street.",
     {("corner", OBS, ("Bay Street", "King Street"), None)}),
    ("nr the cnr of Bay Street and King Street, bank to the w",
     {("corner", OBS, ("Bay Street", "King Street"), None)}),
    ("btwn the church and the school, a car park to the south",
     {("between", OBS, ("church", "school"), None)}),
    ("between two main roads, a car park about 35 m southwest",
     {("between", OBS, ("main roads",), None)}),
    ("cnr of 2 sts, pharmacy ~30m w", {("corner", OBS, ("streets",), None)}),
    ("on Aleksanterinkatu at the corner with Mikonkatu", {("corner", OBS, ("Mikonkatu",), None)}),
    ("I'm at the corner of Bay / King, a bank to the west.",
     {("corner", OBS, ("Bay", "King"), None)}),
    ("At Yonge/Dundas, the square is east of me.", {("corner", OBS, ("Yonge", "Dundas"), None)}),
    ("I am between the church and the school.",
     {("between", OBS, ("church", "school"), None)}),
    ("I'm in between the bakery and the pharmacy.",
     {("between", OBS, ("bakery", "pharmacy"), None)}),
    ("btwn the houses, a car park to the south", {("between", OBS, ("houses",), None)}),
    ("Near where Marianumstrasse meets Landstrasse. A takeaway is just north of me.",
     {("corner", OBS, ("Marianumstrasse", "Landstrasse"), None)}),
    ("I'm right where Queen Street crosses Bay Street, a bank to the north.",
     {("corner", OBS, ("Queen Street", "Bay Street"), None)}),
]


@pytest.mark.parametrize("text, expected", CASES)
def test_fine_relations(text, expected, nlp):
    assert fine(text, nlp) == expected


def test_plain_near_phrases_have_no_finer_kind(nlp):
    for text in ("I'm next to the church.", "The bakery is behind me.",
                 "Around the corner from the station, a cafe is east of me.",
                 "I'm at the church and the school is north of me."):
        assert parse_description(text, nlp).graph.fine == []


def test_a_slash_between_common_nouns_stays_one_object(nlp):
    g = parse_description("I'm on the foot/bike path, a bench to the east.", nlp).graph
    assert g.fine == [] and not {"foot", "bike path"} <= set(g.labels)


def test_direction_after_a_crossed_line_is_the_figures(nlp):
    g = parse_description("The hospital is across the river to the north of me.", nlp).graph
    named = {(g.labels[s], g.labels[d], r) for s, d, r in g.edges}
    assert ("hospital", OBS, "north") in named
    assert ("river", OBS, "north") not in named


def test_every_fine_phrase_is_read_and_its_kind_known():
    from gotpr.text.parse.words import FINE_KIND, NEAR_BY_FIRST

    assert {kind for kind, _ in FINE_KIND.values()} <= set(FINE_RELATIONS)
    assert all(p in NEAR_BY_FIRST[p[0]] for p in FINE_KIND)
    assert {coarse_relation(k) for k in FINE_RELATIONS} == {"near"}
    assert coarse_relation("north") == "north"


def test_fine_relations_in_json(nlp):
    g = parse_description("I am between the church and the school.", nlp).graph
    doc = g.to_json()
    assert doc["fine"] == [{"kind": "between", "figure": g.observer,
                            "grounds": [g.labels.index("church"), g.labels.index("school")],
                            "via": None}]


def test_where_a_street_meets_another_ties_both_to_the_speaker(nlp):
    # "where A meets B": B was the verb's object, with no edge at all
    g = parse_description("Near where Marianumstrasse meets Landstrasse.", nlp).graph
    near = {g.labels[d if s == g.observer else s] for s, d, r in g.edges if r == "near"}
    assert near == {"Marianumstrasse", "Landstrasse"}
    # "where I ..." is no junction
    g = parse_description("Where I stand the church is north of me.", nlp).graph
    assert g.fine == []


def test_a_side_of_the_speaker_with_a_direction_is_no_near_edge(nlp):
    def edges(text):
        g = parse_description(text, nlp).graph
        return {(g.labels[s], g.labels[d], r) for s, d, r in g.edges}

    # "behind me to the southeast": the side says no more than the compass direction
    got = edges("Bike path to the north, train tracks behind me to the southeast.")
    assert ("train tracks", OBS, "south") in got and ("train tracks", OBS, "east") in got
    assert ("train tracks", OBS, "near") not in got
    assert ("bakery", OBS, "near") not in edges("A bakery to my left, to the west of me.")
    # without a direction the side is all there is: near
    assert ("church", OBS, "near") in edges("The church is behind me.")
    # "right next to me" says close; a later side does not take that away
    assert ("cafe", OBS, "near") in edges("A cafe right next to me, behind me to the south.")


def test_a_direction_right_after_me_places_what_next_to_me_placed(nlp):
    from gotpr.text.parse._vocabulary import NameVocabulary

    # with the city's kind words marked as nouns, "to the northeast, houses ..." read as
    # a fronted direction of the houses
    names = NameVocabulary(["Kantnersleite"], common=["houses", "street", "bus stop"])
    text = "On Kantnersleite, the street is right next to me to the northeast, houses all around."
    g = parse_description(text, nlp, names=names).graph
    got = {(g.labels[s], g.labels[d], r) for s, d, r in g.edges}
    assert {("Kantnersleite", OBS, "north"), ("Kantnersleite", OBS, "east")} <= got
    assert not {("houses", OBS, "north"), ("houses", OBS, "east")} & got
