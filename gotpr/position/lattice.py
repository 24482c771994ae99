"""The structured match evaluated from any observer position, vectorized over a lattice.

:func:`gotpr.retrieval.match.match_scores` scores a cell as seen from its centre: each
text object's best node (label credit times a proximity factor), then each stated
relation checked on the nodes' positions relative to the cell point. Here the same
credits and the same relation and distance functions are evaluated from every point of
a lattice, with each matched object's position the nearest part of its real geometry
(a street's nearest stretch, a building's nearest wall, zero inside a polygon), so the
score says where in and around the cell the description fits best.

One module per concern, this one scoring: the lattice's points are
:mod:`gotpr.position.grid`, what each point sees of the candidates
:mod:`gotpr.position.view`; their public names are importable from here.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from gotpr.position.fineterms import replaced_near
from gotpr.position.grid import LatticeParams, fine_points, lattice_points
from gotpr.position.view import View, join_lines, view
from gotpr.retrieval.match import (
    UNIT,
    MatchParams,
    SlotRelation,
    _relation_credit,
    slot_relations,
)
from gotpr.scene.graph import SceneGraph

__all__ = ["LatticeParams", "Objects", "Scored", "View", "fine_points", "join_lines",
           "lattice_points", "proximity", "score_points", "view"]


@dataclass
class Objects:
    """The candidate map objects of each text object.

    Attributes
    ----------
    elems
        ``(E,)`` elements of :class:`CityGeometry`, every text object's candidates.
    local
        Per text object, indices into ``elems`` of its candidates.
    credit
        Per text object, the label credit of each candidate (as ``local``).
    """

    elems: np.ndarray
    local: list[np.ndarray]
    credit: list[np.ndarray]


def proximity(dist: np.ndarray, match: MatchParams, params: LatticeParams) -> np.ndarray:
    """The match's distance factor (1 within ``close_m``, ``far_credit`` at ``far_m``),
    fading to 0 over ``fade_m`` beyond."""
    ramp = np.clip((dist - match.close_m) / max(match.far_m - match.close_m, 1e-6), 0.0, 1.0)
    base = 1.0 - (1.0 - match.far_credit) * ramp
    fade = np.clip(1.0 - (dist - match.far_m) / params.fade_m, 0.0, 1.0)
    if params.closeness:
        base = base * (1.0 - params.closeness * np.clip(dist / match.far_m, 0.0, 1.0))
    return (base * fade).astype(np.float32)


@dataclass
class Scored:
    """Lattice scores with the parts the explanation reads."""

    total: np.ndarray  # (P,)
    credit: list[np.ndarray]  # per text object, (P, E_t) label x proximity credit
    #: The finer relations' terms (:class:`gotpr.position.fineterms.Term`), if scored.
    fine: list = field(default_factory=list)
    #: ``(P, T)`` what each text object costs the total at each point: its stake (its
    #: label credit's share and that of every relation it is part of) less what it
    #: earned there; :mod:`gotpr.position.robust` reads it to leave one object out.
    loss: np.ndarray | None = None


def score_points(text: SceneGraph, objects: list[int], weight: np.ndarray, cand: Objects,
                 seen: View, match: MatchParams, params: LatticeParams, *,
                 points: np.ndarray | None = None, fine=None, explain: bool = True,
                 relations: list[SlotRelation] | None = None) -> Scored:
    """The structured match score of the description from each point of ``seen``.

    As :func:`gotpr.retrieval.match.match_scores`: the weighted mean over text objects
    of their best candidate's credit, plus ``relation_weight`` times the weighted mean
    relation credit; positions are the candidates' nearest parts from the point.
    ``fine`` (a :class:`gotpr.position.relations.FineScorer`, with ``points``) adds the
    finer relations to that mean, in place of the ``near`` edges they stand for;
    ``explain`` False leaves out those that weigh nothing (nobody reads their terms).
    ``relations`` is :func:`~gotpr.retrieval.match.slot_relations` of the text when the
    caller has it (computed when None).
    """
    n_p = seen.dist.shape[0]
    prox = proximity(seen.dist, match, params)
    credit = [c[None, :] * prox[:, loc] for loc, c in zip(cand.local, cand.credit, strict=True)]
    # An object said to lie past ``far_m`` ("the main road about 70 m north") keeps at
    # that distance the credit a thing at ``far_m`` has: the proximity's fade would
    # leave it none there, where the text puts it. Measured from ``close_m`` instead,
    # the pull of nearer points goes too, but on the tune halves that cost more than
    # it gained (docs/results.md, issue 18, ``named4``).
    for t, node in enumerate(objects):
        shift = text.distances.get(node, 0.0) - match.far_m
        if shift > 0 and len(cand.local[t]):
            near = proximity(np.maximum(seen.dist[:, cand.local[t]] - np.float32(shift), 0.0),
                             match, params)
            credit[t] = cand.credit[t][None, :] * near
    best = np.stack([f.max(axis=1) if f.shape[1] else np.zeros(n_p, np.float32)
                     for f in credit], axis=1)  # (P, T)
    total = (best * weight[None, :]).sum(axis=1) / weight.sum()
    # what each object's label credit misses, then (below) its relations' misses
    obj_loss = (1.0 - best) * (weight / weight.sum())[None, :]
    fine_terms = fine.terms(points, seen, credit, explain=explain) if fine is not None else []
    if relations is None:
        relations = slot_relations(text, objects, weight)
    rings = distance_rings(text, objects, weight, relations)
    if not text.edges and not fine_terms and not rings:
        return Scored(total.astype(np.float32), credit, loss=obj_loss.astype(np.float32))
    skip = replaced_near(fine_terms)
    rel_credit = np.zeros(n_p, np.float32)
    rel_loss = np.zeros_like(obj_loss)
    total_w = 0.0
    for term in fine_terms:
        rel_credit += term.weight * term.credit
        if term.replaces:
            total_w += term.weight
            rel_loss[:, term.slot] += term.weight * (1.0 - term.credit)
    for r in (*relations, *rings):
        if r.relation == "near" and r.pair in skip:
            continue
        a = r.a
        if r.b is not None:
            if not credit[a].shape[1] or not credit[r.b].shape[1]:
                score = np.zeros(n_p, np.float32)
            else:
                ia, fa = _top(credit[a], params.pair_top)
                ib, fb = _top(credit[r.b], params.pair_top)
                pa = seen.offsets(cand.local[a], ia)  # (P, m, 2), offsets from p
                pb = seen.offsets(cand.local[r.b], ib)
                d = pa[:, :, None, :] - pb[:, None, :, :]
                both = fa[:, :, None] * fb[:, None, :]
                score = (both * _credit(d, r.relation, match, params)).max(axis=(1, 2))
        elif not credit[a].shape[1]:
            score = np.zeros(n_p, np.float32)
        else:
            loc = cand.local[a]
            dist = seen.dist[:, loc]
            if r.relation == "near" and r.metres is not None and r.metres > match.close_m:
                # "about 40 m from the bus stop": near at that distance, a ring
                c = np.exp(-np.maximum(dist - np.float32(r.metres), 0.0) / match.near_scale_m)
            else:
                c = _observer_credit(seen.east[:, loc], seen.north[:, loc], dist, r.relation,
                                     match, params)
            if r.metres is not None:
                c = c * _stated_distance_credit(dist, r.metres, match)
            score = (credit[a] * c).max(axis=1)
        rel_credit += r.weight * score
        total_w += r.weight
        # a relation between two objects is lost with either of them
        miss = r.weight * (1.0 - score)
        rel_loss[:, a] += miss
        if r.b is not None:
            rel_loss[:, r.b] += miss
    if total_w > 0:
        total = total + match.relation_weight * rel_credit / total_w
        obj_loss = obj_loss + match.relation_weight * rel_loss / total_w
    elif fine_terms:
        total = total + match.relation_weight * rel_credit / max(
            sum(t.weight for t in fine_terms), 1e-6)
    return Scored(total.astype(np.float32), credit, fine_terms,
                  loss=obj_loss.astype(np.float32))


def distance_rings(text: SceneGraph, objects: list[int], weight: np.ndarray,
                   relations: list[SlotRelation]) -> list[SlotRelation]:
    """A ``near`` relation to the speaker, at its stated distance, for each object with
    a stated distance and no relation to the speaker ("the bus stop is about 55 m
    away", "I'm about 50 m from the church"): the distance alone says the speaker
    stands on a ring around it (:func:`score_points` scores ``near`` with a distance
    past ``close_m`` as that ring)."""
    placed = {r.a for r in relations if r.b is None}
    observer = -1 if text.observer is None else text.observer
    out = []
    for k, node in enumerate(objects):
        metres = text.distances.get(node)
        if metres is not None and k not in placed:
            out.append(SlotRelation(node, observer, k, None, "near", weight[k], metres))
    return out


def _observer_credit(east: np.ndarray, north: np.ndarray, dist: np.ndarray, relation,
                     match: MatchParams, params: LatticeParams) -> np.ndarray:
    """:func:`gotpr.retrieval.match._relation_credit` of offsets ``(east, north)`` whose
    lengths ``dist`` are known, directions sharpened by ``direction_power``."""
    if isinstance(relation, str) and (relation == "near" or relation not in UNIT):
        return np.exp(-dist / match.near_scale_m)
    ux, uy = UNIT[relation] if isinstance(relation, str) else relation
    cos = east * ux
    cos += north * uy
    cos /= np.maximum(dist, 1e-6)
    np.clip(cos, 0.0, 1.0, out=cos)
    c = np.where(dist < 1.0, np.float32(0.5), _slack(cos, params))
    return _power(c, params.direction_power)


def _slack(cos: np.ndarray, params: LatticeParams) -> np.ndarray:
    """Direction cosines in [0, 1] with those within ``direction_slack_deg`` of the stated
    direction raised to 1 (the rest scaled alike)."""
    if not params.direction_slack_deg:
        return cos
    top = np.float32(np.cos(np.radians(params.direction_slack_deg)))
    return np.minimum(cos / top, np.float32(1.0))


def _stated_distance_credit(dist: np.ndarray, metres: float, match: MatchParams) -> np.ndarray:
    """:func:`gotpr.retrieval.match._distance_credit` of known distances."""
    tolerance = match.distance_tolerance_m + 0.5 * metres
    agree = np.clip(1.0 - np.abs(dist - metres) / tolerance, 0.0, 1.0)
    return (1.0 - match.distance_weight) + match.distance_weight * agree


def _power(c: np.ndarray, power: float) -> np.ndarray:
    if power == 1.0:
        return c
    if power == 4.0:  # the default: two squarings, not a pow
        c = c * c
        return c * c
    return c ** power


def _credit(d: np.ndarray, relation, match: MatchParams, params: LatticeParams) -> np.ndarray:
    """The match's relation credit, directions given ``direction_slack_deg`` and sharpened
    by ``direction_power``."""
    if relation == "near" or (isinstance(relation, str) and relation not in UNIT):
        return _relation_credit(d, relation, match)
    length = np.linalg.norm(d, axis=-1)
    u = np.asarray(UNIT[relation] if isinstance(relation, str) else relation, np.float32)
    cos = np.clip((d @ u) / np.maximum(length, 1e-6), 0.0, 1.0)
    c = np.where(length < 1.0, np.float32(0.5), _slack(cos, params))
    return _power(c, params.direction_power)


def _top(f: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Columns of each row's ``m`` largest values of ``f`` ``(P, E)``, and those values."""
    if f.shape[1] <= m:
        idx = np.broadcast_to(np.arange(f.shape[1]), f.shape)
        return idx, f
    idx = np.argpartition(-f, m - 1, axis=1)[:, :m]
    return idx, np.take_along_axis(f, idx, axis=1)
