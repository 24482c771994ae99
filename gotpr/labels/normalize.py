"""Spelling normalisation of labels, shared by every comparison of label strings.

Normalisation deals with spelling, not meaning: it knows a few street and saint
abbreviations but no synonym list ("car park" and "parking" are left to the sentence
model). The lexical scores (:mod:`gotpr.labels.lexical`), the text the sentence model
embeds (:func:`embedding_text`) and BM25's tokens all read labels through it.
"""

from __future__ import annotations

import functools
import re
import unicodedata

from unidecode import unidecode

from gotpr.text.parse_quality import ARTICLES

#: Words that only say "one of a chain" and are dropped at the end of a label.
_GENERIC_TAIL = frozenset({"branch", "outlet", "location"})
_WORD_MAP = {
    "strasse": "street",
    "str": "street",
    "sankt": "saint",
    "ave": "avenue",
    "rd": "road",
}
#: Street type and compass abbreviations, read only where a street name has them: at
#: its end, or before a compass tail ("Queen's Park Cres E", "Curtin Pl"); elsewhere
#: "Dr" is a doctor and "Pl" may be a Platz.
_TYPE_ABBREVIATIONS = {
    "cres": "crescent", "pl": "place", "ln": "lane", "dr": "drive", "blvd": "boulevard",
    "pde": "parade", "hwy": "highway", "tce": "terrace", "sq": "square", "ct": "court",
    "expy": "expressway", "expwy": "expressway", "pkwy": "parkway", "cct": "circuit",
    "esp": "esplanade", "av": "avenue",
}
_COMPASS_ABBREVIATIONS = {"w": "west", "e": "east", "n": "north", "s": "south"}
#: The type words a compass abbreviation may follow.
_STREET_TYPES = frozenset({"street", "road", "avenue", *_TYPE_ABBREVIATIONS.values()})
_APOSTROPHES = "'\u2019\u2018`\u00b4"
_POSSESSIVE = re.compile(rf"[{_APOSTROPHES}]s\b")
_APOSTROPHE = re.compile(rf"[{_APOSTROPHES}]")
_NON_ALNUM = re.compile(r"[^0-9a-z]+")
_COMPOUND_STRASSE = re.compile(r"^([a-z]{3,})(strasse|str)$")


@functools.lru_cache(maxsize=65536)
def normalize_label(label: str) -> str:
    """Spelling-normalised form of a label for lexical comparison.

    Unicode NFKC, transliteration to ASCII (accents stripped, ``ß`` to
    ``ss``), case folding, possessive ``'s`` dropped, punctuation and hyphens
    to spaces, leading articles and a generic trailing word ("branch")
    dropped, ``St.`` read as *saint* at the start of a name and *street*
    elsewhere, and German ``-straße``/``-str.`` compounds split into
    ``<name> street``.

    Parameters
    ----------
    label
        Any label, map or text.

    Returns
    -------
    str
        Space-separated lowercase ASCII tokens (may be empty).

    Examples
    --------
    >>> normalize_label("Karl-Wilhelm-Straße")
    'karl wilhelm street'
    >>> normalize_label("St. Mary's")
    'saint mary'
    >>> normalize_label("the Sparkasse branch")
    'sparkasse'
    """
    text = unidecode(unicodedata.normalize("NFKC", label)).casefold()
    text = _POSSESSIVE.sub("", text)
    text = _APOSTROPHE.sub("", text)
    tokens = _NON_ALNUM.sub(" ", text).split()
    out: list[str] = []
    for i, tok in enumerate(tokens):
        if tok == "st":
            # "St. Mary" is a saint; "Main St" and a lone "St" are streets.
            out.append("saint" if i == 0 and len(tokens) > 1 else "street")
            continue
        compound = _COMPOUND_STRASSE.match(tok)
        if compound:
            out.extend((compound.group(1), "street"))
            continue
        out.append(_WORD_MAP.get(tok, tok))
    _expand_street_end(out)
    while len(out) > 1 and out[0] in ARTICLES:
        out.pop(0)
    while len(out) > 1 and out[-1] in _GENERIC_TAIL:
        out.pop()
    return " ".join(out)


def _expand_street_end(out: list[str]) -> None:
    """Spell out a street type and a compass tail abbreviated at the end of a name, in
    place: ``queen street w`` -> ``queen street west``, ``curtin pl`` -> ``curtin place``."""
    if len(out) < 2:
        return
    last = len(out) - 1
    if out[last] in _COMPASS_ABBREVIATIONS and len(out) > 2:
        typed = _TYPE_ABBREVIATIONS.get(out[last - 1], out[last - 1])
        if typed in _STREET_TYPES:
            out[last - 1] = typed
            out[last] = _COMPASS_ABBREVIATIONS[out[last]]
        return
    out[last] = _TYPE_ABBREVIATIONS.get(out[last], out[last])


def embedding_text(label: str) -> str:
    """Text fed to the sentence model for ``label``: its normalised form.

    Spelling variants of one name share one vector this way; an empty
    normalised form falls back to the stripped label.
    """
    return normalize_label(label) or label.strip()
