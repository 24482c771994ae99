"""The structured match evaluated from any observer position, vectorized over a lattice.

:func:`gotpr.retrieval.match.match_scores` scores a cell as seen from its centre: each
text object's best node (label credit times a proximity factor), then each stated
relation checked on the nodes' positions relative to the cell point. Here the same
credits and the same relation and distance functions are evaluated from every point of
a lattice, with each matched object's position the nearest part of its real geometry
(a street's nearest stretch, a building's nearest wall, zero inside a polygon), so the
score says where in and around the cell the description fits best.

Distances from ``P`` points to the ``S`` segments of the candidate objects are one
``(P, S)`` numpy pass; the minimum per object is a ``reduceat`` over its segments.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

from gotpr.position.geoms import CityGeometry
from gotpr.position.relations import replaced_near
from gotpr.retrieval.match import (
    UNIT,
    MatchParams,
    SlotRelation,
    _relation_credit,
    slot_relations,
)
from gotpr.scene.graph import SceneGraph

#: Bits for a segment's index in the packed (distance, segment) key of :func:`view`.
_SEG_BITS = 20
#: Grid indices are shifted by this to pack into one non-negative int64 key.
_GRID_OFFSET = 1 << 28


@dataclass(frozen=True)
class LatticeParams:
    """How far the lattice reaches and how far from it geometry is looked at."""

    #: The coarse lattice, over the top cells' neighbourhoods: it carries the
    #: probability mass (each point stands for ``step_m`` squared).
    step_m: float = 10.0
    #: Around each distinct place the coarse lattice found, a fine one (``fine_step_m``
    #: within ``fine_span_m`` on either axis) puts the answer where the score peaks.
    fine_step_m: float = 5.0
    fine_span_m: float = 5.0
    #: Radius around each top cell's centre that the lattice covers: a cell's own area
    #: (half the 50 m spacing, to its corners 35 m) and the border with its neighbours.
    reach_m: float = 35.0
    #: Segments of lines farther than this outside the lattice's box are left out (a long
    #: street's far stretches); areas keep the segments the point-in-polygon test needs.
    clip_m: float = 60.0
    #: Beyond the match's ``far_m`` (the cell radius) an object's credit fades to zero
    #: over this many metres: from there it would not be part of the cell's scene.
    fade_m: float = 15.0
    #: Object-object relations are checked on each object's best few candidates per point.
    pair_top: int = 4
    #: People describe what is close to them: from a point, an object's credit also
    #: falls by this share of its distance over the cell radius (``far_m``).
    closeness: float = 0.0
    #: Direction credits are raised to this power: within a cell the match's soft
    #: cosine hardly tells two spots 10 m apart; a sharper one does.
    direction_power: float = 4.0
    #: People give directions on a compass rose of eight: an object within this many
    #: degrees of the stated direction fits it fully (the cosine is scaled to reach 1
    #: there before the power), so the lattice does not prefer the one point from which
    #: every object lies exactly on a compass point.
    direction_slack_deg: float = 15.0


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


@dataclass
class View:
    """What each point sees of each candidate: ``dist`` ``(P, E)`` metres to its nearest
    part (0 inside an area) and the offset to that part as its east and north components
    ``east``, ``north`` ``(P, E)`` (contiguous, for the column gathers of the scoring).
    The offsets as ``(.., 2)`` vectors are derived from the two (:meth:`offsets`,
    :meth:`disp_at`, :attr:`disp`), never stored beside them."""

    dist: np.ndarray
    east: np.ndarray
    north: np.ndarray

    @classmethod
    def nothing(cls, n_points: int, n_elems: int) -> View:
        """A view in which no candidate is seen (at infinity, no offset)."""
        zero = np.zeros((n_points, n_elems), np.float32)
        return cls(np.full((n_points, n_elems), np.inf, np.float32), zero, zero.copy())

    @property
    def disp(self) -> np.ndarray:
        """``(P, E, 2)`` every offset (a new array each time: read it once)."""
        return np.stack([self.east, self.north], axis=2)

    def disp_at(self, rows) -> np.ndarray:
        """``(K, E, 2)`` the offsets seen from the points ``rows``."""
        return np.stack([self.east[rows], self.north[rows]], axis=2)

    def offsets(self, cols: np.ndarray, idx: np.ndarray) -> np.ndarray:
        """``(P, m, 2)``: from each point, the offsets to the candidates ``cols[idx[p]]``
        (``cols`` columns of the view, ``idx`` ``(P, m)`` positions in ``cols``)."""
        rows = np.arange(len(idx))[:, None]
        return np.stack([self.east[:, cols][rows, idx], self.north[:, cols][rows, idx]],
                        axis=2)


def lattice_points(centres: np.ndarray, params: LatticeParams) -> np.ndarray:
    """``(P, 2)`` points of a ``step_m`` grid (aligned on the plane's origin) within
    ``reach_m`` of any of ``centres`` (each centre snapped to the grid), each once."""
    step = params.step_m
    dx, dy = _disc(step, params.reach_m)
    base = np.round(np.asarray(centres, float) / step).astype(np.int64)
    ix = (base[:, 0:1] + dx[None, :]).ravel()
    iy = (base[:, 1:2] + dy[None, :]).ravel()
    # one integer key per grid node: a 1-d unique, not a sort of rows
    key = np.unique(((ix + _GRID_OFFSET) << 32) | (iy + _GRID_OFFSET))
    ix, iy = (key >> 32) - _GRID_OFFSET, (key & 0xFFFFFFFF) - _GRID_OFFSET
    return np.column_stack([ix, iy]).astype(np.float64) * step


@functools.lru_cache(maxsize=8)
def _disc(step: float, reach: float) -> tuple[np.ndarray, np.ndarray]:
    """Grid offsets (in steps) of the points within ``reach`` of a grid node."""
    k = int(np.ceil(reach / step))
    off = np.arange(-k, k + 1)
    gx, gy = np.meshgrid(off, off)
    disc = (gx * gx + gy * gy) * step * step <= reach ** 2
    return gx[disc], gy[disc]


@functools.lru_cache(maxsize=8)
def _square(step: float, span: float) -> np.ndarray:
    """``(n, 2)`` offsets in metres of a ``step`` grid within ``span`` on either axis."""
    k = int(round(span / step))
    off = np.arange(-k, k + 1) * step
    gx, gy = np.meshgrid(off, off)
    return np.column_stack([gx.ravel(), gy.ravel()])


def fine_points(picks: np.ndarray, params: LatticeParams) -> tuple[np.ndarray, np.ndarray]:
    """Fine lattice points around each of ``picks`` ``(k, 2)`` and the pick each is for."""
    local = _square(params.fine_step_m, params.fine_span_m)
    pts = (np.asarray(picks, float)[:, None, :] + local[None, :, :]).reshape(-1, 2)
    return pts, np.repeat(np.arange(len(picks)), len(local))


def view(points: np.ndarray, geo: CityGeometry, elems: np.ndarray,
         params: LatticeParams) -> View:
    """Distances and offsets from each of ``points`` to each of ``elems``."""
    n_p, n_e = len(points), len(elems)
    if n_p == 0 or n_e == 0:
        return View.nothing(n_p, n_e)
    seg, owner = _kept_segments(points, geo, elems, params)
    if not len(seg):
        return View.nothing(n_p, n_e)
    tab = geo.table
    ax, ay, abx, aby, inv = (c[seg] for c in (tab.ax, tab.ay, tab.abx, tab.aby, tab.inv))
    px = points[:, 0:1].astype(np.float32)
    py = points[:, 1:2].astype(np.float32)
    # The nearest point of each segment: t = clip(((p - a) . ab) / |ab|^2, 0, 1), the
    # offset a + t ab - p. (P, S) float32 passes, each into a buffer of its own.
    rx = px - ax
    ry = py - ay
    t = rx * abx
    tmp = ry * aby
    t += tmp
    t *= inv
    np.clip(t, 0.0, 1.0, out=t)
    dx = t * abx
    dx -= rx
    dy = np.multiply(t, aby, out=tmp)
    dy -= ry
    d2 = np.multiply(dx, dx, out=t)
    d2 += np.multiply(dy, dy, out=rx)
    # owner is sorted: each kept element's segments are one run. The minimum and its
    # segment in one pass: a non-negative float32's bits order as the float does, so
    # (bits << 20) | segment reduces to both.
    n_s = len(owner)
    first_seg = np.flatnonzero(np.concatenate([[True], owner[1:] != owner[:-1]]))
    present = owner[first_seg]
    key = d2.view(np.int32).astype(np.int64)
    key <<= _SEG_BITS
    key |= np.arange(n_s)
    best = np.minimum.reduceat(key, first_seg, axis=1)
    # the nearest segment's offset: its flat index in the (P, S) passes
    arg = best & ((1 << _SEG_BITS) - 1)
    arg += (np.arange(n_p) * n_s)[:, None]
    best >>= _SEG_BITS
    dmin = np.sqrt(best.astype(np.int32).view(np.float32))
    near_x = dx.ravel().take(arg)
    near_y = dy.ravel().take(arg)
    if len(present) == n_e:  # every element kept a segment: its columns in order
        dist, east, north = dmin, near_x, near_y
    else:
        dist = np.full((n_p, n_e), np.inf, np.float32)
        east = np.zeros((n_p, n_e), np.float32)
        north = np.zeros((n_p, n_e), np.float32)
        dist[:, present] = dmin
        east[:, present] = near_x
        north[:, present] = near_y
    poly = geo.polygon[elems]
    if poly.any():
        p_in, e_in = _inside(px, py, tab, seg, owner, poly)
        dist[p_in, e_in] = 0.0
        east[p_in, e_in] = 0.0
        north[p_in, e_in] = 0.0
    return View(dist, east, north)


def join_lines(seen: View, group: np.ndarray) -> View:
    """``seen`` with each group of candidates seen as one object: every member at the
    group's nearest part (its distance and offset), in place.

    ``group`` ``(E,)`` numbers the candidates that are pieces of one named line (a street
    or a river mapped as several ways; -1: a candidate of its own). A street is where
    its nearest stretch is: "the street is just southwest" is about that stretch, not
    about another way of the same street that happens to lie southwest.
    """
    group = np.asarray(group)
    if not len(group) or group.max() < 0:
        return seen
    ids, counts = np.unique(group[group >= 0], return_counts=True)
    for g in ids[counts > 1]:
        cols = np.flatnonzero(group == g)
        d = seen.dist[:, cols]
        near = cols[d.argmin(axis=1)]
        at = np.arange(d.shape[0])
        seen.dist[:, cols] = d.min(axis=1)[:, None]
        seen.east[:, cols] = seen.east[at, near][:, None]
        seen.north[:, cols] = seen.north[at, near][:, None]
    return seen


def _kept_segments(points: np.ndarray, geo: CityGeometry, elems: np.ndarray,
                   params: LatticeParams) -> tuple[np.ndarray, np.ndarray]:
    """The segments of ``elems`` a lattice pass looks at, and each one's element (an
    index into ``elems``, sorted).

    Segments farther than ``clip_m`` outside the points' box are left out (a long
    street's far stretches); an area keeps every segment a rightward ray from a point
    could cross, so that its point-in-polygon test sees the whole ring.
    """
    seg, owner = geo.segments_of(elems)
    tab = geo.table
    lo_x, lo_y, hi_x, hi_y = (c[seg] for c in (tab.lo_x, tab.lo_y, tab.hi_x, tab.hi_y))
    p_lo, p_hi = points.min(axis=0), points.max(axis=0)
    lo, hi = p_lo - params.clip_m, p_hi + params.clip_m
    keep = (hi_x >= lo[0]) & (hi_y >= lo[1]) & (lo_x <= hi[0]) & (lo_y <= hi[1])
    poly = geo.polygon[elems]
    if poly.any():
        keep |= poly[owner] & (hi_y >= p_lo[1]) & (lo_y <= p_hi[1]) & (hi_x >= p_lo[0])
    return seg[keep], owner[keep]


def _inside(px, py, tab, seg, owner, poly) -> tuple[np.ndarray, np.ndarray]:
    """``(point, element)`` pairs where the point lies inside the area (even-odd rule
    over its ring segments: holes count)."""
    sel = np.flatnonzero(poly[owner])
    s, own = seg[sel], owner[sel]
    ax, ay, by = tab.ax[s], tab.ay[s], tab.by[s]
    # a rightward ray from a point crosses only segments spanning its y: few of them
    p_idx, s_idx = np.nonzero((ay > py) != (by > py))
    ax, ay = ax[s_idx], ay[s_idx]
    x_at = ax + (py[p_idx, 0] - ay) * tab.abx[s[s_idx]] / tab.aby[s[s_idx]]
    hit = px[p_idx, 0] < x_at
    width = int(owner.max()) + 1
    crossings = np.bincount(p_idx[hit].astype(np.int64) * width + own[s_idx[hit]],
                            minlength=len(px) * width)
    keys = np.flatnonzero(crossings % 2 == 1)
    return keys // width, keys % width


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
    #: The finer relations' terms (:class:`gotpr.position.relations.Term`), if scored.
    fine: list = field(default_factory=list)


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
    best = np.stack([f.max(axis=1) if f.shape[1] else np.zeros(n_p, np.float32)
                     for f in credit], axis=1)  # (P, T)
    total = (best * weight[None, :]).sum(axis=1) / weight.sum()
    fine_terms = fine.terms(points, seen, credit, explain=explain) if fine is not None else []
    if not text.edges and not fine_terms:
        return Scored(total.astype(np.float32), credit)
    skip = replaced_near(fine_terms)
    rel_credit = np.zeros(n_p, np.float32)
    total_w = 0.0
    for term in fine_terms:
        rel_credit += term.weight * term.credit
        total_w += term.weight if term.replaces else 0.0
    if relations is None:
        relations = slot_relations(text, objects, weight)
    for r in relations:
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
            c = _observer_credit(seen.east[:, loc], seen.north[:, loc], dist, r.relation,
                                 match, params)
            if r.metres is not None:
                c = c * _stated_distance_credit(dist, r.metres, match)
            score = (credit[a] * c).max(axis=1)
        rel_credit += r.weight * score
        total_w += r.weight
    if total_w > 0:
        total = total + match.relation_weight * rel_credit / total_w
    elif fine_terms:
        total = total + match.relation_weight * rel_credit / max(
            sum(t.weight for t in fine_terms), 1e-6)
    return Scored(total.astype(np.float32), credit, fine_terms)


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
