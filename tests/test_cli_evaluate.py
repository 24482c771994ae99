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
