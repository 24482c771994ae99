"""The words people use for what the map tags (terms v8), read off real extract elements.

Every element of a dev extract that carries the tags gets the word: an off-licence is
the shop=alcohol, a parking ticket machine the vending machine that sells parking
tickets, the path on top of a dam the way on an embankment.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from gotpr.labels.similarity import Similarity
from gotpr.labels.vectors import LabelVectors
from gotpr.osm.extract import read_extract
from gotpr.scene.terms import element_terms


@pytest.fixture(scope="module")
def extracts(shared_osm):
    """Every element's tags of three dev extracts, by extract."""
    out = {}
    for name in ("helsinki.osm.pbf", "krems.osm.gz", "bayreuth-north.osm.gz",
                 "liechtenstein-2013.osm.pbf"):
        features = read_extract(shared_osm(name))
        out[name] = [json.loads(t) for t in features["tags"]]
    return out


def _terms(tags: dict) -> set[str]:
    return {t for t, _ in element_terms(tags)}


def _tagged(extracts, name, pred) -> list[dict]:
    found = [t for t in extracts[name] if pred(t)]
    assert found, f"no such element in {name}"
    return found


@pytest.mark.parametrize(("extract", "what", "pred", "words"), [
    ("helsinki.osm.pbf", "shop=alcohol (Alko)", lambda t: t.get("shop") == "alcohol",
     {"off-licence", "liquor store", "bottle shop"}),
    ("helsinki.osm.pbf", "vending=parking_tickets",
     lambda t: t.get("vending") == "parking_tickets", {"parking ticket machine"}),
    ("helsinki.osm.pbf", "barrier=retaining_wall",
     lambda t: t.get("barrier") == "retaining_wall", {"retaining wall", "wall", "low wall"}),
    ("helsinki.osm.pbf", "a bus stop with shelter=yes",
     lambda t: t.get("highway") == "bus_stop" and t.get("shelter") == "yes",
     {"bus stop", "bus shelter"}),
    ("helsinki.osm.pbf", "footway=sidewalk", lambda t: t.get("footway") == "sidewalk",
     {"sidewalk", "pavement"}),
    ("helsinki.osm.pbf", "railway=subway_entrance",
     lambda t: t.get("railway") == "subway_entrance", {"metro entrance", "subway entrance"}),
    ("bayreuth-north.osm.gz", "railway=abandoned", lambda t: t.get("railway") == "abandoned",
     {"disused railway", "old railway line"}),
    ("bayreuth-north.osm.gz", "embankment=yes", lambda t: t.get("embankment") == "yes",
     {"embankment", "dam"}),
    ("krems.osm.gz", "amenity=fuel", lambda t: t.get("amenity") == "fuel",
     {"petrol station", "gas station", "servo"}),
    ("liechtenstein-2013.osm.pbf", "a track with bicycle=designated",
     lambda t: t.get("highway") == "track" and t.get("bicycle") == "designated",
     {"cycle track", "cycle path"}),
    ("liechtenstein-2013.osm.pbf", "a one-way trunk or primary road",
     lambda t: t.get("highway") in ("trunk", "primary") and t.get("oneway") == "yes",
     {"dual carriageway", "main road"}),
])
def test_real_elements_get_the_words_people_use(extracts, extract, what, pred, words):
    for tags in _tagged(extracts, extract, pred):
        assert words <= _terms(tags), (what, tags)


def test_storeys_of_real_buildings(extracts):
    tall = _tagged(extracts, "helsinki.osm.pbf",
                   lambda t: t.get("building") and t.get("building:levels") == "8")
    for tags in tall:
        assert {"8-storey", "eight-storey", "high-rise"} <= _terms(tags)
        assert not {"building", "8-storey building"} & _terms(tags) - _terms(
            {k: v for k, v in tags.items() if k != "building:levels"})
    low = _tagged(extracts, "helsinki.osm.pbf",
                  lambda t: t.get("building") and t.get("building:levels") == "2")
    assert all(not any("storey" in w or w == "high-rise" for w in _terms(t)) for t in low)
    # a storey count on something that is no building says nothing
    assert not any("storey" in w for w in _terms({"amenity": "cafe", "building:levels": "3"}))
    assert not any("storey" in w for w in _terms({"building": "yes", "building:levels": "x"}))


def test_a_roads_cycle_track_is_no_dirt_track(extracts):
    roads = _tagged(extracts, "liechtenstein-2013.osm.pbf",
                    lambda t: t.get("cycleway") == "track" and t.get("highway") not in (
                        None, "cycleway", "track"))
    for tags in roads:
        words = _terms(tags)
        assert "cycle track" in words and "track" not in words, tags
    lanes = _tagged(extracts, "liechtenstein-2013.osm.pbf",
                    lambda t: t.get("cycleway") == "lane" and t.get("highway") not in (
                        None, "cycleway"))
    for tags in lanes:
        words = _terms(tags)
        road = {k: tags[k] for k in ("highway", "service") if k in tags}
        # "lane" only where the road itself is one (an unclassified road, an alley)
        assert "bike lane" in words and ("lane" in words) == ("lane" in _terms(road)), tags
    # a paved track is no dirt track; an unpaved one still is
    assert "dirt track" not in _terms({"highway": "track", "surface": "asphalt"})
    assert "paved track" in _terms({"highway": "track", "surface": "asphalt"})
    assert "dirt track" in _terms({"highway": "track", "surface": "gravel"})


def test_bicycle_parking_never_answers_car_park(extracts):
    bikes = _tagged(extracts, "helsinki.osm.pbf",
                    lambda t: t.get("amenity") == "bicycle_parking")
    words = sorted(set().union(*(_terms(t) for t in bikes)))
    sim = Similarity(LabelVectors(), words)
    got = sim(["car park", "parking lot", "bike rack", "bicycle parking"], words)
    col = {w: i for i, w in enumerate(words)}
    assert np.all(got[0] == 0.0)  # "car park": every word of a bicycle parking is for bikes
    assert got[2, col["bike rack"]] == 1.0 and got[3, col["bicycle parking"]] == 1.0
    assert got[1].max() > 0.0  # "parking lot" names no vehicle: left to the model
