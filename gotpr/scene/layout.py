"""The nodes a cell is matched on: its own scene's nearest, and a ring of things beyond it.

A cell's scene holds the features within the city's radius of its point. People also
name things farther off ("bus stops about 45 m west" from a spot 30 m from the nearest
cell point); such a thing lies in a neighbouring cell's scene but not in this one's, so
the cell that is right cannot match it. A ring layout adds to each cell the nodes of
other cells' scenes that lie between ``inner_m`` and ``outer_m`` from its point and are
not in its own scene, each at the nearest of the positions the other scenes give it (its
nearest point to their cell points: exact for a point feature, a few metres long for a
line passing by); the matcher discounts them by distance (:meth:`Layout.proximity`).
Built at load from the scene tables alone: nothing is rebuilt.

Columns of a layout row: the cell's own nodes first (nearest first, as the scene has
them), then its ring nodes (nearest first), at most ``max_nodes`` together; pads after.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from gotpr.scene.geometry import EARTH_RADIUS_M


@dataclass
class Layout:
    """What each cell is matched on.

    Attributes
    ----------
    combo_of
        ``(n_cells, W)`` descriptor set of each column (see
        :meth:`~gotpr.scene.citygraphs.CityGraphs.term_combos`).
    pos
        ``(n_cells, W, 2)`` float32 east/north metres from the cell point.
    source
        ``(n_cells, W)`` the scene node each column is, as a flat index
        ``row * width + col`` into the city's ``(n_cells, width)`` node layout; -1 pads.
        A ring column's node belongs to another cell.
    own
        ``(n_cells,)`` columns holding the cell's own nodes (the ring follows them).
    need
        ``(n_cells, W)`` float32 how far a text object must reach to be matched on the
        column: a ring node's distance from the cell point, 0 for own nodes and pads.
    ring_m
        The ring's outer radius, None for a layout of own nodes only.
    """

    combo_of: np.ndarray
    pos: np.ndarray
    source: np.ndarray
    own: np.ndarray
    need: np.ndarray
    ring_m: float | None = None
    _proximity: dict = field(default_factory=dict, repr=False)
    _nodes: dict = field(default_factory=dict, repr=False)

    @property
    def width(self) -> int:
        return self.combo_of.shape[1]

    def proximity(self, close_m: float, far_m: float, far_credit: float,
                  ring_credit: float | None = None) -> np.ndarray:
        """``(n_cells, W)`` credit factor of each column's distance from the cell point.

        Own nodes: 1 within ``close_m``, falling linearly to ``far_credit`` at ``far_m``.
        Ring nodes: from ``far_credit`` at ``far_m`` on to ``ring_credit`` at ``ring_m``.
        Pads of a ring layout: 0. Cached.
        """
        key = (close_m, far_m, far_credit, ring_credit)
        if key not in self._proximity:
            r = np.linalg.norm(self.pos, axis=2)
            ramp = np.clip((r - close_m) / max(far_m - close_m, 1e-6), 0.0, 1.0)
            prox = (1.0 - (1.0 - far_credit) * ramp).astype(np.float32)
            if self.ring_m is not None:
                col = np.arange(self.width)[None, :]
                ring = (col >= self.own[:, None]) & (self.source >= 0)
                low = far_credit if ring_credit is None else ring_credit
                out = np.clip((r - far_m) / max(self.ring_m - far_m, 1e-6), 0.0, 1.0)
                ring_prox = (far_credit - (far_credit - low) * out).astype(np.float32)
                prox = np.where(ring, ring_prox, prox)
                prox[self.source < 0] = 0.0
            self._proximity[key] = prox
        return self._proximity[key]

    def combo_nodes(self, prox: np.ndarray | None, n_combos: int
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray]:
        """The real columns grouped by descriptor set: ``(indptr, rows, prox_of_node,
        need_of_node)``.

        The nodes of set ``u`` are ``rows[indptr[u]:indptr[u + 1]]`` (their cell rows),
        ``prox_of_node`` and ``need_of_node`` the matching entries of ``prox`` (or None)
        and of :attr:`need`. The sparse side of
        :func:`gotpr.retrieval.match.match_scores`: a query label matches ~3 % of nodes,
        so it visits those only. Cached per ``prox`` object.
        """
        key = id(prox)
        cached = self._nodes.get(key)
        if cached is None or cached[0] is not prox:
            r, c = np.nonzero(self.source >= 0)
            u = self.combo_of[r, c]
            order = np.argsort(u, kind="stable")
            indptr = np.zeros(n_combos + 1, np.int64)
            np.cumsum(np.bincount(u, minlength=n_combos), out=indptr[1:])
            node_prox = None if prox is None else prox[r, c][order]
            cached = (prox, (indptr, r[order].astype(np.int64), node_prox,
                             self.need[r, c][order]))
            self._nodes[key] = cached
        return cached[1]


def own_layout(combo_of: np.ndarray, pos: np.ndarray, real: np.ndarray,
               max_nodes: int | None) -> Layout:
    """The cells' own nodes, their first ``max_nodes`` (views of the city's arrays).

    ``real`` ``(n_cells, width)`` marks the slots holding a node with a descriptor.
    """
    w = combo_of.shape[1] if max_nodes is None else min(max_nodes, combo_of.shape[1])
    n, width = combo_of.shape
    flat = np.arange(n * width, dtype=np.int64).reshape(n, width)[:, :w]
    source = np.where(real[:, :w], flat, -1)
    # own columns end after the last real one (a slot without descriptor is a hole)
    last = np.where(real[:, :w].any(axis=1), w - np.argmax(real[:, :w][:, ::-1], axis=1), 0)
    return Layout(combo_of=combo_of[:, :w], pos=pos[:, :w], source=source,
                  own=last.astype(np.int64), need=np.zeros((n, w), np.float32))


def ring_layout(combo_of: np.ndarray, pos: np.ndarray, real: np.ndarray, lat: np.ndarray,
                lon: np.ndarray, element: np.ndarray | None, *, max_nodes: int | None,
                inner_m: float, outer_m: float) -> Layout:
    """Own nodes and the ring between ``inner_m`` and ``outer_m`` (see the module).

    ``element`` ``(n_cells, width)`` is the map element each slot holds (equal where two
    cells see one feature), -1 for pads; None (no element ids): own nodes only.
    """
    base = own_layout(combo_of, pos, real, max_nodes)
    if element is None or not len(lat):
        return base
    n, width = combo_of.shape
    limit = np.iinfo(np.int64).max if max_nodes is None else max_nodes
    # cell points on one plane (equirectangular about the city: exact to centimetres
    # over the few hundred metres a ring spans)
    lat0, lon0 = float(np.mean(lat)), float(np.mean(lon))
    centre = np.column_stack([
        np.radians(lon - lon0) * EARTH_RADIUS_M * np.cos(np.radians(lat0)),
        np.radians(lat - lat0) * EARTH_RADIUS_M])
    rows, cols = np.nonzero(real & (element >= 0))
    if not len(rows):
        return base
    xy = centre[rows] + pos[rows, cols].astype(np.float64)
    elem = element[rows, cols]
    # not a thing of the cell's own scene (any of its slots, past max_nodes too)
    n_elem = int(element.max()) + 1
    own_keys = np.unique(rows * n_elem + elem)
    parts = [_ring_of(np.arange(start, min(start + _CELLS_PER_PASS, n)), centre, xy, elem,
                      own_keys, n_elem, base.own, inner_m, outer_m, limit)
             for start in range(0, n, _CELLS_PER_PASS)]
    cell, sample, col, d = (np.concatenate([p[k] for p in parts]) for k in range(4))
    w = max(base.width, int(col.max()) + 1 if len(col) else 0)
    out_combo = np.zeros((n, w), combo_of.dtype)
    out_pos = np.zeros((n, w, 2), np.float32)
    out_src = np.full((n, w), -1, np.int64)
    out_combo[:, :base.width] = base.combo_of
    out_pos[:, :base.width] = base.pos
    out_src[:, :base.width] = base.source
    src_row, src_col = rows[sample], cols[sample]
    out_combo[cell, col] = combo_of[src_row, src_col]
    out_pos[cell, col] = (xy[sample] - centre[cell]).astype(np.float32)
    out_src[cell, col] = src_row * width + src_col
    need = np.zeros((n, w), np.float32)
    need[cell, col] = d
    return Layout(combo_of=out_combo, pos=out_pos, source=out_src, own=base.own, need=need,
                  ring_m=float(outer_m))


#: Cells whose ring candidates are gathered in one pass: bounds the pairs held at once
#: (a dense city's cell sees a few thousand samples within the ring's buckets).
_CELLS_PER_PASS = 2048


def _ring_of(cells: np.ndarray, centre: np.ndarray, xy: np.ndarray, elem: np.ndarray,
             own_keys: np.ndarray, n_elem: int, own: np.ndarray, inner_m: float,
             outer_m: float, limit: int) -> tuple[np.ndarray, ...]:
    """The ring columns of ``cells``: ``(cell, sample, col, dist)``, each element once
    per cell at its nearest sample, nearest first after the cell's own columns, below
    ``limit`` columns."""
    local, sample = _pairs_within(centre[cells], xy, outer_m)
    cell = cells[local]
    d = np.hypot(*(xy[sample] - centre[cell]).T)
    keys = cell * n_elem + elem[sample]
    at = np.minimum(np.searchsorted(own_keys, keys), len(own_keys) - 1)
    keep = (d > inner_m) & (d <= outer_m) & (own_keys[at] != keys)
    cell, sample, d, keys = cell[keep], sample[keep], d[keep], keys[keep]
    order = np.lexsort((d, keys))
    cell, sample, d, keys = cell[order], sample[order], d[order], keys[order]
    first = np.r_[True, keys[1:] != keys[:-1]] if len(keys) else np.zeros(0, bool)
    cell, sample, d = cell[first], sample[first], d[first]
    order = np.lexsort((elem[sample], d, cell))
    cell, sample, d = cell[order], sample[order], d[order]
    starts = np.r_[0, np.flatnonzero(cell[1:] != cell[:-1]) + 1]
    sizes = np.diff(np.r_[starts, len(cell)])
    rank = np.arange(len(cell)) - np.repeat(starts, sizes)
    col = own[cell] + rank
    keep = col < limit
    return cell[keep], sample[keep], col[keep], d[keep]


def _pairs_within(centre: np.ndarray, xy: np.ndarray, radius: float
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Every ``(cell, sample)`` pair whose points may lie within ``radius``: the samples
    in the 3 x 3 buckets of side ``radius`` around each cell point (a superset; the
    caller measures). Numpy only: no spatial index to import on the query side."""
    def bucket(p):
        b = np.floor(p / radius).astype(np.int64)
        return (b[:, 0] << 32) + b[:, 1]

    key = bucket(xy)
    order = np.argsort(key, kind="stable")
    sorted_key = key[order]
    home = np.floor(centre / radius).astype(np.int64)
    cells, samples = [], []
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            want = ((home[:, 0] + dx) << 32) + (home[:, 1] + dy)
            lo = np.searchsorted(sorted_key, want, side="left")
            hi = np.searchsorted(sorted_key, want, side="right")
            counts = hi - lo
            cell = np.repeat(np.arange(len(centre), dtype=np.int64), counts)
            start = np.repeat(lo - (np.cumsum(counts) - counts), counts)
            cells.append(cell)
            samples.append(order[np.arange(int(counts.sum())) + start])
    return np.concatenate(cells), np.concatenate(samples)
