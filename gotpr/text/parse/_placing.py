"""Edges, finer relations and distances of a linked relation phrase.

Private to :mod:`gotpr.text.parse.link`: the distance said with a phrase
(:func:`distance_of`) set on its figure or ground (:func:`place`), the finer relation of
a phrase with a kind (:func:`fine`), and a colon's figureless phrase (:class:`Head`)
placing every item of the list after it (:func:`place_list`).
"""

from __future__ import annotations

from dataclasses import dataclass

from gotpr.text.parse._between import only_filler
from gotpr.text.parse._grounds import resolve
from gotpr.text.parse.builder import Builder
from gotpr.text.parse.relations import Rel
from gotpr.text.parse.units import Unit
from gotpr.text.parse.words import DEGREE_HINTS, DIRECTION_WORDS, HEDGES


@dataclass
class Head:
    """A direction phrase with no figure before a colon: it places the list after it."""

    rel: Rel
    ground: list[Unit]
    metres: float | None


def place(b: Builder, rel: Rel, fig_nodes: list, gnd_nodes: list,
          metres: float | None) -> None:
    """The distance said with a relation, on its figure (or ground) seen from the observer."""
    if metres is None:
        return
    if gnd_nodes == [b.observer]:
        b.dist.update({f: metres for f in fig_nodes if f is not None and f != b.observer})
    elif fig_nodes == [b.observer]:
        b.dist.update({g: metres for g in gnd_nodes if g is not None and g != b.observer})


def place_list(b: Builder, head: Head, items: list, obj_units: list[Unit]) -> None:
    """The relation and distance of a colon's phrase on every item of the list after it."""
    if head.rel.ground == "none" or (head.rel.ground == "next" and not head.ground):
        gnd_nodes = [b.obs()]
    else:
        gnd_nodes = [resolve(u, obj_units, b, exclude=[]) for u in head.ground]
    for f in items:
        for g in gnd_nodes:
            if f is not None and g is not None:
                b.edge(f, g, head.rel.relation)
    place(b, head.rel, [f for f in items if f not in b.dist], gnd_nodes, head.metres)


def fine(rel: Rel, fig_nodes: list, gnd_nodes: list, b: Builder) -> None:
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


def distance_of(rel: Rel, ground_end: int, distances, doc, low: list[str]) -> float | None:
    """The distance said with a relation: "about 30 m north", "just east, about 25 m"."""
    for start, end, metres in distances:
        if end <= rel.start and only_filler(doc, low, end, rel.start):
            return metres
        if start >= ground_end and all(w == "," for w in low[ground_end:start]) \
                and not _opens_direction(low, end):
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


def _opens_direction(low: list[str], k: int) -> bool:
    """Whether a direction from another ground follows the distance ending at ``k``
    ("George St, about 50 m south of Town Hall"): the distance is that direction's, not
    the phrase's before."""
    if k < len(low) and low[k] in ("to", "due", "further", "farther"):
        k += 1
    if k < len(low) and low[k] in ("the", "my"):
        k += 1
    if k >= len(low) or low[k].split("-")[0] not in DIRECTION_WORDS:
        return False
    # "Avinguda de Tarragona, about 30 m south of me": the distance of the thing said
    # before, placed from the speaker; "..., about 50 m south of Town Hall": another ground
    k += 1
    while k < len(low) and low[k] in ("-", "east", "west"):
        k += 1
    return k + 1 < len(low) and low[k] == "of" and low[k + 1] not in ("me", "us", "here")


#: Adverbs that follow a degree word before its direction ("further off", "further down").
_DEGREE_ADVERBS = {"off", "away", "out", "down", "up", "along", "on", "over"}
