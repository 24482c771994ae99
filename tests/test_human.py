"""The hand-written development set, its loader and split, and the human_dev_recall asset."""

import json
from pathlib import Path

import pytest

from gotpr.errors import GotprError
from gotpr.evaluate import human
from gotpr.store import warehouse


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


@pytest.fixture(scope="module")
def built_krems(krems_dev_built):
    """The small krems_dev test city built with its human_dev_recall asset."""
    return krems_dev_built


def test_human_dev_recall_asset(built_krems):
    root, result = built_krems
    table = warehouse.read_table("human_dev_recall", "krems_dev", root)
    assert "clean" in set(table["set"]) and set(table["set"]) <= {"clean", "hurried"}
    table = table[table["set"] == "clean"]
    cells = warehouse.read_table("cells", "krems_dev", root)
    expected = human.rows_in_city(human.load_set(), cells["lat"].to_numpy(),
                                  cells["lon"].to_numpy())
    assert len(expected) >= 4
    assert set(table["method"]) == {"hybrid", "match", "rerank", "bm25", "bm25_dir"}
    assert set(table["names"]) == {"named", "name_free", "all"}
    total = table[table["names"] == "all"].groupby("method")["n"]
    assert (total.sum() == len(expected)).all()
    for k in (1, 5, 10):
        assert table[f"R@{k}"].dropna().between(0, 1).all()
    at10 = table[table["names"] == "all"].copy()
    at10["hits"] = at10["R@10"].fillna(0) * at10["n"]
    pooled = at10.groupby("method")["hits"].sum() / len(expected)
    # a ~60-cell city has few cells within 40 m of a spot: the top 10 must find one
    assert pooled["hybrid"] >= 0.75 and pooled["hybrid"] >= pooled["bm25"]
    # the position columns, on the default method's rows only
    hybrid = table[table["method"] == "hybrid"]
    for col in ("within_10m", "within_25m", "within_40m", "median_m", "r5_25m",
                "cell_within_25m", "cell_median_m"):
        assert hybrid[col].notna().all()
        assert table.loc[table["method"] != "hybrid", col].isna().all()
    assert (hybrid["within_10m"] <= hybrid["within_25m"]).all()
    assert (hybrid["within_25m"] <= hybrid["r5_25m"]).all()
    mats = {m.asset_key.to_user_string(): m.materialization.metadata
            for m in result.get_asset_materialization_events()}
    meta = mats["human_dev_recall"]
    assert "| split | names | method |" in meta["recall"].value
    assert "| split | names | n | within_10m |" in meta["positions"].value
    assert meta["descriptions"].value == len(expected)
    if "reliability" in meta:  # with the committed calibrator
        assert meta["reliability"].value.startswith("![reliability](data:image/png;base64,")
        assert (root / "artifacts" / "krems_dev" / "reliability.png").stat().st_size > 1000


def _krems_rows(root):
    cells = warehouse.read_table("cells", "krems_dev", root)
    return human.rows_in_city(human.load_set(), cells["lat"].to_numpy(),
                              cells["lon"].to_numpy())


def _write_set(path, rows, drop=()):
    keep = ["id", "lat", "lon", "text", "has_names"]
    path.write_text("".join(json.dumps({k: r[k] for k in keep if k not in drop}) + "\n"
                            for r in rows), encoding="utf-8")
    return path


@pytest.mark.slow  # builds the krems_dev test city (once per session)
def test_gotpr_evaluate_human_scores_a_users_own_set(built_krems, tmp_path, monkeypatch,
                                                     capsys):
    from pipelines.cli import main

    root, _ = built_krems
    monkeypatch.setenv("GOTPR_WAREHOUSE", str(root))
    rows = _krems_rows(root).to_dict(orient="records")
    path = _write_set(tmp_path / "mine.jsonl", rows)  # no region: it is optional
    assert main(["evaluate", "krems_dev", "--human", str(path), "--json"]) == 0
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [r["names"] for r in lines] == ["named", "name_free", "all"]
    every = lines[-1]
    assert every["n"] == len(rows) and every["city"] == "krems_dev"
    assert 0 <= every["within_10m"] <= every["within_25m"] <= every["within_40m"] <= 1
    assert every["median_m"] > 0 and every["cell_median_m"] > 0
    # a cell within 40 m of every spot exists, and the top five find one for most
    assert every["cell_within_40m"] >= 0.5
    assert main(["evaluate", "krems_dev", "--human", str(path)]) == 0
    out = capsys.readouterr().out
    assert "within_25m" in out and f"{len(rows)} hand-written descriptions" in out


@pytest.mark.parametrize(("change", "message"), [
    ("missing", "missing field(s) has_names"),
    ("json", "not a JSON object"),
    ("outside", "descriptions lie outside city 'krems_dev'"),
    ("lat", "lat must be a number"),
])
@pytest.mark.slow  # builds the krems_dev test city (once per session)
def test_gotpr_evaluate_human_bad_files_are_one_line(built_krems, tmp_path, monkeypatch,
                                                     capsys, change, message):
    from pipelines.cli import main

    root, _ = built_krems
    monkeypatch.setenv("GOTPR_WAREHOUSE", str(root))
    rows = _krems_rows(root).head(2).to_dict(orient="records")
    path = tmp_path / "bad.jsonl"
    if change == "missing":
        _write_set(path, rows, drop=("has_names",))
    elif change == "json":
        path.write_text('{"id": "a", "lat": 48.41,\n', encoding="utf-8")
    elif change == "outside":
        _write_set(path, [*rows, {**rows[0], "id": "far", "lat": 48.0}])
    else:
        _write_set(path, [{**rows[0], "lat": "north"}])
    assert main(["evaluate", "krems_dev", "--human", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("gotpr: error: ") and message in err and "\n" not in err


def test_gotpr_evaluate_json_needs_human(capsys):
    from pipelines.cli import main

    assert main(["evaluate", "krems_dev", "--json"]) == 2
    assert "--json goes with --human" in capsys.readouterr().err
    assert main(["evaluate", "krems_dev", "--human", "x.jsonl", "--full"]) == 2
    assert "leave it out with --human" in capsys.readouterr().err


def test_gotpr_evaluate_human_on_an_unbuilt_city(tmp_path, monkeypatch, capsys):
    from pipelines.cli import main

    monkeypatch.setenv("GOTPR_WAREHOUSE", str(tmp_path / "empty"))
    row = human.load_set().iloc[0]
    path = _write_set(tmp_path / "one.jsonl", [row.to_dict()])
    assert main(["evaluate", "krems_dev", "--human", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("gotpr: error:") and "not built yet" in err
