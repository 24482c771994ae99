"""Reading local OSM extracts: each format to one schema, bbox filter, geometry rules, bad input."""

from __future__ import annotations

import bz2
import gzip
import json
import textwrap

import pytest
import shapely
from shapely.geometry import LineString, box

from gotpr import settings
from gotpr.errors import ExtractError
from gotpr.osm.extract import FEATURE_COLUMNS, _way_polygon, extract_bounds, is_area, read_extract

# (file, minimum and maximum number of features): wide ranges, they catch a
# reader that drops a whole element type or lets every untagged node through
EXTRACTS = {
    "karlsruhe-kitti-0005.osm.bz2": (400, 700),
    "krems.osm.gz": (2000, 3500),
    "andorra.osm.pbf": (2500, 4500),
    "helsinki.osm.pbf": (7000, 12000),
}

_CACHE: dict[str, object] = {}


def _read(path, **kwargs):
    # each extract is read once per session for the schema checks (the CPUs are shared)
    key = f"{path}|{sorted(kwargs.items())}"
    if key not in _CACHE:
        _CACHE[key] = read_extract(path, **kwargs)
    return _CACHE[key]


def _assert_schema(frame, tag_keys=settings.TAG_KEYS):
    assert tuple(frame.columns) == FEATURE_COLUMNS
    assert frame.crs.to_epsg() == 4326
    assert str(frame["osm_id"].dtype) == "int64"
    assert set(frame["osm_type"]) <= {"node", "way", "relation"}
    assert not frame.duplicated(["osm_type", "osm_id"]).any()
    wanted = {*tag_keys, "name"}
    for osm_type, name, tags_text, geom in (
        frame[["osm_type", "name", "tags", "geometry"]].head(400).itertuples(index=False)
    ):
        tags = json.loads(tags_text)
        assert list(tags) == sorted(tags), "tags JSON must have sorted keys"
        assert wanted & tags.keys(), tags
        assert name == (tags.get("name") or None)
        assert geom is not None and not geom.is_empty and geom.is_valid
        if osm_type == "node":
            assert geom.geom_type == "Point"
        elif osm_type == "way":
            assert geom.geom_type in {"LineString", "Polygon", "MultiPolygon"}
        else:
            assert geom.geom_type in {"Polygon", "MultiPolygon"}


@pytest.mark.parametrize("name", sorted(EXTRACTS))
def test_each_format_reads_to_the_schema(shared_osm, name):
    frame = _read(shared_osm(name))
    low, high = EXTRACTS[name]
    assert low <= len(frame) <= high
    _assert_schema(frame)
    counts = frame["osm_type"].value_counts()
    assert counts.get("node", 0) > 50 and counts.get("way", 0) > 50
    # sorted by type (node, way, relation) then id: a stable order for both sources
    rank = frame["osm_type"].map({"node": 0, "way": 1, "relation": 2})
    assert rank.is_monotonic_increasing
    assert frame.geom_type.isin(["Polygon"]).any()


def test_plain_osm_equals_compressed(shared_osm, tmp_path):
    source = shared_osm("karlsruhe-kitti-0005.osm.bz2")
    plain = tmp_path / "kitti.osm"
    plain.write_bytes(bz2.decompress(source.read_bytes()))
    from_plain = read_extract(plain)
    from_bz2 = _read(source)
    _assert_schema(from_plain)
    assert from_plain[["osm_type", "osm_id", "name", "tags"]].equals(
        from_bz2[["osm_type", "osm_id", "name", "tags"]]
    )
    assert from_plain.geometry.geom_equals_exact(from_bz2.geometry, tolerance=0).all()


def test_clipped_extract_counts_skipped_ways(shared_osm):
    frame = _read(shared_osm("helsinki.osm.pbf"))
    assert frame.attrs["skipped"].get("way_missing_nodes", 0) > 0


def test_multipolygon_relations_are_assembled(shared_osm):
    frame = _read(shared_osm("liechtenstein-2013.osm.pbf"))
    relations = frame[frame["osm_type"] == "relation"]
    assert len(relations) > 5
    assert relations.geom_type.isin(["Polygon", "MultiPolygon"]).all()


def test_bbox_keeps_intersecting_features(shared_osm):
    path = shared_osm("krems.osm.gz")
    bbox = (48.400, 15.600, 48.410, 15.620)  # south, west, north, east
    full = _read(path)
    clipped = read_extract(path, bbox=bbox)
    _assert_schema(clipped)
    window = box(bbox[1], bbox[0], bbox[3], bbox[2])
    assert 0 < len(clipped) < len(full)
    assert clipped.intersects(window).all()
    expected = full[full.intersects(window)]
    assert set(clipped["osm_id"]) == set(expected["osm_id"])


def test_bbox_outside_data_gives_empty_frame(shared_osm):
    frame = read_extract(shared_osm("karlsruhe-kitti-0005.osm.bz2"), bbox=(10, 10, 10.1, 10.1))
    assert frame.empty and tuple(frame.columns) == FEATURE_COLUMNS


def test_tag_keys_narrow_the_selection(shared_osm):
    path = shared_osm("karlsruhe-kitti-0005.osm.bz2")
    narrow = read_extract(path, tag_keys=("amenity",))
    assert 0 < len(narrow) < len(_read(path))
    _assert_schema(narrow, tag_keys=("amenity",))


def test_bounds_from_header_and_from_nodes(shared_osm):
    south, west, north, east = extract_bounds(shared_osm("krems.osm.gz"))
    assert (south, west, north, east) == pytest.approx(
        (48.3874372, 15.599556, 48.4141629, 15.6711388)
    )
    # the Overpass export has no <bounds>: computed from its nodes
    path = shared_osm("karlsruhe-kitti-0005.osm.bz2")
    south, west, north, east = extract_bounds(path)
    assert 49.0 < south < north < 49.03 and 8.41 < west < east < 8.44
    points = _read(path)
    points = points[points["osm_type"] == "node"]
    assert box(west, south, east, north).covers(shapely.union_all(points.geometry))


SMALL_OSM = """\
<?xml version="1.0" encoding="UTF-8"?>
<osm version="0.6" generator="hand">
  <node id="1" lat="48.000" lon="16.000"/>
  <node id="2" lat="48.000" lon="16.010"/>
  <node id="3" lat="48.010" lon="16.010"/>
  <node id="4" lat="48.010" lon="16.000"/>
  <node id="5" lat="48.003" lon="16.003"/>
  <node id="6" lat="48.003" lon="16.006"/>
  <node id="7" lat="48.006" lon="16.006"/>
  <node id="8" lat="48.006" lon="16.003"/>
  <node id="9" lat="48.005" lon="16.020">
    <tag k="amenity" v="pharmacy"/><tag k="name" v="Apo"/></node>
  <node id="10" lat="48.005" lon="16.030"><tag k="created_by" v="x"/></node>
  <node id="11" lat="48.005" lon="16.040"><tag k="name" v="Just a name"/></node>
  <way id="100"><nd ref="1"/><nd ref="2"/><nd ref="3"/><nd ref="4"/><nd ref="1"/>
    <tag k="building" v="yes"/></way>
  <way id="101"><nd ref="5"/><nd ref="6"/><nd ref="7"/><nd ref="8"/><nd ref="5"/>
    <tag k="highway" v="footway"/></way>
  <way id="102"><nd ref="5"/><nd ref="6"/><nd ref="7"/><nd ref="8"/><nd ref="5"/>
    <tag k="highway" v="pedestrian"/><tag k="area" v="yes"/></way>
  <way id="103"><nd ref="1"/><nd ref="9"/><tag k="highway" v="residential"/></way>
  <way id="104"><nd ref="1"/><nd ref="999"/><tag k="highway" v="service"/></way>
  <way id="105"><nd ref="1"/><nd ref="2"/><nd ref="3"/><nd ref="4"/><nd ref="1"/></way>
  <way id="106"><nd ref="5"/><nd ref="6"/><nd ref="7"/><nd ref="8"/><nd ref="5"/></way>
  <relation id="200"><member type="way" ref="105" role="outer"/>
    <member type="way" ref="106" role="inner"/>
    <tag k="type" v="multipolygon"/><tag k="landuse" v="grass"/></relation>
  <relation id="201"><member type="way" ref="103" role=""/>
    <tag k="type" v="route"/><tag k="name" v="Bus 1"/></relation>
</osm>
"""


@pytest.fixture()
def small_osm(tmp_path):
    path = tmp_path / "small.osm"
    path.write_text(SMALL_OSM, encoding="utf-8")
    return path


def test_geometry_rules_on_a_hand_made_file(small_osm):
    frame = read_extract(small_osm)
    _assert_schema(frame)
    kinds = {(t, i): g.geom_type for t, i, g in frame[["osm_type", "osm_id", "geometry"]].values}
    assert kinds == {
        ("node", 9): "Point",
        ("node", 11): "Point",  # a name alone is enough
        ("way", 100): "Polygon",  # closed building
        ("way", 101): "LineString",  # closed footway is a line
        ("way", 102): "Polygon",  # area=yes
        ("way", 103): "LineString",
        ("relation", 200): "Polygon",
    }
    hole = frame.set_index("osm_id").loc[200, "geometry"]
    assert len(hole.interiors) == 1
    assert frame.attrs["skipped"] == {"way_missing_nodes": 1, "relation_not_area": 1}
    assert frame.set_index("osm_id").loc[9, "name"] == "Apo"
    assert frame.set_index("osm_id").loc[100, "name"] is None


def test_gzip_of_the_same_xml_reads_the_same(small_osm, tmp_path):
    packed = tmp_path / "small.osm.gz"
    packed.write_bytes(gzip.compress(small_osm.read_bytes()))
    assert read_extract(packed)[["osm_type", "osm_id"]].equals(
        read_extract(small_osm)[["osm_type", "osm_id"]]
    )


def test_bounds_computed_for_hand_made_file(small_osm):
    assert extract_bounds(small_osm) == pytest.approx((48.0, 16.0, 48.01, 16.04))


@pytest.mark.parametrize(
    ("tags", "expected"),
    [
        ({"building": "yes"}, True),
        ({"highway": "footway"}, False),
        ({"highway": "services"}, True),
        ({"natural": "coastline"}, False),
        ({"natural": "water"}, True),
        ({"barrier": "fence"}, False),
        ({"barrier": "hedge"}, True),
        ({"building": "yes", "area": "no"}, False),
        ({"name": "Ring"}, False),
        ({"highway": "pedestrian", "area": "yes"}, True),
    ],
)
def test_is_area(tags, expected):
    assert is_area(tags) is expected


def test_self_intersecting_ring_is_repaired():
    bow_tie = _way_polygon(LineString([(0, 0), (1, 1), (1, 0), (0, 1), (0, 0)]))
    assert bow_tie.is_valid and bow_tie.geom_type == "MultiPolygon"
    flat = LineString([(0, 0), (1, 0), (2, 0), (0, 0)])
    assert _way_polygon(flat).geom_type == "LineString"  # no interior: stays a line


# ---------------------------------------------------------------- bad input


def _assert_extract_error(path, *words):
    for reader in (read_extract, extract_bounds):
        with pytest.raises(ExtractError) as info:
            reader(path)
        message = str(info.value)
        assert str(path) in message
        for word in words:
            assert word in message


def test_missing_file(tmp_path):
    _assert_extract_error(tmp_path / "nope.osm.pbf", "does not exist")


@pytest.mark.parametrize("suffix", [".txt", ".osm.xz", ".pbf", ".geojson"])
def test_unsupported_suffix(tmp_path, suffix):
    path = tmp_path / f"data{suffix}"
    path.write_text("x")
    _assert_extract_error(path, "unsupported suffix")


def test_truncated_bz2(shared_osm, tmp_path):
    data = shared_osm("karlsruhe-kitti-0005.osm.bz2").read_bytes()
    path = tmp_path / "half.osm.bz2"
    path.write_bytes(data[: len(data) // 2])
    _assert_extract_error(path, "truncated")


def test_xml_cut_in_the_middle(shared_osm, tmp_path):
    text = bz2.decompress(shared_osm("karlsruhe-kitti-0005.osm.bz2").read_bytes())
    path = tmp_path / "cut.osm"
    path.write_bytes(text[: len(text) // 2])
    _assert_extract_error(path, "truncated")


def test_truncated_gz_and_pbf(shared_osm, tmp_path):
    data = shared_osm("krems.osm.gz").read_bytes()
    path = tmp_path / "half.osm.gz"
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(ExtractError, match="truncated"):
        read_extract(path)
    data = shared_osm("andorra.osm.pbf").read_bytes()
    path = tmp_path / "half.osm.pbf"
    path.write_bytes(data[: len(data) // 2])
    # the PBF header survives truncation, so only the full read notices
    with pytest.raises(ExtractError, match="truncated"):
        read_extract(path)


@pytest.mark.parametrize(
    ("name", "content"),
    [
        ("notes.osm", b"hello, this is not OpenStreetMap\n"),
        ("page.osm", b"<html><body>404</body></html>\n"),
        ("notes.osm.pbf", b"hello, this is not OpenStreetMap\n"),
        ("notes.osm.gz", gzip.compress(b"hello, this is not OpenStreetMap\n")),
        ("empty.osm", b""),
    ],
)
def test_not_osm(tmp_path, name, content):
    path = tmp_path / name
    path.write_bytes(content)
    _assert_extract_error(path)


def test_osm_without_objects(tmp_path):
    path = tmp_path / "nothing.osm"
    path.write_text(textwrap.dedent('<?xml version="1.0"?>\n<osm version="0.6"></osm>\n'))
    with pytest.raises(ExtractError, match="contains no OSM"):
        read_extract(path)


@pytest.mark.parametrize("bbox", [(49.1, 8.4, 49.0, 8.5), (1, 2, 3), ("a", 1, 2, 3)])
def test_malformed_bbox(small_osm, bbox):
    with pytest.raises(ExtractError, match="bbox"):
        read_extract(small_osm, bbox=bbox)


# a stretch of Krems' 110 kV line north-west of the town: two unnamed line ways and a pylon
POWER_BBOX = (48.4070, 15.6505, 48.4085, 15.6525)  # south, west, north, east


def test_unnamed_power_lines_and_pylons_are_read(shared_osm):
    from gotpr.scene.build import label_for
    from gotpr.scene.terms import element_terms

    frame = read_extract(shared_osm("krems.osm.gz"), bbox=POWER_BBOX)
    tags = [json.loads(t) for t in frame["tags"]]
    lines = [(t, g) for t, g, n in zip(tags, frame.geometry, frame["name"], strict=True)
             if t.get("power") == "line" and n is None]
    pylons = [t for t in tags if t.get("power") == "tower" and "name" not in t]
    assert len(lines) >= 2 and all(g.geom_type == "LineString" for _, g in lines)
    assert pylons
    assert label_for(lines[0][0])[0] == "power line"
    assert label_for(pylons[0])[0] == "pylon"
    assert {"power line", "power lines"} <= {term for term, _ in element_terms(lines[0][0])}
    assert "pylon" in {term for term, _ in element_terms(pylons[0])}
