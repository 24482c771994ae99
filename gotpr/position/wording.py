"""How an explanation names a map object: its name, else the everyday word for its kind.

A scene node's ``label`` is its name or its raw tag value ("primary", "service",
"books"), a word for the model. A person reading why an answer is here is told "main
road", "service road", "bookshop": the first everyday word the city's terms give the
tag (:mod:`gotpr.scene.terms`), else the tag value in words.
"""

from __future__ import annotations

try:  # the map terms' word lists, in their own module from terms v8 on
    from gotpr.scene.vocabulary import EVERYDAY as _EVERYDAY_WORDS
except ImportError:
    from gotpr.scene.terms import _EVERYDAY as _EVERYDAY_WORDS


def plain_word(key: str | None, value: str | None) -> str | None:
    """The everyday word for the tag ``key=value`` ("main road" for highway=primary,
    "information board" for tourism=information), else the value in words ("key" for
    a value of "yes"); None without a tag.

    Examples
    --------
    >>> plain_word("highway", "primary"), plain_word("building", "yes")
    ('main road', 'building')
    """
    if not key or value is None or value != value:  # None or NaN
        return None
    words = _EVERYDAY_WORDS.get((str(key), str(value)))
    if words:
        return words[0]
    if str(value) == "yes":
        return str(key).replace("_", " ")
    return str(value).replace("_", " ").strip() or None
