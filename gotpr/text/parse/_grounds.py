"""The ground of a relation phrase, the lists of figures and grounds, and their nodes.

Private to :mod:`gotpr.text.parse.link`: which units after a phrase are its ground
(:func:`ground`, or none where a generic noun fills it: :func:`vague_ground`; two names
by a slash: :func:`slashed`), the list members joined to a figure before or after a
phrase (:func:`group_backward`, :func:`group_forward`), and the graph node a unit
stands for, pronouns included (:func:`resolve`).
"""

from __future__ import annotations

from gotpr.scene.geometry import NEAR
from gotpr.text.parse._between import only_connectors, only_filler
from gotpr.text.parse.builder import Builder
from gotpr.text.parse.relations import Rel
from gotpr.text.parse.units import Unit
from gotpr.text.parse.words import (
    BACKWARD_JOINERS,
    CONNECTORS,
    DIRECTION_WORDS,
    GENERIC_NOUNS,
    SENTENCE_PUNCT,
)


def ground(rel: Rel, c_units, all_units, doc, low, limit: int) -> tuple[list[Unit], int]:
    """Ground units of a relation and the token index where they end."""
    if rel.ground == "obs":
        return [Unit("obs", rel.start, rel.end, rel.start)], rel.end
    if rel.ground == "ref":
        t = rel.ground_token
        return [Unit("ref", t, t + 1, t, label=low[t])], rel.end
    if rel.ground == "possnoun":
        owner = [u for u in all_units if u.start <= rel.ground_token < u.end]
        return owner[:1], rel.end
    if rel.ground != "next":
        return [], rel.end
    # "here" right after the phrase is the observer ("north of here").
    if rel.end < len(doc) and low[rel.end] == "here":
        return [Unit("obs", rel.end, rel.end + 1, rel.end)], rel.end + 1
    follow = [u for u in c_units if rel.end <= u.start < min(limit, rel.end + 4)]
    if not follow or "," in low[rel.end:follow[0].start]:
        # "crossing right outside, traffic lights 10 m west": the next item is no ground
        return [], rel.end
    first = follow[0]
    group = [first]
    if first.kind == "obj" or (rel.kind == "between" and first.kind == "obs"):
        # "past it, and a side street to the east": a pronoun ground takes no list.
        rest = [u for u in c_units if u.start >= first.end and u.start < limit]
        group += _conj_followers(first, rest, doc, low)
        # a phrase starts at ``limit`` unless the clause ends there ("I'm next to a bench
        # and a tree."): then the list is the ground whole
        phrase_next = limit < len(low) and low[limit] not in SENTENCE_PUNCT \
            and not doc[limit].is_sent_start
        if rel.kind not in ("corner", "between") and len(group) > 1 and phrase_next \
                and limit >= group[-1].end and (
                    only_filler(doc, low, group[-1].end, limit)
                    or all(w in ("to", "the", "towards") for w in low[group[-1].end:limit])):
            # "a pitch across the river and woods up behind me to the south": the last
            # item has a phrase of its own right after it, so it starts a new item, with
            # the items "and" joins to it ("by the station, tracks and platforms se of me")
            cut = len(group) - 1
            while cut > 1 and "," not in low[group[cut - 1].end:group[cut].start]:
                cut -= 1
            group = group[:cut]
    if rel.kind in ("corner", "between") or slashed(first, c_units, low):
        # Two grounds, joined by "and" (or "/": "Bay / King"): in "between two main
        # roads, a car park to the southwest" the car park is the next item, not the
        # second side.
        nxt = slashed(first, c_units, low)
        if nxt is not None:
            group = [first, nxt]
        elif len(group) > 1 and any(w in ("and", "&") for w in low[group[0].end:group[1].start]):
            group = group[:2]
        elif first.kind == "obj" and (second := next(
                (u for u in c_units if u.start >= first.end and u.start < limit), None)) \
                and second.kind == "obj" and low[first.end:second.start] in (
                    ["and"], ["and", "the"], ["and", "a"], ["&"], ["&", "the"]):
            group = [first, second]  # "between the bank and the pub, bus stop 20 m north"
        else:
            group = group[:1]
    return group, group[-1].end


#: Words between a relation and a generic ground noun ("on both sides", "at the far end").
_VAGUE_DETS = {"the", "a", "an", "both", "either", "each", "every", "all", "one", "other",
               "this", "that", "two", "far", "near", "opposite", "same"}


def vague_ground(doc, low: list[str], rel: Rel, ground_units: list[Unit]) -> int:
    """The end of a generic noun filling a proximity phrase's ground ("on both sides",
    "in the middle", "at the end") that no "of" completes, or 0."""
    if rel.ground != "next" or rel.relation != NEAR or rel.kind is not None:
        return 0
    j = rel.end
    while j < len(low) and (low[j] in _VAGUE_DETS or doc[j].pos_ == "ADJ"):
        j += 1
    if j >= len(low) or doc[j].pos_ != "NOUN" or (ground_units and ground_units[0].start <= j):
        return 0
    word = low[j]
    generic = word not in DIRECTION_WORDS and (
        word in GENERIC_NOUNS or (word.endswith("s") and word[:-1] in GENERIC_NOUNS))
    if not generic or (j + 1 < len(low) and low[j + 1] in ("of", "from")):
        return 0
    return j + 1


def slashed(first: Unit, c_units, low: list[str]) -> Unit | None:
    """The object right after "<first> /", if any ("Bay / King")."""
    if first.kind != "obj" or first.end >= len(low) or low[first.end] != "/":
        return None
    return next((u for u in c_units if u.start == first.end + 1 and u.kind == "obj"), None)


def group_backward(before: list[Unit], low: list[str], with_joins: bool = True
                   ) -> list[Unit]:
    """The nearest unit before a relation plus list members joined to it."""
    group = [before[-1]]
    joiners = BACKWARD_JOINERS if with_joins else CONNECTORS
    for u in reversed(before[:-1]):
        if u.kind == "obj" and only_connectors(low, u.end, group[0].start, joiners):
            if "," in low[u.end:group[0].start] and _said_with(before, u, low):
                # "a footpath about 40 m SE with a bin and trees, a low wall south": the
                # things listed after "with" are the footpath's (``_with``), not the wall's
                break
            group.insert(0, u)
        else:
            break
    return group


#: Words between "with" and the first thing it lists.
_WITH_GAP = {"a", "an", "the", "some", "its", "their", "two", "few", "couple", "of"}


def _said_with(before: list[Unit], u: Unit, low: list[str]) -> bool:
    """Whether ``u`` closes a list opened by "with", its last items joined by "and"
    ("with a bin and a couple of trees"): a comma after it starts another item. A list
    with no "and" yet ("with a pond, a bench and a fountain") goes on past the comma."""
    k = before.index(u)
    joined = False
    while k > 0 and low[before[k - 1].end:before[k].start] in (["and"], ["&"], ["n"]) \
            and before[k - 1].kind == "obj":
        k -= 1
        joined = True
    if not joined:
        return False
    i = before[k].start - 1
    while i >= 0 and low[i] in _WITH_GAP:
        i -= 1
    return i >= 0 and low[i] in ("with", "w/")


def group_forward(after: list[Unit], doc, low: list[str]) -> list[Unit]:
    first = after[0]
    return [first, *_conj_followers(first, after[1:], doc, low)]


def _conj_followers(first: Unit, rest: list[Unit], doc, low: list[str]) -> list[Unit]:
    """List members after ``first``: joined by connectors *and* parsed as conj.

    The parse check keeps "north of the school and a bank is south of it"
    from reading the bank as a second ground.
    """
    out: list[Unit] = []
    last = first
    for u in rest:
        joined = only_connectors(low, last.end, u.start)
        if u.kind == "obj" and joined and (doc[u.root].dep_ == "conj"
                                           or _sibling(doc[u.root], doc[last.root])):
            out.append(u)
            last = u
        else:
            break
    return out


#: Arcs spaCy sometimes gives a list's last item instead of ``conj`` ("next to me, there's
#: a bench and a bin": "bin" a ``dep`` of the verb).
_LOOSE_ARCS = {"dep", "attr", "dobj", "appos"}


def _sibling(tok, prev) -> bool:
    """Whether ``tok`` hangs from the verb ``prev`` hangs from by a loose arc: a list item
    the parse left unjoined (a subject of its own verb is not: "... and a bank is south")."""
    return tok.dep_ in _LOOSE_ARCS and tok.head.i == prev.head.i and tok.head.i != prev.i


def resolve(u: Unit, obj_units: list[Unit], b: Builder, exclude: list[Unit]) -> int | None:
    """Node id of a unit; pronouns go to the most recent earlier object."""
    if u.kind == "obs":
        return b.obs()
    if u.kind == "obj":
        return u.node
    excluded = {x.node for x in exclude if x.kind == "obj"}
    earlier = [c for c in reversed(obj_units) if c.end <= u.start and c.node not in excluded]
    if u.label in _SINGULAR_REFS and not u.along:
        # "a bus stop on Pitt St; a 7-Eleven is next to it": the stop, not its street
        skip = 0
        while skip + 1 < len(earlier) and earlier[skip].carrier:
            skip += 1
        earlier = earlier[skip:]
    if u.inside and len(earlier) > 1 and earlier[0].modifier:
        earlier = earlier[1:]  # "a car park behind the church, I'm in it": the car park
    if u.label in _SINGULAR_REFS:
        # "bus stops on both sides and a supermarket across it": "it" is no plural
        single = next((c for c in earlier if not plural(c.label)), None)
        if single is not None:
            return single.node
    return earlier[0].node if earlier else None


_SINGULAR_REFS = {"it", "its", "itself"}


def plural(label: str) -> bool:
    """Whether a label's last word is a plural common noun ("bus stops")."""
    word = label.rsplit(" ", 1)[-1]
    return word.islower() and word.endswith("s") and not word.endswith(("ss", "us", "is"))
