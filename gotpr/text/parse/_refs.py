"""Road numbers ("B 85", "the KU 18 road", "CG-1", "Hwy 2"): read as names.

Private to :mod:`gotpr.text.parse.api`. spaCy reads the number of "the B 85" as a count
and "CG-1" as a foreign word; the labels drop both, which leaves a road called "B" or no
name at all. :func:`refs_are_proper` tags the letters and the number of a road number as
proper nouns before the phrases are read, so that the label keeps them as the road's
name, written as typed ("B 85", "KU 18 road", "CG-1 main road", "Highway 2").
"""

from __future__ import annotations

import re

from gotpr.text.parse.words import UNITS

#: A road number typed as one word: "CG-1", "B85", "A5", "M4".
_GLUED = re.compile(r"[A-Z]{1,3}-?\d{1,4}[a-z]?")
#: The letters of a road number typed apart from its number: "B", "KU", "CG".
_LETTERS = re.compile(r"[A-Z]{1,3}")
_NUMBER = re.compile(r"\d{1,4}[a-z]?")
#: Words a road's number follows, whatever their case.
_ROUTE_WORDS = {"highway", "hwy", "route", "rte", "autobahn", "bundesstraße", "motorway"}
#: Words right before "A 5" or "I 5" that make it a road, not the article or "I".
_BEFORE_ROAD = {"the", "on", "onto", "off", "along", "near", "by", "of", "from", "to", "via",
                "at", "under", "over", "beside", "past", "cross", "crossing", "and", "&", "/"}
#: Words after the number that make it a count or a measure ("A 5 min walk").
_NOT_AFTER = UNITS | {"minutes", "mins", "min", "ish", "or", "to", "-", "%", "am", "pm",
                      "o'clock", "times", "people", "cars", "of", "x"}


def refs_are_proper(doc) -> None:
    """Tag the words of the road numbers in ``doc`` as proper nouns (in place)."""
    for tok in doc:
        if _GLUED.fullmatch(tok.text) and not tok.text[:1].isdigit() \
                and any(c.isdigit() for c in tok.text) and _fits_after(doc, tok.i + 1):
            _proper(tok)
            continue
        if tok.i + 1 >= len(doc) or tok.whitespace_ == "":
            continue
        num = doc[tok.i + 1]
        if not _NUMBER.fullmatch(num.text) or not _fits_after(doc, tok.i + 2):
            continue
        if tok.lower_ in _ROUTE_WORDS:
            _proper(tok)
            _proper(num)
        elif _LETTERS.fullmatch(tok.text):
            prev = doc[tok.i - 1].lower_ if tok.i else ""
            if len(tok.text) == 1 and prev not in _BEFORE_ROAD:
                continue  # "A 5 storey block", "I 5 metres ..." at a sentence's start
            if tok.text in ("A", "I") and prev in ("", "and", "&", "/"):
                continue
            _proper(tok)
            _proper(num)


def _fits_after(doc, k: int) -> bool:
    return k >= len(doc) or doc[k].lower_ not in _NOT_AFTER


def _proper(tok) -> None:
    tok.tag_ = "NNP"
    tok.pos_ = "PROPN"
