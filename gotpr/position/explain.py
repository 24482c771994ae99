"""Why here: per object of the description, the map object it matched from an answer's
position, its distance and bearing, and which stated relations hold from there."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from gotpr.retrieval.match import UNIT, MatchParams, SlotRelation, slot_relations
from gotpr.scene.graph import SceneGraph

#: A direction "holds" when its soft credit is at least this (the object lies within
#: 60 degrees of the stated direction); "next to" within ``NEXT_TO_HOLDS_M``.
DIRECTION_HOLDS = 0.5
NEXT_TO_HOLDS_M = 15.0


@dataclass
class Match:
    """One object of the description and the map object it matched.

    ``label`` is the map object's name, else the everyday word for its kind ("main
    road", not the tag value "primary": :func:`gotpr.position.wording.plain_word`).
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
    #: Left out of the fit: what the text says of it does not agree with the other
    #: objects (:mod:`gotpr.position.robust`), so its failed relations did not count.
    left_out: bool = False


def _word(relation) -> str:
    if isinstance(relation, str):
        return "next to" if relation == "near" else relation
    east, north = relation
    return ("north" if north > 0 else "south") + ("east" if east > 0 else "west")


def _direction_holds(east: float, north: float, relation) -> bool:
    """The scalar form of the match's soft direction credit, thresholded."""
    length = math.hypot(east, north)
    if length < 1.0:  # standing on or inside it: no direction to tell
        return False
    ux, uy = UNIT[relation] if isinstance(relation, str) else relation
    return (east * ux + north * uy) / length >= DIRECTION_HOLDS


def explain(text: SceneGraph, objects: list[int], credit: list[np.ndarray],
            disp: np.ndarray, local: list[np.ndarray], elems: np.ndarray,
            describe, match: MatchParams, relations=None, fine=None,
            fine_pairs=frozenset()) -> list[Match]:
    """The :class:`Match` of each text object seen from one point.

    ``credit`` is per object the ``(E_t,)`` credit of its candidates from the point,
    ``disp`` the ``(E, 2)`` offsets to every candidate, ``local`` the candidates of each
    object (indices into ``elems``) and ``describe(elem) -> (label, osm_type, osm_id)``;
    ``relations`` the text's :func:`directed_relations` (computed when None).
    ``fine`` is per object slot the finer relations ("across the street", "corner of A
    and B", "between A and B") that hold and fail from the point
    (:func:`gotpr.position.relations.fine_notes`); the ``near`` edges of their pairs
    (``fine_pairs``, sorted node pairs: :func:`~gotpr.position.relations.said_as_finer`)
    are what the text said as those, not "next to".
    Objects with no candidate are left out.
    """
    return explain_points(text, objects, [np.asarray(f)[None, :] for f in credit],
                          np.asarray(disp)[None], local, elems, describe, match, relations,
                          fine=None if fine is None else [fine], fine_pairs=fine_pairs)[0]


def explain_points(text: SceneGraph, objects: list[int], credit: list[np.ndarray],
                   disp: np.ndarray, local: list[np.ndarray], elems: np.ndarray,
                   describe, match: MatchParams, relations=None, fine=None,
                   fine_pairs=frozenset()) -> list[list[Match]]:
    """:func:`explain` at ``K`` points at once: ``credit`` per object ``(K, E_t)``,
    ``disp`` ``(K, E, 2)``, ``fine`` one finer-relation dict per point (or None); one
    list of matches per point.

    Which candidate each object chose at each point is one numpy pass per object
    (:func:`chosen_candidates`); the relation checks then run on plain floats
    (:func:`explain_chosen`).
    """
    chosen = chosen_candidates(credit=credit, disp=disp, local=local)
    return explain_chosen(text, objects=objects, chosen=chosen, elems=elems,
                          describe=describe, match=match, relations=relations, fine=fine,
                          fine_pairs=fine_pairs)


def chosen_candidates(*, credit: list[np.ndarray], disp: np.ndarray,
                      local: list[np.ndarray]) -> list[dict[int, tuple[int, float, float]]]:
    """Per point, each object's best-credited candidate and the offset to it.

    Parameters
    ----------
    credit : list of numpy.ndarray
        Per text object, the ``(K, E_t)`` credit of its candidates from ``K`` points.
    disp : numpy.ndarray
        ``(K, E, 2)`` offsets from each point to every candidate.
    local : list of numpy.ndarray
        Per text object, its candidates as indices into the ``E`` columns of ``disp``.

    Returns
    -------
    list of dict
        Per point, object slot -> ``(candidate column, east, north)``; an object whose
        best credit is not positive is left out. Two equal dicts word the same matches
        (:func:`explain_chosen`), which lets a caller reuse one.
    """
    n = disp.shape[0]
    at = np.arange(n)
    chosen: list[dict[int, tuple[int, float, float]]] = [{} for _ in range(n)]
    for k, f in enumerate(credit):
        if not f.shape[1]:
            continue
        best = f.argmax(axis=1)
        e = local[k][best]
        hit = (f[at, best] > 0).tolist()
        east, north = disp[at, e, 0].tolist(), disp[at, e, 1].tolist()
        for i, (ok, ei, x, y) in enumerate(zip(hit, e.tolist(), east, north, strict=True)):
            if ok:
                chosen[i][k] = (ei, x, y)
    return chosen


def explain_chosen(text: SceneGraph, *, objects: list[int],
                   chosen: list[dict[int, tuple[int, float, float]]], elems: np.ndarray,
                   describe, match: MatchParams, relations: list[SlotRelation] | None = None,
                   fine: list | None = None, fine_pairs=frozenset(),
                   left_out: int | None = None) -> list[list[Match]]:
    """The matches at each point from its :func:`chosen_candidates` entry.

    Parameters
    ----------
    text : SceneGraph
        The description.
    objects : list of int
        The text's object nodes, one per slot.
    chosen : list of dict
        Per point, object slot -> ``(candidate column, east, north)``.
    elems : numpy.ndarray
        The candidates' element indices (the columns of ``chosen``).
    describe : callable
        ``describe(elem) -> (label, osm_type, osm_id)``.
    match : MatchParams
        The match parameters (the stated-distance tolerance).
    relations : list of SlotRelation, optional
        The text's :func:`~gotpr.retrieval.match.slot_relations` (computed when None).
    fine : list of dict, optional
        Per point, per object slot the finer relations that hold and fail there.
    fine_pairs : frozenset
        The ``near`` pairs the text said as a finer relation (never worded "next to").
    left_out : int, optional
        The slot of the object left out of the fit (its match says so).

    Returns
    -------
    list of list of Match
        Per point, one match per object with a chosen candidate, in slot order.
    """
    if relations is None:
        relations = slot_relations(text, objects)
    fine = fine if fine is not None else [None] * len(chosen)
    slot = {node: k for k, node in enumerate(objects)}
    return [_explain_one(text, objects, slot, c, elems, describe, match, relations, f,
                         fine_pairs, left_out)
            for c, f in zip(chosen, fine, strict=True)]


def _explain_one(text: SceneGraph, objects: list[int], slot: dict[int, int], chosen: dict,
                 elems: np.ndarray, describe, match: MatchParams,
                 relations: list[SlotRelation], fine=None,
                 fine_pairs=frozenset(), left_out: int | None = None) -> list[Match]:
    """The matches at one point, given each object's chosen candidate and its offset
    (``slot``: each object's node to its slot)."""
    held: dict[int, list[str]] = {k: [] for k in chosen}
    failed: dict[int, list[str]] = {k: [] for k in chosen}
    off = {k: (x, y) for k, (_, x, y) in chosen.items()}
    for r in relations:
        if r.relation == "near" and r.pair in fine_pairs:
            continue
        a, rel = r.a, r.relation
        if a not in chosen or (r.b is not None and r.b not in chosen):
            continue
        east, north = off[a] if r.b is None else (off[a][0] - off[r.b][0],
                                                  off[a][1] - off[r.b][1])
        ok = math.hypot(east, north) <= NEXT_TO_HOLDS_M if rel == "near" \
            else _direction_holds(east, north, rel)
        word = _word(rel) if r.b is None else f"{_word(rel)} of {text.labels[r.dst]}"
        (held if ok else failed)[a].append(word)
    for node, metres in text.distances.items():
        a = slot.get(node)
        if a is None or a not in chosen:
            continue
        r = math.hypot(*off[a])
        ok = abs(r - metres) <= match.distance_tolerance_m + 0.5 * metres
        (held if ok else failed)[a].append(f"{metres:g} m")
    for k, (ok, bad) in (fine or {}).items():
        if k in chosen:
            held[k].extend(ok)
            failed[k].extend(bad)
    out = []
    for k, (e, east, north) in sorted(chosen.items()):
        label, osm_type, osm_id = describe(int(elems[e]))
        out.append(Match(
            query_label=text.labels[objects[k]], label=label, osm_type=osm_type,
            osm_id=int(osm_id), dist_m=round(math.hypot(east, north), 1),
            bearing_deg=round(math.degrees(math.atan2(east, north)) % 360.0, 1),
            held=held[k], failed=failed[k], left_out=k == left_out))
    return out


_COMPASS = ("N", "NE", "E", "SE", "S", "SW", "W", "NW")


def why_lines(matches: list[Match]) -> list[str]:
    """One line per match: "pharmacy -> Apotheke am Markt (node 42), 12 m NE; held
    north, 30 m; failed next to"."""
    lines = []
    for m in matches:
        compass = _COMPASS[int((m.bearing_deg + 22.5) // 45) % 8]
        where = "here (inside)" if m.dist_m < 0.5 else f"{m.dist_m:.0f} m {compass}"
        line = f"{m.query_label} -> {m.label} ({m.osm_type} {m.osm_id}), {where}"
        if m.held:
            line += "; held " + ", ".join(m.held)
        if m.failed:
            line += "; failed " + ", ".join(m.failed)
        if m.left_out:
            line += (" (left out: does not agree with the rest)" if m.failed
                     else " (left out of the fit)")
        lines.append(line)
    return lines
