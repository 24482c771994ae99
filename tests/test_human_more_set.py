"""The held-out careful set (bench/data/human_more): its README's promises, checked on the files."""

import json
import re
import tomllib

import numpy as np
import pandas as pd

from gotpr import settings
from gotpr.evaluate import human
from gotpr.scene.geometry import haversine_m

MORE = settings.REPO_ROOT / "bench" / "data" / "human_more"
FIELDS = {"id", "region", "lat", "lon", "text", "has_names"}
PREFIX = {"krems": "kr", "helsinki": "he", "andorra": "an", "liechtenstein": "li",
          "bayreuth": "by"}
#: How far a new spot is from every clean or hurried spot, and from the set's other spots.
FROM_OTHER_SETS_M = 150.0
FROM_OWN_M = 90.0


def _capitalised_inside_sentences(text: str) -> list[str]:
    """Words written with a capital that do not start a sentence (names, in this set)."""
    words = []
    for sentence in re.split(r"(?<=[.!?;])\s+", text):
        words += [w for w in sentence.split()[1:] if w[:1].isupper() and w not in ("I", "I'm")]
    return words


def test_more_set_loads_by_name_with_the_clean_sets_fields():
    q = human.load_set(human.set_path("more"))
    assert human.set_path("more") == MORE
    assert len(q) >= 75 and set(q["region"]) == set(human.DEV_REGIONS)
    assert set(q["split"]) == {"tune", "check"}
    for path in sorted(MORE.glob("*.jsonl")):
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            row = json.loads(line)
            assert FIELDS <= set(row) <= FIELDS | {"flaw"}, (path.name, n)
            assert row["region"] == path.stem, (path.name, n)
            assert row["id"].startswith(f"{PREFIX[path.stem]}-m"), (path.name, n)
    others = pd.concat([human.load_set(), human.load_set(human.set_path("hurried"))])
    assert not set(q["id"]) & set(others["id"])


def test_every_spot_is_inside_its_dev_city(tmp_path):
    # the area the dev cities are built over, read from the cities file the builds use
    cities = tomllib.loads(human.write_dev_cities(tmp_path / "cities.toml").read_text())
    q = human.load_set(MORE)
    for region, rows in q.groupby("region"):
        s, w, n, e = cities["cities"][human.DEV_CITY_PREFIX + region]["bbox"]
        inside = rows["lat"].between(s, n) & rows["lon"].between(w, e)
        assert inside.all(), rows.loc[~inside, "id"].tolist()


def test_spots_are_new_ones():
    q = human.load_set(MORE)
    others = pd.concat([human.load_set(), human.load_set(human.set_path("hurried"))])
    for row in q.itertuples():
        old = others[others["region"] == row.region]
        gap = haversine_m(row.lat, row.lon, old["lat"].to_numpy(), old["lon"].to_numpy())
        assert float(np.min(gap)) >= FROM_OTHER_SETS_M, (row.id, float(np.min(gap)))
        own = q[(q["region"] == row.region) & (q["id"] != row.id)]
        gap = haversine_m(row.lat, row.lon, own["lat"].to_numpy(), own["lon"].to_numpy())
        assert float(np.min(gap)) >= FROM_OWN_M, (row.id, float(np.min(gap)))


def test_name_free_rows_name_nothing_and_about_half_are_name_free():
    q = human.load_set(MORE)
    for row in q.itertuples():
        names = _capitalised_inside_sentences(row.text)
        assert bool(names) == row.has_names, (row.id, names)
    share = (~q["has_names"]).groupby(q["region"]).mean()
    assert share.between(0.4, 0.6).all(), share.to_dict()


def test_readme_counts_are_the_files_counts():
    q = human.load_set(MORE)
    q["flawed"] = q["flaw"].notna()
    table = {}
    for line in (MORE / "README.md").read_text(encoding="utf-8").splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 7 and cells[0] in {*human.DEV_REGIONS, "all"}:
            table[cells[0]] = [int(c) for c in cells[1:]]
    assert set(table) == {*human.DEV_REGIONS, "all"}
    for region, counts in table.items():
        g = q if region == "all" else q[q["region"] == region]
        assert counts == [len(g), int(g["has_names"].sum()), int((~g["has_names"]).sum()),
                          int((g["split"] == "tune").sum()), int((g["split"] == "check").sum()),
                          int(g["flawed"].sum())], region
