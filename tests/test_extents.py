"""A settlement's or district's map point seen as the disc the place spans."""

from __future__ import annotations

import numpy as np
import shapely
from conftest import geoms_table

from gotpr.position.extents import INSIDE_M, PLACE_EXTENT_M, point_extents
from gotpr.position.geoms import CityGeometry
from gotpr.position.lattice import LatticeParams, Objects, score_points, view
from gotpr.retrieval.match import MatchParams
from gotpr.scene.geometry import offset_latlon
from gotpr.scene.graph import SceneGraph

LAT0, LON0 = 50.0150, 11.4950


def _geo():
    # a hamlet's node at the origin, a bus stop 40 m east of it, a street 5 m north
    shapes = [("point", shapely.Point(0, 0)), ("point", shapely.Point(40, 0)),
              ("line", shapely.LineString([(-80, 5), (80, 5)]))]
    geo = CityGeometry.from_arrow(geoms_table(shapes, LAT0, LON0), LAT0, LON0)
    terms = ["Muckenreuth", "hamlet", "bus stop", "hamlet road"]
    # scene node rows: element, term indices (-1 pads); the street's term is no place
    elem = np.array([0, 1, 2, -1])
    node_terms = np.array([[0, 1], [2, -1], [3, -1], [1, -1]])
    geo.extent = point_extents(geo.kind, elem, node_terms, terms)
    return geo


def _points(geo, offsets):
    lat, lon = zip(*(offset_latlon(LAT0, LON0, e, n) for e, n in offsets), strict=True)
    return geo.to_plane(np.array(lat), np.array(lon))


def test_only_a_place_point_gets_an_extent():
    geo = _geo()
    assert geo.extent.tolist() == [PLACE_EXTENT_M["hamlet"], 0.0, 0.0]
    # a line is never widened, even when its terms hold a place word
    kind = np.array(["line"], dtype=object)
    assert point_extents(kind, np.array([0]), np.array([[0]]), ["village"]).tolist() == [0.0]


def test_a_hamlet_node_is_near_from_anywhere_in_it_and_keeps_its_direction():
    geo = _geo()
    hamlet = PLACE_EXTENT_M["hamlet"]
    pts = _points(geo, [(0, 100), (0, 35), (0, 1)])
    seen = view(pts, geo, np.arange(3), LatticeParams())
    # from 100 m north: to the disc's edge, still due south
    np.testing.assert_allclose(seen.dist[0, 0], 100 - hamlet, atol=0.1)
    np.testing.assert_allclose([seen.east[0, 0], seen.north[0, 0]], [0, -(100 - hamlet)],
                               atol=0.1)
    # from inside: a few metres off in its own direction ("just north of the hamlet")
    np.testing.assert_allclose(seen.dist[1, 0], INSIDE_M, atol=0.05)
    assert seen.north[1, 0] < 0 and abs(seen.east[1, 0]) < 0.05
    np.testing.assert_allclose(seen.dist[2, 0], 1.0, atol=0.05)
    # other things are as far as they are
    np.testing.assert_allclose(seen.dist[0, 1], np.hypot(40, 100), atol=0.1)
    np.testing.assert_allclose(seen.dist[1, 2], 30.0, atol=0.1)


def test_in_the_hamlet_fits_its_whole_disc_not_only_its_node():
    geo = _geo()
    text = SceneGraph(labels=["Muckenreuth", "observer"], edges=[(1, 0, "near")], observer=1)
    cand = Objects(elems=np.arange(1), local=[np.arange(1)], credit=[np.ones(1, np.float32)])
    pts = _points(geo, [(0, 2), (0, 40), (30, -30)])
    with_disc = score_points(text, [0], np.ones(1), cand, view(pts, geo, np.arange(1),
                             LatticeParams()), MatchParams(), LatticeParams()).total
    geo.extent = None
    as_point = score_points(text, [0], np.ones(1), cand, view(pts, geo, np.arange(1),
                            LatticeParams()), MatchParams(), LatticeParams()).total
    # as a bare point, 40 m off the node scores far below standing on it; as the
    # hamlet, every spot in it nearly as well (its node a few metres off)
    assert as_point[1] < as_point[0] - 0.3 and as_point[2] < as_point[0] - 0.3
    for inside in (1, 2):
        assert with_disc[inside] > with_disc[0] - 0.05
        assert with_disc[inside] > as_point[inside] + 0.3
