"""Confidence of an answer: P(the top answer lies within 25 m of the spot).

A :class:`Calibrator` is a logistic regression on a few uncalibrated features of
an answer (``Answer.features``: score margins, spread of the top answers, ...).
It is fitted on the ``tune`` half of the hand-written dev set
(``bench/bench_human.py --fit-confidence``) and stored as a small JSON file,
``models/confidence.json``, which records the features, their scaling, the
coefficients, which set and split it was fitted on and its figures there.
:func:`fit_grouped` (the committed procedure) fits fixed features, chooses the ridge
penalty and a Platt recalibration by leave-one-city-out predictions; :func:`fit_ridge`
chooses only the penalty, by random folds; :func:`fit_selected` also selects the features.

Plain numpy: predicting is a dot product, so loading it costs nothing at query
time and no learning library is needed to answer.

    >>> cal = Calibrator.load()                              # doctest: +SKIP
    >>> cal.predict({"margin": 0.12, "spread_m": 30.0})      # doctest: +SKIP
    0.83
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gotpr import settings
from gotpr.errors import GotprError
from gotpr.position import scores
from gotpr.store.atomic import atomic_file

#: The file's name in the models folder (``$GOTPR_MODELS`` or ``models/``).
DEFAULT_FILE = "confidence.json"
#: What the probability is of; stored in the file so that a reader knows.
TARGET = "P(top answer within 25 m of the spot)"
_FORMAT = "gotpr-confidence/1"


def default_path() -> Path:
    """The committed calibrator: ``models/confidence.json`` (or under ``$GOTPR_MODELS``)."""
    return settings.models_dir() / DEFAULT_FILE


@dataclass
class Calibrator:
    """Logistic regression ``sigmoid(b + w . (x - mean) / scale)`` on named features.

    Attributes
    ----------
    features
        Feature names, in the order of ``coef``; ``log1p(name)`` is the log of one
        plus the answer's feature ``name``.
    mean, scale
        Standardisation fitted with the coefficients.
    coef, intercept
        The model on the standardised features.
    info
        What it was fitted on and its figures (written into the file as is).
    """

    features: list[str]
    mean: list[float]
    scale: list[float]
    coef: list[float]
    intercept: float
    info: dict = field(default_factory=dict)

    # -- fitting -------------------------------------------------------------------

    @classmethod
    def fit(cls, rows: Sequence[Mapping], *, features: Sequence[str] | None = None,
            l2: float = 1.0, info: Mapping | None = None) -> Calibrator:
        """Fit on ``rows``: each a mapping with ``features`` (name -> value) and ``hit``
        (whether the top answer was within 25 m).

        Parameters
        ----------
        rows
            The training rows (the ``tune`` half).
        features
            Which features to use (``log1p(name)`` allowed); default every feature all
        rows have.
        l2
            Ridge penalty on the standardised coefficients (not the intercept): with
            a hundred rows it keeps a feature that separates by chance from
            driving probabilities to 0 or 1.
        info
            Recorded in the file (set, split, figures).

        Raises
        ------
        GotprError
            No rows, only one outcome, or a feature missing from a row.
        """
        rows = list(rows)
        if not rows:
            raise GotprError("cannot fit a confidence calibrator on no rows")
        names = list(features) if features is not None else sorted(
            set.intersection(*(set(r["features"]) for r in rows)))
        if not names:
            raise GotprError("cannot fit a confidence calibrator: the rows share no feature")
        x = _matrix(rows, names)
        y = np.asarray([bool(r["hit"]) for r in rows], float)
        if y.min() == y.max():
            raise GotprError(f"cannot fit a confidence calibrator: all {len(y)} rows are "
                             f"{'hits' if y[0] else 'misses'}")
        mean = x.mean(axis=0)
        scale = x.std(axis=0)
        scale[scale == 0] = 1.0
        w, b = _logistic(((x - mean) / scale), y, l2=l2)
        return cls(features=names, mean=mean.tolist(), scale=scale.tolist(), coef=w.tolist(),
                   intercept=float(b), info={"n_rows": len(rows),
                                             "positives": int(y.sum()), "l2": l2,
                                             **dict(info or {})})

    # -- using it ------------------------------------------------------------------

    @property
    def inputs(self) -> list[str]:
        """The answer's features the calibrator reads (``log1p(x)`` reads ``x``)."""
        return sorted({_raw_name(f) for f in self.features})

    def predict(self, features: Mapping[str, float]) -> float:
        """P(top answer within 25 m) for one answer's features.

        Raises
        ------
        GotprError
            A feature the calibrator needs is missing (names it).
        """
        return float(self.predict_many([features])[0])

    def predict_many(self, rows: Sequence[Mapping[str, float]]) -> np.ndarray:
        """:meth:`predict` for many feature mappings at once."""
        x = _matrix([{"features": r} for r in rows], self.features)
        z = (x - np.asarray(self.mean)) / np.asarray(self.scale) @ np.asarray(self.coef)
        return _sigmoid(z + self.intercept)

    # -- file ----------------------------------------------------------------------

    def to_json(self) -> dict:
        return {"format": _FORMAT, "target": TARGET, "model": "logistic",
                "features": self.features, "mean": self.mean, "scale": self.scale,
                "coef": self.coef, "intercept": self.intercept, "info": self.info}

    def save(self, path: Path | str | None = None) -> Path:
        """Write the JSON file (write aside, then rename); default :func:`default_path`."""
        path = Path(path) if path is not None else default_path()
        with atomic_file(path) as tmp:
            tmp.write_text(json.dumps(self.to_json(), indent=2) + "\n", encoding="utf-8")
        return path

    @classmethod
    def load(cls, path: Path | str | None = None) -> Calibrator:
        """Read a calibrator file; default the committed one (:func:`default_path`).

        Raises
        ------
        GotprError
            Missing file, not JSON, or not a calibrator (names the file and the problem).
        """
        path = Path(path) if path is not None else default_path()
        if not path.is_file():
            raise GotprError(f"no confidence calibrator at {path}")
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise GotprError(f"{path}: not a JSON file ({exc})") from exc
        if not isinstance(data, dict) or data.get("format") != _FORMAT:
            raise GotprError(f"{path}: not a confidence calibrator (format is not {_FORMAT})")
        try:
            cal = cls(features=[str(f) for f in data["features"]],
                      mean=[float(v) for v in data["mean"]],
                      scale=[float(v) for v in data["scale"]],
                      coef=[float(v) for v in data["coef"]],
                      intercept=float(data["intercept"]), info=dict(data.get("info", {})))
        except (KeyError, TypeError, ValueError) as exc:
            raise GotprError(f"{path}: broken confidence calibrator ({exc!r})") from exc
        sizes = {len(cal.features), len(cal.mean), len(cal.scale), len(cal.coef)}
        if len(sizes) != 1 or not all(math.isfinite(v) for v in
                                      [*cal.mean, *cal.scale, *cal.coef, cal.intercept]):
            raise GotprError(f"{path}: broken confidence calibrator (lengths or values)")
        return cal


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
    assignments = [_folds(len(rows), folds, seed) for seed in range(repeats)]

    def loss(names):
        return float(np.mean([_cv_loss(rows, names, f, folds, l2) for f in assignments]))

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


def _folds(n: int, folds: int, seed: int) -> np.ndarray:
    order = np.random.default_rng(seed).permutation(n)
    fold_of = np.empty(n, int)
    fold_of[order] = np.arange(n) % folds
    return fold_of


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


#: The answer's own summaries of the refinement's probability mass, fixed beforehand (not
#: picked by a search): the top place's share of the mass, the share of the stated
#: relations that hold there, and how widely the mass spreads (its 68 % radius and the
#: spread around the best point; long-tailed, so their logs); and whether the fit left
#: one object out as not agreeing with the rest (:mod:`gotpr.position.robust`; its gain,
#: 0 when none was): the held share counts that object's failed relations, and this
#: says how much of that to believe.
POSTERIOR_FEATURES = ("log1p(top_prob)", "held_frac", "log1p(radius_m)", "log1p(spread_m)",
                      "left_out")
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
    x = _matrix(rows, features)  # a missing feature fails here, naming it
    y = np.asarray([bool(r["hit"]) for r in rows], float)
    if len(rows) < folds or y.min() == y.max():
        return Calibrator.fit(rows, features=features, l2=float(l2_grid[0]), info=info)
    assignments = [_folds(len(rows), folds, seed) for seed in range(repeats)]
    losses = {float(l2): float(np.mean([_cv_loss(rows, features, f, folds, l2)
                                        for f in assignments])) for l2 in l2_grid}
    l2 = min(losses, key=losses.get)
    oof = np.stack([_cv_predict(x, y, f, folds, l2) for f in assignments])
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
                l2_grid: Sequence[float] = RIDGE_GRID, info: Mapping | None = None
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

    Against :func:`fit_ridge` (random folds), the rows of one city never score a fit that
    saw that city: hidden test text is from other cities and other writers, and random
    folds put rows of the same streets and the same writer on both sides. The file records
    the procedure, each penalty's loss, the slope and intercept, the rows per group and the
    scores of the whole procedure run once per left-out group on the others
    (:func:`gotpr.position.scores.scores`) beside their floor.

    Raises
    ------
    GotprError
        As :meth:`Calibrator.fit`; ``groups`` not one label per row, or fewer than three
        groups (each choice needs at least two to leave one out).
    """
    rows = list(rows)
    groups = [str(g) for g in groups]
    if len(groups) != len(rows):
        raise GotprError(f"{len(groups)} group labels for {len(rows)} rows")
    if len(set(groups)) < 3:
        raise GotprError(f"fit_grouped needs rows from at least 3 groups, got "
                         f"{len(set(groups))}")
    features = list(features)
    x = _matrix(rows, features)  # a missing feature fails here, naming it
    y = np.asarray([bool(r["hit"]) for r in rows], float)
    group_of = np.unique(groups, return_inverse=True)[1]
    l2, losses, slope, shift = _grouped_choice(x, y, group_of, l2_grid)
    # the whole procedure once per left-out group, fitted and chosen on the others
    held = np.full(len(y), y.mean())
    for g in np.unique(group_of):
        train, test = group_of != g, group_of == g
        if y[train].min() == y[train].max() or len(np.unique(group_of[train])) < 2:
            continue
        inner_l2, _, a, c = _grouped_choice(x[train], y[train], group_of[train], l2_grid)
        mean, scale = _standardiser(x[train])
        w, b = _logistic((x[train] - mean) / scale, y[train], l2=inner_l2)
        held[test] = _sigmoid(a * ((x[test] - mean) / scale @ w + b) + c)
    cal = Calibrator.fit(rows, features=features, l2=l2, info=info)
    cal.coef = [slope * w for w in cal.coef]
    cal.intercept = float(slope * cal.intercept + shift)
    low = scores.floor(held)
    cal.info.update({
        "selected_by": (f"fixed features; ridge penalty in {list(map(float, l2_grid))} by "
                        f"leave-one-group-out log loss, then Platt scaling of the "
                        f"leave-one-group-out logits at that penalty, folded into the "
                        f"coefficients (gotpr.position.calibration.fit_grouped)"),
        "groups": {str(k): int(v) for k, v in zip(*np.unique(groups, return_counts=True),
                                                   strict=True)},
        "cv_log_loss": {str(float(k)): round(v, 5) for k, v in losses.items()},
        "platt": {"slope": round(float(slope), 5), "intercept": round(float(shift), 5)},
        "cv_scores": {k: round(v, 4) for k, v in scores.scores(held, y).items()},
        "cv_floor": {k: [round(m, 4), round(q, 4)] for k, (m, q) in low.items()},
        "cv_scores_are": "the whole procedure run once per left-out group on the others"})
    return cal


def _standardiser(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    mean, scale = x.mean(axis=0), x.std(axis=0)
    scale[scale == 0] = 1.0
    return mean, scale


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
        mean, scale = _standardiser(x[train])
        w, b = _logistic((x[train] - mean) / scale, y[train], l2=l2)
        out[test] = (x[test] - mean) / scale @ w + b
    return out


def _mean_log_loss(z: np.ndarray, y: np.ndarray) -> float:
    p = np.clip(_sigmoid(z), 1e-6, 1 - 1e-6)
    return float(-np.mean(y * np.log(p) + (1 - y) * np.log(1 - p)))


def _grouped_choice(x, y, group_of, l2_grid):
    """:func:`fit_grouped`'s choices on these rows: the penalty, each penalty's
    leave-one-group-out log loss, and the Platt slope and intercept at the penalty."""
    logits = {float(l2): _group_logits(x, y, group_of, l2) for l2 in l2_grid}
    losses = {l2: _mean_log_loss(z, y) for l2, z in logits.items()}
    l2 = min(losses, key=losses.get)
    # a one-feature logistic regression, all but unpenalised
    w, b = _logistic(logits[l2][:, None], y, l2=1e-6)
    return l2, losses, float(w[0]), float(b)


def _cv_predict(x: np.ndarray, y: np.ndarray, fold_of: np.ndarray, folds: int,
                l2: float) -> np.ndarray:
    """Out-of-fold probabilities of the standardised ridge logistic regression."""
    out = np.full(len(y), y.mean())
    for f in range(folds):
        train, test = fold_of != f, fold_of == f
        if not test.any() or y[train].min() == y[train].max():
            continue
        mean, scale = x[train].mean(0), x[train].std(0)
        scale[scale == 0] = 1.0
        w, b = _logistic((x[train] - mean) / scale, y[train], l2=l2)
        out[test] = _sigmoid((x[test] - mean) / scale @ w + b)
    return out


def _cv_loss(rows, names, fold_of, folds, l2) -> float:
    y = np.asarray([bool(r["hit"]) for r in rows], float)
    losses = []
    for f in range(folds):
        train, test = fold_of != f, fold_of == f
        if not test.any() or y[train].min() == y[train].max():
            continue
        if names:
            x = _matrix(rows, names)
            mean, scale = x[train].mean(0), x[train].std(0)
            scale[scale == 0] = 1.0
            z = (x - mean) / scale
            w, b = _logistic(z[train], y[train], l2=l2)
            p = _sigmoid(z[test] @ w + b)
        else:  # the base rate alone
            p = np.full(test.sum(), y[train].mean())
        p = np.clip(p, 1e-6, 1 - 1e-6)
        losses.append(-np.mean(y[test] * np.log(p) + (1 - y[test]) * np.log(1 - p)))
    return float(np.mean(losses)) if losses else math.inf


def log_candidates(rows: Sequence[Mapping], names: Sequence[str]) -> list[str]:
    """``log1p(name)`` for each feature that is never negative in ``rows`` (spreads and
    radii have long tails: the log of one can fit where the feature itself does not)."""
    return [f"log1p({n})" for n in names
            if all(float(r["features"][n]) >= 0 for r in rows)]


def _raw_name(name: str) -> str:
    return name[6:-1] if name.startswith("log1p(") and name.endswith(")") else name


def _value(feats: Mapping[str, float], name: str) -> float:
    raw = _raw_name(name)
    v = float(feats[raw])
    return math.log1p(max(v, 0.0)) if raw != name else v


def _matrix(rows: Sequence[Mapping], names: Sequence[str]) -> np.ndarray:
    out = np.empty((len(rows), len(names)), float)
    for i, r in enumerate(rows):
        feats = r["features"]
        missing = [_raw_name(n) for n in names if _raw_name(n) not in feats]
        if missing:
            raise GotprError(f"confidence features missing: {', '.join(missing)} (the "
                             f"calibrator uses {', '.join(names)})")
        out[i] = [_value(feats, n) for n in names]
    if not np.isfinite(out).all():
        raise GotprError("confidence features must be finite numbers")
    return out


def _sigmoid(z):
    return 1.0 / (1.0 + np.exp(-np.clip(z, -40, 40)))


def _logistic(x: np.ndarray, y: np.ndarray, *, l2: float, iters: int = 50):
    """Penalised logistic regression by Newton's method (intercept not penalised)."""
    n, d = x.shape
    a = np.hstack([np.ones((n, 1)), x])
    theta = np.zeros(d + 1)
    theta[0] = math.log((y.mean() + 1e-9) / (1 - y.mean() + 1e-9))
    pen = np.full(d + 1, l2)
    pen[0] = 0.0
    for _ in range(iters):
        p = _sigmoid(a @ theta)
        grad = a.T @ (p - y) + pen * theta
        hess = (a * (p * (1 - p))[:, None]).T @ a + np.diag(pen) + 1e-9 * np.eye(d + 1)
        step = np.linalg.solve(hess, grad)
        theta -= step
        if np.abs(step).max() < 1e-8:
            break
    return theta[1:], float(theta[0])
