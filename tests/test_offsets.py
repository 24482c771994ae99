"""Cells seen from positions around their points (:mod:`gotpr.retrieval.offsets`), on hand-
placed cells and on a real Krems extract: a writer standing between cell points."""

import numpy as np
import pytest
from conftest import KREMS_BBOX
from handplaced import hand_placed_cells

from gotpr.cities import City
from gotpr.osm.extract import read_extract
from gotpr.retrieval.ged import exact_similarity
from gotpr.retrieval.match import MatchParams, match_scores, object_credits
from gotpr.retrieval.methods.base import zscore
from gotpr.retrieval.offsets import (
    OffsetParams,
    offset_gain,
    offset_points,
    offset_scores,
    raise_cells,
)
from gotpr.scene.cells import build_scene_tables
from gotpr.scene.citygraphs import CityGraphs
from gotpr.scene.geometry import EARTH_RADIUS_M
from gotpr.scene.graph import SceneGraph

PARAMS = MatchParams()
#: The compass as the parser writes it: a diagonal is its two edges.
COMPASS = {0: ["north"], 45: ["north", "east"], 90: ["east"], 135: ["south", "east"],
           180: ["south"], 225: ["south", "west"], 270: ["west"], 315: ["north", "west"]}


def _described(things) -> SceneGraph:
    """A description of ``[(label, bearing_deg, metres)]`` around the observer."""
    labels = [label for label, _, _ in things] + ["observer"]
    obs = len(things)
    edges = [(k, obs, rel) for k, (_, bearing, _) in enumerate(things)
             for rel in COMPASS[int(round(bearing / 45.0)) % 8 * 45]]
    return SceneGraph(labels, edges=edges, observer=obs,
                      distances={k: float(m) for k, (_, _, m) in enumerate(things)})


def _credits(text, city):
    return object_credits(text, city, exact_similarity, PARAMS)[1:]


def test_offset_points_are_the_point_then_a_circle_clockwise_from_north():
    pts = offset_points(25.0, 4)
    assert pts.shape == (5, 2)
    assert np.allclose(pts, [[0, 0], [0, 25], [25, 0], [0, -25], [-25, 0]], atol=1e-4)
    assert np.allclose(np.hypot(*offset_points(20.0, 8)[1:].T), 20.0)


def test_a_spot_between_two_points_fits_best_from_the_offset_towards_it():
    """Cell 1 lies 50 m north of cell 0; the writer stands midway. From there the bus stop
    is 15 m south and the bench 15 m north: from cell 0's point the bench is 40 m off,
    from cell 1's the bus stop is 40 m off; from the midpoint both fit."""
    city = hand_placed_cells({
        0: (0.0, [(1, "bus stop", 0.0, 10.0), (2, "bench", 0.0, 40.0)]),
        1: (50.0, [(1, "bus stop", 0.0, -40.0), (2, "bench", 0.0, -10.0)]),
        2: (400.0, [(3, "bus stop", 0.0, -15.0), (4, "tree", 0.0, 15.0)]),
    })
    text = _described([("bus stop", 180, 15), ("bench", 0, 15)])
    credits = _credits(text, city)
    s = offset_scores(text, city, [0, 1, 2], offset_points(25.0, 4), credits, PARAMS)
    # from each point itself: the match's own score
    assert s[:, 0] == pytest.approx(
        match_scores(text, city, exact_similarity, [0, 1, 2], PARAMS), abs=1e-6)
    assert s[0].argmax() == 1 and s[1].argmax() == 3  # cell 0 looks north, cell 1 south
    assert s[0, 1] > s[0, 0] + 0.2 and s[1, 3] > s[1, 0] + 0.2
    assert s[0, 1] == pytest.approx(s[1, 3], abs=1e-5)  # one spot, seen from either cell
    gain = offset_gain(text, city, [0, 1, 2], credits, PARAMS,
                       OffsetParams(rows=3, directions=4, penalty=0.0))
    assert gain[0] > 0.2 and gain[1] > 0.2 and gain[2] == pytest.approx(0.0, abs=1e-6)
    less = offset_gain(text, city, [0, 1, 2], credits, PARAMS,
                       OffsetParams(rows=3, directions=4, penalty=0.1))
    assert less == pytest.approx(np.maximum(gain - 0.1, 0.0), abs=1e-6)


def test_no_object_and_no_rows_give_empty_scores():
    city = hand_placed_cells({0: (0.0, [(1, "bench", 0.0, 5.0)])})
    empty = SceneGraph(["observer"], observer=0)
    assert offset_scores(empty, city, [0], offset_points(25.0, 8),
                         (np.zeros(0, np.float32), np.zeros((0, 1), np.float32)),
                         PARAMS).shape == (1, 9)
    text = _described([("bench", 0, 5)])
    assert offset_scores(text, city, [], offset_points(25.0, 8), _credits(text, city),
                         PARAMS).shape == (0, 9)


@pytest.fixture(scope="module")
def krems(shared_osm):
    """The test blocks of Krems (a dev region) on a 50 m grid, with their feature set."""
    feats = read_extract(shared_osm("krems.osm.gz"), bbox=KREMS_BBOX)
    city = City(name="t", source="x", spacing_m=50)
    cells, nodes, edges, fs = build_scene_tables(city, feats, KREMS_BBOX)
    return CityGraphs.from_tables("t", cells, nodes, edges), fs


def _plane(city):
    lat0, lon0 = float(np.mean(city.lat)), float(np.mean(city.lon))

    def to_plane(lat, lon):
        return np.column_stack([
            np.radians(np.asarray(lon) - lon0) * EARTH_RADIUS_M * np.cos(np.radians(lat0)),
            np.radians(np.asarray(lat) - lat0) * EARTH_RADIUS_M])
    return to_plane


def _spots_between(city, fs):
    """Spots at the centres of the grid's squares (35 m from four cell points) and what a
    writer there names: the three nearest point features of distinct kinds within 45 m,
    each with its compass direction and its distance rounded to 5 m as seen from the
    spot, read from the extract."""
    to_plane = _plane(city)
    xy = to_plane(city.lat, city.lon)
    lat0 = float(np.mean(city.lat))
    out = []
    for row in range(len(city)):
        d = np.hypot(*(xy - (xy[row] + 25.0)).T)
        if (d < 34.0).sum() or (d < 36.0).sum() != 4:  # a square's centre, not an edge
            continue
        s_lat = city.lat[row] + np.degrees(25.0 / EARTH_RADIUS_M)
        s_lon = city.lon[row] + np.degrees(25.0 / (EARTH_RADIUS_M * np.cos(np.radians(lat0))))
        seen = fs.nodes_around([s_lat], [s_lon], 45.0)
        seen = seen[seen["osm_type"] == "node"].drop_duplicates("label")
        if len(seen) < 2:
            continue
        things = [(lab, bearing, max(5.0, 5.0 * round(dist / 5.0)))
                  for lab, bearing, dist in seen[["label", "bearing", "dist_m"]]
                  .head(3).itertuples(index=False)]
        out.append((s_lat, s_lon, _described(things)))
    return out


def test_from_the_point_the_score_is_the_match_own_on_a_real_extract(krems):
    city, fs = krems
    spots = _spots_between(city, fs)
    assert len(spots) >= 5
    for _, _, text in spots:
        plain = match_scores(text, city, exact_similarity, None, PARAMS)
        top = np.argsort(-plain, kind="stable")[:10]
        s = offset_scores(text, city, top, offset_points(25.0, 8), _credits(text, city),
                          PARAMS)
        # equal but where equally credited nodes tie for a relation's best three
        assert np.mean(np.abs(s[:, 0] - plain[top]) < 1e-5) >= 0.9
        assert np.abs(s[:, 0] - plain[top]).max() < 0.05


def test_spots_between_cell_points_are_found_more_often(krems):
    """Every square's centre of the Krems blocks described from the map as a writer
    standing there would: ranked by the match alone and by the match with its best
    cells raised by their offset gain (the hybrid's stage, its shipped parameters), a
    cell within 40 m of the spot comes first more often with the gain, and no spot found
    without it is lost."""
    city, fs = krems
    to_plane = _plane(city)
    xy = to_plane(city.lat, city.lon)
    found = {"plain": [], "offsets": []}
    for lat, lon, text in _spots_between(city, fs):
        plain = match_scores(text, city, exact_similarity, None, PARAMS)
        raised = raise_cells(zscore(plain), plain, text, city, _credits(text, city), PARAMS,
                             OffsetParams())
        near = np.hypot(*(xy - to_plane([lat], [lon])).T) <= 40.0
        found["plain"].append(bool(near[np.argmax(zscore(plain))]))
        found["offsets"].append(bool(near[np.argmax(raised)]))
    plain, offsets = np.array(found["plain"]), np.array(found["offsets"])
    assert offsets.sum() > plain.sum()
    assert not (plain & ~offsets).any()
