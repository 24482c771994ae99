"""Position and confidence measures on hand-made rows (the CLI: tests/test_human.py)."""

import math

import numpy as np
import pandas as pd
import pytest

from gotpr.errors import GotprError
from gotpr.evaluate import positions


def _per_query():
    # err, top-5 err, cell err, cell top-5 err, confidence, named, split
    rows = [
        (5.0, 5.0, 30.0, 20.0, 0.95, True, "tune"),
        (12.0, 12.0, 12.0, 12.0, 0.85, True, "tune"),
        (30.0, 8.0, 45.0, 8.0, 0.85, True, "tune"),
        (60.0, 60.0, 60.0, 60.0, 0.15, False, "tune"),
        (20.0, 20.0, 26.0, 26.0, 0.55, False, "tune"),
        (9.0, 9.0, 9.0, 9.0, 0.05, False, "check"),
    ]
    return pd.DataFrame([{"id": str(i), "err_m": e, "top_err_m": t, "cell_err_m": c,
                          "cell_top_err_m": ct, "confidence": p, "named": n, "split": s,
                          "radius_m": 25.0, "f_margin": p}
                         for i, (e, t, c, ct, p, n, s) in enumerate(rows)])


def test_measures_on_hand_made_rows():
    table = positions.position_table(_per_query()).set_index(["split", "names"])
    named = table.loc[("tune", "named")]
    assert named["n"] == 3
    assert named["within_10m"] == pytest.approx(1 / 3)
    assert named["within_25m"] == pytest.approx(2 / 3)
    assert named["within_40m"] == 1.0
    assert named["median_m"] == 12.0
    assert named["r5_25m"] == 1.0
    assert named["cell_within_25m"] == pytest.approx(1 / 3)
    assert named["cell_r5_25m"] == 1.0  # 20 and 8 are in the top 5, not first
    assert named["cell_within_40m"] == pytest.approx(2 / 3)
    assert named["cell_median_m"] == 30.0
    # all three are sure (>= 0.8); two of them within 25 m
    assert named["cov_80"] == 1.0 and named["acc_80"] == pytest.approx(2 / 3)
    free = table.loc[("tune", "name_free")]
    assert free["cov_80"] == 0.0 and math.isnan(free["acc_80"])
    assert table.loc[("check", "all"), "n"] == 1
    assert table.loc[("tune", "all"), "n"] == 5
    assert tuple(table.columns[1:]) == positions.MEASURE_COLUMNS


def test_expected_calibration_error_by_hand():
    # bin 0.9: conf .95, hit -> |1 - .95| ; bin 0.8: conf .85,.85, hits 1,0 -> |.5 - .85|
    conf, hit = [0.95, 0.85, 0.85], [True, True, False]
    want = (1 / 3) * 0.05 + (2 / 3) * 0.35
    assert positions.expected_calibration_error(conf, hit) == pytest.approx(want)
    assert positions.expected_calibration_error([1.0, 0.0], [True, False]) == 0.0
    assert math.isnan(positions.expected_calibration_error([], []))
    assert math.isnan(positions.expected_calibration_error([np.nan], [True]))
    with pytest.raises(GotprError, match=r"\[0, 1\]"):
        positions.expected_calibration_error([1.5], [True])
    bins = positions.reliability(conf, hit)
    assert bins["n"].sum() == 3 and bins.loc[8, "accuracy"] == 0.5


def test_confidence_from_a_calibrator_and_the_fit_rows():
    from gotpr.position.calibration import Calibrator

    pq = _per_query()
    rows = positions.feature_rows(pq)
    assert [r["hit"] for r in rows] == [True, True, False, False, True, True]
    assert rows[0]["features"] == {"margin": 0.95}
    cal = Calibrator.fit(rows)
    out = positions.with_confidence(pq, cal)
    assert out["confidence"].between(0, 1).all()
    assert out["confidence"].iloc[0] > out["confidence"].iloc[3]  # follows the margin
    # an answer without features (nothing recognised, not refined): left out of the fit,
    # and not vouched for
    pq.loc[5, "f_margin"] = np.nan
    assert len(positions.feature_rows(pq)) == 5
    # rows carry the columns a fit groups by and records (kept rows only, in order)
    keyed = positions.feature_rows(pq, keys=("id", "split"))
    assert [r["id"] for r in keyed] == pq["id"].tolist()[:5]
    assert keyed[0]["split"] == pq["split"].iloc[0] and keyed[0]["features"] == rows[0]["features"]
    assert positions.with_confidence(pq, cal)["confidence"].iloc[5] == 0.0
    with pytest.raises(GotprError, match="lack the calibrator's features"):
        positions.with_confidence(pq.drop(columns=["f_margin"]), cal)


def test_tune_feature_rows_never_read_a_check_row():
    pq = _per_query()
    rows = positions.tune_feature_rows(pq, keys=("id", "split"))
    assert [r["id"] for r in rows] == ["0", "1", "2", "3", "4"]
    assert {r["split"] for r in rows} == {"tune"}
    with pytest.raises(GotprError, match="no tune rows"):
        positions.tune_feature_rows(pq[pq["split"] == "check"])


def test_spots_outside_the_city_are_refused():
    q = pd.DataFrame([{"id": "in", "lat": 48.0, "lon": 15.0},
                      {"id": "far", "lat": 48.01, "lon": 15.0}])
    with pytest.raises(GotprError, match="1 of 2 descriptions lie outside city 'x'.*far"):
        positions.check_in_city(q, np.array([48.0]), np.array([15.0]), city="x")
    positions.check_in_city(q.iloc[:1], np.array([48.0]), np.array([15.0]), city="x")
