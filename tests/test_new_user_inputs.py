"""What a new user types, answered on a real dev region (a corner of the Andorra dev box).

Found by the new-user smoke on the target patches and an unseen town: streets named
without their type word, emoji and undecodable bytes in the text. Each test is the
bug's case on a real city built with the library calls the assets make.
"""

from __future__ import annotations

import pytest

from gotpr.cities import get_city
from gotpr.osm.sources import city_bbox, load_features
from gotpr.position.geoms import node_geometries
from gotpr.retrieval.build_index import build_cell_index
from gotpr.retrieval.locate import Locator
from gotpr.retrieval.paths import checkpoint_path
from gotpr.scene.cells import build_scene_tables
from gotpr.scene.terms import node_terms
from gotpr.store import warehouse

pytestmark = pytest.mark.skipif(not checkpoint_path().exists(),
                                reason="the committed embedder checkpoint is missing")

#: Around Avinguda del Fener, Andorra la Vella (inside the Andorra dev box).
CITY = "andorra_fener"


@pytest.fixture(scope="module")
def locator(tmp_path_factory, shared_osm):
    base = tmp_path_factory.mktemp("new_user")
    cities = base / "cities.toml"
    cities.write_text(f"""
[cities.{CITY}]
source = "{shared_osm('andorra.osm.pbf')}"
bbox = [42.5045, 1.5300, 42.5080, 1.5350]
spacing_m = 50
""", encoding="utf-8")
    root = base / "wh"
    city = get_city(CITY, cities)
    features = load_features(city, root)
    cells, nodes, edges, _ = build_scene_tables(city, features, city_bbox(city))
    terms = node_terms(features, zip(nodes["osm_type"], nodes["osm_id"], strict=True))
    terms.insert(0, "city", CITY)
    geoms = node_geometries(features, nodes, CITY)
    for name, frame in (("osm_features", features), ("cells", cells), ("scene_nodes", nodes),
                        ("scene_edges", edges), ("scene_node_terms", terms),
                        ("scene_node_geoms", geoms)):
        warehouse.write_table(name, CITY, frame, root)
    build_cell_index(CITY, root)
    loc = Locator.open(CITY, root=root, cities_file=str(cities))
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
    ("on Queen St near Bay, a Tim Hortons NW", "Tim Hortons", {"north", "west"}),
])
def test_a_compass_pair_in_capitals_closing_a_phrase_is_a_direction(text, label, relations):
    # Typed on a phone: "cafe SE" was the label "cafe SE", with no relation at all
    from gotpr.text.parse import parse_description

    graph = parse_description(text).graph
    assert label in graph.labels and not any(lab.endswith((" SE", " SW", " NW"))
                                             for lab in graph.labels)
    node = graph.labels.index(label)
    assert {r for s, d, r in graph.edges if s == node and d == graph.observer} == relations
