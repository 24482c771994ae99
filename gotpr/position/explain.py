"""Why here: per object of the description, the map object it matched from an answer's
position, its distance and bearing, and which stated relations hold from there."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from gotpr.retrieval.match import MatchParams, _opposite, _relation_credit, directed_relations
from gotpr.scene.graph import SceneGraph

#: A direction "holds" when its soft credit is at least this (the object lies within
#: 60 degrees of the stated direction); "next to" within ``NEXT_TO_HOLDS_M``.
DIRECTION_HOLDS = 0.5
NEXT_TO_HOLDS_M = 15.0


@dataclass
class Match:
    """One object of the description and the map object it matched.

    ``dist_m`` and ``bearing_deg`` are from the answer's position to the object's
    nearest part; ``held`` and ``failed`` list the stated relations ("north",
    "30 m", "next to", "east of church") that hold or not from there.
    """

    query_label: str
    label: str
    osm_type: str
    osm_id: int
    dist_m: float
    bearing_deg: float
    held: list[str] = field(default_factory=list)
    failed: list[str] = field(default_factory=list)


def _word(relation) -> str:
    if isinstance(relation, str):
        return "next to" if relation == "near" else relation
    east, north = relation
    return ("north" if north > 0 else "south") + ("east" if east > 0 else "west")


def explain(text: SceneGraph, objects: list[int], credit: list[np.ndarray],
            disp: np.ndarray, local: list[np.ndarray], elems: np.ndarray,
            describe, match: MatchParams) -> list[Match]:
    """The :class:`Match` of each text object seen from one point.

    ``credit`` is per object the ``(E_t,)`` credit of its candidates from the point,
    ``disp`` the ``(E, 2)`` offsets to every candidate, ``local`` the candidates of each
    object (indices into ``elems``) and ``describe(elem) -> (label, osm_type, osm_id)``.
    Objects with no candidate are left out.
    """
    chosen: dict[int, int] = {}
    for k, f in enumerate(credit):
        if len(f) and f.max() > 0:
            chosen[k] = int(local[k][int(np.argmax(f))])
    slot = {node: k for k, node in enumerate(objects)}
    held: dict[int, list[str]] = {k: [] for k in chosen}
    failed: dict[int, list[str]] = {k: [] for k in chosen}
    for src, dst, relation in directed_relations(text.edges):
        if src in slot and dst in slot:
            a, b = slot[src], slot[dst]
            if a not in chosen or b not in chosen:
                continue
            d = disp[chosen[a]] - disp[chosen[b]]
            ok = float(_relation_credit(d[None], relation, match)[0]) >= DIRECTION_HOLDS \
                if relation != "near" else float(np.hypot(*d)) <= NEXT_TO_HOLDS_M
            phrase = f"{_word(relation)} of {text.labels[dst]}"
            (held if ok else failed)[a].append(phrase)
        elif src in slot or dst in slot:
            a = slot[src] if src in slot else slot[dst]
            if a not in chosen:
                continue
            rel = relation if src in slot else _opposite(relation)
            d = disp[chosen[a]]
            if rel == "near":
                ok = float(np.hypot(*d)) <= NEXT_TO_HOLDS_M
            else:
                ok = float(_relation_credit(d[None], rel, match)[0]) >= DIRECTION_HOLDS
            (held if ok else failed)[a].append(_word(rel))
    for node, metres in text.distances.items():
        a = slot.get(node)
        if a is None or a not in chosen:
            continue
        r = float(np.hypot(*disp[chosen[a]]))
        ok = abs(r - metres) <= match.distance_tolerance_m + 0.5 * metres
        (held if ok else failed)[a].append(f"{metres:g} m")
    out = []
    for k, e in sorted(chosen.items()):
        label, osm_type, osm_id = describe(int(elems[e]))
        east, north = (float(v) for v in disp[e])
        out.append(Match(
            query_label=text.labels[objects[k]], label=label, osm_type=osm_type,
            osm_id=int(osm_id), dist_m=round(float(np.hypot(east, north)), 1),
            bearing_deg=round(float(np.degrees(np.arctan2(east, north)) % 360.0), 1),
            held=held[k], failed=failed[k]))
    return out
