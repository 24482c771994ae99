"""Where exactly: the node geometry table, relations evaluated from lattice points on
hand-placed geometry, distinct places, and answers of a real city (issue 16)."""

import dagster as dg
import numpy as np
import pyarrow.parquet as pq
import pytest
import shapely
from conftest import geoms_table, pipeline_defs

from gotpr.position.geoms import TABLE, CityGeometry
from gotpr.position.lattice import LatticeParams, Objects, join_lines, score_points, view
from gotpr.position.refine import _line_groups
from gotpr.retrieval.match import MatchParams
from gotpr.scene.geometry import offset_latlon
from gotpr.scene.graph import SceneGraph
from gotpr.spread import best_of_groups, distinct, mass_radii, peaks
from gotpr.store import schema, warehouse
from pipelines.definitions import materialize

CITY = "krems_dev"
LAT0, LON0 = 48.41, 15.60


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    root = tmp_path_factory.mktemp("wh")
    result = materialize(pipeline_defs(root), dg.AssetSelection.groups("city_warehouse"),
                         partition_key=CITY)
    assert result.success
    return root


def test_geometry_table_has_its_schema_and_joins_scene_nodes_once_per_element(scene):
    path = warehouse.partition_dir(TABLE, CITY, scene) / "part-0.parquet"
    assert pq.read_schema(path).names == schema.TABLES[TABLE].names
    geoms = warehouse.read_table(TABLE, CITY, scene)
    nodes = warehouse.read_table("scene_nodes", CITY, scene)
    assert not geoms.duplicated(["osm_type", "osm_id"]).any()
    keys = nodes[["osm_type", "osm_id"]].drop_duplicates()
    joined = keys.merge(geoms, on=["osm_type", "osm_id"], how="left")
    assert joined["geometry"].notna().all() and len(geoms) == len(keys)
    assert len(nodes) > len(geoms)  # an element seen from several cells is stored once
    # the kind says what the geometry is, and a building stays an area
    shapes = shapely.from_wkb(geoms["geometry"].to_numpy())
    kind_of = {"Point": "point", "LineString": "line", "MultiLineString": "line",
               "Polygon": "polygon", "MultiPolygon": "polygon"}
    assert [kind_of.get(g.geom_type, "mixed") for g in shapes] == geoms["kind"].tolist()
    buildings = nodes[nodes["tag_key"] == "building"][["osm_type", "osm_id"]].drop_duplicates()
    kinds = buildings.merge(geoms, on=["osm_type", "osm_id"])["kind"]
    assert len(kinds) and (kinds[buildings.merge(geoms, on=["osm_type", "osm_id"])[
        "osm_type"] == "way"] == "polygon").all()
    # the plain coordinate lists are the WKB's own (an area's by its rings)
    for row, shape in zip(geoms.head(50).itertuples(), shapes[:50], strict=True):
        ring = shapely.boundary(shape) if row.kind == "polygon" else shape
        assert np.allclose(np.asarray(row.coords).reshape(-1, 2), shapely.get_coordinates(ring))
        assert sum(row.parts) * 2 == len(row.coords)
    # lon/lat (not metres): every geometry reaches into the city's box
    box = shapely.box(15.6000, 48.4085, 15.6065, 48.4115).buffer(0.001)
    assert shapely.intersects(shapes, box).all()


@pytest.fixture(scope="module")
def hand():
    shapes = {
        "building": ("polygon", shapely.box(0, 0, 10, 10)),
        "street": ("line", shapely.LineString([(-50, 20), (60, 20)])),
        "bench": ("point", shapely.Point(5, -15)),
    }
    return CityGeometry.from_arrow(geoms_table(shapes.values(), LAT0, LON0), LAT0, LON0)


def test_distances_offsets_and_inside_from_lattice_points(hand):
    pts = hand.to_plane(*zip(*[offset_latlon(LAT0, LON0, x, y)
                               for x, y in [(5, -20), (5, 5), (5, 30), (-10, 5)]], strict=True))
    seen = view(pts, hand, np.arange(3), LatticeParams())
    # from (5, -20) the building's nearest wall is 20 m north, the bench 5 m north
    np.testing.assert_allclose(seen.disp[0, 0], [0, 20], atol=0.05)
    np.testing.assert_allclose(seen.dist[0], [20, 40, 5], atol=0.05)
    # inside the building: distance 0; from north of the street the street is 10 m south
    assert seen.dist[1, 0] == 0 and np.allclose(seen.disp[1, 0], 0)
    np.testing.assert_allclose(seen.disp[2, 1], [0, -10], atol=0.05)
    np.testing.assert_allclose(seen.disp[3, 0], [10, 0], atol=0.05)  # wall to the east


def _score(hand, graph, points, credit=1.0):
    pts = hand.to_plane(*zip(*[offset_latlon(LAT0, LON0, x, y) for x, y in points], strict=True))
    objects = [i for i in range(graph.n_nodes) if i != graph.observer]
    cand = Objects(elems=np.array([0]), local=[np.array([0])] * len(objects),
                   credit=[np.array([credit], np.float32)] * len(objects))
    seen = view(pts, hand, cand.elems, LatticeParams())
    return score_points(graph, objects, np.ones(len(objects)), cand, seen, MatchParams(),
                        LatticeParams()).total


def test_a_point_south_of_a_building_fits_the_building_is_north(hand):
    north_of_me = SceneGraph(labels=["building", "observer"], edges=[(0, 1, "north")],
                             observer=1)
    south, diagonal, east, north = _score(hand, north_of_me,
                                          [(5, -15), (25, -15), (25, 5), (5, 25)])
    assert south > diagonal > east and diagonal > north
    # "about 30 m north": 30 m south of the wall beats 10 m south of it
    far = SceneGraph(labels=["building", "observer"], edges=[(0, 1, "north")], observer=1,
                     distances={0: 30.0})
    at_30, at_10 = _score(hand, far, [(5, -30), (5, -10)])
    assert at_30 > at_10


def test_a_street_of_several_ways_is_where_its_nearest_way_is():
    # one street mapped as two ways: 10 m north of the point, and a bend 30 m southwest
    shapes = [("line", shapely.LineString([(-20, 10), (20, 10)])),
              ("line", shapely.LineString([(-21, -21), (-40, -40)])),
              ("point", shapely.Point(-25, -25))]
    geo = CityGeometry.from_arrow(geoms_table(shapes, LAT0, LON0), LAT0, LON0)
    pts = geo.to_plane(*zip(offset_latlon(LAT0, LON0, 0, 0), strict=True))
    group = _line_groups(np.array(["Hauptstrasse", "Hauptstrasse", "Hauptstrasse"], object),
                         {0, 1, 2}, geo.kind)
    assert group[0] == group[1] >= 0 and group[2] == -1  # the bus stop of that name is no piece
    seen = join_lines(view(pts, geo, np.arange(3), LatticeParams()), group)
    # both ways are seen at the street's nearest stretch, 10 m north; the point stays apart
    np.testing.assert_allclose(seen.disp[0, 0], [0, 10], atol=0.05)
    np.testing.assert_allclose(seen.disp[0, 1], [0, 10], atol=0.05)
    np.testing.assert_allclose(seen.dist[0, 2], np.hypot(25, 25), atol=0.05)
    # so "the street is southwest of me" no longer fits here through the far way
    text = SceneGraph(labels=["street", "observer"], edges=[(0, 1, "south"), (0, 1, "west")],
                      observer=1)
    cand = Objects(elems=np.arange(2), local=[np.arange(2)],
                   credit=[np.ones(2, np.float32)])
    apart = score_points(text, [0], np.ones(1), cand, view(pts, geo, np.arange(2),
                         LatticeParams()), MatchParams(), LatticeParams()).total
    joined = score_points(text, [0], np.ones(1), cand, seen, MatchParams(),
                          LatticeParams()).total
    assert joined[0] < apart[0]


def test_a_direction_fits_fully_within_the_compass_slack():
    # a bench 20 m away seen at 0, 10 and 40 degrees east of the stated north
    shapes = [("point", shapely.Point(0, 0))]
    geo = CityGeometry.from_arrow(geoms_table(shapes, LAT0, LON0), LAT0, LON0)
    spots = [(-20 * np.sin(np.radians(a)), -20 * np.cos(np.radians(a))) for a in (0, 10, 40)]
    pts = geo.to_plane(*zip(*[offset_latlon(LAT0, LON0, x, y) for x, y in spots], strict=True))
    text = SceneGraph(labels=["bench", "observer"], edges=[(0, 1, "north")], observer=1)
    cand = Objects(elems=np.arange(1), local=[np.arange(1)], credit=[np.ones(1, np.float32)])
    seen = view(pts, geo, cand.elems, LatticeParams())
    slack = score_points(text, [0], np.ones(1), cand, seen, MatchParams(),
                         LatticeParams()).total
    assert slack[0] == pytest.approx(slack[1]) and slack[2] < slack[1]
    exact = score_points(text, [0], np.ones(1), cand, seen, MatchParams(),
                         LatticeParams(direction_slack_deg=0.0)).total
    assert exact[1] < exact[0] and exact[2] < slack[2]


def test_inside_a_polygon_is_next_to_it(hand):
    inside = SceneGraph(labels=["building", "observer"], edges=[(1, 0, "near")], observer=1)
    centre, edge_out, away = _score(hand, inside, [(5, 5), (5, -5), (5, -40)])
    assert centre >= edge_out > away


def test_distinct_places_and_their_radius():
    xs, ys = np.meshgrid(np.arange(0, 100, 5.0), np.arange(0, 50, 5.0))
    pts = np.column_stack([xs.ravel(), ys.ravel()])
    score = -np.minimum(np.hypot(*(pts - [20, 20]).T), np.hypot(*(pts - [80, 20]).T) + 1)
    picks = peaks(pts, score, 5, 30.0)
    assert pts[picks[0]].tolist() == [20, 20] and pts[picks[1]].tolist() == [80, 20]
    chosen = pts[picks]
    gaps = np.hypot(*(chosen[:, None] - chosen[None]).transpose(2, 0, 1))
    assert (gaps[np.triu_indices(len(picks), 1)] >= 30).all()
    prob = np.exp(score / 2.0)
    one = np.zeros(len(pts), np.int64)
    centre = np.array([[20.0, 20.0]])
    r68 = mass_radii(pts, prob / prob.sum(), one, centre, 0.68, 2.5)[1][0]
    r95 = mass_radii(pts, prob / prob.sum(), one, centre, 0.95, 2.5)[1][0]
    assert 2.5 <= r68 < r95


def _radius_of_one_place(pts, prob, xy, mass, floor):
    """The mass radius of one place, straightforwardly (the vectorized form's reference)."""
    if not len(pts) or prob.sum() <= 0:
        return floor
    r = np.linalg.norm(pts - xy, axis=1)
    order = np.argsort(r, kind="stable")
    cum = np.cumsum(prob[order]) / prob.sum()
    return float(max(r[order][np.searchsorted(cum, mass)], floor))


def test_mass_radii_equal_each_place_alone():
    rng = np.random.default_rng(3)
    pts = np.round(rng.uniform(0, 200, (300, 2)) / 5) * 5  # lattice-like: ties in distance
    prob = rng.exponential(1.0, len(pts))
    prob /= prob.sum()
    xy = np.array([[40.0, 40.0], [150.0, 60.0], [100.0, 180.0], [500.0, 500.0]])
    owner = np.argmin(((pts[:, None] - xy[None]) ** 2).sum(axis=2), axis=1)
    shares, radii = mass_radii(pts, prob, owner, xy, 0.68, 5.0)
    for k in range(len(xy)):
        mine = owner == k
        assert shares[k] == float(prob[mine].sum())
        assert radii[k] == _radius_of_one_place(pts[mine], prob[mine], xy[k], 0.68, 5.0)
    assert radii[3] == 5.0 and shares[3] == 0.0  # a place that owns no point


def test_best_of_groups_and_distinct_places():
    values = np.array([1.0, 3.0, 3.0, 2.0, 5.0, 0.5], np.float32)
    group = np.array([0, 0, 0, 1, 1, 2])
    assert best_of_groups(values, group).tolist() == [1, 4, 5]  # first of ties, as argmax
    xy = np.array([[0.0, 0.0], [10.0, 0.0], [30.0, 0.0], [60.0, 0.0], [90.0, 0.0]])
    assert distinct(xy, 5, 30.0).tolist() == [0, 2, 3, 4]
    assert distinct(xy, 2, 30.0).tolist() == [0, 2]


def test_refinement_candidates_reach_into_the_ring_only_for_a_stated_distance(scene):
    """A thing beyond a cell's scene is a candidate of the lattice around that cell when
    the text gives it a distance that reaches it, and not otherwise (real Krems map)."""
    from gotpr.position.refine import PositionModel, RefineParams
    from gotpr.retrieval.ged import exact_similarity
    from gotpr.retrieval.match import object_credits, object_reach
    from gotpr.scene.citygraphs import CityGraphs

    city = CityGraphs.load(CITY, scene)
    model = PositionModel.load(city, scene)
    params = MatchParams()
    lay = city.layout(params.max_nodes, params.ring_m, params.far_m)
    width = city.label_idx.shape[1]
    found = None
    for row in range(len(city)):
        own = {city.labels[i] for i in city.label_idx[row] if i >= 0}
        for col in range(lay.own[row], lay.width):
            src = lay.source[row, col]
            label = city.labels[city.label_idx.ravel()[src]] if src >= 0 else None
            if label and label not in own and 55.0 < lay.need[row, col] < 80.0:
                found = row, col, label
                break
        if found:
            break
    assert found, "no cell sees a thing of its own kind only beyond its scene"
    row, col, label = found
    elem = model.elem_of.ravel()[lay.source[row, col]]
    assert elem >= 0 and lay.source[row, col] // width != row

    def candidates(distance):
        text = SceneGraph([label, "observer"], edges=[(0, 1, "north")], observer=1,
                          distances={} if distance is None else {0: distance})
        objects, _, best_of_combo = object_credits(text, city, exact_similarity, params)
        return model.candidates(best_of_combo, np.array([row]), params, RefineParams(),
                                object_reach(text, objects, params)).elems

    assert elem in candidates(float(lay.need[row, col]) - 10.0)
    assert elem not in candidates(None) and elem not in candidates(10.0)


def test_out_of_order_masses_are_pooled_into_a_non_increasing_sequence():
    from gotpr.spread import non_increasing

    assert non_increasing([0.19, 0.39, 0.1]) == pytest.approx([0.29, 0.29, 0.1])
    assert non_increasing([0.5, 0.2, 0.3, 0.1]) == pytest.approx([0.5, 0.25, 0.25, 0.1])
    assert non_increasing([0.1, 0.2, 0.3]) == pytest.approx([0.2, 0.2, 0.2])
    assert non_increasing([0.6, 0.3, 0.1]) == [0.6, 0.3, 0.1]  # in order: unchanged
    assert non_increasing([]) == []
