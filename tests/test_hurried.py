"""Descriptions typed in a hurry (issue 21): the normaliser's rules, names found without
capitals, the parse of phone-style text with the real spaCy model, and the matcher
forgiving a misspelt name."""

from __future__ import annotations

import numpy as np
import pytest

from gotpr.evaluate import human
from gotpr.labels.similarity import Similarity
from gotpr.labels.vectors import LabelVectors
from gotpr.retrieval.vocabulary import english_words
from gotpr.scene.graph import OBSERVER_LABEL
from gotpr.text.parse import NameVocabulary, load_nlp, normalise_text, parse_description
from gotpr.text.parse.clean import clean_text
from gotpr.text.parse.normalise import normalise

OBS = OBSERVER_LABEL


@pytest.fixture(scope="module")
def nlp():
    return load_nlp()


@pytest.fixture(scope="module")
def names():
    return NameVocabulary(
        ["Bulevardi", "Kulmbacher Straße", "Stockmann", "Carrer de l'Aigüeta", "Privat",
         "Avinguda del Fener", "Parquing del Fener", "Café Star Light", "Gutenbergstraße"],
        common=["bus stop", "restaurant", "car park", "pharmacy", "street", "bridge",
                "railway tracks", "fence"],
        english=english_words())


def triples(result):
    g = result.graph
    return {(g.labels[s], g.labels[d], r) for s, d, r in g.edges}


# --- the normaliser's rules ------------------------------------------------------------

@pytest.mark.parametrize(("typed", "read"), [
    ("nr the bank opp me", "near the bank opposite me"),
    ("bus stop w/ shelter like 20m n", "bus stop with shelter about 20 m north"),
    ("pharmacy ~30m w of me", "pharmacy about 30 m west of me"),
    ("cafe abt 15m se", "cafe about 15 m southeast"),
    ("hairdresser 2 the north", "hairdresser to the north"),
    ("rite next to a bldg", "right next to a building"),
    ("cafe accross the rd", "cafe across the road"),
    ("standing infront of the church", "standing in front of the church"),
    ("a bakery behind of me", "a bakery behind me"),
    ("btwn the govt bldg and the sq", "between the government building and the square"),
    ("cafe w, bank e, kiosk n ~10m", "cafe west, bank east, kiosk north about 10 m"),
    ("houses n / w / s", "houses north and west and south"),
    ("houses sw + nw", "houses southwest and northwest"),
    ("btwn 2 houses (w + e)", "between 2 houses west and east"),
    # a bracketed direction or distance is the object's own
    ("btwn the main rd (~17m e) and a side st w",
     "between the main road about 17 m east and a side street west"),
    ("outside a hall (its s), car park nw", "outside a hall, it's south, car park northwest"),
    ("bus stop (~20m n) cafe e", "bus stop about 20 m north, cafe east"),
    ("the cafe (Arthur) is north", "the cafe (Arthur) is north"),
    # "all around" without a ground is around the speaker
    ("benches all around, bus stop n", "benches all around me, bus stop north"),
    ("shops all around the square", "shops all around the square"),
    # "another" before a direction repeats the noun it stands for
    ("a st n ~23m and another s", "a street north about 23 m and another street south"),
    ("bench w and another e", "bench west and another bench east"),
    ("another one just north", "another one just north"),
    ("bus stop just ne of me, another one a bit further n",
     "bus stop just northeast of me, another bus stop a bit further north"),
    ("i like this one and another one", "I like this one and another one"),
    # a row of things is the things; a row of trees is mapped as one
    ("row of benchs ~20m s", "benchs about 20 m south"),
    ("a row of flagpoles se", "some flagpoles southeast"),
    ("a row of trees n", "a row of trees north"),
    ("park n ride", "park and ride"),
    ("im nxt 2 a kiosk", "I'm next to a kiosk"),
    # clause breaks the parser links within
    ("dentist just e of me bus stop abt 30m s",
     "dentist just east of me, bus stop about 30 m south"),
    ("cafe to the north a bank to the east", "cafe to the north, a bank to the east"),
    ("bus stop w/ shelter theres a kiosk", "bus stop with shelter. There's a kiosk"),
    ("outside the bakery theres a kiosk", "outside the bakery there's a kiosk"),
    ("where am i? outside a chemist", "Where am I? outside a chemist"),
    ("where am i outside a chemist", "Where am I? outside a chemist"),
    # "st": saint before a name, street after one or alone
    ("main st", "main street"),
    ("across the st", "across the street"),
    ("st marys church", "saint marys church"),
])
def test_shorthand_expanded(typed, read):
    assert normalise_text(typed) == read


def test_plural_kind_words_opening_a_phrase_are_nouns(nlp):
    """spaCy's small model reads "houses" / "tracks" opening a phrase as verbs; the city's
    plural kind words there are the objects the phrase is about."""
    names = NameVocabulary(["Kulmbacher Straße"], common=["houses", "street", "bus stop",
                                                          "railway tracks", "building"],
                           english=english_words())
    norm = normalise("houses all round, railway tracks nw", names)
    assert [norm.text[a:b] for a, b in norm.kinds] == ["houses", "tracks"]
    assert normalise("the building houses a bank", names).kinds == []
    g = parse_description("houses all round, st ~18m n", nlp=nlp, names=names).graph
    assert "houses" in g.labels
    assert ("houses", OBS, "near") in triples(parse_description(
        "houses all round, st ~18m n", nlp=nlp, names=names))
    t = triples(parse_description("trakcs all around nw and se, bus stop w", nlp=nlp,
                                  names=names))
    assert {("tracks", OBS, "north"), ("tracks", OBS, "south")} <= t


def test_kind_words_no_english_word_are_nouns(nlp):
    """A kind word of the city that is no English word can only be a noun: spaCy's small
    model reads "a boat slipway about 45 m northeast" as "a boat" and a verb; "slipway"
    (leisure=slipway) is the thing meant."""
    names = NameVocabulary(["Treppelweg"], common=["slipway", "building", "footway"],
                           english=english_words())
    assert "slipway" in names.odd_kinds and "building" not in names.odd_kinds
    text = "A boat slipway about 45 m northeast and a couple of buildings to the north of me."
    without = parse_description(text, nlp=nlp).graph
    assert "boat" in without.labels  # what the tagger alone makes of it
    g = parse_description(text, nlp=nlp, names=names).graph
    assert "boat slipway" in g.labels and "boat" not in g.labels
    assert g.distances[g.labels.index("boat slipway")] == 45.0
    assert {("boat slipway", OBS, "north"), ("boat slipway", OBS, "east")} <= triples(
        parse_description(text, nlp=nlp, names=names))


def test_chunk_across_a_comma_is_two_objects(nlp):
    """spaCy runs "the river, busy main road" into one chunk; it names two things."""
    g = parse_description("rite by the river, busy main rd ~20m e", nlp=nlp).graph
    assert {"river", "main road"} <= set(g.labels)
    assert ("main road", OBS, "east") in triples(
        parse_description("rite by the river, busy main rd ~20m e", nlp=nlp))


def test_bracketed_directions_and_ellipsis_parsed(nlp, names):
    t = triples(parse_description("btwn kulmbacher str (~22m w) and a side st e, houses n",
                                  nlp=nlp, names=names))
    assert ("Kulmbacher Straße", OBS, "west") in t
    assert ("side street", OBS, "east") in t
    t = triples(parse_description("on the main rd outside a pharmacy (its s), car park nw",
                                  nlp=nlp, names=names))
    assert ("pharmacy", OBS, "south") in t
    assert (OBS, "pharmacy", "south") not in t
    g = parse_description("footpath ~20m w, a st n ~23m and another s", nlp=nlp,
                          names=names).graph
    assert g.labels.count("street") == 2


@pytest.mark.parametrize("text", [
    "St. Mary's church is north of me.",
    "I'm on Collins St, the Ave cafe is east.",
    "Corner of Kasarmikatu and Pohjoinen Makasiinikatu, a bank NE of me.",
    "Carrer Josep Rossell i Calva is west of me.",
    "The Kremser Bank u Sparkassen AG is south of the cycleway.",
    "To my north there is a gate.",
    "A bus stop about 20 m north of me, the cafe 25m east.",
    "The north entrance of the school is by the e-bike rack.",
])
def test_careful_text_unchanged(text):
    # Every rule needs a shorthand, a missing space or a missing break to act on;
    # "25m" is split (the parser reads "25 m" alike).
    assert normalise_text(text) == text.replace("25m", "25 m")


def test_clean_dev_set_nearly_unchanged():
    """Careful text changes only where it leaves a word out ("houses all around", "another
    one just west"), uses a short form ("a uni") or a collective ("a row of flagpoles"),
    names a junction by its streets ("where Marianumstrasse meets Landstrasse") or types
    "its" for "it's" ("its just southwest of me")."""
    texts = [clean_text(t) for t in human.load_set()["text"]]
    changed = [t for t in texts if normalise_text(t) != t]
    assert len(changed) <= 7, changed
    for t in changed:
        assert any(w in t.lower() for w in ("all around", "another one", " uni", "row of",
                                            " meets ", "its just")), t


def test_unknown_names_untouched():
    # Without the city's names nothing is read as a name, capitals are not invented and
    # a word the rules do not name is left as typed.
    assert normalise_text("on kasarmitori near the stockman bldg") == \
        "on kasarmitori near the stockman building"


# --- names found without capitals -------------------------------------------------------

@pytest.mark.parametrize(("typed", "read"), [
    ("on bulevardi rite outside", "on Bulevardi right outside"),
    ("kulmbacher str ~28m e", "Kulmbacher Straße about 28 m east"),
    ("gutenburgstr e", "Gutenbergstraße east"),
    ("the stockman dept store", "the Stockmann dept store"),
    ("on carrer de l aiguetta", "on Carrer de l'Aigüeta"),
    ("nxt to parquin del fener car park", "next to Parquing del Fener car park"),
    ("av del fener ~20m s", "Avinguda del Fener about 20 m south"),
])
def test_city_names_found(names, typed, read):
    assert normalise_text(typed, names) == read


def test_kind_words_misspelt(names):
    # One edit (a swap counts one) from exactly one of the city's kind words; an English
    # word with an ending ("fenced") is no misspelling.
    assert normalise_text("brigde ~25m w, trakcs n, a fenced park", names) == \
        "bridge about 25 m west, tracks north, a fenced park"


def test_two_names_typed_together_kept_apart():
    names = NameVocabulary(["Duxweg", "Duxkapelle", "Schaan Bushof"])
    assert normalise_text("on duxweg duxkapele chapel", names) == "on Duxweg, Duxkapelle chapel"
    assert normalise_text("at schaan bushof", names) == "at Schaan Bushof"
    assert normalise_text("On Duxweg Duxkapelle", names) == "On Duxweg Duxkapelle"


def test_common_and_english_words_never_names(names):
    # "resturant" is nearer the city's "restaurant" than any name (so it is read as that
    # kind word); "private" and "star" are English, though the city has a "Privat" and
    # a "Café Star Light".
    assert normalise_text("a private resturant by the star", names) == \
        "a private restaurant by the star"


def test_name_spans_reported_only_when_typed_without_capitals(names):
    norm = normalise("on bulevardi by Stockmann", names)
    assert [norm.text[a:b] for a, b in norm.names] == ["Bulevardi"]


# --- parses before / after, with the real spaCy model ---------------------------------

def test_issue_example(nlp):
    # Before: ['observer', 'chemist', 'sts', 'bus stop w/', 'restuarant', 'rd'] and one edge.
    result = parse_description(
        "where am i? outside a chemist nr the corner of 2 sts, bus stop w/ shelter like 20m "
        "n, a restuarant opp me across the rd", nlp)
    labels = result.graph.labels
    assert {"chemist", "bus stop", "shelter", "restuarant", OBS} <= set(labels)
    assert not any("w/" in lab or lab in ("rd", "sts") for lab in labels)
    got = triples(result)
    assert ("bus stop", OBS, "north") in got and ("restuarant", OBS, "near") in got
    assert result.graph.distances[labels.index("bus stop")] == 20.0


def test_lowercase_names_and_compass_letters(nlp, names):
    # Before: ['observer', 'clothes shop', 'dentist e', 'bus stop', 's'], one near edge.
    result = parse_description(
        "im on bulevardi rite next to a clothes shop, dentist just e of me, bus stop abt "
        "30m s", nlp, names=names)
    assert result.graph.labels == [OBS, "Bulevardi", "clothes shop", "dentist", "bus stop"]
    got = triples(result)
    assert {("dentist", OBS, "east"), ("bus stop", OBS, "south"),
            (OBS, "Bulevardi", "near")} <= got
    assert result.text.startswith("I'm on Bulevardi right next to")


def test_name_typed_lowercase_is_a_proper_noun(nlp, names):
    # spaCy reads a lowercase "parquing" as a verb; as the city's name it stays whole.
    result = parse_description("nxt to parquin del fener car park, av del fener ~20m s",
                               nlp, names=names)
    assert result.graph.labels[:1] == ["Parquing del Fener car park"]
    assert ("Avinguda del Fener", OBS, "south") in triples(result)


def test_directions_run_on(nlp):
    # Before: no edge at all ("pharmacy", "hairdresser", "north tram", "nw").
    result = parse_description("pharmacy ~30 m w of me hairdresser 2 the north", nlp)
    assert {("pharmacy", OBS, "west"), ("hairdresser", OBS, "north")} <= triples(result)


def test_relation_words_as_typed(nlp):
    result = parse_description("standing infront of the church, cafe accross the st, "
                               "bakery behind of me", nlp)
    assert result.graph.labels == ["church", "cafe", "street", "bakery", OBS] or \
        {("bakery", OBS, "near"), (OBS, "church", "near")} <= triples(result)
    assert "st bakery" not in result.graph.labels


# --- matching that forgives spelling ----------------------------------------------------

@pytest.fixture(scope="module")
def vectors():
    return LabelVectors()


def test_misspelt_rare_name_beats_exact_common_word(vectors):
    terms = ["Stockmann", "department store", "restaurant", "Caldea", "spa"]
    plain = Similarity(vectors, terms)
    forgiving = Similarity(vectors, terms)
    forgiving.forgive_names([0, 3], english_words())
    labels = ["stockman department store", "caldia"]
    before, after = plain(labels, terms), forgiving(labels, terms)
    # Without it the common words win ("department store" exactly, the spa by meaning).
    assert before[0, 0] < before[0, 1]
    assert after[0, 0] > after[0, 1] and after[0, 0] > 0.95
    assert after[1, 3] > 0.95 and after[1, 3] > after[1, 4]
    # Nothing else moves.
    keep = np.ones_like(after, bool)
    keep[0, 0] = keep[1, 3] = False
    assert np.array_equal(before[keep], after[keep])


def test_exact_and_english_words_not_forgiven(vectors):
    terms = ["Privat", "Stockmann", "private school"]
    sim = Similarity(vectors, terms)
    plain = sim(["private", "stockmann"], terms)
    sim.forgive_names([0, 1], english_words())
    # "private" is English; "stockmann" is spelt right and keeps its lexical score.
    assert np.array_equal(sim(["private", "stockmann"], terms), plain)


@pytest.mark.parametrize(("text", "expected"), [
    ("on a side st, main rd ~15m e, bus stop n abt 30m, anothr st w ~50m",
     {"main road": ("east", 15.0), "bus stop": ("north", 30.0)}),
    ("in the woods, main rd ~15m e, houses ~40m n",
     {"main road": ("east", 15.0), "houses": ("north", 40.0)}),
])
def test_verbless_list_item_keeps_object_distance_and_direction(nlp, text, expected):
    g = parse_description(text, nlp).graph
    for label, (relation, metres) in expected.items():
        node = g.labels.index(label)
        assert (node, g.observer, relation) in g.edges
        assert g.distances[node] == metres
    assert g.observer not in g.distances
