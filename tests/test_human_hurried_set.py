"""The hurried-text development set (issue 21): what it holds, checked on the files themselves."""

import json
from pathlib import Path

import numpy as np

from gotpr import settings
from gotpr.evaluate import human
from gotpr.scene.geometry import haversine_m

HURRIED = settings.REPO_ROOT / "bench" / "data" / "human_hurried"
FIELDS = {"id", "region", "lat", "lon", "text", "has_names"}


def test_hurried_set_is_what_the_issue_asks_for():
    q = human.load_set(HURRIED)
    assert len(q) >= 100
    assert set(q["region"]) == set(human.DEV_REGIONS)
    for region, (_, (s, w, n, e)) in human.DEV_REGIONS.items():
        r = q[q["region"] == region]
        assert len(r) >= 20, region
        assert (~r["has_names"]).mean() >= 0.5, region  # half of every region has no names
        assert r["lat"].between(s, n).all() and r["lon"].between(w, e).all(), region
    assert set(q["split"]) == {"tune", "check"}
    # phone style: no capitalised sentence starts, shorthand and distance forms of the brief
    assert (q["text"].str[0] == q["text"].str[0].str.lower()).all()
    joined = " ".join(q["text"])
    for form in (" nr ", " rite ", " w/ ", " ~", " like ", " abt ", "where am i", " btwn "):
        assert form in joined, form


def test_hurried_rows_have_exactly_the_clean_sets_fields():
    for path in sorted(HURRIED.glob("*.jsonl")):
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            row = json.loads(line)
            assert FIELDS <= set(row) <= FIELDS | {"flaw"}, (path.name, n)
            assert row["region"] == path.stem, (path.name, n)
            assert isinstance(row["has_names"], bool), (path.name, n)


def test_hurried_spots_and_ids_are_not_the_clean_sets():
    hurried, clean = human.load_set(HURRIED), human.load_set()
    assert not set(hurried["id"]) & set(clean["id"])
    for q in hurried.itertuples():
        c = clean[clean["region"] == q.region]
        gap = np.asarray(haversine_m(q.lat, q.lon, c["lat"].to_numpy(), c["lon"].to_numpy()))
        assert gap.min() > 60, (q.id, float(gap.min()))


def test_hurried_folder_is_only_jsonl_and_readme():
    names = {p.name for p in HURRIED.iterdir()}
    assert names == {f"{r}.jsonl" for r in human.DEV_REGIONS} | {"README.md"}
    assert Path(HURRIED / "README.md").read_text(encoding="utf-8").strip()
