"""Text typed in a hurry, rewritten into the English the parser reads, before spaCy.

People who need to be found type on a phone: "where am i? outside a chemist nr the
corner of 2 sts, bus stop w/ shelter like 20m n, a restuarant opp me across the rd".
:func:`normalise_text` expands shorthand ("nr" -> "near", "w/" -> "with", "bldg" ->
"building"), splits numbers from their units ("20m" -> "20 m"), reads "~30 m" and
"like 20m" as "about", compass letters after a distance or before "of" as directions
("20 m n" -> "20 m north"), relation words as people type them ("rite next to",
"accross", "infront", "behind of", "2 the north"), and restores the clause breaks the
parser links within ("... of me bus stop ..." -> "... of me, bus stop ...").

Names are never rewritten unless recognised: with a :class:`NameVocabulary` of the
city's own names, a word or run of words that is one of them (spelling folded, or one
near-miss spelling of a long name word) is written as the map writes it, capitals
included, so spaCy reads it as a name whatever the typist's casing; every other word the
rules do not name is left exactly as typed. "st" is "saint" before a name and "street"
after one, decided by position. Text written with care comes through unchanged: every
rule needs a shorthand, a missing space or a missing break to act on.
"""

from __future__ import annotations

import functools
import re
import unicodedata
from collections.abc import Iterable
from dataclasses import dataclass, field

from gotpr.text.parse.words import (
    BARE_NEAR,
    COMPASS_16,
    DIRECTION_PREPS,
    DIRECTION_WORDS,
    GENERIC_NOUNS,
    HEDGES,
    NEAR_BY_FIRST,
    SIDE_WORDS,
    UNITS,
)

#: Shorthand and phone spellings with one reading whatever the context, lower case.
#: Capitalised forms ("Opp the church") are expanded too, keeping the capital; the
#: abbreviations of street words ("St", "Rd", "Ave", "Sq") are expanded only in lower
#: case: capitalised, they are part of a name ("Collins St") the matcher already reads.
_SHORTHAND: dict[str, str] = {
    # relation words
    "nr": "near", "nr.": "near", "opp": "opposite", "opp.": "opposite", "oppo": "opposite",
    "opps": "opposite", "oposite": "opposite", "opposit": "opposite", "opposte": "opposite",
    "oppsite": "opposite", "oppisite": "opposite", "oppposite": "opposite",
    "btwn": "between", "betw": "between", "betwn": "between",
    "btween": "between", "bween": "between", "betwen": "between", "inbetween": "in between",
    "rite": "right", "accross": "across", "acros": "across", "accros": "across",
    "acress": "across", "infront": "in front", "infornt": "in front",
    "frnt": "front", "behnd": "behind", "bhind": "behind", "behid": "behind",
    "besid": "beside", "outsde": "outside", "outsid": "outside", "ouside": "outside",
    "nxt": "next", "nearyb": "nearby", "aroud": "around", "arnd": "around",
    "thru": "through", "twds": "towards", "twrds": "towards",
    # compass words misspelt
    "nrth": "north", "noth": "north", "nroth": "north", "norht": "north", "nort": "north",
    "sout": "south", "souht": "south", "soth": "south", "suoth": "south",
    "esat": "east", "wset": "west", "wesst": "west",
    "nrtheast": "northeast", "nrthwest": "northwest", "sthwest": "southwest",
    "sthest": "southeast", "sthheast": "southeast",
    # distances
    "abt": "about", "approx": "about", "approx.": "about", "aprox": "about",
    "appx": "about", "apprx": "about", "aprx": "about",
    "mtr": "m", "mtrs": "m", "mts": "m", "mtres": "metres", "metrs": "metres",
    "meteres": "metres", "yds": "yards", "yd": "yards",
    # kinds and places
    "bldg": "building", "bldng": "building", "bldgs": "buildings", "govt": "government",
    "gov't": "government", "gvt": "government", "sq": "square", "pk": "park",
    "ctr": "centre", "cntr": "centre", "ave": "avenue", "av": "avenue", "rd": "road",
    "rds": "roads", "blvd": "boulevard", "bvd": "boulevard", "ln": "lane", "hwy": "highway",
    "sts": "streets", "xing": "crossing", "jct": "junction", "jnct": "junction",
    "junc": "junction", "intersxn": "intersection", "intrsctn": "intersection",
    "intersctn": "intersection", "intersec": "intersection", "intsec": "intersection",
    "isect": "intersection", "cnr": "corner", "crnr": "corner", "rndabt": "roundabout",
    "rndbt": "roundabout", "roundabt": "roundabout", "rdbt": "roundabout",
    "stn": "station", "uni": "university", "hosp": "hospital", "pkg": "parking",
    "supmkt": "supermarket", "supermkt": "supermarket", "mkt": "market",
    "apt": "apartment", "apts": "apartments", "blk": "block", "blks": "blocks",
    "ped": "pedestrian", "xroads": "crossroads",
    # the speaker
    "im": "I'm", "i": "I", "i'm": "I'm", "ive": "I've", "i've": "I've", "theres": "there's",
    "thers": "there's", "u": "you", "ur": "your", "pls": "please", "plz": "please",
    "thx": "thanks", "atm": "ATM", "atms": "ATMs", "bw": "between",
}
#: Expanded in lower case only (capitalised they are names or name parts).
_LOWER_ONLY = {"sq", "pk", "ave", "av", "rd", "rds", "blvd", "ln", "sts", "ctr", "uni",
               "im", "i", "u", "ur", "ped", "apt", "stn", "nort"}

#: Compass letters typed for directions: read as such only where a direction fits
#: (before "of"/"from", after a distance or "to the"; "sth" may be "something").
_COMPASS = {"n": "north", "s": "south", "e": "east", "w": "west", "ne": "northeast",
            "nw": "northwest", "se": "southeast", "sw": "southwest", "nth": "north",
            "sth": "south", "nthwest": "northwest", "nthe": "northeast", **COMPASS_16}
#: Compass forms unambiguous as standalone lower-case words ("ene" and "ese" are not).
_COMPASS_PAIRS = {"ne", "nw", "se", "sw", "nne", "sse", "ssw", "wsw", "wnw", "nnw"}

#: Words right before a compass word that make it a direction ("20 m n", "to the n").
_DIRECTION_CUES = (UNITS | {"the", "my", "its", "to", "towards", "just", "bit", "further",
                            "farther", "due", "directly", "slightly", "straight", "more",
                            "little", "right", "north", "south", "east", "west"})
#: Words after a compass letter that keep it a direction.
_AFTER_DIRECTION = {"of", "from", "side", "end", "part", "edge", "corner", "direction"}

_DETERMINERS = {"a", "an", "the", "some", "another", "other", "few", "couple", "good"}
#: Words that continue a clause after a direction word; any other word there starts a
#: new object ("30 m north a bakery" -> "30 m north, a bakery").
_CONTINUES = (set(SIDE_WORDS) | set(NEAR_BY_FIRST) | HEDGES | UNITS | {
    "of", "from", "and", "or", "but", "then", "too", "also", "as", "is", "are", "was",
    "were", "be", "there", "here", "it", "its", "me", "us", "you", "him", "her", "them",
    "across", "past", "towards", "toward", "to", "with", "without", "through", "into",
    "onto", "up", "down", "away", "off", "back", "along", "side", "please", "thanks",
    "again", "though", "if", "when", "where", "while", "so", "because", "since",
    "which", "that", "who", "whose", "way", "ish", "-", "nor", "than", "such",
    "facing", "looking", "heading", "going", "walking", "standing",
    "sitting", "waiting", "i", "im", "i'm", "can", "see", "could", "would", "should",
    "will", "might", "must", "do", "does", "did", "am", "has", "have", "had", "not", "no",
    "north", "south", "east", "west", "northeast", "northwest", "southeast", "southwest",
}) - _DETERMINERS
#: Words that open a clause about the speaker or an existential: a sentence break goes
#: before them when the typist left none ("... bus stop there's a cafe").
_CLAUSE_OPENERS = {"there's", "i'm"}
#: Words before a clause opener that mean it is no new clause ("where I'm standing").
_NO_BREAK_BEFORE = {"where", "when", "and", "but", "so", "because", "if", "that", "which",
                    "while", "as", "what", "think", "guess", "say", "said", "sure", "hope",
                    "like", "know", "believe"}

#: Words that are never a name, whatever a city calls its places: English function
#: words and the parser's own spatial vocabulary.
_FUNCTION_WORDS = frozenset({
    "a", "an", "the", "and", "or", "but", "of", "to", "in", "on", "at", "by", "for", "with",
    "from", "near", "next", "into", "onto", "is", "are", "was", "were", "be", "been", "am",
    "i", "me", "my", "we", "us", "our", "you", "your", "it", "its", "they", "them", "their",
    "this", "that", "these", "those", "there", "here", "where", "what", "which", "who",
    "some", "any", "all", "one", "two", "three", "few", "bit", "just", "very", "right",
    "left", "front", "back", "behind", "opposite", "across", "between", "beside", "outside",
    "inside", "along", "around", "past", "corner", "side", "end", "about", "like", "can",
    "see", "not", "no", "yes", "so", "then", "also", "too", "up", "down", "over", "under",
    "street", "road", "avenue", "square", "park", "lane", "way", "place", "building",
    "house", "houses", "shop", "church", "station", "stop", "bus", "tram", "car", "big",
    "small", "old", "new", "main", "little", "saint", "st", "north", "south", "east", "west",
})

_WORD_RE = re.compile(r"\d+(?:st|nd|rd|th)\b|\d+(?:[.,]\d+)?"
                      r"|(?i:st|nr|opp|approx|dr)\.(?=\s|$)|(?i:c/)|[^\W\d_]+(?:['\u2019][^\W\d_]+)*|\S")
_POSSESSIVE = re.compile(r"['\u2019]s\b")
_APOSTROPHES = re.compile(r"['\u2019\u2018`\u00b4]")
_NAME_WORD = re.compile(r"[^\W_]+")
_NOT_ALNUM = re.compile(r"[^0-9a-z]+")

#: Pre-token rewrites: forms the word splitter would cut apart, and glued units.
_PRE = (
    (re.compile(r"(?i)\bw/o\b"), "without"),
    (re.compile(r"(?i)\bb/w\b"), "between"),
    (re.compile(r"(?i)\bw/\s*(?=[a-z])"), "with "),
    (re.compile(r"(?<=\s)@(?=\s)"), "at"),
    (re.compile(r"(?i)\bwhere\s+am\s+i\b\s*\?*\s*"), "Where am I? "),
    (re.compile(r"~\s*(?=\d)"), "about "),
    # "a row of flagpoles": the flagpoles ("row of trees" is a thing of its own on maps)
    (re.compile(r"(?i)\b(?:(a|the)\s+)?row\s+of\s+(?!trees?\b)(?=[a-z])"),
     lambda m: "" if m.group(1) is None else ("some " if m.group(1).lower() == "a" else "the ")),
    # "kitty-corner from the bank": diagonally across the street from it
    (re.compile(r"(?i)\b(?:kitty|catty|cater)[- ]?corner(?:ed)?(?=\s+(?:from|to|of)\b)\s+\w+"),
     "diagonally across from"),
    (re.compile(r"(?i)\b(?:kitty|catty|cater)[- ]?corner(?:ed)?\b"),
     "diagonally across the street"),
    # "20ish m", "20-ish": about 20
    (re.compile(r"(?i)\b(\d+)\s*-?ish\b"), r"about \1"),
    # "a one way st": a one-way street ("one" is no count of ways)
    (re.compile(r"(?i)\bone\s+way(?=\s+(?:st|street|rd|road|lane|ln|system|traffic|"
                r"streets|roads)\b)"), "one-way"),
    # "20m", "20mtrs", "1.5km", "20-30m": number and unit apart
    (re.compile(r"(?i)\b(\d+(?:[.,]\d+)?(?:\s*-\s*\d+(?:[.,]\d+)?)?)"
                r"(m|km|ft|yds?|mtrs?|mts|metres?|meters?|mins?)\b"), r"\1 \2"),
)

#: Short forms of the words names are made of, tried when looking a name up
#: ("kulmbacher str" is "Kulmbacher Straße", "av del fener" "Avinguda del Fener").
_NAME_ABBREV = {
    "str": ("strasse",), "st": ("street", "saint", "sankt", "strasse"),
    "av": ("avinguda", "avenue", "avenida"), "ave": ("avenue", "avinguda", "avenida"),
    "c": ("carrer", "calle"), "rd": ("road",), "pl": ("platz", "place", "placa", "plaza"),
    "sq": ("square",), "dr": ("dr", "doktor", "doctor"), "mt": ("mount",), "hl": ("heilige",),
}


def fold(text: str) -> str:
    """Accent-, case- and punctuation-folded form of a name, for comparing spellings."""
    return " ".join(w for _, w in _name_words(text))


def _name_words(text: str) -> list[tuple[str, str]]:
    """``(surface, folded)`` words of a name: "Carrer de l'Aigüeta" gives carrer, de, l,
    aigueta; a possessive "'s" is dropped ("St. Mary's" gives st, mary)."""
    text = _POSSESSIVE.sub("", unicodedata.normalize("NFKC", text))
    out = []
    for m in _NAME_WORD.finditer(text):
        folded = _fold_word(m.group())
        if folded:
            out.append((m.group(), folded))
    return out


_DOUBLED = re.compile(r"(.)\1+")


def _undouble(word: str) -> str:
    """``word`` with each run of one letter made single ("parrking" -> "parking")."""
    return _DOUBLED.sub(r"\1", word)


@functools.lru_cache(maxsize=65536)
def _fold_word(word: str) -> str:
    if not word.isascii():
        from unidecode import unidecode

        word = unidecode(word)
    return _NOT_ALNUM.sub("", word.casefold())


@dataclass
class _Tok:
    text: str
    space: str  # whitespace before the token
    name: bool = False  # written as one of the city's names
    retag: bool = False  # a name typed without capitals: the parser must be told
    whole: bool = False  # a whole name of the city, not one word of one
    noun: bool = False  # a kind word of the city that spaCy may read as a verb


@dataclass
class Normalised:
    """:func:`normalise` output: the text and where the city's names lie in it."""

    text: str
    #: ``(start, end)`` character spans in ``text`` of the names found that were typed
    #: without capitals (spaCy's tags are not to be trusted there).
    names: list[tuple[int, int]]
    #: ``(start, end)`` spans of the city's plural kind words opening a phrase ("houses
    #: all around", "tram tracks nw"), which spaCy's tagger often reads as verbs.
    kinds: list[tuple[int, int]] = field(default_factory=list)


class NameVocabulary:
    """A city's names, for finding them in text typed without capitals or with typos.

    Parameters
    ----------
    names
        The names as the map writes them ("Bulevardi", "Am Schutzdamm",
        "Karl-Wilhelm-Straße").
    common
        The city's other descriptors (kind words: "bus stop", "church"): their words,
        like English function words and the parser's spatial words, are never read as
        a name on their own.
    english
        Words of English ("private", "start"): never read as a name on their own and
        never taken for a misspelt one, though a whole name may hold them ("Roter Main").
    """

    #: Longest name looked for, in words.
    MAX_WORDS = 6

    def __init__(self, names: Iterable[str], common: Iterable[str] = (),
                 english: Iterable[str] = ()):
        self.english = frozenset(english)
        common_words = set(_FUNCTION_WORDS) | set(GENERIC_NOUNS) | set(DIRECTION_WORDS)
        common_words |= set(_SHORTHAND) | set(_SHORTHAND.values()) | set(_COMPASS)
        for term in common:
            for _, w in _name_words(str(term)):
                common_words.update((w, w + "s", w + "es"))
        self.common = frozenset(common_words)
        kinds = set()
        for term in common:
            kinds.update(w for _, w in _name_words(str(term)) if len(w) >= 5 and w.isalpha())
        self._kind_list = sorted(kinds)
        #: The kind words of 4 letters or more, and the same with doubled letters single.
        self._kind_short = sorted({w for term in common for _, w in _name_words(str(term))
                                   if len(w) >= 4 and w.isalpha()})
        self._kind_single = [_undouble(w) for w in self._kind_short]
        nouns = set()
        for term in common:
            nouns.update(w for _, w in _name_words(str(term)) if len(w) >= 3 and w.isalpha())
        nouns -= set(_FUNCTION_WORDS) - _KIND_FUNCTION_WORDS
        nouns -= set(DIRECTION_WORDS) | UNITS | HEDGES | set(GENERIC_NOUNS)
        #: Plural kind words of the city ("houses", "tracks", "lines"): a phrase opened by
        #: one is about those objects, whatever the tagger makes of the word.
        self.plural_kinds = frozenset(
            {w for w in nouns if w.endswith("s") and not w.endswith(("ss", "us"))}
            | {w + ("es" if w.endswith(("s", "x", "ch", "sh")) else "s") for w in nouns})
        #: Kind words of the city that are no English word ("slipway", "bollard",
        #: "footway"): they can only be nouns, but spaCy's small model guesses at words
        #: it has not seen and reads "a boat slipway" as a noun and a verb.
        self.odd_kinds = frozenset(w for w in nouns if w not in self.english)
        self._known = self.english | self.common
        self._kind_fixed: dict[str, str | None] = {}
        self.full: dict[str, str] = {}  # folded name -> surface
        surfaces: dict[str, dict[str, int]] = {}
        for name in names:
            name = str(name).strip()
            words = _name_words(name)
            folded = [w for _, w in words]
            if not words or len(words) > self.MAX_WORDS or all(
                    w in self.common or len(w) < 3 for w in folded):
                continue
            self.full.setdefault(" ".join(folded), name)
            for surface, w in words:
                if len(w) >= 3 and w not in self.common and w not in self.english \
                        and not w.isdigit():
                    counts = surfaces.setdefault(w, {})
                    counts[surface] = counts.get(surface, 0) + 1
        #: Folded name word -> the map's commonest spelling of it.
        self.words = {w: max(c, key=c.get) for w, c in surfaces.items()}
        self._word_list = sorted(self.words)
        self._common_list = sorted(w for w in self.common if len(w) >= 4)
        self.max_words = max((len(k.split()) for k in self.full), default=0)
        self._corrected: dict[str, str | None] = {}

    def __len__(self) -> int:
        return len(self.full)

    def correct(self, words: list[str]) -> dict[str, str]:
        """The name words that near-miss spellings among ``words`` stand for.

        Words of 5 letters or more that are no common word: at most one letter added
        or dropped up to 9 letters (a ratio of 88), a little more from 10; and the name
        word must be closer than every common word ("resturant" stays a restaurant
        even where a name holds "Restaurants").
        """
        todo = [w for w in dict.fromkeys(words) if w not in self._corrected]
        todo_fuzzy = [w for w in todo if len(w) >= 5 and w.isalpha() and w not in self.common
                      and w not in self.words and w not in self.english]
        # "gutenburgstr": compared as the "-strasse" it abbreviates
        probe = [w + "asse" if w.endswith("str") else w for w in todo_fuzzy]
        for w in todo:
            self._corrected[w] = None
        if todo_fuzzy and self._word_list:
            import numpy as np
            from rapidfuzz import fuzz, process

            names = process.cdist(probe, self._word_list, scorer=fuzz.ratio,
                                  score_cutoff=80.0, dtype=np.uint8)
            common = process.cdist(probe, self._common_list, scorer=fuzz.ratio,
                                   score_cutoff=80.0, dtype=np.uint8) \
                if self._common_list else np.zeros((len(todo_fuzzy), 1), np.uint8)
            best, score = names.argmax(axis=1), names.max(axis=1)
            rival = common.max(axis=1)
            for k, w in enumerate(todo_fuzzy):
                need = 88 if len(w) < 10 else 82
                if score[k] >= need and score[k] > rival[k]:
                    self._corrected[w] = self._word_list[int(best[k])]
        return {w: self._corrected[w] for w in words if self._corrected.get(w)}

    def correct_kinds(self, words: list[str]) -> dict[str, str]:
        """The city's kind words that misspellings among ``words`` stand for.

        A word of 5 letters or more that is no English word, no name word and no kind
        word, one edit (a letter wrong, missing, added, or two swapped) from exactly
        one of the city's kind words ("brigde" -> "bridge", "trakcs" -> "tracks").
        """
        todo = [w for w in dict.fromkeys(words) if w not in self._kind_fixed]
        probe = [w for w in todo if len(w) >= 5 and w.isalpha() and w not in self.common
                 and w not in self.words and w not in self.english
                 and not self._inflected(w)]
        for w in todo:
            self._kind_fixed[w] = None
        if probe and self._kind_list:
            import numpy as np
            from rapidfuzz import process
            from rapidfuzz.distance import DamerauLevenshtein

            dist = process.cdist(probe, self._kind_list, scorer=DamerauLevenshtein.distance,
                                 score_cutoff=1, dtype=np.int32)
            # a key held down ("resturantt", "parrking"): one edit once doubled letters
            # are single on both sides
            single = process.cdist([_undouble(w) for w in probe], self._kind_single,
                                   scorer=DamerauLevenshtein.distance, score_cutoff=1,
                                   dtype=np.int32)
            for k, w in enumerate(probe):
                hits, pool = np.flatnonzero(dist[k] <= 1), self._kind_list
                if not len(hits) and _undouble(w) != w:
                    # the same word once doubled letters are single ("caffe"), or one
                    # edit more in a long word ("resturantt")
                    hits, pool = np.flatnonzero(single[k] == 0), self._kind_short
                    if not len(hits) and len(w) >= 8:
                        hits = np.flatnonzero(single[k] <= 1)
                if len(hits) == 1:
                    self._kind_fixed[w] = pool[int(hits[0])]
        return {w: self._kind_fixed[w] for w in words if self._kind_fixed.get(w)}

    def _inflected(self, word: str) -> bool:
        """Whether ``word`` is an English or kind word with an ending ("fenced")."""
        known = self._known
        for suffix in ("ing", "ed", "es", "er", "ly", "s", "d", "y"):
            stem = word[:-len(suffix)]
            if word.endswith(suffix) and (stem in known or stem + "e" in known):
                return True
        return False

    def lookup(self, folded: list[str]) -> str | None:
        """The name ``folded`` (words, folded) spells, trying the short forms of name
        words ("str", "av", "c/"), or None."""
        key = " ".join(folded)
        if key in self.full:
            return self.full[key]
        options = []
        for w in folded:
            alt = [w, *_NAME_ABBREV.get(w, ())]
            if len(folded) > 1 and len(w) > 3 and w.endswith("s") and not w.endswith("ss"):
                alt.append(w[:-1])  # "st marys church": a possessive typed without "'"
            if w.endswith("str") and len(w) > 5:
                alt.append(w + "asse")  # "gutenbergstr"
            options.append(alt)
        if all(len(o) == 1 for o in options):
            return None
        import itertools

        for combo in itertools.islice(itertools.product(*options), 1, 64):
            hit = self.full.get(" ".join(combo))
            if hit is not None:
                return hit
        return None


def normalise_text(text: str, names: NameVocabulary | None = None) -> str:
    """``text`` with shorthand expanded, units spaced, breaks restored and names cased.

    Parameters
    ----------
    text
        A cleaned description (markup stripped, whitespace collapsed).
    names
        The city's names; without them no word is read as a name.

    Returns
    -------
    str
        The rewritten text; equal to ``text`` when no rule applies.
    """
    return normalise(text, names).text


def normalise(text: str, names: NameVocabulary | None = None) -> Normalised:
    """:func:`normalise_text`, with the character spans of the names it recognised."""
    work = text
    for pattern, repl in _PRE:
        work = pattern.sub(repl, work)
    toks = _tokens(work)
    if names is not None and len(names):
        _mark_names(toks, names)
    toks = _join_lists(_expand(toks))
    toks = _restore_breaks(_unwrap_asides(_fill_another(_around_me(_bare_ends(toks)))))
    if names is not None:
        _mark_plural_kinds(toks, names.plural_kinds)
        _mark_odd_kinds(toks, names.odd_kinds)
    out, spans, kinds, pos = [], [], [], 0
    for t in toks:
        out.append(t.space + t.text)
        pos += len(t.space)
        if t.retag:
            spans.append((pos, pos + len(t.text)))
        if t.noun:
            kinds.append((pos, pos + len(t.text)))
        pos += len(t.text)
    joined = "".join(out)
    lead = len(joined) - len(joined.lstrip())
    return Normalised(joined.strip(), [(a - lead, b - lead) for a, b in spans],
                      [(a - lead, b - lead) for a, b in kinds])


def _tokens(text: str) -> list[_Tok]:
    toks, end = [], 0
    for m in _WORD_RE.finditer(text):
        toks.append(_Tok(m.group(), text[end:m.start()]))
        end = m.end()
    return toks


def _mark_names(toks: list[_Tok], names: NameVocabulary) -> None:
    """Write the city's names found in ``toks`` as the map does (longest run first)."""
    folded = []
    for t in toks:
        words = _name_words(t.text) if t.text[:1].isalnum() else []
        folded.append(words[0][1] if len(words) == 1 else "")
    fixes = names.correct([f for f in folded if f])
    kinds = names.correct_kinds([f for f in folded if f and f not in fixes])
    folded = [fixes.get(f, f) for f in folded]
    i = 0
    while i < len(toks):
        done = False
        for n in range(min(names.max_words, len(toks) - i), 0, -1):
            span = folded[i:i + n]
            if not all(span) or (n == 1 and (span[0] in names.common or len(span[0]) < 3)):
                continue
            surface = names.lookup(span)
            if surface is None:
                continue
            typed = "".join(t.text for t in toks[i:i + n])
            toks[i] = _Tok(surface, toks[i].space, name=True, retag=typed.islower(),
                           whole=True)
            del toks[i + 1:i + n]
            del folded[i + 1:i + n]
            done = True
            break
        if not done and folded[i] in names.words:
            # One word of a longer name ("makasiinikatu" of "Pohjoinen Makasiinikatu").
            toks[i] = _Tok(names.words[folded[i]], toks[i].space, name=True,
                           retag=toks[i].text.islower())
        elif not done and folded[i] in kinds and toks[i].text.islower():
            toks[i] = _Tok(kinds[folded[i]], toks[i].space)  # "brigde" -> "bridge"
        i += 1


def _cased(word: str, like: str) -> str:
    return word[:1].upper() + word[1:] if like[:1].isupper() else word


#: Words before "st" after which it opens a saint's name ("on st marys").
_SAINT_PREV = {"", "the", "of", "at", "on", "by", "near", "to", "in", "past", "from", ".",
               ",", "opposite", "behind", "outside"}
#: Tokens after a compass letter that end its phrase ("cafe w, bank e", "park s ~20 m").
_BREAKS = {"", ",", ".", ";", "!", "?", ")", "(", "and", "or", "/", "+", "&", "-", "about",
           "like", "just", "right", "rite", "but", "then", "too", "also", "abt", "approx",
           "nr", "near", "next", "opposite", "opp", "across", "behind", "past", "by", "on",
           "at", "in", "with", "w", "further", "farther", "maybe", "i", "im", "there"}


def _expand(toks: list[_Tok]) -> list[_Tok]:
    out: list[_Tok] = []
    n = len(toks)
    skip = set()
    for i, t in enumerate(toks):
        if i in skip:
            continue
        if t.name:
            out.append(t)
            continue
        low = t.text.lower()
        lower = t.text == low
        prev_tok = out[-1] if out else None
        prev = prev_tok.text.lower() if prev_tok is not None else ""
        nxt_tok = toks[i + 1] if i + 1 < n else None
        nxt = nxt_tok.text.lower() if nxt_tok is not None else ""
        word = None
        if low in ("st", "st.") and lower:
            # Saint before a name ("st marys"), street after one or alone ("main st").
            named_next = nxt_tok is not None and (nxt_tok.name or nxt_tok.text[:1].isupper())
            saint = named_next or (prev in _SAINT_PREV and nxt[:1].isalpha()
                                   and nxt not in _FUNCTION_WORDS and nxt not in _CONTINUES)
            word = "saint" if saint else "street"
        elif low == "c/" and lower:
            word = "street"  # "c/ sant salvador" where no such name is known
        elif low in _COMPASS and (
                lower and (_is_direction(low, prev_tok, nxt, nxt_tok) or _listed_direction(out))
                or t.text.isupper() and (prev[:1].isdigit() or prev in UNITS)
                or t.text.isupper() and low in _COMPASS_PAIRS and prev[:1].isalpha()
                and nxt in _BREAKS):
            # Capitals after a distance ("20m NW") or, two letters or more, closing an
            # object's phrase ("cafe SE, bus stop SW"); before "of" the parser reads them.
            word = _COMPASS[low]
        elif low == "w" and lower and nxt[:1].isalpha():
            word = "with"  # "bus stop w shelter"
        elif low == "n" and lower and nxt[:1].isalpha() and prev[:1].isalpha():
            word = "and"  # "park n ride", "tracks n platforms"
        elif low == "2" and nxt in _TO_NEXT and prev not in ("", "the", "of"):
            word = "to"  # "2 the north", "next 2 the bank"
        elif lower and prev_tok is not None and prev_tok.text[:1].isupper() \
                and nxt_tok is not None and nxt_tok.text[:1].isupper() and len(low) <= 2:
            word = t.text  # "Rossell i Calva", "Kremser Bank u Sparkassen": inside a name
        elif low == "like" and nxt[:1].isdigit():
            word = "about"  # "like 20 m"
        elif low == "behind" and nxt == "of":
            word = t.text  # "behind of me"
            skip.add(i + 1)
        elif low in ("next", "nxt", "close") and nxt == "2":
            out.append(_Tok(_cased("next" if low == "nxt" else low, t.text), t.space))
            out.append(_Tok("to", nxt_tok.space))
            skip.add(i + 1)
            continue
        else:
            repl = _SHORTHAND.get(low)
            if repl is not None and (lower or low not in _LOWER_ONLY and not t.text.isupper()):
                word = repl if repl[:1].isupper() or lower else _cased(repl, t.text)
        out.append(_Tok(word, t.space) if word is not None else t)
    return out


#: Words after a typed "2" that make it "to".
_TO_NEXT = {"the", "my", "me", "its", "your", "it", "left", "right", "a", "an"}


def _is_direction(low: str, prev: _Tok | None, nxt: str, nxt_tok: _Tok | None) -> bool:
    """Whether a compass word stands for a direction where it is: before "of", after a
    distance or "to the", or after an object and before the end of its phrase."""
    if nxt == "-" and nxt_tok is not None and not nxt_tok.space:
        return False  # "e-bike"
    if nxt in _AFTER_DIRECTION or low in _COMPASS_PAIRS:
        return True
    p = prev.text.lower() if prev is not None else ""
    if p in _DIRECTION_CUES or p[:1].isdigit():
        return True
    if prev is not None and prev.text == "(" and nxt in _BREAKS:
        return True  # "2 houses (w + e)"
    if prev is None or not (prev.text[:1].isalpha() or prev.text == ")"):
        return False
    return nxt in _BREAKS or nxt[:1].isdigit() or nxt in DIRECTION_WORDS


def _listed_direction(out: list[_Tok]) -> bool:
    """A compass word after "north /", "sw +", "e &": one more in a list of directions."""
    return len(out) >= 2 and out[-1].text in ("/", "+", "&", ",") and \
        out[-2].text.lower() in DIRECTION_WORDS


def _join_lists(toks: list[_Tok]) -> list[_Tok]:
    """"/", "+" and "&" between directions ("e / se", "sw + nw"), and "&" between two of
    the city's names, read as "and"."""
    out = list(toks)
    for i in range(1, len(out) - 1):
        t = out[i]
        if t.text not in ("/", "+", "&"):
            continue
        a, b = out[i - 1], out[i + 1]
        directions = a.text.lower() in DIRECTION_WORDS and b.text.lower() in DIRECTION_WORDS
        if directions or t.text == "+" or (t.text == "&" and a.name and b.name):
            out[i] = _Tok("and", t.space or " ")
            if not b.space:
                out[i + 1] = _Tok(b.text, " ", b.name)
    return out


def _restore_breaks(toks: list[_Tok]) -> list[_Tok]:
    """Full stops before a new clause and commas after a relation that ends one, where
    the typist left them out."""
    out: list[_Tok] = []
    n = len(toks)
    opening = ""  # first word of the sentence so far
    for i, t in enumerate(toks):
        prev = out[-1] if out else None
        if prev is None or prev.text in (".", "!", "?", ";"):
            opening = t.text.lower()
        if prev is not None and prev.whole and t.whole and t.space and t.retag:
            out.append(_Tok(",", ""))  # "on duxweg duxkapelle chapel": two names
        elif prev is not None and prev.text[:1].isalnum() and _opens_clause(toks, i) \
                and prev.text.lower() not in _NO_BREAK_BEFORE \
                and not (opening in _PLACE_OPENERS and toks[i].text.lower().startswith("there")):
            # "Opposite the church there is a bakery": a fronted place, one clause
            out.append(_Tok(".", ""))
            t = _Tok(t.text[:1].upper() + t.text[1:], t.space, t.name)
        out.append(t)
        if i + 1 < n and _ends_relation(toks, i):
            nxt = toks[i + 1]
            if (nxt.text[:1].isalnum() or nxt.name) and nxt.text.lower() not in _CONTINUES:
                out.append(_Tok(",", ""))
    return out


_GROUND_ENDS = {"me", "here", "us", "it", "them", "this", "that"}

#: Words of :data:`_FUNCTION_WORDS` that are kinds of things too ("houses", "streets").
_KIND_FUNCTION_WORDS = {"street", "road", "avenue", "square", "park", "lane", "building",
                        "house", "houses", "shop", "church", "station", "stop", "bus", "tram",
                        "car", "corner", "place"}
#: Words of :data:`_FUNCTION_WORDS` that may stand in a repeated noun phrase.
_HEAD_WORDS = _KIND_FUNCTION_WORDS | {"main"}
#: Tokens that open a phrase: a plural kind word right after one names objects.
_PHRASE_STARTS = {"", ",", ".", ";", ":", "!", "?", "(", "and", "-", "&"}


def _mark_plural_kinds(toks: list[_Tok], plurals: frozenset[str]) -> None:
    """Mark the city's plural kind words that open a phrase, alone or after another kind
    word ("houses all around", "tram tracks northwest"), for tagging as nouns."""
    for i, t in enumerate(toks):
        if t.name or t.text not in plurals:
            continue
        prev = toks[i - 1].text.lower() if i else ""
        before = toks[i - 2].text.lower() if i > 1 else ""
        if prev in _PHRASE_STARTS or (toks[i - 1].text.isalpha() and before in _PHRASE_STARTS
                                      and not toks[i - 1].name):
            t.noun = True


def _mark_odd_kinds(toks: list[_Tok], odd: frozenset[str]) -> None:
    """Mark the city's kind words that are no English word, wherever they stand, for
    tagging as nouns ("a boat slipway about 45 m northeast")."""
    for t in toks:
        if not t.name and t.text.lower() in odd:
            t.noun = True


#: Words that close "all around" when the typist left its ground out ("houses all
#: around, street north" is around the speaker).
_AROUND_ENDS = {"", ",", ".", ";", "!", "?", ")", "and", "but"} | set(DIRECTION_WORDS)


def _around_me(toks: list[_Tok]) -> list[_Tok]:
    """"all around" / "all round" with no ground reads as around the speaker ("houses all
    round, st n": the houses are around whoever speaks)."""
    out: list[_Tok] = []
    for i, t in enumerate(toks):
        if t.text.lower() in ("around", "round") and i and toks[i - 1].text.lower() == "all":
            nxt = toks[i + 1].text.lower() if i + 1 < len(toks) else ""
            if nxt in _AROUND_ENDS:
                out.append(_Tok("around", t.space))  # "all round" is the same
                out.append(_Tok("me", " "))
                continue
        out.append(t)
    return out


#: Relation words that need a ground, typed without one at the end of a phrase
#: ("pharmacy opp", "tram stop behind"): the ground is the speaker.
_NEEDS_GROUND = {"opposite": "me", "behind": "me", "beside": "me", "across": "from me"}
#: Words before a bare number that make it no distance ("bus 42 north", "no 10").
_NUMBERED = {"no", "number", "nr", "bus", "route", "tram", "line", "platform", "gate", "exit",
             "house", "door", "road", "highway", "hwy", "a", "the", "#", "and", "or", "to"}


def _bare_ends(toks: list[_Tok]) -> list[_Tok]:
    """Grounds and units the typist left out: a relation word ending its phrase ("pharmacy
    opp", "tram stop behind") is said from the speaker ("... opposite me"); a bare number
    before a direction after an object ("church 30 e") is metres; "there r" is "there
    are"."""
    out: list[_Tok] = []
    n = len(toks)
    for i, t in enumerate(toks):
        low = t.text.lower()
        prev = out[-1].text.lower() if out else ""
        nxt = toks[i + 1].text.lower() if i + 1 < n else ""
        if low == "r" and prev in ("there", "they", "we", "you", "u") and t.text == "r":
            out.append(_Tok("are", t.space))
            continue
        if low == "passed" and prev in ("just", "i", "i've", "we", "have", "") and \
                nxt in ("the", "a", "an"):
            out.append(_Tok("past", t.space))  # "just passed the petrol station"
            continue
        out.append(t)
        if low in _NEEDS_GROUND and (nxt in _BREAKS - {"about", "like", "just", "right",
                                                        "rite", "by", "on", "at", "in", "with",
                                                        "w", "near", "nr", "next", "opposite",
                                                        "opp", "across", "behind", "past",
                                                        "further", "farther", "maybe", "i",
                                                        "im", "there", "(", "-"}) \
                and prev[:1].isalpha() and \
                prev not in ("is", "are", "am", "i'm", "m", "me", "it", "here", "there"):
            for word in _NEEDS_GROUND[low].split():
                out.append(_Tok(word, " "))
        elif t.text.isascii() and t.text.isdigit() and len(t.text) <= 3 and int(t.text) >= 5 \
                and nxt in DIRECTION_WORDS \
                and prev[:1].isalpha() and prev not in _NUMBERED and not toks[i].name:
            out.append(_Tok("m", " "))  # "church 30 e": 30 m east
    return out


#: Words after "another" that show its noun was left out ("a street north and another
#: south"): a direction or a distance.
_AFTER_ELLIPSIS = set(DIRECTION_WORDS) | {"about", "just", "right", "further", "farther"}
#: Words that are never the noun "another" repeats.
_NOT_HEAD = (set(DIRECTION_WORDS) | UNITS | HEDGES | set(GENERIC_NOUNS) | _GROUND_ENDS
             | {"and", "or", "but", "bit", "right", "then", "too", "also", "I", "I'm", "you"})


def _fill_another(toks: list[_Tok]) -> list[_Tok]:
    """"another" (or "another one") before a direction or distance repeats the noun of
    the object before it: "a street north about 23 m and another south" -> "... and
    another street south", "bus stop just ne of me, another one further n" -> "...,
    another bus stop further north"."""
    out: list[_Tok] = []
    skip = -1
    for i, t in enumerate(toks):
        if i == skip:
            continue
        out.append(t)
        if t.text.lower() != "another" or i + 1 >= len(toks):
            continue
        one = toks[i + 1].text.lower() == "one"
        nxt = toks[i + 2 if one else i + 1].text.lower() if i + 1 + one < len(toks) else ""
        if nxt not in _AFTER_ELLIPSIS and not nxt[:1].isdigit() and not (one and nxt == "a"):
            continue
        head = _repeated_noun(toks, i)
        if head is not None:
            out.append(_Tok(head, " "))
            if one:
                skip = i + 1
    return out


def _repeated_noun(toks: list[_Tok], i: int) -> str | None:
    """The noun phrase (up to three words) of the last object before token ``i`` that a
    direction or distance followed, singular; None if there is none in the sentence."""
    for k in range(i - 1, -1, -1):
        w = toks[k].text
        if w in (".", "!", "?", ";"):
            return None
        after = toks[k + 1].text.lower()
        if not (w.isalpha() and w.lower() not in _NOT_HEAD and not toks[k].name
                and (after in _AFTER_ELLIPSIS or after[:1].isdigit())):
            continue
        words = [w.lower()]
        for j in range(k - 1, max(k - 3, -1), -1):
            v = toks[j].text
            if not v.isalpha() or v.lower() in _NOT_HEAD or toks[j].name \
                    or v.lower() in _FUNCTION_WORDS and v.lower() not in _HEAD_WORDS:
                break
            words.insert(0, v.lower())
        head = words[-1]
        if head.endswith("s") and not head.endswith(("ss", "us", "is")):
            words[-1] = head[:-2] if head.endswith(("ches", "shes", "xes")) else head[:-1]
        return " ".join(words)
    return None


#: First words of a bracketed aside that says where the thing before it is: "(~12m n)",
#: "(its se)", "(w + e just few m)".
_ASIDE_STARTS = (set(DIRECTION_WORDS) | {"about", "just", "right", "its", "it's", "it",
                                         "like", "roughly", "maybe", "approximately", "to",
                                         "towards"})


def _unwrap_asides(toks: list[_Tok]) -> list[_Tok]:
    """A bracketed direction or distance after an object is read as the object's own:
    "waldauer strasse (about 12 m north) and ..." -> "... Straße about 12 m north and
    ...", "a hall (its south)" -> "a hall, it's south"."""
    out: list[_Tok] = []
    inside = False
    space = None  # the dropped bracket's space, for the word after it
    skip = -1
    for i, t in enumerate(toks):
        if i <= skip:
            continue
        nxt = toks[i + 1].text.lower() if i + 1 < len(toks) else ""
        code = _bracketed_code(toks, i) if t.text == "(" and out else None
        if code is not None:
            # "av de tarragona (cg-1) ~45m n": a road's number beside its name is the same
            # road, not another object (which took the road's distance and direction)
            skip = code
            space = t.space or " "
            continue
        if not inside and t.text == "(" and out and out[-1].text[:1].isalnum() and (
                nxt in _ASIDE_STARTS or nxt[:1].isdigit()):
            inside = True
            if nxt in ("its", "it's", "it"):
                out.append(_Tok(",", ""))
            space = t.space or " "
            continue
        if inside and t.text == ")":
            inside = False
            if nxt[:1].isalnum() and nxt not in ("and", "or", "but"):
                out.append(_Tok(",", ""))
                space = " "
            continue
        if inside and t.text == "(":
            inside = False
        if space is not None:
            if not t.space:
                t = _Tok(t.text, space, t.name, t.retag, t.whole, t.noun)
            space = None
        if inside and t.text.lower() == "its" and out and out[-1].text == "," and (
                nxt in DIRECTION_WORDS or nxt in ("about", "just", "right") or nxt[:1].isdigit()):
            t = _Tok("it's", t.space)  # "(its se)": it is south-east
        out.append(t)
    return out
_CODE = re.compile(r"[a-z]{1,3}-?\d{1,4}[a-z]?", re.IGNORECASE)


def _bracketed_code(toks: list[_Tok], i: int) -> int | None:
    """The index of the ")" closing a road number in brackets at ``i`` ("(cg-1)", "(B3)",
    "(A 23)") right after a word, or None."""
    if i == 0 or not toks[i - 1].text[:1].isalnum():
        return None
    for j in range(i + 1, min(i + 5, len(toks))):
        if toks[j].text == ")":
            inner = "".join(t.text for t in toks[i + 1:j])
            return j if _CODE.fullmatch(inner) and not inner[:1].isdigit() else None
    return None


#: Sentence openers after which "there is" is the same clause ("Opposite the church
#: there is a bakery", "To my north there's a gate").
_PLACE_OPENERS = (set(NEAR_BY_FIRST) | set(DIRECTION_PREPS) | set(DIRECTION_WORDS)
                  | {"behind", "beyond", "across", "past", "opposite", "outside", "just"})


def _opens_clause(toks: list[_Tok], i: int) -> bool:
    low = toks[i].text.lower()
    nxt = toks[i + 1].text.lower() if i + 1 < len(toks) else ""
    if toks[i].name:
        return False
    prev = toks[i - 1].text.lower() if i > 0 else ""
    if low in ("there's", "there") and (prev in DIRECTION_WORDS or prev in _GROUND_ENDS
                                        or _ends_relation(toks, i - 1)):
        return False  # "to my north there is a gate": the fronted place of an existential
    if low in _CLAUSE_OPENERS:
        return True
    if low == "there" and nxt in ("is", "are", "'s"):
        return True
    return toks[i].text == "I" and nxt in ("can", "am", "see", "think", "have")


def _ends_relation(toks: list[_Tok], i: int) -> bool:
    """Whether token ``i`` ends a relation phrase with its ground: a bare direction after
    a distance or "to the", "me" / "here" after "of" or "to", or a bare proximity phrase
    ("across the road")."""
    low = toks[i].text.lower()
    prev = toks[i - 1].text.lower() if i > 0 else ""
    if toks[i].name:
        return False
    if low in DIRECTION_WORDS:
        if toks[i].text[:1].isupper() and i + 1 < len(toks) and toks[i + 1].text[:1].isupper():
            return False  # "the East Street bakery": a name
        before = toks[i - 2].text.lower() if i > 1 else ""
        if prev in ("the", "my", "its"):
            return before in DIRECTION_PREPS  # "to the north", not "the north entrance"
        return prev in _DIRECTION_CUES or prev[:1].isdigit()
    if low in ("me", "here", "us"):
        return prev in ("of", "to", "from", "opposite", "behind", "beside", "by", "near")
    for phrase in _BARE_ENDS.get(low, ()):
        m = len(phrase)
        if i + 1 >= m and tuple(t.text.lower() for t in toks[i + 1 - m:i + 1]) == phrase:
            return True
    return False


_BARE_ENDS: dict[str, list[tuple[str, ...]]] = {}
for _phrase in BARE_NEAR:
    _BARE_ENDS.setdefault(_phrase[-1], []).append(_phrase)
del _phrase
