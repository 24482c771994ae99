"""What a map element can be called: its names and its kinds, as separate descriptors.

A scene node's ``label`` is one word for the model (the name, else the most telling
tag value). People, though, describe places by kind far more than by name: "the
Italian restaurant", "a mosque", "a parking garage", "the university building".
This module reads every descriptor an element's tags support:

``name``
    ``name`` and its variants (``name:en``, ``alt_name``, ``short_name``,
    ``official_name``, ``old_name``); matching folds accents and case.
``brand``, ``operator``
    Who runs it ("Billa", "Post AG").
``class``
    The value of every classifying key present (``amenity``, ``shop``, ``building``,
    ``highway``, ...), not only the first: a church building with
    ``amenity=place_of_worship`` is both a "place of worship" and a "church".
``detail``
    Attributes named as things (bridge, tunnel, roundabout, pond, square) and kind words
    that need two tags: religion and denomination of a place of worship
    ("mosque", "catholic church"), cuisine of an eatery ("italian restaurant",
    "pizza"), sport of a pitch ("tennis court"), type of a parking ("parking
    garage"), the everyday word for a road class ("street", "footpath").

The words come from OSM's own tag documentation (what a value means), written here
once; they describe the map, not the text generator's phrasing, and never read it.
"""

from __future__ import annotations

import json
from collections.abc import Iterable

import pandas as pd

from gotpr import settings
from gotpr.scene.vocabulary import (
    CYCLEWAY,
    DENOMINATION,
    EVERYDAY,
    GENERATOR,
    PARKING,
    PAVED,
    POWER_MORE,
    POWER_WORDS,
    RELIGION,
    SPORT_PLACE,
    STOREYS,
    SURFACE,
    VENDING,
    WAY_WORD,
    WETLAND,
)

#: Bumped with every change to what :func:`element_terms` reads: the Dagster code version
#: of ``scene_node_terms``, so a refresh of an unchanged city still rebuilds its terms.
TERMS_VERSION = "8"

_NAME_KEYS = ("name", "name:en", "alt_name", "short_name", "official_name", "old_name",
             "int_name", "loc_name")
_TERM_COLUMNS = ["osm_type", "osm_id", "term", "kind"]

#: Roads one carriageway of which is mapped as its own one-way way: a dual carriageway.
_DUAL = {"motorway", "trunk", "primary", "secondary"}
#: Keys of a stop that say which vehicles stop there, and what people call the stop.
_STOP_OF = {"bus": ("bus stop",), "tram": ("tram stop", "streetcar stop"),
            "light_rail": ("light rail stop", "tram stop"), "ferry": ("ferry wharf", "ferry stop"),
            "train": ("train platform",)}
#: Highways people drive on (their one-way streets).
_ROADS = {"primary", "secondary", "tertiary", "unclassified", "residential", "living_street",
          "service"}
_EATERY = {"restaurant", "fast_food", "cafe", "pub", "bar", "ice_cream"}


def _words(value: str) -> str:
    return value.replace("_", " ").strip()


def _values(value: str) -> list[str]:
    return [v.strip() for v in str(value).split(";") if v.strip() and v.strip() != "no"]


def _levels(value: str) -> int | None:
    """A building's whole number of storeys above ground (``building:levels``), or None."""
    try:
        levels = int(float(str(value).split(";")[0].strip()))
    except ValueError:
        return None
    return levels if 0 < levels <= 200 else None


def element_terms(tags: dict) -> list[tuple[str, str]]:
    """Every descriptor of one element as ``(term, kind)``, first occurrence kept.

    Examples
    --------
    >>> element_terms({"amenity": "restaurant", "cuisine": "italian", "name": "Al Capone"})[:4]
    [('Al Capone', 'name'), ('restaurant', 'class'), ('italian restaurant', 'detail'), \
('italian', 'detail')]
    """
    out: dict[str, tuple[str, str]] = {}

    def add(term: str, kind: str) -> None:
        term = " ".join(str(term).split())
        if term and term.lower() not in out:
            out[term.lower()] = (term, kind)

    for key in _NAME_KEYS:
        if tags.get(key):
            add(tags[key], "name")
    for key in ("brand", "operator"):
        if tags.get(key):
            add(tags[key], key)
    highway = tags.get("highway", "")
    for key in settings.TAG_KEYS:
        if key == "power":  # its bare values ("line", "tower") are read below
            continue
        if key == "cycleway" and highway and highway != "cycleway":
            continue  # a road's "lane" or "track" for bicycles: read below as a bike lane
        for value in _values(tags.get(key, "")):
            add(key if value == "yes" else _words(value), "class")
            for word in EVERYDAY.get((key, value), ()):
                add(word, "detail")
    # Attributes of a road or water that people name as things of their own: "the
    # bridge", "the roundabout", "a pond", "the square".
    for key in ("bridge", "tunnel"):
        if tags.get(key, "no") != "no":
            add(key, "detail")
    for key in ("junction", "water", "place"):
        for value in _values(tags.get(key, "")):
            add(_words(value), "detail")
    amenity = tags.get("amenity", "")
    if amenity == "place_of_worship" or tags.get("building") in ("church", "chapel"):
        for denomination in _values(tags.get("denomination", "")):
            if denomination in DENOMINATION:
                add(DENOMINATION[denomination], "detail")
        for religion in _values(tags.get("religion", "")):
            if religion in RELIGION:
                add(RELIGION[religion], "detail")
    if amenity in _EATERY:
        kind = "restaurant" if amenity == "restaurant" else _words(amenity)
        for cuisine in _values(tags.get("cuisine", "")):
            add(f"{_words(cuisine)} {kind}", "detail")
            add(_words(cuisine), "detail")
    for sport in _values(tags.get("sport", "")):
        add(SPORT_PLACE.get(sport, f"{_words(sport)} field"), "detail")
        add(_words(sport), "detail")
    # Power lines and pylons: people say "power line" and "pylon", never "line" or
    # "tower" alone (a "tram line", a "church tower" would match those).
    for value in _values(tags.get("power", "")):
        if value in POWER_WORDS:
            for word in POWER_WORDS[value]:
                add(word, "detail")
        elif value != "yes":
            add(_words(value), "class")
            for word in POWER_MORE.get(value, ()):
                add(word, "detail")
    if tags.get("power") == "generator":
        for word in GENERATOR.get(tags.get("generator:source", ""), ()):
            add(word, "detail")
    for value in _values(tags.get("wetland", "")):
        for word in WETLAND.get(value, ()):
            add(word, "detail")
    # The surface people see and name: "a gravel path", "a grassy track".
    way = WAY_WORD.get(tags.get("highway", ""))
    for surface in _values(tags.get("surface", "")) if way else ():
        for word in SURFACE.get(surface, ()):
            add(f"{word} {way}", "detail")
    # A road with a lane painted for bicycles or a track beside it: "the main road and its
    # bike lane". Its own cycleway value ("lane", "track") is no word for the road.
    if highway:
        for key in ("cycleway", "cycleway:right", "cycleway:left", "cycleway:both"):
            for word in CYCLEWAY.get(tags.get(key, ""), ()):
                add(word, "detail")
    # A track or path signed for bicycles is a cycle track ("a paved cycle track").
    if highway in ("footway", "path", "track", "cycleway") and "designated" in (
            tags.get("bicycle"), tags.get("cycleway")) or highway == "cycleway":
        for word in ("cycle path", "bike path", "cycle track"):
            add(word, "detail")
    for surface in _values(tags.get("surface", "")) if way in ("path", "track") else ():
        for word in PAVED.get(surface, ()):
            add(f"{word} {way}", "detail")
            if highway == "cycleway" or "designated" in (tags.get("bicycle"),):
                add(f"{word} cycle track", "detail")
    # A pavement beside a road and a way across it: "the sidewalk", "the zebra crossing".
    if tags.get("footway") == "sidewalk":
        for word in ("sidewalk", "pavement"):
            add(word, "detail")
    if tags.get("footway") == "crossing" or highway == "crossing":
        add("pedestrian crossing", "detail")
        add("crosswalk", "detail")
        if "zebra" in (tags.get("crossing"), tags.get("crossing_ref")) or tags.get(
                "crossing") in ("marked", "uncontrolled"):
            add("zebra crossing", "detail")
    if highway in ("footway", "path", "cycleway") and tags.get("tunnel", "no") != "no":
        for word in ("underpass", "pedestrian tunnel", "underground walkway"):
            add(word, "detail")
    # One carriageway of a divided road, mapped one-way: "the dual carriageway".
    if highway in _DUAL and (tags.get("oneway") in ("yes", "-1")
                             or tags.get("dual_carriageway") == "yes"):
        add("dual carriageway", "detail")
    # A way raised on an embankment or a dyke: "the path on top of the dam".
    if tags.get("embankment", "no") != "no":
        for word in ("embankment", "dam"):
            add(word, "detail")
    # Sidings and yards of a railway.
    if tags.get("railway") == "rail" and tags.get("service") in ("siding", "spur", "yard"):
        for word in ("siding", "sidings", "rail yard" if tags["service"] == "yard" else ""):
            add(word, "detail")
    # A one-way road is what people call a one-way street.
    if tags.get("highway") in _ROADS and tags.get("oneway") in ("yes", "-1"):
        add("one-way street", "detail")
    # A service way that is an alley is a lane to the people who walk it.
    if tags.get("highway") == "service" and tags.get("service") == "alley":
        add("alley", "detail")
        add("lane", "detail")
        add("laneway", "detail")
    if highway == "service" and tags.get("service") == "driveway":
        add("private drive", "detail")
    # A stop: who stops there, its shelter and its bench ("the bus shelter").
    if highway == "bus_stop" or tags.get("public_transport") in ("platform", "stop_position"):
        for key, words in _STOP_OF.items():
            if tags.get(key) == "yes":
                for word in words:
                    add(word, "detail")
        if tags.get("shelter") == "yes":
            add("bus shelter" if highway == "bus_stop" or tags.get("bus") == "yes"
                else "shelter", "detail")
            add("shelter", "detail")
        if tags.get("bench") == "yes":
            add("bench", "detail")
    if amenity == "shelter" and tags.get("shelter_type") == "public_transport":
        add("bus shelter", "detail")
    if tags.get("railway") == "station" and (tags.get("station") == "subway"
                                             or tags.get("subway") == "yes"):
        for word in ("subway station", "metro station"):
            add(word, "detail")
    # What a vending machine sells: "the parking ticket machine".
    if amenity == "vending_machine":
        for value in _values(tags.get("vending", "")):
            for word in VENDING.get(value, (f"{_words(value)} machine",)):
                add(word, "detail")
    # Every office is an office ("the insurance office" and "an office").
    if tags.get("office"):
        add("office", "detail")
    # How tall a building is: "a ten-storey office block", "a three-storey house". The
    # storeys alone, so that a house is no "building" by its height (the text's own noun
    # meets the building's other words); from three up, where the height is what sets a
    # building apart (one or two storeys are most houses, and each word lengthens the
    # cell's descriptor document).
    levels = _levels(tags.get("building:levels", "")) if tags.get("building") else None
    if levels and levels >= 3:
        if levels <= len(STOREYS):
            add(f"{STOREYS[levels - 1]}-storey", "detail")
        add(f"{levels}-storey", "detail")
        if levels >= 8:
            add("high-rise", "detail")
            add("tower block", "detail")
    if amenity == "parking" and tags.get("parking") in PARKING:
        for word in PARKING[tags["parking"]]:
            add(word, "detail")
    if highway == "track" and set(_values(tags.get("surface", ""))) & set(PAVED):
        out.pop("dirt track", None)  # a paved track is no dirt track
    return list(out.values())


def node_terms(features: pd.DataFrame, elements: Iterable[tuple[str, int]] | None = None
               ) -> pd.DataFrame:
    """The ``scene_node_terms`` rows (one per element and descriptor) of ``features``.

    Parameters
    ----------
    features
        The ``osm_features`` table (``osm_type, osm_id, tags``).
    elements
        Optional ``(osm_type, osm_id)`` pairs to keep (the elements that are scene nodes).
    """
    frame = features[["osm_type", "osm_id", "tags"]]
    if elements is not None:
        keep = pd.MultiIndex.from_tuples(list(elements))
        frame = frame[pd.MultiIndex.from_frame(frame[["osm_type", "osm_id"]]).isin(keep)]
    rows = [(t, int(i), term, kind)
            for t, i, tags in zip(frame["osm_type"], frame["osm_id"], frame["tags"], strict=True)
            for term, kind in element_terms(json.loads(tags))]
    out = pd.DataFrame(rows, columns=_TERM_COLUMNS)
    return out.drop_duplicates(["osm_type", "osm_id", "term"]).reset_index(drop=True)
