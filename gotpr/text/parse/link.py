"""Linking relation phrases to their figure and ground (see :mod:`gotpr.text.parse`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

from gotpr.scene.geometry import NEAR
from gotpr.text.parse.builder import Builder
from gotpr.text.parse.relations import Rel
from gotpr.text.parse.units import Unit
from gotpr.text.parse.words import (
    BACKWARD_JOINERS,
    CONNECTORS,
    DEGREE_HINTS,
    DIRECTION_WORDS,
    GENERIC_NOUNS,
    HEDGES,
    LIST_FILLERS,
    SENTENCE_PUNCT,
    UNITS,
)


def _clauses(doc, low: list[str]) -> list[tuple[int, int]]:
    """Clause spans: sentences further split at semicolons and at sentence
    punctuation the sentence splitter missed."""
    spans = []
    for sent in doc.sents:
        s = sent.start
        for t in sent:
            if low[t.i] in SENTENCE_PUNCT:
                if t.i > s:
                    spans.append((s, t.i))
                s = t.i + 1
        if sent.end > s:
            spans.append((s, sent.end))
    return spans


def link_relations(doc, low: list[str], rels: list[Rel], units: list[Unit], b: Builder,
          distances: Sequence[tuple[int, int, float]] = ()) -> None:
    """Turn each relation phrase into edges between its figure and ground.

    The figure is the nearest object before the phrase in its clause. Without one:
    the ground of the phrase just before, when nothing but a distance lies between
    ("next to a pavilion about 15 m east of me"); for a direction, the first object
    after the ground when the phrase opens the scene ("North of the school is a
    car park"), unless that object is the next list item with its own phrase
    ("behind me to the south, a bank to the east"); else the previous figure of the
    clause. A locative with no figure at all ("On Main Street by the church", "Just
    south of the bridge") places the speaker: descriptions for a robot are said
    from where the speaker stands, with or without "I".
    """
    obj_units = [u for u in units if u.kind == "obj"]
    head: _Head | None = None  # a figureless phrase before a colon, for the list after it
    for c_start, c_end in _clauses(doc, low):
        c_rels = [r for r in rels if c_start <= r.start < c_end]
        c_units = [u for u in units if c_start <= u.start < c_end]
        listing, head = head, None
        own: set[int] = set()  # list items placed by a direction of their own
        cursor = c_start
        prev_fig: list[Unit] = []
        prev_ground: list[Unit] = []
        prev_end = -1
        for k, rel in enumerate(c_rels):
            nxt_rel = c_rels[k + 1].start if k + 1 < len(c_rels) else c_end
            ground_units, ground_end = _ground(rel, c_units, units, doc, low, nxt_rel)
            vague = _vague_ground(doc, low, rel, ground_units)
            if vague:
                # "bus stops on both sides and a supermarket ...": the ground is a side, an
                # end, the middle, of nothing named: no object after it is the ground, and
                # what is there is said from where the speaker stands
                ground_units, ground_end = [], vague
            if rel.kind is None and rel.relation == NEAR and len(ground_units) == 2 \
                    and _slashed(ground_units[0], c_units, low) is ground_units[1]:
                # "at Yonge/Dundas": two names by a slash are an intersection
                rel = replace(rel, kind="corner")
            taken = {id(u) for u in ground_units}
            before = [
                u
                for u in c_units
                if cursor <= u.start and u.end <= rel.start and id(u) not in taken
            ]
            adjacent = prev_end >= 0 and _only_filler(doc, low, prev_end, rel.start)
            if before:
                # "a church with a car park to its north": "its" is the church.
                figure = _group_backward(before, low, with_joins=rel.ground != "ref")
                if listing is not None and rel.relation != NEAR:
                    # "...: a tree, and a low building to the south": the colon's phrase
                    # placed the list; a direction after an item is that item's own
                    figure = figure[-1:]
                fig_end = rel.end
            elif adjacent and prev_ground and all(u.kind == "obj" for u in prev_ground) \
                    and rel.relation != NEAR:
                figure, fig_end = prev_ground, rel.end
            elif adjacent and prev_fig and rel.relation == NEAR:
                figure, fig_end = prev_fig, rel.end  # "south of me on Pfarrplatz"
            elif prev_fig and prev_end >= 0 and _copula_between(doc, low, prev_end, rel.start):
                # "The cafe by the river is southeast of me": the phrase before the verb
                # only placed the subject, which the verb then places again.
                figure, fig_end = prev_fig, rel.end
            else:
                after = [
                    u
                    for u in c_units
                    if ground_end <= u.start < nxt_rel and id(u) not in taken
                ]
                follows = nxt_rel < c_end
                if not after and rel.relation == NEAR and k + 1 < len(c_rels) \
                        and _only_filler(doc, low, ground_end, nxt_rel):
                    # "beyond it to the north-west, about 55 m off, is Robinson Park": the
                    # figure of a fronted place comes after the direction that follows it
                    beyond = _ground(c_rels[k + 1], c_units, units, doc, low, c_end)[1]
                    nxt_rel = c_rels[k + 2].start if k + 2 < len(c_rels) else c_end
                    follows = nxt_rel < c_end
                    after = [u for u in c_units if beyond <= u.start < nxt_rel
                             and id(u) not in taken]
                if after and (rel.relation != NEAR or _existential(low, ground_end, after[0])
                              or _fronted(low, rel, ground_units, c_start, ground_end,
                                          after[0])) \
                        and not (follows and _own_phrase(after[0], nxt_rel, doc, low,
                                                         ground_end)):
                    figure = _group_forward(after, doc, low)
                    fig_end = figure[-1].end
                else:
                    figure, fig_end = [], ground_end
                if not figure:
                    figure = prev_fig
                    if not figure and rel.ground in ("next", "ref", "possnoun") and ground_units:
                        figure = [Unit("obs", rel.start, rel.start, rel.start)]
            cursor = max(ground_end, fig_end, rel.end)
            prev_end = ground_end
            # "the hospital is across the water to the north": the direction after a
            # crossed line is the figure's, not the line's.
            prev_ground = [] if rel.crossed else ground_units
            if not figure:
                if c_end < len(low) and low[c_end] == ":" and rel.relation != NEAR:
                    # "The nearest things are 50 m or more to the south-east: X, Y, ...":
                    # what is there is the list after the colon
                    head = _Head(rel, ground_units, _distance_of(rel, ground_end, distances,
                                                                  doc, low))
                continue
            prev_fig = figure
            fig_nodes = [_resolve(u, obj_units, b, exclude=ground_units) for u in figure]
            if rel.ground == "none" or (rel.ground == "next" and not ground_units):
                # No explicit ground: the speaker's position.
                gnd_nodes = [b.obs()]
            else:
                gnd_nodes = [_resolve(u, obj_units, b, exclude=figure) for u in ground_units]
            for f in fig_nodes:
                for g in gnd_nodes:
                    if f is not None and g is not None:
                        b.edge(f, g, rel.relation)
            if rel.kind is not None:
                _fine(rel, fig_nodes, gnd_nodes, b)
            if listing is not None and rel.relation != NEAR:
                own.update(f for f in fig_nodes if f is not None)
            metres = _distance_of(rel, ground_end, distances, doc, low)
            _place(b, rel, fig_nodes, gnd_nodes, metres)
        if listing is not None:
            items = [u.node for u in c_units if u.kind == "obj" and u.node not in own]
            _place_list(b, listing, items, obj_units)


@dataclass
class _Head:
    """A direction phrase with no figure before a colon: it places the list after it."""

    rel: Rel
    ground: list[Unit]
    metres: float | None


def _place(b: Builder, rel: Rel, fig_nodes: list, gnd_nodes: list,
           metres: float | None) -> None:
    """The distance said with a relation, on its figure (or ground) seen from the observer."""
    if metres is None:
        return
    if gnd_nodes == [b.observer]:
        b.dist.update({f: metres for f in fig_nodes if f is not None})
    elif fig_nodes == [b.observer]:
        b.dist.update({g: metres for g in gnd_nodes if g is not None})


def _place_list(b: Builder, head: _Head, items: list, obj_units: list[Unit]) -> None:
    """The relation and distance of a colon's phrase on every item of the list after it."""
    if head.rel.ground == "none" or (head.rel.ground == "next" and not head.ground):
        gnd_nodes = [b.obs()]
    else:
        gnd_nodes = [_resolve(u, obj_units, b, exclude=[]) for u in head.ground]
    for f in items:
        for g in gnd_nodes:
            if f is not None and g is not None:
                b.edge(f, g, head.rel.relation)
    _place(b, head.rel, [f for f in items if f not in b.dist], gnd_nodes, head.metres)


def _fine(rel: Rel, fig_nodes: list, gnd_nodes: list, b: Builder) -> None:
    """The finer relation of a phrase with a kind, beside its ``near`` edges.

    "across <line>" keeps the line as what is crossed and the observer as the other
    side; a figure that is the observer itself then says nothing ("I'm across the
    river"). Corners and betweens keep all their grounds together: "between the church
    and the school" is one relation with two grounds.
    """
    grounds = tuple(g for g in gnd_nodes if g is not None)
    for f in fig_nodes:
        if f is None:
            continue
        if rel.crossed:
            if len(grounds) == 1 and grounds[0] != b.observer and f != b.observer:
                b.fine_relation(rel.kind, f, (b.obs(),), via=grounds[0])
        elif rel.kind == "across":
            for g in grounds:
                b.fine_relation(rel.kind, f, (g,))
        else:
            b.fine_relation(rel.kind, f, grounds)


def _distance_of(rel: Rel, ground_end: int, distances, doc, low: list[str]) -> float | None:
    """The distance said with a relation: "about 30 m north", "just east, about 25 m"."""
    for start, end, metres in distances:
        if end <= rel.start and _only_filler(doc, low, end, rel.start):
            return metres
        if start >= ground_end and all(w == "," for w in low[ground_end:start]):
            return metres
    # No number: the degree words right before or inside the phrase ("just north",
    # "right next to", "a bit further east") say roughly how far.
    words = set(low[rel.start:rel.end])
    if rel.end - rel.start > 1 and low[rel.end - 1] == "right":
        words.discard("right")  # "on my right", "to the right": the side, not a degree
    i = rel.start - 1
    # "further off to the southwest", "further down to the south": the adverb of the
    # degree word stands between it and the direction
    while i >= 0 and (low[i] in HEDGES or low[i] in DEGREE_HINTS
                      or (low[i] in _DEGREE_ADVERBS and i > 0 and low[i - 1] in DEGREE_HINTS)):
        words.add(low[i])
        i -= 1
    for hint, metres in DEGREE_HINTS.items():
        if hint in words:
            return metres
    return None


#: Adverbs that follow a degree word before its direction ("further off", "further down").
_DEGREE_ADVERBS = {"off", "away", "out", "down", "up", "along", "on", "over"}


def _only_filler(doc, low: list[str], start: int, end: int) -> bool:
    """Whether only distance or degree words (or nothing) lie between two tokens."""
    between = low[start:end]
    return all(w in HEDGES or w in UNITS or doc[start + k].like_num or w == "-"
               or w in ("right", "directly", "straight", "then", "down", "up", "along",
                        "away", "off", "over", "walk", "walking", "drive")
               for k, w in enumerate(between))


#: Verbs of being that join a subject to its relation phrase ("the cafe ... is north of").
_COPULAS = {"is", "are", "'s", "was", "lies", "stands", "sits", "lie", "stand", "sit"}


def _copula_between(doc, low: list[str], start: int, end: int) -> bool:
    """Whether a verb of being and otherwise only fillers lie between two tokens."""
    between = low[start:end]
    k = next((k for k, w in enumerate(between) if w in _COPULAS), None)
    return (k is not None and all(w == "," for w in between[:k])
            and _only_filler(doc, low, start + k + 1, end))


def _existential(low: list[str], start: int, u: Unit) -> bool:
    """"Opposite the church there is a bakery": a verb of being before the object."""
    return any(w in ("there", "is", "are", "'s", "stands", "lies", "sits", "you")
               for w in low[start:u.start])


def _fronted(low: list[str], rel: Rel, ground: list[Unit], c_start: int, ground_end: int,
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


def _own_phrase(u: Unit, nxt_rel: int, doc, low: list[str], ground_end: int) -> bool:
    """Whether ``u`` is a new list item whose own relation phrase follows it."""
    return (_only_filler(doc, low, u.end, nxt_rel) and nxt_rel > u.end - 1
            and any(w in CONNECTORS for w in low[ground_end:u.start]))


def _ground(rel: Rel, c_units, all_units, doc, low, limit: int) -> tuple[list[Unit], int]:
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
        if rel.kind not in ("corner", "between") and len(group) > 1 \
                and limit >= group[-1].end and (
                    _only_filler(doc, low, group[-1].end, limit)
                    or all(w in ("to", "the", "towards") for w in low[group[-1].end:limit])):
            # "a pitch across the river and woods up behind me to the south": the last
            # item has a phrase of its own right after it, so it starts a new item, with
            # the items "and" joins to it ("by the station, tracks and platforms se of me")
            cut = len(group) - 1
            while cut > 1 and "," not in low[group[cut - 1].end:group[cut].start]:
                cut -= 1
            group = group[:cut]
    if rel.kind in ("corner", "between") or _slashed(first, c_units, low):
        # Two grounds, joined by "and" (or "/": "Bay / King"): in "between two main
        # roads, a car park to the southwest" the car park is the next item, not the
        # second side.
        nxt = _slashed(first, c_units, low)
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


def _vague_ground(doc, low: list[str], rel: Rel, ground_units: list[Unit]) -> int:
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


def _slashed(first: Unit, c_units, low: list[str]) -> Unit | None:
    """The object right after "<first> /", if any ("Bay / King")."""
    if first.kind != "obj" or first.end >= len(low) or low[first.end] != "/":
        return None
    return next((u for u in c_units if u.start == first.end + 1 and u.kind == "obj"), None)


def _only_connectors(low: list[str], start: int, end: int, joiners=None) -> bool:
    between = low[start:end]
    joiners = CONNECTORS if joiners is None else joiners
    return (bool(between) and any(w in joiners for w in between)
            and all(w in joiners or w in LIST_FILLERS for w in between))


def _group_backward(before: list[Unit], low: list[str], with_joins: bool = True
                    ) -> list[Unit]:
    """The nearest unit before a relation plus list members joined to it."""
    group = [before[-1]]
    joiners = BACKWARD_JOINERS if with_joins else CONNECTORS
    for u in reversed(before[:-1]):
        if u.kind == "obj" and _only_connectors(low, u.end, group[0].start, joiners):
            group.insert(0, u)
        else:
            break
    return group


def _group_forward(after: list[Unit], doc, low: list[str]) -> list[Unit]:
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
        joined = _only_connectors(low, last.end, u.start)
        if u.kind == "obj" and joined and doc[u.root].dep_ == "conj":
            out.append(u)
            last = u
        else:
            break
    return out


def _resolve(u: Unit, obj_units: list[Unit], b: Builder, exclude: list[Unit]) -> int | None:
    """Node id of a unit; pronouns go to the most recent earlier object."""
    if u.kind == "obs":
        return b.obs()
    if u.kind == "obj":
        return u.node
    excluded = {x.node for x in exclude if x.kind == "obj"}
    earlier = [c for c in reversed(obj_units) if c.end <= u.start and c.node not in excluded]
    if u.label in _SINGULAR_REFS:
        # "bus stops on both sides and a supermarket across it": "it" is no plural
        single = next((c for c in earlier if not _plural(c.label)), None)
        if single is not None:
            return single.node
    return earlier[0].node if earlier else None


_SINGULAR_REFS = {"it", "its", "itself"}


def _plural(label: str) -> bool:
    word = label.rsplit(" ", 1)[-1]
    return word.islower() and word.endswith("s") and not word.endswith(("ss", "us", "is"))
