"""The calibrator on fixed features: the penalty by random folds or by cities left out.

Private to :mod:`gotpr.position.calibration` (which re-exports its public names):
:func:`fit_ridge` chooses the ridge penalty by random folds, :func:`fit_grouped` (the
committed procedure) by leave-one-group-out log loss and then recalibrates by Platt
scaling of the left-out logits; both on :data:`POSTERIOR_FEATURES` by default.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from gotpr.errors import GotprError
from gotpr.position import scores
from gotpr.position._calfeatures import hits, matrix
from gotpr.position._callogistic import (
    cv_loss,
    cv_predict,
    held_out_logits,
    logistic,
    random_folds,
    sigmoid,
    standardiser,
)
from gotpr.position._calmodel import Calibrator

#: The answer's own summaries of the refinement's probability mass, fixed beforehand (not
#: picked by a search): the top place's share of the mass, the share of the stated
#: relations that hold there, and how widely the mass spreads (its 68 % radius and the
#: spread around the best point; long-tailed, so their logs); and whether the fit left
#: one object out as not agreeing with the rest (:mod:`gotpr.position.robust`; its gain,
#: 0 when none was): the held share counts that object's failed relations, and this
#: says how much of that to believe.
#: Beside them, how the top place compares with the others the refinement found: the
#: stated relations it holds beyond the second (``held_lead``) and the effective number of
#: places by their masses (``places_eff``): a generic text fits several places about as
#: well, which the top place's share alone does not say.
POSTERIOR_FEATURES = ("log1p(top_prob)", "held_frac", "log1p(radius_m)", "log1p(spread_m)",
                      "left_out", "held_lead", "log1p(places_eff)")
#: The shift of the fit on new writers' rows (:func:`fit_grouped`, ``bench/bench_human.py
#: --platt-on-new-writers``; the committed fit has none): whether a name of the city was
#: matched. It moves the confidence of named and name-free text by how sure the fit was on
#: each where the writers were new to it, and does not enter the fit itself.
SHIFT_FEATURES = ("names_matched",)
#: The ridge penalties :func:`fit_ridge` chooses between (it has no feature selection to
#: fall back on, so heavier penalties are among them).
RIDGE_GRID = (1.0, 3.0, 10.0, 30.0, 100.0)


def fit_ridge(rows: Sequence[Mapping], features: Sequence[str] = POSTERIOR_FEATURES, *,
              l2_grid: Sequence[float] = RIDGE_GRID, folds: int = 5, repeats: int = 10,
              info: Mapping | None = None) -> Calibrator:
    """Ridge logistic regression on a fixed list of features, its penalty chosen on
    ``rows`` alone by ``folds``-fold cross-validated log loss averaged over ``repeats``
    fold assignments, then fitted on every row.

    Against :func:`fit_selected`, nothing discrete is chosen: on the dev set's tune rows
    the forward selection changed its features with each code version and fold
    assignment, and cross-validated around the whole procedure (the selection redone in
    every fold) it predicted worse than the fixed features. The file records the
    procedure, each penalty's loss, and the out-of-fold scores
    (:func:`gotpr.position.scores.scores`) at the chosen penalty beside their floor.

    Raises
    ------
    GotprError
        As :meth:`Calibrator.fit`.
    """
    rows = list(rows)
    features = list(features)
    x = matrix(rows, features)  # a missing feature fails here, naming it
    y = hits(rows)
    if len(rows) < folds or y.min() == y.max():
        return Calibrator.fit(rows, features=features, l2=float(l2_grid[0]), info=info)
    assignments = [random_folds(len(rows), folds, seed) for seed in range(repeats)]
    losses = {float(l2): float(np.mean([cv_loss(rows, features, f, folds, l2)
                                        for f in assignments])) for l2 in l2_grid}
    l2 = min(losses, key=losses.get)
    oof = np.stack([cv_predict(x, y, f, folds, l2) for f in assignments])
    cv = {k: float(np.mean([getattr(scores, k)(p, y) for p in oof])) for k in scores.SCORES}
    low = scores.floor(oof.mean(axis=0))
    return Calibrator.fit(rows, features=features, l2=l2, info={
        **dict(info or {}),
        "selected_by": (f"fixed features; ridge penalty in {list(map(float, l2_grid))} by "
                        f"{folds}-fold cross-validated log loss averaged over {repeats} "
                        f"fold assignments (gotpr.position.calibration.fit_ridge)"),
        "cv_log_loss": {str(k): round(v, 5) for k, v in losses.items()},
        "cv_scores": {k: round(v, 4) for k, v in cv.items()},
        "cv_floor": {k: [round(m, 4), round(q, 4)] for k, (m, q) in low.items()}})


def fit_grouped(rows: Sequence[Mapping], groups: Sequence[str],
                features: Sequence[str] = POSTERIOR_FEATURES, *,
                l2_grid: Sequence[float] = RIDGE_GRID, shift_features: Sequence[str] = (),
                platt_rows: Sequence[bool] | None = None, info: Mapping | None = None
                ) -> Calibrator:
    """Ridge logistic regression on fixed features, every choice made by how well it
    predicts a group (a city) it was not fitted on, then recalibrated on those predictions.

    1. The ridge penalty of ``l2_grid`` with the lowest leave-one-group-out log loss.
    2. At that penalty each row's logit from the fit on the other groups; a logistic
       regression of the hits on these logits alone (Platt scaling) gives a slope and an
       intercept: how far the fit's logit is to be trusted on a group it has not seen.
    3. The fit on every row, its logit mapped by that slope and intercept. The map is
       folded into the coefficients, so the file and :meth:`Calibrator.predict` are those
       of any calibrator.

    ``shift_features`` (none by default) enter the Platt map only, beside the logit: each
    gets a coefficient there, learnt on the left-out groups' logits alone, and none in
    the fit of step 1. Such a feature shifts the confidence of the rows where it is set
    by how much the fit on other groups was over- or under-sure on them (say, name-free
    text), not by how it separates hits within the groups fitted on.

    ``platt_rows`` (one flag per row; default every row) are the rows whose left-out-group
    logits fit the Platt map (step 2); the penalty and the fit of steps 1 and 3 use every
    row. With the rows of the writers a system was never tuned on, the map says how far
    to trust the fit on text like theirs rather than on the average row. Where the
    flagged rows of a fit hold only one outcome, every row fits its map.

    Against :func:`fit_ridge` (random folds), the rows of one city never score a fit that
    saw that city: hidden test text is from other cities and other writers, and random
    folds put rows of the same streets and the same writer on both sides. The file records
    the procedure, each penalty's loss, the slope and intercept, the rows per group and the
    scores of the whole procedure run once per left-out group on the others
    (:func:`gotpr.position.scores.scores`) beside their floor.

    Raises
    ------
    GotprError
        As :meth:`Calibrator.fit`; ``groups`` (or ``platt_rows``) not one per row, fewer
        than three groups (each choice needs at least two to leave one out), or a feature
        both fitted and a shift.
    """
    rows = list(rows)
    groups = [str(g) for g in groups]
    if len(groups) != len(rows):
        raise GotprError(f"{len(groups)} group labels for {len(rows)} rows")
    if len(set(groups)) < 3:
        raise GotprError(f"fit_grouped needs rows from at least 3 groups, got "
                         f"{len(set(groups))}")
    features, extra = list(features), list(shift_features)
    if set(features) & set(extra):
        raise GotprError(f"a feature is both fitted and a shift: "
                         f"{', '.join(sorted(set(features) & set(extra)))}")
    x = matrix(rows, features)  # a missing feature fails here, naming it
    s = matrix(rows, extra) if extra else np.zeros((len(rows), 0))
    y = hits(rows)
    platt = np.ones(len(rows), bool) if platt_rows is None else np.asarray(platt_rows, bool)
    if platt.shape != (len(rows),):
        raise GotprError(f"{platt.size} platt_rows flags for {len(rows)} rows")
    group_of = np.unique(groups, return_inverse=True)[1]
    l2, losses, slope, shift, moves = _grouped_choice(x, y, group_of, l2_grid, s, platt)
    # the whole procedure once per left-out group, fitted and chosen on the others
    held = np.full(len(y), y.mean())
    for g in np.unique(group_of):
        train, test = group_of != g, group_of == g
        if y[train].min() == y[train].max() or len(np.unique(group_of[train])) < 2:
            continue
        inner_l2, _, a, c, d = _grouped_choice(x[train], y[train], group_of[train],
                                               l2_grid, s[train], platt[train])
        held[test] = sigmoid(a * held_out_logits(x, y, train, test, l2=inner_l2) + c
                             + s[test] @ d)
    cal = Calibrator.fit(rows, features=features, l2=l2, info=info)
    cal.coef = [slope * w for w in cal.coef]
    cal.intercept = float(slope * cal.intercept + shift)
    if extra:  # d . s written as the calibrator's standardised terms
        mean, scale = standardiser(s)
        cal.features += extra
        cal.mean += mean.tolist()
        cal.scale += scale.tolist()
        cal.coef += (moves * scale).tolist()
        cal.intercept = float(cal.intercept + moves @ mean)
    low = scores.floor(held)
    cal.info.update({
        "selected_by": (f"fixed features; ridge penalty in {list(map(float, l2_grid))} by "
                        f"leave-one-group-out log loss, then Platt scaling of the "
                        f"leave-one-group-out logits at that penalty"
                        + (f" of {int(platt.sum())} of the rows" if not platt.all() else "")
                        + (f" with shifts {', '.join(extra)}" if extra else "")
                        + ", folded into the coefficients "
                          "(gotpr.position.calibration.fit_grouped)"),
        "groups": {str(k): int(v) for k, v in zip(*np.unique(groups, return_counts=True),
                                                   strict=True)},
        "cv_log_loss": {str(float(k)): round(v, 5) for k, v in losses.items()},
        "platt": {"slope": round(float(slope), 5), "intercept": round(float(shift), 5),
                  **{f"shift {n}": round(float(v), 5) for n, v in zip(extra, moves,
                                                                        strict=True)}},
        "cv_scores": {k: round(v, 4) for k, v in scores.scores(held, y).items()},
        "cv_floor": {k: [round(m, 4), round(q, 4)] for k, (m, q) in low.items()},
        "cv_scores_are": "the whole procedure run once per left-out group on the others"})
    return cal


def _group_logits(x: np.ndarray, y: np.ndarray, group_of: np.ndarray, l2: float
                  ) -> np.ndarray:
    """Each row's logit from the ridge fit on the other groups (the base rate's logit where
    those rows are all of one outcome)."""
    base = math.log((y.mean() + 1e-9) / (1 - y.mean() + 1e-9))
    out = np.full(len(y), base)
    for g in np.unique(group_of):
        train, test = group_of != g, group_of == g
        if y[train].min() == y[train].max():
            continue
        out[test] = held_out_logits(x, y, train, test, l2=l2)
    return out


def _grouped_choice(x, y, group_of, l2_grid, shifts, platt):
    """:func:`fit_grouped`'s choices on these rows: the penalty, each penalty's
    leave-one-group-out log loss, and the Platt slope, intercept and the coefficients of
    the ``shifts`` columns at the penalty (fitted on the ``platt`` rows, or on every row
    where those hold one outcome)."""
    logits = {float(l2): _group_logits(x, y, group_of, l2) for l2 in l2_grid}
    losses = {l2: scores.log_loss(sigmoid(z), y) for l2, z in logits.items()}
    l2 = min(losses, key=losses.get)
    if not platt.any() or y[platt].min() == y[platt].max():
        platt = np.ones(len(y), bool)
    # a logistic regression on the logit (and the shifts), all but unpenalised
    w, b = logistic(np.column_stack([logits[l2], shifts])[platt], y[platt], l2=1e-6)
    return l2, losses, float(w[0]), float(b), np.asarray(w[1:], float)


