"""Ridge logistic regression by Newton's method, and its cross-validation by random folds.

Private to :mod:`gotpr.position.calibration`: :func:`logistic` fits, :func:`sigmoid`
predicts, :func:`held_out_logits` fits on standardised rows and scores others
(:func:`standardiser`); :func:`random_folds` assigns rows to folds, on which :func:`cv_loss` (the
held-out log loss of named features) and :func:`cv_predict` (out-of-fold probabilities)
score a penalty.
"""

from __future__ import annotations

import math

import numpy as np

from gotpr.position import scores
from gotpr.position._calfeatures import hits, matrix


def random_folds(n: int, folds: int, seed: int) -> np.ndarray:
    order = np.random.default_rng(seed).permutation(n)
    fold_of = np.empty(n, int)
    fold_of[order] = np.arange(n) % folds
    return fold_of


def cv_predict(x: np.ndarray, y: np.ndarray, fold_of: np.ndarray, folds: int,
               l2: float) -> np.ndarray:
    """Out-of-fold probabilities of the standardised ridge logistic regression."""
    out = np.full(len(y), y.mean())
    for f in range(folds):
        train, test = fold_of != f, fold_of == f
        if not test.any() or y[train].min() == y[train].max():
            continue
        out[test] = sigmoid(held_out_logits(x, y, train, test, l2=l2))
    return out


def cv_loss(rows, names, fold_of, folds, l2) -> float:
    y = hits(rows)
    losses = []
    for f in range(folds):
        train, test = fold_of != f, fold_of == f
        if not test.any() or y[train].min() == y[train].max():
            continue
        if names:
            p = sigmoid(held_out_logits(matrix(rows, names), y, train, test, l2=l2))
        else:  # the base rate alone
            p = np.full(test.sum(), y[train].mean())
        losses.append(scores.log_loss(p, y[test]))
    return float(np.mean(losses)) if losses else math.inf


def standardiser(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each column's mean and standard deviation (1 for a constant column)."""
    mean, scale = x.mean(axis=0), x.std(axis=0)
    scale[scale == 0] = 1.0
    return mean, scale


def held_out_logits(x: np.ndarray, y: np.ndarray, train: np.ndarray, test: np.ndarray, *,
                    l2: float) -> np.ndarray:
    """Logits of the ``test`` rows from the ridge logistic regression fitted on the
    ``train`` rows, both standardised by the ``train`` rows."""
    mean, scale = standardiser(x[train])
    w, b = logistic((x[train] - mean) / scale, y[train], l2=l2)
    return (x[test] - mean) / scale @ w + b


def sigmoid(z):
    return 1.0 / (1.0 + np.exp(-np.clip(z, -40, 40)))


def logistic(x: np.ndarray, y: np.ndarray, *, l2: float, iters: int = 50):
    """Penalised logistic regression by Newton's method (intercept not penalised)."""
    n, d = x.shape
    a = np.hstack([np.ones((n, 1)), x])
    theta = np.zeros(d + 1)
    theta[0] = math.log((y.mean() + 1e-9) / (1 - y.mean() + 1e-9))
    pen = np.full(d + 1, l2)
    pen[0] = 0.0
    for _ in range(iters):
        p = sigmoid(a @ theta)
        grad = a.T @ (p - y) + pen * theta
        hess = (a * (p * (1 - p))[:, None]).T @ a + np.diag(pen) + 1e-9 * np.eye(d + 1)
        step = np.linalg.solve(hess, grad)
        theta -= step
        if np.abs(step).max() < 1e-8:
            break
    return theta[1:], float(theta[0])
