"""``gotpr evaluate``: the in-process runner (pipelines.build) and the table the CLI prints."""

import pytest

from gotpr.store import warehouse
from pipelines.cli import main as cli


@pytest.mark.slow
def test_quick_evaluation_writes_recall_and_prints_its_table(kitti_copy, monkeypatch, capsys):
    monkeypatch.setenv("GOTPR_WAREHOUSE", str(kitti_copy))
    monkeypatch.setenv("COLUMNS", "200")  # Rich wraps nothing at this width
    before = warehouse.read_table("recall", "kitti", kitti_copy)
    assert cli(["evaluate", "kitti", "--no-progress"]) == 0
    err = capsys.readouterr().err
    assert "kitti: quick evaluation in" in err and "R@1 / R@5" in err
    recall = warehouse.read_table("recall", "kitti", kitti_copy)
    assert set(recall["mode"]) == {"quick"} and set(recall["method"]) == set(before["method"])
    for method in recall["method"].unique():
        assert method in err


def test_an_empty_group_prints_as_n_a_and_is_null_in_json(capsys):
    """A set without name-free rows: its name-free row has no figures, printed as n/a
    (never "nan") and written as null."""
    import math

    import pandas as pd

    from gotpr.evaluate.positions import as_mapping, position_table
    from pipelines._cliprint import NO_VALUE, print_frame

    per_query = pd.DataFrame({
        "split": ["all"] * 2, "named": [True, True], "err_m": [5.0, 30.0],
        "cell_err_m": [20.0, 45.0], "top_err_m": [5.0, 12.0], "cell_top_err_m": [20.0, 30.0],
        "confidence": [0.9, 0.2], "radius_m": [14.0, 20.0]})
    table = position_table(per_query, by_split=False)
    free = table[table["names"] == "name_free"].iloc[0]
    assert free["n"] == 0 and math.isnan(free["within_25m"])
    print_frame(table.drop(columns=["split"]).round(3))
    out = capsys.readouterr().out
    assert "nan" not in out.lower()
    assert out.count(NO_VALUE) >= len(table.columns) - 3  # every figure of the empty row
    assert "0.5" in out  # the named rows' figures as before
    row = as_mapping(free.to_dict())
    assert row["n"] == 0 and row["within_25m"] is None and row["median_m"] is None
