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

#: Bumped with every change to what :func:`element_terms` reads: the Dagster code version
#: of ``scene_node_terms``, so a refresh of an unchanged city still rebuilds its terms.
TERMS_VERSION = "7"

_NAME_KEYS = ("name", "name:en", "alt_name", "short_name", "official_name", "old_name",
             "int_name", "loc_name")
_TERM_COLUMNS = ["osm_type", "osm_id", "term", "kind"]

#: Everyday words for values whose tag value alone is not what people say.
_EVERYDAY = {
    ("highway", "residential"): ("street", "road"),
    ("highway", "primary"): ("main road", "street"),
    ("highway", "secondary"): ("main road", "street"),
    ("highway", "tertiary"): ("street", "road"),
    ("highway", "unclassified"): ("road", "lane"),
    ("highway", "living_street"): ("street", "lane"),
    ("highway", "trunk"): ("main road",),
    ("highway", "service"): ("service road", "driveway"),
    ("highway", "pedestrian"): ("pedestrian street", "pedestrian zone", "square"),
    ("highway", "footway"): ("footpath", "walkway", "path"),
    ("highway", "path"): ("footpath", "trail"),
    ("highway", "cycleway"): ("bike path", "cycle path"),
    ("highway", "trail"): ("path", "footpath"),
    ("highway", "motorway_link"): ("slip road", "ramp"),
    ("highway", "trunk_link"): ("slip road", "ramp"),
    ("highway", "primary_link"): ("slip road", "ramp"),
    ("highway", "secondary_link"): ("slip road",),
    ("highway", "tertiary_link"): ("slip road",),
    ("highway", "steps"): ("stairs", "steps"),
    ("highway", "track"): ("dirt track", "farm track"),
    ("highway", "crossing"): ("crosswalk", "pedestrian crossing"),
    ("highway", "traffic_signals"): ("traffic lights",),
    ("highway", "street_lamp"): ("street lamp", "lamp post"),
    ("highway", "bus_stop"): ("bus stop",),
    ("railway", "tram_stop"): ("tram stop",),
    ("railway", "station"): ("train station",),
    ("railway", "tram"): ("tram tracks",),
    ("railway", "rail"): ("railway tracks", "railway line", "train tracks"),
    ("public_transport", "platform"): ("stop", "platform"),
    ("public_transport", "stop_position"): ("stop",),
    ("amenity", "fast_food"): ("fast food", "snack bar", "takeaway"),
    ("amenity", "cafe"): ("cafe", "coffee shop"),
    ("amenity", "pub"): ("pub", "bar"),
    ("amenity", "bar"): ("bar",),
    ("amenity", "pharmacy"): ("pharmacy", "chemist"),
    ("amenity", "parking"): ("parking", "car park"),
    ("amenity", "parking_space"): ("parking space",),
    ("amenity", "bicycle_parking"): ("bike rack", "bicycle parking"),
    ("amenity", "waste_basket"): ("bin", "trash can"),
    ("amenity", "waste_disposal"): ("bin", "waste container"),
    ("amenity", "recycling"): ("recycling bins",),
    ("amenity", "post_box"): ("post box", "mailbox"),
    ("amenity", "post_office"): ("post office",),
    ("amenity", "atm"): ("atm", "cash machine"),
    ("amenity", "bank"): ("bank",),
    ("amenity", "townhall"): ("town hall",),
    ("amenity", "fuel"): ("petrol station", "gas station"),
    ("amenity", "toilets"): ("toilets", "public toilet"),
    ("amenity", "drinking_water"): ("drinking fountain", "water tap"),
    ("amenity", "fountain"): ("fountain",),
    ("amenity", "bench"): ("bench",),
    ("amenity", "school"): ("school",),
    ("amenity", "kindergarten"): ("kindergarten", "nursery"),
    ("amenity", "university"): ("university",),
    ("amenity", "library"): ("library",),
    ("amenity", "theatre"): ("theatre", "theater"),
    ("amenity", "cinema"): ("cinema", "movie theater"),
    ("amenity", "fire_station"): ("fire station",),
    ("amenity", "police"): ("police station",),
    ("amenity", "doctors"): ("doctor", "medical practice"),
    ("amenity", "dentist"): ("dentist",),
    ("amenity", "hospital"): ("hospital",),
    ("amenity", "ice_cream"): ("ice cream shop",),
    ("amenity", "marketplace"): ("market",),
    ("amenity", "telephone"): ("phone box",),
    ("amenity", "taxi"): ("taxi stand",),
    ("amenity", "car_wash"): ("car wash",),
    ("amenity", "bicycle_rental"): ("bike rental",),
    ("amenity", "vending_machine"): ("vending machine",),
    ("amenity", "shelter"): ("shelter",),
    ("amenity", "grave_yard"): ("graveyard", "cemetery"),
    ("landuse", "cemetery"): ("cemetery", "graveyard"),
    ("landuse", "farmland"): ("field", "farmland"),
    ("landuse", "meadow"): ("meadow", "field"),
    ("landuse", "grass"): ("grass", "lawn"),
    ("landuse", "forest"): ("forest", "woods"),
    ("landuse", "residential"): ("residential area", "houses"),
    ("landuse", "retail"): ("shopping area",),
    ("landuse", "commercial"): ("business area",),
    ("landuse", "industrial"): ("industrial area",),
    ("landuse", "farmyard"): ("farmyard", "farm"),
    ("landuse", "orchard"): ("orchard",),
    ("landuse", "vineyard"): ("vineyard",),
    ("landuse", "allotments"): ("allotment gardens",),
    ("landuse", "railway"): ("railway", "railway land", "rail yard"),
    ("landuse", "military"): ("military area", "army grounds"),
    ("natural", "wood"): ("woods", "forest"),
    ("natural", "tree"): ("tree",),
    ("natural", "tree_row"): ("row of trees",),
    ("natural", "water"): ("water", "pond"),
    ("natural", "scrub"): ("bushes",),
    ("natural", "grassland"): ("grass", "meadow"),
    ("natural", "wetland"): ("wetland", "marsh"),
    ("waterway", "river"): ("river",),
    ("waterway", "stream"): ("stream", "creek"),
    ("waterway", "canal"): ("canal",),
    ("waterway", "drain"): ("drain", "ditch", "drainage ditch"),
    ("waterway", "ditch"): ("ditch", "drainage ditch"),
    ("leisure", "park"): ("park",),
    ("leisure", "playground"): ("playground",),
    ("leisure", "garden"): ("garden",),
    ("leisure", "pitch"): ("sports field", "pitch"),
    ("leisure", "sports_centre"): ("sports centre", "sports hall", "gym"),
    ("leisure", "miniature_golf"): ("minigolf", "mini golf"),
    ("leisure", "fitness_centre"): ("gym", "fitness centre"),
    ("leisure", "swimming_pool"): ("swimming pool",),
    ("leisure", "stadium"): ("stadium",),
    ("leisure", "common"): ("square", "green"),
    ("leisure", "marina"): ("marina",),
    ("leisure", "slipway"): ("slipway", "boat ramp"),
    ("tourism", "hotel"): ("hotel",),
    ("tourism", "guest_house"): ("guest house", "bed and breakfast"),
    ("tourism", "hostel"): ("hostel",),
    ("tourism", "museum"): ("museum",),
    ("tourism", "artwork"): ("artwork", "sculpture", "statue"),
    ("tourism", "information"): ("information board", "tourist information"),
    ("tourism", "viewpoint"): ("viewpoint",),
    ("tourism", "attraction"): ("sight", "attraction"),
    ("tourism", "picnic_site"): ("picnic area",),
    ("historic", "memorial"): ("memorial",),
    ("historic", "monument"): ("monument",),
    ("historic", "castle"): ("castle",),
    ("historic", "wayside_cross"): ("wayside cross", "cross"),
    ("historic", "wayside_shrine"): ("shrine",),
    ("historic", "city_gate"): ("city gate", "gate"),
    ("man_made", "tower"): ("tower",),
    ("barrier", "wall"): ("wall",),
    ("barrier", "fence"): ("fence",),
    ("barrier", "hedge"): ("hedge",),
    ("barrier", "gate"): ("gate",),
    ("barrier", "bollard"): ("bollards",),
    ("shop", "supermarket"): ("supermarket", "grocery store"),
    ("shop", "convenience"): ("corner shop", "convenience store"),
    ("shop", "bakery"): ("bakery",),
    ("shop", "butcher"): ("butcher",),
    ("shop", "clothes"): ("clothes shop", "clothing store", "fashion store"),
    ("shop", "shoes"): ("shoe shop",),
    ("shop", "hairdresser"): ("hairdresser", "hair salon", "barber"),
    ("shop", "beauty"): ("beauty salon",),
    ("shop", "optician"): ("optician",),
    ("shop", "jewelry"): ("jeweller", "jewelry shop"),
    ("shop", "books"): ("bookshop", "bookstore"),
    ("shop", "florist"): ("florist", "flower shop"),
    ("shop", "kiosk"): ("kiosk", "newsstand"),
    ("shop", "chemist"): ("drugstore", "chemist"),
    ("shop", "mobile_phone"): ("phone shop",),
    ("shop", "electronics"): ("electronics store",),
    ("shop", "alcohol"): ("liquor store", "wine shop"),
    ("shop", "wine"): ("wine shop",),
    ("shop", "car"): ("car dealer",),
    ("shop", "car_repair"): ("garage", "car repair"),
    ("shop", "bicycle"): ("bike shop",),
    ("shop", "gift"): ("gift shop", "souvenir shop"),
    ("shop", "travel_agency"): ("travel agency",),
    ("shop", "department_store"): ("department store",),
    ("shop", "mall"): ("shopping mall", "shopping centre"),
    ("shop", "tobacco"): ("tobacconist",),
    ("shop", "sports"): ("sports shop",),
    ("shop", "toys"): ("toy shop",),
    ("shop", "furniture"): ("furniture store",),
    ("shop", "hardware"): ("hardware store",),
    ("shop", "doityourself"): ("hardware store", "diy store"),
    ("shop", "laundry"): ("laundry", "laundromat"),
    ("shop", "dry_cleaning"): ("dry cleaner",),
    ("shop", "perfumery"): ("perfume shop",),
    ("shop", "cosmetics"): ("cosmetics shop",),
    ("shop", "variety_store"): ("discount store",),
    ("shop", "deli"): ("deli",),
    ("shop", "pastry"): ("pastry shop", "cake shop"),
    ("shop", "confectionery"): ("sweet shop",),
    ("shop", "greengrocer"): ("greengrocer", "fruit and veg shop"),
    ("office", "company"): ("office", "company office"),
    ("office", "government"): ("government office",),
    ("office", "insurance"): ("insurance office",),
    ("office", "lawyer"): ("law firm",),
    ("office", "estate_agent"): ("estate agent",),
    ("building", "apartments"): ("apartment building", "flats"),
    ("building", "house"): ("house",),
    ("building", "detached"): ("house",),
    ("building", "terrace"): ("terraced houses",),
    ("building", "residential"): ("residential building", "house"),
    ("building", "commercial"): ("office building",),
    ("building", "retail"): ("shop building", "store"),
    ("building", "industrial"): ("industrial building", "warehouse"),
    ("building", "garage"): ("garage",),
    ("building", "garages"): ("garages",),
    ("building", "farm_auxiliary"): ("barn", "farm building"),
    ("building", "barn"): ("barn",),
    ("building", "shed"): ("shed",),
    ("building", "roof"): ("canopy", "roof"),
    ("building", "public"): ("public building",),
    ("building", "civic"): ("public building",),
    ("building", "school"): ("school",),
    ("building", "university"): ("university building", "university"),
    ("building", "hotel"): ("hotel",),
    ("building", "church"): ("church",),
    ("building", "chapel"): ("chapel",),
    ("building", "cathedral"): ("cathedral", "church"),
    ("building", "train_station"): ("train station",),
}

_RELIGION = {
    "christian": "church", "muslim": "mosque", "jewish": "synagogue", "buddhist": "temple",
    "hindu": "temple", "sikh": "gurdwara",
}
_DENOMINATION = {
    "catholic": "catholic church", "roman_catholic": "catholic church",
    "lutheran": "lutheran church", "evangelical": "protestant church",
    "protestant": "protestant church", "orthodox": "orthodox church",
    "russian_orthodox": "orthodox church", "greek_orthodox": "orthodox church",
    "anglican": "anglican church", "methodist": "methodist church",
    "baptist": "baptist church", "reformed": "protestant church",
}
_SPORT_PLACE = {"tennis": "tennis court", "basketball": "basketball court",
                "soccer": "football pitch", "volleyball": "volleyball court",
                "beachvolleyball": "beach volleyball court", "swimming": "swimming pool",
                "skateboard": "skate park", "golf": "golf course",
                "multi": "sports field", "equestrian": "riding arena"}
POWER_WORDS = {"line": ("power line", "power lines"), "minor_line": ("power line",),
               "cable": ("power line",), "tower": ("pylon", "power pole"),
               "pole": ("power pole",), "substation": ("substation",),
               "transformer": ("transformer",)}
_WETLAND = {"reedbed": ("reeds", "reed bed"), "marsh": ("marsh",), "swamp": ("swamp",),
            "bog": ("bog",), "saltmarsh": ("salt marsh",), "wet_meadow": ("wet meadow",)}
#: What a way is called beside its surface ("gravel path", "grass track").
_WAY_WORD = {"footway": "path", "path": "path", "trail": "path", "cycleway": "path",
             "track": "track", "service": "road", "unclassified": "road",
             "residential": "road"}
_SURFACE = {"gravel": ("gravel",), "fine_gravel": ("gravel",), "compacted": ("gravel",),
            "pebblestone": ("gravel",), "grass": ("grass", "grassy"),
            "dirt": ("dirt",), "earth": ("dirt",), "ground": ("dirt",), "mud": ("dirt",),
            "sand": ("sandy",), "cobblestone": ("cobbled",), "sett": ("cobbled",),
            "unpaved": ("unpaved",)}
#: Highways people drive on (their one-way streets).
_ROADS = {"primary", "secondary", "tertiary", "unclassified", "residential", "living_street",
          "service"}
_EATERY = {"restaurant", "fast_food", "cafe", "pub", "bar", "ice_cream"}
_PARKING = {"multi-storey": ("parking garage", "multi-storey car park"),
            "underground": ("underground car park",), "surface": ("car park",),
            "rooftop": ("parking deck",)}


def _words(value: str) -> str:
    return value.replace("_", " ").strip()


def _values(value: str) -> list[str]:
    return [v.strip() for v in str(value).split(";") if v.strip() and v.strip() != "no"]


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
    for key in settings.TAG_KEYS:
        if key == "power":  # its bare values ("line", "tower") are read below
            continue
        for value in _values(tags.get(key, "")):
            add(key if value == "yes" else _words(value), "class")
            for word in _EVERYDAY.get((key, value), ()):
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
            if denomination in _DENOMINATION:
                add(_DENOMINATION[denomination], "detail")
        for religion in _values(tags.get("religion", "")):
            if religion in _RELIGION:
                add(_RELIGION[religion], "detail")
    if amenity in _EATERY:
        kind = "restaurant" if amenity == "restaurant" else _words(amenity)
        for cuisine in _values(tags.get("cuisine", "")):
            add(f"{_words(cuisine)} {kind}", "detail")
            add(_words(cuisine), "detail")
    for sport in _values(tags.get("sport", "")):
        add(_SPORT_PLACE.get(sport, f"{_words(sport)} field"), "detail")
        add(_words(sport), "detail")
    # Power lines and pylons: people say "power line" and "pylon", never "line" or
    # "tower" alone (a "tram line", a "church tower" would match those).
    for value in _values(tags.get("power", "")):
        if value in POWER_WORDS:
            for word in POWER_WORDS[value]:
                add(word, "detail")
        elif value != "yes":
            add(_words(value), "class")
    for value in _values(tags.get("wetland", "")):
        for word in _WETLAND.get(value, ()):
            add(word, "detail")
    # The surface people see and name: "a gravel path", "a grassy track".
    way = _WAY_WORD.get(tags.get("highway", ""))
    for surface in _values(tags.get("surface", "")) if way else ():
        for word in _SURFACE.get(surface, ()):
            add(f"{word} {way}", "detail")
    # A footway or path signed for bicycles is what people call a cycle path.
    if tags.get("highway") in ("footway", "path") and "designated" in (
            tags.get("bicycle"), tags.get("cycleway")):
        add("cycle path", "detail")
        add("bike path", "detail")
    # A road with a lane painted for bicycles: "the main road and its bike lane".
    if tags.get("highway") and "lane" in (tags.get("cycleway"), tags.get("cycleway:right"),
                                          tags.get("cycleway:left"), tags.get("cycleway:both")):
        add("bike lane", "detail")
        add("cycle lane", "detail")
    # A one-way road is what people call a one-way street.
    if tags.get("highway") in _ROADS and tags.get("oneway") in ("yes", "-1"):
        add("one-way street", "detail")
    # A service way that is an alley is a lane to the people who walk it.
    if tags.get("highway") == "service" and tags.get("service") == "alley":
        add("alley", "detail")
        add("lane", "detail")
    if amenity == "parking" and tags.get("parking") in _PARKING:
        for word in _PARKING[tags["parking"]]:
            add(word, "detail")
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
