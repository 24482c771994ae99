"""Across the street, at the corner, between: the finer relations evaluated from lattice
points on hand-placed geometry (issue 16), and what the explanation says of them."""

import numpy as np
import pytest
import shapely
from conftest import geoms_table

from gotpr.position.explain import explain
from gotpr.position.geoms import CityGeometry
from gotpr.position.lattice import LatticeParams, Objects, score_points, view
from gotpr.position.relations import (
    FineParams,
    FineScorer,
    fine_notes,
    replaced_near,
    said_as_finer,
)
from gotpr.position.streets import StreetSegments
from gotpr.retrieval.match import MatchParams
from gotpr.scene.geometry import offset_latlon
from gotpr.scene.graph import FineRelation, SceneGraph

LAT0, LON0 = 48.41, 15.60

#: element order of the hand-made city
KING, BAY, BAKERY, CHURCH, SCHOOL, MALL = range(6)


@pytest.fixture(scope="module")
def city():
    """King St runs east-west along y = 0, Bay St north-south along x = 0; a bakery
    north of King St, a church and a school south of it, a mall's block to the east."""
    return CityGeometry.from_arrow(geoms_table([
        ("line", shapely.LineString([(-80, 0), (80, 0)])),
        ("line", shapely.LineString([(0, -80), (0, 80)])),
        ("polygon", shapely.box(20, 10, 30, 20)),
        ("point", shapely.Point(-30, -20)),
        ("point", shapely.Point(30, -20)),
        ("polygon", shapely.box(40, -60, 100, -20)),
    ], LAT0, LON0), LAT0, LON0)


def _plane(city, points):
    return city.to_plane(*zip(*[offset_latlon(LAT0, LON0, x, y) for x, y in points],
                               strict=True))


def _setup(city, graph, elems_of):
    """Candidates: each text object's listed elements with label credit 1."""
    objects = [i for i in range(graph.n_nodes) if i != graph.observer]
    elems = np.unique(np.concatenate([elems_of[graph.labels[o]] for o in objects]))
    local = [np.searchsorted(elems, elems_of[graph.labels[o]]) for o in objects]
    cand = Objects(elems=elems, local=local,
                   credit=[np.ones(len(x), np.float32) for x in local])
    return objects, cand


def _terms(city, graph, elems_of, points, params=None):
    params = params or FineParams()
    objects, cand = _setup(city, graph, elems_of)
    pts = _plane(city, points)
    seen = view(pts, city, cand.elems, LatticeParams())
    region = (pts, 100.0)
    scorer = FineScorer(graph, objects, np.ones(len(objects)), cand, city,
                        StreetSegments.of(city, np.array([KING, BAY])), region, params)
    score = score_points(graph, objects, np.ones(len(objects)), cand, seen, MatchParams(),
                         LatticeParams(), points=pts, fine=scorer)
    return score, scorer, seen, cand, objects


def test_across_the_street_wants_a_street_between_and_a_street_s_width(city):
    g = SceneGraph(labels=["bakery", "observer"], edges=[(1, 0, "near")], observer=1,
                   fine=[FineRelation("across", 1, (0,))])
    # across King St, 10 m south of the bakery; the same distance on its own side; far off
    score, *_ = _terms(city, g, {"bakery": np.array([BAKERY])},
                       [(25, -5), (25, 35), (25, -70)])
    across, same_side, far = score.fine[0].geom
    assert across == pytest.approx(1.0)
    assert same_side == pytest.approx(FineParams().across_floor)
    assert far == 0.0
    assert score.fine[0].words == "across the street"


def test_across_a_named_line_is_the_line_crossed(city):
    # "the mall is across Bay St": from the west of Bay St, not from the east
    g = SceneGraph(labels=["mall", "observer", "Bay St"],
                   edges=[(0, 2, "near")], observer=1,
                   fine=[FineRelation("across", 0, (1,), via=2)])
    score, *_ = _terms(city, g, {"mall": np.array([MALL]), "Bay St": np.array([BAY])},
                       [(-5, -30), (35, -30)])
    west, east = score.fine[0].geom
    assert west > 0.9 and east < 0.3
    assert score.fine[0].words == "across Bay St"


def test_the_corner_of_two_streets_is_where_they_meet(city):
    g = SceneGraph(labels=["observer", "King St", "Bay St"],
                   edges=[(0, 1, "near"), (0, 2, "near")], observer=0,
                   fine=[FineRelation("corner", 0, (1, 2))])
    elems = {"King St": np.array([KING]), "Bay St": np.array([BAY])}
    score, scorer, *_ = _terms(city, g, elems, [(12, 12), (0, 30), (70, 2)])
    at_corner, up_bay, down_king = score.fine[0].geom
    assert at_corner == 1.0 and up_bay < 1.0 and down_king == 0.0
    assert score.total[0] > score.total[2]
    # the corner stands in for "near" both streets
    assert replaced_near(score.fine) == {(0, 1), (0, 2)}
    # one street: where it meets another
    one = SceneGraph(labels=["observer", "Bay St"], edges=[(0, 1, "near")], observer=0,
                     fine=[FineRelation("corner", 0, (1,))])
    score, *_ = _terms(city, one, {"Bay St": np.array([BAY])}, [(5, 5), (5, 60)])
    assert score.fine[0].geom[0] == 1.0 and score.fine[0].geom[1] == 0.0


def test_the_corner_of_a_building_is_near_its_vertices(city):
    g = SceneGraph(labels=["observer", "mall"], edges=[(0, 1, "near")], observer=0,
                   fine=[FineRelation("corner", 0, (1,))])
    score, *_ = _terms(city, g, {"mall": np.array([MALL])},
                       [(38, -18), (70, -15), (70, -110)])
    at_corner, mid_wall, beyond = score.fine[0].geom
    assert at_corner == 1.0 and mid_wall == pytest.approx(1.0 - (30.4 - 25) / 20, abs=0.05)
    assert beyond == 0.0


def test_between_two_objects_is_a_wide_angle_or_the_segment(city):
    g = SceneGraph(labels=["observer", "church", "school"],
                   edges=[(0, 1, "near"), (0, 2, "near")], observer=0,
                   fine=[FineRelation("between", 0, (1, 2))])
    elems = {"church": np.array([CHURCH]), "school": np.array([SCHOOL])}
    params = FineParams(between_weight=1.0)
    score, *_ = _terms(city, g, elems, [(0, -20), (0, -30), (0, -50), (-50, -20)], params)
    on_line, off_a_bit, wide, outside = score.fine[0].geom
    assert on_line == 1.0 and off_a_bit == 1.0  # 10 m off the line: 143 degrees
    assert wide == 0.0 and outside == 0.0
    assert score.fine[0].words == "between church and school"
    # one plural ground: two different matches of it
    houses = SceneGraph(labels=["observer", "houses"], edges=[(0, 1, "near")], observer=0,
                        fine=[FineRelation("between", 0, (1,))])
    score, *_ = _terms(city, houses, {"houses": np.array([CHURCH, SCHOOL])},
                       [(0, -20), (-40, -20)], params)
    assert score.fine[0].geom[0] == 1.0 and score.fine[0].geom[1] == 0.0


def test_a_relation_weighed_zero_is_explained_but_scores_nothing(city):
    g = SceneGraph(labels=["observer", "church", "school"],
                   edges=[(0, 1, "near"), (0, 2, "near")], observer=0,
                   fine=[FineRelation("between", 0, (1, 2))])
    elems = {"church": np.array([CHURCH]), "school": np.array([SCHOOL])}
    pts = [(0, -20), (-50, -20)]
    zero, *_ = _terms(city, g, elems, pts, FineParams(between_weight=0.0))
    plain, *_ = _terms(city, SceneGraph(labels=g.labels, edges=g.edges, observer=0),
                       elems, pts)
    np.testing.assert_allclose(zero.total, plain.total, rtol=1e-6)
    assert zero.fine[0].weight == 0.0 and zero.fine[0].geom[0] == 1.0


def test_why_here_lists_the_finer_relations_instead_of_next_to(city):
    g = SceneGraph(labels=["observer", "King St", "Bay St"],
                   edges=[(0, 1, "near"), (0, 2, "near")], observer=0,
                   fine=[FineRelation("corner", 0, (1, 2))])
    elems = {"King St": np.array([KING]), "Bay St": np.array([BAY])}
    score, scorer, seen, cand, objects = _terms(city, g, elems, [(12, 12), (70, 40)])
    pairs = said_as_finer(score.fine)
    for j, ok in ((0, True), (1, False)):
        matches = explain(g, objects, [f[j] for f in score.credit], seen.disp[j], cand.local,
                          cand.elems, lambda e: (g.labels[1 + int(e)], "way", int(e) + 1),
                          MatchParams(), fine=fine_notes(score.fine, j), fine_pairs=pairs)
        king = next(m for m in matches if m.query_label == "King St")
        words = "corner of King St and Bay St"
        assert (words in king.held) is ok and (words in king.failed) is not ok
        assert all("next to" not in m.held + m.failed for m in matches)


def test_a_bonus_relation_keeps_its_near_in_the_score_but_not_in_the_words(city):
    """"Across the street" is a bonus beside its ``near`` edge, which still scores; the
    explanation words the pair as the text said it, never as "next to"."""
    g = SceneGraph(labels=["bakery", "observer"], edges=[(1, 0, "near")], observer=1,
                   fine=[FineRelation("across", 1, (0,))])
    score, _, seen, cand, objects = _terms(city, g, {"bakery": np.array([BAKERY])},
                                           [(25, -5)])
    assert not score.fine[0].replaces and replaced_near(score.fine) == frozenset()
    assert said_as_finer(score.fine) == {(0, 1)}
    alone, *_ = _terms(city, SceneGraph(labels=g.labels, edges=[], observer=1, fine=g.fine),
                       {"bakery": np.array([BAKERY])}, [(25, -5)])
    assert score.total[0] != pytest.approx(alone.total[0])  # the near edge counted
    matches = explain(g, objects, [f[0] for f in score.credit], seen.disp[0], cand.local,
                      cand.elems, lambda e: ("bakery", "way", int(e) + 1), MatchParams(),
                      fine=fine_notes(score.fine, 0), fine_pairs=said_as_finer(score.fine))
    (bakery,) = matches
    assert "across the street" in bakery.held
    assert "next to" not in bakery.held + bakery.failed
