"""Scores of a confidence (gotpr.position.scores): by hand, and the floor of chance."""

import math

import numpy as np
import pytest

from gotpr.errors import GotprError
from gotpr.position import scores


def test_scores_by_hand():
    conf, hit = [0.95, 0.85, 0.85, 0.15], [True, True, False, False]
    # width bins: 0.9 {.95: hit}, 0.8 {.85 hit, .85 miss}, 0.1 {.15 miss}
    assert scores.ece(conf, hit) == pytest.approx((0.05 + 0.7 + 0.15) / 4)
    # two equal-mass bins: {.15 miss, .85 (first by row order) hit}, {.85 miss, .95 hit}
    assert scores.ece_mass(conf, hit, bins=2) == pytest.approx(
        (abs(1 - 1.0) + abs(1 - 1.8)) / 4)
    assert scores.brier(conf, hit) == pytest.approx(
        (0.05 ** 2 + 0.15 ** 2 + 0.85 ** 2 + 0.15 ** 2) / 4)
    want = -(math.log(0.95) + math.log(0.85) + math.log(0.15) + math.log(0.85)) / 4
    assert scores.log_loss(conf, hit) == pytest.approx(want)
    assert set(scores.scores(conf, hit)) == set(scores.SCORES)


def test_perfect_and_degenerate_inputs():
    assert scores.ece([1.0, 0.0], [True, False]) == 0.0
    assert scores.brier([1.0, 0.0], [True, False]) == 0.0
    assert scores.log_loss([1.0, 0.0], [True, False]) < 1e-5  # clipped, not log(0)
    assert math.isnan(scores.ece([], []))
    assert math.isnan(scores.ece_mass([np.nan], [True]))
    assert math.isnan(scores.floor([])["ece"][0])
    with pytest.raises(GotprError, match=r"\[0, 1\]"):
        scores.brier([1.5], [True])
    with pytest.raises(GotprError, match="2 confidences for 1 outcomes"):
        scores.ece([0.5, 0.5], [True])


def test_the_floor_is_what_calibrated_confidences_score_by_chance():
    rng = np.random.default_rng(3)
    p = rng.uniform(0.05, 0.95, 60)
    low = scores.floor(p, draws=4000, seed=1)
    # Brier and log loss of calibrated outcomes average sum p(1-p) / n and the entropy
    assert low["brier"][0] == pytest.approx(float(np.mean(p * (1 - p))), abs=0.005)
    entropy = float(-np.mean(p * np.log(p) + (1 - p) * np.log(1 - p)))
    assert low["log_loss"][0] == pytest.approx(entropy, abs=0.01)
    # on 60 rows chance alone leaves an ECE of several hundredths, above its mean at 90 %
    assert 0.05 < low["ece"][0] < low["ece"][1] < 0.25
    # outcomes drawn from p: the observed ECE is not beyond that floor most of the time
    beyond = [scores.ece(p, rng.random(60) < p) > low["ece"][1] for _ in range(300)]
    assert 0.03 < np.mean(beyond) < 0.2
    # confidences all near 0 or 1 leave little to chance
    assert scores.floor(np.r_[np.full(30, 0.99), np.full(30, 0.01)])["ece"][0] < 0.02
    assert scores.floor(p, seed=1) == scores.floor(p, seed=1)
