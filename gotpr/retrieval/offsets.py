"""A cell seen from a few spots around its point: for writers standing between points.

Cell points lie on a 50 m grid, so a writer's spot can be up to half a diagonal (35 m)
from the nearest one. From there the things named lie elsewhere than they do from the
cell point: a pond 15 m south of the spot is 40 m off the cell point, or outside its
scene altogether, and "south" of the spot is south-east of the point. The structured
match (:mod:`gotpr.retrieval.match`) scores a cell from its point only.

Here the best-ranked cells are scored again from a few positions around their points
(:func:`offset_points`: the point itself and ``directions`` positions ``radius_m`` from
it), each with the same label credits, proximity, reach, relation and distance
functions the match uses from the point, on the nodes of the cell's ring layout (its
own scene and the things of other scenes up to ``MatchParams.ring_m``), every distance
and direction measured from the position instead. From the point itself the score is
the match's own (but for which of equally credited nodes a relation checks). A cell's
gain is how much its best position beats its point (less a ``penalty`` for moving off
it); :func:`offset_gain` returns it, and :func:`raise_cells` adds it to a fused score on
the match's z-scale (what the hybrid ranking does, :mod:`gotpr.retrieval.methods.hybrid`).

The nodes' positions are those the scenes store: each feature's nearest point to the
cell point. For a point feature that is exact from anywhere; for a line or an area
seen from an offset position it is a point of the feature, not its nearest part, so an
offset position can only under-credit a long street, never credit what is not there.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from gotpr.retrieval.match import (
    MatchParams,
    _relation_score,
    _seen_positions,
    object_reach,
)
from gotpr.scene.citygraphs import CityGraphs
from gotpr.scene.graph import SceneGraph


@dataclass(frozen=True)
class OffsetParams:
    """Which cells are scored from around their points, and how far around.

    ``rows`` 0 turns the stage off (the ranking is the fusion's own).
    """

    #: The best cells of the fused ranking scored from around their points.
    rows: int = 10
    #: How far from the point the positions lie. Most spots lie 10-30 m from their
    #: nearest cell point; farther out the scenes' stored positions of lines and areas
    #: (their nearest points to the cell point) stray from what the position sees, and
    #: the positions of neighbouring cells meet, so neighbours look alike.
    radius_m: float = 15.0
    #: Positions on the circle (4: the compass points; 8: the diagonals too).
    directions: int = 8
    #: Taken off an offset position's score: a cell rises only where a position off its
    #: point fits clearly better. Looking from more places gives chance fits more
    #: chances; without it neighbouring look-alike cells rise with the right one.
    penalty: float = 0.2
    #: The gain's weight in the fused score (on the z-scale of the match).
    weight: float = 0.7


@functools.lru_cache(maxsize=8)
def offset_points(radius_m: float, directions: int) -> np.ndarray:
    """``(1 + directions, 2)`` east/north metres: the cell point, then ``directions``
    positions ``radius_m`` from it, the first due north, clockwise."""
    angle = np.arange(directions) * (2.0 * np.pi / max(directions, 1))
    ring = radius_m * np.column_stack([np.sin(angle), np.cos(angle)])
    out = np.vstack([np.zeros((1, 2)), ring]).astype(np.float32)
    out.setflags(write=False)
    return out


def offset_scores(text: SceneGraph, city: CityGraphs, rows, offsets: np.ndarray,
                  credits: tuple[np.ndarray, np.ndarray],
                  params: MatchParams | None = None) -> np.ndarray:
    """The structured match of ``text`` at the cells ``rows`` seen from each position
    ``cell point + offsets[k]``.

    ``credits`` is the ``(weight, best_of_combo)`` of
    :func:`~gotpr.retrieval.match.object_credits` under ``params``. A node within
    ``far_m`` of the position earns the match's own-scene proximity from there; one
    farther, the ring's, and only from a text object whose reach
    (:func:`~gotpr.retrieval.match.object_reach`) gets that far. Relations to the
    observer read the displacement from the position; a named line's pieces are seen
    at its nearest piece to the cell point (as the match sees them).

    Returns
    -------
    numpy.ndarray
        ``(len(rows), len(offsets))`` float32 in [0, 1 + relation_weight].
    """
    params = params or MatchParams()
    rows = np.asarray(rows, np.int64)
    offsets = np.asarray(offsets, np.float32)
    n_r, n_o = len(rows), len(offsets)
    objects = [i for i in range(text.n_nodes) if i != text.observer]
    if not objects or n_r == 0 or n_o == 0:
        return np.zeros((n_r, n_o), np.float32)
    weight, best_of_combo = credits
    ring_m = params.ring_m
    layout = city.layout(params.max_nodes, ring_m, params.far_m)
    # Only the columns some object credits count (a label matches a few per cent of a
    # scene's nodes): each row's credited columns first, the rest cut off. Zero-credit
    # columns add nothing to a max or to a relation's products.
    label = best_of_combo[:, layout.combo_of[rows]]  # (T, R, W)
    live = (label > 0).any(axis=0) & (layout.source[rows] >= 0)
    width = max(int(live.sum(axis=1).max()), 1)
    cols = np.argsort(~live, axis=1, kind="stable")[:, :width]  # (R, k)
    valid = np.take_along_axis(live, cols, axis=1)
    label = np.take_along_axis(label, cols[None], axis=2) * valid[None]
    pos = np.take_along_axis(layout.pos[rows], cols[:, :, None], axis=1)  # (R, k, 2)
    rel = pos[:, None, :, :] - offsets[None, :, None, :]  # (R, O, k, 2) from the position
    r = np.sqrt((rel * rel).sum(axis=3))
    ramp = np.clip((r - params.close_m) / max(params.far_m - params.close_m, 1e-6), 0.0, 1.0)
    prox = 1.0 - (1.0 - params.far_credit) * ramp
    if ring_m is not None:
        out = np.clip((r - params.far_m) / max(ring_m - params.far_m, 1e-6), 0.0, 1.0)
        ring_prox = params.far_credit - (params.far_credit - params.ring_credit) * out
        prox = np.where(r > params.far_m, ring_prox, prox)
    prox = prox.astype(np.float32)
    reach = object_reach(text, objects, params)
    reach = (np.full(len(objects), params.far_m, np.float32) if reach is None else reach)
    # (T, R, O, k): label credit x proximity, nothing past an object's reach
    F = label[:, :, None, :] * prox[None]
    F *= (r[None] <= np.maximum(reach, params.far_m)[:, None, None, None])
    F = F.reshape(len(objects), n_r * n_o, width)
    score = (weight[:, None] * F.max(axis=2)).sum(axis=0) / weight.sum()
    if text.edges:
        seen = _seen_positions(city, layout, rows)  # (R, <= W, 2)
        seen_full = layout.pos[rows].copy()
        seen_full[:, :seen.shape[1]] = seen
        seen_pos = np.take_along_axis(seen_full, cols[:, :, None], axis=1)
        at = rel.reshape(n_r * n_o, width, 2)
        seen_at = (seen_pos[:, None, :, :] - offsets[None, :, None, :]).reshape(
            n_r * n_o, width, 2)
        score = score + _relation_score(text, objects, weight, F, at, params, seen_at)
    return score.reshape(n_r, n_o).astype(np.float32)


def offset_gain(text: SceneGraph, city: CityGraphs, rows, credits: tuple[np.ndarray, np.ndarray],
                params: MatchParams, offsets: OffsetParams) -> np.ndarray:
    """``(len(rows),)`` how much the best position around each cell's point beats the
    point itself (:func:`offset_scores`, each offset position's score less
    ``offsets.penalty``); 0 where the point is best."""
    pts = offset_points(float(offsets.radius_m), int(offsets.directions))
    s = offset_scores(text, city, rows, pts, credits, params)
    if not s.size:
        return np.zeros(len(np.asarray(rows)), np.float32)
    moved = s[:, 1:].max(axis=1) - np.float32(offsets.penalty) if s.shape[1] > 1 else s[:, 0]
    return np.maximum(moved - s[:, 0], 0.0).astype(np.float32)


def raise_cells(coarse: np.ndarray, structured: np.ndarray, text: SceneGraph,
                city: CityGraphs, credits: tuple[np.ndarray, np.ndarray],
                params: MatchParams, offsets: OffsetParams) -> np.ndarray:
    """``coarse`` (a fused score of every cell with the z-scored ``structured`` match in
    it) with its best ``offsets.rows`` cells raised by ``offsets.weight`` times their
    :func:`offset_gain` over the match's standard deviation: the gain on the z-scale
    the match entered the fusion on. A cell only rises, so the raised ones stay above
    the rest."""
    head = np.argsort(-coarse, kind="stable")[:offsets.rows]
    gain = offset_gain(text, city, head, credits, params, offsets)
    sd = float(np.asarray(structured, np.float32).std())
    out = np.array(coarse, copy=True)
    out[head] += np.float32(offsets.weight / (sd if sd > 1e-9 else 1.0)) * gain
    return out
