"""One wrong statement: leave out the object that does not fit the others.

People get one thing wrong (a direction swapped, a distance doubled, an object that is
not there). The lattice's score is a weighted mean over the text's objects and their
relations, so a wrong statement pulls the best point towards where it would hold, away
from where the other statements agree. Leave-one-out on the coarse lattice: each
object's loss at a point (:attr:`gotpr.position.lattice.Scored.loss`, its stake less
what it earned there) above its own least loss over the lattice is what it costs that
point beyond what it costs anywhere (an object the map lacks costs the same
everywhere, so leaving it out changes nothing). The fit without object ``t`` is the
total plus that excess. When the best fit without one object beats the full fit's
best by ``margin`` or more, and leaving out any other object gains ``clear`` less, the
description is taken as holding one wrong statement: that object's excess is added
back (times ``share``) at every point the refinement scores, so all passes (coarse,
fine, the positions later evidence moves the places to) see the same fit, and the
explanation names the object left out.

A careful, correct description fits well somewhere: leaving out any of its objects
gains at most that object's small misfit at its best point, below the margin, and
nothing changes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class RobustParams:
    """When to leave one object out (chosen on the hand-written ``tune`` halves)."""

    #: The best fit without the object must beat the full fit's best by this much (in
    #: the lattice's score units: the label mean plus the relation mean, up to 2).
    margin: float = 0.2
    #: How much of the left-out object's excess is given back (1: all of it).
    share: float = 1.0
    #: And by this much more than leaving out any other object: when two objects would
    #: each explain the misfit, nothing says which statement is the wrong one.
    clear: float = 0.05
    #: Only texts with at least this many objects: with two, leaving one out leaves a
    #: single object that fits a great many places.
    min_objects: int = 3


@dataclass(frozen=True)
class LeftOut:
    """The object left out of the fit: its slot, its least loss over the coarse
    lattice, and how much better the best fit without it is than the full fit's."""

    slot: int
    floor: float
    gain: float


def leave_one_out(total: np.ndarray, loss: np.ndarray | None, params: RobustParams
                  ) -> LeftOut | None:
    """The object to leave out of the fit over the coarse lattice, or None.

    Parameters
    ----------
    total : numpy.ndarray
        ``(P,)`` the coarse lattice's totals (the ranking's cell term included).
    loss : numpy.ndarray
        ``(P, T)`` each object's loss at each point (:attr:`Scored.loss`).
    params : RobustParams
        The margin, the lead over the runner-up (``clear``), the share and the least
        number of objects.
    """
    if loss is None or loss.shape[1] < params.min_objects or not len(total):
        return None
    floor = loss.min(axis=0)  # (T,)
    fit_without = total[:, None] + params.share * (loss - floor[None, :])
    gain = fit_without.max(axis=0) - total.max()
    slot = int(np.argmax(gain))
    runner_up = np.partition(gain, -2)[-2] if len(gain) > 1 else -np.inf
    if gain[slot] < params.margin or gain[slot] - runner_up < params.clear:
        return None
    return LeftOut(slot=slot, floor=float(floor[slot]), gain=float(gain[slot]))


def without(total: np.ndarray, loss: np.ndarray | None, left: LeftOut | None,
            params: RobustParams) -> np.ndarray:
    """``total`` with the left-out object's excess given back (unchanged when None)."""
    if left is None or loss is None:
        return total
    return (total + params.share * (loss[:, left.slot] - left.floor)).astype(total.dtype)
