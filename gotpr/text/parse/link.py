"""Linking relation phrases to their figure and ground (see :mod:`gotpr.text.parse`).

:func:`link_relations` walks each clause's phrases and picks each one's figure; the
pieces it decides with are private modules beside it: ``_grounds`` (a phrase's ground,
the lists joined to a figure, the node a unit stands for), ``_between`` (what lies
between two tokens) and ``_placing`` (the edges' distances, finer relations and a
colon's list).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

from gotpr.scene.geometry import NEAR
from gotpr.text.parse._between import copula_between, existential, fronted, only_filler, own_phrase
from gotpr.text.parse._grounds import (
    ground,
    group_backward,
    group_forward,
    plural,
    resolve,
    slashed,
    vague_ground,
)
from gotpr.text.parse._placing import Head, distance_of, fine, place, place_list
from gotpr.text.parse.builder import Builder
from gotpr.text.parse.relations import Rel
from gotpr.text.parse.units import Unit
from gotpr.text.parse.words import SENTENCE_PUNCT

#: Words of a proximity phrase that only say a side of the speaker ("behind me", "to my
#: left", "in front"): :meth:`Builder.drop_sided_near`.
_SIDE_WORDS = frozenset({"behind", "left", "right", "front", "ahead"})


def _sided(words: list[str]) -> bool:
    # a leading "right" is "just" ("right next to"), not a side
    return not _SIDE_WORDS.isdisjoint(words[1:] if words[:1] == ["right"] else words)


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


def _setting(doc, low: list[str], units: list[Unit], rels: list[Rel]
             ) -> tuple[list[Unit], Rel | None]:
    """The names a description opens with, alone before a comma and a place phrase of
    their own ground ("Bahnhofplatz, right outside Bahnhof Krems", "Bay St & King St W,
    by the bank tower"): where the speaker is, and the phrase that places the speaker
    again; else no units and None. A phrase from the speaker ("Bus station, just south
    of me") places the opening thing instead, and an opening kind ("Small park, on a
    footpath") is left to the phrase after it."""
    lead: list[Unit] = []
    for u in units:
        if u.kind != "obj" or u.label.islower():
            break  # "Small park, on a footpath": a kind sets the scene, read as said
        gap = low[lead[-1].end:u.start] if lead else low[:u.start]
        if gap not in ([], ["the"]) and not (lead and gap in (["and"], ["&"], ["/"])):
            break
        lead.append(u)
    if not lead or lead[-1].end >= len(low) or low[lead[-1].end] != ",":
        return [], None
    after = lead[-1].end + 1
    rel = next((r for r in rels if r.start >= after), None)
    if rel is None or rel.ground != "next" or not only_filler(doc, low, after, rel.start):
        return [], None
    ground_units = [u for u in units if u.start >= rel.end]
    if not ground_units or ground_units[0].kind != "obj" or ground_units[0].start > rel.end + 1:
        return [], None
    return lead, rel


def _names_the_ground(u: Unit, obj_units: list[Unit], ground_units: list[Unit]) -> bool:
    """Whether a pronoun right after a phrase's ground can only stand for that ground
    (the object named last before it is the ground, or there is none)."""
    earlier = [c for c in obj_units if c.end <= u.start]
    return not earlier or any(earlier[-1] is g for g in ground_units)


def _relative(low: list[str], end: int, start: int) -> int | None:
    """The token after "which"/"that" opening a relative clause right at a ground's end
    (the ground's span may hold the pronoun), when one lies before token ``start``."""
    for k in (end - 1, end):
        if 0 <= k < start and low[k] in ("which", "that"):
            return k + 1
    return None


def _filler_or_commas(doc, low: list[str], start: int, end: int) -> bool:
    """Whether only commas and distance or degree words lie between two tokens."""
    keep = [k for k in range(start, end) if low[k] != ","]
    return all(only_filler(doc, low, k, k + 1) for k in keep)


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
    setting, setting_rel = _setting(doc, low, units, rels)
    for u in setting:
        b.edge(b.obs(), u.node, NEAR)
    head: Head | None = None  # a figureless phrase before a colon, for the list after it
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
            ground_units, ground_end = ground(rel, c_units, units, doc, low, nxt_rel)
            vague = vague_ground(doc, low, rel, ground_units)
            if vague:
                # "bus stops on both sides and a supermarket ...": the ground is a side, an
                # end, the middle, of nothing named: no object after it is the ground, and
                # what is there is said from where the speaker stands
                ground_units, ground_end = [], vague
            if rel.kind is None and rel.relation == NEAR and len(ground_units) == 2 \
                    and slashed(ground_units[0], c_units, low) is ground_units[1]:
                # "at Yonge/Dundas": two names by a slash are an intersection
                rel = replace(rel, kind="corner")
            elif rel.kind == "corner" and rel.relation != NEAR and len(ground_units) < 2:
                rel = replace(rel, kind=None)  # "on the north corner of the square": a side
            taken = {id(u) for u in ground_units}
            before = [
                u
                for u in c_units
                if cursor <= u.start and u.end <= rel.start and id(u) not in taken
            ]
            adjacent = prev_end >= 0 and only_filler(doc, low, prev_end, rel.start)
            if rel is setting_rel:
                # "Bahnhofplatz, right outside Bahnhof Krems": where the speaker stands
                figure, fig_end = [Unit("obs", rel.start, rel.start, rel.start)], rel.end
            elif before:
                # "a church with a car park to its north": "its" is the church.
                figure = group_backward(before, low, with_joins=rel.ground != "ref")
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
            elif adjacent and prev_fig and prev_ground \
                    and all(u.kind == "obs" for u in prev_ground) \
                    and not any(u.kind == "obs" for u in prev_fig):
                # "the street is right next to me to the northeast, houses all around":
                # a direction right after "me" goes on placing what "next to me" placed
                figure, fig_end = prev_fig, rel.end
            elif prev_ground and all(u.kind == "obj" for u in prev_ground) \
                    and _relative(low, prev_end, rel.start) is not None \
                    and copula_between(doc, low, _relative(low, prev_end, rel.start),
                                       rel.start):
                # "I'm at the bakery which is opposite the bank": the relative clause
                # places the thing it follows, not the one the phrase before placed
                figure, fig_end = prev_ground[-1:], rel.end
            elif prev_fig and prev_end >= 0 and copula_between(doc, low, prev_end, rel.start):
                # "The cafe by the river is southeast of me": the phrase before the verb
                # only placed the subject, which the verb then places again.
                figure, fig_end = prev_fig, rel.end
            else:
                after = [
                    u
                    for u in c_units
                    if ground_end <= u.start < nxt_rel and id(u) not in taken
                ]
                if after and after[0].kind == "ref" and _names_the_ground(after[0], obj_units,
                                                                          ground_units):
                    # "South of the main road, it's about 20 m north of me": the pronoun
                    # is the road, no figure of its own phrase (which places the speaker)
                    after = []
                follows = nxt_rel < c_end
                item_from = ground_end  # where the words before the figure start
                if not after and rel.relation == NEAR and k + 1 < len(c_rels) \
                        and _filler_or_commas(doc, low, ground_end, nxt_rel):
                    # "beyond it to the north-west, about 55 m off, is Robinson Park",
                    # "Across it, roughly 45 m north-east, a main road": the figure of a
                    # fronted place comes after the direction that follows it
                    beyond = ground(c_rels[k + 1], c_units, units, doc, low, c_end)[1]
                    nxt_rel = c_rels[k + 2].start if k + 2 < len(c_rels) else c_end
                    follows = nxt_rel < c_end
                    after = [u for u in c_units if beyond <= u.start < nxt_rel
                             and id(u) not in taken]
                    item_from = beyond
                if after and (rel.relation != NEAR or existential(low, ground_end, after[0])
                              or fronted(low, rel, ground_units, c_start, item_from,
                                         after[0])) \
                        and not (follows and own_phrase(after[0], nxt_rel, doc, low,
                                                        ground_end)):
                    figure = group_forward(after, doc, low)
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
                if c_end < len(low) and low[c_end] == ":" \
                        and (rel.relation != NEAR or not ground_units):
                    # "The nearest things are 50 m or more to the south-east: X, Y, ...",
                    # "near: a church, a school": what is there is the list after the colon
                    head = Head(rel, ground_units, distance_of(rel, ground_end, distances,
                                                                 doc, low))
                continue
            prev_fig = figure
            fig_nodes = [resolve(u, obj_units, b, exclude=ground_units) for u in figure]
            if rel.ground == "none" or (rel.ground == "next" and not ground_units):
                # No explicit ground: the speaker's position.
                gnd_nodes = [b.obs()]
            else:
                gnd_nodes = [resolve(u, obj_units, b, exclude=figure) for u in ground_units]
            sided = rel.relation == NEAR and rel.kind is None and _sided(low[rel.start:rel.end])
            for f in fig_nodes:
                for g in gnd_nodes:
                    if f is not None and g is not None:
                        b.edge(f, g, rel.relation, sided=sided)
            if rel.kind is not None:
                fine(rel, fig_nodes, gnd_nodes, b)
            if listing is not None and rel.relation != NEAR:
                own.update(f for f in fig_nodes if f is not None)
            metres = distance_of(rel, ground_end, distances, doc, low)
            place(b, rel, fig_nodes, gnd_nodes, metres)
            if c_end < len(low) and low[c_end] == ":" and rel.relation != NEAR \
                    and len(figure) == 1 and figure[0].kind == "obj" \
                    and plural(figure[0].label) and k == len(c_rels) - 1:
                # "Shops to the north: a cafe, a bakery and a pharmacy": the list after
                # the colon names what the plural before it placed
                head = Head(rel, ground_units, metres)
        if listing is not None:
            items = [u.node for u in c_units if u.kind == "obj" and u.node not in own]
            place_list(b, listing, items, obj_units)

