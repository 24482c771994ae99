"""Everyday words for the map's tags: what a question may call a place, a setting or a
landmark.

Only things a person standing there can see are listed; a tag not listed here never
becomes a question, so no OSM tag name reaches the user. The nouns follow the wording of
:mod:`gotpr.scene.terms` where it has one.
"""

from __future__ import annotations

import unicodedata

#: ``(key, value)`` -> the noun for "Is there a ... within about 30 m of you?".
KIND_NOUNS: dict[tuple[str, str], str] = {
    ("amenity", "pharmacy"): "pharmacy", ("healthcare", "pharmacy"): "pharmacy",
    ("shop", "chemist"): "drugstore", ("amenity", "cafe"): "cafe",
    ("amenity", "restaurant"): "restaurant", ("amenity", "fast_food"): "fast-food place",
    ("amenity", "bar"): "bar", ("amenity", "pub"): "pub", ("amenity", "bank"): "bank",
    ("amenity", "atm"): "cash machine", ("amenity", "post_office"): "post office",
    ("amenity", "post_box"): "post box", ("highway", "bus_stop"): "bus stop",
    ("railway", "tram_stop"): "tram stop", ("railway", "station"): "train station",
    ("railway", "halt"): "train station", ("amenity", "place_of_worship"): "church",
    ("building", "church"): "church", ("building", "chapel"): "chapel",
    ("tourism", "hotel"): "hotel", ("tourism", "guest_house"): "guest house",
    ("tourism", "hostel"): "hostel", ("tourism", "museum"): "museum",
    ("tourism", "artwork"): "sculpture or artwork",
    ("tourism", "information"): "tourist map or sign",
    ("tourism", "viewpoint"): "viewpoint", ("tourism", "picnic_site"): "picnic area",
    ("shop", "supermarket"): "supermarket", ("shop", "bakery"): "bakery",
    ("shop", "hairdresser"): "hairdresser", ("shop", "kiosk"): "kiosk",
    ("shop", "clothes"): "clothes shop", ("shop", "butcher"): "butcher",
    ("shop", "florist"): "florist", ("shop", "optician"): "optician",
    ("shop", "books"): "bookshop", ("shop", "shoes"): "shoe shop",
    ("shop", "jewelry"): "jeweller", ("shop", "convenience"): "corner shop",
    ("shop", "beauty"): "beauty salon", ("shop", "mobile_phone"): "phone shop",
    ("shop", "bicycle"): "bike shop", ("shop", "car"): "car dealer",
    ("shop", "car_repair"): "car repair garage", ("shop", "gift"): "gift shop",
    ("shop", "alcohol"): "wine or liquor shop", ("shop", "wine"): "wine or liquor shop",
    ("shop", "department_store"): "department store", ("shop", "mall"): "shopping centre",
    ("shop", "travel_agency"): "travel agency", ("shop", "tobacco"): "tobacconist",
    ("shop", "electronics"): "electronics shop", ("shop", "furniture"): "furniture shop",
    ("shop", "hardware"): "hardware store", ("shop", "doityourself"): "hardware store",
    ("shop", "laundry"): "laundromat", ("shop", "dry_cleaning"): "dry cleaner",
    ("shop", "pastry"): "cake shop", ("shop", "confectionery"): "sweet shop",
    ("shop", "greengrocer"): "greengrocer", ("shop", "ice_cream"): "ice cream shop",
    ("amenity", "ice_cream"): "ice cream shop", ("amenity", "school"): "school",
    ("amenity", "kindergarten"): "kindergarten", ("amenity", "library"): "library",
    ("amenity", "theatre"): "theatre", ("amenity", "cinema"): "cinema",
    ("amenity", "police"): "police station", ("amenity", "fire_station"): "fire station",
    ("amenity", "hospital"): "hospital", ("amenity", "doctors"): "doctor's practice",
    ("healthcare", "doctor"): "doctor's practice", ("amenity", "dentist"): "dentist",
    ("healthcare", "dentist"): "dentist", ("amenity", "fuel"): "petrol station",
    ("amenity", "toilets"): "public toilet", ("amenity", "fountain"): "fountain",
    ("amenity", "drinking_water"): "drinking fountain", ("amenity", "townhall"): "town hall",
    ("amenity", "parking"): "car park", ("amenity", "bicycle_parking"): "bike rack",
    ("amenity", "bench"): "bench", ("amenity", "marketplace"): "market",
    ("amenity", "taxi"): "taxi stand", ("amenity", "bicycle_rental"): "bike rental station",
    ("amenity", "recycling"): "recycling bin", ("amenity", "shelter"): "shelter",
    ("amenity", "university"): "university building", ("amenity", "embassy"): "embassy",
    ("office", "diplomatic"): "embassy", ("amenity", "car_wash"): "car wash",
    ("amenity", "nightclub"): "nightclub", ("amenity", "community_centre"): "community centre",
    ("highway", "traffic_signals"): "traffic light", ("highway", "crossing"): "pedestrian crossing",
    ("leisure", "playground"): "playground", ("leisure", "park"): "park",
    ("leisure", "pitch"): "sports pitch", ("leisure", "sports_centre"): "sports centre",
    ("leisure", "swimming_pool"): "swimming pool", ("leisure", "fitness_centre"): "gym",
    ("leisure", "garden"): "garden", ("leisure", "marina"): "marina",
    ("leisure", "slipway"): "boat ramp", ("leisure", "picnic_table"): "picnic table",
    ("leisure", "stadium"): "stadium", ("leisure", "miniature_golf"): "mini golf course",
    ("historic", "memorial"): "memorial", ("historic", "monument"): "monument",
    ("historic", "castle"): "castle", ("historic", "wayside_cross"): "wayside cross",
    ("historic", "wayside_shrine"): "wayside shrine", ("historic", "city_gate"): "city gate",
    ("man_made", "tower"): "tower", ("landuse", "cemetery"): "cemetery",
    ("amenity", "grave_yard"): "cemetery", ("natural", "water"): "pond or lake",
    ("waterway", "river"): "river", ("waterway", "stream"): "stream",
    ("waterway", "canal"): "canal", ("highway", "steps"): "flight of steps",
    ("railway", "level_crossing"): "level crossing",
    # ways and land a person sees from where they stand, named or not
    ("highway", "primary"): "main road", ("highway", "secondary"): "main road",
    ("highway", "trunk"): "main road", ("highway", "primary_link"): "main road",
    ("highway", "secondary_link"): "main road", ("highway", "turning_circle"): "turning circle",
    ("highway", "footway"): "footpath", ("highway", "path"): "footpath",
    ("highway", "cycleway"): "bike path", ("highway", "track"): "dirt track",
    ("bridge", "yes"): "bridge", ("railway", "rail"): "railway line",
    ("railway", "tram"): "tram line", ("landuse", "forest"): "wood", ("natural", "wood"): "wood",
    ("landuse", "industrial"): "industrial area", ("landuse", "allotments"): "allotment garden",
    ("landuse", "farmland"): "field", ("landuse", "meadow"): "field",
}

#: Any other value of these keys still is "a shop" / "an office": the generic noun.
GENERIC_NOUNS: dict[str, str] = {"shop": "shop"}

#: ``(key, value)`` of an area -> "Are you ...?" when standing inside it.
AREA_SETTINGS: dict[tuple[str, str], str] = {
    ("leisure", "park"): "in a park", ("amenity", "parking"): "in a car park",
    ("leisure", "playground"): "in a playground", ("landuse", "cemetery"): "in a cemetery",
    ("amenity", "grave_yard"): "in a cemetery", ("leisure", "garden"): "in a garden",
    ("landuse", "forest"): "in a wood", ("natural", "wood"): "in a wood",
    ("leisure", "pitch"): "on a sports pitch", ("amenity", "school"): "on school grounds",
    ("amenity", "university"): "on a university campus", ("landuse", "grass"): "on a lawn",
    ("highway", "pedestrian"): "in a pedestrian zone or square",
    ("place", "square"): "in a pedestrian zone or square",
    ("amenity", "marketplace"): "in a market square", ("landuse", "farmland"): "by open fields",
    ("landuse", "meadow"): "by open fields", ("landuse", "vineyard"): "in a vineyard",
    ("amenity", "hospital"): "on hospital grounds",
    ("landuse", "industrial"): "in an industrial area",
    ("landuse", "allotments"): "in allotment gardens",
}

#: ``(key, value)`` of a line -> "Are you ...?" when standing on it.
LINE_SETTINGS: dict[tuple[str, str], str] = {
    ("highway", "footway"): "on a footpath", ("highway", "path"): "on a footpath",
    ("highway", "cycleway"): "on a bike path", ("highway", "pedestrian"): "on a pedestrian street",
    ("highway", "steps"): "on a flight of steps", ("highway", "track"): "on a dirt track",
    ("highway", "primary"): "on a main road", ("highway", "secondary"): "on a main road",
    ("highway", "trunk"): "on a main road", ("railway", "tram"): "on a street with tram tracks",
    ("bridge", "yes"): "on a bridge",
}

#: Streets and ways with a name: "Are you on a <word> called X?".
STREET_WORDS: dict[str, str] = {
    "residential": "street", "primary": "street", "secondary": "street", "tertiary": "street",
    "unclassified": "street", "living_street": "street", "trunk": "road", "service": "lane",
    "pedestrian": "pedestrian street", "footway": "path", "path": "path", "cycleway": "bike path",
    "steps": "flight of steps", "track": "track",
}

#: Big things seen from afar, for "Is the ... to your north?": (key, value) -> noun.
LANDMARKS: dict[tuple[str, str], str] = {
    ("amenity", "place_of_worship"): "church", ("building", "church"): "church",
    ("building", "cathedral"): "cathedral", ("historic", "castle"): "castle",
    ("man_made", "tower"): "tower", ("amenity", "townhall"): "town hall",
    ("railway", "station"): "train station", ("tourism", "museum"): "museum",
    ("amenity", "hospital"): "hospital", ("waterway", "river"): "river",
    ("amenity", "theatre"): "theatre", ("amenity", "university"): "university",
    ("leisure", "stadium"): "stadium", ("leisure", "park"): "park",
    ("natural", "water"): "lake", ("tourism", "hotel"): "hotel",
    ("shop", "department_store"): "department store", ("shop", "mall"): "shopping centre",
}

#: Kinds of thing a person sees the direction of from a short way off, for "Is there a
#: main road to your north, within about 80 m?": (key, value) -> noun.
TOWARD_KINDS: dict[tuple[str, str], str] = {
    ("highway", "primary"): "main road", ("highway", "secondary"): "main road",
    ("highway", "trunk"): "main road", ("railway", "rail"): "railway line",
    ("waterway", "river"): "river", ("waterway", "stream"): "stream",
    ("waterway", "canal"): "canal", ("natural", "water"): "pond or lake",
    ("leisure", "park"): "park", ("landuse", "forest"): "wood", ("natural", "wood"): "wood",
    ("leisure", "pitch"): "sports pitch", ("amenity", "parking"): "car park",
}

_RELIGION_NOUN = {"muslim": "mosque", "jewish": "synagogue", "buddhist": "temple",
                  "hindu": "temple"}


def fold(text: str) -> str:
    """``text`` in lower case without accents ("Café" is "cafe"), for comparing words."""
    decomposed = unicodedata.normalize("NFKD", text.lower())
    return "".join(ch for ch in decomposed if not unicodedata.combining(ch))


def article(noun: str) -> str:
    """``a`` or ``an`` for ``noun`` (by its first letter; good enough for these nouns)."""
    n = noun.lower()
    if n.startswith(("uni", "use", "eu", "one")):  # a university, a one-way street
        return "a"
    return "an" if n[:1] in "aeiou" else "a"


def _fix_religion(noun: str, tags: dict) -> str:
    if noun == "church" and tags.get("amenity") == "place_of_worship":
        return _RELIGION_NOUN.get(tags.get("religion", ""), noun)
    return noun


def kind_nouns(tags: dict) -> list[str]:
    """Every noun of :data:`KIND_NOUNS` (and :data:`GENERIC_NOUNS`) the tags support."""
    out = []
    for key, value in tags.items():
        noun = KIND_NOUNS.get((key, value))
        if noun is not None:
            noun = _fix_religion(noun, tags)
            if noun not in out:
                out.append(noun)
    for key, noun in GENERIC_NOUNS.items():
        if tags.get(key) not in (None, "", "no") and noun not in out:
            out.append(noun)
    return out


def area_setting(tags: dict) -> str | None:
    for key, value in tags.items():
        phrase = AREA_SETTINGS.get((key, value))
        if phrase is not None:
            return phrase
    return None


def line_settings(tags: dict) -> list[str]:
    out = []
    for key, value in tags.items():
        phrase = LINE_SETTINGS.get((key, value))
        if phrase is not None and phrase not in out:
            out.append(phrase)
    return out


def street_word(tags: dict) -> str | None:
    return STREET_WORDS.get(tags.get("highway", "")) if tags.get("name") else None


def toward_kinds(tags: dict) -> list[str]:
    """Every noun of :data:`TOWARD_KINDS` the tags support."""
    out = []
    for key, value in tags.items():
        noun = TOWARD_KINDS.get((key, value))
        if noun is not None and noun not in out:
            out.append(noun)
    return out


def landmark_noun(tags: dict) -> str | None:
    for key, value in tags.items():
        noun = LANDMARKS.get((key, value))
        if noun is not None:
            return _fix_religion(noun, tags)
    return None
