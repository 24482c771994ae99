"""The offline map (issue 16): the answers' neighbourhood as inline SVG from the city's
own geometry, and the script-free page of ``--map`` / ``GET /map`` (issue 20 row 4:
nothing a description says may run as script)."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from html.parser import HTMLParser

import pytest

from gotpr.cities import get_city
from gotpr.locate.locator import Answer, Result
from gotpr.osm.sources import load_features
from gotpr.report.mappage import answer_page, map_html
from gotpr.report.svgmap import DEFAULT_RADIUS_M, DrawableFeatures, classify, render_svg
from gotpr.store import warehouse
from gotpr.store.features import OsmFeatures
from gotpr.text.parse import parse_description

CITY = "kitti_map"
NS = "{http://www.w3.org/2000/svg}"
#: Issue 20 row 4's payload, and markup a name or a label might carry.
PAYLOAD = "X${alert(document.domain)}Y"
MARKUP = '</text><script>alert(1)</script><g onload="alert(2)">&amp;'
SHORT_MARKUP = "'<script>&</script>"  # short enough to fit along a street as its name


@dataclass
class _Match:  # the fields of gotpr.position.explain.Match
    query_label: str
    label: str
    osm_type: str
    osm_id: int
    dist_m: float = 12.0
    bearing_deg: float = 90.0
    held: list[str] = field(default_factory=list)
    failed: list[str] = field(default_factory=list)


@dataclass
class _Placed:  # a refined answer: the fields of Result the map reads
    rank: int
    cell_id: int
    lat: float
    lon: float
    score: float
    radius_m: float = 18.0
    confidence: float | None = None
    matches: list = field(default_factory=list)


@pytest.fixture(scope="module")
def built(tmp_path_factory, shared_osm):
    """KITTI's ``osm_features`` in a fresh warehouse (the map needs no other table)."""
    base = tmp_path_factory.mktemp("svgmap")
    cities = base / "cities.toml"
    cities.write_text(f"""
[cities.{CITY}]
source = "{shared_osm('karlsruhe-kitti-0005.osm.bz2')}"
spacing_m = 50
""", encoding="utf-8")
    root = base / "wh"
    features = load_features(get_city(CITY, cities), root)
    warehouse.write_table("osm_features", CITY, features, root)
    return root, features


@pytest.fixture(scope="module")
def city_map(built):
    root, _ = built
    return DrawableFeatures.from_features(OsmFeatures.load(CITY, root))


def _tags(features, i) -> dict:
    return json.loads(features["tags"].iloc[i])


def _first(features, city_map, kind, named=True) -> int:
    """The row of a feature of ``kind`` near the patch's middle."""
    mid = features.geometry.union_all().centroid
    rows = [i for i in range(len(features))
            if city_map.kinds[i] == kind and (not named or city_map.names[i])]
    assert rows, f"KITTI has no {kind}"
    return min(rows, key=lambda i: features.geometry.iloc[i].distance(mid))


def _svg(text: str) -> ET.Element:
    root = ET.fromstring(text)  # well-formed XML, or this raises
    assert root.tag == f"{NS}svg"
    return root


def _texts(root: ET.Element, cls: str) -> list[str]:
    return [el.text for el in root.iter(f"{NS}text") if el.get("class") == cls]


def test_classify_follows_the_tags():
    assert classify({"building": "yes"}, 3) == "building"
    assert classify({"highway": "residential", "name": "A"}, 1) == "minor"
    assert classify({"highway": "primary_link"}, 1) == "major"
    assert classify({"highway": "footway"}, 1) == "path"
    assert classify({"highway": "pedestrian", "area": "yes"}, 3) == "paved"
    assert classify({"waterway": "river"}, 1) == "waterway"
    assert classify({"natural": "coastline"}, 1) == "waterway"
    assert classify({"natural": "water"}, 6) == "water"
    assert classify({"leisure": "park"}, 3) == "green"
    assert classify({"railway": "tram"}, 1) == "rail"
    assert classify({"railway": "subway", "tunnel": "yes"}, 1) is None
    assert classify({"amenity": "cafe"}, 0) == "poi"
    assert classify({"landuse": "residential"}, 3) is None
    assert classify({"building": "yes"}, 1) is None  # a broken outline is not drawn


def test_city_map_reads_the_warehouse(built, city_map):
    _, features = built
    assert len(city_map) == len(features) > 500
    kinds = set(city_map.kinds) - {None}
    assert {"building", "minor", "major", "rail", "poi"} <= kinds
    row = _first(features, city_map, "building")
    assert city_map.index_of(features["osm_type"].iloc[row],
                             int(features["osm_id"].iloc[row])) == row
    assert city_map.index_of("way", -1) is None


def test_one_read_of_the_features_feeds_the_drawing_and_the_questions(built):
    """The drawing keeps the features' own geometries; the questions keep the nameable
    ones; a geometry the table cannot give is neither drawn nor asked about."""
    from gotpr.ask.surroundings import NameableFeatures

    root, frame = built
    features = OsmFeatures.load(CITY, root)
    assert len(features) == len(frame) and isinstance(features.tag_dicts()[0], dict)
    drawing = DrawableFeatures.from_features(features)
    nameable = NameableFeatures(features)
    assert drawing.geoms is features.geoms
    assert 0 < len(nameable) < len(features)
    assert set(zip(nameable.osm_type, nameable.osm_id.tolist(), strict=True)) <= set(
        zip(features.osm_type, features.osm_id.tolist(), strict=True))
    row = _first(frame, drawing, "minor")
    broken = OsmFeatures.from_columns(
        CITY, osm_type=["way", "way"], osm_id=[1, 2], name=["A", None],
        tags=[frame["tags"].iloc[row], None],
        geometry=[b"not wkb", frame.geometry.iloc[row]])
    assert broken.geoms[0] is None and broken.tag_dicts()[1] == {}
    assert list(DrawableFeatures.from_features(broken).kinds) == [None, None]
    assert len(NameableFeatures(broken)) == 0


def test_neighbourhood_svg(built, city_map):
    """Circles of the stated radius, ranks, streets named along them, matches highlighted."""
    _, features = built
    street = _first(features, city_map, "minor")
    house = _first(features, city_map, "building", named=False)
    at = features.geometry.iloc[street].interpolate(0.5, normalized=True)
    match = _Match("house", "a building", features["osm_type"].iloc[house],
                   int(features["osm_id"].iloc[house]))
    results = [_Placed(1, 7, at.y, at.x, 3.2, radius_m=17.5, matches=[match]),
               Result(rank=2, cell_id=8, lat=at.y + 0.0006, lon=at.x, score=2.9)]
    text = render_svg(city_map, results)
    root = _svg(text)
    circles = [c for c in root.iter(f"{NS}circle") if c.get("class") == "uncertainty"]
    # a cell-centre Result is drawn with its own (cell) radius
    cell_radius = results[1].radius_m
    assert sorted(float(c.get("r")) for c in circles) == sorted([17.5, cell_radius])
    assert sorted(_texts(root, "rank")) == ["1", "2"]
    names = _texts(root, "street-name")
    assert names and set(names) <= {str(n) for n in city_map.names if n}
    groups = {g.get("class") for g in root.iter(f"{NS}g")}
    assert {"building", "matches", "answers", "labels"} <= groups
    hit = next(g for g in root.iter(f"{NS}g") if g.get("class") == "matches")
    titles = [t.text for t in hit.iter(f"{NS}title")]
    assert titles == ["#1: house \u2192 a building (12 m)"]
    w, h = (float(v) for v in root.get("viewBox").split()[2:])
    assert 300 <= min(w, h) and max(w, h) < 600  # ~300 m around two answers 67 m apart
    assert len(text.encode()) < 300_000


def test_far_answers_are_named_not_drawn(city_map, built):
    _, features = built
    at = features.geometry.iloc[_first(features, city_map, "minor")].centroid
    results = [Result(rank=1, cell_id=1, lat=at.y, lon=at.x, score=1.0),
               Result(rank=2, cell_id=2, lat=at.y + 0.05, lon=at.x, score=0.9)]  # 5.6 km
    root = _svg(render_svg(city_map, results))
    assert len([c for c in root.iter(f"{NS}circle") if c.get("class") == "uncertainty"]) == 1
    assert "off this map: #2" in "".join(root.itertext())
    w, h = (float(v) for v in root.get("viewBox").split()[2:])
    assert max(w, h) <= 1500


def test_data_text_is_escaped_in_the_svg(built):
    """A street name, a matched label and a title carrying markup stay text."""
    _, features = built
    frame = features.copy()
    named = frame["name"].notna() & frame["tags"].str.contains('"highway"')
    frame.loc[named, "name"] = SHORT_MARKUP
    frame.loc[named, "tags"] = [json.dumps({**json.loads(t), "name": SHORT_MARKUP})
                                for t in frame.loc[named, "tags"]]
    city_map = DrawableFeatures.from_features(OsmFeatures.from_frame(CITY, frame))
    row = _first(frame, city_map, "minor")
    at = frame.geometry.iloc[row].interpolate(0.5, normalized=True)
    match = _Match(PAYLOAD, MARKUP, frame["osm_type"].iloc[row], int(frame["osm_id"].iloc[row]))
    text = render_svg(city_map, [_Placed(1, 1, at.y, at.x, 1.0, matches=[match])],
                      title=MARKUP + "\x00\x1b")
    assert "<script" not in text
    root = _svg(text)
    assert not [el for el in root.iter() if el.tag.endswith("script")]
    assert all(not k.startswith("on") for el in root.iter() for k in el.attrib)
    assert root.find(f"{NS}title").text == MARKUP  # the control characters dropped
    assert SHORT_MARKUP in _texts(root, "street-name")
    assert MARKUP in _texts(root, "match-name")


class _Tags(HTMLParser):
    def __init__(self):
        super().__init__()
        self.tags: list[tuple[str, list]] = []
        self.text: list[str] = []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, attrs))

    def handle_data(self, data):
        self.text.append(data)


def test_map_page_has_no_script_and_escapes_the_description(built, city_map):
    """Issue 20 row 4: the description's objects, notes and matches are text, not code."""
    text = f"a church and the {PAYLOAD} to my east, {MARKUP} to my north"
    graph = parse_description(text).graph
    assert PAYLOAD in graph.labels  # the parser keeps it: the page must escape it
    _, features = built
    at = features.geometry.iloc[_first(features, city_map, "minor")].centroid
    match = _Match(PAYLOAD, MARKUP, "way", -1, held=[MARKUP])  # not on the map: listed only
    answer = Answer(CITY, "hybrid", graph,
                    [_Placed(1, 3, at.y, at.x, 2.0, confidence=0.7, matches=[match])],
                    {"total": 1.0}, notes=[f"note {MARKUP}"])
    page = answer_page(answer, city_map, text=text)
    assert "<script" not in page.lower() and "http://" not in page.replace(
        'xmlns="http://www.w3.org/2000/svg"', "") and "https://" not in page
    parsed = _Tags()
    parsed.feed(page)
    assert "script" not in {t for t, _ in parsed.tags}
    assert not [a for _, attrs in parsed.tags for a, _ in attrs if a.startswith("on")]
    shown = "".join(parsed.text)
    assert text in shown and f"note {MARKUP}" in shown and PAYLOAD in shown
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in page
    assert "0.70" in shown and "18" in shown  # confidence and radius in the table


def test_map_html_of_a_city_without_features(built, tmp_path):
    """A city whose features are missing still gets a page: the answers alone."""
    result = Result(rank=1, cell_id=1, lat=49.01, lon=8.42, score=1.0)
    answer = Answer("nowhere", "bm25", parse_description("a church").graph, [result],
                    {"total": 1.0})
    page = map_html(answer, city_map=DrawableFeatures.empty("nowhere"))
    svg = page[page.index("<svg"):page.index("</svg>") + 6]
    root = _svg(svg)
    assert [c.get("r") for c in root.iter(f"{NS}circle") if c.get("class") == "uncertainty"
            ] == [f"{result.radius_m:.0f}"]
    assert not [g for g in root.iter(f"{NS}g") if g.get("class") == "building"]


def test_a_missing_radius_is_drawn_with_the_default(city_map, built):
    _, features = built
    at = features.geometry.iloc[_first(features, city_map, "minor")].centroid
    root = _svg(render_svg(city_map, [_Placed(1, 1, at.y, at.x, 1.0, radius_m=float("nan"))]))
    assert [c.get("r") for c in root.iter(f"{NS}circle") if c.get("class") == "uncertainty"
            ] == [f"{DEFAULT_RADIUS_M:.0f}"]
