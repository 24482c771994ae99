"""Node descriptors (names and kinds), their table, SQL over it, and matching by kind."""

import json

import numpy as np
import pytest

from gotpr.cities import parse_city
from gotpr.labels.similarity import Similarity
from gotpr.labels.vectors import LabelVectors
from gotpr.osm.extract import read_extract
from gotpr.retrieval.match import match_scores
from gotpr.scene.cells import build_scene_tables
from gotpr.scene.citygraphs import CityGraphs
from gotpr.scene.graph import SceneGraph
from gotpr.scene.terms import element_terms, node_terms
from gotpr.store import sql, warehouse


def terms(tags):
    return {t for t, _ in element_terms(tags)}


@pytest.mark.parametrize(("tags", "expected"), [
    ({"amenity": "place_of_worship", "religion": "muslim", "name": "Ulu Cami"},
     {"Ulu Cami", "place of worship", "mosque"}),
    ({"amenity": "place_of_worship", "religion": "christian", "denomination": "catholic",
      "building": "church", "name": "St. Michael"},
     {"St. Michael", "church", "catholic church", "place of worship"}),
    ({"amenity": "restaurant", "cuisine": "italian;pizza", "name": "Al Capone"},
     {"Al Capone", "restaurant", "italian restaurant", "italian", "pizza restaurant", "pizza"}),
    ({"amenity": "parking", "parking": "multi-storey", "name": "Parkhaus Mitte"},
     {"Parkhaus Mitte", "parking", "car park", "parking garage"}),
    ({"leisure": "pitch", "sport": "tennis"}, {"pitch", "tennis court", "tennis"}),
    ({"shop": "supermarket", "brand": "Billa", "name": "Billa Krems"},
     {"Billa Krems", "Billa", "supermarket", "grocery store"}),
    ({"building": "university", "name": "Hauptgebäude"},
     {"Hauptgebäude", "university", "university building"}),
    ({"highway": "residential", "name": "Burggasse"}, {"Burggasse", "residential", "street"}),
    ({"building": "yes"}, {"building"}),
    ({"highway": "primary", "junction": "roundabout"}, {"roundabout", "main road"}),
    ({"highway": "secondary", "bridge": "yes", "name": "Steiner Brücke"},
     {"Steiner Brücke", "bridge", "street"}),
    ({"natural": "water", "water": "pond"}, {"water", "pond"}),
    # kinds people see and name though no classifying key holds them (issue 21)
    ({"power": "line", "name": "Bayreuth Nord - Kulmbach", "voltage": "110000"},
     {"Bayreuth Nord - Kulmbach", "power line", "power lines"}),
    ({"power": "tower"}, {"pylon"}),
    ({"amenity": "waste_disposal"}, {"waste disposal", "bin"}),
    # what people call things the tag values do not say (held-out set human_more)
    ({"railway": "rail", "operator": "ÖBB"}, {"railway tracks", "railway line", "ÖBB"}),
    ({"highway": "primary_link"}, {"slip road"}),
    ({"waterway": "drain", "name": "Egelgraba"}, {"Egelgraba", "ditch", "drainage ditch"}),
    ({"landuse": "military", "name": "Bundesheer Wasserübungsplatz"},
     {"military", "military area", "army grounds"}),
    ({"natural": "wetland", "wetland": "reedbed"}, {"wetland", "marsh", "reeds"}),
    ({"leisure": "slipway"}, {"slipway", "boat ramp"}),
    ({"highway": "footway", "cycleway": "designated", "name": "Treppelweg"},
     {"Treppelweg", "footpath", "cycle path", "bike path"}),
    ({"highway": "cycleway"}, {"bike path", "cycle path"}),
    ({"highway": "footway", "surface": "fine_gravel"}, {"footpath", "path", "gravel path"}),
    ({"highway": "track", "surface": "grass"}, {"farm track", "grass track", "grassy track"}),
    # everyday words of name-free text (issue 16, freetext)
    ({"highway": "unclassified"}, {"road", "lane"}),
    ({"highway": "living_street", "name": "Ledergasse"}, {"Ledergasse", "street", "lane"}),
    ({"highway": "service", "service": "alley"}, {"service road", "alley", "lane"}),
    ({"highway": "secondary", "cycleway:right": "lane"}, {"main road", "bike lane",
                                                           "cycle lane"}),
    ({"amenity": "fast_food"}, {"fast food", "takeaway"}),
    ({"amenity": "parking", "parking": "multi-storey"}, {"parking garage",
                                                         "multi-storey car park"}),
    ({"landuse": "railway", "name": "Bahnhof Krems"}, {"railway", "rail yard"}),
    ({"leisure": "sports_centre"}, {"sports centre", "sports hall"}),
    ({"leisure": "miniature_golf"}, {"miniature golf", "minigolf"}),
    ({"highway": "street_lamp"}, {"street lamp", "lamp post"}),
    ({"highway": "residential", "oneway": "yes", "name": "Fabrikweg"},
     {"Fabrikweg", "street", "one-way street"}),
    # words of everyday English, UK, Australian, Canadian and US (terms v8)
    ({"amenity": "fuel"}, {"petrol station", "gas station", "servo", "service station"}),
    ({"shop": "alcohol", "name": "LCBO"}, {"LCBO", "liquor store", "off-licence",
                                           "bottle shop"}),
    ({"shop": "convenience"}, {"convenience store", "corner shop", "milk bar", "bodega"}),
    ({"amenity": "pharmacy"}, {"pharmacy", "chemist", "drugstore"}),
    ({"amenity": "parking", "parking": "multi-storey"}, {"parkade", "parking garage"}),
    ({"amenity": "parking"}, {"car park", "parking lot"}),
    ({"railway": "tram_stop"}, {"tram stop", "streetcar stop", "light rail stop"}),
    ({"public_transport": "platform", "ferry": "yes"}, {"ferry wharf"}),
    ({"amenity": "ferry_terminal"}, {"ferry terminal", "ferry wharf"}),
    ({"highway": "service", "service": "alley"}, {"alley", "laneway"}),
    ({"amenity": "biergarten"}, {"beer garden", "biergarten"}),
    ({"amenity": "drinking_water"}, {"drinking fountain", "bubbler"}),
    ({"amenity": "vending_machine", "vending": "public_transport_tickets"},
     {"vending machine", "ticket machine"}),
    ({"amenity": "vending_machine", "vending": "bicycle_tube"}, {"bicycle tube machine"}),
    ({"man_made": "dyke"}, {"dyke", "dam", "embankment"}),
    ({"waterway": "dam"}, {"dam"}),
    ({"amenity": "shelter", "shelter_type": "public_transport"}, {"shelter", "bus shelter"}),
    ({"highway": "footway", "footway": "crossing", "crossing": "zebra"},
     {"pedestrian crossing", "zebra crossing"}),
    ({"railway": "station", "station": "subway"}, {"subway station", "metro station"}),
    ({"office": "insurance"}, {"insurance office", "office"}),
    ({"highway": "motorway"}, {"motorway", "freeway"}),
])
def test_element_terms_keep_every_name_and_kind(tags, expected):
    assert expected <= terms(tags)


def test_element_terms_kinds_and_order():
    got = element_terms({"name": "Al Capone", "amenity": "restaurant", "cuisine": "italian",
                         "operator": "Capone GmbH", "name:en": "Al Capone"})
    assert got[0] == ("Al Capone", "name")  # one entry per spelling, names first
    assert ("Capone GmbH", "operator") in got
    assert {k for _, k in got} == {"name", "operator", "class", "detail"}
    assert element_terms({}) == []
    assert element_terms({"shop": "no"}) == []
    # a footway without a bicycle designation is no cycle path
    assert "cycle path" not in terms({"highway": "footway", "bicycle": "yes"})
    assert not any("gravel" in t for t in terms({"building": "yes", "surface": "gravel"}))


@pytest.fixture(scope="module")
def krems_centre(shared_osm):
    """The Krems old town around Untere Landstraße, as the library builds it."""
    bbox = (48.4090, 15.5965, 48.4135, 15.6045)
    features = read_extract(shared_osm("krems.osm.gz"), bbox=bbox)
    city = parse_city("krems_centre", {"source": "x.osm", "bbox": list(bbox), "spacing_m": 50},
                      origin="test", base=shared_osm("krems.osm.gz").parent)
    cells, nodes, edges, _ = build_scene_tables(city, features, bbox)
    t = node_terms(features, zip(nodes["osm_type"], nodes["osm_id"], strict=True))
    return features, cells, nodes, edges, t


def test_node_terms_cover_scene_nodes_only(krems_centre):
    features, _, nodes, _, t = krems_centre
    keys = set(zip(nodes["osm_type"], nodes["osm_id"], strict=True))
    assert set(zip(t["osm_type"], t["osm_id"], strict=True)) <= keys
    al_capone = t[(t["osm_type"] == "node") & (t["osm_id"] == 472977136)]
    assert {"Al Capone", "restaurant", "italian restaurant", "italian"} <= set(al_capone["term"])
    # every node is reachable by its label too (CityGraphs adds it)
    named = features[features["name"].notna()]
    assert named["name"].iloc[0] in set(t["term"])


@pytest.fixture(scope="module")
def krems_graphs(krems_centre):
    _, cells, nodes, edges, t = krems_centre
    city = CityGraphs.from_tables("krems_centre", cells, nodes, edges, t)
    return city, Similarity(LabelVectors(), city.terms)


def _cells_with(city, nodes, osm_id):
    return set(city.row_of(nodes.loc[nodes["osm_id"] == osm_id, "cell_id"].unique()))


@pytest.mark.parametrize("text", ["italian restaurant", "a pizza place"])
def test_match_finds_a_named_node_by_its_kind(krems_centre, krems_graphs, text):
    _, _, nodes, _, _ = krems_centre
    city, sim = krems_graphs
    scores = match_scores(SceneGraph([text]), city, sim)
    best = set(np.flatnonzero(scores >= scores.max() - 1e-6))
    # the only Italian restaurant here is "Al Capone": its label alone never says so
    assert best & _cells_with(city, nodes, 472977136)
    without_terms = CityGraphs.from_tables("k", *krems_centre[1:4])
    plain = match_scores(SceneGraph([text]), without_terms, Similarity(
        LabelVectors(), without_terms.terms))
    assert plain.max() < scores.max()


def test_match_folds_accents_and_spelling(krems_centre, krems_graphs):
    _, _, nodes, _, _ = krems_centre
    city, sim = krems_graphs
    scores = match_scores(SceneGraph(["Untere Landstrasse"]), city, sim)
    street = nodes.loc[nodes["label"] == "Untere Landstraße", "osm_id"].iloc[0]
    assert int(np.argmax(scores)) in _cells_with(city, nodes, street)


def test_diagonal_and_distance_pick_the_right_cell(krems_centre, krems_graphs):
    _, _, nodes, _, _ = krems_centre
    city, sim = krems_graphs
    # "the Italian restaurant about 20 m southeast of me": of the cells holding it,
    # the one where it lies ~20 m to the southeast must win.
    text = SceneGraph(["italian restaurant", "observer"], [(0, 1, "south"), (0, 1, "east")],
                      observer=1, distances={0: 20.0})
    rows = sorted(_cells_with(city, nodes, 472977136))
    scores = match_scores(text, city, sim, rows)
    sub = nodes[(nodes["osm_id"] == 472977136)].set_index("cell_id")
    pos = sub.loc[city.cell_ids[rows], ["east_m", "north_m"]].to_numpy()
    fit = (np.clip((pos @ np.array([1, -1]) / np.sqrt(2)) / np.linalg.norm(pos, axis=1), 0, 1)
           * np.clip(1 - np.abs(np.linalg.norm(pos, axis=1) - 20) / 20, 0, 1))
    assert int(np.argmax(scores)) == int(np.argmax(fit))


def test_scene_node_terms_asset_and_sql(kitti_built):
    root, result = kitti_built
    t = warehouse.read_table("scene_node_terms", "kitti", root)
    assert list(t.columns) == ["city", "osm_type", "osm_id", "term", "kind"]
    assert {"name", "class"} <= set(t["kind"])
    mats = {m.asset_key.to_user_string(): m.materialization.metadata
            for m in result.get_asset_materialization_events()}
    assert mats["scene_node_terms"]["dagster/row_count"].value == len(t)
    joined = sql.query("SELECT count(*) AS n FROM scene_nodes JOIN scene_node_terms "
                       "USING (city, osm_type, osm_id) WHERE city = 'kitti'", root)
    assert joined["n"].iloc[0] >= len(warehouse.read_table("scene_nodes", "kitti", root))
    example = sql.query((sql.EXAMPLES_DIR / "nodes_by_kind.sql").read_text(), root)
    assert list(example.columns) == ["city", "cell_id", "label", "terms", "dist_m"]
    for row in example.itertuples():
        assert {"place of worship", "church", "mosque", "synagogue"} & set(row.terms)
    tags = warehouse.read_table("osm_features", "kitti", root)["tags"].map(json.loads)
    worship = sum("place_of_worship" == x.get("amenity") for x in tags)
    assert (len(example) > 0) == (worship > 0)
