"""How good is a confidence? Calibration errors, proper scores, and what chance alone gives.

A confidence ``p`` of the top answer is P(within 25 m); ``hit`` says whether it was.

- :func:`ece`: expected calibration error over equal-width bins (the issue's ECE);
- :func:`ece_mass`: the same over equal-mass bins (as many rows in each), which does
  not leave most bins nearly empty when the confidences crowd near 1;
- :func:`brier` (mean squared error) and :func:`log_loss`: proper scores, which reward
  sharp confidences as well as calibrated ones;
- :func:`floor`: each of them on outcomes drawn from ``p`` itself, i.e. what a perfectly
  calibrated confidence with these values scores on this many rows. On a few dozen rows
  an ECE of ~0.1 is what good calibration looks like; an observed score is beyond
  noise only where it lies past the floor's upper quantile.

Plain numpy, so that the calibrator's fitting (:mod:`gotpr.position.calibration`) and the
evaluation (:mod:`gotpr.evaluate.positions`) share one definition.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from gotpr.errors import GotprError

#: Bins of :func:`ece` (equal width) and :func:`ece_mass` (equal mass).
ECE_BINS = 10
ECE_MASS_BINS = 5
#: Confidences are kept this far from 0 and 1 in :func:`log_loss`.
_EPS = 1e-6
#: Names of the scores, in the order :func:`scores` and :func:`floor` give them.
SCORES = ("ece", "ece_mass", "brier", "log_loss")


def _arrays(p: Sequence[float], hit: Sequence[bool]) -> tuple[np.ndarray, np.ndarray] | None:
    p = np.asarray(p, float)
    hit = np.asarray(hit, float)
    if p.shape != hit.shape:
        raise GotprError(f"{len(p)} confidences for {len(hit)} outcomes")
    if len(p) == 0 or np.isnan(p).any():
        return None
    if ((p < 0) | (p > 1)).any():
        raise GotprError("confidences must lie in [0, 1]")
    return p, hit


def _width_bins(p: np.ndarray, bins: int) -> np.ndarray:
    return np.minimum((p * bins).astype(int), bins - 1)


def _mass_bins(p: np.ndarray, bins: int) -> np.ndarray:
    """Bin of each row: rows in confidence order cut into ``bins`` runs of (nearly) equal
    length (ties broken by row order, as a stable sort)."""
    order = np.argsort(p, kind="stable")
    which = np.empty(len(p), np.int64)
    which[order] = np.arange(len(p)) * min(bins, len(p)) // len(p)
    return which


def _binned_error(p: np.ndarray, hit: np.ndarray, which: np.ndarray, bins: int) -> np.ndarray:
    """Sum over bins of (share of rows) x |accuracy - mean confidence|; ``hit`` may be a
    (draws, rows) matrix, one error per draw."""
    hit = np.atleast_2d(hit)
    n = len(p)
    conf_sum = np.bincount(which, weights=p, minlength=bins)
    hit_sum = np.stack([np.bincount(which, weights=h, minlength=bins) for h in hit])
    return np.abs(hit_sum - conf_sum).sum(axis=1) / n


def ece(p: Sequence[float], hit: Sequence[bool], bins: int = ECE_BINS) -> float:
    """Expected calibration error over ``bins`` equal-width bins (NaN on no rows or a
    missing confidence).

    Per bin, (share of rows) x |accuracy - mean confidence| is |hits - sum of
    confidences| / rows, summed over bins.
    """
    arrays = _arrays(p, hit)
    if arrays is None:
        return math.nan
    p, hit = arrays
    return float(_binned_error(p, hit, _width_bins(p, bins), bins)[0])


def ece_mass(p: Sequence[float], hit: Sequence[bool], bins: int = ECE_MASS_BINS) -> float:
    """Expected calibration error over ``bins`` bins of (nearly) equal numbers of rows."""
    arrays = _arrays(p, hit)
    if arrays is None:
        return math.nan
    p, hit = arrays
    return float(_binned_error(p, hit, _mass_bins(p, bins), bins)[0])


def brier(p: Sequence[float], hit: Sequence[bool]) -> float:
    """Mean squared difference between confidence and outcome (0 is perfect)."""
    arrays = _arrays(p, hit)
    if arrays is None:
        return math.nan
    p, hit = arrays
    return float(np.mean((p - hit) ** 2))


def log_loss(p: Sequence[float], hit: Sequence[bool]) -> float:
    """Mean negative log-likelihood of the outcomes, in nats (confidences clipped to
    [1e-6, 1 - 1e-6])."""
    arrays = _arrays(p, hit)
    if arrays is None:
        return math.nan
    p, hit = arrays
    p = np.clip(p, _EPS, 1 - _EPS)
    return float(-np.mean(hit * np.log(p) + (1 - hit) * np.log(1 - p)))


def scores(p: Sequence[float], hit: Sequence[bool]) -> dict[str, float]:
    """:data:`SCORES` of one set of confidences and outcomes."""
    return {"ece": ece(p, hit), "ece_mass": ece_mass(p, hit), "brier": brier(p, hit),
            "log_loss": log_loss(p, hit)}


def floor(p: Sequence[float], *, draws: int = 2000, seed: int = 0,
          quantile: float = 0.9) -> dict[str, tuple[float, float]]:
    """Each of :data:`SCORES` when the outcomes are drawn from ``p`` itself: its mean and
    its ``quantile`` over ``draws`` seeded draws.

    That is the score a perfectly calibrated confidence with these values gets on this
    many rows by chance: an observed score above the quantile is beyond noise (at that
    level); one near the mean is as good as calibration can be shown to be here.
    """
    p = np.asarray(p, float)
    if len(p) == 0 or np.isnan(p).any():
        return {k: (math.nan, math.nan) for k in SCORES}
    _arrays(p, p)
    rng = np.random.default_rng(seed)
    hits = (rng.random((draws, len(p))) < p).astype(float)
    pc = np.clip(p, _EPS, 1 - _EPS)
    sims = {
        "ece": _binned_error(p, hits, _width_bins(p, ECE_BINS), ECE_BINS),
        "ece_mass": _binned_error(p, hits, _mass_bins(p, ECE_MASS_BINS), ECE_MASS_BINS),
        "brier": ((hits - p) ** 2).mean(axis=1),
        "log_loss": -(hits * np.log(pc) + (1 - hits) * np.log(1 - pc)).mean(axis=1),
    }
    return {k: (float(v.mean()), float(np.quantile(v, quantile))) for k, v in sims.items()}
