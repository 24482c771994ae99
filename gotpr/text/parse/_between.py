"""What lies between two tokens of a clause: fillers, a verb of being, connectors.

Private to :mod:`gotpr.text.parse.link`: the tests by which linking decides whether a
relation phrase continues the one before it (:func:`only_filler`,
:func:`copula_between`), whether the object after a phrase is its figure
(:func:`existential`, :func:`fronted`, :func:`own_phrase`) and whether units form one
list (:func:`only_connectors`).
"""

from __future__ import annotations

from gotpr.text.parse.relations import Rel
from gotpr.text.parse.units import Unit
from gotpr.text.parse.words import CONNECTORS, HEDGES, LIST_FILLERS, UNITS


def only_filler(doc, low: list[str], start: int, end: int) -> bool:
    """Whether only distance or degree words (or nothing) lie between two tokens."""
    between = low[start:end]
    return all(w in HEDGES or w in UNITS or doc[start + k].like_num or w == "-"
               or w in ("right", "directly", "straight", "then", "down", "up", "along",
                        "away", "off", "over", "walk", "walking", "drive")
               for k, w in enumerate(between))


#: Verbs of being that join a subject to its relation phrase ("the cafe ... is north of").
_COPULAS = {"is", "are", "'s", "was", "lies", "stands", "sits", "lie", "stand", "sit"}


def copula_between(doc, low: list[str], start: int, end: int) -> bool:
    """Whether a verb of being and otherwise only fillers lie between two tokens."""
    between = low[start:end]
    k = next((k for k, w in enumerate(between) if w in _COPULAS), None)
    return (k is not None and all(w == "," for w in between[:k])
            and only_filler(doc, low, start + k + 1, end))


def existential(low: list[str], start: int, u: Unit) -> bool:
    """"Opposite the church there is a bakery": a verb of being before the object."""
    return any(w in ("there", "is", "are", "'s", "stands", "lies", "sits", "you")
               for w in low[start:u.start])


def fronted(low: list[str], rel: Rel, ground: list[Unit], c_start: int, ground_end: int,
            u: Unit) -> bool:
    """"on my left a supermarket", "behind me a hotel", "and just beyond it a school": a
    proximity phrase of the speaker (or of a thing just named) opening an item, and
    right after it the object it places."""
    return ((rel.ground in ("obs", "none") or bool(ground) and all(g.kind in ("obs", "ref")
                                                                   for g in ground))
            and _opens_item(low, rel.start, c_start)
            and u.start - ground_end <= 3
            and all(w in ("a", "an", "the", "is", "are", "'s", "there", ",") for w in
                    low[ground_end:u.start]))


def _opens_item(low: list[str], i: int, c_start: int) -> bool:
    """Whether token ``i`` opens its clause or a list item, degree words apart."""
    while i > c_start and low[i - 1] in ("just", "right", "directly", "then", "and"):
        if low[i - 1] == "and":
            return True
        i -= 1
    return i == c_start or low[i - 1] in (",", ";")


def own_phrase(u: Unit, nxt_rel: int, doc, low: list[str], ground_end: int) -> bool:
    """Whether ``u`` is a new list item whose own relation phrase follows it."""
    return (only_filler(doc, low, u.end, nxt_rel) and nxt_rel > u.end - 1
            and any(w in CONNECTORS for w in low[ground_end:u.start]))


def only_connectors(low: list[str], start: int, end: int, joiners=None) -> bool:
    between = low[start:end]
    joiners = CONNECTORS if joiners is None else joiners
    return (bool(between) and any(w in joiners for w in between)
            and all(w in joiners or w in LIST_FILLERS for w in between))
