"""Confidence of an answer: P(the top answer lies within 25 m of the spot).

A :class:`Calibrator` is a logistic regression on a few uncalibrated features of
an answer (``Answer.features``: score margins, spread of the top answers, ...).
It is fitted on the ``tune`` half of the hand-written dev set
(``bench/bench_human.py --fit-confidence``) and stored as a small JSON file,
``models/confidence.json``, which records the features, their scaling, the
coefficients, which set and split it was fitted on and its figures there.
:func:`fit_grouped` (the committed procedure) fits fixed features, chooses the ridge
penalty and a Platt recalibration by leave-one-city-out predictions (optionally the map
fitted on the rows of new writers' sets alone, with a shift for named text);
:func:`fit_ridge`
chooses only the penalty, by random folds; :func:`fit_selected` also selects the features.

Plain numpy: predicting is a dot product, so loading it costs nothing at query
time and no learning library is needed to answer.

    >>> cal = Calibrator.load()                              # doctest: +SKIP
    >>> cal.predict({"margin": 0.12, "spread_m": 30.0})      # doctest: +SKIP
    0.83

The pieces are private modules beside this one, whose public names it re-exports:
``_calmodel`` (the :class:`Calibrator` and its file), ``_calfixed`` (:func:`fit_grouped`,
:func:`fit_ridge`), ``_calselect`` (:func:`fit_selected`, :func:`select_features`),
``_calfeatures`` (features by name) and ``_callogistic`` (the regression and its folds).
"""

from gotpr.position._calfeatures import log_candidates
from gotpr.position._calfixed import (
    POSTERIOR_FEATURES,
    RIDGE_GRID,
    SHIFT_FEATURES,
    fit_grouped,
    fit_ridge,
)
from gotpr.position._calmodel import DEFAULT_FILE, TARGET, Calibrator, default_path
from gotpr.position._calselect import L2_GRID, fit_selected, select_features

__all__ = ["DEFAULT_FILE", "L2_GRID", "POSTERIOR_FEATURES", "RIDGE_GRID", "SHIFT_FEATURES",
           "TARGET", "Calibrator", "default_path", "fit_grouped", "fit_ridge", "fit_selected",
           "log_candidates", "select_features"]
