"""Distances said with no direction: "a pharmacy about 50 m away", "I'm about 100 m from
the station", "a McDonald's about 50 m down the road", "bench ~10m", "5 min walk from the
station".

Private to :mod:`gotpr.text.parse.link`. No relation phrase carries such a distance, so
linking leaves it; here it goes to the object it is said of, seen from the speaker, as the
distances of relations do: the matcher then looks for that object as far off as it is
said to be. Only a distance of :data:`NEAR_AWAY_M` or less is also a ``near`` edge: the
matcher's ``near`` credit falls off over some 20 m, and "50 m away" is no "next to".
A distance between two other objects ("the cafe is 50 m from the bank") has no place
in the graph and is left out, but one up to :data:`NEAR_AWAY_M` makes them ``near``
("the takeaway is 2 doors from the bakery").
"""

from __future__ import annotations

from collections.abc import Sequence

from gotpr.scene.geometry import NEAR
from gotpr.text.parse._grounds import resolve
from gotpr.text.parse.builder import Builder
from gotpr.text.parse.units import Unit
from gotpr.text.parse.words import HEDGES, SENTENCE_PUNCT

#: A distance up to this far from the speaker is also said to be near.
NEAR_AWAY_M = 20.0

#: Words that may stand between an object and its distance ("the station is about 200 m").
_FILLERS = {"is", "are", "'s", "'m", "am", "was", "were", "only", "just", "lies", "sits",
            "stands", "located", "situated", "probably", "at"} | HEDGES
#: "about 50 m down the road": the distance along the way the speaker is on.
_ALONG = {"down", "up", "along", "further", "farther"}
_WAYS = {"road", "street", "way", "lane", "path", "avenue", "block", "hill"}
#: Tokens that close an object's phrase after a bare distance ("bench about 10 m, ...").
_ENDS = {",", ";", "!", "?", ".", "and", "or", ")"}
_SPEAKER = {"here", "me", "us"}


def place_away(doc, low: list[str], units: list[Unit], b: Builder,
               distances: Sequence[tuple[int, int, float]]) -> None:
    """Set each distance said with no direction on its object (see the module)."""
    obj_units = [u for u in units if u.kind == "obj"]
    n = len(low)
    for start, end, metres in distances:
        j, ground = end, None
        if j < n and low[j] in ("walk", "walking", "drive", "ride"):
            j += 1  # "5 min walk from the station"
            if j + 1 < n and low[j] == "to" and _opens_walk(low, start):
                # "5 min walk to the station", "it's a five minute walk to the bank":
                # how far the place is from the speaker
                ground = _next_unit(low, units, j + 1)
                if isinstance(ground, Unit) and ground.kind == "obj":
                    figure = Unit("obs", start, start, start)
                    _set_distance(b, ground.node, metres)
                continue
        if j < n and low[j] in ("away", "off"):
            j += 1
            if j < n and low[j] == "from":
                ground = _next_unit(low, units, j + 1)
            elif j == n or low[j] in _ENDS:
                ground = "obs"
        elif j < n and low[j] == "from":
            ground = _next_unit(low, units, j + 1)
        elif j + 2 < n and low[j] in _ALONG and low[j + 1] in ("the", "this") \
                and low[j + 2] in _WAYS:
            ground = "obs"
        elif j == n or low[j] in _ENDS:
            ground = "obs"  # "bench ~10m": how far it is from the speaker
        figure = _unit_before(low, units, start)
        if figure is None and ground in (None, "obs") and j < n and end < j \
                and low[j - 1] in ("away", "off") and _opens_clause(low, start):
            # "100m away there's a church", "about 100 m away is a church": said of the
            # object the clause then names, from the speaker
            after = _unit_after(low, units, j + (low[j] in (".", ",")))
            if after is not None:
                figure, ground = after, "obs"
        if figure is None and _opens_clause(low, start):
            # "About 100 m from the station, ...": said from where the speaker stands
            figure = Unit("obs", start, start, start)
        if ground is None or figure is None:
            continue
        if ground == "obs" and figure.kind != "obs":
            node = resolve(figure, obj_units, b, exclude=[])
        elif figure.kind == "obs" and isinstance(ground, Unit) and ground.kind == "obj":
            node = ground.node  # "I'm about 100 m from the station"
        elif isinstance(ground, Unit) and ground.kind == "obj" and metres <= NEAR_AWAY_M:
            # "the takeaway is 2 doors from the bakery": close by each other
            f = resolve(figure, obj_units, b, exclude=[ground])
            if f is not None and ground.node is not None and f != b.observer:
                b.edge(f, ground.node, NEAR)
            continue
        else:
            continue
        _set_distance(b, node, metres)


def _set_distance(b: Builder, node: int | None, metres: float) -> None:
    """The speaker's distance to ``node``, ``near`` too when close (see the module)."""
    if node is None or node == b.observer or node in b.dist:
        return  # said with a relation of its own already
    b.dist[node] = metres
    if metres <= NEAR_AWAY_M:
        b.edge(node, b.obs(), NEAR)
    else:
        b.obs()


#: Words that may open a clause before "N min walk to ...".
_WALK_OPENERS = {"it", "it's", "its", "'s", "is", "a", "an", "only", "just", "about",
                 "around", "like", "maybe", "roughly", "approximately", "under", "less",
                 "than", "over", "i'm", "am"}


def _opens_walk(low: list[str], start: int) -> bool:
    """Whether only openers of :data:`_WALK_OPENERS` lie before the walk's time."""
    i = start
    while i > 0 and low[i - 1] in _WALK_OPENERS | _FILLERS:
        i -= 1
    return i == 0 or low[i - 1] in SENTENCE_PUNCT or low[i - 1] in (",", "and")


def _opens_clause(low: list[str], start: int) -> bool:
    """Whether only fillers lie between the clause's start and token ``start``."""
    i = start
    while i > 0 and low[i - 1] in _FILLERS:
        i -= 1
    return i == 0 or low[i - 1] in SENTENCE_PUNCT or low[i - 1] == ","


def _next_unit(low: list[str], units: list[Unit], j: int) -> Unit | str | None:
    """What follows "from": the speaker ("from here", "from me") or the unit there."""
    if j < len(low) and low[j] in _SPEAKER:
        return "obs"
    if low[j:j + 2] in (["where", "i"], ["where", "we"], ["where", "i'm"]):
        return "obs"  # "100 metres from where I am"
    return next((u for u in units if u.start == j), None)


#: Words between "... m away" opening a clause and the object it is said of.
_THEN = {"there", "there's", "'s", "is", "are", "you", "can", "see", "i", "a", "an", "the",
         "stands", "sits", "lies", "'ll", "will", ","}


def _unit_after(low: list[str], units: list[Unit], j: int) -> Unit | None:
    """The object unit from token ``j`` on, only words of :data:`_THEN` before it."""
    after = [u for u in units if u.start >= j and u.kind == "obj"]
    if not after:
        return None
    u = min(after, key=lambda u: u.start)
    return u if all(w in _THEN for w in low[j:u.start]) else None


def _unit_before(low: list[str], units: list[Unit], start: int) -> Unit | None:
    """The unit right before token ``start``, only fillers between, in the same clause."""
    before = [u for u in units if u.end <= start]
    if not before:
        return None
    u = max(before, key=lambda u: u.end)
    between = low[u.end:start]
    if any(w in SENTENCE_PUNCT for w in between) or not all(w in _FILLERS for w in between):
        return None
    return u
