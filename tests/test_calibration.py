"""The confidence calibrator: fit, predict, save/load round trip, bad files."""

import json

import numpy as np
import pytest

from gotpr.errors import GotprError
from gotpr.position.calibration import (
    POSTERIOR_FEATURES,
    SHIFT_FEATURES,
    Calibrator,
    default_path,
    fit_grouped,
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


def _grouped_rows(seed=0):
    """Five cities of 40 rows; the cities' hit rates differ a little at the same margin
    (as the dev regions do), so that a city left out is new text."""
    rng = np.random.default_rng(seed)
    rows, groups = [], []
    for g, shift in enumerate((-0.6, -0.2, 0.0, 0.3, 0.6)):
        margin = rng.normal(0, 1, 40)
        noise = rng.normal(0, 1, 40)
        hit = rng.random(40) < 1 / (1 + np.exp(-(2.0 * margin + 0.8 + shift)))
        rows += [{"features": {"margin": float(m), "noise": float(z)}, "hit": bool(h)}
                 for m, z, h in zip(margin, noise, hit, strict=True)]
        groups += [f"city{g}"] * 40
    return rows, groups


def _left_out_logits(rows, groups, l2):
    """Each row's logit from a plain fit on the other cities (the reference)."""
    out = np.zeros(len(rows))
    for g in set(groups):
        train = [r for r, k in zip(rows, groups, strict=True) if k != g]
        test = [i for i, k in enumerate(groups) if k == g]
        cal = Calibrator.fit(train, features=["margin", "noise"], l2=l2)
        p = cal.predict_many([rows[i]["features"] for i in test])
        out[test] = np.log(p / (1 - p))
    return out


def test_the_grouped_fit_chooses_by_cities_left_out_and_folds_in_its_recalibration():
    rows, groups = _grouped_rows()
    grid = (0.3, 3.0, 1e4)
    cal = fit_grouped(rows, groups, ["margin", "noise"], l2_grid=grid, info={"split": "tune"})
    y = np.array([r["hit"] for r in rows], float)
    # each penalty's loss is the log loss of the plain fits' left-out-city predictions
    for l2 in grid:
        z = _left_out_logits(rows, groups, l2)
        loss = float(np.mean(np.logaddexp(0, -z) * y + np.logaddexp(0, z) * (1 - y)))
        assert cal.info["cv_log_loss"][str(l2)] == pytest.approx(loss, abs=1e-4)
    tried = cal.info["cv_log_loss"]
    assert cal.info["l2"] == float(min(tried, key=tried.get)) and cal.info["l2"] != 1e4
    # the Platt map of those logits, folded into the coefficients: predictions are the
    # plain fit's logit times the slope plus the intercept
    plain = Calibrator.fit(rows, features=["margin", "noise"], l2=cal.info["l2"])
    a, c = cal.info["platt"]["slope"], cal.info["platt"]["intercept"]
    f = {"margin": 0.4, "noise": -0.2}
    p = plain.predict(f)
    want = 1 / (1 + np.exp(-(a * np.log(p / (1 - p)) + c)))
    assert cal.predict(f) == pytest.approx(want, abs=1e-4)
    assert 0.5 < a < 2 and abs(cal.coef[0]) > 5 * abs(cal.coef[1])
    # the whole procedure scored on cities it did not see, beside chance's floor
    assert set(cal.info["cv_scores"]) == {"ece", "ece_mass", "brier", "log_loss"}
    assert cal.info["cv_scores"]["log_loss"] < 0.6
    assert cal.info["groups"] == {f"city{g}": 40 for g in range(5)}
    assert cal.info["split"] == "tune" and "fit_grouped" in cal.info["selected_by"]


def test_the_grouped_fit_refuses_too_few_cities_or_mismatched_labels():
    rows, groups = _grouped_rows()
    with pytest.raises(GotprError, match="at least 3 groups, got 2"):
        fit_grouped(rows, ["a", "b"] * (len(rows) // 2), ["margin"])
    with pytest.raises(GotprError, match="199 group labels for 200 rows"):
        fit_grouped(rows, groups[:-1], ["margin"])
    with pytest.raises(GotprError, match="features missing: top_prob, held_frac"):
        fit_grouped(rows, groups)


def _shifted_rows(seed=1):
    """The five cities' rows with a 0/1 ``named``; in the last two cities' rows (the
    flagged ones, new text) the rows without it are right less often at the same margin,
    in the first three no less often."""
    rows, groups = _grouped_rows(seed)
    rng = np.random.default_rng(seed + 10)
    flags = [g in ("city3", "city4") for g in groups]
    for r, new in zip(rows, flags, strict=True):
        r["features"]["named"] = float(rng.random() < 0.5)
        if new and not r["features"]["named"] and r["hit"] and rng.random() < 0.5:
            r["hit"] = False
    return rows, groups, flags


def test_the_grouped_fit_shifts_by_a_feature_on_the_flagged_rows_alone():
    rows, groups, flags = _shifted_rows()
    grid = (0.3, 3.0)
    cal = fit_grouped(rows, groups, ["margin", "noise"], l2_grid=grid, shift_features=["named"],
                      platt_rows=flags)
    # the shift is one of the file's features, read from the answer like the others
    assert cal.features == ["margin", "noise", "named"] and cal.inputs == [
        "margin", "named", "noise"]
    a, c = cal.info["platt"]["slope"], cal.info["platt"]["intercept"]
    d = cal.info["platt"]["shift named"]
    assert d > 0.3  # where the writers were new, unnamed text was less often right
    # the prediction: the plain fit's logit through the map, plus the shift
    plain = Calibrator.fit(rows, features=["margin", "noise"], l2=cal.info["l2"])
    for named in (0.0, 1.0):
        f = {"margin": 0.4, "noise": -0.2, "named": named}
        p = plain.predict(f)
        want = 1 / (1 + np.exp(-(a * np.log(p / (1 - p)) + c + d * named)))
        assert cal.predict(f) == pytest.approx(want, abs=1e-3)
    # the map was fitted on the flagged rows: on every row it shifts less
    everywhere = fit_grouped(rows, groups, ["margin", "noise"], l2_grid=grid,
                             shift_features=["named"])
    assert everywhere.info["platt"]["shift named"] < d
    assert "of 80 of the rows" in cal.info["selected_by"] and "named" in cal.info["selected_by"]
    with pytest.raises(GotprError, match="features missing: named"):
        cal.predict({"margin": 0.4, "noise": -0.2})


def test_the_shift_is_written_and_read_with_the_calibrator(tmp_path):
    rows, groups, flags = _shifted_rows()
    cal = fit_grouped(rows, groups, ["margin"],
                      l2_grid=(1.0,), shift_features=["named"], platt_rows=flags)
    back = Calibrator.load(cal.save(tmp_path / "c.json"))
    assert back == cal and back.features == ["margin", "named"]
    f = {"margin": -0.3, "named": 1.0}
    assert back.predict(f) == pytest.approx(cal.predict(f))
    assert back.predict(f) > back.predict({**f, "named": 0.0})


def test_the_shifted_fit_refuses_what_it_cannot_fit():
    rows, groups, flags = _shifted_rows()
    with pytest.raises(GotprError, match="199 platt_rows flags for 200 rows"):
        fit_grouped(rows, groups, ["margin"], platt_rows=flags[:-1])
    with pytest.raises(GotprError, match="both fitted and a shift: named"):
        fit_grouped(rows, groups, ["margin", "named"], shift_features=["named"])
    without = [{**r, "features": {k: v for k, v in r["features"].items() if k != "named"}}
               for r in rows]
    with pytest.raises(GotprError, match="features missing: named"):
        fit_grouped(without, groups, ["margin"], shift_features=["named"])
    # the committed features and shift are the answer's: a row without one is refused
    with pytest.raises(GotprError, match="features missing: .*held_lead, places_eff"):
        fit_grouped(rows, groups, shift_features=SHIFT_FEATURES)
    # flagged rows of one outcome cannot fit a map: every row fits it
    hits_only = [r["hit"] and f for r, f in zip(rows, flags, strict=True)]
    same = fit_grouped(rows, groups, ["margin"], l2_grid=(1.0,), platt_rows=hits_only)
    plain = fit_grouped(rows, groups, ["margin"], l2_grid=(1.0,))
    assert same.coef == pytest.approx(plain.coef) and same.intercept == pytest.approx(
        plain.intercept)


def test_the_committed_file_records_the_real_rows_it_was_fitted_on():
    """Provenance: the ids in the file are tune rows of the hand-written sets it names,
    as many as it says, and the procedure and code are recorded."""
    from gotpr.evaluate import human

    if not default_path().is_file():
        pytest.skip("no committed calibrator yet")
    info = Calibrator.load().info
    if "rows" not in info:
        pytest.skip("the committed file predates the recorded rows")
    total = 0
    for name, ids in info["rows"].items():
        rows = human.load_set(human.set_path(name))
        tune = set(rows.loc[rows["split"] == "tune", "id"])
        assert set(ids) <= tune and len(ids) == len(set(ids)) == info["rows_per_set"][name]
        assert len(ids) >= 0.9 * len(tune)  # nearly every tune row is answerable
        total += len(ids)
    assert total == info["n_rows"] == sum(info["groups"].values())
    assert info["code"] and info["fitted_at"] and info["platt"]["slope"] > 0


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
