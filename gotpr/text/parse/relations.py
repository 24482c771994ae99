"""Relation phrases found on the token sequence: directions ("to the north of",
"NE of", "the school's north") and undirected proximity ("next to", "opposite").
"""

from __future__ import annotations

from dataclasses import dataclass

from gotpr.scene.geometry import NEAR, coarse_relation
from gotpr.text.parse.names import name_prefix_end
from gotpr.text.parse.words import (
    BARE_NEAR,
    DIRECTION_ABBREV,
    DIRECTION_PREPS,
    DIRECTION_WORDS,
    FINE_KIND,
    GENERIC_NOUNS,
    LOOK_VERBS,
    NEAR_BY_FIRST,
    OBSERVER_POSS,
    REF_POSS,
    SIDE_WORDS,
    UNITS,
)


@dataclass
class Rel:
    """A relation phrase found in the token sequence."""

    relation: str
    start: int
    end: int  # exclusive
    ground: str  # "next" (ground follows), "obs", "ref", "none"
    ground_token: int = -1  # the possessive token when ground == "ref"
    #: The finer kind of a proximity phrase ("across", "corner", "between"), or None.
    kind: str | None = None
    #: Whether the ground is the line crossed ("across Schaanerstrasse").
    crossed: bool = False


def find_relations(doc, low: list[str]) -> list[Rel]:
    """Scan left to right for direction and proximity phrases."""
    rels: list[Rel] = []
    i = 0
    n = len(doc)
    while i < n:
        cand = [r for r in (_match_direction(doc, low, i), _match_near(doc, low, i)) if r]
        if cand:
            best = max(cand, key=lambda r: r.end)
            rels.append(best)
            i = best.end
        else:
            i += 1
    return rels


def _match_direction(doc, low: list[str], i: int) -> Rel | None:
    n = len(doc)
    j = i
    prep = False
    ground, ground_tok = "none", -1
    while j < n and low[j] in DIRECTION_PREPS and j - i < 2:
        prep = True
        j += 1
    if j < n and low[j] == "the":
        j += 1
    elif j < n and low[j] in OBSERVER_POSS:
        ground, j = "obs", j + 1
    elif j < n and low[j] in REF_POSS:
        ground, ground_tok, j = "ref", j, j + 1
    if j >= n:
        return None
    word = doc[j]
    rel = DIRECTION_WORDS.get(low[j])
    abbrev = False
    if rel is None and word.text in DIRECTION_ABBREV:
        rel, abbrev = DIRECTION_ABBREV[word.text], True
    if rel is None:
        return None
    # A capitalised direction word followed by another capitalised word is
    # part of a name ("North Sydney", "East Street"), not a relation.
    if (
        word.text[:1].isupper()
        and j + 1 < n
        and doc[j + 1].text[:1].isupper()
        and doc[j + 1].is_alpha
        and low[j + 1] not in ("of", "from")
    ):
        return None
    if (word.text[:1].isupper() and not prep and j == i and j > 0
            and doc[j - 1].text.rstrip(".").lower() in _STREET_TYPES
            and doc[j - 1].text[:1].isupper()
            and not (j + 1 < n and low[j + 1] in ("of", "from"))):
        # "Dundas Street West", "Queen's Park Cres E": the compass word ends a name
        return None
    if j > 0 and doc[j - 1].tag_ == "POS" and ground == "none":
        # "the school's north": the possessor before "'s" is the ground.
        ground, ground_tok = "possnoun", j - 2
    k = j + 1
    # "north-east", "north east": one diagonal.
    if k + 1 < n and low[k] == "-" and low[k + 1] in DIRECTION_WORDS:
        rel = _diagonal(rel, DIRECTION_WORDS[low[k + 1]])
        k += 2
    elif k < n and low[k] in DIRECTION_WORDS and DIRECTION_WORDS[low[k]] != rel:
        rel = _diagonal(rel, DIRECTION_WORDS[low[k]])
        k += 1
    kind = None
    if k < n and low[k] in SIDE_WORDS:
        if low[k] == "corner" and k + 1 < n and low[k + 1] == "of":
            kind = "corner"  # "on the south-east corner of King and Bay": both streets
        k += 1
    if k < n and low[k] in ("of", "from"):
        if ground in ("none", "possnoun"):
            # An explicit "of" wins: in "a baker's west of me" the "'s" is
            # part of the name, not a possessive of the direction.
            ground, ground_tok = "next", -1
        k += 1
    elif abbrev and not (prep and j > i and low[j - 1] == "the"):
        return None
    elif k < n and doc[k].pos_ in ("NOUN", "PROPN") and low[k] not in GENERIC_NOUNS:
        if ground == "none" and not prep:
            # "the north entrance", "an east-facing shop": a modifier.
            return None
    if not prep and ground == "none" and j > i:
        return None  # "the north" alone
    start = i if (prep or j > i) else j
    return Rel(relation=rel, start=start, end=k, ground=ground, ground_token=ground_tok,
               kind=kind if ground == "next" else None)


#: Street type words a compass word may follow inside a name ("King Street West").
_STREET_TYPES = {"street", "avenue", "road", "crescent", "boulevard", "drive", "lane",
                 "place", "parade", "terrace", "court", "highway", "parkway", "way", "row",
                 "circle", "st", "av", "ave", "rd", "cres", "blvd", "dr", "pl", "ln", "hwy",
                 "pde", "tce", "ct", "pkwy"}


def _diagonal(first: str, second: str) -> str:
    """"north" + "east" -> "northeast"; a second word on the same axis is ignored."""
    ns = {"north", "south"}
    if first in ns and second not in ns and second in ("east", "west"):
        return first + second
    if second in ns and first in ("east", "west"):
        return second + first
    return first


#: Words after "under" that make it no place: a distance's hedge ("under a minute") or a
#: state ("a road under construction").
_NOT_UNDER = {"half", "about", "construction", "repair", "repairs", "renovation",
              "maintenance", "way", "cover"}


def _match_near(doc, low: list[str], i: int) -> Rel | None:
    n = len(doc)
    if name_prefix_end(doc, i) > i:
        return None
    for phrase in NEAR_BY_FIRST.get(low[i], ()):
        m = len(phrase)
        if i + m > n:
            continue
        ground, ground_tok = "next", -1
        ok = True
        for off, word in enumerate(phrase):
            tok = low[i + off]
            if word == "POSS":
                if tok in OBSERVER_POSS:
                    ground = "obs"
                elif tok in REF_POSS:
                    ground, ground_tok = "ref", i + off
                else:
                    ok = False
                    break
            elif tok != word:
                ok = False
                break
        if not ok:
            continue
        if phrase in BARE_NEAR:
            ground = "none"
        first = doc[i]
        if phrase == ("by",) and i > 0 and doc[i - 1].tag_ == "VBN":
            continue  # passive agent: "run by the council"
        if phrase == ("at",) and i > 0 and low[i - 1] in LOOK_VERBS:
            continue
        if phrase == ("at",) and low[i + 1:i + 2] == ["least"]:
            continue  # "at least 60 m": a distance's hedge
        if phrase == ("under",) and i + 1 < n and (
                doc[i + 1].like_num or low[i + 1] in _NOT_UNDER
                or low[i + 1] in ("a", "an") and low[i + 2:i + 3] and low[i + 2] in UNITS):
            continue  # "under 50 m", "a road under construction": no place
        if phrase[-1] == "front" and i + m < n and low[i + m] == "of":
            continue  # "in front of" is the longer phrase
        if phrase == ("ahead",) and i + 1 < n and low[i + 1] == "of":
            continue
        if phrase == ("through",) and i > 0 and low[i - 1] in ("a", "an", "the", "no"):
            continue  # "a through road"
        if m == 1 and first.pos_ not in ("ADP", "ADV", "SCONJ", "ADJ", "VERB"):
            continue  # e.g. "in" inside a name tagged PROPN
        kind, crossed = FINE_KIND.get(phrase, (None, False))
        return Rel(relation=NEAR if kind is None else coarse_relation(kind), start=i,
                   end=i + m, ground=ground, ground_token=ground_tok, kind=kind,
                   crossed=crossed)
    return None
