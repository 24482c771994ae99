"""Label similarity against one city's labels, with the caches a query session keeps.

``sim(text_labels, map_labels)`` is the ``(n, m)`` matrix every structured method reads:
the semantic cosine of the label vectors joined with the gated lexical score
(:func:`gotpr.labels.lexical.combine_similarity`). Against the city's own labels (the
list the retriever passes on every query) the map side is embedded and normalised once
and each text label's lexical row is kept, since every query compares against the same
map labels.
"""

from __future__ import annotations

import re
from functools import lru_cache

import numpy as np

from gotpr.labels.kindwords import HEAD_FIRST, HEAD_LAST, name_kind
from gotpr.labels.lexical import combine_similarity, lexical_similarity_normalized
from gotpr.labels.lexicon import TermLexicon
from gotpr.labels.normalize import normalize_label
from gotpr.labels.streetnames import (
    CORE_SIMILARITY,
    KIND_OF_TYPE,
    MIN_CORE_CHARS,
    OTHER_TYPE_SIMILARITY,
    PARTICLES,
    TYPE_WORDS,
    compound_type,
    core,
    plain_core,
    street_parts,
    type_word,
    without_tail,
    written_as_name,
)
from gotpr.labels.vectors import LabelVectors

#: A text label ending so ("the police building", "the school building") names the
#: building a kind is housed in: it is matched as that kind too (where its last word
#: agrees: "river police" is police), besides as a building.
HOUSING_TAIL = " building"

#: Words that say what a street is like or which one, never its name ("side st", "quiet
#: rd", "another street"); with the city's kind words they make a street said in lowercase
#: a kind. A near-miss spelling of one ("anothr", "residntial") counts as it.
STREET_DESCRIPTORS = frozenset({
    "main", "side", "back", "quiet", "busy", "little", "small", "big", "bigger", "large",
    "narrow", "wide", "long", "short", "steep", "another", "other", "next", "same", "first",
    "second", "third", "last", "residential", "private", "dead", "end", "one", "way", "two",
    "lane", "gravel", "dirt", "paved", "cobbled", "shopping", "pedestrian", "service", "old",
    "new", "this", "that", "the", "a", "an", "my", "our", "parallel", "cross", "nearby",
    "local", "tiny", "major", "minor", "access", "slip", "quite", "zone", "more", "some",
})
#: Shortest one-word label (characters) kept from naming other objects by a substring.
MIN_WORD_CHARS = 5

#: A map name with a part in brackets ("Centre d'Interpretació de l'Aigua (CIAM)") is
#: also known by that part and by the rest, each spelt alone; parts shorter than this
#: (characters, spaces excluded) say too little ("(E)", "(B)").
MIN_ALIAS_CHARS = 3
_BRACKETS = re.compile(r"\(([^()]*)\)")


def bracket_aliases(label: str) -> list[str]:
    """The normalised names a map label with a part in brackets also goes by: each part
    in brackets and the label without them ("Centre ... (CIAM)" -> "ciam", "centre
    ..."); none for a label without brackets."""
    inner = _BRACKETS.findall(label)
    if not inner:
        return []
    parts = [*inner, _BRACKETS.sub(" ", label)]
    out = []
    for part in parts:
        norm = normalize_label(part)
        if len(norm.replace(" ", "")) >= MIN_ALIAS_CHARS and norm not in out:
            out.append(norm)
    return out

#: Most names holding a said name's words for "X kind" to be spelt as X.
COMMON_NAME_NAMES = 3

#: The spelling score of a map name against a one-word text label that is one of its
#: whole words ("Landesspital" of Liechtensteinisches Landesspital), where few names
#: (:data:`COMMON_NAME_NAMES`) hold that word and it is no kind or English word: people
#: say a name's telling part. The substring ratio's coverage penalty leaves a long name
#: under the gate; 0 turns it off.
NAME_PART_SIMILARITY = 0.9

#: Fewest letters a kind's word must add to a text word inside it for the text word to be
#: only a part of that kind ("ground" of "playground", "station" of "substation"), not a
#: spelling of it ("houses" of "house").
COMPOUND_EXTRA_CHARS = 3

#: A descriptor's near-miss from this character ratio on.
DESCRIPTOR_RATIO = 0.8

#: Shortest core (characters) that names a street as the last words of its map name.
SURNAME_CHARS = 4

#: Words of what a kind is for, by the vehicle they name: a "car park" is no "bicycle
#: parking" and a "bus stop" no "tram stop", however alike the sentence model finds them
#: (both are parking, both are stops).
VEHICLE_WORDS = {
    "car": "car", "cars": "car", "auto": "car", "automobile": "car",
    "bicycle": "bicycle", "bicycles": "bicycle", "bike": "bicycle", "bikes": "bicycle",
    "cycle": "bicycle", "cycling": "bicycle",
    "motorcycle": "motorcycle", "motorcycles": "motorcycle", "motorbike": "motorcycle",
    "motorbikes": "motorcycle", "moped": "motorcycle",
    "bus": "bus", "buses": "bus", "coach": "bus",
    "tram": "tram", "trams": "tram", "streetcar": "tram",
    "train": "train", "trains": "train",
    "taxi": "taxi", "cab": "taxi",
    "truck": "truck", "trucks": "truck", "lorry": "truck",
    "boat": "boat", "boats": "boat", "ferry": "boat",
}


def vehicles(norm_label: str) -> frozenset[str]:
    """The vehicles a normalised label names (:data:`VEHICLE_WORDS`)."""
    return frozenset(VEHICLE_WORDS[w] for w in norm_label.split() if w in VEHICLE_WORDS)


def other_vehicles(text_norm: list[str], map_norm: list[str],
                   map_vehicles: dict[str, np.ndarray] | None = None) -> np.ndarray:
    """``(n, m)`` bool: the text label names a vehicle, the map label names others only.

    Such a pair is never a match ("car park" against "bike rack"): the text says which
    vehicle, the map says it is for another one. ``map_vehicles`` (from
    :func:`vehicle_columns` of ``map_norm``) saves reading the map labels again.
    """
    out = np.zeros((len(text_norm), len(map_norm)), bool)
    text_v = [vehicles(t) for t in text_norm]
    if not any(text_v):
        return out
    by_vehicle = vehicle_columns(map_norm) if map_vehicles is None else map_vehicles
    if not by_vehicle:
        return out
    named = np.logical_or.reduce(list(by_vehicle.values()))
    for i, tv in enumerate(text_v):
        if tv:
            same = [by_vehicle[v] for v in tv if v in by_vehicle]
            out[i] = named & ~np.logical_or.reduce(same) if same else named
    return out


def vehicle_columns(map_norm: list[str]) -> dict[str, np.ndarray]:
    """Per vehicle, which normalised map labels name it (bool over ``map_norm``)."""
    out: dict[str, np.ndarray] = {}
    for j, m in enumerate(map_norm):
        for v in vehicles(m):
            out.setdefault(v, np.zeros(len(map_norm), bool))[j] = True
    return out


@lru_cache(maxsize=65536)
def said_kind(norm_label: str) -> str | None:
    """The English kind a normalised map label says by a kind word of the map's languages
    (:func:`gotpr.labels.kindwords.name_kind`), knowing nothing of the city's kinds."""
    return name_kind(norm_label)


def said_kind_columns(map_norm: list[str], words: dict[int, frozenset[str]] | None = None
                      ) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """The map labels that say a kind (:func:`said_kind`): their columns, the index of
    the kind each says and the kinds. ``words`` gives some labels (by column) the city's
    English kind words that make a name say its kind in English already (see
    :func:`~gotpr.labels.kindwords.name_kind`): those labels are read so, the rest by
    :func:`said_kind`."""
    kinds: dict[str, int] = {}
    cols, of = [], []
    for c, norm in enumerate(map_norm):
        english = None if words is None else words.get(c)
        kind = said_kind(norm) if english is None else name_kind(norm, english)
        if kind is not None:
            cols.append(c)
            of.append(kinds.setdefault(kind, len(kinds)))
    return np.asarray(cols, np.int64), np.asarray(of, np.int64), list(kinds)


def _foreign_kind(label: str) -> str | None:
    """The English kind of a text label that is one lower-case kind word of the map's
    languages ("apotheke", "kirche", "bahnhof"), else None. Capitalised, the word may be
    a name of its own ("Rathaus" a bus stop's), left to the names."""
    if not label.islower() or " " in label.strip():
        return None
    norm = normalize_label(label)
    return HEAD_LAST.get(norm) or HEAD_FIRST.get(norm)


class Similarity:
    """Label similarity with a per-city vector cache (only unseen labels are embedded).

    The city's own labels are embedded and normalised once, since every query
    is compared against the same distinct map labels.
    """

    #: Lexical rows kept per session (each ``len(map_labels)`` floats).
    LEX_CACHE = 2048

    def __init__(self, vectors: LabelVectors, map_labels=None):
        self.vectors = vectors
        self._lex_rows: dict[str, np.ndarray] = {}
        self.lexicon: TermLexicon | None = None
        self._forgive_cols: np.ndarray | None = None  # see forgive_names
        self._forgive_rows: dict[str, tuple | None] = {}
        self._forgive_words: list[str] = []
        self._english: frozenset[str] = frozenset()
        self._known_words: set[str] = set()
        self._semantic_mask: np.ndarray | None = None  # see names_by_name
        self._apart: dict[str, np.ndarray] = {}  # see separate_kinds
        self._short_forms: dict[str, np.ndarray] = {}  # see street_cores
        self._street_rows: dict[str, tuple | None] = {}
        self._street_cols = np.zeros(0, np.int64)
        self._street_cores: list[str] = []
        self._street_types = np.zeros(0, object)
        self._street_tails = np.zeros(0, object)
        self._map_kinds: frozenset[str] = frozenset()
        self._street_lex: dict[str, np.ndarray | None] = {}
        self._kind_cols: np.ndarray | None = None  # see streets_apart
        self._name_cols = np.zeros(0, np.int64)
        self._name_tokens: list[frozenset[str]] = []
        self._whole_name_words: frozenset[str] = frozenset()
        self._descriptors: frozenset[str] = frozenset()
        self._named_kinds: dict[str, tuple[str, str] | None] = {}
        self._in_word: dict[str, np.ndarray] = {}
        self._inside_kinds: dict[str, np.ndarray] = {}  # see _kinds_holding_inside
        self._kind_tokens: list[frozenset[str]] = []
        self._kind_words: frozenset[str] = frozenset()
        self._name_words: frozenset[str] = frozenset()
        self._street_kinds: dict[tuple[str, str], tuple[str | None, float] | None] = {}
        self._said_kind_cols = np.zeros(0, np.int64)  # see names_by_name
        self._said_kind_of = np.zeros(0, np.int64)
        self._said_kinds: list[str] = []
        self._map_ref = map_labels  # callers pass the same list object on every query
        self._alias_cols = np.zeros(0, np.int64)  # see bracket_aliases
        self._alias_norm: list[str] = []
        self._map_labels = list(map_labels) if map_labels is not None else None
        if self._map_labels is not None:
            self._map_matrix = vectors.vectors(self._map_labels)
            self._map_norm = [normalize_label(s) for s in self._map_labels]
            self._map_vehicles = vehicle_columns(self._map_norm)
            aliases = [(c, a) for c, label in enumerate(self._map_labels)
                       for a in bracket_aliases(str(label))]
            self._alias_cols = np.asarray([c for c, _ in aliases], np.int64)
            self._alias_norm = [a for _, a in aliases]
            self._said_kind_cols, self._said_kind_of, self._said_kinds = \
                self._said_columns(None)

    #: A near-miss spelling of a name counts from this character ratio on (one letter
    #: wrong, missing or doubled in a word of five or more).
    FORGIVE_RATIO = 0.8

    def forgive_names(self, columns, english: frozenset[str] = frozenset()) -> None:
        """Read a misspelt word of a text label as the one-word name it nearly spells.

        ``columns`` are the map labels (indices into this city's labels) that are
        object names. A text word of five letters or more that is no English word,
        no word of any map label, and within :attr:`FORGIVE_RATIO` of a name whose only
        telling word it nearly is ("stockman" for "Stockmann", "caldia" for "Caldea")
        makes the label about as similar to that name as its exact spelling would:
        ``0.9 + 0.1 * ratio``. Typed words are left to :func:`combine_similarity`
        otherwise. A name is rare where kind words are common, so a near-miss of it
        outweighs an exact common word in the same label ("stockman department store"
        is the store called Stockmann). A street whose own word is an English one
        (George Street) is forgiven by that word ("goerge").
        """
        if self._map_labels is None:
            return
        self._english = english
        known: set[str] = set()
        for norm in self._map_norm:
            known.update(norm.split())
        self._known_words = known
        one_word, cols = [], []
        for c in columns:
            norm = self._map_norm[int(c)]
            words = [w for w in norm.split()
                     if len(w) >= 5 and w.isalpha() and w not in english]
            own = core(norm)
            if not words and own is not None and len(own) >= 5 and own.isalpha():
                words = [own]  # a street named by an English word: "goerge" for George St
            if len(words) == 1:
                one_word.append(words[0])
                cols.append(int(c))
        self._forgive_words = one_word
        self._forgive_cols = np.asarray(cols, np.int64)
        self._forgive_rows = {}

    def _forgive_ratio(self, probes: list[str]) -> np.ndarray:
        """Per forgivable name word, the best character ratio of ``probes`` to it (0 under
        :attr:`FORGIVE_RATIO`). Two one-word street names of one type word ("rosengasse",
        "rabengasse") are compared by their cores: the shared "gasse" is no letter of
        the name's own, and one of another type word is left to :meth:`street_cores`."""
        from rapidfuzz import fuzz, process

        cutoff = 100 * self.FORGIVE_RATIO
        ratio = process.cdist(probes, self._forgive_words, scorer=fuzz.ratio,
                              score_cutoff=cutoff, dtype=np.float32)
        types = [compound_type(w) for w in self._forgive_words]
        for i, probe in enumerate(probes):
            kind = compound_type(probe)
            if kind is None:
                continue
            for j, word in enumerate(self._forgive_words):
                if types[j] is not None:
                    ratio[i, j] = 0.0 if types[j] != kind else fuzz.ratio(
                        probe[: -len(kind)], word[: -len(types[j])], score_cutoff=cutoff)
        return ratio.max(axis=0) / 100.0

    def _forgiven(self, text_norm: list[str]) -> np.ndarray | None:
        cols = self._forgive_cols
        if cols is None or not len(cols):
            return None
        missing = [t for t in dict.fromkeys(text_norm) if t not in self._forgive_rows]
        for t in missing:
            probes = [w for w in t.split() if len(w) >= 5 and w.isalpha()
                      and w not in self._english and w not in self._known_words]
            row = None
            if probes:
                ratio = self._forgive_ratio(probes)
                hit = ratio > 0
                if hit.any():
                    row = (cols[hit], 0.9 + 0.1 * ratio[hit])
            self._forgive_rows[t] = row
        if not any(self._forgive_rows[t] is not None for t in text_norm):
            return None
        out = np.zeros((len(text_norm), len(self._map_norm)), np.float32)
        for i, t in enumerate(text_norm):
            row = self._forgive_rows[t]
            if row is not None:
                out[i, row[0]] = row[1]
        return out

    def street_cores(self, columns) -> None:
        """Compare street names by their own words (``columns``: the map labels that are
        object names).

        A street name written without its type word or compass tail ("george",
        "wellesley street") matches the map's name at
        :data:`~gotpr.labels.streetnames.CORE_SIMILARITY`. A text label that names a
        street by its core and a type word ("Bay Street", "kaiserstr", "Judengasse")
        is spelt against every map street by the cores only
        (:func:`~gotpr.labels.streetnames.street_parts`): the type word two names share
        says nothing of which street ("Bay Street" and "King Street", "Göglstraße" and
        "Herzogstraße"); one written with another type word ("george place", "Burgstraße"
        for the map's Burggasse) scores ``OTHER_TYPE_SIMILARITY`` times its cores' score,
        unless the map has a street of that core and type as well (then it is that one).

        A core that is one of the city's kind words ("park" of Park Street, "church" of
        Church Street) is left out of the short forms: the text's "park" is a park; a
        text label that is a kind of the city ("main road") is no street name.
        """
        if self._map_labels is None:
            return
        names = {int(c) for c in columns}
        kinds = {n for i, n in enumerate(self._map_norm) if i not in names}
        short: dict[str, list[int]] = {}
        street_cols, street_cores, street_types, street_tails = [], [], [], []
        for c in sorted(names):
            norm = self._map_norm[c]
            tail, own = without_tail(norm), core(norm)
            if tail is not None:
                short.setdefault(tail, []).append(c)
            if own is not None and own not in kinds:
                short.setdefault(own, []).append(c)
            parts = street_parts(norm)
            if parts is not None:
                street_cols.append(c)
                street_cores.append(parts[0])
                street_types.append(parts[1])
                street_tails.append(parts[2])
        self._short_forms = {k: np.asarray(v, np.int64) for k, v in short.items()}
        self._street_cols = np.asarray(street_cols, np.int64)
        self._street_cores = street_cores
        self._street_types = np.asarray(street_types, object)
        self._street_tails = np.asarray(street_tails, object)
        self._map_kinds = frozenset(kinds)
        self._street_rows = {}
        self._street_lex = {}

    def _street_lexical(self, norm: str) -> np.ndarray | None:
        """The lexical scores of a text label that names a street against the map's
        streets (``self._street_cols``), by their cores (see :meth:`street_cores`);
        None when the label names no street."""
        if norm in self._street_lex:
            return self._street_lex[norm]
        parts = None if norm in self._map_kinds else street_parts(norm)
        if parts is not None and parts[0] in self._map_kinds:
            parts = None  # "road bridge" is a bridge, no street called Bridge
        row = None
        if norm in TYPE_WORDS:  # a type word alone ("carrer", "street") names no street
            row = np.zeros(len(self._street_cols), np.float32)
        elif parts is not None and len(self._street_cols):
            own, kind, tail = parts
            lex = lexical_similarity_normalized([own], self._street_cores, partial=False)[0]
            # a person's name said by its surname: "Eder Gasse" for Dr.-Josef-Maria-Eder-Gasse
            if len(own.replace(" ", "")) >= SURNAME_CHARS:
                ends = np.fromiter((c.endswith(" " + own) for c in self._street_cores), bool,
                                   len(self._street_cores))
                lex = np.where(ends, np.maximum(lex, OTHER_TYPE_SIMILARITY), lex)
            same = self._street_types == kind
            exact = bool(((lex >= 1.0) & same & (self._street_tails == tail)).any())
            other = np.float32(0.0 if exact else OTHER_TYPE_SIMILARITY) * lex
            row = np.where(same, lex, other)
            # "Wellesley St" for Wellesley Street West is a short form, "... East" another
            tails = self._street_tails
            row = np.where(tails == tail, row, np.where(
                (tails == "") | (tail == ""), np.minimum(row, CORE_SIMILARITY), 0.0))
            row = row.astype(np.float32)
        if len(self._street_lex) > self.LEX_CACHE:
            self._street_lex.clear()
        self._street_lex[norm] = row
        return row

    def _streets(self, text_norm: list[str]) -> list[tuple | None]:
        rows = []
        if len(self._street_rows) > self.LEX_CACHE:
            self._street_rows.clear()
        for t in text_norm:
            if t not in self._street_rows:
                cols = self._short_forms.get(t)
                self._street_rows[t] = (
                    None if cols is None
                    else (cols, np.full(len(cols), CORE_SIMILARITY, np.float32)))
            rows.append(self._street_rows[t])
        return rows

    #: A text label naming a street is credited by a map kind (the "street" of another
    #: named street) at this share of what its type word alone would get.
    OTHER_NAME_FACTOR = 0.5
    #: ... and a street name the city holds no word of, written as a name (a capitalised
    #: or abbreviated type word, a German compound: "Kaiserstraße" where no street is
    #: called so) at this share: the text was specific and the map cannot confirm it.
    UNCONFIRMED_NAME_FACTOR = 0.75

    def _name_mask(self, is_name) -> np.ndarray | None:
        """``is_name`` as a bool per map label, checked against them; None when there are
        no map labels or no flags."""
        if self._map_labels is None or is_name is None:
            return None
        mask = np.asarray(is_name, bool)
        if mask.shape != (len(self._map_labels),):
            raise ValueError(f"is_name has {mask.shape} entries for {len(self._map_labels)} "
                             "map labels")
        return mask

    def streets_apart(self, is_name) -> None:
        """Credit a text label that names a street ("Bay Street", "Queen St W",
        "Haid-und-Neu-Straße") by the map's kinds (``is_name``: a bool per map label,
        False for the kinds) only as its type word would be, times
        :attr:`OTHER_NAME_FACTOR`.

        A street name's cosine to the kind "street" is nearly that of the word itself, so
        every street of the city would otherwise earn most of a named street's credit and
        be shown as it. The street of that name still matches by its name (its spelling,
        a short form, a near-miss). A label names a street when it has a type word and a
        core (:func:`~gotpr.labels.streetnames.core`) that is no kind of the city and
        holds a word of some city name other than a type word ("busy road" is a kind said
        with an adjective, "anothr st" a typo), or is one word ending in a type word
        whose core is a city name's ("Judengasse", "Burgstraße" for the map's
        Burggasse); a word without its possessive "s" counts ("kings road"). A street
        name the city holds no word of is credited at :attr:`UNCONFIRMED_NAME_FACTOR`
        where it is written as a name
        (:func:`~gotpr.labels.streetnames.written_as_name`), else left a kind.
        """
        mask = self._name_mask(is_name)
        if mask is None:
            return
        self._kind_cols = np.flatnonzero(~mask)
        self._kind_words = frozenset(self._map_norm[int(c)] for c in self._kind_cols)
        self._kind_tokens = [frozenset(self._map_norm[int(c)].split()) for c in self._kind_cols]
        self._inside_kinds = {}
        self._name_cols = np.flatnonzero(mask)
        self._name_tokens = [frozenset(self._map_norm[int(c)].split()) for c in self._name_cols]
        self._whole_name_words = frozenset().union(*self._name_tokens) \
            if self._name_tokens else frozenset()
        self._descriptors = frozenset(w for k in self._kind_words for w in k.split()) \
            | STREET_DESCRIPTORS
        self._named_kinds = {}
        self._in_word = {}
        words: set[str] = set()
        for c in np.flatnonzero(mask):
            for w in self._map_norm[int(c)].split():
                words.add(w)
                parts = street_parts(w)
                if parts is not None:  # the core of "burggasse"
                    words.add(parts[0])
        # a type word or particle says nothing of which street ("ring" of "big ring road")
        self._name_words = frozenset(plain_core(w) for w in words if len(w) >= MIN_CORE_CHARS
                                     and w not in TYPE_WORDS and w not in PARTICLES)
        self._street_kinds = {}

    def _street_kind(self, norm: str, label: str) -> tuple[str | None, float] | None:
        """How the map's kinds credit a text label that names a street (see
        :meth:`streets_apart`): ``(type word, share)``, the share of the type word's
        credit, or ``(None, share)``, the share of the label's own; None for a kind."""
        key = (norm, label)
        if key in self._street_kinds:
            return self._street_kinds[key]
        own = core(norm)
        parts = street_parts(norm)
        kind = None
        if norm in self._kind_words or parts is None:
            pass
        elif own is not None and own in self._kind_words:
            pass
        elif any(w in self._name_words for w in parts[0].split()) and (
                own is not None or norm in self._name_words or parts[0] in self._name_words):
            kind = (type_word(norm), self.OTHER_NAME_FACTOR)  # one word: "judengasse"
        elif written_as_name(label) or self._name_like(parts[0]):
            kind = (None, self.UNCONFIRMED_NAME_FACTOR)  # its own kind credit, less
        if len(self._street_kinds) > self.LEX_CACHE:
            self._street_kinds.clear()
        self._street_kinds[key] = kind
        return kind

    def _name_like(self, core_words: str) -> bool:
        """Whether a street's core said in lowercase is a name ("kaiser" of "kaiser st",
        "smith" of "smith rd"): letters only, and no word of it a descriptor of a street
        or a kind word of the city, nor a near-miss of one ("anothr", "residntial")."""
        from rapidfuzz import fuzz, process

        words = core_words.split()
        if not words or not all(w.isalpha() for w in words):
            return False
        for w in words:
            if w in self._descriptors or process.extractOne(
                    w, self._descriptors, scorer=fuzz.ratio,
                    score_cutoff=100 * DESCRIPTOR_RATIO) is not None:
                return False
        return True

    def _named_kind(self, norm: str) -> tuple[str, str] | None:
        """``(name, kind)`` of a text label that says a name and a kind of the city after
        it ("giessen stream", "espa park", "parquing del fener car park"), or None. The
        name holds a word that is no English word and no kind word (so "old church",
        "little stream" are kinds) and is held by few names (the town's "krems" of
        "krems station" is a word of dozens); a type word of a street is left to the
        street rules."""
        if norm in self._named_kinds:
            return self._named_kinds[norm]
        out = None
        words = norm.split()
        if norm not in self._kind_words:
            for n in (2, 1):
                if len(words) <= n:
                    continue
                kind, name = " ".join(words[-n:]), " ".join(words[:-n])
                if kind not in self._kind_words or kind in TYPE_WORDS:
                    continue
                words_of = frozenset(name.split())
                if name not in self._kind_words and any(
                        w.isalpha() and w not in self._english and w not in self._descriptors
                        for w in words_of) and sum(
                        words_of <= toks for toks in self._name_tokens) <= COMMON_NAME_NAMES:
                    out = (name, kind)
                break
        if len(self._named_kinds) > self.LEX_CACHE:
            self._named_kinds.clear()
        self._named_kinds[norm] = out
        return out

    def names_by_name(self, is_name) -> None:
        """Match the map labels flagged in ``is_name`` (a bool per map label: object names
        that are no kind word) by their spelling only.

        The semantic cosine of a kind word against a name says nothing about the object:
        "church" is 0.7 from a restaurant called "Pastor". A name still matches its
        spelling, a near-miss of it (:meth:`forgive_names`) and a text label holding it
        ("Stockmann department store").
        """
        mask = self._name_mask(is_name)
        if mask is None:
            return
        self._semantic_mask = None if not mask.any() else (~mask).astype(np.float32)
        english = frozenset(w for c in np.flatnonzero(~mask)
                            for w in self._map_norm[int(c)].split())
        self._said_kind_cols, self._said_kind_of, self._said_kinds = self._said_columns(
            {int(c): english for c in np.flatnonzero(mask)})

    def _said_columns(self, words: dict[int, frozenset[str]] | None):
        """:func:`said_kind_columns` of the city's labels, none while
        :attr:`NAME_KIND_FACTOR` is off."""
        if self.NAME_KIND_FACTOR <= 0:
            return np.zeros(0, np.int64), np.zeros(0, np.int64), []
        return said_kind_columns(self._map_norm, words)

    #: A name that says its kind in the map's language ("Evangelische Kirche", "Bahnhof
    #: Krems"; :func:`gotpr.labels.kindwords.name_kind`) is credited as that English
    #: kind times this share: a kind said by a name alone is less sure than a tag (a bus
    #: stop called "Rathaus" is no town hall).
    NAME_KIND_FACTOR = 0.8

    #: Match a kind that holds a text word only inside a longer word of its own by
    #: meaning only (:meth:`_kinds_holding_inside`): "ground" is no spelling of
    #: "playground", "house" none of "greenhouse". On: it moves no row of the dev sets
    #: (docs/results.md, `labelgen`), and a spelling credit of 0.90 for another kind is
    #: a wrong match wherever it lands.
    KINDS_BY_INNER_WORD = True

    def separate_kinds(self, apart: dict[str, np.ndarray]) -> None:
        """Match a text label to the map labels ``apart`` lists for its spelling by meaning
        only (the sentence model's cosine), never by spelling.

        ``apart`` maps a normalised label to columns of the map labels: kinds that share
        a word with it but are another kind ("car park" and "park";
        :func:`gotpr.retrieval.kinds.kinds_apart`). A shared word between two kinds is no
        spelling variant, and the lexical score, there for names and spellings, would
        credit it as one; whether the two kinds are alike is the sentence model's call.
        Leaving out the cosine too was tried and not kept (see docs/results.md).
        """
        self._apart = dict(apart)

    def use_lexicon(self, lexicon: TermLexicon | None) -> bool:
        """Take the city's own terms' lexical rows from ``lexicon`` (computed at build time,
        stored with the cell index) if it was written for these map labels."""
        fits = (lexicon is not None and self._map_labels is not None
                and lexicon.terms == self._map_norm)
        self.lexicon = lexicon if fits else None
        return fits

    def _lexical(self, text_norm: list[str]) -> np.ndarray:
        """The lexical rows of ``text_norm`` against the city's own labels (copies)."""
        # Against the city's own terms: people reuse words ("bus stop", "street"), so
        # each normalised text label's lexical row is computed once per session.
        missing = [t for t in dict.fromkeys(text_norm) if t not in self._lex_rows]
        if missing:
            if len(self._lex_rows) + len(missing) > self.LEX_CACHE:
                self._lex_rows.clear()
            if self.lexicon is not None:
                known = {t: self.lexicon.row(t) for t in missing}
                self._lex_rows.update((t, row) for t, row in known.items() if row is not None)
                missing = [t for t in missing if known[t] is None]
            if missing:
                fresh = lexical_similarity_normalized(missing, self._map_norm)
                self._lex_rows.update(zip(missing, fresh, strict=True))
        return np.stack([self._lex_rows[t] for t in text_norm]) if text_norm else \
            np.zeros((0, len(self._map_norm)), np.float32)

    def _names_in_kind(self, lexical: np.ndarray, i: int, norm: str) -> None:
        """Spell the map's names against the name a text label says, not its whole words
        (row ``i`` of ``lexical``, in place).

        "giessen stream" names the stream Giessen: the kind word it adds is no letter of
        the name, and spelt whole it is nearer the street Giessenstrasse ("stream" /
        "strasse"). A name without the kind's word scores no higher than against the said
        name, and where the said name is a map name, no higher than that name's score
        times its own spelling against the said name (Giessenstrasse, spelt 0.88 like
        "giessen", is not as likely as Giessen); one holding the kind's word
        ("Kaisaniemi Park") keeps the whole label's score. The said name's own score
        is not lifted to its bare spelling's (tried, see docs/results.md).

        A one-word label that is a whole word of a map name ("Landesspital" of
        Liechtensteinisches Landesspital) or a kind of the city ("hospital") names no
        shorter name inside it by a substring (the bus stop "Spital")."""
        cols = self._name_cols
        named = self._named_kind(norm)
        if named is not None:
            name, kind = named
            inner = self._lexical([name])[0][cols]
            head = kind.split()[-1]
            has = np.fromiter((head in toks for toks in self._name_tokens), bool, len(cols))
            row = lexical[i, cols]
            other = np.minimum(row, inner)
            exact = inner >= 1.0
            if exact.any():  # the said name is on the map: another is at most as likely
                other = np.where(exact, row, np.minimum(other, inner * row[exact].max()))
            lexical[i, cols] = np.where(has, row, other)
        elif " " not in norm and len(norm) >= MIN_WORD_CHARS and (
                norm in self._whole_name_words or norm in self._kind_words):
            inside = self._in_word.get(norm)
            if inside is None:
                inside = np.asarray([
                    j for j, c in enumerate(cols) if norm not in self._name_tokens[j]
                    and self._map_norm[int(c)].replace(" ", "") in norm], np.int64)
                if len(self._in_word) > self.LEX_CACHE:
                    self._in_word.clear()
                self._in_word[norm] = inside
            if len(inside):
                sub = cols[inside]
                lexical[i, sub] = lexical_similarity_normalized(
                    [norm], [self._map_norm[int(c)] for c in sub], partial=False)[0]
            if norm in self._whole_name_words and norm not in self._kind_words \
                    and norm not in self._english and NAME_PART_SIMILARITY > 0:
                holding = np.fromiter((norm in toks for toks in self._name_tokens), bool,
                                      len(cols))
                # where a map name is the word itself, that name is the one meant
                if 0 < holding.sum() <= COMMON_NAME_NAMES and not (
                        lexical[i, cols] >= 1.0).any():
                    sub = cols[holding]
                    lexical[i, sub] = np.maximum(lexical[i, sub], NAME_PART_SIMILARITY)

    def _kinds_holding_inside(self, norm: str) -> np.ndarray:
        """The map's kinds (columns) that hold the one-word text label ``norm`` only inside
        a longer word of theirs, :data:`COMPOUND_EXTRA_CHARS` letters or more longer
        ("ground" in "playground", "house" in "greenhouse"), never as a word of their own;
        a plural by its singular too ("grounds").

        Such a kind is another kind, whose word merely ends or starts alike: its spelling
        is no variant of the text's, so it is matched by meaning only, as kinds that
        share a whole word are (:meth:`separate_kinds`). Names keep their substring
        match ("Sparkasse" of "Kreissparkasse")."""
        cols = self._inside_kinds.get(norm)
        if cols is not None:
            return cols
        if " " in norm or not norm or self._kind_cols is None:
            cols = np.zeros(0, np.int64)
        else:
            # the plural too: "grounds" is "ground" of "playground"
            forms = (norm, norm[:-1]) if norm.endswith("s") and len(norm) > 4 else (norm,)
            cols = np.asarray([
                int(c) for c, toks in zip(self._kind_cols, self._kind_tokens, strict=True)
                if toks.isdisjoint(forms) and any(
                    len(w) >= len(f) + COMPOUND_EXTRA_CHARS and f in w
                    for w in toks for f in forms)], np.int64)
        if len(self._inside_kinds) > self.LEX_CACHE:
            self._inside_kinds.clear()
        self._inside_kinds[norm] = cols
        return cols

    def __call__(self, text_labels, map_labels) -> np.ndarray:
        text_norm = [normalize_label(s) for s in text_labels]
        own = self._map_labels is not None and (
            map_labels is self._map_ref or list(map_labels) == self._map_labels)
        if not own:
            semantic = self.vectors.semantic_similarity(text_labels, map_labels)
            right_norm = [normalize_label(s) for s in map_labels]
            out = combine_similarity(
                semantic, lexical_similarity_normalized(text_norm, right_norm))
            out[other_vehicles(text_norm, right_norm)] = 0.0
            if self.NAME_KIND_FACTOR > 0:
                self._credit_said_kinds(out, text_labels, text_norm,
                                        *said_kind_columns(right_norm))
            return out
        # (map @ text.T).T: the same dot products, BLAS running faster with the long side
        # as rows than with a transposed view on the right.
        semantic = np.ascontiguousarray(
            (self._map_matrix @ self.vectors.vectors(text_labels).T).T)
        if self._semantic_mask is not None:
            semantic *= self._semantic_mask
        right_norm = self._map_norm
        lexical = self._lexical(text_norm)
        for i, t in enumerate(text_norm):
            cols = self._apart.get(t)
            if cols is not None:
                lexical[i, cols] = 0.0
            if self.KINDS_BY_INNER_WORD:
                lexical[i, self._kinds_holding_inside(t)] = 0.0
            if len(self._name_cols):
                self._names_in_kind(lexical, i, t)
            street = self._street_lexical(t) if len(self._street_cols) else None
            if street is not None:
                lexical[i, self._street_cols] = street
        if len(self._alias_cols) and text_norm:
            # a name in brackets spelt alone: "the CIAM" is the centre called "... (CIAM)"
            alias = lexical_similarity_normalized(text_norm, self._alias_norm)
            np.maximum.at(lexical.T, self._alias_cols, alias.T)
        out = combine_similarity(semantic, lexical)
        out[other_vehicles(text_norm, right_norm, self._map_vehicles)] = 0.0
        if self._short_forms:
            for i, row in enumerate(self._streets(text_norm)):
                if row is not None:
                    out[i, row[0]] = np.maximum(out[i, row[0]], row[1])
        if self._kind_cols is not None and len(self._kind_cols):
            kinds = [self._street_kind(t, str(label))
                     for t, label in zip(text_norm, text_labels, strict=True)]
            named = [i for i, k in enumerate(kinds) if k is not None]
            if named:
                words = list(dict.fromkeys(kinds[i][0] for i in named
                                           if kinds[i][0] is not None))
                by_word = dict(zip(words, self(words, map_labels), strict=True)) \
                    if words else {}
                cols = self._kind_cols
                for i in named:
                    word, factor = kinds[i]
                    out[i, cols] = factor * (out[i, cols] if word is None
                                             else by_word[word][cols])
        typed = [i for i, t in enumerate(text_norm) if t in KIND_OF_TYPE]
        if typed:  # "carrer" is a street, which the sentence model does not know
            kind = self([KIND_OF_TYPE[text_norm[i]] for i in typed], map_labels)
            out[typed] = np.maximum(out[typed], kind)
        foreign = [i for i, label in enumerate(text_labels) if _foreign_kind(str(label))]
        if foreign:  # "the apotheke" typed in English text is a pharmacy, tagged or named
            kind = self([_foreign_kind(str(text_labels[i])) for i in foreign], map_labels)
            out[foreign] = np.maximum(out[foreign], kind)
        housed = [i for i, t in enumerate(text_norm)
                  if t.endswith(HOUSING_TAIL) and len(t) > len(HOUSING_TAIL)]
        if housed:  # "the river police building" is also the river police
            inner = [text_norm[i][: -len(HOUSING_TAIL)] for i in housed]
            rows = self([*inner, *(t.split()[-1] for t in inner)], map_labels)
            # the phrase as its head word says it: "river police" is police, no river
            out[housed] = np.maximum(out[housed], np.minimum(rows[: len(inner)],
                                                             rows[len(inner):]))
        self._credit_said_kinds(out, text_labels, text_norm, self._said_kind_cols,
                                self._said_kind_of, self._said_kinds)
        forgiven = self._forgiven(text_norm)
        return out if forgiven is None else np.maximum(out, forgiven)

    def _credit_said_kinds(self, out: np.ndarray, text_labels, text_norm: list[str],
                           cols: np.ndarray, of: np.ndarray, kinds: list[str]) -> None:
        """Credit the map labels ``cols`` that say the kinds ``kinds[of]`` as those kinds,
        times :attr:`NAME_KIND_FACTOR` (in place; a score is only ever raised)."""
        if self.NAME_KIND_FACTOR <= 0 or not len(cols) or not len(text_norm):
            return
        said = combine_similarity(self.vectors.semantic_similarity(text_labels, kinds),
                                  lexical_similarity_normalized(text_norm, kinds))
        said[other_vehicles(text_norm, kinds)] = 0.0
        out[:, cols] = np.maximum(out[:, cols], self.NAME_KIND_FACTOR * said[:, of])
