"""Across the street, at the corner, between: the parser's finer relations seen from a point.

The parser keeps "across the street from", "on the corner of" and "between" beside the
graph's ``near`` edges (:class:`gotpr.scene.graph.FineRelation`). From a lattice of
observer positions they are evaluated on the city's real geometry, vectorized over the
points, as soft credits in [0, 1] of the same form as the lattice's direction and
distance credits (label credit times proximity times the geometric agreement):

* **across**: the other side's object lies at a street's width or a little more (a
  plateau from ``across_near_m`` to ``across_far_m``) and a street line (or the line the
  text names: "across Schaanerstrasse", "across the river") crosses the segment from the
  point to the object's nearest part; without a crossing a share ``across_floor`` is
  left (a street mapped a few metres short of the corner still counts a little);
* **corner**: the point lies near a corner: where the named streets meet (their
  crossing or a shared node; one street: where it meets any street; the plural "two
  tram streets": two of its matches), or a corner of a named area or building; full
  credit within ``corner_m`` of the nearest, none ``corner_fade_m`` beyond;
* **between**: the angle at the point between the two objects' nearest parts is wide
  (half credit at ``between_deg``, full at ``between_deg + 20``), or the point is within
  ``between_seg_m`` of the segment joining them; "between the houses" takes two
  different matches of the one ground.

Only relations with the observer at one end are scored: the others say nothing about
where the speaker stands. :meth:`FineScorer.terms` gives the lattice the terms to add to
its relation mean, and :func:`fine_notes` the explanation's "held" / "failed" words
(:mod:`gotpr.position.fineterms`, with the rule for the ``near`` edges of their pairs;
importable from here).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gotpr.position.fineterms import FINE_HOLDS, Term, fine_notes, replaced_near, said_as_finer
from gotpr.position.geoms import CityGeometry
from gotpr.position.streets import StreetSegments, segments_near

__all__ = ["FINE_HOLDS", "FineParams", "FineScorer", "Term", "fine_notes", "replaced_near",
           "said_as_finer"]


@dataclass(frozen=True)
class FineParams:
    """Knobs of the finer relations (chosen on the hand-written ``tune`` half)."""

    #: Each relation's weight in the lattice's relation mean, per kind, as a multiple
    #: of its objects' weight (0 leaves it parsed and explained but not scored).
    #: Chosen on the tune half (docs/results.md, issue 16): "across" and "between" did
    #: not help there and weigh little or nothing.
    across_weight: float = 0.05
    corner_weight: float = 1.0
    between_weight: float = 0.0
    #: The kinds whose scored relation stands in for the ``near`` edges of its pairs in
    #: the mean ("near" to both streets pulls the point onto their centre lines; a
    #: corner holds anywhere about the junction); the others are a bonus beside them.
    replaces_near: tuple[str, ...] = ("corner",)
    across_near_m: float = 10.0
    across_far_m: float = 50.0
    across_zero_m: tuple[float, float] = (3.0, 80.0)
    across_floor: float = 0.25
    #: A corner holds within ``corner_m`` of where the streets' lines meet (people stand
    #: at a building's corner or on the pavement, a street's half-width or more from
    #: the centre lines' junction), fading to 0 over ``corner_fade_m``.
    corner_m: float = 25.0
    corner_fade_m: float = 20.0
    #: Two streets whose lines come this close (no shared node, no crossing) meet.
    corner_touch_m: float = 5.0
    between_deg: float = 120.0
    between_seg_m: float = 5.0
    #: The two sides' nearest parts are at least this far apart.
    between_gap_m: float = 8.0
    #: Candidates per object a relation looks at, per point: the other side of the
    #: street; the two sides of a between, all of them (the best few by credit are
    #: often pieces of one street on one side).
    top: int = 4
    between_top: int = 12
    #: Candidates per ground the corners are computed for.
    corner_candidates: int = 6


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def _crossing(points: np.ndarray, disp: np.ndarray, a: np.ndarray, b: np.ndarray,
              seg_weight: np.ndarray) -> np.ndarray:
    """``(P, m)``: the largest ``seg_weight`` of the segments ``a``-``b`` that cross the
    segment from each point to ``point + disp`` ``(P, m, 2)``; 0 where none does."""
    if not len(a):
        return np.zeros(disp.shape[:2], np.float32)
    d = disp[:, :, None, :]  # (P, m, 1, 2)
    e = (b - a)[None, None, :, :]  # (1, 1, S, 2)
    ap = a[None, None, :, :] - points[:, None, None, :]  # (P, 1, S, 2)
    denom = _cross(d, e)
    ok = np.abs(denom) > 1e-9
    safe = np.where(ok, denom, 1.0)
    t = _cross(ap, e) / safe  # along point -> object
    u = _cross(ap, d) / safe  # along the street segment
    hit = ok & (t >= 0.0) & (t <= 1.0) & (u >= 0.0) & (u <= 1.0)
    return (hit * seg_weight[None, None, :]).max(axis=2).astype(np.float32)


def _ramp(x: np.ndarray, zero: float, one: float) -> np.ndarray:
    return np.clip((x - zero) / (one - zero), 0.0, 1.0)


def _top(f: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
    if f.shape[1] <= m:
        return np.broadcast_to(np.arange(f.shape[1]), f.shape), f
    idx = np.argpartition(-f, m - 1, axis=1)[:, :m]
    return idx, np.take_along_axis(f, idx, axis=1)


class FineScorer:
    """The finer relations of one description, ready to score lattice points.

    Parameters
    ----------
    text
        The description's graph; its ``fine`` relations are what is scored.
    objects
        The text's object nodes in slot order (as :func:`gotpr.retrieval.match.object_credits`).
    weight
        ``(T,)`` the objects' weights.
    cand
        The candidates (:class:`gotpr.position.lattice.Objects`).
    geo, streets
        The city's geometry and its street lines, prepared with the city
        (:class:`StreetSegments`).
    region
        ``(centres, reach)``: the top cells' centres and how far around them (the
        lattice's reach and the geometry it looks at) streets and lines matter.
    """

    def __init__(self, text, objects, weight, cand, geo: CityGeometry, streets: StreetSegments,
                 region: tuple[np.ndarray, float], params: FineParams):
        self.text, self.cand, self.geo, self.params = text, cand, geo, params
        self.weight = weight
        self.slot = {node: k for k, node in enumerate(objects)}
        centres, reach = region
        self.region = (np.asarray(centres, np.float32).reshape(-1, 2), float(reach))
        self.streets = streets
        self._street_segs = None
        self.rels = [r for r in text.fine if self._usable(r)]
        self._corners = {}

    @property
    def active(self) -> bool:
        return bool(self.rels)

    def _usable(self, r) -> bool:
        obs = self.text.observer
        ends = (r.figure, *r.grounds)
        if obs is None or obs not in ends:
            return False
        others = [n for n in ends if n != obs]
        if r.via is not None:
            others.append(r.via)
        return bool(others) and all(n in self.slot for n in others)

    def street_segments(self):
        """``(a, b, elem)`` of the street segments about the top cells."""
        if self._street_segs is None:
            self._street_segs = self.streets.near(*self.region)
        return self._street_segs

    def _kind_weight(self, kind: str) -> float:
        p = self.params
        return {"across": p.across_weight, "corner": p.corner_weight,
                "between": p.between_weight}.get(kind, 0.0)

    def terms(self, points: np.ndarray, seen, credit: list[np.ndarray], *,
              explain: bool = True) -> list[Term]:
        """One :class:`Term` per usable finer relation, scored at ``points``.

        ``explain`` False leaves out the relations that weigh nothing: they change no
        score and serve only the explanation (the coarse lattice's terms nobody reads).
        """
        out = []
        for r in self.rels:
            if not explain and self._kind_weight(r.kind) <= 0:
                continue
            if r.kind == "across":
                t = self._across(r, points, seen, credit)
            elif r.kind == "corner":
                t = self._corner(r, points, credit)
            elif r.kind == "between":
                t = self._between(r, points, seen, credit)
            else:
                t = None
            if t is not None:
                t.replaces = (r.kind in self.params.replaces_near and r.via is None
                              and t.weight > 0)
                out.append(t)
        return out

    def _label(self, node: int) -> str:
        return self.text.labels[node]

    # --- across -------------------------------------------------------------

    def _across(self, r, points, seen, credit) -> Term | None:
        obs = self.text.observer
        other = r.grounds[0] if r.figure == obs else r.figure
        k = self.slot[other]
        n_p = len(points)
        words = f"across {self._label(r.via)}" if r.via is not None else "across the street"
        pairs = [(min(r.figure, g), max(r.figure, g))
                 for g in (r.grounds if r.via is None else (r.via,))]
        if not credit[k].shape[1]:
            z = np.zeros(n_p, np.float32)
            return Term(z, z, self._w(r, [k]), k, words, tuple(pairs))
        p = self.params
        idx, f = _top(credit[k], p.top)
        rows = np.arange(n_p)[:, None]
        loc = self.cand.local[k]
        disp = seen.offsets(loc, idx)  # (P, m, 2)
        dist = seen.dist[:, loc][rows, idx]
        near = _ramp(dist, p.across_zero_m[0], p.across_near_m)
        far = 1.0 - _ramp(dist, p.across_far_m, p.across_zero_m[1])
        if r.via is not None:
            v = self.slot[r.via]
            if not len(self.cand.local[v]):
                crossed = np.zeros(disp.shape[:2], np.float32)
            else:
                elems = self.cand.elems[self.cand.local[v]]
                a, b, owner = segments_near(self.geo, elems, *self.region)
                crossed = _crossing(points, disp, a, b, self.cand.credit[v][owner])
        else:
            a, b, _ = self.street_segments()
            crossed = _crossing(points, disp, a, b, np.ones(len(a), np.float32))
        geom = np.minimum(near, far) * (p.across_floor + (1.0 - p.across_floor) * crossed)
        return self._best(f * geom, geom, self._w(r, [k]), k, words, tuple(pairs))

    # --- corner -------------------------------------------------------------

    def _corner(self, r, points, credit) -> Term | None:
        slots = [self.slot[g] for g in r.grounds]
        key = tuple(slots)
        if key not in self._corners:
            self._corners[key] = self._corner_points(slots)
        xy, w = self._corners[key]
        words = "corner of " + " and ".join(self._label(g) for g in r.grounds)
        pairs = tuple((min(r.figure, g), max(r.figure, g)) for g in r.grounds)
        n_p = len(points)
        if not len(xy):
            z = np.zeros(n_p, np.float32)
            return Term(z, z, self._w(r, slots), slots[0], words, pairs)
        d = np.sqrt(((points[:, None, :] - xy[None, :, :]) ** 2).sum(axis=2))
        p = self.params
        geom_all = 1.0 - _ramp(d, p.corner_m, p.corner_m + p.corner_fade_m)  # (P, K)
        j = np.argmax(geom_all * w[None, :], axis=1)
        geom = geom_all[np.arange(n_p), j].astype(np.float32)
        score = (geom * w[j]).astype(np.float32)
        return Term(score, geom, self._w(r, slots), slots[0], words, pairs)

    def _corner_points(self, slots: list[int]) -> tuple[np.ndarray, np.ndarray]:
        """Corner positions ``(K, 2)`` and their label credits ``(K,)``."""
        p = self.params
        cand = self.cand

        def best(slot):
            loc = cand.local[slot]
            order = np.argsort(-cand.credit[slot], kind="stable")[:p.corner_candidates]
            return cand.elems[loc[order]], cand.credit[slot][order]

        groups = [best(s) for s in slots]
        if len(slots) >= 2:
            (ea, ca), (eb, cb) = groups[0], groups[1]
        else:
            ea, ca = groups[0]
            lines = self.geo.kind[ea] == "line" if len(ea) else np.zeros(0, bool)
            pts = []
            wts = []
            # an area's or a point object's own corners ("at the corner of the school")
            for e, c in zip(ea[~lines], ca[~lines], strict=True):
                s, t = self.geo.seg_start[e], self.geo.seg_start[e + 1]
                pts.append(self.geo.seg_a[s:t])
                wts.append(np.full(t - s, c, np.float32))
            # a street's: where it meets another street, or another of its own matches
            # (the city's streets and the matches that are not streets, element by element)
            s1, s2, se = self.street_segments()
            o1, o2, oo = self._side(np.setdiff1d(ea[lines], self.streets.elems), None)[:3]
            order = np.argsort(np.concatenate([se, oo]), kind="stable")
            streets = (np.concatenate([s1, o1])[order], np.concatenate([s2, o2])[order],
                       np.concatenate([se, oo])[order], np.ones(len(order), np.float32))
            xy, w = self._meetings(self._side(ea[lines], ca[lines]), streets)
            pts.append(xy)
            wts.append(w)
            return (np.concatenate(pts).astype(np.float32),
                    np.concatenate(wts).astype(np.float32))
        return self._meetings(self._side(ea, ca), self._side(eb, cb))

    def _side(self, elems, credit):
        """``(a, b, elem, credit)`` per segment of ``elems`` about the top cells."""
        a, b, owner = segments_near(self.geo, elems, *self.region)
        return a, b, np.asarray(elems, np.int64)[owner], \
            None if credit is None else credit[owner]

    def _meetings(self, side_a, side_b) -> tuple[np.ndarray, np.ndarray]:
        """Where an element of one side meets a different one of the other: their
        segments' crossings, and the vertices of either within ``corner_touch_m`` of the
        other. A side is ``(a, b, elem, credit)`` per segment (:meth:`_side`)."""
        a1, a2, ea, ca = side_a
        b1, b2, eb, cb = side_b
        if not len(a1) or not len(b1):
            return np.zeros((0, 2), np.float32), np.zeros(0, np.float32)
        differ = ea[:, None] != eb[None, :]  # (Sa, Sb)
        wgt = ca[:, None] * cb[None, :]
        da, db = (a2 - a1)[:, None, :], (b2 - b1)[None, :, :]
        ab = b1[None, :, :] - a1[:, None, :]
        denom = _cross(da, db)
        ok = np.abs(denom) > 1e-9
        safe = np.where(ok, denom, 1.0)
        t = _cross(ab, db) / safe
        u = _cross(ab, da) / safe
        hit = ok & differ & (t >= 0) & (t <= 1) & (u >= 0) & (u <= 1)
        ia, ib = np.nonzero(hit)
        xs = [a1[ia] + t[ia, ib][:, None] * (a2 - a1)[ia]]
        ws = [wgt[ia, ib]]
        # touching: a vertex of one within corner_touch_m of a segment of the other
        for (v1, c_v, e_v), (s1, s2, c_s, e_s) in (
                ((a1, ca, ea), (b1, b2, cb, eb)),
                ((a2, ca, ea), (b1, b2, cb, eb)),
                ((b1, cb, eb), (a1, a2, ca, ea)),
                ((b2, cb, eb), (a1, a2, ca, ea))):
            seg = s2 - s1
            l2 = np.maximum((seg * seg).sum(axis=1), 1e-12)
            rel = v1[:, None, :] - s1[None, :, :]
            tt = np.clip((rel * seg[None]).sum(axis=2) / l2[None], 0.0, 1.0)
            gap = rel - tt[:, :, None] * seg[None]
            close = ((gap * gap).sum(axis=2) <= self.params.corner_touch_m ** 2) \
                & (e_v[:, None] != e_s[None, :])
            iv, js = np.nonzero(close)
            xs.append(v1[iv])
            ws.append(c_v[iv] * c_s[js])
        return np.concatenate(xs).astype(np.float32), np.concatenate(ws).astype(np.float32)

    # --- between ------------------------------------------------------------

    def _between(self, r, points, seen, credit) -> Term | None:
        obs = self.text.observer
        n_p = len(points)
        p = self.params
        ends = [n for n in r.grounds]
        words = "between " + " and ".join(
            "me" if n == obs else self._label(n) for n in ends)
        pairs = tuple((min(r.figure, g), max(r.figure, g)) for g in r.grounds)

        def near_parts(node, m):
            """``(P, m, 2)`` offsets from the point and ``(P, m)`` credits and elements."""
            if node == obs:
                return (np.zeros((n_p, 1, 2), np.float32), np.ones((n_p, 1), np.float32),
                        np.full((n_p, 1), -1, np.int64))
            k = self.slot[node]
            if not credit[k].shape[1]:
                return None
            idx, f = _top(credit[k], m)
            loc = self.cand.local[k]
            return seen.offsets(loc, idx), f, np.asarray(loc)[idx]

        centre = near_parts(r.figure, p.top)
        if len(ends) == 1:
            y = z = near_parts(ends[0], p.between_top)
        else:
            y, z = near_parts(ends[0], p.between_top), near_parts(ends[1], p.between_top)
        slots = [self.slot[n] for n in (r.figure, *ends) if n != obs]
        w = self._w(r, slots)
        if centre is None or y is None or z is None:
            zero = np.zeros(n_p, np.float32)
            return Term(zero, zero, w, slots[0], words, pairs)
        (pc, fc, _), (py, fy, ey), (pz, fz, ez) = centre, y, z
        # offsets from the centre (the figure's nearest part) to either side, per combination
        uy = py[:, None, :, None, :] - pc[:, :, None, None, :]  # (P, c, my, 1, 2)
        uz = pz[:, None, None, :, :] - pc[:, :, None, None, :]  # (P, c, 1, mz, 2)
        ly = np.linalg.norm(uy, axis=-1)
        lz = np.linalg.norm(uz, axis=-1)
        cos = (uy * uz).sum(axis=-1) / np.maximum(ly * lz, 1e-6)
        lo = -np.cos(np.radians(p.between_deg - 20.0))
        hi = -np.cos(np.radians(p.between_deg + 20.0))
        angle = np.clip((-cos - lo) / (hi - lo), 0.0, 1.0)
        # or the centre lies close to the segment joining the two sides
        seg = uz - uy
        l2 = np.maximum((seg * seg).sum(axis=-1), 1e-6)
        t = np.clip((-(uy * seg).sum(axis=-1)) / l2, 0.0, 1.0)
        gap = np.linalg.norm(uy + t[..., None] * seg, axis=-1)
        close = np.clip(1.0 - (gap - p.between_seg_m) / p.between_seg_m, 0.0, 1.0)
        geom = np.maximum(angle, close)
        # standing on one side itself says nothing of the other
        geom = np.where((ly < 1.0) | (lz < 1.0), 0.0, geom)
        # two different objects, apart: two ways of one street meeting where the point
        # stands are not two sides
        apart = ((uz - uy) ** 2).sum(axis=-1) >= p.between_gap_m ** 2
        differ = (ey[:, None, :, None] != ez[:, None, None, :]) | (ey[:, None, :, None] < 0)
        geom = np.where(differ & apart, geom, 0.0).astype(np.float32)
        both = fc[:, :, None, None] * fy[:, None, :, None] * fz[:, None, None, :]
        flat = (both * geom).reshape(n_p, -1)
        j = np.argmax(flat, axis=1)
        score = flat[np.arange(n_p), j].astype(np.float32)
        g = geom.reshape(n_p, -1)[np.arange(n_p), j]
        return Term(score, g.astype(np.float32), w, slots[0], words, pairs)

    # --- shared -------------------------------------------------------------

    def _w(self, r, slots: list[int]) -> float:
        return float(self._kind_weight(r.kind) * np.mean([self.weight[s] for s in slots]))

    @staticmethod
    def _best(score, geom, w, slot, words, pairs) -> Term:
        j = np.argmax(score, axis=1)
        rows = np.arange(len(score))
        return Term(score[rows, j].astype(np.float32), geom[rows, j].astype(np.float32), w,
                    slot, words, pairs)
