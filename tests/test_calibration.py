"""The confidence calibrator: fit, predict, save/load round trip, bad files."""

import json

import numpy as np
import pytest

from gotpr.errors import GotprError
from gotpr.position.calibration import (
    POSTERIOR_FEATURES,
    Calibrator,
    default_path,
    fit_ridge,
    fit_selected,
    select_features,
)


def _rows(n=200, seed=0):
    """Hits become likelier with ``margin``; ``noise`` says nothing."""
    rng = np.random.default_rng(seed)
    margin = rng.normal(0, 1, n)
    noise = rng.normal(0, 1, n)
    p = 1 / (1 + np.exp(-(2.5 * margin + 0.5)))
    hit = rng.random(n) < p
    return [{"features": {"margin": float(m), "noise": float(z)}, "hit": bool(h)}
            for m, z, h in zip(margin, noise, hit, strict=True)]


def test_fit_orders_by_the_informative_feature_and_is_roughly_calibrated():
    rows = _rows()
    cal = Calibrator.fit(rows, features=["margin"], info={"split": "tune"})
    lo, hi = cal.predict({"margin": -2.0}), cal.predict({"margin": 2.0})
    assert 0 <= lo < 0.1 and 0.9 < hi <= 1
    p = cal.predict_many([r["features"] for r in rows])
    hits = np.array([r["hit"] for r in rows])
    # on its own rows a logistic fit matches the base rate (the intercept's normal equation)
    assert abs(p.mean() - hits.mean()) < 0.02
    assert cal.info["split"] == "tune" and cal.info["n_rows"] == len(rows)


def test_forward_selection_takes_the_signal_first_and_not_the_noise_alone():
    rows = _rows()
    assert select_features(rows, ["noise", "margin"])[0] == "margin"
    assert select_features(rows, ["noise", "margin"], max_features=1) == ["margin"]
    assert select_features(rows, ["noise"]) == []


def test_the_penalty_and_features_are_chosen_by_repeated_cross_validation():
    rows = _rows(n=150, seed=4)
    cal = fit_selected(rows, ["noise", "margin"], l2_grid=(0.3, 30.0), repeats=3,
                       info={"split": "tune"})
    assert cal.features[0] == "margin" and cal.info["split"] == "tune"
    tried = cal.info["cv_log_loss"]
    assert set(tried) == {"0.3", "30.0"}
    best = min(tried, key=lambda k: tried[k]["log_loss"])
    assert cal.info["l2"] == float(best) and tried[best]["features"] == cal.features
    # one repeat is the plain selection (seed 0's folds)
    assert select_features(rows, ["noise", "margin"], repeats=1) == select_features(
        rows, ["noise", "margin"])
    with pytest.raises(GotprError, match="predicts"):
        fit_selected(_rows(), ["noise"], repeats=2)


def test_the_ridge_fit_keeps_its_features_and_chooses_the_penalty_by_cv():
    rows = _rows(n=150, seed=4)
    cal = fit_ridge(rows, ["margin", "noise"], l2_grid=(0.3, 1e4), repeats=3,
                    info={"split": "tune"})
    assert cal.features == ["margin", "noise"] and cal.info["split"] == "tune"
    tried = cal.info["cv_log_loss"]
    assert set(tried) == {"0.3", "10000.0"}
    # a penalty that flattens every coefficient predicts the base rate: worse here
    assert cal.info["l2"] == 0.3 and tried["0.3"] < tried["10000.0"]
    assert abs(cal.coef[0]) > 5 * abs(cal.coef[1])  # the signal, not the noise
    # the out-of-fold scores and the floor of chance beside them
    assert set(cal.info["cv_scores"]) == {"ece", "ece_mass", "brier", "log_loss"}
    assert cal.info["cv_scores"]["log_loss"] == pytest.approx(tried["0.3"], abs=1e-4)
    mean, q90 = cal.info["cv_floor"]["ece"]
    assert 0 < mean < q90 < 0.3
    # a feature the rows lack is named before any fitting
    with pytest.raises(GotprError, match="features missing: spread_m"):
        fit_ridge(rows, ["margin", "log1p(spread_m)"])
    assert set(POSTERIOR_FEATURES) >= {"log1p(top_prob)", "held_frac"}


def test_save_load_round_trip(tmp_path):
    cal = Calibrator.fit(_rows(), info={"set": "hand-made"})
    path = cal.save(tmp_path / "c.json")
    back = Calibrator.load(path)
    assert back == cal
    f = {"margin": 0.3, "noise": -1.0}
    assert back.predict(f) == pytest.approx(cal.predict(f))
    data = json.loads(path.read_text())
    assert data["features"] == ["margin", "noise"] and data["info"]["set"] == "hand-made"


def test_the_committed_file_loads_and_predicts_a_probability():
    if not default_path().is_file():
        pytest.skip("no committed calibrator yet")
    cal = Calibrator.load()
    p = cal.predict({f: 0.5 for f in cal.inputs})
    assert 0 < p < 1
    assert cal.info["split"] == "tune" and cal.info["figures"]["clean"]["check"]["n"] > 0
    # fitted by one documented command, with the procedure that chose it
    assert cal.info["command"].startswith("bench/bench_human.py") and cal.info["cv_log_loss"]


def test_log_features_read_the_raw_feature():
    rows = [{"features": {"spread": float(s)}, "hit": s < 20}
            for s in (1, 2, 5, 8, 15, 30, 60, 120, 300, 700, 3, 40)]
    cal = Calibrator.fit(rows, features=["log1p(spread)"])
    assert cal.inputs == ["spread"]
    assert cal.predict({"spread": 2.0}) > cal.predict({"spread": 500.0})
    with pytest.raises(GotprError, match="features missing: spread"):
        cal.predict({"other": 1.0})


@pytest.mark.parametrize(("text", "message"), [
    ("{not json", "not a JSON file"),
    ('{"format": "other"}', "not a confidence calibrator"),
    ('{"format": "gotpr-confidence/1", "features": ["a"]}', "broken confidence calibrator"),
    ('{"format": "gotpr-confidence/1", "features": ["a"], "mean": [0], "scale": [1, 2], '
     '"coef": [1], "intercept": 0}', "lengths or values"),
])
def test_bad_files_are_refused_in_one_line(tmp_path, text, message):
    path = tmp_path / "c.json"
    path.write_text(text)
    with pytest.raises(GotprError, match=message):
        Calibrator.load(path)
    with pytest.raises(GotprError, match="no confidence calibrator"):
        Calibrator.load(tmp_path / "missing.json")


def test_bad_rows_and_features_are_refused():
    with pytest.raises(GotprError, match="no rows"):
        Calibrator.fit([])
    with pytest.raises(GotprError, match="all 2 rows are hits"):
        Calibrator.fit([{"features": {"a": 1.0}, "hit": True}] * 2)
    cal = Calibrator.fit(_rows())
    with pytest.raises(GotprError, match="features missing: noise"):
        cal.predict({"margin": 1.0})
    with pytest.raises(GotprError, match="finite"):
        cal.predict({"margin": float("nan"), "noise": 0.0})
