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

from dataclasses import dataclass

import numpy as np

from gotpr.position.geoms import CityGeometry
from gotpr.retrieval.match import (
    MatchParams,
    _distance_credit,
    _opposite,
    _relation_credit,
    directed_relations,
)
from gotpr.scene.graph import SceneGraph


@dataclass(frozen=True)
class LatticeParams:
    """How far the lattice reaches and how far from it geometry is looked at."""

    step_m: float = 5.0
    #: Radius around each top cell's centre that the lattice covers: a cell's own area
    #: (half the 50 m spacing, to its corners 35 m) and the border with its neighbours.
    reach_m: float = 35.0
    #: Segments of lines farther than this outside the lattice's box are left out (a long
    #: street's far stretches); areas keep every segment for the point-in-polygon test.
    clip_m: float = 60.0
    #: Beyond the match's ``far_m`` (the cell radius) an object's credit fades to zero
    #: over this many metres: from there it would not be part of the cell's scene.
    fade_m: float = 15.0
    #: Object-object relations are checked on each object's best few candidates per point.
    pair_top: int = 4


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
    part (0 inside an area) and ``disp`` ``(P, E, 2)`` the offset to that part."""

    dist: np.ndarray
    disp: np.ndarray


def lattice_points(centres: np.ndarray, params: LatticeParams) -> np.ndarray:
    """``(P, 2)`` points of a ``step_m`` grid (aligned on the plane's origin) within
    ``reach_m`` of any of ``centres``, each once."""
    step = params.step_m
    k = int(np.ceil(params.reach_m / step))
    off = np.arange(-k, k + 1)
    gx, gy = np.meshgrid(off, off)
    disc = (gx * gx + gy * gy) * step * step <= params.reach_m ** 2
    local = np.column_stack([gx[disc], gy[disc]])
    base = np.round(np.asarray(centres, float) / step).astype(np.int64)
    cells = (base[:, None, :] + local[None, :, :]).reshape(-1, 2)
    cells = np.unique(cells, axis=0)
    pts = cells.astype(np.float64) * step
    near = np.min(np.linalg.norm(pts[:, None, :] - centres[None, :, :], axis=2), axis=1)
    return pts[near <= params.reach_m + 1e-6]


def view(points: np.ndarray, geo: CityGeometry, elems: np.ndarray,
         params: LatticeParams) -> View:
    """Distances and offsets from each of ``points`` to each of ``elems``."""
    n_p, n_e = len(points), len(elems)
    dist = np.full((n_p, n_e), np.inf, np.float32)
    disp = np.zeros((n_p, n_e, 2), np.float32)
    if n_p == 0 or n_e == 0:
        return View(dist, disp)
    starts, ends = geo.seg_start[elems], geo.seg_start[elems + 1]
    counts = ends - starts
    owner = np.repeat(np.arange(n_e), counts)
    seg = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts) \
        + np.repeat(starts, counts)
    a, b = geo.seg_a[seg], geo.seg_b[seg]
    poly = geo.polygon[elems]
    lo = points.min(axis=0) - params.clip_m
    hi = points.max(axis=0) + params.clip_m
    keep = poly[owner] | ~((np.maximum(a, b) < lo).any(axis=1)
                          | (np.minimum(a, b) > hi).any(axis=1))
    owner, a, b = owner[keep], a[keep], b[keep]
    if not len(owner):
        return View(dist, disp)
    px = points[:, 0:1].astype(np.float32)
    py = points[:, 1:2].astype(np.float32)
    ab = b - a
    length2 = (ab * ab).sum(axis=1)
    inv = np.where(length2 > 0, 1.0 / np.maximum(length2, 1e-12), 0.0).astype(np.float32)
    rx, ry = px - a[:, 0], py - a[:, 1]
    t = np.clip((rx * ab[:, 0] + ry * ab[:, 1]) * inv, 0.0, 1.0)
    dx = a[:, 0] + t * ab[:, 0] - px
    dy = a[:, 1] + t * ab[:, 1] - py
    d2 = dx * dx + dy * dy
    # owner is sorted: each kept element's segments are one run
    present, first_seg = np.unique(owner, return_index=True)
    dmin = np.minimum.reduceat(d2, first_seg, axis=1)
    group = np.searchsorted(present, owner)
    candidate = np.where(d2 <= dmin[:, group], np.arange(len(owner)), len(owner))
    arg = np.minimum.reduceat(candidate, first_seg, axis=1)
    rows = np.arange(n_p)[:, None]
    dist[:, present] = np.sqrt(dmin)
    disp[:, present, 0] = dx[rows, arg]
    disp[:, present, 1] = dy[rows, arg]
    if poly.any():
        inside = _inside(px, py, a, b, owner, poly)
        if inside is not None:
            elems_in, mask = inside
            dist[:, elems_in] = np.where(mask, 0.0, dist[:, elems_in])
            disp[:, elems_in] = np.where(mask[:, :, None], 0.0, disp[:, elems_in])
    return View(dist, disp)


def _inside(px, py, a, b, owner, poly):
    """Which points lie inside each area (even-odd rule over its ring segments)."""
    sel = poly[owner]
    if not sel.any():
        return None
    a, b, own = a[sel], b[sel], owner[sel]
    crosses_y = (a[:, 1] > py) != (b[:, 1] > py)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_at = a[:, 0] + (py - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
    hit = crosses_y & (px < x_at)
    present, first = np.unique(own, return_index=True)
    parity = np.add.reduceat(hit.astype(np.int32), first, axis=1) % 2 == 1
    return present, parity


def proximity(dist: np.ndarray, match: MatchParams, params: LatticeParams) -> np.ndarray:
    """The match's distance factor (1 within ``close_m``, ``far_credit`` at ``far_m``),
    fading to 0 over ``fade_m`` beyond."""
    ramp = np.clip((dist - match.close_m) / max(match.far_m - match.close_m, 1e-6), 0.0, 1.0)
    base = 1.0 - (1.0 - match.far_credit) * ramp
    fade = np.clip(1.0 - (dist - match.far_m) / params.fade_m, 0.0, 1.0)
    return (base * fade).astype(np.float32)


@dataclass
class Scored:
    """Lattice scores with the parts the explanation reads."""

    total: np.ndarray  # (P,)
    credit: list[np.ndarray]  # per text object, (P, E_t) label x proximity credit


def score_points(text: SceneGraph, objects: list[int], weight: np.ndarray, cand: Objects,
                 seen: View, match: MatchParams, params: LatticeParams) -> Scored:
    """The structured match score of the description from each point of ``seen``.

    As :func:`gotpr.retrieval.match.match_scores`: the weighted mean over text objects
    of their best candidate's credit, plus ``relation_weight`` times the weighted mean
    relation credit; positions are the candidates' nearest parts from the point.
    """
    n_p = seen.dist.shape[0]
    prox = proximity(seen.dist, match, params)
    credit = [c[None, :] * prox[:, loc] for loc, c in zip(cand.local, cand.credit, strict=True)]
    best = np.stack([f.max(axis=1) if f.shape[1] else np.zeros(n_p, np.float32)
                     for f in credit], axis=1)  # (P, T)
    total = (best * weight[None, :]).sum(axis=1) / weight.sum()
    if not text.edges:
        return Scored(total.astype(np.float32), credit)
    slot = {node: k for k, node in enumerate(objects)}
    rel_credit = np.zeros(n_p, np.float32)
    total_w = 0.0
    for src, dst, relation in directed_relations(text.edges):
        if src in slot and dst in slot:
            a, b = slot[src], slot[dst]
            if not credit[a].shape[1] or not credit[b].shape[1]:
                score = np.zeros(n_p, np.float32)
            else:
                ia, fa = _top(credit[a], params.pair_top)
                ib, fb = _top(credit[b], params.pair_top)
                rows = np.arange(n_p)[:, None]
                pa = seen.disp[:, cand.local[a]][rows, ia]  # (P, m, 2), offsets from p
                pb = seen.disp[:, cand.local[b]][rows, ib]
                d = pa[:, :, None, :] - pb[:, None, :, :]
                both = fa[:, :, None] * fb[:, None, :]
                score = (both * _relation_credit(d, relation, match)).max(axis=(1, 2))
            w = (weight[a] + weight[b]) / 2
        elif src in slot or dst in slot:
            a = slot[src] if src in slot else slot[dst]
            rel = relation if src in slot else _opposite(relation)
            obj = src if src in slot else dst
            if not credit[a].shape[1]:
                score = np.zeros(n_p, np.float32)
            else:
                d = seen.disp[:, cand.local[a]]
                c = _relation_credit(d, rel, match)
                if obj in text.distances:
                    c = c * _distance_credit(d, text.distances[obj], match)
                score = (credit[a] * c).max(axis=1)
            w = weight[a]
        else:
            continue
        rel_credit += w * score
        total_w += w
    if total_w > 0:
        total = total + match.relation_weight * rel_credit / total_w
    return Scored(total.astype(np.float32), credit)


def _top(f: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Columns of each row's ``m`` largest values of ``f`` ``(P, E)``, and those values."""
    if f.shape[1] <= m:
        idx = np.broadcast_to(np.arange(f.shape[1]), f.shape)
        return idx, f
    idx = np.argpartition(-f, m - 1, axis=1)[:, :m]
    return idx, np.take_along_axis(f, idx, axis=1)
