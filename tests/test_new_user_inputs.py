"""What a new user types, answered on a real dev region (a corner of the Andorra dev box).

Found by the new-user smoke on the target patches and an unseen town: streets named
without their type word, emoji and undecodable bytes in the text. Each test is the
bug's case on a real city built with the library calls the assets make.
"""

from __future__ import annotations

import numpy as np
import pytest

from gotpr.cities import get_city
from gotpr.labels.lexical import LEXICAL_GATE, lexical_similarity
from gotpr.locate.locator import Locator
from gotpr.osm.sources import city_bbox, load_features
from gotpr.position.geoms import node_geometries
from gotpr.retrieval.build_index import build_cell_index
from gotpr.retrieval.paths import checkpoint_path
from gotpr.scene.cells import build_scene_tables
from gotpr.scene.terms import node_terms
from gotpr.store import warehouse

pytestmark = pytest.mark.skipif(not checkpoint_path().exists(),
                                reason="the committed embedder checkpoint is missing")

#: Around Avinguda del Fener, Andorra la Vella (inside the Andorra dev box).
CITY = "andorra_fener"


#: Krems old town, inside the Krems dev box: streets named "-straße" and "-gasse".
KREMS = "krems_old_town"


def _open(base, name: str, source: str, bbox: str) -> Locator:
    """A :class:`Locator` on the city ``name`` built from ``source`` in ``bbox``."""
    cities = base / "cities.toml"
    cities.write_text(f"""
[cities.{name}]
source = "{source}"
bbox = {bbox}
spacing_m = 50
""", encoding="utf-8")
    root = base / "wh"
    city = get_city(name, cities)
    features = load_features(city, root)
    cells, nodes, edges, _ = build_scene_tables(city, features, city_bbox(city))
    terms = node_terms(features, zip(nodes["osm_type"], nodes["osm_id"], strict=True))
    terms.insert(0, "city", name)
    geoms = node_geometries(features, nodes, name)
    for table, frame in (("osm_features", features), ("cells", cells), ("scene_nodes", nodes),
                         ("scene_edges", edges), ("scene_node_terms", terms),
                         ("scene_node_geoms", geoms)):
        warehouse.write_table(table, name, frame, root)
    build_cell_index(name, root)
    return Locator.open(name, root=root, cities_file=str(cities))


@pytest.fixture(scope="module")
def locator(tmp_path_factory, shared_osm):
    loc = _open(tmp_path_factory.mktemp("new_user"), CITY, shared_osm("andorra.osm.pbf"),
                "[42.5045, 1.5300, 42.5080, 1.5350]")
    yield loc
    loc.close()


@pytest.fixture(scope="module")
def krems(tmp_path_factory, shared_osm):
    loc = _open(tmp_path_factory.mktemp("krems"), KREMS, shared_osm("krems.osm.gz"),
                "[48.4095, 15.6000, 48.4115, 15.6040]")
    yield loc
    loc.close()


def _matched(answer, label: str) -> list[str]:
    return [m.label for r in answer.results[:1] for m in r.matches
            if m.query_label.casefold() == label.casefold()]


@pytest.mark.parametrize("text", ["I'm on Fener", "im on fener", "on Fener, next to a bank"])
def test_a_street_named_without_its_type_word_is_that_street(locator, text):
    # "fener" against "Avinguda del Fener" scored 0.83 on spelling, under the 0.85 gate:
    # the text's street was matched to nothing or to another object
    answer = locator.locate(text, top_k=3)
    assert _matched(answer, "fener") == ["Avinguda del Fener"], answer.results[0].matches


def test_emoji_and_undecodable_bytes_are_no_objects(locator):
    plain = locator.locate("a bank to my north", top_k=3)
    decorated = locator.locate("a bank 🙂 to my north 👍🏽", top_k=3)
    assert decorated.query_graph.labels == plain.query_graph.labels
    assert [(r.lat, r.lon) for r in decorated.results] == [(r.lat, r.lon) for r in plain.results]
    for text in ("🙂🙂", "\ufffd\ufffd"):
        answer = locator.locate(text, top_k=3)
        assert answer.query_graph.n_nodes == 0 and not answer.questions
        assert any(n.startswith("no object recognised") for n in answer.notes), answer.notes


@pytest.mark.parametrize(("text", "label", "relations"), [
    ("cafe SE, bus stop SW", "cafe", {"south", "east"}),
    ("cafe SE, bus stop SW", "bus stop", {"south", "west"}),
    ("on Queen St near Bay, a Tim Hortons NW", "Tim Hortons cafe", {"north", "west"}),
])
def test_a_compass_pair_in_capitals_closing_a_phrase_is_a_direction(text, label, relations):
    # Typed on a phone: "cafe SE" was the label "cafe SE", with no relation at all
    from gotpr.text.parse import parse_description

    graph = parse_description(text).graph
    assert label in graph.labels and not any(lab.endswith((" SE", " SW", " NW"))
                                             for lab in graph.labels)
    node = graph.labels.index(label)
    assert {r for s, d, r in graph.edges if s == node and d == graph.observer} == relations


def test_a_kind_word_matched_by_a_named_object_is_no_name_matched(locator):
    # "a cafe next to a bus stop" in Sydney: the confidence's `names_matched` was 1 because
    # the bus stop it matched has a name, though the text named nothing
    text = "I'm on a street, a car park to my north"
    answer = locator.locate(text, top_k=3)
    names = set(locator.retriever.city.nodes["name"].dropna())
    assert _matched(answer, "car park")[0] in names  # the premise: a named car park
    assert answer.features["names_matched"] == 0.0
    named = locator.locate("I'm on Avinguda del Fener, Parquing del Fener to my north", top_k=3)
    assert named.features["names_matched"] == 1.0
    cal = locator.calibrator
    if cal is not None:  # the confidence shown is the one of the text's own evidence
        assert answer.results[0].confidence == pytest.approx(cal.predict(answer.features))
        if "names_matched" in cal.features:
            as_named = {**answer.features, "names_matched": 1.0}
            assert answer.results[0].confidence < cal.predict(as_named)


@pytest.mark.parametrize("text", ["I'm on a street, a car park to my north",
                                  "parking garage on my left, the roundabout behind me",
                                  "I'm on Avinguda del Fener, Parquing del Fener to my north"])
def test_the_probability_shown_never_rises_down_the_answers(locator, text):
    # an anchored text's places are in the order of their lattice peaks and showed their
    # mass: the first of this street-and-car-park text held 23 % against the second's 24 %
    answer = locator.locate(text, top_k=5)
    probs = [r.prob for r in answer.results]
    assert len(probs) >= 3 and probs == sorted(probs, reverse=True), probs
    for note in answer.notes:
        if note.startswith("the description fits several places"):
            assert f"against {answer.results[0].prob:.0%}" in note


def _refined_places(loc, text: str):
    """The answer to ``text`` and the refined places behind it (their own masses)."""
    got = {}
    refine = loc.position.refine

    def keep(*args, **kwargs):
        got["refined"] = refine(*args, **kwargs)
        return got["refined"]

    loc.position.refine = keep
    try:
        answer = loc.locate(text, top_k=5)
    finally:
        loc.position.refine = refine
    return answer, got["refined"].places


def test_the_answer_says_how_many_places_fit_and_what_the_top_one_holds_beyond_the_second(
        locator):
    # new name-free text was over-sure where other places fit the description as well:
    # `places_eff` (the effective number of places by their own masses) and `held_lead`
    # (relations held at the top place beyond the second) are what says so
    sharp, sharp_places = _refined_places(
        locator, "parking garage on my left, the roundabout behind me")
    generic, generic_places = _refined_places(locator, "a bench, a bus stop nearby")
    for answer, places in ((sharp, sharp_places), (generic, generic_places)):
        mass = np.array([p.mass for p in places])
        assert answer.features["places_eff"] == pytest.approx(
            mass.sum() ** 2 / (mass ** 2).sum())
        assert 1.0 <= answer.features["places_eff"] <= len(places)
        held = [sum(len(m.held) for m in r.matches) for r in answer.results[:2]]
        assert answer.features["held_lead"] == held[0] - held[1]
    # one place holds most of the garage-and-roundabout text's mass; a bench and a bus
    # stop fit all over the box
    assert sharp_places[0].mass > 0.5
    assert sharp.features["places_eff"] < 2.0 < 5.0 < generic.features["places_eff"]
    # its two best places hold as many of its relations as each other
    assert generic.features["held_lead"] == 0.0


def test_the_confidence_reads_the_answers_own_features_on_a_real_locate(locator):
    # the committed calibrator reads what every refined answer carries: the generic text
    # (several places fit, no lead) is less sure than the garage-and-roundabout one
    cal = locator.calibrator
    assert cal is not None
    generic = locator.locate("a bench, a bus stop nearby", top_k=5)
    sharp = locator.locate("parking garage on my left, the roundabout behind me", top_k=5)
    named = locator.locate("I'm on Avinguda del Fener, Parquing del Fener to my north",
                           top_k=5)
    for answer in (generic, sharp, named):
        assert set(cal.inputs) <= set(answer.features)
        assert answer.results[0].confidence == pytest.approx(cal.predict(answer.features))
    assert generic.results[0].confidence < sharp.results[0].confidence
    assert named.features["names_matched"] == 1.0 and generic.features["names_matched"] == 0.0
    assert {"held_lead", "log1p(places_eff)"} <= set(cal.features)


def _street_sets(city, name: str) -> tuple[list[int], list[int]]:
    """Descriptor sets (columns of ``city.term_combos()``) holding the street ``name``,
    and those holding another name beside the kind "street"."""
    combos = city.term_combos()[0]
    terms = list(city.terms)
    is_name = np.asarray(city.term_is_name, bool)
    street = terms.index("street")
    own, other = [], []
    for u, row in enumerate(combos):
        held = {int(t) for t in row if t >= 0}
        names = {terms[t] for t in held if is_name[t]}
        if name in names:
            own.append(u)
        elif street in held and names:
            other.append(u)
    return own, other


def _credit(loc, text: str) -> np.ndarray:
    """The first text object's label credit per descriptor set of ``loc``'s city."""
    from gotpr.retrieval.match import object_credits
    from gotpr.text.parse import parse_description

    graph = parse_description(text).graph
    retriever = loc.retriever
    return object_credits(graph, retriever.city, retriever.sim, retriever.params)[2][0]


def _spelt_like(city, combo: int, name: str) -> float:
    """The best lexical score of ``name`` against the names of a descriptor set."""

    terms, is_name = list(city.terms), np.asarray(city.term_is_name, bool)
    held = [terms[t] for t in city.term_combos()[0][combo] if t >= 0 and is_name[t]]
    return float(lexical_similarity([name], held).max()) if held else 0.0


def _named_streets(city) -> list[str]:
    terms, is_name = list(city.terms), np.asarray(city.term_is_name, bool)
    return sorted(t for t, n in zip(terms, is_name, strict=True)
                  if n and t.endswith(("straße", "gasse")) and " " not in t)


def test_a_named_street_is_no_match_for_another_named_street(krems):
    # "Huron Street -> St. Joseph Street": a street name's cosine to the kind "street"
    # (0.85-0.9) made every street of the city nearly as good a match as the one named
    city = krems.retriever.city
    streets = _named_streets(city)
    assert len(streets) >= 3, streets
    plain = _credit(krems, "I'm on a street")
    spelt_alike = 0
    for name in streets:
        own, other = _street_sets(city, name)
        assert own and len(other) >= 2, name
        named = _credit(krems, f"I'm on {name}")
        assert named[own].max() == pytest.approx(1.0), name
        # another named street is at most a kind match, well under what "a street" gets,
        # also where the two share their type word: the whole names "Göglstraße" and
        # "Herzogstraße" are spelt alike, their own words are not
        alike = [u for u in other if _spelt_like(city, u, name) >= LEXICAL_GATE]
        assert plain[other].min() > 0.9, name
        assert named[other].max() < 0.5 * plain[other].min(), (name, alike)
        spelt_alike += len(alike)
    assert spelt_alike >= 2  # the fixture has such pairs


def test_a_shortened_or_misspelt_street_is_still_that_street(krems):
    city = krems.retriever.city
    name = next(s for s in _named_streets(city) if s.endswith("straße"))
    own, other = _street_sets(city, name)
    stem = name[: -len("straße")]
    for text in (f"on {stem}str.", f"on {stem.lower()} st", f"on {stem} Street"):
        best = _credit(krems, text)
        assert best[own].max() > 0.9 > best[other].max(), text


def test_an_unnamed_main_road_is_explained_as_a_main_road(locator):
    # why here read "main road -> primary (way ...)": an unnamed object was shown by its
    # raw tag value, in the CLI's lines, the served JSON and the map page alike
    from gotpr.position.explain import why_lines

    answer = locator.locate("a main road just north of me, a bank to the east", top_k=3)
    matches = [m for r in answer.results for m in r.matches if m.query_label == "main road"]
    assert matches, [r.matches for r in answer.results]
    labels = {m.label for m in matches}
    assert "main road" in labels and not labels & {"primary", "secondary"}, labels
    unnamed = [m for m in matches if m.label == "main road"]
    assert all(" -> main road (way " in line for line in why_lines(unnamed))


@pytest.mark.parametrize(("key", "value", "word"), [
    ("highway", "primary", "main road"), ("highway", "service", "service road"),
    ("shop", "books", "bookshop"), ("tourism", "information", "information board"),
    ("natural", "water", "water"), ("building", "yes", "building"),
    ("amenity", "bicycle_repair_station", "bicycle repair station"),
])
def test_a_map_object_is_named_in_everyday_words(key, value, word):
    from gotpr.position.wording import plain_word

    assert plain_word(key, value) == word


def test_a_name_said_with_its_kind_credits_the_object_of_that_name(krems):
    # "giessen stream" took the street Giessenstrasse over the stream Giessen: the kind
    # word said after a name was spelt as part of it. Every one-word name of a non-street
    # object in the fixture, said with one of the object's kinds, is credited there most.
    from gotpr.retrieval.vocabulary import english_words

    city = krems.retriever.city
    terms, is_name = list(city.terms), np.asarray(city.term_is_name, bool)
    kinds = {t for t, n in zip(terms, is_name, strict=True) if not n}
    english = english_words()
    combos = city.term_combos()[0]
    checked = 0
    for combo in range(len(combos)):
        held = [terms[t] for t in combos[combo] if t >= 0]
        names = [t for t in held if t not in kinds and " " not in t and t.isalpha()
                 and t.casefold() not in english and not t.endswith(("straße", "gasse"))]
        own_kinds = [t for t in held if t in kinds and " " not in t and t != "building"]
        if len(names) != 1 or not own_kinds:
            continue
        text = f"I'm by the {names[0]} {own_kinds[0]}"
        credit = _credit(krems, text)
        assert credit[combo] == pytest.approx(credit.max()), text
        checked += 1
    assert checked >= 3


def test_a_name_that_says_its_kind_credits_its_object_as_that_kind(krems):
    # "Evangelische Kirche" mapped as a building by name: "the church" found it only
    # where its tags said church. Every object of the fixture whose name says a kind in
    # German (gotpr.labels.kindwords; the old town's pharmacy) is credited when the kind
    # is said in English, near the most any object is.
    from gotpr.labels.kindwords import name_kind
    from gotpr.labels.normalize import normalize_label
    from gotpr.labels.similarity import Similarity

    city = krems.retriever.city
    terms, is_name = list(city.terms), np.asarray(city.term_is_name, bool)
    english = frozenset(w for t, n in zip(terms, is_name, strict=True) if not n
                        for w in normalize_label(t).split())
    combos = city.term_combos()[0]
    said: dict[str, list[int]] = {}
    for combo in range(len(combos)):
        for t in combos[combo]:
            kind = name_kind(normalize_label(terms[t]), english) \
                if t >= 0 and is_name[t] else None
            if kind is not None:
                said.setdefault(kind, []).append(combo)
    assert said
    for kind, held in said.items():
        credit = _credit(krems, f"I'm next to the {kind}")
        assert credit.max() > 0, kind
        for combo in held:
            assert credit[combo] >= Similarity.NAME_KIND_FACTOR * 0.9 * credit.max(), kind
