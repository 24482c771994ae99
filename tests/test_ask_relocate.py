"""Answers as evidence on the position (issue 18): a few keys scored at many points, and
places re-weighed and moved over the refinement's lattice (gotpr.ask.relocate)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
from test_ask import _at, _hand_placed_map

from gotpr.ask import questions, relocate, session
from gotpr.ask.questions import Questioner, question_id
from gotpr.scene.geometry import haversine_m
from gotpr.spread import Fine, Spread, disc_mass, non_increasing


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


def test_ask_round_moves_refined_candidates_and_drops_merged_ones(questioner, monkeypatch):
    monkeypatch.setattr(session, "REFORM", False)  # the refinement's places moved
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


def _formable(questioner, *places):
    """A lattice of 10 m grids (every logit 0), one about each ``(centre, own)`` pair of
    the places, the place standing at its ``own`` point of its grid; every point is also a
    finer point searched around itself, all on the question map's plane."""
    parts = [_grid(*centre) for centre, _ in places]
    lat = np.concatenate([p[0] for p in parts])
    lon = np.concatenate([p[1] for p in parts])
    xy = questioner.map.to_plane(lat, lon)
    own = [_at(*spot) for _, spot in places]
    p_lat, p_lon = np.array([o[0] for o in own]), np.array([o[1] for o in own])
    zeros = np.zeros(len(lat))
    spread = Spread(lat=lat, lon=lon, logit=zeros, place_logit=np.zeros(len(places)),
                    step_m=10.0, mass=0.68, min_radius_m=5.0, distinct_m=30.0, xy=xy,
                    fine=Fine(xy=xy, lat=lat, lon=lon, logit=zeros, around=np.arange(len(lat))),
                    wanted=len(places), place_xy=questioner.map.to_plane(p_lat, p_lon))
    return spread, p_lat, p_lon


def test_a_place_the_answers_left_as_it_was_stands_when_the_places_are_formed_again(
        questioner):
    # A stands at the edge of a blob far from every feature (the disc would put it at the
    # blob's middle, 30 m west); B's blob straddles the pharmacy's 30 m circle
    spread, lat, lon = _formable(questioner, ((100.0, -300.0), (130.0, -300.0)),
                                 ((40.0, 0.0), (40.0, 0.0)))
    quiet = relocate.Reweighed.of(questioner, spread, [], [])
    assert np.allclose(relocate.told_apart(spread, quiet.ll, 2, 15.0), 0.0)
    assert np.allclose(relocate.mass_change(spread, quiet.ll, 2, 15.0), 0.0)
    lattice = relocate.Reweighed.of(questioner, spread, ["near|pharmacy"], [True])
    # the yes reads alike over A's points (every one a no) and tells B's apart
    assert relocate.told_apart(spread, lattice.ll, 2, 15.0)[0] < 1e-6
    assert relocate.told_apart(spread, lattice.ll, 2, 15.0)[1] > relocate.STAND_TOLD_NATS
    assert relocate.mass_change(spread, lattice.ll, 2, 15.0)[1] > relocate.STAND_KEPT_NATS
    assert relocate.standing(spread, lattice.ll, 2).tolist() == [True, False]
    formed = relocate.reform(questioner, lat, lon, lattice)
    assert formed.alive.all() and formed.mass.sum() == pytest.approx(1.0)
    assert (formed.lat[0], formed.lon[0]) == (lat[0], lon[0])  # where it stood, exactly
    pharmacy = _at(10.0, 0.0)
    # B is formed again nearer the pharmacy, and holds most of the mass now
    assert haversine_m(formed.lat[1], formed.lon[1], *pharmacy) < haversine_m(
        lat[1], lon[1], *pharmacy) - 5.0
    assert formed.mass[1] > 0.8
    # every place formed again (the ask5 way): the second place is a second peak by the
    # pharmacy, and A, which an answer about something 300 m away said nothing about,
    # is gone
    every = relocate.reform(questioner, lat, lon, lattice, stand=False)
    assert every.alive.all()
    assert (haversine_m(every.lat, every.lon, *_at(100.0, -300.0)) > 100.0).all()


# -- places formed again after the answers, on a real built city --------------------------------

CITY = "krems_dev"


@pytest.fixture(scope="module")
def built(krems_dev_built):
    return krems_dev_built[0]


@pytest.fixture(scope="module")
def locator(built):
    from gotpr.locate.locator import Locator

    return Locator.open(CITY, root=built)


@pytest.fixture(scope="module")
def asked_rows(locator, built):
    """The hand-written descriptions in the test city whose first answer asks a question,
    with that question and the truthful answer at the description's spot."""
    from gotpr.ask.simulate import Caller
    from gotpr.evaluate import human
    from gotpr.store import warehouse

    cells = warehouse.read_table("cells", CITY, built)
    both = pd.concat([human.load_set(human.set_path(name)) for name in ("clean", "hurried")])
    rows = human.rows_in_city(both, cells["lat"].to_numpy(), cells["lon"].to_numpy())
    out = []
    for row in rows.itertuples():
        first = locator.locate(row.text, top_k=8)
        if not first.questions or first.results[0].prob <= 0:
            continue
        q = first.questions[0]
        truth = Caller(locator.questioner(), row.lat, row.lon).answer(q.key)
        out.append((row, first, q, truth))
    # two since the confidence was refitted with `left_out` (bench/bench_human.py
    # --fit-confidence): hkr-014's right first answer is now sure enough to ask nothing
    assert len(out) >= 2, "the test city should ask about several descriptions"
    return out


def _spied(locator, monkeypatch):
    """Keep the lattice and the results the locator hands to the asking."""
    from gotpr.locate.locator import Locator

    seen = {}
    original = Locator._ask

    def spy(self, results, answers, *args, spread=None, **kw):
        seen["spread"] = spread
        seen["places"] = [(r.lat, r.lon, r.prob) for r in results][
            :len(spread.place_logit) if spread is not None else 0]
        return original(self, results, answers, *args, spread=spread, **kw)

    monkeypatch.setattr(Locator, "_ask", spy)
    return seen


def _metres(row, r) -> float:
    return float(haversine_m(row.lat, row.lon, r.lat, r.lon))


def test_places_formed_from_a_lattice_without_answers_are_the_refinements(
        locator, asked_rows, monkeypatch):
    seen = _spied(locator, monkeypatch)
    questioner = locator.questioner()
    for row, _, _, _ in asked_rows:
        locator.locate(row.text, top_k=8)
        spread = seen["spread"]
        lat, lon, prob = (np.array(v) for v in zip(*seen["places"], strict=True))
        # judged by the points' own probabilities (no disc): the refinement's way
        again = relocate.reform(questioner, lat, lon,
                                relocate.Reweighed.of(questioner, spread, [], []), disc_m=0)
        assert again.alive.all(), row.id
        assert np.allclose(haversine_m(lat, lon, again.lat, again.lon), 0.0, atol=0.01), row.id
        # the refinement shows places out of order by mass with their masses pooled
        assert np.allclose(non_increasing(again.mass), prob, atol=1e-4), row.id  # rounded


def test_a_truthful_answer_forms_the_places_again_at_the_reweighed_peaks(
        locator, asked_rows, monkeypatch):
    seen = _spied(locator, monkeypatch)
    questioner = locator.questioner()
    grew = 0
    for row, _, q, truth in asked_rows:
        locator.locate(row.text, top_k=8)
        spread = seen["spread"]
        lat, lon, _ = (np.array(v) for v in zip(*seen["places"], strict=True))
        lattice = relocate.Reweighed.of(questioner, spread, [q.key], [truth])
        post = spread.logit + lattice.ll
        p = np.exp(post - post.max())
        p /= p.sum()
        # every place formed again: the lattice point holding the most mass around it
        # after the answer is a place's peak or beside it (the finer search around it: 5
        # m either way)
        every = relocate.reform(questioner, lat, lon, lattice, stand=False)
        disc = relocate.REFORM_DISC * spread.distinct_m
        best = int(np.argmax(disc_mass(spread.xy, spread.xy, p, disc)))
        near = haversine_m(spread.lat[best], spread.lon[best], every.lat[every.alive],
                           every.lon[every.alive])
        assert near.min() <= 7.1 + 1e-6, (row.id, near.min())
        # as the locator forms them (the places the answer left as they were stand)
        formed = relocate.reform(questioner, lat, lon, lattice)
        alive = np.flatnonzero(formed.alive)
        # each place's mass is the re-weighed mass of the lattice points nearest to it (a
        # point as near to two places goes to one of them)
        at = locator.position.geo.to_plane(formed.lat[alive], formed.lon[alive])
        d = np.sqrt(((spread.xy[:, None, :] - at[None]) ** 2).sum(axis=2))
        nearest = d <= d.min(axis=1, keepdims=True) + 1e-3
        only = (nearest & (nearest.sum(axis=1, keepdims=True) == 1)).T @ p
        assert (only - 1e-9 <= formed.mass[alive]).all(), row.id
        assert (formed.mass[alive] <= nearest.T @ p + 1e-9).all(), row.id
        assert formed.mass.sum() == pytest.approx(1.0)
        owner = np.argmin(d, axis=1)
        # the answer raised the mass of the points the likeliest place now holds
        top = int(np.argmax(formed.mass[alive]))
        p0 = np.exp(spread.logit - spread.logit.max())
        grew += p[owner == top].sum() > (p0[owner == top] / p0.sum()).sum()
        # and the locator answers with those places, likeliest first
        after = locator.locate(row.text, top_k=8, answers=[(q.id, truth)])
        k = alive[top]
        assert haversine_m(after.results[0].lat, after.results[0].lon, formed.lat[k],
                           formed.lon[k]) < 0.01 or after.results[0].radius_m is None, row.id
    assert grew >= 0.6 * len(asked_rows)


def test_places_a_truthful_answer_left_as_they_were_stand_and_the_rest_form_again(
        locator, asked_rows, monkeypatch):
    seen = _spied(locator, monkeypatch)
    questioner = locator.questioner()
    stood = formed_again = 0
    for row, _, q, truth in asked_rows:
        locator.locate(row.text, top_k=8)
        spread = seen["spread"]
        lat, lon, _ = (np.array(v) for v in zip(*seen["places"], strict=True))
        lattice = relocate.Reweighed.of(questioner, spread, [q.key], [truth])
        n = len(lat)
        stand = relocate.standing(spread, lattice.ll, n)
        radius = relocate.REFORM_DISC * spread.distinct_m
        told = relocate.told_apart(spread, lattice.ll, n, radius)
        kept = np.abs(relocate.mass_change(spread, lattice.ll, n, radius))
        assert (stand == ((told < relocate.STAND_TOLD_NATS)
                          | (kept < relocate.STAND_KEPT_NATS))).all(), row.id
        formed = relocate.reform(questioner, lat, lon, lattice)
        # a standing place is still a place, in its own slot, exactly where it stood
        assert formed.alive[stand].all(), row.id
        assert np.array_equal(formed.lat[stand], lat[stand]), row.id
        assert np.array_equal(formed.lon[stand], lon[stand]), row.id
        assert formed.mass.sum() == pytest.approx(1.0)
        stood += int(stand.sum())
        formed_again += int((~stand).sum())
        # the locator answers with them (REFORM is the default)
        assert session.REFORM
        after = locator.locate(row.text, top_k=8, answers=[(q.id, truth)])
        places = {(r.lat, r.lon) for r in after.results}
        top = np.argsort(-np.where(formed.alive, formed.mass, -1.0), kind="stable")[:5]
        for k in top[stand[top]]:
            assert (lat[k], lon[k]) in places, row.id
    # the answers leave some places as they were and change others
    assert stood >= 2 and formed_again >= 1, (stood, formed_again)


def test_dont_know_changes_nothing_when_places_are_formed_again(locator, asked_rows,
                                                                 monkeypatch):
    monkeypatch.setattr(session, "REFORM", True)
    for row, first, q, _ in asked_rows:
        dont = locator.locate(row.text, top_k=8, answers=[(q.id, None)])
        assert [(r.cell_id, r.lat, r.lon, r.prob, r.radius_m) for r in dont.results] == [
            (r.cell_id, r.lat, r.lon, r.prob, r.radius_m) for r in first.results], row.id


def test_a_wrong_answer_keeps_the_right_place_among_the_answers(locator, asked_rows,
                                                                 monkeypatch):
    from gotpr.ask import choose

    seen = _spied(locator, monkeypatch)
    questioner = locator.questioner()
    kept = right = merged = 0
    bound = choose.ERROR_RATE / (1.0 - choose.ERROR_RATE)
    for row, first, q, truth in asked_rows:
        if not any(_metres(row, r) <= 25.0 for r in first.results[:5]):
            continue
        right += 1
        wrong = locator.locate(row.text, top_k=8, answers=[(q.id, not truth)])
        assert all(r.prob > 0 for r in wrong.results), row.id  # soft: no place wiped out
        # one wrong answer takes at most (1 - e) / e of the mass near the true spot
        spread, places = seen["spread"], seen["places"]
        near = haversine_m(row.lat, row.lon, spread.lat, spread.lon) <= 25.0
        before = np.exp(spread.logit - spread.logit.max())
        reweighed = relocate.Reweighed.of(questioner, spread, [q.key], [not truth])
        after = before * np.exp(reweighed.ll)
        assert after[near].sum() / after.sum() >= bound * before[near].sum() / before.sum()
        if any(_metres(row, r) <= 25.0 for r in wrong.results):
            kept += 1
            continue
        # else the places near the spot went into likelier ones within the distinct-place
        # distance of where they moved: one place by the refinement's own measure, which
        # stands where the likelier one stood (farther than 25 m from the spot)
        lats, lons = np.array([p[0] for p in places]), np.array([p[1] for p in places])
        moved = relocate.relocate(questioner, lats, lons, reweighed)
        mine = np.flatnonzero(haversine_m(row.lat, row.lon, lats, lons) <= 25.0)
        assert len(mine) and not moved.alive[mine].any(), row.id
        for k in mine:
            assert min(haversine_m(moved.lat[k], moved.lon[k], r.lat, r.lon)
                       for r in wrong.results) < spread.distinct_m, row.id
        merged += 1
    assert right >= 1 and kept >= 1 and kept + merged == right


def test_a_moved_place_explains_itself_from_where_it_stands(locator, asked_rows, monkeypatch):
    from gotpr.position.lattice import LatticeParams, view

    monkeypatch.setattr(session, "REFORM", True)
    position = locator.position
    elem_of = {key: i for i, key in enumerate(position.geo.keys)}
    checked = 0
    for row, first, q, truth in asked_rows:
        before = {(r.lat, r.lon) for r in first.results}
        after = locator.locate(row.text, top_k=8, answers=[(q.id, truth)])
        for r in after.results:
            if (r.lat, r.lon) in before or not r.matches:
                continue
            xy = position.geo.to_plane(np.array([r.lat]), np.array([r.lon]))
            dist = []
            for m in r.matches:  # a named line mapped as several ways is one object
                e = elem_of[(m.osm_type, m.osm_id)]
                group = position.line_group[e]
                pieces = np.flatnonzero(position.line_group == group) if group >= 0 else [e]
                dist.append(view(xy, position.geo, np.asarray(pieces),
                                 LatticeParams(clip_m=1e4)).dist[0].min())
            assert np.allclose([m.dist_m for m in r.matches], dist, atol=0.11), row.id
            checked += 1
    assert checked >= 3


def _two_close_places(b_logit: float):
    """Place A at the middle of nine lattice points (10 m apart, logit 0) and place B 20 m
    east of it on one lone point with ``b_logit``: within the distinct-place distance, so
    they merge; far from every feature of the hand-placed map."""
    a, b = (100.0, -100.0), (120.0, -100.0)
    pts = [(a[0] + i * 10.0, a[1] + j * 10.0) for i in (-1, 0, 1) for j in (-1, 0, 1)
           if not (i == 1 and j == 0)] + [b]
    lat, lon = zip(*(_at(e, n) for e, n in pts), strict=True)
    logit = np.zeros(len(pts))
    logit[-1] = b_logit
    spread = Spread(lat=np.array(lat), lon=np.array(lon), logit=logit,
                    place_logit=np.array([0.0, b_logit]), step_m=10.0, mass=0.68,
                    min_radius_m=5.0, distinct_m=30.0)
    (a_lat, a_lon), (b_lat, b_lon) = _at(*a), _at(*b)
    return spread, [a_lat, b_lat], [a_lon, b_lon]


def test_merged_places_in_a_near_tie_stand_where_the_mass_is(questioner):
    # B's lone point is a little likelier than A's (0.3 nats), A has the points about it:
    # the merged place stands at A, not at the lone point
    spread, lats, lons = _two_close_places(0.3)
    moved = relocate.relocate(questioner, lats, lons, relocate.Reweighed.of(
        questioner, spread, ["near|pharmacy"], [False]))
    assert moved.alive.tolist() == [True, False]
    assert moved.mass[0] == pytest.approx(1.0)
    assert (moved.lat[0], moved.lon[0]) == pytest.approx((lats[0], lons[0]))
    # a clear lead of B's point (1 nat) is no tie: the merged place stands there
    spread, lats, lons = _two_close_places(1.0)
    moved = relocate.relocate(questioner, lats, lons, relocate.Reweighed.of(
        questioner, spread, ["near|pharmacy"], [False]))
    k = int(np.flatnonzero(moved.alive)[0])
    assert (moved.lat[k], moved.lon[k]) == pytest.approx((lats[1], lons[1]))


def test_the_margins_of_some_keys_are_theirs_among_all_keys(locator, built):
    """``margins(only=...)`` (the lattice's look at a pool's keys) gives exactly the
    triples of those keys that a look at every key gives, on the test city's map, with
    some sectors of a target wanted and others not; and a point feature's bearing (its
    own coordinates) is the one its nearest part gives."""
    import shapely

    from gotpr.store import warehouse

    questioner = locator.questioner()
    cells = warehouse.read_table("cells", CITY, built)
    lat, lon = cells["lat"].to_numpy()[::7], cells["lon"].to_numpy()[::7]
    p, k, x = questioner.margins(lat, lon, reach_m=15.0)
    seen = np.unique(k)
    only = seen[::3]
    assert any(questioner.keys[i].startswith("dir|") for i in only)
    p_o, k_o, x_o = questioner.margins(lat, lon, reach_m=15.0, only=only)
    sel = np.isin(k, only)
    assert len(k_o) == sel.sum() > 0
    assert np.array_equal(p_o, p[sel]) and np.array_equal(k_o, k[sel])
    assert np.array_equal(x_o, x[sel])
    m = questioner.map
    p_i, f_i, dist, bearing, _ = m.pairs(lat, lon, 200.0, landmarks=True)
    away = dist > 0
    xy = m.to_plane(lat, lon)
    near = shapely.get_coordinates(shapely.get_point(shapely.shortest_line(
        shapely.points(xy)[p_i[away]], m.geoms[f_i[away]]), 1))
    d = near - xy[p_i[away]]
    assert m.point_xy_ok[f_i[away]].any() and (~m.point_xy_ok[f_i[away]]).any()
    assert np.array_equal(bearing[away], np.degrees(np.arctan2(d[:, 0], d[:, 1])) % 360.0)
    assert np.isnan(bearing[~away]).all()


def _tied_places(b_far: int):
    """Place A at (100, -300) on a blob of five points (its own and four 10 m off) and place
    B 40 m east of it on one point, with ``b_far`` more of B's points 20-30 m beyond it
    (nearest B, outside the disc about it); every logit 0, far from every feature."""
    a, b = (100.0, -300.0), (140.0, -300.0)
    pts = [a, (a[0] - 10, a[1]), (a[0], a[1] + 10), (a[0], a[1] - 10), (a[0] + 10, a[1]), b]
    pts += [(b[0] + 20.0 + 10.0 * (i // 3), b[1] + 10.0 * (i % 3 - 1)) for i in range(b_far)]
    lat, lon = zip(*(_at(e, n) for e, n in pts), strict=True)
    spread = Spread(lat=np.array(lat), lon=np.array(lon), logit=np.zeros(len(pts)),
                    place_logit=np.zeros(2), step_m=10.0, mass=0.68, min_radius_m=5.0,
                    distinct_m=30.0)
    (a_lat, a_lon), (b_lat, b_lon) = _at(*a), _at(*b)
    return spread, [a_lat, b_lat], [a_lon, b_lon]


def test_a_near_tie_after_answers_goes_to_the_place_with_the_mass_about_it(questioner,
                                                                           monkeypatch):
    # B owns six points to A's five, but five of them lie 20-30 m past it: the two are
    # in a near tie (within TIE_ORDER_NATS), and A holds the mass about where it stands
    spread, lats, lons = _tied_places(5)
    lattice = relocate.Reweighed.of(questioner, spread, [], [])
    monkeypatch.setattr(relocate, "TIE_ORDER_NATS", 0.0)
    by_nearest = relocate.relocate(questioner, lats, lons, lattice)
    assert by_nearest.mass[1] > by_nearest.mass[0]
    monkeypatch.setattr(relocate, "TIE_ORDER_NATS", 0.3)
    tied = relocate.relocate(questioner, lats, lons, lattice)
    assert tied.mass[0] > tied.mass[1] > 0
    assert tied.mass.sum() == pytest.approx(1.0)
    # a clear lead (nine of B's points against A's five) is no tie: B stays first
    spread, lats, lons = _tied_places(8)
    clear = relocate.relocate(questioner, lats, lons,
                              relocate.Reweighed.of(questioner, spread, [], []))
    assert clear.mass[1] > clear.mass[0]


def test_a_caller_is_vague_near_a_near_questions_edge(questioner, monkeypatch):
    # the pharmacy stands 10 m east of the origin; "within about 30 m" ends 40 m east
    lats, lons = zip(*(_at(e, 0.0) for e in (15.0, 48.0, 90.0)), strict=True)
    monkeypatch.setattr(questions, "VAGUENESS_M", {**questions.VAGUENESS_M, "near": 0.0})
    sharp = relocate.log_likelihood(questioner, ["near|pharmacy"], [True], lats, lons,
                                    softness=5.0)
    monkeypatch.setattr(questions, "VAGUENESS_M", {**questions.VAGUENESS_M, "near": 6.0})
    vague = relocate.log_likelihood(questioner, ["near|pharmacy"], [True], lats, lons,
                                    softness=5.0)
    # just past the edge a yes counts less against the point; well inside and far
    # outside it reads the same
    assert vague[1] > sharp[1] + 0.2
    assert vague[0] == pytest.approx(sharp[0], abs=0.01)
    assert vague[2] == pytest.approx(sharp[2], abs=0.01)
    # a candidate's own chance of a yes is as vague; the caller at its spot is not
    pool = questioner.pool(lats, lons, [5.0, 5.0, 5.0])
    row = pool.keys.index("near|pharmacy")
    monkeypatch.setattr(questions, "VAGUENESS_M", {**questions.VAGUENESS_M, "near": 0.0})
    sharp_pool = questioner.pool(lats, lons, [5.0, 5.0, 5.0])
    assert pool.p_yes[row, 1] > sharp_pool.p_yes[sharp_pool.keys.index("near|pharmacy"), 1]
    monkeypatch.setattr(questions, "VAGUENESS_M", {**questions.VAGUENESS_M, "near": 6.0})
    assert questioner.truth(*_at(41.0, 0.0), ["near|pharmacy"]) == [False]
    assert questioner.truth(*_at(39.0, 0.0), ["near|pharmacy"]) == [True]
