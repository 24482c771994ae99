"""A name and its kind said apart by commas: "Near the CIAM, the water interpretation
centre, about 50 m west of me", "I'm outside Billa, the supermarket, a bank opposite", and
the kind first: "a church, St Mary's, is north", "supermarket: Billa, 30 m south" (a
spaced dash is a comma by then: "the square - Kauppatori - is east").

Private to :mod:`gotpr.text.parse._rewrite`. The phrase after the name names the same
thing again by its kind; read apart it made two objects, the name placed by the phrase
before it and the kind by the one after. Written as one ("the CIAM water interpretation
centre") it is one object with the name and the kind, that both phrases place. Only a
capitalised name (or one of the city's) followed by "the" and a few lower-case words
ending in one of the city's kind words, closed by a comma or the end, is read so; a
list ("Lidl, the bakery, the bank and ...") and a clause ("Billa, the bakery is north")
are left.
"""

from __future__ import annotations

from gotpr.text.parse._spelling import FUNCTION_WORDS
from gotpr.text.parse._tokens import Tok
from gotpr.text.parse.words import DIRECTION_WORDS, UNITS

#: The most words the kind phrase may have ("the old water interpretation centre").
_MAX_WORDS = 4
#: Tokens that end the sentence the kind phrase may close.
_ENDS = {".", "!", "?", ";"}
#: Tokens after the closing comma that make the kind phrase a list's item: a joiner, or
#: an article with a joiner later in the sentence.
_JOINS = {"and", "or", "&"}
_ARTICLES = {"the", "a", "an"}


def apposed(toks: list[Tok], kinds: frozenset[str]) -> list[Tok]:
    """``toks`` with each "Name, the <kind>," written as "Name <kind>,"."""
    out = list(toks)
    i = 1
    while i + 2 < len(out):
        if out[i].text == "," and out[i + 1].text.lower() == "the" \
                and out[i - 1].text.lower() in kinds:
            one = _one_end(out, i + 2)
            if one is not None:
                # "the pharmacy, the big one, is north": the same thing said again
                if one < len(out) and out[one].text == "," and one + 1 < len(out) \
                        and out[one + 1].text.lower() in _VERBS:
                    one += 1
                del out[i:one]
                continue
        if out[i].text in (",", ":") and out[i - 1].text.lower() in kinds:
            done = _kind_then_name(out, i)
            if done is not None:
                out = done
                continue
        if out[i].text == "," and out[i + 1].text.lower() == "the" and _name(out, i - 1):
            end = _kind_end(out, i + 2, kinds)
            if end is not None:
                out[i + 2] = Tok(out[i + 2].text, " ", out[i + 2].name, out[i + 2].retag,
                                 out[i + 2].whole, out[i + 2].noun)
                del out[i:i + 2]
                i = end - 2
        i += 1
    return out


def _name(toks: list[Tok], k: int) -> bool:
    """Whether token ``k`` ends a name: one of the city's, or capitalised and not the
    first word of its sentence."""
    t = toks[k]
    if t.name:
        return True
    if not t.text[:1].isupper() or t.text.lower() in FUNCTION_WORDS \
            or t.text.lower() in DIRECTION_WORDS:
        return False
    if k == 0 or toks[k - 1].text in _ENDS:
        # a sentence's first word: a name unless an English word opens the sentence
        return t.text.lower() not in _NOT_KIND and t.text.lower() not in _OPENERS \
            and t.text[1:].islower() is not False and not t.text.isupper() or t.name
    return toks[k - 1].text not in (",", ":")


#: Capitalised first words of a sentence that are no name.
_OPENERS = {"here", "there", "now", "then", "also", "yes", "no", "ok", "okay", "well",
            "so", "behind", "opposite", "beside", "left", "right", "straight", "ahead",
            "outside", "inside", "past", "after", "before", "up", "down", "across", "along",
            "lol", "hi", "hello", "sorry", "um", "uh", "hmm", "oh"}
#: The most words between "the" and "one" ("the big old one").
_ONE_WORDS = 3
#: Words after "the big one," that make its closing comma the clause's break.
_VERBS = {"is", "was", "are", "'s", "stands", "sits"}


def _one_end(toks: list[Tok], j: int) -> int | None:
    """The index after "<adjectives> one" starting at ``j`` when a comma or the
    sentence's end closes it, else None."""
    k = j
    while k < len(toks) and k - j < _ONE_WORDS and _kind_word(toks[k]) \
            and toks[k].text != "one":
        k += 1
    if k >= len(toks) or toks[k].text != "one":
        return None
    k += 1
    if k == len(toks) or toks[k].text in _ENDS or toks[k].text == ",":
        return k
    return None


def _kind_end(toks: list[Tok], j: int, kinds: frozenset[str]) -> int | None:
    """The index of the comma (or end) closing a kind phrase that starts at ``j``."""
    k = j
    while k < len(toks) and k - j < _MAX_WORDS and _kind_word(toks[k]):
        k += 1
    if k == j or toks[k - 1].text not in kinds:
        return None
    if k == len(toks) or toks[k].text in _ENDS:
        return k
    if toks[k].text != ",":
        return None
    rest = [t.text.lower() for t in toks[k + 1:]]
    rest = rest[:next((n for n, w in enumerate(rest) if w in _ENDS), len(rest))]
    if rest[:1] and (rest[0] in _JOINS or rest[0] in _ARTICLES
                     and not _JOINS.isdisjoint(rest)):
        return None  # "Lidl, the bakery, the bank and the school": a list
    return k


#: Words that end a kind phrase: a verb, a preposition, a conjunction.
_NOT_KIND = {"and", "or", "is", "are", "was", "were", "of", "to", "in", "on", "at", "near",
             "by", "with", "from", "i", "me", "you", "it", "which", "that", "where", "just",
             "right", "about", "there", "here", "opposite", "behind", "next", "across"}


def _kind_word(t: Tok) -> bool:
    w = t.text
    return (not t.name and w.islower() and w.replace("-", "").isalpha()
            and w not in _NOT_KIND and w not in DIRECTION_WORDS and w not in UNITS)


#: Endings of street names: a street said after a kind of another sort is a second thing
#: ("near the church, Maximilianstrasse, ..."), no name of the first.
_STREET_ENDS = ("strasse", "straße", "str", "gasse", "weg", "platz", "allee", "street",
                "road", "avenue", "lane", "katu", "tie", "kuja", "carrer", "avinguda")
_WAY_KINDS = {"street", "road", "lane", "avenue", "square", "way", "path", "alley"}
#: The most words of a name said after its kind.
_NAME_WORDS = 4


def _kind_then_name(toks: list[Tok], i: int) -> list[Tok] | None:
    """``toks`` with "<kind>, Name," (comma or colon at ``i``) written as "Name <kind>,",
    or None when the words there are no kind followed by its name."""
    start = i - 1
    while start > 0 and i - start < _MAX_WORDS and _kind_word(toks[start - 1]):
        start -= 1
    if start > 0 and toks[start - 1].text.lower() not in _ARTICLES | {"my", "this", "that"} \
            and toks[start - 1].text not in _ENDS | {",", ":"}:
        return None
    e = i + 1
    while e < len(toks) and e - i <= _NAME_WORDS and _name_word(toks[e]):
        e += 1
        if toks[e - 1].whole:
            break  # one of the city's names, whole
    if e == i + 1:
        return None
    if toks[i - 1].text.lower() not in _WAY_KINDS and any(
            t.text.lower().endswith(_STREET_ENDS) for t in toks[i + 1:e]):
        return None
    if e < len(toks) and toks[e].text not in _ENDS and toks[e].text != "," \
            and toks[e].text.lower() not in _VERBS:
        return None  # "the bakery, Billa and Spar ...": no name of the bakery alone
    if e < len(toks) and toks[e].text == ",":
        rest = [t.text.lower() for t in toks[e + 1:]]
        rest = rest[:next((n for n, w in enumerate(rest) if w in _ENDS), len(rest))]
        if rest[:1] and (rest[0] in _JOINS or rest[0] in _ARTICLES
                         and not _JOINS.isdisjoint(rest) or _name_word(toks[e + 1])):
            return None  # "a bakery, Billa, Spar and a bank": a list
        if rest[:1] and rest[0] in _VERBS:
            e += 1  # "a church, St Mary's, is north": the comma closed the aside
            name = toks[i + 1:e - 1]
            tail = toks[e - 1:]
            tail[0] = Tok(tail[0].text, " ", tail[0].name, tail[0].retag, tail[0].whole,
                          tail[0].noun)
            return _joined(toks, start, i, name, tail)
    return _joined(toks, start, i, toks[i + 1:e], toks[e:])


def _joined(toks: list[Tok], start: int, i: int, name: list[Tok],
            tail: list[Tok]) -> list[Tok]:
    first = name[0]
    name = [Tok(first.text, toks[start].space or (" " if start else ""), first.name,
                first.retag, first.whole, first.noun)] + name[1:]
    kind = [Tok(t.text, t.space or " ", t.name, t.retag, t.whole, t.noun)
            for t in toks[start:i]]
    kind[0] = Tok(kind[0].text, " ", kind[0].name, kind[0].retag, kind[0].whole,
                  kind[0].noun)
    return toks[:start] + name + kind + tail


def _name_word(t: Tok) -> bool:
    """Whether ``t`` may be a word of a name said after its kind."""
    if t.name:
        return True
    w = t.text
    return (w[:1].isupper() and w.lower() not in FUNCTION_WORDS
            and w.lower() not in DIRECTION_WORDS and w.lower() not in _OPENERS
            and w.lower() not in _NOT_KIND and w not in ("I", "I'm"))
