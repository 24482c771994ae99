"""A probability spread over positions: lattice points, their log-probabilities and the
places that share them.

The refinement (:mod:`gotpr.position.refine`, issue 16) makes one for a description;
the answers to questions (:mod:`gotpr.ask.relocate`, issue 18) re-weigh it later. Both
split a spread among places the same way (:func:`mass_radii`), so the module sits below
them. Numpy only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Spread:
    """The coarse lattice behind a description's places.

    ``lat``, ``lon`` and ``logit`` are per lattice point (its score over the softmax
    temperature: an unnormalised log-probability); ``place_logit`` the same for each
    place's own point, in the places' order. The rest are the refinement's settings the
    later evidence must share: the lattice's spacing ``step_m``, the share of a place's
    mass its radius holds (``mass``) and the least radius (``min_radius_m``), and how far
    apart two places must be to be two (``distinct_m``).
    """

    lat: np.ndarray
    lon: np.ndarray
    logit: np.ndarray
    place_logit: np.ndarray
    step_m: float
    mass: float
    min_radius_m: float
    distinct_m: float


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
