"""The calibrator with features selected: forward selection by random folds.

Private to :mod:`gotpr.position.calibration` (which re-exports its public names):
:func:`select_features` (greedy forward selection by cross-validated log loss) and
:func:`fit_selected` (that selection per ridge penalty, the best fitted on every row).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from gotpr.errors import GotprError
from gotpr.position._callogistic import cv_loss, random_folds
from gotpr.position._calmodel import Calibrator


def select_features(rows: Sequence[Mapping], candidates: Sequence[str], *,
                    max_features: int = 3, folds: int = 5, l2: float = 1.0,
                    min_gain: float = 0.005, repeats: int = 1) -> list[str]:
    """Greedy forward selection by cross-validated log loss (on ``rows`` only).

    Adds the candidate that lowers the mean held-out log loss most, while it lowers
    it by at least ``min_gain`` (nats per row): on a hundred rows a useless feature
    lowers it a little by chance. ``repeats`` averages the loss over that many random
    fold assignments (seeds 0, 1, ...), so that one lucky split does not choose.
    """
    return _forward(rows, candidates, max_features=max_features, folds=folds, l2=l2,
                    min_gain=min_gain, repeats=repeats)[0]


def _forward(rows, candidates, *, max_features, folds, l2, min_gain, repeats):
    """:func:`select_features` and the cross-validated loss of what it chose."""
    rows = list(rows)
    assignments = [random_folds(len(rows), folds, seed) for seed in range(repeats)]

    def loss(names):
        return float(np.mean([cv_loss(rows, names, f, folds, l2) for f in assignments]))

    chosen: list[str] = []
    best = loss([])
    while len(chosen) < max_features:
        trials = {c: loss([*chosen, c]) for c in candidates if c not in chosen}
        if not trials:
            break
        name, value = min(trials.items(), key=lambda kv: kv[1])
        if value > best - min_gain:
            break
        chosen.append(name)
        best = value
    return chosen, best


#: The ridge penalties :func:`fit_selected` chooses between.
L2_GRID = (0.3, 1.0, 3.0, 10.0)


def fit_selected(rows: Sequence[Mapping], candidates: Sequence[str], *,
                 l2_grid: Sequence[float] = L2_GRID, max_features: int = 3, folds: int = 5,
                 repeats: int = 10, min_gain: float = 0.005,
                 info: Mapping | None = None) -> Calibrator:
    """The calibrator chosen on ``rows`` alone and fitted on all of them.

    For each ridge penalty of ``l2_grid``, forward selection of up to ``max_features``
    of ``candidates`` by ``folds``-fold cross-validated log loss averaged over
    ``repeats`` fold assignments (:func:`select_features`); the penalty and features
    with the lowest such loss win, and the logistic regression on them is fitted on
    every row. The file records the procedure and each penalty's choice and loss.

    Raises
    ------
    GotprError
        As :meth:`Calibrator.fit`, or when no feature lowers the loss under any penalty.
    """
    rows = list(rows)
    trials = {}
    for l2 in l2_grid:
        chosen, loss = _forward(rows, candidates, max_features=max_features, folds=folds,
                                l2=l2, min_gain=min_gain, repeats=repeats)
        if chosen:
            trials[l2] = (chosen, loss)
    if not trials:
        raise GotprError(f"no feature of {list(candidates)} predicts the rows' hits")
    l2 = min(trials, key=lambda k: trials[k][1])
    chosen, _ = trials[l2]
    return Calibrator.fit(rows, features=chosen, l2=l2, info={
        **dict(info or {}), "candidates": list(candidates),
        "selected_by": (f"per ridge penalty in {list(l2_grid)}: forward selection of up to "
                        f"{max_features} features by {folds}-fold cross-validated log loss "
                        f"averaged over {repeats} fold assignments (min gain {min_gain} "
                        f"nats); the penalty and features with the lowest loss"),
        "cv_log_loss": {str(k): {"features": v[0], "log_loss": round(v[1], 5)}
                        for k, v in trials.items()}})


