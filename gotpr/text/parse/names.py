"""Capitalised prepositions that open German street and place names ("Am Steinacker")."""

from __future__ import annotations

from gotpr.text.parse.words import ENGLISH_TOO, NAME_ARTICLES, NAME_PREPS


def name_prefix_end(doc, i: int) -> int:
    """End of a name-opening preposition at ``i`` ("An den" in "An den Rotmainauen"),
    or ``i`` when there is none."""
    if doc[i].text not in NAME_PREPS:
        return i
    j = i + 1
    while j < len(doc) and doc[j].lower_ in NAME_ARTICLES and j - i <= 2:
        j += 1
    if j == i + 1 and doc[i].text in ENGLISH_TOO:
        return i  # "In Vaduz", "An old church": English, unless an article follows
    if j < len(doc) and doc[j].text[:1].isupper() and doc[j].is_alpha and doc[j].text != "I":
        return j
    return i
