"""How a type word agrees in a sentence: plural, mass or singular.

Private to :mod:`gotpr.text.describe.lexicon` (which re-exports
:func:`grammatical_number`).
"""

from __future__ import annotations

#: Forms that take plural agreement ("the houses are north of ...").
_PLURAL_FORMS: frozenset[str] = frozenset(
    {
        "houses", "traffic signals", "greenhouse horticulture", "flats", "shops", "fields",
        "stands", "bleachers", "stables", "docks",
        "apartments", "terraced houses", "row houses", "garages", "lock-up garages",
        "allotments", "garden plots", "playing fields", "greenhouses", "woods", "trees",
        "row of trees", "bushes", "shrubs", "flowers", "rocks", "loose rocks", "pebbles",
        "railings", "bollards", "steps", "stairs", "traffic lights", "stoplights",
        "public toilets", "toilets", "recycling bins", "rental bikes", "luggage lockers",
        "train tracks", "railway tracks", "tram tracks", "streetcar tracks", "old tracks",
        "abandoned tracks", "points", "ruins", "city walls", "student halls",
        "council offices", "roadworks", "railway works", "sewage works", "motorway services",
        "movies", "sports fields", "shared bike lanes",
    }
)

#: Forms that read without an article ("some grass", "the grass").
_MASS_FORMS: frozenset[str] = frozenset(
    {
        "grass", "scrub", "farmland", "water", "sand", "woodland", "heathland", "heath",
        "wasteland", "open land", "grassland", "bare rock", "shingle", "scree", "outdoor seating",
        "railway land", "self storage", "mini golf", "crazy golf", "parkland",
    }
)


def grammatical_number(phrase: str) -> str:
    """``"pl"``, ``"mass"`` or ``"sg"``: how a type word agrees in a sentence."""
    low = phrase.strip().lower()
    if low in _PLURAL_FORMS:
        return "pl"
    if low in _MASS_FORMS:
        return "mass"
    return "sg"
