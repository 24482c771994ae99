"""Kind words that share a word but are different kinds ("car park", "park")."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from gotpr.labels.lexical import LEXICAL_GATE, lexical_similarity
from gotpr.labels.similarity import Similarity
from gotpr.labels.vectors import LabelVectors
from gotpr.retrieval.kinds import kinds_apart
from gotpr.scene.citygraphs import CityGraphs

#: One object a row: its label, then its other terms as (term, kind).
_OBJECTS = [
    ("parking", [("car park", "detail")]),
    ("park", []),
    ("Lönnrotinpuistikko", [("park", "class")]),
    ("restaurant", [("italian restaurant", "detail")]),
    ("restaurant", []),
    ("building", []),
    ("apartments", [("apartment building", "detail")]),
    ("bus station", []),
    ("gas station", []),
]


@pytest.fixture(scope="module")
def city() -> CityGraphs:
    n = len(_OBJECTS)
    cells = pd.DataFrame({"cell_id": [0], "lat": [60.0], "lon": [24.0], "split": ["train"]})
    nodes = pd.DataFrame({
        "cell_id": [0] * n, "node_id": list(range(n)), "osm_type": ["node"] * n,
        "osm_id": list(range(1, n + 1)), "label": [label for label, _ in _OBJECTS],
        "name": [label if label[0].isupper() else None for label, _ in _OBJECTS],
        "east_m": [float(i) for i in range(n)], "north_m": [0.0] * n})
    edges = pd.DataFrame({"cell_id": [], "src": [], "dst": [], "relation": []})
    rows = [(i + 1, label, "name" if label[0].isupper() else "class")
            for i, (label, _) in enumerate(_OBJECTS)]
    rows += [(i + 1, term, kind) for i, (_, more) in enumerate(_OBJECTS) for term, kind in more]
    terms = pd.DataFrame({"osm_type": ["node"] * len(rows), "osm_id": [r[0] for r in rows],
                          "term": [r[1] for r in rows], "kind": [r[2] for r in rows]})
    return CityGraphs.from_tables("t", cells, nodes, edges, terms)


def _apart_words(city: CityGraphs, word: str) -> set[str]:
    return {city.terms[c] for c in kinds_apart(city).get(word, [])}


def test_kinds_sharing_a_word_are_apart_unless_one_object_is_both(city):
    assert _apart_words(city, "car park") == {"park"}
    assert _apart_words(city, "park") == {"car park"}
    assert _apart_words(city, "bus station") == {"gas station"}
    # a cuisine's restaurant is a restaurant: some object is described as both
    assert "restaurant" not in _apart_words(city, "italian restaurant")
    # building=yes is a building of unknown kind, open to every specialisation
    assert "building" not in _apart_words(city, "apartment building")
    # a name sharing a word with a kind is left to its spelling
    assert all("Lönnrotinpuistikko" not in _apart_words(city, t) for t in city.terms)


def test_a_kind_matches_another_that_only_shares_a_word_by_meaning_only(city):
    vectors = LabelVectors(None)  # the packaged sentence model, in numpy
    plain = Similarity(vectors, city.terms)
    sim = Similarity(vectors, city.terms)
    sim.separate_kinds(kinds_apart(city))
    col = {t: i for i, t in enumerate(city.terms)}
    text = ["car park", "italian restaurant", "the car park"]
    before, after = plain(text, city.terms), sim(text, city.terms)
    cosine = vectors.semantic_similarity(["car park"], ["park"])[0, 0]
    assert lexical_similarity(["car park"], ["park"])[0, 0] >= LEXICAL_GATE  # the old match
    assert before[0, col["park"]] > cosine + 0.01
    assert after[0, col["park"]] == pytest.approx(cosine, abs=1e-5)
    assert after[2, col["park"]] == pytest.approx(cosine, abs=1e-5)  # the same spelling
    assert after[0, col["car park"]] == 1.0
    np.testing.assert_allclose(after[1], before[1], atol=1e-6)  # no kind apart from it


def test_a_kind_word_of_the_map_s_languages_typed_in_english_is_that_kind():
    # "the apotheke is north of me": the parse keeps "apotheke"; a tagged pharmacy is
    # what it means, which the sentence model alone scores low
    terms = ["pharmacy", "church", "station", "bakery", "Rathaus"]
    sim = Similarity(LabelVectors(None), terms)
    col = {t: i for i, t in enumerate(terms)}
    out = sim(["apotheke", "kirche", "bahnhof", "Rathaus"], terms)
    assert out[0, col["pharmacy"]] == pytest.approx(1.0)
    assert out[1, col["church"]] == pytest.approx(1.0)
    assert out[2, col["station"]] == pytest.approx(1.0)
    assert out[0, col["bakery"]] < 0.5
    # capitalised, the word may be a name of its own: left to the names
    assert out[3, col["Rathaus"]] == pytest.approx(1.0)
    assert out[3, col["church"]] < 0.5
