"""Things said *with* another: "a barrier gate about 40 m south with an information board
and a map", "a metro entrance 20 m east with a lift", "the supermarket with its car park".

Private to :mod:`gotpr.text.parse.api`, run after linking. "With" is no relation phrase,
so linking leaves what follows it without any edge, and the matcher then looks for it
anywhere near the speaker. Here each object of the list after "with" that got no edge of
its own is placed where the object before "with" is: next to it (a ``near`` edge), and
seen from the speaker as that object is (its direction and stated distance, when it has
them). An object that got its own relation keeps it alone ("On Main Street, with a car
park on the west side").
"""

from __future__ import annotations

from gotpr.scene.geometry import NEAR
from gotpr.text.parse.builder import Builder
from gotpr.text.parse.units import Unit
from gotpr.text.parse.words import SENTENCE_PUNCT

_WITH = {"with"}
#: Tokens that may stand between "with" and the first object ("with its own car park").
_BEFORE_FIRST = {"a", "an", "the", "its", "their", "his", "her", "some", "two", "a few",
                 "few", "several", "own", "big", "small", "little"}
#: Tokens that join the list's further objects ("with a bin, a bench and two trees").
_LIST_GLUE = {",", "and", "or", "plus", "&", "a", "an", "the", "its", "their", "some",
              "two", "also"}
#: Tokens that end the clause an object before "with" may stand in.
_CLAUSE_END = SENTENCE_PUNCT | {";", ":"}


def join_with(low: list[str], units: list[Unit], b: Builder) -> None:
    """Place the edgeless objects of each "with" list where the object before it is."""
    objs = [u for u in units if u.kind == "obj" and u.node is not None]
    for i, word in enumerate(low):
        if word not in _WITH:
            continue
        host = _host(low, objs, i)
        if host is None:
            continue
        for u in _listed(low, objs, i):
            if u.node == host.node or u.node == b.observer or _has_edge(b, u.node):
                continue
            b.edge(u.node, host.node, NEAR)
            _seen_alike(b, u.node, host.node)


def _host(low: list[str], objs: list[Unit], i: int) -> Unit | None:
    """The last object before token ``i`` in the same clause."""
    before = [u for u in objs if u.end <= i]
    if not before:
        return None
    host = before[-1]
    if any(low[k] in _CLAUSE_END for k in range(host.end, i)):
        return None
    return host


def _listed(low: list[str], objs: list[Unit], i: int) -> list[Unit]:
    """The objects of the list that opens after "with" at token ``i``."""
    out: list[Unit] = []
    end = i + 1
    for u in (u for u in objs if u.start > i):
        gap = low[end:u.start]
        allowed = _BEFORE_FIRST if not out else _LIST_GLUE
        if any(w not in allowed for w in gap) or _new_clause(gap):
            break
        out.append(u)
        end = u.end
    return out


def _new_clause(gap: list[str]) -> bool:
    """", and" opens a clause of its own ("a crossing with a traffic island, and
    Heiligkreuz leaves the roundabout to the east"), not one more thing of the list."""
    return any(a == "," and b == "and" for a, b in zip(gap, gap[1:], strict=False))


def _has_edge(b: Builder, node: int) -> bool:
    return any(node in (src, dst) for src, dst, _ in b.edges)


def _seen_alike(b: Builder, node: int, host: int) -> None:
    """Give ``node`` the speaker's relations and the stated distance of ``host``."""
    obs = b.observer
    if obs is None:
        return
    for src, dst, rel in list(b.edges):
        if rel == NEAR:
            continue
        if src == host and dst == obs:
            b.edge(node, obs, rel)
        elif src == obs and dst == host:
            b.edge(obs, node, rel)
    if host in b.dist and node not in b.dist:
        b.dist[node] = b.dist[host]
