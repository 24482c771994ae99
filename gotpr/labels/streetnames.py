"""Street names as people shorten them: "on George" for George Street, "Wellesley St" for
Wellesley Street West, "Joan Martí" for Avinguda de Joan Martí.

A street's name is its own words (the *core*) and a type word ("Street", "Crescent",
"Carrer", "Platz"), sometimes a compass tail ("West"). People drop the type and the
tail, or write another type than the map's; the lexical score of a name's word against
the whole name ("bay" against "bay street") falls under the gate, since one word inside
a longer name is no evidence in general. For a street it is, so the forms here are
compared exactly (:meth:`gotpr.labels.similarity.Similarity.street_cores`). Labels are
normalised ones (:func:`gotpr.labels.normalize.normalize_label`).
"""

from __future__ import annotations

from gotpr.labels.normalize import normalize_label

#: Type words that end a street name (normalised: "St" is already "street").
TRAILING_TYPES = frozenset({
    "street", "road", "avenue", "lane", "place", "crescent", "drive", "boulevard", "way",
    "terrace", "parade", "highway", "court", "square", "circuit", "esplanade", "close",
    "grove", "row", "walk", "alley", "expressway", "parkway", "circle", "gardens",
    "platz", "weg", "allee", "gasse", "ring", "ufer", "damm",
})
#: Type words that start one (Catalan, Spanish, French, Italian, Portuguese, and an
#: English word for one), and the particles that follow them ("Carrer *del* Cortals").
LEADING_TYPES = frozenset({
    "carrer", "avinguda", "av", "avda", "passeig", "placa", "calle", "avenida", "plaza",
    "paseo", "rue", "avenue", "boulevard", "place", "chemin", "via", "viale", "piazza",
    "rua", "praca", "travessera", "cami", "carretera",
    "street", "road",  # a leading type put in English: "street sant salvador"
})
PARTICLES = frozenset({"de", "del", "dels", "d", "la", "les", "el", "los", "las", "du",
                       "des", "di", "della", "do", "da"})
COMPASS_TAILS = frozenset({"west", "east", "north", "south"})
TYPE_WORDS = TRAILING_TYPES | LEADING_TYPES

#: Similarity of a street name to its shortened form ("george" to "george street"), and
#: of two names with one core but other type words ("george place" to "george street"):
#: under an exact spelling (1.0), over a word inside a longer name (about 0.86).
CORE_SIMILARITY = 0.95
OTHER_TYPE_SIMILARITY = 0.9
#: Shortest core kept (characters, spaces excluded): "A" or "K" of "A Street" say nothing.
MIN_CORE_CHARS = 3


def without_tail(norm: str) -> str | None:
    """``norm`` without its compass tail ("wellesley street west" -> "wellesley street"),
    or None when it has none."""
    words = norm.split()
    if len(words) > 2 and words[-1] in COMPASS_TAILS and words[-2] in TRAILING_TYPES:
        return " ".join(words[:-1])
    return None


#: The English kind of a type word the sentence model may not know ("carrer" is no
#: street to it); other type words stand for themselves.
KIND_OF_TYPE = {
    "carrer": "street", "calle": "street", "rue": "street", "via": "street",
    "rua": "street", "travessera": "street", "cami": "path", "chemin": "path",
    "carretera": "road", "avinguda": "avenue", "av": "avenue", "avda": "avenue",
    "avenida": "avenue", "viale": "avenue", "allee": "avenue", "passeig": "promenade",
    "paseo": "promenade", "placa": "square", "plaza": "square", "piazza": "square",
    "praca": "square", "platz": "square", "weg": "path", "gasse": "lane",
    "ring": "road", "ufer": "embankment", "damm": "embankment", "stiege": "steps",
}


#: Type words German writes as the end of one word ("Judengasse", "Pfarrplatz"); the
#: normaliser splits "-straße" off itself.
COMPOUND_TYPES = ("gasse", "platz", "weg", "allee", "ring", "damm", "ufer", "stiege")


def compound_type(norm: str) -> str | None:
    """The type word ending a one-word German street name ("gasse" of "judengasse"),
    or None."""
    if " " in norm:
        return None
    for word in COMPOUND_TYPES:
        if norm.endswith(word) and len(norm) - len(word) >= MIN_CORE_CHARS:
            return word
    return None


def type_word(norm: str) -> str | None:
    """The kind a street name's type word says ("street" of "queen street west" and of
    "carrer del cortals", "lane" of "judengasse"), or None when it has no type word
    (:func:`core`, :func:`compound_type`)."""
    if core(norm) is None:
        word = compound_type(norm)
    else:
        words = (without_tail(norm) or norm).split()
        word = words[-1] if words[-1] in TRAILING_TYPES else words[0]
    return None if word is None else KIND_OF_TYPE.get(word, word)


def street_parts(norm: str) -> tuple[str, str, str] | None:
    """``(core, kind of its type word, compass tail)`` of a street name, or None when
    ``norm`` is none: ("gogl", "street", "") of "gogl street", ("juden", "lane", "") of
    "judengasse", ("cortals", "street", "") of "carrer del cortals", ("queen", "street",
    "west") of "queen street west". The core is :func:`plain_core`'s."""
    own = core(norm)
    if own is not None:
        tail = norm.rsplit(" ", 1)[1] if without_tail(norm) is not None else ""
        return plain_core(own), type_word(norm), tail
    word = compound_type(norm)
    if word is None:
        return None
    return plain_core(norm[: -len(word)]), KIND_OF_TYPE.get(word, word), ""


def plain_core(core_words: str) -> str:
    """A street's core with the possessive's "s" of each word dropped, as people write it
    without the apostrophe ("kings" of "kings road" for King's Road, "georges" of "St
    Georges Terrace"): the normaliser drops "'s", not a bare "s"."""
    return " ".join(w[:-1] if len(w) > 3 and w.endswith("s") and not w.endswith("ss")
                    else w for w in core_words.split())


def core(norm: str) -> str | None:
    """The street's own words, or None when ``norm`` has no type word to drop (or only
    a too short core would be left)."""
    words = (without_tail(norm) or norm).split()
    stripped = False
    if len(words) > 1 and words[-1] in TRAILING_TYPES:
        words = words[:-1]
        stripped = True
    elif len(words) > 1 and words[0] in LEADING_TYPES:
        words = words[1:]
        while len(words) > 1 and words[0] in PARTICLES:
            words = words[1:]
        stripped = True
    if not stripped or len("".join(words)) < MIN_CORE_CHARS:
        return None
    return " ".join(words)


def written_as_name(label: str) -> bool:
    """Whether a raw text label writes a street's type word as a name's: capitalised
    ("Bay Street", "Queen St W", "Carrer de la Unió") or as the end of one German word
    ("Kaiserstraße", "kaiserstr", "Judengasse"). "side street" and "anothr st" are kinds
    said with a word before them."""
    for word in label.split():
        norm = normalize_label(word)
        if compound_type(norm) is not None or (
                " " in norm and norm.split()[-1] == "street"):  # "-straße" split off
            return True
        if word[:1].isupper() and norm in TYPE_WORDS:
            return True
    return False
