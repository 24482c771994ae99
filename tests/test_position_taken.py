"""A map object another text object names outright is not also the vaguer one."""

from __future__ import annotations

import numpy as np
import shapely
from conftest import geoms_table

from gotpr.position.geoms import CityGeometry
from gotpr.position.lattice import LatticeParams, Objects, score_points, view
from gotpr.position.refine import RefineParams
from gotpr.position.taken import TakenParams, taken_elsewhere
from gotpr.retrieval.match import MatchParams
from gotpr.scene.geometry import offset_latlon
from gotpr.scene.graph import SceneGraph

LAT0, LON0 = 47.14, 9.52


def _cand():
    # elements: 0 the hotel "Landhaus am Giessen", 1 the river Giessen
    # text objects: "hotel Landhaus am Giessen" (the hotel, outright), "Giessen" (the
    # hotel by a word of its name, the river a little better)
    return Objects(elems=np.arange(2), local=[np.array([0]), np.array([0, 1])],
                   credit=[np.array([1.0], np.float32), np.array([0.87, 0.9], np.float32)])


def test_a_candidate_named_outright_counts_half_for_the_vaguer_object():
    out = taken_elsewhere(_cand(), TakenParams())
    np.testing.assert_allclose(out.credit[0], [1.0])
    np.testing.assert_allclose(out.credit[1], [0.435, 0.9], rtol=1e-6)
    assert out.elems.tolist() == [0, 1] and [x.tolist() for x in out.local] == [[0], [0, 1]]
    # off by default (behind its knob)
    assert RefineParams().taken is None


def test_no_object_matching_it_outright_or_two_alike_change_nothing():
    cand = _cand()
    cand.credit[0] = np.array([0.85], np.float32)  # no outright match
    out = taken_elsewhere(cand, TakenParams())
    np.testing.assert_allclose(out.credit[1], [0.87, 0.9])
    # one thing said twice ("the CIAM, the water interpretation centre"): both alike
    same = Objects(elems=np.arange(1), local=[np.array([0])] * 2,
                   credit=[np.array([0.95], np.float32), np.array([0.92], np.float32)])
    np.testing.assert_allclose(taken_elsewhere(same, TakenParams()).credit[1], [0.92])


def test_where_only_the_hotel_is_the_river_is_not_there():
    # the hotel at the origin, the river 200 m west; "hotel ... 30 m west, the Giessen 30 m
    # west": 30 m east of the hotel the Giessen is only the hotel's word
    shapes = [("point", shapely.Point(0, 0)),
              ("line", shapely.LineString([(-200, -300), (-200, 300)]))]
    geo = CityGeometry.from_arrow(geoms_table(shapes, LAT0, LON0), LAT0, LON0)
    text = SceneGraph(labels=["hotel Landhaus am Giessen", "Giessen", "observer"],
                      edges=[(0, 2, "west"), (1, 2, "west")], observer=2,
                      distances={0: 30.0, 1: 30.0})
    lat, lon = zip(*(offset_latlon(LAT0, LON0, e, n) for e, n in [(30, 0), (-170, 0)]),
                   strict=True)
    seen = view(geo.to_plane(np.array(lat), np.array(lon)), geo, np.arange(2), LatticeParams())

    def total(cand):
        return score_points(text, [0, 1], np.ones(2), cand, seen, MatchParams(),
                            LatticeParams()).total

    before, after = total(_cand()), total(taken_elsewhere(_cand(), TakenParams()))
    # by the hotel the text's two things are one map object: it scores less than before
    assert after[0] < before[0] - 0.3
    # by the river nothing changed
    np.testing.assert_allclose(after[1], before[1], atol=1e-6)
