"""Kind words that names carry in the map's languages ("Evangelische Kirche", "Bahnhof
Krems", "Riu Gran Valira", "Rautatieasema"): the English kind such a name says.

A map object mapped only as a building or by its name still says what it is in its
name; a text that says the kind in English ("the church") is about it. Words are
normalised as :func:`gotpr.labels.normalize.normalize_label` writes them (lowercase,
no accents, "ß" as "ss").
"""

from __future__ import annotations

from gotpr.labels.streetnames import compound_type, street_parts

#: A word of a name that is this kind word names the kind. German, Finnish and Swedish
#: put the kind last in one word ("Stadtkirche", "Rautatieasema", "Domkyrka"): those in
#: :data:`COMPOUND_WORDS` count at a word's end too.
WHOLE_WORDS = {
    # German
    "kirche": "church", "kapelle": "chapel", "dom": "cathedral", "munster": "cathedral",
    "bahnhof": "station", "hbf": "station", "schwimmbad": "swimming pool",
    "hallenbad": "swimming pool", "freibad": "swimming pool", "strandbad": "swimming pool",
    "schloss": "castle", "burg": "castle", "rathaus": "town hall", "krankenhaus": "hospital",
    "klinikum": "hospital", "spital": "hospital", "schule": "school", "gymnasium": "school",
    "friedhof": "cemetery", "bibliothek": "library", "bucherei": "library",
    "feuerwehr": "fire station", "polizei": "police", "apotheke": "pharmacy",
    "brucke": "bridge", "turm": "tower", "brunnen": "fountain", "fluss": "river",
    "teich": "pond", "weiher": "pond", "stadion": "stadium", "kloster": "monastery",
    "kino": "cinema", "garten": "garden", "markthalle": "market",
    # Catalan, Spanish, French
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
    "estany": "lake",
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

#: Kind words also read at the end of a longer word; short or ambiguous ones ("dom",
#: "burg" of town names, "linna" and "joki" are kept: Finnish names end so) are not.
COMPOUND_WORDS = frozenset({
    "kirche", "kapelle", "bahnhof", "schwimmbad", "hallenbad", "freibad", "strandbad",
    "schloss", "rathaus", "krankenhaus", "klinikum", "spital", "schule", "friedhof",
    "bibliothek", "bucherei", "brucke", "turm", "brunnen", "teich", "weiher", "stadion",
    "kloster", "kirkko", "kappeli", "asema", "uimahalli", "linna", "kirjasto", "koulu",
    "sairaala", "puisto", "joki", "jarvi", "silta", "museo", "kyrka", "kyrkan",
    "bibliotek", "skola", "sjukhus", "simhall",
})

#: Fewest letters before a compound's kind word ("Stadt" of "Stadtkirche").
MIN_STEM = 3


def name_kind(norm: str) -> str | None:
    """The English kind a normalised name says by a kind word inside it, or None.

    A street name says none ("Kirchgasse", "Bahnhofstrasse", "Schlossplatz": it is
    named after the kind, it is none). The first word that says a kind decides,
    longest compound word first ("Rautatieasema" is a station, "Paloasema" a fire
    station)."""
    if street_parts(norm) is not None or compound_type(norm) is not None:
        return None
    for word in norm.split():
        kind = WHOLE_WORDS.get(word)
        if kind is not None:
            return kind
        for n in range(len(word) - MIN_STEM, 2, -1):
            tail = word[-n:]
            if tail in COMPOUND_WORDS:
                return WHOLE_WORDS[tail]
    return None
