"""The type words of a tag: by key and value, by value, by key.

Private to :mod:`gotpr.text.describe.lexicon` (which re-exports its public names):
:func:`everyday_words` looks a tag up in :data:`KEY_VALUE_WORDS` first, because one value
reads differently under different keys, then in :data:`VALUE_WORDS`, then by key.
"""

from __future__ import annotations

from gotpr.text.describe.lexicon._outdoors import OUTDOOR_WORDS
from gotpr.text.describe.lexicon._places import PLACE_WORDS
from gotpr.text.describe.lexicon._services import SERVICE_WORDS

#: Words for a value whatever its key. The first form is the most common one.
VALUE_WORDS: dict[str, tuple[str, ...]] = {**SERVICE_WORDS, **PLACE_WORDS, **OUTDOOR_WORDS}

#: Words that depend on the key as well as the value.
KEY_VALUE_WORDS: dict[tuple[str, str], tuple[str, ...]] = {
    ("highway", "residential"): ("street", "road", "side street", "residential street"),
    ("landuse", "residential"): ("houses", "residential area", "housing estate"),
    ("building", "residential"): ("residential building", "block of flats", "houses"),
    ("building", "service"): ("utility building", "service building"),
    ("building", "commercial"): ("commercial building", "office block"),
    ("building", "retail"): ("shop building", "row of shops", "shops"),
    ("building", "industrial"): ("factory", "industrial building", "warehouse"),
    ("building", "office"): ("office building", "office block"),
    ("building", "school"): ("school", "school building"),
    ("building", "university"): ("university building", "lecture hall"),
    ("building", "college"): ("college building",),
    ("building", "kindergarten"): ("nursery", "kindergarten"),
    ("building", "hospital"): ("hospital", "hospital building"),
    ("building", "hotel"): ("hotel",),
    ("building", "parking"): ("parking garage", "multi-storey car park"),
    ("building", "construction"): ("building under construction", "half-built building"),
    ("building", "farm"): ("farmhouse",),
    ("building", "government"): ("government building",),
    ("building", "supermarket"): ("supermarket",),
    ("building", "kiosk"): ("kiosk",),
    ("building", "toilets"): ("toilet block", "public toilets"),
    ("building", "stadium"): ("stadium",),
    ("building", "sports_hall"): ("sports hall",),
    ("building", "tower"): ("tower",),
    ("building", "ruins"): ("ruined building", "ruins"),
    ("building", "garage"): ("garage",),
    ("building", "train_station"): ("train station", "station building"),
    ("landuse", "grass"): ("grass", "lawn", "patch of grass", "grassy verge"),
    ("landuse", "railway"): ("railway land", "train tracks"),
    ("landuse", "garages"): ("garages", "garage yard"),
    ("landuse", "construction"): ("building site", "construction site"),
    ("landuse", "forest"): ("woods", "forest"),
    ("historic", "building"): ("historic building", "old building"),
    ("historic", "church"): ("old church",),
    ("highway", "construction"): ("roadworks", "road under construction"),
    ("highway", "platform"): ("bus platform", "bus stop"),
    ("highway", "track"): ("dirt track", "farm track", "track"),
    ("highway", "service"): ("service road", "driveway", "alley"),
    ("highway", "elevator"): ("lift", "elevator"),
    ("highway", "milestone"): ("milestone",),
    ("leisure", "track"): ("running track", "race track"),
    ("railway", "station"): ("train station", "railway station", "station"),
    ("railway", "platform"): ("train platform", "platform"),
    ("railway", "crossing"): ("railway crossing", "crossing over the tracks"),
    ("railway", "construction"): ("railway works",),
    ("railway", "stop"): ("train stop",),
    ("public_transport", "platform"): ("platform", "bus stop", "tram stop"),
    ("public_transport", "station"): ("station", "transit station"),
    ("cycleway", "lane"): ("bike lane", "cycle lane"),
    ("cycleway", "track"): ("cycle track", "bike path"),
    ("cycleway", "crossing"): ("bike crossing", "cycle crossing"),
    ("barrier", "entrance"): ("gap in the fence", "entrance"),
    ("amenity", "shelter"): ("shelter", "bus shelter"),
    ("healthcare", "pharmacy"): ("chemist", "pharmacy"),
    ("healthcare", "centre"): ("health centre", "medical centre"),
    ("healthcare", "alternative"): ("alternative medicine practice",),
    ("healthcare", "hospital"): ("hospital",),
    ("healthcare", "clinic"): ("clinic", "medical centre"),
    ("shop", "chemist"): ("drugstore", "chemist", "drug store"),
    ("shop", "kiosk"): ("kiosk", "news stand"),
    ("shop", "farm"): ("farm shop",),
    ("shop", "art"): ("art shop",),
    ("shop", "coffee"): ("coffee roaster", "coffee shop"),
    ("tourism", "apartment"): ("holiday apartment", "holiday flat"),
    ("tourism", "information"): ("information board", "tourist information"),
    ("man_made", "tower"): ("tower", "mast"),
    ("natural", "water"): ("pond", "lake", "water"),
}

#: Words for ``<key>=yes`` (labelled with the key) and for an unknown value.
_KEY_WORDS: dict[str, tuple[str, ...]] = {
    "building": ("building",),
    "amenity": ("facility",),
    "shop": ("shop", "store"),
    "tourism": ("tourist spot", "sight"),
    "leisure": ("leisure area",),
    "healthcare": ("clinic", "medical practice"),
    "office": ("office",),
    "historic": ("historic site", "old monument"),
    "railway": ("railway", "train tracks"),
    "public_transport": ("stop", "transit stop"),
    "man_made": ("structure",),
    "landuse": ("area",),
    "natural": ("natural area",),
    "highway": ("road",),
    "waterway": ("stream", "waterway"),
    "barrier": ("barrier",),
    "cycleway": ("bike lane", "cycle path"),
}

#: How an unknown value of a key is read: ``shop=hats`` -> "hats shop".
_KEY_FORMATS: dict[str, str] = {
    "shop": "{} shop",
    "office": "{} office",
    "building": "{} building",
    "healthcare": "{} practice",
}


def everyday_words(
    tag_key: str | None, tag_value: str | None, label: str | None = None
) -> tuple[str, ...]:
    """Everyday forms of a map feature's type, most common first.

    Parameters
    ----------
    tag_key, tag_value
        The tag that gave the node its label (``amenity``, ``parking``). A
        value of ``yes`` or an empty value stands for the key alone.
    label
        The map label, used when the tag is unknown (a generic label such as
        "building" or "tree" still finds its words).

    Returns
    -------
    tuple of str
        At least one form; the plain value (underscores as spaces) when the
        lexicon has no entry.
    """
    key = (tag_key or "").strip().lower()
    # Multi-valued tags ("bar;restaurant") read as their first value, as the labels do.
    value = (tag_value or "").split(";")[0].strip().lower()
    if (key, value) in KEY_VALUE_WORDS:
        return KEY_VALUE_WORDS[(key, value)]
    if value in ("", "yes"):
        if key in _KEY_WORDS:
            return _KEY_WORDS[key]
        value = ""
    if value in VALUE_WORDS:
        return VALUE_WORDS[value]
    if label:
        as_value = label.strip().lower().replace(" ", "_")
        if as_value in VALUE_WORDS:
            return VALUE_WORDS[as_value]
    if value:
        return (_KEY_FORMATS.get(key, "{}").format(value.replace("_", " ")),)
    return ((label or key or "thing").strip(),)


