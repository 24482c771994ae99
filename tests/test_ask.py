"""Asking back (issue 18): questions from the map, their choice, soft answers, the CLI and
HTTP round trips, and the simulated caller."""

from __future__ import annotations

import json
import urllib.parse

import numpy as np
import pandas as pd
import pytest
import shapely

from gotpr.ask import choose, said, session
from gotpr.ask.questions import Questioner, question_id
from gotpr.ask.simulate import Caller
from gotpr.ask.surroundings import NameableFeatures
from gotpr.scene.geometry import haversine_m, offset_latlon
from gotpr.store.features import OsmFeatures

LAT0, LON0 = 48.41, 15.60


def _at(east: float, north: float) -> tuple[float, float]:
    return offset_latlon(LAT0, LON0, east, north)


def _feature(i: int, tags: dict, geom) -> dict:
    return {"osm_type": "node" if geom.geom_type == "Point" else "way", "osm_id": i,
            "name": tags.get("name"), "tags": json.dumps(tags),
            "geometry": shapely.to_wkb(geom)}


def _point(i, tags, east, north):
    lat, lon = _at(east, north)
    return _feature(i, tags, shapely.Point(lon, lat))


def _hand_placed_map() -> NameableFeatures:
    """Two candidate spots 200 m apart (A at 0/0, B at 200 m east): a pharmacy 10 m from A
    only, a bakery beside both, a park around B, a street past A, a church to A's north."""
    park = [_at(180, -20), _at(220, -20), _at(220, 20), _at(180, 20)]
    street = [_at(-100, 5), _at(100, 5)]
    rows = [
        _point(1, {"amenity": "pharmacy", "name": "Apotheke am Markt"}, 10, 0),
        _point(2, {"shop": "bakery"}, 0, 8),
        _point(3, {"shop": "bakery"}, 200, 8),
        _feature(4, {"leisure": "park", "name": "Stadtpark"},
                 shapely.Polygon([(lon, lat) for lat, lon in park])),
        _feature(5, {"highway": "residential", "name": "Bay Street"},
                 shapely.LineString([(lon, lat) for lat, lon in street])),
        _point(6, {"amenity": "place_of_worship", "religion": "christian", "name": "St. Veit"},
               0, 120),
        _point(7, {"amenity": "waste_basket"}, 0, 2),  # not in the word table: never asked
    ]
    return NameableFeatures(OsmFeatures.from_frame("hand", pd.DataFrame(rows)))


@pytest.fixture(scope="module")
def questioner():
    return Questioner(_hand_placed_map())


def _spots():
    a, b = _at(0, 0), _at(200, 0)
    return [a[0], b[0]], [a[1], b[1]]


def test_a_pharmacy_near_one_candidate_only_yields_a_question_splitting_them(questioner):
    lats, lons = _spots()
    pool = questioner.pool(lats, lons, [5.0, 5.0])
    by_key = dict(zip(pool.keys, pool.p_yes, strict=True))
    texts = dict(zip(pool.keys, pool.texts, strict=True))
    assert by_key["near|pharmacy"][0] > 0.95 and by_key["near|pharmacy"][1] < 0.01
    assert texts["near|pharmacy"] == "Is there a pharmacy within about 30 m of you?"
    assert texts["named|pharmacy|Apotheke am Markt"].startswith("Is there a pharmacy called")
    # the bakery is beside both: it does not tell them apart
    assert (by_key["near|bakery"] > 0.95).all()
    assert by_key["in|in a park"][1] > 0.95 and by_key["in|in a park"][0] < 0.01
    assert texts["in|in a park"] == "Are you in a park?"
    assert by_key["street|street|Bay Street"][0] > 0.5 > by_key["street|street|Bay Street"][1]
    assert texts["street|street|Bay Street"] == "Are you on Bay Street?"  # not "a street called"
    church = [k for k in pool.keys if k.startswith("dir|church:St. Veit|")]
    assert church == ["dir|church:St. Veit|north"]
    assert texts[church[0]] == "Is the church St. Veit to your north?"
    # no tag names reach a question
    assert not any("amenity" in t or "waste" in t or "_" in t for t in pool.texts)
    # the same candidates give the same pool (stable keys and ids)
    again = questioner.pool(lats, lons, [5.0, 5.0])
    assert again.keys == pool.keys and np.array_equal(again.p_yes, pool.p_yes)


def test_the_caller_answers_from_the_map_at_its_spot(questioner):
    lat, lon = _at(3, 0)
    assert questioner.truth(lat, lon, ["near|pharmacy", "in|in a park", "near|bakery"]) == [
        True, False, True]
    honest = Caller(questioner, lat, lon, error_rate=0.0, query_id="x")
    liar = Caller(questioner, lat, lon, error_rate=1.0, query_id="x")
    assert honest.answer("near|pharmacy") is True and liar.answer("near|pharmacy") is False


def test_eig_picks_the_better_split():
    prior = np.full(4, 0.25)
    p_yes = np.array([[1, 0, 0, 0],      # one candidate against three
                      [1, 1, 0, 0],      # half against half: one full bit
                      [0.5, 0.5, 0.5, 0.5]])  # answers nothing
    chosen, gains = choose.choose(prior, p_yes, max_questions=3)
    assert chosen[0] == 1 and gains[0] > 0.5
    assert 2 not in chosen  # worth nothing, never asked
    assert gains == sorted(gains, reverse=True)


def test_one_clear_answer_outweighs_a_nine_to_one_lead():
    post = choose.posterior(np.array([0.9, 0.1]), np.array([[0.0, 1.0]]), [True])
    assert post[1] > post[0] and post[0] > 0


def test_questions_that_read_alike_are_asked_once():
    prior = np.full(4, 0.25)
    p_yes = np.array([[1, 1, 0, 0],      # "Is the lake to your north?" (one lake)
                      [1, 0, 1, 0],      # "Is the lake to your north?" (another lake)
                      [0, 1, 1, 0]])     # "Is there a cafe within about 30 m of you?"
    chosen, _ = choose.choose(prior, p_yes, max_questions=3)
    assert 0 in chosen and 1 in chosen  # apart, both are worth asking
    chosen, _ = choose.choose(prior, p_yes, max_questions=3, alike=[0, 0, 1])
    assert chosen[0] in (0, 1) and len({0, 1} & set(chosen)) == 1 and 2 in chosen


def test_soft_answers_never_zero_a_candidate_and_dont_know_changes_nothing():
    prior = np.array([0.7, 0.2, 0.1])
    p_yes = np.array([[1.0, 0.0, 0.0]] * 5)
    post = choose.posterior(prior, p_yes, [False] * 5)  # five answers against candidate 0
    assert (post > 0).all() and post[0] > 1e-6
    assert np.allclose(choose.posterior(prior, p_yes[:2], [None, None]), prior)
    # one wrong answer, then two right ones: the right place is back on top
    back = choose.posterior(prior, p_yes[:3], [False, True, True])
    assert back.argmax() == 0


def test_ask_round_reranks_and_refuses_bad_answers(questioner):
    lats, lons = _spots()
    cands = [session.Candidate(cell_id=i, lat=a, lon=o, prob=0.5, radius_m=8.0)
             for i, (a, o) in enumerate(zip(lats, lons, strict=True))]
    first = session.ask_round("testcity", questioner, cands)
    assert 1 <= len(first.questions) <= 3
    q = first.questions[0]
    assert q.id == question_id("testcity", q.key)
    assert {s["cell_id"] for s in q.splits} in ({0}, {1})
    yes_cell = q.splits[0]["cell_id"]
    after = session.ask_round("testcity", questioner, cands, [(q.id, True)])
    assert after.order[0] == yes_cell and after.prob[yes_cell] > 0.8
    assert after.prob.min() > 0
    unchanged = session.ask_round("testcity", questioner, cands, [(q.id, None)])
    assert np.allclose(unchanged.prob, [0.5, 0.5])
    with pytest.raises(session.AskError, match="not one of this description's questions"):
        session.ask_round("testcity", questioner, cands, [(question_id("testcity", "x"), True)])
    with pytest.raises(session.AskError, match="another city"):
        session.ask_round("testcity", questioner, cands, [(question_id("othercity", q.key), 1)])
    with pytest.raises(session.AskError, match="malformed question id"):
        session.check_answers("testcity", [("pharmacy", True)])
    with pytest.raises(session.AskError, match="not yes, no or dontknow"):
        session.parse_answer(f"{q.id}=perhaps")
    with pytest.raises(session.AskError, match="malformed answer"):
        session.parse_answers("justanid")
    assert session.parse_answers(f"{q.id}:yes, {q.id}=dontknow") == [(q.id, True), (q.id, None)]


def test_no_question_repeats_a_place_the_description_names(questioner):
    stated = ["observer", "Apotheke am Markt pharmacy", "little bakery"]
    assert session.repeats("named|pharmacy|Apotheke am Markt", stated)
    assert session.repeats("near|pharmacy", stated)  # the kind of a named object
    assert session.repeats("near|bakery", stated)
    assert session.repeats("named|car park|Parquing del Fener", ["Parking del Fener"])
    assert not session.repeats("named|pharmacy|Stadtapotheke", stated)
    assert not session.repeats("near|bar", ["barber"])  # whole words only
    assert not session.repeats("street|street|Bay Street", ["Bay Street"])
    # two spots 60 m apart that only the pharmacy and the bakery by the first tell apart
    spots = [_at(0, 0), _at(60, 0)]
    cands = [session.Candidate(cell_id=i, lat=a, lon=o, prob=0.5, radius_m=8.0)
             for i, (a, o) in enumerate(spots)]
    said = {"near|pharmacy", "named|pharmacy|Apotheke am Markt", "near|bakery"}
    plain = session.ask_round("testcity", questioner, cands, max_questions=10)
    assert plain.questions[0].key in said
    asked = session.ask_round("testcity", questioner, cands, stated=stated, max_questions=10)
    assert not {q.key for q in asked.questions} & said


def test_which_side_of_a_street_and_a_main_road_seen_a_short_way_off():
    main = [_at(-300, 60), _at(300, 60)]
    rows = [_feature(1, {"highway": "primary", "name": "Ringstrasse"},
                     shapely.LineString([(lon, lat) for lat, lon in main])),
            _feature(2, {"highway": "residential", "name": "Au;Hohe Gasse"},
                     shapely.LineString([(lon, lat) for lat, lon in (_at(-300, -300),
                                                                     _at(300, -300))]))]
    q = Questioner(NameableFeatures(OsmFeatures.from_frame("side", pd.DataFrame(rows))))
    south, north, far = _at(0, 20), _at(0, 100), _at(0, -60)
    keys = ["side|Ringstrasse|north", "side|Ringstrasse|south", "toward|main road|north",
            "near|main road"]
    assert q.truth(*south, keys) == [True, False, True, False]  # 40 m south of it
    assert q.truth(*north, keys) == [False, True, False, False]
    assert q.truth(*far, keys) == [False, False, False, False]  # 120 m: too far to ask
    assert q.truth(*_at(0, 50), keys)[3]  # 10 m off: a main road within about 30 m
    pool = q.pool([south[0], north[0]], [south[1], north[1]], [5.0, 5.0])
    texts = dict(zip(pool.keys, pool.texts, strict=True))
    assert texts["side|Ringstrasse|north"] == "Is the street called Ringstrasse to your north?"
    assert texts["toward|main road|north"] == ("Is there a main road to your north, within "
                                               "about 80 m?")
    by_key = dict(zip(pool.keys, pool.p_yes, strict=True))
    assert by_key["side|Ringstrasse|north"][0] > 0.95 > 0.05 > by_key["side|Ringstrasse|north"][1]
    # a name tagged with two values is asked as either
    down = q.pool(*_at(0, -300), [5.0])
    assert "Are you on a street called Au or Hohe Gasse?" in down.texts
    # the lattice's margins of these keys are the pool's
    km = q.key_margins(keys[:3], [south[0], north[0]], [south[1], north[1]])
    assert (km[0] > 0).tolist() == [True, False] and (km[2] > 0).tolist() == [True, False]


# -- a real built city: the locator, the CLI and the HTTP endpoint ---------------------------

CITY = "krems_dev"
TEXT = "a bus stop to my north and a cafe to the east"


@pytest.fixture(scope="module")
def materialized(krems_dev_built):
    """krems_dev built with its human_dev_recall asset (whose metadata has the asking)."""
    return krems_dev_built


@pytest.fixture(scope="module")
def built(materialized):
    return materialized[0]


def test_human_dev_recall_reports_the_simulated_caller(materialized):
    _, result = materialized
    meta = {m.asset_key.to_user_string(): m.materialization.metadata
            for m in result.get_asset_materialization_events()}["human_dev_recall"]
    table = meta["asking"].value
    assert "within_25@0" in table and "within_25@3" in table and "mean_asked" in table
    assert any(k.startswith("ask2_within25_") for k in meta)


@pytest.fixture(scope="module")
def locator(built):
    from gotpr.locate.locator import Locator

    return Locator.open(CITY, root=built)


def _asked(locator):
    answer = locator.locate(TEXT, top_k=3)
    assert answer.questions, "the test description should fit several places"
    return answer


def test_locator_questions_are_reproducible_and_answers_rerank(locator):
    first = _asked(locator)
    again = locator.locate(TEXT, top_k=3)
    assert [q.id for q in again.questions] == [q.id for q in first.questions]
    doc = first.to_json()
    assert doc["questions"][0]["id"] == first.questions[0].id
    assert {"id", "text", "splits"} <= set(doc["questions"][0])
    q = first.questions[0]
    answered = locator.locate(TEXT, top_k=3, answers=[(q.id, True)])
    assert answered.answers == [(q.id, True)]
    assert q.id not in [x.id for x in answered.questions]
    assert all(r.prob > 0 for r in answered.results)
    # the place that said yes leads (the answer may have moved it over its lattice)
    said_yes = {s["cell_id"] for s in q.splits}
    top = answered.results[0]
    assert top.cell_id in said_yes
    before = next(s for s in q.splits if s["cell_id"] == top.cell_id)
    assert haversine_m(before["lat"], before["lon"], top.lat, top.lon) < 60.0
    dont = locator.locate(TEXT, top_k=3, answers=[(q.id, None)])
    assert [r.cell_id for r in dont.results] == [r.cell_id for r in first.results]


def test_cli_answer_round_trip_and_bad_ids(built, locator, monkeypatch, capsys):
    from pipelines.cli import main

    monkeypatch.setenv("GOTPR_WAREHOUSE", str(built))
    assert main(["locate", CITY, TEXT, "--top-k", "3", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    q = doc["questions"][0]
    assert main(["locate", CITY, TEXT, "--top-k", "3", "--json",
                 "--answer", f"{q['id']}=yes"]) == 0
    after = json.loads(capsys.readouterr().out)
    assert after["answers"] == [{"id": q["id"], "answer": "yes"}]
    expect = locator.locate(TEXT, top_k=3, answers=[(q["id"], True)])
    assert [r["cell_id"] for r in after["results"]] == [r.cell_id for r in expect.results]
    assert main(["locate", CITY, TEXT, "--top-k", "3"]) == 0
    assert f"question {q['id']}: {q['text']}" in capsys.readouterr().out
    for bad, message in [(f"{q['id']}=maybe", "not yes, no or dontknow"),
                         ("q12=yes", "malformed question id"),
                         (question_id("dev_helsinki", "near|cafe") + "=yes", "another city"),
                         (question_id(CITY, "near|no such thing") + "=no",
                          "not one of this description's questions")]:
        assert main(["locate", CITY, TEXT, "--answer", bad]) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("gotpr: error:") and message in err and "\n" not in err


def _call(app, path: str, **params):
    """One request through the app's endpoint, in process (the client stays connected)."""
    import anyio
    from starlette.requests import Request

    async def receive():  # a client that neither sends more nor hangs up
        await anyio.sleep_forever()

    route = next(r for r in app.routes if getattr(r, "path", None) == path)
    scope = {"type": "http", "method": "GET", "path": path, "headers": [],
             "query_string": urllib.parse.urlencode(params).encode()}
    resp = anyio.run(route.endpoint, Request(scope, receive))
    return resp.status_code, json.loads(resp.body)


def test_http_answers_rerank_and_bad_answers_get_400(locator):
    from gotpr.serve import create_app

    app = create_app({CITY: locator})
    status, doc = _call(app, "/locate", city=CITY, q=TEXT, k=3)
    assert status == 200 and doc["questions"]
    q = doc["questions"][0]
    status, after = _call(app, "/locate", city=CITY, q=TEXT, k=3, answers=f"{q['id']}:no")
    assert status == 200 and after["answers"] == [{"id": q["id"], "answer": "no"}]
    assert q["id"] not in [x["id"] for x in after["questions"]]
    for bad in [f"{q['id']}:perhaps", "nonsense", "q1:yes",
                question_id("dev_helsinki", "near|cafe") + ":yes",
                question_id(CITY, "near|no such thing") + ":yes"]:
        status, err = _call(app, "/locate", city=CITY, q=TEXT, answers=bad)
        assert status == 400 and "\n" not in err["error"], (bad, err)


def test_evaluate_human_ask_reports_rounds(built, monkeypatch, capsys, tmp_path):
    from gotpr.evaluate import human
    from pipelines.cli import main

    monkeypatch.setenv("GOTPR_WAREHOUSE", str(built))
    from gotpr.store import warehouse

    cells = warehouse.read_table("cells", CITY, built)
    rows = human.rows_in_city(human.load_set(), cells["lat"].to_numpy(), cells["lon"].to_numpy())
    path = tmp_path / "set.jsonl"
    path.write_text("".join(json.dumps({k: r[k] for k in ("id", "lat", "lon", "text",
                                                          "has_names")}) + "\n"
                            for r in rows.to_dict(orient="records")), encoding="utf-8")
    assert main(["evaluate", CITY, "--human", str(path), "--ask", "2", "--json"]) == 0
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    asking = [x for x in lines if x.get("table") == "asking"]
    assert {x["answers"] for x in asking} == {0, 1, 2}
    assert {x["error_rate"] for x in asking} == {0.0, 0.1}
    every = [x for x in asking if x["names"] == "all"]
    assert all(x["n"] == len(rows) and 0 <= x["within_25"] <= x["r1_40"] <= 1 for x in every)
    assert all(0 <= x["mean_asked"] <= x["answers"] for x in every)
    assert main(["evaluate", CITY, "--ask", "1"]) == 2
    assert "--human" in capsys.readouterr().err


# -- what the description said is not asked again (real krems_dev map, real parser) ---------


def _feature_named(locator, name: str):
    """The first map feature called ``name``: its lon/lat geometry."""
    features = locator.map_features()
    at = [i for i, n in enumerate(features.name) if n == name and features.geoms[i] is not None]
    assert at, f"krems_dev has no feature called {name!r}"
    return features.geoms[at[0]]


def _asked_until_done(questioner, cands, text: str | None, locator, rounds: int = 40):
    """Every key a caller who answers "don't know" to each question is asked in turn,
    with ``text``'s objects as what was said (None: nothing said)."""
    from gotpr.ask import said
    from gotpr.text.parse import parse_description

    stated, at = (), ()
    if text is not None:
        graph = parse_description(text, nlp=locator.nlp, names=locator.names).graph
        stated, at = graph.object_labels(), said.speaker_at(graph)
    answers, asked = [], []
    for _ in range(rounds):
        rnd = session.ask_round(CITY, questioner, cands, answers, max_questions=1,
                                ask_below=1.01, stated=stated, at=at)
        if not rnd.questions:
            break
        asked.append(rnd.questions[0].key)
        answers.append((rnd.questions[0].id, None))
    return asked


def _two_spots(lat_lon_a, lat_lon_b):
    return [session.Candidate(cell_id=i, lat=a, lon=o, prob=0.5, radius_m=6.0)
            for i, (a, o) in enumerate((lat_lon_a, lat_lon_b))]


def test_a_kind_the_text_named_under_another_word_is_not_asked(locator):
    """"A takeaway" is the map's fast-food place (the matcher's words for the tag): asking
    "is there a fast-food place within about 30 m?" only repeats the description."""
    from gotpr.ask import said

    q = locator.questioner()
    shop = _feature_named(locator, "Grill Döner").centroid
    here = (shop.y, shop.x)
    away = next((p for p in (offset_latlon(shop.y, shop.x, e, n)
                             for e, n in ((0, 120), (0, -120), (120, 0), (-120, 0), (90, 90)))
                 if not q.truth(*p, ["near|fast-food place"])[0]), None)
    assert away is not None and q.truth(*here, ["near|fast-food place"])[0]
    assert {"takeaway", "fast food", "fast-food place"} <= said.kind_words("fast-food place")
    assert "gas station" in said.kind_words("petrol station")
    # a word other kinds share names none of them
    assert "street" not in said.kind_words("main road")
    assert "station" not in said.kind_words("train station")
    cands = _two_spots(here, away)
    plain = _asked_until_done(q, cands, None, locator)
    assert "near|fast-food place" in plain  # the question the smoke run saw
    told = _asked_until_done(q, cands, "I'm at a takeaway, a bank is to my north", locator)
    assert told and "near|fast-food place" not in told
    # a named place of that kind is still asked: the text did not name it
    assert session.repeats("near|petrol station", ["Gas Station"])
    assert not session.repeats("named|fast-food place|Grill Döner", ["takeaway"])


def test_the_side_of_the_street_the_speaker_is_on_is_not_asked(locator):
    from gotpr.ask import said
    from gotpr.text.parse import parse_description

    q = locator.questioner()
    mid = _feature_named(locator, "Untere Landstraße").interpolate(0.5, normalized=True)
    north, south = offset_latlon(mid.y, mid.x, 0, 25), offset_latlon(mid.y, mid.x, 0, -25)
    cands = _two_spots(north, south)
    plain = _asked_until_done(q, cands, None, locator)
    assert [k for k in plain if k.startswith("side|Untere Landstraße|")]
    for text in ("I'm at a bus stop on Untere Landstraße",
                 "I'm standing on Untere Landstraße, a bank is to my north",
                 "at the corner of Untere Landstraße and Obere Landstraße"):
        graph = parse_description(text, nlp=locator.nlp, names=locator.names).graph
        assert "Untere Landstraße" in said.speaker_at(graph), text
        told = _asked_until_done(q, cands, text, locator)
        assert told and not [k for k in told if k.startswith("side|Untere Landstraße|")], text
    # mentioned only in a direction: which side it is still tells the spots apart
    graph = parse_description("Untere Landstraße is to my north",
                              nlp=locator.nlp, names=locator.names).graph
    assert "Untere Landstraße" not in said.speaker_at(graph)
    # the parse may drop a word of the map's name ("Queen's Park Crescent" of "... East")
    assert session.repeats("side|Queen's Park Crescent East|west", [],
                           ["bus stop", "Queen's Park Crescent"])
    assert not session.repeats("side|Queen's Park Crescent East|west", [], ["street"])


def test_a_name_that_holds_its_kind_is_said_once(locator):
    from gotpr.ask.questions import holds_kind

    q = locator.questioner()
    text = dict(zip(q.keys, q.texts, strict=True))
    assert text["dir|park:Wachauer Park|north"] == "Is Wachauer Park to your north?"
    assert text["named|bank|Raiffeisen Bank Krems"] == ("Is Raiffeisen Bank Krems within "
                                                        "about 30 m of you?")
    assert text["named|cafe|Café Star Light"] == "Is Café Star Light within about 30 m of you?"
    # a kind inside a longer word is not the kind word: the kind is still said
    assert text["named|bank|Volksbank"] == ("Is there a bank called Volksbank within about "
                                            "30 m of you?")
    assert holds_kind("St. Thomas Aquinas Church", "church") and holds_kind("GRACE HOTEL",
                                                                            "hotel")
    assert not holds_kind("Hotelfachschule", "hotel")
    # no question of the city says a name and its kind twice
    for key, t in text.items():
        kind, _, rest = key.partition("|")
        if kind == "named":
            noun, _, name = rest.partition("|")
            assert not holds_kind(name, noun) or f"{noun} called {name}" not in t, t
        elif kind == "dir" and ":" in rest:
            noun, _, name = rest.rpartition("|")[0].partition(":")
            assert not holds_kind(name, noun) or f"the {noun} {name}" not in t, t


def test_a_named_landmark_the_text_names_is_not_asked_about_again(locator):
    """"The Magistrat town hall is just south of me" placed the speaker by it: "Is the town
    hall Magistrat Krems to your north?" asks it again (and where it stands near a
    sector's edge, the caller's truthful answer contradicts the text)."""
    q = locator.questioner()
    hall = _feature_named(locator, "Magistrat Krems").centroid
    cands = _two_spots(offset_latlon(hall.y, hall.x, 0, 60),
                       offset_latlon(hall.y, hall.x, 0, -60))

    def hall_dir(keys):
        return [k for k in keys if k.startswith("dir|town hall:Magistrat Krems|")]

    assert hall_dir(_asked_until_done(q, cands, None, locator))
    for text in ("The Magistrat town hall is just south of me",
                 "I can see the Magistrat Krems building"):
        told = _asked_until_done(q, cands, text, locator)
        assert told and not hall_dir(told), text
    # a town hall the text does not name
    assert hall_dir(_asked_until_done(q, cands, "a town hall is just south of me", locator))
    # a name said in part: a word of it with a capital letter, or the start of one
    assert session.repeats("named|sports centre|Badearena Krems", ["Badearena swimming place"])
    assert session.repeats("dir|church:Sankt Josefskirchlein|south", ["little St. Josef chapel"])
    assert not session.repeats("dir|church:Sankt Josefskirchlein|south", ["little chapel"])
    # a word in many of the city's names (its own name) tells no place
    names = ["Landesklinikum Krems", "Badearena Krems", "Bahnhof Krems", "Krems river",
             "Raiffeisen Bank Krems", "Stadtpark"]
    common = said.common_name_words(names)
    assert common == {"krems"}
    assert not session.repeats("named|hospital|Landesklinikum Krems", ["Krems river"],
                               common=common)
    assert session.repeats("named|hospital|Landesklinikum Krems", ["Landesklinikum hospital"],
                           common=common)


def test_the_kind_of_a_named_place_the_text_names_is_not_asked(locator):
    """"The Mohren shop is just south of me" names the map's Mohren-Apotheke: "Is there a
    pharmacy within about 30 m?" asks again what the text said (under a word of its
    own, "shop")."""
    q = locator.questioner()
    shop = _feature_named(locator, "Mohren-Apotheke").centroid
    here = (shop.y, shop.x)
    away = next((p for p in (offset_latlon(shop.y, shop.x, e, n)
                             for e, n in ((0, 120), (0, -120), (120, 0), (-120, 0), (90, 90)))
                 if not q.truth(*p, ["near|pharmacy"])[0]), None)
    assert away is not None and q.truth(*here, ["near|pharmacy"])[0]
    cands = _two_spots(here, away)
    assert "near|pharmacy" in _asked_until_done(q, cands, None, locator)
    told = _asked_until_done(q, cands, "The Mohren shop is just south of me", locator)
    assert told and "near|pharmacy" not in told
    assert "named|pharmacy|Mohren-Apotheke" not in told
    # another shop's name leaves the pharmacy to ask about
    assert "near|pharmacy" in _asked_until_done(q, cands, "The Hager shop is just south of me",
                                                locator)


def test_a_near_tie_of_two_places_is_asked_about_however_sure_the_confidence(questioner):
    lats, lons = _spots()

    def cands(first: float):
        return [session.Candidate(cell_id=i, lat=a, lon=o, prob=p, radius_m=8.0)
                for i, (a, o, p) in enumerate(zip(lats, lons, [first, 1 - first],
                                                  strict=True))]

    assert choose.near_tie([0.52, 0.40]) and choose.near_tie([0.3, 0.1, 0.6])
    assert not choose.near_tie([0.8, 0.15, 0.05]) and not choose.near_tie([1.0])
    assert not choose.near_tie(None) and not choose.near_tie([0.0, 0.0])
    # sure by its confidence, yet the second place holds nearly the first one's mass
    tied = session.ask_round("testcity", questioner, cands(0.52), confidence=0.9)
    assert tied.questions and {s["cell_id"] for s in tied.questions[0].splits} in ({0}, {1})
    # a clear first place at that confidence: nothing is asked, as before
    assert not session.ask_round("testcity", questioner, cands(0.85), confidence=0.9).questions
    # after an answer the posterior decides alone: a truthful yes for the first place
    q = tied.questions[0]
    yes = q.splits[0]["cell_id"] == 0
    after = session.ask_round("testcity", questioner, cands(0.52), [(q.id, yes)],
                              confidence=0.9)
    assert after.order[0] == 0 and after.prob[0] > choose.ASK_AFTER_BELOW
    assert not after.questions
