"""The token passes of the rewrite before spaCy: shorthand, compass letters, breaks, grounds.

Private to :mod:`gotpr.text.parse.normalise`: :func:`rewrite` splits a description into
tokens, writes the city's names as the map does and runs each pass in turn; the passes
are described in :mod:`gotpr.text.parse.normalise`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from gotpr.text.parse._spelling import (
    COMPASS,
    COMPASS_PAIRS,
    FUNCTION_WORDS,
    KIND_FUNCTION_WORDS,
    LOWER_ONLY,
    SHORTHAND,
    name_words,
)
from gotpr.text.parse._vocabulary import NameVocabulary
from gotpr.text.parse.words import (
    BARE_NEAR,
    DIRECTION_PREPS,
    DIRECTION_WORDS,
    GENERIC_NOUNS,
    HEDGES,
    NEAR_BY_FIRST,
    SIDE_WORDS,
    UNITS,
)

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

_WORD_RE = re.compile(r"\d+(?:st|nd|rd|th)\b|\d+(?:[.,]\d+)?"
                      r"|(?i:st|nr|opp|approx|dr)\.(?=\s|$)|(?i:c/)|[^\W\d_]+(?:['\u2019][^\W\d_]+)*|\S")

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


@dataclass
class Tok:
    text: str
    space: str  # whitespace before the token
    name: bool = False  # written as one of the city's names
    retag: bool = False  # a name typed without capitals: the parser must be told
    whole: bool = False  # a whole name of the city, not one word of one
    noun: bool = False  # a kind word of the city that spaCy may read as a verb



def rewrite(text: str, names: NameVocabulary | None) -> list[Tok]:
    """The tokens of ``text`` after every pass, names written as the map does and the
    city's kind words marked for tagging as nouns."""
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
    return toks


def _tokens(text: str) -> list[Tok]:
    toks, end = [], 0
    for m in _WORD_RE.finditer(text):
        toks.append(Tok(m.group(), text[end:m.start()]))
        end = m.end()
    return toks


def _mark_names(toks: list[Tok], names: NameVocabulary) -> None:
    """Write the city's names found in ``toks`` as the map does (longest run first)."""
    folded = []
    for t in toks:
        words = name_words(t.text) if t.text[:1].isalnum() else []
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
            toks[i] = Tok(surface, toks[i].space, name=True, retag=typed.islower(),
                          whole=True)
            del toks[i + 1:i + n]
            del folded[i + 1:i + n]
            done = True
            break
        if not done and folded[i] in names.words:
            # One word of a longer name ("makasiinikatu" of "Pohjoinen Makasiinikatu").
            toks[i] = Tok(names.words[folded[i]], toks[i].space, name=True,
                          retag=toks[i].text.islower())
        elif not done and folded[i] in kinds and toks[i].text.islower():
            toks[i] = Tok(kinds[folded[i]], toks[i].space)  # "brigde" -> "bridge"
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


def _expand(toks: list[Tok]) -> list[Tok]:
    out: list[Tok] = []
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
                                   and nxt not in FUNCTION_WORDS and nxt not in _CONTINUES)
            word = "saint" if saint else "street"
        elif low == "c/" and lower:
            word = "street"  # "c/ sant salvador" where no such name is known
        elif low in COMPASS and (
                lower and (_is_direction(low, prev_tok, nxt, nxt_tok) or _listed_direction(out))
                or t.text.isupper() and (prev[:1].isdigit() or prev in UNITS)
                or t.text.isupper() and low in COMPASS_PAIRS and prev[:1].isalpha()
                and nxt in _BREAKS):
            # Capitals after a distance ("20m NW") or, two letters or more, closing an
            # object's phrase ("cafe SE, bus stop SW"); before "of" the parser reads them.
            word = COMPASS[low]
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
            out.append(Tok(_cased("next" if low == "nxt" else low, t.text), t.space))
            out.append(Tok("to", nxt_tok.space))
            skip.add(i + 1)
            continue
        else:
            repl = SHORTHAND.get(low)
            if repl is not None and (lower or low not in LOWER_ONLY and not t.text.isupper()):
                word = repl if repl[:1].isupper() or lower else _cased(repl, t.text)
        out.append(Tok(word, t.space) if word is not None else t)
    return out


#: Words after a typed "2" that make it "to".
_TO_NEXT = {"the", "my", "me", "its", "your", "it", "left", "right", "a", "an"}


def _is_direction(low: str, prev: Tok | None, nxt: str, nxt_tok: Tok | None) -> bool:
    """Whether a compass word stands for a direction where it is: before "of", after a
    distance or "to the", or after an object and before the end of its phrase."""
    if nxt == "-" and nxt_tok is not None and not nxt_tok.space:
        return False  # "e-bike"
    if nxt in _AFTER_DIRECTION or low in COMPASS_PAIRS:
        return True
    p = prev.text.lower() if prev is not None else ""
    if p in _DIRECTION_CUES or p[:1].isdigit():
        return True
    if prev is not None and prev.text == "(" and nxt in _BREAKS:
        return True  # "2 houses (w + e)"
    if prev is None or not (prev.text[:1].isalpha() or prev.text == ")"):
        return False
    return nxt in _BREAKS or nxt[:1].isdigit() or nxt in DIRECTION_WORDS


def _listed_direction(out: list[Tok]) -> bool:
    """A compass word after "north /", "sw +", "e &": one more in a list of directions."""
    return len(out) >= 2 and out[-1].text in ("/", "+", "&", ",") and \
        out[-2].text.lower() in DIRECTION_WORDS


def _join_lists(toks: list[Tok]) -> list[Tok]:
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
            out[i] = Tok("and", t.space or " ")
            if not b.space:
                out[i + 1] = Tok(b.text, " ", b.name)
    return out


def _restore_breaks(toks: list[Tok]) -> list[Tok]:
    """Full stops before a new clause and commas after a relation that ends one, where
    the typist left them out."""
    out: list[Tok] = []
    n = len(toks)
    opening = ""  # first word of the sentence so far
    for i, t in enumerate(toks):
        prev = out[-1] if out else None
        if prev is None or prev.text in (".", "!", "?", ";"):
            opening = t.text.lower()
        if prev is not None and prev.whole and t.whole and t.space and t.retag:
            out.append(Tok(",", ""))  # "on duxweg duxkapelle chapel": two names
        elif prev is not None and prev.text[:1].isalnum() and _opens_clause(toks, i) \
                and prev.text.lower() not in _NO_BREAK_BEFORE \
                and not (opening in _PLACE_OPENERS and toks[i].text.lower().startswith("there")):
            # "Opposite the church there is a bakery": a fronted place, one clause
            out.append(Tok(".", ""))
            t = Tok(t.text[:1].upper() + t.text[1:], t.space, t.name)
        out.append(t)
        if i + 1 < n and _ends_relation(toks, i):
            nxt = toks[i + 1]
            if (nxt.text[:1].isalnum() or nxt.name) and nxt.text.lower() not in _CONTINUES:
                out.append(Tok(",", ""))
    return out


_GROUND_ENDS = {"me", "here", "us", "it", "them", "this", "that"}

#: Words of :data:`FUNCTION_WORDS` that may stand in a repeated noun phrase.
_HEAD_WORDS = KIND_FUNCTION_WORDS | {"main"}
#: Tokens that open a phrase: a plural kind word right after one names objects.
_PHRASE_STARTS = {"", ",", ".", ";", ":", "!", "?", "(", "and", "-", "&"}


def _mark_plural_kinds(toks: list[Tok], plurals: frozenset[str]) -> None:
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


def _mark_odd_kinds(toks: list[Tok], odd: frozenset[str]) -> None:
    """Mark the city's kind words that are no English word, wherever they stand, for
    tagging as nouns ("a boat slipway about 45 m northeast")."""
    for t in toks:
        if not t.name and t.text.lower() in odd:
            t.noun = True


#: Words that close "all around" when the typist left its ground out ("houses all
#: around, street north" is around the speaker).
_AROUND_ENDS = {"", ",", ".", ";", "!", "?", ")", "and", "but"} | set(DIRECTION_WORDS)


def _around_me(toks: list[Tok]) -> list[Tok]:
    """"all around" / "all round" with no ground reads as around the speaker ("houses all
    round, st n": the houses are around whoever speaks)."""
    out: list[Tok] = []
    for i, t in enumerate(toks):
        if t.text.lower() in ("around", "round") and i and toks[i - 1].text.lower() == "all":
            nxt = toks[i + 1].text.lower() if i + 1 < len(toks) else ""
            if nxt in _AROUND_ENDS:
                out.append(Tok("around", t.space))  # "all round" is the same
                out.append(Tok("me", " "))
                continue
        out.append(t)
    return out


#: Relation words that need a ground, typed without one at the end of a phrase
#: ("pharmacy opp", "tram stop behind"): the ground is the speaker.
_NEEDS_GROUND = {"opposite": "me", "behind": "me", "beside": "me", "across": "from me"}
#: Words before a bare number that make it no distance ("bus 42 north", "no 10").
_NUMBERED = {"no", "number", "nr", "bus", "route", "tram", "line", "platform", "gate", "exit",
             "house", "door", "road", "highway", "hwy", "a", "the", "#", "and", "or", "to"}


def _bare_ends(toks: list[Tok]) -> list[Tok]:
    """Grounds and units the typist left out: a relation word ending its phrase ("pharmacy
    opp", "tram stop behind") is said from the speaker ("... opposite me"); a bare number
    before a direction after an object ("church 30 e") is metres; "there r" is "there
    are"."""
    out: list[Tok] = []
    n = len(toks)
    for i, t in enumerate(toks):
        low = t.text.lower()
        prev = out[-1].text.lower() if out else ""
        nxt = toks[i + 1].text.lower() if i + 1 < n else ""
        if low == "r" and prev in ("there", "they", "we", "you", "u") and t.text == "r":
            out.append(Tok("are", t.space))
            continue
        if low == "passed" and prev in ("just", "i", "i've", "we", "have", "") and \
                nxt in ("the", "a", "an"):
            out.append(Tok("past", t.space))  # "just passed the petrol station"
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
                out.append(Tok(word, " "))
        elif t.text.isascii() and t.text.isdigit() and len(t.text) <= 3 and int(t.text) >= 5 \
                and nxt in DIRECTION_WORDS \
                and prev[:1].isalpha() and prev not in _NUMBERED and not toks[i].name:
            out.append(Tok("m", " "))  # "church 30 e": 30 m east
    return out


#: Words after "another" that show its noun was left out ("a street north and another
#: south"): a direction or a distance.
_AFTER_ELLIPSIS = set(DIRECTION_WORDS) | {"about", "just", "right", "further", "farther"}
#: Words that are never the noun "another" repeats.
_NOT_HEAD = (set(DIRECTION_WORDS) | UNITS | HEDGES | set(GENERIC_NOUNS) | _GROUND_ENDS
             | {"and", "or", "but", "bit", "right", "then", "too", "also", "I", "I'm", "you"})


def _fill_another(toks: list[Tok]) -> list[Tok]:
    """"another" (or "another one") before a direction or distance repeats the noun of
    the object before it: "a street north about 23 m and another south" -> "... and
    another street south", "bus stop just ne of me, another one further n" -> "...,
    another bus stop further north"."""
    out: list[Tok] = []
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
            out.append(Tok(head, " "))
            if one:
                skip = i + 1
    return out


def _repeated_noun(toks: list[Tok], i: int) -> str | None:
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
                    or v.lower() in FUNCTION_WORDS and v.lower() not in _HEAD_WORDS:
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


def _unwrap_asides(toks: list[Tok]) -> list[Tok]:
    """A bracketed direction or distance after an object is read as the object's own:
    "waldauer strasse (about 12 m north) and ..." -> "... Straße about 12 m north and
    ...", "a hall (its south)" -> "a hall, it's south"."""
    out: list[Tok] = []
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
                out.append(Tok(",", ""))
            space = t.space or " "
            continue
        if inside and t.text == ")":
            inside = False
            if nxt[:1].isalnum() and nxt not in ("and", "or", "but"):
                out.append(Tok(",", ""))
                space = " "
            continue
        if inside and t.text == "(":
            inside = False
        if space is not None:
            if not t.space:
                t = Tok(t.text, space, t.name, t.retag, t.whole, t.noun)
            space = None
        if inside and t.text.lower() == "its" and out and out[-1].text == "," and (
                nxt in DIRECTION_WORDS or nxt in ("about", "just", "right") or nxt[:1].isdigit()):
            t = Tok("it's", t.space)  # "(its se)": it is south-east
        out.append(t)
    return out
_CODE = re.compile(r"[a-z]{1,3}-?\d{1,4}[a-z]?", re.IGNORECASE)


def _bracketed_code(toks: list[Tok], i: int) -> int | None:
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


def _opens_clause(toks: list[Tok], i: int) -> bool:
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


def _ends_relation(toks: list[Tok], i: int) -> bool:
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
