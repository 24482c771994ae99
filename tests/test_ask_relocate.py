"""Answers as evidence on the position (issue 18): a few keys scored at many points, and
places re-weighed and moved over the refinement's lattice (gotpr.ask.relocate)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from test_ask import _at, _hand_placed_map

from gotpr.ask import relocate, session
from gotpr.ask.questions import Questioner, question_id
from gotpr.scene.geometry import haversine_m
from gotpr.spread import Spread


@pytest.fixture(scope="module")
def questioner():
    return Questioner(_hand_placed_map())


def _grid(east: float, north: float, reach: float = 35.0, step: float = 10.0):
    """Lattice points within ``reach`` of a spot (metres east / north of the origin)."""
    k = int(reach // step)
    pts = [(east + i * step, north + j * step) for i in range(-k, k + 1)
           for j in range(-k, k + 1) if (i * i + j * j) * step * step <= reach * reach]
    lat, lon = zip(*(_at(e, n) for e, n in pts), strict=True)
    return np.array(lat), np.array(lon), np.array(pts)


def _spread(*centres):
    parts = [_grid(e, n) for e, n in centres]
    lat = np.concatenate([p[0] for p in parts])
    lon = np.concatenate([p[1] for p in parts])
    spread = Spread(lat=lat, lon=lon, logit=np.zeros(len(lat)),
                    place_logit=np.zeros(len(centres)), step_m=10.0, mass=0.68,
                    min_radius_m=5.0, distinct_m=30.0)
    return spread, np.concatenate([p[2] for p in parts])


def test_key_margins_match_the_margins_at_every_point(questioner):
    lat, lon, _ = _grid(0.0, 0.0, reach=60.0)
    lat = np.concatenate([lat, _grid(200.0, 0.0, reach=60.0)[0]])
    lon = np.concatenate([lon, _grid(200.0, 0.0, reach=60.0)[1]])
    p, k, x = questioner.margins(lat, lon)
    keys = sorted({questioner.keys[i] for i in k})
    assert {"near|pharmacy", "in|in a park", "street|street|Bay Street",
            "dir|church:St. Veit|north"} <= set(keys)
    km = questioner.key_margins(keys, lat, lon)
    for r, key in enumerate(keys):
        sel = k == questioner.key_of[key]
        assert np.allclose(km[r, p[sel]], x[sel]), key
        # where the margins see no feature of the key, it is a clear no here too
        rest = np.setdiff1d(np.arange(len(lat)), p[sel])
        assert (km[r, rest] <= 0).all(), key
    assert np.isneginf(questioner.key_margins(["near|no such thing"], lat, lon)).all()


def test_a_yes_moves_a_near_miss_to_the_answered_thing_and_its_mass_up(questioner):
    # place 0 is 45 m east of the pharmacy (10 m east of the origin), place 1 far away
    spread, xy = _spread((55.0, 0.0), (200.0, 0.0))
    (a_lat, a_lon), (b_lat, b_lon) = _at(55.0, 0.0), _at(200.0, 0.0)
    moved = relocate.relocate(questioner, [a_lat, b_lat], [a_lon, b_lon],
                              relocate.Reweighed.of(questioner, spread, ["near|pharmacy"],
                                                    [True]))
    east = (moved.lon[0] - _at(0.0, 0.0)[1]) / (a_lon - _at(0.0, 0.0)[1]) * 55.0
    assert abs(east - 10.0) < 30.0  # now within about 30 m of the pharmacy
    assert moved.lat[1] == pytest.approx(b_lat) and moved.lon[1] == pytest.approx(b_lon)
    assert moved.mass[0] > 0.6 > moved.mass[1] > 0  # soft: the other place keeps some
    assert moved.alive.all() and moved.mass.sum() == pytest.approx(1.0)
    # a no changes nothing about a place that already answers no at its peak
    stay = relocate.relocate(questioner, [a_lat, b_lat], [a_lon, b_lon],
                             relocate.Reweighed.of(questioner, spread, ["near|pharmacy"],
                                                   [False]))
    assert stay.lat[0] == pytest.approx(a_lat) and stay.lon[0] == pytest.approx(a_lon)
    # the description's own preference holds against a weak pull: a peak far above its
    # lattice stays where it is
    firm = relocate.relocate(questioner, [a_lat, b_lat], [a_lon, b_lon],
                             relocate.Reweighed.of(
                                 questioner, replace(spread, place_logit=np.array([10.0, 0.0])),
                                 ["near|pharmacy"], [True]))
    assert firm.lat[0] == pytest.approx(a_lat) and firm.lon[0] == pytest.approx(a_lon)


def test_places_that_move_together_merge_and_keep_their_mass(questioner):
    # two places 40 m apart on either side of the pharmacy's 30 m circle
    spread, _ = _spread((45.0, 0.0), (-35.0, 0.0), (200.0, 0.0))
    spots = [_at(45.0, 0.0), _at(-35.0, 0.0), _at(200.0, 0.0)]
    lats, lons = [s[0] for s in spots], [s[1] for s in spots]
    moved = relocate.relocate(questioner, lats, lons, relocate.Reweighed.of(
        questioner, spread, ["near|pharmacy"] * 2, [True, True]))
    assert moved.alive.sum() == 2 and moved.alive[2]
    assert moved.mass[~moved.alive].sum() == 0 and moved.mass.sum() == pytest.approx(1.0)
    # the merged place stands where the answers and the description favour most: within
    # about 30 m of the pharmacy (10 m east of the origin), whichever place kept the mass
    k = int(np.flatnonzero(moved.alive[:2])[0])
    pharmacy = _at(10.0, 0.0)
    assert haversine_m(moved.lat[k], moved.lon[k], *pharmacy) < 30.0


def test_ask_round_moves_refined_candidates_and_drops_merged_ones(questioner):
    # the pharmacy is 28 m from candidate 0: a question of this description, whose yes
    # is surer 10 m farther west
    spread, _ = _spread((38.0, 0.0), (200.0, 0.0))
    cands = [session.Candidate(cell_id=i, lat=lat, lon=lon, prob=0.5, radius_m=10.0)
             for i, (lat, lon) in enumerate([_at(38.0, 0.0), _at(200.0, 0.0)])]
    qid = question_id("testcity", "near|pharmacy")
    rnd = session.ask_round("testcity", questioner, cands, [(qid, True)], spread=spread)
    assert rnd.moved is not None and rnd.order[0] == 0
    assert rnd.moved.lon[0] < cands[0].lon  # moved west, towards the pharmacy
    assert rnd.prob[0] > rnd.prob[1] > 0
    # don't know: nothing moves, nothing re-weighs
    same = session.ask_round("testcity", questioner, cands, [(qid, None)], spread=spread)
    assert same.moved is None and np.allclose(same.prob, [0.5, 0.5])
    # without the lattice the candidates' own points answer, as before
    plain = session.ask_round("testcity", questioner, cands, [(qid, True)])
    assert plain.moved is None
