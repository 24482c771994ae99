"""The lattice of observer positions searched around the top cells: a coarse grid over
their neighbourhoods and a fine one around each distinct place it finds."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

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
