"""Distances and degree words ("about 30 m", "25m", "a few metres", "a bit") as token spans."""

from __future__ import annotations

import re

from gotpr.text.parse.words import DEGREE_SEQ, FRACTIONS, HEDGES, NUMBER_WORDS, UNIT_M, UNITS


def _value(w: str) -> float | None:
    w = w.rstrip(".")
    try:
        return float(w)
    except ValueError:
        return float(NUMBER_WORDS[w]) if w in NUMBER_WORDS else None


def _number(tokens: list[str]) -> float | None:
    """The number the last number tokens say: one ("30", "fifty") or several spelt out
    ("two hundred", "a couple hundred", "twenty-five", "one hundred and fifty")."""
    values: list[float] = []
    words: list[str] = []
    for w in reversed(tokens):
        v = _value(w)
        if v is not None:
            values.append(v)
            words.append(w)
        elif w in ("-", "and") and values and words[-1] in NUMBER_WORDS:
            words.append(w)  # "twenty-five", "hundred and fifty"
        elif values:
            break  # ("a couple of": the words after the number are passed over)
    while words and words[-1] in ("-", "and"):
        words.pop()
    if not values:
        return None
    return _spelt(words[::-1]) or values[0]


def _spelt(words: list[str]) -> float | None:
    """"two hundred and fifty" -> 250: number words read as one number, or None where
    they are no such run (one word, digits, or a range "20 - 30")."""
    if len(words) < 2 or not all(w in NUMBER_WORDS or w in ("-", "and") for w in words):
        return None
    total = part = 0.0
    last = None
    for w in words:
        if w in ("-", "and"):
            continue
        v = 2.0 if w == "couple" else float(NUMBER_WORDS[w])  # "a couple hundred"
        if w in _SCALES:
            part = max(part, 1.0) * v
            if v >= 1000:
                total, part = total + part, 0.0
        elif last is not None and last not in _SCALES and not (last in _TENS and v < 10):
            return None  # "two three": no one number
        else:
            part += v
        last = w
    return total + part


#: Number words that multiply what is said before them.
_SCALES = {"hundred", "thousand"}
#: Tens a unit may follow ("twenty-five").
_TENS = {"twenty", "thirty", "forty", "fifty", "sixty", "seventy", "eighty", "ninety"}


def _hedged_start(doc, low: list[str], i: int, numbers: bool = False) -> int:
    """First token of the hedges ("about", "maybe a few") and, with ``numbers``, the
    numbers right before token ``i``."""
    j = i - 1
    hedged = False  # a number before a hedge is no part of it ("one about 20 m south")
    while j >= 0 and (low[j] in HEDGES or numbers and not hedged
                      and (doc[j].like_num or low[j] == "-" or low[j] == "and" and j > 0
                           and low[j - 1] in _SCALES and low[j + 1] in NUMBER_WORDS)
                      or low[j] == "least" and j > 0 and low[j - 1] == "at"):
        if low[j] == "other" and j > 0 and low[j - 1] == "the":
            break  # "the other roughly 30 m west": the other one
        hedged = hedged or low[j] in HEDGES and low[j] not in ("or", "to")
        j -= 2 if low[j] == "least" else 1
    return j + 1


#: Words after a distance that leave it a distance: "50 m or more", "30 m plus".
_AFTER = (("or", "more"), ("or", "so"), ("or", "further"), ("or", "farther"), ("plus",),
          ("+",))


def _after_end(low: list[str], end: int) -> int:
    """The end of a distance span that ends at ``end``, taking "or more" after it: a
    lower bound is read as the distance itself."""
    for seq in _AFTER:
        if tuple(low[end:end + len(seq)]) == seq:
            return end + len(seq)
    return end


#: Units said with "a" for one of them ("a mile", "a block").
_ONE_UNITS = {"mile", "kilometre", "kilometer", "block"}


def _fraction(doc, low: list[str], i: int) -> tuple[int, float] | None:
    """A fraction before the unit at ``i`` ("a quarter mile", "half a mile", "three
    quarters of a mile"): the span's first token and the number of units, or None."""
    j = i - 1
    while j >= 0 and low[j] in ("a", "an", "of"):
        j -= 1
    if j < 0 or low[j] not in FRACTIONS:
        return None
    value = FRACTIONS[low[j]]
    if j > 0 and (doc[j - 1].like_num or low[j - 1] in NUMBER_WORDS):
        count = _number(low[j - 1:j])
        if count is not None:
            value, j = value * count, j - 1
    return _hedged_start(doc, low, j), value


def distance_spans(doc, low: list[str]) -> list[tuple[int, int, float | None]]:
    """Distances and degrees ("about 30 m", "a few metres", "a bit") as token spans
    ``(start, end, metres)``; ``metres`` is None for a degree word. They are never
    part of an object's label and no object of their own; a distance next to a
    relation to the speaker says how far the object is."""
    out: list[tuple[int, int, float | None]] = []
    n = len(doc)
    for i in range(n):
        m = re.fullmatch(r"(\d+(?:\.\d+)?)(m|km|ft|yds?|mi)\.?", low[i])
        fraction = _fraction(doc, low, i) if low[i] in UNITS else None
        if fraction is not None:
            start, value = fraction
            out.append((start, i + 1, value * UNIT_M[low[i]]))
        elif low[i] in UNITS and i > 0 and (doc[i - 1].like_num or low[i - 1] in
                                           ("few", "couple", "of", "several")):
            if low[i] == "steps" and not doc[i - 1].like_num and low[i - 1] != "few":
                continue  # "a couple of steps" may be stairs
            start = _hedged_start(doc, low, i, numbers=True)
            value = _number(low[start:i])
            out.append((start, i + 1, value * UNIT_M[low[i]] if value is not None else None))
        elif low[i] in _ONE_UNITS and i > 0 and low[i - 1] in ("a", "an"):
            # "a mile north", "a block east": one of the unit ("a foot" may be a footpath)
            out.append((_hedged_start(doc, low, i), i + 1, UNIT_M[low[i]]))
        elif m:  # "25m", "40yds": one token
            unit = {"m": 1.0, "km": 1000.0, "ft": 0.3, "mi": 1609.0}.get(m.group(2), 0.9)
            out.append((_hedged_start(doc, low, i), i + 1, float(m.group(1)) * unit))
    taken = {k for a, b, _ in out for k in range(a, b)}
    for i in range(n):
        if i in taken:
            continue
        for seq in DEGREE_SEQ:
            if tuple(low[i:i + len(seq)]) == seq:
                out.append((i, i + len(seq), None))
                break
    out = [(a, _after_end(low, b), v) if v is not None else (a, b, v) for a, b, v in out]
    return sorted(out)
