"""A probability spread over positions: lattice points, their log-probabilities and the
places that share them.

The refinement (:mod:`gotpr.position.refine`, issue 16) makes one for a description;
the answers to questions (:mod:`gotpr.ask.relocate`, issue 18) re-weigh it later. Both
form places from a spread the same way (distinct peaks, :func:`peaks`; each peak put
at the best point searched around it, :func:`settle`; every point's mass to its
nearest place, :func:`mass_radii`), so the module sits below them. Numpy only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Fine:
    """The finer points the refinement searched around its first peaks: each one's
    position (``xy`` on the refinement's plane, ``lat``, ``lon``), log-probability on
    the spread's scale (``logit``) and the coarse point it was searched around
    (``around``, an index into the spread's points)."""

    xy: np.ndarray
    lat: np.ndarray
    lon: np.ndarray
    logit: np.ndarray
    around: np.ndarray


@dataclass
class Spread:
    """The coarse lattice behind a description's places.

    ``lat``, ``lon`` and ``logit`` are per lattice point (its score over the softmax
    temperature: an unnormalised log-probability); ``place_logit`` the same for each
    place's own point, in the places' order. The rest are the refinement's settings the
    later evidence must share: the lattice's spacing ``step_m``, the share of a place's
    mass its radius holds (``mass``) and the least radius (``min_radius_m``), and how far
    apart two places must be to be two (``distinct_m``). ``xy`` are the points on the
    refinement's plane (metres), where the distinct-place distance was measured, and
    ``place_xy`` the places' own positions there (in the places' order);
    ``fine`` the finer points searched around the peaks, None where the places are
    fixed sites (the ranked cells' centres of a description that places no speaker).
    """

    lat: np.ndarray
    lon: np.ndarray
    logit: np.ndarray
    place_logit: np.ndarray
    step_m: float
    mass: float
    min_radius_m: float
    distinct_m: float
    xy: np.ndarray | None = None
    fine: Fine | None = None
    place_xy: np.ndarray | None = None
    #: How many places the refinement looked for (it took :data:`SPARE_PEAKS` more
    #: peaks, the fine search moving some of them together).
    wanted: int = 0


#: Peaks taken beyond the places wanted: the search around each may bring two within
#: the distinct-place distance, and one of them then goes.
SPARE_PEAKS = 3


def peaks(xy: np.ndarray, score: np.ndarray, k: int, min_m: float) -> list[int]:
    """Up to ``k`` points, best first, none within ``min_m`` of a better one."""
    work = score.astype(np.float64)
    picks: list[int] = []
    while len(picks) < k:
        i = int(np.argmax(work))
        if not np.isfinite(work[i]):  # every point taken or suppressed
            break
        picks.append(i)
        d = xy - xy[i]
        d *= d
        work[np.sqrt(d[:, 0] + d[:, 1]) < min_m] = -np.inf
    return picks


def best_of_groups(values: np.ndarray, group: np.ndarray) -> np.ndarray:
    """Per group (``0 .. max(group)``), the index of its best value (the first of ties,
    as ``argmax``)."""
    order = np.lexsort((-values, group))
    first = np.flatnonzero(np.r_[True, group[order][1:] != group[order][:-1]])
    return order[first]


def distinct(xy: np.ndarray, k: int, min_m: float) -> np.ndarray:
    """Of points ``xy`` (best first), up to ``k``, each at least ``min_m`` from every
    point taken before it: their indices."""
    d = np.sqrt(((xy[:, None, :] - xy[None, :, :]) ** 2).sum(axis=2))
    far = (d >= min_m).tolist()
    kept: list[int] = []
    for j in range(len(xy)):
        if len(kept) < k and all(far[j][i] for i in kept):
            kept.append(j)
    return np.asarray(kept, np.int64)


def settle(xy: np.ndarray, score: np.ndarray, group: np.ndarray, k: int,
           min_m: float) -> np.ndarray:
    """The places among searched points ``xy`` (``score`` each; ``group`` the peak each
    was searched around): each peak's best point, best first (ties keep their order),
    then up to ``k`` of them at least ``min_m`` apart. Their indices into ``xy``."""
    spots = best_of_groups(score, group)
    spots = spots[np.argsort(-score[spots], kind="stable")]
    return spots[distinct(xy[spots], k, min_m)]


def non_increasing(values) -> list[float]:
    """The non-increasing sequence nearest to ``values`` in squared error, with the same
    sum (pooled adjacent violators): where a later value is larger than an earlier one,
    the run they form shares its total equally. Places in the order of their peaks with
    their masses through it never show a lower answer holding more than a higher one."""
    blocks: list[list[float]] = []  # [total, count] per pooled run
    for v in values:
        blocks.append([float(v), 1.0])
        while len(blocks) > 1 and (blocks[-2][0] / blocks[-2][1]
                                   < blocks[-1][0] / blocks[-1][1]):
            total, count = blocks.pop()
            blocks[-1][0] += total
            blocks[-1][1] += count
    return [t / c for t, c in blocks for _ in range(int(c))]


def disc_mass(at: np.ndarray, pts: np.ndarray, prob: np.ndarray, radius_m: float) -> np.ndarray:
    """For each position ``at``, the probability of the points ``pts`` within
    ``radius_m`` of it (the spread seen through a disc: a peak holding mass around it
    above a lone spike)."""
    d2 = ((at[:, None, :] - pts[None, :, :]) ** 2).sum(axis=2)
    return (d2 <= radius_m * radius_m) @ prob


def nearest(pts: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """For each of ``pts``, the index of the nearest of ``xy`` (the place it belongs to)."""
    return np.argmin(((pts[:, None, :] - xy[None, :, :]) ** 2).sum(axis=2), axis=1)


def mass_radii(pts: np.ndarray, prob: np.ndarray, owner: np.ndarray, xy: np.ndarray,
               mass: float, floor: float) -> tuple[list[float], list[float]]:
    """Per place ``xy[k]``, the probability of the points it owns (``owner == k``) and
    the distance from it within which ``mass`` of that probability lies (at least
    ``floor``).

    Each place's points in distance order, as rows of one padded array: one cumulative
    sum over the rows gives every place's running mass.
    """
    n = len(xy)
    sizes = np.bincount(owner, minlength=n)
    by_place = np.argsort(owner, kind="stable")  # each place's points in lattice order
    ends = np.cumsum(sizes)
    starts = ends - sizes
    p_by = prob[by_place]
    shares = [float(p_by[a:b].sum()) for a, b in zip(starts.tolist(), ends.tolist(),
                                                      strict=True)]
    r = np.linalg.norm(pts - xy[owner], axis=1)
    order = np.lexsort((r, owner))  # by place, then distance (ties in lattice order)
    slot = np.arange(len(order)) - starts[owner[order]]
    width = int(sizes.max()) if n else 0
    p_rows = np.zeros((n, width))
    r_rows = np.zeros((n, width))
    p_rows[owner[order], slot] = prob[order]
    r_rows[owner[order], slot] = r[order]
    cum = np.cumsum(p_rows, axis=1)
    radii = []
    for k in range(n):
        total = shares[k]
        if sizes[k] == 0 or total <= 0 or cum[k, sizes[k] - 1] <= 0:
            radii.append(floor)
            continue
        # the first point whose running share reaches ``mass`` (a searchsorted)
        at = int(np.count_nonzero(cum[k, :sizes[k]] / total < mass))
        radii.append(float(max(r_rows[k, at], floor)))
    return shares, radii
