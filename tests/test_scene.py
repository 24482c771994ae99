"""Cells and scene graphs on real extracts and on hand-placed features."""

import json

import geopandas as gpd
import numpy as np
import pytest
from pyproj import Geod
from shapely.geometry import LineString, Point, box

from gotpr.cities import City
from gotpr.errors import EmptyAreaError
from gotpr.osm.extract import read_extract
from gotpr.scene import checks
from gotpr.scene.build import FeatureSet, label_for, relation_edges
from gotpr.scene.cells import block_split, build_scene_tables, grid_points
from gotpr.scene.geometry import direction, offset_latlon

GEOD = Geod(ellps="WGS84")


def features(rows):
    return gpd.GeoDataFrame(
        {
            "osm_type": ["node"] * len(rows),
            "osm_id": np.arange(1, len(rows) + 1),
            "name": [r[1].get("name") for r in rows],
            "tags": [json.dumps(r[1]) for r in rows],
        },
        geometry=[r[0] for r in rows],
        crs=4326,
    )


def test_labels_follow_name_then_key_priority():
    assert label_for({"name": "St. Mary's", "amenity": "place_of_worship"})[0] == "St. Mary's"
    assert label_for({"building": "yes", "amenity": "fast_food"})[:3] == (
        "fast food", "amenity", "fast_food")
    assert label_for({"building": "yes"})[0] == "building"
    assert label_for({"landuse": "grass", "building": "no"})[0] == "grass"


def test_direction_tie_rule():
    assert direction(0, 5) == "north" and direction(0, -5) == "south"
    assert direction(5, 1) == "east" and direction(-5, 1) == "west"
    assert direction(3, 3) == "north" and direction(3, -3) == "south"  # ties: north/south axis
    assert direction(0, 0) == "north"


@pytest.mark.parametrize("lat, lon", [(49.01, 8.42), (-33.86, 151.21), (43.66, -79.39),
                                      (60.17, 24.94), (69.65, 18.96)])
def test_positions_are_metres_east_north_at_any_latitude(lat, lon):
    east_pt = offset_latlon(lat, lon, 30.0, 0.0)
    north_pt = offset_latlon(lat, lon, 0.0, -20.0)
    fs = FeatureSet(features([(Point(east_pt[1], east_pt[0]), {"amenity": "cafe"}),
                              (Point(north_pt[1], north_pt[0]), {"shop": "bakery"})]))
    view = fs.view(lat, lon, 50).set_index("label")
    for label, (e, n) in {"cafe": (30.0, 0.0), "bakery": (0.0, -20.0)}.items():
        lat2, lon2 = (east_pt if label == "cafe" else north_pt)
        _, _, geodesic = GEOD.inv(lon, lat, lon2, lat2)
        assert view.loc[label, "east_m"] == pytest.approx(e, abs=0.11)
        assert view.loc[label, "north_m"] == pytest.approx(n, abs=0.11)
        assert view.loc[label, "dist_m"] == pytest.approx(geodesic, abs=0.15)
    assert view.loc["cafe", "bearing"] == pytest.approx(90, abs=0.5)
    assert view.loc["bakery", "bearing"] == pytest.approx(180, abs=0.5)


def test_nearest_point_of_a_polygon_and_a_line():
    lat, lon = 49.0, 8.4
    a = offset_latlon(lat, lon, 10, -40)
    b = offset_latlon(lat, lon, 40, 40)
    park = box(a[1], a[0], b[1], b[0])  # spans 10..40 m east
    s = offset_latlon(lat, lon, -60, -15)
    t = offset_latlon(lat, lon, 60, -15)
    street = LineString([(s[1], s[0]), (t[1], t[0])])
    fs = FeatureSet(features([(park, {"leisure": "park"}), (street, {"name": "Hauptstraße"})]))
    view = fs.view(lat, lon, 50).set_index("label")
    assert view.loc["park", ["east_m", "north_m"]].tolist() == pytest.approx([10, 0], abs=0.15)
    assert view.loc["Hauptstraße", ["east_m", "north_m"]].tolist() == pytest.approx(
        [0, -15], abs=0.15)
    inside = fs.view(*offset_latlon(lat, lon, 20, 0), 50).set_index("label")
    assert inside.loc["park", "dist_m"] == 0


def test_grid_by_spacing_and_by_count():
    g = grid_points((49.0, 8.4, 49.01, 8.42), spacing_m=100)
    assert len(g.lats) == 12 * 15
    spacing = GEOD.inv(g.lons[0], g.lats[0], g.lons[1], g.lats[1])[2]
    assert spacing == pytest.approx(100, rel=0.01)
    paper = grid_points((48.94, 8.28, 49.09, 8.54), n_cells=1000)
    assert abs(len(paper.lats) - 1000) <= 40


def test_block_split_is_deterministic_and_keeps_neighbours_together():
    g = grid_points((60.16, 24.93, 60.18, 24.96), spacing_m=50)
    a = block_split(g.lats, g.lons)
    assert (a == block_split(g.lats, g.lons)).all()
    assert set(a) == {"train", "val", "test"}
    shares = {s: float(np.mean(a == s)) for s in ("train", "val", "test")}
    assert 0.5 < shares["train"] < 0.85
    # a cell's nearest neighbour (50 m away) shares its split far more often than chance
    same = np.mean(a[:-1] == a[1:])
    assert same > 0.7


def test_k_neighbour_edges_subset_of_full_graph():
    rng = np.random.default_rng(0)
    import pandas as pd

    nodes = pd.DataFrame({"cell_id": 0, "node_id": np.arange(30),
                          "east_m": rng.uniform(-40, 40, 30), "north_m": rng.uniform(-40, 40, 30)})
    full = relation_edges(nodes, 50.0)
    sparse = relation_edges(nodes, 50.0, k_neighbors=4)
    pairs = set(zip(full.src, full.dst, strict=True))
    assert set(zip(sparse.src, sparse.dst, strict=True)) <= pairs
    assert len(sparse) < len(full)
    degree = np.bincount(np.r_[sparse.src, sparse.dst], minlength=30)
    assert degree.min() >= 1


@pytest.mark.parametrize("extract", [
    "karlsruhe-kitti-0005.osm.bz2",
    pytest.param("sydney-cbd.osm.bz2", marks=pytest.mark.slow),  # the larger patches
    pytest.param("toronto-downtown.osm.bz2", marks=pytest.mark.slow),
])
def test_scene_tables_on_real_extracts_pass_every_check(shared_osm, extract):
    feats = read_extract(shared_osm(extract))
    b = feats.total_bounds
    city = City(name="t", source=str(shared_osm(extract)), spacing_m=50)
    cells, nodes, edges, _ = build_scene_tables(city, feats, (b[1], b[0], b[3], b[2]))
    assert len(cells) > 20 and len(edges) > len(cells)
    assert set(cells.columns) >= {"city", "cell_id", "lat", "lon", "n_nodes", "split"}
    for n_bad, message in (
        checks.cells_have_min_nodes(cells, nodes, city.min_nodes),
        checks.edges_within_cell(nodes, edges),
        checks.relations_match_positions(nodes, edges),
        checks.positions_finite(nodes),
        checks.positions_within_radius(nodes, city.radius_m),
    ):
        assert n_bad == 0, message


def test_checks_catch_broken_tables(shared_osm):
    feats = read_extract(shared_osm("karlsruhe-kitti-0005.osm.bz2"))
    b = feats.total_bounds
    city = City(name="t", source="x", spacing_m=50)
    cells, nodes, edges, _ = build_scene_tables(city, feats, (b[1], b[0], b[3], b[2]))
    bad_edges = edges.copy()
    bad_edges.loc[0, "relation"] = {"north": "south"}.get(bad_edges.loc[0, "relation"], "north")
    bad_edges.loc[1, "dst"] = 999
    assert checks.relations_match_positions(nodes, bad_edges.iloc[[0]])[0] == 1
    assert checks.edges_within_cell(nodes, bad_edges)[0] == 1
    bad_nodes = nodes.copy()
    bad_nodes.loc[0, "east_m"] = np.nan
    bad_nodes.loc[1, "north_m"] = 80.0
    assert checks.positions_finite(bad_nodes)[0] == 1
    assert checks.positions_within_radius(bad_nodes, 50)[0] == 1
    assert checks.cells_have_min_nodes(cells, nodes.iloc[5:], 6)[0] >= 1


def test_area_with_too_few_features_is_an_empty_area_error():
    lat, lon = 49.0, 8.4
    feats = features([(Point(lon, lat), {"amenity": "bench"})])
    city = City(name="t", source="x", spacing_m=50)
    with pytest.raises(EmptyAreaError, match="none of .* grid points has >= 6 features"):
        build_scene_tables(city, feats, (lat - 0.001, lon - 0.001, lat + 0.001, lon + 0.001))
