"""What each lattice point sees of each candidate object: the distance to its nearest part
(zero inside an area) and the offset to that part.

Distances from ``P`` points to the ``S`` segments of the candidate objects are one
``(P, S)`` numpy pass; the minimum per object is a ``reduceat`` over its segments.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gotpr.position.extents import shrink
from gotpr.position.geoms import CityGeometry
from gotpr.position.grid import LatticeParams

#: Bits for a segment's index in the packed (distance, segment) key of :func:`view`.
_SEG_BITS = 20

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
    if geo.extent is not None:
        shrink(dist, east, north, geo.extent[elems])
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
