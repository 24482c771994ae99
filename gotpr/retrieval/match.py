"""Structured label-and-relation matching of a text graph against every cell.

A fast, model-free scorer (and the re-ranker's strong partner):

* each text object is matched to the most similar node of a cell
  (semantic cosine raised by the lexical name signal, see :mod:`gotpr.labels`),
  weighted by how rare the matched label is in the city (IDF: a "building"
  matches everywhere and says little, "Sparkasse" says a lot);
* each text relation is checked against the positions of the matched nodes
  (the best of the top-3 matches of either end), softly: the cosine between
  the displacement and the stated direction, so a slightly rotated scene, or
  a node jittered across the diagonal, still earns most of the credit;
* observer relations ("a bakery to my north") are checked against the
  node's position relative to the cell point.

Everything is numpy over the padded layout of :class:`gotpr.scene.citygraphs.CityGraphs`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from gotpr.labels.normalize import normalize_label
from gotpr.retrieval.vocabulary import NameSpotter
from gotpr.scene.citygraphs import CityGraphs
from gotpr.scene.geometry import OPPOSITE
from gotpr.scene.graph import SceneGraph
from gotpr.scene.layout import Layout

SimFn = Callable[[Sequence[str], Sequence[str]], np.ndarray]

UNIT = {"north": (0.0, 1.0), "south": (0.0, -1.0), "east": (1.0, 0.0), "west": (-1.0, 0.0)}


@dataclass(frozen=True)
class MatchParams:
    """Knobs of the matcher (chosen on training regions, never on target cities)."""

    sim_floor: float = 0.4  # similarity below this is no match at all
    # Relations count as much as objects: people give a direction for nearly every
    # object, and it is what tells neighbouring cells apart (hand-written tune half).
    relation_weight: float = 1.0
    near_scale_m: float = 20.0
    top_m: int = 3
    # People describe what is close to them: a match farther than ``close_m`` from the
    # cell point earns less, down to ``far_credit`` at the cell radius. Neighbouring
    # cells share most objects; distances tell them apart.
    close_m: float = 25.0
    far_m: float = 50.0
    far_credit: float = 0.9
    # Relations are checked on the best cells by label match only: they re-order good
    # candidates and cannot lift a cell whose objects do not match.
    relation_rows: int = 200
    # Objects past a cell's nearest ``max_nodes`` are not matched (None: all of them):
    # in the densest cells (200+ features) they lie at 35-50 m, where people rarely look.
    max_nodes: int | None = 96
    # A stated distance ("about 30 m north") scales an observer relation's credit.
    distance_weight: float = 0.5
    distance_tolerance_m: float = 15.0
    # Things beyond the cell's scene: the nodes of other cells' scenes between ``far_m``
    # and ``ring_m`` from the cell point count too (:mod:`gotpr.scene.layout`), their
    # credit falling on from ``far_credit`` to ``ring_credit`` at ``ring_m``: a spot
    # lies up to half a cell diagonal from its cell point, so a thing named 45 m off
    # can lie 80 m from it. None: a cell is matched on its own scene only.
    ring_m: float | None = 90.0
    ring_credit: float = 0.8
    # An object reaches into the ring only as far as its stated distance plus this; an
    # object without one, never: things named without a distance are near, and a ring
    # for every object makes neighbouring cells alike.
    ring_slack_m: float = 25.0
    # A text object said as a name and a kind ("Kansallisarkisto tram stop", "Hotel
    # Espel") earns full credit from a node holding both, and this share of its name
    # credit from a node holding the name only (the archive building of that name).
    name_only_credit: float = 0.8


def _relation_credit(d: np.ndarray, relation, params: MatchParams,
                     length: np.ndarray | None = None) -> np.ndarray:
    """Soft agreement of displacements ``d[..., 2]`` with a relation, in [0, 1].

    ``relation`` is a word of :data:`UNIT`, ``near``, or a unit vector (a diagonal);
    ``length`` is ``|d|`` when the caller has it.
    """
    if length is None:
        length = np.linalg.norm(d, axis=-1)
    if isinstance(relation, str) and (relation == "near" or relation not in UNIT):
        return np.exp(-length / params.near_scale_m)
    u = np.asarray(UNIT[relation] if isinstance(relation, str) else relation, np.float32)
    cos = (d @ u) / np.maximum(length, 1e-6)
    return np.where(length < 1.0, 0.5, np.clip(cos, 0.0, 1.0))


def _distance_credit(d: np.ndarray, metres: float, params: MatchParams,
                     r: np.ndarray | None = None) -> np.ndarray:
    """How well node distances ``|d|`` agree with a stated distance, in
    [1 - distance_weight, 1]: people round and guess, so the tolerance grows with it.
    ``r`` is ``|d|`` when the caller has it."""
    if r is None:
        r = np.linalg.norm(d, axis=-1)
    tolerance = params.distance_tolerance_m + 0.5 * metres
    agree = np.clip(1.0 - np.abs(r - metres) / tolerance, 0.0, 1.0)
    return (1.0 - params.distance_weight) + params.distance_weight * agree


def directed_relations(edges) -> list[tuple[int, int, object]]:
    """Text edges with each perpendicular pair on one ordered pair of nodes merged.

    The parser writes "northeast of" as a north and an east edge; here they become one
    relation whose direction is the diagonal unit vector.
    """
    by_pair: dict[tuple[int, int], list[str]] = {}
    out: list[tuple[int, int, object]] = []
    for src, dst, rel in edges:
        if rel in UNIT:
            by_pair.setdefault((src, dst), []).append(rel)
        else:
            out.append((src, dst, rel))
    for (src, dst), rels in by_pair.items():
        ns = [r for r in rels if r in ("north", "south")]
        ew = [r for r in rels if r in ("east", "west")]
        if len(ns) == 1 and len(ew) == 1:
            v = np.add(UNIT[ns[0]], UNIT[ew[0]]) / np.sqrt(2.0)
            out.append((src, dst, (float(v[0]), float(v[1]))))
        else:
            out.extend((src, dst, r) for r in rels)
    return out


@dataclass(frozen=True)
class SlotRelation:
    """One text relation on the text's object slots (:func:`slot_relations`).

    ``src``, ``dst`` are its nodes as stated ("``src`` is ``relation`` of ``dst``");
    ``a`` the slot of the object it is checked on and ``b`` that of the object it is
    measured from, None when that end is the observer: ``relation`` then says where
    ``a``'s object lies from the observer (reversed when the text stated it the other
    way round) and ``metres`` is its stated distance (None: none stated). ``weight``
    is what the relation counts in the mean (the objects' weights, averaged for two),
    kept as the weights' own scalar type.
    """

    src: int
    dst: int
    a: int
    b: int | None
    relation: object
    weight: object
    metres: float | None = None

    @property
    def pair(self) -> tuple[int, int]:
        """The relation's two nodes, sorted."""
        return (min(self.src, self.dst), max(self.src, self.dst))


def slot_relations(text: SceneGraph, objects: list[int], weight: np.ndarray | None = None
                   ) -> list[SlotRelation]:
    """The text's :func:`directed_relations` that involve at least one of ``objects``
    (in slot order, ``weight`` ``(T,)`` theirs; None: the relations' weights are None),
    resolved to slots: what the match, the lattice and the explanation each check, in
    the same order."""
    slot = {node: k for k, node in enumerate(objects)}
    out = []
    for src, dst, relation in directed_relations(text.edges):
        if src in slot and dst in slot:
            a, b = slot[src], slot[dst]
            w = None if weight is None else (weight[a] + weight[b]) / 2
            out.append(SlotRelation(src, dst, a, b, relation, w))
        elif src in slot or dst in slot:
            # one end is the observer: "src is <relation> of observer" (or the reverse)
            obj = src if src in slot else dst
            a = slot[obj]
            rel = relation if src in slot else _opposite(relation)
            out.append(SlotRelation(src, dst, a, None, rel,
                                    None if weight is None else weight[a],
                                    text.distances.get(obj)))
    return out


def _opposite(relation):
    if isinstance(relation, str):
        return OPPOSITE.get(relation, relation)
    return (-relation[0], -relation[1])


def match_scores(text: SceneGraph, city: CityGraphs, sim_fn: SimFn, rows=None,
                 params: MatchParams = MatchParams(), label_sim: np.ndarray | None = None,
                 dense: bool = False, credits: tuple[np.ndarray, np.ndarray] | None = None):
    """Score of ``text`` against the cells at ``rows`` (default: all), higher is better.

    ``dense`` scores every cell through the full ``(objects, cells, nodes)`` credit
    array (the straightforward form, kept to test the sparse one against); the result
    is the same. ``credits`` is the ``(weight, best_of_combo)`` of :func:`object_credits`
    for these ``params`` when the caller has it (the label part is then not recomputed).

    Returns
    -------
    numpy.ndarray
        ``(len(rows),)`` float32 in [0, 1 + relation_weight].
    """
    every = rows is None
    rows = np.arange(len(city)) if rows is None else np.asarray(rows)
    objects = [i for i in range(text.n_nodes) if i != text.observer]
    if not objects or len(rows) == 0:
        return np.zeros(len(rows), dtype=np.float32)
    if credits is not None:
        weight, best_of_combo = credits
    else:
        weight, best_of_combo = _object_credits(text, objects, city, sim_fn, params,
                                                label_sim)
    layout, prox, reach = cell_nodes(text, objects, city, params)
    if every and not dense:
        best = _best_per_cell(best_of_combo, layout, prox, len(city), reach)
    else:
        best = _node_credit(best_of_combo, layout, prox, rows, reach).max(axis=2)
    node_score = (weight[:, None] * best).sum(axis=0) / weight.sum()
    if not text.edges:
        return node_score.astype(np.float32)
    head = _head(node_score, params.relation_rows)
    # Relations look at the head only: its (T, head, N) credits, as the dense path has them.
    F = _node_credit(best_of_combo, layout, prox, rows[head], reach)
    node_score[head] += _relation_score(text, objects, weight, F, layout.pos[rows[head]],
                                        params, _seen_positions(city, layout, rows[head]))
    return node_score.astype(np.float32)


def _head(node_score: np.ndarray, rows: int) -> np.ndarray:
    """The best ``rows`` cells by label match, and every cell tied with the last of them.

    A scene of common things ("houses", "a street") matches hundreds of cells equally;
    a cut inside a tie would leave to the cells' order which of them have their
    relations checked, when the relations are what tells them apart.
    """
    order = np.argsort(-node_score, kind="stable")
    if len(order) <= rows:
        return order
    last = node_score[order[rows - 1]]
    if last <= 0:  # a tie of cells matching nothing: their relations have nothing to hold
        return order[:rows]
    return order[: int(np.searchsorted(-node_score[order], -last, side="right"))]


def object_credits(text: SceneGraph, city: CityGraphs, sim_fn: SimFn,
                   params: MatchParams = MatchParams(), label_sim: np.ndarray | None = None
                   ) -> tuple[list[int], np.ndarray, np.ndarray]:
    """The text's objects, their IDF weights and their label credit per descriptor set.

    Returns ``(objects, weight, best_of_combo)``: the node ids of the text's objects
    (the observer left out), ``(T,)`` weights (how rare the best-matching term is in
    the city) and ``(T, U)`` credits in [0, 1] of each object for each descriptor set
    of :meth:`CityGraphs.term_combos` (a node's credit is its set's).
    """
    objects = [i for i in range(text.n_nodes) if i != text.observer]
    weight, best_of_combo = _object_credits(text, objects, city, sim_fn, params, label_sim)
    return objects, weight, best_of_combo


def _object_credits(text: SceneGraph, objects: list[int], city: CityGraphs, sim_fn: SimFn,
                    params: MatchParams, label_sim: np.ndarray | None):
    """Per text object its weight and its credit for each set of node descriptors:
    ``(weight, best_of_combo)``."""
    t_labels = [text.labels[i] for i in objects]
    sim = label_sim if label_sim is not None else sim_fn(t_labels, city.terms)
    f = np.clip((sim - params.sim_floor) / (1.0 - params.sim_floor), 0.0, 1.0)
    idf = np.log((len(city) + 1.0) / (city.term_df + 0.5)).astype(np.float32)
    best_term = sim.argmax(axis=1)
    weight = np.where(f.max(axis=1) > 0, idf[best_term], 0.0) + 1e-3
    f_ext = np.concatenate([f, np.zeros((len(objects), 1), np.float32)], axis=1)
    # A node answers to its best descriptor: "the church" and "St. Michael" both find it.
    combos = city.term_combos()[0]
    best_of_combo = _best_of_sets(f_ext, combos)  # (T, U); -1 indexes the zero column
    named = _name_and_kind_credit(t_labels, city, sim_fn, params, combos)
    if named is not None:
        named, name_term = named
        np.maximum(best_of_combo, named, out=best_of_combo)
        # A label only its name part matches ("Badearena swimming place") weighs as
        # that name: its whole label matched no term, which would leave it no weight.
        by_name = (f.max(axis=1) <= 0) & (name_term >= 0) & (named.max(axis=1) > 0)
        weight = np.where(by_name, idf[np.maximum(name_term, 0)] + 1e-3, weight)
    return weight, best_of_combo


#: Kind words stripped from either end of a text label in turn (at most this many).
_MAX_KIND_WORDS = 3
#: Head nouns that say no kind of their own after a kind word ("the Badearena swimming
#: place", "the Espa picnic area"): the kind word and its head are the kind said.
GENERIC_HEADS = frozenset({"place", "area", "spot", "site", "facility", "complex"})
_kind_terms_cache: dict[int, tuple[list, frozenset, NameSpotter]] = {}


def _kind_terms(city: CityGraphs) -> tuple[frozenset[str], NameSpotter]:
    """The city's normalised kind descriptors (terms that are not only a name) and its
    :class:`~gotpr.retrieval.vocabulary.NameSpotter`."""
    hit = _kind_terms_cache.get(id(city))
    if hit is not None and hit[0] is city.terms:
        return hit[1], hit[2]
    kinds = frozenset(normalize_label(t) for t, name in zip(city.terms, city.term_is_name,
                                                             strict=True) if not name)
    spotter = NameSpotter(city)
    _kind_terms_cache.clear()  # one city at a time is the common case; keep it small
    _kind_terms_cache[id(city)] = (city.terms, kinds, spotter)
    return kinds, spotter


def names_in_text(text: SceneGraph, objects: list[int], city: CityGraphs) -> list[bool]:
    """Per text object (node ids ``objects``), whether its label says a name of ``city``:
    one of its names or a distinctive word of one
    (:meth:`~gotpr.retrieval.vocabulary.NameSpotter.names_a_thing`), and not only one of
    the city's kind descriptors ("bus stop", "cafe": a name like "Parking" said as a kind
    word is no name said)."""
    kinds, spotter = _kind_terms(city)
    out = []
    for i in objects:
        label = str(text.labels[i])
        out.append(normalize_label(label) not in kinds and spotter.names_a_thing(label))
    return out


def split_name_and_kind(label: str, kinds: frozenset[str],
                        spotter: NameSpotter | None = None) -> tuple[str, list[str]] | None:
    """``(name part, kind words)`` of a label said as a name and a kind, else None.

    Kind descriptors of the city (``kinds``, normalised) are taken off either end of
    the label, the longest first, up to :data:`_MAX_KIND_WORDS` times; what remains is
    the name part: "Kansallisarkisto tram stop" -> ("Kansallisarkisto", ["tram stop"]),
    "Hotel Espel" -> ("Espel", ["hotel"]); a kind word followed by a generic head
    (:data:`GENERIC_HEADS`) is a kind said: "Badearena swimming place" ->
    ("Badearena", ["swimming place"]). A label of kind words only ("river police
    building") or with none at either end has no such split, nor one whose name part
    names nothing of the city (``spotter``: "main" of "main road" is no name).
    """
    words = label.split()
    found: list[str] = []
    for _ in range(_MAX_KIND_WORDS):
        if len(words) < 2:
            break
        cut = None
        for n in range(min(3, len(words) - 1), 0, -1):
            if normalize_label(" ".join(words[-n:])) in kinds or (
                    n >= 2 and words[-1].lower() in GENERIC_HEADS
                    and normalize_label(" ".join(words[-n:-1])) in kinds):
                cut = ("end", n)
                break
            if normalize_label(" ".join(words[:n])) in kinds:
                cut = ("start", n)
                break
        if cut is None:
            break
        side, n = cut
        found.append(" ".join(words[-n:] if side == "end" else words[:n]))
        words = words[:-n] if side == "end" else words[n:]
    if not found or not words or normalize_label(" ".join(words)) in kinds:
        return None
    name = " ".join(words)
    if spotter is not None and not spotter.names_a_thing(name):
        return None
    return name, found


def _name_and_kind_credit(labels: list[str], city: CityGraphs, sim_fn: SimFn,
                          params: MatchParams, combos: np.ndarray
                          ) -> tuple[np.ndarray, np.ndarray] | None:
    """``(T, U)`` credit of each descriptor set for the labels said as a name and a kind
    (:func:`split_name_and_kind`): the name part's best credit among the set's names
    times ``name_only_credit`` raised to 1 as the kind words fit the set's kinds; zero
    for the other labels. None when no label splits (or the city has no name flags).
    Beside it, ``(T,)`` the term index of each label's best name part match (-1: none).
    """
    if city.term_is_name is None:
        return None
    kinds, spotter = _kind_terms(city)
    splits = [split_name_and_kind(label, kinds, spotter) for label in labels]
    if not any(splits):
        return None
    phrases = list(dict.fromkeys(p for s in splits if s for p in (s[0], *s[1])))
    sim = sim_fn(phrases, city.terms)
    f = np.clip((sim - params.sim_floor) / (1.0 - params.sim_floor), 0.0, 1.0)
    is_name = np.asarray(city.term_is_name, bool)
    f_name = np.concatenate([np.where(is_name, f, 0.0), np.zeros((len(phrases), 1))], axis=1)
    f_kind = np.concatenate([np.where(is_name, 0.0, f), np.zeros((len(phrases), 1))], axis=1)
    row = {p: i for i, p in enumerate(phrases)}
    out = np.zeros((len(labels), len(combos)), np.float32)
    name_term = np.full(len(labels), -1, np.int64)
    a = params.name_only_credit
    for t, split in enumerate(splits):
        if not split:
            continue
        name, kind_words = split
        if f_name[row[name]].max() > 0:
            name_term[t] = int(np.argmax(f_name[row[name]]))
        by_name = _best_of_sets(f_name[row[name]][None, :].astype(np.float32), combos)[0]
        by_kind = np.zeros(len(combos), np.float32)
        for k in kind_words:
            np.maximum(by_kind, _best_of_sets(
                f_kind[row[k]][None, :].astype(np.float32), combos)[0], out=by_kind)
        out[t] = by_name * (a + (1.0 - a) * by_kind)
    return out, name_term


def credit_key(params: MatchParams) -> tuple:
    """The parameters :func:`object_credits` reads: two ``MatchParams`` with the same key
    give the same credits (the relation and distance knobs do not enter them)."""
    return (params.sim_floor, params.max_nodes, params.close_m, params.far_m,
            params.far_credit, params.name_only_credit, params.ring_m, params.ring_credit,
            params.ring_slack_m)


def match_layout(city: CityGraphs, params: MatchParams = MatchParams(), *, ring: bool = False
                 ) -> tuple[Layout, np.ndarray | None]:
    """The nodes each cell is matched on (:meth:`CityGraphs.layout`; with ``ring`` and
    ``params.ring_m`` the ring beyond its scene too) and their proximity factors (None
    when distance does not count)."""
    ring = ring and params.ring_m is not None
    layout = city.layout(params.max_nodes, params.ring_m if ring else None, params.far_m)
    prox = (layout.proximity(params.close_m, params.far_m, params.far_credit,
                             params.ring_credit if ring else None)
            if params.far_credit < 1.0 or ring else None)
    return layout, prox


def object_reach(text: SceneGraph, objects: list[int], params: MatchParams
                 ) -> np.ndarray | None:
    """``(T,)`` how far from a cell point each text object may be matched: the scene's
    ``far_m``, and for an object with a stated distance that plus ``ring_slack_m`` (at
    most ``ring_m``). None when no object reaches past the scene (or the ring is off)."""
    if params.ring_m is None:
        return None
    reach = np.full(len(objects), params.far_m, np.float32)
    for k, node in enumerate(objects):
        metres = text.distances.get(node)
        if metres is not None:
            reach[k] = min(params.ring_m, max(params.far_m, metres + params.ring_slack_m))
    return reach if (reach > params.far_m).any() else None


def cell_nodes(text: SceneGraph, objects: list[int], city: CityGraphs, params: MatchParams
               ) -> tuple[Layout, np.ndarray | None, np.ndarray | None]:
    """What the text's objects are matched on: ``(layout, prox, reach)``, the ring layout
    when some object reaches past the scene (:func:`object_reach`), else the own one."""
    reach = object_reach(text, objects, params)
    return match_layout(city, params, ring=reach is not None) + (reach,)


def _seen_positions(city: CityGraphs, layout: Layout, rows: np.ndarray) -> np.ndarray:
    """``layout.pos[rows]`` with the cells' own pieces of a named line at the line's
    nearest piece (:meth:`CityGraphs.line_positions`); ring nodes stay where they are."""
    line_pos = city.line_positions()
    k = min(layout.width, line_pos.shape[1])
    if layout.ring_m is None:
        return line_pos[rows, :k]
    seen = layout.pos[rows].copy()
    own = np.arange(k)[None, :] < layout.own[rows][:, None]
    seen[:, :k][own] = line_pos[rows, :k][own]
    return seen


def _best_of_sets(f_ext: np.ndarray, combos: np.ndarray) -> np.ndarray:
    """``f_ext[:, combos].max(axis=2)``: each object's best credit in each descriptor set,
    one slot column at a time (a max over a short last axis runs a loop per set)."""
    best = f_ext[:, combos[:, 0]]
    for k in range(1, combos.shape[1]):
        np.maximum(best, f_ext[:, combos[:, k]], out=best)
    return best


def matched_nodes(text: SceneGraph, city: CityGraphs, sim_fn: SimFn, rows,
                  params: MatchParams = MatchParams(), label_sim: np.ndarray | None = None
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Which node of each cell at ``rows`` each text object matched, and with what credit.

    Returns
    -------
    nodes, credit : numpy.ndarray
        ``(objects, len(rows))``: the column of the object's best-credited node in the
        cell's row of the layout it is matched on (``city.layout(...)``: an index into
        ``city.pos[row]`` for its own nodes, beyond them a ring node; see
        :func:`match_layout`), -1 where no node earns credit; and that
        credit, the per-object term of :func:`match_scores`' label part. Objects are
        the graph's nodes but the observer, in order. Meant for a few rows (the top
        of a ranking): it builds the ``(objects, rows, nodes)`` credits of those rows.
    """
    rows = np.asarray(rows, np.int64)
    objects = [i for i in range(text.n_nodes) if i != text.observer]
    if not objects or len(rows) == 0:
        return (np.full((len(objects), len(rows)), -1, np.int64),
                np.zeros((len(objects), len(rows)), np.float32))
    _, best_of_combo = _object_credits(text, objects, city, sim_fn, params, label_sim)
    layout, prox, reach = cell_nodes(text, objects, city, params)
    F = _node_credit(best_of_combo, layout, prox, rows, reach)  # (T, len(rows), W)
    nodes = F.argmax(axis=2)
    credit = np.take_along_axis(F, nodes[:, :, None], axis=2)[:, :, 0]
    return np.where(credit > 0, nodes, -1), credit.astype(np.float32)


def _node_credit(best_of_combo: np.ndarray, layout: Layout, prox: np.ndarray | None,
                 rows: np.ndarray, reach: np.ndarray | None = None) -> np.ndarray:
    """``(T, len(rows), W)`` credit of each text object for each node of the cells at
    ``rows``; with ``reach`` (:func:`object_reach`) a ring node farther than an object's
    reach earns that object nothing."""
    F = best_of_combo[:, layout.combo_of[rows]]
    if prox is not None:
        F *= prox[rows][None, :, :]
    if reach is not None:
        F *= layout.need[rows][None, :, :] <= reach[:, None, None]
    return F


def _best_per_cell(best_of_combo: np.ndarray, layout: Layout, prox: np.ndarray | None,
                   n_cells: int, reach: np.ndarray | None = None) -> np.ndarray:
    """``(T, n_cells)`` best node credit per text object, visiting matching nodes only.

    Equal to ``_node_credit(...).max(axis=2)`` over every cell (the same float32
    products, and a max is exact), without the dense ``(T, cells, nodes)`` array: a
    query label matches ~3 % of a city's nodes (median on the hand-written set).
    """
    indptr, node_rows, node_prox, node_need = layout.combo_nodes(prox,
                                                                 best_of_combo.shape[1])
    t_idx, u_idx = np.nonzero(best_of_combo > 0)
    starts, counts = indptr[u_idx], indptr[u_idx + 1] - indptr[u_idx]
    pair = np.repeat(np.arange(len(u_idx)), counts)
    # node entry of each (object, set) pair's k-th node: start of its range plus k
    entry = np.arange(len(pair)) - np.repeat(np.cumsum(counts) - counts, counts) + starts[pair]
    values = best_of_combo[t_idx, u_idx][pair]
    if node_prox is not None:
        values = values * node_prox[entry]
    if reach is not None:
        values = values * (node_need[entry] <= reach[t_idx[pair]])
    n_t = len(best_of_combo)
    best = np.zeros(n_cells * n_t, np.float32)
    np.maximum.at(best, node_rows[entry] * n_t + t_idx[pair], values)
    # Objects vary fastest, as in the dense gather's result: the weighted sum over
    # objects then adds in the same order, to the last bit.
    return best.reshape(n_cells, n_t).T


def _top_nodes(F: np.ndarray, m: int) -> np.ndarray:
    """``(T, C, m)`` node columns holding each row's ``m`` largest credits of ``F``.

    The same nodes as ``argpartition(-F, m - 1)[..., :m]`` wherever that matters: the
    relation score is a max of products with these credits, so which zero-credit
    columns fill a row with fewer than ``m`` matches changes nothing. ``m`` argmax
    passes find the top set; where it is not unique (the ``m``-th credit ties the
    next, e.g. two equally close bus stops) those rows alone go through
    ``argpartition``, which selects per row and so picks as it does over the whole
    array. The partition over every head row was half of the match stage.
    """
    work = F.copy()
    top = np.empty(F.shape[:2] + (m,), np.intp)
    for k in range(m):
        idx = work.argmax(axis=2)[:, :, None]
        top[:, :, k] = idx[:, :, 0]
        if k == m - 1:
            last = np.take_along_axis(work, idx, axis=2)[:, :, 0]
        np.put_along_axis(work, idx, -1.0, axis=2)
    tied = (last > 0) & (work.max(axis=2) == last)
    if tied.any():
        top[tied] = np.argpartition(-F[tied], m - 1, axis=1)[:, :m]
    return top


def _relation_score(text: SceneGraph, objects: list[int], weight: np.ndarray, F: np.ndarray,
                    pos: np.ndarray, params: MatchParams,
                    seen_pos: np.ndarray | None = None) -> np.ndarray:
    """Weighted relation credit of the cells in ``F`` (T, C, N) with positions ``pos``;
    relations to the observer read ``seen_pos`` (``pos`` with a named line's pieces at
    its nearest piece, :meth:`CityGraphs.line_positions`) where given."""
    m = min(params.top_m, F.shape[2])
    top = _top_nodes(F, m) if F.shape[2] > m else \
        np.broadcast_to(np.arange(F.shape[2]), F.shape).copy()
    top_f = np.take_along_axis(F, top, axis=2)  # (T, C, m)
    credit, total_w = np.zeros(F.shape[1], np.float32), 0.0
    c_index = np.arange(F.shape[1])[:, None]
    # the top nodes' positions by one flat take: (C, m, 2) per object
    flat = np.ascontiguousarray(pos if seen_pos is None else seen_pos).reshape(-1, 2)
    first_of_cell = c_index * pos.shape[1]
    for r in slot_relations(text, objects, weight):
        a = r.a
        if r.b is not None:
            pa = pos[c_index, top[a]]  # (C, m, 2)
            pb = pos[c_index, top[r.b]]
            d = pa[:, :, None, :] - pb[:, None, :, :]  # (C, m, m, 2)
            both = top_f[a][:, :, None] * top_f[r.b][:, None, :]
            score = (both * _relation_credit(d, r.relation, params)).max(axis=(1, 2))
        else:
            pa = flat[first_of_cell + top[a]]  # (C, m, 2), displacement from the cell point
            sq = pa * pa
            length = np.sqrt(sq[..., 0] + sq[..., 1])  # |pa|, as np.linalg.norm sums it
            credit_a = _relation_credit(pa, r.relation, params, length)
            if r.metres is not None:
                credit_a = credit_a * _distance_credit(pa, r.metres, params, length)
            score = (top_f[a] * credit_a).max(axis=1)
        credit += r.weight * score
        total_w += r.weight
    return params.relation_weight * credit / total_w if total_w > 0 else credit
