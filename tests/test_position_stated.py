"""A thing said to lie some way off is near at that distance, not pulled toward."""

from __future__ import annotations

import numpy as np
import shapely
from conftest import geoms_table

from gotpr.position.geoms import CityGeometry
from gotpr.position.lattice import LatticeParams, Objects, score_points, view
from gotpr.retrieval.match import MatchParams
from gotpr.scene.geometry import offset_latlon
from gotpr.scene.graph import SceneGraph

LAT0, LON0 = 50.0150, 11.4950


def _points(geo, offsets):
    lat, lon = zip(*(offset_latlon(LAT0, LON0, e, n) for e, n in offsets), strict=True)
    return geo.to_plane(np.array(lat), np.array(lon))


def _scores(distances):
    # a bus stop at the origin; "the bus stop is about 70 m east of me"
    geo = CityGeometry.from_arrow(geoms_table([("point", shapely.Point(0, 0))], LAT0, LON0),
                                  LAT0, LON0)
    text = SceneGraph(labels=["bus stop", "observer"], edges=[(0, 1, "east")], observer=1,
                      distances=distances)
    cand = Objects(elems=np.arange(1), local=[np.arange(1)], credit=[np.ones(1, np.float32)])
    # 70 m west of it (where the text puts the speaker), 40 m west, 85 m west
    pts = _points(geo, [(-70, 0), (-40, 0), (-85, 0)])
    seen = view(pts, geo, np.arange(1), LatticeParams())
    return score_points(text, [0], np.ones(1), cand, seen, MatchParams(), LatticeParams())


def test_a_stated_distance_past_far_keeps_the_thing_credited_there():
    scored = _scores({0: 70.0})
    # at its stated distance the bus stop keeps the credit of a thing at far_m (the
    # fade left it none), and the point there beats one 30 m closer
    far_credit = MatchParams().far_credit
    np.testing.assert_allclose(scored.credit[0][0, 0], far_credit, atol=1e-6)
    assert scored.total[0] > scored.total[1] + 0.05
    # 15 m past it the credit fades as it does 15 m past far_m
    assert 0.0 <= scored.credit[0][2, 0] < far_credit - 0.2


def test_without_a_stated_distance_the_nearer_point_wins():
    scored = _scores({})
    assert scored.credit[0][0, 0] == 0.0
    assert scored.total[1] > scored.total[0]


def _ring_scores(text, offsets):
    geo = CityGeometry.from_arrow(geoms_table([("point", shapely.Point(0, 0))], LAT0, LON0),
                                  LAT0, LON0)
    cand = Objects(elems=np.arange(1), local=[np.arange(1)], credit=[np.ones(1, np.float32)])
    seen = view(_points(geo, offsets), geo, np.arange(1), LatticeParams())
    return score_points(text, [0], np.ones(1), cand, seen, MatchParams(), LatticeParams())


def test_a_distance_with_no_direction_puts_the_speaker_on_a_ring():
    from gotpr.text.parse import parse_description

    # "the bus stop is about 40 m away": a distance, no relation at all
    g = parse_description("The bus stop is about 40 m away.").graph
    stop = g.labels.index("bus stop")
    assert g.edges == [] and g.distances == {stop: 40.0}
    text = SceneGraph(labels=["bus stop"], edges=[], distances={0: 40.0})
    # 40 m off in any direction beats standing at it
    scored = _ring_scores(text, [(40, 0), (0, -40), (0, 10)])
    assert min(scored.total[0], scored.total[1]) > scored.total[2] + 0.2
    np.testing.assert_allclose(scored.total[0], scored.total[1], atol=0.02)


def test_near_with_a_stated_distance_is_near_at_that_distance():
    # "about 40 m from the bus stop": near, but at 40 m, not at the stop
    text = SceneGraph(labels=["bus stop", "observer"], edges=[(1, 0, "near")], observer=1,
                      distances={0: 40.0})
    scored = _ring_scores(text, [(40, 0), (0, 5)])
    assert scored.total[0] > scored.total[1] + 0.2
