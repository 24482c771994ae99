"""Street names as people type them: German "-straße" and English suffixes.

Private to :mod:`gotpr.text.describe.lexicon` (which re-exports :func:`is_way_name` and
:func:`street_name_variants`).
"""

from __future__ import annotations

import re


def is_way_name(tag_key: str | None) -> bool:
    """Whether a named feature of this key is a street or path (gets street-name variants)."""
    return (tag_key or "") in ("highway", "cycleway")


# German street suffixes as people type them: full, without the sharp s, abbreviated.
_STRASSE = re.compile(r"(?i)(stra(?:ß|ss)e|str\.)$")
_STRASSE_WORD = re.compile(r"(?i)\s+(stra(?:ß|ss)e|str\.)$")
_ENGLISH_SUFFIXES: dict[str, tuple[str, ...]] = {
    "Street": ("St", "St.", "street"),
    "Avenue": ("Ave", "Ave.", "avenue"),
    "Road": ("Rd", "Rd.", "road"),
    "Boulevard": ("Blvd", "boulevard"),
    "Drive": ("Dr", "drive"),
    "Lane": ("Ln", "lane"),
    "Place": ("Pl", "place"),
    "Square": ("Sq", "square"),
    "Crescent": ("Cres", "crescent"),
    "Terrace": ("Tce", "terrace"),
    "Court": ("Ct", "court"),
    "Parade": ("Pde",),
    "Highway": ("Hwy",),
}


def street_name_variants(name: str) -> tuple[str, ...]:
    """Spellings of a street name as people write them, the map's own first.

    ``Kaiserstraße`` -> Kaiserstraße, Kaiserstrasse, Kaiserstr., Kaiser Street;
    ``Queen Street West`` -> Queen Street West, Queen St West, Queen street West.
    Names without a known suffix come back alone.
    """
    name = name.strip()
    out = [name]
    m = _STRASSE_WORD.search(name)
    if m:  # "Karl Straße" (separate word)
        stem = name[: m.start()]
        out += [f"{stem} Strasse", f"{stem} Str.", f"{stem} Street", f"{stem}straße"]
    else:
        m = _STRASSE.search(name)
        if m and m.start() > 0:  # "Kaiserstraße" (compound)
            stem = name[: m.start()]
            out += [f"{stem}strasse", f"{stem}str.", f"{stem} Street", f"{stem} Straße"]
    words = name.split(" ")
    for i, word in enumerate(words):
        if i > 0 and word in _ENGLISH_SUFFIXES:
            for alt in _ENGLISH_SUFFIXES[word]:
                out.append(" ".join([*words[:i], alt, *words[i + 1 :]]))
            break
    # Keep order, drop repeats (a stem that already ended oddly can repeat).
    return tuple(dict.fromkeys(v for v in out if v.strip()))
