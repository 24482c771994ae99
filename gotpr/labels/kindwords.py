"""Kind words that names carry in the map's languages ("Evangelische Kirche", "Bahnhof
Krems", "Riu Gran Valira", "Rautatieasema"): the English kind such a name says.

A map object mapped only as a building or by its name still says what it is in its
name; a text that says the kind in English ("the church") is about it. Words are
normalised as :func:`gotpr.labels.normalize.normalize_label` writes them (lowercase,
no accents, "ß" as "ss").
"""

from __future__ import annotations

from gotpr.labels.streetnames import TYPE_WORDS, compound_type, street_parts

#: Kind words of languages that put the kind first ("Riu Gran Valira", "Iglesia de Sant
#: Pere"): the first one in a name decides.
HEAD_FIRST = {
    "esglesia": "church", "iglesia": "church", "eglise": "church", "capella": "chapel",
    "capilla": "chapel", "chapelle": "chapel", "catedral": "cathedral",
    "cathedrale": "cathedral", "riu": "river", "rio": "river", "riviere": "river",
    "castell": "castle", "castillo": "castle", "chateau": "castle",
    "ajuntament": "town hall", "ayuntamiento": "town hall", "mairie": "town hall",
    "escola": "school", "escuela": "school", "ecole": "school", "biblioteca": "library",
    "bibliotheque": "library", "estacio": "station", "estacion": "station", "gare": "station",
    "piscina": "swimming pool", "piscine": "swimming pool", "pont": "bridge",
    "puente": "bridge", "museu": "museum", "musee": "museum", "cementiri": "cemetery",
    "cementerio": "cemetery", "cimetiere": "cemetery", "mercat": "market",
    "mercado": "market", "parc": "park", "parque": "park", "llac": "lake", "lago": "lake",
    "estany": "lake", "aparcament": "car park", "aparcamiento": "car park",
}

#: Kind words of languages that put the kind last (German, Finnish, Swedish: "Schloss
#: Apotheke" is a pharmacy): the last one in a name decides.
HEAD_LAST = {
    # German
    "kirche": "church", "kapelle": "chapel", "dom": "cathedral", "munster": "cathedral",
    "bahnhof": "station", "hbf": "station", "schwimmbad": "swimming pool",
    "hallenbad": "swimming pool", "freibad": "swimming pool", "strandbad": "swimming pool",
    "schloss": "castle", "burg": "castle", "rathaus": "town hall", "krankenhaus": "hospital",
    "klinikum": "hospital", "schule": "school", "gymnasium": "school",
    "friedhof": "cemetery", "bibliothek": "library", "bucherei": "library",
    "feuerwehr": "fire station", "polizei": "police", "apotheke": "pharmacy",
    "brucke": "bridge", "turm": "tower", "brunnen": "fountain", "fluss": "river",
    "teich": "pond", "weiher": "pond", "stadion": "stadium", "kloster": "monastery",
    "kino": "cinema", "markthalle": "market", "parkplatz": "car park",
    # Finnish
    "kirkko": "church", "kappeli": "chapel", "asema": "station",
    "rautatieasema": "station", "metroasema": "station", "paloasema": "fire station",
    "poliisiasema": "police", "uimahalli": "swimming pool", "maauimala": "swimming pool",
    "linna": "castle", "kirjasto": "library", "koulu": "school", "sairaala": "hospital",
    "puisto": "park", "joki": "river", "jarvi": "lake", "silta": "bridge",
    "museo": "museum", "kaupungintalo": "town hall", "hautausmaa": "cemetery",
    "tuomiokirkko": "cathedral",
    # Swedish
    "kyrka": "church", "kyrkan": "church", "bibliotek": "library", "skola": "school",
    "sjukhus": "hospital", "slott": "castle", "simhall": "swimming pool",
    "badhus": "swimming pool",
}

#: "Spital" is left out: hospitals are tagged so, and a stop called "Spital" is none.
#: Kind words also read at the end of a longer word ("Stadtkirche", "Rautatieasema"). Short
#: or loose ones are not: "burg" ends town names, Finnish "-asema", "-linna", "-koulu",
#: "-joki", "-jarvi" end shop, company, driving school and family names.
COMPOUND_WORDS = frozenset({
    "kirche", "kapelle", "bahnhof", "schwimmbad", "hallenbad", "freibad", "strandbad",
    "schloss", "rathaus", "krankenhaus", "klinikum", "schule", "friedhof",
    "bibliothek", "bucherei", "brucke", "turm", "brunnen", "teich", "weiher", "stadion",
    "kloster", "kirkko", "rautatieasema", "metroasema", "paloasema", "uimahalli",
    "kirjasto", "sairaala", "puisto", "museo", "kyrka", "kyrkan", "bibliotek", "sjukhus",
})

#: A name beginning so is a German place or address after the kind ("Am alten Bahnhof",
#: "Zur Schule"), none of it.
PLACE_PREPOSITIONS = frozenset({"am", "an", "zum", "zur", "beim", "bei", "im", "auf",
                                "hinter", "vor", "unter", "uber"})

#: Words that make a name a way or ground named after the kind ("Schloss-Stieg",
#: "Gymnasium Sportplatz").
NOT_KIND_WORDS = frozenset({"stieg", "steig", "pfad", "sportplatz", "weg", "trail"})

#: Fewest letters before a compound's kind word ("Stadt" of "Stadtkirche").
MIN_STEM = 3

#: Shortest word of the city's English kinds that makes a name say its kind in English.
MIN_KIND_WORD = 4


def _last_kind(word: str) -> str | None:
    kind = HEAD_LAST.get(word)
    if kind is not None:
        return kind
    for n in range(len(word) - MIN_STEM, 2, -1):  # the longest kind word at its end
        if word[-n:] in COMPOUND_WORDS:
            return HEAD_LAST[word[-n:]]
    return None


def name_kind(norm: str, kind_words: frozenset[str] = frozenset()) -> str | None:
    """The English kind a normalised name says by a kind word inside it, or None.

    A street name says none ("Kirchgasse", "Bahnhofstrasse", "Schlossplatz": it is
    named after the kind), nor a German place after it ("Am alten Bahnhof",
    :data:`PLACE_PREPOSITIONS`), nor a way or ground (:data:`NOT_KIND_WORDS`), nor a
    name that holds a word of ``kind_words`` (the city's English kinds' words of
    :data:`MIN_KIND_WORD` letters or more, no street type word and no kind word of these
    tables: "Wildschloss Trail", "Kaisaniemenpuisto city bike station" say their kind in
    English already). A head-first kind word ("Riu", "Iglesia") decides before a
    head-last one, the first of them; else the last head-last one ("Schloss Apotheke"
    is a pharmacy)."""
    if street_parts(norm) is not None or compound_type(norm) is not None:
        return None
    words = norm.split()
    if not words or words[0] in PLACE_PREPOSITIONS or NOT_KIND_WORDS.intersection(words):
        return None
    if any(len(w) >= MIN_KIND_WORD and w in kind_words and w not in TYPE_WORDS
           and w not in HEAD_FIRST and _last_kind(w) is None for w in words):
        return None  # the "street" of "St. Veit" is a saint's
    for word in words:
        if word in HEAD_FIRST:
            return HEAD_FIRST[word]
    for word in reversed(words):
        kind = _last_kind(word)
        if kind is not None:
            return kind
    return None
