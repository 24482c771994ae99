"""The rewrite passes that restore what a hurried typist left out: breaks, grounds, nouns.

Private to :mod:`gotpr.text.parse.normalise`: clause breaks and commas after a finished
relation (:func:`restore_breaks`), the speaker as the ground of a bare "all around" or
"opp" (:func:`around_me`, :func:`bare_ends`), the noun "another" repeats
(:func:`fill_another`) and bracketed directions read as the object's own
(:func:`unwrap_asides`).
"""

from __future__ import annotations

import re

from gotpr.text.parse._spelling import FUNCTION_WORDS, KIND_FUNCTION_WORDS
from gotpr.text.parse._tokens import BREAKS, CONTINUES, DIRECTION_CUES, Tok
from gotpr.text.parse.words import (
    BARE_NEAR,
    DIRECTION_PREPS,
    DIRECTION_WORDS,
    GENERIC_NOUNS,
    HEDGES,
    NEAR_BY_FIRST,
    UNITS,
)

#: Words that open a clause about the speaker or an existential: a sentence break goes
#: before them when the typist left none ("... bus stop there's a cafe").
_CLAUSE_OPENERS = {"there's", "i'm"}
#: Words before a clause opener that mean it is no new clause ("where I'm standing").
_NO_BREAK_BEFORE = {"where", "when", "and", "but", "so", "because", "if", "that", "which",
                    "while", "as", "what", "think", "guess", "say", "said", "sure", "hope",
                    "like", "know", "believe"}


def restore_breaks(toks: list[Tok]) -> list[Tok]:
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
                and prev.text.lower() not in _NO_BREAK_BEFORE:
            if opening not in _PLACE_OPENERS:
                out.append(Tok(".", ""))
                t = Tok(t.text[:1].upper() + t.text[1:], t.space, t.name)
            elif t.text.lower() == "the":
                # "near the station the bus stop is just north": the fronted place is
                # the speaker's, as with a comma
                out.append(Tok(",", ""))
            elif not t.text.lower().startswith("there"):
                out.append(Tok(".", ""))
                t = Tok(t.text[:1].upper() + t.text[1:], t.space, t.name)
            # "Opposite the church there is a bakery": a fronted place, one clause
        out.append(t)
        if i + 1 < n and _ends_relation(toks, i):
            nxt = toks[i + 1]
            if (nxt.text[:1].isalnum() or nxt.name) and nxt.text.lower() not in CONTINUES:
                out.append(Tok(",", ""))
    return out


_GROUND_ENDS = {"me", "here", "us", "it", "them", "this", "that"}

#: Words of :data:`FUNCTION_WORDS` that may stand in a repeated noun phrase.
_HEAD_WORDS = KIND_FUNCTION_WORDS | {"main"}


#: Words that close "all around" when the typist left its ground out ("houses all
#: around, street north" is around the speaker).
_AROUND_ENDS = {"", ",", ".", ";", "!", "?", ")", "and", "but"} | set(DIRECTION_WORDS)


def around_me(toks: list[Tok]) -> list[Tok]:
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


def bare_ends(toks: list[Tok]) -> list[Tok]:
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
        if low in _NEEDS_GROUND and (nxt in BREAKS - {"about", "like", "just", "right",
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


def fill_another(toks: list[Tok]) -> list[Tok]:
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


def unwrap_asides(toks: list[Tok]) -> list[Tok]:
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
                  | {"behind", "beyond", "across", "past", "opposite", "outside", "just",
                     "diagonally", "directly", "straight", "right", "round", "down", "up",
                     "further", "farther", "halfway"})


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
        # "the cafe I'm at is next to a bank": a clause inside the noun phrase
        return not (low == "i'm" and _stranded(toks, i + 1))
    if toks[i].text == "I" and nxt == "can" and _stranded(toks, i + 2):
        return False  # "the church I can see is to the north"
    if low == "there" and nxt in ("is", "are", "'s"):
        return True
    if low == "the" and _said_again(toks, i):
        return True  # "in a park near a church the church is north of me"
    return toks[i].text == "I" and nxt in ("can", "am", "see", "think", "have")


#: Prepositions a clause inside a noun phrase may end with ("the cafe I'm at is ...").
_STRANDED = {"at", "in", "on", "outside", "near", "by", "beside", "behind", "opposite"}
#: Verbs of the noun phrase's clause after the stranded preposition.
_VERBS_AFTER = {"is", "was", "has", "'s", "looks", "sells"}
#: Words after "the X is" that place X: "the church is north of me", "... is next to".
_PLACING = (set(DIRECTION_WORDS) | set(NEAR_BY_FIRST) | HEDGES
            | {"just", "right", "directly", "straight", "diagonally", "kitty"}) - {"on", "in", "at"}


def _stranded(toks: list[Tok], j: int) -> bool:
    """Whether a preposition or "facing"/"see" at ``j`` ends a clause inside a noun
    phrase: a verb right after it, or the end of the sentence after "facing"/"see"
    ("there's a cafe I'm facing")."""
    if j >= len(toks):
        return False
    word = toks[j].text.lower()
    nxt = toks[j + 1].text.lower() if j + 1 < len(toks) else ""
    if word in _STRANDED or word in _SEEN:
        return nxt in _VERBS_AFTER or (word in _SEEN and nxt in ("", ".", ",", "!", "?", ";"))
    return False


#: Verbs of the speaker a clause inside a noun phrase may end with.
_SEEN = {"facing", "see", "seeing"}


def _said_again(toks: list[Tok], i: int) -> bool:
    """Whether "the" at ``i`` opens a new sentence the typist ran on: right after a noun
    (no function word), with its noun and "is"/"are" and a placing word after ("a church
    the church is north of me"; not "the corner the bank is on")."""
    if i == 0 or not toks[i - 1].text.isalpha() or toks[i - 1].text.lower() in FUNCTION_WORDS \
            and toks[i - 1].text.lower() not in KIND_FUNCTION_WORDS:
        return False
    for k in (i + 2, i + 3):
        if k + 1 < len(toks) and toks[k].text.lower() in ("is", "are", "'s") \
                and all(t.text.isalpha() for t in toks[i + 1:k]):
            return toks[k + 1].text.lower() in _PLACING or toks[k + 1].text[:1].isdigit()
    return False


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
        return prev in DIRECTION_CUES or prev[:1].isdigit()
    if low in ("me", "here", "us"):
        return prev in ("of", "to", "from", "opposite", "behind", "beside", "by", "near")
    for phrase in _BARE_ENDS.get(low, ()):
        m = len(phrase)
        if i + 1 >= m and tuple(t.text.lower() for t in toks[i + 1 - m:i + 1]) == phrase:
            # "a nearby cafe": an adjective of the noun after it
            return not (i >= m and toks[i - m].text.lower() in ("a", "an", "the", "some"))
    return False


_BARE_ENDS: dict[str, list[tuple[str, ...]]] = {}
for _phrase in BARE_NEAR:
    _BARE_ENDS.setdefault(_phrase[-1], []).append(_phrase)
del _phrase
