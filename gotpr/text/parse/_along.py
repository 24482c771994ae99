"""The speaker's own street: "at the end of the street there's a church", "a servo 50 m
down the road", "halfway up the street from the church".

Private to :mod:`gotpr.text.parse.api`. "the street" said with a position along it (its
end, top or bottom; down, up or along it) is the street the speaker is on and looks
along: the writer stands on it, and what is "down the road" is on it too. Linking reads
"at the end of the street" as a place of the thing said with it and "down the road" as
no relation at all, so :func:`on_my_street` adds the speaker's ``near`` to that street
and, for "down"/"up", the thing's. Only the street said with "the" or "this" (a named
one says nothing of where the speaker is: "at the end of Kaiserstraße").
"""

from __future__ import annotations

from gotpr.scene.geometry import NEAR
from gotpr.text.parse._grounds import resolve
from gotpr.text.parse.builder import Builder
from gotpr.text.parse.units import Unit
from gotpr.text.parse.words import HEDGES, NUMBER_WORDS, SENTENCE_PUNCT, UNITS

#: Ways a speaker stands on, said without a name.
_WAYS = {"street", "road", "lane", "avenue", "block", "path", "footpath", "alley"}
#: Parts of a way along it: "the end of the street", "the top of the road".
_PARTS = {"end", "top", "bottom"}
#: Words that say a place along the way the speaker is on: "down the road".
_ALONG = {"down", "up"}
#: Words that may stand between a thing and "down the road" ("a servo about 50 m down").
_BETWEEN = HEDGES | UNITS | set(NUMBER_WORDS) | {"is", "are", "'s", "further", "farther",
                                                "just", "right", "halfway", "a", "bit",
                                                "little", "and"}


def on_my_street(doc, low: list[str], units: list[Unit], b: Builder) -> None:
    """Put the speaker (and what is down the road) on the street said with a position
    along it (see the module)."""
    if not any(w in _PARTS or w in _ALONG for w in low):
        return
    obj_units = [u for u in units if u.kind == "obj"]
    by_start = {u.start: u for u in obj_units}
    n = len(low)
    for i in range(n - 2):
        if low[i] in _PARTS and low[i + 1] == "of" and i + 2 < n:
            j, figure = i + 2, None
        elif low[i] in _ALONG and doc[i].pos_ in ("ADP", "ADV", "PART"):
            j = i + 1
            figure = _thing_before(low, obj_units, i)
        else:
            continue
        if j >= n or low[j] not in ("the", "this"):
            continue
        way = by_start.get(j)
        if way is None or way.label.casefold() not in _WAYS or way.node is None:
            continue
        if i > 0 and low[i - 1] == "other":
            continue  # "the other end of the street": a part away from the speaker
        node = way.node
        if low[i] in _ALONG and figure is None and (i == 0 or low[i - 1] in SENTENCE_PUNCT
                                                    or low[i - 1] == ","):
            figure = _thing_after(low, obj_units, way.end)  # "down the road there's a pub"
        if not any({s, d} == {node, b.observer} for s, d, _ in b.edges):
            b.edge(b.obs(), node, NEAR)
        if figure is not None:
            f = resolve(figure, obj_units, b, exclude=[way])
            if f is not None and f not in (node, b.observer):
                b.edge(f, node, NEAR)


#: Words between a fronted "down the road" and the thing it places.
_THEN = {"there", "there's", "'s", "is", "are", "a", "an", "the", "you", "can", "see", ","}


def _thing_after(low: list[str], obj_units: list[Unit], j: int) -> Unit | None:
    """The object unit from token ``j`` on with only words of :data:`_THEN` before it."""
    after = [u for u in obj_units if u.start >= j]
    if not after:
        return None
    u = min(after, key=lambda u: u.start)
    return u if all(w in _THEN for w in low[j:u.start]) else None


def _thing_before(low: list[str], obj_units: list[Unit], i: int) -> Unit | None:
    """The object unit right before token ``i`` with only a distance and fillers between
    ("a servo about 50 m down the road"), in the same clause."""
    before = [u for u in obj_units if u.end <= i]
    if not before:
        return None
    u = max(before, key=lambda u: u.end)
    between = low[u.end:i]
    if any(w in SENTENCE_PUNCT or w == "," for w in between):
        return None
    if all(w in _BETWEEN or w[:1].isdigit() or w == "-" for w in between):
        return u
    return None
