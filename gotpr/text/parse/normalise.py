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

import re
import unicodedata
from collections.abc import Iterable
from dataclasses import dataclass

from gotpr.text.parse.words import (
    BARE_NEAR,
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
    "btwn": "between", "btw": "between", "betw": "between", "betwn": "between",
    "btween": "between", "bween": "between", "betwen": "between", "inbetween": "in between",
    "rite": "right", "accross": "across", "acros": "across", "accros": "across",
    "acress": "across", "accross,": "across", "infront": "in front", "infornt": "in front",
    "frnt": "front", "behnd": "behind", "bhind": "behind", "behid": "behind",
    "besid": "beside", "outsde": "outside", "outsid": "outside", "ouside": "outside",
    "nxt": "next", "nearyb": "nearby", "aroud": "around", "arnd": "around",
    "thru": "through", "twds": "towards", "twrds": "towards",
    # compass words misspelt
    "nrth": "north", "noth": "north", "nroth": "north", "norht": "north", "nort": "north",
    "sth": "south", "sout": "south", "souht": "south", "soth": "south", "suoth": "south",
    "esat": "east", "wset": "west", "wesst": "west",
    "nrtheast": "northeast", "nrthwest": "northwest", "sthwest": "southwest",
    "sthest": "southeast", "sthheast": "southeast",
    # distances
    "abt": "about", "approx": "about", "approx.": "about", "aprox": "about",
    "appx": "about", "apprx": "about", "aprx": "about", "arnd.": "around",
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
    "thx": "thanks",
}
#: Expanded in lower case only (capitalised they are names or name parts).
_LOWER_ONLY = {"sq", "pk", "ave", "av", "rd", "rds", "blvd", "ln", "sts", "ctr", "uni",
               "im", "i", "u", "ur", "ped", "apt", "stn", "sth", "nort"}

#: Compass letters typed for directions: read as such only where a direction fits
#: (before "of"/"from", after a distance or "to the").
_COMPASS = {"n": "north", "s": "south", "e": "east", "w": "west", "ne": "northeast",
            "nw": "northwest", "se": "southeast", "sw": "southwest", "nth": "north",
            "sth": "south", "nthwest": "northwest", "nthe": "northeast"}
#: Two-letter compass forms: unambiguous as standalone lower-case words.
_COMPASS_PAIRS = {"ne", "nw", "se", "sw"}

#: Words right before a compass word that make it a direction ("20 m n", "to the n").
_DIRECTION_CUES = (UNITS | {"the", "my", "its", "to", "towards", "just", "bit", "further",
                            "farther", "due", "directly", "slightly", "straight", "more",
                            "little", "right", "north", "south", "east", "west"})
#: Words after a compass letter that keep it a direction.
_AFTER_DIRECTION = {"of", "from", "side", "end", "part", "edge", "corner", "direction"}

_DETERMINERS = {"a", "an", "the", "some", "another", "other", "few", "couple", "good"}
#: Words that continue a clause after a direction word; any other word there starts a
#: new object ("30 m north a bakery" -> "30 m north, a bakery").
_CONTINUES = (set(SIDE_WORDS) | set(NEAR_BY_FIRST) | (HEDGES - _DETERMINERS) | UNITS | {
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
})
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

_WORD_RE = re.compile(r"\d+(?:[.,]\d+)?|[^\W\d_]+(?:['\u2019][^\W\d_]+)*\.?|\S")
_APOSTROPHES = re.compile(r"['\u2019\u2018`\u00b4]")
_NON_ALNUM = re.compile(r"[^0-9a-z]+")

#: Pre-token rewrites: forms the word splitter would cut apart, and glued units.
_PRE = (
    (re.compile(r"(?i)\bw/o\b"), "without"),
    (re.compile(r"(?i)\bb/w\b"), "between"),
    (re.compile(r"(?i)\bw/\s*(?=[a-z])"), "with "),
    (re.compile(r"(?<=\s)@(?=\s)"), "at"),
    (re.compile(r"(?i)\bwhere\s+am\s+i\b\s*\?*\s*"), "Where am I? "),
    (re.compile(r"~\s*(?=\d)"), "about "),
    # "20m", "20mtrs", "20 m.", "1.5km", "20-30m": number and unit apart
    (re.compile(r"(?i)\b(\d+(?:[.,]\d+)?(?:\s*-\s*\d+(?:[.,]\d+)?)?)"
                r"(m|km|ft|yds?|mtrs?|mts|metres?|meters?|mins?|k)\b"), r"\1 \2"),
    (re.compile(r"(?i)\b(\d+)(st|nd|rd|th)\b(?=\s+(?:st|street|rd|road|ave|avenue|fl|floor))"),
     r"\1\2"),
)


def fold(text: str) -> str:
    """Accent-, case- and punctuation-folded form of a name, for comparing spellings."""
    from unidecode import unidecode

    text = unidecode(unicodedata.normalize("NFKC", text)).casefold()
    return " ".join(_NON_ALNUM.sub(" ", _APOSTROPHES.sub("", text)).split())


@dataclass
class _Tok:
    text: str
    space: str  # whitespace before the token
    name: bool = False  # written as one of the city's names


class NameVocabulary:
    """A city's names (``scene_node_terms`` of kind ``name``), for finding them in text.

    Parameters
    ----------
    names
        The names as the map writes them ("Bulevardi", "Am Schutzdamm",
        "Karl-Wilhelm-Straße").
    common
        Words that are never read as a name on their own (the city's kind words:
        "bus stop", "church"); a name made only of such words is not looked for.
    """

    #: Longest name looked for, in words.
    MAX_WORDS = 5

    def __init__(self, names: Iterable[str], common: Iterable[str] = ()):
        common_words = set(_FUNCTION_WORDS) | set(GENERIC_NOUNS) | set(DIRECTION_WORDS)
        for term in common:
            common_words.update(fold(term).split())
        self.common = frozenset(common_words)
        self.full: dict[str, str] = {}  # folded name -> surface
        surfaces: dict[str, dict[str, int]] = {}
        for name in names:
            name = str(name).strip()
            key = fold(name)
            words = key.split()
            if not words or len(words) > self.MAX_WORDS or all(w in self.common for w in words):
                continue
            self.full.setdefault(key, name)
            raw = [w for w in re.split(r"[\s\-/]+", name) if w]
            if len(raw) == len(words):
                for w, surface in zip(words, raw, strict=True):
                    if w not in self.common and not w.isdigit():
                        counts = surfaces.setdefault(w, {})
                        counts[surface.strip(".,;:()")] = counts.get(surface, 0) + 1
        #: Folded name word -> the map's commonest spelling of it.
        self.words = {w: max(c, key=c.get) for w, c in surfaces.items()}
        self._word_list = sorted(self.words)
        self._max_words = max((len(k.split()) for k in self.full), default=0)

    def __len__(self) -> int:
        return len(self.full)

    def correct(self, word: str) -> str | None:
        """The name word a near-miss spelling stands for, or None.

        Only long words (6+ letters) that are no common word, at most one edit in 6-9
        letters and two from 10; a typo in a short word is the matcher's to forgive.
        """
        if len(word) < 6 or word in self.common or word in self.words:
            return None
        from rapidfuzz import fuzz, process

        cutoff = 84.0 if len(word) < 10 else 80.0
        hit = process.extractOne(word, self._word_list, scorer=fuzz.ratio,
                                 score_cutoff=cutoff)
        if hit is None or abs(len(hit[0]) - len(word)) > 2:
            return None
        return hit[0]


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
    work = text
    for pattern, repl in _PRE:
        work = pattern.sub(repl, work)
    toks = _tokens(work)
    if names is not None and len(names):
        _mark_names(toks, names)
    out = _expand(toks)
    out = _restore_breaks(out)
    return "".join(t.space + t.text for t in out).strip()


def _tokens(text: str) -> list[_Tok]:
    toks, end = [], 0
    for m in _WORD_RE.finditer(text):
        toks.append(_Tok(m.group(), text[end:m.start()]))
        end = m.end()
    return toks


def _mark_names(toks: list[_Tok], names: NameVocabulary) -> None:
    """Write the city's names found in ``toks`` as the map does (longest run first)."""
    folded = [fold(t.text) for t in toks]
    for i, f in enumerate(folded):
        if f and f not in names.words and " " not in f and toks[i].text[:1].isalpha():
            fixed = names.correct(f)
            if fixed is not None:
                folded[i] = fixed
    i = 0
    while i < len(toks):
        done = False
        for n in range(min(names._max_words, len(toks) - i), 0, -1):
            span = folded[i:i + n]
            if not all(span) or any(not toks[k].text[:1].isalnum() for k in (i, i + n - 1)):
                continue
            key = " ".join(span)
            surface = names.full.get(key)
            if surface is None or (n == 1 and key in names.common):
                continue
            toks[i] = _Tok(surface, toks[i].space, name=True)
            del toks[i + 1:i + n]
            del folded[i + 1:i + n]
            done = True
            break
        if not done and folded[i] in names.words and folded[i] not in names.common:
            # One word of a longer name ("makasiinikatu" of "Pohjoinen Makasiinikatu").
            toks[i] = _Tok(names.words[folded[i]], toks[i].space, name=True)
        i += 1


def _cased(word: str, like: str) -> str:
    return word[:1].upper() + word[1:] if like[:1].isupper() else word


#: Words before "st" after which it opens a saint's name ("on st marys").
_SAINT_PREV = {"", "the", "of", "at", "on", "by", "near", "to", "in", "past", "from", ".",
               ",", "opposite", "behind", "outside"}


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
        prev = out[-1].text.lower() if out else ""
        nxt_tok = toks[i + 1] if i + 1 < n else None
        nxt = nxt_tok.text.lower() if nxt_tok is not None else ""
        word = None
        if low in ("st", "st.") and lower:
            # Saint before a name ("st marys"), street after one or alone ("main st").
            named_next = nxt_tok is not None and (nxt_tok.name or nxt_tok.text[:1].isupper())
            saint = named_next or (prev in _SAINT_PREV and nxt[:1].isalpha()
                                   and nxt not in _FUNCTION_WORDS and nxt not in _CONTINUES)
            word = "saint" if saint else "street"
        elif low in _COMPASS and (lower or t.text.isupper()) and _is_direction(low, prev, nxt):
            word = _COMPASS[low]
        elif low == "w" and lower and nxt[:1].isalpha():
            word = "with"  # "bus stop w shelter"
        elif low == "2" and nxt in _TO_NEXT and prev not in ("", "the", "of"):
            word = "to"  # "2 the north", "next 2 the bank"
        elif low == "like" and nxt[:1].isdigit():
            word = "about"  # "like 20 m"
        elif low == "behind" and nxt == "of":
            word = t.text  # "behind of me"
            skip.add(i + 1)
        elif low in ("next", "nxt", "close") and nxt == "2":
            word = _cased("next" if low == "nxt" else low, t.text)
            out.append(_Tok(word, t.space))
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


def _is_direction(low: str, prev: str, nxt: str) -> bool:
    """Whether a compass word stands for a direction where it is."""
    if nxt == "-":
        return False  # "e-bike"
    if nxt in _AFTER_DIRECTION or low in _COMPASS_PAIRS or low in ("nth", "sth"):
        return True
    return prev in _DIRECTION_CUES or prev[:1].isdigit()


def _restore_breaks(toks: list[_Tok]) -> list[_Tok]:
    """Full stops before a new clause, commas after a relation that ends one, and the
    first letter in capitals, where the typist left them out."""
    out: list[_Tok] = []
    n = len(toks)
    for i, t in enumerate(toks):
        prev = out[-1] if out else None
        if prev is not None and prev.text[:1].isalnum() and _opens_clause(toks, i) \
                and prev.text.lower() not in _NO_BREAK_BEFORE:
            out.append(_Tok(".", ""))
            t = _Tok(t.text[:1].upper() + t.text[1:], t.space, t.name)
        out.append(t)
        if i + 1 < n and _ends_relation(toks, i):
            nxt = toks[i + 1]
            if (nxt.text[:1].isalnum() or nxt.name) and nxt.text.lower() not in _CONTINUES:
                out.append(_Tok(",", ""))
    if out and out[0].text[:1].islower():
        out[0] = _Tok(out[0].text[:1].upper() + out[0].text[1:], out[0].space, out[0].name)
    return out


def _opens_clause(toks: list[_Tok], i: int) -> bool:
    low = toks[i].text.lower()
    nxt = toks[i + 1].text.lower() if i + 1 < len(toks) else ""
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
