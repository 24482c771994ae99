"""The hand-written development set, its loader and split, and the human_dev_recall asset."""

from pathlib import Path

import dagster as dg
import pytest
from conftest import pipeline_defs

from gotpr.errors import GotprError
from gotpr.evaluate import human
from gotpr.store import warehouse
from pipelines.definitions import materialize


def test_dev_set_is_what_the_issue_asks_for():
    q = human.load_set()
    assert len(q) >= 150
    assert set(q["region"]) == set(human.DEV_REGIONS)  # five non-target regions
    assert (~q["has_names"]).mean() >= 1 / 3
    assert q["text"].str.len().min() > 10
    m = human.MARGIN_DEG  # the evaluation city is the region's box plus this margin
    for region, (_, (s, w, n, e)) in human.DEV_REGIONS.items():
        r = q[q["region"] == region]
        assert r["lat"].between(s - m, n + m).all(), region
        assert r["lon"].between(w - m, e + m).all(), region
    # about 60 / 40, stable, and independent of file order
    assert 0.5 < (q["split"] == "tune").mean() < 0.7
    assert all(human.split_of(i) == s for i, s in zip(q["id"], q["split"], strict=True))
    assert human.split_of("kr-001") == human.split_of("kr-001")


def test_the_generator_never_reads_the_set():
    describe = Path(human.__file__).parents[1] / "text" / "describe"
    for source in describe.glob("*.py"):
        text = source.read_text(encoding="utf-8")
        assert "human_dev" not in text and "gotpr.evaluate.human" not in text, source


@pytest.mark.parametrize(("lines", "message"), [
    (['{"id": "a"'], "not a JSON object"),
    (['{"id": "a", "region": "x", "lat": 1, "lon": 2, "text": "t"}'], "missing field"),
    (['{"id": "a", "region": "x", "lat": 1, "lon": 2, "text": "t", "has_names": true}'] * 2,
     "duplicate description ids"),
])
def test_bad_sets_are_refused_with_file_and_line(tmp_path, lines, message):
    path = tmp_path / "set.jsonl"
    path.write_text("\n".join(lines), encoding="utf-8")
    with pytest.raises(GotprError, match=message):
        human.load_set(path)
    with pytest.raises(GotprError, match="no hand-written descriptions"):
        human.load_set(tmp_path / "missing.jsonl")


def test_human_dev_recall_asset(tmp_path):
    root = tmp_path / "wh"
    selection = (dg.AssetSelection.groups("city_warehouse", "retrieval")
                 | dg.AssetSelection.assets("human_dev_recall")) - dg.AssetSelection.assets(
        "embedder")
    result = materialize(pipeline_defs(root), selection, partition_key="krems_dev")
    assert result.success
    table = warehouse.read_table("human_dev_recall", "krems_dev", root)
    assert "clean" in set(table["set"]) and set(table["set"]) <= {"clean", "hurried"}
    table = table[table["set"] == "clean"]
    cells = warehouse.read_table("cells", "krems_dev", root)
    expected = human.rows_in_city(human.load_set(), cells["lat"].to_numpy(),
                                  cells["lon"].to_numpy())
    assert len(expected) >= 4
    assert set(table["method"]) == {"hybrid", "match", "rerank", "bm25", "bm25_dir"}
    assert set(table["names"]) == {"named", "name_free", "all"}
    total = table[(table["names"] == "all") & (table["k"] == 1)].groupby("method")["n_queries"]
    assert (total.sum() == len(expected)).all()
    assert table["recall"].dropna().between(0, 1).all()
    at10 = table[(table["k"] == 10) & (table["names"] == "all")].copy()
    at10["hits"] = at10["recall"].fillna(0) * at10["n_queries"]
    pooled = at10.groupby("method")["hits"].sum() / len(expected)
    # a ~60-cell city has few cells within 40 m of a spot: the top 10 must find one
    assert pooled["hybrid"] >= 0.75 and pooled["hybrid"] >= pooled["bm25"]
    mats = {m.asset_key.to_user_string(): m.materialization.metadata
            for m in result.get_asset_materialization_events()}
    assert "| split | names | method |" in mats["human_dev_recall"]["recall"].value
    assert mats["human_dev_recall"]["descriptions"].value == len(expected)
